"""Anytime Reduced Value Iteration (ARVI; Schlotfeldt, Thakur, Atanasov, Kumar & Pappas,
"Anytime planning for decentralized multirobot active information gathering", IEEE RA-L 2018).

RVI's pruning parameters trade optimality for speed (the suboptimality bound of Theorem 1
grows with ``ε`` and ``δ``). ARVI starts with coarse pruning (large ``ε``, ``δ``), then reruns
RVI with tighter parameters while its budget lasts, always holding the best plan found so
far. Here the schedule is ``(ε₀ sʳ, δ₀ sʳ)`` for ``r = 0..levels-1`` (``s = shrink``, halving
by default), finished by ``ε = δ = 0`` (exact, equal to exhaustive search) if the budget
allows. The greedy plan is the incumbent before the first round, so a valid plan exists
however small the budget. A round that would exceed the node budget or the memory budget
(:mod:`infoacq.budget`), or runs past the time budget, is abandoned.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable

from .._keys import Key
from ..errors import MemoryBudgetError, ModelError
from .cost import ANYTIME_COST
from .execution import DEFAULT_EXECUTION, ExecutionOptions
from .greedy_search import greedy
from .options import MERGE_OPTION, TOL_OPTION, PlannerSpec
from .problem import PlanningProblem
from .reduced_value_iteration import (
    BudgetExhausted,
    SearchBudget,
    check_pruning_parameters,
    rvi_search,
)
from .result import Plan
from .tree import SearchCounter

__all__ = ["ANYTIME_NODE_BUDGET", "SPEC", "anytime", "pruning_schedule"]


#: Default node budget of an anytime search (all rounds together).
ANYTIME_NODE_BUDGET = 200_000


def pruning_schedule(
    epsilon: float, delta: float, shrink: float, levels: int
) -> list[tuple[float, float]]:
    """``[(ε sʳ, δ sʳ) for r < levels] + [(0, 0)]``: ARVI's coarse-to-fine parameters
    (consecutive repeats removed, e.g. when ``ε = δ = 0`` from the start)."""
    sched: list[tuple[float, float]] = []
    for pair in [(epsilon * shrink**r, delta * shrink**r) for r in range(levels)] + [(0.0, 0.0)]:
        if not sched or sched[-1] != pair:
            sched.append(pair)
    return sched


def anytime(
    problem: PlanningProblem,
    *,
    initial_epsilon: float = 1.0,
    initial_delta: float = 4.0,
    shrink: float = 0.5,
    levels: int = 6,
    node_budget: int | None = ANYTIME_NODE_BUDGET,
    time_budget: float | None = None,
    merge: bool = True,
    tol: float = 1e-9,
    on_improve: Callable[[Plan], None] | None = None,
    execution: ExecutionOptions = DEFAULT_EXECUTION,
) -> Plan:
    """Anytime RVI: rounds of RVI with shrinking ``(ε, δ)`` until a budget runs out.

    Args:
        problem: the planning problem.
        initial_epsilon: ``ε`` of the first (coarsest) round (formerly ``epsilon``; that
            name still works through :func:`~.registry.plan` and scenario files, with a
            deprecation warning). ``inf`` keeps ``ε = ∞`` in every round but the exact
            one: rounds of spatial pruning with shrinking ``δ`` (InfoPlanner's ARVI setup).
        initial_delta: ``δ`` of the first round (formerly ``delta``).
        shrink: factor in ``(0, 1)`` applied to ``ε`` and ``δ`` after each round.
        levels: number of rounds before the final exact round (``ε = δ = 0``).
        node_budget: nodes all rounds together may generate (``None``: unlimited); a round
            is abandoned before it would exceed it.
        time_budget: wall-time limit in seconds (``None``: unlimited), checked between
            layers and during pruning.
        merge: merge identical successors.
        tol: relative tolerance of the redundancy test.
        on_improve: called with each plan that improves on the incumbent.
        execution: how the search runs (:class:`~.execution.ExecutionOptions`).

    Returns:
        The best plan found, with ``method="anytime"``; its ``stats`` total all rounds
        (including an abandoned one and the initial greedy plan), ``stats.rounds`` is the
        number of RVI rounds completed and ``stats.epsilon``/``delta`` those of the last
        completed round (NaN if none completed: the plan is then the greedy one).

    Raises:
        ModelError: on invalid parameters.
    """
    eps0, dlt0 = check_pruning_parameters(initial_epsilon, initial_delta)
    if not math.isfinite(dlt0):
        raise ModelError("anytime initial_delta must be finite (it is shrunk each round); got inf")
    # The remaining options are checked by their declarations (as plan() checks them).
    checked = SPEC.check(
        {"shrink": shrink, "levels": levels, "node_budget": node_budget, "time_budget": time_budget}
    )
    s, levels = checked["shrink"], checked["levels"]
    nodes = math.inf if checked["node_budget"] is None else float(checked["node_budget"])
    start = time.perf_counter()
    deadline = math.inf if checked["time_budget"] is None else start + checked["time_budget"]

    best = greedy(problem, execution=execution)
    total = SearchCounter(start=start)
    total.expanded = best.stats.nodes_expanded
    total.pruned.update(best.stats.pruned)
    budget = SearchBudget(nodes=nodes - best.stats.nodes_expanded, deadline=deadline)
    if on_improve is not None:
        on_improve(best)
    rounds = 0
    last = (math.nan, math.nan)
    for eps, dlt in pruning_schedule(eps0, dlt0, s, levels):
        counter = SearchCounter()
        try:
            plan = rvi_search(
                problem,
                eps,
                dlt,
                counter,
                merge=merge,
                tol=tol,
                budget=budget,
                execution=execution,
            )
        except (BudgetExhausted, MemoryBudgetError):  # the best plan so far stands
            total.add(counter)
            break
        total.add(counter)
        rounds += 1
        last = (eps, dlt)
        if plan.cost < best.cost:
            best = plan
            if on_improve is not None:
                on_improve(dataclasses.replace(plan, method="anytime"))
    stats = total.stats(rounds=rounds, epsilon=last[0], delta=last[1])
    return dataclasses.replace(best, stats=stats, method="anytime")


SPEC = PlannerSpec(
    name="anytime",
    function=anytime,
    summary="anytime RVI: rounds of RVI with shrinking (ε, δ) while the budgets last",
    options=(
        Key(
            "float",
            "ε of the first, coarsest round (inf: spatial pruning only until the exact round)",
            name="initial_epsilon",
            low=0.0,
            allow_inf=True,
            aliases=("epsilon",),
        ),
        Key(
            "float",
            "δ of the first round (finite: it is shrunk)",
            name="initial_delta",
            low=0.0,
            aliases=("delta",),
        ),
        Key(
            "float",
            "factor applied to ε and δ after each round",
            name="shrink",
            low=0.0,
            low_open=True,
            high=1.0,
            high_open=True,
        ),
        Key("int", "rounds before the final exact round", name="levels", low=0, high=64),
        Key(
            "int",
            "nodes all rounds together may generate",
            name="node_budget",
            low=1,
            nullable=True,
        ),
        Key(
            "float",
            "wall-time limit in seconds",
            name="time_budget",
            low=0.0,
            low_open=True,
            nullable=True,
        ),
        MERGE_OPTION,
        TOL_OPTION,
        Key(
            "callable",
            "called with each plan that improves on the incumbent",
            name="on_improve",
            nullable=True,
        ),
    ),
    cost=ANYTIME_COST,
    prunes=True,
)
