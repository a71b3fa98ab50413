"""The model-type registries: the one list of sensor, robot and region types a config names.

A scenario selects a model by its ``type`` key (a cloud by its ``shape``); the default is
the type the paper uses. Adding a sensor, robot or region type is one new class plus one
entry here (``docs/extending.md``).
"""

from __future__ import annotations

from typing import Any

from ..errors import ModelError
from .robot import SpeedHeadingRobot
from .sensor import RangeSensor
from .world import Disc, Rectangle

__all__ = ["REGIONS", "ROBOTS", "SENSORS", "model_type"]

#: Sensor types by name: the paper's range-limited sensor.
SENSORS: dict[str, type[Any]] = {"range": RangeSensor}

#: Robot types by name: the paper's speed-heading robot.
ROBOTS: dict[str, type[Any]] = {"speed_heading": SpeedHeadingRobot}

#: Region (cloud) shapes by name.
REGIONS: dict[str, type[Any]] = {"rectangle": Rectangle, "disc": Disc}


def model_type(registry: dict[str, type[Any]], name: str, kind: str) -> type[Any]:
    """The class registered as ``name``, or a :class:`ModelError` naming the choices.

    Args:
        registry: :data:`SENSORS`, :data:`ROBOTS` or :data:`REGIONS`.
        name: the type's name.
        kind: what the registry holds, for the message (``"sensor"``).
    """
    try:
        return registry[name]
    except (KeyError, TypeError):
        raise ModelError(
            f"unknown {kind} type {name!r}; choose one of {', '.join(registry)}"
        ) from None
