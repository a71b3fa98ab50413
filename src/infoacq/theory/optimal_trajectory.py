"""Exact estimators of the bounds' ingredients on a plan's trajectory (the exhaustive optimum
in ``infoacq verify``), each an :class:`~infoacq.theory.lipschitz.Estimate` with its evidence.

* :func:`estimate_lambda_Q` — ``λ_Q = λ_min(F̃ Q F̃ᵀ)`` (Lemma 3); 0 for every unknown-input
  problem;
* :func:`estimate_beta_star`, :func:`estimate_beta_d_star` — peak eigenvalues of ``Σ*_k`` and
  ``Σ^{d*}_{k−1}`` (Theorems 1 and 2);
* :func:`estimate_lambda_H_bar`, :func:`estimate_lambda_G_tilde_bar` — ``λ̄_H`` (Theorem 2) and
  ``λ̄_G̃`` (Lemma 6);
* :func:`estimate_gamma_d_star` — ``γ^{d*}``, with ``x^{d*}_N`` from the whole tree
  (:func:`input_optimal_leaf`).

See ``docs/research/certificate.md`` (section "Estimators") and ``docs/research/theory.md``.
"""

from __future__ import annotations

import math

import numpy as np

from .._validate import FloatArray
from ..errors import ModelError, PlanningError
from ..planning.exhaustive_search import EXHAUSTIVE_NODE_BUDGET, tree_size
from ..planning.layer import Layer
from ..planning.problem import PlanningProblem, TrackedTarget
from ..planning.result import Plan
from ..planning.tree import expand, log_det, root_layer
from . import filter_constants as _constants
from .bound_constants import gamma_of_distance
from .lipschitz import Estimate

__all__ = [
    "estimate_beta_d_star",
    "estimate_beta_star",
    "estimate_gamma_d_star",
    "estimate_lambda_G_tilde_bar",
    "estimate_lambda_H_bar",
    "estimate_lambda_Q",
    "input_optimal_leaf",
    "the_target",
]


def _fmt_point(x: FloatArray) -> str:
    return "(" + ", ".join(f"{float(v):.4g}" for v in x) + ")"


def the_target(problem: PlanningProblem) -> TrackedTarget:
    """The problem's one target: the theorems (and these estimates) are stated for one
    target planned along its predicted mean.

    Raises:
        ModelError: for several targets or target samples.
    """
    if problem.target_count != 1 or problem.blocks != 1:
        raise ModelError(
            "the theorems' constants are for one target without samples; got"
            f" {problem.target_count} target(s) and {problem.blocks} covariance blocks"
        )
    return problem.targets[0]


def _plan_C(problem: PlanningProblem, plan: Plan, k: int) -> FloatArray:
    """``C(x_k, y_k)`` along ``plan`` (``k = 1..N``)."""
    return np.asarray(
        problem.sensor.observation_matrix(plan.states[k], problem.target_means[0, k]), np.float64
    )


def _plan_R(problem: PlanningProblem, plan: Plan, k: int) -> FloatArray:
    """``R(x_k, y_k)`` along ``plan`` (``k = 1..N``)."""
    return np.asarray(
        problem.sensor.noise_covariance(plan.states[k], problem.target_means[0, k]), np.float64
    )


def estimate_lambda_Q(problem: PlanningProblem, plan: Plan) -> Estimate:
    """``λ_Q = min_k λ_min(F̃_k Q_{k−1} F̃_kᵀ)`` along ``plan`` (Lemma 3, Theorem 1).

    Uses :func:`infoacq.theory.filter_constants.lambda_Q_of_filter` at
    ``(Σ_{k−1}, R(x_k, y_k))`` for ``k = 1..N``; with ``filter="kalman"`` the filter has no
    input estimate, and ``G`` is taken with no columns (the Kalman gain, the setting of
    Atanasov et al. 2014).
    """
    vals = []
    for k in range(1, plan.horizon + 1):
        A, G, Q = the_target(problem).model.matrices(problem.k0 + k - 1)
        if problem.filter == "kalman":
            G = G[:, :0]
        C = _plan_C(problem, plan, k)
        vals.append(
            _constants.lambda_Q_of_filter(
                plan.covariances[k - 1, 0], A, G, C, Q, _plan_R(problem, plan, k)
            )
        )
    lq = float(min(vals))
    why = (
        "structural for the unknown-input filter: F̃ G = 0 since M C G = I"
        if lq == 0.0 and problem.filter == "uif"
        else "positive: no unknown input in the filter"
        if lq > 0
        else "zero"
    )
    return Estimate(
        "λ_Q",
        lq,
        f"min over k = 1..{plan.horizon} of λ_min(F̃QF̃ᵀ) along the {plan.method} trajectory"
        f" (bounds.lambda_Q_of_filter): {lq:.3g}, {why}",
    )


def estimate_beta_star(plan: Plan) -> Estimate:
    """``β* = max_{k=1..N} λ_max(Σ*_k)`` on the (optimal) trajectory ``plan`` (Theorem 1)."""
    lam = np.linalg.eigvalsh(plan.covariances[1:, 0])[:, -1]
    k = int(np.argmax(lam)) + 1
    return Estimate(
        "β*",
        float(lam[k - 1]),
        f"peak eigenvalue of Σ_k, k = 1..{plan.horizon}, on the {plan.method} trajectory"
        f" (at k = {k})",
    )


def estimate_beta_d_star(plan: Plan) -> Estimate:
    """``β^{d*} = max_{k=1..N} λ_max(Σ^{d*}_{k−1})`` on ``plan`` (Theorem 2)."""
    Sd = plan.input_covariances[:, 0]
    if not np.all(np.isfinite(Sd)):
        return Estimate("β^{d*}", math.nan, "no input covariances (the filter ignores d)")
    lam = np.linalg.eigvalsh(Sd)[:, -1]
    k = int(np.argmax(lam))
    return Estimate(
        "β^{d*}",
        float(lam[k]),
        f"peak eigenvalue of Σᵈ_k, k = 0..{plan.horizon - 1}, on the {plan.method} trajectory"
        f" (at k = {k})",
    )


def estimate_lambda_H_bar(problem: PlanningProblem, plan: Plan) -> Estimate:
    """``λ̄_H = λ_max(G_{N−1}ᵀ H_N G_{N−1})`` at ``x*_N`` (Theorem 2), via
    :func:`infoacq.theory.filter_constants.lambda_H_bar_of_sensor`."""
    N = plan.horizon
    _, G, _ = the_target(problem).model.matrices(problem.k0 + N - 1)
    v = _constants.lambda_H_bar_of_sensor(G, _plan_C(problem, plan, N), _plan_R(problem, plan, N))
    return Estimate(
        "λ̄_H",
        float(v),
        f"λ_max(Gᵀ Cᵀ R⁻¹ C G) at x_N = {_fmt_point(plan.states[N])} of the {plan.method}"
        " trajectory",
    )


def estimate_lambda_G_tilde_bar(problem: PlanningProblem, plan: Plan) -> Estimate:
    """``λ̄_G̃ = max_k λ_max(G_{k−1}ᵀ H_k A_{k−1} A_{k−1}ᵀ H_k G_{k−1})`` along ``plan``
    (Lemma 6), via :func:`infoacq.theory.filter_constants.lambda_G_tilde_bar_of_sensor`."""
    vals = []
    for k in range(1, plan.horizon + 1):
        A, G, _ = the_target(problem).model.matrices(problem.k0 + k - 1)
        vals.append(
            _constants.lambda_G_tilde_bar_of_sensor(
                A, G, _plan_C(problem, plan, k), _plan_R(problem, plan, k)
            )
        )
    k = int(np.argmax(vals)) + 1
    return Estimate(
        "λ̄_G̃",
        float(max(vals)),
        f"max over k = 1..{plan.horizon} of λ_max(GᵀHAAᵀHG) on the {plan.method} trajectory"
        f" (at k = {k})",
    )


def input_optimal_leaf(
    problem: PlanningProblem, *, node_budget: int = EXHAUSTIVE_NODE_BUDGET
) -> tuple[FloatArray, float]:
    """The leaf minimising ``log det Σᵈ_{N−1}`` over every control sequence.

    Expands the whole tree with the planners' engine (identical nodes merged before the last
    layer, where ``Σᵈ_{N−1}`` depends on ``Σ_{N−1}`` and so must not be merged by ``Σ_N``).

    Returns:
        ``(x^{d*}_N, log det Σ^{d*}_{N−1})``.

    Raises:
        PlanningError: if the tree exceeds ``node_budget`` nodes.
        ModelError: with ``filter="kalman"`` (no input covariance).
    """
    if problem.filter != "uif":
        raise ModelError("the input covariance needs filter='uif'; the Kalman map ignores d")
    m = int(problem.representative_controls.shape[0])
    need = tree_size(m, problem.horizon)
    if need > node_budget:
        raise PlanningError(
            f"the full tree has up to {need:,} nodes, more than node_budget={node_budget:,};"
            " pass a larger node_budget or a shorter horizon"
        )
    layer: Layer = root_layer(problem)
    for k in range(1, problem.horizon + 1):
        layer = expand(problem, layer, k, merge=k < problem.horizon)
    J = np.mean(log_det(layer.Sigma_input), axis=-1)  # one block: the path of the means
    i = int(np.argmin(J))
    return layer.states[i], float(J[i])


def estimate_gamma_d_star(problem: PlanningProblem, plan: Plan, L_m: float) -> Estimate:
    """``γ^{d*} = (1 + L_m d_X(x*_N, x^{d*}_N))⁻¹`` (Theorem 2).

    ``x*_N`` is the last state of ``plan`` (the state-optimal trajectory) and ``x^{d*}_N`` the
    sensor state of the leaf minimising ``log det Σᵈ_{N−1}`` (:func:`input_optimal_leaf`).
    ``L_m = inf`` gives ``γ^{d*} = 0`` unless the two states coincide.
    """
    xd, Jd = input_optimal_leaf(problem)
    d = float(np.asarray(problem.robot.distance(plan.states[-1], xd)))
    if d == 0.0:
        g = 1.0
    elif math.isinf(L_m):
        g = 0.0
    else:
        g = gamma_of_distance(L_m, d)
    return Estimate(
        "γ^{d*}",
        g,
        f"d(x*_N, x^d*_N) = {d:.4g} (x^d*_N = {_fmt_point(xd)} minimises log det Σᵈ_(N-1) ="
        f" {Jd:.4g} over the whole tree), L_m = {L_m:.4g}",
    )
