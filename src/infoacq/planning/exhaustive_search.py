"""Exhaustive search: forward value iteration over the whole tree, no pruning (exact optimum).

Every node is expanded by every representative control for ``N`` layers (identical
successors are merged, which never changes the optimum); the cheapest leaf is returned. The
tree has up to ``Σ_{k=1}^{N} m_r^k`` nodes (``m_r`` representative controls), so the search
refuses, before expanding anything, when that exceeds ``node_budget``.
"""

from __future__ import annotations

from .._keys import Key
from ..errors import PlanningError
from .cost import EXHAUSTIVE_COST
from .execution import DEFAULT_EXECUTION, ExecutionOptions
from .layer import Layer
from .options import MERGE_OPTION, PlannerSpec
from .problem import PlanningProblem
from .result import Plan
from .tree import SearchCounter, backtrack, best_successor, expand_counted, root_layer

__all__ = ["EXHAUSTIVE_NODE_BUDGET", "SPEC", "exhaustive", "tree_size"]


#: Default maximum number of nodes an exhaustive search may generate.
EXHAUSTIVE_NODE_BUDGET = 2_000_000


def tree_size(branching: int, horizon: int) -> int:
    """``Σ_{k=1}^{N} b^k``: nodes of a full tree of branching ``b`` and depth ``N``."""
    return sum(branching**k for k in range(1, horizon + 1))


def exhaustive(
    problem: PlanningProblem,
    *,
    node_budget: int = EXHAUSTIVE_NODE_BUDGET,
    merge: bool = True,
    execution: ExecutionOptions = DEFAULT_EXECUTION,
) -> Plan:
    """The optimal plan of the problem's cost, by exhaustive forward value iteration.

    Args:
        problem: the planning problem.
        node_budget: the most nodes the search may generate; checked against the full tree
            size ``Σ_{k=1}^{N} m_r^k`` before expanding anything.
        merge: merge identical successors (never changes the result; off for testing).
        execution: how the search runs (:class:`~.execution.ExecutionOptions`).

    Returns:
        A :class:`Plan` with ``method="exhaustive"``.

    Raises:
        PlanningError: if the tree exceeds ``node_budget``.
        ModelError: if ``node_budget`` is not a positive integer.
    """
    node_budget = SPEC.check({"node_budget": node_budget})["node_budget"]
    m = int(problem.representative_controls.shape[0])
    needed = tree_size(m, problem.horizon)
    if needed > node_budget:
        raise PlanningError(
            f"exhaustive search with horizon N={problem.horizon} and {m} distinct controls needs"
            f" up to {needed:,} nodes but node_budget is {node_budget:,}; pass"
            f" node_budget={needed} (memory grows with it), shorten the horizon, or use"
            " method='rvi' / 'anytime'"
        )
    counter = SearchCounter()
    layers: list[Layer] = [root_layer(problem)]
    for k in range(1, problem.horizon):
        layers.append(
            expand_counted(problem, layers[-1], k, counter, merge=merge, execution=execution)
        )
    leaf = best_successor(problem, layers[-1], problem.horizon, counter, execution=execution)
    return backtrack(problem, layers, leaf, method="exhaustive", stats=counter.stats())


SPEC = PlannerSpec(
    name="exhaustive",
    function=exhaustive,
    summary="forward value iteration without pruning: the exact optimum",
    options=(
        Key("int", "the most tree nodes the search may generate", name="node_budget", low=1),
        MERGE_OPTION,
    ),
    cost=EXHAUSTIVE_COST,
)
