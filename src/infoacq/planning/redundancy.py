"""Exact ε-algebraic redundancy, the pruning test of Reduced Value Iteration (RVI).

Definition 2 of "Active Information Acquisition under Arbitrary Unknown Disturbances"
(ICRA 2021, after Vitus & Tomlin 2012): given ``ε ≥ 0`` and a finite set ``{Σ_i}`` of
positive semi-definite ``n × n`` matrices, ``Σ ⪰ 0`` is *ε-algebraically redundant* with
respect to ``{Σ_i}`` iff there are weights ``α_i ≥ 0`` with ``Σ_i α_i = 1`` such that

    Σ + εI ⪰ Σ_i α_i Σ_i.

With ``M = Σ + εI`` this is the sign of the value of a convex problem,

    t* = max_{α ∈ simplex} λ_min(M − Σ_i α_i Σ_i)        (redundant  ⇔  t* ≥ 0),

whose dual is ``t* = min_{W ⪰ 0, tr W = 1} [tr(WM) − min_i tr(WΣ_i)]``.  Every feasible ``α``
therefore gives a *lower* bound on ``t*`` (a certificate of redundancy) and every feasible
``W`` an *upper* bound (a certificate of non-redundancy).

The test here is exact: each decision path only decides when it holds such a certificate
(computed with backward-stable symmetric eigensolvers), and numerical slack enters only
through the explicit threshold ``t* ≥ −tol · scale`` where ``scale`` is the largest diagonal
entry of ``M`` and of the ``Σ_i`` (for PSD matrices, between ``‖·‖₂ / n`` and ``‖·‖₂``).
In particular it does *not* test only the diagonal of ``Σ − Σ_i + εI`` (a shortcut found in
some public implementations, which is neither the LMI nor a PSD test), and it does consider
convex combinations of several ``Σ_i``, not only one ``Σ_i`` at a time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ModelError
from ..estimation._checks import as_real_array, check_psd
from ._lmi import _TINY, SolverFailedError, _solve, block_diagonal

__all__ = [
    "RedundancyDecision",
    "block_diagonal",
    "is_algebraically_redundant",
    "is_block_redundant",
    "redundancy_margin",
]

FloatArray = NDArray[np.float64]

_EPS_MACH = float(np.finfo(np.float64).eps)
_PAIR_MAX_ITER = 100
#: A first, looser solve for several blocks; its certificates decide most sets.
_LOOSE_SOLVER_TOL = 1e-6


@dataclass(frozen=True)
class RedundancyDecision:
    """The outcome of an ε-algebraic redundancy test (Definition 2 of the paper).

    Attributes:
        redundant: whether ``Σ + εI ⪰ Σ_i α_i Σ_i`` for some ``α`` in the simplex (up to the
            tolerance ``t* ≥ −tol · scale``).
        method: the path that decided: ``"empty"`` (no other matrices), ``"dominance"`` (a
            single ``Σ_i`` decides), ``"trace"`` or ``"direction"`` (a cheap dual certificate
            ``W = I/n`` or ``W = vvᵀ`` proves non-redundancy), ``"pair"`` (exact 1-D search
            for two matrices), ``"solver"`` (conic solver) or ``"unsolved"`` (the solver
            failed, e.g. ``InsufficientProgress``: not proved redundant, so the node is
            kept, which is sound: pruning removes only nodes proved redundant, and keeping
            one costs work, never optimality or the certificate).
        margin: an estimate of ``t* = max_α λ_min(Σ + εI − Σ_i α_i Σ_i)``; ``≥ −tol · scale``
            means redundant.  It is a certified lower bound when ``redundant`` is decided by a
            certificate ``alpha``, a certified upper bound when non-redundancy is decided by a
            dual certificate, the exact ``t*`` for ``"dominance"`` with one matrix, ``-inf``
            for ``"empty"`` (the maximum over an empty set) and ``nan`` if not computed.
        alpha: when ``redundant``, weights in the simplex with
            ``λ_min(Σ + εI − Σ_i α_i Σ_i) ≈ margin``; ``None`` otherwise.
    """

    redundant: bool
    method: str
    margin: float
    alpha: FloatArray | None


def is_algebraically_redundant(
    Sigma: ArrayLike, others: ArrayLike, epsilon: float, *, tol: float = 1e-9
) -> RedundancyDecision:
    """Decide whether ``Sigma`` is ε-algebraically redundant w.r.t. ``others`` (Definition 2).

    Tests, exactly, whether there are ``α_i ≥ 0``, ``Σ_i α_i = 1`` with
    ``Sigma + εI ⪰ Σ_i α_i others[i]``, i.e. whether ``t* ≥ −tol · scale`` (see the module
    docstring).  Cheap paths are tried first; each one decides only when it holds a
    certificate:

    1. ``K == 0``: not redundant (``"empty"``).
    2. Single dominance (``"dominance"``): one batched eigendecomposition of the ``K``
       differences ``M − Σ_i``; if some ``λ_min(M − Σ_i) ≥ −tol · scale`` the answer is
       redundant with ``α = e_i``.  With ``K == 1`` this is the whole answer.
    3. Necessary conditions from the dual: ``W = I/n`` (``"trace"``:
       ``tr M / n − min_i tr Σ_i / n < −tol · scale``) and ``W = vvᵀ`` for the eigenvectors of
       ``Sigma``, of every ``Σ_i`` and of every ``M − Σ_i`` (``"direction"``:
       ``vᵀMv − min_i vᵀΣ_i v < −tol · scale``) prove non-redundancy.
    4. ``K == 2`` (``"pair"``): ``f(b) = λ_min(M − bΣ_1 − (1−b)Σ_2)`` is concave on
       ``[0, 1]``.  The search keeps a lower bound ``L = max f(b)`` over the evaluated points
       and an upper bound ``U`` = the maximum over ``[0, 1]`` of the minimum of two Rayleigh
       lines ``φ_v(b) = vᵀ(M − bΣ_1 − (1−b)Σ_2)v ≥ f(b)`` (valid for *any* unit ``v``, so
       ``U`` is a rigorous bound even when an eigenvector is inaccurate; with the minimising
       eigenvectors they are supporting lines of ``f``).  New points are placed at the
       maximiser of the two-line envelope (safeguarded by bisection), which converges to
       the maximiser of ``f`` whether it is smooth or a kink (an eigenvalue crossing).  It
       stops as soon as ``L ≥ −tol · scale`` (redundant, ``α = (b, 1 − b)``) or
       ``U < −tol · scale`` (not redundant), so the decision is exact up to eigenvalue
       rounding (``O(n ε_mach scale)``).  Only if ``t*`` lies within
       ``max(10⁻³ tol, 64 ε_mach) · scale`` of the threshold after 100 steps does the
       midpoint ``(L + U) / 2`` decide.
    5. Otherwise Clarabel solves ``max t`` s.t. ``α ≥ 0``, ``Σα = 1``,
       ``M − Σ_i α_i Σ_i − tI ⪰ 0`` (``"solver"``).  The primal ``α`` (projected onto the
       simplex) gives ``L = λ_min(M − Σ_i α_i Σ_i)`` and the dual matrix ``W`` (projected onto
       ``{W ⪰ 0, tr W = 1}``) gives ``U``; ``L ≥ −tol · scale`` or ``U < −tol · scale``
       decide with a certificate, and only inside the band ``[L, U]`` (of the width of the
       solver's accuracy, about ``10⁻¹⁰ scale``) does the solver's objective decide.

    The inputs are validated (types, shapes, finiteness, symmetry, positive
    semi-definiteness); the RVI inner loop calls the unchecked :func:`decide_redundancy`.

    Args:
        Sigma: the candidate matrix ``Σ``, shape ``(n, n)``.
        others: the set ``{Σ_i}``, shape ``(K, n, n)``; ``K`` may be 0 (an empty sequence is
            accepted too).
        epsilon: the redundancy slack ``ε ≥ 0``.
        tol: relative numerical tolerance; redundant iff ``t* ≥ −tol · scale``.

    Returns:
        A :class:`RedundancyDecision`.

    Raises:
        ModelError: if an argument is not numeric, the shapes do not match, an entry is not
            finite, a matrix is not symmetric PSD, or ``epsilon`` (or ``tol``) is not a finite
            number ``>= 0``.
        PlanningError: if the conic solver fails (status other than Solved / AlmostSolved).
    """
    S, Sk, eps = _check_inputs("is_algebraically_redundant", Sigma, others, epsilon)
    return decide_redundancy(S, Sk, eps, _check_number("is_algebraically_redundant", "tol", tol))


def decide_redundancy(S: FloatArray, Sk: FloatArray, eps: float, tol: float) -> RedundancyDecision:
    """Unchecked :func:`is_algebraically_redundant` for validated data (the RVI inner loop).

    Args:
        S: float64 ``(n, n)`` symmetric PSD.
        Sk: float64 ``(K, n, n)`` symmetric PSD.
        eps: ``ε >= 0``.
        tol: relative tolerance ``>= 0``.
    """
    return _decide(S[None], Sk[:, None], eps, tol)


def _decide(S: FloatArray, Sk: FloatArray, eps: float, tol: float) -> RedundancyDecision:
    """The decision on block-diagonal matrices given by their blocks: ``S`` ``(B, n, n)``,
    ``Sk`` ``(K, B, n, n)`` (``B = 1``: the matrices themselves).

    Every path of :func:`is_algebraically_redundant`, evaluated block by block: ``λ_min`` of
    a block-diagonal matrix is the least ``λ_min`` of its blocks, its trace the sum of the
    blocks' traces, and a unit vector of one block (an eigenvector of that block) is a unit
    vector of the whole; the conic problem has one LMI per block, with ``α`` and ``t``
    shared (``docs/research/expected-information.md``).
    """
    eps = float(eps)
    tol = float(tol)
    B, n = S.shape[0], S.shape[1]
    K = Sk.shape[0]
    if K == 0:
        return RedundancyDecision(False, "empty", -math.inf, None)

    M = S + eps * np.eye(n)
    scale = _scale(M, Sk)
    thresh = -tol * scale

    # 2. single dominance: one batched eigendecomposition of the K·B block differences.
    wD, VD = np.linalg.eigh(M[None] - Sk)
    block = np.argmin(wD[:, :, 0], axis=1)
    lam = wD[np.arange(K), block, 0]
    best = int(np.argmax(lam))
    if lam[best] >= thresh:
        return RedundancyDecision(True, "dominance", float(lam[best]), _unit(K, best))
    if K == 1:
        return RedundancyDecision(False, "dominance", float(lam[0]), None)

    # 3a. trace test (dual certificate W = I/(nB)).
    trace_M = float(np.trace(M, axis1=1, axis2=2).sum())
    trace_Sk = np.trace(Sk, axis1=2, axis2=3).sum(axis=1)
    trace_bound = (trace_M - float(np.min(trace_Sk))) / (n * B)
    if trace_bound < thresh:
        return RedundancyDecision(False, "trace", trace_bound, None)

    # 3b. direction test (dual certificates W = vvᵀ, v an eigenvector of one block).
    _, VE = np.linalg.eigh(np.concatenate((S[None], Sk), axis=0))
    vecs = np.concatenate(
        (
            np.swapaxes(VD, 2, 3).reshape(K, B, n, n).transpose(1, 0, 2, 3).reshape(B, -1, n),
            np.swapaxes(VE, 2, 3).transpose(1, 0, 2, 3).reshape(B, -1, n),
        ),
        axis=1,
    )  # (B, V, n): unit vectors of each block
    if B == 1:
        direction_bound = float(np.min(_direction_bounds(M[0], Sk[:, 0], vecs[0])))
    else:
        direction_bound = float(np.min(_block_direction_bounds(M, Sk, vecs)))
    if direction_bound < thresh:
        return RedundancyDecision(False, "direction", direction_bound, None)

    # 4. two matrices: exact 1-D concave maximisation.
    if K == 2:
        vmin = [(int(block[i]), VD[i, block[i], :, 0]) for i in range(2)]
        return _pair_decision(M, Sk, lam, vmin, thresh, tol * scale, scale)

    # 5. general case: conic solver.
    return _solver_decision(M, Sk, scale, thresh)


def decide_block_redundancy(
    S: FloatArray, Sk: FloatArray, eps: float, tol: float
) -> RedundancyDecision:
    """Unchecked :func:`is_block_redundant` (the RVI inner loop).

    Args:
        S: float64 ``(B, n, n)`` blocks of the candidate, each symmetric PSD.
        Sk: float64 ``(K, B, n, n)`` blocks of the others.
        eps: ``ε >= 0``.
        tol: relative tolerance ``>= 0``.
    """
    return _decide(S, Sk, eps, tol)


def is_block_redundant(
    Sigma: ArrayLike, others: ArrayLike, epsilon: float, *, tol: float = 1e-9
) -> RedundancyDecision:
    """Definition 2 for block-diagonal matrices given by their blocks (target samples).

    ``Σ = diag(Σ^(1), …, Σ^(B))`` is ε-algebraically redundant w.r.t. ``{Σ_i}`` (each
    block-diagonal with the same block sizes) iff one weight vector ``α`` in the simplex,
    shared by all blocks, gives ``Σ^(q) + εI ⪰ Σ_i α_i Σ_i^(q)`` for every block ``q``
    (a block-diagonal matrix is PSD iff every block is). The decision is exactly
    :func:`is_algebraically_redundant` of the dense block-diagonal matrices (same paths,
    same threshold ``−tol · scale`` with ``scale`` the largest diagonal entry over all
    blocks), decided block by block (``docs/research/expected-information.md``).

    Args:
        Sigma: ``(B, n, n)`` blocks of the candidate.
        others: ``(K, B, n, n)`` blocks of the set.
        epsilon: the redundancy slack ``ε ≥ 0``.
        tol: relative numerical tolerance.

    Returns:
        A :class:`RedundancyDecision` (``alpha`` over the ``K`` others).

    Raises:
        ModelError: on shapes that do not match or invalid matrices (as
            :func:`is_algebraically_redundant`).
    """
    where = "is_block_redundant"
    S = as_real_array(where, "Sigma", Sigma, "(B, n, n)")
    if S.ndim != 3 or S.shape[1] != S.shape[2] or 0 in S.shape:
        raise ModelError(f"{where}: Sigma must have shape (B, n, n) (its blocks); got {S.shape}")
    Sk = as_real_array(where, "others", others, f"(K, {S.shape[0]}, {S.shape[1]}, {S.shape[1]})")
    if Sk.size == 0 and Sk.ndim < 4:
        Sk = Sk.reshape(0, *S.shape)
    if Sk.ndim != 4 or Sk.shape[1:] != S.shape:
        raise ModelError(
            f"{where}: others must have shape (K, {', '.join(map(str, S.shape))}) to match"
            f" Sigma's blocks; got shape {Sk.shape}"
        )
    _check_inputs(where, block_diagonal(S), block_diagonal(Sk), epsilon)
    return _decide(S, Sk, float(epsilon), _check_number(where, "tol", tol))


def redundancy_margin(
    Sigma: ArrayLike, others: ArrayLike, epsilon: float
) -> tuple[float, FloatArray]:
    """The value ``t*`` of Definition 2's LMI and a maximising ``α``, via the conic solver.

    ``t* = max_{α ∈ simplex} λ_min(Σ + εI − Σ_i α_i Σ_i)``; ``Σ`` is ε-algebraically
    redundant w.r.t. ``others`` iff ``t* ≥ 0``.  No fast path is used.

    Args:
        Sigma: the candidate matrix ``Σ``, shape ``(n, n)``.
        others: the set ``{Σ_i}``, shape ``(K, n, n)``.
        epsilon: the slack ``ε ≥ 0``.

    Returns:
        ``(t, alpha)``: ``alpha`` is the solver's maximiser projected onto the simplex and
        ``t = λ_min(Σ + εI − Σ_i α_i Σ_i)`` its exact value, so ``t ≤ t*`` and ``t*`` exceeds
        ``t`` by at most the solver's accuracy (about ``10⁻¹⁰`` times the largest diagonal
        entry).  For ``K == 0`` this is ``(-inf, empty array)``.

    Raises:
        ModelError: as :func:`is_algebraically_redundant`.
        PlanningError: if the conic solver fails.
    """
    S, Sk, eps = _check_inputs("redundancy_margin", Sigma, others, epsilon)
    if Sk.shape[0] == 0:
        return -math.inf, np.zeros(0)
    M = S + eps * np.eye(S.shape[0])
    lower, _, _, alpha = _solve(M[None], Sk[:, None], _scale(M, Sk))
    return lower, alpha


# --------------------------------------------------------------------------- helpers


def _check_inputs(
    where: str, Sigma: ArrayLike, others: ArrayLike, epsilon: float
) -> tuple[FloatArray, FloatArray, float]:
    """Entry validation: types, shapes, finiteness, symmetric PSD matrices and ``ε``."""
    S = as_real_array(where, "Sigma", Sigma, "(n, n)")
    if S.ndim != 2 or S.shape[0] != S.shape[1] or S.shape[0] == 0:
        raise ModelError(
            f"{where}: Sigma must be a non-empty square (n, n) matrix; got shape {S.shape}"
        )
    n = S.shape[0]
    Sk = as_real_array(where, "others", others, f"(K, {n}, {n})")
    if Sk.size == 0 and Sk.ndim < 3:
        Sk = Sk.reshape(0, n, n)
    if Sk.ndim != 3 or Sk.shape[1:] != (n, n):
        raise ModelError(
            f"{where}: others must have shape (K, {n}, {n}) to match Sigma {S.shape};"
            f" got shape {Sk.shape}"
        )
    for name, x in (("Sigma", S), ("others", Sk)):
        if not np.all(np.isfinite(x)):
            raise ModelError(f"{where}: {name} contains NaN or infinite entries")
        if x.size:
            check_psd(where, name, x)
    return S, Sk, _check_number(where, "epsilon", epsilon)


def _check_number(where: str, name: str, value: Any) -> float:
    """A finite real number ``>= 0`` (not a string or a boolean)."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise ModelError(f"{where}: {name} must be a real number >= 0; got {value!r}")
    x = float(value)
    if not (math.isfinite(x) and x >= 0.0):
        raise ModelError(f"{where}: {name} must be finite and >= 0; got {value!r}")
    return x


def _scale(M: FloatArray, Sk: FloatArray) -> float:
    """Largest diagonal entry of ``M`` and of the ``Σ_i`` (a PSD matrix's largest entry),
    over all blocks."""
    d = float(np.max(np.diagonal(M, axis1=-2, axis2=-1)))
    if Sk.shape[0]:
        d = max(d, float(np.max(np.diagonal(Sk, axis1=-2, axis2=-1))))
    return max(d, _TINY)


def _unit(K: int, i: int) -> FloatArray:
    e = np.zeros(K)
    e[i] = 1.0
    return e


def _direction_bounds(M: FloatArray, Sk: FloatArray, vecs: FloatArray) -> FloatArray:
    """``vᵀMv − min_i vᵀΣ_i v`` for each unit row ``v`` of ``vecs``: upper bounds on ``t*``."""
    qM = np.einsum("mi,ij,mj->m", vecs, M, vecs)
    qS = np.einsum("mi,kij,mj->km", vecs, Sk, vecs)
    return np.asarray(qM - np.min(qS, axis=0), dtype=np.float64)


def _block_direction_bounds(M: FloatArray, Sk: FloatArray, vecs: FloatArray) -> FloatArray:
    """:func:`_direction_bounds` for unit vectors of single blocks: ``vecs`` ``(B, V, n)``
    holds ``V`` unit vectors of each of the ``B`` blocks of ``M`` ``(B, n, n)`` and ``Sk``
    ``(K, B, n, n)``; returns the ``(B, V)`` bounds ``vᵀM_q v − min_i vᵀΣ_{i,q} v``."""
    qM = np.sum((vecs @ M) * vecs, axis=-1)
    qS = np.sum((vecs[None] @ Sk) * vecs[None], axis=-1)
    return np.asarray(qM - np.min(qS, axis=0), dtype=np.float64)


def _envelope_max(cL: float, sL: float, cR: float, sR: float) -> tuple[float, float]:
    """Maximiser and maximum over ``[0, 1]`` of ``min(cL + sL b, cR + sR b)``."""
    best_b, best_v = 0.0, min(cL, cR)
    v1 = min(cL + sL, cR + sR)
    if v1 > best_v:
        best_b, best_v = 1.0, v1
    if sL != sR:
        x = (cR - cL) / (sL - sR)
        if 0.0 < x < 1.0:
            vx = min(cL + sL * x, cR + sR * x)
            if vx > best_v:
                best_b, best_v = x, vx
    return best_b, best_v


def _pair_decision(
    M: FloatArray,
    Sk: FloatArray,
    lam: FloatArray,
    vmin: list[tuple[int, FloatArray]],
    thresh: float,
    abs_tol: float,
    scale: float,
) -> RedundancyDecision:
    """Exact decision for ``K == 2`` (see step 4 of :func:`is_algebraically_redundant`).

    ``A(b) = M − bΣ_1 − (1 − b)Σ_2 = D_2 − bΔ`` with ``D_2 = M − Σ_2``, ``Δ = Σ_1 − Σ_2``
    (``(B, n, n)`` blocks); ``lam`` and ``vmin`` hold ``λ_min`` of ``M − Σ_i`` (i.e.
    ``b = 1, 0``) and ``(block, eigenvector)`` where it is attained. ``λ_min(A(b))`` is the
    least over the blocks; a Rayleigh line uses a unit vector of one block.
    """
    D2 = M - Sk[1]
    Delta = Sk[0] - Sk[1]

    def line(qv: tuple[int, FloatArray]) -> tuple[float, float]:
        q, v = qv
        return float(v @ D2[q] @ v), -float(v @ Delta[q] @ v)

    lo, hi = 0.0, 1.0
    cL, sL = line(vmin[1])
    cR, sR = line(vmin[0])
    if lam[0] >= lam[1]:
        lower, b_lower = float(lam[0]), 1.0
    else:
        lower, b_lower = float(lam[1]), 0.0
    gap_tol = max(1e-3 * abs_tol, 64.0 * _EPS_MACH * scale)
    widths = [1.0]
    upper = math.inf
    for _ in range(_PAIR_MAX_ITER):
        b_env, upper = _envelope_max(cL, sL, cR, sR)
        if upper < thresh:
            return RedundancyDecision(False, "pair", upper, None)
        if upper - lower <= gap_tol:
            break
        w = hi - lo
        if len(widths) >= 3 and widths[-1] > 0.5 * widths[-3]:
            b = 0.5 * (lo + hi)  # safeguard: the envelope steps are not shrinking the bracket
        else:
            b = min(max(b_env, lo + 0.05 * w), hi - 0.05 * w)
        wv, Vv = np.linalg.eigh(D2 - b * Delta)
        q = int(np.argmin(wv[:, 0]))
        f = float(wv[q, 0])
        if f > lower:
            lower, b_lower = f, b
        if f >= thresh:
            return RedundancyDecision(True, "pair", f, np.array([b, 1.0 - b]))
        c, s = line((q, Vv[q, :, 0]))
        if s > 0.0:
            lo, cL, sL = b, c, s
        else:
            hi, cR, sR = b, c, s
        widths.append(hi - lo)
    estimate = 0.5 * (lower + upper)
    if estimate >= thresh:
        return RedundancyDecision(True, "pair", estimate, np.array([b_lower, 1.0 - b_lower]))
    return RedundancyDecision(False, "pair", estimate, None)


def _solver_decision(
    M: FloatArray, Sk: FloatArray, scale: float, thresh: float
) -> RedundancyDecision:
    """Step 5 of :func:`is_algebraically_redundant`.

    With several blocks a first solve to ``1e-6`` runs; its certificates (``lower`` from the
    primal ``α``, ``upper`` from the dual ``W``, both evaluated exactly) decide whenever they
    clear the threshold, else the ``1e-10`` solve follows.
    """
    if M.shape[0] > 1:
        try:
            lower, upper, _, alpha = _solve(M, Sk, scale, thresh, _LOOSE_SOLVER_TOL)
        except SolverFailedError:
            pass  # the tight solve below decides (or fails too)
        else:
            if lower >= thresh:
                return RedundancyDecision(True, "solver", lower, alpha)
            if upper < thresh:
                return RedundancyDecision(False, "solver", upper, None)
    try:
        lower, upper, estimate, alpha = _solve(M, Sk, scale, thresh)
    except SolverFailedError:
        return RedundancyDecision(False, "unsolved", math.nan, None)
    if lower >= thresh:
        return RedundancyDecision(True, "solver", lower, alpha)
    if upper < thresh:
        return RedundancyDecision(False, "solver", upper, None)
    # t* lies in [lower, upper], a band of the width of the solver's accuracy around thresh.
    estimate = min(max(estimate, lower), upper)
    if estimate >= thresh:
        return RedundancyDecision(True, "solver", estimate, alpha)
    return RedundancyDecision(False, "solver", estimate, None)
