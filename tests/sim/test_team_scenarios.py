"""Teams in scenarios (``[[robots]]``): keys, refusals, draws, the fused filter, results.

References: the one-robot scenario's own draws (a further robot must not change them), the
information form of the Kalman update written here (``Σ⁺⁻¹ = P⁻¹ + Σ_r C_rᵀ R_r⁻¹ C_r``: the
team's stacked update in its other form, each robot's measurement under its own detection),
the models' formulas recomputed robot by robot, and the distance between starts.
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path
from typing import Any, cast

import matplotlib
import numpy as np
import pytest

from infoacq.errors import ConfigError, ModelError
from infoacq.models.team import TeamRobot, TeamSensor
from infoacq.planning import plan
from infoacq.plots import plot_trajectory, save_figures
from infoacq.sim.episode import run_episode
from infoacq.sim.scenario import Scenario, scenario_from_dict
from infoacq.sim.study import run_study
from infoacq.sim.world import (
    build_world,
    check_runnable,
    initial_problem,
    problem_at,
    robot_model,
    robot_streams,
    run_streams,
    sensor_model,
    target_model,
)
from infoacq.sim.world.starts import _robot_start

matplotlib.use("Agg")

BASE = """
name = "team"
[target]
y0 = [0.0, 0.0, 1.0, 0.0]
[inputs]
steps = [3]
accelerations = [[0.0, 1.0]]
[robot]
name = "west"
start = [[-4.0, 0.0]]
[sensor]
max_range = 9.0
[[robots]]
name = "east"
start = [[12.0, 8.0]]
[robots.sensor]
max_range = 3.0
[planner]
horizon = 2
[[policies]]
name = "cd-kalman"
method = "coordinate_descent"
filter = "kalman"
[[policies]]
name = "joint"
method = "rvi"
[study]
runs = 2
steps = 12
seed = 5
"""


def scenario(text: str = BASE, **changes: Any) -> Scenario:
    data = tomllib.loads(text)
    for path, value in changes.items():
        *head, last = path.split(".")
        table: Any = data
        for part in head:
            table = table[int(part)] if part.isdigit() else table.setdefault(part, {})
        if value is None:
            table.pop(last, None)
        else:
            table[last] = value
    return scenario_from_dict(data)


# ---- keys ----------------------------------------------------------------------------------


def test_robots_build_a_team_with_names_and_own_sensors() -> None:
    s = scenario()
    team, sensor = robot_model(s), sensor_model(s)
    assert isinstance(team, TeamRobot) and isinstance(sensor, TeamSensor)
    assert team.names == s.robot_names == ("west", "east")
    assert [m.max_range for m in sensor.sensors] == [9.0, 3.0]  # type: ignore[attr-defined]
    assert team.state_dim == 8 and sensor.n_z == 8  # the paper's sensor sees the full state


def test_a_robot_without_a_sensor_table_carries_the_scenario_sensor() -> None:
    s = scenario(**{"robots.0.sensor": None})
    assert s.sensor_configs[1] == s.sensor
    assert sensor_model(s).sensors[1].max_range == 9.0  # type: ignore[attr-defined]


def test_a_team_round_trips_through_its_resolved_form() -> None:
    s = scenario()
    data = s.to_dict()
    assert [r["name"] for r in data["robots"]] == ["east"] and data["robot"]["name"] == "west"
    assert scenario_from_dict(data) == s
    assert scenario_from_dict(tomllib.loads(s.to_toml())) == s


def test_a_one_robot_scenario_writes_no_new_keys() -> None:
    s = scenario(**{"robots": None, "robot.name": None})
    data = s.to_dict()
    assert "robots" not in data and "name" not in data["robot"] and "radius" not in data["robot"]
    assert not isinstance(robot_model(s), TeamRobot)


def test_a_further_robot_may_be_of_another_type() -> None:
    s = scenario(**{"robots.0.type": "se2", "robots.0.start": [[12.0, 8.0, 0.0]]})
    team = robot_model(s)
    assert isinstance(team, TeamRobot)
    assert [type(r).__name__ for r in team.robots] == ["SpeedHeadingRobot", "SE2Robot"]
    assert team.state_dim == 4 + 3


# ---- refusals ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"robots.0.name": "west"}, r"robots\[0\]\.name: 'west' is already the name of \[robot\];"),
        ({"robots.0.name": None}, r"robots\[0\]\.name: required key is missing; give each"),
        ({"robots.0.speed": 1.0}, r"robots\[0\]\.speed: unknown key \(did you mean speeds\?\)"),
        ({"robots.0.start": [[-4.2, 0.3]]}, r"robots\[0\]\.start\[0\]: .* lies inside \[robot\]"),
        ({"robots.0.radius": -1.0}, r"robots\[0\]\.radius: must be"),
        ({"robots.0.sensor.max_range": -1.0}, r"robots\[0\]\.sensor\.max_range: must be"),
        ({"policies.0.reacquire": True}, r"policies\[0\]\.reacquire: the re-acquisition search"),
    ],
)
def test_bad_teams_are_refused_in_one_line(changes: dict[str, Any], message: str) -> None:
    with pytest.raises(ConfigError, match=message) as info:
        scenario(**changes)
    assert "\n" not in str(info.value)


def test_a_third_robot_with_the_name_of_the_second_is_refused() -> None:
    text = BASE + '[[robots]]\nname = "east"\nstart = [[0.0, 8.0]]\n'
    with pytest.raises(ConfigError, match=r"robots\[1\]\.name: 'east' is already the name of"):
        scenario(text)


def test_a_robot_starting_in_an_obstacle_is_refused() -> None:
    text = BASE + "[[obstacles]]\nvertices = [[11.0, 7.0], [13.0, 7.0], [13.0, 9.0], [11.0, 9.0]]\n"
    with pytest.raises(ConfigError, match=r"robots\[0\]\.start\[0\]: .* lies in an obstacle"):
        scenario(text)


def test_starts_overlapping_only_in_a_later_run_are_refused() -> None:
    # run 1 puts east on west's second start: refused before anything runs
    with pytest.raises(ConfigError, match=r"robots\[0\]\.start\[1\]: .* of run 1 lies inside"):
        scenario(**{"robot.start": [[-4.0, 0.0], [2.0, 2.0]], "robots.0.start": [[12, 8], [2, 2]]})


def test_a_team_too_large_to_plan_jointly_is_refused_with_its_size() -> None:
    extra = "".join(
        f'[[robots]]\nname = "r{i}"\nstart = [[{3.0 * i}, 9.0]]\n' for i in range(3, 5)
    )  # four paper robots: 12^4 = 20,736 joint controls
    with pytest.raises(ConfigError) as info:
        scenario(BASE + extra)
    msg = str(info.value)
    assert msg.startswith("policies[1].method: 'rvi' plans the team of 4 robots jointly")
    assert "20,736 joint controls" in msg and 'use method = "coordinate_descent"' in msg
    assert "nodes over horizon 2" in msg
    ok = scenario(BASE + extra, **{"policies.1.method": "coordinate_descent"})
    assert ok.robot_count == 4


def _coordinate_descent_team(robots: int) -> str:
    """:data:`BASE` with ``robots`` paper robots (12 controls each), coordinate descent only."""
    extra = "".join(
        f'[[robots]]\nname = "r{i}"\nstart = [[{3.0 * i}, 9.0]]\n' for i in range(3, robots + 1)
    )
    joint = '[[policies]]\nname = "joint"\nmethod = "rvi"\n'
    return (BASE + extra).replace(joint, "")


def test_the_largest_team_whose_joint_index_fits_plans_and_one_more_is_refused() -> None:
    """A team's control is named by its joint index, an int64: 12^17 < 2^63 − 1 < 12^18.
    17 robots plan by coordinate descent; 18 and 50 are refused at load in one line
    (they were a ValueError traceback from ravel_multi_index, and from xarray)."""
    assert 12**17 <= np.iinfo(np.intp).max < 12**18  # the limit, by hand
    ok = scenario(_coordinate_descent_team(17))
    problem = initial_problem(ok, "cd-kalman", 0)
    result = plan(problem, "coordinate_descent")
    assert result.controls.shape == (2,)
    per_robot = problem.robot.robot_controls(result.controls)
    assert per_robot.shape == (2, 17) and np.all((per_robot >= 0) & (per_robot < 12))
    for robots in (18, 50):
        with pytest.raises(ConfigError) as info:
            scenario(_coordinate_descent_team(robots))
        msg = str(info.value)
        assert msg.startswith(f"robots: a team of {robots} robots has ") and "\n" not in msg
        assert f"(12^{robots}), more than a joint control index holds" in msg
        assert msg.endswith("use at most 17 of these robots")
    robots = cast(TeamRobot, robot_model(ok)).robots
    with pytest.raises(ModelError, match="use at most 17 of these robots"):
        TeamRobot(robots + robots[:1], tuple(f"r{i}" for i in range(18)))


# ---- draws ---------------------------------------------------------------------------------


def test_adding_a_robot_leaves_the_first_robots_draws_unchanged() -> None:
    team = scenario()
    alone = scenario(**{"robots": None})
    for run in range(2):
        a, t = build_world(alone).draw(run), build_world(team).draw(run)
        np.testing.assert_array_equal(t.start[:4], a.start)
        np.testing.assert_array_equal(t.targets[0].target, a.targets[0].target)
        np.testing.assert_array_equal(t.targets[0].noise[:, :4], a.targets[0].noise)
        np.testing.assert_array_equal(t.targets[0].estimate0, a.targets[0].estimate0)
        # the further robot's measurement noise is its own stream's
        own = robot_streams(team.study.seed, run, 1).measurement.standard_normal((12, 1, 4))
        np.testing.assert_array_equal(t.targets[0].noise[:, 4:], own[:, 0])


def test_random_team_starts_keep_the_robots_apart() -> None:
    around = {"around_target": True, "min_distance": 1.0, "max_distance": 2.0}
    s = scenario(
        **{
            "robot.start": around,
            "robots.0.start": around,
            "robots.0.radius": 1.2,
            "study.runs": 40,
        }
    )
    world = build_world(s, policies=())
    gaps = []
    for run in range(40):
        x = world.draw(run).start
        gaps.append(float(np.hypot(*(x[:2] - x[4:6]))))
        # robot 1's start is the one-robot scenario's (its own stream)
        g = run_streams(s.study.seed, run).start
        alone = _robot_start(s, 0, run, g, [])
        np.testing.assert_array_equal(x[:4], alone)
    assert min(gaps) >= 0.5 + 1.2
    assert max(gaps) <= 4.0


# ---- the closed loop -----------------------------------------------------------------------


def _information_form_kalman(s: Scenario, result: Any) -> tuple[np.ndarray, np.ndarray]:
    """The Kalman filter of the episode in information form, each robot's reading under
    its own detection report and its own sensor's miss rules (``report_out_of_range``,
    ``miss``)."""
    team, sensor = robot_model(s), sensor_model(s)
    assert isinstance(team, TeamRobot) and isinstance(sensor, TeamSensor)
    rules = [(c.report_out_of_range, c.miss) for c in s.sensor_configs]
    target = target_model(s)
    y, S = result.estimate[0, 0].copy(), result.Sigma[0, 0].copy()  # the one target
    for k in range(result.steps):
        A, _, Q = target.matrices(k)
        y_pred, P = A @ y, A @ S @ A.T + Q
        info, vector = np.linalg.inv(P), np.zeros(4)
        x1, y_true = result.robot[k + 1], result.target[k + 1, 0]
        for r, (own, rows) in enumerate(
            zip(sensor.sensors, sensor.measurement_slices, strict=True)
        ):
            xr = x1[team.state_slices[r]]
            C = own.observation_matrix(xr, y_pred)
            report, miss = rules[r]
            z = result.measurements[k, 0, rows]  # the team's readings side by side
            if not report:
                R = own.noise_covariance(xr, y_pred)
            elif own.detects(xr, y_true):
                R = own.noise_covariance(xr, own.detected_state(xr, y_pred))
            else:
                R = own.miss_covariance(xr)
                z = own.measurement(xr, y_pred) if miss == "predict" else z
            Ri = np.linalg.inv(R)
            info += C.T @ Ri @ C
            vector += C.T @ Ri @ (z - C @ y_pred)
        S = np.linalg.inv(info)
        y = y_pred + S @ vector
        np.testing.assert_allclose(S, result.Sigma[k + 1, 0], rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(y, result.estimate[k + 1, 0], rtol=1e-9, atol=1e-9)
    return y, S


@pytest.mark.parametrize(
    "rules",
    [{}, {"robots.0.sensor.miss": "measure"}, {"robots.0.sensor.report_out_of_range": False}],
    ids=["predict", "measure", "unreported"],
)
def test_one_filter_fuses_every_robots_measurement_with_misses_per_robot(
    rules: dict[str, Any],
) -> None:
    s = scenario(**rules)
    result = run_episode(s, "cd-kalman", 0)
    team, sensor = robot_model(s), sensor_model(s)
    assert isinstance(team, TeamRobot) and isinstance(sensor, TeamSensor)
    each = np.array(
        [sensor.detects_each(result.robot[k + 1], result.target[k + 1, 0]) for k in range(12)]
    )
    # the run has steps where exactly one robot detects: misses are per robot
    assert (each[:, 0] != each[:, 1]).any()
    np.testing.assert_array_equal(result.in_range[:, 0], each.any(axis=1))  # any robot
    _information_form_kalman(s, result)


def test_the_team_moves_by_each_robots_own_control() -> None:
    s = scenario()
    result = run_episode(s, "joint", 1)
    team = robot_model(s)
    assert isinstance(team, TeamRobot)
    for k in range(12):
        u = int(result.controls[k])
        np.testing.assert_array_equal(result.robot[k + 1], team.step(result.robot[k])[u])
        own = team.robot_controls(u)
        np.testing.assert_array_equal(result.control_values[k], team.control_values(own))


def test_the_first_plan_is_the_planners_plan_of_the_team_problem() -> None:
    s = scenario()
    result = run_episode(s, "cd-kalman", 0)
    y0, Sigma0 = result.estimate[0, 0], result.Sigma[0, 0]  # the one target
    problem = problem_at(s, result.robot[0], y0, Sigma0, 0, "cd-kalman")
    pol = s.policy("cd-kalman")
    first = plan(problem, "coordinate_descent", certify=pol.certify, **pol.plan_options())
    assert int(first.controls[0]) == int(result.controls[0])
    assert float(first.cost) == pytest.approx(float(result.planned_cost[0]), rel=1e-12)


# ---- results and figures -------------------------------------------------------------------


@pytest.mark.slow
def test_a_team_study_records_each_robot_and_draws_every_path(tmp_path: Path) -> None:
    s = scenario(**{"study.steps": 5})
    out = tmp_path / "study"
    ds = run_study(s, out).dataset
    save_figures(ds, out / "figures", formats=("png",))
    team = json.loads(ds.attrs["team_json"])
    assert [(r["name"], r["offset"]) for r in team] == [("west", 0), ("east", 4)]
    names = [str(v) for v in ds["robot_state"].values]
    own = list(robot_model(s).robots[0].state_names)  # type: ignore[attr-defined]
    assert names == [f"west.{n}" for n in own] + [f"east.{n}" for n in own]
    assert ds["robot"].shape[-1] == 8
    assert (out / "figures" / "trajectory.png").is_file()
    from matplotlib import pyplot as plt

    fig, ax = plt.subplots()
    plot_trajectory(ax, ds, run=0)
    drawn = [line for line in ax.get_lines() if len(line.get_xdata()) == 6]
    states = ds["robot"].isel(run=0).values  # (policy, T + 1, 8)
    expected = [states[p, :, o : o + 2] for p in range(2) for o in (0, 4)]
    for path in expected:
        assert any(
            np.array_equal(np.c_[line.get_xdata(), line.get_ydata()], path) for line in drawn
        )
    assert {t.get_text() for t in ax.texts} >= {"west", "east"}
    plt.close(fig)


def test_infoacq_plan_prints_each_robots_control(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from infoacq.cli import main
    from infoacq.sim.world import initial_problem

    path = tmp_path / "team.toml"
    path.write_text(BASE, encoding="utf-8")
    assert main(["plan", str(path), "--method", "coordinate_descent"]) == 0
    lines = capsys.readouterr().out.splitlines()
    s = scenario()
    pol = s.policy("cd-kalman")
    expected = plan(initial_problem(s, pol, 0), pol.method, **pol.plan_options())
    team = robot_model(s)
    assert isinstance(team, TeamRobot)
    for k, u in enumerate(expected.controls):
        line = next(t for t in lines if t.strip().startswith(f"u_{k} ="))
        own = team.robot_controls(int(u))
        words = [team.robots[r].describe_control(int(c)) for r, c in enumerate(own)]  # type: ignore[attr-defined]
        assert line.endswith(f"west: {words[0]}; east: {words[1]}")


def test_verify_refuses_a_team_in_one_line() -> None:
    from infoacq.errors import ModelError
    from infoacq.sim.verification import verify_scenario

    with pytest.raises(ModelError, match=r"for one robot, but the scenario has a team of 2"):
        verify_scenario(scenario(), samples=1)


def test_a_team_scenario_pickles_for_worker_processes() -> None:
    import pickle

    s = scenario(**{"robots.0.type": "se2", "robots.0.start": [[12.0, 8.0, 0.0]]})
    back = pickle.loads(pickle.dumps(s))
    assert back == s and type(back.robots[0]) is type(s.robots[0])
    assert robot_model(back).names == ("west", "east")  # type: ignore[attr-defined]


def test_bearing_robots_that_see_the_input_together_run_with_the_unknown_input_filter() -> None:
    from infoacq.errors import ModelError

    bearing = {"type": "bearing"}
    changes = {
        "sensor": bearing,
        "robots.0.sensor": None,
        "robots.0.start": [[6.0, 5.0]],
        # two bearings are as many readings as inputs: the filter cannot converge with them
        # (tests/sim/test_unstable_filter.py), so the policy insists
        "policies": [
            {"name": "cd", "method": "coordinate_descent", "filter": "uif", "allow_unstable": True}
        ],
        "study.steps": 3,
    }
    team = scenario(**changes)
    with pytest.warns(UserWarning, match="cannot converge"):
        check_runnable(team)  # the robots apart: two bearings see the 2-D input
    result = run_episode(team, "cd", 0)
    assert np.isfinite(result.logdet).all()
    with pytest.raises(ModelError, match=r"not observable|cannot see"):
        check_runnable(scenario(**changes, robots=None))


@pytest.mark.parametrize("report", [True, False])
def test_the_reference_rescoring_takes_each_robots_detection_and_rules(report: bool) -> None:
    from infoacq.sim.reference import sensor_noise_along_path

    s = scenario(**{"robots.0.sensor.report_out_of_range": report})
    result = run_episode(s, "cd-kalman", 0)
    world = build_world(s, policies=())
    sensor = world.sensor
    assert isinstance(sensor, TeamSensor)
    x, y = result.robot[1:], result.target[1:, 0]  # the one target
    each = sensor.detects_each(x, y)
    assert (each[:, 0] != each[:, 1]).any()  # one robot detects while the other misses
    C, R = sensor_noise_along_path(sensor, x, y, each, miss_rules=world.miss_rules)
    team = sensor.team
    for k in range(len(x)):
        np.testing.assert_array_equal(C[k], sensor.observation_matrix(x[k], y[k]))
        for r, (own, rows) in enumerate(
            zip(sensor.sensors, sensor.measurement_slices, strict=True)
        ):
            xr, rules = x[k, team.state_slices[r]], world.miss_rules[r]
            if not rules[0]:
                expected = own.noise_covariance(xr, y[k])
            elif each[k, r]:
                expected = own.noise_covariance(xr, own.detected_state(xr, y[k]))
            else:
                expected = own.miss_covariance(xr)
            np.testing.assert_array_equal(R[k, rows, rows], expected)
            others = np.ones(sensor.n_z, dtype=bool)
            others[rows] = False
            assert not R[k][rows][:, others].any()
    with pytest.raises(ConfigError, match=r"detected \(\.\.\., T, 2\)"):
        sensor_noise_along_path(sensor, x, y, each.any(axis=1))


def test_explicit_starts_are_placed_before_random_ones() -> None:
    # robot 1 random close to the target, robot 2 explicit inside that annulus: robot 1 is
    # drawn apart from robot 2 in every run (before, a run could fail partway)
    around = {"around_target": True, "min_distance": 0.0, "max_distance": 3.0}
    s = scenario(**{"robot.start": around, "robots.0.start": [[2.5, 0.0]], "study.runs": 30})
    world = build_world(s, policies=())
    for run in range(30):
        x = world.draw(run).start
        np.testing.assert_array_equal(x[4:6], [2.5, 0.0])
        assert float(np.hypot(*(x[:2] - x[4:6]))) >= 1.0


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"robots.0.start": [[1e200, 0.0]]}, r"^robots\[0\]\.start\[0\]: "),
        ({"robots.0.speeds": [0.0, 1e200]}, r"^robots\[0\]\.speeds: "),
        ({"robots.0.sensor.out_of_range_variance": 1e300}, r"^robots\[0\]\.sensor\.out_of_range"),
        ({"robots.0.name": ""}, r"^robots\[0\]\.name: '' cannot name a robot"),
        ({"robots.0.name": "a.b"}, r"^robots\[0\]\.name: 'a\.b' cannot name a robot"),
        ({"robots.0.sensor.field_of_view": 90.0}, r"^robots\[0\]\.sensor\.field_of_view"),
        ({"robots.0.speeds": [-1.0, 1.0]}, r"^robots\[0\]\.speeds: must be >= 0"),
    ],
)
def test_further_robots_numbers_and_names_are_checked_at_load(
    changes: dict[str, Any], message: str
) -> None:
    with pytest.raises(ConfigError, match=message) as info:
        scenario(**changes)
    msg = str(info.value)
    assert "\n" not in msg and "sensor.sensor" not in msg and ": robot." not in msg


def test_a_further_robots_start_annulus_covered_by_a_cloud_is_refused_at_load() -> None:
    text = BASE + '[[clouds]]\nshape = "disc"\ncenter = [0.0, 0.0]\nradius = 50.0\n'
    around = {"around_target": True, "min_distance": 1.0, "max_distance": 5.0}
    with pytest.raises(ConfigError, match=r"^robots\[0\]\.start: only 0\.00% of the annulus"):
        scenario(text, **{"robots.0.start": around})


def test_adding_a_target_leaves_the_further_robots_noise_of_the_first_unchanged() -> None:
    one = scenario()
    two = scenario(BASE + "[[targets]]\ny0 = [5.0, 5.0, 0.0, 1.0]\n")
    for run in range(2):
        a, b = build_world(one, policies=()).draw(run), build_world(two, policies=()).draw(run)
        np.testing.assert_array_equal(a.targets[0].noise, b.targets[0].noise)  # target 1's
        np.testing.assert_array_equal(a.start, b.start)


@pytest.mark.slow
def test_a_team_with_fields_of_view_draws_each_robots_wedge(tmp_path: Path) -> None:
    from matplotlib import pyplot as plt
    from matplotlib.patches import Wedge

    narrow = {"type": "range_bearing", "field_of_view": 90.0, "max_range": 15.0, "min_range": 0.5}
    s = scenario(
        **{
            "robot.type": "se2",
            "robot.start": [[-4.0, 0.0, 0.0]],
            "robots.0.type": "se2",
            "robots.0.start": [[12.0, 8.0, 3.0]],
            "sensor": narrow,
            "robots.0.sensor": {**narrow, "field_of_view": 120.0},
            "policies": [{"name": "cd", "method": "coordinate_descent", "filter": "kalman"}],
            "study.steps": 3,
        }
    )
    ds = run_study(s, tmp_path / "fov").dataset
    views = [r["view"] for r in json.loads(ds.attrs["team_json"])]
    assert views == [[90.0, 15.0, 0.5], [120.0, 15.0, 0.5]]
    fig, ax = plt.subplots()
    plot_trajectory(ax, ds, run=0)
    wedges = [p for p in ax.patches if isinstance(p, Wedge)]
    # per robot: its wedge at the end of the (one) policy's path, and one at the start
    assert sorted(round(w.theta2 - w.theta1) for w in wedges) == [90, 90, 120, 120]
    states = ds["robot"].isel(run=0, policy=0).values
    ends = {(round(float(w.center[0]), 9), round(float(w.center[1]), 9)) for w in wedges}
    for offset in (0, 3):
        for k in (0, -1):
            assert (
                round(float(states[k, offset]), 9),
                round(float(states[k, offset + 1]), 9),
            ) in ends
    plt.close(fig)
