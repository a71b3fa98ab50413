"""The machinery of the model sections: a section dataclass per model type, made from the
keys the model class declares on its own fields.

A model field declared with :func:`~infoacq.models._config.config_key` is a key of the model's
section; :func:`_declared_key` makes the section field of such a model field (its default in
the file's unit), :func:`_type_namespace` the class attributes every type's section has, and
:func:`_section_of` makes a type's dataclass once per registered class. :class:`TypedSection`
is the base of the sections whose keys follow their ``type`` key (``[robot]``, ``[sensor]``,
``[target]``). The sections themselves are declared in :mod:`.targets`, :mod:`.robots`,
:mod:`.sensors`, :mod:`.world_sections` and :mod:`.filters`; the planning sections in
:mod:`.policies`.
"""

from __future__ import annotations

import builtins
import dataclasses
from collections.abc import Callable, Mapping, Sequence
from typing import Any, ClassVar, TypeVar

import numpy as np

from ...errors import ConfigError
from ...models._config import CONFIG_KEY, CONFIG_UNIT, FROM_SCENARIO, to_file_units, to_model_units
from ...models.registry import model_type
from .schema import Key, check_value, join

__all__ = [
    "TypedSection",
]


def _rows(matrix: Any) -> tuple[tuple[float, ...], ...]:
    return tuple(tuple(float(v) for v in row) for row in np.asarray(matrix).tolist())


def _matrix_form(doc: str, n: int) -> Key:
    return Key("matrix", doc, rows=n, length=n)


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
    #: ``(name, kind, file unit)`` of the model's keys, in the model's field order.
    model_keys: ClassVar[tuple[tuple[str, str, str | None], ...]]
    #: ``(field, source)`` of the model's fields filled from other scenario sections.
    model_sources: ClassVar[tuple[tuple[str, str], ...]]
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


_S = TypeVar("_S")


def _section_of(
    kind: str,
    registry: Mapping[str, Any],
    made: dict[tuple[str, Any], _S],
    make: Callable[[str, Any], _S],
    name: str,
) -> _S:
    """The dataclass of model type ``name`` of ``registry``, made by ``make`` on first use
    and remembered in ``made`` by (name, entry), so a re-registered name gets its own (the
    entry: a model class, or a registry's own entry such as a filter's spec)."""
    model = model_type(registry, name, kind)
    section = made.get((name, model))
    if section is None:
        section = made[(name, model)] = make(name, model)
    return section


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
) -> dict[str, Any]:
    """The class attributes of model type ``name``'s section dataclass: the model class, its
    declared keys (``(name, kind, file unit)``) and the fields it fills from other
    sections."""
    return {
        "section_for": None,  # a type's dataclass parses its own keys
        "variants": None,
        "type_name": name,
        "model_class": model,
        "model_keys": tuple(
            (f.name, f.metadata[CONFIG_KEY].kind, f.metadata.get(CONFIG_UNIT)) for f in declared
        ),
        "model_sources": tuple(
            (f.name, f.metadata[FROM_SCENARIO]) for f in fields if FROM_SCENARIO in f.metadata
        ),
    }


def _make_type_section(
    base: type[_S],
    name: str,
    model: type[Any],
    title: str,
    layout: Callable[[list[dataclasses.Field[Any]]], list[tuple[str, Any, Any]]],
) -> type[_S]:
    """The frozen dataclass of model type ``name`` (a subclass of ``base``, documented as
    ``title`` followed by ``base``'s docstring): ``layout`` places the model's declared keys
    (its :func:`config_key` fields) among the section's own fields."""
    fields = dataclasses.fields(model) if dataclasses.is_dataclass(model) else ()
    declared = [f for f in fields if CONFIG_KEY in f.metadata]
    section = dataclasses.make_dataclass(
        f"{model.__name__}Config",
        layout(declared),
        bases=(base,),
        namespace=_type_namespace(name, model, fields, declared),
        frozen=True,
        kw_only=True,
    )
    section.__module__ = base.__module__
    section.__doc__ = title + (base.__doc__ or "")
    return section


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
