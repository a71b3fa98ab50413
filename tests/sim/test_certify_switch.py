"""The certificate can be switched off: ``[planner] certify`` / ``policies[].certify`` reach the
episode's controller (``lower_bound`` NaN, everything else unchanged), and ``infoacq plan
--no-certify`` prints no bound."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from infoacq.cli import main as cli_main
from infoacq.errors import ConfigError
from infoacq.sim.episode import ARRAY_FIELDS, run_episode
from infoacq.sim.scenario import Scenario, builtin_scenario, scenario_from_dict, with_overrides

STEPS = 4


@pytest.fixture(scope="module")
def small() -> Scenario:
    return with_overrides(builtin_scenario("small"), steps=STEPS, horizon=2)


def test_certify_defaults_to_true_and_a_policy_inherits_or_overrides_it(small: Scenario) -> None:
    assert all(small.policy(p).certify for p in small.policy_names)
    off = with_overrides(small, **{"planner.certify": False})
    assert not any(off.policy(p).certify for p in off.policy_names)
    data = off.to_dict()
    data["policies"][0]["certify"] = True
    mixed = scenario_from_dict(data)
    first, *rest = mixed.policy_names
    assert mixed.policy(first).certify
    assert not any(mixed.policy(p).certify for p in rest)


def test_the_default_is_left_out_of_the_saved_configuration(small: Scenario) -> None:
    # An output folder written before the key existed stays resumable.
    assert "certify" not in small.to_dict().get("planner", {})
    assert (
        with_overrides(small, **{"planner.certify": False}).to_dict()["planner"]["certify"] is False
    )


def test_certify_must_be_a_boolean(small: Scenario) -> None:
    with pytest.raises(ConfigError, match="certify"):
        with_overrides(small, **{"planner.certify": "no"})


def test_an_uncertified_episode_has_nan_bounds_and_the_same_trajectory(small: Scenario) -> None:
    off = with_overrides(small, **{"planner.certify": False})
    for name in small.policy_names:
        on_ep = run_episode(small, name, 0)
        off_ep = run_episode(off, name, 0)
        assert np.all(np.isfinite(on_ep.lower_bound))
        assert np.all(on_ep.lower_bound <= on_ep.planned_cost)
        assert np.all(np.isnan(off_ep.lower_bound))
        for field in ARRAY_FIELDS:
            if field in ("lower_bound", "plan_seconds"):
                continue
            a, b = getattr(on_ep, field), getattr(off_ep, field)
            assert np.array_equal(a, b, equal_nan=True), field


def test_plan_no_certify_prints_no_bound(
    small: Scenario, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "s.toml"
    small.to_toml(path)
    assert cli_main(["plan", str(path), "--json"]) == 0
    certified = json.loads(capsys.readouterr().out)
    assert cli_main(["plan", str(path), "--json", "--no-certify"]) == 0
    bare = json.loads(capsys.readouterr().out)
    assert certified["lower_bound"] is not None and math.isfinite(certified["lower_bound"])
    assert bare["lower_bound"] is None and bare["gap_certificate"] is None
    assert bare["controls"] == certified["controls"]
    assert cli_main(["plan", str(path), "--no-certify"]) == 0
    assert "lower bound" not in capsys.readouterr().out


def test_plan_follows_the_scenarios_certify_setting(
    small: Scenario, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "off.toml"
    with_overrides(small, **{"planner.certify": False}).to_toml(path)
    assert cli_main(["plan", str(path), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["lower_bound"] is None
