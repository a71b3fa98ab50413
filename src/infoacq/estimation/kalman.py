"""Kalman-filter baseline that ignores the unknown input (treats ``d`` as zero).

This is the filter of the problem without unknown inputs (Atanasov et al. 2014). It is
optimal when ``d = 0`` and biased otherwise; it is provided for comparison. The module has
its Riccati map (the NumPy reference and the compiled kernel of sampled plans), its step,
:class:`KalmanMap`, :class:`KalmanFilter` and the registry entry :data:`SPEC`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar, NamedTuple

import numpy as np
from numba import njit

from .._parallel import halves
from .._validate import FloatArray
from ..models.target import LinearTarget
from ._checks import check_batch, check_innovation, check_operands, linalg_errors
from ._cholesky import cholesky_in_place, log_det_of_factor
from ._linalg import _predicted_covariance, _sym, _t
from ._specialise import own_cache_entry
from .base import CovarianceMap, FilterBase, FilterSpec, FilterStep, _check_k, _check_target

__all__ = [
    "SPEC",
    "KalmanFilter",
    "KalmanMap",
    "ScaledNoise",
    "kalman_covariance",
    "kalman_step",
    "riccati_map_outputs",
    "riccati_planning_step",
    "riccati_successor_outputs",
    "riccati_successors",
]


def _kalman_covariance(Sigma: Any, A: Any, C: Any, Q: Any, R: Any) -> FloatArray:
    """Unchecked :func:`kalman_covariance` (the planners' fast path)."""
    C = np.asarray(C, dtype=np.float64)
    P = _predicted_covariance(Sigma, A, Q)
    CP = C @ P
    S = _sym(CP @ _t(C) + np.asarray(R, dtype=np.float64))
    return _sym(P - _t(CP) @ np.linalg.solve(S, CP))


def _kalman_successor_covariances(
    Sigma: FloatArray, m: int, A: Any, C: FloatArray, Q: Any, R: Any
) -> FloatArray:
    """:func:`_kalman_covariance` of ``Sigma`` ``(L, B, n, n)`` repeated ``m`` times along
    its first axis, with one ``C`` ``(p, n)`` for all and ``R`` ``(L m, B, p, p)``, bit for
    bit, without the repeat: ``P``, ``C P`` and ``C P Cᵀ`` are computed once per parent
    (NumPy's batched products compute every matrix of a batch alone, so a parent's products
    are the same numbers whether it is repeated or not) and used for its ``m`` successors
    (an ``(L, m, ...)`` batch) in the sum, the solve and the update."""
    L, B, n = Sigma.shape[0], Sigma.shape[1], Sigma.shape[-1]
    p = C.shape[-2]
    P = _predicted_covariance(Sigma, A, Q)[:, None]  # (L, 1, B, n, n)
    CP = C @ P
    # (one R for all, e.g. a linear sensor's constant noise, is broadcast to every successor)
    noise = np.broadcast_to(np.asarray(R, dtype=np.float64), (L * m, B, p, p))
    noise = noise.reshape(L, m, B, p, p)
    S = _sym(CP @ _t(C) + noise)
    CP_each = np.repeat(CP, m, axis=1)  # the solve runs faster on copies than broadcast
    out = _sym(P - _t(CP_each) @ np.linalg.solve(S, CP_each))
    return out.reshape(L * m, B, n, n)


class ScaledNoise(NamedTuple):
    """Noise covariances given as variances times one matrix: ``R = variance · shape``.

    What a sensor with :class:`~infoacq.models.sensor_protocol.ScalarNoise` gives the
    planners' kernel instead of every ``R`` (the same floating-point products, so the same
    results bit for bit, without forming the ``(..., p, p)`` array).

    Attributes:
        variance: ``(...)`` variances ``r``.
        shape: ``(p, p)`` symmetric ``R₀``.
    """

    variance: FloatArray
    shape: FloatArray

    def dense(self) -> FloatArray:
        """``R = r[..., None, None] · R₀`` as an array ``(..., p, p)``."""
        return np.asarray(self.variance)[..., None, None] * np.asarray(self.shape)


def _make_successor_kernel(n_fixed: int, p_fixed: int) -> Any:
    """The body of the planners' compiled Riccati kernel for state size ``n_fixed`` and
    measurement size ``p_fixed``, baked in as closure constants so that numba compiles
    loops of known trip count (unrolled for small sizes).

    For parents ``lo..hi-1`` of ``Sigma`` (``(L, B, n, n)``: ``B`` covariance blocks per
    node) and each of their ``m`` successors ``j``, it computes, for every block ``q``,
    ``out[b] = P − (C P)ᵀ (C P Cᵀ + R)⁻¹ (C P)`` with ``P = A Σ_{l,q} Aᵀ + Q`` and
    ``b = (l m + j) B + q`` (successor-major, then block), and ``logdet[b] = log det out[b]``
    by Cholesky (``+inf`` if not positive definite). ``P`` is computed once per parent block
    and, with one ``C`` for all (``C`` of shape ``(1, p, n)``), so is ``C P``; otherwise ``C``
    is ``(L m B, p, n)``. ``R`` is ``(L m B, p, p)``, or empty ``(0, p, p)`` with the noise
    ``variance[b] · R0`` (:class:`ScaledNoise`). The innovation covariance is factored by
    Cholesky (``S = L Lᵀ``) and ``W = L⁻¹ C P`` gives ``Σ⁺ = P − Wᵀ W``, symmetric by
    construction. Every entry's arithmetic does not depend on ``m``, on the sharing or on
    the form of ``R`` (``0.5 (R_ij + R_ji)`` of a symmetric ``r R₀`` is ``r R₀_ij``
    exactly). It returns the first entry ``b`` whose ``S`` is not positive definite, or
    ``-1``.
    """
    n, p = n_fixed, p_fixed

    def kernel(
        Sigma: Any,
        m: int,
        A: Any,
        C: Any,
        Q: Any,
        R: Any,
        variance: Any,
        R0: Any,
        out: Any,
        logdet: Any,
        lo: int,
        hi: int,
    ) -> int:  # pragma: no cover - compiled
        D = np.empty((n, n))
        AS = np.empty((n, n))
        P = np.empty((n, n))
        CP = np.empty((p, n))
        W = np.empty((p, n))
        S = np.empty((p, p))
        B = Sigma.shape[1]
        shared_c = C.shape[0] == 1
        scaled = R.shape[0] == 0
        for parent in range(lo, hi):
            for q in range(B):
                for i in range(n):
                    for j in range(n):
                        acc = 0.0
                        for t in range(n):
                            acc += A[i, t] * Sigma[parent, q, t, j]
                        AS[i, j] = acc
                for i in range(n):
                    for j in range(i + 1):
                        acc = Q[i, j]
                        for t in range(n):
                            acc += AS[i, t] * A[j, t]
                        P[i, j] = acc
                        P[j, i] = acc
                for u in range(m):
                    b = (parent * m + u) * B + q
                    c = 0 if shared_c else b
                    if u == 0 or not shared_c:
                        for i in range(p):
                            for j in range(n):
                                acc = 0.0
                                for t in range(n):
                                    acc += C[c, i, t] * P[t, j]
                                CP[i, j] = acc
                    for i in range(p):
                        for j in range(i + 1):
                            if scaled:
                                acc = variance[b] * R0[i, j]
                            else:
                                acc = 0.5 * (R[b, i, j] + R[b, j, i])
                            for t in range(n):
                                acc += CP[i, t] * C[c, j, t]
                            S[i, j] = acc
                    if not cholesky_in_place(S, p):  # S = L Lᵀ in the lower triangle
                        return b
                    for col in range(n):  # W = L⁻¹ C P (forward substitution)
                        for i in range(p):
                            acc = CP[i, col]
                            for t in range(i):
                                acc -= S[i, t] * W[t, col]
                            W[i, col] = acc / S[i, i]
                    for i in range(n):
                        for j in range(i + 1):
                            acc = P[i, j]
                            for t in range(p):
                                acc -= W[t, i] * W[t, j]
                            out[b, i, j] = acc
                            out[b, j, i] = acc
                            D[i, j] = acc
                    # log det Σ⁺ by Cholesky, as planning._scan.log_det_spd computes it
                    logdet[b] = log_det_of_factor(D, n) if cholesky_in_place(D, n) else np.inf
        return -1

    return kernel


_SUCCESSOR_KERNELS: dict[tuple[int, int], Any] = {}


def _successor_kernel(n: int, p: int) -> Any:
    """The compiled kernel of :func:`_make_successor_kernel` for sizes ``(n, p)`` (compiled,
    or loaded from numba's on-disk cache, on first use)."""
    kernel = _SUCCESSOR_KERNELS.get((n, p))
    if kernel is None:
        # Each size under its own name in numba's cache (see own_cache_entry).
        body = own_cache_entry(_make_successor_kernel(n, p), (n, p))
        kernel = njit(cache=True, nogil=True)(body)
        _SUCCESSOR_KERNELS[(n, p)] = kernel
    return kernel


def _run_successor_kernel(
    parents: FloatArray, m: int, A: Any, C: FloatArray, Q: Any, R: FloatArray | ScaledNoise
) -> tuple[FloatArray, FloatArray]:
    """Run the kernel on parents ``(L, B, n, n)`` with ``C`` of shape ``(p, n)`` or
    ``(L m, B, p, n)`` and ``R`` of shape ``(L m, B, p, p)`` (or its :class:`ScaledNoise`);
    returns ``(Σ⁺ (L m B, n, n), log det (L m B,))``, parents split over two threads."""
    L, B, n = parents.shape[0], parents.shape[1], parents.shape[-1]
    p = C.shape[-2]
    flat = L * m * B
    if isinstance(R, ScaledNoise):
        dense_R = np.empty((0, p, p))
        variance = R.variance
        if not (
            isinstance(variance, np.ndarray)
            and variance.shape == (L * m, B)
            and variance.dtype == np.float64
            and variance.flags.c_contiguous
        ):
            variance = np.ascontiguousarray(np.broadcast_to(variance, (L * m, B)), np.float64)
        variance = variance.reshape(flat)
        R0 = np.ascontiguousarray(R.shape, dtype=np.float64)
    else:
        dense_R = np.ascontiguousarray(np.broadcast_to(R, (L * m, B, p, p)).reshape(flat, p, p))
        variance = np.empty(0)
        R0 = np.empty((p, p))
    out = np.empty((flat, n, n))
    logdet = np.empty(flat)
    kernel = _successor_kernel(n, p)
    operands = (
        np.ascontiguousarray(parents, dtype=np.float64),
        m,
        np.ascontiguousarray(A, dtype=np.float64),
        np.ascontiguousarray(
            C.reshape(1, p, n)
            if C.ndim == 2
            else np.broadcast_to(C, (L * m, B, p, n)).reshape(flat, p, n)
        ),
        np.ascontiguousarray(Q, dtype=np.float64),
        dense_R,
        variance,
        R0,
        out,
        logdet,
    )
    failed = [b for b in halves(lambda lo, hi: kernel(*operands, lo, hi), L, work=flat) if b >= 0]
    if failed:
        status = min(failed)
        raise np.linalg.LinAlgError(
            f"innovation covariance C P Cᵀ + R not positive definite at batch entry {status}"
        )
    return out, logdet


def riccati_planning_step(
    Sigma: Any, A: Any, C: Any, Q: Any, R: Any
) -> tuple[FloatArray, FloatArray | None]:
    """``(Σ⁺, log det Σ⁺)`` of the planners' Riccati map, batched; the log det is None where
    the NumPy reference runs (the planner then computes it itself).

    A batch with a block axis of more than one covariance per node (sampled target
    trajectories, ``Sigma`` of shape ``(L, B, n, n)`` with ``B > 1``,
    ``docs/research/expected-information.md``) runs the compiled kernel
    (:func:`_make_successor_kernel`, two halves of a large batch on two threads,
    :func:`~infoacq._parallel.halves`); every other batch the NumPy reference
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
    parents = np.broadcast_to(S, (*batch, n, n)).reshape(flat, 1, n, n)
    C_flat = C_ if C_.ndim == 2 else np.broadcast_to(C_, (*batch, p, n)).reshape(flat, 1, p, n)
    R_flat = np.broadcast_to(R_, (*batch, p, p)).reshape(flat, 1, p, p)
    out, logdet = _run_successor_kernel(parents, 1, A, C_flat, Q, R_flat)
    return out.reshape(*batch, n, n), logdet.reshape(batch)


def riccati_successors(
    Sigma: Any, m: int, A: Any, C: Any, Q: Any, R: Any, *, compiled: bool = False
) -> tuple[FloatArray, FloatArray | None]:
    """``(Σ⁺, log det Σ⁺ or None)`` of the ``m`` successors of every node: the Riccati map
    of :func:`riccati_planning_step` applied to ``Sigma`` repeated ``m`` times along its
    first axis, with the same results bit for bit, without the repeat.

    With more than one block per node (``B > 1``), or with ``compiled``, the compiled
    kernel runs once per parent block for the prediction ``P = A Σ Aᵀ + Q`` (and ``C P``
    for a shared ``C``), then per successor; otherwise the NumPy reference runs on the
    repeated parents (one-path plans have always been computed so: their results stay bit
    for bit; the two agree to round-off).

    Args:
        Sigma: ``(L, B, n, n)`` parent covariances.
        m: successors per parent; successor ``j`` of parent ``l`` is row ``l m + j``.
        A, Q: ``(n, n)`` target matrices.
        C: ``(p, n)``, or ``(L m, B, p, n)`` per successor and block.
        R: ``(L m, B, p, p)`` per successor and block, or a :class:`ScaledNoise` with
            variances ``(L m, B)``.

        compiled: run the compiled kernel for ``B = 1`` too (several-target plans, whose
            targets' blocks are mapped one target at a time).

    Returns:
        ``Σ⁺`` of shape ``(L m, B, n, n)`` and ``log det Σ⁺`` ``(L m, B)`` (None when the
        NumPy reference runs).

    Raises:
        numpy.linalg.LinAlgError: if an innovation covariance is not positive definite.
    """
    S = np.asarray(Sigma, dtype=np.float64)
    L, B, n = S.shape[0], S.shape[1], S.shape[-1]
    C_ = np.asarray(C, dtype=np.float64)
    if B < 2 and not compiled:
        dense = R.dense() if isinstance(R, ScaledNoise) else R
        if C_.ndim == 2:
            return _kalman_successor_covariances(S, m, A, C_, Q, dense), None
        return _kalman_covariance(np.repeat(S, m, axis=0), A, C_, Q, dense), None
    noise = R if isinstance(R, ScaledNoise) else np.asarray(R, dtype=np.float64)
    out, logdet = _run_successor_kernel(S, m, A, C_, Q, noise)
    return out.reshape(L * m, B, n, n), logdet.reshape(L * m, B)


def riccati_map_outputs(
    Sigma: Any, A: Any, C: Any, Q: Any, R: Any, n_d: int
) -> tuple[FloatArray, FloatArray]:
    """``(Σ⁺, NaN input covariances)``: what the covariance maps of the filters that ignore
    ``d`` (Kalman, IMM) give planners (:func:`riccati_planning_step`)."""
    Sigma_next = riccati_planning_step(Sigma, A, C, Q, R)[0]
    return Sigma_next, np.full((*Sigma_next.shape[:-2], n_d, n_d), np.nan)


def riccati_successor_outputs(
    Sigma: Any, m: int, A: Any, C: Any, Q: Any, R: Any, n_d: int, *, compiled: bool = False
) -> tuple[FloatArray, FloatArray, FloatArray | None]:
    """``(Σ⁺, NaN input covariances, log det Σ⁺ or None)`` of every node's ``m`` successors
    (:func:`riccati_successors`): the maps' ``successors_with_log_det``."""
    Sigma_next, logdet = riccati_successors(Sigma, m, A, C, Q, R, compiled=compiled)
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
    :class:`KalmanFilter` fills in zeros and NaN of size ``n_d``).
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


@dataclass(frozen=True)
class KalmanMap(CovarianceMap):
    """The Riccati map of the Kalman baseline; ``ρᵈ`` is NaN (the input is not estimated)."""

    target: LinearTarget

    #: The Kalman baseline ignores ``d``: ``ρᵈ`` is NaN.
    estimates_input: ClassVar[bool] = False
    #: The Riccati map is monotone and concave in ``Σ`` and in ``CᵀR⁻¹C``.
    certifiable: ClassVar[bool] = True
    #: The Kalman filter runs whatever ``C G`` is.
    needs_observable_input: ClassVar[bool] = False
    #: One compiled pass per parent (:func:`riccati_successors`).
    fused_successors: ClassVar[bool] = True

    def __post_init__(self) -> None:
        _check_target(self.target)

    def __call__(self, Sigma: Any, C: Any, R: Any, k: int = 0) -> tuple[FloatArray, FloatArray]:
        """``(Σ⁺, NaN)`` for validated data (the planners' fast path, :mod:`~.base`)."""
        A, _, Q = self.target.matrices(k)
        return riccati_map_outputs(Sigma, A, C, Q, R, self.target.n_d)

    def successors_with_log_det(
        self, Sigma: Any, m: int, C: Any, R: Any, k: int = 0, *, compiled: bool = False
    ) -> tuple[FloatArray, FloatArray, FloatArray | None]:
        """``(Σ⁺, NaN, log det Σ⁺ or None)`` of the ``m`` successors of every node
        ``Sigma[l]`` (row ``l m + j``), as the map of ``Sigma`` repeated ``m`` times: for
        sampled plans (or with ``compiled``) one compiled pass shares each parent's
        prediction and gives the node cost too (:func:`riccati_successors`; ``R``
        may be a :class:`ScaledNoise`)."""
        A, _, Q = self.target.matrices(k)
        return riccati_successor_outputs(Sigma, m, A, C, Q, R, self.target.n_d, compiled=compiled)

    def checked(self, Sigma: Any, C: Any, R: Any, k: int = 0) -> tuple[FloatArray, FloatArray]:
        """``(Σ⁺, NaN)`` after validating the arguments as :func:`kalman_covariance` does.

        Raises:
            ModelError: one line naming the argument (``Sigma``, ``C``, ``R`` or ``k``).
        """
        where = "KalmanMap"
        A, _, Q = self.target.matrices(_check_k(k, where))
        S, _, C_, _, R_ = _checked_operands(where, (Sigma, A, C, Q, R))
        with linalg_errors(where):
            return self(S, C_, R_, k)


@dataclass(frozen=True)
class KalmanFilter(FilterBase):
    """The Kalman-filter baseline for ``target`` that ignores the unknown input (``d = 0``).

    Optimal when ``d = 0`` and biased otherwise. Its steps report ``input_estimate`` zeros and
    ``input_covariance`` NaN of size ``n_d``, so that results stack like the
    unknown-input filter's.
    """

    map_type: ClassVar[type[CovarianceMap]] = KalmanMap

    def update(
        self, y: FloatArray, S: FloatArray, z: FloatArray, C: FloatArray, R: FloatArray, k: int
    ) -> FilterStep:
        A, _, Q = self.target.matrices(k)
        res = _kalman_step(y, S, z, A, C, Q, R)
        n_d = self.target.n_d
        return FilterStep(res.state, res.covariance, np.zeros(n_d), np.full((n_d, n_d), np.nan))


#: The Kalman filter's entry in :data:`~.registry.FILTERS`.
SPEC = FilterSpec("kalman", KalmanFilter, "the Kalman filter that ignores d (Atanasov et al. 2014)")
