"""The model sections of a scenario file, each key declared once (field, default, range, doc).

Every section is a frozen dataclass (hashable, picklable: tuples only, no arrays) whose
fields are declared with :func:`~.schema.key`; the generic engine in :mod:`.schema` parses,
validates, writes and lists them. A section's cross-checks are its ``validate(path)``
method, next to its declaration. The sensor's, the robot's and the target's keys are declared
on the selected model class itself (:func:`~infoacq.models._config.config_key`), the names of the
model types in :mod:`infoacq.models.registry`. The planning sections are in :mod:`.policies`.
"""

# ruff: noqa: RUF009  (key() returns a dataclasses.field, like field() itself)
from __future__ import annotations

import builtins
import dataclasses
import functools
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, Literal, TypeVar, cast

import numpy as np

from ..._validate import FloatArray, check_covariance
from ...errors import ConfigError
from ...estimation.imm import MODE_NAMES, check_transition_matrix
from ...estimation.registry import filter_spec
from ...models._config import CONFIG_KEY, CONFIG_UNIT, FROM_SCENARIO, to_file_units, to_model_units
from ...models.obstacle_map import check_polygon
from ...models.occupancy_grid import DEFAULT_OCCUPIED_THRESHOLD
from ...models.registry import REGIONS, ROBOTS, SENSORS, TARGETS, model_type
from ...models.robot import MotionModel
from ...models.sensor_protocol import SensorModel
from ...models.sensor_view import LineOfSight
from ...models.target import TargetModel
from ...models.world import Region, Regions
from .schema import Key, check_value, join, key, model_errors

__all__ = [
    "CloudConfig",
    "ImmConfig",
    "InputsConfig",
    "MapConfig",
    "ObstacleConfig",
    "RandomInputs",
    "RobotConfig",
    "SensorConfig",
    "StartAround",
    "TargetConfig",
    "robot_section",
    "sensor_section",
    "target_section",
]


def _rows(matrix: Any) -> tuple[tuple[float, ...], ...]:
    return tuple(tuple(float(v) for v in row) for row in np.asarray(matrix).tolist())


def _matrix_form(doc: str, n: int) -> Key:
    return Key("matrix", doc, rows=n, length=n)


# --------------------------------------------------------------------------------------------
# [inputs]
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class RandomInputs:
    """``inputs.random``: random sharp accelerations at the scheduled steps.

    Each acceleration has a direction uniform on the circle and a magnitude uniform in
    ``magnitude``; with ``seed`` the schedule is the same in every run, without it each run
    draws its own from its input stream (the same for every policy).
    """

    magnitude: tuple[float, float] = key(
        kind="floats", length=2, doc="[low, high] of the magnitudes"
    )
    seed: int | None = key(
        None, kind="int", low=0, doc="seed of the schedule, the same in every run"
    )

    def validate(self, path: str) -> None:
        """``0 <= low <= high``."""
        lo, hi = self.magnitude
        if lo < 0 or hi < lo:
            raise ConfigError(
                f"{path}.magnitude: must be [low, high] with 0 <= low <= high; got"
                f" {list(self.magnitude)}"
            )


@dataclass(frozen=True, kw_only=True)
class InputsConfig:
    """``[inputs]``: the unknown-input schedule ``d_k`` (zero except at ``steps``).

    Steps at or beyond the study's number of steps are ignored (so that a shortened study
    keeps the same schedule).
    """

    steps: tuple[int, ...] = key((), kind="ints", low=0, doc="time steps of the manoeuvres")
    accelerations: tuple[tuple[float, float], ...] | None = key(
        None, kind="matrix", length=2, doc="one [a1, a2] per step"
    )
    random: RandomInputs | None = key(
        None,
        kind="table",
        section=RandomInputs,
        conflicts=("accelerations",),
        doc="random accelerations instead of given ones",
    )

    def validate(self, path: str) -> None:
        """Distinct steps, and one acceleration (given or random) per step."""
        if len(set(self.steps)) != len(self.steps):
            raise ConfigError(f"{path}.steps: steps must be distinct; remove the repeated step")
        if self.accelerations is not None and len(self.accelerations) != len(self.steps):
            raise ConfigError(
                f"{path}.accelerations: must have one [a1, a2] pair per step"
                f" ({len(self.steps)}); got {len(self.accelerations)}"
            )
        if self.steps and self.accelerations is None and self.random is None:
            raise ConfigError(
                f"{path}: steps are given but not what happens at them; add accelerations ="
                " [[a1, a2], ...] or random = {magnitude = [low, high]}"
            )

    def schedule(self, n_steps: int, rng: np.random.Generator | None = None) -> FloatArray:
        """The inputs ``d_0 … d_{T-1}`` as a ``(T, 2)`` array.

        Args:
            n_steps: ``T``.
            rng: the run's input stream; used only for a random schedule without a seed.
        """
        d = np.zeros((n_steps, 2))
        if self.accelerations is not None:
            for k, a in zip(self.steps, self.accelerations, strict=True):
                if k < n_steps:
                    d[k] = a
        elif self.random is not None:
            if self.random.seed is not None:
                rng = np.random.default_rng(self.random.seed)
            elif rng is None:
                raise ConfigError(
                    "inputs.random: a random schedule without a seed needs the run's stream;"
                    " pass rng or set inputs.random.seed"
                )
            lo, hi = self.random.magnitude
            n = len(self.steps)
            mag = rng.uniform(lo, hi, size=n)
            ang = rng.uniform(0.0, 2.0 * np.pi, size=n)
            acc = mag[:, None] * np.stack([np.cos(ang), np.sin(ang)], axis=-1)
            for k, a in zip(self.steps, acc, strict=True):
                if k < n_steps:
                    d[k] = a
        return d


# --------------------------------------------------------------------------------------------
# [robot]
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class StartAround:
    """``robot.start = {around_target = true, ...}``: random start near the target.

    The start position is uniform (by area) in the annulus ``min_distance ≤ r ≤
    max_distance`` around the target's true initial position, optionally rejecting points
    inside clouds; the start velocity is zero.
    """

    around_target: bool = key(
        True, kind="bool", required=True, doc="must be true: a random start around the target"
    )
    min_distance: float = key(5.0, kind="float", low=0.0, doc="inner radius of the annulus")
    max_distance: float = key(
        15.0, kind="float", low=0.0, low_open=True, doc="outer radius of the annulus"
    )
    outside_clouds: bool = key(True, kind="bool", doc="reject start points inside clouds")

    def validate(self, path: str) -> None:
        """``around_target`` is true and the annulus is not empty."""
        if not self.around_target:
            raise ConfigError(
                f"{path}.around_target: must be true for a random start; give explicit"
                " start states as start = [[p1, p2], ...] instead"
            )
        if self.max_distance < self.min_distance:
            raise ConfigError(
                f"{path}.max_distance: must be >= min_distance ({self.min_distance:g}); got"
                f" {self.max_distance:g}"
            )


#: The robot type of a scenario that names none: the paper's speed-heading robot.
DEFAULT_ROBOT = "speed_heading"

#: The keys every robot type has, written after the model's keys (``type`` last).
_START_KEY = Key(
    "one_of",
    "a random start around the target, or explicit start states [[p1, p2], ...]",
    expect="a table {around_target = true, ...} or an array of start states",
    forms=(
        ("table", Key("table", "random start", section=StartAround)),
        ("array", Key("matrix", "explicit start states")),
    ),
)
_ROBOT_TYPE_KEY = Key("str", "robot model type", choices=lambda: tuple(ROBOTS), omit_default=True)

#: The name of ``[robot]`` when the file gives none (results and figures of a team use it).
DEFAULT_ROBOT_NAME = "robot 1"
#: The body radius of a robot when the file gives none (metres).
DEFAULT_ROBOT_RADIUS = 0.5
_ROBOT_NAME_KEY = Key(
    "str",
    "the robot's name in a team (results and figures; [robot]'s default: \"robot 1\";"
    " required in [[robots]])",
    omit_default=True,
)
_ROBOT_RADIUS_KEY = Key(
    "float",
    "the robot's body radius [m]: no robot may start inside another (team starts only;"
    " the planners do not avoid collisions between robots)",
    low=0.0,
    hint="a radius in metres",
    omit_default=True,
)


class TypedSection:
    """A section whose keys are those of the model type its ``type`` key names (``[robot]``,
    ``[sensor]``).

    Each type has its own frozen dataclass, a subclass made once by the section's
    :meth:`section` (:func:`robot_section`, :func:`sensor_section`); building the section's
    class (``RobotConfig(**keys)``) builds the dataclass of ``keys["type"]`` (default
    :attr:`default_type`). The schema engine asks :meth:`section_for` which dataclass parses
    a table and :meth:`variants` for the key list.
    """

    #: The section's name in files and messages (``"robot"``, ``"sensor"``).
    section_name: ClassVar[str]
    #: The type of a section that names none.
    default_type: ClassVar[str]
    #: The declaration of the ``type`` key (its choices: the registry's names).
    type_key: ClassVar[Key]
    #: The model types by name (the registry, read live).
    registry: ClassVar[Mapping[str, builtins.type[Any]]]
    #: The model type and class a type's dataclass configures (set on each dataclass).
    type_name: ClassVar[str]
    model_class: ClassVar[builtins.type[Any]]
    type: str

    @classmethod
    def section(cls, name: str) -> builtins.type[TypedSection]:
        """The dataclass of model type ``name``."""
        raise NotImplementedError  # pragma: no cover - each section defines it

    def __new__(cls, **values: Any) -> TypedSection:
        if "type_name" not in vars(cls):  # the section's class: the type's dataclass
            cls = cls.section(values.get("type", cls.default_type))
        return object.__new__(cls)

    @classmethod
    def section_for(cls, data: Mapping[str, Any], path: str) -> builtins.type[TypedSection]:
        """The dataclass of the model type that ``data`` names (the schema engine's hook)."""
        if "type" not in data:
            return cls.section(cls.default_type)
        return cls.section(check_value(join(path, "type"), data["type"], cls.type_key))

    @classmethod
    def variants(cls) -> dict[str, builtins.type[Any]]:
        """The dataclass of every registered model type, by label (for the key list)."""
        return {f"type {name!r}": cls.section(name) for name in cls.registry}

    @classmethod
    def _base(cls) -> builtins.type[TypedSection]:
        """The section's class (``RobotConfig``, ``SensorConfig``) of a type's dataclass."""
        return next(c for c in cls.__mro__ if "section" in vars(c))

    def __post_init__(self) -> None:
        own, default = self.type_name, self.default_type
        if self.type == default and own != default:
            object.__setattr__(self, "type", own)  # left at the default: this section's type
        elif self.type != own:
            name, base = self.section_name, self._base().__name__
            raise ConfigError(
                f"{name}.type: this section configures {name} type {own!r}, not"
                f" {self.type!r}; build {base}(type={self.type!r}, ...) instead"
            )

    def __reduce__(self) -> tuple[Any, ...]:
        # Each type's dataclass is made at run time: pickle by section, type and key values.
        values = tuple((f.name, getattr(self, f.name)) for f in dataclasses.fields(self))  # type: ignore[arg-type]
        return (_rebuild_section, (self._base(), values))


def _rebuild_section(
    base: builtins.type[TypedSection], values: tuple[tuple[str, Any], ...]
) -> TypedSection:
    return base(**dict(values))


class RobotConfig(TypedSection):
    """``[robot]``: ``type`` (a name of :data:`~infoacq.models.registry.ROBOTS`, default the
    speed-heading robot of Section VI), ``start``, and the keys the selected robot class
    declares on its constructor fields (:func:`~infoacq.models._config.config_key`: default,
    range, meaning and the file's unit declared once, on the model; headings and turn rates
    are degrees here, radians in the model).

    ``start`` is a :class:`StartAround`, or explicit start states in the forms the robot
    class accepts (its ``start_state``: ``[p1, p2]`` or ``[p1, p2, v1, v2]`` for the
    speed-heading robot), run ``i`` using entry ``i mod len``.

    Each robot type has its own frozen dataclass (made once per registered class by
    :func:`robot_section`, a subclass of this one); ``RobotConfig(**keys)`` builds the one of
    ``keys["type"]`` (default :data:`DEFAULT_ROBOT`), so ``RobotConfig()`` is the
    speed-heading robot's defaults. The model's own keys are attributes (``config.speeds``).
    """

    start: StartAround | tuple[tuple[float, ...], ...]
    name: str | None
    radius: float
    sensor: SensorConfig | None
    #: ``(name, kind, file unit)`` of the model's keys, in the model's field order.
    model_keys: ClassVar[tuple[tuple[str, str, str | None], ...]]
    #: ``(field, source)`` of the model's fields filled from other scenario sections.
    model_sources: ClassVar[tuple[tuple[str, str], ...]]

    section_name: ClassVar[str] = "robot"
    default_type: ClassVar[str] = DEFAULT_ROBOT
    type_key: ClassVar[Key] = _ROBOT_TYPE_KEY
    registry: ClassVar[Mapping[str, builtins.type[Any]]] = ROBOTS

    @classmethod
    def section(cls, name: str) -> builtins.type[TypedSection]:
        """:func:`robot_section`."""
        return robot_section(name)

    def validate(self, path: str) -> None:
        """Explicit start states are given and each has a form the robot class accepts."""
        if isinstance(self.start, tuple):
            if not self.start:
                raise ConfigError(f"{path}.start: give at least one start state [p1, p2]")
            for i, state in enumerate(self.start):
                where = f"{path}.start[{i}]"
                model_errors(path, functools.partial(self.model_class.start_state, state, where))

    def model(self, sources: Mapping[str, Any]) -> MotionModel:
        """The robot: the model's keys in model units (arrays for matrices) and the fields
        filled from other sections (``sources``: ``"clouds"``, the scenario's regions, and
        ``"tau"``, the target's time step)."""
        values = _model_values(self, self.model_keys)
        values.update(_source_values("robot", self.model_class, self.model_sources, sources))
        robot: MotionModel = self.model_class(**values)
        return robot

    def start_state(self, run_index: int, target: Any, position: Any = None) -> FloatArray:
        """The robot's start state of run ``run_index``: explicit entry ``i mod len``, or the
        robot class's state at a random start ``position`` near ``target`` (the target's
        initial position)."""
        if isinstance(self.start, tuple):
            return cast(
                FloatArray,
                self.model_class.start_state(self.start[run_index % len(self.start)]),
            )
        return cast(FloatArray, self.model_class.start_at(position, target))


def _model_values(
    config: Any, model_keys: tuple[tuple[str, str, str | None], ...]
) -> dict[str, Any]:
    """The model's keys of a section as model values: in the model's units, matrices as
    arrays."""
    out: dict[str, Any] = {}
    for name, kind, unit in model_keys:
        value = to_model_units(getattr(config, name), unit)
        out[name] = np.array(value, dtype=np.float64) if kind == "matrix" else value
    return out


def _source_values(
    section: str,
    model: type[Any],
    model_sources: tuple[tuple[str, str], ...],
    sources: Mapping[str, Any],
) -> dict[str, Any]:
    """The model's fields filled from other scenario sections."""
    out: dict[str, Any] = {}
    for name, source in model_sources:
        if source not in sources:
            raise ConfigError(
                f"{section}: {model.__name__}.{name} asks for scenario section {source!r}; a"
                f" {section} field can come from {', '.join(sources)}"
            )
        out[name] = sources[source]
    return out


#: Each robot type's dataclass, by (name, registered class), made once.
_ROBOT_SECTIONS: dict[tuple[str, type[Any]], type[RobotConfig]] = {}


_S = TypeVar("_S")


def _section_of(
    kind: str,
    registry: Mapping[str, type[Any]],
    made: dict[tuple[str, type[Any]], _S],
    make: Callable[[str, type[Any]], _S],
    name: str,
) -> _S:
    """The dataclass of model type ``name`` of ``registry``, made by ``make`` on first use
    and remembered in ``made`` by (name, class), so a re-registered name gets its own."""
    model = model_type(registry, name, kind)
    section = made.get((name, model))
    if section is None:
        section = made[(name, model)] = make(name, model)
    return section


def robot_section(name: str) -> type[RobotConfig]:
    """The ``[robot]`` dataclass of robot type ``name`` (made on first use).

    Raises:
        ModelError: if ``name`` is not a registered robot type.
    """
    return _section_of("robot", ROBOTS, _ROBOT_SECTIONS, _make_robot_section, name)


def _declared_key(f: dataclasses.Field[Any]) -> tuple[str, Any, Any]:
    """The section field of a model field declared with ``config_key``: its default in the
    file's unit (arrays as tuples of rows) and its key."""
    default = _config_default(f)
    unit = f.metadata.get(CONFIG_UNIT)
    if default is not dataclasses.MISSING:
        default = to_file_units(default, unit)
    return _common(f.name, default, f.metadata[CONFIG_KEY])


def _common(name: str, default: Any, k: Key) -> tuple[str, Any, Any]:
    """A section field declared with key ``k`` (the keys every model type has)."""
    return (name, Any, dataclasses.field(default=default, metadata={"key": k}))


def _type_namespace(
    name: str,
    model: type[Any],
    fields: Sequence[dataclasses.Field[Any]],
    declared: Sequence[dataclasses.Field[Any]],
    *,
    units: bool,
) -> dict[str, Any]:
    """The class attributes of model type ``name``'s section dataclass: the model class, its
    declared keys (``(name, kind)``, with ``units`` also each key's file unit) and the fields
    it fills from other sections."""
    keys = tuple(
        (f.name, f.metadata[CONFIG_KEY].kind, f.metadata.get(CONFIG_UNIT))
        if units
        else (f.name, f.metadata[CONFIG_KEY].kind)
        for f in declared
    )
    return {
        "section_for": None,  # a type's dataclass parses its own keys
        "variants": None,
        "type_name": name,
        "model_class": model,
        "model_keys": keys,
        "model_sources": tuple(
            (f.name, f.metadata[FROM_SCENARIO]) for f in fields if FROM_SCENARIO in f.metadata
        ),
    }


def _make_robot_section(name: str, model: type[Any]) -> type[RobotConfig]:
    """A frozen dataclass whose fields are ``name``, ``model``'s declared keys, ``start``,
    ``radius``, ``type`` and ``sensor``, subclassing :class:`RobotConfig`."""
    fields = dataclasses.fields(model) if dataclasses.is_dataclass(model) else ()
    declared = [f for f in fields if CONFIG_KEY in f.metadata]
    section = dataclasses.make_dataclass(
        f"{model.__name__}Config",
        [
            _common("name", None, _ROBOT_NAME_KEY),
            *map(_declared_key, declared),
            (
                "start",
                Any,
                dataclasses.field(default_factory=StartAround, metadata={"key": _START_KEY}),
            ),
            _common("radius", DEFAULT_ROBOT_RADIUS, _ROBOT_RADIUS_KEY),
            _common("type", DEFAULT_ROBOT, _ROBOT_TYPE_KEY),
            _common("sensor", None, _ROBOT_SENSOR_KEY),
        ],
        bases=(RobotConfig,),
        namespace=_type_namespace(name, model, fields, declared, units=True),
        frozen=True,
        kw_only=True,
    )
    section.__module__ = __name__
    title = f"``[robot]`` of type {model.__name__}: "
    section.__doc__ = title + (RobotConfig.__doc__ or "")
    return cast(type[RobotConfig], section)


# --------------------------------------------------------------------------------------------
# [sensor]
# --------------------------------------------------------------------------------------------


#: The sensor type of a scenario that names none: the paper's range sensor.
DEFAULT_SENSOR = "range"

#: The keys every sensor type has (they configure the closed loop, not the model), in the
#: order they are written: after the model's scalar keys, before its arrays (``type`` last).
_REPORT_KEY = Key("bool", "the filter knows when the target is out of range")
_MISS_KEY = Key("str", "what a reported miss delivers", choices=("predict", "measure"))
_TYPE_KEY = Key("str", "sensor model type", choices=lambda: tuple(SENSORS), omit_default=True)

#: Key kinds written before the closed-loop keys (the order files have always had).
_SCALAR_KINDS = ("float", "int", "bool", "str")


class SensorConfig(TypedSection):
    """``[sensor]``: ``type`` (a name of :data:`~infoacq.models.registry.SENSORS`, default
    the range sensor of Section VI), the closed-loop keys, and the keys the selected sensor
    class declares on its constructor fields (:func:`~infoacq.models.config_key`:
    default, range and meaning declared once, on the model).

    With ``report_out_of_range`` the filter knows when the target is not detected (a missed
    detection is an observation); ``miss`` says what a missed detection delivers:
    ``"predict"`` (no reading; the filter predicts and takes ``ρ(Σ)`` with the sensor's miss
    covariance, as the planner does) or ``"measure"`` (a reading with that noise). A ``C``
    with ``rank(C G) < n_d`` cannot see the unknown input: ``infoacq verify`` reports it and
    ``run``/``reproduce`` refuse it.

    Each sensor type has its own frozen dataclass (made once per registered class by
    :func:`sensor_section`, a subclass of this one); ``SensorConfig(**keys)`` builds the one
    of ``keys["type"]`` (default :data:`DEFAULT_SENSOR`), so ``SensorConfig()`` is the range
    sensor's defaults. The model's own keys are attributes too (``config.max_range``).
    """

    report_out_of_range: bool
    miss: Literal["predict", "measure"]
    #: ``(name, kind)`` of the model's keys, in the model's field order.
    model_keys: ClassVar[tuple[tuple[str, str], ...]]
    #: ``(field, section)`` of the model's fields filled from other scenario sections.
    model_sources: ClassVar[tuple[tuple[str, str], ...]]

    section_name: ClassVar[str] = "sensor"
    default_type: ClassVar[str] = DEFAULT_SENSOR
    type_key: ClassVar[Key] = _TYPE_KEY
    registry: ClassVar[Mapping[str, builtins.type[Any]]] = SENSORS

    @classmethod
    def section(cls, name: str) -> builtins.type[TypedSection]:
        """:func:`sensor_section`."""
        return sensor_section(name)

    def model(
        self,
        regions: Regions,
        obstacles: LineOfSight | None = None,
        robot_heading: int | None = None,
        target_position: tuple[int, ...] = (0, 1),
    ) -> SensorModel:
        """The sensor: the model's keys converted to model values (matrices to arrays), and
        the fields filled from other sections.

        Args:
            regions: the scenario's clouds (``FROM_SCENARIO`` ``"clouds"``).
            obstacles: the scenario's map (``"map"``, the sensor's occlusion); None or an
                empty map: nothing blocks the view.
            robot_heading: the index of the heading in the robot's state (``"robot_heading"``;
                the robot's ``heading_index``), or None for a robot without one.
            target_position: the indices of the position in the target's state
                (``"target_position"``; the target model's ``position_index``).
        """
        values = _model_values(self, tuple((name, kind, None) for name, kind in self.model_keys))
        if obstacles is not None and len(obstacles) == 0:  # type: ignore[arg-type]
            obstacles = None
        sources = {
            "clouds": regions,
            "map": obstacles,
            "robot_heading": robot_heading,
            "target_position": target_position,
        }
        values.update(_source_values("sensor", self.model_class, self.model_sources, sources))
        sensor: SensorModel = self.model_class(**values)
        return sensor


#: Each sensor type's dataclass, by (name, registered class), made once.
_SECTIONS: dict[tuple[str, type[Any]], type[SensorConfig]] = {}


def sensor_section(name: str) -> type[SensorConfig]:
    """The ``[sensor]`` dataclass of sensor type ``name`` (made on first use).

    Raises:
        ModelError: if ``name`` is not a registered sensor type.
    """
    return _section_of("sensor", SENSORS, _SECTIONS, _make_sensor_section, name)


def _config_default(f: dataclasses.Field[Any]) -> Any:
    """A model field's default in its written form (arrays as tuples of rows)."""
    if f.default is not dataclasses.MISSING:
        value = f.default
    elif f.default_factory is not dataclasses.MISSING:
        value = f.default_factory()
    else:
        return dataclasses.MISSING
    if isinstance(value, np.ndarray):
        return _rows(value) if value.ndim == 2 else tuple(value.tolist())
    return value


def _make_sensor_section(name: str, model: type[Any]) -> type[SensorConfig]:
    """A frozen dataclass whose fields are the common keys and ``model``'s declared keys."""
    fields = dataclasses.fields(model) if dataclasses.is_dataclass(model) else ()
    declared = [f for f in fields if CONFIG_KEY in f.metadata]

    def entry(f: dataclasses.Field[Any]) -> tuple[str, Any, Any]:
        return common(f.name, _config_default(f), f.metadata[CONFIG_KEY])

    def common(name: str, default: Any, k: Key) -> tuple[str, Any, Any]:
        return (name, Any, dataclasses.field(default=default, metadata={"key": k}))

    scalars = [f for f in declared if f.metadata[CONFIG_KEY].kind in _SCALAR_KINDS]
    arrays = [f for f in declared if f not in scalars]
    section = dataclasses.make_dataclass(
        f"{model.__name__}Config",
        [
            *map(entry, scalars),
            common("report_out_of_range", True, _REPORT_KEY),
            common("miss", "predict", _MISS_KEY),
            *map(entry, arrays),
            common("type", DEFAULT_SENSOR, _TYPE_KEY),
        ],
        bases=(SensorConfig,),
        namespace=_type_namespace(name, model, fields, declared, units=False),
        frozen=True,
        kw_only=True,
    )
    section.__module__ = __name__
    section.__doc__ = f"``[sensor]`` of type {model.__name__}: " + (SensorConfig.__doc__ or "")
    return cast(type[SensorConfig], section)


# --------------------------------------------------------------------------------------------
# [[robots]]
# --------------------------------------------------------------------------------------------

#: Every robot's own sensor (the robots of a team may carry different ones).
_ROBOT_SENSOR_KEY = Key(
    "table",
    "the robot's sensor, keys as [sensor]; a table given starts from each key's default, not"
    " from [sensor]'s values (left out: the same sensor as [sensor])",
    section=SensorConfig,
)


# --------------------------------------------------------------------------------------------
# [[clouds]]
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class CloudConfig:
    """One ``[[clouds]]`` entry: a region of :data:`~infoacq.models.registry.REGIONS`
    (a rectangle ``lower, upper`` or a disc ``center, radius``)."""

    shape: str | None = key(
        None,
        kind="str",
        choices=lambda: tuple(REGIONS),
        doc="region type (default: from the keys given)",
    )
    lower: tuple[float, float] | None = key(
        None, kind="floats", length=2, doc="rectangle: lower corner"
    )
    upper: tuple[float, float] | None = key(
        None, kind="floats", length=2, doc="rectangle: upper corner"
    )
    center: tuple[float, float] | None = key(None, kind="floats", length=2, doc="disc: centre")
    radius: float | None = key(None, kind="float", low=0.0, low_open=True, doc="disc: radius")

    def validate(self, path: str) -> CloudConfig:
        """The shape (inferred from the keys if not given) and its keys, all present."""
        given = {s: [n for n in self._names(s) if getattr(self, n) is not None] for s in REGIONS}
        forms = [s for s in REGIONS if given[s]]
        if len(forms) > 1 or (self.shape is not None and forms and forms != [self.shape]):
            raise ConfigError(
                f"{path}: a cloud is a rectangle (lower, upper) or a disc (center, radius),"
                " not both"
            )
        shape = self.shape or (forms[0] if forms else next(iter(REGIONS)))
        for name in self._names(shape):
            if getattr(self, name) is None:
                raise ConfigError(f"{path}.{name}: required key is missing; add it")
        cloud = dataclasses.replace(self, shape=shape)
        if shape == "rectangle":
            lo, hi = cast(tuple[float, float], cloud.lower), cast(tuple[float, float], cloud.upper)
            if hi[0] <= lo[0] or hi[1] <= lo[1]:
                raise ConfigError(
                    f"{path}.upper: must exceed lower {list(lo)} in both coordinates; got"
                    f" {list(hi)}"
                )
        return cloud

    @staticmethod
    def _names(shape: str) -> tuple[str, ...]:
        """The keys of region type ``shape`` (its model's constructor fields)."""
        return tuple(f.name for f in dataclasses.fields(REGIONS[shape]))

    def region(self) -> Region:
        """The :mod:`infoacq.models.world` region."""
        shape = self.shape or "rectangle"
        region: Region = REGIONS[shape](**{n: getattr(self, n) for n in self._names(shape)})
        return region

    def to_dict(self) -> dict[str, Any]:
        """The entry as written in TOML (with its ``shape``)."""
        return self.region().to_dict()


# --------------------------------------------------------------------------------------------
# [map] and [[obstacles]]
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class MapConfig:
    """``[map]``: an occupancy grid loaded from a file
    (:func:`~infoacq.models.occupancy_grid.load_occupancy_grid`): ``.npy`` (nonzero cells occupied,
    row 0 lowest) or ``.png`` (pixels darker than ``occupied_threshold`` occupied, the
    picture's top row the highest). Cell ``[i, j]`` (row, column) covers
    ``[ox + j r, ox + (j+1) r] × [oy + i r, oy + (i+1) r]``; outside the grid is free."""

    file: str = key(
        "",
        kind="str",
        doc="occupancy grid, .npy or .png, relative to the scenario file (empty: no grid)",
    )
    resolution: float = key(
        1.0,
        kind="float",
        low=0.0,
        low_open=True,
        hint="metres per grid cell",
        doc="metres per grid cell (r)",
    )
    origin: tuple[float, float] = key(
        (0.0, 0.0),
        kind="floats",
        length=2,
        doc="world coordinates [ox, oy] of the grid's lower-left corner",
    )
    occupied_threshold: float = key(
        DEFAULT_OCCUPIED_THRESHOLD,
        kind="float",
        low=0.0,
        low_open=True,
        high=1.0,
        hint="a grey level",
        doc="PNG: pixels with grey level (0 black .. 1 white) below this are occupied",
    )


@dataclass(frozen=True, kw_only=True)
class ObstacleConfig:
    """One ``[[obstacles]]`` entry: a simple polygon (convex or not), its vertices in
    boundary order."""

    vertices: tuple[tuple[float, ...], ...] = key(
        kind="matrix",
        length=2,
        required=True,
        missing="add vertices = [[x, y], ...] (at least 3)",
        doc="the polygon's vertices [[x, y], ...] in boundary order (either direction)",
    )

    def validate(self, path: str) -> None:
        """A simple polygon: no repeated vertex, no crossing edges."""
        model_errors(path, lambda: check_polygon(join(path, "vertices"), self.vertices))


_IMM = filter_spec("imm").parameters  # the IMM filter's defaults, declared on its class


@dataclass(frozen=True, kw_only=True)
class ImmConfig:
    """``[imm]``: the parameters of the IMM filter (policies with ``filter`` or ``predictor``
    ``"imm"``), defaults from :class:`~infoacq.estimation.ImmFilter`."""

    transition: tuple[tuple[float, ...], ...] = key(
        _IMM["transition"],
        kind="matrix",
        rows=len(MODE_NAMES),
        length=len(MODE_NAMES),
        doc="mode-transition matrix: row i gives the probabilities of the next mode after"
        f" mode i (modes {', '.join(MODE_NAMES)}); rows sum to 1",
    )
    manoeuvre_variance: float = key(
        _IMM["manoeuvre_variance"],
        kind="float",
        low=0.0,
        hint="the manoeuvre mode's input variance",
        doc="variance (m/s^2)^2 of the manoeuvre mode's noise in the directions of G",
    )

    def validate(self, path: str) -> None:
        """Entries >= 0 and rows that sum to 1 (the IMM's check_transition_matrix)."""
        where = join(path, "transition")
        model_errors(path, lambda: check_transition_matrix(self.transition, name=where))

    def parameters(self) -> dict[str, Any]:
        """The keyword parameters of the IMM filter and its map."""
        return {"transition": self.transition, "manoeuvre_variance": self.manoeuvre_variance}


# --------------------------------------------------------------------------------------------
# [[targets]] (and [target], the first)
# --------------------------------------------------------------------------------------------

#: The target type of a scenario that names none: the paper's constant-velocity target.
DEFAULT_TARGET = "constant_velocity"

#: The keys every target type has, besides the model's (``tau`` first, ``type`` last).
_TARGET_TYPE_KEY = Key(
    "str", "target model type", choices=lambda: tuple(TARGETS), omit_default=True
)
_TAU_KEY = Key(
    "float",
    "time step τ (also the robot's), shared by every target (default: 1, or the first target's)",
    low=0.0,
    low_open=True,
    hint="the time step",
)
_NOISE_SEED_KEY = Key(
    "int",
    "seed of the target's process noise, the same in every run; none: each run draws its own",
    low=0,
)
_WEIGHT_KEY = Key(
    "float",
    "weight β of this target's log det in the planning cost (several targets)",
    low=0.0,
    low_open=True,
    hint="the target's weight",
    omit_default=True,
)
_INPUTS_KEY = Key(
    "table",
    "this target's unknown-input schedule (the first target's may also be [inputs]; default: none)",
    section=InputsConfig,
    omit_default=True,
)


def _state_keys(model: TargetModel) -> tuple[tuple[str, Any, Any], ...]:
    """The section fields whose shapes follow the model's state: ``y0``, ``Sigma0`` and
    ``estimate`` (the model built with its defaults gives the dimension and the names)."""
    n = model.n_y
    y0 = Key("floats", f"true initial state [{', '.join(model.state_names)}]", length=n)
    sigma0 = Key(
        "one_of",
        f"prior covariance Σ₀: a scalar s (meaning s I) or a {n}×{n} matrix",
        expect=f"a number or a {n}x{n} matrix",
        forms=(
            ("number", Key("float", "s I", low=0.0, low_open=True, hint="a scalar s means s I")),
            ("array", _matrix_form("Σ₀", n)),
        ),
    )
    estimate = Key(
        "one_of",
        f'the filter\'s ŷ₀: "sampled" (from N(y0, Σ₀) per run), "truth" (y0) or a {n}-vector',
        expect=f"'sampled', 'truth' or an array of {n} numbers",
        forms=(
            ("string", Key("str", "mode", choices=("sampled", "truth"))),
            ("array", Key("floats", "ŷ₀", length=n)),
        ),
    )
    return (
        _common("y0", dataclasses.MISSING, y0),
        _common("Sigma0", 1.0, sigma0),
        _common("estimate", "sampled", estimate),
    )


class TargetConfig(TypedSection):
    """One target (``[[targets]]``; ``[target]`` with ``[inputs]`` is the first): ``type`` (a
    name of :data:`~infoacq.models.registry.TARGETS`, default the constant-velocity target
    of Section VI), the keys the selected target class declares
    (:func:`~infoacq.models.config_key` fields), its unknown inputs and the filter's prior
    (``docs/guide/several-targets.md``); ``y0``, ``Sigma0`` and ``estimate`` have the
    model's state dimension.

    ``estimate = "sampled"`` draws ``ŷ₀ = y0 + chol(Σ₀) e`` (``e`` standard normal) per run,
    so the prior is consistent; ``noise_seed`` fixes the target's process noise (hence its
    true trajectory) for every run, which then differ by start, measurement noise and
    initial estimate. The targets share the time step: ``tau`` is given on the first
    (default 1) and may be left out, not changed, on the others. Each target's process
    noise, random inputs, measurement noise and initial estimate come from streams of its
    own, so adding a target leaves the others' draws unchanged.

    Each target type has its own frozen dataclass (made once per registered class by
    :func:`target_section`, a subclass of this one); ``TargetConfig(**keys)`` builds the
    one of ``keys["type"]`` (default :data:`DEFAULT_TARGET`). The model's own keys are
    attributes too (``config.q``).
    """

    tau: float | None
    y0: tuple[float, ...]
    Sigma0: float | tuple[tuple[float, ...], ...]
    estimate: str | tuple[float, ...]
    noise_seed: int | None
    weight: float
    inputs: InputsConfig
    #: ``(name, kind, file unit)`` of the model's keys, in the model's field order.
    model_keys: ClassVar[tuple[tuple[str, str, str | None], ...]]
    #: ``(field, source)`` of the model's fields filled from other scenario sections.
    model_sources: ClassVar[tuple[tuple[str, str], ...]]

    section_name: ClassVar[str] = "target"
    default_type: ClassVar[str] = DEFAULT_TARGET
    type_key: ClassVar[Key] = _TARGET_TYPE_KEY
    registry: ClassVar[Mapping[str, builtins.type[Any]]] = TARGETS

    @classmethod
    def section(cls, name: str) -> builtins.type[TypedSection]:
        """:func:`target_section`."""
        return target_section(name)

    def validate(self, path: str) -> None:
        """``Σ₀`` given as a matrix is symmetric positive definite."""
        if not isinstance(self.Sigma0, float):
            n = len(self.y0)
            model_errors(path, lambda: check_covariance(f"{path}.Sigma0", self.Sigma0, n=n))

    def sigma0_matrix(self) -> FloatArray:
        """``Σ₀`` as an ``(n_y, n_y)`` array."""
        if isinstance(self.Sigma0, float):
            return self.Sigma0 * np.eye(len(self.y0))
        return np.array(self.Sigma0, dtype=np.float64)

    def replace(self, **changes: Any) -> TargetConfig:
        """The section with ``changes`` (:func:`dataclasses.replace`)."""
        return cast(TargetConfig, dataclasses.replace(cast(Any, self), **changes))

    def parameters(self, tau: float) -> dict[str, Any]:
        """The model's constructor arguments: its keys in model units and ``tau``, the
        scenario's time step (``FROM_SCENARIO`` ``"tau"``)."""
        values = _model_values(self, self.model_keys)
        values.update(_source_values("target", self.model_class, self.model_sources, {"tau": tau}))
        return values

    def model(self, tau: float) -> TargetModel:
        """The target model with the scenario's time step ``tau``."""
        target: TargetModel = self.model_class(**self.parameters(tau))
        return target


#: Each target type's dataclass, by (name, registered class), made once.
_TARGET_SECTIONS: dict[tuple[str, type[Any]], type[TargetConfig]] = {}


def target_section(name: str) -> type[TargetConfig]:
    """The ``[target]`` / ``[[targets]]`` dataclass of target type ``name`` (made on first
    use).

    Raises:
        ModelError: if ``name`` is not a registered target type.
    """
    return _section_of("target", TARGETS, _TARGET_SECTIONS, _make_target_section, name)


def _make_target_section(name: str, model: type[Any]) -> type[TargetConfig]:
    """A frozen dataclass whose fields are ``tau``, ``model``'s declared keys, the state's
    keys (:func:`_state_keys`), ``noise_seed``, ``weight``, ``inputs`` and ``type``."""
    fields = dataclasses.fields(model)
    declared = [f for f in fields if CONFIG_KEY in f.metadata]
    section = dataclasses.make_dataclass(
        f"{model.__name__}Config",
        [
            _common("tau", None, _TAU_KEY),
            *map(_declared_key, declared),
            *_state_keys(model()),
            _common("noise_seed", None, _NOISE_SEED_KEY),
            _common("weight", 1.0, _WEIGHT_KEY),
            (
                "inputs",
                Any,
                dataclasses.field(default_factory=InputsConfig, metadata={"key": _INPUTS_KEY}),
            ),
            _common("type", DEFAULT_TARGET, _TARGET_TYPE_KEY),
        ],
        bases=(TargetConfig,),
        namespace=_type_namespace(name, model, fields, declared, units=True),
        frozen=True,
        kw_only=True,
    )
    section.__module__ = __name__
    section.__doc__ = f"``[target]`` of type {model.__name__}: " + (TargetConfig.__doc__ or "")
    return cast(type[TargetConfig], section)
