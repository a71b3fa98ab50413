"""The certificate's relaxed cost: the problem's cost after propagating covariances with
given sensors.

:func:`relaxed_cost` runs the problem's own covariance maps (per target, with the Riccati
kernel the search runs) with sensors ``(C̄_k, R̄_k)`` for every remaining step; with the
equivalent sensors of :func:`~.step_bounds.step_sensor_bounds` it is a lower bound on the cost
of every plan (``docs/research/certificate.md``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validate import FloatArray
from ..errors import ModelError
from .execution import DEFAULT_EXECUTION, ExecutionOptions
from .problem import PlanningProblem, TargetBlocks
from .tree import compiled_riccati

__all__ = ["relaxed_cost"]


def relaxed_cost(
    problem: PlanningProblem,
    Sigma: FloatArray,
    C_bar: FloatArray,
    R_bar: FloatArray,
    k_start: int = 0,
    *,
    execution: ExecutionOptions = DEFAULT_EXECUTION,
) -> FloatArray:
    """The problem's cost after propagating ``Σ`` with the given sensors for every step.

    Runs the problem's own covariance map (``ρ``, ``ρᵈ`` or the Riccati map) with
    ``(C̄_k, R̄_k)`` at steps ``k = k_start+1..N`` and returns the problem's leaf cost
    (``log det Σ_N``, plus ``log det Σᵈ_{N−1}`` for ``cost="state+input"``). When
    ``C̄_kᵀ R̄_k⁻¹ C̄_k ⪰ H_k(x)`` for every reachable ``x`` (as from
    :func:`step_sensor_bounds`), this is a lower bound on the cost of every plan from
    ``(x, Σ)`` at depth ``k_start``; with other sensors it is just a number (the tests use
    this to show the bound fails when ``H̄`` is not an upper bound).

    ``Sigma`` holds nodes' blocks, ``(..., B, n, n)`` in the order of
    :attr:`PlanningProblem.block_slices`, and each target's blocks are propagated by that
    target's map (the cost of each block is returned;
    :meth:`~.objective.Objective.combine` weighs them).

    Args:
        problem: the planning problem.
        Sigma: ``(..., B, n, n)`` covariance blocks at depth ``k_start``.
        C_bar: ``(K, p̄, n)`` (every block) or ``(..., B, K, p̄, n)`` with ``K = N − k_start``.
        R_bar: ``(K, p̄, p̄)`` or ``(..., B, K, p̄, p̄)``.
        k_start: the depth of ``Sigma``.
        execution: the search's execution options (the Riccati kernel it runs).

    Returns:
        ``(..., B)`` costs.
    """
    S = np.asarray(Sigma, dtype=np.float64)
    K = problem.horizon - k_start
    if K < 1:
        raise ModelError(f"k_start must be < horizon {problem.horizon}; got {k_start}")
    Cb = np.asarray(C_bar, dtype=np.float64)
    Rb = np.asarray(R_bar, dtype=np.float64)
    if Cb.shape[-3] != K or Rb.shape[-3] != K:
        raise ModelError(
            f"C_bar and R_bar must hold one matrix per step ({K}); got {Cb.shape}, {Rb.shape}"
        )
    if S.ndim < 3 or S.shape[-3] != problem.blocks:
        raise ModelError(
            f"Sigma must hold the {problem.blocks} blocks of a node of this problem,"
            f" (..., {problem.blocks}, n, n); got {S.shape}"
        )
    lead = S.shape[:-2]
    out = np.empty(lead)
    for part in problem.target_blocks:
        sl = part.slice
        S_t = S[..., sl, :, :]
        out[..., sl] = _propagated_cost(
            problem,
            part,
            S_t.reshape(-1, *S.shape[-2:]),
            _blocks_of(Cb, lead, sl),
            _blocks_of(Rb, lead, sl),
            k_start,
            execution,
        ).reshape(S_t.shape[:-2])
    return out


def _blocks_of(M: FloatArray, lead: tuple[int, ...], sl: slice) -> FloatArray:
    """Per-step matrices ``(K, ·, ·)`` shared by every block as they are, or those of blocks
    ``sl`` of per-block ``(..., B, K, ·, ·)`` flattened to ``(P, K, ·, ·)``."""
    if M.ndim == 3:
        return M
    M = np.broadcast_to(M, (*lead, *M.shape[-3:]))
    return M[..., sl, :, :, :].reshape(-1, *M.shape[-3:])


def _propagated_cost(
    problem: PlanningProblem,
    part: TargetBlocks,
    S: FloatArray,
    Cb: FloatArray,
    Rb: FloatArray,
    k_start: int,
    execution: ExecutionOptions,
) -> FloatArray:
    """:func:`relaxed_cost` of one target's blocks ``S`` ``(P, n, n)`` with ``(C̄, R̄)``
    ``(P, K, ·, ·)`` (the map of its own model; with the compiled Riccati kernel,
    :func:`_compiled_propagated_cost`)."""
    fused = compiled_riccati(problem, part, execution)
    if fused is not None:
        return _compiled_propagated_cost(problem, fused, S, Cb, Rb, k_start)
    cmap = part.covariance_map
    Sd = np.full((*S.shape[:-2], problem.n_d, problem.n_d), np.nan)
    for i in range(problem.horizon - k_start):
        k = k_start + i + 1
        S, Sd = cmap(S, Cb[..., i, :, :], Rb[..., i, :, :], problem.k0 + k - 1)
    return np.asarray(problem.objective.block_cost(S, Sd), dtype=np.float64)


def _compiled_propagated_cost(
    problem: PlanningProblem,
    fused: Any,
    S: FloatArray,
    Cb: FloatArray,
    Rb: FloatArray,
    k_start: int,
) -> FloatArray:
    """:func:`_propagated_cost` of blocks ``S`` ``(B, n, n)`` with ``(C̄_k, R̄_k)`` of
    shapes ``(K, ·, ·)`` (all blocks) or ``(B, K, ·, ·)`` (per block), by the compiled kernel
    the search runs (``riccati_kernel="compiled"``, :class:`~.execution.ExecutionOptions`): the
    same map to round-off, and ``log det Σ_N`` from its Cholesky factor."""
    B, n = S.shape[0], S.shape[-1]
    parents = S[None]
    logdet: Any = None
    for i in range(problem.horizon - k_start):
        k = k_start + i + 1
        C = Cb[i] if Cb.ndim == 3 else Cb[None, :, i]
        R = np.broadcast_to(Rb[i] if Rb.ndim == 3 else Rb[:, i], (1, B, *Rb.shape[-2:]))
        parents, _, logdet = fused(parents, 1, C, R, problem.k0 + k - 1, compiled=True)
        parents = parents.reshape(1, B, n, n)
    return np.asarray(logdet, dtype=np.float64).reshape(B)
