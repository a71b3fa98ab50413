"""Refusals come before ``--out`` is touched, and a run that fails mid-study says the study
resumes.

A node budget the exhaustive search must refuse (``node_budget = 1``, or a horizon-8 tree
over the default budget) is decided by the file: its tree has ``m_r + … + m_r^N`` nodes,
checked against the planner itself here (the smallest budget named plans, one node fewer is
refused). A robot the obstacles trap after one step is decided by the world: the study
checks every run's start before it starts, by the condition the planners refuse on (checked
against the breadth-first reachable sets). Each is one line on stderr, exit 2, and ``--out``
as it was (absent, or an empty folder). A run that really fails mid-study leaves a study
that resumes, and the message says so.
"""

from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from infoacq.cli import main
from infoacq.errors import ModelError, PlanningError
from infoacq.planning import plan
from infoacq.planning.reachable_sets import reachable_states
from infoacq.sim.scenario import scenario_from_dict
from infoacq.sim.study import run_study
from infoacq.sim.world import initial_problem, obstacle_map, robot_model
from tests.helpers import assert_identical, tiny_scenario

EXHAUSTIVE = """
name = "exhaustive"
[target]
y0 = [0.0, 0.0, 1.0, 0.0]
[robot]
start = [[-6.0, 2.0, 0.0, 0.0]]
[planner]
horizon = {horizon}
[[policies]]
name = "exhaustive"
method = "exhaustive"
filter = "kalman"
{options}
[study]
runs = 2
steps = 3
"""

# An SE(2) robot that cannot stand still, in a room 2.6 m wide: every first move (1 or 2 m,
# straight or turning at 60 deg/s) stays inside, every second one hits a wall.
ROOM = """
name = "room"
[target]
y0 = [0.5, 0.0, 0.2, 0.0]
Sigma0 = 0.09
[robot]
type = "se2"
speeds = [1.0, 2.0]
turn_rates = [-60.0, 0.0, 60.0]
start = [[0.0, 0.0, 0.0]]
[sensor]
type = "range_bearing"
max_range = 15.0
[[obstacles]]
vertices = [[-2.0, -2.0], [2.0, -2.0], [2.0, -1.3], [-2.0, -1.3]]
[[obstacles]]
vertices = [[-2.0, 1.3], [2.0, 1.3], [2.0, 2.0], [-2.0, 2.0]]
[[obstacles]]
vertices = [[-2.0, -2.0], [-1.3, -2.0], [-1.3, 2.0], [-2.0, 2.0]]
[[obstacles]]
vertices = [[1.3, -2.0], [2.0, -2.0], [2.0, 2.0], [1.3, 2.0]]
[planner]
horizon = {horizon}
[[policies]]
name = "greedy"
method = "greedy"
filter = "kalman"
[study]
runs = 2
steps = 3
"""


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "scenario.toml"
    path.write_text(text)
    return path


def _refused(capsys: pytest.CaptureFixture[str], config: Path, out: Path, *extra: str) -> str:
    """``infoacq run config --out out``: exit 2 with one line on stderr, and ``out`` as it
    was before (absent, or the empty folder it was)."""
    existed = out.exists()
    status = main(["run", str(config), "--out", str(out), "--workers", "1", "--quiet", *extra])
    captured = capsys.readouterr()
    assert status == 2, captured
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("infoacq: error: "), captured.err
    assert "Traceback" not in captured.err
    if existed:
        assert out.is_dir() and not any(out.iterdir()), sorted(out.iterdir())
    else:
        assert not out.exists()
    return lines[0].removeprefix("infoacq: error: ")


def _tree_nodes(scenario: Any) -> tuple[int, int]:
    """``(m_r, nodes)``: the robot's controls with distinct successors, counted by stepping
    it from its start, and its full tree's nodes ``m_r + … + m_r^N``."""
    problem = initial_problem(scenario, scenario.policy_names[0], 0)
    successors = problem.robot.step(problem.x0) + 0.0
    m_r = len(np.unique(successors, axis=0))
    return m_r, sum(m_r**k for k in range(1, problem.horizon + 1))


@pytest.mark.parametrize("out_exists", [False, True])
def test_a_node_budget_below_the_tree_is_refused_with_the_smallest_that_works(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], out_exists: bool
) -> None:
    text = EXHAUSTIVE.format(horizon=3, options="options = { node_budget = 1 }")
    config = _write(tmp_path, text)
    out = tmp_path / "out"
    if out_exists:
        out.mkdir()
    message = _refused(capsys, config, out)
    scenario = scenario_from_dict(tomllib.loads(EXHAUSTIVE.format(horizon=3, options="")))
    _, need = _tree_nodes(scenario)
    assert message.startswith("policies[0].options.node_budget: 1 is below the"), message
    assert f"set node_budget = {need} or more" in message
    # The planner agrees: the named budget plans, one node fewer is refused.
    problem = initial_problem(scenario, "exhaustive", 0)
    assert plan(problem, "exhaustive", node_budget=need, certify=False).stats.nodes_expanded
    with pytest.raises(PlanningError, match="node_budget"):
        plan(problem, "exhaustive", node_budget=need - 1, certify=False)


def test_an_exhaustive_horizon_over_the_default_budget_is_refused_at_load(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    config = _write(tmp_path, EXHAUSTIVE.format(horizon=8, options=""))
    message = _refused(capsys, config, tmp_path / "out")
    scenario = scenario_from_dict(tomllib.loads(EXHAUSTIVE.format(horizon=2, options="")))
    m_r, _ = _tree_nodes(scenario)
    need = sum(m_r**k for k in range(1, 9))
    fits = max(n for n in range(1, 9) if sum(m_r**k for k in range(1, n + 1)) <= 2_000_000)
    assert message.startswith("planner.horizon: an exhaustive plan of horizon 8 has"), message
    assert f"node_budget = {need} " in message and f"shorten the horizon to {fits}" in message
    # At its default budget the planner itself refuses that tree (before expanding it).
    problem = dataclasses.replace(initial_problem(scenario, "exhaustive", 0), horizon=8)
    with pytest.raises(PlanningError, match=f"needs up to {need:,} nodes but node_budget is"):
        plan(problem, "exhaustive", certify=False)


@pytest.mark.parametrize("out_exists", [False, True])
def test_a_robot_trapped_at_depth_two_is_refused_before_the_study_starts(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], out_exists: bool
) -> None:
    config = _write(tmp_path, ROOM.format(horizon=3))
    out = tmp_path / "out"
    if out_exists:
        out.mkdir()
    message = _refused(capsys, config, out)
    assert message.startswith("robot.start[0]: the obstacles trap the robot"), message
    assert "of run 0: every path of 2 steps from it is blocked" in message
    assert "policy 'greedy' plans 3 steps (planner.horizon)" in message
    assert "set a horizon of at most 1" in message
    # The world: one step is free from the start, none after it (breadth-first sets).
    scenario = scenario_from_dict(tomllib.loads(ROOM.format(horizon=3)))
    robot, obstacles = robot_model(scenario), obstacle_map(scenario)
    layers = reachable_states(robot, np.zeros(3), 2, obstacles=obstacles)
    assert len(layers[0]) > 0 and len(layers[1]) == 0


def test_a_run_that_fails_mid_study_says_that_the_study_resumes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Horizon 1 in the room: the start's check passes (one step is free), the first plan
    moves the robot, and the second plan finds every move blocked: run 0 fails mid-run."""
    config = _write(tmp_path, ROOM.format(horizon=1))
    out = tmp_path / "out"
    for _ in range(2):  # re-running resumes the study (and fails the same way)
        status = main(["run", str(config), "--out", str(out), "--workers", "1", "--quiet"])
        err = capsys.readouterr().err.strip().splitlines()
        assert status == 2 and len(err) == 1, err
        assert err[0].startswith("infoacq: error: run 0 failed: no path of 1 steps"), err
        assert f"the study in {out} stays resumable (no run had finished)" in err[0]
        assert err[0].endswith("re-running the same command resumes it")
        assert (out / "scenario.toml").is_file()


def _fails_at_run_1(scenario: Any, policy: str, run_index: int) -> Any:
    from infoacq.sim.episode import run_episode

    if run_index == 1:
        raise ModelError("a model refused its numbers (a test)")
    return run_episode(scenario, policy, run_index)


@pytest.mark.slow
def test_after_a_failed_run_the_study_resumes_from_the_saved_runs(tmp_path: Path) -> None:
    out = tmp_path / "study"
    with pytest.raises(ModelError) as info:
        run_study(tiny_scenario(), out, workers=1, progress=False, episode=_fails_at_run_1)
    message = str(info.value)
    assert message.startswith("run 1 failed: a model refused its numbers (a test); the study")
    assert "stays resumable (its 1 finished runs are saved)" in message
    resumed = run_study(tiny_scenario(), out, workers=1, progress=False)
    assert resumed.runs_reused == 1 and resumed.runs_computed == 2
    fresh = run_study(tiny_scenario(), tmp_path / "fresh", workers=1, progress=False)
    assert_identical(resumed.dataset, fresh.dataset)
