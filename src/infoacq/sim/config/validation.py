"""The validation stage: a parsed scenario listed, resolved and checked across sections.

:func:`validate_scenario` turns the :class:`~.scenario.Scenario` that :func:`~.schema.parse`
builds from the file's tables into the resolved one the loaders return: ``[robot]`` and
``[target]`` listed as the first entries of ``robots`` and ``targets``, every target's time
step filled in, then every check that can be decided before a run. Each check raises a
one-line :class:`~infoacq.errors.ConfigError` naming the key path.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import warnings
from typing import Any, cast

import numpy as np

from ..._validate import FloatArray, implements
from ...errors import ConfigError
from ...estimation.registry import filter_spec
from ...models.obstacle_map import ObstacleMap
from ...models.team import JOINT_CONTROLS_MAX, TeamRobot, joint_tree_size
from ...models.truth import CheckMap, CheckTruth, FiniteTruth, TrueStart
from ...models.world import Regions
from ...planning.registry import planner_spec
from ..world.models import (
    nominal_state,
    obstacle_map,
    regions,
    robot_model,
    robot_of,
    scenario_y0,
    sensor_model,
    target_model,
    target_models,
    template_state,
    true_start,
)
from ..world.starts import check_apart
from .estimate import check_plan_memory, check_study_size
from .feasibility import check_numbers, check_start
from .policies import STEPS_TRACK
from .robots import DEFAULT_ROBOT_NAME, RobotConfig, StartAround
from .scenario import Scenario
from .schema import model_errors
from .targets import InputsConfig

__all__ = ["validate_scenario"]


def validate_scenario(scenario: Scenario, path: str = "") -> Scenario:
    """``scenario`` with its targets listed (``[target]`` with ``[inputs]`` becomes the
    first entry of ``targets``; every target's ``tau`` filled in), after cross-section
    checks and everything that can be decided before a run.

    In order: the policies; numbers the models can compute with
    (:func:`~.feasibility.check_numbers`); every model built once so that its checks
    run; a start rule that can be satisfied (:func:`~.feasibility.check_start`); a
    study that fits in memory and whose plans can finish
    (:func:`~.estimate.check_study_size`); plans that fit the memory budget
    (:func:`~.estimate.check_plan_memory`).

    Args:
        scenario: the scenario as parsed from its tables.
        path: its key path (``""`` for a file's top level).

    Raises:
        ConfigError: no policy, a name used twice, a cost the policy's filter cannot
            give, ``replan_every`` beyond the horizon, a value a model refuses or
            overflows on, a start annulus covered by clouds, or a study too large to
            run.
    """
    if not scenario.robots_listed:
        first = RobotConfig() if scenario.robot is None else scenario.robot
        if first.name == DEFAULT_ROBOT_NAME:  # the default, given or not
            first = dataclasses.replace(cast(Any, first), name=None)
        listed = (first, *scenario.robots)
        return validate_scenario(
            dataclasses.replace(scenario, robot=None, robots=listed, robots_listed=True), path
        )
    if scenario.target is not None or scenario.inputs is not None:
        return validate_scenario(_with_targets_listed(scenario), path)
    if not scenario.targets:
        raise ConfigError(
            "target: required table is missing; add [target] with y0 = [...] (or"
            " [[targets]] entries, one per target)"
        )
    if scenario.targets[0].tau is None or any(t.tau is None for t in scenario.targets):
        return validate_scenario(_with_time_step_resolved(scenario), path)
    if scenario.study.steps == STEPS_TRACK:
        return validate_scenario(_with_steps_resolved(scenario), path)
    if not scenario.policies:
        raise ConfigError(
            "policies: at least one policy is needed; add [[policies]] with name and method"
            " (or remove the key for the defaults greedy, rvi, rvi-kalman)"
        )
    names = scenario.policy_names
    for i, n in enumerate(names):
        if n in names[:i]:
            raise ConfigError(f"policies[{i}].name: {n!r} is used twice; give each a new name")
    for i, p in enumerate(scenario.policies):
        cost = scenario.planner.cost if p.cost is None else p.cost
        if cost == "state+input" and not filter_spec(p.filter).estimates_input:
            raise ConfigError(
                f"policies[{i}].cost: 'state+input' needs the unknown-input estimate, which"
                f" the {p.filter!r} filter does not produce; use cost = 'state' or a filter"
                " that estimates the input (e.g. 'uif')"
            )
        horizon = scenario.planner.horizon if p.horizon is None else p.horizon
        if p.replan_every > horizon:
            raise ConfigError(
                f"policies[{i}].replan_every: {p.replan_every} controls per plan, but a plan"
                f" has only horizon = {horizon}; use replan_every <= {horizon} or a longer"
                " horizon"
            )
    _check_targets(scenario)
    check_numbers(scenario)
    for i in range(scenario.target_count):
        model_errors(scenario.target_key(i), functools.partial(target_model, scenario, i))
    _check_target_layouts(scenario)
    _check_robots(scenario)
    _check_own_truth(scenario)
    obstacles = model_errors("map", functools.partial(obstacle_map, scenario))
    _check_target_maps(scenario, obstacles)
    _check_starts_free(scenario, obstacles)
    model_errors("sensor", functools.partial(sensor_model, scenario))
    _check_sensor_observes_targets(scenario)
    model_errors("clouds", functools.partial(regions, scenario))
    check_start(scenario)
    check_study_size(scenario)
    check_plan_memory(scenario)
    return scenario


def _with_targets_listed(scenario: Scenario) -> Scenario:
    """``[target]`` (with ``[inputs]``) as the first entry of ``targets``."""
    if scenario.target is None:
        raise ConfigError(
            "inputs: [inputs] is the schedule of [target], which is missing; add [target],"
            " or give each [[targets]] entry its own inputs table"
        )
    first = scenario.target
    if scenario.inputs is not None:
        if first.inputs != InputsConfig():
            raise ConfigError(
                "target.inputs: give the first target's inputs in [inputs] or in"
                " target.inputs, not both; remove one of them"
            )
        first = first.replace(inputs=scenario.inputs)
    paths = ("target", *(f"targets[{i}]" for i in range(len(scenario.targets))))
    return dataclasses.replace(
        scenario,
        target=None,
        inputs=None,
        targets=(first, *scenario.targets),
        target_paths=paths,
    )


def _with_time_step_resolved(scenario: Scenario) -> Scenario:
    """Every target's ``tau`` where left out: the first's (default 1)."""
    tau = 1.0 if scenario.targets[0].tau is None else scenario.targets[0].tau
    return dataclasses.replace(
        scenario,
        targets=tuple(t.replace(tau=tau if t.tau is None else t.tau) for t in scenario.targets),
    )


def _with_steps_resolved(scenario: Scenario) -> Scenario:
    """``study.steps = "track"`` resolved: the steps the recorded tracks of the study's runs
    cover. Runs share one length, so with tracks of unequal length it is the shortest's, and
    a warning says how much of the longer ones is left out."""
    covered: list[int] = []
    for i in range(scenario.target_count):
        model = model_errors(scenario.target_key(i), functools.partial(target_model, scenario, i))
        if implements(model, FiniteTruth):
            covered += cast(FiniteTruth, model).run_steps(scenario.study.runs)
    if not covered:
        raise ConfigError(
            'study.steps: "track" runs to the end of the recorded tracks, but no target'
            ' replays one; give a number of steps, or a target with trajectory = "file.csv"'
        )
    steps = min(covered)
    if steps < 1:
        raise ConfigError(
            'study.steps: "track": a recorded track covers no time step of tau ='
            f" {scenario.tau:g} s; give longer tracks or a shorter tau"
        )
    if max(covered) > steps:
        warnings.warn(
            f'study.steps = "track": the tracks cover {steps} to {max(covered)} steps; every'
            f" run has {steps} (the shortest track's), so the longer tracks are not replayed"
            " to their end",
            UserWarning,
            stacklevel=2,
        )
    return dataclasses.replace(scenario, study=dataclasses.replace(scenario.study, steps=steps))


def _check_target_layouts(scenario: Scenario) -> None:
    """Each target has a planar position and planar accelerations as unknown input (what
    the sensors measure and ``inputs`` gives), and the state layout of the first (the
    sensors observe every target alike); a target with its own motion takes no inputs."""
    models = target_models(scenario)
    first = models[0]
    for i, model in enumerate(models):
        where = f"{scenario.target_key(i)}.type"
        kind = f"target type {scenario.targets[i].type!r}"
        if implements(model, TrueStart) and scenario.targets[i].inputs != InputsConfig():
            raise ConfigError(
                f"{scenario.target_inputs_key(i)}: {kind} moves by its own motion (its"
                " deviations from the filters' model are the unknown input); remove the inputs"
            )
        if len(model.position_index) != 2:
            raise ConfigError(
                f"{where}: {kind} has a position of {len(model.position_index)}"
                " component(s); a scenario's sensors and robots need a planar position"
                " (position_index of 2 components)"
            )
        if model.n_d != 2:
            raise ConfigError(
                f"{where}: {kind} has n_d = {model.n_d} unknown-input components; a"
                " scenario's inputs are planar accelerations [a1, a2] (n_d = 2)"
            )
        layout = (model.n_y, model.position_index)
        if i and layout != (first.n_y, first.position_index):
            raise ConfigError(
                f"{where}: {kind} has n_y = {model.n_y} with the position at"
                f" {model.position_index}, but {scenario.target_key(0)} has n_y ="
                f" {first.n_y} with the position at {first.position_index}; the sensors"
                " observe every target alike, so the targets need one state layout"
            )


def _check_own_truth(scenario: Scenario) -> None:
    """Each target with a checked own motion (:class:`~infoacq.models.truth.CheckTruth`,
    e.g. a recorded track) can give the study's runs; one faster than the fastest robot is
    warned about (the robots cannot keep up with it)."""
    steps, runs = scenario.study.steps, scenario.study.runs
    fastest: float | None = None
    for i, model in enumerate(target_models(scenario)):
        if not implements(model, CheckTruth):
            continue
        y0 = scenario_y0(scenario, i, model)
        check = cast(CheckTruth, model).check_truth
        speed = model_errors(scenario.target_key(i), functools.partial(check, y0, steps, runs))
        fastest = robot_top_speed(scenario) if fastest is None else fastest
        if speed > fastest * (1.0 + 1e-9):
            warnings.warn(
                f"{scenario.target_key(i)}: the target moves at up to {speed:.3g} m/s, faster"
                f" than the fastest robot ({fastest:.3g} m/s); the robots cannot keep up with"
                " it",
                UserWarning,
                stacklevel=2,
            )


def _check_target_maps(scenario: Scenario, obstacles: ObstacleMap) -> None:
    """Each target whose motion needs something of the map
    (:class:`~infoacq.models.truth.CheckMap`, e.g. ttenv's box) can move on it from its
    start."""
    for i, model in enumerate(target_models(scenario)):
        if implements(model, CheckMap):
            start = true_start(scenario, 0, i, model)
            check = functools.partial(cast(CheckMap, model).check_map, obstacles, start)
            model_errors(scenario.target_key(i), check)


def robot_top_speed(scenario: Scenario) -> float:
    """The largest speed (m/s) of the scenario's robots: the longest move of one step from
    the origin over every control, divided by ``τ`` (outside every cloud)."""
    top = 0.0
    for cfg in scenario.robots:
        robot = cfg.model({"clouds": Regions(()), "tau": scenario.tau})
        x = np.zeros(int(robot.state_dim))
        moves = np.asarray(robot.position(robot.step(x)) - robot.position(x), dtype=np.float64)
        top = max(top, float(np.hypot(moves[..., 0], moves[..., 1]).max()) / scenario.tau)
    return top


def _check_sensor_observes_targets(scenario: Scenario) -> None:
    """The sensor's ``C`` has a column per component of the targets' state."""
    robot = robot_model(scenario)
    sensor = sensor_model(scenario, robot)
    n_y = target_model(scenario).n_y
    y0 = nominal_state(scenario)
    C = model_errors(
        "sensor", lambda: np.asarray(sensor.observation_matrix(template_state(scenario, robot), y0))
    )
    if C.shape[-1] != n_y:
        raise ConfigError(
            f"sensor: its observation matrix C has {C.shape[-1]} columns, but"
            f" {scenario.target_key(0)} (target type {scenario.targets[0].type!r}) has a state of"
            f" {n_y} components; choose a sensor type that observes that state (e.g."
            ' "range_bearing", which measures the position the target type declares)'
        )


def _check_targets(scenario: Scenario) -> None:
    """The targets share the time step, and no policy searches for one target of
    several."""
    tau = scenario.tau
    for i, t in enumerate(scenario.targets):
        if t.tau != tau:
            raise ConfigError(
                f"{scenario.target_key(i)}.tau: the targets share the time step; got"
                f" {t.tau:g}, but {scenario.target_key(0)} has tau = {tau:g}; remove the key"
                f" or set it to {tau:g}"
            )
    if scenario.target_count > 1:
        for i, p in enumerate(scenario.policies):
            if p.reacquire:
                raise ConfigError(
                    f"policies[{i}].reacquire: the re-acquisition search looks for one"
                    f" target, but the scenario tracks {scenario.target_count}; set reacquire"
                    " = false, or track one target"
                )


def _check_robots(scenario: Scenario) -> None:
    """Each robot builds, robot names are distinct, no policy plans too large a team
    jointly, and no policy searches with a team."""
    names = scenario.robot_names
    for i, cfg in enumerate(scenario.robots):
        where, name = scenario.robot_key(i), names[i]
        model_errors(where, functools.partial(robot_of, scenario, cfg), own="robot")
        if cfg.name is None and i:
            raise ConfigError(
                f"{where}.name: required key is missing; give each robot of [[robots]] a"
                ' name, e.g. name = "robot 2"'
            )
        if not name.strip() or "." in name:
            raise ConfigError(
                f"{where}.name: {name!r} cannot name a robot (results label its"
                ' components "name.component"); give a non-empty name without dots'
            )
        if i and name in names[:i]:
            first = scenario.robot_label(names.index(name))
            raise ConfigError(
                f"{where}.name: {name!r} is already the name of {first}; give each"
                " robot its own name"
            )
    if scenario.robot_count == 1:
        return
    team = cast(  # of robot_count > 1 robots
        TeamRobot, model_errors("robots", functools.partial(robot_model, scenario))
    )
    for i, p in enumerate(scenario.policies):
        pol = scenario.policy(p.name)
        if pol.reacquire:
            raise ConfigError(
                f"policies[{i}].reacquire: the re-acquisition search moves one robot, but"
                f" the scenario has a team of {team.size}; set reacquire = false"
            )
        count = team.joint_control_count
        if not planner_spec(pol.method).decomposes_team and count > JOINT_CONTROLS_MAX:
            nodes = joint_tree_size(team, pol.horizon)
            raise ConfigError(
                f"policies[{i}].method: {pol.method!r} plans the team of {team.size}"
                f" robots jointly: {count:,} joint controls a step, a tree of about"
                f" {nodes:.3g} nodes over horizon {pol.horizon} (more than"
                f" {JOINT_CONTROLS_MAX:,} joint controls); use method ="
                ' "coordinate_descent"'
            )


def _check_starts_free(scenario: Scenario, obstacles: ObstacleMap) -> None:
    """Explicit start states lie outside every obstacle, and no two robots' explicit
    starts of the same run overlap (runs ``0 … min(runs, ∏ len) - 1``)."""
    explicit: list[tuple[int, tuple[tuple[float, ...], ...]]] = []
    for r, cfg in enumerate(scenario.robots):
        start = cfg.start
        if isinstance(start, StartAround):
            continue
        explicit.append((r, start))
        if obstacles.is_empty:
            continue
        inside = obstacles.contains(np.array([s[:2] for s in start], dtype=np.float64))
        if inside.any():
            i = int(np.argmax(inside))
            raise ConfigError(
                f"{scenario.robot_key(r)}.start[{i}]: the start {list(start[i][:2])} of run"
                f" {i} lies in an obstacle ([map] or [[obstacles]]); move it into free space"
            )
    if len(explicit) < 2:
        return
    runs = min(scenario.study.runs, math.prod(len(start) for _, start in explicit))
    for run in range(runs):
        placed: list[tuple[int, FloatArray]] = []
        for r, start in explicit:
            p = np.array(start[run % len(start)][:2], dtype=np.float64)
            check_apart(scenario, r, p, placed, run, f"start[{run % len(start)}]")
            placed.append((r, p))
