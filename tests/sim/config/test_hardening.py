"""Scenario loading refuses, on load and in well under a second, everything it can decide:
policy names, file encodings, unsatisfiable start rules, numbers that overflow the models
and studies too large to run; each with one line that starts with the key path."""

from __future__ import annotations

import copy
import math
import os
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from infoacq.errors import ConfigError
from infoacq.models.target import constant_velocity_matrices
from infoacq.sim.config import (
    POLICY_NAME_RULE,
    Scenario,
    builtin_scenario,
    load_scenario,
    scenario_from_dict,
    study_estimate,
    with_overrides,
)
from infoacq.sim.config import estimate as estimate_module
from infoacq.sim.config.estimate import (
    EXHAUSTIVE_NODE_LIMIT,
    PEAK_COPIES,
    WARN_SECONDS,
    machine_memory,
    result_bytes_per_run,
    tree_nodes,
)
from infoacq.sim.config.feasibility import (
    MIN_FREE_FRACTION,
    SCALE_LIMIT,
    _covariance_bound,
    _state_bound,
    free_start_fraction,
)
from infoacq.sim.config.schema import entries
from infoacq.sim.montecarlo import simulate_run
from infoacq.sim.world import regions, robot_model, start_state
from tests.helpers import REPO_ROOT

ROOT = REPO_ROOT
SMALL_TOML = ROOT / "src" / "infoacq" / "scenarios" / "small.toml"
MINIMAL: dict[str, Any] = {"target": {"y0": [0.0, 0.0, 1.0, 0.0]}}


def _refused(scenario: Scenario, **overrides: Any) -> str:
    """The one-line message with which ``overrides`` are refused, in well under a second."""
    start = time.perf_counter()
    with pytest.raises(ConfigError) as info:
        with_overrides(scenario, **overrides)
    assert time.perf_counter() - start < 1.0
    message = str(info.value)
    assert "\n" not in message
    return message


# --------------------------------------------------------------------------------------------
# Policy names
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "suggested"),
    [
        ("rvi/kalman", "rvi-kalman"),
        ("rvi kalman", "rvi-kalman"),
        ("a//b\\c", "a-b-c"),
        (".hidden", "hidden"),
        ("", "policy"),
        ("   ", "policy"),
        ("ünï", "n"),
        ("x\ny", "x-y"),
        ("a" * 65, "a" * 64),
    ],
)
def test_invalid_policy_names_are_refused_with_a_valid_suggestion(
    name: str, suggested: str
) -> None:
    s = builtin_scenario("small")
    message = _refused(s, policies=[{"name": name, "method": "greedy"}])
    assert message.startswith("policies[0].name: ")
    assert f"call it e.g. {suggested!r}" in message
    # The suggestion is itself accepted.
    ok = with_overrides(s, policies=[{"name": suggested, "method": "greedy"}])
    assert ok.policy_names == (suggested,)


@pytest.mark.parametrize("name", ["rvi-kalman", "a.b+c_d", "9", "A" * 64, "x.", "-x", "_"])
def test_valid_policy_names_are_accepted(name: str) -> None:
    s = with_overrides(builtin_scenario("small"), policies=[{"name": name, "method": "greedy"}])
    assert s.policy_names == (name,)


def test_policy_name_rule_is_documented_in_the_key_list() -> None:
    text = (ROOT / "docs" / "reference" / "scenario-keys.md").read_text(encoding="utf-8")
    assert POLICY_NAME_RULE in text


# --------------------------------------------------------------------------------------------
# Files
# --------------------------------------------------------------------------------------------


def _load_refused(path: Path) -> str:
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    message = str(info.value)
    assert "\n" not in message and message.startswith(f"{path}: ")
    return message


def test_latin1_byte_names_offset_and_line(tmp_path: Path) -> None:
    text = SMALL_TOML.read_text(encoding="utf-8")
    head = "# a comment\n# caf"
    data = (head + "\xe9\n" + text).encode("latin-1")
    path = tmp_path / "latin1.toml"
    path.write_bytes(data)
    message = _load_refused(path)
    offset = data.index(b"\xe9")
    assert offset == len(head.encode())
    assert f"byte 0xe9 at byte {offset} (line 2)" in message
    assert message.endswith("save it as UTF-8")


@pytest.mark.parametrize("encoding", ["utf-16", "utf-16-le", "utf-16-be"])
def test_utf16_files_are_refused(tmp_path: Path, encoding: str) -> None:
    path = tmp_path / "windows.toml"
    path.write_bytes(SMALL_TOML.read_text(encoding="utf-8").encode(encoding))
    message = _load_refused(path)
    assert "UTF-16" in message and message.endswith("save it as UTF-8")


def test_utf8_with_byte_order_mark_is_accepted(tmp_path: Path) -> None:
    path = tmp_path / "small.toml"
    path.write_bytes(SMALL_TOML.read_text(encoding="utf-8").encode("utf-8-sig"))
    assert load_scenario(path) == builtin_scenario("small")


def test_directory_missing_empty_and_unreadable_files(tmp_path: Path) -> None:
    assert "is a directory" in _load_refused(tmp_path)
    assert "not found" in _load_refused(tmp_path / "nope.toml")
    empty = tmp_path / "empty.toml"
    empty.write_bytes(b"")
    with pytest.raises(ConfigError, match=r"^target: required table is missing; add \[target\]"):
        load_scenario(empty)


@pytest.mark.parametrize(
    ("error", "expected"),
    [
        (PermissionError(13, "Permission denied"), "(permission denied); check its permissions"),
        (OSError(5, "Input/output error"), "cannot read the scenario file (Input/output error)"),
    ],
)
def test_unreadable_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, error: OSError, expected: str
) -> None:
    # Injected (a test running as root can read a file without read permission).
    locked = tmp_path / "locked.toml"
    locked.write_bytes(SMALL_TOML.read_bytes())
    real = Path.read_bytes

    def read_bytes(self: Path) -> bytes:
        if self == locked:
            raise error
        return real(self)

    monkeypatch.setattr(Path, "read_bytes", read_bytes)
    assert expected in _load_refused(locked)


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    data=st.one_of(
        st.binary(max_size=200),
        st.tuples(st.integers(0, 2000), st.binary(min_size=1, max_size=4)).map(
            lambda t: (lambda base: base[: t[0]] + t[1] + base[t[0] :])(SMALL_TOML.read_bytes())
        ),
    )
)
def test_any_bytes_load_or_raise_config_error(tmp_path: Path, data: bytes) -> None:
    path = tmp_path / "generated.toml"
    path.write_bytes(data)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        try:
            s = load_scenario(path)
        except ConfigError as exc:
            assert "\n" not in str(exc)
            return
    assert isinstance(s, Scenario)


# --------------------------------------------------------------------------------------------
# The start rule
# --------------------------------------------------------------------------------------------


def _with_clouds(clouds: list[dict[str, Any]], **start: Any) -> dict[str, Any]:
    d = copy.deepcopy(MINIMAL)
    d["clouds"] = clouds
    d["robot"] = {
        "start": {"around_target": True, "min_distance": 5.0, "max_distance": 15.0, **start}
    }
    return d


def test_start_annulus_covered_by_clouds_is_refused_at_load() -> None:
    start = time.perf_counter()
    with pytest.raises(ConfigError, match=r"^robot\.start: only 0\.00% of the annulus 5\.\.\.15"):
        scenario_from_dict(_with_clouds([{"center": [0.0, 0.0], "radius": 20.0}]))
    assert time.perf_counter() - start < 1.0
    # Two rectangles that together cover it: refused as well.
    halves = [
        {"lower": [-20.0, -20.0], "upper": [0.0, 20.0]},
        {"lower": [0.0, -20.0], "upper": [20.0, 20.0]},
    ]
    with pytest.raises(ConfigError, match=r"^robot\.start: "):
        scenario_from_dict(_with_clouds(halves))
    # Allowed inside clouds: accepted.
    scenario_from_dict(_with_clouds(halves, outside_clouds=False))


def test_free_start_fraction_matches_independent_sampling() -> None:
    # A rectangle over the right half and a disc: compare with plain Monte-Carlo sampling.
    clouds = [
        {"lower": [0.0, -20.0], "upper": [20.0, 20.0]},
        {"center": [-8.0, 0.0], "radius": 3.0},
    ]
    s = scenario_from_dict(_with_clouds(clouds))
    rng = np.random.default_rng(1)
    r = np.sqrt(rng.uniform(25.0, 225.0, 200_000))
    a = rng.uniform(0.0, 2 * np.pi, 200_000)
    p = np.stack([r * np.cos(a), r * np.sin(a)], axis=-1)
    outside = (p[:, 0] < 0) & (np.hypot(p[:, 0] + 8.0, p[:, 1]) > 3.0)
    assert free_start_fraction(s) == pytest.approx(float(outside.mean()), abs=5e-3)
    # Every start the sampler draws is outside the clouds.
    for i in range(20):
        x0 = start_state(s, i, np.random.default_rng(i))
        assert not regions(s).contains(x0[:2])


def test_a_sliver_left_free_is_enough_but_less_is_refused() -> None:
    # A disc covering the annulus except angles within a wedge at the far left.
    def wedge_free(width_deg: float) -> dict[str, Any]:
        # Cover everything with rectangles except the strip |y| < w at x < 0.
        w = 15.0 * math.sin(math.radians(width_deg / 2))
        return _with_clouds(
            [
                {"lower": [0.0, -20.0], "upper": [20.0, 20.0]},
                {"lower": [-20.0, w], "upper": [0.0, 20.0]},
                {"lower": [-20.0, -20.0], "upper": [0.0, -w]},
            ]
        )

    assert free_start_fraction(scenario_from_dict(wedge_free(20.0))) > MIN_FREE_FRACTION
    with pytest.raises(ConfigError, match=r"^robot\.start: only 0\.0"):
        scenario_from_dict(wedge_free(0.05))


# --------------------------------------------------------------------------------------------
# Numbers
# --------------------------------------------------------------------------------------------

_NUMERIC_CASES: list[tuple[dict[str, Any], str]] = [
    ({"target.q": 1e308}, "target.q"),
    ({"target.q": 1e-320}, "target.q"),
    ({"target.tau": 1e200}, "target.tau"),
    ({"target.tau": 1e100}, "target.tau"),
    ({"target.tau": 1e-300}, "target.tau"),
    ({"target.Sigma0": 1e308}, "target.Sigma0"),
    ({"target.Sigma0": 1e-320}, "target.Sigma0"),
    ({"target.y0": [1e308, 0.0, 0.0, 0.0]}, "target.y0"),
    ({"inputs.accelerations": [[1e308, 0.0], [0.0, 1.0]]}, "inputs.accelerations"),
    (
        {"inputs.accelerations": None, "inputs.random": {"magnitude": [0.0, 1e300]}},
        "inputs.random.magnitude",
    ),
    ({"sensor.r0": 1e308, "sensor.out_of_range_variance": 1e308}, "sensor.r0"),
    ({"sensor.r_slope": 1e306}, "sensor.r_slope"),
    ({"sensor.cloud_factor": 1e300, "sensor.out_of_range_variance": 1e308}, "sensor.cloud_factor"),
    ({"sensor.out_of_range_variance": 1e308}, "sensor.out_of_range_variance"),
    # Finite inputs whose propagation over the study overflows.
    ({"target.y0": [0.0, 0.0, 1e145, 0.0], "steps": 10**6, "runs": 1}, "target.y0"),
    ({"target.Sigma0": 1e145, "steps": 10**4, "runs": 1}, "target.Sigma0"),
]


@pytest.mark.parametrize(("overrides", "where"), _NUMERIC_CASES)
def test_numbers_that_overflow_are_refused_naming_the_key(
    overrides: dict[str, Any], where: str
) -> None:
    message = _refused(builtin_scenario("small"), **overrides)
    assert message.startswith(f"{where}: ")


def test_the_propagation_bounds_match_direct_loops() -> None:
    A, G, Q = constant_velocity_matrices(0.5, 0.2)
    y0 = np.array([1.0, -2.0, 0.5, 0.3])
    P0 = np.diag([1.0, 2.0, 0.5, 0.1])
    b, P = np.abs(y0), P0.copy()
    for T in range(1, 40):
        b = np.abs(A) @ b + np.abs(G) @ np.full(2, 1.5)
        P = A @ P @ A.T + Q
        np.testing.assert_allclose(_state_bound(A, G, y0, 1.5, T), b, rtol=1e-12)
        np.testing.assert_allclose(_covariance_bound(A, P0, Q, T), P, rtol=1e-12)


def test_ordinary_extremes_are_accepted() -> None:
    s = builtin_scenario("paper")
    for overrides in (
        {"target.tau": 1e-3, "target.q": 1e-6},
        {"target.Sigma0": 1e6, "sensor.out_of_range_variance": 1e12},
        {"runs": 1, "steps": 100_000},
    ):
        with_overrides(s, **overrides)
    assert np.finfo(np.float64).max > SCALE_LIMIT**2


# --------------------------------------------------------------------------------------------
# Sizes
# --------------------------------------------------------------------------------------------


def test_result_bytes_are_those_of_a_real_run() -> None:
    s = with_overrides(builtin_scenario("small"), steps=4, runs=1)
    arrays = simulate_run(s, 0, s.policy_names)
    assert result_bytes_per_run(s) == sum(a.nbytes for a in arrays.values())
    est = study_estimate(with_overrides(s, runs=7))
    assert est.result_bytes == 7 * result_bytes_per_run(s)
    assert est.peak_bytes == PEAK_COPIES * est.result_bytes
    assert est.plans == 7 * 4 * len(s.policy_names)


def test_tree_nodes_counts_every_node() -> None:
    for m in (1, 2, 3, 9):
        for n in range(1, 7):
            assert tree_nodes(m, n) == sum(m**i for i in range(1, n + 1))
    assert tree_nodes(9, 10**12) == math.inf


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"runs": 10**9}, r"^study\.runs: the study needs about [\d.]+ TiB of memory"),
        ({"steps": 10**7}, r"^study\.steps: the study needs about [\d.]+ [TG]iB of memory"),
        ({"steps": 2**62}, r"^study\.steps: "),
        ({"runs": 2**62, "steps": 2**62}, r"^study\.steps: "),
    ],
)
def test_absurd_sizes_are_refused_with_the_estimate(
    overrides: dict[str, Any], message: str
) -> None:
    got = _refused(builtin_scenario("paper"), **overrides)
    assert __import__("re").match(message, got), got
    assert "reduce study.runs or study.steps" in got


def test_exhaustive_at_horizon_50_is_refused_with_the_node_count() -> None:
    s = builtin_scenario("paper")
    reps = robot_model(s).control_representatives
    m_r = len(set(reps.tolist()))
    message = _refused(s, horizon=50, policies=[{"name": "ex", "method": "exhaustive"}])
    assert message.startswith("planner.horizon: an exhaustive plan of horizon 50 has")
    assert f"{float(sum(m_r**i for i in range(1, 51))):.3g} nodes" in message
    assert "'rvi' or 'anytime'" in message
    # Named at the policy when the policy sets the horizon.
    per_policy = _refused(s, policies=[{"name": "ex", "method": "exhaustive", "horizon": 20}])
    assert per_policy.startswith("policies[0].horizon: ")
    # A node budget below the tree is refused at load (the planner would refuse each plan);
    # one that covers the tree, with a memory budget that holds it, lets it run, even past
    # the limit (the file insists).
    small = _refused(
        s,
        policies=[
            {"name": "ex", "method": "exhaustive", "horizon": 20, "options": {"node_budget": 1000}}
        ],
    )
    assert small.startswith("policies[0].options.node_budget: 1,000 is below the"), small
    need = sum(m_r**i for i in range(1, 11))
    ok = with_overrides(
        s,
        runs=1,
        policies=[
            {"name": "ex", "method": "exhaustive", "horizon": 10, "options": {"node_budget": need}}
        ],
        **{"planner.memory": 1024.0},
    )
    assert study_estimate(ok).nodes["ex"] == need > EXHAUSTIVE_NODE_LIMIT


def test_memory_limit_is_the_machines(monkeypatch: pytest.MonkeyPatch) -> None:
    assert machine_memory() == os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")

    def unknown(name: str) -> int:
        raise ValueError(name)

    monkeypatch.setattr(estimate_module.os, "sysconf", unknown)
    assert machine_memory() == 8 * 2**30
    s = builtin_scenario("small")
    need = PEAK_COPIES * result_bytes_per_run(s) * s.study.runs
    monkeypatch.setattr(estimate_module, "machine_memory", lambda: need - 1)
    with pytest.raises(ConfigError, match=r"^study\.runs: the study needs about"):
        with_overrides(s, runs=s.study.runs)
    monkeypatch.setattr(estimate_module, "machine_memory", lambda: need)
    with_overrides(s, runs=s.study.runs)


def test_a_long_study_gets_a_warning_saying_it_is_rough() -> None:
    s = builtin_scenario("paper")
    assert study_estimate(s).warning is None
    long = study_estimate(with_overrides(s, horizon=50))
    assert long.seconds > WARN_SECONDS
    assert long.warning is not None and "rough" in long.warning and "\n" not in long.warning
    assert "hours" in long.warning or "days" in long.warning
    assert "plans" in long.summary()


# --------------------------------------------------------------------------------------------
# Messages
# --------------------------------------------------------------------------------------------


def test_number_without_range_says_finite_number() -> None:
    d = copy.deepcopy(MINIMAL)
    d["target"]["y0"] = [math.nan, 0.0, 0.0, 0.0]
    with pytest.raises(ConfigError, match=r"^target\.y0\[0\]: must be a finite number; got nan$"):
        scenario_from_dict(d)


def test_entry_counts_agree_in_number() -> None:
    assert entries(1) == "1 entry" and entries(0) == "0 entries" and entries(4) == "4 entries"
    d = copy.deepcopy(MINIMAL)
    d["robot"] = {"start": [[1.0, 2.0, 3.0]]}
    with pytest.raises(ConfigError, match=r"^robot\.start\[0\]: .* got 3 entries$"):
        scenario_from_dict(d)
    d["robot"] = {"start": [[1.0]]}
    with pytest.raises(ConfigError, match=r"^robot\.start\[0\]: .* got 1 entry$"):
        scenario_from_dict(d)
    with pytest.raises(ConfigError, match=r"^scenario: must be a table; got an array$"):
        scenario_from_dict([])  # type: ignore[arg-type]


def test_a_key_ending_in_a_newline_is_quoted_in_the_message() -> None:
    d = copy.deepcopy(MINIMAL)
    d["name\n"] = 1
    with pytest.raises(ConfigError, match=r'^"name\\n": unknown key \(did you mean name\?\)$'):
        scenario_from_dict(d)
    d = copy.deepcopy(MINIMAL)
    d["target"]["q\n"] = 1
    with pytest.raises(ConfigError, match=r'^target\."q\\n": unknown key'):
        scenario_from_dict(d)
