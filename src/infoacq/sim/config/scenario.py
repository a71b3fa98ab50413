"""The resolved scenario: its top-level keys, cross-section checks and the model builders.

A scenario describes one experiment of the kind of the paper's Section VI ("Illustrative
Simulations"): a constant-velocity target pushed by process noise and unknown inputs, a
speed-heading robot carrying a range-limited sensor, clouds that slow the robot and raise the
measurement noise, the planner settings, the policies to compare and the Monte-Carlo study.
"""

# ruff: noqa: RUF009  (key() returns a dataclasses.field, like field() itself)
from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from ..._validate import FloatArray
from ...errors import ConfigError, ModelError
from ...estimation.registry import filter_names, filter_spec
from ...models.obstacle_map import ObstacleMap
from ...models.occupancy_grid import load_occupancy_grid
from ...models.robot import MotionModel
from ...models.sensor_protocol import SensorModel
from ...models.target import LinearTarget, TargetModel
from ...models.team import JOINT_CONTROLS_MAX, TeamRobot, TeamSensor, joint_tree_size, members
from ...models.world import Regions
from ...planning.search import DEFAULT_SEARCH_HORIZON
from .estimate import check_study_size
from .feasibility import START_TRIES, check_numbers, check_start
from .filters import FilterConfig, filter_parameters
from .policies import (
    DEFAULT_POLICIES,
    DEFAULT_SEARCH_PARTICLES,
    PRUNING_OPTIONS,
    Cost,
    PlannerConfig,
    PolicyConfig,
    Scalar,
    StudyConfig,
)
from .robots import DEFAULT_ROBOT_NAME, RobotConfig, StartAround
from .schema import key, model_errors, to_plain
from .sensors import SensorConfig
from .targets import InputsConfig, TargetConfig
from .toml import dump_toml
from .world_sections import CloudConfig, MapConfig, ObstacleConfig

if TYPE_CHECKING:
    from ...planning import PlanningProblem, TrackedTarget

__all__ = ["ResolvedPolicy", "Scenario"]


@dataclass(frozen=True)
class ResolvedPolicy:
    """A policy with every planner setting filled in (see :meth:`Scenario.policy`)."""

    name: str
    method: str
    filter: str
    horizon: int
    epsilon: float
    delta: float
    cost: str
    options: tuple[tuple[str, Scalar], ...] = ()
    #: Attach the optimality certificate to every plan (``[planner] certify``).
    certify: bool = True
    #: The filter whose belief mean the planner places the target at (``None``: ``filter``).
    predictor: str | None = None
    #: Target trajectories sampled from the predictor's belief per plan (1: its mean path).
    samples: int = 1
    #: Search for the target after a missed detection
    #: (:func:`~infoacq.planning.search.detection_search`).
    reacquire: bool = False
    #: Look-ahead of the re-acquisition search.
    search_horizon: int = DEFAULT_SEARCH_HORIZON
    #: Target trajectories sampled for the re-acquisition search.
    search_particles: int = DEFAULT_SEARCH_PARTICLES
    #: Controls of each plan applied before planning again (1: every step).
    replan_every: int = 1

    @property
    def predictor_filter(self) -> str:
        """The predictor's filter name (the policy's ``filter`` unless it names another)."""
        return self.filter if self.predictor is None else self.predictor

    @property
    def estimates_input(self) -> bool:
        """Whether the policy's filter estimates the unknown input (the filter registry's
        ``estimates_input``)."""
        return filter_spec(self.filter).estimates_input

    def plan_options(self) -> dict[str, Any]:
        """Keyword arguments for ``plan(problem, method, **options)``.

        ``epsilon`` and ``delta`` are passed to the methods that take them (see
        :data:`~.policies.PRUNING_OPTIONS`); ``options`` are passed as given.
        """
        opts: dict[str, Any] = {k: getattr(self, k) for k in PRUNING_OPTIONS[self.method]}
        opts.update(dict(self.options))
        return opts


@dataclass(frozen=True, kw_only=True)
class Scenario:
    """A validated, fully resolved scenario. Build it with
    :func:`~.loading.load_scenario`, :func:`~.loading.scenario_from_dict` or
    :func:`~.loading.builtin_scenario`; never mutate, derive with
    :func:`~.loading.with_overrides`.
    """

    name: str = key("scenario", kind="str", doc="the scenario's name (default: the file name)")
    description: str = key("", kind="str", doc="one line saying what the scenario is")
    target: TargetConfig | None = key(
        None,
        kind="table",
        section=TargetConfig,
        omit_default=True,
        doc="the first target and its prior: the same as the first entry of [[targets]]"
        " (its unknown inputs in [inputs])",
    )
    inputs: InputsConfig | None = key(
        None,
        kind="table",
        section=InputsConfig,
        omit_default=True,
        doc="the unknown-input schedule of [target] (a [[targets]] entry has its own inputs)",
    )
    targets: tuple[TargetConfig, ...] = key(
        (),
        kind="tables",
        section=TargetConfig,
        doc="the targets, each with its own model, prior, inputs and truth; with [target],"
        " the targets after it (docs/guide/several-targets.md)",
    )
    robot: RobotConfig | None = key(
        None,
        kind="table",
        section=RobotConfig,
        omit_default=True,
        doc="the robot (of a team, the first; default: the speed-heading robot)",
    )
    sensor: SensorConfig = key(
        factory=SensorConfig,
        kind="table",
        section=SensorConfig,
        doc="the sensor (of every robot without its own)",
    )
    robots: tuple[RobotConfig, ...] = key(
        (),
        kind="tables",
        section=RobotConfig,
        omit_default=True,
        doc="the robots of a team after [robot], each with its own name, motion model, start"
        " and sensor (docs/guide/teams.md)",
    )
    clouds: tuple[CloudConfig, ...] = key(
        (), kind="tables", section=CloudConfig, doc="regions that slow the robot and add noise"
    )
    map: MapConfig = key(
        factory=MapConfig,
        kind="table",
        section=MapConfig,
        omit_default=True,
        doc="an occupancy grid of obstacles, loaded from a file",
    )
    obstacles: tuple[ObstacleConfig, ...] = key(
        (),
        kind="tables",
        section=ObstacleConfig,
        omit_default=True,
        doc="polygon obstacles: block the robot's moves and the sensor's line of sight",
    )
    filters: tuple[tuple[str, FilterConfig], ...] = key(
        (),
        kind="named_tables",
        section=FilterConfig,
        choices=filter_names,
        moved_from=("imm",),
        omit_default=True,
        doc="the filters' parameters, one [filters.NAME] table per filter (of the policies'"
        " filter or predictor), each key declared by the filter's class; a filter without"
        " parameters takes an empty table ([imm]: the deprecated form of [filters.imm])",
    )
    planner: PlannerConfig = key(
        factory=PlannerConfig, kind="table", section=PlannerConfig, doc="defaults of every policy"
    )
    policies: tuple[PolicyConfig, ...] = key(
        DEFAULT_POLICIES,
        kind="tables",
        section=PolicyConfig,
        doc="the policies compared (default: greedy, rvi, rvi-kalman)",
    )
    study: StudyConfig = key(
        factory=StudyConfig, kind="table", section=StudyConfig, doc="the Monte-Carlo study"
    )
    #: Where each target was given in the file (for messages; not a key, not compared).
    target_paths: tuple[str, ...] = field(default=(), compare=False, repr=False)
    #: Whether ``robots`` lists every robot (``[robot]`` first): true once loaded.
    robots_listed: bool = field(default=False, compare=False, repr=False)

    def validate(self, path: str = "") -> Scenario | None:
        """The targets listed (``[target]`` with ``[inputs]`` becomes the first entry of
        ``targets``; every target's ``tau`` filled in), then cross-section checks and
        everything that can be decided before a run.

        In order: the policies; numbers the models can compute with
        (:func:`~.feasibility.check_numbers`); every model built once so that its checks
        run; a start rule that can be satisfied (:func:`~.feasibility.check_start`); a
        study that fits in memory and whose plans can finish
        (:func:`~.estimate.check_study_size`).

        Raises:
            ConfigError: no policy, a name used twice, a cost the policy's filter cannot
                give, ``replan_every`` beyond the horizon, a value a model refuses or
                overflows on, a start annulus covered by clouds, or a study too large to
                run.
        """
        if not self.robots_listed:
            first = RobotConfig() if self.robot is None else self.robot
            if first.name == DEFAULT_ROBOT_NAME:  # the default, given or not
                first = dataclasses.replace(cast(Any, first), name=None)
            listed = (first, *self.robots)
            return dataclasses.replace(
                self, robot=None, robots=listed, robots_listed=True
            ).validate(path)
        if self.target is not None or self.inputs is not None:
            return self._with_targets_listed().validate(path)
        if not self.targets:
            raise ConfigError(
                "target: required table is missing; add [target] with y0 = [...] (or"
                " [[targets]] entries, one per target)"
            )
        if self.targets[0].tau is None or any(t.tau is None for t in self.targets):
            return self._with_time_step_resolved().validate(path)
        if not self.policies:
            raise ConfigError(
                "policies: at least one policy is needed; add [[policies]] with name and method"
                " (or remove the key for the defaults greedy, rvi, rvi-kalman)"
            )
        names = self.policy_names
        for i, n in enumerate(names):
            if n in names[:i]:
                raise ConfigError(f"policies[{i}].name: {n!r} is used twice; give each a new name")
        for i, p in enumerate(self.policies):
            cost = self.planner.cost if p.cost is None else p.cost
            if cost == "state+input" and not filter_spec(p.filter).estimates_input:
                raise ConfigError(
                    f"policies[{i}].cost: 'state+input' needs the unknown-input estimate, which"
                    f" the {p.filter!r} filter does not produce; use cost = 'state' or a filter"
                    " that estimates the input (e.g. 'uif')"
                )
            horizon = self.planner.horizon if p.horizon is None else p.horizon
            if p.replan_every > horizon:
                raise ConfigError(
                    f"policies[{i}].replan_every: {p.replan_every} controls per plan, but a plan"
                    f" has only horizon = {horizon}; use replan_every <= {horizon} or a longer"
                    " horizon"
                )
        self._check_targets()
        check_numbers(self)
        for i in range(self.target_count):
            model_errors(self.target_key(i), functools.partial(self.target_model, i))
        self._check_target_layouts()
        self._check_robots()
        obstacles = model_errors("map", self.obstacle_map)
        self._check_starts_free(obstacles)
        model_errors("sensor", self.sensor_model)
        self._check_sensor_observes_targets()
        model_errors("clouds", lambda: self.regions)
        check_start(self)
        check_study_size(self)
        return self

    def _with_targets_listed(self) -> Scenario:
        """``[target]`` (with ``[inputs]``) as the first entry of ``targets``."""
        if self.target is None:
            raise ConfigError(
                "inputs: [inputs] is the schedule of [target], which is missing; add [target],"
                " or give each [[targets]] entry its own inputs table"
            )
        first = self.target
        if self.inputs is not None:
            if first.inputs != InputsConfig():
                raise ConfigError(
                    "target.inputs: give the first target's inputs in [inputs] or in"
                    " target.inputs, not both; remove one of them"
                )
            first = first.replace(inputs=self.inputs)
        paths = ("target", *(f"targets[{i}]" for i in range(len(self.targets))))
        return dataclasses.replace(
            self,
            target=None,
            inputs=None,
            targets=(first, *self.targets),
            target_paths=paths,
        )

    def _with_time_step_resolved(self) -> Scenario:
        """Every target's ``tau`` where left out: the first's (default 1)."""
        tau = 1.0 if self.targets[0].tau is None else self.targets[0].tau
        return dataclasses.replace(
            self,
            targets=tuple(t.replace(tau=tau if t.tau is None else t.tau) for t in self.targets),
        )

    def _check_target_layouts(self) -> None:
        """Each target has a planar position and planar accelerations as unknown input (what
        the sensors measure and ``inputs`` gives), and the state layout of the first (the
        sensors observe every target alike)."""
        models = self.target_models()
        first = models[0]
        for i, model in enumerate(models):
            where = f"{self.target_key(i)}.type"
            kind = f"target type {self.targets[i].type!r}"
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
                    f" {model.position_index}, but {self.target_key(0)} has n_y ="
                    f" {first.n_y} with the position at {first.position_index}; the sensors"
                    " observe every target alike, so the targets need one state layout"
                )

    def _check_sensor_observes_targets(self) -> None:
        """The sensor's ``C`` has a column per component of the targets' state."""
        robot = self.robot_model()
        sensor = self.sensor_model(robot)
        n_y = self.target_model().n_y
        y0 = np.asarray(self.targets[0].y0, dtype=np.float64)
        C = model_errors(
            "sensor", lambda: np.asarray(sensor.observation_matrix(self.template_state(robot), y0))
        )
        if C.shape[-1] != n_y:
            raise ConfigError(
                f"sensor: its observation matrix C has {C.shape[-1]} columns, but"
                f" {self.target_key(0)} (target type {self.targets[0].type!r}) has a state of"
                f" {n_y} components; choose a sensor type that observes that state (e.g."
                ' "range_bearing", which measures the position the target type declares)'
            )

    def _check_targets(self) -> None:
        """The targets share the time step, and no policy searches for one target of
        several."""
        tau = self.tau
        for i, t in enumerate(self.targets):
            if t.tau != tau:
                raise ConfigError(
                    f"{self.target_key(i)}.tau: the targets share the time step; got"
                    f" {t.tau:g}, but {self.target_key(0)} has tau = {tau:g}; remove the key"
                    f" or set it to {tau:g}"
                )
        if self.target_count > 1:
            for i, p in enumerate(self.policies):
                if p.reacquire:
                    raise ConfigError(
                        f"policies[{i}].reacquire: the re-acquisition search looks for one"
                        f" target, but the scenario tracks {self.target_count}; set reacquire"
                        " = false, or track one target"
                    )

    def _check_robots(self) -> None:
        """Each robot builds, robot names are distinct, no policy plans too large a team
        jointly, and no policy searches with a team."""
        names = self.robot_names
        for i, cfg in enumerate(self.robots):
            where, name = self.robot_key(i), names[i]
            model_errors(where, functools.partial(self._robot_of, cfg), own="robot")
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
                first = self.robot_label(names.index(name))
                raise ConfigError(
                    f"{where}.name: {name!r} is already the name of {first}; give each"
                    " robot its own name"
                )
        if self.robot_count == 1:
            return
        team = cast(TeamRobot, self.robot_model())  # of robot_count > 1 robots
        for i, p in enumerate(self.policies):
            pol = self.policy(p.name)
            if pol.reacquire:
                raise ConfigError(
                    f"policies[{i}].reacquire: the re-acquisition search moves one robot, but"
                    f" the scenario has a team of {team.size}; set reacquire = false"
                )
            count = team.joint_control_count
            if pol.method != "coordinate_descent" and count > JOINT_CONTROLS_MAX:
                nodes = joint_tree_size(team, pol.horizon)
                raise ConfigError(
                    f"policies[{i}].method: {pol.method!r} plans the team of {team.size}"
                    f" robots jointly: {count:,} joint controls a step, a tree of about"
                    f" {nodes:.3g} nodes over horizon {pol.horizon} (more than"
                    f" {JOINT_CONTROLS_MAX:,} joint controls); use method ="
                    ' "coordinate_descent"'
                )

    # ---- builders ------------------------------------------------------------------------

    @property
    def robot_count(self) -> int:
        """The robots of the team: ``[robot]`` and each ``[[robots]]``."""
        return len(self.robots)

    @property
    def robot_names(self) -> tuple[str, ...]:
        """Every robot's name, in order (``[robot]``'s default: ``"robot 1"``)."""
        return tuple(DEFAULT_ROBOT_NAME if cfg.name is None else cfg.name for cfg in self.robots)

    @property
    def sensor_configs(self) -> tuple[SensorConfig, ...]:
        """Every robot's sensor section, in order (``[sensor]`` for a robot that gives
        none)."""
        return tuple(self.sensor if r.sensor is None else r.sensor for r in self.robots)

    @staticmethod
    def robot_key(index: int) -> str:
        """The key path of robot ``index``: ``robot`` or ``robots[i]``."""
        return "robot" if index == 0 else f"robots[{index - 1}]"

    @classmethod
    def robot_label(cls, index: int) -> str:
        """Robot ``index``'s section in words: ``[robot]`` or ``robots[i]``."""
        return "[robot]" if index == 0 else cls.robot_key(index)

    def _robot_of(self, cfg: RobotConfig) -> MotionModel:
        """One robot's model from its section."""
        return cfg.model({"clouds": self.regions, "tau": self.tau})

    @property
    def target_count(self) -> int:
        """The number of targets."""
        return len(self.targets)

    @property
    def tau(self) -> float:
        """The time step ``τ`` every target (and the robot) shares."""
        tau = self.targets[0].tau
        assert tau is not None  # filled in at load
        return float(tau)

    def target_key(self, index: int) -> str:
        """Where target ``index`` was given: ``targets[i]``, or, in a file with ``[target]``,
        ``target`` for the first and ``targets[i - 1]`` for the others."""
        if self.target_paths:
            return self.target_paths[index]
        return f"targets[{index}]"

    def target_inputs_key(self, index: int) -> str:
        """Where target ``index``'s inputs were given: ``inputs`` for ``[target]``'s, else
        ``targets[i].inputs``."""
        where = self.target_key(index)
        return "inputs" if where == "target" else f"{where}.inputs"

    def target_models(self) -> tuple[TargetModel, ...]:
        """Every target's model (:meth:`target_model`), in order."""
        return tuple(self.target_model(i) for i in range(self.target_count))

    def target_position(self, index: int = 0) -> FloatArray:
        """Target ``index``'s true initial position: the components of ``y0`` its model
        declares as the position (``position_index``)."""
        position = self.target_model(index).position_index
        return np.array(self.targets[index].y0, dtype=np.float64)[list(position)]

    def tracked_targets(
        self, models: Sequence[LinearTarget], estimates: Any, covariances: Any
    ) -> tuple[TrackedTarget, ...]:
        """The targets of a planning problem: ``models`` with the beliefs ``estimates``
        ``(M, n_y)`` and ``covariances`` ``(M, n_y, n_y)`` and their weights."""
        from ...planning import TrackedTarget

        return tuple(
            TrackedTarget(models[i], estimates[i], covariances[i], weight=cfg.weight)
            for i, cfg in enumerate(self.targets)
        )

    @property
    def regions(self) -> Regions:
        """The clouds as a :class:`~infoacq.models.world.Regions` union (``to_list()`` gives
        plain dictionaries)."""
        return Regions(tuple(c.region() for c in self.clouds))

    def obstacle_map(self) -> ObstacleMap:
        """The obstacles: the ``[map]`` grid (if ``map.file`` is given) and the
        ``[[obstacles]]`` polygons (the empty map if neither is)."""
        polygons = tuple(o.vertices for o in self.obstacles)
        m = self.map
        if not m.file:
            return _obstacle_map(polygons, "", -1, m.occupied_threshold, 1.0, (0.0, 0.0))
        p = Path(m.file)
        stamp = p.stat().st_mtime_ns if p.is_file() else -1
        return _obstacle_map(polygons, str(p), stamp, m.occupied_threshold, m.resolution, m.origin)

    def _check_starts_free(self, obstacles: ObstacleMap) -> None:
        """Explicit start states lie outside every obstacle, and no two robots' explicit
        starts of the same run overlap (runs ``0 … min(runs, ∏ len) - 1``)."""
        explicit: list[tuple[int, tuple[tuple[float, ...], ...]]] = []
        for r, cfg in enumerate(self.robots):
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
                    f"{self.robot_key(r)}.start[{i}]: the start {list(start[i][:2])} of run"
                    f" {i} lies in an obstacle ([map] or [[obstacles]]); move it into free space"
                )
        if len(explicit) < 2:
            return
        runs = min(self.study.runs, math.prod(len(start) for _, start in explicit))
        for run in range(runs):
            placed: list[tuple[int, FloatArray]] = []
            for r, start in explicit:
                p = np.array(start[run % len(start)][:2], dtype=np.float64)
                self._check_apart(r, p, placed, run, f"start[{run % len(start)}]")
                placed.append((r, p))

    def _check_apart(
        self, r: int, p: FloatArray, placed: Sequence[tuple[int, FloatArray]], run: int, key: str
    ) -> None:
        """Robot ``r`` starting at ``p`` overlaps no robot ``placed`` before it (their
        distance is at least the sum of their ``radius``).

        Raises:
            ConfigError: naming robot ``r``'s start key and the robot it starts inside.
        """
        hit = self._overlapped(r, p, placed)
        if hit is not None:
            other, q = hit
            configs = self.robots
            need = configs[r].radius + configs[other].radius
            raise ConfigError(
                f"{self.robot_key(r)}.{key}: the start {p.tolist()} of run {run} lies"
                f" inside {self.robot_label(other)} ({self.robot_names[other]!r}, starting at"
                f" {q.tolist()}); the robots' radii need them {need:g} m apart, move one"
                " start"
            )

    def _overlapped(
        self, r: int, p: FloatArray, placed: Sequence[tuple[int, FloatArray]]
    ) -> tuple[int, FloatArray] | None:
        """The first robot ``placed`` that robot ``r`` starting at ``p`` overlaps (closer
        than the sum of their ``radius``), or None."""
        configs = self.robots
        for other, q in placed:
            if float(np.hypot(*(p - q))) < configs[r].radius + configs[other].radius:
                return other, q
        return None

    def target_model(self, index: int = 0) -> TargetModel:
        """Target ``index``'s model: its ``type`` (default the constant-velocity target of
        Section VI) from its keys, with the time step ``τ``."""
        return self.targets[index].model(self.tau)

    def robot_model(self) -> MotionModel:
        """The robot (``robot.type``, default the speed-heading robot) from its keys (in the
        model's units: headings and turn rates in radians), with the target's time step and
        slowed down in the clouds. With ``[[robots]]``, the team of ``[robot]`` and them as
        one :class:`~infoacq.models.team.TeamRobot` (named by ``robot_names``)."""
        if self.robot_count == 1:
            return self._robot_of(self.robots[0])
        robots = tuple(self._robot_of(cfg) for cfg in self.robots)
        return _team(robots, self.robot_names)

    def sensor_model(self, robot: Any = None, target: TargetModel | None = None) -> SensorModel:
        """The sensor (``sensor.type``, default the range sensor) from its keys; a field the
        sensor class fills from ``[[clouds]]`` gets the clouds (the range sensor is noisier
        in them), the map blocks its view, its field of view turns with the robot's heading
        (``heading_index``) and it finds the target's position where the first target's
        model declares it (``position_index``).

        Args:
            robot: the scenario's robot if it is built already (default: built here).
            target: the first target's model if it is built already (default: built here).
        """
        robot = self.robot_model() if robot is None else robot
        obstacles = self.obstacle_map()
        occlusion = None if obstacles.is_empty else obstacles
        position = (self.target_model() if target is None else target).position_index
        if len(members(robot)) == 1:
            heading = getattr(robot, "heading_index", None)
            return self.sensor.model(
                self.regions, obstacles=occlusion, robot_heading=heading, target_position=position
            )
        sensors = tuple(
            model_errors(
                "sensor" if i == 0 or cfg is self.sensor else f"{self.robot_key(i)}.sensor",
                functools.partial(
                    cfg.model,
                    self.regions,
                    obstacles=occlusion,
                    robot_heading=getattr(member, "heading_index", None),
                    target_position=position,
                ),
                own="sensor",
            )
            for i, (cfg, member) in enumerate(zip(self.sensor_configs, robot.robots, strict=True))
        )
        return TeamSensor(robot, sensors)

    def check_runnable(self) -> None:
        """Refuse a scenario whose policies cannot run, before anything is simulated.

        Raises:
            ModelError: if a policy's filter or predictor needs ``rank(C G) = n_d`` (the
                unknown-input filter) but the sensor cannot see the unknown input.
        """
        from ...estimation.observability import check_input_observable, check_sensor_sees_input

        if any(
            filter_spec(name).needs_observable_input
            for pol in map(self.policy, self.policy_names)
            for name in (pol.filter, pol.predictor_filter)
        ):
            robot = self.robot_model()
            sensor = self.sensor_model(robot)
            G = self.target_model().G
            check_sensor_sees_input(sensor, G)
            # C at the target's initial state seen from the origin (constant for the paper's
            # sensor), and from two shifted robot states: a linearised sensor's C varies and
            # may be degenerate at one state (a target on the robot); it is refused only if
            # rank(C G) < n_d at all of them. The planning problem checks rank(C G) wherever
            # it plans.
            y0 = np.asarray(self.targets[0].y0, dtype=np.float64)
            probes = np.zeros((3, robot.state_dim))
            probes[1, 0] = probes[2, min(1, robot.state_dim - 1)] = 1.0
            if self.robot_count > 1:  # a team's robots apart (their bearings coincide)
                probes = np.concatenate([self.template_state(robot)[None], probes])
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

    def template_state(self, robot: MotionModel | None = None) -> FloatArray:
        """A robot state where the models can be checked before a run: zeros for one robot;
        for a team, every robot at its first explicit start, or (a random start) on a circle
        of 10 m around the first target, robot ``r`` at angle ``2π r / R`` (robots in one
        place would see the target along one line).

        Args:
            robot: the scenario's robot if it is built already (default: built here).
        """
        if self.robot_count == 1:
            robot = self.robot_model() if robot is None else robot
            return np.zeros(int(robot.state_dim))
        centre = self.target_position()
        states = []
        for r, cfg in enumerate(self.robots):
            if isinstance(cfg.start, StartAround):
                a = 2.0 * math.pi * r / self.robot_count
                p = centre + 10.0 * np.array([math.cos(a), math.sin(a)])
                states.append(cfg.start_state(0, centre, p))
            else:
                states.append(cfg.start_state(0, centre))
        return np.concatenate(states)

    def filter_parameters(self, name: str) -> dict[str, Any]:
        """The scenario's parameters of filter ``name`` (its ``[filters.NAME]`` table, the
        defaults of the keys it leaves out; none for a filter that declares no keys), as
        keyword arguments of ``FilterSpec.make_filter``."""
        return filter_parameters(self.filters, name)

    def sigma0(self, index: int = 0) -> FloatArray:
        """Target ``index``'s prior covariance ``Σ₀`` as an ``(n_y, n_y)`` array."""
        return self.targets[index].sigma0_matrix()

    @property
    def policy_names(self) -> tuple[str, ...]:
        """Names of the policies, in file order."""
        return tuple(p.name for p in self.policies)

    def policy(self, name: str) -> ResolvedPolicy:
        """The policy ``name`` with every planner setting filled in from ``[planner]``."""
        for p in self.policies:
            if p.name == name:
                pl = self.planner
                return ResolvedPolicy(
                    name=p.name,
                    method=p.method,
                    filter=p.filter,
                    horizon=pl.horizon if p.horizon is None else p.horizon,
                    epsilon=pl.epsilon if p.epsilon is None else p.epsilon,
                    delta=pl.delta if p.delta is None else p.delta,
                    cost=pl.cost if p.cost is None else p.cost,
                    options=p.options,
                    certify=pl.certify if p.certify is None else p.certify,
                    predictor=p.predictor,
                    samples=p.samples,
                    reacquire=p.reacquire,
                    search_horizon=p.search_horizon,
                    search_particles=p.search_particles,
                    replan_every=p.replan_every,
                )
        raise ConfigError(
            f"policies: no policy named {name!r}; choose one of {', '.join(self.policy_names)}"
        )

    def problem_at(
        self,
        robot_state: Any,
        estimate: Any,
        covariance: Any,
        k: int = 0,
        policy: str | ResolvedPolicy | None = None,
    ) -> PlanningProblem:
        """The planning problem at time ``k`` from the filter's current belief.

        Args:
            robot_state: ``(n_x,)`` the robot's state ``x_k``.
            estimate: ``(M, n_y)`` the filter's estimates ``ŷ_k`` (never the true targets),
                one per target (``(n_y,)`` for one target).
            covariance: ``(M, n_y, n_y)`` the filter's covariances ``Σ_k`` (``(n_y, n_y)``
                for one target).
            k: the time index (``k0`` of the problem).
            policy: a policy name or resolved policy (default: the first policy); gives
                the horizon, cost and filter.
        """
        from ...planning import PlanningProblem

        if policy is None:
            policy = self.policies[0].name
        pol = self.policy(policy) if isinstance(policy, str) else policy
        robot = self.robot_model()
        y = np.asarray(estimate, dtype=np.float64)
        S = np.asarray(covariance, dtype=np.float64)
        models = self.target_models()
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
            sensor=self.sensor_model(robot),
            targets=self.tracked_targets(models, y.reshape(M, n), S.reshape(M, n, n)),
            horizon=pol.horizon,
            cost=cast(Cost, pol.cost),
            filter=pol.filter,
            k0=k,
            filter_parameters=self.filter_parameters(pol.filter),
            obstacles=self.obstacle_map(),
        )

    # ---- per-run randomness --------------------------------------------------------------

    def initial_estimate(self, rng: np.random.Generator, index: int = 0) -> FloatArray:
        """The filter's ``ŷ₀`` of target ``index`` (see :attr:`TargetConfig.estimate`);
        ``rng`` is the run's estimate stream of that target (``n_y`` standard normals are
        drawn whatever the mode)."""
        cfg = self.targets[index]
        e = rng.standard_normal(len(cfg.y0))
        y0 = np.array(cfg.y0)
        est = cfg.estimate
        if est == "sampled":
            return y0 + np.linalg.cholesky(cfg.sigma0_matrix()) @ e
        if est == "truth":
            return y0
        return np.array(est, dtype=np.float64)

    def start_state(
        self,
        run_index: int,
        rng: np.random.Generator,
        robot_rngs: Sequence[np.random.Generator] = (),
        centre: FloatArray | None = None,
    ) -> FloatArray:
        """The robot's start state ``x_0`` for run ``run_index`` (a team's: every robot's
        start side by side).

        A random start around the target is resampled until it lies outside every
        obstacle (and, with ``outside_clouds``, outside the clouds) and, in a team, apart
        from the robots placed before it (``radius``; the robots with explicit starts are
        placed first, in order, then the random ones); an explicit start inside an obstacle
        or another robot's explicit start is refused.

        Args:
            run_index: the run (selects an explicit start state ``i mod len``).
            rng: the run's start stream (used for :class:`~.sections.StartAround`).
            robot_rngs: the start streams of the ``[[robots]]``, one each (their own
                streams: adding a robot leaves the others' starts unchanged).
            centre: the first target's true initial position, where a random start is
                centred (default: :meth:`target_position`, which builds the target's model).

        Raises:
            ConfigError: naming ``robot.start[i]`` (or ``robots[j].start[i]``, and the run)
                if an explicit start lies in an obstacle or another robot, ``robot.start``
                if no free random start was found, or too few streams for the team.
        """
        if len(robot_rngs) != self.robot_count - 1:
            raise ConfigError(
                f"start_state: the team has {self.robot_count - 1} robots in [[robots]]; pass one"
                f" start stream each as robot_rngs (got {len(robot_rngs)})"
            )
        streams = (rng, *robot_rngs)
        states: dict[int, FloatArray] = {}
        placed: list[tuple[int, FloatArray]] = []
        # explicit starts first (fixed; checked against each other), then the random ones,
        # each drawn apart from every robot placed before it
        explicit = [r for r, c in enumerate(self.robots) if not isinstance(c.start, StartAround)]
        drawn = [r for r in range(self.robot_count) if r not in explicit]
        for r in (*explicit, *drawn):
            state = self._robot_start(r, run_index, streams[r], placed, centre)
            states[r] = state
            placed.append((r, np.asarray(state[:2], dtype=np.float64)))
        if len(states) == 1:
            return states[0]
        return np.concatenate([states[r] for r in range(self.robot_count)])

    def _robot_start(
        self,
        r: int,
        run_index: int,
        rng: np.random.Generator,
        placed: Sequence[tuple[int, FloatArray]],
        centre: FloatArray | None = None,
    ) -> FloatArray:
        """Robot ``r``'s start state of run ``run_index`` (:meth:`start_state`), apart from
        the robots ``placed`` before it."""
        cfg = self.robots[r]
        path = self.robot_key(r)
        start = cfg.start
        obstacles = self.obstacle_map()
        centre = self.target_position() if centre is None else centre
        if not isinstance(start, StartAround):
            state = cfg.start_state(run_index, centre)
            i = run_index % len(start)
            if not obstacles.is_empty and bool(obstacles.contains(state[:2])):
                raise ConfigError(
                    f"{path}.start[{i}]: the start {list(start[i])[:2]} of run {run_index} lies"
                    " in an obstacle ([map] or [[obstacles]]); move the start into free space"
                )
            self._check_apart(r, np.asarray(state[:2]), placed, run_index, f"start[{i}]")
            return state
        regions = self.regions
        lo, hi = start.min_distance, start.max_distance
        for _ in range(START_TRIES):
            radius = math.sqrt(rng.uniform(lo**2, hi**2))
            a = rng.uniform(0.0, 2.0 * math.pi)
            p = centre + radius * np.array([math.cos(a), math.sin(a)])
            if start.outside_clouds and len(regions) and bool(regions.contains(p)):
                continue
            if not obstacles.is_empty and bool(obstacles.contains(p)):
                continue
            if self._overlapped(r, p, placed) is not None:
                continue
            return cfg.start_state(run_index, centre, p)
        others = " and the robots placed before it" if placed else ""
        raise ConfigError(
            f"{path}.start: no start position outside the clouds and obstacles{others} was"
            f" found in the annulus {lo:g}..{hi:g} m around the target; widen it, move the"
            " obstacles or set outside_clouds = false"
        )

    # ---- serialisation -------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        """The resolved configuration as plain TOML-compatible data, every default filled.

        Policy settings that inherit from ``[planner]`` are left out (TOML has no null, and
        writing them would break the inheritance); :meth:`policy` resolves them.
        ``scenario_from_dict(s.to_dict()) == s``.
        """
        data: dict[str, Any] = to_plain(self)
        first, *rest = data.pop("robots")
        out: dict[str, Any] = {}
        for k, v in data.items():  # [robot] before [sensor], the others as [[robots]]
            if k == "sensor":
                out["robot"] = first
            out[k] = v
            if k == "sensor" and rest:
                out["robots"] = rest
        return out

    def to_toml(self, path: str | Path | None = None) -> str:
        """The resolved configuration as TOML text (also written to ``path`` if given).

        ``tomllib.loads(s.to_toml()) == s.to_dict()``.
        """
        text = dump_toml(self.to_dict())
        if path is not None:
            Path(path).write_text(text, encoding="utf-8")
        return text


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
) -> ObstacleMap:
    """One :class:`ObstacleMap` per configuration (the grid file read once per path,
    modification time ``stamp`` and threshold): the problems of a study share it, and with
    it the compiled tests' packed arrays."""
    grid = load_occupancy_grid(path, threshold) if path else None
    vertices = tuple(np.array(p, dtype=np.float64) for p in polygons)
    return ObstacleMap(polygons=vertices, grid=grid, resolution=resolution, origin=origin)
