"""Kalman-filter baseline that ignores the unknown input (treats ``d`` as zero).

This is the filter of the problem without unknown inputs (Atanasov et al. 2014). It is
optimal when ``d = 0`` and biased otherwise; it is provided for comparison.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

from .._parallel import halves
from .._validate import FloatArray
from ._checks import check_batch, check_innovation, check_operands, linalg_errors
from ._cholesky import cholesky_in_place, log_det_of_factor
from .uif import FilterStep, _predicted_covariance, _sym, _t


def _kalman_covariance(Sigma: Any, A: Any, C: Any, Q: Any, R: Any) -> FloatArray:
    """Unchecked :func:`kalman_covariance` (the planners' fast path)."""
    C = np.asarray(C, dtype=np.float64)
    P = _predicted_covariance(Sigma, A, Q)
    S = _sym(C @ P @ _t(C) + np.asarray(R, dtype=np.float64))
    CP = C @ P
    return _sym(P - _t(CP) @ np.linalg.solve(S, CP))


def _make_riccati_kernel(n_fixed: int, p_fixed: int) -> Any:
    """The body of the planners' compiled Riccati kernel for state size ``n_fixed`` and
    measurement size ``p_fixed``, baked in as closure constants so that numba compiles
    loops of known trip count (unrolled for small sizes).

    The kernel computes ``out[b] = P − (C P)ᵀ (C P Cᵀ + R)⁻¹ (C P)``, ``P = A Σ_b Aᵀ + Q``,
    for batch entries ``lo..hi-1`` of ``Sigma``, ``C``, ``R`` (``(B, n, n)``; ``(B, p, n)``,
    or ``(1, p, n)`` for one ``C`` shared by the batch; ``(B, p, p)``; ``A``, ``Q``:
    ``(n, n)``). The innovation covariance is factored by Cholesky (``S = L Lᵀ``) and
    ``W = L⁻¹ C P`` gives ``Σ⁺ = P − Wᵀ W``, symmetric by construction. It returns the first
    entry whose ``S`` is not positive definite, or ``-1``.
    """
    n, p = n_fixed, p_fixed

    def kernel(
        Sigma: Any, A: Any, C: Any, Q: Any, R: Any, out: Any, logdet: Any, lo: int, hi: int
    ) -> int:  # pragma: no cover - compiled
        D = np.empty((n, n))
        AS = np.empty((n, n))
        P = np.empty((n, n))
        CP = np.empty((p, n))
        S = np.empty((p, p))
        shared_c = C.shape[0] == 1
        for b in range(lo, hi):
            c = 0 if shared_c else b
            for i in range(n):
                for j in range(n):
                    acc = 0.0
                    for t in range(n):
                        acc += A[i, t] * Sigma[b, t, j]
                    AS[i, j] = acc
            for i in range(n):
                for j in range(i + 1):
                    acc = Q[i, j]
                    for t in range(n):
                        acc += AS[i, t] * A[j, t]
                    P[i, j] = acc
                    P[j, i] = acc
            for i in range(p):
                for j in range(n):
                    acc = 0.0
                    for t in range(n):
                        acc += C[c, i, t] * P[t, j]
                    CP[i, j] = acc
            for i in range(p):
                for j in range(i + 1):
                    acc = 0.5 * (R[b, i, j] + R[b, j, i])
                    for t in range(n):
                        acc += CP[i, t] * C[c, j, t]
                    S[i, j] = acc
            if not cholesky_in_place(S, p):  # S = L Lᵀ in the lower triangle
                return b
            for col in range(n):  # W = L⁻¹ C P in place of C P (forward substitution)
                for i in range(p):
                    acc = CP[i, col]
                    for t in range(i):
                        acc -= S[i, t] * CP[t, col]
                    CP[i, col] = acc / S[i, i]
            for i in range(n):
                for j in range(i + 1):
                    acc = P[i, j]
                    for t in range(p):
                        acc -= CP[t, i] * CP[t, j]
                    out[b, i, j] = acc
                    out[b, j, i] = acc
                    D[i, j] = acc
            # log det Σ⁺ by Cholesky, as planning._scan.log_det_spd computes it
            logdet[b] = log_det_of_factor(D, n) if cholesky_in_place(D, n) else np.inf
        return -1

    return kernel


_RICCATI_KERNELS: dict[tuple[int, int], Any] = {}


def _riccati_kernel(n: int, p: int) -> Any:
    """The compiled kernel of :func:`_make_riccati_kernel` for sizes ``(n, p)`` (compiled, or
    loaded from numba's on-disk cache, on first use)."""
    kernel = _RICCATI_KERNELS.get((n, p))
    if kernel is None:
        kernel = njit(cache=True, nogil=True)(_make_riccati_kernel(n, p))
        _RICCATI_KERNELS[(n, p)] = kernel
    return kernel


def riccati_planning_step(
    Sigma: Any, A: Any, C: Any, Q: Any, R: Any
) -> tuple[FloatArray, FloatArray | None]:
    """``(Σ⁺, log det Σ⁺)`` of the planners' Riccati map, batched; the log det is None where
    the NumPy reference runs (the planner then computes it itself).

    A search over sampled target trajectories (a block axis of more than one covariance per
    node, ``Sigma`` of shape ``(L, B, n, n)`` with ``B > 1``, ``docs/expected-information.md``)
    runs the compiled kernel (:func:`_make_riccati_kernel`, two halves of a large batch on
    two threads, :func:`~infoacq._parallel.halves`); every other batch the NumPy reference
    :func:`_kalman_covariance`, with which single-path plans have always been computed (so
    their results stay bit for bit). The two agree to round-off (tested).

    Raises:
        numpy.linalg.LinAlgError: if an innovation covariance is not positive definite.
    """
    S = np.asarray(Sigma, dtype=np.float64)
    if S.ndim < 4 or S.shape[-3] < 2:
        return _kalman_covariance(S, A, C, Q, R), None
    n = S.shape[-1]
    C_ = np.asarray(C, dtype=np.float64)
    R_ = np.asarray(R, dtype=np.float64)
    batch = np.broadcast_shapes(S.shape[:-2], C_.shape[:-2], R_.shape[:-2])
    p = C_.shape[-2]
    flat = int(np.prod(batch))
    out = np.empty((flat, n, n))
    logdet = np.empty(flat)
    kernel = _riccati_kernel(n, p)
    operands = (
        np.ascontiguousarray(np.broadcast_to(S, (*batch, n, n)).reshape(flat, n, n)),
        np.ascontiguousarray(A, dtype=np.float64),
        np.ascontiguousarray(
            C_.reshape(1, p, n)
            if C_.ndim == 2
            else np.broadcast_to(C_, (*batch, p, n)).reshape(flat, p, n)
        ),
        np.ascontiguousarray(Q, dtype=np.float64),
        np.ascontiguousarray(np.broadcast_to(R_, (*batch, p, p)).reshape(flat, p, p)),
        out,
        logdet,
    )
    failed = [b for b in halves(lambda lo, hi: kernel(*operands, lo, hi), flat) if b >= 0]
    if failed:
        status = min(failed)
        raise np.linalg.LinAlgError(
            f"innovation covariance C P Cᵀ + R not positive definite at batch entry {status}"
        )
    return out.reshape(*batch, n, n), logdet.reshape(batch)


def riccati_map_outputs(
    Sigma: Any, A: Any, C: Any, Q: Any, R: Any, n_d: int
) -> tuple[FloatArray, FloatArray, FloatArray | None]:
    """``(Σ⁺, NaN input covariances, log det Σ⁺ or None)``: what the covariance maps of the
    filters that ignore ``d`` (Kalman, IMM) give planners (:func:`riccati_planning_step`)."""
    Sigma_next, logdet = riccati_planning_step(Sigma, A, C, Q, R)
    return Sigma_next, np.full((*Sigma_next.shape[:-2], n_d, n_d), np.nan), logdet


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
