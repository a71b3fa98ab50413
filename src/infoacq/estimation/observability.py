"""The rank condition of the unknown-input filter: ``rank(C G) = n_d``.

Without it no unbiased unknown-input filter exists (Gillijns & De Moor 2007). The public
checks refuse a sensor that cannot see the input before anything runs; the private rank test
of ``Fᵀ R̃⁻¹ F`` (``F = C G``) runs inside the covariance maps and names, on failure, the
actual cause (a non-finite input, a non-positive-definite ``R̃`` or the unobservable input).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validate import FloatArray
from ..errors import ModelError, UnobservableInputError
from ._checks import innovation_error
from ._kernels import RANK_TOL

__all__ = [
    "check_input_observable",
    "check_sensor_sees_input",
    "sensor_label",
    "unobservable_input_error",
]


def unobservable_input_error(p: int, n_d: int, sensor: str | None = None) -> UnobservableInputError:
    """The error raised when ``rank(C G) < n_d`` (no unbiased filter exists).

    Args:
        p: the sensor's number of measurements.
        n_d: the unknown input's dimension.
        sensor: the sensor, in words (:func:`sensor_label`), if known.
    """
    who = f"{sensor}, which has" if sensor else "a sensor with"
    return UnobservableInputError(
        f"the unknown input is not observable: rank(C G) < n_d = {n_d} for {who} {p}"
        " measurement(s), so no unbiased unknown-input filter exists (Gillijns & De Moor"
        ' 2007); use filter = "kalman" or "imm" (no rank condition), or measure more of the'
        " state (C G must have full column rank) or reduce G"
    )


def sensor_label(sensor: Any) -> str:
    """``sensor type 'bearing' (BearingSensor)``: a sensor's registered type name and class."""
    from ..models.registry import SENSORS

    cls = type(sensor)
    names = [name for name, registered in SENSORS.items() if registered is cls]
    return f"sensor type {names[0]!r} ({cls.__name__})" if names else f"sensor {cls.__name__}"


def check_input_observable(C: Any, G: Any, sensor: Any = None) -> None:
    """Refuse a sensor that cannot see the unknown input: ``rank(C G) < n_d``.

    Args:
        C: ``(n_z, n_y)`` observation matrix (at one robot and target state).
        G: ``(n_y, n_d)`` unknown-input matrix.
        sensor: the sensor model, named in the message if given.

    Raises:
        ModelError: :func:`unobservable_input_error` when ``C G`` lacks full column rank.
    """
    C = np.asarray(C, dtype=np.float64)
    G = np.asarray(G, dtype=np.float64)
    n_d = G.shape[-1]
    if n_d > C.shape[-2] or np.linalg.matrix_rank(C @ G) < n_d:
        label = None if sensor is None else sensor_label(sensor)
        raise unobservable_input_error(C.shape[-2], n_d, label)


def check_sensor_sees_input(sensor: Any, G: Any) -> None:
    """Refuse, before anything runs, a sensor with fewer measurements than the unknown input
    has components (``n_z < n_d``: ``rank(C G) = n_d`` is impossible at every state; e.g. a
    bearing-only sensor, ``n_z = 1``, and ``n_d = 2``).

    Raises:
        ModelError: naming the sensor type and the filters that work with it.
    """
    n_d = int(np.asarray(G).shape[-1])
    n_z = int(sensor.n_z)
    if n_z < n_d:
        raise unobservable_input_error(n_z, n_d, sensor_label(sensor))


def _diagnose_input_information(p: int, n_d: int, inputs: dict[str, Any] | None) -> ModelError:
    """Why ``Fᵀ R̃⁻¹ F`` failed the rank test; runs only on the failure path.

    Non-finite inputs and a non-positive-definite ``R̃`` (from a ``Σ``, ``Q`` or ``R`` that is
    not positive (semi-)definite) also make the test fail; they are named here instead of
    being reported as an unobservable input.
    """
    if inputs is None:
        return unobservable_input_error(p, n_d)
    for name, value in inputs.items():
        if not np.all(np.isfinite(np.asarray(value, dtype=np.float64))):
            return ModelError(
                f"{name} contains NaN or infinite entries; the covariance maps need finite"
                " Sigma, A, G, C, Q and R"
            )
    F = np.asarray(inputs["C"], dtype=np.float64) @ np.asarray(inputs["G"], dtype=np.float64)
    sv = np.linalg.svd(F, compute_uv=False)
    if np.all(sv[..., -1] > RANK_TOL * sv[..., 0]):
        return innovation_error("uif_covariance")
    return unobservable_input_error(p, n_d)


def _check_input_information(
    S: FloatArray,
    p: int,
    inputs: dict[str, Any] | None = None,
    prior: FloatArray | None = None,
) -> None:
    """Refuse a singular ``Fᵀ R̃⁻¹ F`` (i.e. ``rank(C G) < n_d``).

    ``inputs`` (name → array: Sigma, A, G, C, Q, R) lets the error name a non-finite input
    or a non-positive-definite innovation covariance; it is inspected only on failure, so the
    check adds nothing to the cost of a successful call. ``prior`` (the information form's
    ``Gᵀ P⁻¹ G``, of which ``S`` is a difference) also refuses an ``S`` that is rounding noise
    of that difference: ``max diag S ≤ 1e-10 · max diag prior`` (e.g. ``C = 0``).
    """
    n_d = S.shape[-1]
    if n_d == 0:
        raise ModelError(
            "G has no columns (n_d = 0): there is no unknown input to estimate; use the"
            " Kalman filter (kalman_covariance, KalmanMap, KalmanFilter) for such a target"
        )
    if n_d > p:
        raise unobservable_input_error(p, n_d)
    diag = np.diagonal(S, axis1=-2, axis2=-1)
    scale = np.max(diag, axis=-1)
    # Smallest eigenvalue relative to the largest diagonal entry: scale-invariant rank test.
    lam = np.linalg.eigvalsh(S)[..., 0] if n_d > 1 else diag[..., 0]
    if np.any(~np.isfinite(lam)) or np.any(lam <= RANK_TOL * scale):
        raise _diagnose_input_information(p, n_d, inputs)
    if prior is not None:
        prior_scale = np.max(np.diagonal(prior, axis1=-2, axis2=-1), axis=-1)
        if np.any(scale <= RANK_TOL * prior_scale):
            raise _diagnose_input_information(p, n_d, inputs)
