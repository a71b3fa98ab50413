"""TOML for configurations: the one reader (:func:`read_toml`) and a writer, one line per
key, tables and arrays of tables.

``tomllib`` reads TOML but the standard library does not write it; this writer keeps every
value on one line (the resolved scenario stays readable in a results folder) and
``tomllib.loads(dump_toml(d)) == d`` for the plain data of a configuration.
"""

from __future__ import annotations

import json
import math
import re
import tomllib
from collections.abc import Mapping
from typing import Any

from ...errors import ConfigError

__all__ = ["dump_toml", "read_toml", "toml_key"]

_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")


def read_toml(text: str, source: str) -> dict[str, Any]:
    """``text`` parsed as TOML: every TOML the program reads (scenario files, a results
    folder's ``scenario.toml``, the configuration stored in a results file) goes through here.

    Raises:
        ConfigError: one line starting with ``source``, for invalid TOML and for arrays or
            inline tables nested too deeply for the reader (``tomllib`` recurses once per
            level and would raise ``RecursionError``; no configuration needs more than a few
            levels).
    """
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{source}: invalid TOML ({exc}); fix the syntax") from None
    except RecursionError:
        raise ConfigError(
            f"{source}: invalid TOML (arrays or inline tables nested too deeply to read;"
            " a configuration needs a few levels at most); flatten them"
        ) from None


def toml_key(key: str) -> str:
    """``key`` as written in TOML: bare if it may be, else a quoted string (one line)."""
    return key if _BARE_KEY.fullmatch(key) else _toml_string(key)


def _toml_string(text: str) -> str:
    # JSON string escapes are TOML basic-string escapes; TOML also forbids a raw DEL.
    return json.dumps(text, ensure_ascii=False).replace("\x7f", "\\u007f")


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return _toml_string(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, Mapping):
        if not value:
            return "{}"
        items = ", ".join(f"{toml_key(str(k))} = {_toml_value(v)}" for k, v in value.items())
        return "{ " + items + " }"
    raise ConfigError(f"cannot write {type(value).__name__} values to TOML")


def _is_table_array(value: Any) -> bool:
    return isinstance(value, list) and bool(value) and all(isinstance(v, Mapping) for v in value)


def _is_table_of_tables(value: Any) -> bool:
    return (
        isinstance(value, Mapping)
        and bool(value)
        and all(isinstance(v, Mapping) and v for v in value.values())
    )


def dump_toml(data: Mapping[str, Any]) -> str:
    """``data`` as TOML: top-level tables as ``[name]`` (a table of tables, such as
    ``filters``, as ``[name.entry]`` sections), non-empty lists of tables as ``[[name]]``,
    everything deeper inline, one key per line."""
    lines: list[str] = []
    for key, value in data.items():
        if not isinstance(value, Mapping) and not _is_table_array(value):
            lines.append(f"{toml_key(key)} = {_toml_value(value)}")
    for key, value in data.items():
        name = toml_key(key)
        if _is_table_of_tables(value):
            sections = [(f"[{name}.{toml_key(str(k))}]", v) for k, v in value.items()]
        elif isinstance(value, Mapping):
            sections = [(f"[{name}]", value)]
        else:
            sections = [(f"[[{name}]]", v) for v in value] if _is_table_array(value) else []
        for header, entry in sections:
            lines += ["", header]
            lines += [f"{toml_key(str(k))} = {_toml_value(v)}" for k, v in entry.items()]
    return "\n".join(lines) + "\n"
