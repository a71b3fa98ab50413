"""Tests of the optimality certificate (infoacq.planning.certification).

The certificate is checked against exhaustive search (the exact optimum ``J*``) on hundreds
of random small problems: ``lower_bound <= J* <= cost`` of every planner. Its pieces are
checked against independent references (enumeration of control sequences for the reachable
sets, eigenvalues for the information upper bound), and the test harness is shown to catch
an invalid bound (``H̄`` that is not an upper bound).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest

from infoacq.errors import ModelError
from infoacq.models import (
    Disc,
    LinearTarget,
    RangeSensor,
    Rectangle,
    Regions,
    SpeedHeadingRobot,
    constant_velocity_target,
)
from infoacq.planning import PlanningProblem, plan
from infoacq.planning.certification import (
    ROUNDOFF_ALLOWANCE,
    certificate,
    certify,
    information_matrices,
    information_upper_bound,
    optimal_cost_lower_bound,
    reachable_states,
    relaxed_cost,
    step_sensor_bounds,
)
from infoacq.sim.episode import run_streams
from infoacq.sim.scenario import builtin_scenario

SEED = 20210918


# --------------------------------------------------------------------------- random problems


@dataclass(frozen=True, eq=False)
class AnisotropicSensor:
    """A sensor whose noise is *not* a scalar multiple of one matrix: ``R = diag(r(x) · w(x))``
    with per-axis weights that change with the robot's bearing to the target."""

    C: np.ndarray
    r0: float
    slope: float

    @property
    def n_z(self) -> int:
        return int(self.C.shape[0])

    def noise_covariance(self, x: Any, y: Any) -> np.ndarray:
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        d = x[..., :2] - y[..., :2]
        dist = np.sqrt(np.sum(d**2, axis=-1))
        bearing = np.arctan2(d[..., 1], d[..., 0])
        p = self.n_z
        w = 1.0 + 0.8 * np.cos(bearing[..., None] + np.arange(p) * 1.3) ** 2
        r = (self.r0 + self.slope * dist)[..., None] * w
        return r[..., :, None] * np.eye(p)


def _clouds(rng: np.random.Generator) -> Regions:
    members: list[Any] = []
    for _ in range(int(rng.integers(0, 3))):
        if rng.uniform() < 0.5:
            lo = rng.uniform(-8, 6, 2)
            members.append(Rectangle(lo, lo + rng.uniform(1, 8, 2)))
        else:
            members.append(Disc(rng.uniform(-8, 8, 2), float(rng.uniform(1, 5))))
    return Regions(tuple(members))


def random_problem(rng: np.random.Generator) -> PlanningProblem:
    """A random small problem: robot, clouds, sensor, prior, horizon 1-4, cost and filter."""
    tau = float(rng.choice([0.5, 1.0]))
    speeds = tuple(sorted(rng.choice([0.0, 0.5, 1.0, 2.0], int(rng.integers(1, 4)), False)))
    n_head = int(rng.choice([2, 3, 4]))
    headings = tuple(rng.uniform(-np.pi, np.pi, n_head)) if rng.uniform() < 0.3 else (
        0.0, np.pi / 2, np.pi, -np.pi / 2
    )[:n_head]
    clouds = _clouds(rng)
    robot = SpeedHeadingRobot(
        speeds=speeds, headings=headings, tau=tau, slowdown=float(rng.uniform(0.3, 1.0)),
        slow_regions=clouds,
    )
    target = constant_velocity_target(tau, float(rng.uniform(0.01, 1.0)))
    if rng.uniform() < 0.2:
        sensor: Any = AnisotropicSensor(
            np.eye(4)[: int(rng.choice([2, 4]))] if rng.uniform() < 0.5 else np.eye(4),
            float(rng.uniform(0.05, 1.0)), float(rng.uniform(0.0, 0.3)),
        )
    else:
        r0 = float(rng.uniform(0.02, 1.0))
        slope = float(rng.uniform(0.0, 0.3))
        max_range = float(rng.uniform(3.0, 25.0))
        cloud_factor = float(rng.uniform(1.0, 10.0))
        worst = (r0 + slope * max_range) * cloud_factor
        sensor = RangeSensor(
            r0=r0, r_slope=slope, cloud_factor=cloud_factor, max_range=max_range,
            out_of_range_variance=max(worst, 10.0 ** float(rng.uniform(2, 6))), clouds=clouds,
        )
    B = rng.standard_normal((4, 4))
    Sigma0 = B @ B.T * float(rng.uniform(0.05, 3.0)) + 0.01 * np.eye(4)
    y0 = np.r_[rng.uniform(-3, 3, 2), rng.uniform(-1.5, 1.5, 2)]
    x0 = np.r_[y0[:2] + rng.uniform(-12, 12, 2), 0.0, 0.0]
    m = len(set(robot.control_representatives.tolist()))
    N = int(rng.integers(1, 5))
    while m**N > 3000:
        N -= 1
    flt = "kalman" if rng.uniform() < 0.2 else "uif"
    cost = "state+input" if flt == "uif" and rng.uniform() < 0.35 else "state"
    return PlanningProblem(robot, x0, target, sensor, Sigma0, y0, N, cost=cost, filter=flt)


# --------------------------------------------------------------------------- the pieces


def test_reachable_states_equal_enumeration_of_control_sequences() -> None:
    rng = np.random.default_rng(SEED)
    for _ in range(6):
        p = random_problem(rng)
        layers = reachable_states(p.robot, p.x0, 3)
        x = p.x0[None]
        for k in range(1, 4):
            # Every control (not only representatives), every sequence of length k.
            seqs = itertools.product(range(p.robot.controls.shape[0]), repeat=k)
            ends = set()
            for seq in seqs:
                s = p.x0
                for u in seq:
                    s = p.robot.step(s)[u]
                ends.add(tuple((s + 0.0).tolist()))
            got = {tuple(r.tolist()) for r in layers[k - 1]}
            assert got == ends
            x = p.robot.step(x).reshape(-1, 4)


def _random_psd_batch(rng: np.random.Generator, L: int, n: int, rank: int) -> np.ndarray:
    """``L`` PSD matrices sharing a random ``rank``-dimensional range (common null space)."""
    V = np.linalg.qr(rng.standard_normal((n, n)))[0][:, :rank]
    out = np.empty((L, n, n))
    for i in range(L):
        B = rng.standard_normal((rank, rank)) * rng.uniform(0.01, 10.0)
        out[i] = V @ (B @ B.T) @ V.T
    return out


def test_information_upper_bound_dominates_every_matrix() -> None:
    rng = np.random.default_rng(SEED + 1)
    for _ in range(200):
        n = int(rng.integers(1, 6))
        H = _random_psd_batch(rng, int(rng.integers(1, 40)), n, int(rng.integers(1, n + 1)))
        Hbar, _ = information_upper_bound(H)
        scale = float(np.max(np.linalg.eigvalsh(H)))
        worst = float(np.min(np.linalg.eigvalsh(Hbar[None] - H)))
        assert worst >= -1e-10 * scale


def test_information_upper_bound_is_tight_for_scalar_multiples() -> None:
    rng = np.random.default_rng(SEED + 2)
    for _ in range(50):
        n = int(rng.integers(1, 6))
        H0 = _random_psd_batch(rng, 1, n, n)[0] + 0.1 * np.eye(n)
        h = rng.uniform(0.01, 5.0, int(rng.integers(1, 20)))
        Hbar, _ = information_upper_bound(h[:, None, None] * H0)
        # the least upper bound of {h_i H0} is max(h) H0
        np.testing.assert_allclose(Hbar, h.max() * H0, rtol=1e-9, atol=1e-9 * h.max())


def test_range_sensor_uses_the_best_reachable_state() -> None:
    """Scalar case: R̄_k is the sensor's own R at the reachable state of least variance."""
    rng = np.random.default_rng(SEED + 3)
    for _ in range(10):
        p = random_problem(rng)
        if not isinstance(p.sensor, RangeSensor):
            continue
        eq = step_sensor_bounds(p)
        assert eq.kind == "scalar"
        for k, X in enumerate(reachable_states(p.robot, p.x0, p.horizon), start=1):
            r = p.sensor.variance(X, p.target_means[k])
            np.testing.assert_array_equal(eq.R[k - 1], r.min() * np.eye(p.sensor.n_z))


# --------------------------------------------------------------------------- validity


def test_lower_bound_below_optimum_below_every_planner_on_random_problems() -> None:
    """lb <= J* (exhaustive) <= RVI cost and lb <= greedy cost, on 300 random problems."""
    rng = np.random.default_rng(SEED + 4)
    counts = {"problems": 0, "greedy >= rvi": 0, "greedy > rvi": 0, "certified": 0,
              "common": 0, "kalman": 0, "state+input": 0}
    rel_gaps = []
    for _ in range(300):
        p = random_problem(rng)
        eps = float(rng.choice([0.0, 0.05, 0.1, 0.5]))
        dlt = float(rng.choice([0.0, 0.5, 1.0, 3.0]))
        J = plan(p, "exhaustive").cost
        r = plan(p, "rvi", epsilon=eps, delta=dlt).cost
        g = plan(p, "greedy").cost
        cert = certificate(p)
        lb = cert.lower_bound
        assert math.isfinite(lb)
        assert lb <= J, (lb, J)
        assert r >= J - 1e-12 * (1 + abs(J))
        assert lb <= g and lb <= r
        counts["problems"] += 1
        counts["greedy >= rvi"] += int(g >= r - 1e-12)
        counts["greedy > rvi"] += int(g > r + 1e-12)
        counts["certified"] += int(J - lb < 1e-6)
        counts["common"] += int(cert.kind == "common")
        counts["kalman"] += int(p.filter == "kalman")
        counts["state+input"] += int(p.cost == "state+input")
        rel_gaps.append(J - lb)
    # The generator covers every branch of the construction.
    assert counts["common"] >= 20 and counts["kalman"] >= 20 and counts["state+input"] >= 20
    print(f"\ncertificate on random problems: {counts}; J* − lb: median"
          f" {np.median(rel_gaps):.3g}, 90% {np.quantile(rel_gaps, 0.9):.3g},"
          f" max {np.max(rel_gaps):.3g}")


def test_deeper_certificates_are_valid_and_not_looser() -> None:
    """depth = 1, 2 are valid; with scalar-multiple noise they never decrease the bound."""
    rng = np.random.default_rng(SEED + 5)
    for _ in range(40):
        p = random_problem(rng)
        J = plan(p, "exhaustive").cost
        c0 = certificate(p, 0)
        prev = c0.lower_bound
        for depth in (1, 2):
            c = certificate(p, depth)
            assert c.lower_bound <= J
            if c0.kind == "scalar":
                assert c.lower_bound >= prev - 1e-12 * (1 + abs(prev))
            prev = c.lower_bound


def test_full_depth_is_the_exhaustive_optimum() -> None:
    rng = np.random.default_rng(SEED + 6)
    for _ in range(10):
        p = random_problem(rng)
        J = plan(p, "exhaustive").cost
        lb = optimal_cost_lower_bound(p, depth=p.horizon)
        assert lb == pytest.approx(J - ROUNDOFF_ALLOWANCE * (1 + abs(J)), rel=1e-12)


def test_single_reachable_state_gives_the_exact_cost() -> None:
    """A robot that cannot move has one plan; the bound equals its cost (up to the
    round-off allowance)."""
    robot = SpeedHeadingRobot(speeds=(0.0,))
    target = constant_velocity_target(1.0, 0.1)
    sensor = RangeSensor(r0=0.2, r_slope=0.1, max_range=15.0)
    for cost in ("state", "state+input"):
        p = PlanningProblem(robot, np.array([3.0, -4.0, 0, 0]), target, sensor, np.eye(4),
                            np.array([0.0, 0.0, 1.0, 0.5]), 4, cost=cost)
        J = plan(p, "greedy").cost
        lb = optimal_cost_lower_bound(p)
        assert J - 2 * ROUNDOFF_ALLOWANCE * (1 + abs(J)) <= lb <= J


def test_the_check_fails_when_H_bar_is_not_an_upper_bound() -> None:
    """Propagating with R at the *worst* reachable state (H̄ not an upper bound) exceeds the
    optimum on some problems; the valid bound never does on the same problems."""
    rng = np.random.default_rng(SEED + 7)
    violations = 0
    for _ in range(40):
        p = random_problem(rng)
        if not isinstance(p.sensor, RangeSensor):
            continue
        J = plan(p, "exhaustive").cost
        worst = []
        for k, X in enumerate(reachable_states(p.robot, p.x0, p.horizon), start=1):
            R = p.sensor.noise_covariance(X, p.target_means[k])
            worst.append(R[int(np.argmax(R[:, 0, 0]))])
        C = np.broadcast_to(p.sensor.C, (p.horizon, *p.sensor.C.shape))
        bad = float(relaxed_cost(p, p.Sigma0[None], C, np.stack(worst))[0])
        violations += int(bad > J + 1e-9)
        assert optimal_cost_lower_bound(p) <= J
    assert violations >= 5


# --------------------------------------------------------------------------- non-triviality


def _paper_problems(count: int) -> list[PlanningProblem]:
    sc = builtin_scenario("paper")
    out = []
    for i in range(count):
        s = run_streams(sc.study.seed, i)
        out.append(sc.problem_at(sc.start_state(i, s.start), sc.initial_estimate(s.estimate),
                                 sc.sigma0(), policy="rvi"))
    return out


def test_bound_is_finite_and_much_tighter_than_the_best_possible_sensor_bound() -> None:
    """On the paper's scenario the bound is finite and strictly above the naive bound that
    gives every step the best measurement the sensor can ever make (``R = r0 I``, target at
    the robot, no cloud); its gap to the optimum is a small fraction of the naive gap."""
    gaps, naive_gaps = [], []
    for p in _paper_problems(6):
        J = plan(p, "exhaustive").cost
        lb = optimal_cost_lower_bound(p)
        N = p.horizon
        R0 = np.broadcast_to(p.sensor.r0 * np.eye(4), (N, 4, 4))
        naive = float(relaxed_cost(p, p.Sigma0[None], np.broadcast_to(p.sensor.C, (N, 4, 4)),
                                   R0)[0])
        assert math.isfinite(lb) and naive < lb <= J
        gaps.append(J - lb)
        naive_gaps.append(J - naive)
    print(f"\npaper scenario: J* − lb {np.round(gaps, 4)}; J* − naive {np.round(naive_gaps, 3)}")
    assert np.mean(gaps) < 0.2 * np.mean(naive_gaps)


def test_common_bound_for_a_sensor_that_is_not_a_scalar_multiple() -> None:
    rng = np.random.default_rng(SEED + 8)
    target = constant_velocity_target(1.0, 0.1)
    robot = SpeedHeadingRobot()
    for _ in range(10):
        sensor = AnisotropicSensor(np.eye(4), float(rng.uniform(0.05, 1)), 0.2)
        y0 = np.r_[rng.uniform(-3, 3, 2), 0.5, -0.5]
        p = PlanningProblem(robot, np.r_[y0[:2] + rng.uniform(-8, 8, 2), 0, 0], target, sensor,
                            np.eye(4), y0, 3)
        eq = step_sensor_bounds(p)
        assert eq.kind == "common"
        # H̄_k dominates H(x) at every reachable state.
        for k, X in enumerate(reachable_states(robot, p.x0, 3), start=1):
            H = information_matrices(sensor.C, sensor.noise_covariance(X, p.target_means[k]))
            Hbar = information_matrices(eq.C[k - 1], eq.R[k - 1][None])[0]
            assert np.min(np.linalg.eigvalsh(Hbar[None] - H)) >= -1e-10 * np.max(H)
        assert certificate(p).lower_bound <= plan(p, "exhaustive").cost


@dataclass(frozen=True, eq=False)
class HalfIsotropicSensor(AnisotropicSensor):
    """Isotropic noise (a scalar multiple of I) left of x = 0, anisotropic right of it: the
    per-step bounds mix the "scalar" and "common" constructions."""

    def noise_covariance(self, x: Any, y: Any) -> np.ndarray:
        x = np.asarray(x, dtype=np.float64)
        aniso = super().noise_covariance(x, y)
        iso = np.trace(aniso, axis1=-2, axis2=-1)[..., None, None] / self.n_z * np.eye(self.n_z)
        return np.where((x[..., 0] < 0.0)[..., None, None], iso, aniso)


def test_mixed_scalar_and_common_bounds_are_valid_at_every_depth() -> None:
    rng = np.random.default_rng(SEED + 10)
    robot = SpeedHeadingRobot()
    target = constant_velocity_target(1.0, 0.2)
    kinds = set()
    for _ in range(8):
        sensor = HalfIsotropicSensor(np.eye(4), float(rng.uniform(0.05, 1)), 0.2)
        y0 = np.r_[rng.uniform(-3, 3, 2), rng.uniform(-1, 1, 2)]
        x0 = np.r_[rng.uniform(-6, -1), rng.uniform(-4, 4), 0, 0]
        p = PlanningProblem(robot, x0, target, sensor, np.eye(4), y0, 3,
                            cost="state+input" if rng.uniform() < 0.5 else "state")
        J = plan(p, "exhaustive").cost
        for depth in (0, 1, 2):
            c = certificate(p, depth)
            kinds.add(c.kind)
            assert c.lower_bound <= J
    assert "common" in kinds


# --------------------------------------------------------------------------- API


def test_certify_sets_the_lower_bound_and_the_gap_certificate() -> None:
    rng = np.random.default_rng(SEED + 9)
    for _ in range(10):
        p = random_problem(rng)
        J = plan(p, "exhaustive").cost
        g = plan(p, "greedy", certify=False)
        assert math.isnan(g.lower_bound)
        c = certify(g, p)
        assert c.lower_bound == optimal_cost_lower_bound(p)
        assert c.gap_certificate >= c.cost - J >= 0.0
        assert dataclasses.replace(c, lower_bound=g.lower_bound).cost == g.cost


def test_certify_refuses_a_plan_of_another_horizon() -> None:
    robot = SpeedHeadingRobot()
    target = constant_velocity_target()
    sensor = RangeSensor()
    kw: dict[str, Any] = dict(robot=robot, x0=np.array([5.0, 0, 0, 0]), target=target,
                              sensor=sensor, Sigma0=np.eye(4), y0=np.zeros(4))
    p2 = PlanningProblem(horizon=2, **kw)
    p3 = PlanningProblem(horizon=3, **kw)
    with pytest.raises(ModelError, match="horizon"):
        certify(plan(p2, "greedy"), p3)
    with pytest.raises(ModelError, match="depth"):
        optimal_cost_lower_bound(p2, depth=-1)


def test_time_varying_target_uses_each_steps_matrices() -> None:
    """k0 > 0 and a time-varying target: the bound stays valid."""
    from infoacq.models import TimeVaryingTarget, constant_velocity_matrices

    mats = [constant_velocity_matrices(1.0, q) for q in (0.05, 0.5, 0.1, 1.0, 0.2)]
    target = TimeVaryingTarget(*(np.stack([m[i] for m in mats]) for i in range(3)))
    assert isinstance(target, LinearTarget)
    p = PlanningProblem(SpeedHeadingRobot(), np.array([6.0, 2.0, 0, 0]), target, RangeSensor(),
                        np.eye(4), np.array([0.0, 0, 1, 0]), 3, k0=2)
    assert optimal_cost_lower_bound(p, depth=1) <= plan(p, "exhaustive").cost
