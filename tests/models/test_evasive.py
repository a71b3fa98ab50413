"""The evasive target (:mod:`infoacq.models.evasive`) and the episode stepping a target that
reacts to the robots (:class:`~infoacq.models.truth.ReactiveTruth`)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from infoacq.errors import ConfigError
from infoacq.models.evasive import EvasiveTarget
from infoacq.models.obstacle_map import ObstacleMap
from infoacq.models.team import member_positions
from infoacq.models.truth import OwnTruth, ReactiveTruth, implied_inputs
from infoacq.sim.episode import run_episode
from infoacq.sim.scenario import scenario_from_dict
from infoacq.sim.world import build_world

NO_MAP = ObstacleMap()
FAR = np.array([[1e6, 1e6]])


def test_it_declares_the_reactive_capability_only() -> None:
    target = EvasiveTarget()
    assert isinstance(target, ReactiveTruth) and not isinstance(target, OwnTruth)
    assert target.motion_noise_dim == 2


def test_without_robots_near_and_no_wandering_it_keeps_its_velocity() -> None:
    # closed form: p_k = p_0 + k τ v_0, v_k = v_0
    target = EvasiveTarget(tau=0.5, wander=0.0)
    y = np.array([1.0, 2.0, 0.8, -0.3])
    for k in range(20):
        y = target.react(y, k, FAR, NO_MAP, np.array([0.7, -1.2]))
    np.testing.assert_allclose(y, [1.0 + 20 * 0.5 * 0.8, 2.0 - 20 * 0.5 * 0.3, 0.8, -0.3])


def test_it_flees_a_near_robot_within_its_limits() -> None:
    target = EvasiveTarget(tau=1.0, flee_distance=30.0, max_speed=1.5, max_acceleration=0.5)
    robot = np.array([[0.0, 0.0]])
    y = np.array([3.0, 4.0, 0.0, 0.0])
    rng = np.random.default_rng(0)
    distances = [5.0]
    for k in range(15):
        nxt = target.react(y, k, robot, NO_MAP, rng.standard_normal(2))
        assert np.hypot(*nxt[2:]) <= 1.5 + 1e-12  # top speed
        assert np.hypot(*(nxt[2:] - y[2:])) <= 0.5 + 1e-12  # top acceleration (τ = 1)
        y = nxt
        distances.append(float(np.hypot(*y[:2])))
    assert all(b > a for a, b in itertools.pairwise(distances))


def test_it_turns_back_at_a_wall() -> None:
    wall = ObstacleMap(polygons=(np.array([[2.0, -5.0], [3.0, -5.0], [3.0, 5.0], [2.0, 5.0]]),))
    target = EvasiveTarget(tau=1.0, wander=0.0, max_speed=2.0)
    y = np.array([1.0, 0.0, 1.5, 0.0])  # would cross x = 2 this step
    nxt = target.react(y, 0, FAR, wall, np.zeros(2))
    np.testing.assert_array_equal(nxt, [1.0, 0.0, -1.5, 0.0])
    # the next step moves away from the wall
    assert target.react(nxt, 1, FAR, wall, np.zeros(2))[0] < 1.0


def _scenario(**extra: object) -> object:
    return scenario_from_dict(
        {
            "target": {"type": "evasive", "y0": [0.0, 0.0, 0.5, 0.0], "flee_distance": 12.0},
            "robot": {"start": {"around_target": True, "min_distance": 5.0, "max_distance": 8.0}},
            "planner": {"horizon": 2},
            "policies": [
                {"name": "greedy", "method": "greedy", "filter": "kalman"},
                {"name": "rvi", "method": "rvi", "filter": "kalman"},
            ],
            "study": {"runs": 2, "steps": 12, "seed": 4},
            **extra,
        }
    )


def test_the_episode_steps_the_target_from_the_robots_path() -> None:
    s = _scenario()
    world = build_world(s)
    model = world.targets[0]
    draw = world.draw(1).targets[0]
    assert np.isnan(draw.target[1:]).all() and np.isnan(draw.inputs).all()
    assert draw.motion_noise is not None and draw.motion_noise.shape == (12, 2)
    for policy in ("greedy", "rvi"):
        result = run_episode(s, policy, 1, world=world)
        # the recorded truth is the target stepped against this policy's robot path
        y = draw.target[0]
        for k in range(12):
            robots = member_positions(world.robot, result.robot[k])
            y = model.react(y, k, robots, world.setup(policy).template.obstacles,
                            draw.motion_noise[k])  # fmt: skip
            np.testing.assert_array_equal(result.target[k + 1, 0], y)
        np.testing.assert_array_equal(
            result.input_true[:, 0], implied_inputs(model, result.target[:, 0])
        )
        # bitwise repeatable
        again = run_episode(s, policy, 1, world=world)
        np.testing.assert_array_equal(again.target, result.target)


def test_inputs_for_an_evasive_target_are_refused() -> None:
    with pytest.raises(ConfigError, match=r"^inputs: target type 'evasive' moves by its own"):
        _scenario(inputs={"steps": [3], "accelerations": [[1.0, 0.0]]})


def test_member_positions_of_a_single_robot_and_a_team() -> None:
    s = _scenario()
    world = build_world(s)
    x = np.array([3.0, -4.0, 0.5, 0.0][: world.robot.state_dim])
    np.testing.assert_array_equal(member_positions(world.robot, x), [[3.0, -4.0]])
