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

from infoacq.errors import ModelError, PlanningError
from infoacq.models import (
    Disc,
    LinearTarget,
    RangeSensor,
    Rectangle,
    Regions,
    SpeedHeadingRobot,
    constant_velocity_target,
)
from infoacq.models.linear_sensor import LinearSensor
from infoacq.planning import PlanningProblem, TrackedTarget, plan
from infoacq.planning.certification import (
    CERTIFICATE_MIN_WORK,
    CERTIFICATE_WORK_FACTOR,
    ROUNDOFF_ALLOWANCE,
    certificate,
    certify,
    default_work_budget,
    information_matrices,
    information_upper_bound,
    optimal_cost_lower_bound,
    reachable_states,
)
from infoacq.planning.reachable_sets import reachable_prefix
from infoacq.planning.receding import RecedingHorizonController
from infoacq.planning.relaxation import relaxed_cost
from infoacq.planning.step_bounds import step_sensor_bounds
from infoacq.sim.episode import run_streams
from infoacq.sim.scenario import builtin_scenario, with_overrides
from infoacq.sim.world import initial_estimate, initial_problem, problem_at, start_state
from tests.helpers import one_target_problem

SEED = 20210918


# --------------------------------------------------------------------------- random problems


@dataclass(frozen=True, eq=False)
class AnisotropicSensor(LinearSensor):
    """A sensor whose noise is *not* a scalar multiple of one matrix: ``R = diag(r(x) · w(x))``
    with per-axis weights that change with the robot's bearing to the target."""

    observation: np.ndarray
    r0: float
    slope: float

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
    headings = (
        tuple(rng.uniform(-np.pi, np.pi, n_head))
        if rng.uniform() < 0.3
        else (0.0, np.pi / 2, np.pi, -np.pi / 2)[:n_head]
    )
    clouds = _clouds(rng)
    robot = SpeedHeadingRobot(
        speeds=speeds,
        headings=headings,
        tau=tau,
        slowdown=float(rng.uniform(0.3, 1.0)),
        slow_regions=clouds,
    )
    target = constant_velocity_target(tau, float(rng.uniform(0.01, 1.0)))
    if rng.uniform() < 0.2:
        sensor: Any = AnisotropicSensor(
            np.eye(4)[: int(rng.choice([2, 4]))] if rng.uniform() < 0.5 else np.eye(4),
            float(rng.uniform(0.05, 1.0)),
            float(rng.uniform(0.0, 0.3)),
        )
    else:
        r0 = float(rng.uniform(0.02, 1.0))
        slope = float(rng.uniform(0.0, 0.3))
        max_range = float(rng.uniform(3.0, 25.0))
        cloud_factor = float(rng.uniform(1.0, 10.0))
        worst = (r0 + slope * max_range) * cloud_factor
        sensor = RangeSensor(
            r0=r0,
            r_slope=slope,
            cloud_factor=cloud_factor,
            max_range=max_range,
            out_of_range_variance=max(worst, 10.0 ** float(rng.uniform(2, 6))),
            clouds=clouds,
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
    return PlanningProblem(
        robot=robot,
        x0=x0,
        sensor=sensor,
        targets=[TrackedTarget(target, y0, Sigma0)],
        horizon=N,
        cost=cost,
        filter=flt,
    )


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


def _fresh_reachable(robot: Any, x0: np.ndarray, steps: int) -> list[np.ndarray]:
    """Breadth-first search with numpy's exact row de-duplication (lexicographic order)."""
    reps = np.unique(robot.control_representatives)
    x, out = np.asarray(x0, dtype=np.float64)[None], []
    for _ in range(steps):
        x = np.unique(robot.step(x)[:, reps].reshape(-1, 4) + 0.0, axis=0)
        out.append(x)
    return out


def test_remembered_reachable_sets_equal_a_fresh_search() -> None:
    """Receding-horizon use: each start is a successor of the previous one, so the sets come
    from the remembered ones. They must equal a fresh search row for row (bitwise, same
    order), across cloud edges, for shorter and longer horizons and for revisited starts."""
    rng = np.random.default_rng(SEED + 13)
    clouds = Regions((Rectangle([2.0, -3.0], [9.0, 4.0]), Disc([-4.0, 2.0], 3.0)))
    robot = SpeedHeadingRobot(
        speeds=(0.0, 1.0, 2.0),
        headings=(0.0, 1.0, 2.5, -1.7),
        tau=0.7,
        slowdown=0.4,
        slow_regions=clouds,
    )
    x = np.array([-1.0, 0.5, 0.0, 0.0])
    starts = []
    for _ in range(40):
        steps = int(rng.integers(1, 6))
        got = reachable_states(robot, x, steps)
        want = _fresh_reachable(robot, x, steps)
        assert len(got) == steps
        for a, b in zip(got, want, strict=True):
            assert a.shape == b.shape and np.array_equal(a, b)
            assert not a.flags.writeable
        starts.append(x)
        x = robot.step(x)[int(rng.integers(0, robot.controls.shape[0]))]
        if rng.uniform() < 0.1:  # jump back to an earlier start
            x = starts[int(rng.integers(0, len(starts)))]
    sizes = [len(X) for X in _fresh_reachable(robot, x, 4)]
    limit = sizes[1]  # the first two layers fit (and are remembered), a later one does not
    first_over = next(k for k, n in enumerate(sizes, start=1) if n > limit)
    reachable_states(robot, x, 2)
    with pytest.raises(PlanningError, match=f"at step {first_over} has"):
        reachable_states(robot, x, 4, max_states=limit)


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
            r = p.sensor.variance(X, p.target_means[0][k])
            np.testing.assert_array_equal(eq.R[k - 1], r.min() * np.eye(p.sensor.n_z))


# --------------------------------------------------------------------------- validity


@pytest.mark.slow
def test_lower_bound_below_optimum_below_every_planner_on_random_problems() -> None:
    """lb <= J* (exhaustive) <= RVI cost and lb <= greedy cost, on 300 random problems."""
    rng = np.random.default_rng(SEED + 4)
    counts = {
        "problems": 0,
        "greedy >= rvi": 0,
        "greedy > rvi": 0,
        "certified": 0,
        "common": 0,
        "kalman": 0,
        "state+input": 0,
    }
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
    print(
        f"\ncertificate on random problems: {counts}; J* − lb: median"
        f" {np.median(rel_gaps):.3g}, 90% {np.quantile(rel_gaps, 0.9):.3g},"
        f" max {np.max(rel_gaps):.3g}"
    )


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
        p = PlanningProblem(
            robot=robot,
            x0=np.array([3.0, -4.0, 0, 0]),
            sensor=sensor,
            targets=[TrackedTarget(target, np.array([0.0, 0.0, 1.0, 0.5]), np.eye(4))],
            horizon=4,
            cost=cost,
        )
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
            R = p.sensor.noise_covariance(X, p.target_means[0][k])
            worst.append(R[int(np.argmax(R[:, 0, 0]))])
        C0 = p.sensor.observation_matrix(p.x0, p.targets[0].y0)
        C = np.broadcast_to(C0, (p.horizon, *C0.shape))
        bad = float(relaxed_cost(p, p.targets[0].Sigma0[None], C, np.stack(worst))[0])
        violations += int(bad > J + 1e-9)
        assert optimal_cost_lower_bound(p) <= J
    assert violations >= 5


# --------------------------------------------------------------------------- non-triviality


def _paper_problems(count: int) -> list[PlanningProblem]:
    sc = builtin_scenario("paper")
    out = []
    for i in range(count):
        s = run_streams(sc.study.seed, i)
        out.append(
            problem_at(
                sc,
                start_state(sc, i, s.start),
                initial_estimate(sc, s.estimate),
                sc.sigma0(),
                policy="rvi",
            )
        )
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
        naive = float(
            relaxed_cost(
                p,
                p.targets[0].Sigma0[None],
                np.broadcast_to(p.sensor.observation_matrix(p.x0, p.targets[0].y0), (N, 4, 4)),
                R0,
            )[0]
        )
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
        p = PlanningProblem(
            robot=robot,
            x0=np.r_[y0[:2] + rng.uniform(-8, 8, 2), 0, 0],
            sensor=sensor,
            targets=[TrackedTarget(target, y0, np.eye(4))],
            horizon=3,
        )
        eq = step_sensor_bounds(p)
        assert eq.kind == "common"
        # H̄_k dominates H(x) at every reachable state.
        for k, X in enumerate(reachable_states(robot, p.x0, 3), start=1):
            H = information_matrices(
                sensor.observation, sensor.noise_covariance(X, p.target_means[0][k])
            )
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


@pytest.mark.slow
def test_mixed_scalar_and_common_bounds_are_valid_at_every_depth() -> None:
    rng = np.random.default_rng(SEED + 10)
    robot = SpeedHeadingRobot()
    target = constant_velocity_target(1.0, 0.2)
    kinds = set()
    for _ in range(8):
        sensor = HalfIsotropicSensor(np.eye(4), float(rng.uniform(0.05, 1)), 0.2)
        y0 = np.r_[rng.uniform(-3, 3, 2), rng.uniform(-1, 1, 2)]
        x0 = np.r_[rng.uniform(-6, -1), rng.uniform(-4, 4), 0, 0]
        p = PlanningProblem(
            robot=robot,
            x0=x0,
            sensor=sensor,
            targets=[TrackedTarget(target, y0, np.eye(4))],
            horizon=3,
            cost="state+input" if rng.uniform() < 0.5 else "state",
        )
        J = plan(p, "exhaustive").cost
        for depth in (0, 1, 2):
            c = certificate(p, depth)
            kinds.add(c.kind)
            assert c.lower_bound <= J
    assert "common" in kinds


@dataclass(frozen=True, eq=False)
class FadingVelocitySensor(AnisotropicSensor):
    """A state-dependent ``C(x, y) = diag(1, 1, c, c)``: the velocity reading fades with the
    distance, ``c = 1 / (1 + 0.3 · distance)``."""

    def observation_matrix(self, x: Any, y: Any) -> np.ndarray:
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        dist = np.sqrt(np.sum((x[..., :2] - y[..., :2]) ** 2, axis=-1))
        c = 1.0 / (1.0 + 0.3 * dist)
        diag = np.stack(np.broadcast_arrays(np.ones_like(c), np.ones_like(c), c, c), axis=-1)
        return diag[..., :, None] * np.eye(4)


@pytest.mark.slow
def test_state_dependent_C_uses_per_state_information_and_stays_valid() -> None:
    """With ``C`` varying over the reachable states, ``H̄_k`` dominates every
    ``C(x)ᵀ R(x)⁻¹ C(x)`` (per-state C), and the bound stays below the exhaustive optimum
    (which the planners compute with the same per-state C) at every depth."""
    rng = np.random.default_rng(SEED + 12)
    robot = SpeedHeadingRobot()
    target = constant_velocity_target(1.0, 0.2)
    for _ in range(6):
        sensor = FadingVelocitySensor(np.eye(4), float(rng.uniform(0.05, 1)), 0.1)
        y0 = np.r_[rng.uniform(-3, 3, 2), rng.uniform(-1, 1, 2)]
        x0 = np.r_[y0[:2] + rng.uniform(-6, 6, 2), 0, 0]
        p = PlanningProblem(
            robot=robot,
            x0=x0,
            sensor=sensor,
            targets=[TrackedTarget(target, y0, np.eye(4))],
            horizon=3,
            cost="state+input" if rng.uniform() < 0.5 else "state",
        )
        eq = step_sensor_bounds(p)
        assert eq.kind == "common"
        for k, X in enumerate(reachable_states(robot, p.x0, 3), start=1):
            y = p.target_means[0][k]
            C = sensor.observation_matrix(X, y)
            assert C.shape == (X.shape[0], 4, 4) and not np.all(C[:1] == C)
            H = np.stack(
                [
                    C[i].T @ np.linalg.inv(R) @ C[i]
                    for i, R in enumerate(sensor.noise_covariance(X, y))
                ]
            )
            Hbar = information_matrices(eq.C[k - 1], eq.R[k - 1][None])[0]
            assert np.min(np.linalg.eigvalsh(Hbar[None] - H)) >= -1e-10 * np.max(H)
        J = plan(p, "exhaustive").cost
        for depth in (0, 1, 2):
            assert certificate(p, depth).lower_bound <= J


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
    kw: dict[str, Any] = dict(
        robot=robot,
        x0=np.array([5.0, 0, 0, 0]),
        target=target,
        sensor=sensor,
        Sigma0=np.eye(4),
        y0=np.zeros(4),
    )
    p2 = one_target_problem(horizon=2, **kw)
    p3 = one_target_problem(horizon=3, **kw)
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
    p = PlanningProblem(
        robot=SpeedHeadingRobot(),
        x0=np.array([6.0, 2.0, 0, 0]),
        sensor=RangeSensor(),
        targets=[TrackedTarget(target, np.array([0.0, 0, 1, 0]), np.eye(4))],
        horizon=3,
        k0=2,
    )
    assert optimal_cost_lower_bound(p, depth=1) <= plan(p, "exhaustive").cost


# --------------------------------------------------------------------------- the work budget


def test_reachable_prefix_is_a_prefix_of_the_exact_sets_within_the_budget() -> None:
    rng = np.random.default_rng(SEED + 20)
    for _ in range(30):
        p = random_problem(rng)
        full = reachable_states(p.robot, p.x0, 4)
        m = len(set(p.robot.control_representatives.tolist()))
        for budget in (0, 1, 7, 40, 300, 10**9):
            got = reachable_prefix(p.robot, p.x0, 4, max_work=budget)
            assert sum(X.shape[0] for X in got) <= budget
            assert len(got) <= len(full)
            for X, Y in zip(got, full, strict=False):
                assert np.array_equal(X, Y)
            if len(got) < 4:  # the next layer could not be guaranteed to fit
                last = got[-1].shape[0] if got else 1
                assert sum(X.shape[0] for X in got) + m * last > budget


def test_under_a_budget_no_layer_beyond_max_states_is_expanded_and_the_bound_holds() -> None:
    """A budget larger than ``max_states`` allows stops before a layer that could exceed
    ``max_states`` (not an error): the prefix is the exact sets' as far as it goes, and the
    certificate relaxes the rest, staying below the optimum."""
    p = PlanningProblem(
        robot=SpeedHeadingRobot(headings=(0.0, 1.0, 2.5, -1.7)),
        x0=np.array([-3.0, 1.0, 0.0, 0.0]),
        sensor=RangeSensor(),
        targets=[
            TrackedTarget(
                constant_velocity_target(1.0, 0.1), np.array([0.0, 0.0, 1.0, 0.0]), np.eye(4)
            )
        ],
        horizon=4,
    )
    full = reachable_states(p.robot, p.x0, p.horizon)
    limit = full[2].shape[0] - 1  # layer 3 exceeds it (and m |X_2| >= |X_3| does too)
    got = reachable_prefix(p.robot, p.x0, p.horizon, max_work=10**9, max_states=limit)
    assert len(got) == 2 and all(np.array_equal(X, Y) for X, Y in zip(got, full, strict=False))
    with pytest.raises(PlanningError, match="more than max_states"):
        reachable_states(p.robot, p.x0, p.horizon, max_states=limit)
    bound = certificate(p, 0, max_states=limit, work_budget=10**9).lower_bound
    assert bound <= plan(p, "exhaustive", certify=False).cost + 1e-9


def test_the_range_sensors_information_ceiling_dominates_every_robot_state() -> None:
    rng = np.random.default_rng(SEED + 21)
    for _ in range(20):
        sensor = random_problem(rng).sensor
        if not isinstance(sensor, RangeSensor):
            continue
        y = rng.uniform(-20, 20, (50, 4))
        x = np.c_[rng.uniform(-30, 30, (50, 2)), np.zeros((50, 2))]
        H = information_matrices(sensor.observation_matrix(x, y), sensor.noise_covariance(x, y))
        Hbar = sensor.information_ceiling(y)
        assert Hbar.shape == (50, 4, 4)
        gap = np.linalg.eigvalsh(Hbar - H)
        assert np.min(gap) >= -1e-12 * np.max(np.abs(Hbar))
        # It is attained where r = r0: at the target, outside the clouds.
        assert np.allclose(Hbar[0], sensor.observation.T @ sensor.observation / sensor.r0)


@pytest.mark.slow
def test_budgeted_bounds_stay_below_the_optimum_on_random_problems() -> None:
    """With budgets that force the relaxation, lb <= J* still (or NaN, with a reason, for a
    sensor without an information ceiling); the work never exceeds the budget."""
    rng = np.random.default_rng(SEED + 22)
    relaxed = nan = 0
    for _ in range(150):
        p = random_problem(rng)
        J = plan(p, "exhaustive", certify=False).cost
        exact = certificate(p).lower_bound
        depth = int(rng.integers(0, 2))
        for budget in (0, 3, 25, 200):
            cert = certificate(p, depth=depth, work_budget=budget)
            assert cert.work <= budget and cert.work_budget == budget
            if math.isnan(cert.lower_bound):
                assert "information_ceiling" in cert.reason
                assert not isinstance(p.sensor, RangeSensor)
                nan += 1
                continue
            assert cert.reason == ""
            assert cert.lower_bound <= J, (cert.lower_bound, J, budget)
            if len(cert.reachable) < p.horizon:
                relaxed += 1
                if depth == 0:  # a superset of the states: never tighter than the exact sets
                    assert cert.lower_bound <= exact + 1e-9 * (1 + abs(exact))
            else:
                assert depth == 1 or cert.lower_bound == exact
    assert relaxed >= 100 and nan >= 5


def test_a_budget_that_does_not_bind_changes_nothing() -> None:
    rng = np.random.default_rng(SEED + 23)
    for _ in range(20):
        p = random_problem(rng)
        g = plan(p, "greedy", certify=False)
        assert default_work_budget(g.stats.nodes_expanded) >= CERTIFICATE_MIN_WORK
        assert certify(g, p).lower_bound == certificate(p).lower_bound
        assert plan(p, "greedy").lower_bound == certificate(p).lower_bound


def test_certify_bounds_its_work_by_the_plans_and_stays_valid_at_a_long_horizon() -> None:
    """The paper scenario at N = 30: the exact sets hold ~1.4 million states; the default
    budget stops well before, and the bound is finite and below the plan's cost."""
    s = with_overrides(builtin_scenario("paper"), horizon=30)
    p = initial_problem(s, s.policy("greedy"), 0)
    g = plan(p, "greedy", certify=False)
    budget = default_work_budget(g.stats.nodes_expanded)
    assert budget == max(CERTIFICATE_MIN_WORK, CERTIFICATE_WORK_FACTOR * g.stats.nodes_expanded)
    cert = certificate(p, work_budget=budget)
    assert cert.work <= budget
    assert 0 < len(cert.reachable) < 30
    assert math.isfinite(cert.lower_bound) and cert.lower_bound <= g.cost
    assert certify(g, p).lower_bound == cert.lower_bound
    assert plan(p, "greedy").lower_bound == cert.lower_bound
    tight = plan(p, "greedy", certificate_budget=0).lower_bound
    assert tight == certificate(p, work_budget=0).lower_bound <= cert.lower_bound


def test_without_an_information_ceiling_the_plan_is_not_certified_past_the_budget() -> None:
    rng = np.random.default_rng(SEED + 24)
    while True:
        p = random_problem(rng)
        if isinstance(p.sensor, AnisotropicSensor) and p.horizon >= 2:
            break
    g = plan(p, "greedy", certify=False)
    with pytest.warns(RuntimeWarning, match="information_ceiling"):
        c = certify(g, p, work_budget=0)
    assert math.isnan(c.lower_bound) and math.isnan(c.gap_certificate)
    cert = certificate(p, work_budget=0)
    assert math.isnan(cert.lower_bound) and "AnisotropicSensor" in cert.reason
    with pytest.raises(PlanningError, match="information_ceiling"):
        step_sensor_bounds(p, max_work=0)
    with pytest.raises(ModelError, match="work_budget"):
        certificate(p, work_budget=1.5)  # type: ignore[arg-type]


def test_the_controller_passes_the_budget_to_the_certificate() -> None:
    s = with_overrides(builtin_scenario("paper"), horizon=12)
    p = initial_problem(s, s.policy("greedy"), 0)
    ctl = RecedingHorizonController(p, "greedy", certify=True, certificate_budget=0)
    _, result = ctl.next_control(p.x0, p.targets[0].Sigma0[None], p.targets[0].y0[None], 0)
    assert result.lower_bound == certificate(p, work_budget=0).lower_bound
    _, default = RecedingHorizonController(p, "greedy", certify=True).next_control(
        p.x0, p.targets[0].Sigma0[None], p.targets[0].y0[None], 0
    )
    assert default.lower_bound == certify(result, p).lower_bound


@pytest.mark.parametrize("p", [1, 2, 4])
@pytest.mark.parametrize("shared", [True, False])
def test_sensor_information_bound_equals_the_information_space_bound(p: int, shared: bool) -> None:
    from infoacq.planning.information_bounds import (
        information_matrices,
        information_upper_bound,
        sensor_information_upper_bound,
    )

    rng = np.random.default_rng(10 * p + shared)
    L = 400
    C = rng.standard_normal((p, 4)) if shared else rng.standard_normal((L, p, 4))
    A = rng.standard_normal((L, p, p))
    R = A @ np.swapaxes(A, -1, -2) + 0.05 * np.eye(p)
    H = information_matrices(C, R)
    ref, how_ref = information_upper_bound(H)
    got, how = sensor_information_upper_bound(C, R)
    assert how.split(" ")[0] == how_ref.split(" ")[0]
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())
    # a common upper bound of every H[i]
    gap = np.linalg.eigvalsh(got[None] - H)[:, 0]
    assert gap.min() >= -1e-10 * np.abs(got).max()
