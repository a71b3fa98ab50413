"""The objective a planning problem minimises, as one object the engine calls.

Costs (``σ = (u_0, ..., u_{N-1})``, first measurement at ``k = 1``), by name
(:data:`COSTS`, the :attr:`~infoacq.planning.problem.PlanningProblem.cost` of a problem):

* ``"state"`` (default): ``J(σ) = log det Σ_N`` — the reduced problem, eq. ``problem_reduce``,
  which Algorithm 1 of the paper solves;
* ``"state+input"``: ``J(σ) = log det Σ_N + log det Σᵈ_{N-1}`` — the full problem, eq.
  ``problem1``, where ``Σᵈ_{N-1} = ρᵈ(Σ_{N-1})`` is the input covariance produced by the last
  update.

A node carries ``B`` covariance blocks (one per target, or per sampled trajectory of a
target); its cost combines the blocks' costs with weights ``β_t / K_t``
(``docs/research/expected-information.md``, ``docs/guide/several-targets.md``).
:class:`Objective` is that cost for one problem (``problem.objective``): the cost of single
blocks, their combination, and whether the input covariance enters.
"""

from __future__ import annotations

import math
import sys
import typing
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from .._validate import FloatArray
from ..errors import ModelError
from ._scan import log_det_spd

__all__ = [
    "BLOCK_COST_PER_DIM",
    "COSTS",
    "CostName",
    "Objective",
    "block_cost_bound",
    "check_cost",
    "check_weights",
    "has_input_term",
    "log_det",
]

CostName = Literal["state", "state+input"]
#: The cost names, in the order of :data:`CostName`.
COSTS: tuple[str, ...] = typing.get_args(CostName)


def check_cost(value: Any, name: str = "problem.cost") -> CostName:
    """``value`` if it is a name of :data:`COSTS`, else a one-line :class:`ModelError`."""
    if value not in COSTS:
        raise ModelError(f"{name} must be one of {COSTS}; got {value!r}")
    return typing.cast(CostName, value)


def has_input_term(cost: str) -> bool:
    """Whether cost ``cost`` includes ``log det Σᵈ_{N-1}`` (eq. ``problem1``), so needs the
    unknown-input estimate."""
    return cost == "state+input"


#: The largest ``|log det S|`` per dimension of a float64 covariance ``S``: ``log det S =
#: 2 Σ_i log L_ii`` for its Cholesky factor ``L``, and every positive double ``x`` has
#: ``|log x| <= 1074 ln 2`` (the smallest is ``2⁻¹⁰⁷⁴``; the largest ``< 2¹⁰²⁴``).
BLOCK_COST_PER_DIM = 2.0 * 1074.0 * math.log(2.0)


def block_cost_bound(n: int, n_d: int) -> float:
    """The largest ``|cost|`` of one block of a target with ``n`` states and ``n_d`` unknown
    inputs under either cost (``log det Σ`` plus, for ``"state+input"``, ``log det Σᵈ``):
    ``(n + n_d)`` times :data:`BLOCK_COST_PER_DIM`."""
    return (n + n_d) * BLOCK_COST_PER_DIM


def check_weights(
    weights: Sequence[float],
    bounds: Sequence[float],
    names: Sequence[str],
    error: type[ModelError] = ModelError,
) -> None:
    """Refuse target weights ``β_t`` with which a weighted cost could overflow.

    A node's cost is ``Σ_t β_t J_t`` with ``|J_t| <= bounds[t]`` (:func:`block_cost_bound`;
    ``J_t`` is a mean over the target's blocks), and the engine subtracts two costs (a gap,
    a lower bound from a cost): both stay finite in float64 iff ``Σ_t β_t bounds[t] <= F / 2``
    with ``F`` the largest double. The weights matter only through their ratios (the plan is
    the same for ``c β``), so a refused set of weights can be scaled down.

    Raises:
        ModelError: (or ``error``) naming the first weight over its share and the largest
            value that works for it with the others as given.
    """
    budget = sys.float_info.max / 2.0
    shares = [w / budget * b for w, b in zip(weights, bounds, strict=True)]  # of the budget
    if math.fsum(shares) <= 1.0:
        return
    i = max(range(len(shares)), key=shares.__getitem__)
    rest = math.fsum(shares[:i] + shares[i + 1 :])
    largest = (1.0 - rest) * budget / bounds[i]
    while largest > 0.0 and largest / budget * bounds[i] + rest > 1.0:  # rounding: an ulp
        largest = math.nextafter(largest, 0.0)
    if largest <= 0.0:
        raise error(
            f"{names[i]}: the weights together are too large: the weighted cost could"
            f" overflow; scale them all down (only their ratios matter)"
        )
    others = " with the other targets' weights as given" if len(weights) > 1 else ""
    raise error(
        f"{names[i]}: {weights[i]:g} is too large: the weighted cost could overflow; the"
        f" largest weight that works{others} is {largest:.4g} (only the weights' ratios"
        " matter: scale them down)"
    )


def log_det(S: FloatArray) -> FloatArray:
    """``log det S`` of covariances ``(..., n, n)`` by Cholesky (``+inf`` where ``S`` is not
    positive definite)."""
    S = np.asarray(S, dtype=np.float64)
    return log_det_spd(S.reshape(-1, *S.shape[-2:])).reshape(S.shape[:-2])


@dataclass(frozen=True, eq=False)
class Objective:
    """The cost of one planning problem over its nodes' covariance blocks.

    Attributes:
        name: the cost's name (:data:`COSTS`).
        block_weights: ``(B,)`` each block's weight: ``β_t / K_t`` for a block of target
            ``t`` with ``K_t`` blocks (the mean over a target's samples, summed over targets
            with weights ``β_t``).
        weighted: whether the blocks are combined by :attr:`block_weights` (several targets,
            or a weight other than 1) rather than by their plain mean.
    """

    name: CostName
    block_weights: FloatArray
    weighted: bool

    @classmethod
    def for_targets(
        cls, name: CostName, weights: Sequence[float], counts: Sequence[int]
    ) -> Objective:
        """The objective ``name`` of targets with weights ``β_t`` and ``K_t`` blocks each."""
        block_weights = np.concatenate(
            [np.full(K, w / K) for K, w in zip(counts, weights, strict=True)]
        )
        block_weights.setflags(write=False)
        return cls(check_cost(name), block_weights, len(weights) > 1 or weights[0] != 1.0)

    @property
    def needs_input_covariance(self) -> bool:
        """Whether the cost includes ``log det Σᵈ_{N-1}`` (eq. ``problem1``)."""
        return has_input_term(self.name)

    def block_cost(self, Sigma: FloatArray, Sigma_input: FloatArray) -> FloatArray:
        """The cost of single blocks: ``log det Σ`` (eq. ``problem_reduce``), plus
        ``log det Σᵈ`` for ``"state+input"`` (eq. ``problem1``); ``(...)`` for ``(..., n,
        n)`` covariances."""
        cost = log_det(Sigma)
        if self.needs_input_covariance:
            cost = cost + log_det(Sigma_input)
        return cost

    def combine(self, costs: FloatArray) -> FloatArray:
        """A node's cost from its blocks' costs ``(..., B)``: their sum weighted by
        :attr:`block_weights` (``Σ_t β_t`` times the mean over target ``t``'s blocks), or
        their plain mean when unweighted."""
        if self.weighted:
            return np.asarray(np.asarray(costs) @ self.block_weights, dtype=np.float64)
        costs = np.asarray(costs, dtype=np.float64)
        if costs.shape[-1] == 1:  # the mean of one block, bit for bit (-0.0 becomes 0.0)
            return costs[..., 0] + 0.0
        return np.asarray(np.mean(costs, axis=-1), dtype=np.float64)

    def node_cost(self, Sigma: FloatArray, Sigma_input: FloatArray) -> FloatArray:
        """The cost of nodes as leaves from their blocks ``Σ_k`` ``(..., B, n, n)`` and
        ``Σᵈ_{k-1}`` ``(..., B, n_d, n_d)``: :meth:`combine` of :meth:`block_cost`, e.g.
        ``(1/B) Σ_i log det Σ_k^(i)`` for one target with ``B`` samples; ``(...)``."""
        return self.combine(self.block_cost(Sigma, Sigma_input))
