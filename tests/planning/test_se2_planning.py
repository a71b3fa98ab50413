"""Planning with the SE(2) robot: exhaustive search against an independent brute force over
control sequences, RVI without slack against exhaustive, and the certificate as a lower bound.

The paper's range sensor works with any robot whose position is ``x[:2]`` (its
``robot_position = (0, 1)``), so it measures from the SE(2) robot's ``[p1, p2, θ]`` as is.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from infoacq.estimation.kalman import kalman_covariance
from infoacq.estimation.uif import uif_covariance_covariance_form
from infoacq.models import Disc, RangeSensor, Regions, SE2Robot, constant_velocity_target
from infoacq.planning import PlanningProblem, TrackedTarget, exhaustive, plan, rvi
from infoacq.planning.certification import optimal_cost_lower_bound
from tests.helpers import paper_noise_covariance

SEED = 1215


def random_problem(rng: np.random.Generator, N: int, filt: str = "uif") -> PlanningProblem:
    """A random SE(2) instance: clouds that slow the robot and add noise, a range sensor,
    a few primitives (a zero speed turning on the spot among them) and a random pose."""
    clouds = Regions(
        tuple(
            Disc(rng.uniform(-4.0, 4.0, 2), float(rng.uniform(0.5, 2.5)))
            for _ in range(int(rng.integers(0, 3)))
        )
    )
    robot = SE2Robot(
        speeds=(0.0, 1.0, 2.0),
        turn_rates=(-math.pi / 3, 0.0, math.pi / 4),
        slowdown=float(rng.choice([0.5, 1.0])),
        slow_regions=clouds,
        heading_weight=float(rng.uniform(0.5, 2.0)),
    )
    sensor = RangeSensor(
        r0=float(rng.uniform(0.05, 0.5)),
        r_slope=float(rng.uniform(0.0, 0.2)),
        cloud_factor=float(rng.uniform(1.0, 20.0)),
        max_range=float(rng.uniform(3.0, 12.0)),
        clouds=clouds,
    )
    target = constant_velocity_target(1.0, float(rng.uniform(0.01, 1.0)))
    x0 = np.array([*rng.uniform(-5.0, 5.0, 2), rng.uniform(-math.pi, math.pi)])
    y0 = np.concatenate([rng.uniform(-2.0, 2.0, 2), rng.uniform(-1.0, 1.0, 2)])
    B = rng.standard_normal((4, 4))
    Sigma0 = B @ B.T / 4.0 + float(rng.uniform(0.05, 1.0)) * np.eye(4)
    return PlanningProblem(
        robot=robot,
        x0=x0,
        sensor=sensor,
        targets=[TrackedTarget(target, y0, Sigma0)],
        horizon=N,
        filter=filt,
    )


def brute_force(problem: PlanningProblem) -> float:
    """The least cost over all ``|U|^N`` control sequences, written from the formulas: the
    unicycle in its textbook form ``p + (v/ω)(sin θ' - sin θ, cos θ - cos θ')`` (straight for
    ω = 0), the range sensor's noise, the plain covariance-form maps; no merging."""
    robot, sensor = problem.robot, problem.sensor
    assert isinstance(robot, SE2Robot) and isinstance(sensor, RangeSensor)
    U = np.array([(v, w) for v in robot.speeds for w in robot.turn_rates])
    N, tau = problem.horizon, robot.tau
    seqs = np.array(list(itertools.product(range(len(U)), repeat=N)), dtype=np.intp)
    S = len(seqs)
    x = np.tile(problem.x0, (S, 1))
    Sigma = np.tile(problem.targets[0].Sigma0, (S, 1, 1))
    A, G, Q = problem.targets[0].model.matrices(0)
    y = problem.targets[0].y0.copy()
    for k in range(N):
        v, w = U[seqs[:, k], 0], U[seqs[:, k], 1]
        v = v * np.where(robot.slow_regions.contains(x[:, :2]), robot.slowdown, 1.0)
        th, th1 = x[:, 2], x[:, 2] + w * tau
        turning = w != 0
        safe_w = np.where(turning, w, 1.0)
        dx = np.where(turning, v / safe_w * (np.sin(th1) - np.sin(th)), v * tau * np.cos(th))
        dy = np.where(turning, v / safe_w * (np.cos(th) - np.cos(th1)), v * tau * np.sin(th))
        x = np.column_stack([x[:, 0] + dx, x[:, 1] + dy, th1])
        y = A @ y
        R = paper_noise_covariance(sensor, x[:, :2], y)
        if problem.filter == "uif":
            Sigma, _ = uif_covariance_covariance_form(Sigma, A, G, np.eye(4), Q, R)
        else:
            Sigma = kalman_covariance(Sigma, A, np.eye(4), Q, R)
    return float(np.min(np.linalg.slogdet(Sigma)[1]))


def _problems(seed: int, count: int, horizons: tuple[int, ...]) -> list[PlanningProblem]:
    rng = np.random.default_rng(seed)
    return [
        random_problem(rng, horizons[i % len(horizons)], ("uif", "kalman")[i % 2])
        for i in range(count)
    ]


def test_exhaustive_equals_brute_force() -> None:
    for p in _problems(SEED, 12, (1, 2, 3)):
        assert exhaustive(p).cost == pytest.approx(brute_force(p), rel=1e-9, abs=1e-9)


def test_rvi_without_slack_equals_exhaustive_and_the_certificate_is_a_lower_bound() -> None:
    pruned = 0
    for p in _problems(SEED + 1, 16, (2, 3, 4)):
        ref = exhaustive(p)
        got = rvi(p, epsilon=0.0, delta=0.0)
        assert got.cost == pytest.approx(ref.cost, rel=1e-7, abs=1e-7)
        pruned += got.stats.pruned.get("redundant", 0)
        assert optimal_cost_lower_bound(p) <= ref.cost + 1e-9 * (1 + abs(ref.cost))
        certified = plan(p, "rvi", epsilon=0.1, delta=1.0)
        assert certified.lower_bound <= ref.cost + 1e-9 * (1 + abs(ref.cost))
        assert certified.cost >= ref.cost - 1e-9 * (1 + abs(ref.cost))
    assert pruned > 0, "no node was pruned: the comparison would be vacuous"


def test_the_plan_applies_the_robots_step() -> None:
    p = _problems(SEED + 2, 1, (3,))[0]
    result = rvi(p, epsilon=0.1, delta=1.0)
    x = p.x0
    for k, u in enumerate(result.controls):
        x = p.robot.step(x)[u]
        np.testing.assert_allclose(result.states[k + 1], x, atol=1e-12)
    np.testing.assert_array_equal(result.control_values, p.robot.controls[result.controls])
