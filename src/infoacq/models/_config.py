"""How a model class declares its scenario keys: on its own dataclass fields.

A model field declared with :func:`config_key` is also a key of the model's scenario section
(``[sensor]``, ``[robot]``): the model declares the key once — its default (the field's), its
kind, range and meaning, and the unit the scenario file writes it in if that differs from the
model's (:data:`UNITS`: headings and turn rates are written in degrees and held in radians).
A field marked :data:`FROM_SCENARIO` is filled from another part of the scenario instead.
The configuration code (:mod:`infoacq.sim.config.sections`) builds each model type's section
from these declarations.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import MISSING, field
from typing import Any

__all__ = [
    "CONFIG_KEY",
    "CONFIG_UNIT",
    "FROM_SCENARIO",
    "UNITS",
    "config_key",
    "to_file_units",
    "to_model_units",
]

#: Field metadata of a model constructor field that is a scenario key: the key's
#: declaration (the attributes of :class:`infoacq.sim.config.schema.Key`: ``kind``, ``doc``,
#: ``low``, ``low_open``, ``high``, ``hint``, ``length``, ``min_len``, ...).
CONFIG_KEY = "config_key"

#: Field metadata of a model constructor field written in a unit of :data:`UNITS` in
#: scenario files (the model holds it in the unit's model form).
CONFIG_UNIT = "config_unit"

#: Field metadata of a model constructor field that a scenario fills from another of its
#: sections rather than from a key; the value names it (``"clouds"``: the ``[[clouds]]``
#: regions; ``"tau"``: the target's time step).
FROM_SCENARIO = "from_scenario"


def _degrees(radians: float) -> float:
    """Radians in degrees, rounded to 1e-9° (a default declared as ``math.radians(60)`` is
    written as 60, not 59.99999999999999)."""
    return round(math.degrees(radians), 9) + 0.0


#: Units a scenario file may write a key in: name -> (model value -> file value, file value
#: -> model value), applied to each number.
UNITS: dict[str, tuple[Callable[[float], float], Callable[[float], float]]] = {
    "degrees": (_degrees, math.radians),
}


def config_key(
    default: Any = MISSING,
    *,
    factory: Callable[[], Any] | None = None,
    unit: str | None = None,
    **spec: Any,
) -> Any:
    """A model dataclass field that is also a key of the model's scenario section.

    The model declares the key once: its default (the field's, in model units), the unit
    the file writes it in (``unit``, a name of :data:`UNITS`; ``None``: as the model holds
    it) and ``spec`` (kind, meaning, range; see :data:`CONFIG_KEY`). A field declared with
    plain ``field()`` is not a key.

    Args:
        default: the default value (leave out for a key every scenario must give).
        factory: a default factory instead of ``default`` (arrays).
        unit: the file's unit of the key, if it differs from the model's.
        spec: the key's declaration, e.g. ``kind="float", doc="...", low=0.0``.
    """
    metadata: dict[str, Any] = {CONFIG_KEY: spec}
    if unit is not None:
        if unit not in UNITS:
            raise ValueError(f"config_key unit must be one of {', '.join(UNITS)}; got {unit!r}")
        metadata[CONFIG_UNIT] = unit
    if factory is not None:
        return field(default_factory=factory, metadata=metadata)
    return field(default=default, metadata=metadata)


def _convert(value: Any, convert: Callable[[float], float]) -> Any:
    if isinstance(value, tuple | list):
        return tuple(_convert(v, convert) for v in value)
    return convert(float(value))


def to_file_units(value: Any, unit: str | None) -> Any:
    """A model value (a number or nested tuples of numbers) in the file's ``unit``."""
    return value if unit is None else _convert(value, UNITS[unit][0])


def to_model_units(value: Any, unit: str | None) -> Any:
    """A file value (a number or nested tuples of numbers) in the model's unit."""
    return value if unit is None else _convert(value, UNITS[unit][1])
