"""Angle wrapping: the one convention of infoacq, angles in ``(−π, π]``.

Every angle the library produces or compares is wrapped here: robot headings (the
:class:`~infoacq.models.SE2Robot` step kernel and start states, the turns of
:class:`~infoacq.models.PointingMoves`), bearings and the innovations of bearings (the planar
sensors, the field-of-view test of :class:`~infoacq.models.sensor_view.View`), the longitude
differences of :func:`~infoacq.models.recorded.project_wgs84` and the headings and turns of the
Stone Soup interop (:mod:`infoacq.interop.stonesoup`). The convention is

    ``r = fmod(a, 2π)`` (in ``(−2π, 2π)``, the sign of ``a``), then ``r − 2π`` if ``r > π``
    and ``r + 2π`` if ``r ≤ −π``,

where ``π`` and ``2π`` are the doubles ``math.pi`` and ``2.0 * math.pi``. Every step is exact
in floating point: ``fmod`` is exact for all finite inputs (IEEE 754), and the one shift
subtracts two doubles within a factor two of each other (``π ≤ |r| < 2π``), exact by
Sterbenz's lemma. So for every finite ``a`` the result is exactly ``a − 2πk`` for the integer
``k`` that puts it in ``(−π, π]``: no value on either side of the interval, however near ``±π``
or however large ``a`` (up to ``1.8e308``), and no rounding error. Hence ``wrap(π) = wrap(−π)
= π``, ``wrap(2π) = 0``, ``wrap(−2π) = −0.0`` and ``wrap(−0.0) = −0.0`` (``fmod`` keeps the
sign of ``a``); NaN stays NaN and ±inf becomes NaN.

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


def wrap_angle(a: Any) -> FloatArray:
    """Angles ``a`` (any shape) wrapped to ``(−π, π]`` by the library's one convention:
    ``fmod(a, 2π)`` shifted once by ``2π`` into the interval, exactly ``a − 2πk`` (module
    docstring).

    Returns a new float64 array of ``a``'s shape (0-d for a scalar)."""
    a = np.asarray(a, dtype=np.float64)
    with np.errstate(invalid="ignore"):  # fmod(±inf) is NaN
        r = np.asarray(np.fmod(a, _TWO_PI))
    np.subtract(r, _TWO_PI, out=r, where=r > math.pi)  # NaN compares false: stays NaN
    np.add(r, _TWO_PI, out=r, where=r <= -math.pi)
    return r


@njit(cache=True, nogil=True)
def wrap_angle_scalar(a: float) -> float:  # pragma: no cover - compiled
    """One angle wrapped to ``(−π, π]`` for compiled kernels: :func:`wrap_angle`'s arithmetic
    (exact, so equal to it bit for bit)."""
    r = np.fmod(a, _TWO_PI)
    if r > math.pi:
        r -= _TWO_PI
    elif r <= -math.pi:
        r += _TWO_PI
    return r
