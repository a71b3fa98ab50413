"""Every scenario file that loaded before the schema redesign still loads and means the same.

The references ``tests/data/*.resolved.json`` were written by the loader as it was before
the redesign (``scenario_from_dict(tomllib.loads(text), name=stem).to_dict()`` with the old
code), so they are an independent regression reference computed by other code, not outputs
of the code under test. The comparison is of the JSON text, so the order of the keys (which
a resumed study compares in its ``scenario.toml``) is checked too.
"""

from __future__ import annotations

import json
import tomllib
import warnings
from pathlib import Path
from typing import Any

import pytest

from infoacq.planning.registry import planner_spec
from infoacq.sim.config import listed_config
from infoacq.sim.scenario import load_scenario, scenario_from_dict
from tests.helpers import REPO_ROOT

ROOT = REPO_ROOT
RECOMMENDED = "recommended"
DATA = ROOT / "tests" / "data"
FILES = sorted((ROOT / "scenarios").glob("*.toml")) + sorted(DATA.glob("*.toml"))


def _current_option_names(resolved: dict[str, Any]) -> dict[str, Any]:
    """The old reference with planner options under their current names.

    The only intended change of meaning-preserving form: an option given by a former name
    (an alias, e.g. anytime's ``epsilon``) is now stored under its current name
    (``initial_epsilon``), read from the planner registry.
    """
    for policy in resolved.get("policies", []):
        if "options" in policy:
            spec = planner_spec(policy["method"])
            renamed = {spec.option(k).name: v for k, v in policy["options"].items()}
            policy["options"] = dict(sorted(renamed.items()))
    return resolved


#: Shipped worlds of issue 11 where the paper's "recommended" policy is left out (its horizon
#: 8 over 16 samples is too costly there, or, with several targets, its re-acquisition search
#: is for one target; each file says why).
WITHOUT_RECOMMENDED = {
    "bearing-only",
    "office-se2",
    "gym-arvi",
    "two-targets",
    "four-targets",
    "team-2",
    "team-4",
    "team-8",
}


@pytest.mark.parametrize("path", FILES, ids=[p.name for p in FILES])
def test_file_resolves_as_before(path: Path) -> None:
    old = json.loads((DATA / f"{path.stem}.resolved.json").read_text())
    # the targets listed ([target] with [inputs] first), the one change of layout since
    expected = _current_option_names(listed_config(old))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        got = load_scenario(path)  # a map file is found relative to the scenario file
    resolved = got.to_dict()
    if "map" in resolved:  # the loader resolves the map file; the reference has it as written
        resolved["map"]["file"] = Path(resolved["map"]["file"]).relative_to(path.parent).as_posix()
    for target in resolved["targets"]:  # so are a recorded target's track files
        for key in ("trajectory", "trajectories"):
            if isinstance(target.get(key), str):
                target[key] = Path(target[key]).relative_to(path.parent).as_posix()
    if path.parent == ROOT / "scenarios" and path.stem not in WITHOUT_RECOMMENDED:
        # The shipped files gained the policy "recommended" (keeping the target); everything
        # they held before resolves as before (the policy itself: test_scenario.py).
        kept = [p for p in resolved["policies"] if p["name"] != RECOMMENDED]
        assert len(kept) == len(resolved["policies"]) - 1, "a shipped file lacks recommended"
        resolved["policies"] = kept
    assert json.dumps(resolved) == json.dumps(expected)
    # The written form loads back to the same scenario.
    assert scenario_from_dict(got.to_dict()) == got


def test_every_key_file_uses_every_key() -> None:
    """The reference files together give every key of the schema."""
    from infoacq.models.registry import TARGETS
    from infoacq.sim.config.scenario import Scenario
    from infoacq.sim.config.schema import iter_keys
    from infoacq.sim.config.targets import target_section

    def paths(node: Any, prefix: str = "") -> set[str]:
        out: set[str] = set()
        if isinstance(node, dict):
            for k, v in node.items():
                p = f"{prefix}.{k}" if prefix else k
                out |= {p} | paths(v, p)
        elif isinstance(node, list) and node and all(isinstance(v, dict) for v in node):
            for v in node:
                out |= paths(v, prefix + "[]")
        return out

    given: set[str] = set()
    for path in FILES:
        given |= paths(tomllib.loads(path.read_text(encoding="utf-8")))
    # Keys added by the redesign (model types, the certificate switch) and later (the IMM
    # filter's parameters, the policies' predictor, target samples and re-acquisition; the
    # re-planning period; maps; the SE(2) robot) are new; old files cannot use them.
    new = {"robot.type", "sensor.type", "planner.certify", "policies[].certify"}
    new |= {"imm", "policies[].predictor"}  # [imm], now [filters.imm] (its deprecated name)
    new |= {"filters"} | {f"filters.imm.{k}" for k in ("transition", "manoeuvre_variance")}
    new |= {f"policies[].{k}" for k in ("samples", "reacquire")}
    new |= {f"policies[].search_{k}" for k in ("horizon", "particles")}
    new |= {"policies[].replan_every"}
    # ... and the obstacle maps (tested in tests/sim/test_maps.py)
    new |= {"map", "obstacles", "obstacles[].vertices"}
    new |= {f"map.{k}" for k in ("file", "resolution", "origin", "occupied_threshold")}
    # The SE(2) robot's own keys (tests/sim/config/test_robot_types.py gives each).
    new |= {f"robot.{k}" for k in ("turn_rates", "heading_weight", "path_samples")}
    # Issue 11: the field of view and the nonlinear sensor types' keys.
    new |= {"sensor.field_of_view", "sensor.min_range"}
    new |= {f"sensor.{c}_sigma{i}" for c in ("range", "bearing") for i in (0, 1)}
    # Several targets (tests/sim/test_several_targets.py gives each).
    new |= {"target.weight"} | {k.path for k in iter_keys(Scenario) if k.path.startswith("targets")}
    # The targets listed: [target] may hold its own inputs table (the same keys as [inputs]).
    new |= {k.path for k in iter_keys(Scenario) if k.path.startswith("target.inputs")}
    # Teams (tests/sim/test_team_scenarios.py gives each).
    new |= {"robot.name", "robot.radius"}
    # Recorded trajectories (tests/sim/test_recorded_targets.py gives each).
    new |= {f"target.{k}" for k in ("trajectory", "trajectories", "crs")}
    # Every robot may carry its own sensor, [robot] too (the keys of [sensor]).
    new |= {k.path for k in iter_keys(Scenario) if k.path.startswith("robot.sensor")}
    new |= {k.path for k in iter_keys(Scenario) if k.path.startswith("robots")}
    # The memory budget (tests/test_budget.py gives it).
    new |= {"planner.memory"}
    # The keys of the target types after the paper's (each type's tests give them).
    new |= {
        f"target.{name}"
        for t in TARGETS
        if t != "constant_velocity"
        for name, _, _ in target_section(t).model_keys
    }
    # A policy's allow_unstable (tests/sim/test_unstable_filter.py gives it).
    new |= {"policies[].allow_unstable"}
    assert {k.path for k in iter_keys(Scenario)} - new <= given


def test_anytime_alias_options_warn_and_are_stored_under_the_current_name() -> None:
    with pytest.warns(DeprecationWarning) as record:
        s = load_scenario(DATA / "every_key.toml")
    assert sorted(str(w.message).split(":")[0] for w in record) == [
        "policies[4].options.delta",
        "policies[4].options.epsilon",
    ]
    opts = dict(s.policy("anytime").options)
    assert opts["initial_epsilon"] == 2.0 and opts["initial_delta"] == 8.0
    assert "epsilon" not in opts
