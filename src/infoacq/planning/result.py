"""The result every planner returns: a :class:`Plan` (the controls, the trajectory and the
covariances it predicts, its cost) with its search statistics (:class:`PlanStats`), and
:func:`plan_to_dict`, its JSON form."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._validate import FloatArray

__all__ = [
    "IntArray",
    "Plan",
    "PlanStats",
    "plan_to_dict",
    "summed_stats",
]


IntArray = NDArray[np.intp]


@dataclass(frozen=True)
class PlanStats:
    """What a search did.

    ``nodes_expanded == nodes_kept + sum(pruned.values())`` always holds.

    Attributes:
        nodes_expanded: successor nodes generated (one per parent and representative control),
            over all layers (and all rounds, for anytime planning).
        nodes_kept: generated nodes that were not discarded.
        pruned: nodes discarded, by rule: ``"merged"`` (identical to a cheaper node),
            ``"redundant"`` (ε-algebraically redundant w.r.t. δ-crossing kept nodes),
            ``"greedy"`` (not the best successor of a greedy step).
        redundancy_checks: redundancy tests run, keyed by the path that decided them
            (:attr:`~infoacq.planning.redundancy.RedundancyDecision.method`); nodes that RVI's
            compiled scan finds dominated by a single kept node count as ``"dominance"``, the
            path of the exact test that would have decided them.
        seconds: wall time of the search.
        rounds: search rounds run to completion (anytime planning; 1 otherwise).
        epsilon: the ε of the (last completed) pruning round; NaN if no pruning was used.
        delta: the δ of the (last completed) pruning round; NaN if no pruning was used.
    """

    nodes_expanded: int
    nodes_kept: int
    pruned: Mapping[str, int]
    redundancy_checks: Mapping[str, int]
    seconds: float
    rounds: int = 1
    epsilon: float = math.nan
    delta: float = math.nan


def summed_stats(stats: Iterable[PlanStats]) -> PlanStats:
    """The statistics of several searches as one: node counts, pruned nodes and redundancy
    checks (by rule and path, keys sorted) and seconds summed; ``rounds`` the most of any,
    ``epsilon`` and ``delta`` the first's (NaN for none; callers that know better replace
    them)."""
    all_stats = list(stats)
    pruned: dict[str, int] = {}
    checks: dict[str, int] = {}
    for st in all_stats:
        for key, v in st.pruned.items():
            pruned[key] = pruned.get(key, 0) + v
        for key, v in st.redundancy_checks.items():
            checks[key] = checks.get(key, 0) + v
    return PlanStats(
        nodes_expanded=sum(st.nodes_expanded for st in all_stats),
        nodes_kept=sum(st.nodes_kept for st in all_stats),
        pruned=dict(sorted(pruned.items())),
        redundancy_checks=dict(sorted(checks.items())),
        seconds=sum(st.seconds for st in all_stats),
        rounds=max((st.rounds for st in all_stats), default=1),
        epsilon=all_stats[0].epsilon if all_stats else math.nan,
        delta=all_stats[0].delta if all_stats else math.nan,
    )


@dataclass(frozen=True, eq=False)
class Plan:
    """An open-loop plan ``σ = (u_0, ..., u_{N-1})`` and the trajectory it predicts.

    Attributes:
        controls: ``(N,)`` indices into the robot's control set ``U``.
        control_values: ``(N, n_u)`` the controls themselves.
        states: ``(N + 1, n_x)`` robot states ``x_0..x_N``.
        covariances: ``(N + 1, B, n_y, n_y)`` the blocks of the target covariances
            ``Σ_0..Σ_N`` (:attr:`PlanningProblem.block_slices`: one per target, or per sampled
            trajectory of a target).
        input_covariances: ``(N, B, n_d, n_d)`` input covariances ``Σᵈ_0..Σᵈ_{N-1}`` (NaN
            with the Kalman filter), per block.
        cost: the problem's cost of this plan (see :class:`PlanningProblem`; the mean over
            target samples, if any).
        stats: search statistics.
        method: the planner that produced it.
        lower_bound: a lower bound on the optimal cost, if known (NaN otherwise).
    """

    controls: IntArray
    control_values: FloatArray
    states: FloatArray
    covariances: FloatArray
    input_covariances: FloatArray
    cost: float
    stats: PlanStats
    method: str
    lower_bound: float = math.nan

    @property
    def horizon(self) -> int:
        """``N``."""
        return int(self.controls.shape[0])

    @property
    def gap_certificate(self) -> float:
        """``cost − lower_bound``: how far from optimal this plan can be (NaN if no bound)."""
        return float(self.cost - self.lower_bound)


def _json_value(x: Any) -> Any:
    """Nested lists of floats with NaN and infinities as ``None`` (strict JSON)."""
    arr = np.asarray(x, dtype=np.float64)
    if arr.ndim == 0:
        v = float(arr)
        return v if math.isfinite(v) else None
    return [_json_value(a) for a in arr]


def plan_to_dict(plan: Plan) -> dict[str, Any]:
    """A JSON-ready dictionary of a plan (NaN and infinities become ``None``)."""
    s = plan.stats
    return {
        "method": plan.method,
        "controls": [int(u) for u in plan.controls],
        "control_values": _json_value(plan.control_values),
        "states": _json_value(plan.states),
        "covariances": _json_value(plan.covariances),
        "input_covariances": _json_value(plan.input_covariances),
        "cost": _json_value(plan.cost),
        "lower_bound": _json_value(plan.lower_bound),
        "gap_certificate": _json_value(plan.gap_certificate),
        "nodes_expanded": int(s.nodes_expanded),
        "nodes_kept": int(s.nodes_kept),
        "pruned": {k: int(v) for k, v in s.pruned.items()},
        "redundancy_checks": {k: int(v) for k, v in s.redundancy_checks.items()},
        "seconds": float(s.seconds),
        "rounds": int(s.rounds),
        "epsilon": _json_value(s.epsilon),
        "delta": _json_value(s.delta),
    }
