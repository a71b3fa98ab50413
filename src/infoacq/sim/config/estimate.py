"""A cheap estimate of a study's memory and time, to refuse what cannot fit before it starts.

Memory is counted, not guessed: every run keeps, per policy, the episode's arrays (robot,
target and estimated states, covariances, inputs, plan records, measurements; see
:class:`~infoacq.sim.episode.EpisodeResult`), and the study holds all of them while it
assembles the dataset, which is as large again, and then reads it back: the peak is about
:data:`PEAK_COPIES` times the result arrays.

Time is a rough cost model per plan (one plan per policy, run and stage), measured on the
paper's scenario on a 2-core machine, plus :data:`SECONDS_PER_STAGE` per stage:

* ``exhaustive`` expands every node of the tree, ``m_r + m_r² + … + m_r^N`` for ``m_r``
  distinct controls (controls with identical successors count once), about
  :data:`SECONDS_PER_NODE` each;
* ``greedy`` expands ``N · m_r`` nodes (:data:`GREEDY_SECONDS_PER_NODE`);
* ``rvi`` and ``anytime`` prune, so their cost depends on the problem: a rough power law
  in the horizon (:data:`PRUNED_PLAN_COST`), said to be rough in the warning.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ...errors import ConfigError
from ...models.team import control_dim, members
from ..world.models import robot_model, sensor_model, target_model

if TYPE_CHECKING:
    from .scenario import Scenario

__all__ = [
    "EXHAUSTIVE_NODE_LIMIT",
    "GREEDY_SECONDS_PER_NODE",
    "PEAK_COPIES",
    "PRUNED_PLAN_COST",
    "SECONDS_PER_NODE",
    "SECONDS_PER_STAGE",
    "WARN_SECONDS",
    "StudyEstimate",
    "check_study_size",
    "machine_memory",
    "result_bytes_per_run",
    "study_estimate",
    "tree_nodes",
]

PEAK_COPIES = 3
"""Copies of the result arrays in memory at the peak: the finished runs, the assembled
dataset and the dataset read back from ``results.nc``."""

SECONDS_PER_NODE = 2e-6
"""Rough wall time of expanding one node of the exhaustive search (a covariance update
and its cost in a compiled batch; measured 1.2-1.3 µs)."""

GREEDY_SECONDS_PER_NODE = 4e-5
"""Rough wall time per node of the greedy search (``N · m_r`` nodes, one step at a time)."""

PRUNED_PLAN_COST: dict[str, tuple[float, float]] = {"rvi": (1e-4, 2.5), "anytime": (2e-4, 2.5)}
"""Rough wall time ``c · N^p`` of one plan of the pruning planners, as ``(c, p)`` (fitted
to the paper's scenario at N = 5 … 50; rough: it depends on how much the problem lets them
prune). Other methods are costed like ``anytime``."""

EXHAUSTIVE_NODE_LIMIT = 10**9
"""The most nodes an exhaustive plan may have (about half an hour per plan)."""

SECONDS_PER_STAGE = 5e-3
"""Rough wall time of one stage besides its plan (filter update, simulation, records)."""

WARN_SECONDS = 3600.0
"""Studies estimated to take longer than this get a warning (:attr:`StudyEstimate.warning`)."""

_FALLBACK_MEMORY = 8 * 2**30


def machine_memory() -> int:
    """The machine's physical memory in bytes (8 GiB if the system does not say)."""
    try:
        pages, size = os.sysconf("SC_PHYS_PAGES"), os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, ValueError, OSError):
        return _FALLBACK_MEMORY
    return int(pages * size) if pages > 0 and size > 0 else _FALLBACK_MEMORY


def tree_nodes(m_r: int, horizon: int) -> float:
    """``m_r + m_r² + … + m_r^N``: the nodes of the full search tree (exact while it has
    fewer than ``2**200`` nodes, ``inf`` beyond: a huge horizon costs no huge integer)."""
    if m_r <= 1:
        return float(horizon * m_r)
    if (horizon + 1) * math.log2(m_r) > 200:
        return math.inf
    return float((m_r ** (horizon + 1) - m_r) // (m_r - 1))


def _count(nodes: float, m_r: int, horizon: int) -> str:
    """``nodes`` in words; beyond float range as a power of ten from ``m_r^N``."""
    if math.isfinite(nodes):
        return f"{nodes:.3g}"
    return f"about 10^{horizon * math.log10(m_r):.4g}"


def result_bytes_per_run(scenario: Scenario) -> int:
    """Bytes of one run's result arrays, all policies (the fields of ``EpisodeResult``:
    ``T + 1`` states and covariances, ``T`` inputs, plan records and measurements), with the
    dimensions of the scenario's models."""
    T = scenario.study.steps
    robot, target = robot_model(scenario), target_model(scenario)
    n_x, n_u = robot.state_dim, control_dim(robot)
    n_y, n_d = target.n_y, target.n_d
    n_z = sensor_model(scenario).n_z
    f64, i64, b8 = 8, 8, 1
    per_step = (T + 1) * (n_x + 2 * n_y + n_y * n_y + 1) + T * (  # states, Σ, log det
        2 * n_d + n_d * n_d + 3 + n_u + n_z  # d, d̂, Σᵈ, planned/lower/seconds, u, z
    )
    per_policy = per_step * f64 + T * (2 * i64 + b8)  # nodes, controls, in_range
    return per_policy * len(scenario.policies)


@dataclass(frozen=True)
class StudyEstimate:
    """What a study will cost, estimated before it starts.

    Attributes:
        runs: Monte-Carlo runs.
        plans: plans made (policies × runs × steps).
        result_bytes: bytes of all runs' result arrays (``results.nc`` before compression).
        peak_bytes: estimated peak memory (:data:`PEAK_COPIES` × ``result_bytes``).
        seconds: rough estimated wall time on one worker.
        plan_seconds: rough estimated time of one plan, by policy name.
        nodes: search-tree nodes of one exhaustive plan, by policy name (exhaustive only;
            ``inf`` beyond ``2**200``).
        memory_limit: the machine's physical memory in bytes.
    """

    runs: int
    plans: int
    result_bytes: int
    peak_bytes: int
    seconds: float
    plan_seconds: dict[str, float]
    nodes: dict[str, float]
    memory_limit: int

    @property
    def fits(self) -> bool:
        """Whether the peak memory fits in the machine's memory."""
        return self.peak_bytes <= self.memory_limit

    @property
    def warning(self) -> str | None:
        """A one-line warning when the study will take hours (``None`` otherwise)."""
        if self.seconds <= WARN_SECONDS:
            return None
        return (
            f"this study may take about {_duration(self.seconds)} on one worker ({self.plans:,}"
            " plans; a rough estimate); use --workers, fewer runs or steps, or a shorter horizon"
        )

    def summary(self) -> str:
        """One line: plans, memory and time."""
        return (
            f"{self.plans:,} plans, about {_size(self.peak_bytes)} of memory and"
            f" {_duration(self.seconds)} (rough)"
        )


def _size(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if n < 1024 or unit == "PiB":
            return f"{n:.3g} {unit}"
        n /= 1024
    raise AssertionError("unreachable")


def _duration(seconds: float) -> str:
    for unit, size in (("days", 86400.0), ("hours", 3600.0), ("minutes", 60.0)):
        if seconds >= size:
            return f"{seconds / size:.3g} {unit}"
    return f"{seconds:.3g} s"


def _distinct_controls(scenario: Scenario, jointly: bool = True) -> int:
    """``m_r``: the robot's controls with different successors (one per class of
    ``control_representatives``); a team's joint controls (the product of its robots'), or
    with ``jointly=False`` the most of any one robot's (coordinate descent's searches)."""
    robot = robot_model(scenario)
    counts = [len(np.unique(r.control_representatives)) for r in members(robot)]
    return math.prod(counts) if jointly else max(counts)


def _plan_cost(method: str, horizon: int, m_r: int, options: Mapping[str, object]) -> float:
    """Rough seconds of one plan of ``method`` at horizon ``N`` with ``m_r`` distinct
    controls (a ``node_budget`` / ``time_budget`` option caps it)."""
    if method == "exhaustive":
        nodes = tree_nodes(m_r, horizon)
        budget = options.get("node_budget")
        if isinstance(budget, int):
            nodes = min(nodes, budget)
        return nodes * SECONDS_PER_NODE
    if method == "greedy":
        return horizon * m_r * GREEDY_SECONDS_PER_NODE
    c, power = PRUNED_PLAN_COST.get(method, PRUNED_PLAN_COST["anytime"])
    cost = c * float(horizon) ** power
    budget = options.get("time_budget")
    return min(cost, float(budget)) if isinstance(budget, int | float) else cost


def study_estimate(scenario: Scenario) -> StudyEstimate:
    """The memory and rough time of the study ``scenario`` describes (cheap: the models are
    built once for their dimensions; no result is allocated)."""
    runs, steps = scenario.study.runs, scenario.study.steps
    m_r = _distinct_controls(scenario)
    per_plan: dict[str, float] = {}
    nodes: dict[str, float] = {}
    for name in scenario.policy_names:
        p = scenario.policy(name)
        opts = dict(p.options)
        if p.method == "coordinate_descent":  # one RVI search per robot and round
            rounds = opts.get("rounds", 1)
            searches = scenario.robot_count * (rounds if isinstance(rounds, int) else 1)
            one = _plan_cost("rvi", p.horizon, _distinct_controls(scenario, jointly=False), opts)
            per_plan[name] = searches * one
        else:
            per_plan[name] = _plan_cost(p.method, p.horizon, m_r, opts)
        if p.method == "exhaustive":
            nodes[name] = tree_nodes(m_r, p.horizon)
    result = result_bytes_per_run(scenario) * runs
    return StudyEstimate(
        runs=runs,
        plans=runs * steps * len(per_plan),
        result_bytes=result,
        peak_bytes=PEAK_COPIES * result,
        seconds=runs * steps * sum(c + SECONDS_PER_STAGE for c in per_plan.values()),
        plan_seconds=per_plan,
        nodes=nodes,
        memory_limit=machine_memory(),
    )


def check_study_size(scenario: Scenario) -> StudyEstimate:
    """:func:`study_estimate`, refusing a study that cannot fit or cannot finish.

    Refused: a peak memory beyond the machine's memory, and an exhaustive policy whose tree
    exceeds :data:`EXHAUSTIVE_NODE_LIMIT` nodes (without a smaller ``node_budget``).

    Raises:
        ConfigError: with the estimate and how to fix it.
    """
    est = study_estimate(scenario)
    for i, p in enumerate(scenario.policies):
        n = est.nodes.get(p.name)
        budget = dict(p.options).get("node_budget")
        if n is not None and n > EXHAUSTIVE_NODE_LIMIT and not isinstance(budget, int):
            horizon = scenario.policy(p.name).horizon
            m_r = _distinct_controls(scenario)
            where = f"policies[{i}].horizon" if p.horizon is not None else "planner.horizon"
            raise ConfigError(
                f"{where}: an exhaustive plan of horizon {horizon} has {_count(n, m_r, horizon)}"
                f" nodes ({m_r} distinct controls; more than {EXHAUSTIVE_NODE_LIMIT:.0e});"
                f" use method 'rvi' or 'anytime' for policies[{i}], a horizon of at most"
                f" {_max_horizon(m_r)}, or set its options.node_budget"
            )
    if not est.fits:
        per_run = result_bytes_per_run(scenario)
        where = "study.steps" if PEAK_COPIES * per_run > est.memory_limit else "study.runs"
        raise ConfigError(
            f"{where}: the study needs about {_size(est.peak_bytes)} of memory"
            f" ({est.runs:,} runs of {_size(per_run)}, {PEAK_COPIES} copies at assembly) but"
            f" the machine has {_size(est.memory_limit)}; reduce study.runs or study.steps"
        )
    return est


def _max_horizon(m_r: int) -> int:
    """The largest horizon whose exhaustive tree has at most the node limit."""
    if m_r <= 1:
        return EXHAUSTIVE_NODE_LIMIT
    n = 1
    while tree_nodes(m_r, n + 1) <= EXHAUSTIVE_NODE_LIMIT:
        n += 1
    return n
