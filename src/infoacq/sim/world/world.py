"""The models of a study, built once, and the random draw of each run.

A :class:`World` is built once per study from a :class:`~infoacq.sim.config.scenario.Scenario`
(:func:`build_world`): the target, robot and sensor models (:mod:`.models`), and per policy
its resolved settings, its filter (from :data:`~infoacq.estimation.registry.FILTERS`), its
planner options and a planning-problem template that receding-horizon control re-poses at
every step. Every episode of the study then reuses these objects instead of rebuilding them
from the scenario.

:meth:`World.draw` gives the policy-independent part of one run (:class:`EpisodeWorld`) from
the run's own streams (:mod:`.streams`): the start, each target's truth, its measurement
noise and its initial estimate. None of them depends on the policy, so every policy of a
study sees the same start, the same true target and the same standard-normal draws, and
results never depend on how runs are spread over workers. :func:`initial_problem` draws
only the start and the initial estimate, so planning step 0 never simulates the episode;
:func:`problem_at` poses the planning problem from any belief.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple, cast

import numpy as np

from ..._validate import FloatArray, implements
from ...errors import ConfigError
from ...estimation.base import SequentialFilter
from ...estimation.registry import FilterSpec, filter_spec
from ...models.robot import MotionModel
from ...models.sensor_protocol import SensorModel
from ...models.target import LinearTarget, TargetModel, simulate_target
from ...models.team import member_sensors
from ...models.truth import OwnTruth, ReactiveTruth, check_true_path, implied_inputs
from ...planning.problem import CostName, PlanningProblem, TrackedTarget
from ..config.scenario import ResolvedPolicy, Scenario
from .models import (
    check_runnable,
    obstacle_map,
    robot_model,
    scenario_y0,
    sensor_model,
    target_models,
    template_state,
    true_start,
)
from .starts import draw_start, initial_estimate
from .streams import RunStreams, robot_streams, run_streams, target_streams

__all__ = [
    "EpisodeWorld",
    "PolicySetup",
    "TargetDraw",
    "World",
    "build_world",
    "episode_world",
    "initial_problem",
    "problem_at",
    "tracked_targets",
]


class TargetDraw(NamedTuple):
    """The policy-independent draw of one target of a run.

    Attributes:
        target: ``(T+1, n_y)`` true target states ``y_0 … y_T`` (of a target that reacts
            to the robots, :class:`~infoacq.models.truth.ReactiveTruth`: ``y_0``, the rest
            NaN until the episode steps it).
        inputs: ``(T, n_d)`` true unknown inputs ``d_0 … d_{T-1}`` (NaN for a reacting
            target: the episode records its implied inputs).
        noise: ``(T, n_z)`` standard normals ``e_k`` of the measurements ``z_{k+1}``.
        estimate0: ``(n_y,)`` the filter's initial estimate ``ŷ_0``.
        Sigma0: ``(n_y, n_y)`` the prior covariance ``Σ_0``.
        motion_noise: ``(T, m)`` the standard normals of a reacting target's steps (None for
            the others).
    """

    target: FloatArray
    inputs: FloatArray
    noise: FloatArray
    estimate0: FloatArray
    Sigma0: FloatArray
    motion_noise: FloatArray | None = None


class EpisodeWorld(NamedTuple):
    """Everything of a run that does not depend on the policy.

    Attributes:
        start: ``(n_x,)`` robot start state ``x_0``.
        targets: each target's draw (:class:`TargetDraw`), in order.
    """

    start: FloatArray
    targets: tuple[TargetDraw, ...]


@dataclass(frozen=True, eq=False)
class PolicySetup:
    """What one policy of a study needs, built once.

    Attributes:
        policy: the resolved settings (method, filter, horizon, pruning, cost, options).
        filter: the registry entry of its filter.
        estimators: each target's filter object, in target order (its belief, updated by
            ``update_belief``, is reported, and its covariance is the planning cost).
        predictors: each target's predictor (the policy's ``predictor``): the planner
            places the target along the horizon from its belief's mean. The same object as
            the estimator when the policy names no other predictor (one belief serves both).
        options: the keyword options of its planner (``ResolvedPolicy.plan_options``).
        template: its planning problem, re-posed from the current belief at every step
            (:meth:`~infoacq.planning.PlanningProblem.with_start`).
    """

    policy: ResolvedPolicy
    filter: FilterSpec
    estimators: tuple[SequentialFilter, ...]
    predictors: tuple[SequentialFilter, ...]
    options: Mapping[str, Any]
    template: PlanningProblem


def _template(
    scenario: Scenario,
    policy: ResolvedPolicy,
    robot: MotionModel,
    targets: tuple[LinearTarget, ...],
    sensor: SensorModel,
    Sigma0: tuple[FloatArray, ...],
) -> PlanningProblem:
    """The policy's planning problem from the origin and the priors (the start is replaced
    at every step; only the shared models and the policy's horizon, cost and filter
    matter)."""
    y0 = [true_start(scenario, 0, i, model) for i, model in enumerate(targets)]
    return PlanningProblem(
        robot=robot,
        x0=template_state(scenario, robot),
        sensor=sensor,
        targets=tracked_targets(scenario, targets, y0, Sigma0),
        horizon=policy.horizon,
        cost=cast(CostName, policy.cost),
        filter=policy.filter,
        obstacles=obstacle_map(scenario),
        k0=0,
        filter_parameters=scenario.filter_parameters(policy.filter),
    )


@dataclass(frozen=True, eq=False)
class World:
    """The models of a scenario and the setups of its policies, built once per study.

    Build it with :func:`build_world`.

    Attributes:
        scenario: the scenario it was built from.
        targets: each target's model, in order.
        priors: each target's prior covariance ``Σ_0`` ``(n_y, n_y)`` (read-only).
        robot: the robot model (a team is one robot).
        sensor: the sensor model.
        report_misses: whether the sensor reports missed detections to the filter
            (``sensor.report_out_of_range``).
        predict_on_miss: whether a reported miss gives the filter no reading, so that it
            processes its own predicted measurement (``sensor.miss = "predict"``).
        setups: the policies' setups by name.

    A target with a ``noise_seed`` and the same inputs in every run has the same true path
    in every run; the world simulates it once and hands out copies.
    """

    scenario: Scenario
    targets: tuple[TargetModel, ...]
    priors: tuple[FloatArray, ...]
    robot: MotionModel
    sensor: SensorModel
    report_misses: bool
    predict_on_miss: bool
    setups: Mapping[str, PolicySetup]
    _fixed_truths: dict[tuple[int, bytes], FloatArray] = field(
        default_factory=dict, init=False, repr=False
    )

    @property
    def miss_rules(self) -> tuple[tuple[bool, bool], ...]:
        """Per robot, ``(report_misses, predict_on_miss)`` of its sensor (one entry without
        a team: :attr:`report_misses`, :attr:`predict_on_miss`)."""
        rules = [(self.report_misses, self.predict_on_miss)]
        rules += [
            (bool(c.report_out_of_range), c.miss == "predict")
            for c in self.scenario.sensor_configs[1:]
        ]
        return tuple(rules)

    def setup(self, policy: str) -> PolicySetup:
        """The setup of policy ``policy``.

        Raises:
            ConfigError: for a policy the scenario does not have, or one left out when the
                world was built.
        """
        try:
            return self.setups[policy]
        except KeyError:
            self.scenario.policy(policy)  # raises for an unknown policy
            raise ConfigError(
                f"the world was built without policy {policy!r}; build it with"
                f" build_world(scenario) to include every policy"
            ) from None

    def draw(self, run_index: int) -> EpisodeWorld:
        """Draw the policy-independent part of run ``run_index`` (see :class:`EpisodeWorld`)."""
        scenario = self.scenario
        streams = run_streams(scenario.study.seed, run_index)
        model = self.targets[0]
        centre = true_start(scenario, run_index, 0, model)[list(model.position_index)]
        start = draw_start(scenario, scenario.study.seed, run_index, streams.start, centre)
        team_noise = self._team_noise(run_index)
        return EpisodeWorld(
            start,
            tuple(
                self._draw_target(run_index, i, team_noise, streams)
                for i in range(scenario.target_count)
            ),
        )

    def _team_noise(self, run_index: int) -> list[FloatArray]:
        """The standard normals of each further robot's measurements ``(T, M, n_z,r)`` (its
        own stream, :func:`robot_streams`; none without a team)."""
        sensors = member_sensors(self.sensor)
        scenario = self.scenario
        T, M = scenario.study.steps, scenario.target_count
        noise = []
        for r in range(1, len(sensors)):
            stream = robot_streams(scenario.study.seed, run_index, r).measurement
            # target by target: a target's normals do not depend on how many follow it
            per_target = [stream.standard_normal((T, int(sensors[r].n_z))) for _ in range(M)]
            noise.append(np.stack(per_target, axis=1))
        return noise

    def _noise(
        self, stream: np.random.Generator, team_noise: list[FloatArray], index: int
    ) -> FloatArray:
        """``(T, n_z)`` standard normals of the measurements of target ``index``: the first
        robot's from the target's measurement ``stream``, the further robots' from
        ``team_noise``."""
        T = self.scenario.study.steps
        first = stream.standard_normal((T, int(member_sensors(self.sensor)[0].n_z)))
        return np.concatenate([first, *(n[:, index] for n in team_noise)], axis=-1)

    def _simulated(
        self,
        index: int,
        model: TargetModel,
        y0: FloatArray,
        inputs: FloatArray,
        process: np.random.Generator,
        fixed: bool,
    ) -> FloatArray:
        """:func:`~infoacq.models.target.simulate_target` of target ``index``; once per
        inputs when its process noise is ``fixed`` (a ``noise_seed``: the same draws in
        every run), a copy of that path after."""
        if not fixed:
            return simulate_target(model, y0, inputs, process)
        key = (index, np.ascontiguousarray(inputs, dtype=np.float64).tobytes())
        path = self._fixed_truths.get(key)
        if path is None:
            path = self._fixed_truths[key] = simulate_target(model, y0, inputs, process)
        return path.copy()

    def _draw_target(
        self, run_index: int, index: int, team_noise: list[FloatArray], run: RunStreams
    ) -> TargetDraw:
        """The draw of target ``index`` in run ``run_index`` (its own streams,
        :func:`target_streams`)."""
        scenario = self.scenario
        cfg = scenario.targets[index]
        streams = target_streams(scenario.study.seed, run_index, index, run)
        T = scenario.study.steps
        model = self.targets[index]
        process = (
            streams.process if cfg.noise_seed is None else np.random.default_rng(cfg.noise_seed)
        )
        y0 = scenario_y0(scenario, index, model)
        motion_noise = None
        if implements(model, ReactiveTruth):  # stepped by the episode, moved by these normals
            truth = np.full((T + 1, model.n_y), np.nan)
            truth[0] = true_start(scenario, run_index, index, model)
            inputs = np.full((T, model.n_d), np.nan)
            dim = int(cast(ReactiveTruth, model).motion_noise_dim)
            motion_noise = process.standard_normal((T, dim))
        elif implements(model, OwnTruth):  # its own motion; the filters' model sees inputs
            start = true_start(scenario, run_index, index, model)
            own = cast(OwnTruth, model)
            truth = np.asarray(own.true_path(y0, T, run_index, process), dtype=np.float64)
            check_true_path(model, truth, T, start)
            inputs = implied_inputs(model, truth)
        else:
            inputs = cfg.inputs.schedule(T, streams.inputs)
            truth = self._simulated(index, model, y0, inputs, process, cfg.noise_seed is not None)
        noise = self._noise(streams.measurement, team_noise, index)
        estimate0 = initial_estimate(scenario, streams.estimate, index, truth[0])
        prior = self.priors[index].copy()
        return TargetDraw(truth, inputs, noise, estimate0, prior, motion_noise)


def build_world(scenario: Scenario, policies: Iterable[str] | None = None) -> World:
    """Build the models of ``scenario`` and the setups of its policies once.

    Args:
        scenario: the resolved scenario.
        policies: the policies to set up (default: all of the scenario's).

    Raises:
        ConfigError: for an unknown policy.
        ModelError: if a policy's planning problem is invalid (e.g. ``rank(C G) < n_d`` with
            the unknown-input filter).
    """
    targets = target_models(scenario)
    robot = robot_model(scenario)
    sensor = sensor_model(scenario, robot, targets[0])
    priors = tuple(np.array(c.sigma0_matrix(), dtype=np.float64) for c in scenario.targets)
    for S in priors:
        S.setflags(write=False)
    names = scenario.policy_names if policies is None else tuple(policies)
    # e.g. a bearing-only sensor with the UIF, n_d = 2 (on the models just built)
    check_runnable(scenario, names, (robot, sensor, targets))
    setups: dict[str, PolicySetup] = {}
    for name in names:
        pol = scenario.policy(name)
        spec = filter_spec(pol.filter)
        estimators, predictors = zip(
            *(_filters(scenario, pol, spec, model) for model in targets), strict=True
        )
        setups[pol.name] = PolicySetup(
            policy=pol,
            filter=spec,
            estimators=tuple(estimators),
            predictors=tuple(predictors),
            options=pol.plan_options(),
            template=_template(scenario, pol, robot, targets, sensor, priors),
        )
    return World(
        scenario=scenario,
        targets=targets,
        priors=priors,
        robot=robot,
        sensor=sensor,
        report_misses=bool(scenario.sensor.report_out_of_range),
        predict_on_miss=scenario.sensor.miss == "predict",
        setups=setups,
    )


def _filters(
    scenario: Scenario, pol: ResolvedPolicy, spec: FilterSpec, target: LinearTarget
) -> tuple[SequentialFilter, SequentialFilter]:
    """``(estimator, predictor)`` of policy ``pol`` for one target model (the same object
    twice when the policy names no other predictor)."""
    estimator = spec.make_filter(target, **scenario.filter_parameters(pol.filter))
    if pol.predictor_filter == pol.filter:
        return estimator, estimator
    predictor = filter_spec(pol.predictor_filter).make_filter(
        target, **scenario.filter_parameters(pol.predictor_filter)
    )
    return estimator, predictor


def episode_world(scenario: Scenario, run_index: int) -> EpisodeWorld:
    """Draw the policy-independent part of run ``run_index`` (see :class:`EpisodeWorld`)."""
    return build_world(scenario, policies=()).draw(run_index)


def initial_problem(
    scenario: Scenario, policy: str | ResolvedPolicy, run_index: int
) -> PlanningProblem:
    """The planning problem at step 0 of run ``run_index``, without simulating the run.

    Draws only the start state and the initial estimate, from their own streams (the same
    values as :meth:`World.draw`), so its cost does not depend on ``study.steps``.
    """
    seed = scenario.study.seed
    streams = run_streams(seed, run_index)
    start = draw_start(scenario, seed, run_index, streams.start)
    estimates = [
        initial_estimate(
            scenario,
            target_streams(seed, run_index, i, streams).estimate,
            i,
            true_start(scenario, run_index, i),
        )
        for i in range(scenario.target_count)
    ]
    priors = [c.sigma0_matrix() for c in scenario.targets]
    return problem_at(scenario, start, np.stack(estimates), np.stack(priors), k=0, policy=policy)


def problem_at(
    scenario: Scenario,
    robot_state: Any,
    estimate: Any,
    covariance: Any,
    k: int = 0,
    policy: str | ResolvedPolicy | None = None,
) -> PlanningProblem:
    """The planning problem of ``scenario`` at time ``k`` from the filter's current belief.

    Args:
        scenario: the scenario.
        robot_state: ``(n_x,)`` the robot's state ``x_k``.
        estimate: ``(M, n_y)`` the filter's estimates ``ŷ_k`` (never the true targets),
            one per target (``(n_y,)`` for one target).
        covariance: ``(M, n_y, n_y)`` the filter's covariances ``Σ_k`` (``(n_y, n_y)``
            for one target).
        k: the time index (``k0`` of the problem).
        policy: a policy name or resolved policy (default: the first policy); gives
            the horizon, cost and filter.
    """
    if policy is None:
        policy = scenario.policies[0].name
    pol = scenario.policy(policy) if isinstance(policy, str) else policy
    robot = robot_model(scenario)
    y = np.asarray(estimate, dtype=np.float64)
    S = np.asarray(covariance, dtype=np.float64)
    models = target_models(scenario)
    M, n = len(models), models[0].n_y
    if y.size != n * M or S.size != n * n * M:
        raise ConfigError(
            f"problem_at: the scenario tracks {M} target(s); pass one estimate and one"
            f" covariance per target, shapes ({M}, {n}) and ({M}, {n}, {n}) (or ({n},) and"
            f" ({n}, {n}) for one target); got {y.shape} and {S.shape}"
        )
    return PlanningProblem(
        robot=robot,
        x0=np.asarray(robot_state, dtype=np.float64),
        sensor=sensor_model(scenario, robot),
        targets=tracked_targets(scenario, models, y.reshape(M, n), S.reshape(M, n, n)),
        horizon=pol.horizon,
        cost=cast(CostName, pol.cost),
        filter=pol.filter,
        k0=k,
        filter_parameters=scenario.filter_parameters(pol.filter),
        obstacles=obstacle_map(scenario),
    )


def tracked_targets(
    scenario: Scenario, models: Sequence[LinearTarget], estimates: Any, covariances: Any
) -> tuple[TrackedTarget, ...]:
    """The targets of a planning problem: ``models`` with the beliefs ``estimates``
    ``(M, n_y)`` and ``covariances`` ``(M, n_y, n_y)`` and their weights."""
    return tuple(
        TrackedTarget(models[i], estimates[i], covariances[i], weight=cfg.weight)
        for i, cfg in enumerate(scenario.targets)
    )
