"""The ``[filters.NAME]`` tables: a filter's parameters, declared on its own class.

References: the IMM filter's declared defaults (``DEFAULT_TRANSITION``,
``DEFAULT_MANOEUVRE_VARIANCE``), the former ``[imm]`` table (the same file written the old
way), and a filter registered here whose one parameter is declared with ``config_key``.
"""

from __future__ import annotations

import pickle
import tomllib
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import pytest

from infoacq.errors import ConfigError
from infoacq.estimation import FilterBase, KalmanFilter
from infoacq.estimation.imm import DEFAULT_MANOEUVRE_VARIANCE, DEFAULT_TRANSITION
from infoacq.estimation.kalman import KalmanMap
from infoacq.estimation.registry import FILTERS, FilterSpec, register_filter
from infoacq.models import config_key
from infoacq.sim.config import (
    builtin_scenario,
    dump_toml,
    listed_config,
    load_scenario,
    scenario_from_dict,
    with_overrides,
)
from infoacq.sim.config.filters import filter_section
from infoacq.sim.store import RUNS_DIR, SCENARIO_FILE, check_or_write_config
from infoacq.sim.world import target_model

IMM = {"transition": [[0.8, 0.2], [0.4, 0.6]], "manoeuvre_variance": 2.5}
POLICIES = [{"name": "p", "method": "greedy", "filter": "uif", "predictor": "imm"}]


def _text(tables: str) -> str:
    """The built-in small scenario's TOML with an IMM predictor and ``tables`` appended."""
    small = with_overrides(builtin_scenario("small"), policies=POLICIES)
    return small.to_toml() + "\n" + tables


def _load(tmp_path: Path, text: str) -> Any:
    path = tmp_path / "s.toml"
    path.write_text(text, encoding="utf-8")
    return load_scenario(path)


NEW_FORM = """
[filters.imm]
transition = [[0.8, 0.2], [0.4, 0.6]]
manoeuvre_variance = 2.5
"""

OLD_FORM = NEW_FORM.replace("[filters.imm]", "[imm]")


def test_a_filters_table_sets_the_filters_parameters(tmp_path: Path) -> None:
    scenario = _load(tmp_path, _text(NEW_FORM))
    assert scenario.filter_parameters("imm") == {
        "transition": ((0.8, 0.2), (0.4, 0.6)),
        "manoeuvre_variance": 2.5,
    }
    assert scenario.filter_parameters("uif") == {} and scenario.filter_parameters("kalman") == {}
    written = scenario.to_dict()
    assert written["filters"] == {"imm": IMM}
    assert "imm" not in written
    assert scenario_from_dict(written) == scenario
    assert "\n[filters.imm]\ntransition = [[0.8, 0.2], [0.4, 0.6]]\n" in scenario.to_toml()
    assert scenario_from_dict(tomllib.loads(scenario.to_toml())) == scenario
    assert pickle.loads(pickle.dumps(scenario)) == scenario


def test_left_out_keys_and_tables_take_the_filters_declared_defaults(tmp_path: Path) -> None:
    default = {"transition": DEFAULT_TRANSITION, "manoeuvre_variance": DEFAULT_MANOEUVRE_VARIANCE}
    plain = _load(tmp_path, _text(""))
    assert plain.filter_parameters("imm") == default
    assert "filters" not in plain.to_dict()
    # a table of defaults says nothing: the same scenario, written without it
    explicit = _load(tmp_path, _text("[filters.imm]\nmanoeuvre_variance = 1.0\n[filters.uif]\n"))
    assert explicit == plain and "filters" not in explicit.to_dict()
    half = _load(tmp_path, _text("[filters.imm]\nmanoeuvre_variance = 3.0\n"))
    assert half.filter_parameters("imm") == {**default, "manoeuvre_variance": 3.0}


def test_the_old_imm_table_means_the_filters_imm_table(tmp_path: Path) -> None:
    new = _load(tmp_path, _text(NEW_FORM))
    with pytest.warns(DeprecationWarning, match=r"^imm: the table is deprecated; call it"):
        old = _load(tmp_path, _text(OLD_FORM))
    assert old == new
    assert old.to_dict() == new.to_dict()  # written in the new form


def test_giving_imm_and_filters_imm_is_one_error(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"^imm: give \[filters\.imm\] or its old name") as info:
        _load(tmp_path, _text(NEW_FORM + OLD_FORM))
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    ("tables", "pattern"),
    [
        (
            "[filters.imx]\n",
            r"^filters\.imx: unknown filter 'imx'; choose one of uif, kalman, imm \(did you mean"
            r" 'imm'\?\)$",
        ),
        ("[filters.imm]\nfoo = 1\n", r"^filters\.imm\.foo: unknown key; allowed keys are"),
        ("[filters.imm]\nmanoeuvre_varience = 1\n", r"^filters\.imm\.manoeuvre_varience: unknown"),
        ("[filters.uif]\nfoo = 1\n", r"^filters\.uif\.foo: unknown key; this table takes no keys$"),
        (
            "[filters.imm]\ntransition = [[0.9, 0.2], [0.1, 0.9]]\n",
            r"^filters\.imm\.transition: row 0 sums to 1\.1; each row",
        ),
        ("[filters.imm]\ntransition = [[0.9, 0.1]]\n", r"^filters\.imm\.transition: must be a 2x2"),
        ("[filters.imm]\ntransition = 1\n", r"^filters\.imm\.transition: "),
        ("[filters.imm]\nmanoeuvre_variance = -1\n", r"^filters\.imm\.manoeuvre_variance: must be"),
        ("[filters]\nimm = 3\n", r"^filters\.imm: must be a table"),
    ],
)
def test_bad_filter_tables_are_refused_in_one_line(
    tmp_path: Path, tables: str, pattern: str
) -> None:
    with pytest.raises(ConfigError, match=pattern) as info:
        _load(tmp_path, _text(tables))
    assert "\n" not in str(info.value)


def test_filters_must_be_a_table_of_tables() -> None:
    data = with_overrides(builtin_scenario("small"), policies=POLICIES).to_dict()
    with pytest.raises(ConfigError, match=r"^filters: must be a table of tables"):
        scenario_from_dict({**data, "filters": 3})


def test_wrong_values_under_the_old_name_name_the_new_path(tmp_path: Path) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        with pytest.raises(ConfigError, match=r"^filters\.imm\.manoeuvre_variance: "):
            _load(tmp_path, _text("[imm]\nmanoeuvre_variance = -1\n"))


def test_a_saved_study_with_an_imm_table_resumes(tmp_path: Path) -> None:
    """A study folder whose ``scenario.toml`` an earlier release wrote with ``[imm]``
    guards its runs against the same scenario loaded today (``[filters.imm]``), and refuses
    another one."""
    scenario = _load(tmp_path, _text(NEW_FORM))
    current = scenario.to_dict()
    saved = {
        ("imm" if k == "filters" else k): (v["imm"] if k == "filters" else v)
        for k, v in current.items()
    }
    assert list(saved).index("imm") == list(current).index("filters")
    assert listed_config(saved) == current
    folder = tmp_path / "study"
    (folder / RUNS_DIR).mkdir(parents=True)
    (folder / SCENARIO_FILE).write_text(dump_toml(saved), encoding="utf-8")
    (folder / RUNS_DIR / "run_00000.npz").write_bytes(b"finished")
    check_or_write_config(folder, dump_toml(current), current)  # accepted: the same study
    current["filters"]["imm"]["manoeuvre_variance"] = 3.0
    with pytest.raises(ConfigError, match=r"\(filters\.imm\.manoeuvre_variance: saved 2\.5"):
        check_or_write_config(folder, dump_toml(current), current)


def test_overrides_name_the_filters_tables() -> None:
    small = with_overrides(builtin_scenario("small"), policies=POLICIES)
    a = with_overrides(small, **{"filters.imm.manoeuvre_variance": 2.0})
    assert a.filter_parameters("imm")["manoeuvre_variance"] == 2.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        b = with_overrides(small, imm={"manoeuvre_variance": 2.0})
    assert a == b


# --------------------------------------------------------------------------------------------
# A filter registered from outside: its declared key is its table's
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _ScaledMap(KalmanMap):
    scale: float = 1.0


@dataclass(frozen=True)
class ScaledKalmanFilter(KalmanFilter):
    """A Kalman filter with one declared (unused) parameter."""

    scale: float = config_key(1.0, kind="float", low=0.0, low_open=True, doc="a scale")
    map_type: ClassVar[Any] = _ScaledMap


@pytest.fixture
def scaled() -> Any:
    saved = dict(FILTERS)
    register_filter(FilterSpec("scaled", ScaledKalmanFilter, "a Kalman filter with a scale"))
    yield
    FILTERS.clear()
    FILTERS.update(saved)


def test_a_registered_filters_declared_key_is_a_key_of_its_table(scaled: Any) -> None:
    small = with_overrides(
        builtin_scenario("small"), policies=[{"name": "p", "method": "greedy", "filter": "scaled"}]
    )
    assert small.filter_parameters("scaled") == {"scale": 1.0}
    s = with_overrides(small, **{"filters.scaled.scale": 2.0})
    assert s.filter_parameters("scaled") == {"scale": 2.0}
    assert s.to_dict()["filters"] == {"scaled": {"scale": 2.0}}
    assert scenario_from_dict(s.to_dict()) == s
    assert (
        FILTERS["scaled"].make_filter(target_model(s), **s.filter_parameters("scaled")).scale == 2.0
    )
    with pytest.raises(ConfigError, match=r"^filters\.scaled\.scale: must be finite and > 0"):
        with_overrides(small, **{"filters.scaled.scale": 0.0})
    assert [f.name for f in filter_section("scaled").__dataclass_fields__.values()] == ["scale"]
    assert issubclass(ScaledKalmanFilter, FilterBase)
