"""InfoacqSensorManager pointing Stone Soup's rotating radars (dwell-centre actions), alone
or carried by a moving platform: the motion model, the radar's infoacq sensor, the actions
and the plans, checked against infoacq's own problems and against Stone Soup's radar."""

from __future__ import annotations

import datetime
import math
from typing import Any

import numpy as np
import pytest

pytest.importorskip("stonesoup")

from stonesoup.models.transition.linear import (
    CombinedLinearGaussianTransitionModel,
    ConstantVelocity,
)
from stonesoup.sensor.radar.radar import RadarRotatingBearing, RadarRotatingBearingRange
from stonesoup.types.array import StateVector
from stonesoup.types.groundtruth import GroundTruthState
from stonesoup.types.track import Track

from infoacq import ModelError
from infoacq.interop import stonesoup as iss
from infoacq.models import MotionModel, RangeBearingSensor, RangeSensor, constant_velocity_target
from infoacq.planning import PlanningProblem, TrackedTarget
from infoacq.planning.registry import plan
from tests.interop.stonesoup_helpers import START
from tests.interop.stonesoup_helpers import grid_platform as _platform

TIME = START + datetime.timedelta(seconds=1)
TRANSITION = CombinedLinearGaussianTransitionModel([ConstantVelocity(0.1), ConstantVelocity(0.1)])


def _radar(
    position: tuple[float, float] | None = (0.0, 0.0),
    dwell: float = 0.0,
    kind: type = RadarRotatingBearingRange,
    rpm: float = 20.0,
    **kwargs: Any,
) -> Any:
    noise = np.diag([math.radians(1.0) ** 2, 0.5**2])
    args: dict[str, Any] = dict(
        position_mapping=(0, 2),
        noise_covar=noise if kind is RadarRotatingBearingRange else noise[:1, :1],
        ndim_state=4,
        rpm=rpm,
        fov_angle=math.radians(60.0),
        dwell_centre=StateVector([[dwell]]),
        max_range=50.0,
        resolution=math.radians(30.0),
    )
    if position is not None:  # a radar to mount on a platform has no position of its own
        args["position"] = StateVector([[position[0]], [position[1]]])
    args.update(kwargs)
    radar = kind(**args)
    radar.timestamp = START
    return radar


def _track(y0: np.ndarray, S0: np.ndarray | None = None) -> Any:
    return Track([iss.to_gaussian_state(y0, np.eye(4) if S0 is None else S0, START)])


# --------------------------------------------------------------------------- the motion model


def test_pointing_moves_is_a_motion_model_that_turns_and_wraps() -> None:
    robot = iss.PointingMoves(np.array([[0.0, 0.0], [1.0, 0.0]]), np.array([-0.5, 0.0, 0.5]))
    assert isinstance(robot, MotionModel) and robot.state_dim == 3 and robot.heading_index == 2
    x = np.array([2.0, -1.0, 3.0])
    succ = robot.step(x)
    assert succ.shape == (6, 3)
    for c in range(6):
        i, j = robot.move_and_turn(c)
        np.testing.assert_allclose(succ[c, :2], x[:2] + robot.moves[i])
        turned = x[2] + robot.turns[j]
        assert -math.pi < succ[c, 2] <= math.pi
        assert math.isclose(math.cos(succ[c, 2]), math.cos(turned), abs_tol=1e-12)
        assert math.isclose(math.sin(succ[c, 2]), math.sin(turned), abs_tol=1e-12)
    # d_X: positions and the heading on a circle of radius w (a full turn is no distance)
    a, b = np.array([0.0, 0.0, math.pi - 0.1]), np.array([0.0, 0.0, -math.pi + 0.1])
    assert robot.distance(a, b) == pytest.approx(2 * math.sin(0.1))
    assert robot.distance(a, a) == 0.0


@pytest.mark.parametrize(
    ("moves", "turns", "match"),
    [
        (np.zeros((1, 2)), np.array([0.0, 0.0]), "turns must be distinct"),
        (np.zeros((1, 2)), np.array([-math.pi]), r"turns must be a non-empty \(t,\) array"),
        (np.zeros((1, 2)), np.zeros(0), r"turns must be a non-empty \(t,\) array"),
        (np.zeros((2, 2)), np.zeros(1), "moves must be distinct"),
    ],
)
def test_pointing_moves_refuses_bad_controls(moves: Any, turns: Any, match: str) -> None:
    with pytest.raises(ModelError, match=match):
        iss.PointingMoves(moves, turns)


# --------------------------------------------------------------------------- the radar


@pytest.mark.parametrize("kind", [RadarRotatingBearingRange, RadarRotatingBearing])
def test_the_radars_infoacq_sensor_measures_and_sees_as_the_radar(
    kind: type, rng: np.random.Generator
) -> None:
    """``from_radar``: the same noise-free measurement (components reordered) and the same
    detectability (field of view around yaw + dwell centre, range) as Stone Soup's radar."""
    for dwell in (0.0, 1.0, -2.5):
        radar = _radar((1.0, -2.0), dwell, kind)
        sensor, x = iss.from_radar(radar)
        assert sensor.robot_heading == 2 and sensor.field_of_view == pytest.approx(60.0)
        assert sensor.max_range == 50.0
        np.testing.assert_allclose(x, [1.0, -2.0, dwell])
        seen = 0
        for _ in range(40):
            y = np.concatenate([rng.uniform(-60.0, 60.0, 2), rng.normal(size=2)])
            truth = GroundTruthState(iss.STATE_PERMUTATION.T @ y, timestamp=TIME)
            theirs = np.asarray(radar.measurement_model.function(truth), dtype=float).ravel()
            ours = np.asarray(sensor.measurement(x, y), dtype=float).ravel()
            np.testing.assert_allclose(ours[::-1] if ours.size == 2 else ours, theirs, atol=1e-12)
            visible = bool(radar.is_detectable(truth))
            assert bool(sensor.detects(x, y)) == visible
            seen += visible
        assert 0 < seen < 40


def test_an_all_round_radar_pointing_along_x_still_turns_with_its_heading() -> None:
    sensor, x = iss.from_radar(_radar((3.0, 4.0), 0.0, fov_angle=2 * math.pi))
    assert sensor.robot_heading == 2 and sensor.field_of_view == 360.0
    np.testing.assert_array_equal(x, [3.0, 4.0, 0.0])
    behind = np.array([-10.0, 4.0, 0.0, 0.0])
    assert bool(sensor.detects(x, behind))


def test_from_radar_refuses_another_sensor() -> None:
    with pytest.raises(ModelError, match="from_radar takes Stone Soup's RadarRotatingBearingRange"):
        iss.from_radar(iss.InfoacqSensor())


def test_pointing_actions_are_the_distinct_turns_of_the_generator() -> None:
    """A radar that can turn a whole revolution in a step offers the same dwell centre as
    several targets (θ, θ ± 2π): one turn each, the first action that reaches it."""
    radar = _radar(dwell=0.3, rpm=60.0)  # ±360° in a second, 30° apart: 25 targets
    (generator,) = radar.actions(TIME)
    actions = list(generator)
    pointing = iss.PointingActions.of(generator)
    assert len(actions) == 25 and len(pointing) == 12
    assert np.all((pointing.turns > -math.pi) & (pointing.turns <= math.pi))
    degrees = np.sort(np.round(np.degrees(pointing.turns)) % 360)  # −180° and 180°: one turn
    np.testing.assert_array_equal(degrees, np.arange(0, 360, 30))
    for turn, action in zip(pointing.turns, pointing, strict=True):
        assert action in actions
        reached = math.remainder(float(action.target_value) - 0.3 - turn, 2 * math.pi)
        assert abs(reached) < 1e-9
        assert abs(float(action.target_value) - 0.3) <= math.pi + 1e-9  # the shorter way


def test_pointing_actions_of_a_half_turn_keep_one_turn_of_pi() -> None:
    """±180° in a step: the targets at −180° and +180° are one turn, kept in (−π, π] after
    rounding (π rounded to 12 decimals lies above π and wraps to just above −π)."""
    radar = _radar(dwell=0.0, rpm=30.0)
    (generator,) = radar.actions(TIME)
    pointing = iss.PointingActions.of(generator)
    assert len(list(generator)) == 13 and len(pointing) == 12
    assert np.all((pointing.turns > -math.pi) & (pointing.turns <= math.pi))
    assert np.count_nonzero(np.isclose(np.abs(pointing.turns), math.pi)) == 1
    iss.PointingMoves(np.zeros((1, 2)), pointing.turns)  # a valid motion model


# --------------------------------------------------------------------------- the manager


def _manager(**kwargs: Any) -> Any:
    args: dict[str, Any] = dict(transition_model=TRANSITION, filter="kalman")
    args.update(kwargs)
    return iss.InfoacqSensorManager(**args)


def _reference(robot: Any, x0: Any, sensor: Any, y0: Any, horizon: int) -> PlanningProblem:
    return PlanningProblem(
        robot=robot,
        x0=np.asarray(x0, dtype=float),
        sensor=sensor,
        targets=[TrackedTarget(constant_velocity_target(1.0, 0.1), y0, np.eye(4))],
        horizon=horizon,
        filter="kalman",
    )


@pytest.mark.parametrize(
    ("method", "horizon", "options"),
    [("greedy", 1, {}), ("exhaustive", 2, {}), ("rvi", 3, {"epsilon": 0.1, "delta": 1.0})],
)
def test_manager_points_a_radar_as_plan_does(
    method: str, horizon: int, options: dict[str, Any]
) -> None:
    """A radar alone (``sensors={radar}``): the manager's dwell centre is ``plan()``'s first
    heading on the same problem (:class:`PointingMoves` that stays, the radar's sensor), and
    pointed there the radar detects the target, which it did not before."""
    radar = _radar((1.0, -2.0), dwell=0.0)
    y0 = np.array([-1.0, 8.0, 0.5, 0.0])  # north of the radar, outside its field of view
    manager = _manager(sensors={radar}, method=method, horizon=horizon, options=options)
    (config,) = manager.choose_actions({_track(y0)}, TIME)
    ((actionable, (action,)),) = config.items()
    assert actionable is radar
    (generator,) = radar.actions(TIME)
    turns = iss.PointingActions.of(generator).turns
    robot = iss.PointingMoves(np.zeros((1, 2)), turns)
    ref = plan(
        _reference(robot, [1.0, -2.0, 0.0], iss.from_radar(radar)[0], y0, horizon),
        method,
        execution=manager.execution,  # the compiled Riccati kernel, the manager's default
        **options,
    )
    assert float(action.target_value) == pytest.approx(ref.states[1, 2], abs=1e-12)
    report = manager.last_plan
    assert report.reward == pytest.approx(-ref.cost, rel=1e-12)
    assert report.lower_bound <= -report.reward + 1e-12 and report.moves.shape == (horizon, 3)
    y1 = constant_velocity_target(1.0, 0.1).A @ y0  # where the target is predicted at TIME
    truth = GroundTruthState(iss.STATE_PERMUTATION.T @ y1, timestamp=TIME)
    assert not radar.is_detectable(truth)
    radar.add_actions((action,))
    radar.act(TIME)
    assert float(radar.dwell_centre[0, 0]) == pytest.approx(ref.states[1, 2], abs=1e-12)
    assert radar.is_detectable(truth) and len(radar.measure({truth})) == 1


def test_the_next_decision_re_poses_the_radars_problem() -> None:
    """In a tracking loop the radar's infoacq sensor and its turns are the same from
    decision to decision, so the manager re-poses its problem (sharing the covariance map)
    instead of building it."""
    radar = _radar(dwell=0.0)
    manager = _manager(sensors={radar}, method="greedy", horizon=1)
    y0 = np.array([9 * math.cos(math.radians(100)), 9 * math.sin(math.radians(100)), 0.0, 0.0])
    track = _track(y0)
    problems = []
    for k in (1, 2, 3):
        time = START + datetime.timedelta(seconds=k)
        (config,) = manager.choose_actions({track}, time)
        problems.append(manager.last_plan.problem)
        for sensor, actions in config.items():
            sensor.add_actions(actions)
            sensor.act(time)
        track.append(iss.to_gaussian_state(y0, np.eye(4), time))
    first, *later = problems
    for problem in later:
        assert problem is not first and problem.sensor is first.sensor
        assert (
            problem.robot is first.robot
            and problem.target_blocks[0].covariance_map is first.target_blocks[0].covariance_map
        )
    assert float(radar.dwell_centre[0, 0]) == pytest.approx(math.pi / 2)  # 10° off the target


def test_manager_moves_a_platform_and_points_the_radar_it_carries() -> None:
    """A radar on a grid platform: one robot of moves x turns; the configuration moves the
    platform and points the radar as plan()'s first step on the same problem."""
    platform = _platform((0.0, 0.0))
    radar = _radar(None, dwell=0.0)
    platform.add_sensor(radar)
    y0 = np.array([-6.0, 4.0, 0.0, 0.3])
    manager = _manager(platforms={platform}, method="exhaustive", horizon=2)
    (config,) = manager.choose_actions({_track(y0)}, TIME)
    assert set(config) == {platform, radar}
    mover = manager.movers(TIME)[0]
    assert mover.actionable is platform and mover.pointer is radar
    robot = iss.PointingMoves(
        mover.moves.targets[:, :2] - 0.0,
        iss.PointingActions.of(next(iter(radar.actions(TIME)))).turns,
    )
    ref = plan(
        _reference(robot, [0.0, 0.0, 0.0], iss.from_radar(radar)[0], y0, 2),
        "exhaustive",
        execution=manager.execution,
    )
    (move,), (turn,) = config[platform], config[radar]
    np.testing.assert_allclose(np.ravel(move.target_value), ref.states[1, :2], atol=1e-12)
    assert float(turn.target_value) == pytest.approx(ref.states[1, 2], abs=1e-12)
    assert manager.last_plan.actionables == (platform, radar)
    assert manager.last_plan.reward == pytest.approx(-ref.cost, rel=1e-12)


def test_a_turned_radar_offset_on_a_turned_platform_acts_as_planned() -> None:
    """Yaw, mounting offset and rotation offset: the plan starts from the radar's own
    position and heading (platform yaw + rotation offset + dwell centre), and after the
    configuration acts the radar is where the plan's first state says, pointing its way."""
    platform = _platform((2.0, 1.0))
    platform.movement_controller.orientation = StateVector([[0.0], [0.0], [0.7]])
    radar = _radar(
        None,
        dwell=0.2,
        rotation_offset=StateVector([[0.0], [0.0], [0.4]]),
        mounting_offset=StateVector([[1.0], [0.5]]),
    )
    platform.add_sensor(radar)
    y0 = np.array([-5.0, 6.0, 0.0, 0.0])
    manager = _manager(platforms={platform}, method="exhaustive", horizon=2)
    (config,) = manager.choose_actions({_track(y0)}, TIME)
    problem, first = manager.last_plan.problem, manager.last_plan.plan.states[1]
    position = np.ravel(radar.position)[:2]
    np.testing.assert_allclose(problem.x0, [*position, 0.7 + 0.4 + 0.2], atol=1e-12)
    for actionable, actions in config.items():
        actionable.add_actions(actions)
        actionable.act(TIME)
    np.testing.assert_allclose(np.ravel(radar.position)[:2], first[:2], atol=1e-12)
    heading = float(np.ravel(radar.measurement_model.rotation_offset)[2])
    assert math.remainder(heading - first[2], 2 * math.pi) == pytest.approx(0.0, abs=1e-9)


def test_a_radar_turning_a_whole_revolution_is_pointed() -> None:
    """rpm 60 in a 1 s step: every dwell centre is reachable, the manager plans over the 12
    distinct ones and points at the target, rotating the short way round."""
    radar = _radar(dwell=0.3, rpm=60.0)
    manager = _manager(sensors={radar}, method="exhaustive", horizon=2)
    y0 = np.array([9 * math.cos(2.0), 9 * math.sin(2.0), 0.0, 0.0])  # at a bearing of 2 rad
    (config,) = manager.choose_actions({_track(y0)}, TIME)
    (action,) = config[radar]
    assert len(manager.last_plan.problem.robot.turns) == 12
    assert abs(float(action.target_value) - 0.3) <= math.pi + 1e-9  # the shorter way
    radar.add_actions((action,))
    radar.act(TIME)
    truth = GroundTruthState(iss.STATE_PERMUTATION.T @ y0, timestamp=TIME)
    assert radar.is_detectable(truth)


def test_a_platform_with_a_velocity_in_its_state_moves_as_planned() -> None:
    """A movable whose state is ``[x, vx, y, vy]`` (position_mapping (0, 2)): its actions'
    targets are positions, and the planned move is the one the platform makes."""
    from stonesoup.movable.grid import NStepDirectionalGridMovable
    from stonesoup.platform.base import FixedPlatform
    from stonesoup.types.state import State

    platform = FixedPlatform(
        movement_controller=NStepDirectionalGridMovable(
            states=[State([[1.0], [0.0], [-2.0], [0.0]], timestamp=START)],
            position_mapping=(0, 2),
            n_steps=2,
            step_size=1,
            resolution=1.0,
        )
    )
    manager = _manager(platforms={platform}, method="greedy", horizon=1)
    (config,) = manager.choose_actions({_track(np.array([6.0, 3.0, 0.0, 0.0]))}, TIME)
    problem, plan_ = manager.last_plan.problem, manager.last_plan.plan
    np.testing.assert_array_equal(problem.x0, [1.0, -2.0])
    platform.add_actions(config[platform])
    platform.act(TIME)
    np.testing.assert_allclose(np.ravel(platform.position), plan_.states[1], atol=1e-12)


def test_manager_ranks_the_dwell_centres() -> None:
    """The target 100° from the x-axis is in the beam (±30°) at dwell centres 90° and 120°
    only: those rank first (equal information: the radar's noise is constant), far ahead of
    the rest."""
    radar = _radar(dwell=0.0)
    manager = _manager(sensors={radar}, method="exhaustive", horizon=1)
    y0 = np.array([9 * math.cos(math.radians(100)), 9 * math.sin(math.radians(100)), 0.0, 0.0])
    configs = manager.choose_actions({_track(y0)}, TIME, nchoose=3)
    assert len(configs) == 3
    best = [round(math.degrees(float(c[radar][0].target_value))) for c in configs[:2]]
    assert best == [90, 120]
    rewards = [r.reward for r in manager.last_plan.ranking]
    assert rewards == sorted(rewards, reverse=True) and len(rewards) == 9
    assert rewards[0] == pytest.approx(rewards[1], abs=1e-9) and rewards[1] > rewards[2] + 1.0


def test_manager_refuses_what_it_cannot_point() -> None:
    track = _track(np.array([0.0, 9.0, 0.0, 0.0]))
    blind = _manager(sensors={_radar()}, sensor_models=None, sensor_model=RangeSensor())
    radar = next(iter(blind.sensors))
    blind.sensor_models = {radar: RangeSensor(observation=np.eye(2, 4))}
    with pytest.raises(ModelError, match="must turn with its heading: give it robot_heading=2"):
        blind.choose_actions({track}, TIME)
    platform = _platform((0.0, 0.0))
    platform.add_sensor(_radar(None))
    platform.add_sensor(_radar(None))
    with pytest.raises(ModelError, match="carries 2 pointing sensors"):
        _manager(platforms={platform}).choose_actions({track}, TIME)
    two = _manager(sensors={_radar(), _radar((5.0, 5.0))}, method="greedy", horizon=1)
    with pytest.raises(ModelError, match=r"sensors do not.*carry it by a platform with an id"):
        two.choose_actions({track}, TIME)
    turned = RangeBearingSensor(field_of_view=90.0, robot_heading=2)
    fine = _manager(sensors={radar}, sensor_models={radar: turned}, horizon=1, method="greedy")
    fine.choose_actions({track}, TIME)
    assert fine.last_plan.problem.sensor is turned
