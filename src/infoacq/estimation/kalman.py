"""Kalman-filter baseline that ignores the unknown input (treats ``d`` as zero).

This is the filter of the problem without unknown inputs (Atanasov et al. 2014). It is
optimal when ``d = 0`` and biased otherwise; it is provided for comparison.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validate import FloatArray
from ._checks import check_batch, check_innovation, check_operands, linalg_errors
from .uif import FilterStep, _predicted_covariance, _sym, _t


def _kalman_covariance(Sigma: Any, A: Any, C: Any, Q: Any, R: Any) -> FloatArray:
    """Unchecked :func:`kalman_covariance` (the planners' fast path)."""
    C = np.asarray(C, dtype=np.float64)
    P = _predicted_covariance(Sigma, A, Q)
    S = _sym(C @ P @ _t(C) + np.asarray(R, dtype=np.float64))
    CP = C @ P
    return _sym(P - _t(CP) @ np.linalg.solve(S, CP))


_OPERANDS = ("Sigma", "A", "C", "Q", "R")


def _checked_operands(where: str, values: tuple[Any, ...]) -> list[FloatArray]:
    """Validate ``(Sigma, A, C, Q, R)`` (see :mod:`._checks`) and, for a singular ``R``,
    ``C P Cᵀ + R ≻ 0``."""
    singular: set[str] = set()
    ops = check_operands(
        where, dict(zip(_OPERANDS, values, strict=True)), ("A", "C", "Sigma", "Q", "R"), singular
    )
    Sigma, A, C, Q, R = checked = [ops[name] for name in _OPERANDS]
    if "R" in singular:
        check_innovation(where, C, _predicted_covariance(Sigma, A, Q), R)
    return checked


def kalman_covariance(Sigma: Any, A: Any, C: Any, Q: Any, R: Any) -> FloatArray:
    """Riccati map ``Σ⁺ = (P⁻¹ + Cᵀ R⁻¹ C)⁻¹`` with ``P = A Σ Aᵀ + Q``, batched.

    Written in the equivalent covariance form ``Σ⁺ = P − P Cᵀ (C P Cᵀ + R)⁻¹ C P`` so that
    an ``R`` with huge entries (out of range) stays well conditioned, and an ``R`` that is
    singular (e.g. 0) is allowed while ``C P Cᵀ + R`` is positive definite.

    Args:
        Sigma: ``(..., n, n)`` symmetric PSD (``n`` is the size of ``A``).
        A, Q: ``(..., n, n)`` target matrices (``Q`` symmetric PSD).
        C, R: ``(..., p, n)`` observation matrix and ``(..., p, p)`` symmetric PSD noise.

    Raises:
        ModelError: for an argument that is not a real finite array of its shape, leading
            axes that do not broadcast, a ``Sigma``, ``Q`` or ``R`` that is not symmetric
            PSD, or a ``C P Cᵀ + R`` that is not positive definite.
    """
    ops = _checked_operands("kalman_covariance", (Sigma, A, C, Q, R))
    with linalg_errors("kalman_covariance"):
        return _kalman_covariance(*ops)


def _kalman_step(y_hat: Any, Sigma: Any, z: Any, A: Any, C: Any, Q: Any, R: Any) -> FilterStep:
    """Unchecked :func:`kalman_step` (the fast path for validated closed loops)."""
    A = np.asarray(A, dtype=np.float64)
    C = np.asarray(C, dtype=np.float64)
    R = np.asarray(R, dtype=np.float64)
    P = _predicted_covariance(Sigma, A, Q)
    S = _sym(C @ P @ _t(C) + R)
    K = _t(np.linalg.solve(S, C @ P))
    y_pred = (A @ np.asarray(y_hat, dtype=np.float64)[..., None])[..., 0]
    innov = np.asarray(z, dtype=np.float64) - (C @ y_pred[..., None])[..., 0]
    y_new = y_pred + (K @ innov[..., None])[..., 0]
    I_KC = np.eye(A.shape[-1]) - K @ C
    Sigma_next = _sym(I_KC @ P @ _t(I_KC) + K @ R @ _t(K))
    batch = y_new.shape[:-1]
    return FilterStep(y_new, Sigma_next, np.zeros((*batch, 0)), np.zeros((*batch, 0, 0)))


def kalman_step(y_hat: Any, Sigma: Any, z: Any, A: Any, C: Any, Q: Any, R: Any) -> FilterStep:
    """One Kalman step: ``ŷ⁺ = A ŷ + K (z − C A ŷ)``, ``K = P Cᵀ (C P Cᵀ + R)⁻¹``.

    The covariance uses the Joseph form ``(I − K C) P (I − K C)ᵀ + K R Kᵀ``. The unknown input
    is not estimated: ``input_estimate`` and ``input_covariance`` are empty, of shapes
    ``(..., 0)`` and ``(..., 0, 0)`` (this function does not know ``n_d``;
    :class:`~infoacq.estimation.filters.KalmanFilter` fills in zeros and NaN of size ``n_d``).
    ``y_hat`` is ``(..., n)`` and ``z`` is ``(..., p)``.

    Raises:
        ModelError: on invalid arguments, as :func:`kalman_covariance` (also ``y_hat``, ``z``).
    """
    where = "kalman_step"
    Sigma_, A_, C_, Q_, R_ = _checked_operands(where, (Sigma, A, C, Q, R))
    vec = check_operands(
        where, {"y_hat": y_hat, "z": z, "A": A_, "C": C_}, ("A", "C", "y_hat", "z")
    )
    check_batch(where, {"y_hat": vec["y_hat"], "z": vec["z"], "Sigma": Sigma_, "R": R_})
    with linalg_errors(where):
        return _kalman_step(vec["y_hat"], Sigma_, vec["z"], A_, C_, Q_, R_)
