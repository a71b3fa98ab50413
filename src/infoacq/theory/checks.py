"""``infoacq verify``: :func:`verify` runs every check on a :class:`VerifySetup` against the
paper's assumptions, lemmas and bounds, and returns a :class:`VerifyReport`.

The checks are in :mod:`~infoacq.theory.filter_checks` (the filter exists; Lemmas 1 and 4),
:mod:`~infoacq.theory.lipschitz` (Assumptions 1 and 2), :mod:`~infoacq.theory.theorem_checks`
(the ingredients; Theorems 1 and 2) and here (the certificate and the measured RVI gap);
:mod:`~infoacq.theory.applicability` refuses setups outside the paper's world, and
:mod:`~infoacq.theory.evidence` decides how many samples a sampled check needs. What each
check means, the sample-size formulas and the exit statuses: ``docs/research/certificate.md``
(section ``infoacq verify``); the bounds: ``docs/research/theory.md``.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence
from typing import cast

import numpy as np

from .._validate import FloatArray
from ..planning import plan
from .applicability import check_verifiable, reachable_region, refuse_map_and_team
from .evidence import (
    DEFAULT_PAIRS,
    GAP_ATOL,
    L_M_TARGETS,
    LEMMA_RTOL,
    Check,
    VerifyReport,
    VerifySetup,
    lemma_samples_needed,
    lipschitz_pairs_needed,
    sampled_status,
)
from .filter_checks import filter_exists_check, map_property_violations
from .lipschitz import Estimate, estimate_L_f, estimate_L_m
from .theorem_checks import theorem_bound_checks, trajectory_ingredients

__all__ = ["verify"]


def _sampled_check(
    name: str,
    violated: bool,
    value: float,
    head: str,
    used: int,
    needed: int,
    setting: str,
    unit: str,
) -> Check:
    """A sampled check (:func:`sampled_status`) whose evidence ends with the samples used,
    the minimum needed and, when inconclusive, the setting to raise."""
    status = sampled_status(violated, used, needed)
    evidence = f"{head}; {used} {unit} used, {needed} needed to decide"
    check = Check(name, status, value, evidence, used, needed, setting)
    if status != "inconclusive":
        return check
    return dataclasses.replace(
        check,
        evidence=f"{evidence} (inconclusive at these settings: no violation in too few"
        f" samples); {check.remedy}",
    )


def _estimate_check(name: str, est: Estimate, assumption: str, used: int, needed: int) -> Check:
    """A Lipschitz estimate as a sampled check (``inf`` is a violation found)."""
    found = not math.isfinite(est.value)
    if found:
        head = f"{assumption} fails"
    elif used < needed:
        head = f"{assumption} not decided ({est.name} ≥ {est.value:.4g} so far)"
    else:
        head = f"{assumption} holds with {est.name} ≈ {est.value:.4g}"
    return _sampled_check(
        name,
        found,
        est.value,
        f"{head}: {est.evidence}",
        used,
        needed,
        "pairs",
        "sampled pairs",
    )


def _info(name: str, values: Sequence[float], est: Estimate) -> Check:
    arr = np.array(values, dtype=np.float64)
    lo, hi = float(np.nanmin(arr)), float(np.nanmax(arr))
    rng_txt = f"{hi:.4g}" if lo == hi else f"{lo:.4g}..{hi:.4g} (max reported)"
    return Check(name, "info", hi, f"{rng_txt} over {arr.size} start(s); {est.evidence}")


def verify(
    setup: VerifySetup,
    *,
    seed: int = 0,
    pairs: int | None = None,
    lemma_samples: int = 400,
    depth: int = 1,
) -> VerifyReport:
    """Run every check on ``setup`` (listed in ``docs/research/certificate.md``).

    Args:
        setup: models, start states and planner settings.
        seed: randomness of the sampled pairs and covariances.
        pairs: sampled pairs for ``L_f`` (each with every control) and ``L_m`` (each at
            every one of up to :data:`L_M_TARGETS` target states); below
            :func:`lipschitz_pairs_needed` a clean estimate is inconclusive. Default: that
            minimum, and at least :data:`DEFAULT_PAIRS`.
        lemma_samples: sampled covariance pairs for Lemmas 1 and 4; below
            :func:`lemma_samples_needed` a clean check is inconclusive.
        depth: exact layers of the certificate (see
            :func:`~infoacq.planning.certification.optimal_cost_lower_bound`).

    Returns:
        A :class:`VerifyReport`.

    Raises:
        ModelError: for a setup outside the paper's world (:func:`check_verifiable`).
    """
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    checks: list[Check] = []
    S = setup.starts.shape[0]
    refuse_map_and_team(setup)
    states, targets, steps, means = reachable_region(setup)
    check_verifiable(setup, states, targets)
    vis = filter_exists_check(setup, states, targets)
    checks.append(vis)
    if vis.status == "fail":
        checks.append(
            Check(
                "remaining checks",
                "info",
                math.nan,
                "not run: without an unknown-input filter there are no covariance maps to check",
            )
        )
        return VerifyReport(setup.name, tuple(checks), time.perf_counter() - t0)

    # Algorithm 1 and the theorems concern the reduced problem (eq. problem_reduce).
    # Each problem's certificate is computed once, at ``depth``, and read from its exhaustive
    # plan (Plan.lower_bound); the RVI plans of the same problems share it.
    problems = [setup.problem(i, "state") for i in range(S)]
    optimal = [plan(p, "exhaustive", certificate_depth=depth) for p in problems]
    rvi_plans = [
        plan(p, "rvi", certify=False, epsilon=setup.epsilon, delta=setup.delta) for p in problems
    ]
    lbs_state = np.array([o.lower_bound for o in optimal])

    # Lemmas 1 and 4 on covariances from the scenario.
    pool = np.concatenate([setup.Sigma0[None]] + [o.covariances[:, 0] for o in optimal])
    pick = rng.integers(0, states.shape[0], min(states.shape[0], 4 * lemma_samples))
    Rs = np.asarray(setup.sensor.noise_covariance(states[pick], targets[pick]), np.float64)
    viol = map_property_violations(problems[0], pool, Rs, steps[pick], rng, lemma_samples)
    lemma_needed = lemma_samples_needed(pool.shape[0])
    for key, label in (("rho", "Lemma 1 (mc_theorem): ρ"), ("rho_d", "Lemma 4 (input_map): ρᵈ")):
        for prop in ("monotone", "concave"):
            v = viol[f"{key} {prop}"]
            checks.append(
                _sampled_check(
                    f"{label} {prop}",
                    v < -LEMMA_RTOL,
                    v,
                    f"worst relative λ_min of the {'difference' if prop == 'monotone' else 'gap'}"
                    f" that must be PSD over {lemma_samples} sampled pairs from a pool of"
                    f" {pool.shape[0]} covariances (tolerance {-LEMMA_RTOL:g}): {v:.3g}",
                    lemma_samples,
                    lemma_needed,
                    "lemma_samples",
                    "sampled pairs",
                )
            )

    # Assumptions 1 and 2: both search the same box with the same sampling rule.
    pairs_needed = lipschitz_pairs_needed(setup.robot, states)
    if pairs is None:
        pairs = max(DEFAULT_PAIRS, pairs_needed)
    Lf = estimate_L_f(setup.robot, states, rng=rng, pairs=pairs)
    checks.append(
        _estimate_check(
            "Assumption 1: L_f (motion Lipschitz)", Lf, "Assumption 1", pairs, pairs_needed
        )
    )
    Lm = estimate_L_m(
        setup.robot, setup.sensor, states, _target_states(means), rng=rng, pairs=pairs
    )
    checks.append(
        _estimate_check(
            "Assumption 2: L_m (information continuity)",
            Lm,
            "Assumption 2 / Lemma 9",
            pairs,
            pairs_needed,
        )
    )

    # Bound ingredients on the optimal trajectories.
    per_start = [
        trajectory_ingredients(p, o, Lm.value) for p, o in zip(problems, optimal, strict=True)
    ]
    for key in ("λ_Q", "β*", "β^{d*}", "λ̄_H", "λ̄_G̃", "γ^{d*}"):
        vals = [float(r[key]) for r in per_start]
        checks.append(_info(key, vals, cast(Estimate, per_start[-1][key])))
    c1, c2, t1 = theorem_bound_checks(setup, Lf.value, Lm.value, per_start)
    unsure = [c.name.split(":")[0] for c in checks[-2:] if c.status == "inconclusive"]
    if unsure:  # a finite lower estimate of an undecided constant entered the bound
        note = f" (uses the undecided {' and '.join(unsure)}: a lower estimate)"
        c1 = dataclasses.replace(c1, evidence=c1.evidence + note)
        c2 = dataclasses.replace(c2, evidence=c2.evidence + note)
    checks += [c1, c2]

    # The certificate against the exhaustive optimum of the scenario's cost.
    if setup.cost == "state":
        cert_opt = optimal
    else:
        cert_opt = [plan(setup.problem(i), "exhaustive", certificate_depth=depth) for i in range(S)]
    J_cert = np.array([o.cost for o in cert_opt])
    lbs = np.array([o.lower_bound for o in cert_opt])
    cert_gap = J_cert - lbs
    ok = bool(np.all(lbs <= J_cert))
    tight = int(np.sum(cert_gap < 1e-6))
    checks.append(
        Check(
            f"certificate: lower bound <= J* ({setup.cost})",
            "pass" if ok else "fail",
            float(np.median(cert_gap)),
            f"J* − lb (exhaustive optimum minus the depth-{depth} bound) over {S} start(s):"
            f" median {np.median(cert_gap):.4g}, max {np.max(cert_gap):.4g}, min"
            f" {np.min(cert_gap):.3g}; optimality certified (gap < 1e-6) at {tight} of {S}",
        )
    )

    # The measured RVI gap.
    J = np.array([o.cost for o in optimal])
    costs = np.array([r.cost for r in rvi_plans])
    gap = costs - J
    input_gap = np.array(
        [
            float(np.linalg.slogdet(r.input_covariances[-1, 0])[1])
            - float(np.linalg.slogdet(o.input_covariances[-1, 0])[1])
            for r, o in zip(rvi_plans, optimal, strict=True)
        ]
    )
    bound = np.array(t1, dtype=np.float64)
    within = bool(np.all(gap >= -GAP_ATOL) and np.all(~(gap > bound + GAP_ATOL)))
    certified = costs - lbs_state
    checks.append(
        Check(
            "RVI gap: 0 <= J(RVI) − J* <= Theorem 1",
            "pass" if within else "fail",
            float(np.max(gap)),
            f"RVI (ε = {setup.epsilon:g}, δ = {setup.delta:g}) minus the exhaustive optimum over"
            f" {S} start(s): median {np.median(gap):.4g}, max {np.max(gap):.4g}; certificate"
            f" gap J(RVI) − lb: median {np.median(certified):.4g}, max {np.max(certified):.4g};"
            f" Theorem 1 bound: {_fmt_bound(bound)}; input-tracking difference (Theorem 2)"
            f" log det Σᵈ_(N-1): median {np.median(input_gap):.4g}, max {np.max(input_gap):.4g}",
        )
    )
    return VerifyReport(setup.name, tuple(checks), time.perf_counter() - t0)


def _target_states(means: FloatArray) -> FloatArray:
    """At most :data:`L_M_TARGETS` of the distinct predicted target means, evenly spaced in
    their sorted order, at which ``L_m`` is estimated (each with every sampled pair)."""
    uniq = np.unique(means.reshape(-1, means.shape[-1]), axis=0)
    if uniq.shape[0] <= L_M_TARGETS:
        return uniq
    return uniq[np.linspace(0, uniq.shape[0] - 1, L_M_TARGETS).round().astype(np.intp)]


def _fmt_bound(b: FloatArray) -> str:
    if b.size == 0:
        return "none"
    if np.all(np.isinf(b)):
        return "+inf (vacuous, nothing to check)"
    return f"max {float(np.nanmax(b)):.4g}"
