"""Planners against independent references: brute force over all control sequences,
exhaustive search, certificates of every pruned node, and anytime RVI's guarantees.

Run time: about 4 s on 2 cores (plus a few seconds of numba compilation on a cold cache).
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import cvxpy as cp
import numpy as np
import pytest

from infoacq.estimation.kalman import kalman_covariance
from infoacq.estimation.uif import uif_covariance_covariance_form
from infoacq.models import (
    Disc,
    RangeSensor,
    Regions,
    SpeedHeadingRobot,
    constant_velocity_target,
)
from infoacq.models.linear_sensor import LinearSensor
from infoacq.planning import (
    PlanningProblem,
    PruneEvent,
    TrackedTarget,
    anytime,
    exhaustive,
    greedy,
    plan,
    rvi,
)
from infoacq.planning.problem import CostName
from tests.helpers import paper_noise_covariance

# --------------------------------------------------------------------------- problems


class BearingSensor(LinearSensor):
    """Anisotropic sensor (test double): range noise ``r_par``, cross-range noise ``r_perp``,
    both growing with distance, rotated with the bearing from robot to target (positions
    and velocities alike). Its covariances are not ordered by a scalar, so pruning needs more
    than single dominance."""

    def __init__(self, r_par: float, r_perp: float, slope: float) -> None:
        self.r_par, self.r_perp, self.slope = r_par, r_perp, slope
        self.observation = np.eye(4)

    def noise_covariance(self, x: Any, y: Any) -> np.ndarray:
        d = np.asarray(y)[..., :2] - np.asarray(x)[..., :2]
        dist = np.linalg.norm(d, axis=-1)
        th = np.arctan2(d[..., 1], d[..., 0])
        c, s = np.cos(th), np.sin(th)
        a = (self.r_par + self.slope * dist)[..., None, None]
        b = (self.r_perp + 3 * self.slope * dist)[..., None, None]
        u = np.stack([c, s], -1)[..., :, None]
        v = np.stack([-s, c], -1)[..., :, None]
        block = a * (u @ np.swapaxes(u, -1, -2)) + b * (v @ np.swapaxes(v, -1, -2))
        R = np.zeros((*block.shape[:-2], 4, 4))
        R[..., :2, :2] = block
        R[..., 2:, 2:] = 2.0 * block
        return R


def random_problem(
    rng: np.random.Generator,
    N: int,
    *,
    cost: CostName = "state",
    filt: str = "uif",
    far: bool = False,
    lattice: bool = True,
    bearing: bool = False,
) -> PlanningProblem:
    """A random instance of the paper's scenario: noise, clouds, target, prior, start."""
    clouds = Regions(
        tuple(
            Disc(rng.uniform(-4.0, 4.0, 2), float(rng.uniform(0.5, 2.5)))
            for _ in range(int(rng.integers(0, 3)))
        )
    )
    max_range = float(rng.uniform(4.0, 20.0))
    robot = SpeedHeadingRobot(slowdown=float(rng.choice([0.5, 1.0])), slow_regions=clouds)
    sensor: Any = RangeSensor(
        r0=float(rng.uniform(0.05, 0.5)),
        r_slope=float(rng.uniform(0.0, 0.2)),
        cloud_factor=float(rng.uniform(1.0, 20.0)),
        max_range=max_range,
        clouds=clouds,
    )
    if bearing:
        r_par, r_perp = rng.uniform(0.05, 0.5, 2)
        sensor = BearingSensor(float(r_par), float(r_perp), float(rng.uniform(0.0, 0.2)))
    target = constant_velocity_target(1.0, float(rng.uniform(0.01, 1.0)))
    if far:
        p0 = np.array([max_range + 3.0 * N + 2.0, 0.0])
    elif lattice:
        p0 = rng.integers(-5, 6, 2).astype(float)
    else:
        p0 = rng.uniform(-5.0, 5.0, 2)
    x0 = np.concatenate([p0, np.zeros(2)])
    y0 = np.concatenate([rng.uniform(-2.0, 2.0, 2), rng.uniform(-1.0, 1.0, 2)])
    B = rng.standard_normal((4, 4))
    Sigma0 = B @ B.T / 4.0 + float(rng.uniform(0.05, 1.0)) * np.eye(4)
    return PlanningProblem(
        robot=robot,
        x0=x0,
        sensor=sensor,
        targets=[TrackedTarget(target, y0, Sigma0)],
        horizon=N,
        cost=cost,
        filter=filt,
    )


def problem_set(seed: int, count: int, horizons: tuple[int, ...]) -> list[PlanningProblem]:
    rng = np.random.default_rng(seed)
    out = []
    for i in range(count):
        N = horizons[i % len(horizons)]
        kinds: list[tuple[CostName, str]] = [
            ("state", "uif"),
            ("state+input", "uif"),
            ("state", "kalman"),
        ]
        cost, filt = kinds[i % 3]
        out.append(
            random_problem(
                rng,
                N,
                cost=cost,
                filt=filt,
                far=(i % 4 == 2 and N >= 3),
                lattice=(i % 5 != 4),
                bearing=(i % 2 == 1),
            )
        )
    return out


# --------------------------------------------------------------------------- brute force


def brute_force(problem: PlanningProblem) -> tuple[float, tuple[int, ...]]:
    """Minimum cost over all |U|^N control sequences, written independently of the engine:
    the paper's robot and range sensor re-implemented from their formulas, the plain NumPy
    covariance-form map (or the Kalman Riccati map), no merging, all controls (duplicates
    included). Sequences are enumerated with itertools.product and propagated together."""
    robot = problem.robot
    sensor = problem.sensor
    assert isinstance(robot, SpeedHeadingRobot)
    assert isinstance(sensor, RangeSensor | BearingSensor)
    U = np.array(
        [(s, h) for s in robot.speeds for h in robot.headings], dtype=np.float64
    )  # (m, 2) in the robot's order: speeds × headings
    N = problem.horizon
    seqs = np.array(list(itertools.product(range(len(U)), repeat=N)), dtype=np.intp)
    S = seqs.shape[0]
    x = np.tile(problem.x0, (S, 1))
    Sigma = np.tile(problem.targets[0].Sigma0, (S, 1, 1))
    Sigma_d = np.full((S, problem.n_d, problem.n_d), np.nan)
    A, G, Q = problem.targets[0].model.matrices(0)
    y = problem.targets[0].y0.copy()
    for k in range(N):
        speed, heading = U[seqs[:, k], 0], U[seqs[:, k], 1]
        kappa = np.where(robot.slow_regions.contains(x[:, :2]), robot.slowdown, 1.0)
        v = np.stack([speed * np.cos(heading), speed * np.sin(heading)], axis=1)
        v = np.where(np.abs(v) < 1e-12, 0.0, v) * kappa[:, None]
        x = np.concatenate([x[:, :2] + robot.tau * v, v], axis=1)
        y = A @ y
        if isinstance(sensor, BearingSensor):
            R = sensor.noise_covariance(x, y)
        else:
            R = paper_noise_covariance(sensor, x[:, :2], y)
        if problem.filter == "uif":
            Sigma, Sigma_d = uif_covariance_covariance_form(Sigma, A, G, np.eye(4), Q, R)
        else:
            Sigma = kalman_covariance(Sigma, A, np.eye(4), Q, R)
    cost = np.linalg.slogdet(Sigma)[1]
    if problem.cost == "state+input":
        cost = cost + np.linalg.slogdet(Sigma_d)[1]
    i = int(np.argmin(cost))
    return float(cost[i]), tuple(int(u) for u in seqs[i])


def close(a: float, b: float, tol: float = 1e-7) -> bool:
    return abs(a - b) <= tol * (1.0 + abs(b))


# --------------------------------------------------------------------------- exactness


def test_exhaustive_equals_brute_force() -> None:
    probs = problem_set(1, 24, (1, 2, 3))
    for p in probs:
        best, _ = brute_force(p)
        got = exhaustive(p)
        assert close(got.cost, best, 1e-9), (p.cost, p.filter, got.cost, best)


@pytest.mark.slow
def test_rvi_without_pruning_slack_equals_exhaustive() -> None:
    probs = problem_set(2, 60, (1, 2, 3, 4))
    redundant = 0
    for p in probs:
        ref = exhaustive(p)
        got = rvi(p, epsilon=0.0, delta=0.0)
        assert close(got.cost, ref.cost), (p.horizon, p.cost, p.filter, got.cost, ref.cost)
        assert got.cost >= ref.cost - 1e-9 * (1 + abs(ref.cost))
        redundant += got.stats.pruned.get("redundant", 0)
    assert redundant > 0, "no node was ever pruned: the comparison would be vacuous"


def test_greedy_equals_exhaustive_for_one_step() -> None:
    for p in problem_set(3, 15, (1,)):
        g, e = greedy(p), exhaustive(p)
        assert close(g.cost, e.cost, 1e-12)
        assert g.cost == pytest.approx(brute_force(p)[0], rel=1e-10, abs=1e-10)


@pytest.mark.parametrize("eps,delta", [(0.1, 1.0), (1.0, 3.0), (0.01, math.inf), (0.5, 0.0)])
def test_pruned_planners_never_beat_exhaustive(eps: float, delta: float) -> None:
    for p in problem_set(4, 12, (2, 3, 4)):
        ref = exhaustive(p).cost
        slack = 1e-9 * (1 + abs(ref))
        assert rvi(p, eps, delta).cost >= ref - slack
        assert greedy(p).cost >= ref - slack


def test_every_pruned_node_is_redundant() -> None:
    """Re-check every pruned node: α in the simplex certifies Σ + εI ⪰ Σ α_i Σ_i by an
    independent eigenvalue computation, and a sample is re-decided by an SDP in cvxpy."""
    events: list[PruneEvent] = []
    settings = [(0.0, 0.0), (0.05, 0.5), (0.3, 2.0), (0.02, math.inf)]
    for i, p in enumerate(problem_set(5, 8, (3, 4))):
        eps, delta = settings[i % len(settings)]
        rvi(p, eps, delta, on_prune=events.append)
    assert len(events) > 50
    assert any(ev.others.shape[0] >= 2 for ev in events)
    for ev in events:
        alpha = ev.decision.alpha
        assert ev.decision.redundant and alpha is not None
        assert alpha.shape == (ev.others.shape[0],)
        assert np.all(alpha >= 0) and abs(alpha.sum() - 1) < 1e-9
        n = ev.Sigma.shape[0]
        gap = ev.Sigma + ev.epsilon * np.eye(n) - np.tensordot(alpha, ev.others, axes=1)
        scale = max(np.max(np.diag(ev.Sigma)) + ev.epsilon, np.max(np.diagonal(ev.others, 0, 1, 2)))
        assert np.linalg.eigvalsh(gap)[0] >= -1e-8 * scale
    # Independent SDP on a sample (multi-matrix sets first).
    sample = (
        sorted(events, key=lambda e: -e.others.shape[0])[:6] + events[:: max(1, len(events) // 6)]
    )
    for ev in sample[:12]:
        K = ev.others.shape[0]
        a, t = cp.Variable(K), cp.Variable()
        n = ev.Sigma.shape[0]
        lhs = ev.Sigma + ev.epsilon * np.eye(n) - sum(a[i] * ev.others[i] for i in range(K))
        prob = cp.Problem(
            cp.Maximize(t), [a >= 0, cp.sum(a) == 1, (lhs + lhs.T) / 2 - t * np.eye(n) >> 0]
        )
        prob.solve(solver=cp.SCS, eps_abs=1e-9, eps_rel=1e-9, max_iters=100_000)
        assert prob.status == cp.OPTIMAL
        assert prob.value >= -1e-6


def test_prescreen_makes_the_same_decisions_as_the_exact_test_alone() -> None:
    settings = [(0.1, 1.0), (0.01, math.inf), (0.0, 0.0), (0.05, 2.0)]
    methods: set[str] = set()
    for i, p in enumerate(problem_set(6, 8, (3, 4))):
        eps, delta = settings[i % len(settings)]
        fast = rvi(p, eps, delta)
        slow = rvi(p, eps, delta, prescreen=False)
        methods |= set(slow.stats.redundancy_checks)
        assert np.array_equal(fast.controls, slow.controls)
        assert fast.cost == slow.cost
        assert fast.stats.nodes_kept == slow.stats.nodes_kept
        assert fast.stats.pruned == slow.stats.pruned
    assert methods - {"dominance"}, "only the dominance path was exercised"


def test_merging_never_changes_the_optimal_cost() -> None:
    merged = 0
    for p in problem_set(7, 14, (2, 3, 4)):
        on, off = exhaustive(p, merge=True), exhaustive(p, merge=False)
        assert on.cost == pytest.approx(off.cost, rel=1e-12, abs=1e-12)
        assert off.stats.pruned == {}
        merged += on.stats.pruned.get("merged", 0)
        r_on, r_off = rvi(p, 0.0, 0.0, merge=True), rvi(p, 0.0, 0.0, merge=False)
        assert close(r_on.cost, off.cost) and close(r_off.cost, off.cost)
    assert merged > 0, "no merge happened: the comparison would be vacuous"


# --------------------------------------------------------------------------- anytime


def test_anytime_with_ample_budget_is_exact() -> None:
    for p in problem_set(8, 6, (3, 4)):
        ref = exhaustive(p).cost
        got = anytime(p, node_budget=10_000_000)
        assert got.method == "anytime"
        assert got.stats.rounds == 7 and got.stats.epsilon == 0.0 and got.stats.delta == 0.0
        assert close(got.cost, ref)


def test_anytime_keeps_a_valid_plan_on_any_budget() -> None:
    p = problem_set(9, 1, (5,))[0]
    g = greedy(p)
    tiny = anytime(p, node_budget=1)
    assert tiny.stats.rounds == 0 and math.isnan(tiny.stats.epsilon)
    assert np.array_equal(tiny.controls, g.controls) and tiny.cost == g.cost
    timed = anytime(p, time_budget=1e-9)
    assert timed.stats.rounds == 0 and timed.cost == g.cost
    seen: list[float] = []
    mid = anytime(p, node_budget=5_000, on_improve=lambda pl: seen.append(pl.cost))
    assert mid.stats.nodes_expanded <= 5_000
    assert mid.cost <= g.cost
    assert seen[0] == g.cost and seen[-1] == mid.cost
    assert all(b < a for a, b in itertools.pairwise(seen))


def test_dispatcher_runs_every_planner() -> None:
    p = problem_set(10, 1, (3,))[0]
    costs: dict[str, Any] = {}
    for method in ("greedy", "exhaustive", "rvi", "anytime"):
        pl = plan(p, method=method)
        assert pl.method == method
        costs[method] = pl.cost
    assert min(costs.values()) >= costs["exhaustive"] - 1e-9
