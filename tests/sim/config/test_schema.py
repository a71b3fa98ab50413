# ruff: noqa: RUF009  (key() returns a dataclasses.field)
"""The schema engine (parse, to_plain, iter_keys) and the scenario rules read from registries."""

from __future__ import annotations

import copy
import dataclasses
import math
import tomllib
import warnings
from dataclasses import dataclass
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from infoacq.errors import ConfigError
from infoacq.estimation.registry import FILTERS
from infoacq.models.bearing_sensor import BearingSensor
from infoacq.models.range_bearing_sensor import RangeBearingSensor
from infoacq.models.range_only_sensor import RangeOnlySensor
from infoacq.models.range_sensor import RangeSensor
from infoacq.models.registry import REGIONS, ROBOTS, SENSORS, model_type
from infoacq.models.robot import SpeedHeadingRobot
from infoacq.models.se2_robot import SE2Robot
from infoacq.planning.registry import PLANNERS
from infoacq.sim.config import scenario_keys_markdown
from infoacq.sim.config.schema import Key, iter_keys, key, parse, to_plain
from infoacq.sim.scenario import (
    Scenario,
    SensorConfig,
    builtin_scenario,
    scenario_from_dict,
)
from infoacq.sim.world import regions, robot_model, sensor_model
from tests.helpers import REPO_ROOT

ROOT = REPO_ROOT
MINIMAL: dict[str, Any] = {"target": {"y0": [0.0, 0.0, 1.0, 0.0]}}


# --------------------------------------------------------------------------------------------
# The engine on a small declared section
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class Inner:
    level: int = key(2, kind="int", low=0, high=9, doc="a level")


@dataclass(frozen=True, kw_only=True)
class Section:
    speed: float = key(1.0, kind="float", low=0.0, low_open=True, hint="m/s", doc="a speed")
    mode: str = key("fast", kind="str", choices=("fast", "slow"), doc="a mode")
    flag: bool = key(True, kind="bool", doc="a flag")
    size: int = key(kind="int", low=1, doc="a size", aliases=("count",))
    point: tuple[float, ...] = key((0.0, 0.0), kind="floats", length=2, doc="a point")
    inner: Inner = key(factory=Inner, kind="table", section=Inner, doc="inner")
    later: str = key("x", kind="str", omit_default=True, doc="added later")


def _parse(data: dict[str, Any]) -> Section:
    result: Section = parse(Section, data, "sec")
    return result


def test_parse_fills_defaults_and_converts() -> None:
    s = _parse({"size": 3, "speed": 2})
    assert s == Section(size=3, speed=2.0)
    assert isinstance(s.speed, float) and s.point == (0.0, 0.0) and s.inner == Inner()


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"size": 1, "sped": 1.0}, r"^sec\.sped: unknown key \(did you mean speed\?\)$"),
        ({"size": 1, "zzz": 1}, r"^sec\.zzz: unknown key; allowed keys are speed, mode, flag"),
        ({}, r"^sec\.size: required key is missing; add it$"),
        ({"size": 1.0}, r"^sec\.size: must be an integer; got a number 1\.0$"),
        ({"size": True}, r"^sec\.size: must be an integer; got a boolean True$"),
        ({"size": 0}, r"^sec\.size: must be >= 1; got 0$"),
        ({"size": 1, "speed": "1"}, r"^sec\.speed: must be a number; got a string '1'$"),
        ({"size": 1, "speed": 0.0}, r"^sec\.speed: must be finite and > 0; got 0\.0 \(m/s\)$"),
        ({"size": 1, "speed": math.nan}, r"^sec\.speed: must be finite and > 0"),
        ({"size": 1, "mode": "slo"}, r"^sec\.mode: must be one of 'fast', 'slow'; got 'slo' \("),
        ({"size": 1, "flag": 1}, r"^sec\.flag: must be a boolean \(true or false\); got 1$"),
        ({"size": 1, "point": [1.0]}, r"^sec\.point: must have 2 entries; got 1$"),
        ({"size": 1, "point": [1.0, "a"]}, r"^sec\.point\[1\]: must be a number"),
        ({"size": 1, "inner": 3}, r"^sec\.inner: must be a table; got an integer$"),
        ({"size": 1, "inner": {"level": 10}}, r"^sec\.inner\.level: must be <= 9; got 10$"),
        ({"size": 1, "count": 2}, r"^sec\.count: give size or its old name count, not both$"),
    ],
)
def test_parse_errors_are_one_line_and_start_with_the_key_path(
    data: dict[str, Any], message: str
) -> None:
    data = dict(data)
    with pytest.raises(ConfigError, match=message) as info, warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        _parse(data)
    assert "\n" not in str(info.value)


def test_did_you_mean_for_choices() -> None:
    with pytest.raises(ConfigError, match=r"\(did you mean 'slow'\?\)$"):
        _parse({"size": 1, "mode": "slo"})


def test_alias_is_accepted_with_a_deprecation_warning() -> None:
    with pytest.warns(DeprecationWarning, match=r"^sec\.count: the key is deprecated; call it"):
        s = _parse({"count": 4})
    assert s.size == 4
    assert "count" not in to_plain(s) and to_plain(s)["size"] == 4


def test_to_plain_round_trip_and_omit_default() -> None:
    s = _parse({"size": 2, "point": [1, 2], "inner": {"level": 5}})
    plain = to_plain(s)
    assert "later" not in plain  # omitted while it has its default
    assert plain["point"] == [1.0, 2.0] and plain["inner"] == {"level": 5}
    assert _parse(plain) == s
    assert to_plain(dataclasses.replace(s, later="y"))["later"] == "y"


def test_iter_keys_lists_nested_keys_with_defaults() -> None:
    infos = {i.path: i for i in iter_keys(Section)}
    assert list(infos) == [
        "speed",
        "mode",
        "flag",
        "size",
        "point",
        "inner",
        "inner.level",
        "later",
    ]
    assert infos["size"].default == "required" and "formerly count" in infos["size"].doc
    assert infos["speed"].kind == "number, > 0" and infos["mode"].default == '"fast"'


@dataclass(frozen=True, kw_only=True)
class Slack:
    finite: float = key(0.1, kind="float", low=0.0, doc="finite only")
    slack: float = key(0.1, kind="float", low=0.0, allow_inf=True, doc="inf allowed")


def test_allow_inf_takes_infinity_but_not_nan_or_out_of_range() -> None:
    assert parse(Slack, {"slack": math.inf}, "s").slack == math.inf
    with pytest.raises(ConfigError, match=r"^s\.finite: must be finite and >= 0; got inf"):
        parse(Slack, {"finite": math.inf}, "s")
    for bad in (math.nan, -math.inf, -1.0):
        with pytest.raises(ConfigError, match=r"^s\.slack: must be >= 0 \(inf allowed\)"):
            parse(Slack, {"slack": bad}, "s")


def test_policy_epsilon_and_delta_take_inf_and_round_trip() -> None:
    """RVI's ε and δ may be ∞ (its options declare it); a scenario says so and writes it."""
    doc = copy.deepcopy(MINIMAL)
    doc["planner"] = {"delta": math.inf}
    doc["policies"] = [{"name": "spatial", "method": "rvi", "epsilon": math.inf}]
    s = scenario_from_dict(doc)
    assert s.policy("spatial").epsilon == math.inf and s.policy("spatial").delta == math.inf
    assert scenario_from_dict(tomllib.loads(s.to_toml())) == s


def test_unknown_kind_is_refused() -> None:
    with pytest.raises(ValueError, match=r"Key\.kind"):
        Key("complex", "nope")


# --------------------------------------------------------------------------------------------
# The scenario schema
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["paper", "small"])
def test_scenario_round_trip(name: str) -> None:
    s = builtin_scenario(name)
    assert scenario_from_dict(s.to_dict()) == s
    assert scenario_from_dict(tomllib.loads(s.to_toml())) == s


def test_docs_key_list_is_in_step_with_the_schema() -> None:
    text = (ROOT / "docs" / "reference" / "scenario-keys.md").read_text(encoding="utf-8")
    assert text == scenario_keys_markdown(), (
        "docs/reference/scenario-keys.md is out of date; regenerate it with"
        " infoacq.sim.config.scenario_keys_markdown()"
    )


def test_every_declared_key_is_accepted_by_the_loader() -> None:
    """Each key of the key list is a key the loader reads (a misspelt one would be refused)."""
    paths = {i.path for i in iter_keys(Scenario)}
    d = builtin_scenario("small").to_dict()
    for p in ("target.noise_seed", "sensor.type", "robot.type", "policies[].options"):
        assert p in paths
    d["sensor"]["type"] = "range"
    d["robot"]["type"] = "speed_heading"
    assert scenario_from_dict(d) == builtin_scenario("small")


def test_sensor_defaults_are_the_models() -> None:
    model = RangeSensor()
    config = SensorConfig()
    for name in ("r0", "r_slope", "cloud_factor", "max_range", "out_of_range_variance"):
        assert getattr(config, name) == getattr(model, name)
    assert config.observation == tuple(map(tuple, model.observation.tolist()))
    s = scenario_from_dict(MINIMAL)
    robot = SpeedHeadingRobot()
    assert s.robots[0].speeds == robot.speeds
    assert [math.radians(h) for h in s.robots[0].headings] == pytest.approx(list(robot.headings))
    assert robot_model(s).controls.tolist() == robot.controls.tolist()


def test_out_of_range_variance_rule_is_the_models() -> None:
    """The rule depends on clouds exactly as the model's: 5 is enough without clouds."""
    d = copy.deepcopy(MINIMAL)
    d["sensor"] = {"r0": 1.0, "r_slope": 0.1, "cloud_factor": 2.0, "out_of_range_variance": 5.0}
    # Largest in-range variance 1 + 0.1 * 20 = 3 without clouds: accepted, as by RangeSensor.
    s = scenario_from_dict(d)
    assert sensor_model(s).out_of_range_variance == 5.0
    RangeSensor(r0=1.0, r_slope=0.1, cloud_factor=2.0, out_of_range_variance=5.0)
    # With a cloud it is 2 * 3 = 6 > 5: refused by both, with the key path first.
    d["clouds"] = [{"center": [50.0, 50.0], "radius": 1.0}]
    with pytest.raises(ConfigError, match=r"^sensor\.out_of_range_variance: must be at least"):
        scenario_from_dict(d)


def test_model_type_registries_select_the_models() -> None:
    assert {
        "range": RangeSensor,
        "range_only": RangeOnlySensor,
        "bearing": BearingSensor,
        "range_bearing": RangeBearingSensor,
    } == SENSORS
    assert {"speed_heading": SpeedHeadingRobot, "se2": SE2Robot} == ROBOTS
    assert set(REGIONS) == {"rectangle", "disc"}
    s = builtin_scenario("paper")
    assert type(sensor_model(s)) is SENSORS[s.sensor.type]
    assert type(robot_model(s)) is ROBOTS[s.robots[0].type]
    assert [type(r) for r in regions(s).members] == [REGIONS[c.shape or ""] for c in s.clouds]
    with pytest.raises(ValueError, match="unknown sensor type 'sonar'; choose one of range"):
        model_type(SENSORS, "sonar", "sensor")
    d = builtin_scenario("small").to_dict()
    d["sensor"]["type"] = "sonar"
    with pytest.raises(
        ConfigError, match=r"^sensor\.type: must be one of 'range', 'range_only', .*; got 'sonar'"
    ):
        scenario_from_dict(d)


def test_methods_and_filters_come_from_the_registries(monkeypatch: pytest.MonkeyPatch) -> None:
    d = builtin_scenario("small").to_dict()
    d["policies"] = [{"name": "p", "method": "rvi", "filter": "other"}]
    with pytest.raises(ConfigError, match=r"^policies\[0\]\.filter: must be one of 'uif'"):
        scenario_from_dict(d)
    # A filter added to the registry is accepted; without estimates_input it cannot take
    # the state+input cost.
    monkeypatch.setitem(FILTERS, "other", FILTERS["kalman"])
    assert scenario_from_dict(d).policy("p").filter == "other"
    d["policies"][0]["cost"] = "state+input"
    with pytest.raises(ConfigError, match=r"^policies\[0\]\.cost: 'state\+input' needs the"):
        scenario_from_dict(d)
    monkeypatch.setitem(PLANNERS, "other", PLANNERS["greedy"])
    d["policies"] = [{"name": "p", "method": "other"}]
    assert scenario_from_dict(d).policy("p").method == "other"


@pytest.mark.parametrize(
    ("method", "options", "message"),
    [
        ("rvi", {"tol": -1.0}, r"^policies\[0\]\.options\.tol: must be >= 0; got -1\.0"),
        ("rvi", {"merge": 1}, r"^policies\[0\]\.options\.merge: must be a boolean"),
        ("rvi", {"on_prune": "print"}, r"^policies\[0\]\.options\.on_prune: planner 'rvi' does"),
        ("exhaustive", {"node_budget": 0}, r"^policies\[0\]\.options\.node_budget: must be >= 1"),
        ("exhaustive", {"node_budget": 1.5}, r"^policies\[0\]\.options\.node_budget: must be an"),
        ("anytime", {"shrink": 1.0}, r"^policies\[0\]\.options\.shrink: must be > 0 and < 1"),
        ("anytime", {"epsilon": 1.0, "initial_epsilon": 2.0},
         r"^policies\[0\]\.options\.epsilon: give initial_epsilon or its old name epsilon"),
        ("greedy", {"merge": True}, r"^policies\[0\]\.options\.merge: .* its options are none"),
    ],
)  # fmt: skip
def test_policy_options_are_checked_at_load(
    method: str, options: dict[str, Any], message: str
) -> None:
    d = copy.deepcopy(MINIMAL)
    d["policies"] = [{"name": "p", "method": method, "options": options}]
    with pytest.raises(ConfigError, match=message), warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        scenario_from_dict(d)


def test_policy_options_are_stored_checked_and_canonical() -> None:
    d = copy.deepcopy(MINIMAL)
    d["policies"] = [
        {"name": "a", "method": "anytime", "options": {"delta": 3, "levels": 2}},
        {"name": "b", "method": "exhaustive", "options": {"node_budget": 100_000}},
    ]
    with pytest.warns(DeprecationWarning, match=r"'delta' of planner 'anytime' is deprecated"):
        s = scenario_from_dict(d)
    assert s.policy("a").plan_options() == {"initial_delta": 3.0, "levels": 2}
    assert isinstance(dict(s.policy("a").options)["initial_delta"], float)
    assert s.policy("b").plan_options() == {"node_budget": 100_000}
    assert scenario_from_dict(s.to_dict()) == s


def test_anytime_policy_epsilon_points_to_its_option() -> None:
    d = copy.deepcopy(MINIMAL)
    d["policies"] = [{"name": "a", "method": "anytime", "epsilon": 1.0}]
    with pytest.raises(
        ConfigError, match=r"^policies\[0\]\.epsilon: .* options table as initial_epsilon\)"
    ):
        scenario_from_dict(d)


# --------------------------------------------------------------------------------------------
# Generated documents: the loader returns a Scenario or raises ConfigError, nothing else
# --------------------------------------------------------------------------------------------

_SCALARS = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-3, 10**7),
    st.integers(-(2**63), 2**63 - 1),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([1e308, -1e308, 1e200, 1e-320, 5e-324, 10**9, 2**62]),
    st.text(max_size=8),
    st.sampled_from(["rvi", "uif", "kalman", "disc", "sampled", "truth", "measure", "state"]),
)
_VALUES = st.recursive(
    _SCALARS,
    lambda inner: st.one_of(
        st.lists(inner, max_size=5), st.dictionaries(st.text(max_size=6), inner, max_size=4)
    ),
    max_leaves=12,
)


def _key_paths() -> list[str]:
    return [i.path for i in iter_keys(Scenario)]


@st.composite
def _documents(draw: st.DrawFn) -> dict[str, Any]:
    """A valid document with a few keys replaced, added or removed at random."""
    d = builtin_scenario("small").to_dict()
    d["policies"].append(
        {"name": "any", "method": "anytime", "options": {"levels": 2, "node_budget": 1000}}
    )
    for _ in range(draw(st.integers(0, 3))):
        parts = draw(st.sampled_from(_key_paths())).replace("[]", ".0").split(".")
        node: Any = d
        for part in parts[:-1]:
            if isinstance(node, list):
                node = node[int(part)] if node and part.isdigit() else None
            elif isinstance(node, dict):
                node = node.setdefault(part, {}) if part not in node else node[part]
            if node is None:
                break
        else:
            if isinstance(node, list) and node:
                node = node[0]
            if isinstance(node, dict):
                action = draw(st.sampled_from(["set", "delete", "misspell"]))
                last = parts[-1]
                if action == "delete":
                    node.pop(last, None)
                elif action == "misspell":
                    node[last + draw(st.text(min_size=1, max_size=2))] = draw(_VALUES)
                else:
                    node[last] = draw(_VALUES)
    return d


def _top_keys() -> list[str]:
    return [i.path for i in iter_keys(Scenario) if "." not in i.path and "[" not in i.path]


#: Whole documents of random tables under the top-level keys (and misspelt ones).
_RANDOM_DOCUMENTS = st.dictionaries(
    st.one_of(st.sampled_from(_top_keys()), st.text(max_size=8)), _VALUES, max_size=6
)


@pytest.mark.slow
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(doc=st.one_of(_documents(), _RANDOM_DOCUMENTS))
def test_loader_returns_a_scenario_or_raises_config_error(doc: dict[str, Any]) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        try:
            s = scenario_from_dict(doc)
        except ConfigError as exc:
            assert "\n" not in str(exc)
            return
    assert isinstance(s, Scenario)
    assert scenario_from_dict(s.to_dict()) == s
