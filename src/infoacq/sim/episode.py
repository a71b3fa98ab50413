"""One closed-loop episode of the paper's experiment (Section VI, "Illustrative Simulations").

At every step ``k = 0 … T-1``: the policy's planner plans from the filter's current belief
(never the true target; the target placed along the horizon by the policy's predictor,
over ``samples`` sampled trajectories, or by the re-acquisition search after a miss) and
the first control is applied (receding horizon; ``replan_every`` applies more); the true
target moves under the scenario's unknown inputs; the sensor measures at the true positions
and reports whether it detected the target; the filter updates with ``C`` and ``R`` at its
own prediction (``sensor.report_out_of_range`` and ``sensor.miss`` decide what a miss
gives it). :class:`Episode` is that loop without its planner (pose a run, then step it one
control at a time); :func:`run_episode` plans every control and steps it, as the Gymnasium
environments of :mod:`infoacq.envs` step it with an agent's controls. The models are built
once per study (:class:`~infoacq.sim.world.World`; pass ``world=``); the random streams of
a run (:func:`~infoacq.sim.world.run_streams`) do not depend on the policy. Each step in
full: ``docs/guide/how-it-works.md``, "The closed loop of one episode".
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, MutableMapping
from dataclasses import dataclass, fields
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from .._validate import FloatArray, implements
from ..budget import using_memory
from ..errors import ConfigError, ModelError
from ..models.team import (
    block_diagonal,
    control_counts,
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
from .scenario import ResolvedPolicy, Scenario
from .world import (
    EpisodeWorld,
    PolicySetup,
    RunStreams,
    World,
    build_world,
    episode_world,
    run_streams,
)

__all__ = [
    "ARRAY_FIELDS",
    "Decision",
    "Episode",
    "EpisodeResult",
    "EpisodeWorld",
    "PolicyPlanner",
    "RunStreams",
    "episode_world",
    "robot_readings",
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
    parts = robot_readings(world, rules, x1, y_pred, z, detected)
    readings, Cs, Rs = zip(*parts, strict=True)
    return np.concatenate(readings), np.concatenate(Cs, axis=-2), block_diagonal(Rs)


def robot_readings(
    world: World,
    rules: tuple[tuple[bool, bool], ...],
    x1: FloatArray,
    y_pred: FloatArray,
    z: FloatArray,
    detected: NDArray[np.bool_],
) -> list[tuple[FloatArray, FloatArray, FloatArray]]:
    """Per robot ``r``, the reading ``(z_r, C_r, R_r)`` a filter processes from its sensor
    at robot state ``x1`` (the team's), given the filter's prediction ``y_pred``, the
    measurement ``z`` (the team's, stacked), robot ``r``'s detection report
    ``detected[r]`` and miss rules ``rules[r]`` (a reported miss: the sensor's miss
    covariance)."""
    sensor = world.sensor
    each = zip(
        member_sensors(sensor), sensor_states(sensor, x1), measurement_rows(sensor), strict=True
    )
    return [
        _sensor_reading(s, rules[r], xs, y_pred, z[rows], bool(detected[r]))
        for r, (s, xs, rows) in enumerate(each)
    ]


class Episode:
    """One run of a scenario under one policy's filters, advanced one control at a time.

    The closed loop of :func:`run_episode` without its planner: building it poses run
    ``run_index`` (:meth:`World.draw <infoacq.sim.world.World.draw>`: the robot's start, the
    targets' truth and noise, the filters' priors); :meth:`step` applies a control ``u_k``
    (the robot moves, the true targets move, the sensor measures, the filter and the
    predictor update: steps 2-4 of the loop) and records step ``k``. :func:`run_episode`
    plans every control; :mod:`infoacq.envs` takes it from an agent, so both run the same
    code.

    The records hold what happened so far: times ``0 … k`` of the arrays indexed by time,
    steps ``0 … k-1`` of those indexed by step (the shapes of :class:`EpisodeResult`; the
    rest is not yet written).

    Attributes:
        world: the study's models.
        setup: the policy's setup (its filters, predictors, planner options, template).
        run_index: the Monte-Carlo run.
        k: the current time (``0`` after posing, ``T`` at the end).
        robot: ``(T+1, n_x)`` robot states ``x_k``.
        truth: ``(T+1, M, n_y)`` true target states ``y_k``.
        estimate: ``(T+1, M, n_y)`` the filter's estimates ``ŷ_k``.
        Sigma: ``(T+1, M, n_y, n_y)`` its covariances ``Σ_k``.
        logdet: ``(T+1, M)`` ``log det Σ_k``.
        input_estimate: ``(T, M, n_d)`` the estimates ``d̂_j`` (NaN for the Kalman filter).
        Sigma_input: ``(T, M, n_d, n_d)`` their covariances.
        detected: ``(T, M)`` whether any robot detected each target at ``z_{j+1}``.
        detected_each: ``(T, M, R)`` whether each robot did.
        controls: ``(T,)`` the applied control indices ``u_j``.
        control_values: ``(T, n_u)`` their values.
        measurements: ``(T, M, n_z)`` the measurements ``z_{j+1}``.
        beliefs: each target's belief of the filter at ``k``.
        forecasts: each target's belief of the predictor at ``k`` (the filter's own belief
            when the policy names no other predictor).
        prediction: the run's stream of the predictor's samples (planners draw from it).
        filter_seconds: wall time of the last step's measurement and filter updates.
    """

    def __init__(self, world: World, policy: str, run_index: int) -> None:
        setup = world.setup(policy)
        scenario = world.scenario
        draw = world.draw(run_index)
        self.world, self.setup, self.run_index = world, setup, int(run_index)
        self.prediction = run_streams(scenario.study.seed, run_index).prediction
        targets, robot, sensor = world.targets, world.robot, world.sensor
        M = len(targets)  # targets tracked
        T = scenario.study.steps
        n_x, n_y, n_d = robot.state_dim, targets[0].n_y, targets[0].n_d
        self._control_count = int(np.prod(control_counts(robot)))
        self.k = 0
        self.robot = np.empty((T + 1, n_x))
        self.estimate = np.empty((T + 1, M, n_y))
        self.Sigma = np.empty((T + 1, M, n_y, n_y))
        self.input_estimate = np.full((T, M, n_d), np.nan)
        self.Sigma_input = np.full((T, M, n_d, n_d), np.nan)
        self.logdet = np.empty((T + 1, M))
        self.detected = np.empty((T, M), dtype=bool)
        self.detected_each = np.empty((T, M, len(member_sensors(sensor))), dtype=bool)
        self.controls = np.empty(T, dtype=np.int64)
        self.control_values = np.empty((T, control_dim(robot)))
        self.measurements = np.empty((T, M, sensor.n_z))
        self.filter_seconds = 0.0

        self.robot[0] = draw.start
        self._draws = draw.targets
        self.truth = np.stack([d.target for d in self._draws], axis=1)  # (T + 1, M, n_y)
        # targets that react to the robots, stepped here (their rows after 0 are NaN till then)
        self._reacting = [
            cast(ReactiveTruth, m) if implements(m, ReactiveTruth) else None for m in targets
        ]
        estimators, predictors = setup.estimators, setup.predictors
        self._shared = [p is e for p, e in zip(predictors, estimators, strict=True)]
        self.beliefs: list[Any] = []
        self.forecasts: list[Any] = []
        for t, d in enumerate(self._draws):
            self.estimate[0, t] = d.estimate0
            self.Sigma[0, t] = d.Sigma0
            self.beliefs.append(estimators[t].initial_belief(d.estimate0, d.Sigma0))
            self.forecasts.append(
                self.beliefs[t]
                if self._shared[t]
                else predictors[t].initial_belief(d.estimate0, d.Sigma0)
            )
            self.logdet[0, t] = _logdet(self.Sigma[0, t])

    @property
    def policy(self) -> ResolvedPolicy:
        """The policy's resolved settings."""
        return self.setup.policy

    @property
    def steps(self) -> int:
        """``T``: the study's steps."""
        return int(self.controls.shape[0])

    @property
    def control_count(self) -> int:
        """The robot's controls (a team's joint controls: their product)."""
        return self._control_count

    @property
    def done(self) -> bool:
        """Whether all ``T`` steps have been taken."""
        return self.k >= self.steps

    def step(self, u: int) -> None:
        """Apply control ``u`` at time ``k``: move the robot and the true targets, measure,
        update the filter and the predictor (the loop's steps 2-4), record, and advance
        ``k``.

        Raises:
            ConfigError: after the last step, or for a control outside ``0 … m-1``.
        """
        k, T = self.k, self.steps
        if k >= T:
            raise ConfigError(f"the episode has ended after its {T} steps; pose a new run")
        if not 0 <= u < self._control_count:
            raise ConfigError(
                f"control {u} is outside the robot's controls 0..{self._control_count - 1}"
            )
        world = self.world
        targets, robot, sensor = world.targets, world.robot, world.sensor
        x, truth, draws = self.robot, self.truth, self._draws
        self.controls[k] = u
        self.control_values[k] = control_value_of(robot, u)
        x[k + 1] = successor(robot, x[k], u)
        x1 = x[k + 1]

        t_filter = time.perf_counter()
        reacting = self._reacting
        estimators, predictors = self.setup.estimators, self.setup.predictors
        rules = world.miss_rules
        obstacles = self.setup.template.obstacles
        robots_k = member_positions(robot, x[k]) if any(reacting) else np.empty((0, 2))
        for t in range(len(targets)):
            # 2-3. The true target has moved (precomputed, or reacting to the robots at step
            # k); measure at the true positions.
            react = reacting[t]
            if react is not None:
                noise_k = cast(FloatArray, draws[t].motion_noise)[k]
                truth[k + 1, t] = react.react(truth[k, t], k, robots_k, obstacles, noise_k)
            y1 = truth[k + 1, t]
            R_true = sensor.noise_covariance(x1, y1)
            z = sensor.measurement(x1, y1) + np.linalg.cholesky(R_true) @ draws[t].noise[k]
            self.measurements[k, t] = z
            seen = detects_each(sensor, x1, y1)  # each robot's
            self.detected_each[k, t] = seen
            self.detected[k, t] = bool(seen.any())

            # 4. The filter (and a separate predictor) update with C and R at their own
            # predictions (or a reported miss).
            A, _, _ = targets[t].matrices(k)
            belief = self.beliefs[t]
            self.beliefs[t], result = estimators[t].update_belief(
                belief, *_filter_reading(world, rules, x1, A @ belief.state, z, seen), k
            )
            if self._shared[t]:
                self.forecasts[t] = self.beliefs[t]
            else:
                forecast = self.forecasts[t]
                self.forecasts[t], _ = predictors[t].update_belief(
                    forecast,
                    *_filter_reading(world, rules, x1, A @ forecast.state, z, seen),
                    k,
                )
            if self.setup.filter.estimates_input:
                self.input_estimate[k, t] = result.input_estimate
                self.Sigma_input[k, t] = result.input_covariance
            self.estimate[k + 1, t] = result.state
            self.Sigma[k + 1, t] = result.covariance
            self.logdet[k + 1, t] = _logdet(self.Sigma[k + 1, t])
        self.filter_seconds = time.perf_counter() - t_filter
        self.k = k + 1

    def input_true(self) -> FloatArray:
        """``(T, M, n_d)`` the true unknown inputs ``d_j`` (a reacting target's implied by
        its path: complete only at the end)."""
        inputs = np.stack([d.inputs for d in self._draws], axis=1)
        for t, react in enumerate(self._reacting):
            if react is not None:
                inputs[:, t] = implied_inputs(self.world.targets[t], self.truth[:, t])
        return inputs

    def result(
        self,
        planned_cost: FloatArray,
        lower_bound: FloatArray,
        plan_seconds: FloatArray,
        nodes_expanded: NDArray[np.int64],
    ) -> EpisodeResult:
        """The record of the episode with its planner's record (arrays ``(T,)``)."""
        return EpisodeResult(
            policy=self.policy.name,
            run_index=self.run_index,
            robot=self.robot,
            target=self.truth,
            estimate=self.estimate,
            input_true=self.input_true(),
            input_estimate=self.input_estimate,
            Sigma=self.Sigma,
            Sigma_input=self.Sigma_input,
            logdet=self.logdet,
            planned_cost=planned_cost,
            lower_bound=lower_bound,
            plan_seconds=plan_seconds,
            nodes_expanded=nodes_expanded,
            in_range=self.detected,
            controls=self.controls,
            control_values=self.control_values,
            measurements=self.measurements,
        )


@dataclass(frozen=True, eq=False)
class Decision:
    """The control a policy's planner chose at time ``k`` (step 1 of the loop) and its record.

    Attributes:
        control: the control index ``u_k`` to apply.
        planned_cost: the cost of the plan made at ``k`` (NaN when no plan was made: the
            rest of an earlier plan, or a re-acquisition search).
        lower_bound: the plan's optimality certificate (NaN when not certified or no plan).
        nodes_expanded: search-tree nodes expanded (0 for the rest of an earlier plan).
        searching: whether the control comes from the re-acquisition search.
        path: ``(n + 1, n_x)`` the robot states the plan predicts from ``x_k`` on (the rest
            of the plan for a control left over from an earlier one; ``x_k`` alone from a
            planner stand-in that predicts no states).
    """

    control: int
    planned_cost: float
    lower_bound: float
    nodes_expanded: int
    searching: bool
    path: FloatArray


class PolicyPlanner:
    """A policy's planner in the closed loop: step 1 of :func:`run_episode`, from the belief
    of any :class:`Episode`.

    At time ``k`` it plans against the episode's covariances, each target placed by the
    episode's predictor (its mean path, or ``samples`` trajectories sampled from its belief
    with the run's prediction stream); after a miss, if the policy re-acquires (one target),
    it searches for the target instead; and it applies the first control, or the next ones
    of the last plan while ``replan_every`` allows (receding horizon,
    :class:`~infoacq.planning.receding.RecedingHorizonController`). The planner's settings
    (method, options, horizon, samples, template problem) are those of ``setup``; the belief
    is the episode's, whatever policy's filter makes it.

    Args:
        setup: the planning policy's setup (:meth:`World.setup <infoacq.sim.world.World.setup>`).
        planner: ``planner(problem, method, **options) -> Plan`` in place of
            :func:`infoacq.planning.plan` (see :func:`run_episode`).
    """

    def __init__(self, setup: PolicySetup, planner: PlannerFn | None = None) -> None:
        pol = setup.policy
        self.setup = setup
        self.controller = RecedingHorizonController(
            setup.template, pol.method, certify=pol.certify, planner=planner, **setup.options
        )
        self._pending: list[int] = []  # the current plan's controls still to apply
        self._path: FloatArray = np.empty((0, setup.template.robot.state_dim))

    @property
    def policy(self) -> ResolvedPolicy:
        """The planning policy's resolved settings."""
        return self.setup.policy

    def reset(self) -> None:
        """Forget the last plan (a new episode starts)."""
        self._pending = []

    def decide(self, episode: Episode) -> Decision:
        """The control at the episode's current time ``k`` from its belief, planned under the
        policy's memory budget (:func:`infoacq.budget.using_memory`)."""
        with using_memory(self.policy.memory):
            return self._decide(episode)

    def _decide(self, episode: Episode) -> Decision:
        pol, setup = self.policy, self.setup
        world, k = episode.world, episode.k
        targets, robot, sensor = world.targets, world.robot, world.sensor
        predictors, forecasts = episode.setup.predictors, episode.forecasts
        prediction, x = episode.prediction, episode.robot
        if pol.reacquire and k > 0 and not episode.detected[k - 1, 0]:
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
            self._pending = []
            return Decision(
                int(search.controls[0]),
                np.nan,
                np.nan,
                int(search.nodes_expanded),
                True,
                np.asarray(search.states),
            )
        if self._pending:  # the rest of the last plan
            self._path = self._path[1:]
            return Decision(self._pending.pop(0), np.nan, np.nan, 0, False, self._path)
        samples = [
            predictors[t].sample_trajectories(forecasts[t], k, pol.horizon, pol.samples, prediction)
            if pol.samples > 1
            else None
            for t in range(len(targets))
        ]
        means = np.stack([f.state for f in forecasts])
        u, result = self.controller.next_control(
            x[k], episode.Sigma[k], means, k, None if pol.samples == 1 else samples
        )
        self._pending = [int(c) for c in result.controls[1 : pol.replan_every]]
        states = getattr(result, "states", None)  # a planner stand-in may predict none
        self._path = x[k : k + 1].copy() if states is None else np.asarray(states)
        return Decision(
            u,
            float(result.cost),
            float(result.lower_bound),
            int(result.stats.nodes_expanded),
            False,
            self._path,
        )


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

    At every step the policy's planner chooses the control from the filter's belief
    (:class:`PolicyPlanner`) and :meth:`Episode.step` applies it.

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
    episode = Episode(world, policy, run_index)
    chooser = PolicyPlanner(episode.setup, planner)
    controller = chooser.controller
    T = scenario.study.steps
    planned = np.empty(T)
    lower = np.full(T, np.nan)
    seconds = np.empty(T)
    nodes = np.empty(T, dtype=np.int64)
    for k in range(T):
        # 1. Plan from the filters' belief (or search after a miss); apply the first control.
        t0 = time.perf_counter()
        decision = chooser.decide(episode)
        planned[k], lower[k] = decision.planned_cost, decision.lower_bound
        nodes[k] = decision.nodes_expanded
        seconds[k] = time.perf_counter() - t0
        episode.step(decision.control)  # 2-4. move, measure, filter
        if timings is not None and decision.searching:
            timings["reacquisition"] = timings.get("reacquisition", 0.0) + seconds[k]
        elif timings is not None:
            timings["search"] = timings.get("search", 0.0) + controller.last_search_seconds
            timings["certificate"] = (
                timings.get("certificate", 0.0) + controller.last_certificate_seconds
            )
            timings["filter"] = timings.get("filter", 0.0) + episode.filter_seconds
    return episode.result(planned, lower, seconds, nodes)
