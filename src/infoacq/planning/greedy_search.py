"""Greedy planning: minimise the next step's cost, N times (the paper's baseline, Section VI).

At each depth ``k`` the robot takes the control whose successor has the lowest cost as if
the horizon ended at ``k`` (``log det Σ_k``, plus ``log det Σᵈ_{k-1}`` for
``cost="state+input"``); the other successors are discarded.
"""

from __future__ import annotations

import numpy as np

from .cost import GREEDY_COST
from .execution import DEFAULT_EXECUTION, ExecutionOptions
from .layer import Layer
from .options import PlannerSpec
from .problem import PlanningProblem
from .result import Plan
from .tree import SearchCounter, backtrack, expand, root_layer

__all__ = ["SPEC", "greedy"]


def greedy(problem: PlanningProblem, *, execution: ExecutionOptions = DEFAULT_EXECUTION) -> Plan:
    """The greedy plan: ``u_k = argmin_u J_{k+1}(f(x_k, u), ρ_u(Σ_k))`` for ``k = 0..N-1``.

    Args:
        problem: the planning problem.
        execution: how the search runs (:class:`~.execution.ExecutionOptions`).

    Returns:
        A :class:`Plan` with ``method="greedy"``; ``stats.pruned["greedy"]`` counts the
        successors not taken.
    """
    counter = SearchCounter()
    layers: list[Layer] = [root_layer(problem)]
    leaf = layers[0]
    for k in range(1, problem.horizon + 1):
        succ = expand(problem, layers[-1], k, merge=False, execution=execution)
        counter.expanded += len(succ)
        counter.pruned["greedy"] += len(succ) - 1
        best = succ.take([int(np.argmin(succ.cost))])
        if k < problem.horizon:
            layers.append(best)
        else:
            leaf = best
    return backtrack(problem, layers, leaf, method="greedy", stats=counter.stats())


SPEC = PlannerSpec(
    name="greedy",
    function=greedy,
    summary="minimise the next step's cost, N times (the paper's baseline)",
    cost=GREEDY_COST,
)
