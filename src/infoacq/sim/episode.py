"""One closed-loop episode of the paper's experiment (Section VI, "Illustrative Simulations").

At every step ``k = 0 … T-1``: the policy's planner plans from the filter's current belief
(never the true target; the target placed along the horizon by the policy's predictor,
over ``samples`` sampled trajectories, or by the re-acquisition search after a miss) and
the first control is applied (receding horizon; ``replan_every`` applies more); the true
target moves under the scenario's unknown inputs; the sensor measures at the true positions
and reports whether it detected the target; the filter updates with ``C`` and ``R`` at its
own prediction (``sensor.report_out_of_range`` and ``sensor.miss`` decide what a miss
gives it). The models are built once per study (:class:`~infoacq.sim.world.World`; pass
``world=``); the random streams of a run (:func:`~infoacq.sim.world.run_streams`) do not
depend on the policy. Each step in full: ``docs/guide/how-it-works.md``, "The closed loop
of one episode".
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, MutableMapping
from dataclasses import dataclass, fields
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from .._validate import FloatArray, implements
from ..errors import ConfigError, ModelError
from ..models.team import (
    block_diagonal,
    control_dim,
    detects_each,
    measurement_rows,
    member_positions,
    member_sensors,
    sensor_states,
    successor,
)
from ..models.team import control_values as control_value_of
from ..models.truth import ReactiveTruth, implied_inputs
from ..planning.receding import RecedingHorizonController
from ..planning.search import detection_search
from .dataset import target_layout
from .scenario import Scenario
from .world import (
    EpisodeWorld,
    RunStreams,
    World,
    build_world,
    episode_world,
    run_streams,
)

__all__ = [
    "ARRAY_FIELDS",
    "EpisodeResult",
    "EpisodeWorld",
    "RunStreams",
    "episode_world",
    "run_episode",
    "run_streams",
]

#: ``planner(problem, method, **options) -> Plan`` (default :func:`infoacq.planning.plan`).
PlannerFn = Callable[..., Any]


@dataclass(frozen=True, eq=False)
class EpisodeResult:
    """The record of one closed-loop episode (``T`` steps).

    Arrays of length ``T + 1`` are indexed by time ``k = 0 … T``; arrays of length ``T`` by
    the step ``j = 0 … T-1`` from ``k = j`` to ``k = j + 1`` (the plan made at ``j``, the
    input ``d_j``, its estimate ``d̂_j`` available at ``j + 1``, the measurement
    ``z_{j+1}``).

    Attributes:
        policy: the policy's name.
        run_index: the Monte-Carlo run.
        robot: ``(T+1, n_x)`` robot states ``x_k``.
        target: ``(T+1, M, n_y)`` true target states ``y_k``.
        estimate: ``(T+1, M, n_y)`` the filter's estimates ``ŷ_k``.
        input_true: ``(T, M, n_d)`` the true unknown inputs ``d_j``.
        input_estimate: ``(T, M, n_d)`` the estimates ``d̂_j`` (NaN for the Kalman baseline).
        Sigma: ``(T+1, M, n_y, n_y)`` the filter's covariances ``Σ_k``.
        Sigma_input: ``(T, M, n_d, n_d)`` input covariances ``Σᵈ_j`` (NaN for Kalman).
        logdet: ``(T+1, M)`` ``log det Σ_k`` (the paper's cost, eq. ``problem_reduce``).
        planned_cost: ``(T,)`` the cost of the plan made at step ``j`` (``Plan.cost``).
        lower_bound: ``(T,)`` the plan's optimality certificate ``Plan.lower_bound`` (a lower
            bound on the optimal planned cost; NaN if the planner did not certify).
        plan_seconds: ``(T,)`` wall time of planning at step ``j``.
        nodes_expanded: ``(T,)`` search-tree nodes expanded at step ``j``.
        in_range: ``(T, M)`` whether the sensor detected the true target at ``z_{j+1}``
            (:meth:`~infoacq.models.sensor_protocol.SensorModel.detects`; within ``max_range`` for
            the range sensor; for a team, whether any robot did).
        controls: ``(T,)`` index of the applied control ``u_j`` in the control set.
        control_values: ``(T, n_u)`` the applied controls (speed, heading in radians).
        measurements: ``(T, M, n_z)`` the measurements ``z_{j+1}`` (a team's stacked).

    The per-target arrays have a target axis after the time axis, of size ``M`` (1 with one
    target; ``[[targets]]`` adds more), in target order; the plan's arrays
    (``planned_cost``: the weighted sum over the targets) and the robot's have none.
    """

    policy: str
    run_index: int
    robot: FloatArray
    target: FloatArray
    estimate: FloatArray
    input_true: FloatArray
    input_estimate: FloatArray
    Sigma: FloatArray
    Sigma_input: FloatArray
    logdet: FloatArray
    planned_cost: FloatArray
    lower_bound: FloatArray
    plan_seconds: FloatArray
    nodes_expanded: NDArray[np.int64]
    in_range: NDArray[np.bool_]
    controls: NDArray[np.int64]
    control_values: FloatArray
    measurements: FloatArray

    @property
    def steps(self) -> int:
        """``T``."""
        return int(self.logdet.shape[0]) - 1

    def to_arrays(self) -> dict[str, NDArray[Any]]:
        """The per-step arrays by field name (no ``policy`` / ``run_index``)."""
        return {name: getattr(self, name) for name in ARRAY_FIELDS}

    @classmethod
    def from_arrays(
        cls,
        arrays: Mapping[str, Any],
        policy: str | None = None,
        run_index: int | None = None,
    ) -> EpisodeResult:
        """Rebuild a result from :meth:`to_arrays` output.

        ``policy`` and ``run_index`` are taken from the arguments, else from 0-d entries of
        the same names in ``arrays``.
        """
        missing = [name for name in ARRAY_FIELDS if name not in arrays]
        if missing:
            raise ConfigError(f"episode arrays lack {missing}; pass the output of to_arrays()")
        if policy is None:
            if "policy" not in arrays:
                raise ConfigError("from_arrays needs the policy name (policy=...)")
            policy = str(np.asarray(arrays["policy"]).item())
        if run_index is None:
            if "run_index" not in arrays:
                raise ConfigError("from_arrays needs the run index (run_index=...)")
            run_index = int(np.asarray(arrays["run_index"]).item())
        values = {name: np.asarray(arrays[name]) for name in ARRAY_FIELDS}
        return cls(policy=policy, run_index=int(run_index), **values)


#: Names of the array fields of :class:`EpisodeResult`, in order.
ARRAY_FIELDS: tuple[str, ...] = tuple(
    f.name for f in fields(EpisodeResult) if f.name not in ("policy", "run_index")
)


def _logdet(S: FloatArray) -> float:
    sign, value = np.linalg.slogdet(S)
    return float(value) if sign > 0 else float("inf")


#: The world of the last scenario run without a prebuilt one (per process): a study's
#: episodes (one task per run, each with its own copy of the scenario) share its models.
_LAST_WORLD: list[World] = []


def _world_for(scenario: Scenario, policy: str, world: World | None) -> World:
    """``world`` if it was built from ``scenario``; else the world of ``scenario`` built at
    most once per process (for all its policies)."""
    if world is None:
        cached = _LAST_WORLD[0] if _LAST_WORLD else None
        if cached is not None and (cached.scenario is scenario or cached.scenario == scenario):
            return cached
        scenario.policy(policy)  # an unknown policy fails before anything is built
        try:
            _LAST_WORLD[:] = [build_world(scenario)]
        except ModelError:  # another policy cannot run here (e.g. rank(C G) < n_d)
            return build_world(scenario, (policy,))
        return _LAST_WORLD[0]
    if world.scenario is not scenario and world.scenario != scenario:
        raise ConfigError(
            "run_episode: the world was built from another scenario; build it with"
            " build_world(scenario) from the scenario you run"
        )
    return world


def _sensor_reading(
    sensor: Any,
    rules: tuple[bool, bool],
    x1: FloatArray,
    y_pred: FloatArray,
    z: FloatArray,
    detected: bool,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(z, C, R)`` a filter processes from one sensor at robot state ``x1`` given its
    prediction ``y_pred`` and the sensor's detection report, under the sensor's miss
    ``rules`` ``(report_misses, predict_on_miss)`` (the miss rules of the module)."""
    report_misses, predict_on_miss = rules
    if report_misses and not detected:
        R_filter = sensor.miss_covariance(x1)
        reading = sensor.measurement(x1, y_pred) if predict_on_miss else z
    else:
        seen = sensor.detected_state(x1, y_pred) if report_misses else y_pred
        R_filter = sensor.noise_covariance(x1, seen)
        reading = z
    C = sensor.observation_matrix(x1, y_pred)
    return sensor.linearized_measurement(x1, y_pred, reading), C, R_filter


def _filter_reading(
    world: World,
    rules: tuple[tuple[bool, bool], ...],
    x1: FloatArray,
    y_pred: FloatArray,
    z: FloatArray,
    detected: NDArray[np.bool_],
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(z, C, R)`` the filter processes at robot state ``x1``: every robot's reading under
    its own detection report ``detected[r]`` and miss rules ``rules[r]``, stacked, ``R``
    block-diagonal (misses per robot; one robot's, its reading)."""
    sensor = world.sensor
    each = zip(
        member_sensors(sensor), sensor_states(sensor, x1), measurement_rows(sensor), strict=True
    )
    parts = [
        _sensor_reading(s, rules[r], xs, y_pred, z[rows], bool(detected[r]))
        for r, (s, xs, rows) in enumerate(each)
    ]
    readings, Cs, Rs = zip(*parts, strict=True)
    return np.concatenate(readings), np.concatenate(Cs, axis=-2), block_diagonal(Rs)


def run_episode(
    scenario: Scenario,
    policy: str,
    run_index: int,
    *,
    planner: PlannerFn | None = None,
    world: World | None = None,
    timings: MutableMapping[str, float] | None = None,
) -> EpisodeResult:
    """Run policy ``policy`` in closed loop on run ``run_index`` of ``scenario``.

    Args:
        scenario: the resolved scenario (``study.steps`` steps, ``study.seed``).
        policy: a policy name of the scenario (e.g. ``"greedy"``, ``"rvi"``,
            ``"rvi-kalman"``).
        run_index: the Monte-Carlo run (with ``study.seed``, fixes all randomness).
        planner: ``planner(problem, method, **options) -> Plan`` in place of
            :func:`infoacq.planning.plan` with its certificate (see
            :class:`~infoacq.planning.receding.RecedingHorizonController`).
        world: the scenario's models built once (:func:`~infoacq.sim.world.build_world`);
            default: built once per process for the scenario (all its policies).
        timings: if given, wall seconds are added under ``"search"`` (the planner),
            ``"certificate"``, ``"filter"`` and ``"reacquisition"`` (the re-acquisition
            search, sampling included; light instrumentation for benchmarks).

    Returns:
        The episode's record; deterministic given ``(study.seed, run_index)`` except for
        ``plan_seconds``.

    Raises:
        ConfigError: for an unknown policy, or a world built from another scenario.
        PlanningError: if a planner exceeds its budget.
    """
    world = _world_for(scenario, policy, world)
    setup = world.setup(policy)
    pol = setup.policy
    draw = world.draw(run_index)
    prediction = run_streams(scenario.study.seed, run_index).prediction
    controller = RecedingHorizonController(
        setup.template, pol.method, certify=pol.certify, planner=planner, **setup.options
    )
    estimators, predictors = setup.estimators, setup.predictors
    records_input = setup.filter.estimates_input
    targets, robot, sensor = world.targets, world.robot, world.sensor
    M = len(targets)  # targets tracked
    T = scenario.study.steps
    n_x, n_y, n_d = robot.state_dim, targets[0].n_y, targets[0].n_d
    n_u = control_dim(robot)
    rules = world.miss_rules

    x = np.empty((T + 1, n_x))
    y_hat = np.empty((T + 1, M, n_y))
    Sigma = np.empty((T + 1, M, n_y, n_y))
    d_hat = np.full((T, M, n_d), np.nan)
    Sigma_d = np.full((T, M, n_d, n_d), np.nan)
    logdet = np.empty((T + 1, M))
    planned = np.empty(T)
    lower = np.full(T, np.nan)
    seconds = np.empty(T)
    nodes = np.empty(T, dtype=np.int64)
    detected = np.empty((T, M), dtype=bool)
    controls = np.empty(T, dtype=np.int64)
    control_values = np.empty((T, n_u))
    z_all = np.empty((T, M, sensor.n_z))

    x[0] = draw.start
    draws = draw.targets
    truth = np.stack([d.target for d in draws], axis=1)  # (T + 1, M, n_y)
    # targets that react to the robots, stepped here (their rows after 0 are NaN till then)
    reacting = [cast(ReactiveTruth, m) if implements(m, ReactiveTruth) else None for m in targets]
    obstacles = setup.template.obstacles
    beliefs, forecasts = [], []
    shared = [p is e for p, e in zip(predictors, estimators, strict=True)]
    for t, d in enumerate(draws):
        y_hat[0, t] = d.estimate0
        Sigma[0, t] = d.Sigma0
        beliefs.append(estimators[t].initial_belief(d.estimate0, d.Sigma0))
        forecasts.append(
            beliefs[t] if shared[t] else predictors[t].initial_belief(d.estimate0, d.Sigma0)
        )
        logdet[0, t] = _logdet(Sigma[0, t])
    pending: list[int] = []  # the current plan's controls still to apply (replan_every > 1)

    for k in range(T):
        # 1. Plan against the filters' covariances, each target placed by its predictor (its
        # mean path, or trajectories sampled from its belief); after a miss, search for the
        # target instead if the policy re-acquires (one target). Apply the first control.
        t0 = time.perf_counter()
        searching = pol.reacquire and k > 0 and not detected[k - 1, 0]
        if searching:
            particles = predictors[0].sample_trajectories(
                forecasts[0], k, pol.search_horizon, pol.search_particles, prediction
            )
            search = detection_search(
                robot,
                x[k],
                sensor,
                particles,
                pol.search_horizon,
                target_position=cast(tuple[int, int], target_layout(targets[0])[0]),
                obstacles=setup.template.obstacles,
            )
            u = int(search.controls[0])
            planned[k] = lower[k] = np.nan
            nodes[k] = int(search.nodes_expanded)
            pending = []
        elif pending:  # the rest of the last plan
            u = pending.pop(0)
            planned[k] = lower[k] = np.nan
            nodes[k] = 0
        else:
            samples = [
                predictors[t].sample_trajectories(
                    forecasts[t], k, pol.horizon, pol.samples, prediction
                )
                if pol.samples > 1
                else None
                for t in range(M)
            ]
            means = np.stack([f.state for f in forecasts])
            u, result = controller.next_control(
                x[k], Sigma[k], means, k, None if pol.samples == 1 else samples
            )
            pending = [int(c) for c in result.controls[1 : pol.replan_every]]
            planned[k] = float(result.cost)
            lower[k] = float(result.lower_bound)
            nodes[k] = int(result.stats.nodes_expanded)
        seconds[k] = time.perf_counter() - t0
        controls[k] = u
        control_values[k] = control_value_of(robot, u)
        x[k + 1] = successor(robot, x[k], u)
        x1 = x[k + 1]

        t_filter = time.perf_counter()
        robots_k = member_positions(robot, x[k]) if any(reacting) else np.empty((0, 2))
        for t in range(M):
            # 2-3. The true target has moved (precomputed, or reacting to the robots at step
            # k); measure at the true positions.
            react = reacting[t]
            if react is not None:
                noise_k = cast(FloatArray, draws[t].motion_noise)[k]
                truth[k + 1, t] = react.react(truth[k, t], k, robots_k, obstacles, noise_k)
            y1 = truth[k + 1, t]
            R_true = sensor.noise_covariance(x1, y1)
            z = sensor.measurement(x1, y1) + np.linalg.cholesky(R_true) @ draws[t].noise[k]
            z_all[k, t] = z
            seen = detects_each(sensor, x1, y1)  # each robot's
            detected[k, t] = bool(seen.any())

            # 4. The filter (and a separate predictor) update with C and R at their own
            # predictions (or a reported miss).
            A, _, _ = targets[t].matrices(k)
            beliefs[t], step = estimators[t].update_belief(
                beliefs[t], *_filter_reading(world, rules, x1, A @ beliefs[t].state, z, seen), k
            )
            if shared[t]:
                forecasts[t] = beliefs[t]
            else:
                forecasts[t], _ = predictors[t].update_belief(
                    forecasts[t],
                    *_filter_reading(world, rules, x1, A @ forecasts[t].state, z, seen),
                    k,
                )
            if records_input:
                d_hat[k, t] = step.input_estimate
                Sigma_d[k, t] = step.input_covariance
            y_hat[k + 1, t] = step.state
            Sigma[k + 1, t] = step.covariance
            logdet[k + 1, t] = _logdet(Sigma[k + 1, t])
        if timings is not None and searching:
            timings["reacquisition"] = timings.get("reacquisition", 0.0) + seconds[k]
        elif timings is not None:
            timings["search"] = timings.get("search", 0.0) + controller.last_search_seconds
            timings["certificate"] = (
                timings.get("certificate", 0.0) + controller.last_certificate_seconds
            )
            timings["filter"] = timings.get("filter", 0.0) + (time.perf_counter() - t_filter)

    inputs = np.stack([d.inputs for d in draws], axis=1)
    for t, react in enumerate(reacting):
        if react is not None:
            inputs[:, t] = implied_inputs(targets[t], truth[:, t])
    return EpisodeResult(
        policy=pol.name,
        run_index=int(run_index),
        robot=x,
        target=truth,
        estimate=y_hat,
        input_true=inputs,
        input_estimate=d_hat,
        Sigma=Sigma,
        Sigma_input=Sigma_d,
        logdet=logdet,
        planned_cost=planned,
        lower_bound=lower,
        plan_seconds=seconds,
        nodes_expanded=nodes,
        in_range=detected,
        controls=controls,
        control_values=control_values,
        measurements=z_all,
    )
