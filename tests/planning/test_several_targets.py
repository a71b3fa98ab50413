"""Planning for several targets (issue 11): block-diagonal belief, weighted sum of costs.

References are independent of the engine: a brute force over all control sequences that runs
each target's filter map (NumPy covariance forms) along the robot's states with the sensor
evaluated at that target's predicted mean, and sums the targets' costs with their weights;
the closed form "two identical targets = one target with twice the weight"; and the
one-target planners on each target alone.
"""

from __future__ import annotations

import dataclasses
import itertools
from typing import Any
from unittest.mock import patch

import numpy as np
import pytest

from infoacq.errors import ModelError
from infoacq.estimation.kalman import kalman_covariance
from infoacq.estimation.uif import uif_covariance_covariance_form
from infoacq.models import RangeBearingSensor, SE2Robot, constant_velocity_target
from infoacq.planning import PlanningProblem, TrackedTarget, exhaustive, greedy, rvi
from infoacq.planning.certification import certificate, certify

from .test_exactness import random_problem

# --------------------------------------------------------------------------- problems


def _target_draw(rng: np.random.Generator) -> tuple[Any, np.ndarray, np.ndarray]:
    target = constant_velocity_target(1.0, float(rng.uniform(0.01, 1.0)))
    y0 = np.concatenate([rng.uniform(-4.0, 4.0, 2), rng.uniform(-1.0, 1.0, 2)])
    B = rng.standard_normal((4, 4))
    return target, y0, B @ B.T / 4.0 + float(rng.uniform(0.05, 1.0)) * np.eye(4)


def several(seed: int, N: int, T: int, *, weights: Any = None, **kw: Any) -> PlanningProblem:
    """A random paper-like problem with ``T`` targets of different models and priors."""
    rng = np.random.default_rng(seed)
    base = random_problem(rng, N, **kw)
    w = [1.0] * T if weights is None else list(weights)
    others = [TrackedTarget(*_target_draw(rng), weight=w[t]) for t in range(1, T)]
    return PlanningProblem(
        robot=base.robot,
        x0=base.x0,
        sensor=base.sensor,
        targets=[
            TrackedTarget(
                base.targets[0].model, base.targets[0].y0, base.targets[0].Sigma0, weight=w[0]
            ),
            *others,
        ],
        horizon=N,
        cost=base.cost,
        filter=base.filter,
    )


def _targets(p: PlanningProblem) -> list[tuple[Any, np.ndarray, np.ndarray, float]]:
    """``(model, y0, Σ0, β)`` of every target, read from the problem's fields."""
    return [(t.model, np.asarray(t.y0), np.asarray(t.Sigma0), t.weight) for t in p.targets]


# --------------------------------------------------------------------------- brute force


def brute_force_costs(p: PlanningProblem) -> tuple[np.ndarray, np.ndarray]:
    """``(sequences, costs)``: every control sequence and ``Σ_t β_t J_t``, each target's
    filter map run in NumPy along the robot's states (``robot.step``), ``C`` and ``R`` at
    the target's own predicted mean."""
    robot, sensor, N = p.robot, p.sensor, p.horizon
    m = np.asarray(robot.controls).shape[0]
    seqs = np.array(list(itertools.product(range(m), repeat=N)), dtype=np.intp)
    S = seqs.shape[0]
    xs = [np.tile(p.x0, (S, 1))]
    for k in range(N):
        xs.append(robot.step(xs[-1])[np.arange(S), seqs[:, k]])
    total = np.zeros(S)
    for target, y0, Sigma0, beta in _targets(p):
        Sigma = np.tile(Sigma0, (S, 1, 1))
        Sd = np.full((S, p.n_d, p.n_d), np.nan)
        y = np.array(y0, dtype=float)
        for k in range(N):
            A, G, Q = target.matrices(k)
            y = A @ y
            C = np.asarray(sensor.observation_matrix(xs[k + 1], y))
            R = np.asarray(sensor.noise_covariance(xs[k + 1], y))
            C = np.broadcast_to(C, (S, *C.shape[-2:]))
            if p.filter == "uif":
                Sigma, Sd = uif_covariance_covariance_form(Sigma, A, G, C, Q, R)
            else:
                Sigma = kalman_covariance(Sigma, A, C, Q, R)
        cost = np.linalg.slogdet(Sigma)[1]
        if p.cost == "state+input":
            cost = cost + np.linalg.slogdet(Sd)[1]
        total += beta * cost
    return seqs, total


CASES = [
    (1, 3, 2, "state", "uif", False, None),
    (2, 3, 2, "state+input", "uif", True, (1.0, 3.0)),
    (3, 2, 3, "state", "kalman", False, (0.5, 1.0, 2.0)),
    (4, 3, 3, "state", "uif", True, None),
]


@pytest.mark.parametrize(("seed", "N", "T", "cost", "filt", "bearing", "weights"), CASES)
def test_exhaustive_equals_brute_force_over_the_targets(
    seed: int, N: int, T: int, cost: Any, filt: str, bearing: bool, weights: Any
) -> None:
    p = several(seed, N, T, weights=weights, cost=cost, filt=filt, bearing=bearing)
    assert p.target_count == T and p.blocks == T
    _, costs = brute_force_costs(p)
    best = float(np.min(costs))
    ex = exhaustive(p)
    assert abs(ex.cost - best) <= 1e-9 * (1.0 + abs(best))
    assert ex.covariances.shape == (N + 1, T, 4, 4)
    assert ex.input_covariances.shape == (N, T, 2, 2)


@pytest.mark.parametrize("seed", range(6))
def test_rvi_exact_parameters_equal_exhaustive(seed: int) -> None:
    kinds: list[tuple[Any, str]] = [("state", "uif"), ("state+input", "uif"), ("state", "kalman")]
    cost, filt = kinds[seed % 3]
    p = several(
        20 + seed,
        3,
        2 + seed % 2,
        weights=None if seed < 3 else (2.0, 0.5, 1.0)[: 2 + seed % 2],
        cost=cost,
        filt=filt,
        bearing=seed % 2 == 1,
    )
    ex = exhaustive(p)
    for prescreen, convex in [(True, True), (False, True), (True, False)]:
        r = rvi(p, epsilon=0.0, delta=0.0, prescreen=prescreen, convex=convex)
        assert abs(r.cost - ex.cost) <= 1e-9 * (1.0 + abs(ex.cost))


def test_greedy_takes_the_cheapest_weighted_step() -> None:
    p = several(31, 1, 2, weights=(1.0, 4.0))
    _, costs = brute_force_costs(p)
    assert abs(greedy(p).cost - float(np.min(costs))) <= 1e-9 * (1.0 + abs(costs.min()))


def test_two_identical_targets_equal_one_target_with_twice_the_weight() -> None:
    one = random_problem(np.random.default_rng(41), 3)
    twin = TrackedTarget(one.targets[0].model, one.targets[0].y0, one.targets[0].Sigma0)
    two = PlanningProblem(
        robot=one.robot,
        x0=one.x0,
        sensor=one.sensor,
        targets=[
            TrackedTarget(one.targets[0].model, one.targets[0].y0, one.targets[0].Sigma0),
            *[twin],
        ],
        horizon=3,
    )
    a, b = exhaustive(one), exhaustive(two)
    np.testing.assert_array_equal(a.controls, b.controls)
    assert abs(b.cost - 2.0 * a.cost) <= 1e-12 * (1.0 + abs(a.cost))
    np.testing.assert_array_equal(b.covariances[:, 0], b.covariances[:, 1])


def test_a_weight_scales_a_single_target_cost_and_keeps_its_plan() -> None:
    one = random_problem(np.random.default_rng(42), 3)
    heavy = PlanningProblem(
        robot=one.robot,
        x0=one.x0,
        sensor=one.sensor,
        targets=[
            TrackedTarget(
                one.targets[0].model, one.targets[0].y0, one.targets[0].Sigma0, weight=2.5
            )
        ],
        horizon=3,
    )
    a, b = rvi(one, 0.1, 1.0), rvi(heavy, 0.1, 1.0)
    np.testing.assert_array_equal(a.controls, b.controls)
    assert abs(b.cost - 2.5 * a.cost) <= 1e-12 * (1.0 + abs(a.cost))


def test_the_plan_tracks_the_targets_blocks_in_order() -> None:
    p = several(43, 3, 3)
    plan = exhaustive(p)
    for t, view in enumerate(p.target_blocks):
        np.testing.assert_array_equal(plan.covariances[0, t], view.target.Sigma0)
    assert p.block_slices == (slice(0, 1), slice(1, 2), slice(2, 3))


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("depth", [0, 1, 2])
def test_certificate_is_a_lower_bound_for_several_targets(seed: int, depth: int) -> None:
    p = several(
        50 + seed,
        3,
        2 + seed % 2,
        weights=(1.0, 2.0, 0.5)[: 2 + seed % 2],
        cost="state+input" if seed == 1 else "state",
        bearing=seed % 2 == 1,
        filt="kalman" if seed == 2 else "uif",
    )
    best = exhaustive(p).cost
    lb = certificate(p, depth).lower_bound
    assert lb <= best + 1e-9 * (1.0 + abs(best))
    # the sum of the targets' own bounds is a bound too, and depth N is the optimum
    assert abs(certificate(p, p.horizon).lower_bound - best) <= 1e-6 * (1.0 + abs(best))


def test_certified_gap_covers_the_true_gap() -> None:
    p = several(61, 4, 2, weights=(1.0, 3.0))
    plan = certify(rvi(p, 0.3, 2.0), p)
    best = exhaustive(p).cost
    assert plan.lower_bound <= best + 1e-9
    assert plan.gap_certificate >= plan.cost - best - 1e-9


def test_with_start_reposes_every_target() -> None:
    p = several(71, 3, 2)
    q = several(72, 3, 2)
    moved = p.with_start(
        q.x0,
        np.stack([q.targets[0].Sigma0, np.asarray(q.targets[1].Sigma0)]),
        np.stack([q.targets[0].y0, np.asarray(q.targets[1].y0)]),
        0,
    )
    fresh = PlanningProblem(
        robot=p.robot,
        x0=q.x0,
        sensor=p.sensor,
        targets=[
            TrackedTarget(p.targets[0].model, q.targets[0].y0, q.targets[0].Sigma0),
            *[TrackedTarget(p.targets[1].model, q.targets[1].y0, q.targets[1].Sigma0)],
        ],
        horizon=3,
    )
    a, b = exhaustive(moved), exhaustive(fresh)
    np.testing.assert_array_equal(a.controls, b.controls)
    assert a.cost == b.cost
    assert moved.targets[1].weight == 1.0


def test_samples_of_one_target_alongside_another() -> None:
    p = several(81, 2, 2)
    rng = np.random.default_rng(0)
    K = 3
    samples = np.repeat(p.target_means[0][None], K, axis=0) + 0.0
    samples[:, 1:, :2] += rng.normal(0.0, 0.5, (K, 2, 2))
    S0 = np.stack([p.targets[0].Sigma0, np.asarray(p.targets[1].Sigma0)])
    y0 = np.stack([p.targets[0].y0, np.asarray(p.targets[1].y0)])
    q = p.with_start(p.x0, S0, y0, 0, [samples, None])
    assert q.blocks == K + 1
    np.testing.assert_allclose(q.block_weights, [1 / 3, 1 / 3, 1 / 3, 1.0])
    ex = exhaustive(q)
    # reference: the sampled target's mean cost plus the other target's cost, per sequence
    first = dataclasses.replace(p, targets=(dataclasses.replace(p.targets[0], samples=samples),))
    second = dataclasses.replace(p, targets=(p.targets[1],))
    m = len(p.representative_controls)
    best = np.inf
    for seq in itertools.product(range(m), repeat=2):
        c = sum(_forced(v, seq) for v in (first, second))
        best = min(best, c)
    assert abs(ex.cost - best) <= 1e-9 * (1.0 + abs(best))
    assert rvi(q, 0.0, 0.0).cost == pytest.approx(ex.cost, abs=1e-9)


def _forced(view: PlanningProblem, seq: tuple[int, ...]) -> float:
    """A one-target problem's cost of one sequence of representative controls (the
    successor of each step under the sequence's control)."""
    from infoacq.planning.tree import expand, root_layer

    layer = root_layer(view)
    for k, u in enumerate(seq, start=1):
        succ = expand(view, layer, k, merge=False)
        layer = succ.take(np.flatnonzero(succ.control == view.representative_controls[u]))
    return float(layer.cost[0])


def test_nonlinear_sensor_and_se2_robot_with_two_targets() -> None:
    robot = SE2Robot(speeds=(0.0, 1.0), turn_rates=(-np.pi / 2, 0.0, np.pi / 2))
    sensor = RangeBearingSensor(max_range=15.0)
    target = constant_velocity_target(1.0, 0.1)
    x0 = np.array([0.0, 0.0, 0.0])
    S0 = np.diag([1.0, 1.0, 0.5, 0.5])
    p = PlanningProblem(
        robot=robot,
        x0=x0,
        sensor=sensor,
        targets=[
            TrackedTarget(target, np.array([5.0, 1.0, 0.0, 0.0]), S0),
            *[
                TrackedTarget(
                    constant_velocity_target(1.0, 0.3), np.array([-4.0, 3.0, 0.2, 0.0]), 2.0 * S0
                )
            ],
        ],
        horizon=3,
        filter="kalman",
    )
    _, costs = brute_force_costs(p)
    ex = exhaustive(p)
    assert abs(ex.cost - float(np.min(costs))) <= 1e-9 * (1.0 + abs(ex.cost))
    assert abs(rvi(p, 0.0, 0.0).cost - ex.cost) <= 1e-9 * (1.0 + abs(ex.cost))
    assert certificate(p).lower_bound <= ex.cost + 1e-9


# --------------------------------------------------------------------------- bad input


def test_bad_several_targets_are_refused_with_the_target_named() -> None:
    p = random_problem(np.random.default_rng(91), 2)
    first = p.targets[0]

    def posed(targets: Any) -> PlanningProblem:
        return PlanningProblem(robot=p.robot, x0=p.x0, sensor=p.sensor, targets=targets, horizon=2)

    bad_prior = TrackedTarget(first.model, first.y0, -np.eye(4))
    with pytest.raises(ModelError, match=r"targets\[1\]\.Sigma0"):
        posed([first, bad_prior])
    small = TrackedTarget(constant_velocity_target(1.0, 0.1, dim=1), np.zeros(2), np.eye(2))
    with pytest.raises(ModelError, match=r"targets\[1\] has n_y = 2"):
        posed([first, small])
    for w in (0.0, -1.0, float("nan"), float("inf"), True, "1"):
        heavy = TrackedTarget(first.model, first.y0, first.Sigma0, weight=w)
        with pytest.raises(ModelError, match=r"targets\[1\]\.weight must be a finite number > 0"):
            posed([first, heavy])
        with pytest.raises(ModelError, match=r"targets\[0\]\.weight must be a finite number > 0"):
            posed([heavy])
    for not_a_sequence in (first, [], None):
        with pytest.raises(ModelError, match="non-empty sequence of TrackedTarget"):
            posed(not_a_sequence)
    with pytest.raises(ModelError, match=r"targets\[1\] must be a TrackedTarget"):
        posed([first, (first.model, first.y0, first.Sigma0)])
    two = posed([first, first])
    with pytest.raises(ModelError, match=r"Sigma0 must have shape \(2, 4, 4\)"):
        two.with_start(p.x0, first.Sigma0, np.stack([first.y0, first.y0]), 0)
    with pytest.raises(ModelError, match=r"y0 must have shape \(2, 4\)"):
        two.with_start(p.x0, np.stack([first.Sigma0] * 2), first.y0, 0)
    with pytest.raises(ModelError, match="one entry per target"):
        two.with_start(p.x0, np.stack([first.Sigma0] * 2), np.stack([first.y0] * 2), 0, [None])


def test_a_map_without_a_fused_pass_plans_through_the_default_successors() -> None:
    """A map that does not override ``successors_with_log_det`` (``fused_successors``
    false) gets every parent repeated once per control, the base class's default: the map
    of the repeated parents, no ``log det``, and the plans of the fused Kalman map (costs to
    round-off), with one target and with three."""
    from infoacq.estimation import CovarianceMap, KalmanMap

    p = several(3, 3, 1, filt="kalman")
    cmap = p.target_blocks[0].covariance_map
    parents = np.stack([p.targets[0].Sigma0, 2.0 * p.targets[0].Sigma0])
    C = np.broadcast_to(np.eye(4), (6, 4, 4))
    R = np.broadcast_to(0.5 * np.eye(4), (6, 4, 4))
    Sigma, Sigma_input, log_det = CovarianceMap.successors_with_log_det(cmap, parents, 3, C, R, 0)
    assert log_det is None
    np.testing.assert_array_equal(Sigma, cmap(np.repeat(parents, 3, axis=0), C, R, 0)[0])
    assert np.isnan(Sigma_input).all()
    for problem in (p, several(4, 3, 3, filt="kalman")):
        fused = rvi(problem, epsilon=0.1, delta=1.0)
        default = CovarianceMap.successors_with_log_det
        with patch.multiple(KalmanMap, fused_successors=False, successors_with_log_det=default):
            repeated = rvi(problem, epsilon=0.1, delta=1.0)
        assert repeated.controls.tolist() == fused.controls.tolist()
        assert repeated.cost == pytest.approx(fused.cost, rel=1e-12)
