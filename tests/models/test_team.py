"""A team of robots as one robot and one sensor (issue 12): the product motion model, the
stacked sensor, and joint planning against a brute force over every joint sequence.

References: each robot's own ``step``/sensor evaluated separately and assembled here, and a
brute force that runs the NumPy covariance forms with ``C`` stacked and ``R`` block-diagonal
built in the test from each robot's sensor.
"""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np
import pytest

from infoacq.errors import ModelError
from infoacq.estimation.kalman import kalman_covariance
from infoacq.estimation.uif import uif_covariance_covariance_form
from infoacq.models import (
    RangeBearingSensor,
    RangeSensor,
    SE2Robot,
    SpeedHeadingRobot,
    constant_velocity_target,
)
from infoacq.models.obstacle_map import ObstacleMap, admissible_controls
from infoacq.models.team import (
    TeamRobot,
    TeamSensor,
    block_diagonal,
    control_counts,
    control_dim,
    control_values,
    detects_each,
    joint_tree_size,
    measurement_rows,
    member_controls,
    member_sensors,
    member_states,
    members,
    sensor_states,
    state_slices,
    successor,
)
from infoacq.planning import PlanningProblem, TrackedTarget, exhaustive, rvi
from infoacq.planning.certification import certificate


def _team() -> tuple[TeamRobot, list[Any]]:
    robots: list[Any] = [
        SpeedHeadingRobot(speeds=(0.0, 1.0), headings=(0.0, np.pi / 2, np.pi, -np.pi / 2)),
        SE2Robot(speeds=(0.0, 1.0), turn_rates=(-np.pi / 4, 0.0, np.pi / 4)),
    ]
    return TeamRobot(tuple(robots)), robots


def test_step_is_every_robots_step_per_joint_control() -> None:
    team, robots = _team()
    rng = np.random.default_rng(0)
    x = np.concatenate([rng.normal(size=(5, 4)), rng.normal(size=(5, 3))], axis=1)
    out = team.step(x)
    m0, m1 = (len(np.asarray(r.controls)) for r in robots)
    assert out.shape == (5, m0 * m1, 7) and team.state_dim == 7
    s0, s1 = robots[0].step(x[:, :4]), robots[1].step(x[:, 4:])
    for c0, c1 in itertools.product(range(m0), range(m1)):
        j = int(team.joint_index([c0, c1]))
        np.testing.assert_array_equal(out[:, j, :4], s0[:, c0])
        np.testing.assert_array_equal(out[:, j, 4:], s1[:, c1])
        np.testing.assert_array_equal(team.robot_controls(j), [c0, c1])
        np.testing.assert_array_equal(
            team.controls[j],
            np.concatenate(
                [np.asarray(robots[0].controls)[c0], np.asarray(robots[1].controls)[c1]]
            ),
        )


def test_representatives_have_the_same_successors() -> None:
    team, _ = _team()
    rng = np.random.default_rng(1)
    x = np.concatenate([rng.normal(size=(20, 4)), rng.normal(size=(20, 3))], axis=1)
    out = team.step(x)
    reps = team.control_representatives
    np.testing.assert_array_equal(out, out[:, reps])
    # the speed-0 controls of robot 1 collapse: fewer distinct representatives than controls
    assert len(np.unique(reps)) < len(reps)


def test_metric_is_the_root_sum_of_squares_of_the_robots_metrics() -> None:
    team, robots = _team()
    rng = np.random.default_rng(2)
    a = np.concatenate([rng.normal(size=(6, 4)), rng.normal(size=(6, 3))], axis=1)
    b = np.concatenate([rng.normal(size=(6, 4)), rng.normal(size=(6, 3))], axis=1)
    d0 = robots[0].distance(a[:, :4], b[:, :4])
    d1 = robots[1].distance(a[:, 4:], b[:, 4:])
    np.testing.assert_allclose(team.distance(a, b), np.sqrt(d0**2 + d1**2), rtol=1e-12)
    np.testing.assert_array_equal(team.positions(a)[:, 1], robots[1].position(a[:, 4:]))


def test_a_joint_control_is_admissible_when_every_robots_is() -> None:
    team, robots = _team()
    wall = ObstacleMap(polygons=(np.array([[0.5, -5.0], [0.7, -5.0], [0.7, 5.0], [0.5, 5.0]]),))
    x = np.array([[0.0, 0.0, 0.0, 0.0, 0.0, 0.2, 0.0], [3.0, 0.0, 0.0, 0.0, 0.0, 0.0, np.pi]])
    got = admissible_controls(team, wall, x)
    a0 = admissible_controls(robots[0], wall, x[:, :4])
    a1 = admissible_controls(robots[1], wall, x[:, 4:])
    expected = (a0[:, :, None] & a1[:, None, :]).reshape(2, -1)
    np.testing.assert_array_equal(got, expected)
    assert not got.all() and got.any()


def test_team_sensor_stacks_c_and_blocks_r() -> None:
    team, _ = _team()
    sensors: list[Any] = [
        RangeSensor(max_range=8.0),
        RangeBearingSensor(max_range=8.0, robot_heading=2),
    ]
    ts = TeamSensor(team, tuple(sensors))
    x = np.array([1.0, 2.0, 0.0, 0.0, -1.0, 0.5, 0.3])
    y = np.array([2.0, 1.0, 0.5, 0.0])
    C, R = ts.observation_matrix(x, y), ts.noise_covariance(x, y)
    assert ts.n_z == 6 and C.shape == (6, 4) and R.shape == (6, 6)
    np.testing.assert_array_equal(C[:4], sensors[0].observation_matrix(x[:4], y))
    np.testing.assert_array_equal(C[4:], sensors[1].observation_matrix(x[4:], y))
    np.testing.assert_array_equal(R[:4, :4], sensors[0].noise_covariance(x[:4], y))
    np.testing.assert_array_equal(R[4:, 4:], sensors[1].noise_covariance(x[4:], y))
    np.testing.assert_array_equal(R[:4, 4:], 0.0)
    H = C.T @ np.linalg.solve(R, C)
    H_each = sum(
        s.observation_matrix(x[sl], y).T
        @ np.linalg.solve(s.noise_covariance(x[sl], y), s.observation_matrix(x[sl], y))
        for s, sl in zip(sensors, team.state_slices, strict=True)
    )
    np.testing.assert_allclose(H, H_each, rtol=1e-12, atol=1e-12)
    far = np.array([40.0, 0.0, 0.0, 0.0])
    np.testing.assert_array_equal(ts.detects_each(x, far), [False, False])
    assert bool(ts.detects(x, y)) == bool(ts.detects_each(x, y).any())


def test_one_robot_is_a_team_of_one_viewed_without_a_team() -> None:
    team, robots = _team()
    one = robots[1]
    assert members(team) == team.robots and members(one) == (one,)
    assert state_slices(team) == team.state_slices and state_slices(one) == (slice(0, 3),)
    assert control_counts(team) == team.control_counts
    assert control_counts(one) == (len(np.asarray(one.controls)),)
    assert control_dim(one) == 2 and control_dim(team) == team.control_dim == 4
    rng = np.random.default_rng(1)
    x = rng.normal(size=3)
    (own,) = member_states(one, x)
    np.testing.assert_array_equal(own, x)
    for u in range(len(np.asarray(one.controls))):
        np.testing.assert_array_equal(member_controls(one, u), [u])
        np.testing.assert_array_equal(successor(one, x, u), one.step(x)[u])
        np.testing.assert_array_equal(control_values(one, u), np.asarray(one.controls)[u])
    xt = rng.normal(size=7)
    for j in (0, 5, len(team.controls) - 1):
        np.testing.assert_array_equal(member_controls(team, j), team.robot_controls(j))
        np.testing.assert_array_equal(successor(team, xt, j), team.step(xt)[j])
        np.testing.assert_array_equal(control_values(team, j), team.controls[j])
    for got, sl in zip(member_states(team, xt), team.state_slices, strict=True):
        np.testing.assert_array_equal(got, xt[sl])
    m = len(np.unique(one.control_representatives))
    assert joint_tree_size(one, 2) == m + m**2


def test_one_sensor_is_the_sensor_of_a_team_of_one() -> None:
    team, _ = _team()
    sensors: list[Any] = [RangeSensor(max_range=8.0), RangeSensor(max_range=2.0)]
    ts, one = TeamSensor(team, tuple(sensors)), sensors[0]
    assert member_sensors(ts) == ts.sensors and member_sensors(one) == (one,)
    assert measurement_rows(ts) == ts.measurement_slices and measurement_rows(one) == (slice(0, 4),)
    x, y = np.array([1.0, 2.0, 0.0, 0.0, -1.0, 0.5, 0.3]), np.array([2.0, 1.0, 0.5, 0.0])
    for got, sl in zip(sensor_states(ts, x), team.state_slices, strict=True):
        np.testing.assert_array_equal(got, x[sl])
    (whole,) = sensor_states(one, x[:4])
    np.testing.assert_array_equal(whole, x[:4])
    np.testing.assert_array_equal(detects_each(ts, x, y), ts.detects_each(x, y))
    np.testing.assert_array_equal(detects_each(ts, x, y), [True, False])
    np.testing.assert_array_equal(detects_each(one, x[:4], y), [True])
    R0, R1 = one.noise_covariance(x[:4], y), sensors[1].noise_covariance(x[4:], y)
    np.testing.assert_array_equal(block_diagonal([R0]), R0)
    np.testing.assert_array_equal(block_diagonal([R0, R1]), ts.noise_covariance(x, y))


def _brute_force(p: PlanningProblem, sensors: list[Any], team: TeamRobot) -> float:
    """The least cost over every joint sequence, C stacked and R block-diagonal built here."""
    m = len(team.controls)
    seqs = np.array(list(itertools.product(range(m), repeat=p.horizon)), dtype=np.intp)
    S = len(seqs)
    x = np.tile(p.x0, (S, 1))
    Sigma = np.tile(p.targets[0].Sigma0, (S, 1, 1))
    y = p.targets[0].y0.copy()
    for k in range(p.horizon):
        x = team.step(x)[np.arange(S), seqs[:, k]]
        A, G, Q = p.targets[0].model.matrices(k)
        y = A @ y
        Cs = [
            np.broadcast_to(s.observation_matrix(x[:, sl], y), (S, s.n_z, 4))
            for s, sl in zip(sensors, team.state_slices, strict=True)
        ]
        Rs = [
            np.asarray(s.noise_covariance(x[:, sl], y))
            for s, sl in zip(sensors, team.state_slices, strict=True)
        ]
        C = np.concatenate(Cs, axis=1)
        n = C.shape[1]
        R = np.zeros((S, n, n))
        lo = 0
        for Ri in Rs:
            hi = lo + Ri.shape[-1]
            R[:, lo:hi, lo:hi] = Ri
            lo = hi
        if p.filter == "uif":
            Sigma, _ = uif_covariance_covariance_form(Sigma, A, G, C, Q, R)
        else:
            Sigma = kalman_covariance(Sigma, A, C, Q, R)
    return float(np.min(np.linalg.slogdet(Sigma)[1]))


@pytest.mark.parametrize(("filt", "N"), [("uif", 2), ("kalman", 2), ("uif", 3)])
@pytest.mark.slow
def test_joint_exhaustive_and_rvi_equal_brute_force_over_joint_sequences(filt: str, N: int) -> None:
    robots: list[Any] = [
        SpeedHeadingRobot(speeds=(0.0, 1.0), headings=(0.0, np.pi / 2, np.pi, -np.pi / 2)),
        SpeedHeadingRobot(speeds=(0.0, 1.0), headings=(0.0, np.pi / 2, np.pi, -np.pi / 2)),
    ]
    team = TeamRobot(tuple(robots), names=("a", "b"))
    sensors: list[Any] = [RangeSensor(r0=0.1, r_slope=0.3), RangeSensor(r0=0.2, r_slope=0.2)]
    ts = TeamSensor(team, tuple(sensors))
    x0 = np.array([3.0, 0.0, 0.0, 0.0, -2.0, 4.0, 0.0, 0.0])
    p = PlanningProblem(
        robot=team,
        x0=x0,
        sensor=ts,
        targets=[
            TrackedTarget(
                constant_velocity_target(1.0, 0.1), np.array([0.0, 0.0, 1.0, 0.0]), np.eye(4)
            )
        ],
        horizon=N,
        filter=filt,
    )
    best = _brute_force(p, sensors, team)
    ex = exhaustive(p)
    assert abs(ex.cost - best) <= 1e-9 * (1.0 + abs(best))
    assert abs(rvi(p, 0.0, 0.0).cost - best) <= 1e-9 * (1.0 + abs(best))
    assert certificate(p).lower_bound <= best + 1e-9
    assert joint_tree_size(team, N) == sum(25.0**k for k in range(1, N + 1))


def test_bad_teams_are_refused() -> None:
    r = SpeedHeadingRobot()
    with pytest.raises(ModelError, match="at least one robot"):
        TeamRobot(())
    with pytest.raises(ModelError, match="'a' is used twice"):
        TeamRobot((r, r), names=("a", "a"))
    with pytest.raises(ModelError, match="needs 2 names"):
        TeamRobot((r, r), names=("a",))
    with pytest.raises(ModelError, match="team robot 2 must implement"):
        TeamRobot((r, object()))  # type: ignore[arg-type]
    team = TeamRobot((r, r))
    with pytest.raises(ModelError, match="needs 2 sensors"):
        TeamSensor(team, (RangeSensor(),))
    with pytest.raises(ModelError, match="last axis of 2"):
        team.joint_index([1, 2, 3])


def test_a_large_team_is_a_motion_model_without_building_its_joint_controls() -> None:
    import infoacq._validate as validate
    from infoacq.models.robot import MotionModel

    validate._IMPLEMENTS.pop((TeamRobot, MotionModel), None)  # decide afresh for the class
    team = TeamRobot(tuple(SpeedHeadingRobot() for _ in range(8)))
    assert validate.implements(team, MotionModel)
    assert "controls" not in team._derived  # the 12**8 joint table was never built
    sensor = TeamSensor(team, tuple(RangeSensor() for _ in range(8)))
    x0 = np.concatenate([[3.0 * i, 0.0, 0.0, 0.0] for i in range(8)])
    p = PlanningProblem(
        robot=team,
        x0=x0,
        sensor=sensor,
        targets=[TrackedTarget(constant_velocity_target(), np.zeros(4), np.eye(4))],
        horizon=2,
    )
    from infoacq.planning import plan

    result = plan(p, "coordinate_descent", certify=True)
    assert result.controls.shape == (2,) and result.lower_bound <= result.cost
    assert not validate.implements(object(), MotionModel)


def test_a_team_too_large_to_plan_jointly_is_refused_with_its_size() -> None:
    team = TeamRobot(tuple(SpeedHeadingRobot() for _ in range(4)))
    distinct = int(np.prod([len(np.unique(r.control_representatives)) for r in team.robots]))
    with pytest.raises(ModelError) as info:
        team.controls  # noqa: B018
    msg = str(info.value)
    assert "a team of 4 robots has 20,736 joint controls (12 x 12 x 12 x 12)" in msg
    assert f"with {distinct:,} distinct joint moves a step" in msg
    assert msg.endswith("plan it with coordinate_descent") and "\n" not in msg
    with pytest.raises(ModelError, match="plan it with coordinate_descent"):
        team.control_representatives  # noqa: B018
    # without the joint tables the team still moves, robot by robot
    x = np.zeros(16)
    joint = int(team.joint_index([1, 2, 3, 4]))
    moved = team.successor(x, joint)
    for r, c in enumerate((1, 2, 3, 4)):
        np.testing.assert_array_equal(moved[4 * r : 4 * r + 4], team.robots[r].step(x[:4])[c])
