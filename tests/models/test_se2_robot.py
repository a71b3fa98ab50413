"""The SE(2) robot against independent references: a fine Runge-Kutta integration of the
unicycle, the pose metric's closed form, dense sampling of the swept arcs and brute-force
equality of successors."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from infoacq.errors import ModelError
from infoacq.models import Disc, Regions, SE2Robot
from infoacq.models.angles import wrap_angle
from infoacq.models.registry import ROBOTS
from infoacq.models.robot import MotionModel

RNG_SEED = 20261215


def rk4_unicycle(x: np.ndarray, v: float, w: float, tau: float, n: int = 2000) -> np.ndarray:
    """The unicycle ``ṗ = v (cos θ, sin θ)``, ``θ̇ = ω`` integrated by classical RK4 in ``n``
    steps (independent of the closed form under test)."""

    def f(s: np.ndarray) -> np.ndarray:
        return np.array([v * math.cos(s[2]), v * math.sin(s[2]), w])

    s = np.array(x, dtype=np.float64)
    h = tau / n
    for _ in range(n):
        k1 = f(s)
        k2 = f(s + h / 2 * k1)
        k3 = f(s + h / 2 * k2)
        k4 = f(s + h * k3)
        s = s + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return s


def angle_difference(a: Any, b: Any) -> np.ndarray:
    return np.abs(wrap_angle(np.asarray(a) - np.asarray(b)))


def test_the_robot_is_registered_and_a_motion_model() -> None:
    robot = SE2Robot()
    assert ROBOTS["se2"] is SE2Robot
    assert isinstance(robot, MotionModel)
    assert robot.state_dim == 3 and robot.heading_index == 2
    # The defaults: speeds {0, 1, 2} × turn rates {-60, -30, 0, 30, 60}°/s, speed-major.
    assert robot.controls.shape == (15, 2)
    np.testing.assert_allclose(robot.controls[7], [1.0, 0.0])
    np.testing.assert_allclose(robot.controls[13], [2.0, math.radians(30.0)])
    assert robot.describe_control(13) == "speed 2 turn 30°/s"


@pytest.mark.slow
@pytest.mark.parametrize("tau", [1.0, 0.4])
def test_step_equals_a_fine_integration_of_the_unicycle(tau: float) -> None:
    rng = np.random.default_rng(RNG_SEED)
    turns = (-2.0, -0.7, -1e-3, -1e-7, 0.0, 1e-9, 1e-5, 0.3, 1.5, 4.0)
    robot = SE2Robot(speeds=(-1.0, 0.0, 0.5, 2.5), turn_rates=turns, tau=tau)
    x = np.column_stack([rng.uniform(-10, 10, (6, 2)), rng.uniform(-4, 4, 6)])
    got = robot.step(x)
    assert got.shape == (6, len(robot.controls), 3)
    for i in range(len(x)):
        for j, (v, w) in enumerate(robot.controls):
            ref = rk4_unicycle(x[i], v, w, tau)
            np.testing.assert_allclose(got[i, j, :2], ref[:2], atol=1e-10)
            assert angle_difference(got[i, j, 2], ref[2]) < 1e-10
            assert -math.pi < got[i, j, 2] <= math.pi


def test_step_is_continuous_as_the_turn_rate_goes_to_zero() -> None:
    x = np.array([1.0, -2.0, 0.7])
    straight = SE2Robot(speeds=(2.0,), turn_rates=(0.0,)).step(x)[0]
    np.testing.assert_array_equal(
        straight, [1.0 + 2 * math.cos(0.7), -2.0 + 2 * math.sin(0.7), 0.7]
    )
    for w in (1e-3, 1e-5, 1e-8, 1e-12):
        near = SE2Robot(speeds=(2.0,), turn_rates=(w,)).step(x)[0]
        # |p'(ω) - p'(0)| = O(v τ² ω): no cancellation blows it up near the series switch.
        assert np.linalg.norm(near[:2] - straight[:2]) <= 2.0 * w
        assert abs(near[2] - (0.7 + w)) < 1e-15


def test_step_batches_over_leading_axes_and_slows_in_clouds() -> None:
    clouds = Regions((Disc(np.array([0.0, 0.0]), 2.0),))
    robot = SE2Robot(slowdown=0.25, slow_regions=clouds)
    x = np.array([[[0.5, 0.5, 0.3], [5.0, 5.0, -1.0]]])
    got = robot.step(x)
    assert got.shape == (1, 2, 15, 3)
    np.testing.assert_array_equal(got[0, 1], robot.step(x[0, 1]))
    for j, (v, w) in enumerate(robot.controls):
        inside = rk4_unicycle(x[0, 0], 0.25 * v, w, 1.0)  # κ scales the speed only
        np.testing.assert_allclose(got[0, 0, j, :2], inside[:2], atol=1e-10)
        assert angle_difference(got[0, 0, j, 2], inside[2]) < 1e-10


def test_metric_coordinates_give_the_pose_metric() -> None:
    rng = np.random.default_rng(RNG_SEED + 1)
    for w in (0.3, 1.0, 4.0):
        robot = SE2Robot(heading_weight=w)
        a = np.column_stack([rng.uniform(-5, 5, (200, 2)), rng.uniform(-10, 10, 200)])
        b = np.column_stack([rng.uniform(-5, 5, (200, 2)), rng.uniform(-10, 10, 200)])
        b[:20, 2] = a[:20, 2] + 2 * math.pi  # the same heading, another turn
        b[:20, :2] = a[:20, :2]
        d = robot.distance(a, b)
        ref = np.sqrt(
            np.sum((a[:, :2] - b[:, :2]) ** 2, axis=1)
            + (2 * w * np.sin((a[:, 2] - b[:, 2]) / 2)) ** 2
        )
        np.testing.assert_allclose(d, ref, rtol=1e-13)
        np.testing.assert_allclose(d[:20], 0.0, atol=1e-12)
        coords = robot.metric_coordinates(a), robot.metric_coordinates(b)
        assert coords[0].shape == (200, 4)
        np.testing.assert_allclose(
            np.linalg.norm(coords[0] - coords[1], axis=1), ref, rtol=1e-12, atol=1e-12
        )
        # Small turns cost w per radian.
        x = np.zeros(3)
        assert robot.distance(x, np.array([0.0, 0.0, 1e-6])) == pytest.approx(w * 1e-6)


def _distance_to_polyline(points: np.ndarray, line: np.ndarray) -> np.ndarray:
    """Distance of each of ``points (n, 2)`` to the polyline through ``line (P, 2)``."""
    a, b = line[:-1], line[1:]
    ab = b - a
    t = np.einsum("nkd,kd->nk", points[:, None, :] - a, ab) / np.maximum(
        np.sum(ab**2, axis=1), 1e-300
    )
    foot = a + np.clip(t, 0.0, 1.0)[..., None] * ab
    return np.min(np.linalg.norm(points[:, None, :] - foot, axis=-1), axis=1)


@pytest.mark.slow
@pytest.mark.parametrize("samples", [2, 3, 5, 9])
def test_every_point_of_the_arc_lies_within_the_margin_of_the_swept_path(samples: int) -> None:
    rng = np.random.default_rng(RNG_SEED + 2)
    turns = (-3.0, -1.0, -1e-6, 0.0, 0.5, 2.0)
    robot = SE2Robot(speeds=(-1.0, 0.0, 1.5, 3.0), turn_rates=turns, tau=1.0, path_samples=samples)
    x = np.column_stack([rng.uniform(-5, 5, (4, 2)), rng.uniform(-4, 4, 4)])
    points, margin = robot.swept_path(x)
    m = len(robot.controls)
    assert points.shape[:2] == (4, m) and points.shape[-1] == 2
    P = points.shape[2]
    assert samples <= P
    # Consecutive samples turn by at most 90° (P raised for fast turns).
    assert math.pi / 2 >= 3.0 / (P - 1)
    np.testing.assert_array_equal(points[:, :, 0], np.broadcast_to(x[:, None, :2], (4, m, 2)))
    np.testing.assert_allclose(points[:, :, -1], robot.step(x)[..., :2], atol=1e-14)
    worst = 0.0
    fine = np.linspace(0.0, 1.0, 801)
    for i in range(len(x)):
        for j, (v, w) in enumerate(robot.controls):
            # The true arc, densely, from its closed form θ(t) = θ + ωt (independent of the
            # robot's sinc form): p(t) = p + (v/ω)(sin θ(t) - sin θ, cos θ - cos θ(t)).
            th = x[i, 2] + w * fine
            if abs(w) > 1e-3:
                arc = x[i, :2] + (v / w) * np.column_stack(
                    [np.sin(th) - np.sin(x[i, 2]), np.cos(x[i, 2]) - np.cos(th)]
                )
            else:
                arc = np.array([rk4_unicycle(x[i], v, w, t, 50)[:2] for t in fine])
            d = _distance_to_polyline(arc, points[i, j])
            assert d.max() <= margin + 1e-9
            worst = max(worst, float(d.max()))
    # The margin is the worst sagitta, attained (up to the sampling) by the widest arc.
    assert worst >= 0.99 * margin > 0.0


def test_a_straight_robot_has_no_margin() -> None:
    points, margin = SE2Robot(speeds=(1.0, 2.0), turn_rates=(0.0,)).swept_path(np.zeros(3))
    assert margin == 0.0 and points.shape == (2, 5, 2)


def test_control_representatives_match_equal_successors() -> None:
    # Repeated speeds, a zero speed turning by 0 and 2π (the same pose), and by π/2 and 5π/2.
    turns = tuple(math.radians(a) for a in (0.0, 360.0, 90.0, 450.0, -30.0))
    robot = SE2Robot(speeds=(0.0, 1.0, 1.0, 2.0), turn_rates=turns)
    rng = np.random.default_rng(RNG_SEED + 3)
    x = np.column_stack([rng.uniform(-5, 5, (50, 2)), rng.uniform(-4, 4, 50)])
    succ = robot.step(x)
    m = len(robot.controls)
    expected = np.empty(m, dtype=np.intp)
    for i in range(m):
        for j in range(i + 1):
            same_p = np.allclose(succ[:, i, :2], succ[:, j, :2], atol=1e-9)
            if same_p and np.all(angle_difference(succ[:, i, 2], succ[:, j, 2]) < 1e-9):
                expected[i] = j
                break
    np.testing.assert_array_equal(robot.control_representatives, expected)
    assert len(set(expected.tolist())) < m  # the test exercises merging


def test_start_states_in_the_file_forms() -> None:
    np.testing.assert_array_equal(SE2Robot.start_state([1.0, 2.0]), [1.0, 2.0, 0.0])
    s = SE2Robot.start_state([1.0, 2.0, 90.0])
    np.testing.assert_allclose(s, [1.0, 2.0, math.pi / 2])
    assert SE2Robot.start_state([0.0, 0.0, 270.0])[2] == pytest.approx(-math.pi / 2)
    with pytest.raises(ModelError, match=r"^robot\.start\[1\] must be \[p1, p2\] or \[p1, p2, θ"):
        SE2Robot.start_state([1.0, 2.0, 3.0, 4.0], "robot.start[1]")
    # A random start faces the target.
    s = SE2Robot.start_at(np.array([3.0, 3.0]), np.array([0.0, 0.0]))
    np.testing.assert_allclose(s, [3.0, 3.0, -3 * math.pi / 4])


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"speeds": (0.0,), "turn_rates": (0.0, 0.0)}, r"^robot\.speeds must hold a non-zero"),
        ({"speeds": (float("nan"), 1.0)}, r"^robot\.speeds contains NaN"),
        ({"turn_rates": (float("inf"),)}, r"^robot\.turn_rates contains NaN or infinite"),
        ({"speeds": ()}, r"at least one value"),
        ({"heading_weight": 0.0}, r"^robot\.heading_weight"),
        ({"path_samples": 1}, r"^robot\.path_samples must be >= 2 and <= 1000"),
        ({"path_samples": 2.5}, r"^robot\.path_samples must be an integer"),
        ({"slowdown": 1.5}, r"^robot\.slowdown must be in \(0, 1\]"),
        ({"tau": -1.0}, r"^robot\.tau"),
        ({"slow_regions": [Disc(np.zeros(2), 1.0)]}, r"^robot\.slow_regions must be a Regions"),
    ],
)
def test_bad_robots_are_refused_in_one_line(kwargs: dict[str, Any], message: str) -> None:
    with pytest.raises(ModelError, match=message) as info:
        SE2Robot(**kwargs)
    assert "\n" not in str(info.value)


def test_states_of_the_wrong_shape_are_refused() -> None:
    with pytest.raises(ModelError, match=r"shape \(\.\.\., 3\)"):
        SE2Robot().step(np.zeros(4))


def test_negative_speeds_drive_backwards() -> None:
    x = np.array([0.0, 0.0, 0.0])
    np.testing.assert_allclose(SE2Robot(speeds=(-1.0,), turn_rates=(0.0,)).step(x)[0], [-1, 0, 0])


def test_step_time_on_a_planning_layer() -> None:
    """Planners call step on ~2000 states a layer: it must not dominate a plan."""
    import time

    robot = SE2Robot()
    x = np.random.default_rng(0).uniform(-10, 10, (2000, 3))
    robot.step(x)
    t0 = time.perf_counter()
    for _ in range(20):
        robot.step(x)
    assert (time.perf_counter() - t0) / 20 < 0.02


def test_turns_beyond_two_circles_a_step_are_refused() -> None:
    SE2Robot(turn_rates=(4 * math.pi,))  # two full circles: allowed
    with pytest.raises(ModelError, match=r"^robot\.turn_rates must turn by at most 720°"):
        SE2Robot(turn_rates=(2 * math.pi,), tau=2.5)
