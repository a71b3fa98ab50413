"""How a model class declares its scenario keys: on its own dataclass fields.

A model field declared with :func:`config_key` is also a key of the model's scenario section
(``[sensor]``, ``[robot]``, ``[target]``; a filter's field: its ``[filters.NAME]`` table): the
model declares the key once — its default (the field's), its
kind, range and meaning, and the unit the scenario file writes it in if that differs from the
model's (:data:`UNITS`: headings and turn rates are written in degrees and held in radians).
A field marked :data:`FROM_SCENARIO` is filled from another part of the scenario instead.
The configuration code (:mod:`infoacq.sim.config.sections`) builds each model type's section
from these declarations.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import MISSING, field
from typing import Any

from .._keys import Key

__all__ = [
    "CONFIG_KEY",
    "CONFIG_UNIT",
    "FROM_SCENARIO",
    "UNITS",
    "check_declared",
    "config_key",
    "to_file_units",
    "to_model_units",
]

#: Field metadata of a model constructor field that is a scenario key: the key's
#: declaration, a :class:`~infoacq._keys.Key` (``kind``, ``doc``, ``low``, ``low_open``,
#: ``high``, ``hint``, ``length``, ``min_len``, ...), the same type the scenario schema and
#: the planner options declare with.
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
    declared: Key | None = None,
    **spec: Any,
) -> Any:
    """A model dataclass field that is also a key of the model's scenario section.

    The model declares the key once: its default (the field's, in model units), the unit
    the file writes it in (``unit``, a name of :data:`UNITS`; ``None``: as the model holds
    it) and ``spec`` (kind, meaning, range: the attributes of the
    :class:`~infoacq._keys.Key` stored as :data:`CONFIG_KEY`). A field declared with plain
    ``field()`` is not a key.

    Args:
        default: the default value (leave out for a key every scenario must give).
        factory: a default factory instead of ``default`` (arrays).
        unit: the file's unit of the key, if it differs from the model's.
        declared: the key's declaration as a :class:`~infoacq._keys.Key` made elsewhere
            (one that the model's own checks also read), instead of ``spec``.
        spec: the key's declaration, e.g. ``kind="float", doc="...", low=0.0``.
    """
    if declared is not None and spec:
        raise ValueError("config_key takes a declared Key or its attributes, not both")
    metadata: dict[str, Any] = {CONFIG_KEY: Key(**spec) if declared is None else declared}
    if unit is not None:
        if unit not in UNITS:
            raise ValueError(f"config_key unit must be one of {', '.join(UNITS)}; got {unit!r}")
        metadata[CONFIG_UNIT] = unit
    if factory is not None:
        return field(default_factory=factory, metadata=metadata)
    return field(default=default, metadata=metadata)


def check_declared(obj: Any, prefix: str, skip: tuple[str, ...] = ()) -> None:
    """Check the numbers of ``obj``'s :func:`config_key` fields against their declared keys
    (range, finiteness, integers) and store them converted (``float``/``int``), so that a
    model constructed in Python is refused as a scenario would be: a frozen dataclass calls
    this at the start of its ``__post_init__`` (its cross-checks follow).

    Args:
        obj: the model (a dataclass instance).
        prefix: the model's section in messages (``"sensor"``: ``"sensor.r0 must be ..."``).
        skip: fields the model checks itself (with its own message).

    Raises:
        ModelError: ``"sensor.r0 must be finite and > 0; got 0.0 (...)"``.
    """
    for f in dataclasses.fields(obj):
        k = f.metadata.get(CONFIG_KEY)
        if k is None or f.name in skip or k.kind not in ("float", "int"):
            continue
        value = getattr(obj, f.name)
        if value is None and k.nullable:
            continue
        name = f"{prefix}.{f.name}"
        unit = f.metadata.get(CONFIG_UNIT)
        if unit is None:
            object.__setattr__(obj, f.name, k.check_field(name, value))
        else:  # the declared range is the file's: check the value as the file writes it
            k.check_field(name, to_file_units(value, unit))
            object.__setattr__(obj, f.name, float(value))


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
