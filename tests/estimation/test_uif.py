"""Tests of the unknown-input filter (Gillijns & De Moor 2007) and its covariance maps.

References used (all independent of the code under test):

* the minimum-variance covariance of GDM's second (state) update, computed from the
  input-decoupled covariance ``P*``, its cross-covariance ``S*`` with the measurement noise and
  the optimal gain ``K_opt = (P* Cᵀ + S*) pinv(R̃*)``;
* ``ρᵈ = (Fᵀ R̃⁻¹ F)⁻¹`` with explicit inverses;
* the other form of ``ρ`` (covariance form vs information form);
* Lemmas 1 and 3 (monotonicity and concavity), checked on random PSD inputs;
* Monte-Carlo unbiasedness and consistency under large deterministic manoeuvres.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import find, given
from hypothesis import strategies as st
from scipy import stats

from infoacq.estimation import (
    FilterRun,
    UnknownInputFilter,
    UnknownInputMap,
    uif_covariance,
    uif_covariance_covariance_form,
    uif_covariance_information_form,
    uif_gains,
    uif_step,
)
from infoacq.models import TimeVaryingTarget, constant_velocity_target
from tests.helpers import (
    MC_RUNS,
    PROPERTY_SETTINGS,
    ManoeuvreData,
    System,
    psd_matrices,
    random_spd,
    random_system,
    random_systems,
    sym,
    systems,
)

FORMS = {
    "covariance": uif_covariance_covariance_form,
    "information": uif_covariance_information_form,
}

#: Relative tolerance of comparisons with the independent references.
REL = 1e-9
#: Relative tolerance of the Loewner-order checks (Lemmas 1 and 3): a violation counts when
#: the smallest eigenvalue of the difference is below ``-LEMMA_TOL`` times the spectral norm
#: of the compared matrices. Round-off on these well-conditioned inputs is below ~1e-13.
LEMMA_TOL = 1e-10


def rel_err(X: np.ndarray, ref: np.ndarray) -> float:
    return float(np.linalg.norm(X - ref) / np.linalg.norm(ref))


# --------------------------------------------------------------------------- references


def gdm_reference(s: System) -> tuple[np.ndarray, np.ndarray]:
    """Minimum-variance ``(Σ_opt, Σᵈ)`` of one GDM step, written out with explicit inverses.

    Input step: ``M = (Fᵀ R̃⁻¹ F)⁻¹ Fᵀ R̃⁻¹``; the state after it has error covariance
    ``P* = (I − G M C) P (I − G M C)ᵀ + G M R Mᵀ Gᵀ`` and cross-covariance ``S* = −G M R``
    with the measurement noise. The second update's innovation covariance
    ``R̃* = C P* Cᵀ + R + C S* + S*ᵀ Cᵀ`` equals ``(I − F M) R̃ (I − F M)ᵀ`` with the
    projector ``I − F M`` of rank ``p − n_d``, so its pseudo-inverse keeps exactly the
    ``p − n_d`` largest eigenvalues (checked below: the others are round-off).
    """
    A, G, C, Q, R, Sigma = s
    n, p, n_d = A.shape[0], C.shape[0], G.shape[1]
    P = A @ Sigma @ A.T + Q
    Rt = C @ P @ C.T + R
    Rt_inv = np.linalg.inv(Rt)
    F = C @ G
    Sigma_d = np.linalg.inv(F.T @ Rt_inv @ F)
    M = Sigma_d @ F.T @ Rt_inv
    T = np.eye(n) - G @ M @ C
    P_star = T @ P @ T.T + G @ M @ R @ M.T @ G.T
    S_star = -G @ M @ R
    Rt_star = sym(C @ P_star @ C.T + R + C @ S_star + S_star.T @ C.T)
    w, V = np.linalg.eigh(Rt_star)
    assert np.all(np.abs(w[:n_d]) <= 1e-9 * np.linalg.norm(Rt, 2)), "R̃* has rank p − n_d"
    V_r = V[:, n_d:]
    pinv = (V_r / w[n_d:]) @ V_r.T if p > n_d else np.zeros((p, p))
    K_opt = (P_star @ C.T + S_star) @ pinv
    Sigma_opt = P_star - K_opt @ (P_star @ C.T + S_star).T
    return sym(Sigma_opt), sym(Sigma_d)


def second_update_covariance(s: System, K: np.ndarray) -> np.ndarray:
    """Error covariance of ``ŷ⁺ = ŷ* + K (z − C ŷ*)`` for an arbitrary gain ``K``."""
    A, G, C, Q, R, Sigma = s
    n = A.shape[0]
    P = A @ Sigma @ A.T + Q
    Rt = C @ P @ C.T + R
    F = C @ G
    M = np.linalg.inv(F.T @ np.linalg.solve(Rt, F)) @ F.T @ np.linalg.inv(Rt)
    T = np.eye(n) - G @ M @ C
    P_star = T @ P @ T.T + G @ M @ R @ M.T @ G.T
    S_star = -G @ M @ R
    I_KC = np.eye(n) - K @ C
    return sym(I_KC @ P_star @ I_KC.T + K @ R @ K.T - I_KC @ S_star @ K.T - K @ S_star.T @ I_KC.T)


def test_reference_is_minimum_variance(rng: np.random.Generator) -> None:
    """The reference itself: perturbing ``K_opt`` never lowers the covariance."""
    for s in random_systems(rng, 30):
        Sigma_opt, _ = gdm_reference(s)
        n, p = s.A.shape[0], s.C.shape[0]
        for _ in range(3):  # Σ(K) = Σ_opt + (K − K_opt) R̃* (K − K_opt)ᵀ ⪰ Σ_opt for any K
            K = rng.standard_normal((n, p))
            gap = second_update_covariance(s, K) - Sigma_opt
            assert np.linalg.eigvalsh(gap)[0] >= -1e-9 * np.linalg.norm(Sigma_opt, 2)


@pytest.mark.parametrize("form", sorted(FORMS))
def test_rho_equals_gdm_minimum_variance(rng: np.random.Generator, form: str) -> None:
    """ρ (eq. ``neat_update``) with ``K* = P Cᵀ R̃⁻¹`` equals GDM's minimum-variance covariance.

    300 random systems of dimensions n ∈ [2, 6], n_d ∈ [1, n], p ∈ [n_d, n + 2] (so ``C``
    has fewer rows than states in many of them, down to p = n_d).
    """
    systems_ = random_systems(rng, 300)
    dims = {(s.A.shape[0], s.C.shape[0]) for s in systems_}
    assert any(p < n for n, p in dims) and any(p > n for n, p in dims)
    for s in systems_:
        Sigma_opt, Sigma_d = gdm_reference(s)
        rho, rho_d = FORMS[form](s.Sigma, s.A, s.G, s.C, s.Q, s.R)
        assert rel_err(rho, Sigma_opt) <= REL
        assert rel_err(rho_d, Sigma_d) <= REL


def test_rho_with_paper_gain_equals_second_update_covariance(rng: np.random.Generator) -> None:
    """The paper's Ã, F̃, W̃ expression is the true error covariance for the gain K*."""
    for s in random_systems(rng, 50):
        _, K, _ = uif_gains(s.Sigma, s.A, s.G, s.C, s.Q, s.R)
        rho, _ = uif_covariance_covariance_form(s.Sigma, s.A, s.G, s.C, s.Q, s.R)
        assert rel_err(rho, second_update_covariance(s, K)) <= REL


def test_covariance_and_information_forms_agree(rng: np.random.Generator) -> None:
    for s in random_systems(rng, 300):
        r_c, d_c = uif_covariance_covariance_form(s.Sigma, s.A, s.G, s.C, s.Q, s.R)
        r_i, d_i = uif_covariance_information_form(s.Sigma, s.A, s.G, s.C, s.Q, s.R)
        assert rel_err(r_i, r_c) <= REL
        assert rel_err(d_i, d_c) <= REL


def test_rho_d_is_inverse_input_information(rng: np.random.Generator) -> None:
    """ρᵈ(Σ) = (Fᵀ R̃⁻¹ F)⁻¹ with F = C G, R̃ = C (A Σ Aᵀ + Q) Cᵀ + R (explicit inverses)."""
    for s in random_systems(rng, 200):
        Rt = s.C @ (s.A @ s.Sigma @ s.A.T + s.Q) @ s.C.T + s.R
        F = s.C @ s.G
        ref = np.linalg.inv(F.T @ np.linalg.inv(Rt) @ F)
        for form in FORMS.values():
            assert rel_err(form(s.Sigma, s.A, s.G, s.C, s.Q, s.R)[1], ref) <= REL
        assert rel_err(uif_gains(s.Sigma, s.A, s.G, s.C, s.Q, s.R)[2], ref) <= REL


def test_gains_satisfy_unbiasedness_constraint(rng: np.random.Generator) -> None:
    """M* C G = I (eq. ``gain_constraint``) and K* = P Cᵀ R̃⁻¹ (eq. ``state_gain``)."""
    for s in random_systems(rng, 100):
        M, K, _ = uif_gains(s.Sigma, s.A, s.G, s.C, s.Q, s.R)
        n_d = s.G.shape[1]
        np.testing.assert_allclose(M @ s.C @ s.G, np.eye(n_d), atol=1e-10)
        P = s.A @ s.Sigma @ s.A.T + s.Q
        K_ref = P @ s.C.T @ np.linalg.inv(s.C @ P @ s.C.T + s.R)
        assert rel_err(K, K_ref) <= REL


def test_public_entry_point_matches_reference(rng: np.random.Generator) -> None:
    """``uif_covariance`` (default backend, both forms) equals the GDM reference."""
    target = constant_velocity_target(tau=1.0, q=0.1)
    A, G, Q = target.matrices()
    cases = [System(A, G, np.eye(4), Q, 0.5 * np.eye(4), random_spd(rng, 4))]
    cases += [random_system(rng, 4, 2, 3) for _ in range(5)]
    cases += [random_system(rng, 3, 1, 2) for _ in range(5)]
    for s in cases:
        Sigma_opt, Sigma_d = gdm_reference(s)
        for form in ("information", "covariance"):
            rho, rho_d = uif_covariance(s.Sigma, s.A, s.G, s.C, s.Q, s.R, form=form)
            assert rel_err(rho, Sigma_opt) <= REL
            assert rel_err(rho_d, Sigma_d) <= REL


def test_state_gain_matters_when_p_exceeds_n_d(rng: np.random.Generator) -> None:
    """Paper's target with C = I₄ (p = 4 > n_d = 2): the second update K* reduces Σ.

    The covariance with K = 0 is that of the input-decoupled estimate ŷ* alone,
    ``P* = (I − GMC) P (I − GMC)ᵀ + G M R Mᵀ Gᵀ``. With position-only measurements
    (p = n_d = 2) the innovation after the input step is identically zero, so there K has no
    effect: that contrast shows the comparison can tell the two cases apart.
    """
    target = constant_velocity_target(tau=1.0, q=0.1)
    A, G, Q = target.matrices()

    def with_and_without_gain(C: np.ndarray, Sigma: np.ndarray) -> tuple[np.ndarray, ...]:
        R = 0.5 * np.eye(C.shape[0])
        M, K, _ = uif_gains(Sigma, A, G, C, Q, R)
        P = A @ Sigma @ A.T + Q
        T = np.eye(4) - G @ M @ C
        P_star = T @ P @ T.T + G @ M @ R @ M.T @ G.T
        rho, _ = uif_covariance_covariance_form(Sigma, A, G, C, Q, R)
        return rho, sym(P_star), K

    for Sigma in (np.eye(4), random_spd(rng, 4), 10.0 * random_spd(rng, 4)):
        rho, P_star, K = with_and_without_gain(np.eye(4), Sigma)
        gap = P_star - rho
        assert np.linalg.norm(K) > 0.1
        assert np.linalg.eigvalsh(gap)[0] >= -1e-12 * np.trace(P_star)  # K* only helps
        assert np.trace(gap) >= 0.2 * np.trace(P_star)  # ... and by a lot
        assert abs(np.linalg.slogdet(P_star)[1] - np.linalg.slogdet(rho)[1]) > 1.0

        rho2, P_star2, K2 = with_and_without_gain(np.hstack([np.eye(2), np.zeros((2, 2))]), Sigma)
        assert np.linalg.norm(K2) > 0.1  # a non-zero gain ...
        assert rel_err(rho2, P_star2) <= REL  # ... without effect when p = n_d


def test_noise_free_step_recovers_arbitrary_input_exactly(rng: np.random.Generator) -> None:
    """With w = v = 0 and ŷ = y, one step returns d̂ = d and ŷ⁺ = A y + G d for any d."""
    for s in random_systems(rng, 50):
        n, n_d = s.G.shape
        y = rng.standard_normal(n)
        d = 1e3 * rng.standard_normal(n_d)
        y_next = s.A @ y + s.G @ d
        out = uif_step(y, s.Sigma, s.C @ y_next, s.A, s.G, s.C, s.Q, s.R)
        np.testing.assert_allclose(out.input_estimate, d, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(out.state, y_next, rtol=1e-9, atol=1e-9 * np.abs(d).max())


def test_step_matches_paper_equations(rng: np.random.Generator) -> None:
    """``uif_step`` against eqs. ``pre_without``–``unbias_x_est`` written out directly."""
    for s in random_systems(rng, 50):
        A, G, C, Q, R, Sigma = s
        y_hat = rng.standard_normal(A.shape[0])
        z = rng.standard_normal(C.shape[0])
        P = A @ Sigma @ A.T + Q
        Rt_inv = np.linalg.inv(C @ P @ C.T + R)
        F = C @ G
        M = np.linalg.inv(F.T @ Rt_inv @ F) @ F.T @ Rt_inv
        K = P @ C.T @ Rt_inv
        y_pred = A @ y_hat
        d_hat = M @ (z - C @ y_pred)
        y_star = y_pred + G @ d_hat
        y_new = y_star + K @ (z - C @ y_star)
        out = uif_step(y_hat, Sigma, z, A, G, C, Q, R)
        np.testing.assert_allclose(out.input_estimate, d_hat, rtol=1e-9, atol=1e-10)
        np.testing.assert_allclose(out.state, y_new, rtol=1e-9, atol=1e-10)
        Sigma_opt, Sigma_d = gdm_reference(s)
        assert rel_err(out.covariance, Sigma_opt) <= REL
        assert rel_err(out.input_covariance, Sigma_d) <= REL


# --------------------------------------------------------------------------- Lemmas 1 and 3

CovMap = Callable[[np.ndarray], np.ndarray]


def loewner_gap(lower: np.ndarray, upper: np.ndarray) -> float:
    """``λ_min(upper − lower)`` relative to the larger spectral norm (≥ 0 iff lower ⪯ upper)."""
    scale = max(np.linalg.norm(lower, 2), np.linalg.norm(upper, 2), 1e-300)
    return float(np.linalg.eigvalsh(sym(upper - lower))[0] / scale)


def monotonicity_gap(f: CovMap, S1: np.ndarray, S2: np.ndarray) -> float:
    """For ``S1 ⪯ S2``: the relative gap of ``f(S1) ⪯ f(S2)`` (negative: violated)."""
    return loewner_gap(f(S1), f(S2))


def concavity_gap(f: CovMap, S1: np.ndarray, S2: np.ndarray, alpha: float) -> float:
    """The relative gap of ``f(αS1 + (1−α)S2) ⪰ αf(S1) + (1−α)f(S2)`` (negative: violated)."""
    return loewner_gap(alpha * f(S1) + (1 - alpha) * f(S2), f(alpha * S1 + (1 - alpha) * S2))


def uif_maps(s: System, form: str) -> tuple[CovMap, CovMap]:
    fn = FORMS[form]

    def rho(S: np.ndarray) -> np.ndarray:
        return fn(S, s.A, s.G, s.C, s.Q, s.R)[0]

    def rho_d(S: np.ndarray) -> np.ndarray:
        return fn(S, s.A, s.G, s.C, s.Q, s.R)[1]

    return rho, rho_d


@pytest.mark.slow
@PROPERTY_SETTINGS
@given(s=systems(), form=st.sampled_from(sorted(FORMS)), data=st.data())
def test_lemmas_monotone(s: System, form: str, data: st.DataObject) -> None:
    """Lemma 1.1 / Lemma 3: Σ₁ ⪯ Σ₂ ⇒ ρ(Σ₁) ⪯ ρ(Σ₂) and ρᵈ(Σ₁) ⪯ ρᵈ(Σ₂) (300 cases)."""
    n = s.A.shape[0]
    S1 = data.draw(psd_matrices(n), label="Sigma1")
    S2 = S1 + data.draw(psd_matrices(n), label="Sigma2 - Sigma1")
    rho, rho_d = uif_maps(s, form)
    assert monotonicity_gap(rho, S1, S2) >= -LEMMA_TOL
    assert monotonicity_gap(rho_d, S1, S2) >= -LEMMA_TOL


@PROPERTY_SETTINGS
@given(
    s=systems(),
    form=st.sampled_from(sorted(FORMS)),
    alpha=st.floats(0.0, 1.0),
    data=st.data(),
)
@pytest.mark.slow
def test_lemmas_concave(s: System, form: str, alpha: float, data: st.DataObject) -> None:
    """Lemma 1.2 / Lemma 3: ρ(αΣ₁+(1−α)Σ₂) ⪰ αρ(Σ₁)+(1−α)ρ(Σ₂), same for ρᵈ (300 cases)."""
    n = s.A.shape[0]
    S1 = data.draw(psd_matrices(n), label="Sigma1")
    S2 = data.draw(psd_matrices(n), label="Sigma2")
    rho, rho_d = uif_maps(s, form)
    assert concavity_gap(rho, S1, S2, alpha) >= -LEMMA_TOL
    assert concavity_gap(rho_d, S1, S2, alpha) >= -LEMMA_TOL


def _square(S: np.ndarray) -> np.ndarray:
    return S @ S


def test_lemma_checker_catches_a_non_concave_non_monotone_map() -> None:
    """The same checkers and strategies find violations for Σ ↦ Σ² (convex, not monotone)."""
    pairs = st.tuples(psd_matrices(3), psd_matrices(3))
    S1, D = find(pairs, lambda t: monotonicity_gap(_square, t[0], t[0] + t[1]) < -LEMMA_TOL)
    assert monotonicity_gap(_square, S1, S1 + D) < -LEMMA_TOL
    S1, S2, a = find(
        st.tuples(psd_matrices(3), psd_matrices(3), st.floats(0.0, 1.0)),
        lambda t: concavity_gap(_square, *t) < -LEMMA_TOL,
    )
    assert concavity_gap(_square, S1, S2, a) < -LEMMA_TOL
    # Σ ↦ Σ^{1/2} is operator monotone and operator concave: the checkers accept it.
    rng = np.random.default_rng(0)

    def sqrtm(S: np.ndarray) -> np.ndarray:
        w, V = np.linalg.eigh(S)
        return (V * np.sqrt(np.clip(w, 0, None))) @ V.T

    for _ in range(100):
        S1, S2 = random_spd(rng, 3, 0.01, 5.0), random_spd(rng, 3, 0.01, 5.0)
        assert monotonicity_gap(sqrtm, S1, S1 + S2) >= -LEMMA_TOL
        assert concavity_gap(sqrtm, S1, S2, float(rng.uniform())) >= -LEMMA_TOL


# --------------------------------------------------------------------------- Monte-Carlo


def run_uif_batched(data: ManoeuvreData) -> FilterRun:
    """The filter over all runs at once (``uif_step`` batched over the runs axis)."""
    A, G, Q = data.target.matrices()
    runs, T, _ = data.measurements.shape
    y_hat = np.broadcast_to(data.y0_hat, (runs, 4))
    Sigma = data.Sigma0
    states = np.empty((runs, T, 4))
    inputs = np.empty((runs, T, 2))
    covs, input_covs = np.empty((T, 4, 4)), np.empty((T, 2, 2))
    for k in range(T):
        out = uif_step(y_hat, Sigma, data.measurements[:, k], A, G, data.C, Q, data.R)
        y_hat, Sigma = out.state, out.covariance
        states[:, k], inputs[:, k] = out.state, out.input_estimate
        covs[k], input_covs[k] = out.covariance, out.input_covariance
    return FilterRun(states, covs, inputs, input_covs)


@pytest.fixture(scope="module")
def uif_mc(manoeuvre_data: ManoeuvreData) -> FilterRun:
    return run_uif_batched(manoeuvre_data)


#: Family-wise false-alarm probability of each Monte-Carlo test.
MC_ALPHA = 1e-3


def test_mc_errors_are_zero_mean_under_manoeuvres(
    manoeuvre_data: ManoeuvreData, uif_mc: FilterRun
) -> None:
    """Mean state and input errors over 2,000 runs are indistinguishable from zero.

    Per (step, component) z-test of the mean error with the filter's own standard error
    ``sqrt(Σ_ii / runs)``; Bonferroni over all 30·(4 + 2) = 180 tests at family-wise level
    1e-3, i.e. ``|z| <= Φ⁻¹(1 − 1e-3 / 360) ≈ 4.54``.
    """
    data = manoeuvre_data
    T = data.measurements.shape[1]
    state_err = data.states[:, 1:] - uif_mc.states  # (runs, T, 4)
    input_err = data.inputs - uif_mc.input_estimates  # (runs, T, 2): d_k − d̂_k
    z_state = state_err.mean(0) / np.sqrt(np.diagonal(uif_mc.covariances, 0, 1, 2) / MC_RUNS)
    z_input = input_err.mean(0) / np.sqrt(np.diagonal(uif_mc.input_covariances, 0, 1, 2) / MC_RUNS)
    n_tests = z_state.size + z_input.size
    assert n_tests == T * 6
    z_crit = stats.norm.isf(MC_ALPHA / (2 * n_tests))
    assert np.abs(z_state).max() <= z_crit
    assert np.abs(z_input).max() <= z_crit
    # The manoeuvres are large compared with the errors: several m/s² against ~1 m/s².
    assert np.abs(data.inputs).max() >= 5 * np.sqrt(uif_mc.input_covariances[-1].max())


def test_mc_nees_is_chi_square_consistent(manoeuvre_data: ManoeuvreData, uif_mc: FilterRun) -> None:
    """NEES = mean over runs of eᵀΣ⁻¹e at each step lies in its χ² interval (state and input).

    ``runs · NEES ~ χ²(runs · dim)``; two-sided interval with family-wise level 99.9% over the
    30 steps of each (Bonferroni: each step at 1 − 1e-3/30).
    """
    data = manoeuvre_data
    runs, T, _ = data.measurements.shape
    state_err = data.states[:, 1:] - uif_mc.states
    input_err = data.inputs - uif_mc.input_estimates
    level = MC_ALPHA / T
    for err, covs in ((state_err, uif_mc.covariances), (input_err, uif_mc.input_covariances)):
        dim = err.shape[-1]
        lo = stats.chi2.ppf(level / 2, runs * dim) / runs
        hi = stats.chi2.isf(level / 2, runs * dim) / runs
        for k in range(T):
            e = err[:, k]
            nees = float(np.mean(np.sum(e * np.linalg.solve(covs[k], e.T).T, axis=-1)))
            assert lo <= nees <= hi, (k, dim, nees, lo, hi)


def test_mc_batched_filter_equals_filter_object(
    manoeuvre_data: ManoeuvreData, uif_mc: FilterRun
) -> None:
    """``UnknownInputFilter.run`` on single runs equals the batched ``uif_step`` loop."""
    data = manoeuvre_data
    flt = UnknownInputFilter(data.target)
    T = data.measurements.shape[1]
    R_seq = np.broadcast_to(data.R, (T, 4, 4))
    for r in (0, 17, MC_RUNS - 1):
        out = flt.run(data.y0_hat, data.Sigma0, data.measurements[r], data.C, R_seq)
        np.testing.assert_allclose(out.states, uif_mc.states[r], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(out.input_estimates, uif_mc.input_estimates[r], atol=1e-11)
        np.testing.assert_allclose(out.covariances, uif_mc.covariances, rtol=1e-12)
        np.testing.assert_allclose(out.input_covariances, uif_mc.input_covariances, rtol=1e-12)


# --------------------------------------------------------------------------- batched == looped


def batch_of_systems(
    rng: np.random.Generator, n: int, n_d: int, p: int, shape: tuple[int, ...]
) -> tuple[np.ndarray, ...]:
    """Batched ``(Sigma, A, G, C, Q, R)``: ``A``, ``G``, ``Q`` shared, the rest batched."""
    base = random_system(rng, n, n_d, p)
    size = int(np.prod(shape))
    Sigma = np.array([random_spd(rng, n, 0.1, 3.0) for _ in range(size)]).reshape(*shape, n, n)
    C = base.C + 0.1 * rng.standard_normal((shape[-1], p, n))  # broadcast over axis 0
    R = np.array([random_spd(rng, p) for _ in range(size)]).reshape(*shape, p, p)
    return Sigma, base.A, base.G, C, base.Q, R


@pytest.mark.parametrize(("n", "n_d", "p"), [(4, 2, 4), (5, 2, 3), (3, 1, 1)])
def test_batched_equals_looped(rng: np.random.Generator, n: int, n_d: int, p: int) -> None:
    shape = (3, 5)
    Sigma, A, G, C, Q, R = batch_of_systems(rng, n, n_d, p, shape)
    y_hat = rng.standard_normal((*shape, n))
    z = rng.standard_normal((*shape, p))
    batched = {
        "covariance": uif_covariance_covariance_form(Sigma, A, G, C, Q, R),
        "information": uif_covariance_information_form(Sigma, A, G, C, Q, R),
        "default": uif_covariance(Sigma, A, G, C, Q, R),
        "default-covariance": uif_covariance(Sigma, A, G, C, Q, R, form="covariance"),
    }
    gains = uif_gains(Sigma, A, G, C, Q, R)
    step = uif_step(y_hat, Sigma, z, A, G, C, Q, R)
    for i in range(shape[0]):
        for j in range(shape[1]):
            args = (Sigma[i, j], A, G, C[j], Q, R[i, j])
            for key, fn in (
                ("covariance", uif_covariance_covariance_form),
                ("information", uif_covariance_information_form),
                ("default", uif_covariance),
                ("default-covariance", lambda *a: uif_covariance(*a, form="covariance")),
            ):
                for got, ref in zip(batched[key], fn(*args), strict=True):
                    np.testing.assert_allclose(got[i, j], ref, rtol=1e-12, atol=1e-14)
            for got, ref in zip(gains, uif_gains(*args), strict=True):
                np.testing.assert_allclose(got[i, j], ref, rtol=1e-12, atol=1e-14)
            one = uif_step(y_hat[i, j], Sigma[i, j], z[i, j], A, G, C[j], Q, R[i, j])
            for got, ref in zip(step, one, strict=True):
                np.testing.assert_allclose(got[i, j], ref, rtol=1e-12, atol=1e-13)


# --------------------------------------------------------------------------- objects and maps


def run_row(run: FilterRun, t: int) -> tuple[np.ndarray, ...]:
    """Row ``t`` of a :class:`FilterRun` (the result of one step)."""
    return tuple(field[t] for field in run)


def test_filter_object_step_and_run_match_uif_step(rng: np.random.Generator) -> None:
    target = constant_velocity_target(tau=0.5, q=0.2)
    A, G, Q = target.matrices()
    flt = UnknownInputFilter(target)
    assert flt.estimates_input
    T, C = 8, np.eye(4)[:3]
    Z = rng.standard_normal((T, 3))
    R_seq = np.array([random_spd(rng, 3) for _ in range(T)])
    y0, S0 = rng.standard_normal(4), random_spd(rng, 4)
    out = flt.run(y0, S0, Z, C, R_seq)
    out_seq_C = flt.run(y0, S0, Z, np.broadcast_to(C, (T, 3, 4)), R_seq)
    y, S = y0, S0
    for t in range(T):
        ref = uif_step(y, S, Z[t], A, G, C, Q, R_seq[t])
        one = flt.step(y, S, Z[t], C, R_seq[t], k=t)
        for got in (one, run_row(out, t), run_row(out_seq_C, t)):
            for a, b in zip(got, ref, strict=True):
                np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-13)
        y, S = ref.state, ref.covariance


def test_filter_object_uses_time_varying_matrices(rng: np.random.Generator) -> None:
    """Step t of ``run`` uses the target matrices of k = t."""
    T = 5
    mats = [constant_velocity_target(tau=0.5 + 0.3 * k, q=0.1 + k).matrices() for k in range(T)]
    target = TimeVaryingTarget(*(np.array(m) for m in zip(*mats, strict=True)))
    C, R = np.eye(4), 0.3 * np.eye(4)
    Z = rng.standard_normal((T, 4))
    out = UnknownInputFilter(target).run(np.zeros(4), np.eye(4), Z, C, np.array([R] * T))
    y, S = np.zeros(4), np.eye(4)
    for k, (A, G, Q) in enumerate(mats):
        ref = uif_step(y, S, Z[k], A, G, C, Q, R)
        np.testing.assert_allclose(out.states[k], ref.state, rtol=1e-12, atol=1e-13)
        np.testing.assert_allclose(out.covariances[k], ref.covariance, rtol=1e-12)
        y, S = ref.state, ref.covariance


def test_unknown_input_map_matches_functions(rng: np.random.Generator) -> None:
    T = 3
    mats = [constant_velocity_target(tau=1.0, q=0.1 * (k + 1)).matrices() for k in range(T)]
    target = TimeVaryingTarget(*(np.array(m) for m in zip(*mats, strict=True)))
    Sigma = np.array([random_spd(rng, 4) for _ in range(6)])
    C, R = np.eye(4), 0.5 * np.eye(4)
    for form in ("information", "covariance"):
        cmap = UnknownInputMap(target, form=form)
        assert cmap.estimates_input and cmap.n_d == 2
        for k, (A, G, Q) in enumerate(mats):
            got = cmap(Sigma, C, R, k)
            ref = uif_covariance_covariance_form(Sigma, A, G, C, Q, R)
            for a, b in zip(got, ref, strict=True):
                np.testing.assert_allclose(a, b, rtol=1e-10)
