"""Tests of the IMM filter, the belief API of every filter and trajectory sampling.

References: the Kalman filter (an IMM whose modes are identical, or whose chain keeps one
mode, is the Kalman filter), a textbook IMM written out mode by mode in this file, a
simulated manoeuvre, the closed-form prediction of a linear-Gaussian model and of a
Markov-switching one (for the sampled trajectories, by Monte Carlo), and random PSD
orderings for the monotonicity of the planning map.
"""

from __future__ import annotations

import numpy as np
import pytest

from infoacq import ModelError
from infoacq.estimation import (
    FILTERS,
    GaussianBelief,
    ImmFilter,
    ImmMap,
    KalmanFilter,
    MixtureBelief,
    UnknownInputFilter,
    filter_spec,
)
from infoacq.estimation.imm import stationary_distribution
from infoacq.models import constant_velocity_target
from tests.helpers import random_spd

TARGET = constant_velocity_target()
C_POS = np.hstack([np.eye(2), np.zeros((2, 2))])  # position-only measurement
R_POS = 0.5 * np.eye(2)


def measurements(rng: np.random.Generator, T: int, accel_from: int | None = None) -> np.ndarray:
    """Noisy positions of a simulated target (a constant 3 m/s² turn from ``accel_from``)."""
    A, G, Q = TARGET.matrices(0)
    y = np.array([0.0, 0.0, 1.0, 0.0])
    out = []
    for t in range(T):
        d = np.array([0.0, 3.0]) if accel_from is not None and t >= accel_from else np.zeros(2)
        y = A @ y + G @ d + np.linalg.cholesky(Q) @ rng.standard_normal(4)
        out.append(C_POS @ y + np.sqrt(0.5) * rng.standard_normal(2))
    return np.array(out)


def run_pair(flt: ImmFilter, ref: KalmanFilter, Z: np.ndarray) -> tuple[float, float]:
    T = len(Z)
    a = flt.run(np.zeros(4), np.eye(4), Z, C_POS, np.array([R_POS] * T))
    b = ref.run(np.zeros(4), np.eye(4), Z, C_POS, np.array([R_POS] * T))
    return (
        float(np.max(np.abs(a.states - b.states))),
        float(np.max(np.abs(a.covariances - b.covariances))),
    )


def test_identical_modes_are_the_kalman_filter(rng: np.random.Generator) -> None:
    """``s = 0``: both modes are the Kalman filter's, so the mixture is that filter."""
    errs = run_pair(
        ImmFilter(TARGET, manoeuvre_variance=0.0), KalmanFilter(TARGET), measurements(rng, 40)
    )
    assert max(errs) <= 1e-12


def test_a_chain_that_keeps_one_mode_is_that_modes_kalman_filter(rng: np.random.Generator) -> None:
    """``Π = [[1, 0], [1, 0]]``: after the first mixing only mode ``cv`` has mass."""
    flt = ImmFilter(TARGET, transition=((1.0, 0.0), (1.0, 0.0)), manoeuvre_variance=4.0)
    Z = measurements(rng, 40)
    assert max(run_pair(flt, KalmanFilter(TARGET), Z)) <= 1e-12
    _, beliefs = flt.run_beliefs(np.zeros(4), np.eye(4), Z, C_POS, np.array([R_POS] * len(Z)))
    assert all(b.mode_probabilities[1] == 0.0 for b in beliefs)


def textbook_imm(
    Pi: np.ndarray, Qs: list[np.ndarray], mu, xs, Ps, z, A, C, R
) -> tuple[np.ndarray, list[np.ndarray], list[np.ndarray], np.ndarray, np.ndarray]:
    """One IMM cycle written out with loops and explicit inverses (Blom & Bar-Shalom)."""
    M = len(mu)
    c = [sum(Pi[i, j] * mu[i] for i in range(M)) for j in range(M)]
    new_x, new_P, lik = [], [], []
    for j in range(M):
        w = [Pi[i, j] * mu[i] / c[j] for i in range(M)]
        x0 = sum(w[i] * xs[i] for i in range(M))
        P0 = sum(w[i] * (Ps[i] + np.outer(xs[i] - x0, xs[i] - x0)) for i in range(M))
        P = A @ P0 @ A.T + Qs[j]
        S = C @ P @ C.T + R
        K = P @ C.T @ np.linalg.inv(S)
        nu = z - C @ A @ x0
        new_x.append(A @ x0 + K @ nu)
        new_P.append((np.eye(len(x0)) - K @ C) @ P)
        lik.append(
            np.exp(-0.5 * nu @ np.linalg.inv(S) @ nu) / np.sqrt(np.linalg.det(2 * np.pi * S))
        )
    mu_new = np.array([c[j] * lik[j] for j in range(M)])
    mu_new /= mu_new.sum()
    x = sum(mu_new[j] * new_x[j] for j in range(M))
    P = sum(mu_new[j] * (new_P[j] + np.outer(new_x[j] - x, new_x[j] - x)) for j in range(M))
    return mu_new, new_x, new_P, x, P


def test_matches_a_textbook_imm(rng: np.random.Generator) -> None:
    flt = ImmFilter(TARGET, transition=((0.9, 0.1), (0.3, 0.7)), manoeuvre_variance=2.0)
    A, G, Q = TARGET.matrices(0)
    Qs = [Q, Q + 2.0 * G @ G.T]
    Pi = flt.transition_matrix
    belief = flt.initial_belief(np.zeros(4), np.eye(4))
    mu, xs, Ps = belief.mode_probabilities, list(belief.means), list(belief.covariances)
    for k, z in enumerate(measurements(rng, 30, accel_from=10)):
        mu, xs, Ps, x, P = textbook_imm(Pi, Qs, mu, xs, Ps, z, A, C_POS, R_POS)
        belief, step = flt.update_belief(belief, z, C_POS, R_POS, k)
        np.testing.assert_allclose(belief.mode_probabilities, mu, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(belief.means, np.array(xs), rtol=1e-9, atol=1e-10)
        np.testing.assert_allclose(belief.covariances, np.array(Ps), rtol=1e-9, atol=1e-10)
        np.testing.assert_allclose(step.state, x, rtol=1e-9, atol=1e-10)
        np.testing.assert_allclose(step.covariance, P, rtol=1e-9, atol=1e-10)
        np.testing.assert_array_equal(belief.state, step.state)
        assert np.all(np.isnan(step.input_estimate)) and np.all(np.isnan(step.input_covariance))


def test_mode_probability_moves_to_the_manoeuvre_mode_after_a_jump(
    rng: np.random.Generator,
) -> None:
    """A 3 m/s² turn from step 30: the manoeuvre mode's mean probability over steps 32..39
    exceeds that over steps 20..29 (before the turn) by a wide margin."""
    flt = ImmFilter(TARGET)
    Z = measurements(rng, 40, accel_from=30)
    _, beliefs = flt.run_beliefs(np.zeros(4), np.eye(4), Z, C_POS, np.array([R_POS] * len(Z)))
    p = np.array([b.mode_probabilities[1] for b in beliefs])
    assert p[32:].mean() > 0.9
    assert p[20:30].mean() < 0.5


def test_step_validates_and_equals_update_from_a_fresh_belief() -> None:
    flt = ImmFilter(TARGET)
    z = np.array([0.3, -0.2])
    a = flt.step(np.zeros(4), np.eye(4), z, C_POS, R_POS, 0)
    b = flt.update_belief(flt.initial_belief(np.zeros(4), np.eye(4)), z, C_POS, R_POS, 0)[1]
    np.testing.assert_array_equal(a.state, b.state)
    with pytest.raises(ModelError, match="Sigma"):
        flt.step(np.zeros(4), -np.eye(4), z, C_POS, R_POS, 0)


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        ({"transition": ((0.9, 0.2), (0.1, 0.9))}, "transition row 0 sums to 1.1"),
        ({"transition": ((1.0,),)}, "transition must be a 2 x 2 matrix"),
        ({"transition": ((1.5, -0.5), (0.1, 0.9))}, "entries >= 0"),
        ({"manoeuvre_variance": -1.0}, "manoeuvre_variance must be finite and >= 0"),
    ],
)
def test_bad_parameters_are_refused(kwargs: dict, pattern: str) -> None:
    with pytest.raises(ModelError, match=pattern):
        ImmFilter(TARGET, **kwargs)
    with pytest.raises(ModelError, match=pattern):
        filter_spec("imm").make_map(TARGET, **kwargs)


def test_registry_entry_and_parameters() -> None:
    spec = FILTERS["imm"]
    assert spec.parameters == {
        "transition": ((0.95, 0.05), (0.10, 0.90)),
        "manoeuvre_variance": 1.0,
    }
    assert not spec.estimates_input and spec.certifiable and not spec.needs_observable_input
    flt = spec.make_filter(TARGET, manoeuvre_variance=2.0)
    assert flt.covariance_map() == ImmMap(TARGET, manoeuvre_variance=2.0)
    assert filter_spec("kalman").parameters == {}
    with pytest.raises(ModelError, match="filter 'kalman' takes no parameter 'transition'"):
        filter_spec("kalman").make_filter(TARGET, transition=((1.0, 0.0), (0.0, 1.0)))


def test_stationary_distribution() -> None:
    Pi = np.array([[0.95, 0.05], [0.10, 0.90]])
    pi = stationary_distribution(Pi)
    np.testing.assert_allclose(pi, [2 / 3, 1 / 3], rtol=1e-12)
    np.testing.assert_allclose(pi @ Pi, pi, rtol=1e-12)


# ---- the planning map ------------------------------------------------------------------------


def test_map_is_the_riccati_map_of_the_mean_noise(rng: np.random.Generator) -> None:
    cmap = ImmMap(TARGET, manoeuvre_variance=3.0)
    A, G, Q = TARGET.matrices(0)
    Qbar = Q + (1 / 3) * 3.0 * G @ G.T
    for _ in range(20):
        S = random_spd(rng, 4)
        P = A @ S @ A.T + Qbar
        ref = np.linalg.inv(np.linalg.inv(P) + C_POS.T @ np.linalg.inv(R_POS) @ C_POS)
        got, dmap = cmap.checked(S, C_POS, R_POS, 0)
        np.testing.assert_allclose(got, ref, rtol=1e-9)
        assert np.all(np.isnan(dmap))


def _loewner_leq(X: np.ndarray, Y: np.ndarray, tol: float = 1e-9) -> bool:
    return bool(np.linalg.eigvalsh(Y - X).min() >= -tol * max(1.0, np.abs(Y).max()))


def test_map_is_monotone_concave_and_decreasing_in_information(rng: np.random.Generator) -> None:
    """Random orderings ``Σ₁ ⪯ Σ₂``, ``H₁ ⪯ H₂`` (``R₁ ⪰ R₂``) and convex combinations."""
    cmap = ImmMap(TARGET, transition=((0.8, 0.2), (0.3, 0.7)), manoeuvre_variance=2.0)
    C = np.eye(4)[:3]
    for _ in range(300):
        S1 = random_spd(rng, 4, 0.01, 5.0)
        S2 = S1 + random_spd(rng, 4, 0.0, 2.0) * rng.uniform()
        R2 = random_spd(rng, 3, 0.05, 3.0)
        R1 = R2 + random_spd(rng, 3, 0.0, 2.0)
        assert _loewner_leq(cmap(S1, C, R2)[0], cmap(S2, C, R2)[0])  # monotone in Σ
        assert _loewner_leq(cmap(S1, C, R2)[0], cmap(S1, C, R1)[0])  # more information: less
        t = rng.uniform()
        mid = cmap(t * S1 + (1 - t) * S2, C, R2)[0]
        chord = t * cmap(S1, C, R2)[0] + (1 - t) * cmap(S2, C, R2)[0]
        assert _loewner_leq(chord, mid)  # concave in Σ


@pytest.mark.slow
def test_planning_accepts_the_imm_and_certifies() -> None:
    from infoacq.models import RangeSensor, SpeedHeadingRobot
    from infoacq.planning import PlanningProblem, TrackedTarget, plan

    problem = PlanningProblem(
        robot=SpeedHeadingRobot(),
        x0=np.array([-5.0, 5.0, 0.0, 0.0]),
        sensor=RangeSensor(),
        targets=[TrackedTarget(TARGET, np.array([0.0, 0.0, 1.0, 0.0]), np.eye(4))],
        horizon=3,
        filter="imm",
    )
    p = plan(problem, "rvi", epsilon=0.0, delta=0.0)
    assert abs(p.cost - plan(problem, "exhaustive").cost) < 1e-9
    assert p.lower_bound <= p.cost + 1e-12


# ---- the belief API of every filter --------------------------------------------------------


@pytest.mark.parametrize("cls", [UnknownInputFilter, KalmanFilter])
def test_update_belief_is_update_bitwise(cls: type, rng: np.random.Generator) -> None:
    C, R = np.eye(4), 0.3 * np.eye(4)
    flt = cls(TARGET)
    belief = flt.initial_belief(np.zeros(4), np.eye(4))
    assert isinstance(belief, GaussianBelief)
    y, S = np.zeros(4), np.eye(4)
    for k in range(10):
        z = rng.normal(size=4)
        ref = flt.update(y, S, z, C, R, k)
        belief, step = flt.update_belief(belief, z, C, R, k)
        for a, b in zip(step, ref, strict=True):
            np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(belief.state, ref.state)
        np.testing.assert_array_equal(belief.covariance, ref.covariance)
        y, S = ref.state, ref.covariance


def test_initial_belief_is_validated() -> None:
    with pytest.raises(ModelError, match="y0 must have shape"):
        KalmanFilter(TARGET).initial_belief(np.zeros(3), np.eye(4))
    with pytest.raises(ModelError, match="Sigma0"):
        ImmFilter(TARGET).initial_belief(np.zeros(4), np.zeros((4, 4)))


# ---- sampled trajectories ------------------------------------------------------------------

#: Monte-Carlo size and tolerance: each checked mean entry is within 5 standard errors
#: (two-sided normal tail 6e-7 per entry); each covariance entry within 6 of its standard
#: error (the mixture's heavier tails are covered by the wider band). With a fixed seed
#: the test is deterministic.
DRAWS = 20_000


def _check_moments(paths: np.ndarray, means: np.ndarray, covs: np.ndarray) -> None:
    K = paths.shape[0]
    for t in range(paths.shape[1]):
        sd = np.sqrt(np.diag(covs[t]))
        np.testing.assert_array_less(
            np.abs(paths[:, t].mean(axis=0) - means[t]), 5 * sd / np.sqrt(K)
        )
        emp = np.cov(paths[:, t].T)
        se = np.sqrt((np.outer(np.diag(covs[t]), np.diag(covs[t])) + covs[t] ** 2) / K)
        np.testing.assert_array_less(np.abs(emp - covs[t]), 6 * se)


def _gaussian_prediction(y0, S0, Qs, N):
    A = TARGET.matrices(0)[0]
    means, covs = [y0], [S0]
    for t in range(N):
        means.append(A @ means[-1])
        covs.append(A @ covs[-1] @ A.T + Qs[t])
    return np.array(means), np.array(covs)


@pytest.mark.parametrize("cls", [UnknownInputFilter, KalmanFilter])
def test_gaussian_samples_follow_the_prediction(cls: type, rng: np.random.Generator) -> None:
    flt = cls(TARGET)
    y0, S0 = np.array([1.0, -2.0, 0.5, 0.3]), random_spd(rng, 4)
    N = 6
    paths = flt.sample_trajectories(flt.initial_belief(y0, S0), 3, N, DRAWS, rng)
    assert paths.shape == (DRAWS, N + 1, 4)
    Q = TARGET.matrices(0)[2]
    _check_moments(paths, *_gaussian_prediction(y0, S0, [Q] * N, N))


def test_imm_samples_follow_the_switching_prediction(rng: np.random.Generator) -> None:
    """Mean ``A^t Σ_j μ_j ŷ_j``; covariance ``A Σ_t Aᵀ + Σ_j p_{t+1}(j) Q_j`` with the
    mode marginal ``p_t = μ Πᵗ`` (the noise is uncorrelated with the past state)."""
    flt = ImmFilter(TARGET, transition=((0.7, 0.3), (0.4, 0.6)), manoeuvre_variance=4.0)
    mu = np.array([0.8, 0.2])
    means = np.array([[0.0, 0.0, 1.0, 0.0], [2.0, 1.0, -1.0, 0.5]])
    covs = np.array([random_spd(rng, 4), random_spd(rng, 4)])
    belief = MixtureBelief(mu, means, covs, *_moments(mu, means, covs))
    N = 5
    paths = flt.sample_trajectories(belief, 0, N, DRAWS, rng)
    Pi, Qs, p = flt.transition_matrix, flt.mode_noise(0), mu
    noise = []
    for _ in range(N):
        p = p @ Pi
        noise.append(np.einsum("j,jnm->nm", p, Qs))
    _check_moments(paths, *_gaussian_prediction(belief.state, belief.covariance, noise, N))


def _moments(mu: np.ndarray, means: np.ndarray, covs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    m = sum(w * x for w, x in zip(mu, means, strict=True))
    S = sum(w * (P + np.outer(x - m, x - m)) for w, x, P in zip(mu, means, covs, strict=True))
    return m, S


def test_sampling_is_reproducible_and_validated() -> None:
    flt = ImmFilter(TARGET)
    b = flt.initial_belief(np.zeros(4), np.eye(4))
    a = flt.sample_trajectories(b, 0, 4, 8, np.random.default_rng(5))
    np.testing.assert_array_equal(a, flt.sample_trajectories(b, 0, 4, 8, np.random.default_rng(5)))
    # The remembered noise factors are those of a fresh filter, and equal to the filter's
    # own (validated) parameters: the cache is not a parameter.
    fresh = ImmFilter(TARGET)
    np.testing.assert_array_equal(
        a, fresh.sample_trajectories(b, 0, 4, 8, np.random.default_rng(5))
    )
    assert flt == fresh and set(flt.parameters()) == {"transition", "manoeuvre_variance"}
    with pytest.raises(ModelError, match="K must be an integer >= 1"):
        flt.sample_trajectories(b, 0, 4, 0, np.random.default_rng(5))
    with pytest.raises(ModelError, match="N must be an integer >= 0"):
        KalmanFilter(TARGET).sample_trajectories(b, 0, -1, 3, np.random.default_rng(5))
