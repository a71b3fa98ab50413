"""The re-acquisition search against brute force over every control sequence, closed forms,
a case where merging by the robot state alone is wrong, and its input checks."""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np
import pytest

from infoacq.errors import ModelError, PlanningError
from infoacq.models import Disc, RangeSensor, Regions, SpeedHeadingRobot
from infoacq.planning.search import DEFAULT_SEARCH_HORIZON, SearchPlan, detection_search
from tests.helpers import SEED

FAR = 1e3  # a particle position no robot reaches


def brute_force(
    robot: SpeedHeadingRobot, x0: np.ndarray, sensor: RangeSensor, particles: np.ndarray, N: int
) -> tuple[tuple[int, ...], int, int, float]:
    """The best sequence by (most detected, smallest sum of first detection depths, smallest
    distance to the mean at depth N, first in order), replaying every sequence one step and
    one particle at a time: ``(controls, detected count, depth sum, distance)``."""
    reps = sorted(set(int(r) for r in robot.control_representatives))
    mean = particles[:, N, :2].mean(axis=0)
    best: tuple[Any, ...] | None = None
    for seq in itertools.product(reps, repeat=N):
        x = x0
        first = [0] * particles.shape[0]
        for k, u in enumerate(seq, start=1):
            x = robot.step(x)[u]
            for i in range(particles.shape[0]):
                if not first[i] and bool(sensor.detects(x, particles[i, k])):
                    first[i] = k
        count = sum(1 for f in first if f)
        offset = robot.position(x) - mean
        key = (-count, sum(first), float(np.sqrt(np.sum(offset * offset))), seq)
        if best is None or key < best:
            best = key
    assert best is not None
    return best[3], -best[0], best[1], best[2]


def replay(robot: SpeedHeadingRobot, x0: np.ndarray, controls: np.ndarray) -> np.ndarray:
    states = [x0]
    for u in controls:
        states.append(robot.step(states[-1])[int(u)])
    return np.array(states)


@pytest.mark.parametrize("case", range(12))
def test_detection_search_equals_brute_force(case: int) -> None:
    rng = np.random.default_rng(SEED + case)
    clouds = Regions((Disc(rng.uniform(-3, 3, 2), float(rng.uniform(1, 3))),))
    robot = SpeedHeadingRobot(slowdown=float(rng.choice([0.5, 1.0])), slow_regions=clouds)
    sensor = RangeSensor(max_range=float(rng.uniform(0.5, 3.0)))
    N = int(rng.integers(1, 4))
    M = int(rng.integers(1, 70))
    x0 = np.array([*rng.uniform(-1, 1, 2), 0.0, 0.0])
    start = rng.normal(0.0, 3.0, (M, 1, 2))
    velocity = rng.normal(0.0, 1.0, (M, 1, 2))
    pos = start + velocity * np.arange(N + 1)[None, :, None]
    particles = np.concatenate([pos, np.broadcast_to(velocity, pos.shape)], axis=-1)

    got = detection_search(robot, x0, sensor, particles, N)
    seq, count, depth_sum, distance = brute_force(robot, x0, sensor, particles, N)
    assert tuple(int(u) for u in got.controls) == seq
    assert got.probability == count / M
    if count:
        assert got.expected_detection_step == pytest.approx(depth_sum / count, rel=1e-15)
    else:
        assert math.isnan(got.expected_detection_step)
    assert got.final_distance == pytest.approx(distance, rel=1e-12)
    assert got.detected.sum() == count
    np.testing.assert_array_equal(got.states, replay(robot, x0, got.controls))
    np.testing.assert_array_equal(got.control_values, robot.controls[got.controls])
    assert got.horizon == N
    # Without merging there are 9 + 81 + ... successors; merging never removes a generated one
    # from the count.
    assert got.nodes_expanded <= sum(9**k for k in range(1, N + 1))


def test_all_particles_at_one_point_closed_form() -> None:
    """Every particle at one point p: the probability is 1 iff a state within range of p is
    reachable, and the expected step is the first depth at which one is. The paper's robot
    (speeds 0, 1, 2 along the axes, no clouds) reaches at depth k exactly the lattice offsets
    (a, b) with ⌈|a|/2⌉ + ⌈|b|/2⌉ <= k (each step moves 0, 1 or 2 m along one axis)."""
    robot = SpeedHeadingRobot()
    sensor = RangeSensor(max_range=1.5)
    x0 = np.array([0.0, 0.0, 0.0, 0.0])

    def reachable(k: int) -> list[tuple[int, int]]:
        span = range(-2 * k, 2 * k + 1)
        return [(a, b) for a in span for b in span if -(-abs(a) // 2) - (-abs(b) // 2) <= k]

    def first_depth(p: np.ndarray, N: int) -> int | None:
        for k in range(1, N + 1):
            if any(math.dist(q, p) <= 1.5 for q in reachable(k)):
                return k
        return None

    rng = np.random.default_rng(SEED)
    for p in [*rng.uniform(-9, 9, (10, 2)), np.array([7.5, 0.0]), np.array([7.6, 0.0])]:
        N = 3
        particles = np.broadcast_to(np.array([*p, 0.0, 0.0]), (5, N + 1, 4))
        got = detection_search(robot, x0, sensor, particles, N)
        k = first_depth(p, N)
        assert got.probability == (1.0 if k is not None else 0.0), p
        if k is None:
            assert math.isnan(got.expected_detection_step)
            # Nothing detectable: the robot ends as close to p as it can get.
            best = min(math.dist(q, p) for q in reachable(N))
            assert got.final_distance == pytest.approx(best, rel=1e-12)
        else:
            assert got.expected_detection_step == k


def test_merging_by_the_state_alone_would_lose_particles() -> None:
    """A robot moving 1 m east (E) or north (N) each step. (N, E, E) and (E, N, E) meet in one
    state at depth 3 having detected different particles at depth 1: particles 0 and 1 at
    (1, 0) (seen by E first), particle 2 at (0, 1) (seen by N first). Particles 0 and 1 are
    next at (3, 1) at depth 4, which the four orderings of (E, E, E, N) reach; only
    (N, E, E, E) also saw particle 2. Keeping one node per state (the one with more
    detections so far, the east-first one) would lose that sequence and find 2/3."""
    robot = SpeedHeadingRobot(speeds=(1.0,), headings=(0.0, np.pi / 2))
    east, north = 0, 1
    sensor = RangeSensor(max_range=0.3)
    x0 = np.zeros(4)
    particles = np.full((3, 5, 4), FAR)
    particles[:, :, 2:] = 0.0
    particles[0:2, 1, :2] = (1.0, 0.0)
    particles[2, 1, :2] = (0.0, 1.0)
    particles[0:2, 4, :2] = (3.0, 1.0)
    got = detection_search(robot, x0, sensor, particles, 4)
    assert got.probability == 1.0
    assert got.expected_detection_step == (1 + 4 + 4) / 3
    assert list(got.controls) == [north, east, east, east]
    assert brute_force(robot, x0, sensor, particles, 4)[:2] == ((north, east, east, east), 3)


def test_depth_zero_does_not_count_and_earlier_detection_wins_ties() -> None:
    robot = SpeedHeadingRobot()
    sensor = RangeSensor(max_range=0.5)
    x0 = np.zeros(4)
    # Seen now (depth 0) only: not a detection within the horizon.
    particles = np.full((1, 3, 4), FAR)
    particles[0, 0, :2] = 0.0
    assert detection_search(robot, x0, sensor, particles, 2).probability == 0.0
    # Particle 0 is reachable at depth 1 (2 m east), particle 1 at depth 2 (4 m north), no
    # sequence reaches both: equal probability, and the plan detects the earlier one.
    particles = np.full((2, 3, 4), FAR)
    particles[0, 1, :2] = (2.0, 0.0)
    particles[1, 2, :2] = (0.0, 4.0)
    got = detection_search(robot, x0, sensor, particles, 2)
    assert got.probability == 0.5 and got.expected_detection_step == 1.0
    assert list(got.detected) == [True, False]


def test_default_horizon_and_result_type() -> None:
    robot = SpeedHeadingRobot()
    particles = np.zeros((4, DEFAULT_SEARCH_HORIZON + 1, 4))
    got = detection_search(robot, np.zeros(4), RangeSensor(), particles)
    assert isinstance(got, SearchPlan) and got.horizon == DEFAULT_SEARCH_HORIZON
    assert got.probability == 1.0 and got.expected_detection_step == 1.0


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"x0": np.zeros(3)}, "x0 must have shape"),
        ({"x0": np.array([0.0, np.nan, 0.0, 0.0])}, "NaN"),
        ({"particles": np.zeros((4, 3, 4))}, "particles must have shape"),
        ({"particles": np.zeros((0, 4, 4))}, "particles must have shape"),
        ({"particles": np.zeros((4, 4))}, "particles must have shape"),
        ({"particles": np.full((2, 4, 4), np.inf)}, "NaN or infinite"),
        ({"horizon": 0}, "horizon must be an integer >= 1"),
        ({"horizon": 2.0}, "horizon must be an integer >= 1"),
        ({"robot": object()}, "MotionModel"),
        ({"target_position": (0, 7)}, "target_position"),
        ({"max_nodes": 0}, "max_nodes"),
    ],
)
def test_bad_inputs_are_refused_with_one_line(change: dict[str, Any], match: str) -> None:
    args: dict[str, Any] = dict(
        robot=SpeedHeadingRobot(),
        x0=np.zeros(4),
        sensor=RangeSensor(),
        particles=np.zeros((2, 4, 4)),
        horizon=3,
    )
    args.update(change)
    with pytest.raises(ModelError, match=match) as info:
        detection_search(**args)
    assert "\n" not in str(info.value)


class OneAnswerSensor(RangeSensor):
    """A sensor whose ``detects`` ignores the batch (one answer)."""

    def detects(self, x: Any, y: Any) -> Any:
        return np.array(True)


def test_a_sensor_that_does_not_broadcast_is_refused() -> None:
    with pytest.raises(ModelError, match=r"must broadcast .* to \(L, M\)"):
        detection_search(
            SpeedHeadingRobot(), np.zeros(4), OneAnswerSensor(), np.zeros((2, 3, 4)), 2
        )


def test_a_layer_above_max_nodes_is_a_planning_error() -> None:
    particles = np.zeros((2, 4, 4))
    with pytest.raises(PlanningError, match="max_nodes = 20"):
        detection_search(
            SpeedHeadingRobot(), np.zeros(4), RangeSensor(), particles, 3, max_nodes=20
        )
