"""The LMI of Definition 2, solved by Clarabel with primal and dual certificates.

``max t`` s.t. ``α ∈ simplex``, ``M − Σ_i α_i Σ_i − tI ⪰ 0`` for block-diagonal matrices
given by their blocks (one PSD cone per block, ``α`` and ``t`` shared): the last path of
:func:`~.redundancy.is_algebraically_redundant` and the whole of
:func:`~.redundancy.redundancy_margin`. The solution's projected primal ``α`` gives a lower
bound on ``t*`` and its projected dual ``W`` an upper bound, both evaluated exactly.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Any

import clarabel
import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from ..errors import PlanningError

__all__ = ["block_diagonal"]

FloatArray = NDArray[np.float64]

_TINY = float(np.finfo(np.float64).tiny)
_SOLVER_TOL = 1e-10
_ACCEPTED_STATUSES = (clarabel.SolverStatus.Solved, clarabel.SolverStatus.AlmostSolved)


class SolverFailedError(PlanningError):
    """The conic solver ended without a usable solution of the redundancy LMI (a status
    other than solved, e.g. ``InsufficientProgress`` on an ill-conditioned problem)."""


def block_diagonal(blocks: FloatArray) -> FloatArray:
    """The dense block-diagonal matrices ``diag(Σ^(1), …, Σ^(B))`` of ``(..., B, n, n)``
    blocks, shape ``(..., B n, B n)``."""
    blocks = np.asarray(blocks, dtype=np.float64)
    *lead, B, n, _ = blocks.shape
    out = np.zeros((*lead, B, n, B, n))
    idx = np.arange(B)
    out[..., idx, :, idx, :] = np.moveaxis(blocks, -3, 0)
    return out.reshape(*lead, B * n, B * n)


@lru_cache(maxsize=32)
def _svec_layout(n: int) -> tuple[NDArray[np.intp], NDArray[np.intp], FloatArray]:
    """Clarabel's ``PSDTriangleConeT`` layout: upper triangle by columns, off-diagonals × √2.

    Returns ``(rows, cols, weights)`` so that ``svec(X) = X[..., rows, cols] * weights``.
    """
    # Lower triangle by rows (numpy's tril order) is the upper triangle by columns.
    r, c = np.tril_indices(n)
    rows, cols = c, r
    weights = np.where(rows == cols, 1.0, math.sqrt(2.0))
    return rows, cols, weights


def _solve(
    M: FloatArray,
    Sk: FloatArray,
    scale: float,
    thresh: float = 0.0,
    accuracy: float = _SOLVER_TOL,
) -> tuple[float, float, float, FloatArray]:
    """Solve ``max t`` s.t. ``α ∈ simplex``, ``M − Σ_i α_i Σ_i − tI ⪰ 0`` with Clarabel.

    ``M`` ``(B, n, n)`` and ``Sk`` ``(K, B, n, n)`` are block-diagonal matrices given by
    their blocks: one PSD cone per block, ``α`` and ``t`` shared.

    Returns ``(lower, upper, estimate, alpha)``: ``lower = λ_min(M − Σ_i α_i Σ_i)`` for the
    primal ``α`` projected onto the simplex, ``upper = tr(WM) − min_i tr(WΣ_i)`` for the dual
    ``W`` (block-diagonal) projected onto ``{W ⪰ 0, tr W = 1}`` (so ``lower ≤ t* ≤ upper``)
    and ``estimate`` the solver's objective.  The data are divided by ``scale`` for
    conditioning.

    With several blocks, each block's LMI is posed as ``(M_q − θI − Σ_i α_i Σ_i,q) / s_q ⪰
    tI`` with its own scale ``s_q`` (largest diagonal entry of the block's matrices) and
    ``θ = thresh``: positive factors per block keep the feasible ``α`` (``t ≥ 0`` iff
    ``λ_min(M − Σ_i α_i Σ_i) ≥ θ``), so blocks of very different sizes stay well
    conditioned; ``estimate`` is then ``θ + scale · t`` (only its side of ``θ`` matters)
    and the dual matrices are mapped back (``W_q ∝ Z_q / s_q``) before the bound is
    evaluated on the original data.
    """
    B, n = M.shape[0], M.shape[1]
    K = Sk.shape[0]
    rows, cols, weights = _svec_layout(n)
    m = rows.size
    A = np.zeros((1 + K + B * m, K + 1))
    A[0, :K] = 1.0  # Σα = 1                          (zero cone)
    A[1 : 1 + K, :K] = -np.eye(K)  # α ≥ 0              (nonnegative cone)
    b = np.zeros(1 + K + B * m)
    b[0] = 1.0
    per_block = B > 1
    block_scale = _block_scales(M, Sk) if per_block else np.full(B, scale)
    target = M - thresh * np.eye(n) if per_block else M
    # svec(M_q − Σα_iΣ_i,q − tI) ⪰ 0, one PSD cone per block (rows of block q together).
    w = weights / block_scale[:, None]  # (B, m)
    A[1 + K :, :K] = (Sk[:, :, rows, cols] * w).reshape(K, B * m).T
    A[1 + K :, K] = np.tile(weights * (rows == cols), B)
    b[1 + K :] = (target[:, rows, cols] * w).reshape(B * m)
    q_obj = np.zeros(K + 1)
    q_obj[K] = -1.0
    settings: Any = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = accuracy
    settings.tol_gap_rel = accuracy
    settings.tol_feas = accuracy
    cones = [clarabel.ZeroConeT(1), clarabel.NonnegativeConeT(K)]
    cones += [clarabel.PSDTriangleConeT(n) for _ in range(B)]
    solver = clarabel.DefaultSolver(
        sp.csc_matrix((K + 1, K + 1)), q_obj, sp.csc_matrix(A), b, cones, settings
    )
    sol = solver.solve()
    if sol.status not in _ACCEPTED_STATUSES and B > 1:
        # Should the blockwise cones fail, the dense block-diagonal matrix is the same
        # LMI in one cone.
        return _solve(
            block_diagonal(M)[None], block_diagonal(Sk)[:, None], scale, accuracy=accuracy
        )
    if sol.status not in _ACCEPTED_STATUSES:
        raise SolverFailedError(
            f"Clarabel failed on the redundancy LMI (n={n}, K={K}, blocks={B}) with status"
            f" {sol.status}"
        )
    x = np.asarray(sol.x, dtype=np.float64)
    alpha = np.clip(x[:K], 0.0, None)
    total = float(alpha.sum())
    if not (math.isfinite(total) and total > 0.0):
        raise SolverFailedError(f"Clarabel returned unusable weights {x[:K]!r} (n={n}, K={K})")
    alpha /= total
    z = np.asarray(sol.z, dtype=np.float64)[1 + K :].reshape(B, m) / weights
    if per_block:
        z = z / block_scale[:, None]  # W_q ∝ Z_q / s_q: the dual of the unscaled LMI
        lower, upper = _block_bounds(M, Sk, alpha, z, rows, cols)
        return lower, upper, thresh + float(x[K]) * scale, alpha
    lower = float(np.linalg.eigvalsh(M[0] - np.tensordot(alpha, Sk[:, 0], axes=1))[0])
    W = np.zeros((n, n))
    W[rows, cols] = z[0]
    W[cols, rows] = z[0]
    ew, EV = np.linalg.eigh(W)
    ew = np.clip(ew, 0.0, None)
    upper = math.inf
    if ew.sum() > 0.0:
        W = (EV * (ew / ew.sum())) @ EV.T
        upper = float(np.sum(W * M[0]) - np.min(np.einsum("ij,kij->k", W, Sk[:, 0])))
    return lower, upper, float(x[K]) * scale, alpha


def _block_bounds(
    M: FloatArray,
    Sk: FloatArray,
    alpha: FloatArray,
    z: FloatArray,
    rows: NDArray[np.intp],
    cols: NDArray[np.intp],
) -> tuple[float, float]:
    """``(lower, upper)`` of :func:`_solve` for several blocks, batched over the blocks:
    ``λ_min(M − Σ_i α_i Σ_i)`` and the bound of the dual ``W`` (blocks ``z`` in svec
    order, projected onto ``W ⪰ 0``, ``tr W = 1``)."""
    B, n = M.shape[0], M.shape[1]
    lower = float(np.min(np.linalg.eigvalsh(M - np.einsum("k,kqij->qij", alpha, Sk))[:, 0]))
    W = np.zeros((B, n, n))
    W[:, rows, cols] = z
    W[:, cols, rows] = z
    ew, EV = np.linalg.eigh(W)
    ew = np.clip(ew, 0.0, None)
    trace_W = float(ew.sum())
    if not trace_W > 0.0:
        return lower, math.inf
    W = (EV * (ew / trace_W)[:, None, :]) @ np.swapaxes(EV, 1, 2)
    tr_S = np.einsum("qij,kqij->k", W, Sk)
    return lower, float(np.sum(W * M) - np.min(tr_S))


def _block_scales(M: FloatArray, Sk: FloatArray) -> FloatArray:
    """``(B,)``: the largest diagonal entry of each block of ``M`` and the ``Σ_i``."""
    d = np.max(np.diagonal(M, axis1=-2, axis2=-1), axis=-1)
    if Sk.shape[0]:
        d = np.maximum(d, np.max(np.diagonal(Sk, axis1=-2, axis2=-1), axis=(0, 2)))
    return np.maximum(d, _TINY)
