"""Kalman-filter baseline that ignores the unknown input (treats ``d`` as zero).

This is the filter of the problem without unknown inputs (Atanasov et al. 2014). It is
optimal when ``d = 0`` and biased otherwise; it is provided for comparison.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validate import FloatArray
from .uif import FilterStep, _sym, _t, predicted_covariance


def kalman_covariance(Sigma: Any, A: Any, C: Any, Q: Any, R: Any) -> FloatArray:
    """Riccati map ``Σ⁺ = (P⁻¹ + Cᵀ R⁻¹ C)⁻¹`` with ``P = A Σ Aᵀ + Q``, batched.

    Written in the equivalent covariance form ``Σ⁺ = P − P Cᵀ (C P Cᵀ + R)⁻¹ C P`` so that
    an ``R`` with huge entries (out of range) stays well conditioned.
    """
    C = np.asarray(C, dtype=np.float64)
    P = predicted_covariance(Sigma, A, Q)
    S = _sym(C @ P @ _t(C) + np.asarray(R, dtype=np.float64))
    CP = C @ P
    return _sym(P - _t(CP) @ np.linalg.solve(S, CP))


def kalman_step(y_hat: Any, Sigma: Any, z: Any, A: Any, C: Any, Q: Any, R: Any) -> FilterStep:
    """One Kalman step: ``ŷ⁺ = A ŷ + K (z − C A ŷ)``, ``K = P Cᵀ (C P Cᵀ + R)⁻¹``.

    The covariance uses the Joseph form ``(I − K C) P (I − K C)ᵀ + K R Kᵀ``. The unknown input
    is not estimated: ``input_estimate`` and ``input_covariance`` are empty, of shapes
    ``(..., 0)`` and ``(..., 0, 0)`` (this function does not know ``n_d``;
    :class:`~infoacq.estimation.filters.KalmanFilter` fills in zeros and NaN of size ``n_d``).
    """
    A = np.asarray(A, dtype=np.float64)
    C = np.asarray(C, dtype=np.float64)
    R = np.asarray(R, dtype=np.float64)
    P = predicted_covariance(Sigma, A, Q)
    S = _sym(C @ P @ _t(C) + R)
    K = _t(np.linalg.solve(S, C @ P))
    y_pred = (A @ np.asarray(y_hat, dtype=np.float64)[..., None])[..., 0]
    innov = np.asarray(z, dtype=np.float64) - (C @ y_pred[..., None])[..., 0]
    y_new = y_pred + (K @ innov[..., None])[..., 0]
    I_KC = np.eye(A.shape[-1]) - K @ C
    Sigma_next = _sym(I_KC @ P @ _t(I_KC) + K @ R @ _t(K))
    batch = y_new.shape[:-1]
    return FilterStep(y_new, Sigma_next, np.zeros((*batch, 0)), np.zeros((*batch, 0, 0)))
