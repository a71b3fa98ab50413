"""Planning with obstacles: every planner, the certificate's reachable sets and the detection
search against independent brute force over control sequences that skips blocked moves."""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest

from infoacq import ModelError, PlanningError
from infoacq.estimation.kalman import kalman_covariance
from infoacq.estimation.uif import uif_covariance_covariance_form
from infoacq.models import RangeSensor, SpeedHeadingRobot, constant_velocity_target
from infoacq.models.obstacle_map import ObstacleMap
from infoacq.planning import PlanningProblem, anytime, exhaustive, greedy, plan, rvi
from infoacq.planning.certification import certificate
from infoacq.planning.reachable_sets import longest_admissible_path, reachable_states
from infoacq.planning.search import detection_search
from tests.helpers import one_target_problem

from .test_exactness import random_problem


def _box(lo: np.ndarray, hi: np.ndarray) -> list[list[float]]:
    return [[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]]


def random_obstacles(rng: np.random.Generator, x0: np.ndarray, grid: bool) -> ObstacleMap:
    """Walls, boxes and a triangle around the start (never on it); optionally a grid."""
    p = x0[:2]
    polygons = []
    while len(polygons) < 3:
        c = p + rng.uniform(-4.5, 4.5, 2)
        half = rng.uniform([0.1, 0.1], [1.5, 1.5])
        if np.all(np.abs(c - p) > half + 1e-3):  # the box must not contain the start
            polygons.append(_box(c - half, c + half))
    tri = p + np.array([[1.3, 0.4], [3.1, 1.7], [0.9, 2.9]]) * rng.choice([-1.0, 1.0], 2)
    polygons.append(tri.tolist())
    if not grid:
        return ObstacleMap(polygons=tuple(polygons))
    cells = rng.random((24, 24)) < 0.08
    cells[11:13, 11:13] = False  # the cells around the start (the grid's centre) are free
    return ObstacleMap(polygons=tuple(polygons), grid=cells, resolution=0.5, origin=tuple(p - 6.0))


def with_obstacles(problem: PlanningProblem, obstacles: ObstacleMap) -> PlanningProblem:
    return dataclasses.replace(problem, obstacles=obstacles)


def obstacle_problems(seed: int, count: int, horizons: tuple[int, ...]) -> list[PlanningProblem]:
    rng = np.random.default_rng(seed)
    out = []
    for i in range(count):
        filt, cost = [("uif", "state"), ("uif", "state+input"), ("kalman", "state")][i % 3]
        p = random_problem(rng, horizons[i % len(horizons)], cost=cost, filt=filt)  # type: ignore[arg-type]
        out.append(with_obstacles(p, random_obstacles(rng, p.x0, grid=i % 2 == 1)))
    return out


def brute_force(problem: PlanningProblem) -> tuple[float, int]:
    """Minimum cost over every sequence of controls whose moves are all free, one sequence
    at a time (robot steps one state at a time, the plain covariance-form maps); also the
    number of sequences skipped."""
    robot, sensor, obstacles = problem.robot, problem.sensor, problem.obstacles
    assert isinstance(robot, SpeedHeadingRobot)
    A, G, Q = problem.targets[0].model.matrices(0)
    best, skipped = math.inf, 0
    for seq in itertools.product(range(len(robot.controls)), repeat=problem.horizon):
        x, y, S, Sd, free = problem.x0, problem.targets[0].y0, problem.targets[0].Sigma0, None, True
        for u in seq:
            x1 = robot.step(x)[u]
            if obstacles.path_blocked(np.stack([x[:2], x1[:2]])):
                free = False
                break
            x, y = x1, A @ y
            R = sensor.noise_covariance(x, y)
            if problem.filter == "uif":
                S, Sd = uif_covariance_covariance_form(S, A, G, np.eye(4), Q, R)
            else:
                S = kalman_covariance(S, A, np.eye(4), Q, R)
        if not free:
            skipped += 1
            continue
        cost = np.linalg.slogdet(S)[1]
        if problem.cost == "state+input":
            cost += np.linalg.slogdet(Sd)[1]
        best = min(best, float(cost))
    return best, skipped


def close(a: float, b: float, tol: float = 1e-7) -> bool:
    return abs(a - b) <= tol * (1.0 + abs(b))


def assert_free(problem: PlanningProblem, states: np.ndarray) -> None:
    """No move of the path touches an obstacle (dense samples of every segment)."""
    for a, b in itertools.pairwise(np.asarray(states)[:, :2]):
        samples = a + np.linspace(0.0, 1.0, 401)[:, None] * (b - a)
        assert not problem.obstacles.contains(samples).any(), (a, b)


@pytest.mark.slow
def test_exhaustive_equals_brute_force_skipping_blocked_moves() -> None:
    skipped = 0
    for p in obstacle_problems(21, 12, (1, 2, 3)):
        best, s = brute_force(p)
        skipped += s
        got = exhaustive(p)
        assert close(got.cost, best, 1e-9), (p.horizon, p.filter, got.cost, best)
        assert_free(p, got.states)
    assert skipped > 100, "obstacles never blocked a sequence: the comparison is vacuous"


def test_exhaustive_equals_brute_force_small() -> None:
    for p in obstacle_problems(22, 4, (2,)):
        best, _ = brute_force(p)
        assert close(exhaustive(p).cost, best, 1e-9)


def test_rvi_without_slack_equals_exhaustive_and_plans_avoid_obstacles() -> None:
    changed = 0
    for p in obstacle_problems(23, 16, (2, 3, 4)):
        ref = exhaustive(p)
        for got in (rvi(p, 0.0, 0.0), anytime(p, initial_epsilon=0.0, initial_delta=0.0)):
            assert close(got.cost, ref.cost), (p.horizon, got.cost, ref.cost)
        for got in (rvi(p, 0.5, 2.0), greedy(p), ref):
            assert got.cost >= ref.cost - 1e-9 * (1 + abs(ref.cost))
            assert_free(p, got.states)
        free = exhaustive(with_obstacles(p, ObstacleMap()))
        changed += not np.array_equal(free.controls, ref.controls)
        assert free.cost <= ref.cost + 1e-12 * (1 + abs(ref.cost))  # obstacles only restrict
    assert changed > 0, "the obstacles never changed a plan"


def test_certificate_stays_a_lower_bound_and_tightens() -> None:
    for p in obstacle_problems(24, 10, (2, 3)):
        opt = exhaustive(p).cost
        free = with_obstacles(p, ObstacleMap())
        for depth in (0, 1):
            bound = certificate(p, depth).lower_bound
            assert bound <= opt + 1e-9 * (1 + abs(opt)), (bound, opt)
            assert bound >= certificate(free, depth).lower_bound - 1e-9 * (1 + abs(opt))
        certified = plan(p, "rvi", epsilon=0.0, delta=0.0)
        assert certified.lower_bound <= certified.cost + 1e-9 * (1 + abs(opt))


def test_reachable_sets_use_admissible_controls_only() -> None:
    rng = np.random.default_rng(25)
    robot = SpeedHeadingRobot()
    for grid in (False, True):
        x0 = np.array([0.3, -0.2, 0.0, 0.0])
        m = random_obstacles(rng, x0, grid)
        layers = reachable_states(robot, x0, 3, obstacles=m)
        frontier = {tuple(x0)}
        for X in layers:
            nxt = set()
            for x in frontier:
                xs = np.array(x)
                for x1 in robot.step(xs):
                    if not m.path_blocked(np.stack([xs[:2], x1[:2]])):
                        nxt.add(tuple(x1 + 0.0))
            assert {tuple(r) for r in X} == nxt
            frontier = nxt
        # a successor start read off the remembered sets equals a fresh search
        child = layers[0][len(layers[0]) // 2]
        remembered = reachable_states(robot, child, 2, obstacles=m)
        fresh = reachable_states(robot, child, 2, obstacles=dataclasses.replace(m))
        for a, b in zip(remembered, fresh, strict=True):
            assert np.array_equal(a, b)
        assert sum(len(X) for X in layers) < sum(len(X) for X in reachable_states(robot, x0, 3))


def test_empty_and_distant_maps_change_nothing() -> None:
    far = ObstacleMap(polygons=(_box(np.array([900.0, 900.0]), np.array([901.0, 901.0])),))
    for p in obstacle_problems(26, 6, (2, 3)):
        base = with_obstacles(p, ObstacleMap())
        for method in ("greedy", "exhaustive", "rvi", "anytime"):
            a = plan(base, method)
            for other in (PlanningProblem(**_fields(base)), with_obstacles(p, far)):
                b = plan(other, method)
                assert np.array_equal(a.controls, b.controls)
                assert a.cost == b.cost and a.lower_bound == b.lower_bound
                assert np.array_equal(a.covariances, b.covariances)


def _fields(p: PlanningProblem) -> dict:
    """The problem's constructor arguments without ``obstacles`` (the default map)."""
    names = [f.name for f in dataclasses.fields(p) if f.init and f.name != "obstacles"]
    return {n: getattr(p, n) for n in names}


def test_detection_search_avoids_obstacles() -> None:
    rng = np.random.default_rng(27)
    robot = SpeedHeadingRobot()
    sensor = RangeSensor(max_range=3.0)
    x0 = np.array([0.0, 0.0, 0.0, 0.0])
    wall = ObstacleMap(polygons=(_box(np.array([1.5, -3.0]), np.array([1.7, 3.0])),))
    particles = np.zeros((20, 4, 4))
    particles[:, :, 0] = 5.0 + rng.normal(0, 0.3, (20, 1))  # beyond the wall, in x
    particles[:, :, 1] = rng.normal(0, 0.5, (20, 1))
    free = detection_search(robot, x0, sensor, particles, 3)
    blocked = detection_search(robot, x0, sensor, particles, 3, obstacles=wall)
    for a, b in itertools.pairwise(blocked.states[:, :2]):
        assert not wall.path_blocked(np.stack([a, b]))
    assert blocked.nodes_expanded < free.nodes_expanded
    # the best over every free sequence, one by one
    best = None
    for seq in itertools.product(sorted(set(robot.control_representatives)), repeat=3):
        x, ok, first = x0, True, [0] * 20
        for k, u in enumerate(seq, start=1):
            x1 = robot.step(x)[u]
            if wall.path_blocked(np.stack([x[:2], x1[:2]])):
                ok = False
                break
            x = x1
            for i in range(20):
                if not first[i] and bool(sensor.detects(x, particles[i, k])):
                    first[i] = k
        if ok:
            d = float(np.linalg.norm(x[:2] - particles[:, 3, :2].mean(axis=0)))
            key = (-sum(1 for f in first if f), sum(first), d)
            best = key if best is None or key < best else best
    assert best is not None
    assert blocked.probability == pytest.approx(-best[0] / 20)
    assert blocked.final_distance == pytest.approx(best[2])


def test_problem_refuses_bad_obstacles() -> None:
    p = random_problem(np.random.default_rng(28), 2)
    with pytest.raises(ModelError, match=r"problem\.obstacles must be an ObstacleMap"):
        with_obstacles(p, "walls")  # type: ignore[arg-type]

    class NoSweep(SpeedHeadingRobot):
        swept_path = None  # type: ignore[assignment]

    wall = ObstacleMap(polygons=(_box(np.array([50.0, 50.0]), np.array([51.0, 51.0])),))
    with pytest.raises(ModelError, match="swept_path"):
        dataclasses.replace(p, robot=NoSweep(), obstacles=wall)
    dataclasses.replace(p, robot=NoSweep())  # fine without obstacles


def test_no_path_and_start_in_obstacle_are_planning_errors() -> None:
    target = constant_velocity_target(1.0, 0.1)
    x0 = np.array([0.5, 0.5, 0.0, 0.0])
    common = dict(target=target, sensor=RangeSensor(), Sigma0=np.eye(4), y0=np.zeros(4))
    inside = ObstacleMap(polygons=(_box(np.array([0.0, 0.0]), np.array([1.0, 1.0])),))
    p = one_target_problem(robot=SpeedHeadingRobot(), x0=x0, horizon=2, obstacles=inside, **common)
    for method in ("greedy", "exhaustive", "rvi", "anytime"):
        with pytest.raises(PlanningError, match=r"start .* lies in an obstacle"):
            plan(p, method)
    # a robot that must move 3 m per step, boxed in 3 m wide: no admissible control
    boxed = ObstacleMap(
        polygons=(
            _box(np.array([-2.0, -2.0]), np.array([3.0, -1.01])),
            _box(np.array([-2.0, 2.01]), np.array([3.0, 3.0])),
            _box(np.array([-2.0, -2.0]), np.array([-1.01, 3.0])),
            _box(np.array([2.01, -2.0]), np.array([3.0, 3.0])),
        )
    )
    robot = SpeedHeadingRobot(speeds=(3.0,))
    q = one_target_problem(robot=robot, x0=x0, horizon=1, obstacles=boxed, **common)
    with pytest.raises(PlanningError, match="no path of 1 steps avoids the obstacles"):
        exhaustive(q)


def test_nodes_expanded_counts_only_admissible_successors() -> None:
    for p in obstacle_problems(29, 4, (3,)):
        reps = p.representative_controls
        free = 0
        for k in range(1, p.horizon + 1):
            for seq in itertools.product(reps, repeat=k):
                x, ok = p.x0, True
                for u in seq:
                    x1 = p.robot.step(x)[u]
                    ok = ok and not p.obstacles.path_blocked(np.stack([x[:2], x1[:2]]))
                    x = x1
                free += ok
        for got in (exhaustive(p, merge=False), rvi(p, 0.0, 0.0, merge=False)):
            stats = got.stats
            assert stats.nodes_expanded == stats.nodes_kept + sum(stats.pruned.values())
        assert exhaustive(p, merge=False).stats.nodes_expanded == free


def _room(rng: np.random.Generator, x0: np.ndarray) -> ObstacleMap:
    """Four walls around the start, 0.4 to 4 m from it, and the random obstacles inside."""
    half = rng.uniform(0.4, 4.0)
    a, b = half, half + 1.0

    def at(dx: float, dy: float) -> np.ndarray:
        return x0[:2] + np.array([dx, dy])

    walls = [
        _box(at(-b, -b), at(b, -a)),
        _box(at(-b, a), at(b, b)),
        _box(at(-b, -b), at(-a, b)),
        _box(at(a, -b), at(b, b)),
    ]
    inside = random_obstacles(rng, x0, grid=False).polygons
    return ObstacleMap(polygons=(*map(tuple, walls), *inside))  # type: ignore[arg-type]


def test_the_longest_admissible_path_is_where_the_reachable_sets_end() -> None:
    """The depth-first answer (a path of N free moves exists, or after how many moves every
    path is blocked) equals the first empty breadth-first reachable set, in rooms that trap
    the robot at every depth up to the horizon and past it."""
    rng = np.random.default_rng(29)
    # It can only move right or up (1 or 2 m a step): every path ends at a wall.
    robot = SpeedHeadingRobot(speeds=(1.0, 2.0), headings=(0.0, np.pi / 2))
    seen = set()
    for _ in range(40):
        x0 = np.r_[rng.uniform(-3, 3, 2), 0.0, 0.0]
        room = _room(rng, x0)
        N = 5
        layers = reachable_states(robot, x0, N, obstacles=room)
        ends = next((k for k, X in enumerate(layers) if len(X) == 0), N)
        assert longest_admissible_path(robot, x0, N, room) == ends
        for n in range(N + 1):
            assert longest_admissible_path(robot, x0, n, room) == min(n, ends)
        seen.add(ends)
    assert longest_admissible_path(robot, x0, N, ObstacleMap()) == N
    assert len(seen) >= 4 and {0, N} <= seen, seen  # trapped at several depths, and free
