"""Fuzzing the loader on the sections added after the first release: ``[[targets]]``,
``[[robots]]``, ``[map]``, ``[[obstacles]]`` and the typed ``[robot]`` and ``[sensor]``.

Hypothesis replaces one section of a valid scenario by tables whose keys are the section's
declared keys (read from the schema, :func:`~infoacq.sim.config.schema.iter_keys`), a few
unknown ones and whose values are any TOML value (numbers of every size and sign, NaN and
infinities, strings, booleans, arrays, nested tables). Loading must either give a scenario
or refuse with one :class:`~infoacq.errors.InfoacqError` of one line; any other exception,
or a message of several lines, fails.
"""

from __future__ import annotations

import copy
import math
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from infoacq.errors import InfoacqError
from infoacq.sim.config import Scenario, scenario_from_dict
from infoacq.sim.config.schema import iter_keys

from ...corpus2.cases import shipped


def _section_keys(prefix: str) -> list[str]:
    """The declared keys directly under ``prefix`` (e.g. ``"targets[]."``)."""
    names = set()
    for info in iter_keys(Scenario):
        if info.path.startswith(prefix):
            rest = info.path[len(prefix) :]
            names.add(rest.split(".")[0].removesuffix("[]"))
    return sorted(names)


SCALARS = st.one_of(
    st.integers(min_value=-(2**63), max_value=2**63 - 1),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e-300, 1e300, -1e300, 1e308, math.pi, 360.0, 1e6, 0.5]),
    st.booleans(),
    st.text(max_size=12),
    st.sampled_from(
        [
            "range",
            "bearing",
            "range_bearing",
            "range_only",
            "se2",
            "speed_heading",
            "recorded",
            "evasive",
            "waypoints",
            "ttenv",
            "coordinated_turn",
            "sonar",
        ]
    ),
)
VALUES = st.recursive(
    SCALARS,
    lambda inner: st.one_of(
        st.lists(inner, max_size=6),
        st.dictionaries(st.text(max_size=8), inner, max_size=4),
    ),
    max_leaves=20,
)


def tables(keys: list[str]) -> st.SearchStrategy[dict[str, Any]]:
    """Tables of some of ``keys`` (and sometimes an unknown key) with any values."""
    names = st.one_of(st.sampled_from(keys), st.sampled_from(["unknown", "Type", ""]))
    return st.dictionaries(names, VALUES, max_size=6)


def _check(data: dict[str, Any]) -> None:
    try:
        scenario_from_dict(data)
    except InfoacqError as exc:
        message = str(exc)
        assert message and "\n" not in message, f"the refusal is not one line: {message!r}"


#: (section, the scenario it goes into, how it is placed, its keys' prefix in the schema)
SECTIONS = {
    "targets": ("two-targets", "list", "targets[]."),
    "robots": ("team-2", "list", "robots[]."),
    "map": ("office-se2", "table", "map."),
    "obstacles": ("small", "list", "obstacles[]."),
    "robot": ("office-se2", "table", "robot."),
    "sensor": ("office-se2", "table", "sensor."),
    "robot-sensor": ("team-2", "robot-sensor", "robots[].sensor."),
}


@pytest.mark.parametrize("section", sorted(SECTIONS))
def test_the_section_has_declared_keys(section: str) -> None:
    """The fuzzer draws from the schema's keys (a renamed section would leave it idle)."""
    assert len(_section_keys(SECTIONS[section][2])) >= 1


@pytest.mark.slow
@pytest.mark.parametrize("section", sorted(SECTIONS))
@settings(
    max_examples=60,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(data=st.data())
def test_any_section_loads_or_is_refused_in_one_line(section: str, data: st.DataObject) -> None:
    base, placement, prefix = SECTIONS[section]
    scenario = copy.deepcopy(shipped(base))
    drawn = tables(_section_keys(prefix))
    if placement == "list":
        scenario[section] = data.draw(st.lists(drawn, min_size=1, max_size=3))
    elif placement == "table":
        scenario[section] = data.draw(drawn)
    else:  # the first team robot's own sensor
        scenario["robots"][0]["sensor"] = data.draw(drawn)
    _check(scenario)


@pytest.mark.slow
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    section=st.sampled_from(sorted(SECTIONS)),
    key=st.data(),
    value=VALUES,
)
def test_one_declared_key_set_to_anything(section: str, key: st.DataObject, value: Any) -> None:
    """One declared key of a valid section set to any value: loaded or refused in one line."""
    base, placement, prefix = SECTIONS[section]
    scenario = copy.deepcopy(shipped(base))
    name = key.draw(st.sampled_from(_section_keys(prefix)))
    if placement == "list":
        entries = scenario.get(section) or [{}]
        entries[0] = {**entries[0], name: value}
        scenario[section] = entries
    elif placement == "table":
        scenario[section] = {**scenario.get(section, {}), name: value}
    else:
        robot = scenario["robots"][0]
        robot["sensor"] = {**robot.get("sensor", {}), name: value}
    _check(scenario)
