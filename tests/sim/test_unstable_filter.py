"""A policy whose unknown-input filter cannot converge with the sensor (as many measurements
as unknown inputs, an error eigenvalue of modulus 1) is refused before anything runs, by the
one check of ``infoacq run``, ``infoacq plan`` and ``build_world``; ``allow_unstable = true``
makes it a warning."""

from __future__ import annotations

import subprocess
import sys
import warnings
from pathlib import Path

import pytest

from infoacq.errors import ModelError
from infoacq.sim.config import builtin_scenario, dump_toml, scenario_from_dict
from infoacq.sim.world import build_world, check_runnable

from ..corpus2.cases import shipped


def _range_bearing_uif(**policy: object) -> dict[str, object]:
    data = shipped("range-bearing")
    data["policies"] = [{"name": "uif-rvi", "method": "rvi", "filter": "uif", **policy}]
    return data


def test_the_pair_is_refused_naming_the_policy_the_eigenvalue_and_the_fixes() -> None:
    scenario = scenario_from_dict(_range_bearing_uif())
    with pytest.raises(ModelError) as info:
        check_runnable(scenario)
    message = str(info.value)
    assert message.startswith("policy 'uif-rvi' (filter 'uif'): ")
    assert "eigenvalue -1" in message and '"kalman"' in message
    assert "allow_unstable = true" in message and "\n" not in message
    with pytest.raises(ModelError, match="cannot converge"):
        build_world(scenario)


def test_a_predictor_is_judged_too() -> None:
    data = _range_bearing_uif()
    data["policies"] = [{"name": "p", "method": "rvi", "filter": "kalman", "predictor": "uif"}]
    with pytest.raises(ModelError, match=r"^policy 'p' \(predictor 'uif'\): .*cannot converge"):
        check_runnable(scenario_from_dict(data))


def test_allow_unstable_warns_and_runs() -> None:
    scenario = scenario_from_dict(_range_bearing_uif(allow_unstable=True))
    with pytest.warns(UserWarning, match=r"policy 'uif-rvi'.*cannot converge.*run anyway"):
        check_runnable(scenario)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        build_world(scenario)


@pytest.mark.parametrize("name", ["paper", "small", "two-targets", "team-2", "range-bearing"])
def test_shipped_scenarios_pass_without_a_warning(name: str) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_runnable(builtin_scenario(name))


def test_infoacq_plan_refuses_in_one_line(tmp_path: Path) -> None:
    path = tmp_path / "rb.toml"
    path.write_text(dump_toml(_range_bearing_uif()), encoding="utf-8")
    out = subprocess.run(
        [sys.executable, "-m", "infoacq", "plan", str(path)], capture_output=True, text=True
    )
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "cannot converge" in lines[0], out.stderr
