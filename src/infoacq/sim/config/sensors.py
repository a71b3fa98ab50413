"""The ``[sensor]`` section: the closed-loop keys and the keys the selected sensor class
declares on its fields (a dataclass per sensor type, made on first use).
"""

from __future__ import annotations

import builtins
import dataclasses
from collections.abc import Mapping
from typing import Any, ClassVar, Literal

from ...models._config import CONFIG_KEY
from ...models.registry import SENSORS
from ...models.sensor_protocol import SensorModel
from ...models.sensor_view import LineOfSight
from ...models.world import Regions
from .schema import Key
from .sections import (
    TypedSection,
    _common,
    _declared_key,
    _make_type_section,
    _model_values,
    _section_of,
    _source_values,
)

__all__ = [
    "DEFAULT_SENSOR",
    "SensorConfig",
    "sensor_section",
]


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
        values = _model_values(self, self.model_keys)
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


def _make_sensor_section(name: str, model: type[Any]) -> type[SensorConfig]:
    """A frozen dataclass whose fields are the common keys and ``model``'s declared keys."""

    def layout(declared: list[dataclasses.Field[Any]]) -> list[tuple[str, Any, Any]]:
        scalars = [f for f in declared if f.metadata[CONFIG_KEY].kind in _SCALAR_KINDS]
        arrays = [f for f in declared if f not in scalars]
        return [
            *map(_declared_key, scalars),
            _common("report_out_of_range", True, _REPORT_KEY),
            _common("miss", "predict", _MISS_KEY),
            *map(_declared_key, arrays),
            _common("type", DEFAULT_SENSOR, _TYPE_KEY),
        ]

    return _make_type_section(
        SensorConfig, name, model, f"``[sensor]`` of type {model.__name__}: ", layout
    )
