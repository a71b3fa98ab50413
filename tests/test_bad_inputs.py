"""Every bad scenario file is a clean user error: exit 2, one line, no traceback, nothing written.

The corpus is generated from the schema (the :class:`~infoacq.sim.config.schema.Key` of every
field of the scenario's section dataclasses, and the planners' declared
:class:`~infoacq.planning.options.OptionSpec`): for every key a wrong type, NaN, +inf, -inf,
zero, a negative and a huge (1e308) value wherever the declared constraints make the value
invalid (values the schema declares valid are skipped); missing required, unknown and
misspelt keys; empty lists; impossible geometry; and file-level errors (not UTF-8, UTF-16,
bad TOML, a directory, a missing file). Each case goes through ``infoacq run FILE --out DIR``,
``infoacq plan FILE`` and ``infoacq verify FILE``.

Cases per entry point (checked by ``test_case_counts_match_docstring``):
run: 1056, plan: 1056, verify: 1056.
"""

from __future__ import annotations

import copy
import math
import subprocess
import sys
import tomllib
from collections.abc import Iterator
from dataclasses import MISSING, dataclass, fields
from pathlib import Path
from typing import Any

import pytest

from infoacq.cli import main
from infoacq.errors import ConfigError
from infoacq.planning.registry import PLANNERS
from infoacq.sim.config import (
    Scenario,
    builtin_scenario,
    dump_toml,
    resolve_scenario,
    scenario_from_dict,
)
from infoacq.sim.config.schema import Key

ENTRY_POINTS = ("run", "plan", "verify")

#: The values tried for every key (wrong types are added per kind below).
NUMBERS: dict[str, float] = {
    "nan": math.nan,
    "+inf": math.inf,
    "-inf": -math.inf,
    "zero": 0.0,
    "negative": -1.0,
    "huge": 1e308,
}

Path_ = tuple[str | int, ...]


@dataclass(frozen=True)
class Case:
    """One bad input: the file's bytes (or a special path) and what the error must name."""

    id: str
    names: str
    content: bytes | None = None
    special: str = ""  # "directory" or "missing": the path is not a readable file


# --------------------------------------------------------------------------------------------
# An independent reading of the declared constraints
# --------------------------------------------------------------------------------------------


def _toml_type(value: Any) -> str:
    if isinstance(value, dict):
        return "table"
    if isinstance(value, list):
        return "array"
    if isinstance(value, str):
        return "string"
    if isinstance(value, bool):
        return "boolean"
    return "number"


def _in_range(
    x: float, low: float | None, low_open: bool, high: float | None, high_open: bool
) -> bool:
    if low is not None and (x <= low if low_open else x < low):
        return False
    return not (high is not None and (x >= high if high_open else x > high))


def accepts(k: Key, value: Any) -> bool:
    """Whether ``value`` satisfies what ``k`` declares (kind, range, choices, lengths)."""
    number = isinstance(value, int | float) and not isinstance(value, bool)
    if k.kind == "float":
        return (
            number
            and (math.isfinite(value) or (k.allow_inf and math.isinf(value)))
            and _in_range(value, k.low, k.low_open, k.high, k.high_open)
        )
    if k.kind == "int":
        return (
            isinstance(value, int)
            and not isinstance(value, bool)
            and _in_range(value, k.low, False, k.high, False)
        )
    if k.kind == "bool":
        return isinstance(value, bool)
    if k.kind == "str":
        return isinstance(value, str) and (not k.choice_names() or value in k.choice_names())
    if k.kind in ("floats", "ints"):
        item = Key(
            "float" if k.kind == "floats" else "int",
            "",
            low=k.low,
            low_open=k.low_open,
            high=k.high,
            high_open=k.high_open,
        )
        return (
            isinstance(value, list)
            and (k.length is None or len(value) == k.length)
            and len(value) >= k.min_len
            and all(accepts(item, v) for v in value)
        )
    if k.kind == "matrix":
        row = Key("floats", "", length=k.length)
        return (
            isinstance(value, list)
            and (k.rows is None or len(value) == k.rows)
            and len(value) >= k.min_len
            and all(accepts(row, r) for r in value)
        )
    if k.kind == "one_of":
        form = dict(k.forms).get(_toml_type(value))
        return form is not None and accepts(form, value)
    return False  # tables and options: only wrong types are tried here


# --------------------------------------------------------------------------------------------
# Walking the schema over a valid document
# --------------------------------------------------------------------------------------------


def key_path(path: Path_) -> str:
    """``("clouds", 0, "lower")`` as the schema writes it: ``clouds[0].lower``."""
    out = ""
    for part in path:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else part)
    return out


def _get(doc: Any, path: Path_) -> Any:
    for part in path:
        doc = doc[part]
    return doc


def _with(doc: dict[str, Any], path: Path_, value: Any) -> dict[str, Any]:
    new = copy.deepcopy(doc)
    _get(new, path[:-1])[path[-1]] = value
    return new


def _without(doc: dict[str, Any], path: Path_) -> dict[str, Any]:
    new = copy.deepcopy(doc)
    del _get(new, path[:-1])[path[-1]]
    return new


def _section(cls: type[Any], data: dict[str, Any], path: Path_) -> type[Any]:
    section_for = getattr(cls, "section_for", None)
    return section_for(data, key_path(path)) if section_for is not None else cls


def schema_keys(
    cls: type[Any], data: dict[str, Any], path: Path_ = ()
) -> Iterator[tuple[Path_, Key, Any]]:
    """``(path, key, field)`` of every key of ``cls`` and of the sub-tables present
    in ``data`` (the first entry of an array of tables)."""
    cls = _section(cls, data, path)
    for f in fields(cls):
        k = f.metadata.get("key")
        if k is None:
            continue
        where = (*path, f.name)
        yield where, k, f
        value = data.get(f.name)
        sub = [k] + [form for _, form in k.forms]
        for s in sub:
            if s.kind == "table" and isinstance(value, dict) and s.section is not None:
                yield from schema_keys(s.section, value, where)
            if s.kind == "tables" and isinstance(value, list) and value and s.section is not None:
                yield from schema_keys(s.section, value[0], (*where, 0))
            if s.kind == "named_tables" and isinstance(value, dict) and s.section is not None:
                for name, table in value.items():  # [filters.imm]: the IMM filter's section
                    yield from schema_keys(s.section.section(name), table, (*where, name))


def tables(data: Any, path: Path_ = ()) -> Iterator[Path_]:
    """The path of every table in ``data`` (the first entry of arrays of tables)."""
    if isinstance(data, dict):
        yield path
        for name, value in data.items():
            yield from tables(value, (*path, name))
    elif isinstance(data, list) and data and isinstance(data[0], dict):
        yield from tables(data[0], (*path, 0))


def _wrong_types(k: Key) -> dict[str, Any]:
    if k.kind in ("float", "int", "floats", "ints", "matrix"):
        return {"string": "x", "boolean": True, **({"fraction": 1.5} if k.kind == "int" else {})}
    if k.kind in ("bool", "str"):
        return {"number": 1, "array": [1]} if k.kind == "str" else {"string": "yes", "number": 1}
    if k.kind in ("table", "tables", "named_tables", "options"):
        return {"number": 1, "string": "x"}
    return {"boolean": True}  # one_of: no form takes a boolean


def value_mutations(k: Key) -> Iterator[tuple[str, Any, str]]:
    """``(label, value, suffix)``: bad values for ``k`` and where they sit in it (a
    ``"one_of"`` key: also those of each of its forms)."""
    for toml_type, form in k.forms:
        if form.kind not in ("float", "str", "table"):  # those are tried on ``k`` itself
            for label, value, suffix in value_mutations(form):
                yield f"{toml_type}-{label}", value, suffix
    for label, value in _wrong_types(k).items():
        yield f"type-{label}", value, ""
    scalar = k.kind in ("float", "int", "bool", "str", "one_of")
    for label, x in NUMBERS.items():
        if scalar:
            yield label, x, ""
        if k.kind == "int" and label in ("zero", "negative"):
            yield f"{label}-int", int(x), ""
    if k.kind in ("floats", "ints"):
        for label, x in NUMBERS.items():
            yield f"entry-{label}", [x], "[0]"
            if k.kind == "ints" and label in ("zero", "negative"):
                yield f"entry-{label}-int", [int(x)], "[0]"
        yield "entry-string", ["x"], "[0]"
        yield "empty", [], ""
        if k.length is not None:
            yield "too-long", [0.5] * (k.length + 1), ""
    if k.kind == "matrix":
        width = k.length or 2
        for label, x in NUMBERS.items():
            yield f"entry-{label}", [[x] + [0.5] * (width - 1)], "[0]"
        yield "empty", [], ""
        yield "row-not-array", [1.0], "[0]"
        if k.length is not None:
            yield "row-too-long", [[0.5] * (k.length + 1)], "[0]"
    if k.choice_names() and k.kind != "named_tables":  # its names: see explicit_cases
        yield "misspelt-choice", k.choice_names()[0] + "x", ""


def _fit(value: Any, old: Any, suffix: str) -> Any:
    """An array mutation padded to the length of the valid value it replaces (only the
    first entry is bad)."""
    if suffix == "[0]" and isinstance(old, list) and len(old) > 1 and isinstance(value, list):
        return value + copy.deepcopy(old[1:])
    return value


def misspell(name: str) -> str:
    """``name`` with two neighbouring letters swapped (or its last letter doubled)."""
    for i in range(len(name) // 2, len(name) - 1):
        if name[i] != name[i + 1]:
            return name[:i] + name[i + 1] + name[i] + name[i + 2 :]
    return name + name[-1]


def _encode(doc: dict[str, Any]) -> bytes:
    return dump_toml(doc).encode()


def base_documents() -> dict[str, dict[str, Any]]:
    """Valid documents that together give every section and form something to mutate."""
    from infoacq.sim.config.loading import _first_target_apart

    listed: dict[str, Any] = builtin_scenario("two-targets").to_dict()  # targets = [...]
    small: dict[str, Any] = _first_target_apart(builtin_scenario("small").to_dict())
    small["target"]["noise_seed"] = 3
    small["policies"][1].update(horizon=2, epsilon=0.1, delta=1.0, cost="state")
    disc = copy.deepcopy(small)
    disc["clouds"] = [{"shape": "disc", "center": [20.0, 20.0], "radius": 2.0}]
    random = copy.deepcopy(small)
    del random["inputs"]["accelerations"]
    random["inputs"]["random"] = {"magnitude": [0.5, 1.0], "seed": 1}
    explicit = copy.deepcopy(small)
    explicit["robot"]["start"] = [[5.0, 5.0]]
    se2 = copy.deepcopy(small)
    se2["robot"] = {"type": "se2", "start": [[5.0, 5.0, 90.0]]}
    imm = copy.deepcopy(small)
    imm["policies"][0]["predictor"] = "imm"
    imm["filters"] = {"imm": {"transition": [[0.9, 0.1], [0.2, 0.8]], "manoeuvre_variance": 2.0}}
    listed_random = copy.deepcopy(listed)
    del listed_random["targets"][0]["inputs"]["accelerations"]
    listed_random["targets"][0]["inputs"]["random"] = {"magnitude": [0.5, 1.0], "seed": 1}
    return {
        "small": small,
        "listed": listed,
        "listed-random": listed_random,
        "disc": disc,
        "random": random,
        "explicit": explicit,
        "se2": se2,
        "imm": imm,
    }


def schema_cases() -> Iterator[Case]:
    """Bad values of every key, missing required keys, unknown and misspelt keys."""
    for doc in base_documents().values():
        for path, k, f in schema_keys(Scenario, doc):
            where = key_path(path)
            parent = _get(doc, path[:-1])
            if path[-1] not in parent and any(c in parent for c in k.conflicts):
                continue  # the key cannot be added beside what this document gives
            old = parent.get(path[-1])
            for label, value, suffix in value_mutations(k):
                value = _fit(value, old, suffix)
                if accepts(k, value):
                    continue  # the schema declares it valid
                yield Case(f"{where}={label}", where, _encode(_with(doc, path, value)))
            if (k.required or _no_default(f)) and path[-1] in _get(doc, path[:-1]):
                yield Case(f"{where}=missing", where, _encode(_without(doc, path)))
        for table in tables(doc):
            where = key_path((*table, "bogus_key"))
            yield Case(f"{where}=unknown", where, _encode(_with(doc, (*table, "bogus_key"), 1)))
            for name in list(_get(doc, table)):
                wrong = misspell(str(name))
                moved = _without(doc, (*table, name))
                _get(moved, table)[wrong] = copy.deepcopy(_get(doc, table)[name])
                bad = key_path((*table, wrong))
                yield Case(f"{key_path((*table, name))}=misspelt", bad, _encode(moved))


def valid_extremes() -> Iterator[tuple[str, dict[str, Any]]]:
    """``(id, document)`` with a value the schema declares valid but extreme (zero, a
    negative, 1e308, a whole 1e18), in each base document: the loader must take it or
    refuse it cleanly."""
    for base_name, doc in base_documents().items():
        for path, k, _ in schema_keys(Scenario, doc):
            parent = _get(doc, path[:-1])
            if path[-1] not in parent and any(c in parent for c in k.conflicts):
                continue
            old = parent.get(path[-1])
            tries = [
                *value_mutations(k),
                ("huge-int", 10**18, ""),
                ("entry-huge-int", [10**18], "[0]"),
            ]
            for label, value, suffix in tries:
                value = _fit(value, old, suffix)
                if accepts(k, value) and value != old:
                    yield f"{base_name}:{key_path(path)}={label}", _with(doc, path, value)


def _no_default(f: Any) -> bool:
    return f.default is MISSING and f.default_factory is MISSING


def option_cases() -> Iterator[Case]:
    """Bad values of every configurable planner option, and an unknown option."""
    small = builtin_scenario("small").to_dict()
    for method, spec in PLANNERS.items():
        base = copy.deepcopy(small)
        base["policies"] = [{"name": "p", "method": method, "filter": "uif"}]
        options: Path_ = ("policies", 0, "options")
        yield Case(
            f"options:{method}.bogus",
            "policies[0].options.bogus",
            _encode(_with(base, options, {"bogus": 1})),
        )
        for opt in spec.configurable_options:
            k = Key(
                opt.kind if opt.kind != "callable" else "str",
                "",
                low=opt.low,
                low_open=opt.low_open,
                high=opt.high,
                high_open=opt.high_open,
            )
            for label, value, _ in value_mutations(k):
                if isinstance(value, list):
                    continue  # options are scalars
                if _option_accepts(opt, k, value):
                    continue
                where = f"policies[0].options.{opt.name}"
                yield Case(
                    f"options:{method}.{opt.name}={label}",
                    where,
                    _encode(_with(base, options, {opt.name: value})),
                )


def _option_accepts(opt: Any, k: Key, value: Any) -> bool:
    """Whether a planner option declares ``value`` valid: its range, ``+inf`` where allowed,
    and (as the planners take them) whole floats for integers, integers for floats."""
    if isinstance(value, bool) or opt.kind == "bool":
        return accepts(k, value)
    if opt.allow_inf and value == math.inf:
        return True
    if opt.kind == "int" and isinstance(value, float) and value.is_integer():
        return accepts(k, int(value))
    if opt.kind == "float" and isinstance(value, int):
        return accepts(k, float(value))
    return accepts(k, value)


def explicit_cases() -> Iterator[Case]:
    """Empty lists, impossible geometry, absurd sizes, bad names and file-level errors."""
    from infoacq.sim.config.loading import _first_target_apart

    small = _first_target_apart(builtin_scenario("small").to_dict())

    def doc_case(id: str, names: str, path: Path_, value: Any) -> Case:
        return Case(id, names, _encode(_with(small, path, value)))

    yield doc_case("empty:policies", "policies", ("policies",), [])
    yield doc_case("empty:robot.start", "robot.start", ("robot", "start"), [])
    yield doc_case(
        "geometry:start-annulus-inside-cloud",
        "robot.start",
        ("clouds",),
        [{"shape": "rectangle", "lower": [-50.0, -50.0], "upper": [50.0, 50.0]}],
    )
    yield doc_case(
        "geometry:rectangle-upper-below-lower",
        "clouds[0].upper",
        ("clouds", 0, "upper"),
        [0.0, -30.0],
    )
    yield doc_case(
        "geometry:annulus-max-below-min",
        "robot.start.max_distance",
        ("robot", "start", "max_distance"),
        2.0,
    )
    yield doc_case("geometry:cloud-rectangle-and-disc", "clouds[0]", ("clouds", 0, "radius"), 1.0)
    yield doc_case(
        "geometry:cloud-missing-upper",
        "clouds[0].upper",
        ("clouds", 0),
        {"shape": "rectangle", "lower": [0.0, 0.0]},
    )
    yield doc_case("name:slash", "policies[0].name", ("policies", 0, "name"), "rvi/kalman")
    yield doc_case("name:duplicate", "policies[1].name", ("policies", 1, "name"), "greedy")
    yield doc_case("size:runs-1e9", "study.runs", ("study", "runs"), 10**9)
    yield doc_case("size:q-1e308", "target.q", ("target", "q"), 1e308)
    yield doc_case("size:tau-1e200", "target.tau", ("target", "tau"), 1e200)
    yield doc_case("size:speed-1e308", "robot.speeds", ("robot", "speeds"), [0.0, 1e308])
    yield doc_case(
        "size:max_distance-1e308",
        "robot.start.max_distance",
        ("robot", "start", "max_distance"),
        1e308,
    )
    yield doc_case(
        "size:cloud-corner-1e308", "clouds[0].upper", ("clouds", 0, "upper"), [40.0, 1e308]
    )
    yield doc_case("size:inputs.steps-repeated", "inputs.steps", ("inputs", "steps"), [3, 3])
    imm = {"transition": [[0.9, 0.1], [0.2, 0.8]]}
    yield doc_case("filters:unknown-name", "filters.imx", ("filters",), {"imx": {}})
    yield doc_case("filters:key-of-uif", "filters.uif.transition", ("filters",), {"uif": imm})
    yield doc_case(
        "filters:imm-rows-sum",
        "filters.imm.transition",
        ("filters",),
        {"imm": {"transition": [[0.9, 0.2], [0.1, 0.9]]}},
    )
    both = copy.deepcopy(small)
    both["filters"], both["imm"] = {"imm": imm}, imm
    yield Case("filters:imm-and-filters.imm", "imm", _encode(both))
    yield doc_case(
        "cost:state+input-with-kalman",
        "policies[2].cost",
        ("policies", 2, "cost"),
        "state+input",
    )
    text = dump_toml(small)
    yield Case("file:latin-1", "FILE", b"# caf\xe9\n" + text.encode())
    yield Case("file:utf-16", "FILE", text.encode("utf-16"))
    yield Case("file:bad-toml", "FILE", text.encode() + b"\n[target\n")
    yield Case("file:empty", "target", b"")
    yield Case("file:directory", "FILE", special="directory")
    yield Case("file:missing", "FILE", special="missing")


def _unique(cases: Iterator[Case]) -> list[Case]:
    seen: dict[str, Case] = {}
    for case in cases:
        seen.setdefault(case.id, case)
    return list(seen.values())


CASES: list[Case] = _unique(iter([*schema_cases(), *option_cases(), *explicit_cases()]))

#: Bad inputs tried per entry point (the module docstring quotes them).
CASE_COUNTS: dict[str, int] = {entry: len(CASES) for entry in ENTRY_POINTS}


def _scenario_path(case: Case, where: Path) -> Path:
    path = where / "bad.toml"
    if case.special == "directory":
        path.mkdir()
    elif case.special != "missing":
        assert case.content is not None
        path.write_bytes(case.content)
    return path


def _argv(entry: str, path: Path, out: Path) -> list[str]:
    return ["run", str(path), "--out", str(out)] if entry == "run" else [entry, str(path)]


def _check_error(status: int, stdout: str, stderr: str, case: Case, path: Path, out: Path) -> None:
    names = str(path) if case.names == "FILE" else case.names
    assert status == 2, f"exit {status}; stderr: {stderr!r}"
    assert "Traceback" not in stdout + stderr
    lines = stderr.splitlines()
    assert len(lines) == 1, f"expected one line on stderr, got {stderr!r}"
    assert lines[0].startswith("infoacq: error: "), lines[0]
    assert names in lines[0], f"{names!r} not named in {lines[0]!r}"
    assert not out.exists() or not any(out.iterdir()), f"{out} was written"


def test_case_counts_match_docstring() -> None:
    text = ", ".join(f"{entry}: {n}" for entry, n in CASE_COUNTS.items())
    assert text in " ".join((__doc__ or "").split()), f"update the module docstring: {text}"
    assert all(n > 0 for n in CASE_COUNTS.values())


def test_every_key_of_the_schema_is_covered() -> None:
    """Each key of the scenario's schema has at least one case naming it."""
    named = {case.names for case in CASES}
    for doc in base_documents().values():
        for path, _, _ in schema_keys(Scenario, doc):
            where = key_path(path)
            assert any(
                n == where or n.startswith(where + ".") or n.startswith(where + "[") for n in named
            ), where


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_input_is_one_clean_error(
    case: Case, tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    path = _scenario_path(case, tmp_path)
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    monkeypatch.chdir(cwd)
    with pytest.raises(ConfigError):  # refused on load, so no study can start below
        resolve_scenario(path)
    for entry in ENTRY_POINTS:
        out = tmp_path / f"out-{entry}"
        status = main(_argv(entry, path, out))
        captured = capsys.readouterr()
        _check_error(status, captured.out, captured.err, case, path, out)
        assert not any(cwd.iterdir()), f"{entry} wrote into the working directory"


@pytest.mark.parametrize(
    "doc", [pytest.param(doc, id=case_id) for case_id, doc in valid_extremes()]
)
@pytest.mark.slow
def test_valid_extremes_load_or_refuse_in_one_line(doc: dict[str, Any]) -> None:
    """Values inside the declared ranges but at their extremes never raise anything but a
    one-line :class:`ConfigError` (e.g. a number too large to compute with)."""
    try:
        scenario_from_dict(tomllib.loads(dump_toml(doc)))
    except ConfigError as exc:
        assert len(str(exc).splitlines()) == 1, str(exc)


#: A few cases run end to end in a real process.
SUBPROCESS_CASES = ("file:latin-1", "file:directory", "geometry:start-annulus-inside-cloud")


@pytest.mark.slow
@pytest.mark.parametrize("case_id", SUBPROCESS_CASES)
@pytest.mark.parametrize("entry", ENTRY_POINTS)
def test_bad_input_end_to_end(entry: str, case_id: str, tmp_path: Path) -> None:
    case = next(c for c in CASES if c.id == case_id)
    path = _scenario_path(case, tmp_path)
    out = tmp_path / "out"
    done = subprocess.run(
        [sys.executable, "-m", "infoacq", *_argv(entry, path, out)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=120,
        check=False,
    )
    _check_error(done.returncode, done.stdout, done.stderr, case, path, out)
