"""``infoacq verify``: check a scenario against the paper's assumptions, lemmas and bounds.

:func:`verify_scenario` runs, for the scenario's pruning policy (horizon ``N``, ``ε``, ``δ``,
cost) with the unknown-input filter, on planning problems at sampled start states (step 0 of
runs ``0..samples−1``, drawn as the Monte-Carlo study draws them):

1. **filter exists** — ``rank(C G_k) = n_d`` for every step and ``Gᵀ H(x) G ≻ 0`` at every
   reachable robot state (else no unbiased unknown-input filter exists, Gillijns & De Moor
   2007); if this fails nothing else can run;
2. **Lemma 1** (``mc_theorem``) and **Lemma 4** (``input_map``): ``ρ`` and ``ρᵈ`` monotone and
   concave on covariances from the scenario (the prior, the covariances along the optimal
   plans, and random PSD perturbations of them), with ``R`` at reachable states; the worst
   violation found (smallest eigenvalue of the difference that must be PSD, relative to the
   size of the maps' values);
3. **Assumption 1** (``L_f``) and **Assumption 2** (``L_m``, Lemma 9 ``h_lemma``), estimated over
   the reachable region (:mod:`infoacq.theory.estimators`; ``inf`` where the models jump);
4. the bound ingredients ``λ_Q``, ``β*``, ``β^{d*}``, ``λ̄_H``, ``λ̄_G̃``, ``γ^{d*}`` on the
   exhaustive optimal trajectories, and **Theorems 1 and 2** (:mod:`infoacq.theory.bounds`);
5. the **optimality certificate** (:mod:`infoacq.planning.certification`) against the exhaustive
   optimum, and the **measured RVI gap** ``J(σ^{ε,δ}) − J*`` against Theorem 1.

Each check is ``(name, status, value, evidence)`` with status ``"pass"``, ``"fail"`` or
``"info"`` (a reported quantity, not an assumption). :attr:`VerifyReport.exit_code` is 1 when
any check fails and 0 otherwise. For the paper's own scenario Assumptions 1 and 2 fail (the
robot slows down abruptly at cloud edges; the noise jumps at cloud edges and at the range
limit) and ``λ_Q = 0``, so the theorems' bounds are ``+inf``; the certificate still bounds the
suboptimality of every plan.
"""

from __future__ import annotations

import argparse
import io
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal, cast

import numpy as np

from .._validate import FloatArray
from ..errors import ModelError
from ..models.robot import MotionModel
from ..models.sensor import SensorModel, common_observation_matrix
from ..models.target import LinearTarget
from ..planning import PlanningProblem, plan
from ..planning.certification import (
    information_matrices,
    optimal_cost_lower_bound,
    reachable_states,
)
from ..planning.problem import Plan, predicted_target_means
from . import bounds as _bounds
from .estimators import (
    Estimate,
    estimate_beta_d_star,
    estimate_beta_star,
    estimate_gamma_d_star,
    estimate_L_f,
    estimate_L_m,
    estimate_lambda_G_tilde_bar,
    estimate_lambda_H_bar,
    estimate_lambda_Q,
)

__all__ = [
    "Check",
    "VerifyReport",
    "VerifySetup",
    "configure_parser",
    "format_table",
    "map_property_violations",
    "reachable_region",
    "run_cli",
    "setup_from_scenario",
    "theorem_bound_checks",
    "trajectory_ingredients",
    "verify",
    "verify_scenario",
]

Status = Literal["pass", "fail", "info"]

#: Relative tolerance of the monotonicity / concavity checks (round-off of the maps).
LEMMA_RTOL = 1e-8
#: Relative tolerance of the rank test of ``Gᵀ H G``.
RANK_RTOL = 1e-10
#: Absolute slack of "0 <= measured gap" and "measured gap <= bound".
GAP_ATOL = 1e-9


@dataclass(frozen=True)
class Check:
    """One line of a verification report.

    Attributes:
        name: what is checked (with the paper's label).
        status: ``"pass"``, ``"fail"`` (an assumption or property does not hold) or
            ``"info"`` (a reported quantity).
        value: the number found (``nan`` if none).
        evidence: one line: how it was checked and what was found.
    """

    name: str
    status: Status
    value: float
    evidence: str


@dataclass(frozen=True)
class VerifyReport:
    """The checks of one scenario.

    Attributes:
        scenario: the scenario's name.
        checks: the checks in order.
        seconds: wall time.
    """

    scenario: str
    checks: tuple[Check, ...]
    seconds: float

    @property
    def exit_code(self) -> int:
        """0 when no check failed, 1 otherwise (the ``infoacq verify`` exit status)."""
        return 1 if self.failures else 0

    @property
    def failures(self) -> tuple[Check, ...]:
        """The failed checks."""
        return tuple(c for c in self.checks if c.status == "fail")

    def __getitem__(self, name: str) -> Check:
        for c in self.checks:
            if c.name == name:
                return c
        raise KeyError(name)

    def names(self) -> tuple[str, ...]:
        """The check names in order."""
        return tuple(c.name for c in self.checks)


@dataclass(frozen=True, eq=False)
class VerifySetup:
    """The models and planning problems :func:`verify` checks.

    Attributes:
        name: a label for the report.
        robot, target, sensor: the models.
        starts: ``(S, n_x)`` robot start states.
        estimates: ``(S, n_y)`` target means at planning time (one per start).
        Sigma0: ``(n_y, n_y)`` the prior covariance.
        horizon: ``N``.
        epsilon, delta: RVI's pruning parameters (Definitions 1-2).
        cost: ``"state"`` or ``"state+input"``.
    """

    name: str
    robot: MotionModel
    target: LinearTarget
    sensor: SensorModel
    starts: FloatArray
    estimates: FloatArray
    Sigma0: FloatArray
    horizon: int
    epsilon: float
    delta: float
    cost: str = "state"

    def problem(self, i: int, cost: str | None = None) -> PlanningProblem:
        """The planning problem at start ``i`` (unknown-input filter; ``cost`` default the
        setup's)."""
        return PlanningProblem(
            robot=self.robot,
            x0=self.starts[i],
            target=self.target,
            sensor=self.sensor,
            Sigma0=self.Sigma0,
            y0=self.estimates[i],
            horizon=self.horizon,
            cost=cast(Any, self.cost if cost is None else cost),
            filter="uif",
        )


def setup_from_scenario(
    scenario: Any, *, samples: int = 8, seed: int | None = None, policy: str | None = None
) -> VerifySetup:
    """The :class:`VerifySetup` of a scenario: its models and ``samples`` start states.

    Start states and initial estimates are those of runs ``0..samples−1`` of the scenario's
    study (the same random streams, with master seed ``seed``, default the study's). The
    planner settings are those of ``policy`` (default: the first ``rvi`` or ``anytime``
    policy, else the first policy).
    """
    from ..sim.episode import run_streams

    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
        raise ModelError(f"samples must be an integer >= 1; got {samples!r}")
    names = list(scenario.policy_names)
    if policy is None:
        pruning = [n for n in names if scenario.policy(n).method in ("rvi", "anytime")]
        policy = (pruning or names)[0]
    pol = scenario.policy(policy)
    master = scenario.study.seed if seed is None else int(seed)
    starts, estimates = [], []
    for i in range(samples):
        streams = run_streams(master, i)
        starts.append(scenario.start_state(i, streams.start))
        estimates.append(scenario.initial_estimate(streams.estimate))
    return VerifySetup(
        name=str(scenario.name),
        robot=scenario.robot_model(),
        target=scenario.target_model(),
        sensor=scenario.sensor_model(),
        starts=np.array(starts, dtype=np.float64),
        estimates=np.array(estimates, dtype=np.float64),
        Sigma0=np.asarray(scenario.sigma0(), dtype=np.float64),
        horizon=int(pol.horizon),
        epsilon=float(pol.epsilon),
        delta=float(pol.delta),
        cost=str(pol.cost),
    )


# --------------------------------------------------------------------------------------------
# Pure checks
# --------------------------------------------------------------------------------------------


def _rel_min_eig(D: FloatArray, scale: FloatArray) -> FloatArray:
    """``λ_min(D) / scale`` over leading axes."""
    lam = np.linalg.eigvalsh(0.5 * (D + np.swapaxes(D, -1, -2)))[..., 0]
    return np.asarray(lam / np.maximum(scale, 1e-300))


def _random_psd(rng: np.random.Generator, size: int, n: int, traces: FloatArray) -> FloatArray:
    """``size`` random PSD matrices of random rank, trace ``traces · U(0.01, 1)``."""
    out = np.empty((size, n, n))
    for i in range(size):
        r = int(rng.integers(1, n + 1))
        B = rng.standard_normal((n, r))
        X = B @ B.T
        out[i] = X * (traces[i] * rng.uniform(0.01, 1.0) / np.trace(X))
    return out


def map_property_violations(
    problem: PlanningProblem,
    Sigmas: FloatArray,
    Rs: FloatArray,
    ks: np.ndarray,
    rng: np.random.Generator,
    samples: int,
) -> dict[str, float]:
    """Worst relative violations of monotonicity and concavity of ``ρ`` and ``ρᵈ``.

    Lemma 1 (``mc_theorem``) and Lemma 4 (``input_map``). For ``samples`` draws of a
    covariance ``Σ₁`` from ``Sigmas``, a sensor noise ``R`` from ``Rs`` (with its step in
    ``ks``), a random PSD ``X`` and ``α ∈ [0, 1]``:

    * monotone: ``ρ(Σ₁ + X) − ρ(Σ₁) ⪰ 0``;
    * concave: ``ρ(αΣ₁ + (1−α)Σ₂) − αρ(Σ₁) − (1−α)ρ(Σ₂) ⪰ 0`` with ``Σ₂`` another draw
      plus a random PSD matrix;

    and the same for ``ρᵈ``. The violation is ``λ_min`` of the matrix that must be PSD,
    divided by the largest eigenvalue of the maps' values involved; a property holds when
    the worst value is ``>= −LEMMA_RTOL``.

    Returns:
        ``{"rho monotone": v, "rho concave": v, "rho_d monotone": v, "rho_d concave": v}``,
        each the minimum found (``0`` when no violation).
    """
    n = Sigmas.shape[-1]
    i1 = rng.integers(0, Sigmas.shape[0], samples)
    i2 = rng.integers(0, Sigmas.shape[0], samples)
    j = rng.integers(0, Rs.shape[0], samples)
    S1 = Sigmas[i1]
    traces = np.trace(S1, axis1=-2, axis2=-1)
    S2 = S1 + _random_psd(rng, samples, n, traces)
    S3 = Sigmas[i2] + _random_psd(rng, samples, n, traces)
    alpha = rng.uniform(0.0, 1.0, samples)[:, None, None]
    Smix = alpha * S1 + (1.0 - alpha) * S3
    C = np.asarray(problem.sensor.observation_matrix(problem.x0, problem.y0), dtype=np.float64)
    worst = {"rho monotone": 0.0, "rho concave": 0.0, "rho_d monotone": 0.0,
             "rho_d concave": 0.0}
    for k in np.unique(ks[j]):
        sel = ks[j] == k
        R = Rs[j[sel]]
        kk = int(problem.k0 + k - 1)
        outs = [problem.covariance_map(S[sel], C, R, kk) for S in (S1, S2, S3, Smix)]
        (r1, d1), (r2, d2), (r3, d3), (rm, dm) = outs
        a = alpha[sel]
        for tag, v1, v2, v3, vm in (("rho", r1, r2, r3, rm), ("rho_d", d1, d2, d3, dm)):
            big = np.max(np.abs(np.linalg.eigvalsh(np.stack([v1, v2, v3, vm]))), axis=(0, 2))
            mono = float(np.min(_rel_min_eig(v2 - v1, big)))
            conc = float(np.min(_rel_min_eig(vm - a * v1 - (1.0 - a) * v3, big)))
            worst[f"{tag} monotone"] = min(worst[f"{tag} monotone"], mono)
            worst[f"{tag} concave"] = min(worst[f"{tag} concave"], conc)
    return worst


def _input_visibility(setup: VerifySetup, states: FloatArray, ys: FloatArray) -> Check:
    """rank(C G_k) = n_d for every step, and ``Gᵀ H(x) G ≻ 0`` at the given states."""
    C = common_observation_matrix(setup.sensor, states, ys)
    n_d = setup.target.n_d
    name = "filter exists: rank(C G) = n_d"
    for k in range(setup.horizon):
        _, G, _ = setup.target.matrices(k)
        F = C @ G
        rank = int(np.linalg.matrix_rank(F))
        if rank < n_d:
            _, _, Vt = np.linalg.svd(F)
            v = Vt[-1]
            blind = G @ v
            return Check(
                name, "fail", float(rank),
                f"rank(C G) = {rank} < n_d = {n_d} at step {k}: the sensor cannot see the"
                f" unknown-input direction G·v = {_vec(blind)} (C G v = 0 for v = {_vec(v)}),"
                " so no unbiased unknown-input filter exists (Gillijns & De Moor 2007);"
                " measure more of the state so that C G has full column rank",
            )
    R = np.asarray(setup.sensor.noise_covariance(states, ys), dtype=np.float64)
    H = information_matrices(C, R)
    worst = math.inf
    for k in range(setup.horizon):
        _, G, _ = setup.target.matrices(k)
        GHG = np.swapaxes(G, -1, -2)[None] @ H @ G[None]
        lam = np.linalg.eigvalsh(0.5 * (GHG + np.swapaxes(GHG, -1, -2)))
        rel = lam[:, 0] / np.maximum(lam[:, -1], 1e-300)
        worst = min(worst, float(np.min(rel)))
    status: Status = "pass" if worst > RANK_RTOL else "fail"
    return Check(
        name, status, float(n_d),
        f"rank(C G_k) = n_d = {n_d} for k < {setup.horizon}; min λ_min/λ_max of Gᵀ H(x) G over"
        f" {states.shape[0]} reachable robot states = {worst:.3g}"
        + ("" if status == "pass" else " (singular: R(x) hides the input there)"),
    )


def _vec(x: Any) -> str:
    return "[" + ", ".join(f"{float(v):.3g}" for v in np.asarray(x).ravel()) + "]"


# --------------------------------------------------------------------------------------------
# Theorems
# --------------------------------------------------------------------------------------------


def trajectory_ingredients(
    problem: PlanningProblem, optimal: Plan, L_m: float
) -> dict[str, Estimate | float]:
    """The bound ingredients of one problem on its (state-)optimal plan ``optimal``.

    Returns:
        ``λ_Q``, ``β*``, ``β^{d*}``, ``λ̄_H``, ``λ̄_G̃``, ``γ^{d*}`` as :class:`Estimate`, and
        ``J*`` (``log det Σ*_N``) and ``J^d*`` (``log det Σ^{d*}_{N−1}``) as floats.
    """
    row: dict[str, Estimate | float] = {
        "λ_Q": estimate_lambda_Q(problem, optimal),
        "β*": estimate_beta_star(optimal),
        "β^{d*}": estimate_beta_d_star(optimal),
        "λ̄_H": estimate_lambda_H_bar(problem, optimal),
        "λ̄_G̃": estimate_lambda_G_tilde_bar(problem, optimal),
        "γ^{d*}": estimate_gamma_d_star(problem, optimal, L_m),
    }
    row["J*"] = float(np.linalg.slogdet(optimal.covariances[-1])[1])
    row["J^d*"] = float(np.linalg.slogdet(optimal.input_covariances[-1])[1])
    return row


def theorem_bound_checks(
    setup: VerifySetup, L_f: float, L_m: float, per_start: list[dict[str, Estimate | float]]
) -> tuple[Check, Check, list[float]]:
    """Theorems 1 and 2 at ``setup``'s ``(N, ε, δ)`` for every start's ingredients.

    Uses :class:`~infoacq.theory.bounds.BoundIngredients`; when ``δ > 0`` and ``L_f`` or
    ``L_m`` is infinite (an assumption fails) the theorems do not apply and the bound is
    reported as ``+inf``; with ``δ = 0`` the constants enter only as ``L_f L_m δ = 0``.

    Returns:
        The two checks (the worst value over the starts, with its reason) and the Theorem 1
        value at every start.
    """
    N, eps, dlt = setup.horizon, setup.epsilon, setup.delta
    n_y, n_d = setup.target.n_y, setup.target.n_d
    t1_vals: list[float] = []
    t2_vals: list[float] = []
    reasons1: list[str] = []
    reasons2: list[str] = []
    for ing in per_start:
        lq = float(ing["λ_Q"])
        gamma = float(ing["γ^{d*}"])
        if dlt > 0.0 and not (math.isfinite(L_f) and math.isfinite(L_m)):
            which = "Assumption 1 (L_f = inf)" if not math.isfinite(L_f) else ""
            if not math.isfinite(L_m):
                which = (which + " and " if which else "") + "Assumption 2 (L_m = inf)"
            verb = "fail" if " and " in which else "fails"
            why = f"+inf: {which} {verb} with δ = {dlt:g} > 0, so the theorem does not apply"
            if lq == 0.0 and eps > 0.0:
                why += "; λ_Q = 0 alone would make the ε-term +inf"
            t1_vals.append(math.inf)
            t2_vals.append(math.inf)
            reasons1.append(why)
            reasons2.append(why)
            continue
        # With δ = 0 the constants enter only as L_f·L_m·δ = 0 (ζ_N = 1).
        lf = L_f if dlt > 0.0 else 0.0
        lm = L_m if dlt > 0.0 else 0.0
        if gamma == 0.0:
            value2 = 0.0 if eps == 0.0 else math.inf
            reasons2.append(
                "γ^{d*} = 0 (L_m = inf, x*_N ≠ x^{d*}_N): "
                + ("ε = δ = 0, both terms vanish" if eps == 0.0 else
                   "+inf, Assumption 2 fails")
            )
            t2_vals.append(value2)
            gamma_for_t1 = 1.0
        else:
            gamma_for_t1 = gamma
        try:
            bi = _bounds.BoundIngredients(
                N=N, epsilon=eps, delta=dlt, n_y=n_y, n_d=n_d, L_f=lf, L_m=lm,
                lambda_Q=lq, beta_star=float(ing["β*"]), beta_d_star=float(ing["β^{d*}"]),
                lambda_H_bar=float(ing["λ̄_H"]), lambda_G_tilde_bar=float(ing["λ̄_G̃"]),
                gamma_d_star=gamma_for_t1, J_state_opt=float(ing["J*"]),
                J_input_opt=float(ing["J^d*"]),
            )
        except ModelError as exc:
            t1_vals.append(math.nan)
            reasons1.append(f"ingredients rejected: {exc}")
            if gamma != 0.0:
                t2_vals.append(math.nan)
                reasons2.append(f"ingredients rejected: {exc}")
            continue
        s = _bounds.state_bound(bi)
        t1_vals.append(s.value)
        reasons1.append(s.reason)
        if gamma != 0.0:
            d = _bounds.input_bound(bi)
            t2_vals.append(d.value)
            reasons2.append(d.reason)
    c1 = _bound_check("Theorem 1 bound (state)", t1_vals, reasons1, eps, dlt)
    c2 = _bound_check("Theorem 2 bound (input)", t2_vals, reasons2, eps, dlt)
    return c1, c2, t1_vals


def _bound_check(
    name: str, values: list[float], reasons: list[str], eps: float, dlt: float
) -> Check:
    arr = np.array(values, dtype=np.float64)
    worst = float(np.max(arr)) if arr.size and not np.all(np.isnan(arr)) else math.nan
    i = int(np.nanargmax(arr)) if arr.size and not np.all(np.isnan(arr)) else 0
    return Check(
        name, "info", worst,
        f"worst over {len(values)} start(s) at ε = {eps:g}, δ = {dlt:g}: {reasons[i]}"
        if reasons else "not evaluated",
    )


# --------------------------------------------------------------------------------------------
# The driver
# --------------------------------------------------------------------------------------------


def _estimate_check(name: str, est: Estimate, assumption: str) -> Check:
    ok = math.isfinite(est.value)
    status: Status = "pass" if ok else "fail"
    head = f"{assumption} holds with {est.name} ≈ {est.value:.4g}" if ok else (
        f"{assumption} fails"
    )
    return Check(name, status, est.value, f"{head}: {est.evidence}")


def _info(name: str, values: Sequence[float], est: Estimate) -> Check:
    arr = np.array(values, dtype=np.float64)
    lo, hi = float(np.nanmin(arr)), float(np.nanmax(arr))
    rng_txt = f"{hi:.4g}" if lo == hi else f"{lo:.4g}..{hi:.4g} (max reported)"
    return Check(name, "info", hi, f"{rng_txt} over {arr.size} start(s); {est.evidence}")


def reachable_region(
    setup: VerifySetup,
) -> tuple[FloatArray, FloatArray, np.ndarray, FloatArray]:
    """Every robot state reachable within the horizon from the setup's starts.

    Returns:
        ``(states, targets, steps, means)``: ``(M, n_x)`` reachable robot states (per start
        and step, de-duplicated per step), ``(M, n_y)`` the predicted target mean at the
        state's step, ``(M,)`` the step ``k >= 1``, and ``(S, N + 1, n_y)`` the predicted
        target means of every start.
    """
    reach: list[FloatArray] = []
    ys: list[FloatArray] = []
    ks: list[np.ndarray] = []
    means = []
    for i in range(setup.starts.shape[0]):
        layers = reachable_states(setup.robot, setup.starts[i], setup.horizon)
        mu = predicted_target_means(setup.target, setup.estimates[i], 0, setup.horizon)
        means.append(mu)
        for k, X in enumerate(layers, start=1):
            reach.append(X)
            ys.append(np.broadcast_to(mu[k], (X.shape[0], mu.shape[1])))
            ks.append(np.full(X.shape[0], k))
    return np.concatenate(reach), np.concatenate(ys), np.concatenate(ks), np.stack(means)


def verify(
    setup: VerifySetup,
    *,
    seed: int = 0,
    pairs: int = 1000,
    lemma_samples: int = 400,
    depth: int = 1,
) -> VerifyReport:
    """Run every check on ``setup`` (see the module docstring).

    Args:
        setup: models, start states and planner settings.
        seed: randomness of the sampled pairs and covariances.
        pairs: sampled pairs for ``L_f`` and ``L_m``.
        lemma_samples: sampled covariance pairs for Lemmas 1 and 4.
        depth: exact layers of the certificate (see
            :func:`~infoacq.planning.certification.optimal_cost_lower_bound`).

    Returns:
        A :class:`VerifyReport`.
    """
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    checks: list[Check] = []
    S = setup.starts.shape[0]
    states, targets, steps, means = reachable_region(setup)
    vis = _input_visibility(setup, states, targets)
    checks.append(vis)
    if vis.status == "fail":
        checks.append(Check(
            "remaining checks", "info", math.nan,
            "not run: without an unknown-input filter there are no covariance maps to check",
        ))
        return VerifyReport(setup.name, tuple(checks), time.perf_counter() - t0)

    # Algorithm 1 and the theorems concern the reduced problem (eq. problem_reduce).
    problems = [setup.problem(i, "state") for i in range(S)]
    optimal = [plan(p, "exhaustive") for p in problems]
    rvi_plans = [plan(p, "rvi", epsilon=setup.epsilon, delta=setup.delta) for p in problems]

    # Lemmas 1 and 4 on covariances from the scenario.
    pool = np.concatenate([setup.Sigma0[None]] + [o.covariances for o in optimal])
    pick = rng.integers(0, states.shape[0], min(states.shape[0], 4 * lemma_samples))
    Rs = np.asarray(setup.sensor.noise_covariance(states[pick], targets[pick]), np.float64)
    viol = map_property_violations(problems[0], pool, Rs, steps[pick], rng, lemma_samples)
    for key, label in (("rho", "Lemma 1 (mc_theorem): ρ"), ("rho_d", "Lemma 4 (input_map): ρᵈ")):
        for prop in ("monotone", "concave"):
            v = viol[f"{key} {prop}"]
            ok = v >= -LEMMA_RTOL
            checks.append(Check(
                f"{label} {prop}", "pass" if ok else "fail", v,
                f"worst relative λ_min of the {'difference' if prop == 'monotone' else 'gap'}"
                f" that must be PSD over {lemma_samples} sampled pairs (tolerance"
                f" {-LEMMA_RTOL:g}): {v:.3g}",
            ))

    # Assumptions 1 and 2.
    Lf = estimate_L_f(setup.robot, states, rng=rng, pairs=pairs)
    checks.append(_estimate_check("Assumption 1: L_f (motion Lipschitz)", Lf, "Assumption 1"))
    uniq_targets = np.unique(means.reshape(-1, means.shape[-1]), axis=0)
    Lm = estimate_L_m(setup.robot, setup.sensor, states, uniq_targets, rng=rng,
                      pairs=max(1, pairs // max(1, min(uniq_targets.shape[0], 8))))
    checks.append(_estimate_check(
        "Assumption 2: L_m (information continuity)", Lm, "Assumption 2 / Lemma 9"
    ))

    # Bound ingredients on the optimal trajectories.
    per_start = [trajectory_ingredients(p, o, Lm.value)
                 for p, o in zip(problems, optimal, strict=True)]
    for key in ("λ_Q", "β*", "β^{d*}", "λ̄_H", "λ̄_G̃", "γ^{d*}"):
        vals = [float(r[key]) for r in per_start]
        checks.append(_info(key, vals, cast(Estimate, per_start[-1][key])))
    c1, c2, t1 = theorem_bound_checks(setup, Lf.value, Lm.value, per_start)
    checks += [c1, c2]

    # The certificate against the exhaustive optimum of the scenario's cost.
    if setup.cost == "state":
        cert_problems, cert_opt = problems, optimal
    else:
        cert_problems = [setup.problem(i) for i in range(S)]
        cert_opt = [plan(p, "exhaustive") for p in cert_problems]
    J_cert = np.array([o.cost for o in cert_opt])
    lbs = np.array([optimal_cost_lower_bound(p, depth) for p in cert_problems])
    cert_gap = J_cert - lbs
    ok = bool(np.all(lbs <= J_cert))
    tight = int(np.sum(cert_gap < 1e-6))
    checks.append(Check(
        f"certificate: lower bound <= J* ({setup.cost})", "pass" if ok else "fail",
        float(np.median(cert_gap)),
        f"J* − lb (exhaustive optimum minus the depth-{depth} bound) over {S} start(s):"
        f" median {np.median(cert_gap):.4g}, max {np.max(cert_gap):.4g}, min"
        f" {np.min(cert_gap):.3g}; optimality certified (gap < 1e-6) at {tight} of {S}",
    ))

    # The measured RVI gap.
    J = np.array([o.cost for o in optimal])
    costs = np.array([r.cost for r in rvi_plans])
    gap = costs - J
    input_gap = np.array([
        float(np.linalg.slogdet(r.input_covariances[-1])[1])
        - float(np.linalg.slogdet(o.input_covariances[-1])[1])
        for r, o in zip(rvi_plans, optimal, strict=True)
    ])
    lbs_state = lbs if setup.cost == "state" else np.array(
        [optimal_cost_lower_bound(p, depth) for p in problems]
    )
    bound = np.array(t1, dtype=np.float64)
    within = bool(np.all(gap >= -GAP_ATOL) and np.all(~(gap > bound + GAP_ATOL)))
    certified = costs - lbs_state
    checks.append(Check(
        "RVI gap: 0 <= J(RVI) − J* <= Theorem 1", "pass" if within else "fail",
        float(np.max(gap)),
        f"RVI (ε = {setup.epsilon:g}, δ = {setup.delta:g}) minus the exhaustive optimum over"
        f" {S} start(s): median {np.median(gap):.4g}, max {np.max(gap):.4g}; certificate"
        f" gap J(RVI) − lb: median {np.median(certified):.4g}, max {np.max(certified):.4g};"
        f" Theorem 1 bound: {_fmt_bound(bound)}; input-tracking difference (Theorem 2)"
        f" log det Σᵈ_(N-1): median {np.median(input_gap):.4g}, max {np.max(input_gap):.4g}",
    ))
    return VerifyReport(setup.name, tuple(checks), time.perf_counter() - t0)


def _fmt_bound(b: FloatArray) -> str:
    if b.size == 0:
        return "none"
    if np.all(np.isinf(b)):
        return "+inf (vacuous, nothing to check)"
    return f"max {float(np.nanmax(b)):.4g}"


def verify_scenario(
    scenario: Any,
    *,
    samples: int = 8,
    seed: int | None = None,
    pairs: int = 1000,
    lemma_samples: int = 400,
    depth: int = 1,
    policy: str | None = None,
) -> VerifyReport:
    """Verify a scenario (see the module docstring).

    Args:
        scenario: a :class:`~infoacq.sim.scenario.Scenario`.
        samples: number of sampled start states (runs ``0..samples−1``).
        seed: master seed of the start states (default: the study's) and of the sampling.
        pairs: sampled pairs for ``L_f`` and ``L_m``.
        lemma_samples: sampled covariance pairs for the lemma checks.
        depth: exact layers of the certificate.
        policy: the policy whose planner settings are used (default: the first pruning one).

    Returns:
        A :class:`VerifyReport`; ``report.exit_code`` is 0 when every check holds.
    """
    setup = setup_from_scenario(scenario, samples=samples, seed=seed, policy=policy)
    return verify(
        setup,
        seed=int(scenario.study.seed if seed is None else seed),
        pairs=pairs,
        lemma_samples=lemma_samples,
        depth=depth,
    )


# --------------------------------------------------------------------------------------------
# Output and command line
# --------------------------------------------------------------------------------------------


def _fmt_value(v: float) -> str:
    if math.isnan(v):
        return "—"
    if math.isinf(v):
        return "+inf" if v > 0 else "-inf"
    return f"{v:.4g}"


def format_table(report: VerifyReport, *, plain: bool = False, width: int = 120) -> str:
    """The report as a table (``rich`` unless ``plain``), followed by a one-line verdict."""
    verdict = (
        "all checks hold" if not report.failures else
        f"{len(report.failures)} check(s) failed: " + "; ".join(c.name for c in report.failures)
    )
    footer = (
        f"{report.scenario}: {verdict} ({report.seconds:.1f} s); exit status {report.exit_code}"
    )
    if not plain:
        try:
            from rich.console import Console
            from rich.table import Table
        except ImportError:  # pragma: no cover - rich is a dependency
            plain = True
    if plain:
        w = max(len(c.name) for c in report.checks)
        lines = [f"{'check':<{w}}  {'status':<6}  {'value':>10}  evidence"]
        for c in report.checks:
            lines.append(f"{c.name:<{w}}  {c.status:<6}  {_fmt_value(c.value):>10}  {c.evidence}")
        return "\n".join([*lines, footer])
    table = Table(title=f"infoacq verify: {report.scenario}", show_lines=True)
    table.add_column("check", overflow="fold", max_width=34)
    table.add_column("status")
    table.add_column("value", justify="right")
    table.add_column("evidence", overflow="fold")
    style = {"pass": "green", "fail": "bold red", "info": "cyan"}
    for c in report.checks:
        table.add_row(c.name, f"[{style[c.status]}]{c.status}[/]", _fmt_value(c.value),
                      c.evidence)
    buf = io.StringIO()
    Console(file=buf, width=width, force_terminal=False, color_system=None).print(table)
    return buf.getvalue() + footer


def configure_parser(p: argparse.ArgumentParser) -> None:
    """Arguments of ``infoacq verify``."""
    p.add_argument("scenario", metavar="SCENARIO", help="scenario file or built-in name")
    p.add_argument("--samples", type=int, default=8, help="sampled start states (default 8)")
    p.add_argument("--seed", type=int, default=None, help="master seed (default: the study's)")
    p.add_argument("--pairs", type=int, default=1000,
                   help="sampled pairs for L_f and L_m (default 1000)")
    p.add_argument("--depth", type=int, default=1, help="certificate depth (default 1)")
    p.add_argument("--policy", default=None, help="policy whose planner settings are used")
    p.add_argument("--plain", action="store_true", help="plain-text table")


def run_cli(args: argparse.Namespace) -> int:
    """Run ``infoacq verify``: print the table, return the report's exit code."""
    from ..sim.scenario import resolve_scenario

    for flag in ("samples", "pairs"):
        if getattr(args, flag) < 1:
            raise ModelError(f"--{flag} must be >= 1; got {getattr(args, flag)}")
    if args.depth < 0:
        raise ModelError(f"--depth must be >= 0; got {args.depth}")
    scenario = resolve_scenario(args.scenario)
    report = verify_scenario(
        scenario, samples=args.samples, seed=args.seed, pairs=args.pairs, depth=args.depth,
        policy=args.policy,
    )
    print(format_table(report, plain=args.plain))
    return report.exit_code
