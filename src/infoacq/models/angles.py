"""Angle wrapping: the one convention of infoacq, angles in ``(−π, π]``.

Every angle the library produces or compares is wrapped here: robot headings (the
:class:`~infoacq.models.SE2Robot` step kernel and start states, the turns of
:class:`~infoacq.models.PointingMoves`), bearings and the innovations of bearings (the planar
sensors, the field-of-view test of :class:`~infoacq.models.sensor_view.View`) and the headings
and turns of the Stone Soup interop (:mod:`infoacq.interop.stonesoup`). The convention is the
floor form

    ``w = a − 2π ⌊(a + π) / 2π⌋``  (in ``[−π, π)``), then ``w = −π`` sent to ``+π``,

so that ``wrap(π) = wrap(−π) = π``, ``wrap(2π) = 0`` and ``wrap(−0.0) = −0.0``; NaN stays NaN
(and ±inf becomes NaN). Where rounding of the floor form lands just outside the interval
(``w < −π`` or ``w > π`` by a few ulps), ``w`` is moved by one ``2π`` into it. Magnitudes
``|a| >= 2**50`` (float spacing ``>= 1/4`` rad) are first reduced exactly by ``fmod(a, 2π)``:
from about ``1e16`` on the floor form's rounding alone could exceed ``2π``. Here ``π`` and
``2π`` are the doubles ``math.pi`` and ``2.0 * math.pi``.

:func:`wrap_angle` takes arrays of any shape (NumPy); :func:`wrap_angle_scalar` is the same
arithmetic for one float inside compiled (numba) kernels, equal to it bit for bit.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from .._validate import FloatArray

__all__ = ["wrap_angle", "wrap_angle_scalar"]

#: ``2π`` as the double ``2.0 * math.pi`` (exactly twice ``math.pi``).
_TWO_PI = 2.0 * math.pi

#: From this magnitude on an angle is reduced exactly by ``fmod(a, 2π)`` before the floor form.
_REDUCE_FIRST = 2.0**50


def wrap_angle(a: Any) -> FloatArray:
    """Angles ``a`` (any shape) wrapped to ``(−π, π]`` by the library's one convention (the
    floor form ``a − 2π⌊(a + π)/2π⌋`` with ``−π`` sent to ``+π``; module docstring).

    Returns a new float64 array of ``a``'s shape (0-d for a scalar)."""
    a = np.asarray(a, dtype=np.float64)
    big = np.abs(a) >= _REDUCE_FIRST
    if np.any(big):
        with np.errstate(invalid="ignore"):  # fmod(±inf) is NaN
            a = np.where(big, np.fmod(a, _TWO_PI), a)
    w = np.asarray(a - _TWO_PI * np.floor((a + math.pi) / _TWO_PI))
    np.add(w, _TWO_PI, out=w, where=w <= -math.pi)  # NaN compares false: stays NaN
    np.subtract(w, _TWO_PI, out=w, where=w > math.pi)
    return w


@njit(cache=True, nogil=True)
def wrap_angle_scalar(a: float) -> float:  # pragma: no cover - compiled
    """One angle wrapped to ``(−π, π]`` for compiled kernels: :func:`wrap_angle`'s arithmetic
    in the same order, bit for bit."""
    if abs(a) >= _REDUCE_FIRST:
        a = np.fmod(a, _TWO_PI)
    w = a - _TWO_PI * np.floor((a + math.pi) / _TWO_PI)
    if w <= -math.pi:
        w += _TWO_PI
    elif w > math.pi:
        w -= _TWO_PI
    return w
