"""The robot sections: ``[robot]`` / ``[[robots]]`` (each robot type's keys declared on its
model class, a start rule, the robot's name, radius and own sensor).
"""

from __future__ import annotations

import builtins
import dataclasses
import functools
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, cast

from ..._validate import FloatArray
from ...errors import ConfigError
from ...models.registry import ROBOTS
from ...models.robot import MotionModel
from .schema import Key, key, model_errors
from .sections import (
    TypedSection,
    _common,
    _declared_key,
    _make_type_section,
    _model_values,
    _section_of,
    _source_values,
)
from .sensors import SensorConfig

__all__ = [
    "DEFAULT_ROBOT",
    "DEFAULT_ROBOT_NAME",
    "DEFAULT_ROBOT_RADIUS",
    "RobotConfig",
    "StartAround",
    "robot_section",
]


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


#: Each robot type's dataclass, by (name, registered class), made once.
_ROBOT_SECTIONS: dict[tuple[str, type[Any]], type[RobotConfig]] = {}


def robot_section(name: str) -> type[RobotConfig]:
    """The ``[robot]`` dataclass of robot type ``name`` (made on first use).

    Raises:
        ModelError: if ``name`` is not a registered robot type.
    """
    return _section_of("robot", ROBOTS, _ROBOT_SECTIONS, _make_robot_section, name)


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


def _make_robot_section(name: str, model: type[Any]) -> type[RobotConfig]:
    """A frozen dataclass whose fields are ``name``, ``model``'s declared keys, ``start``,
    ``radius``, ``type`` and ``sensor``, subclassing :class:`RobotConfig`."""

    def layout(declared: list[dataclasses.Field[Any]]) -> list[tuple[str, Any, Any]]:
        return [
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
        ]

    return _make_type_section(
        RobotConfig, name, model, f"``[robot]`` of type {model.__name__}: ", layout
    )
