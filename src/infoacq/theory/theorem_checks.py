"""The checks of ``infoacq verify`` on the theorems: the bound ingredients on the exhaustive
optimal trajectories, and Theorems 1 and 2 evaluated with them.

The ingredients come from :mod:`infoacq.theory.optimal_trajectory`, the bounds from
:mod:`infoacq.theory.ingredients`. Why they are ``+inf`` for the paper's problems:
``docs/research/theory.md``; the checks: ``docs/research/certificate.md``.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ModelError
from ..planning import PlanningProblem
from ..planning.result import Plan
from . import ingredients as _ingredients
from .evidence import Check, VerifySetup
from .lipschitz import Estimate
from .optimal_trajectory import (
    estimate_beta_d_star,
    estimate_beta_star,
    estimate_gamma_d_star,
    estimate_lambda_G_tilde_bar,
    estimate_lambda_H_bar,
    estimate_lambda_Q,
)

__all__ = ["theorem_bound_checks", "trajectory_ingredients"]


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
    row["J*"] = float(np.linalg.slogdet(optimal.covariances[-1, 0])[1])
    row["J^d*"] = float(np.linalg.slogdet(optimal.input_covariances[-1, 0])[1])
    return row


def theorem_bound_checks(
    setup: VerifySetup, L_f: float, L_m: float, per_start: list[dict[str, Estimate | float]]
) -> tuple[Check, Check, list[float]]:
    """Theorems 1 and 2 at ``setup``'s ``(N, ε, δ)`` for every start's ingredients.

    Uses :class:`~infoacq.theory.ingredients.BoundIngredients`; when ``δ > 0`` and ``L_f`` or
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
                + ("ε = δ = 0, both terms vanish" if eps == 0.0 else "+inf, Assumption 2 fails")
            )
            t2_vals.append(value2)
            gamma_for_t1 = 1.0
        else:
            gamma_for_t1 = gamma
        try:
            bi = _ingredients.BoundIngredients(
                N=N,
                epsilon=eps,
                delta=dlt,
                n_y=n_y,
                n_d=n_d,
                L_f=lf,
                L_m=lm,
                lambda_Q=lq,
                beta_star=float(ing["β*"]),
                beta_d_star=float(ing["β^{d*}"]),
                lambda_H_bar=float(ing["λ̄_H"]),
                lambda_G_tilde_bar=float(ing["λ̄_G̃"]),
                gamma_d_star=gamma_for_t1,
                J_state_opt=float(ing["J*"]),
                J_input_opt=float(ing["J^d*"]),
            )
        except ModelError as exc:
            t1_vals.append(math.nan)
            reasons1.append(f"ingredients rejected: {exc}")
            if gamma != 0.0:
                t2_vals.append(math.nan)
                reasons2.append(f"ingredients rejected: {exc}")
            continue
        s = _ingredients.state_bound(bi)
        t1_vals.append(s.value)
        reasons1.append(s.reason)
        if gamma != 0.0:
            d = _ingredients.input_bound(bi)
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
        name,
        "info",
        worst,
        f"worst over {len(values)} start(s) at ε = {eps:g}, δ = {dlt:g}: {reasons[i]}"
        if reasons
        else "not evaluated",
    )
