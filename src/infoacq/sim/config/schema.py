"""The schema engine: TOML tables <-> frozen dataclasses whose field metadata declare the keys.

A configuration section is a frozen dataclass; each field is declared once with :func:`key`,
whose :class:`~infoacq._keys.Key` metadata (infoacq's one declaration type) carries the
key's kind, default, range, choices, meaning and former names. One generic engine uses
that declaration for everything:

* :func:`parse` validates a TOML table (unknown keys with a did-you-mean, wrong types,
  ranges, choices, deprecated aliases) and builds the dataclass; a section's cross-checks
  are its ``validate(self, path)`` method, next to its declaration;
* :func:`to_plain` writes an instance back as plain TOML-compatible data;
* :func:`iter_keys` lists every key with its meaning (the documentation is generated from it).

A section whose keys depend on one of its values (``[sensor]``: the keys of the selected
sensor type) is a class with two class methods instead of fields: ``section_for(data,
path)`` returns the dataclass that parses ``data``, and ``variants()`` returns the possible
dataclasses by label, for the key list. A ``"named_tables"`` key (``filters``) is a table of
tables whose names select their dataclass (``[filters.imm]``: the IMM filter's section,
``section.section("imm")``, made from a registry).

Every error is one :class:`~infoacq.errors.ConfigError` line that starts with the key path,
e.g. ``sensor.max_rnage: unknown key (did you mean max_range?)``.
"""

from __future__ import annotations

import dataclasses
import functools
import warnings
from collections.abc import Callable, Iterator, Mapping
from dataclasses import MISSING, dataclass
from typing import Any

from ..._keys import KINDS as KINDS  # the kinds moved with Key; old imports work
from ..._keys import Key, entries, fmt, type_name
from ..._validate import close_match, interval_text
from ...errors import ConfigError, ModelError
from .toml import toml_key

__all__ = [
    "Key",
    "KeyInfo",
    "check_value",
    "close_match",
    "entries",
    "fmt",
    "iter_keys",
    "join",
    "key",
    "model_errors",
    "parse",
    "to_plain",
    "type_name",
]


def key(default: Any = MISSING, *, factory: Callable[[], Any] | None = None, **spec: Any) -> Any:
    """A dataclass field declared with its :class:`Key` (``spec`` are its attributes).

    Args:
        default: the default value (leave out for a required key).
        factory: a default factory instead of ``default`` (mutable or computed defaults).
    """
    meta = {"key": Key(**spec)}
    if factory is not None:
        return dataclasses.field(default_factory=factory, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


# --------------------------------------------------------------------------------------------
# Messages
# --------------------------------------------------------------------------------------------


def join(path: str, name: str) -> str:
    """The key path of ``name`` inside the table at ``path`` (quoted as in TOML if ``name``
    is not a bare key, so that the message stays one line)."""
    shown = toml_key(name)
    return f"{path}.{shown}" if path else shown


#: The kinds whose values :meth:`Key.convert` checks itself (the others are sections).
_VALUE_KINDS = ("float", "int", "bool", "str", "strs", "floats", "ints", "matrix")


def _toml_type(value: Any) -> str:
    if isinstance(value, Mapping):
        return "table"
    if isinstance(value, list | tuple):
        return "array"
    if isinstance(value, str):
        return "string"
    if isinstance(value, bool):
        return "boolean"
    return "number" if isinstance(value, int | float) else "other"


# --------------------------------------------------------------------------------------------
# Values
# --------------------------------------------------------------------------------------------


def _options(path: str, value: Any) -> tuple[tuple[str, Any], ...]:
    if not isinstance(value, Mapping):
        raise ConfigError(
            f"{path}: must be a table of planner keyword arguments, e.g. {{ node_budget ="
            f" 100000 }}; got {type_name(value)}"
        )
    for name, v in value.items():
        if not isinstance(v, bool | int | float | str):
            raise ConfigError(
                f"{join(path, str(name))}: planner options must be numbers, strings or"
                f" booleans; got {type_name(v)}"
            )
    return tuple(sorted((str(n), v) for n, v in value.items()))


def _named_tables(path: str, value: Any, k: Key) -> tuple[tuple[str, Any], ...]:
    """A ``"named_tables"`` value: ``(name, section)`` pairs sorted by name, each table
    parsed by the dataclass its name selects; a table equal to its section's defaults says
    nothing and is left out (so that a file giving it equals one that does not)."""
    if not isinstance(value, Mapping):
        raise ConfigError(
            f"{path}: must be a table of tables (write [{path}.NAME] sections); got"
            f" {type_name(value)}"
        )
    kinds = _section(k, path)
    out: list[tuple[str, Any]] = []
    for name, table in value.items():
        where = join(path, str(name))
        cls: type[Any] = model_errors(where, functools.partial(kinds.section, name))
        section = parse(cls, table, where)
        try:
            default = cls()
        except (TypeError, ConfigError, ModelError):  # a section without defaults
            default = None
        if section != default:
            out.append((str(name), section))
    return tuple(sorted(out, key=lambda entry: entry[0]))


def _value(path: str, value: Any, k: Key) -> Any:
    """``value`` of the key at ``path`` validated and converted (tuples, floats, sections)."""
    kind = k.kind
    if kind in _VALUE_KINDS:
        return k.convert(path, value)
    if kind == "table":
        return parse(_section(k, path), value, path)
    if kind == "tables":
        if not isinstance(value, list | tuple):
            raise ConfigError(
                f"{path}: must be an array of tables (write [[{path}]] sections); got"
                f" {type_name(value)}"
            )
        cls = _section(k, path)
        return tuple(parse(cls, v, f"{path}[{i}]") for i, v in enumerate(value))
    if kind == "named_tables":
        return _named_tables(path, value, k)
    if kind == "options":
        return _options(path, value)
    forms = dict(k.forms)
    form = forms.get(_toml_type(value))
    if form is None:
        raise ConfigError(f"{path}: must be {k.expect}; got {type_name(value)}")
    return _value(path, value, form)


def check_value(path: str, value: Any, k: Key) -> Any:
    """``value`` of the key ``k`` at ``path`` validated and converted, as :func:`parse` does
    for each key (a one-line :class:`~infoacq.errors.ConfigError` otherwise)."""
    return _value(path, value, k)


def _section(k: Key, path: str) -> type[Any]:
    if k.section is None:
        raise TypeError(f"{path}: a {k.kind!r} key must declare its section dataclass")
    return k.section


# --------------------------------------------------------------------------------------------
# Sections
# --------------------------------------------------------------------------------------------


def _keys(cls: type[Any]) -> list[tuple[dataclasses.Field[Any], Key]]:
    return [(f, f.metadata["key"]) for f in dataclasses.fields(cls) if "key" in f.metadata]


def _moved(declared: list[tuple[dataclasses.Field[Any], Key]], data: Any, path: str) -> Any:
    """``data`` with each former key of a ``"named_tables"`` key (its ``moved_from``) moved
    into it under the same name, with a :class:`DeprecationWarning`."""
    for f, k in declared:
        for old in k.moved_from:
            tables = data.get(f.name, {})
            if old not in data or not isinstance(tables, Mapping):
                continue  # nothing to move, or the new key's own error is the message
            before, now = join(path, old), join(join(path, f.name), old)
            if old in tables:
                raise ConfigError(
                    f"{before}: give [{now}] or its old name [{before}], not both; remove"
                    f" [{before}]"
                )
            warnings.warn(
                f"{before}: the table is deprecated; call it [{now}]",
                DeprecationWarning,
                stacklevel=3,
            )
            moved = {n: v for n, v in data.items() if n != old}
            moved[f.name] = {**tables, old: data[old]}
            data = moved
    return data


def _default(f: dataclasses.Field[Any]) -> Any:
    if f.default is not MISSING:
        return f.default
    if f.default_factory is not MISSING:
        return f.default_factory()
    return MISSING


def parse(
    cls: type[Any], data: Any, path: str = "", defaults: Mapping[str, Any] | None = None
) -> Any:
    """The dataclass ``cls`` built from the TOML table ``data`` at ``path``.

    Unknown keys, wrong types and values out of range raise a one-line
    :class:`~infoacq.errors.ConfigError` starting with the key path; a former name of a key
    (an alias) is accepted with a :class:`DeprecationWarning`. After the keys, the
    section's ``validate(path)`` method (if any) runs its cross-checks and may return a
    completed instance.

    Args:
        cls: a dataclass whose fields are declared with :func:`key`.
        data: the table as parsed from TOML.
        path: the table's key path (``""`` for the top level).
        defaults: defaults that replace the declared ones (e.g. a name taken from the file
            name).
    """
    if not isinstance(data, Mapping):
        raise ConfigError(f"{path or 'scenario'}: must be a table; got {type_name(data)}")
    section_for = getattr(cls, "section_for", None)
    if section_for is not None:
        cls = section_for(data, path)
    declared = _keys(cls)
    names = {f.name: f.name for f, _ in declared}
    names.update({a: f.name for f, k in declared for a in k.aliases})
    for given in data:
        if given not in names and not any(given in k.moved_from for _, k in declared):
            allowed = [f.name for f, _ in declared]
            close = close_match(str(given), allowed)
            where = join(path, str(given))
            if close:
                raise ConfigError(f"{where}: unknown key (did you mean {close}?)")
            if not allowed:
                raise ConfigError(f"{where}: unknown key; this table takes no keys")
            raise ConfigError(f"{where}: unknown key; allowed keys are {', '.join(allowed)}")
    data = _moved(declared, data, path)
    for f, k in declared:
        for other in k.conflicts:
            if f.name in data and other in data:
                raise ConfigError(
                    f"{path}: give either {other} or {f.name}, not both; remove one of them"
                )
    values: dict[str, Any] = {}
    for f, k in declared:
        given = [n for n in (f.name, *k.aliases) if n in data]
        if len(given) > 1:
            raise ConfigError(
                f"{join(path, given[1])}: give {f.name} or its old name {given[1]}, not both"
            )
        if given and given[0] != f.name:
            warnings.warn(
                f"{join(path, given[0])}: the key is deprecated; call it {f.name}",
                DeprecationWarning,
                stacklevel=2,
            )
        if given:
            values[f.name] = _value(join(path, f.name), data[given[0]], k)
        elif defaults is not None and f.name in defaults:
            values[f.name] = defaults[f.name]
        elif k.required or _default(f) is MISSING:
            what = "table" if k.kind == "table" else "key"
            raise ConfigError(f"{join(path, f.name)}: required {what} is missing; {k.missing}")
    obj = cls(**values)
    validate = getattr(obj, "validate", None)
    if validate is not None:
        checked = validate(path)
        if checked is not None:
            obj = checked
    return obj


def to_plain(obj: Any) -> Any:
    """A section (or value) as plain TOML-compatible data: tables, lists and scalars.

    ``None`` values are left out (TOML has no null; leaving the key out restores the
    default), and so are keys declared ``omit_default`` that have their default.
    """
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        out: dict[str, Any] = {}
        for f, k in _keys(type(obj)):
            value = getattr(obj, f.name)
            if value is None or (k.omit_default and value == _default(f)):
                continue
            if k.kind == "options":
                out[f.name] = dict(value)
            elif k.kind == "named_tables":
                out[f.name] = {name: to_plain(section) for name, section in value}
            else:
                out[f.name] = to_plain(value)
        return out
    if isinstance(obj, list | tuple):
        return [to_plain(v) for v in obj]
    return obj


def model_errors(section: str, build: Callable[[], Any], own: str | None = None) -> Any:
    """``build()``, with a model's :class:`~infoacq.errors.ModelError` turned into a
    :class:`~infoacq.errors.ConfigError` that starts with the key path.

    Model messages read ``"sensor.r0 must be ..."``; they become ``"sensor.r0: must be ..."``
    (or ``"section: message"`` when the message names no key of ``section``). A model
    configured at another path than the section its messages name (``own``: a
    ``[[robots]]`` entry's robot, ``"robot"``, at ``robots[0]``) has that name replaced by
    the path: ``"robot.speeds must ..."`` becomes ``"robots[0].speeds: must ..."``.
    """
    try:
        return build()
    except ConfigError:
        raise
    except ModelError as exc:
        msg = str(exc)
        if own is not None and own != section and msg.startswith(f"{own}."):
            msg = section + msg[len(own) :]
        head, _, rest = msg.partition(" ")
        if head.startswith(f"{section}.") and not head.endswith(":") and rest:
            raise ConfigError(f"{head}: {rest}") from None
        raise ConfigError(f"{section}: {msg}") from None
    except (OverflowError, ZeroDivisionError, FloatingPointError) as exc:
        raise ConfigError(
            f"{section}: a value is too large or too small to compute with ({exc}); change"
            " the units"
        ) from None


# --------------------------------------------------------------------------------------------
# Listing
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class KeyInfo:
    """One key of the schema, for documentation: its path, type, default and meaning."""

    path: str
    kind: str
    default: str
    doc: str


def _describe(k: Key) -> str:
    if k.kind == "one_of":
        return " or ".join(_describe(form) for _, form in k.forms)
    words = {
        "float": "number",
        "int": "integer",
        "bool": "boolean",
        "str": "string",
        "strs": "array of strings",
        "floats": "array of numbers",
        "ints": "array of integers",
        "matrix": "matrix",
        "table": "table",
        "tables": "array of tables",
        "named_tables": "table of tables by name",
        "options": "table of options",
    }
    text = words[k.kind]
    choices = k.choice_names()
    if choices:
        text += " (" + ", ".join(f'"{c}"' for c in choices) + ")"
    if k.kind in ("float", "int", "floats") and (k.low is not None or k.high is not None):
        text += ", " + interval_text(k.low, k.low_open, k.high, k.high_open, ge="≥", le="≤")
    if k.kind == "matrix" and k.length is not None:
        text = f"{k.rows or 'n'}×{k.length} matrix"
    elif k.length is not None:
        text += f", {k.length} entries"
    return text


def _default_text(f: dataclasses.Field[Any], k: Key) -> str:
    value = _default(f)
    if k.required or value is MISSING:
        return "required"
    if value is None:
        return "none"
    if (dataclasses.is_dataclass(value) and not isinstance(value, type)) or (
        k.kind == "tables" and value != ()
    ):
        return "see below"
    if k.kind in ("options", "named_tables"):
        return "{}" if not value else "see below"
    plain = to_plain(value)
    if isinstance(plain, bool):
        return "true" if plain else "false"
    if isinstance(plain, str):
        return f'"{plain}"'
    return repr(plain) if not isinstance(plain, list) else str(plain)


def _sections(k: Key) -> list[tuple[str, type[Any]]]:
    if k.kind in ("table", "tables") and k.section is not None:
        return [("[]" if k.kind == "tables" else "", k.section)]
    if k.kind == "named_tables" and k.section is not None:
        return [("." + toml_key(name), k.section.section(name)) for name in k.choice_names()]
    return [
        (suffix, sub)
        for _, form in k.forms
        for suffix, sub in _sections(form)
        if form.kind in ("table", "tables")
    ]


def iter_keys(cls: type[Any], path: str = "") -> Iterator[KeyInfo]:
    """Every key of the section ``cls`` and of its sub-sections, depth first.

    For a section with variants (see the module docstring) each key is listed once; a key
    that only some variants have is marked with their labels.
    """
    variants = getattr(cls, "variants", None)
    if variants is not None:
        yield from _variant_keys(variants(), path)
        return
    for f, k in _keys(cls):
        where = join(path, f.name)
        aliases = f" (formerly {', '.join(k.aliases)})" if k.aliases else ""
        yield KeyInfo(where, _describe(k), _default_text(f, k), k.doc + aliases)
        for suffix, sub in _sections(k):
            yield from iter_keys(sub, where + suffix)
        for old in k.moved_from:
            now = join(where, old)
            doc = f"deprecated alias of [{now}]: the same keys, read with a warning; write [{now}]"
            yield KeyInfo(join(path, old), "table", "none", doc)


def _variant_keys(variants: Mapping[str, type[Any]], path: str) -> Iterator[KeyInfo]:
    """Each distinct key of the variants once, marked with the labels of the variants that
    have it unless all do."""
    listed: dict[KeyInfo, list[str]] = {}
    for label, section in variants.items():
        for info in iter_keys(section, path):
            listed.setdefault(info, []).append(label)
    for info, labels in listed.items():
        if len(labels) < len(variants):
            info = dataclasses.replace(info, doc=f"{', '.join(labels)}: {info.doc}")
        yield info
