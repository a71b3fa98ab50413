"""The models of a scenario: its targets, robot (or team), sensor, clouds and obstacles.

Free functions over a :class:`~infoacq.sim.config.scenario.Scenario`, the one way to build a
scenario's model: validation builds each once so that its checks run, and a
:class:`~.world.World` builds them once per study. A team's robot and an obstacle map are
cached by value, so the problems of a study share them (and with them their tables).
"""

from __future__ import annotations

import functools
import math
import warnings
from collections.abc import Iterable
from pathlib import Path
from typing import Any, cast

import numpy as np

from ..._validate import FloatArray, implements
from ...budget import GIB, using_memory
from ...errors import ModelError
from ...estimation.observability import (
    check_input_error_converges,
    check_input_observable,
    check_sensor_sees_input,
)
from ...estimation.registry import filter_spec
from ...models.obstacle_map import ObstacleMap
from ...models.occupancy_grid import load_occupancy_grid
from ...models.robot import MotionModel, heading_index
from ...models.sensor_protocol import SensorModel
from ...models.target import LinearTarget, TargetModel
from ...models.team import TeamRobot, TeamSensor, members
from ...models.truth import TrueStart
from ...models.world import Regions
from ..config.robots import RobotConfig, StartAround
from ..config.scenario import ResolvedPolicy, Scenario
from ..config.schema import model_errors

__all__ = [
    "check_runnable",
    "nominal_state",
    "obstacle_map",
    "regions",
    "robot_model",
    "robot_of",
    "scenario_y0",
    "sensor_model",
    "target_model",
    "target_models",
    "target_position",
    "template_state",
    "true_start",
]


def target_model(scenario: Scenario, index: int = 0) -> TargetModel:
    """Target ``index``'s model: its ``type`` (default the constant-velocity target of
    Section VI) from its keys, with the time step ``τ``."""
    return scenario.targets[index].model(scenario.tau)


def target_models(scenario: Scenario) -> tuple[TargetModel, ...]:
    """Every target's model (:func:`target_model`), in order."""
    return tuple(target_model(scenario, i) for i in range(scenario.target_count))


def nominal_state(scenario: Scenario, index: int = 0) -> FloatArray:
    """Target ``index``'s true start in run 0 (:func:`true_start`): the state the load-time
    checks and the policies' templates use."""
    return true_start(scenario, 0, index)


def true_start(
    scenario: Scenario, run_index: int, index: int = 0, model: LinearTarget | None = None
) -> FloatArray:
    """Target ``index``'s true initial state ``y_0`` in run ``run_index``: its ``y0``, or
    for a target type with its own motion (:class:`~infoacq.models.truth.TrueStart`) the
    start of its motion.

    Args:
        model: the target's model if it is built already (default: built here).
    """
    model = target_model(scenario, index) if model is None else model
    y0 = scenario_y0(scenario, index, model)
    if not implements(model, TrueStart):
        return y0
    return np.asarray(cast(TrueStart, model).true_start(y0, run_index), dtype=np.float64)


def scenario_y0(scenario: Scenario, index: int, model: LinearTarget) -> FloatArray:
    """Target ``index``'s ``y0`` as its model's ``true_start`` and ``true_path`` take it
    (all NaN where the type lets the scenario leave it out and it is)."""
    y0 = scenario.targets[index].y0
    if y0 is None:
        return np.full(model.n_y, np.nan)
    return np.array(y0, dtype=np.float64)


def target_position(scenario: Scenario, index: int = 0) -> FloatArray:
    """Target ``index``'s true initial position: the components of its
    :func:`nominal_state` its model declares as the position (``position_index``)."""
    position = target_model(scenario, index).position_index
    return nominal_state(scenario, index)[list(position)]


def regions(scenario: Scenario) -> Regions:
    """The clouds as a :class:`~infoacq.models.world.Regions` union (``to_list()`` gives
    plain dictionaries)."""
    return Regions(tuple(c.region() for c in scenario.clouds))


def obstacle_map(scenario: Scenario) -> ObstacleMap:
    """The obstacles: the ``[map]`` grid (if ``map.file`` is given) and the
    ``[[obstacles]]`` polygons (the empty map if neither is)."""
    polygons = tuple(o.vertices for o in scenario.obstacles)
    m = scenario.map
    memory = int(scenario.planner.memory * GIB)
    if not m.file:
        return _obstacle_map(polygons, "", -1, m.occupied_threshold, 1.0, (0.0, 0.0), memory)
    p = Path(m.file)
    stamp = p.stat().st_mtime_ns if p.is_file() else -1
    return _obstacle_map(
        polygons, str(p), stamp, m.occupied_threshold, m.resolution, m.origin, memory
    )


def robot_of(scenario: Scenario, cfg: RobotConfig) -> MotionModel:
    """One robot's model from its section (``[robot]`` or a ``[[robots]]`` entry), with the
    scenario's time step and slowed down in its clouds."""
    return cfg.model({"clouds": regions(scenario), "tau": scenario.tau})


def robot_model(scenario: Scenario) -> MotionModel:
    """The robot (``robot.type``, default the speed-heading robot) from its keys (in the
    model's units: headings and turn rates in radians), with the target's time step and
    slowed down in the clouds. With ``[[robots]]``, the team of ``[robot]`` and them as
    one :class:`~infoacq.models.team.TeamRobot` (named by ``robot_names``)."""
    if scenario.robot_count == 1:
        return robot_of(scenario, scenario.robots[0])
    robots = tuple(robot_of(scenario, cfg) for cfg in scenario.robots)
    return _team(robots, scenario.robot_names)


def sensor_model(
    scenario: Scenario, robot: Any = None, target: TargetModel | None = None
) -> SensorModel:
    """The sensor (``sensor.type``, default the range sensor) from its keys; a field the
    sensor class fills from ``[[clouds]]`` gets the clouds (the range sensor is noisier
    in them), the map blocks its view, its field of view turns with the robot's heading
    (``heading_index``) and it finds the target's position where the first target's
    model declares it (``position_index``).

    Args:
        scenario: the scenario.
        robot: the scenario's robot if it is built already (default: built here).
        target: the first target's model if it is built already (default: built here).
    """
    robot = robot_model(scenario) if robot is None else robot
    obstacles = obstacle_map(scenario)
    occlusion = None if obstacles.is_empty else obstacles
    position = (target_model(scenario) if target is None else target).position_index
    if len(members(robot)) == 1:
        heading = heading_index(robot)
        return scenario.sensor.model(
            regions(scenario), obstacles=occlusion, robot_heading=heading, target_position=position
        )
    sensors = tuple(
        model_errors(
            "sensor" if i == 0 or cfg is scenario.sensor else f"{scenario.robot_key(i)}.sensor",
            functools.partial(
                cfg.model,
                regions(scenario),
                obstacles=occlusion,
                robot_heading=heading_index(member),
                target_position=position,
            ),
            own="sensor",
        )
        for i, (cfg, member) in enumerate(zip(scenario.sensor_configs, robot.robots, strict=True))
    )
    return TeamSensor(robot, sensors)


def template_state(scenario: Scenario, robot: MotionModel | None = None) -> FloatArray:
    """A robot state where the models can be checked before a run: zeros for one robot;
    for a team, every robot at its first explicit start, or (a random start) on a circle
    of 10 m around the first target, robot ``r`` at angle ``2π r / R`` (robots in one
    place would see the target along one line).

    Args:
        scenario: the scenario.
        robot: the scenario's robot if it is built already (default: built here).
    """
    if scenario.robot_count == 1:
        robot = robot_model(scenario) if robot is None else robot
        return np.zeros(int(robot.state_dim))
    centre = target_position(scenario)
    states = []
    for r, cfg in enumerate(scenario.robots):
        if isinstance(cfg.start, StartAround):
            a = 2.0 * math.pi * r / scenario.robot_count
            p = centre + 10.0 * np.array([math.cos(a), math.sin(a)])
            states.append(cfg.start_state(0, centre, p))
        else:
            states.append(cfg.start_state(0, centre))
    return np.concatenate(states)


def check_runnable(
    scenario: Scenario,
    policies: Iterable[str | ResolvedPolicy] | None = None,
    models: tuple[MotionModel, SensorModel, tuple[TargetModel, ...]] | None = None,
) -> None:
    """Refuse a scenario whose policies cannot run, before anything is simulated: the one
    check of a policy's filters against the sensor, shared by ``infoacq run`` (the study),
    :func:`~infoacq.sim.world.build_world` and ``infoacq plan``.

    Args:
        scenario: the resolved scenario.
        policies: the policies to check, by name or resolved (default: all of the
            scenario's); ``infoacq plan`` checks the one policy it plans with.
        models: the scenario's robot, sensor and target models if they are built already
            (:func:`~infoacq.sim.world.build_world`'s; default: built here).

    Raises:
        ModelError: naming the policy, if its filter or predictor needs ``rank(C G) = n_d``
            (the unknown-input filter) but the sensor cannot see a target's unknown input.
    """
    chosen = scenario.policy_names if policies is None else tuple(policies)
    resolved = [scenario.policy(p) if isinstance(p, str) else p for p in chosen]
    needing = [
        (pol, role, name)
        for pol in resolved
        for role, name in (("filter", pol.filter), ("predictor", pol.predictor_filter))
        if filter_spec(name).needs_observable_input
    ]
    if not needing:
        return
    pol, role, name = needing[0]
    try:
        unstable = _check_input_visible(scenario, models)
    except ModelError as exc:
        raise ModelError(f"policy {pol.name!r} ({role} {name!r}): {exc}") from None
    if unstable is None:
        return
    for pol, role, name in needing:
        text = f"policy {pol.name!r} ({role} {name!r}): {unstable}"
        if not pol.allow_unstable:
            raise ModelError(f"{text}, or set allow_unstable = true in the policy to run it anyway")
        warnings.warn(f"{text} (allow_unstable = true: run anyway)", UserWarning, stacklevel=2)


def _check_input_visible(
    scenario: Scenario,
    models: tuple[MotionModel, SensorModel, tuple[TargetModel, ...]] | None = None,
) -> ModelError | None:
    """Whether the sensor can see every target's unknown input (``rank(C G) = n_d``, else
    raised), and whether the unknown-input filter's error can converge with it
    (:func:`~infoacq.estimation.observability.check_input_error_converges` at the first probe
    state where the rank holds; returned, not raised, as a policy may allow it)."""
    unstable: ModelError | None = None
    if models is None:
        robot = robot_model(scenario)
        models = (robot, sensor_model(scenario, robot), target_models(scenario))
    robot, sensor, targets = models
    for i, model in enumerate(targets):
        G = model.G
        check_sensor_sees_input(sensor, G)
        # C at the target's initial state seen from the origin (constant for the paper's
        # sensor), and from two shifted robot states: a linearised sensor's C varies and
        # may be degenerate at one state (a target on the robot); it is refused only if
        # rank(C G) < n_d at all of them. The planning problem checks rank(C G) wherever
        # it plans.
        y0 = true_start(scenario, 0, i, model)  # the load-time checks' state (run 0)
        probes = np.zeros((3, robot.state_dim))
        probes[1, 0] = probes[2, min(1, robot.state_dim - 1)] = 1.0
        if scenario.robot_count > 1:  # a team's robots apart (their bearings coincide)
            probes = np.concatenate([template_state(scenario, robot)[None], probes])
        errors: list[ModelError] = []
        for x in probes:
            C = np.asarray(sensor.observation_matrix(x, y0), dtype=np.float64)
            try:
                check_input_observable(C, G, sensor)
            except ModelError as exc:
                errors.append(exc)
            else:
                break
        if len(errors) == len(probes):
            raise errors[0]
        if unstable is None:
            try:
                check_input_error_converges(model.matrices(0)[0], G, C, sensor)
            except ModelError as exc:
                unstable = exc
    return unstable


_TEAMS: dict[tuple[tuple[MotionModel, ...], tuple[str, ...]], TeamRobot] = {}
_TEAMS_SIZE = 16


def _team(robots: tuple[MotionModel, ...], names: tuple[str, ...]) -> TeamRobot:
    """One :class:`TeamRobot` per team (robots compared by value): the problems of a study
    share it, and with it its joint tables. A team with a robot that cannot be hashed is a
    team of its own; at most ``_TEAMS_SIZE`` teams are kept (the oldest goes first)."""
    key = (robots, names)
    try:
        team = _TEAMS.get(key)
    except TypeError:  # a robot that cannot be hashed
        return TeamRobot(robots, names)
    if team is None:
        team = _TEAMS[key] = TeamRobot(robots, names)
        while len(_TEAMS) > _TEAMS_SIZE:
            del _TEAMS[next(iter(_TEAMS))]
    return team


@functools.lru_cache(maxsize=16)
def _obstacle_map(
    polygons: tuple[tuple[tuple[float, ...], ...], ...],
    path: str,
    stamp: int,
    threshold: float,
    resolution: float,
    origin: tuple[float, float],
    memory: int,
) -> ObstacleMap:
    """One :class:`ObstacleMap` per configuration (the grid file read once per path,
    modification time ``stamp`` and threshold, under the memory budget ``memory``): the
    problems of a study share it, and with it the compiled tests' packed arrays."""
    with using_memory(memory):
        grid = load_occupancy_grid(path, threshold) if path else None
    vertices = tuple(np.array(p, dtype=np.float64) for p in polygons)
    return ObstacleMap(polygons=vertices, grid=grid, resolution=resolution, origin=origin)
