"""Tests of the exact ε-algebraic redundancy test (Definition 2 of the ICRA 2021 paper)."""

from __future__ import annotations

import warnings
from collections import Counter
from types import SimpleNamespace
from typing import Any

import clarabel
import cvxpy as cp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from infoacq.errors import ModelError, PlanningError
from infoacq.planning.redundancy import (
    RedundancyDecision,
    is_algebraically_redundant,
    redundancy_margin,
)

TOL = 1e-9


# --------------------------------------------------------------------------- helpers


def _rand_psd(rng: np.random.Generator, n: int, rank: int | None = None) -> np.ndarray:
    r = n if rank is None else rank
    B = rng.standard_normal((n, r)) * rng.uniform(0.2, 2.0)
    return B @ B.T / r


def _rand_set(rng: np.random.Generator, n: int, K: int) -> tuple[np.ndarray, np.ndarray]:
    Sigma = _rand_psd(rng, n)
    others = np.array([_rand_psd(rng, n, int(rng.integers(1, n + 1))) for _ in range(K)])
    return Sigma, others.reshape(K, n, n)


def _scale(Sigma: np.ndarray, others: np.ndarray, eps: float) -> float:
    d = float(np.max(np.diag(Sigma))) + eps
    if len(others):
        d = max(d, float(np.max(np.diagonal(others, axis1=1, axis2=2))))
    return d


def _lmi_min_eig(Sigma: np.ndarray, others: np.ndarray, eps: float, alpha: np.ndarray) -> float:
    n = Sigma.shape[0]
    return float(np.linalg.eigvalsh(Sigma + eps * np.eye(n) - np.tensordot(alpha, others, 1))[0])


def _cvxpy_margin(Sigma: np.ndarray, others: np.ndarray) -> float:
    """t* at ε = 0 from a general SDP written in cvxpy.

    SCS is cvxpy's default SDP solver and is independent of Clarabel (used by the code under
    test); its tolerances are tightened so its error (~1e-9 relative) is far below the test
    margins (1e-4 relative).  On the rare "optimal_inaccurate" it is retried with looser
    tolerances, then with cvxpy's Clarabel interface.
    """
    K = others.shape[0]
    a = cp.Variable(K)
    expr = Sigma - sum(a[i] * others[i] for i in range(K))
    expr = (expr + expr.T) / 2
    prob = cp.Problem(cp.Maximize(cp.lambda_min(expr)), [a >= 0, cp.sum(a) == 1])
    attempts: list[dict[str, Any]] = [
        {"solver": cp.SCS, "eps_abs": 1e-9, "eps_rel": 1e-9, "max_iters": 200_000},
        {"solver": cp.SCS, "eps_abs": 1e-7, "eps_rel": 1e-7, "max_iters": 200_000},
        {"solver": cp.CLARABEL},
    ]
    for kwargs in attempts:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # "solution may be inaccurate"
            prob.solve(**kwargs)
        if prob.status == cp.OPTIMAL:
            return float(prob.value)
    raise AssertionError(f"cvxpy could not solve the reference SDP: {prob.status}")


def _diagonal_test(Sigma: np.ndarray, others: np.ndarray, eps: float) -> bool:
    """The pairwise diagonal-only shortcut of a public C++ code (NOT the LMI; do not use)."""
    d = np.diag(Sigma) + eps
    return any(bool(np.all(d - np.diag(S_i) >= 0.0)) for S_i in others)


def _check_certificate(
    Sigma: np.ndarray, others: np.ndarray, eps: float, dec: RedundancyDecision
) -> None:
    assert dec.alpha is not None
    alpha = dec.alpha
    assert alpha.shape == (others.shape[0],)
    assert np.all(alpha >= 0.0)
    assert abs(alpha.sum() - 1.0) <= 1e-12
    scale = _scale(Sigma, others, eps)
    # tol * scale is the decision threshold; 1e-9 * scale covers the solver's accuracy band.
    assert _lmi_min_eig(Sigma, others, eps, alpha) >= -(TOL + 1e-9) * scale


# --------------------------------------------------------------------------- agreement


def _near_boundary_cases(seed: int, count: int) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """Random sets with ε₀ = −t*(ε=0) > 0 computed by cvxpy (the boundary is at ε = ε₀)."""
    rng = np.random.default_rng(seed)
    cases = []
    for _ in range(count):
        n = int(rng.integers(1, 6))
        K = int(rng.choice([1, 2, 2, 3, 4, 6]))
        Sigma, others = _rand_set(rng, n, K)
        t0 = _cvxpy_margin(Sigma, others)
        # Shifting every Σ_i by cI shifts t* by exactly −c (the weights sum to 1): use it to
        # make every case non-redundant at ε = 0, so that the boundary ε₀ is positive.
        target = rng.uniform(0.02, 0.5) * _scale(Sigma, others, 0.0)
        c = max(0.0, t0 + target)
        cases.append((Sigma, others + c * np.eye(n), -(t0 - c)))
    return cases


@pytest.mark.slow
def test_agrees_with_cvxpy_near_the_boundary() -> None:
    methods: Counter[str] = Counter()
    n_checked = 0
    for Sigma, others, eps0 in _near_boundary_cases(seed=20210530, count=160):
        delta = 1e-4 * _scale(Sigma, others, eps0)
        assert eps0 > 10 * delta
        for sign in (+1, -1):
            eps = eps0 + sign * delta
            dec = is_algebraically_redundant(Sigma, others, eps, tol=TOL)
            assert dec.redundant == (sign > 0), (dec, eps0, sign)
            methods[dec.method] += 1
            n_checked += 1
            if dec.redundant:
                _check_certificate(Sigma, others, eps, dec)
                assert dec.margin >= -TOL * _scale(Sigma, others, eps)
            else:
                assert dec.alpha is None
                assert dec.margin < 0.0
        t_ours, _ = redundancy_margin(Sigma, others, eps0)
        assert abs(t_ours) <= 1e-6 * _scale(Sigma, others, eps0)
    assert n_checked == 320
    # The hard paths must really have been exercised near the boundary.
    for method in ("dominance", "pair", "solver"):
        assert methods[method] >= 10, methods


def test_margin_matches_cvxpy_value() -> None:
    rng = np.random.default_rng(7)
    for _ in range(20):
        n, K = int(rng.integers(2, 6)), int(rng.integers(1, 7))
        Sigma, others = _rand_set(rng, n, K)
        t_cvx = _cvxpy_margin(Sigma, others)
        t_ours, alpha = redundancy_margin(Sigma, others, 0.0)
        scale = _scale(Sigma, others, 0.0)
        assert abs(t_ours - t_cvx) <= 1e-6 * scale
        assert np.all(alpha >= 0.0) and abs(alpha.sum() - 1.0) <= 1e-12
        assert _lmi_min_eig(Sigma, others, 0.0, alpha) == pytest.approx(t_ours, abs=1e-12)
        # t* shifts by exactly ε.
        t_eps, _ = redundancy_margin(Sigma, others, 0.3)
        assert t_eps == pytest.approx(t_ours + 0.3, abs=1e-7 * scale)


# --------------------------------------------------------------------------- paths


def _decide(Sigma: Any, others: Any, eps: float) -> RedundancyDecision:
    return is_algebraically_redundant(
        np.asarray(Sigma, dtype=float), np.asarray(others, dtype=float), eps, tol=TOL
    )


def _assert_consistent_with_solver(
    Sigma: np.ndarray, others: np.ndarray, eps: float, dec: RedundancyDecision
) -> None:
    t, _ = redundancy_margin(Sigma, others, eps)
    assert dec.redundant == (t >= 0.0)


def test_path_empty() -> None:
    for others in (np.zeros((0, 2, 2)), []):
        dec = is_algebraically_redundant(np.eye(2), others, 1.0)
        assert (dec.redundant, dec.method, dec.alpha) == (False, "empty", None)
        assert dec.margin == -np.inf
    assert redundancy_margin(np.eye(2), [], 0.0)[0] == -np.inf


def test_path_dominance() -> None:
    d = np.diag
    Sigma = d([2.0, 3.0])
    others = np.array([d([5.0, 5.0]), d([1.0, 1.0]), d([0.0, 4.0])])
    dec = _decide(Sigma, others, 0.0)
    assert (dec.redundant, dec.method) == (True, "dominance")
    assert dec.alpha is not None and np.array_equal(dec.alpha, [0.0, 1.0, 0.0])
    assert dec.margin == pytest.approx(1.0)
    _check_certificate(Sigma, others, 0.0, dec)
    # Exactly on the boundary (Σ = Σ_1) counts as redundant.
    assert _decide(Sigma, others[1:2] * 2.0, 0.0).method == "dominance"
    assert _decide(Sigma, Sigma[None], 0.0).redundant


def test_path_dominance_single_matrix_is_exact() -> None:
    rng = np.random.default_rng(3)
    for _ in range(50):
        Sigma, others = _rand_set(rng, 3, 1)
        t = float(np.linalg.eigvalsh(Sigma - others[0])[0])
        for eps in (max(0.0, -t) * 0.999, max(0.0, -t) * 1.001 + 1e-6):
            dec = _decide(Sigma, others, eps)
            assert dec.method == "dominance"
            assert dec.redundant == (t + eps >= 0.0)
            assert dec.margin == pytest.approx(t + eps, abs=1e-12)


def test_path_trace() -> None:
    Sigma = 0.1 * np.eye(2)
    others = np.array([np.eye(2) + 0.1, 2.0 * np.eye(2)])
    dec = _decide(Sigma, others, 0.0)
    assert (dec.redundant, dec.method, dec.alpha) == (False, "trace", None)
    _assert_consistent_with_solver(Sigma, others, 0.0, dec)
    assert dec.margin >= redundancy_margin(Sigma, others, 0.0)[0] - 1e-9  # an upper bound


def test_path_direction() -> None:
    Sigma = np.diag([10.0, 0.01])
    others = np.array([np.diag([1.0, 1.0]), np.diag([1.0, 2.0])])
    dec = _decide(Sigma, others, 0.0)
    assert (dec.redundant, dec.method, dec.alpha) == (False, "direction", None)
    _assert_consistent_with_solver(Sigma, others, 0.0, dec)
    assert dec.margin >= redundancy_margin(Sigma, others, 0.0)[0] - 1e-9


def test_path_pair_redundant() -> None:
    # No single Σ_i dominates, but α = (½, ½) gives Σ + εI − I/... ⪰ 0.
    Sigma = np.eye(2)
    others = np.array([np.diag([2.0, 0.0]), np.diag([0.0, 2.0])])
    dec = _decide(Sigma, others, 0.01)
    assert (dec.redundant, dec.method) == (True, "pair")
    assert dec.alpha is not None
    np.testing.assert_allclose(dec.alpha, [0.5, 0.5], atol=1e-6)
    _check_certificate(Sigma, others, 0.01, dec)


def test_path_pair_not_redundant() -> None:
    # The optimal dual W = diag(½, ½, 0) is neither I/n nor an eigen-direction.
    Sigma = np.diag([1.0, 1.01, 10.0])
    others = np.array([np.diag([2.0, 0.1, 0.0]), np.diag([0.1, 2.0, 0.0])])
    dec = _decide(Sigma, others, 0.0)
    assert (dec.redundant, dec.method, dec.alpha) == (False, "pair", None)
    t, _ = redundancy_margin(Sigma, others, 0.0)
    assert t < 0.0
    assert dec.margin == pytest.approx(t, abs=1e-7)
    # ... and just above the boundary it becomes redundant, still decided by the pair search.
    dec_up = _decide(Sigma, others, -t + 1e-6)
    assert (dec_up.redundant, dec_up.method) == (True, "pair")
    _check_certificate(Sigma, others, -t + 1e-6, dec_up)


def test_path_pair_is_exact_against_a_grid() -> None:
    rng = np.random.default_rng(11)
    n_pair = 0
    for _ in range(60):
        Sigma, others = _rand_set(rng, 3, 2)
        A0 = Sigma - others[1]
        Delta = others[0] - others[1]

        def f(b: np.ndarray, A0: np.ndarray = A0, Delta: np.ndarray = Delta) -> np.ndarray:
            return np.linalg.eigvalsh(A0[None] - b[:, None, None] * Delta[None])[:, 0]

        coarse = np.linspace(0.0, 1.0, 2001)
        b0 = coarse[int(np.argmax(f(coarse)))]
        fine = np.linspace(max(0.0, b0 - 1e-3), min(1.0, b0 + 1e-3), 2001)
        t_grid = float(f(fine).max())  # a lower bound on t*, within ~1e-6 of it (concavity)
        for eps in (max(0.0, -t_grid) + 1e-4, max(0.0, -t_grid) - 1e-4):
            if eps < 0.0:
                continue
            dec = _decide(Sigma, others, eps)
            assert dec.redundant == (t_grid + eps >= 0.0), (dec, t_grid, eps)
            n_pair += dec.method == "pair"
    assert n_pair >= 30


def test_path_solver_redundant() -> None:
    Sigma = np.eye(2)
    others = np.array([np.diag([2.0, 0.0]), np.diag([0.0, 2.0]), 3.0 * np.eye(2)])
    dec = _decide(Sigma, others, 0.01)
    assert (dec.redundant, dec.method) == (True, "solver")
    _check_certificate(Sigma, others, 0.01, dec)
    assert dec.alpha is not None
    np.testing.assert_allclose(dec.alpha, [0.5, 0.5, 0.0], atol=1e-6)


def test_path_solver_not_redundant() -> None:
    Sigma = np.diag([1.0, 1.01, 10.0])
    others = np.array([np.diag([2.0, 0.1, 0.0]), np.diag([0.1, 2.0, 0.0]), 5.0 * np.eye(3)])
    dec = _decide(Sigma, others, 0.0)
    assert (dec.redundant, dec.method, dec.alpha) == (False, "solver", None)
    t, _ = redundancy_margin(Sigma, others, 0.0)
    assert dec.margin == pytest.approx(t, abs=1e-7)
    assert _decide(Sigma, others, -t + 1e-6).redundant


def test_a_failed_solve_is_undecided_and_the_margin_raises(monkeypatch: pytest.MonkeyPatch) -> None:
    class FailingSolver:
        def __init__(self, *args: Any) -> None:
            pass

        def solve(self) -> Any:
            return SimpleNamespace(status=clarabel.SolverStatus.MaxIterations, x=[], z=[])

    monkeypatch.setattr(clarabel, "DefaultSolver", FailingSolver)
    Sigma = np.eye(2)
    others = np.array([np.diag([2.0, 0.0]), np.diag([0.0, 2.0]), 3.0 * np.eye(2)])
    # The test is not decided: the node is kept (tests/planning/test_solver_failure.py) ...
    decision = is_algebraically_redundant(Sigma, others, 0.01)
    assert not decision.redundant and decision.method == "unsolved"
    # ... while the margin, which has no such answer, reports the failure.
    with pytest.raises(PlanningError, match="MaxIterations"):
        redundancy_margin(Sigma, others, 0.01)


# --------------------------------------------------------------------------- properties


def test_diagonal_test_disagrees_with_exact_answer() -> None:
    # Diagonal says redundant, exact says not: Σ − Σ_1 = [[0, −.9], [−.9, 0]] has a zero
    # diagonal but eigenvalue −0.9.
    Sigma = np.eye(2)
    others = np.array([[[1.0, 0.9], [0.9, 1.0]]])
    assert _diagonal_test(Sigma, others, 0.0)
    dec = _decide(Sigma, others, 0.0)
    assert not dec.redundant
    assert dec.margin == pytest.approx(-0.9)
    # Diagonal says not redundant (no single Σ_i passes), exact says redundant
    # (½Σ_1 + ½Σ_2 = I ⪯ Σ + εI).
    others2 = np.array([np.diag([2.0, 0.0]), np.diag([0.0, 2.0])])
    assert not _diagonal_test(Sigma, others2, 0.01)
    dec2 = _decide(Sigma, others2, 0.01)
    assert dec2.redundant
    _check_certificate(Sigma, others2, 0.01, dec2)


def test_certificates_on_random_cases() -> None:
    rng = np.random.default_rng(5)
    n_redundant = 0
    for _ in range(150):
        n, K = int(rng.integers(1, 5)), int(rng.integers(1, 7))
        Sigma, others = _rand_set(rng, n, K)
        eps = float(rng.uniform(0.0, 1.5))
        dec = _decide(Sigma, others, eps)
        if dec.redundant:
            n_redundant += 1
            _check_certificate(Sigma, others, eps, dec)
            assert dec.margin <= _lmi_min_eig(Sigma, others, eps, dec.alpha) + 1e-9
        else:
            assert dec.alpha is None
    assert n_redundant >= 20


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(1, 4),
    K=st.integers(1, 5),
    eps=st.floats(0.0, 2.0),
    step=st.floats(1e-6, 1.0),
)
def test_epsilon_monotonicity(seed: int, n: int, K: int, eps: float, step: float) -> None:
    Sigma, others = _rand_set(np.random.default_rng(seed), n, K)
    if _decide(Sigma, others, eps).redundant:
        assert _decide(Sigma, others, eps + step).redundant


def test_epsilon_monotonicity_across_the_boundary() -> None:
    rng = np.random.default_rng(13)
    for _ in range(25):
        n, K = int(rng.integers(2, 5)), int(rng.integers(2, 6))
        Sigma, others = _rand_set(rng, n, K)
        t, _ = redundancy_margin(Sigma, others, 0.0)
        if t >= 0.0:
            continue
        delta = 1e-6 * _scale(Sigma, others, -t)
        flags = [_decide(Sigma, others, -t + k * delta).redundant for k in range(-4, 5)]
        assert flags == sorted(flags), flags  # False ... False True ... True
        assert not flags[0] and flags[-1]


def test_scale_invariance() -> None:
    rng = np.random.default_rng(17)
    for _ in range(20):
        Sigma, others = _rand_set(rng, 3, int(rng.integers(1, 6)))
        eps = float(rng.uniform(0.0, 1.0))
        ref = _decide(Sigma, others, eps)
        for c in (1e-6, 1e6):
            dec = _decide(c * Sigma, c * others, c * eps)
            assert (dec.redundant, dec.method) == (ref.redundant, ref.method)


# --------------------------------------------------------------------------- errors


@pytest.mark.parametrize(
    ("Sigma", "others", "eps"),
    [
        (np.ones(3), np.zeros((1, 3, 3)), 0.0),
        (np.ones((2, 3)), np.zeros((1, 2, 3)), 0.0),
        (np.zeros((0, 0)), np.zeros((0, 0, 0)), 0.0),
        (np.eye(2), np.zeros((1, 3, 3)), 0.0),
        (np.eye(2), np.eye(2), 0.0),
        (np.eye(2), np.zeros((1, 2, 2, 1)), 0.0),
        (np.eye(2), np.zeros((1, 2, 2)), -1e-3),
        (np.eye(2), np.zeros((1, 2, 2)), float("nan")),
        (np.eye(2), np.zeros((1, 2, 2)), float("inf")),
        (np.eye(2), [np.eye(2), np.eye(3)], 0.0),
    ],
)
def test_bad_inputs_raise_model_error(Sigma: Any, others: Any, eps: float) -> None:
    with pytest.raises(ModelError):
        is_algebraically_redundant(Sigma, others, eps)
    with pytest.raises(ModelError):
        redundancy_margin(Sigma, others, eps)


def test_negative_tol_raises_model_error() -> None:
    with pytest.raises(ModelError, match="tol"):
        is_algebraically_redundant(np.eye(2), np.eye(2)[None], 0.0, tol=-1.0)


# --------------------------------------------------------------------------- plan() options


def _tiny_problem() -> Any:
    from infoacq.models import RangeSensor, SpeedHeadingRobot, constant_velocity_target
    from infoacq.planning import PlanningProblem, TrackedTarget

    return PlanningProblem(
        robot=SpeedHeadingRobot(),
        x0=np.array([-3.0, 1.0, 0.0, 0.0]),
        sensor=RangeSensor(),
        targets=[
            TrackedTarget(
                constant_velocity_target(1.0, 0.1), np.array([0.0, 0.0, 1.0, 0.0]), np.eye(4)
            )
        ],
        horizon=2,
    )


@pytest.mark.filterwarnings("ignore::DeprecationWarning")
@pytest.mark.parametrize(
    ("method", "option", "value"),
    [
        ("rvi", "epsilon", "0.1"),
        ("rvi", "delta", "1"),
        ("rvi", "tol", "1e-9"),
        ("rvi", "epsilon", True),
        ("rvi", "epsilon", None),
        ("anytime", "epsilon", "0.1"),
        ("anytime", "initial_epsilon", "0.1"),
        ("anytime", "initial_delta", [1.0]),
    ],
)
def test_plan_refuses_non_numeric_options(method: str, option: str, value: Any) -> None:
    """``plan(..., epsilon="0.1")`` was accepted (the string reached the redundancy test)."""
    from infoacq.planning import plan

    with pytest.raises(ModelError) as exc:
        plan(_tiny_problem(), method, certify=False, **{option: value})
    msg = str(exc.value)
    assert "\n" not in msg and option.removeprefix("initial_") in msg
