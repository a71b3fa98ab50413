"""ttenv's evaluation metrics (:mod:`infoacq.sim.ttenv_metrics`): the bounds against a
transcription of ttenv's ``get_nlogdetcov_bounds`` and against closed forms of the
prediction-only path (scalar, ttenv's v0 random walk, its v1 constant-velocity model), the
recovery rate against a direct loop over its definition, the visit ratio against a count."""

from __future__ import annotations

import math

import numpy as np
import pytest

from infoacq.errors import ModelError
from infoacq.sim.ttenv_metrics import (
    episode_nlogdetcov,
    nlogdetcov_bounds,
    normalised_nlogdetcov,
    recovery_rate,
    visit_ratio,
)
from tests.models.ttenv_reference import get_nlogdetcov_bounds

TAU, Q, SIGMA0, T = 0.5, 0.5, 30.0, 100  # base.py:39, metadata.py:41, metadata.py:30, eval l. 132


def _spd(rng: np.random.Generator, n: int) -> np.ndarray:
    M = rng.standard_normal((n, n))
    return M @ M.T + n * np.eye(n)


@pytest.mark.parametrize("n", [1, 2, 4])
def test_bounds_are_ttenvs_get_nlogdetcov_bounds(n: int) -> None:
    rng = np.random.default_rng(n)
    for _ in range(5):
        P0, W = _spd(rng, n), 0.1 * _spd(rng, n)
        A = np.eye(n) + 0.3 * rng.standard_normal((n, n))
        steps = int(rng.integers(1, 60))
        assert nlogdetcov_bounds(P0, A, W, steps) == get_nlogdetcov_bounds(P0, A, W, steps)


@pytest.mark.parametrize(("a", "w", "p"), [(0.9, 0.5, 30.0), (1.0, 0.2, 4.0), (1.1, 0.01, 1.0)])
def test_scalar_bounds_follow_the_closed_form(a: float, w: float, p: float) -> None:
    """``X_k = a^{2k} p + w Σ_{j<k} a^{2j}``; ``lb = −Σ_{k=2}^{T+1} log X_k``, ``ub = −T log w``."""
    lower, upper = nlogdetcov_bounds([[p]], [[a]], [[w]], T)

    def x(k: int) -> float:
        geometric = k if a == 1.0 else (1 - a ** (2 * k)) / (1 - a**2)
        return a ** (2 * k) * p + w * geometric

    assert lower == pytest.approx(-sum(math.log(x(k)) for k in range(2, T + 2)), rel=1e-12)
    assert upper == pytest.approx(-T * math.log(w), rel=1e-14)


def test_random_walk_bounds_follow_the_closed_form() -> None:
    """ttenv's v0 belief (``A = I``, ``W = q τ³/3 I``, ``target_tracking.py:130-135``):
    ``X_k = (σ₀ + k w) I₂``."""
    w = Q * TAU**3 / 3
    lower, upper = nlogdetcov_bounds(SIGMA0 * np.eye(2), np.eye(2), w * np.eye(2), T)
    assert lower == pytest.approx(
        -sum(2 * math.log(SIGMA0 + k * w) for k in range(2, T + 2)), rel=1e-12
    )
    assert upper == pytest.approx(-2 * T * math.log(w), rel=1e-14)


def test_constant_velocity_bounds_follow_the_closed_form() -> None:
    """ttenv's v1 belief (``target_tracking.py:244-253``): ``X_k = A^k P₀ A^kᵀ + q Q(kτ)``
    (the exact discretisation composes), per axis
    ``σ₀ [[1 + t², t], [t, 1]] + q [[t³/3, t²/2], [t²/2, t]]`` with ``t = kτ``."""
    eye = np.eye(2)
    A = np.block([[eye, TAU * eye], [0 * eye, eye]])
    W = Q * np.block([[TAU**3 / 3 * eye, TAU**2 / 2 * eye], [TAU**2 / 2 * eye, TAU * eye]])
    lower, upper = nlogdetcov_bounds(SIGMA0 * np.eye(4), A, W, T)

    def logdet(k: int) -> float:
        t = k * TAU
        a = SIGMA0 * (1 + t * t) + Q * t**3 / 3
        b = SIGMA0 * t + Q * t**2 / 2
        d = SIGMA0 + Q * t
        return 2 * math.log(a * d - b * b)  # two independent axes

    assert lower == pytest.approx(-sum(logdet(k) for k in range(2, T + 2)), rel=1e-10)
    det_w = (Q * TAU**3 / 3 * Q * TAU - (Q * TAU**2 / 2) ** 2) ** 2
    assert upper == pytest.approx(-T * math.log(det_w), rel=1e-12)


def test_an_episode_on_the_prediction_only_path_scores_zero() -> None:
    """The normalised metric of the path ``lb`` is made of is exactly 0; at ``ub``'s it is 1."""
    rng = np.random.default_rng(3)
    P0, A, W = _spd(rng, 3), np.eye(3) + 0.1 * rng.standard_normal((3, 3)), 0.2 * _spd(rng, 3)
    bounds = nlogdetcov_bounds(P0, A, W, 20)
    X = A @ P0 @ A.T + W
    path = []
    for _ in range(20):
        X = A @ X @ A.T + W
        path.append([math.log(np.linalg.det(X))])
    assert normalised_nlogdetcov(episode_nlogdetcov(path), bounds) == 0.0
    at_w = [[math.log(np.linalg.det(W))]] * 20
    assert normalised_nlogdetcov(episode_nlogdetcov(at_w), bounds) == pytest.approx(1.0)


def test_the_episode_sum_averages_over_targets() -> None:
    logdets = np.array([[1.0, 3.0], [-2.0, 0.5], [4.0, 4.0]])
    assert episode_nlogdetcov(logdets) == pytest.approx(-(2.0 - 0.75 + 4.0), abs=1e-15)


def _recovery_loop(flags: np.ndarray) -> float:
    """The definition, step by step: per target, each 1 -> 0 and whether a 1 follows."""
    rates = []
    for column in flags.T:
        losses = recovered = 0
        for t in range(1, len(column)):
            if column[t - 1] and not column[t]:
                losses += 1
                recovered += any(column[t + 1 :])
        if losses:
            rates.append(recovered / losses)
    return sum(rates) / len(rates) if rates else math.nan


def test_recovery_rate_is_its_definition() -> None:
    rng = np.random.default_rng(0)
    nan_seen = 0
    for _ in range(300):
        T_, M = int(rng.integers(1, 30)), int(rng.integers(1, 4))
        flags = rng.random((T_, M)) < rng.uniform(0.05, 0.95)
        want = _recovery_loop(flags)
        got = recovery_rate(flags)
        nan_seen += math.isnan(want)
        assert (math.isnan(got) and math.isnan(want)) or got == pytest.approx(want, abs=1e-15)
    assert 0 < nan_seen < 300


def test_recovery_rate_by_hand() -> None:
    assert recovery_rate([1, 0, 1, 1, 0, 0]) == 0.5  # two losses, the first recovered
    assert math.isnan(recovery_rate([0, 0, 1, 1]))  # no loss
    assert recovery_rate([1, 0, 0, 0, 1]) == 1.0


def test_visit_ratio_counts_free_cells() -> None:
    rng = np.random.default_rng(1)
    grid = rng.random((30, 40)) < 0.2
    visited = rng.random((30, 40)) < 0.5
    want = sum(
        visited[i, j] and not grid[i, j] for i in range(30) for j in range(40)
    ) / np.count_nonzero(~grid)
    assert visit_ratio(visited, grid) == pytest.approx(want, abs=1e-15)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: visit_ratio(np.zeros((3, 3)), None), "grid map only"),
        (lambda: visit_ratio(np.zeros((3, 3)), np.zeros((3, 4))), "one shape"),
        (lambda: visit_ratio(np.zeros((2, 2)), np.ones((2, 2))), "no free cell"),
        (lambda: nlogdetcov_bounds(np.eye(2), np.eye(2), np.zeros((2, 2)), 5), "determinant"),
        (lambda: nlogdetcov_bounds(np.eye(2), np.eye(3), np.eye(2), 5), "A"),
        (lambda: nlogdetcov_bounds(np.eye(2), np.eye(2), np.eye(2), 0), "steps"),
        (lambda: nlogdetcov_bounds([[np.nan]], [[1.0]], [[1.0]], 5), "NaN"),
        (lambda: normalised_nlogdetcov(1.0, (2.0, 2.0)), "ub > lb"),
        (lambda: normalised_nlogdetcov(math.nan, (1.0, 2.0)), "finite"),
        (lambda: episode_nlogdetcov(np.zeros((0, 1))), "steps, targets"),
        (lambda: episode_nlogdetcov([[np.nan]]), "NaN"),
        (lambda: recovery_rate(np.zeros((2, 2, 2))), "steps"),
        (lambda: recovery_rate([0.0, np.nan]), "NaN"),
    ],
)
def test_bad_input_is_refused_in_one_line(call: object, match: str) -> None:
    with pytest.raises(ModelError, match=match) as info:
        call()  # type: ignore[operator]
    assert "\n" not in str(info.value)
