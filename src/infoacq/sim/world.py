"""The models of a study, built once, and the random draw of each run.

A :class:`World` is built once per study from a :class:`~infoacq.sim.scenario.Scenario`: the
target, robot and sensor models, and per policy its resolved settings, its filter (from
:data:`~infoacq.estimation.registry.FILTERS`), its planner options and a planning-problem
template that receding-horizon control re-poses at every step. Every episode of the study
then reuses these objects instead of rebuilding them from the scenario.

:meth:`World.draw` gives the policy-independent part of one run (:class:`EpisodeWorld`).
Randomness: ``numpy.random.SeedSequence([study.seed, run_index])`` is spawned into independent
streams for the start state, the target's process noise, a random input schedule, the
measurement noise (standard normals) and the initial estimate (:func:`run_streams`). None of
them depends on the policy, so every policy of a study sees the same start, the same true
target and the same standard-normal draws, and results never depend on how runs are spread
over workers. :func:`initial_problem` draws only the start and the initial estimate, so
planning step 0 never simulates the episode.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any, NamedTuple, cast

import numpy as np

from .._validate import FloatArray
from ..errors import ConfigError
from ..estimation.filters import SequentialFilter
from ..estimation.registry import FilterSpec, filter_spec
from ..estimation.uif import check_sensor_sees_input
from ..models.robot import MotionModel
from ..models.sensor import SensorModel
from ..models.target import LinearTarget, simulate_target
from ..planning.problem import CostName, PlanningProblem
from .scenario import ResolvedPolicy, Scenario

__all__ = [
    "EpisodeWorld",
    "PolicySetup",
    "RunStreams",
    "World",
    "build_world",
    "episode_world",
    "initial_problem",
    "run_streams",
]


class RunStreams(NamedTuple):
    """The independent random streams of one run (children of ``SeedSequence([seed, run])``,
    spawned in this order)."""

    start: np.random.Generator
    process: np.random.Generator
    inputs: np.random.Generator
    measurement: np.random.Generator
    estimate: np.random.Generator
    #: Target trajectories sampled from the predictor's belief (policy ``samples`` and the
    #: re-acquisition search). Spawned last, so the other streams are those of earlier
    #: releases.
    prediction: np.random.Generator


def run_streams(seed: int, run_index: int) -> RunStreams:
    """The streams of run ``run_index`` of a study with master ``seed``.

    Each is ``default_rng`` of one child of ``numpy.random.SeedSequence([seed, run_index])``,
    so runs are independent and reproducible in any order, on any worker.
    """
    if run_index < 0:
        raise ConfigError(f"run_index must be >= 0; got {run_index}")
    children = np.random.SeedSequence([seed, run_index]).spawn(len(RunStreams._fields))
    return RunStreams(*(np.random.default_rng(c) for c in children))


class EpisodeWorld(NamedTuple):
    """Everything of a run that does not depend on the policy.

    Attributes:
        start: ``(n_x,)`` robot start state ``x_0``.
        target: ``(T+1, n_y)`` true target states ``y_0 … y_T``.
        inputs: ``(T, n_d)`` true unknown inputs ``d_0 … d_{T-1}``.
        noise: ``(T, n_z)`` standard normals ``e_k`` of the measurements ``z_{k+1}``.
        estimate0: ``(n_y,)`` the filter's initial estimate ``ŷ_0``.
        Sigma0: ``(n_y, n_y)`` the prior covariance ``Σ_0``.
    """

    start: FloatArray
    target: FloatArray
    inputs: FloatArray
    noise: FloatArray
    estimate0: FloatArray
    Sigma0: FloatArray


@dataclass(frozen=True, eq=False)
class PolicySetup:
    """What one policy of a study needs, built once.

    Attributes:
        policy: the resolved settings (method, filter, horizon, pruning, cost, options).
        filter: the registry entry of its filter.
        estimator: the filter object for the study's target (its belief, updated by
            ``update_belief``, is reported, and its covariance is the planning cost).
        predictor: the predictor's filter object (the policy's ``predictor``): the planner
            places the target along the horizon from its belief's mean. The same object as
            ``estimator`` when the policy names no other predictor (one belief serves both).
        options: the keyword options of its planner (``ResolvedPolicy.plan_options``).
        template: its planning problem, re-posed from the current belief at every step
            (:meth:`~infoacq.planning.PlanningProblem.with_start`).
    """

    policy: ResolvedPolicy
    filter: FilterSpec
    estimator: SequentialFilter
    predictor: SequentialFilter
    options: Mapping[str, Any]
    template: PlanningProblem


def _template(
    scenario: Scenario,
    policy: ResolvedPolicy,
    robot: MotionModel,
    target: LinearTarget,
    sensor: SensorModel,
    Sigma0: FloatArray,
) -> PlanningProblem:
    """The policy's planning problem from the origin and the prior (the start is replaced at
    every step; only the shared models and the policy's horizon, cost and filter matter)."""
    return PlanningProblem(
        robot=robot,
        x0=np.zeros(int(robot.state_dim)),
        target=target,
        sensor=sensor,
        Sigma0=Sigma0,
        y0=np.asarray(scenario.target.y0, dtype=np.float64),
        horizon=policy.horizon,
        cost=cast(CostName, policy.cost),
        filter=policy.filter,
        obstacles=scenario.obstacle_map(),
        k0=0,
        filter_parameters=scenario.filter_parameters(policy.filter),
    )


@dataclass(frozen=True, eq=False)
class World:
    """The models of a scenario and the setups of its policies, built once per study.

    Build it with :func:`build_world`.

    Attributes:
        scenario: the scenario it was built from.
        target: the target model.
        robot: the robot model.
        sensor: the sensor model.
        Sigma0: ``(n_y, n_y)`` the prior covariance ``Σ_0`` (read-only).
        report_misses: whether the sensor reports missed detections to the filter
            (``sensor.report_out_of_range``).
        predict_on_miss: whether a reported miss gives the filter no reading, so that it
            processes its own predicted measurement (``sensor.miss = "predict"``).
        setups: the policies' setups by name.
    """

    scenario: Scenario
    target: LinearTarget
    robot: MotionModel
    sensor: SensorModel
    Sigma0: FloatArray
    report_misses: bool
    predict_on_miss: bool
    setups: Mapping[str, PolicySetup]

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
        T = scenario.study.steps
        start = scenario.start_state(run_index, streams.start)
        inputs = scenario.inputs.schedule(T, streams.inputs)
        seed = scenario.target.noise_seed
        process = streams.process if seed is None else np.random.default_rng(seed)
        truth = simulate_target(self.target, np.array(scenario.target.y0), inputs, process)
        noise = streams.measurement.standard_normal((T, self.sensor.n_z))
        estimate0 = scenario.initial_estimate(streams.estimate)
        return EpisodeWorld(start, truth, inputs, noise, estimate0, self.Sigma0.copy())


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
    target = scenario.target_model()
    robot = scenario.robot_model()
    sensor = scenario.sensor_model(robot)
    Sigma0 = np.array(scenario.sigma0(), dtype=np.float64)
    Sigma0.setflags(write=False)
    names = scenario.policy_names if policies is None else tuple(policies)
    setups: dict[str, PolicySetup] = {}
    for name in names:
        pol = scenario.policy(name)
        spec = filter_spec(pol.filter)
        if any(filter_spec(f).needs_observable_input for f in (pol.filter, pol.predictor_filter)):
            check_sensor_sees_input(sensor, target.G)  # e.g. a bearing-only sensor, n_d = 2
        estimator = spec.make_filter(target, **scenario.filter_parameters(pol.filter))
        predictor = (
            estimator
            if pol.predictor_filter == pol.filter
            else filter_spec(pol.predictor_filter).make_filter(
                target, **scenario.filter_parameters(pol.predictor_filter)
            )
        )
        setups[pol.name] = PolicySetup(
            policy=pol,
            filter=spec,
            estimator=estimator,
            predictor=predictor,
            options=pol.plan_options(),
            template=_template(scenario, pol, robot, target, sensor, Sigma0),
        )
    return World(
        scenario=scenario,
        target=target,
        robot=robot,
        sensor=sensor,
        Sigma0=Sigma0,
        report_misses=bool(scenario.sensor.report_out_of_range),
        predict_on_miss=scenario.sensor.miss == "predict",
        setups=setups,
    )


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
    streams = run_streams(scenario.study.seed, run_index)
    start = scenario.start_state(run_index, streams.start)
    estimate0 = scenario.initial_estimate(streams.estimate)
    return scenario.problem_at(start, estimate0, scenario.sigma0(), k=0, policy=policy)
