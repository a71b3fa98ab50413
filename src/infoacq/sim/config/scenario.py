"""The resolved scenario: its top-level keys and the accessors of its data.

A scenario describes one experiment of the kind of the paper's Section VI ("Illustrative
Simulations"): a constant-velocity target pushed by process noise and unknown inputs, a
speed-heading robot carrying a range-limited sensor, clouds that slow the robot and raise the
measurement noise, the planner settings, the policies to compare and the Monte-Carlo study.

:class:`Scenario` is data: its accessors build no model. Its cross-section checks are the
validation stage (:func:`~.validation.validate_scenario`); its models, per-run draws and
planning problems are built by :mod:`infoacq.sim.world`.
"""

# ruff: noqa: RUF009  (key() returns a dataclasses.field, like field() itself)
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..._validate import FloatArray
from ...budget import DEFAULT_MEMORY, GIB
from ...errors import ConfigError
from ...estimation.registry import filter_names, filter_spec
from ...planning.search import DEFAULT_SEARCH_HORIZON
from .filters import FilterConfig, filter_parameters
from .policies import (
    DEFAULT_POLICIES,
    DEFAULT_SEARCH_PARTICLES,
    PRUNING_OPTIONS,
    PlannerConfig,
    PolicyConfig,
    Scalar,
    StudyConfig,
)
from .robots import DEFAULT_ROBOT_NAME, RobotConfig
from .schema import key, to_plain
from .sensors import SensorConfig
from .targets import InputsConfig, TargetConfig
from .toml import dump_toml
from .world_sections import CloudConfig, MapConfig, ObstacleConfig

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
    #: Run even where the filter's error cannot converge with the sensor (a warning).
    allow_unstable: bool = False
    #: The memory budget of one plan in bytes (``[planner] memory``, :mod:`infoacq.budget`).
    memory: int = DEFAULT_MEMORY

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

    # ---- accessors (no model is built) ---------------------------------------------------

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
                    allow_unstable=p.allow_unstable,
                    memory=int(pl.memory * GIB),
                )
        raise ConfigError(
            f"policies: no policy named {name!r}; choose one of {', '.join(self.policy_names)}"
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
