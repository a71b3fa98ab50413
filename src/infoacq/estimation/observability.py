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
    "check_input_error_converges",
    "check_input_observable",
    "check_sensor_sees_input",
    "input_error_dynamics",
    "sensor_label",
    "unobservable_input_error",
]

#: Spectral radius of the error dynamics from which the unknown-input filter's covariance is
#: taken not to converge (an eigenvalue on the unit circle up to rounding, or outside it).
UNSTABLE_RADIUS = 1.0 - 1e-9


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


def input_error_dynamics(A: Any, G: Any, C: Any) -> FloatArray | None:
    """``Ã = (I − G (C G)⁻¹ C) A``: the unknown-input filter's error dynamics when the sensor
    has exactly as many measurements as the input has components (``p = n_d``), else None.

    With ``p = n_d`` and ``rank(C G) = n_d`` the gain of eq. ``M_k`` is ``M* = (C G)⁻¹``
    whatever ``R̃``, so ``C G M* = I``: the input estimate uses the whole innovation, the
    state update of eq. ``state_gain`` sees a zero innovation, and in eq. ``neat_update``
    ``C (I − G M C) = 0`` makes ``Ã = (I − K C)(I − G M C) A = (I − G M C) A`` for every
    ``K``. The error then evolves as ``e⁺ = Ã e`` plus noise whatever the covariances are,
    and ``ρ(Σ)`` converges only if every eigenvalue of ``Ã`` lies inside the unit circle.
    They are the invariant zeros of ``(A, G, C)`` and zeros (``tests/estimation``). A
    constant-velocity target whose acceleration is the input, seen in position only (or by
    range and bearing, ``C = T [I 0]``), has the zero ``−1``: its covariance grows without
    bound.

    Args:
        A: ``(n, n)`` target transition; G: ``(n, n_d)`` input matrix; C: ``(p, n)``
            observation matrix (at one robot and target state).
    """
    A = np.asarray(A, dtype=np.float64)
    G = np.asarray(G, dtype=np.float64)
    C = np.asarray(C, dtype=np.float64)
    n_d = G.shape[-1]
    if C.shape[-2] != n_d or n_d == 0:
        return None
    M = np.linalg.solve(C @ G, np.eye(n_d)) @ C  # (C G)⁻¹ C
    return np.asarray((np.eye(A.shape[-1]) - G @ M) @ A)


def check_input_error_converges(A: Any, G: Any, C: Any, sensor: Any = None) -> None:
    """Refuse a sensor with which the unknown-input filter's covariance cannot converge:
    ``p = n_d`` and an eigenvalue of :func:`input_error_dynamics` of modulus at least 1.

    With more measurements than inputs (``p > n_d``, e.g. the paper's sensor of the whole
    state) the test does not apply and nothing is refused.

    Raises:
        ModelError: naming the sensor, the eigenvalue and the filters that work with it.
    """
    C = np.asarray(C, dtype=np.float64)
    G = np.asarray(G, dtype=np.float64)
    A_t = input_error_dynamics(A, G, C)
    if A_t is None:
        return
    eig = np.linalg.eigvals(A_t)
    worst = eig[int(np.argmax(np.abs(eig)))]
    if abs(worst) >= UNSTABLE_RADIUS:
        who = "this sensor" if sensor is None else sensor_label(sensor)
        value = f"{worst.real:.3g}" if abs(worst.imag) < 1e-12 else f"{worst:.3g}"
        raise ModelError(
            f"the unknown-input filter's error cannot converge with {who}: its"
            f" {C.shape[-2]} measurements all go to the {G.shape[-1]} unknown inputs and its"
            f" error dynamics have the eigenvalue {value} (|λ| = {abs(worst):.3g} ≥ 1), so"
            " its covariance grows without bound; use the Kalman or IMM filter"
            ' (filter = "kalman" or "imm")'
        )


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
