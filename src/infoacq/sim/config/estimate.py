"""A cheap estimate of a study's memory and time, to refuse what cannot fit before it starts.

Memory is counted, not guessed: every run keeps, per policy, the episode's arrays (robot,
target and estimated states, covariances, inputs, plan records, measurements; see
:class:`~infoacq.sim.episode.EpisodeResult`), and the study holds all of them while it
assembles the dataset, which is as large again, and then reads it back: the peak is about
:data:`PEAK_COPIES` times the result arrays.

Time is a rough cost model per plan (one plan per policy, run and stage) plus
:data:`SECONDS_PER_STAGE` per stage. Each planner declares its model
(:attr:`~infoacq.planning.PlannerSpec.cost`, :mod:`infoacq.planning.cost`: ``exhaustive``
expands every node of the tree, ``m_r + m_r² + … + m_r^N`` for ``m_r`` distinct controls;
``greedy`` ``N · m_r`` nodes; ``rvi`` and ``anytime`` prune, so theirs is a rough power law in
the horizon, said to be rough in the warning). A planner that
:attr:`~infoacq.planning.PlannerSpec.decomposes_team` is costed with one robot's controls.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ...budget import (
    budget_text,
    detection_search_bytes,
    expansion_bytes,
    format_bytes,
    largest_fitting,
    layer_bytes,
    plan_floor_bytes,
)
from ...errors import ConfigError, ModelError
from ...models.team import control_dim, members
from ...planning.cost import ANYTIME_COST, EXHAUSTIVE_COST, GREEDY_COST, RVI_COST, tree_nodes
from ...planning.registry import planner_spec
from ...planning.tree import CHUNK
from ..world.models import robot_model, sensor_model, target_model, target_models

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
    "PlanMemory",
    "StudyEstimate",
    "check_plan_memory",
    "check_study_size",
    "machine_memory",
    "plan_memory",
    "result_bytes_per_run",
    "study_estimate",
    "tree_nodes",
]

PEAK_COPIES = 3
"""Copies of the result arrays in memory at the peak: the finished runs, the assembled
dataset and the dataset read back from ``results.nc``."""

SECONDS_PER_NODE = EXHAUSTIVE_COST.seconds_per_node
"""Rough wall time of expanding one node of the exhaustive search (its declared
:data:`~infoacq.planning.cost.EXHAUSTIVE_COST`)."""

GREEDY_SECONDS_PER_NODE = GREEDY_COST.seconds_per_node
"""Rough wall time per node of the greedy search (its declared
:data:`~infoacq.planning.cost.GREEDY_COST`)."""

PRUNED_PLAN_COST: dict[str, tuple[float, float]] = {
    "rvi": (RVI_COST.c, RVI_COST.power),
    "anytime": (ANYTIME_COST.c, ANYTIME_COST.power),
}
"""The declared ``c · N^p`` costs of RVI and anytime RVI as ``(c, p)``, for code that read
them here; the estimate reads each planner's :attr:`~infoacq.planning.PlannerSpec.cost`."""

EXHAUSTIVE_NODE_LIMIT = 10**9
"""The most nodes a plan that expands its full tree may have (about half an hour per
exhaustive plan)."""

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
        nodes: search-tree nodes of one plan, by policy name, for the policies whose
            planner expands its full tree (``exhaustive``; ``inf`` beyond ``2**200``).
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


def _control_counts(scenario: Scenario) -> list[int]:
    """Each robot's controls with different successors (one per class of
    ``control_representatives``)."""
    robot = robot_model(scenario)
    return [len(np.unique(r.control_representatives)) for r in members(robot)]


def _distinct_controls(counts: list[int], jointly: bool = True) -> int:
    """``m_r`` from :func:`_control_counts`: a team's joint controls (the product of its
    robots'), or with ``jointly=False`` the most of any one robot's (the searches of a
    planner that :attr:`~infoacq.planning.PlannerSpec.decomposes_team`)."""
    return math.prod(counts) if jointly else max(counts)


def study_estimate(scenario: Scenario) -> StudyEstimate:
    """The memory and rough time of the study ``scenario`` describes (cheap: the models are
    built once for their dimensions; no result is allocated)."""
    runs, steps = scenario.study.runs, scenario.study.steps
    counts = _control_counts(scenario)
    per_plan: dict[str, float] = {}
    nodes: dict[str, float] = {}
    for name in scenario.policy_names:
        p = scenario.policy(name)
        spec = planner_spec(p.method)
        m_r = _distinct_controls(counts, jointly=not spec.decomposes_team)
        opts = dict(p.options)
        per_plan[name] = spec.cost.plan_seconds(p.horizon, m_r, scenario.robot_count, opts)
        full = spec.cost.full_tree_nodes(p.horizon, m_r)
        if full is not None:
            nodes[name] = full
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

    Refused: a peak memory beyond the machine's memory, and a policy whose planner expands
    its full tree (``exhaustive``) when the tree exceeds the planner's node budget (the
    policy's ``options.node_budget``, else the planner's default, at most
    :data:`EXHAUSTIVE_NODE_LIMIT`). The planner refuses such a plan before expanding
    anything, so the study would stop at its first plan; it is refused here, at load.

    Raises:
        ConfigError: with the estimate and how to fix it.
    """
    est = study_estimate(scenario)
    for i, p in enumerate(scenario.policies):
        n = est.nodes.get(p.name)
        if n is not None:
            _check_full_tree(scenario, i, n)
    if not est.fits:
        per_run = result_bytes_per_run(scenario)
        where = "study.steps" if PEAK_COPIES * per_run > est.memory_limit else "study.runs"
        raise ConfigError(
            f"{where}: the study needs about {_size(est.peak_bytes)} of memory"
            f" ({est.runs:,} runs of {_size(per_run)}, {PEAK_COPIES} copies at assembly) but"
            f" the machine has {_size(est.memory_limit)}; reduce study.runs or study.steps"
        )
    return est


def _node_budget(method: str, options: dict[str, object]) -> tuple[float, bool]:
    """``(budget, given)``: the nodes one plan may generate, from the policy's
    ``node_budget`` option (``given``), else the planner's declared default, at most
    :data:`EXHAUSTIVE_NODE_LIMIT` (the limit alone for a planner without the option)."""
    given = options.get("node_budget")
    if isinstance(given, int) and not isinstance(given, bool):
        return float(given), True
    try:
        default = planner_spec(method).default("node_budget")
    except (ModelError, KeyError):  # no such option, or one without a default
        default = None
    if isinstance(default, int) and not isinstance(default, bool):
        return float(min(default, EXHAUSTIVE_NODE_LIMIT)), False
    return float(EXHAUSTIVE_NODE_LIMIT), False


def _check_full_tree(scenario: Scenario, i: int, nodes: float) -> None:
    """Refuse policy ``i`` if the full tree its planner expands, ``nodes = m_r + … +
    m_r^N``, exceeds the node budget in effect (:func:`_node_budget`), with the smallest
    budget that works when it is one a plan may have."""
    p = scenario.policies[i]
    pol = scenario.policy(p.name)
    budget, given = _node_budget(pol.method, dict(p.options))
    if nodes <= budget:
        return
    N = pol.horizon
    m_r = _distinct_controls(
        _control_counts(scenario), not planner_spec(pol.method).decomposes_team
    )
    shorter = _max_horizon(m_r, budget)
    horizon_fix = f", or shorten the horizon to {shorter}" if shorter else ""
    exact = math.isfinite(nodes) and nodes <= EXHAUSTIVE_NODE_LIMIT  # a budget that may be set
    methods = f"method 'rvi' or 'anytime' for policies[{i}]"
    if given:
        fix = (
            f"set node_budget = {int(nodes)} or more (memory grows with it), use {methods}"
            f"{horizon_fix}"
            if exact
            else f"use {methods}{horizon_fix}"
        )
        raise ConfigError(
            f"policies[{i}].options.node_budget: {int(budget):,} is below the"
            f" {_count(nodes, m_r, N)} nodes of an exhaustive plan of horizon {N} (its full"
            f" tree, {m_r} distinct controls), which the planner refuses; {fix}"
        )
    where = f"policies[{i}].horizon" if p.horizon is not None else "planner.horizon"
    fix = (
        f"set policies[{i}].options.node_budget = {int(nodes)} (memory grows with it), "
        if exact
        else ""
    )
    raise ConfigError(
        f"{where}: an exhaustive plan of horizon {N} has {_count(nodes, m_r, N)} nodes"
        f" ({m_r} distinct controls), more than its node budget of {budget:,.0f}, which the"
        f" planner refuses; {fix}use {methods}{horizon_fix}"
    )


@dataclass(frozen=True)
class PlanMemory:
    """A policy's plans measured against its memory budget, before any plan (bytes).

    Attributes:
        floor: what every plan holds (:func:`~infoacq.budget.plan_floor_bytes`).
        first_layer: the floor plus expanding the root (``m_r`` successors, every block).
        full_tree: for a planner that expands its whole tree, the floor plus expanding its
            last stored layer (``m_r^(N-2)`` parents, at most ``node_budget / m_r`` when the
            policy sets one: a larger tree is refused before it is expanded; None for the
            others).
        search: the re-acquisition search's first depth (None without re-acquisition).
        budget: the policy's budget.
    """

    floor: int
    first_layer: int
    full_tree: float | None
    search: int | None
    budget: int


def _plan_sizes(scenario: Scenario, name: str) -> tuple[int, int, int, int, int, int, int]:
    """``(m_r, n_x, blocks-per-sample, n_y, n_d, n_z, single-robot m_r)`` of policy ``name``."""
    pol = scenario.policy(name)
    counts = _control_counts(scenario)
    m_r = _distinct_controls(counts, jointly=not planner_spec(pol.method).decomposes_team)
    robot = robot_model(scenario)
    targets = target_models(scenario)
    n_y = max(t.n_y for t in targets)
    n_d = max(t.n_d for t in targets)
    n_z = int(sensor_model(scenario).n_z)
    return m_r, int(robot.state_dim), len(targets), n_y, n_d, n_z, counts[0]


def plan_memory(
    scenario: Scenario, name: str, *, samples: int | None = None, horizon: int | None = None
) -> PlanMemory:
    """The memory of policy ``name``'s plans that is known before planning (cheap: the
    models are built for their dimensions), with ``samples`` target samples per target and
    horizon ``horizon`` (default: the policy's)."""
    pol = scenario.policy(name)
    m_r, n_x, T, n_y, n_d, n_z, m_one = _plan_sizes(scenario, name)
    B = T * (pol.samples if samples is None else samples)
    N = pol.horizon if horizon is None else horizon
    floor = plan_floor_bytes(N, B)
    first = floor + expansion_bytes(1, m_r, n_x, B, n_y, n_d, n_z, CHUNK)
    full = None
    if planner_spec(pol.method).cost.full_tree_nodes(N, m_r) is not None and N >= 2:
        parents = float(m_r) ** (N - 2)
        budget = dict(pol.options).get("node_budget")
        if isinstance(budget, int) and not isinstance(budget, bool):
            parents = min(parents, budget / m_r)  # a larger tree is refused before expanding
        full = floor + (
            float(expansion_bytes(1, m_r, n_x, B, n_y, n_d, n_z, CHUNK)) * parents
            + float(layer_bytes(1, n_x, B, n_y, n_d)) * parents
        )
    search = (
        detection_search_bytes(m_one, pol.search_particles, int(robot_model(scenario).state_dim))
        if pol.reacquire
        else None
    )
    return PlanMemory(floor, first, full, search, pol.memory)


def check_plan_memory(scenario: Scenario) -> None:
    """Refuse, at load, a policy whose plans cannot fit its memory budget whatever they
    prune (:func:`plan_memory`): the floor of its horizon, the expansion of the root with its
    target samples, a full tree (``exhaustive``) and the re-acquisition search's first depth.
    Each refusal names the key and the largest value that fits (the horizon, the samples, the
    controls, the particles).

    Raises:
        ConfigError: one line, before anything is run.
    """
    for i, p in enumerate(scenario.policies):
        _check_policy_memory(scenario, i, p.horizon is not None, p.name)


def _check_policy_memory(scenario: Scenario, i: int, own_horizon: bool, name: str) -> None:
    """:func:`check_plan_memory` for policy ``i``, ``name`` (``own_horizon``: it sets its
    own horizon)."""
    pol = scenario.policy(name)
    est = plan_memory(scenario, name)
    budget, N = est.budget, pol.horizon
    where = f"policies[{i}].horizon" if own_horizon else "planner.horizon"
    over = f"more than {budget_text(budget)}"
    if est.first_layer > budget:
        sizes = _plan_sizes(scenario, name)
        m_r, T = sizes[0], sizes[2]
        single = plan_memory(scenario, name, samples=1)
        if pol.samples > 1 and single.first_layer <= budget:
            fit = largest_fitting(
                lambda k: plan_memory(scenario, name, samples=k).first_layer, budget, pol.samples
            )
            raise ConfigError(
                f"policies[{i}].samples: {pol.samples} target samples at horizon {N} need about"
                f" {format_bytes(est.first_layer)} before any pruning, {over}; use at most"
                f" {fit} samples, or raise planner.memory"
            )
        if single.floor > budget:
            fit = largest_fitting(lambda n: plan_floor_bytes(n, T), budget, N)
            fix = f"use a horizon of at most {fit}" if fit else "no horizon fits"
            raise ConfigError(
                f"{where}: a plan of horizon {N} holds about {format_bytes(single.floor)}"
                f" whatever it prunes, {over}; {fix}, or raise planner.memory"
            )
        raise ConfigError(
            f"policies[{i}]: expanding the root by its {m_r:,} controls needs about"
            f" {format_bytes(single.first_layer)}, {over}; give the robot fewer controls"
            " (robot.speeds, robot.turn_rates, or fewer robots planned jointly), or raise"
            " planner.memory"
        )
    if est.full_tree is not None and est.full_tree > budget:
        fit = largest_fitting(
            lambda n: plan_memory(scenario, name, horizon=n).full_tree or 0.0, budget, N
        )
        raise ConfigError(
            f"{where}: method {pol.method!r} expands its whole tree, about"
            f" {format_bytes(est.full_tree)} at horizon {N}, {over}; use a horizon of at"
            f" most {fit}, method 'rvi' or 'anytime', or raise planner.memory"
        )
    if est.search is not None and est.search > budget:
        n_x = int(robot_model(scenario).state_dim)
        m_one = _plan_sizes(scenario, name)[6]
        fit = largest_fitting(
            lambda m: detection_search_bytes(m_one, m, n_x), budget, pol.search_particles
        )
        raise ConfigError(
            f"policies[{i}].search_particles: the re-acquisition search's first depth"
            f" needs about {format_bytes(est.search)}, {over}; use at most {fit}"
            " search_particles, or raise planner.memory"
        )


def _max_horizon(m_r: int, limit: float = EXHAUSTIVE_NODE_LIMIT) -> int:
    """The largest horizon whose full tree has at most ``limit`` nodes (0: none)."""
    if m_r <= 1:
        return int(limit) if m_r == 1 else EXHAUSTIVE_NODE_LIMIT
    n = 0
    while tree_nodes(m_r, n + 1) <= limit:
        n += 1
    return n
