"""Loading scenarios: from plain data, TOML files and built-in names, and with overrides.

Validation happens once, on load (:func:`~.schema.parse` on :class:`~.scenario.Scenario`):
unknown keys, wrong types and impossible values raise
:class:`~infoacq.errors.ConfigError` with a one-line message that starts with the key path
(``sensor.max_rnage: unknown key (did you mean max_range?)``) and says how to fix it.
"""

from __future__ import annotations

import dataclasses
import difflib
import os
import stat
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ...budget import format_bytes, max_scenario_bytes
from ...errors import ConfigError
from ...planning.registry import PLANNERS
from .policies import PRUNING_OPTIONS
from .scenario import Scenario
from .schema import iter_keys, parse
from .targets import InputsConfig
from .toml import read_toml
from .validation import validate_scenario

__all__ = [
    "builtin_scenario",
    "builtin_scenario_names",
    "listed_config",
    "load_scenario",
    "resolve_scenario",
    "scenario_from_dict",
    "scenario_keys_markdown",
    "with_overrides",
]


def scenario_from_dict(data: Mapping[str, Any], name: str = "scenario") -> Scenario:
    """Validate a configuration (as parsed from TOML) and resolve every default.

    Args:
        data: the configuration tables (see ``docs/reference/scenario-keys.md``).
        name: the scenario's name if ``data`` has none.

    Raises:
        ConfigError: naming the key path of the first problem found.
    """
    parsed: Scenario = parse(Scenario, data, "", defaults={"name": name})
    return validate_scenario(parsed, "")


def listed_config(data: Mapping[str, Any]) -> dict[str, Any]:
    """A resolved configuration (plain data, as a study folder saves it) in the current
    layout that :meth:`Scenario.to_dict` writes: ``[target]`` with ``[inputs]`` as the first
    entry of ``targets``, every target's ``tau`` given, and ``[imm]`` as ``[filters.imm]``
    (where ``imm`` was). A configuration already in that layout is returned as it is (a
    copy). Folders written by earlier versions are compared with this.
    """
    data = _filters_moved(data)
    if "target" not in data and "inputs" not in data:
        return dict(data)
    first = dict(data.get("target", {}))
    inputs = data.get("inputs")
    if inputs is not None and parse(InputsConfig, inputs, "inputs") != InputsConfig():
        first["inputs"] = inputs
    tau = first.get("tau", 1.0)
    targets = [
        t if "tau" in t else {"tau": tau, **t}
        for t in (first, *(dict(t) for t in data.get("targets", [])))
    ]
    out: dict[str, Any] = {}
    for k, v in data.items():  # the listed targets where [target] was, in to_dict's order
        if k in ("target", "inputs", "targets"):
            out.setdefault("targets", targets)
        else:
            out[k] = v
    return out


def _moved_tables() -> dict[str, str]:
    """The former top-level tables still read, and the key each is now an entry of
    (``{"imm": "filters"}``: ``[imm]`` is ``[filters.imm]``)."""
    return {
        old: f.name
        for f in dataclasses.fields(Scenario)
        if "key" in f.metadata
        for old in f.metadata["key"].moved_from
    }


def _filters_moved(data: Mapping[str, Any]) -> dict[str, Any]:
    """``data`` with each table the schema reads at a new place (``[imm]``: the ``filters``
    key's ``moved_from``) moved there, in the place of the old one."""
    moved = _moved_tables()
    out: dict[str, Any] = {}
    for k, v in data.items():
        if k in moved:
            out.setdefault(moved[k], {})[k] = v
        elif k in out and isinstance(v, Mapping):  # the new key after the old one
            out[k] = {**v, **out[k]}
        else:
            out[k] = v
    return out


def load_scenario(path: str | Path) -> Scenario:
    """Load and validate a scenario TOML file.

    The file must be UTF-8 (TOML's encoding); a UTF-8 byte order mark is accepted and
    skipped. An empty file is a scenario without ``[target]`` and is refused as such.

    Raises:
        ConfigError: if the file is missing, is a directory, cannot be read, is not UTF-8
            (e.g. Latin-1 or UTF-16 from a Windows editor), is not valid TOML, or its
            content is invalid.
    """
    p = Path(path)
    return _from_toml_text(_read_text(p), source=str(p), name=p.stem, base=p.parent)


_UTF16_BOMS = (b"\xff\xfe", b"\xfe\xff")


def _read_text(p: Path) -> str:
    """The text of the scenario file ``p``, or a one-line :class:`ConfigError`.

    Checked before reading: a regular file (a device such as ``/dev/zero`` would be read
    until memory runs out, a FIFO would block), no larger than
    :func:`~infoacq.budget.max_scenario_bytes`.
    """
    try:
        info = p.stat()
        if stat.S_ISREG(info.st_mode) and info.st_size > max_scenario_bytes():
            raise ConfigError(
                f"{p}: the scenario file has {format_bytes(info.st_size)}, more than the"
                f" {format_bytes(max_scenario_bytes())} a scenario may have; a scenario is a"
                " short TOML file (put tracks and maps in files of their own)"
            )
        if not stat.S_ISREG(info.st_mode) and not stat.S_ISDIR(info.st_mode):
            raise ConfigError(
                f"{p}: is not a regular file (a device, FIFO or socket); give a .toml file"
            )
        data = p.read_bytes()
    except FileNotFoundError:
        if os.path.lexists(p):
            raise ConfigError(
                f"{p}: is a broken symbolic link; point it at a scenario file"
            ) from None
        raise ConfigError(
            f"{p}: scenario file not found; check the path or use a built-in scenario"
            f" ({', '.join(builtin_scenario_names())})"
        ) from None
    except IsADirectoryError:
        raise ConfigError(f"{p}: is a directory, not a scenario file; give a .toml file") from None
    except PermissionError:
        raise ConfigError(
            f"{p}: cannot read the scenario file (permission denied); check its permissions"
        ) from None
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise ConfigError(f"{p}: cannot read the scenario file ({reason})") from None
    return decode_scenario_bytes(data, str(p))


def decode_scenario_bytes(data: bytes, source: str) -> str:
    """``data`` decoded as UTF-8 (a leading UTF-8 byte order mark is dropped).

    Raises:
        ConfigError: naming ``source``, the byte offset and line of the first byte that is
            not UTF-8 (or the UTF-16 encoding), and saying to save the file as UTF-8.
    """
    if data.startswith(_UTF16_BOMS):
        raise ConfigError(
            f"{source}: the file is UTF-16 (byte order mark at byte 0, line 1), not UTF-8;"
            " save it as UTF-8"
        )
    if b"\x00" in data:
        at = data.index(b"\x00")
        line = data.count(b"\n", 0, at) + 1
        raise ConfigError(
            f"{source}: NUL byte at byte {at} (line {line}): the file"
            " is probably UTF-16, not UTF-8; save it as UTF-8"
        )
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        at = exc.start
        line = data.count(b"\n", 0, at) + 1
        raise ConfigError(
            f"{source}: byte 0x{data[at]:02x} at byte {at} (line {line}) is not UTF-8 (the"
            " file is probably Latin-1 or another legacy encoding); save it as UTF-8"
        ) from None


def _from_toml_text(text: str, source: str, name: str, base: Any = None) -> Scenario:
    data = read_toml(text, source)
    return scenario_from_dict(_files_relative_to(data, base), name=name)


def _files_relative_to(data: dict[str, Any], base: Any) -> dict[str, Any]:
    """``data`` with its relative file names joined to the folder ``base`` (the scenario
    file's; a ``Path`` or an ``importlib.resources`` folder) — as is without one: ``map.file``
    and each target's ``trajectory`` and ``trajectories`` (names or a glob pattern)."""
    if base is None:
        return data
    out = dict(data)
    table = data.get("map")
    if isinstance(table, dict):
        out["map"] = _joined(table, ("file",), base)
    if isinstance(data.get("target"), dict):
        out["target"] = _joined(data["target"], _TRACK_KEYS, base)
    if isinstance(data.get("targets"), list):
        out["targets"] = [
            _joined(t, _TRACK_KEYS, base) if isinstance(t, dict) else t for t in data["targets"]
        ]
    return out


#: The keys of a target table that name files relative to the scenario file.
_TRACK_KEYS = ("trajectory", "trajectories")


def _joined(table: dict[str, Any], keys: tuple[str, ...], base: Any) -> dict[str, Any]:
    """``table`` with each relative file name of ``keys`` (a string or an array of
    strings) joined to ``base``."""

    def join(name: Any) -> Any:
        if not isinstance(name, str) or not name or Path(name).is_absolute():
            return name
        return str(base / name)

    out = dict(table)
    for k in keys:
        value = table.get(k)
        out[k] = [join(v) for v in value] if isinstance(value, list) else join(value)
        if value is None:
            del out[k]
    return out


def builtin_scenario_names() -> tuple[str, ...]:
    """Names of the scenarios shipped with the package (``paper``, ``small``, ...)."""
    folder = resources.files("infoacq") / "scenarios"
    return tuple(
        sorted(e.name[: -len(".toml")] for e in folder.iterdir() if e.name.endswith(".toml"))
    )


def builtin_scenario(name: str) -> Scenario:
    """A scenario shipped with the package, e.g. ``builtin_scenario("paper")``."""
    names = builtin_scenario_names()
    if name not in names:
        raise ConfigError(f"{name!r}: no such built-in scenario; choose one of {', '.join(names)}")
    entry = resources.files("infoacq") / "scenarios" / f"{name}.toml"
    folder = resources.files("infoacq") / "scenarios"
    return _from_toml_text(
        entry.read_text(encoding="utf-8"), source=f"builtin:{name}", name=name, base=folder
    )


def resolve_scenario(path_or_name: str | Path) -> Scenario:
    """Load ``path_or_name`` as a file if it exists, else as a built-in scenario name."""
    p = Path(path_or_name)
    if p.exists() or p.suffix == ".toml" or len(p.parts) > 1:
        return load_scenario(p)
    return builtin_scenario(str(path_or_name))


# --------------------------------------------------------------------------------------------
# Overrides
# --------------------------------------------------------------------------------------------

#: Sections whose keys may be overridden by their bare name (``runs=3``, ``horizon=2``).
_BARE_SECTIONS = ("study", "planner")


def _section_keys(section: str) -> tuple[str, ...]:
    cls = {
        f.name: f.metadata["key"].section
        for f in dataclasses.fields(Scenario)
        if "key" in f.metadata
    }[section]
    return tuple(f.name for f in dataclasses.fields(cls))


def _override_path(key: str) -> list[str]:
    parts = key.replace("__", ".").split(".")
    if len(parts) > 1:
        return parts
    if key in {f.name for f in dataclasses.fields(Scenario)} | set(_moved_tables()):
        return [key]
    for section in _BARE_SECTIONS:
        if key in _section_keys(section):
            return [section, key]
    known = [k for s in _BARE_SECTIONS for k in _section_keys(s)]
    close = difflib.get_close_matches(key, known, n=1, cutoff=0.6)
    hint = f" (did you mean {close[0]}?)" if close else ""
    raise ConfigError(
        f"{key}: unknown override{hint}; use a dotted path such as sensor.max_range or one of"
        f" {', '.join(known)}"
    )


def with_overrides(scenario: Scenario, **dotted: Any) -> Scenario:
    """A new scenario with some settings replaced, validated like a file.

    Keys are dotted paths (``**{"sensor.max_range": 30}``; an entry of an array of tables
    by its index, ``targets.1.q``; ``target.q`` and ``inputs.steps`` name the first target's,
    and then ``targets.i`` the targets after it, as in a file with ``[target]``), the same
    with ``__`` for dots (``sensor__max_range=30``), or bare names of ``[study]`` and
    ``[planner]`` keys
    (``runs=3, steps=10, horizon=2``). A value of ``None`` removes the key, i.e. restores
    its default (``**{"target.noise_seed": None}``: a new target trajectory in every run).

    Raises:
        ConfigError: for an unknown key or an invalid value.
    """
    if not dotted:
        return scenario
    data = scenario.to_dict()
    paths = {key: _override_path(key) for key in dotted}
    if any(p[0] in ("target", "inputs") for p in paths.values()):
        data = _first_target_apart(data)  # the overrides name [target] and [inputs]
    for key, value in dotted.items():
        parts = paths[key]
        node: Any = data
        for i, part in enumerate(parts[:-1]):
            if isinstance(node, list):  # an entry of an array of tables, by its index
                if not part.isdigit() or int(part) >= len(node):
                    raise ConfigError(
                        f"{'.'.join(parts[: i + 1])}: {'.'.join(parts[:i])} has"
                        f" {len(node)} entries; give an index 0..{len(node) - 1} to override"
                        f" {key}"
                    )
                node = node[int(part)]
                continue
            nxt = node.get(part)
            if nxt is None:
                nxt = {}
                node[part] = nxt
            if not isinstance(nxt, dict | list):
                raise ConfigError(
                    f"{'.'.join(parts[: i + 1])}: is not a table, cannot override {key}"
                )
            node = nxt
        if isinstance(node, list):
            raise ConfigError(f"{key}: names an array of tables; override a key of one entry")
        if value is None:
            node.pop(parts[-1], None)
        else:
            node[parts[-1]] = _plain(value)
    return scenario_from_dict(data, name=scenario.name)


def _first_target_apart(data: Mapping[str, Any]) -> dict[str, Any]:
    """The inverse of :func:`listed_config`: the first target as ``[target]`` and its inputs
    as ``[inputs]``, the others in ``targets``."""
    targets = list(data.get("targets", []))
    out: dict[str, Any] = {}
    for k, v in data.items():
        if k != "targets":
            out[k] = v
        elif targets:
            first = dict(targets[0])
            inputs = first.pop("inputs", None)
            out["target"] = first
            if inputs is not None:
                out["inputs"] = inputs
            if len(targets) > 1:
                out["targets"] = targets[1:]
    return out


def _plain(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    return value


# --------------------------------------------------------------------------------------------
# The key list
# --------------------------------------------------------------------------------------------


def scenario_keys_markdown() -> str:
    """The list of every scenario key (Markdown), generated from the schema.

    ``docs/reference/scenario-keys.md`` is this text; a test keeps the two in step.
    """
    lines = [
        "# Scenario keys",
        "",
        "Generated from the schema (`infoacq.sim.config`) by",
        "`infoacq.sim.config.scenario_keys_markdown()`; do not edit by hand.",
        "Every key except `target.y0` has a default (a target type with its own motion, such",
        "as `recorded`, may leave out `y0` too). A `[[name]]` key is an array of tables;",
        "`name[]` below lists the keys of each entry.",
        "",
        "| key | type | default | meaning |",
        "| --- | --- | --- | --- |",
    ]
    keys: list[tuple[str, ...]] = [
        (f"`{i.path}`", i.kind, i.default, i.doc) for i in iter_keys(Scenario)
    ]
    lines += _table_rows(keys)
    lines += [
        "",
        "## Planner options (`policies[].options`)",
        "",
        "From the planner registry (`infoacq.planning.PLANNERS`). `epsilon` and `delta` of",
        "the methods that declare them are set at policy level (or in `[planner]`), not here.",
        "",
        "| method | option | type | default | meaning |",
        "| --- | --- | --- | --- | --- |",
    ]
    rows: list[tuple[str, ...]] = []
    for method, spec in PLANNERS.items():
        for opt in spec.configurable_options:
            if opt.name in PRUNING_OPTIONS[method]:
                continue
            kind = {"float": "number", "int": "integer", "bool": "boolean"}[opt.kind]
            if opt.range_text():
                kind += ", " + opt.range_text()
            formerly = f" (formerly {', '.join(opt.aliases)})" if opt.aliases else ""
            default = spec.default(opt.name)
            shown = "none" if default is None else str(default).lower()
            rows.append((f"`{method}`", f"`{opt.name}`", kind, shown, opt.doc + formerly))
    lines += _table_rows(rows)
    return "\n".join(lines) + "\n"


def _table_rows(rows: list[tuple[str, ...]]) -> list[str]:
    return ["| " + " | ".join(c.replace("|", "\\|") for c in row) + " |" for row in rows]
