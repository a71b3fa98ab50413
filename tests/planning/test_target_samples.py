"""Planning over K sampled target trajectories (expected information, issue 10).

References are independent of the engine: brute force over all control sequences with the
NumPy covariance-form map run per sample, the plain block-diagonal LMI, and the no-sample
planners (``K = 1`` samples equal to the predicted means).
"""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np
import pytest

from infoacq.errors import ModelError
from infoacq.estimation.kalman import kalman_covariance
from infoacq.estimation.uif import uif_covariance_covariance_form
from infoacq.models import RangeSensor, SpeedHeadingRobot
from infoacq.planning import PlanningProblem, TrackedTarget, exhaustive, greedy, rvi
from infoacq.planning.certification import certificate
from infoacq.planning.redundancy import block_diagonal, is_block_redundant

from .test_exactness import BearingSensor, random_problem


def draw_samples(problem: PlanningProblem, K: int, rng: np.random.Generator) -> np.ndarray:
    """``(K, N + 1, n_y)``: row 0 from ``N(y0, Σ0)``, then the target's own motion model with
    its process noise."""
    N, n_y = problem.horizon, problem.n_y
    out = np.empty((K, N + 1, n_y))
    out[:, 0] = rng.multivariate_normal(problem.targets[0].y0, problem.targets[0].Sigma0, size=K)
    for k in range(N):
        A, _, Q = problem.targets[0].model.matrices(problem.k0 + k)
        out[:, k + 1] = out[:, k] @ A.T + rng.multivariate_normal(np.zeros(n_y), Q, size=K)
    return out


def with_samples(problem: PlanningProblem, samples: Any) -> PlanningProblem:
    return problem.with_start(
        problem.x0,
        problem.targets[0].Sigma0[None],
        problem.targets[0].y0[None],
        problem.k0,
        [samples],
    )


def sampled_problem(seed: int, N: int, K: int, **kw: Any) -> PlanningProblem:
    rng = np.random.default_rng(seed)
    base = random_problem(rng, N, **kw)
    return with_samples(base, draw_samples(base, K, rng))


# --------------------------------------------------------------------------- brute force


def _noise(sensor: Any, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The range sensor's ``R`` from its formula (the bearing double's from its own)."""
    if isinstance(sensor, BearingSensor):
        return sensor.noise_covariance(x, y)
    dist = np.linalg.norm(x[:, :2] - y[:2], axis=1)
    r = sensor.r0 + sensor.r_slope * dist
    r = np.where(sensor.clouds.contains(x[:, :2]), sensor.cloud_factor * r, r)
    r = np.where(dist > sensor.max_range, sensor.out_of_range_variance, r)
    return r[:, None, None] * np.eye(4)


def _robot_step(robot: SpeedHeadingRobot, x: np.ndarray, u: np.ndarray) -> np.ndarray:
    speed, heading = u[:, 0], u[:, 1]
    kappa = np.where(robot.slow_regions.contains(x[:, :2]), robot.slowdown, 1.0)
    v = np.stack([speed * np.cos(heading), speed * np.sin(heading)], axis=1)
    v = np.where(np.abs(v) < 1e-12, 0.0, v) * kappa[:, None]
    return np.concatenate([x[:, :2] + robot.tau * v, v], axis=1)


def _per_sample_step(
    problem: PlanningProblem, x: np.ndarray, Sigma: list[np.ndarray], k: int
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """One filter step of every sample at depth ``k + 1`` (plain NumPy maps)."""
    A, G, Q = problem.targets[0].model.matrices(problem.k0 + k)
    assert problem.targets[0].samples is not None
    out, out_d = [], []
    for i, S in enumerate(Sigma):
        R = _noise(problem.sensor, x, problem.targets[0].samples[i, k + 1])
        if problem.filter == "uif":
            S, Sd = uif_covariance_covariance_form(S, A, G, np.eye(4), Q, R)
        else:
            S, Sd = kalman_covariance(S, A, np.eye(4), Q, R), np.full((x.shape[0], 2, 2), 1.0)
        out.append(S)
        out_d.append(Sd)
    return out, out_d


def _mean_cost(problem: PlanningProblem, Sigma: list[np.ndarray], Sd: list[np.ndarray]) -> Any:
    costs = []
    for S, D in zip(Sigma, Sd, strict=True):
        c = np.linalg.slogdet(S)[1]
        if problem.cost == "state+input":
            c = c + np.linalg.slogdet(D)[1]
        costs.append(c)
    return np.mean(costs, axis=0)


def _controls(robot: SpeedHeadingRobot) -> np.ndarray:
    return np.array([(s, h) for s in robot.speeds for h in robot.headings], dtype=np.float64)


def brute_force(problem: PlanningProblem) -> float:
    """The least mean-over-samples cost over all ``|U|^N`` control sequences."""
    robot = problem.robot
    assert isinstance(robot, SpeedHeadingRobot)
    U = _controls(robot)
    N = problem.horizon
    seqs = np.array(list(itertools.product(range(len(U)), repeat=N)), dtype=np.intp)
    x = np.tile(problem.x0, (seqs.shape[0], 1))
    K = problem.blocks
    Sigma = [np.tile(problem.targets[0].Sigma0, (seqs.shape[0], 1, 1)) for _ in range(K)]
    Sd: list[np.ndarray] = []
    for k in range(N):
        x = _robot_step(robot, x, U[seqs[:, k]])
        Sigma, Sd = _per_sample_step(problem, x, Sigma, k)
    return float(np.min(_mean_cost(problem, Sigma, Sd)))


def brute_greedy(problem: PlanningProblem) -> tuple[float, np.ndarray]:
    """Greedy from the formulas: per step the control of least mean cost one step ahead."""
    robot = problem.robot
    assert isinstance(robot, SpeedHeadingRobot)
    U = _controls(robot)
    x = problem.x0[None]
    Sigma = [problem.targets[0].Sigma0[None] for _ in range(problem.blocks)]
    cost = np.nan
    for k in range(problem.horizon):
        xs = _robot_step(robot, np.repeat(x, len(U), axis=0), U)
        Ss, Sd = _per_sample_step(problem, xs, [np.repeat(S, len(U), axis=0) for S in Sigma], k)
        c = _mean_cost(problem, Ss, Sd)
        i = int(np.argmin(c))
        cost = float(c[i])
        x = xs[i : i + 1]
        Sigma = [S[i : i + 1] for S in Ss]
    return cost, x[0]


# --------------------------------------------------------------------------- tests

CASES = [
    (11, 3, 4, "state", "uif", False),
    (12, 3, 3, "state+input", "uif", True),
    (13, 2, 5, "state", "kalman", False),
    (14, 3, 2, "state", "uif", True),
]


@pytest.mark.parametrize(("seed", "N", "K", "cost", "filt", "bearing"), CASES)
def test_exhaustive_and_greedy_equal_brute_force_per_sample(
    seed: int, N: int, K: int, cost: Any, filt: str, bearing: bool
) -> None:
    p = sampled_problem(seed, N, K, cost=cost, filt=filt, bearing=bearing)
    assert p.blocks == K
    best = brute_force(p)
    ex = exhaustive(p)
    assert abs(ex.cost - best) <= 1e-9 * (1.0 + abs(best))
    assert ex.covariances.shape == (N + 1, K, 4, 4)
    g_cost, g_state = brute_greedy(p)
    g = greedy(p)
    assert abs(g.cost - g_cost) <= 1e-9 * (1.0 + abs(g_cost))
    np.testing.assert_allclose(g.states[-1], g_state, atol=1e-12)


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.slow
def test_rvi_exact_parameters_equal_exhaustive_with_samples(seed: int) -> None:
    kinds: list[tuple[Any, str]] = [("state", "uif"), ("state+input", "uif"), ("state", "kalman")]
    cost, filt = kinds[seed % 3]
    p = sampled_problem(
        100 + seed, 3 + seed % 2, 3 + seed % 4, cost=cost, filt=filt, bearing=seed % 2 == 1
    )
    ex = exhaustive(p)
    for prescreen, convex, delta in [
        (True, True, 0.0),
        (False, True, 0.0),
        (True, False, 0.0),
    ]:
        r = rvi(p, epsilon=0.0, delta=delta, prescreen=prescreen, convex=convex)
        assert abs(r.cost - ex.cost) <= 1e-9 * (1.0 + abs(ex.cost))
        np.testing.assert_allclose(r.states[-1], ex.states[-1], atol=1e-9)
    assert rvi(p, 0.0, 0.0).stats.pruned.get("redundant", 0) >= 0


@pytest.mark.slow
def test_rvi_prescreen_decides_as_the_exact_test_with_samples() -> None:
    p = sampled_problem(7, 4, 6, bearing=True)
    a = rvi(p, epsilon=0.1, delta=1.0, prescreen=True)
    b = rvi(p, epsilon=0.1, delta=1.0, prescreen=False)
    np.testing.assert_array_equal(a.controls, b.controls)
    assert a.cost == b.cost
    assert a.stats.nodes_kept == b.stats.nodes_kept


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("depth", [0, 1, 2])
def test_certificate_is_a_lower_bound_with_samples(seed: int, depth: int) -> None:
    p = sampled_problem(
        200 + seed,
        3,
        4,
        cost="state+input" if seed == 1 else "state",
        filt="kalman" if seed == 2 else "uif",
        bearing=seed == 3,
    )
    opt = exhaustive(p).cost
    cert = certificate(p, depth)
    assert cert.lower_bound <= opt
    assert np.isfinite(cert.lower_bound)


def test_certificate_with_samples_past_the_work_budget_stays_a_lower_bound() -> None:
    p = sampled_problem(300, 4, 5)
    opt = exhaustive(p).cost
    full = certificate(p).lower_bound
    cut = certificate(p, work_budget=10).lower_bound
    assert cut <= full <= opt


@pytest.mark.parametrize("method", ["greedy", "exhaustive", "rvi"])
def test_one_sample_on_the_predicted_means_reproduces_the_plan(method: str) -> None:
    base = random_problem(np.random.default_rng(5), 3, bearing=False)
    one = with_samples(base, base.target_means[0][None])
    planner: Any = {"greedy": greedy, "exhaustive": exhaustive, "rvi": rvi}[method]
    a, b = planner(base), planner(one)
    np.testing.assert_array_equal(a.controls, b.controls)
    assert a.cost == b.cost
    np.testing.assert_array_equal(a.covariances, b.covariances)
    np.testing.assert_array_equal(a.states, b.states)
    assert certificate(base, 1).lower_bound == certificate(one, 1).lower_bound


def test_samples_are_validated() -> None:
    base = random_problem(np.random.default_rng(1), 3)
    with pytest.raises(ModelError, match=r"shape \(K, 4, 4\)"):
        with_samples(base, np.zeros((2, 3, 4)))
    with pytest.raises(ModelError, match="NaN or infinite"):
        bad = np.zeros((2, 4, 4))
        bad[1, 2, 0] = np.nan
        with_samples(base, bad)
    with pytest.raises(ModelError, match="numeric"):
        with_samples(base, "samples")
    p = PlanningProblem(
        robot=base.robot,
        x0=base.x0,
        sensor=base.sensor,
        targets=[
            TrackedTarget(
                base.targets[0].model,
                base.targets[0].y0,
                base.targets[0].Sigma0,
                samples=np.zeros((2, 4, 4)),
            )
        ],
        horizon=3,
    )
    assert p.blocks == 2 and not p.targets[0].samples.flags.writeable  # type: ignore[union-attr]
    assert with_samples(p, None).targets[0].samples is None


def test_sensor_is_evaluated_at_each_sample() -> None:
    """Moving one sample far out of range changes only that sample's covariances."""
    p = sampled_problem(9, 2, 3)
    samples = np.array(p.targets[0].samples)
    assert isinstance(p.sensor, RangeSensor)
    samples[1, 1:, :2] += 10.0 * p.sensor.max_range
    q = with_samples(p, samples)
    a, b = greedy(p), greedy(q)
    if np.array_equal(a.controls, b.controls):
        np.testing.assert_array_equal(a.covariances[:, [0, 2]], b.covariances[:, [0, 2]])
        assert not np.array_equal(a.covariances[:, 1], b.covariances[:, 1])


def test_block_redundancy_needs_one_alpha_for_every_block() -> None:
    """Two 1×1 blocks: Σ_1 = diag(1, 0), Σ_2 = diag(0, 1). ``diag(c, c)`` is redundant iff
    some ``α`` has ``α_1 <= c`` and ``α_2 <= c``, i.e. iff ``c >= 1/2`` — though each block
    alone is dominated by one of them for every ``c >= 0``."""
    others = np.array([[[[1.0]], [[0.0]]], [[[0.0]], [[1.0]]]])
    for c in (0.2, 0.49):
        assert not is_block_redundant(np.full((2, 1, 1), c), others, 0.0).redundant
        for q in range(2):  # every block alone is redundant
            assert is_block_redundant(np.full((1, 1, 1), c), others[:, q : q + 1], 0.0).redundant
    d = is_block_redundant(np.full((2, 1, 1), 0.51), others, 0.0)
    assert d.redundant and d.alpha is not None
    gap = block_diagonal(np.full((2, 1, 1), 0.51)) - np.tensordot(
        d.alpha, block_diagonal(others), axes=1
    )
    assert np.linalg.eigvalsh(gap)[0] >= -1e-9
    assert is_block_redundant(np.full((2, 1, 1), 0.3), others, 0.2).redundant  # ε fills it
    with pytest.raises(ModelError, match="others must have shape"):
        is_block_redundant(np.ones((2, 1, 1)), np.ones((2, 3, 1, 1)), 0.0)


@pytest.mark.parametrize("seed", range(8))
def test_blockwise_test_decides_as_the_dense_block_diagonal_test(seed: int) -> None:
    """The blockwise paths against :func:`is_algebraically_redundant` on the dense
    block-diagonal matrices (the definition), on random near-redundant sets."""
    from infoacq.planning.redundancy import is_algebraically_redundant

    rng = np.random.default_rng(seed)
    B, n, K = int(rng.integers(2, 5)), 3, int(rng.integers(1, 5))
    X = rng.standard_normal((K + 1, B, n, n))
    Sk = X @ np.swapaxes(X, -1, -2) + 0.1 * np.eye(n)
    S = np.tensordot(rng.dirichlet(np.ones(K)), Sk[1:], axes=1) + rng.uniform(-0.3, 0.3) * np.eye(n)
    S = S @ np.swapaxes(S, -1, -2) if seed % 3 == 0 else S
    w = np.linalg.eigvalsh(S)[..., 0].min()
    S = S + max(0.0, -w) * np.eye(n)
    for eps in (0.0, 0.2):
        blocks = is_block_redundant(S, Sk[1:], eps)
        dense = is_algebraically_redundant(block_diagonal(S), block_diagonal(Sk[1:]), eps)
        assert blocks.redundant == dense.redundant
        if blocks.redundant:
            assert blocks.alpha is not None
            gap = (
                block_diagonal(S)
                + eps * np.eye(B * n)
                - np.tensordot(blocks.alpha, block_diagonal(Sk[1:]), axes=1)
            )
            assert np.linalg.eigvalsh(gap)[0] >= -1e-8


def test_receding_controller_and_anytime_plan_with_samples() -> None:
    from infoacq.planning import RecedingHorizonController, anytime

    p = sampled_problem(21, 3, 4)
    ctrl = RecedingHorizonController(p, "exhaustive")
    u, result = ctrl.next_control(
        p.x0, p.targets[0].Sigma0[None], p.targets[0].y0[None], 0, [p.targets[0].samples]
    )
    assert result.cost == exhaustive(p).cost and u == int(result.controls[0])
    assert (
        ctrl.next_control(p.x0, p.targets[0].Sigma0[None], p.targets[0].y0[None], 0)[1].cost
        == exhaustive(with_samples(p, None)).cost
    )
    a = anytime(p, node_budget=100_000)
    assert a.covariances.shape[1] == 4
    assert a.cost >= exhaustive(p).cost - 1e-9


def test_large_batches_on_two_threads_give_the_same_bits(monkeypatch: pytest.MonkeyPatch) -> None:
    import infoacq._parallel as par
    from infoacq.estimation.uif import _uif_covariance
    from infoacq.planning.tree import log_det

    p = sampled_problem(3, 2, 2)
    rng = np.random.default_rng(0)
    X = rng.standard_normal((5000, 4, 4))
    S = X @ np.swapaxes(X, -1, -2) + np.eye(4)
    R = rng.uniform(0.1, 2.0, (5000, 1, 1)) * np.eye(4)
    A, G, Q = p.targets[0].model.matrices(0)
    monkeypatch.setattr(par, "usable_cores", lambda: 2)
    monkeypatch.setattr(par, "PARALLEL_MIN_BATCH", 1 << 40)
    serial = (*_uif_covariance(S, A, G, np.eye(4), Q, R), log_det(S))
    monkeypatch.setattr(par, "PARALLEL_MIN_BATCH", 100)
    threaded = (*_uif_covariance(S, A, G, np.eye(4), Q, R), log_det(S))
    for a, b in zip(serial, threaded, strict=True):
        np.testing.assert_array_equal(a, b)
    bad = R.copy()
    bad[4000] = -np.eye(4) * 1e6  # R̃ not positive definite in the second half
    with pytest.raises(ModelError):
        _uif_covariance(S, A, G, np.eye(4), Q, bad)


@pytest.mark.parametrize("samples", [0, 5])
def test_certificate_from_variances_equals_the_one_from_noise_matrices(
    samples: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The ScalarNoise shortcut (variances only) against the general path (every ``R``
    formed and tested for scalar multiples): the same bound, bit for bit."""
    import infoacq.planning.step_bounds as step_bounds

    rng = np.random.default_rng(40 + samples)
    problems = [random_problem(rng, N) for N in (2, 3, 4)]
    if samples:
        problems = [with_samples(p, draw_samples(p, samples, rng)) for p in problems]
    fast = [
        (certificate(p).lower_bound, certificate(p, 1, work_budget=60).lower_bound)
        for p in problems
    ]
    monkeypatch.setattr(step_bounds, "_scalar_noise_bounds", lambda *a: None)
    slow = [
        (certificate(p).lower_bound, certificate(p, 1, work_budget=60).lower_bound)
        for p in problems
    ]
    assert fast == slow


def test_halves_leaves_no_thread_behind_and_raises_from_either_half(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import threading

    import infoacq._parallel as par

    monkeypatch.setattr(par, "usable_cores", lambda: 2)
    before = threading.active_count()
    seen: list[tuple[int, int]] = []
    assert par.halves(lambda lo, hi: seen.append((lo, hi)) or hi - lo, 1 << 13) == [4096, 4096]
    assert sorted(seen) == [(0, 4096), (4096, 8192)]
    assert threading.active_count() == before
    assert par.halves(lambda lo, hi: (lo, hi), 10) == [(0, 10)]

    def fail_second(lo: int, hi: int) -> int:
        if lo > 0:
            raise ValueError("second half")
        return 0

    with pytest.raises(ValueError, match="second half"):
        par.halves(fail_second, 1 << 13)
    assert threading.active_count() == before


def test_block_lmi_with_blocks_of_very_different_scales_is_decided() -> None:
    """A set met in planning (samples out of range have covariances ~1e5 times the others')
    on which the blockwise conic problem fails numerically: the dense block-diagonal LMI
    decides, as the dense test does."""
    from pathlib import Path

    from infoacq.planning.redundancy import is_algebraically_redundant

    data = np.load(Path(__file__).parent.parent / "data" / "block_lmi_mixed_scales.npz")
    S, others = data["Sigma"], data["others"]
    blocks = is_block_redundant(S, others, 0.1)
    dense = is_algebraically_redundant(block_diagonal(S), block_diagonal(others), 0.1)
    assert blocks.redundant == dense.redundant
    if blocks.redundant:
        assert blocks.alpha is not None
        gap = (
            block_diagonal(S)
            + 0.1 * np.eye(S.shape[0] * 4)
            - np.tensordot(blocks.alpha, block_diagonal(others), axes=1)
        )
        assert np.linalg.eigvalsh(gap)[0] >= -1e-9 * np.max(np.diagonal(block_diagonal(S)))


@pytest.mark.parametrize("seed", range(3))
def test_scan_keeping_undecided_nodes_equals_stopping_at_each_and_keeping_it(seed: int) -> None:
    """``keep_undecided`` (one compiled call per layer) decides every node as the loop that
    stops at each undecided node and keeps it (what ``convex=False`` did call by call)."""
    from infoacq.planning._scan import earlier_neighbours, scan_layer
    from infoacq.planning.reduced_value_iteration import crossing_pairs

    from ..helpers import random_spd

    rng = np.random.default_rng(seed)
    L, B, n = 60, 3, 4
    base = random_spd(rng, n)
    # Growing covariances with noise, so that both dominated and undecided nodes occur.
    Sigma = np.stack(
        [[(1 + 0.05 * r) * base + 0.2 * random_spd(rng, n) for _ in range(B)] for r in range(L)]
    )
    coords = rng.uniform(0.0, 3.0, size=(L, 2))
    rank = np.arange(L, dtype=np.intp)
    bounds, earlier = earlier_neighbours(crossing_pairs(coords, 1.0), rank)

    def decide(keep_undecided: bool) -> tuple[Any, Any, int]:
        kept = np.zeros(L, dtype=np.uint8)
        kept[0] = 1
        partner = np.full(L, -1, dtype=np.intp)
        r, calls = 1, 0
        while r < L:
            calls += 1
            r = scan_layer(
                Sigma, bounds, earlier, kept, partner, r, 0.05, 1e-9, keep_undecided=keep_undecided
            )
            if r < L:
                kept[r] = 1
                r += 1
        return kept, partner, calls

    kept_a, partner_a, calls_a = decide(True)
    kept_b, partner_b, calls_b = decide(False)
    np.testing.assert_array_equal(kept_a, kept_b)
    np.testing.assert_array_equal(partner_a, partner_b)
    assert calls_a == 1 < calls_b  # the layer had undecided nodes
    assert 0 < int((partner_a >= 0).sum()) < L - 1  # and dominated ones


@pytest.mark.parametrize("seed", range(4))
def test_single_dominance_prunes_only_nodes_one_kept_node_dominates(seed: int) -> None:
    """convex=False: every pruned node is ε-dominated by one kept δ-crossing node (checked
    here on the dense block-diagonal matrices by an eigenvalue test), no conic program runs,
    and ε = δ = 0 still gives exhaustive search's optimum (test above)."""
    p = sampled_problem(300 + seed, 4, 4, bearing=seed % 2 == 0)
    events: list[Any] = []
    plan = rvi(p, epsilon=0.1, delta=2.0, convex=False, on_prune=events.append)
    assert plan.stats.pruned.get("redundant", 0) == len(events) > 0
    assert set(plan.stats.redundancy_checks) <= {"dominance"}
    for event in events:
        assert event.decision.method == "dominance"
        j = int(np.argmax(event.decision.alpha))
        assert event.decision.alpha[j] == 1.0
        gap = event.Sigma + 0.1 * np.eye(event.Sigma.shape[0]) - event.others[j]
        assert np.linalg.eigvalsh(gap)[0] >= -1e-9 * max(1.0, float(np.abs(gap).max()))


@pytest.mark.parametrize("shared_c", [True, False])
def test_compiled_riccati_map_of_sampled_plans_equals_the_numpy_reference(shared_c: bool) -> None:
    """The compiled kernel the sampled search runs (Kalman and IMM maps, ``B > 1``) against
    the NumPy covariance form, on random batches; a non-positive-definite innovation raises."""
    from infoacq.estimation.kalman import (
        _kalman_covariance,
        riccati_planning_step,
    )
    from infoacq.planning.tree import log_det

    from ..helpers import random_spd

    rng = np.random.default_rng(11)
    L, B, n, p = 7, 5, 4, 3
    Sigma = np.stack([[random_spd(rng, n) for _ in range(B)] for _ in range(L)])
    A = rng.normal(size=(n, n))
    Q = random_spd(rng, n)
    C = rng.normal(size=(p, n)) if shared_c else rng.normal(size=(L, B, p, n))
    R = np.stack([[random_spd(rng, p) for _ in range(B)] for _ in range(L)])
    got = riccati_planning_step(Sigma, A, C, Q, R)[0]
    want = _kalman_covariance(Sigma, A, C, Q, R)
    same, logdet = riccati_planning_step(Sigma, A, C, Q, R)
    np.testing.assert_array_equal(same, got)
    assert logdet is not None
    np.testing.assert_array_equal(logdet, log_det(got))  # the planners' own log det
    np.testing.assert_allclose(got, want, rtol=1e-11, atol=1e-12)
    np.testing.assert_array_equal(got, np.swapaxes(got, -1, -2))
    single = riccati_planning_step(Sigma[:, :1], A, C if shared_c else C[:, :1], Q, R[:, :1])[0]
    np.testing.assert_array_equal(
        single, _kalman_covariance(Sigma[:, :1], A, C if shared_c else C[:, :1], Q, R[:, :1])
    )
    R_bad = R.copy()
    R_bad[3, 2] = -1e6 * np.eye(p)
    with pytest.raises(np.linalg.LinAlgError, match="batch entry"):
        riccati_planning_step(Sigma, A, C, Q, R_bad)


@pytest.mark.parametrize("shared_c", [True, False])
@pytest.mark.parametrize("scaled", [True, False])
def test_riccati_successors_equal_the_map_of_repeated_parents(shared_c: bool, scaled: bool) -> None:
    """The successor kernel (one prediction per parent block) gives bit for bit what the
    map gives every parent repeated once per control, with dense or scaled noise, and the
    log det the planners compute; ``B = 1`` runs the NumPy reference on the repeated
    parents; a non-positive-definite innovation raises."""
    from infoacq.estimation.kalman import (
        ScaledNoise,
        _kalman_covariance,
        riccati_planning_step,
        riccati_successors,
    )
    from infoacq.planning.tree import log_det

    from ..helpers import random_spd

    rng = np.random.default_rng(12)
    L, m, B, n, p = 5, 3, 4, 4, 4
    Sigma = np.stack([[random_spd(rng, n) for _ in range(B)] for _ in range(L)])
    A = rng.normal(size=(n, n))
    Q = random_spd(rng, n)
    C = rng.normal(size=(p, n)) if shared_c else rng.normal(size=(L * m, B, p, n))
    R0 = random_spd(rng, p)
    r = rng.uniform(0.1, 3.0, size=(L * m, B))
    dense = r[..., None, None] * R0
    noise = ScaledNoise(r, R0) if scaled else dense
    got, logdet = riccati_successors(Sigma, m, A, C, Q, noise)
    repeated = np.repeat(Sigma, m, axis=0)
    want, want_logdet = riccati_planning_step(repeated, A, C, Q, dense)
    np.testing.assert_array_equal(got, want)
    assert logdet is not None
    np.testing.assert_array_equal(logdet, want_logdet)
    np.testing.assert_array_equal(logdet, log_det(got))
    np.testing.assert_allclose(
        got, _kalman_covariance(repeated, A, C, Q, dense), rtol=1e-11, atol=1e-12
    )
    one = riccati_successors(
        Sigma[:, :1], m, A, C if shared_c else C[:, :1], Q, ScaledNoise(r[:, :1], R0)
    )
    assert one[1] is None
    np.testing.assert_array_equal(
        one[0],
        _kalman_covariance(repeated[:, :1], A, C if shared_c else C[:, :1], Q, dense[:, :1]),
    )
    bad = r.copy()
    bad[4, 2] = -1e6
    with pytest.raises(np.linalg.LinAlgError, match="batch entry"):
        riccati_successors(
            Sigma, m, A, C, Q, ScaledNoise(bad, R0) if scaled else bad[..., None, None] * R0
        )


def test_certify_counts_its_default_budget_per_sample() -> None:
    """With K samples the default budget is 50 nodes per sample, with the 20 000 floor."""
    from infoacq.planning.certification import (
        CERTIFICATE_MIN_WORK,
        CERTIFICATE_WORK_FACTOR,
        certify,
        default_work_budget,
    )

    assert default_work_budget(10**6, 16) == CERTIFICATE_WORK_FACTOR * 10**6 // 16
    assert default_work_budget(10**6) == CERTIFICATE_WORK_FACTOR * 10**6
    assert default_work_budget(10, 16) == CERTIFICATE_MIN_WORK
    p = sampled_problem(5, 4, 6)
    plan = rvi(p, 0.1, 1.0)
    budget = default_work_budget(plan.stats.nodes_expanded, 6)
    want = certificate(p, work_budget=budget).lower_bound
    assert certify(plan, p).lower_bound == want


@pytest.mark.parametrize("samples", [0, 5])
def test_scalar_information_ceiling_equals_the_matrix_ceiling(samples: int) -> None:
    """Past the work budget a range sensor's ceiling is kept in the scalar form (C, r0 I);
    the bound equals the one from its information_ceiling matrix (sensor without a floor)."""
    import dataclasses

    from infoacq.models import RangeSensor

    p = (
        sampled_problem(301, 4, samples)
        if samples
        else random_problem(np.random.default_rng(301), 4)
    )
    assert isinstance(p.sensor, RangeSensor)

    class NoFloor(RangeSensor):
        variance_floor = None  # type: ignore[assignment]

    fields = {f.name: getattr(p.sensor, f.name) for f in dataclasses.fields(RangeSensor) if f.init}
    matrix = dataclasses.replace(p, sensor=NoFloor(**fields))
    for budget in (10, 200):
        a = certificate(p, work_budget=budget).lower_bound
        b = certificate(matrix, work_budget=budget).lower_bound
        assert np.isfinite(a) and abs(a - b) <= 1e-9 * (1.0 + abs(b))
