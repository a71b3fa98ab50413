"""Ranking a problem's first controls by the best plan that starts with each.

A sensor manager asked for its ``k`` best actions (Stone Soup's ``nchoose``) needs more than
one plan: the value of a first control ``u`` is the cost of the best plan that starts with
it, ``Q*(u) = min_{σ: σ_0 = u} J(σ)``. :func:`rank_first_controls` expands the root with the
planners' engine (:func:`~.tree.expand`: every representative control, inadmissible ones
dropped on a map, the same covariance maps and costs as every planner) and plans the remaining
``N − 1`` steps from each child with a registered planner.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any

import numpy as np

from ..errors import ModelError
from ..models.team import control_values
from .execution import DEFAULT_EXECUTION, ExecutionOptions, check_execution
from .problem import PlanningProblem
from .registry import plan as plan_with
from .result import Plan, PlanStats, summed_stats
from .tree import expand, root_layer

__all__ = ["RankedControl", "rank_first_controls"]


@dataclasses.dataclass(frozen=True)
class RankedControl:
    """One first control of :func:`rank_first_controls`'s ranking.

    Attributes:
        control: the first control's index into the robot's controls (a joint control of a
            team).
        value: the cost of that control followed by the planner's plan from where it leads
            (``Q*(u)`` when the planner is exact: ``exhaustive``, ``rvi`` with ``ε = δ = 0``).
        lower_bound: a lower bound on ``Q*(u)`` (the continuation's certificate; ``value``
            itself at ``N = 1``; NaN without certification).
    """

    control: int
    value: float
    lower_bound: float


def _ranking_stats(children: int, plans: list[Plan], seconds: float) -> PlanStats:
    """The statistics of a ranking: the root's children and every continuation's search,
    over the ranking's wall time ``seconds``."""
    total = summed_stats(p.stats for p in plans)
    return dataclasses.replace(
        total,
        nodes_expanded=children + total.nodes_expanded,
        nodes_kept=children + total.nodes_kept,
        seconds=seconds,
    )


def rank_first_controls(
    problem: PlanningProblem,
    method: str,
    *,
    certify: bool = True,
    execution: ExecutionOptions = DEFAULT_EXECUTION,
    **options: Any,
) -> tuple[Plan, list[RankedControl]]:
    """Every distinct first control of ``problem`` with the cost of its best continuation.

    The root is expanded once by the planners' engine (each representative control ``u``:
    ``x_1 = f(x_0, u)``, ``(Σ_1, Σᵈ_0) = ρ(Σ_0)`` at ``x_1`` and the predicted means, every
    target's block), and ``method`` plans the remaining ``N − 1`` steps from each child
    (:meth:`~.problem.PlanningProblem.with_start`; with its certificate if ``certify``). The
    value of ``u`` is the cost of ``u`` followed by that plan: with an exact planner
    (``exhaustive``, ``rvi`` with ``ε = δ = 0``) the best cost achievable after ``u``; with
    RVI ``ε, δ > 0`` the cost of a plan that starts with ``u`` (an upper bound on ``Q*(u)``,
    bounded below by its certificate). ``N = 1``: the child's own cost (exact).

    Args:
        problem: the problem (any robot, team, sensor, targets and map; not target samples).
        method: a registered planner for the continuations.
        certify: attach each continuation's certificate (the rankings' lower bounds).
        execution: how the root's expansion and every continuation run
            (:class:`~.execution.ExecutionOptions`).
        options: the planner's options.

    Returns:
        The plan of the best first control and its continuation (its ``lower_bound`` the
        smallest of the first controls' lower bounds, a lower bound on the optimum; its
        ``stats`` summed over every continuation's search), and a :class:`RankedControl`
        for every admissible first control, best first (ties in the order of ``u``).

    Raises:
        ModelError: for a problem with target samples (a continuation would need the
            samples' tails), or what the planner or the problem refuses.
    """
    if any(t.samples is not None for t in problem.targets):
        raise ModelError(
            "rank_first_controls ranks problems without target samples (a continuation"
            " starts one step later on every sample); plan sampled problems with plan()"
        )
    execution = check_execution(execution)
    start = time.perf_counter()
    root = root_layer(problem)
    children = expand(problem, root, 1, merge=False, execution=execution)
    N = problem.horizon
    y1 = problem.target_means[:, 1]
    continuations: list[Plan] = []
    values = np.array(children.cost, dtype=np.float64)
    bounds = values.copy() if certify else np.full(len(children), math.nan)
    if N > 1:
        rest = dataclasses.replace(problem, horizon=N - 1)
        for i in range(len(children)):
            sub = rest.with_start(children.states[i], children.Sigma[i], y1, problem.k0 + 1)
            cont = plan_with(sub, method, certify=certify, execution=execution, **options)
            continuations.append(cont)
            values[i], bounds[i] = cont.cost, cont.lower_bound
    order = sorted(range(len(children)), key=lambda i: (values[i], int(children.control[i])))
    best = order[0]
    first = int(children.control[best])
    path_Sigma = np.stack([root.Sigma[0], children.Sigma[best]])
    path_inputs = children.Sigma_input[best][None]
    states = np.stack([problem.x0, children.states[best]])
    controls = np.array([first], dtype=np.intp)
    if continuations:
        cont = continuations[best]
        controls = np.concatenate([controls, cont.controls]).astype(np.intp)
        states = np.concatenate([states[:1], cont.states])
        path_Sigma = np.concatenate([path_Sigma[:1], cont.covariances])
        path_inputs = np.concatenate([path_inputs, cont.input_covariances])
    controls.setflags(write=False)
    result = Plan(
        controls=controls,
        control_values=np.concatenate(
            [
                control_values(problem.robot, first)[None],
                *([continuations[best].control_values] if continuations else []),
            ]
        ),
        states=states,
        covariances=path_Sigma,
        input_covariances=path_inputs,
        cost=float(values[best]),
        stats=_ranking_stats(len(children), continuations, time.perf_counter() - start),
        method=method,
        lower_bound=float(np.min(bounds)),  # NaN if any bound is
    )
    ranking = [
        RankedControl(int(children.control[i]), float(values[i]), float(bounds[i])) for i in order
    ]
    return result, ranking
