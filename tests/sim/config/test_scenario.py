"""Scenario configuration: loading, defaults, round trips, builders and every kind of error."""

from __future__ import annotations

import copy
import dataclasses
import math
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from infoacq.errors import ConfigError
from infoacq.models.target import constant_velocity_matrices, simulate_target
from infoacq.sim.scenario import (
    CloudConfig,
    Scenario,
    StartAround,
    builtin_scenario,
    builtin_scenario_names,
    load_scenario,
    resolve_scenario,
    scenario_from_dict,
    with_overrides,
)
from infoacq.sim.world import (
    initial_estimate,
    problem_at,
    regions,
    robot_model,
    sensor_model,
    start_state,
    target_model,
)
from tests.helpers import REPO_ROOT

ROOT = REPO_ROOT
PACKAGE_SCENARIOS = ROOT / "src" / "infoacq" / "scenarios"
USER_SCENARIOS = ROOT / "scenarios"

MINIMAL: dict[str, Any] = {"target": {"y0": [0.0, 0.0, 1.0, 0.0]}}


def small_dict() -> dict[str, Any]:
    """The resolved small scenario with its first target written as ``[target]`` and
    ``[inputs]`` (as in the shipped file), so that the cases' ``target.*`` paths name it."""
    from infoacq.sim.config.loading import _first_target_apart

    return _first_target_apart(builtin_scenario("small").to_dict())


# --------------------------------------------------------------------------------------------
# Shipped scenarios
# --------------------------------------------------------------------------------------------


def test_builtin_scenarios_are_shipped_and_identical_to_the_user_copies() -> None:
    names = builtin_scenario_names()
    assert {"paper", "small"} <= set(names)
    package = sorted(p.name for p in PACKAGE_SCENARIOS.glob("*.toml"))
    user = sorted(p.name for p in USER_SCENARIOS.glob("*.toml"))
    assert package == sorted(f"{n}.toml" for n in names)
    # Top-level copies, where they exist, must not diverge from the packaged files.
    assert set(user) <= set(package)
    for name in user:
        assert (USER_SCENARIOS / name).read_bytes() == (PACKAGE_SCENARIOS / name).read_bytes()
    # So must the data files they read (maps, recorded tracks): all of them in both places.
    for folder, pattern in (("maps", "*.png"), ("tracks", "*.csv")):
        package_data = sorted(p.name for p in (PACKAGE_SCENARIOS / folder).glob(pattern))
        user_data = sorted(p.name for p in (USER_SCENARIOS / folder).glob(pattern))
        assert package_data == user_data and package_data, folder
        for name in user_data:
            a, b = USER_SCENARIOS / folder / name, PACKAGE_SCENARIOS / folder / name
            assert a.read_bytes() == b.read_bytes(), name


def test_paper_scenario_has_the_papers_stated_values() -> None:
    s = builtin_scenario("paper")
    assert (s.targets[0].tau, s.targets[0].q) == (1.0, 0.1)
    assert (s.planner.horizon, s.planner.epsilon, s.planner.delta) == (5, 0.1, 1.0)
    assert s.planner.cost == "state"  # Algorithm 1 minimises log det Σ_N
    assert (s.study.steps, s.study.runs) == (51, 150)
    assert s.targets[0].inputs.steps == (4, 9, 19, 24, 34, 39)
    assert s.sensor.max_range == 20.0
    assert s.sensor.r_slope > 0  # noise grows linearly with distance
    assert s.sensor.cloud_factor > 1 and s.robots[0].slowdown < 1  # clouds: noisier and slower
    assert len(s.clouds) >= 1
    assert s.robots[0].speeds == (0.0, 1.0, 2.0)
    assert sorted(s.robots[0].headings) == [-90.0, 0.0, 90.0, 180.0]
    assert {p.name: (p.method, p.filter) for p in s.policies if p.name != "recommended"} == {
        "greedy": ("greedy", "uif"),
        "rvi": ("rvi", "uif"),
        "rvi-kalman": ("rvi", "kalman"),
    }


#: The paper's scenario and its variants (the other shipped files pose issue 11's worlds).
PAPER_FAMILY = [n for n in builtin_scenario_names() if n == "small" or n.startswith("paper")]


@pytest.mark.parametrize("name", PAPER_FAMILY)
def test_every_shipped_scenario_has_the_recommended_policy(name: str) -> None:
    """The same recommended configuration in every file of the paper's world
    (docs/research/keeping-the-target.md), next to the paper's policies, with the rule that chose it
    written in the file."""
    s = builtin_scenario(name)
    pol = s.policy("recommended")
    assert (pol.method, pol.predictor, pol.horizon, pol.samples) == ("rvi", "imm", 8, 16)
    assert (pol.epsilon, pol.reacquire, dict(pol.options)) == (0.1, True, {"convex": False})
    assert pol.filter in ("kalman", "imm") and pol.delta in (1.0, 2.0)
    assert {"greedy", "rvi", "rvi-kalman"} <= set(s.policy_names)
    text = (REPO_ROOT / "scenarios" / f"{name}.toml").read_text(encoding="utf-8")
    assert "bench_keep_target.py --select" in text
    first = builtin_scenario("paper").policy("recommended")
    assert (pol.filter, pol.delta) == (first.filter, first.delta)


def test_the_other_worlds_carry_the_papers_recommended_policy_where_they_have_one() -> None:
    """Issue 11's worlds run with infoacq run; where one has "recommended" it is the paper's."""
    others = sorted(set(builtin_scenario_names()) - set(PAPER_FAMILY))
    assert {"range-bearing", "bearing-only", "office-se2", "gym-arvi"} <= set(others)
    assert {"two-targets", "four-targets"} <= set(others)
    first = builtin_scenario("paper").policy("recommended")
    for name in others:
        s = builtin_scenario(name)
        if "recommended" in s.policy_names:
            assert dataclasses.replace(s.policy("recommended"), name="x") == dataclasses.replace(
                first, name="x"
            )


def _oracle_stays_close(y: np.ndarray, start: np.ndarray, limit: float) -> bool:
    """Brute force: a pursuer that knows the true target and moves with the paper's control
    set (speeds {0,1,2} along the axes, no clouds) greedily towards it stays within limit."""
    moves = [(0.0, 0.0)] + [
        (s * c, s * n) for s in (1.0, 2.0) for c, n in ((1, 0), (0, 1), (-1, 0), (0, -1))
    ]
    p = start.astype(float)
    for k in range(1, y.shape[0]):
        cand = p + np.array(moves)
        p = cand[np.argmin(np.linalg.norm(cand - y[k, :2], axis=1))]
        if np.linalg.norm(p - y[k, :2]) > limit:
            return False
    return True


PAPER_FAMILY = [n for n in builtin_scenario_names() if n == "paper" or n.startswith("paper-")]


def test_the_paper_variants_are_shipped() -> None:
    assert len(PAPER_FAMILY) >= 5  # the paper scenario and at least four variants of it


@pytest.mark.parametrize("name", PAPER_FAMILY)
def test_paper_target_noise_seed_is_the_documented_choice(name: str) -> None:
    # paper.toml documents: noise_seed is the smallest seed whose true trajectory a pursuer
    # that knows the target (starting 8 m behind it, no clouds) keeps within max_range / 2;
    # each variant re-applies the rule to its own target.
    s = builtin_scenario(name)
    seed = s.targets[0].noise_seed
    assert seed is not None
    A, G, Q = constant_velocity_matrices(s.targets[0].tau, s.targets[0].q)
    from infoacq.models.target import LinearTarget

    target = LinearTarget(A, G, Q)
    d = s.targets[0].inputs.schedule(s.study.steps)
    y0 = np.array(s.targets[0].y0)
    start = y0[:2] - np.array([8.0, 0.0])
    ok = [
        _oracle_stays_close(
            simulate_target(target, y0, d, np.random.default_rng(i)),
            start,
            s.sensor.max_range / 2,
        )
        for i in range(seed + 1)
    ]
    assert ok[-1] and not any(ok[:-1])


def test_paper_target_enters_a_cloud_and_stays_in_it() -> None:
    from infoacq.sim.episode import episode_world

    s = builtin_scenario("paper")
    inside = regions(s).contains(episode_world(s, 0).targets[0].target[:, :2])
    first = int(np.argmax(inside))
    assert not inside[0] and inside[first]
    assert 5 <= first <= 20
    assert inside[first:].all()


def test_small_scenario_is_small() -> None:
    s = builtin_scenario("small")
    assert s.study.steps <= 15 and s.planner.horizon <= 3 and s.study.runs <= 5


def test_unknown_builtin_and_resolve() -> None:
    with pytest.raises(ConfigError, match=r"^'nope': no such built-in scenario; choose one of"):
        builtin_scenario("nope")
    assert resolve_scenario("small") == builtin_scenario("small")
    assert resolve_scenario(PACKAGE_SCENARIOS / "small.toml") == builtin_scenario("small")


# --------------------------------------------------------------------------------------------
# Defaults and round trips
# --------------------------------------------------------------------------------------------


SECTION_KEYS = {
    "robot": {"speeds", "headings", "slowdown", "metric", "start"},
    "sensor": {
        "r0",
        "r_slope",
        "cloud_factor",
        "max_range",
        "out_of_range_variance",
        "report_out_of_range",
        "miss",
        "observation",
    },
    "planner": {"horizon", "epsilon", "delta", "cost"},
    "study": {"runs", "steps", "seed"},
}


def test_minimal_config_resolves_every_default() -> None:
    s = scenario_from_dict(MINIMAL, name="mini")
    d = s.to_dict()
    assert d["name"] == "mini"
    for section, keys in SECTION_KEYS.items():
        assert set(d[section]) == keys, section
    # [target] is listed as the first of the targets; no inputs given, none written
    assert "target" not in d and "inputs" not in d
    assert [set(t) for t in d["targets"]] == [{"tau", "q", "y0", "Sigma0", "estimate"}]
    assert d["robot"]["start"] == {
        "around_target": True,
        "min_distance": 5.0,
        "max_distance": 15.0,
        "outside_clouds": True,
    }
    assert [p["name"] for p in d["policies"]] == ["greedy", "rvi", "rvi-kalman"]
    assert all(set(p) == {"name", "method", "filter"} for p in d["policies"])
    assert d["clouds"] == []


@pytest.mark.parametrize("name", builtin_scenario_names())
def test_round_trip_of_resolved_config(name: str, tmp_path: Path) -> None:
    s = builtin_scenario(name)
    d = s.to_dict()
    assert scenario_from_dict(d) == s
    assert scenario_from_dict(d).to_dict() == d
    path = tmp_path / "out.toml"
    text = s.to_toml(path)
    assert path.read_text(encoding="utf-8") == text
    assert tomllib.loads(text) == d
    assert load_scenario(path) == s


def test_round_trip_of_every_option_form(tmp_path: Path) -> None:
    d = copy.deepcopy(MINIMAL)
    d["target"].update(
        Sigma0=[[2.0, 0.5, 0, 0], [0.5, 2.0, 0, 0], [0, 0, 1.0, 0], [0, 0, 0, 1.0]],
        estimate=[0.5, -0.5, 1.0, 0.0],
        noise_seed=3,
    )
    d["inputs"] = {"steps": [1, 4], "random": {"magnitude": [0.5, 1.5], "seed": 9}}
    d["robot"] = {"start": [[1.0, 2.0], [3.0, 4.0, 0.5, 0.0]], "metric": "full"}
    d["sensor"] = {"report_out_of_range": False}
    d["clouds"] = [{"center": [1.0, 2.0], "radius": 3.0}, {"lower": [0, 0], "upper": [1, 1]}]
    d["policies"] = [
        {"name": "a", "method": "rvi", "epsilon": 0.0, "delta": 2.0, "horizon": 2},
        {"name": "b", "method": "anytime", "options": {"levels": 2, "time_budget": 0.5}},
        {"name": "c", "method": "exhaustive", "cost": "state+input"},
    ]
    s = scenario_from_dict(d)
    assert scenario_from_dict(s.to_dict()) == s
    s.to_toml(tmp_path / "x.toml")
    assert load_scenario(tmp_path / "x.toml") == s
    assert s.policy("a").horizon == 2 and s.policy("b").horizon == s.planner.horizon
    assert s.policy("b").plan_options() == {"levels": 2, "time_budget": 0.5}
    assert s.policy("a").plan_options() == {"epsilon": 0.0, "delta": 2.0}
    assert s.policy("c").plan_options() == {}


@settings(max_examples=40, deadline=None)
@given(
    tau=st.floats(0.01, 10),
    q=st.floats(1e-4, 10),
    r0=st.floats(1e-3, 5),
    slope=st.floats(0, 1),
    cf=st.floats(1, 50),
    horizon=st.integers(1, 8),
    eps=st.floats(0, 5),
    runs=st.integers(1, 1000),
    seed=st.integers(0, 2**32),
)
def test_round_trip_property(
    tau: float,
    q: float,
    r0: float,
    slope: float,
    cf: float,
    horizon: int,
    eps: float,
    runs: int,
    seed: int,
) -> None:
    d = copy.deepcopy(MINIMAL)
    d["target"].update(tau=tau, q=q)
    d["sensor"] = {"r0": r0, "r_slope": slope, "cloud_factor": cf}
    d["planner"] = {"horizon": horizon, "epsilon": eps}
    d["study"] = {"runs": runs, "seed": seed}
    s = scenario_from_dict(d)
    assert scenario_from_dict(tomllib.loads(s.to_toml())) == s
    assert s.targets[0].q == q and s.sensor.cloud_factor == cf and s.study.seed == seed


@settings(max_examples=60, deadline=None)
@given(name=st.text(max_size=30), description=st.text(max_size=60))
def test_any_name_and_description_survive_toml(name: str, description: str) -> None:
    s = scenario_from_dict(dict(MINIMAL, name=name, description=description))
    back = tomllib.loads(s.to_toml())
    assert (back["name"], back["description"]) == (name, description)
    assert scenario_from_dict(back) == s


def test_dump_toml_special_values() -> None:
    from infoacq.sim.scenario import dump_toml

    data = {"a": [], "odd key": {"x": math.inf, "y": -math.inf, "é": 1e-300}, "t": [{"k": {}}]}
    back = tomllib.loads(dump_toml(data))
    assert back == data
    assert math.isnan(tomllib.loads(dump_toml({"n": math.nan}))["n"])


def test_scenario_is_hashable_and_picklable() -> None:
    import pickle

    s = builtin_scenario("paper")
    assert pickle.loads(pickle.dumps(s)) == s
    assert hash(s) == hash(pickle.loads(pickle.dumps(s)))


# --------------------------------------------------------------------------------------------
# Overrides
# --------------------------------------------------------------------------------------------


def test_with_overrides_bare_dotted_and_dunder() -> None:
    s = builtin_scenario("paper")
    t = with_overrides(s, runs=3, steps=10, horizon=2)
    assert (t.study.runs, t.study.steps, t.planner.horizon) == (3, 10, 2)
    assert t.targets == s.targets and t.sensor == s.sensor and t.clouds == s.clouds
    # The inherited horizon follows the planner's.
    assert t.policy("rvi").horizon == 2
    u = with_overrides(s, **{"sensor.max_range": 30.0}, robot__slowdown=0.25)
    assert u.sensor.max_range == 30.0 and u.robots[0].slowdown == 0.25
    assert with_overrides(s, **{"target.noise_seed": None}).targets[0].noise_seed is None
    # The listed form: an entry by its index, the same as the first target's sugar.
    w = with_overrides(s, **{"targets.0.q": 0.2})
    assert w == with_overrides(s, **{"target.q": 0.2}) and w.targets[0].q == 0.2
    assert with_overrides(s) is s
    v = with_overrides(s, **{"target.y0": np.array([1.0, 2.0, 0.0, 0.0])})
    assert v.targets[0].y0 == (1.0, 2.0, 0.0, 0.0)


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"runz": 3}, r"^runz: unknown override \(did you mean runs\?\)"),
        ({"sensor.max_rnage": 3.0}, r"^sensor\.max_rnage: unknown key \(did you mean max_range"),
        ({"runs": 0}, r"^study\.runs: must be >= 1; got 0"),
        ({"q": 1.0}, r"^q: unknown override"),
        ({"target.q": -1.0}, r"^target\.q: must be finite and > 0"),
    ],
)
def test_with_overrides_errors(overrides: dict[str, Any], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        with_overrides(builtin_scenario("small"), **overrides)


# --------------------------------------------------------------------------------------------
# Errors: every kind, each naming the key path on one line
# --------------------------------------------------------------------------------------------


def _set(d: dict[str, Any], path: str, value: Any) -> dict[str, Any]:
    node: Any = d
    parts = path.split(".")
    for part in parts[:-1]:
        node = node[int(part)] if isinstance(node, list) else node.setdefault(part, {})
    if isinstance(node, list):
        node[int(parts[-1])] = value
    else:
        node[parts[-1]] = value
    return d


CASES: list[tuple[str, Any, str]] = [
    # unknown keys, at every level
    ("targett", {}, r"^targett: unknown key \(did you mean target\?\)"),
    ("target.qq", 0.1, r"^target\.qq: unknown key \(did you mean q\?\)"),
    ("inputs.stepz", [1], r"^inputs\.stepz: unknown key \(did you mean steps\?\)"),
    ("robot.speedz", [1.0], r"^robot\.speedz: unknown key \(did you mean speeds\?\)"),
    ("robot.start.min_dist", 1.0, r"^robot\.start\.min_dist: unknown key \(did you mean"),
    ("sensor.max_rnage", 20.0, r"^sensor\.max_rnage: unknown key \(did you mean max_range\?\)"),
    ("clouds.0.centre", [0.0, 0.0], r"^clouds\[0\]\.centre: unknown key \(did you mean center"),
    ("planner.horizn", 3, r"^planner\.horizn: unknown key \(did you mean horizon\?\)"),
    ("policies.0.methd", "rvi", r"^policies\[0\]\.methd: unknown key \(did you mean method"),
    ("study.runz", 3, r"^study\.runz: unknown key \(did you mean runs\?\)"),
    ("study.zzz", 3, r"^study\.zzz: unknown key; allowed keys are runs, steps, seed"),
    ("planner.options", {"node_budget": 5}, r"^planner\.options: unknown key"),
    # wrong types
    ("target", 3, r"^target: must be a table; got an integer"),
    ("target.q", "0.1", r"^target\.q: must be a number; got a string"),
    ("target.q", True, r"^target\.q: must be a number; got a boolean"),
    ("target.y0", [0.0, 0.0, 1.0], r"^target\.y0: must have 4 entries; got 3"),
    ("target.y0", [0.0, "a", 1.0, 0.0], r"^target\.y0\[1\]: must be a number"),
    ("target.estimate", "guess", r"^target\.estimate: must be one of 'sampled', 'truth'"),
    ("study.runs", 1.5, r"^study\.runs: must be an integer; got a number 1\.5"),
    ("sensor.report_out_of_range", 1, r"^sensor\.report_out_of_range: must be a boolean"),
    ("sensor.miss", "ignore", r"^sensor\.miss: "),
    ("sensor.observation", [], r"^sensor\.observation: must be a non-empty array of rows"),
    ("sensor.observation", [[1.0, 0.0, 0.0]], r"^sensor\.observation\[0\]: must have 4 entries"),
    ("sensor.observation", "I", r"^sensor\.observation: must be a non-empty array of rows"),
    ("robot.speeds", 2.0, r"^robot\.speeds: must be an array of numbers; got a number"),
    ("robot.metric", "euclid", r"^robot\.metric: must be one of 'position', 'full'"),
    ("robot.start", "anywhere", r"^robot\.start: must be a table .* or an array of start"),
    ("robot.start", [[1.0, 2.0, 3.0]], r"^robot\.start\[0\]: must be \[p1, p2\] or"),
    ("clouds", {"lower": [0, 0]}, r"^clouds: must be an array of tables"),
    ("policies", {"name": "x"}, r"^policies: must be an array of tables"),
    ("inputs.steps", 4, r"^inputs\.steps: must be an array of integers"),
    ("inputs.steps", [1.5], r"^inputs\.steps\[0\]: must be an integer"),
    ("name", 3, r"^name: must be a string"),
    # impossible values
    ("target.q", -0.1, r"^target\.q: must be finite and > 0; got -0\.1 \(the diffusion"),
    ("target.q", 0.0, r"^target\.q: must be finite and > 0"),
    ("target.tau", math.inf, r"^target\.tau: must be finite and > 0"),
    ("target.Sigma0", -1.0, r"^target\.Sigma0: must be finite and > 0"),
    (
        "target.Sigma0",
        [[1.0, 0, 0, 0], [0, 1.0, 0, 0], [0, 0, 1.0, 0], [0, 0, 0, 0.0]],
        r"^target\.Sigma0: must be positive definite",
    ),
    (
        "target.Sigma0",
        [[1.0, 2.0, 0, 0], [0, 1.0, 0, 0], [0, 0, 1.0, 0], [0, 0, 0, 1.0]],
        r"^target\.Sigma0: must be symmetric",
    ),
    ("target.Sigma0", [[1.0, 0, 0, 0]], r"^target\.Sigma0: must be a 4x4 matrix; got 1 rows"),
    ("target.noise_seed", -1, r"^target\.noise_seed: must be >= 0"),
    ("planner.epsilon", -0.1, r"^planner\.epsilon: must be >= 0 \(inf allowed\); got -0\.1"),
    ("planner.delta", -1.0, r"^planner\.delta: must be >= 0 \(inf allowed\)"),
    ("planner.horizon", 0, r"^planner\.horizon: must be >= 1; got 0"),
    ("planner.cost", "input", r"^planner\.cost: must be one of 'state', 'state\+input'"),
    ("sensor.max_range", 0.0, r"^sensor\.max_range: must be finite and > 0; got 0\.0"),
    ("sensor.max_range", -5.0, r"^sensor\.max_range: must be finite and > 0"),
    ("sensor.r0", 0.0, r"^sensor\.r0: must be finite and > 0"),
    ("sensor.r_slope", -0.1, r"^sensor\.r_slope: must be finite and >= 0"),
    ("sensor.cloud_factor", 0.5, r"^sensor\.cloud_factor: must be finite and >= 1"),
    ("sensor.out_of_range_variance", 1.0, r"^sensor\.out_of_range_variance: must be at least"),
    ("robot.slowdown", 1.5, r"^robot\.slowdown: must be finite and > 0 and <= 1; got 1\.5"),
    ("robot.slowdown", 0.0, r"^robot\.slowdown: must be finite and > 0"),
    ("robot.speeds", [-1.0, 1.0], r"^robot\.speeds: must be >= 0 \(the heading gives"),
    ("robot.speeds", [], r"^robot\.speeds: must have at least 1 entry; got 0$"),
    ("robot.start", [], r"^robot\.start: give at least one start state"),
    ("robot.start.max_distance", 1.0, r"^robot\.start\.max_distance: must be >= min_distance"),
    ("robot.start.around_target", False, r"^robot\.start\.around_target: must be true"),
    ("study.steps", 0, r"^study\.steps: must be >= 1; got 0"),
    ("study.seed", -1, r"^study\.seed: must be >= 0; got -1"),
    ("study.runs", 0, r"^study\.runs: must be >= 1; got 0"),
    ("inputs.steps", [1, 1], r"^inputs\.steps: steps must be distinct"),
    ("inputs.steps", [-1], r"^inputs\.steps\[0\]: must be >= 0"),
    ("inputs.accelerations", [[1.0, 0.0]], r"^inputs\.accelerations: must have one \[a1, a2\]"),
    ("inputs.accelerations", [[1.0], [0.0]], r"^inputs\.accelerations\[0\]: must have 2"),
    ("inputs.random", {"magnitude": [2.0, 1.0]}, r"^inputs: give either accelerations or"),
    ("clouds.0.upper", [5.0, -30.0], r"^clouds\[0\]\.upper: must exceed lower"),
    ("clouds.0", {"center": [0.0, 0.0], "radius": 0.0}, r"^clouds\[0\]\.radius: must be"),
    (
        "clouds.0",
        {"center": [0.0, 0.0], "radius": 1.0, "lower": [0, 0]},
        r"^clouds\[0\]: a cloud is a rectangle",
    ),
    ("clouds.0", {"shape": "star"}, r"^clouds\[0\]\.shape: must be one of"),
    ("clouds.0", {"shape": "disc"}, r"^clouds\[0\]\.center: required key is missing"),
    # policies
    ("policies", [], r"^policies: at least one policy is needed"),
    ("policies.0.method", "astar", r"^policies\[0\]\.method: must be one of 'greedy'"),
    ("policies.0.method", "rvl", r"did you mean 'rvi'\?"),
    ("policies.0.filter", "ekf", r"^policies\[0\]\.filter: must be one of 'uif', 'kalman'"),
    ("policies.0.name", "rvi", r"^policies\[1\]\.name: 'rvi' is used twice"),
    ("policies.0.name", " ", r"^policies\[0\]\.name: ' ' is not a valid policy name"),
    ("policies.0.epsilon", 0.2, r"^policies\[0\]\.epsilon: method 'greedy' takes no epsilon"),
    (
        "policies.1.options",
        {"node_limit": 3},
        r"^policies\[1\]\.options\.node_limit: planner 'rvi' does not take this option",
    ),
    ("policies.1.options", {"epsilon": 3.0}, r"^policies\[1\]\.options\.epsilon: planner"),
    ("policies.1.options", {"merge": [1]}, r"^policies\[1\]\.options\.merge: planner options"),
    ("policies.2.cost", "state+input", r"^policies\[2\]\.cost: 'state\+input' needs the"),
]


@pytest.mark.parametrize(("path", "value", "message"), CASES, ids=[c[0] for c in CASES])
def test_config_errors_name_the_key(path: str, value: Any, message: str) -> None:
    d = _set(small_dict(), path, value)
    with pytest.raises(ConfigError, match=message) as info:
        scenario_from_dict(d)
    assert "\n" not in str(info.value)


def test_missing_target_and_missing_y0() -> None:
    with pytest.raises(ConfigError, match=r"^target: required table is missing"):
        scenario_from_dict({})
    with pytest.raises(ConfigError, match=r"^target\.y0: required key is missing"):
        scenario_from_dict({"target": {"q": 0.1}})


def test_inputs_steps_without_values() -> None:
    d = copy.deepcopy(MINIMAL)
    d["inputs"] = {"steps": [1]}
    with pytest.raises(ConfigError, match=r"^inputs: steps are given but not what happens"):
        scenario_from_dict(d)
    d["inputs"] = {"steps": [1], "random": {"magnitude": [-1.0, 1.0]}}
    with pytest.raises(ConfigError, match=r"^inputs\.random\.magnitude: must be \[low, high\]"):
        scenario_from_dict(d)
    d["inputs"] = {"steps": [1], "random": {"magnitud": [0.0, 1.0]}}
    with pytest.raises(ConfigError, match=r"^inputs\.random\.magnitud: unknown key \(did you"):
        scenario_from_dict(d)


def test_missing_file_and_bad_toml(tmp_path: Path) -> None:
    missing = tmp_path / "nope.toml"
    with pytest.raises(ConfigError, match=r"nope\.toml: scenario file not found; check the"):
        load_scenario(missing)
    bad = tmp_path / "bad.toml"
    bad.write_text("[target\ny0 = 1\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"bad\.toml: invalid TOML \(.*\); fix the syntax"):
        load_scenario(bad)
    typo = tmp_path / "typo.toml"
    typo.write_text("[target]\ny0 = [0, 0, 1, 0]\n[sensor]\nmax_rnage = 3\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"^sensor\.max_rnage: unknown key \(did you mean"):
        load_scenario(typo)


def test_unknown_policy_lookup() -> None:
    s = builtin_scenario("small")
    with pytest.raises(ConfigError, match=r"^policies: no policy named 'x'; choose one of"):
        s.policy("x")


# --------------------------------------------------------------------------------------------
# Builders and per-run draws
# --------------------------------------------------------------------------------------------


def test_builders_match_the_config() -> None:
    s = builtin_scenario("small")
    A, G, Q = constant_velocity_matrices(s.targets[0].tau, s.targets[0].q)
    t = target_model(s)
    np.testing.assert_array_equal(t.A, A)
    np.testing.assert_array_equal(t.G, G)
    np.testing.assert_array_equal(t.Q, Q)
    r = robot_model(s)
    assert r.tau == s.targets[0].tau and r.slowdown == s.robots[0].slowdown
    np.testing.assert_allclose(sorted(r.headings), sorted(np.radians(s.robots[0].headings)))
    assert len(r.controls) == len(s.robots[0].speeds) * len(s.robots[0].headings)
    sensor = sensor_model(s)
    c = s.clouds[0]
    assert c.lower is not None and c.upper is not None
    inside = np.array([(c.lower[0] + c.upper[0]) / 2, (c.lower[1] + c.upper[1]) / 2, 0, 0])
    outside = np.array([c.lower[0] - 1.0, c.lower[1], 0, 0])
    y = inside.copy()
    y[0] += 3.0
    expected = s.sensor.cloud_factor * (s.sensor.r0 + s.sensor.r_slope * 3.0)
    assert sensor.variance(inside, y) == pytest.approx(expected)
    assert robot_model(s).slowdown_factor(inside) == s.robots[0].slowdown
    assert robot_model(s).slowdown_factor(outside) == 1.0
    np.testing.assert_array_equal(s.sigma0(), s.targets[0].Sigma0 * np.eye(4))
    assert regions(s).to_list() == [c.to_dict()]


def test_problem_at_uses_the_policy() -> None:
    s = builtin_scenario("small")
    x = np.array([1.0, 2.0, 0.0, 0.0])
    y = np.array([3.0, 4.0, 1.0, 0.0])
    S = 2.0 * np.eye(4)
    p = problem_at(s, x, y, S, k=4, policy="rvi-kalman")
    assert p.horizon == s.planner.horizon and p.filter == "kalman" and p.k0 == 4
    np.testing.assert_array_equal(p.x0, x)
    np.testing.assert_array_equal(p.targets[0].y0, y)
    np.testing.assert_array_equal(p.targets[0].Sigma0, S)


def test_start_around_target_is_in_the_annulus_and_outside_clouds() -> None:
    s = builtin_scenario("paper")
    assert isinstance(s.robots[0].start, StartAround)
    rng = np.random.default_rng(1)
    starts = np.array([start_state(s, i, rng) for i in range(500)])
    dist = np.linalg.norm(starts[:, :2] - np.array(s.targets[0].y0[:2]), axis=1)
    assert dist.min() >= s.robots[0].start.min_distance
    assert dist.max() <= s.robots[0].start.max_distance
    assert not regions(s).contains(starts[:, :2]).any()
    np.testing.assert_array_equal(starts[:, 2:], 0.0)
    # Uniform by area: P(r <= median radius) = 1/2 with median sqrt((lo² + hi²) / 2);
    # 500 draws: the fraction has std 0.022, so |f - 1/2| < 0.1 fails with p < 1e-5 (the
    # cloud rejection removes a region at every radius so only roughly preserves this).
    lo, hi = s.robots[0].start.min_distance, s.robots[0].start.max_distance
    frac = np.mean(dist <= math.sqrt((lo**2 + hi**2) / 2))
    assert abs(frac - 0.5) < 0.1


def test_explicit_start_states_cycle() -> None:
    d = copy.deepcopy(MINIMAL)
    d["robot"] = {"start": [[1.0, 2.0], [3.0, 4.0, 0.5, -0.5]]}
    s = scenario_from_dict(d)
    rng = np.random.default_rng(0)
    np.testing.assert_array_equal(start_state(s, 0, rng), [1.0, 2.0, 0.0, 0.0])
    np.testing.assert_array_equal(start_state(s, 1, rng), [3.0, 4.0, 0.5, -0.5])
    np.testing.assert_array_equal(start_state(s, 2, rng), [1.0, 2.0, 0.0, 0.0])


def test_start_fails_clearly_when_the_annulus_is_clouded() -> None:
    d = copy.deepcopy(MINIMAL)
    d["clouds"] = [{"center": [0.0, 0.0], "radius": 100.0}]
    with pytest.raises(ConfigError, match=r"^robot\.start: only 0\.00% of the annulus"):
        scenario_from_dict(d)  # refused on load, before any run
    # The sampler itself still refuses (for a scenario built without the load-time checks).
    s = dataclasses.replace(
        scenario_from_dict(MINIMAL),
        clouds=(CloudConfig(center=(0.0, 0.0), radius=100.0).validate("clouds[0]"),),
    )
    with pytest.raises(ConfigError, match=r"^robot\.start: no start position outside"):
        start_state(s, 0, np.random.default_rng(0))


def test_input_schedules() -> None:
    s = builtin_scenario("small")
    d = s.targets[0].inputs.schedule(10)
    expected = np.zeros((10, 2))
    for k, a in zip(
        s.targets[0].inputs.steps, s.targets[0].inputs.accelerations or (), strict=True
    ):
        expected[k] = a
    np.testing.assert_array_equal(d, expected)
    np.testing.assert_array_equal(
        s.targets[0].inputs.schedule(4)[3], s.targets[0].inputs.accelerations[0]
    )  # type: ignore[index]
    assert (
        s.targets[0].inputs.schedule(2).shape == (2, 2)
        and not s.targets[0].inputs.schedule(2).any()
    )
    # Random schedule with a seed: the same whatever stream is passed.
    r = with_overrides(
        s, **{"inputs.accelerations": None, "inputs.random": {"magnitude": [0.5, 2.0], "seed": 4}}
    )
    a1 = r.targets[0].inputs.schedule(10, np.random.default_rng(1))
    a2 = r.targets[0].inputs.schedule(10, np.random.default_rng(2))
    np.testing.assert_array_equal(a1, a2)
    mags = np.linalg.norm(a1[list(r.targets[0].inputs.steps)], axis=1)
    assert ((mags >= 0.5) & (mags <= 2.0)).all()
    assert np.count_nonzero(np.linalg.norm(a1, axis=1)) == len(r.targets[0].inputs.steps)
    # Without a seed: drawn from the run's stream.
    u = with_overrides(r, **{"inputs.random": {"magnitude": [0.5, 2.0]}})
    b1 = u.targets[0].inputs.schedule(10, np.random.default_rng(1))
    b2 = u.targets[0].inputs.schedule(10, np.random.default_rng(2))
    assert not np.array_equal(b1, b2)
    np.testing.assert_array_equal(b1, u.targets[0].inputs.schedule(10, np.random.default_rng(1)))
    with pytest.raises(ConfigError, match=r"^inputs\.random: a random schedule without a seed"):
        u.targets[0].inputs.schedule(10)


def test_sampled_initial_estimate_has_the_prior_covariance() -> None:
    d = copy.deepcopy(MINIMAL)
    Sigma0 = [
        [2.0, 0.5, 0.0, 0.0],
        [0.5, 1.0, 0.0, 0.2],
        [0.0, 0.0, 0.5, 0.0],
        [0.0, 0.2, 0.0, 0.3],
    ]
    d["target"]["Sigma0"] = Sigma0
    s = scenario_from_dict(d)
    rng = np.random.default_rng(5)
    n = 4000
    err = np.array([initial_estimate(s, rng) for _ in range(n)]) - np.array(s.targets[0].y0)
    # Mean: each component's sample mean has std sqrt(Σii / n) <= 0.023; 5σ bound.
    assert np.all(np.abs(err.mean(axis=0)) < 5 * np.sqrt(np.diag(Sigma0) / n))
    # Covariance: entries' sampling std <= sqrt(2 * 2² / n) = 0.045; 5σ = 0.23 is loose,
    # 0.15 still fails with negligible probability for these Σ0 entries (std <= 0.045).
    np.testing.assert_allclose(np.cov(err.T), Sigma0, atol=0.15)
    t = with_overrides(s, **{"target.estimate": "truth"})
    np.testing.assert_array_equal(initial_estimate(t, rng), t.targets[0].y0)
    v = with_overrides(s, **{"target.estimate": [1.0, 1.0, 1.0, 1.0]})
    np.testing.assert_array_equal(initial_estimate(v, rng), [1.0, 1.0, 1.0, 1.0])


def test_scenario_type() -> None:
    assert isinstance(builtin_scenario("small"), Scenario)
