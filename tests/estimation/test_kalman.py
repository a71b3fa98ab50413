"""Tests of the Kalman-filter baseline that ignores the unknown input.

References: the information form of the Riccati map, the Kalman equations written out, the
unknown-input filter's covariance (an upper bound: the baseline assumes ``d = 0`` known), and
Monte-Carlo runs with and without manoeuvres (unbiased before the first manoeuvre, biased by
many standard errors after each one).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from infoacq.estimation import (
    KalmanFilter,
    KalmanMap,
    kalman_covariance,
    kalman_step,
    uif_covariance_covariance_form,
)
from infoacq.models import TimeVaryingTarget, constant_velocity_target
from tests.helpers import ManoeuvreData, random_spd, random_system, random_systems

REL = 1e-9


def rel_err(X: np.ndarray, ref: np.ndarray) -> float:
    return float(np.linalg.norm(X - ref) / np.linalg.norm(ref))


def test_covariance_matches_information_form(rng: np.random.Generator) -> None:
    """``Σ⁺ = (P⁻¹ + Cᵀ R⁻¹ C)⁻¹``, ``P = A Σ Aᵀ + Q`` (explicit inverses)."""
    for s in random_systems(rng, 200):
        P = s.A @ s.Sigma @ s.A.T + s.Q
        ref = np.linalg.inv(np.linalg.inv(P) + s.C.T @ np.linalg.inv(s.R) @ s.C)
        assert rel_err(kalman_covariance(s.Sigma, s.A, s.C, s.Q, s.R), ref) <= REL


def test_covariance_stays_accurate_out_of_range() -> None:
    """With an "effectively infinite" R (out of range) the update is (almost) P itself."""
    A, _, Q = constant_velocity_target().matrices()
    Sigma = np.eye(4)
    P = A @ Sigma @ A.T + Q
    out = kalman_covariance(Sigma, A, np.eye(4), Q, 1e12 * np.eye(4))
    assert rel_err(out, P) <= 1e-10
    assert np.allclose(out, out.T, rtol=0, atol=0)


def test_step_matches_equations(rng: np.random.Generator) -> None:
    """ŷ⁺ = Aŷ + K(z − CAŷ), K = P Cᵀ (C P Cᵀ + R)⁻¹; the Joseph covariance equals the map."""
    for s in random_systems(rng, 50):
        y = rng.standard_normal(s.A.shape[0])
        z = rng.standard_normal(s.C.shape[0])
        P = s.A @ s.Sigma @ s.A.T + s.Q
        K = P @ s.C.T @ np.linalg.inv(s.C @ P @ s.C.T + s.R)
        y_ref = s.A @ y + K @ (z - s.C @ s.A @ y)
        out = kalman_step(y, s.Sigma, z, s.A, s.C, s.Q, s.R)
        np.testing.assert_allclose(out.state, y_ref, rtol=1e-9, atol=1e-10)
        assert rel_err(out.covariance, kalman_covariance(s.Sigma, s.A, s.C, s.Q, s.R)) <= REL
        assert out.input_estimate.shape == (0,) and out.input_covariance.shape == (0, 0)


def test_kalman_covariance_is_below_unknown_input_covariance(rng: np.random.Generator) -> None:
    """The baseline assumes d = 0 known, so its covariance is ⪯ ρ(Σ) of the UIF."""
    for s in random_systems(rng, 200):
        rho, _ = uif_covariance_covariance_form(s.Sigma, s.A, s.G, s.C, s.Q, s.R)
        gap = rho - kalman_covariance(s.Sigma, s.A, s.C, s.Q, s.R)
        assert np.linalg.eigvalsh(gap)[0] >= -1e-10 * np.linalg.norm(rho, 2)


@pytest.mark.parametrize(("n", "p"), [(4, 4), (5, 2), (3, 1)])
def test_batched_equals_looped(rng: np.random.Generator, n: int, p: int) -> None:
    shape = (3, 4)
    base = random_system(rng, n, 1, p)
    Sigma = np.array([random_spd(rng, n) for _ in range(12)]).reshape(*shape, n, n)
    C = base.C + 0.1 * rng.standard_normal((shape[-1], p, n))
    R = np.array([random_spd(rng, p) for _ in range(12)]).reshape(*shape, p, p)
    y = rng.standard_normal((*shape, n))
    z = rng.standard_normal((*shape, p))
    cov = kalman_covariance(Sigma, base.A, C, base.Q, R)
    step = kalman_step(y, Sigma, z, base.A, C, base.Q, R)
    assert step.input_estimate.shape == (*shape, 0)
    assert step.input_covariance.shape == (*shape, 0, 0)
    for i in range(shape[0]):
        for j in range(shape[1]):
            ref = kalman_covariance(Sigma[i, j], base.A, C[j], base.Q, R[i, j])
            np.testing.assert_allclose(cov[i, j], ref, rtol=1e-12, atol=1e-14)
            one = kalman_step(y[i, j], Sigma[i, j], z[i, j], base.A, C[j], base.Q, R[i, j])
            np.testing.assert_allclose(step.state[i, j], one.state, rtol=1e-12, atol=1e-13)
            np.testing.assert_allclose(step.covariance[i, j], one.covariance, rtol=1e-12)


@pytest.mark.parametrize(("n", "p"), [(4, 2), (4, 4), (6, 3), (2, 1)])
def test_successors_of_one_block_equal_the_map_of_repeated_parents(
    rng: np.random.Generator, n: int, p: int
) -> None:
    """With one ``C`` for all, the planners' successors (prediction once per parent) are bit
    for bit the Riccati map of every parent repeated once per control."""
    from infoacq.estimation.kalman import _kalman_covariance, riccati_successors

    base = random_system(rng, n, 1, p)
    for L, m in ((1, 1), (1, 9), (7, 9), (40, 5)):
        Sigma = np.array([random_spd(rng, n) for _ in range(L)])[:, None]
        R = np.array([random_spd(rng, p) for _ in range(L * m)])[:, None]
        got, logdet = riccati_successors(Sigma, m, base.A, base.C, base.Q, R)
        want = _kalman_covariance(np.repeat(Sigma, m, axis=0), base.A, base.C, base.Q, R)
        assert logdet is None
        assert got.shape == (L * m, 1, n, n)
        np.testing.assert_array_equal(got, want)


# --------------------------------------------------------------------------- Monte-Carlo


def kalman_errors(data: ManoeuvreData) -> tuple[np.ndarray, np.ndarray]:
    """State errors ``(runs, T, 4)`` and covariances ``(T, 4, 4)`` of the batched baseline."""
    A, _, Q = data.target.matrices()
    runs, T, _ = data.measurements.shape
    y = np.broadcast_to(data.y0_hat, (runs, 4))
    Sigma = data.Sigma0
    errors, covs = np.empty((runs, T, 4)), np.empty((T, 4, 4))
    for k in range(T):
        out = kalman_step(y, Sigma, data.measurements[:, k], A, data.C, Q, data.R)
        y, Sigma = out.state, out.covariance
        errors[:, k], covs[k] = data.states[:, k + 1] - y, Sigma
    return errors, covs


def test_mc_kalman_is_biased_by_manoeuvres(manoeuvre_data: ManoeuvreData) -> None:
    """Same data as the unknown-input filter's unbiasedness test (2,000 runs, fixed seed).

    Before the first manoeuvre (states y_1..y_4, where d = 0 so far) the baseline passes the
    same Bonferroni z-test as the UIF (|z| ≤ Φ⁻¹(1 − 1e-3/(2·16)) ≈ 4.0, sample standard
    errors) and its NEES is χ²-consistent; right after each manoeuvre (d_k ≠ 0 moves y_{k+1})
    its mean error is at least 50 standard errors from zero in some component.
    """
    data = manoeuvre_data
    errors, covs = kalman_errors(data)
    runs = errors.shape[0]
    se = errors.std(axis=0, ddof=1) / np.sqrt(runs)
    z = errors.mean(axis=0) / se  # (T, 4)
    first = data.manoeuvre_steps[0]
    quiet = z[:first]  # errors of y_1..y_first: no input has acted yet
    assert np.abs(quiet).max() <= stats.norm.isf(1e-3 / (2 * quiet.size))
    lo = stats.chi2.ppf(1e-3 / (2 * first), runs * 4) / runs
    hi = stats.chi2.isf(1e-3 / (2 * first), runs * 4) / runs
    for k in range(first):
        e = errors[:, k]
        nees = np.mean(np.sum(e * np.linalg.solve(covs[k], e.T).T, axis=-1))
        assert lo <= nees <= hi
    for k in data.manoeuvre_steps:
        assert np.abs(z[k]).max() >= 50.0  # row k is the error of y_{k+1}


# --------------------------------------------------------------------------- objects and maps


def test_filter_object_matches_kalman_step(rng: np.random.Generator) -> None:
    target = constant_velocity_target(tau=0.5, q=0.3)
    A, _, Q = target.matrices()
    flt = KalmanFilter(target)
    assert not flt.estimates_input
    T, C = 6, np.eye(4)[[0, 1]]
    Z = rng.standard_normal((T, 2))
    R_seq = np.array([random_spd(rng, 2) for _ in range(T)])
    y0, S0 = rng.standard_normal(4), random_spd(rng, 4)
    out = flt.run(y0, S0, Z, C, R_seq)
    assert out.input_estimates.shape == (T, 2) and np.all(out.input_estimates == 0)
    assert out.input_covariances.shape == (T, 2, 2) and np.all(np.isnan(out.input_covariances))
    y, S = y0, S0
    for t in range(T):
        ref = kalman_step(y, S, Z[t], A, C, Q, R_seq[t])
        one = flt.step(y, S, Z[t], C, R_seq[t], k=t)
        for got in ((one.state, one.covariance), (out.states[t], out.covariances[t])):
            np.testing.assert_allclose(got[0], ref.state, rtol=1e-12, atol=1e-13)
            np.testing.assert_allclose(got[1], ref.covariance, rtol=1e-12)
        assert one.input_estimate.shape == (2,) and np.all(np.isnan(one.input_covariance))
        y, S = ref.state, ref.covariance


def test_kalman_map_matches_function(rng: np.random.Generator) -> None:
    mats = [constant_velocity_target(tau=1.0, q=0.1 * (k + 1)).matrices() for k in range(3)]
    target = TimeVaryingTarget(*(np.array(m) for m in zip(*mats, strict=True)))
    cmap = KalmanMap(target)
    assert not cmap.estimates_input and cmap.n_d == 2
    Sigma = np.array([random_spd(rng, 4) for _ in range(5)])
    C, R = np.eye(4), 0.5 * np.eye(4)
    for k, (A, _, Q) in enumerate(mats):
        got, got_d = cmap(Sigma, C, R, k)
        np.testing.assert_allclose(got, kalman_covariance(Sigma, A, C, Q, R), rtol=1e-12)
        assert got_d.shape == (5, 2, 2) and np.all(np.isnan(got_d))
