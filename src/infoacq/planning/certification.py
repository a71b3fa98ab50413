"""An optimality certificate: a lower bound on the optimal planning cost ``J*``.

Every plan ``σ`` of a :class:`~infoacq.planning.PlanningProblem` has cost ``J(σ) >= J*``; a
lower bound ``J_lb <= J*`` turns this into a certificate: ``J(σ) − J_lb >= J(σ) − J*``, the
true suboptimality. :func:`certify` stores the bound in :attr:`Plan.lower_bound`, so that
:attr:`Plan.gap_certificate` is a guaranteed upper bound on how far the plan is from optimal
— for any planner, with or without pruning, whatever the paper's constants are (the
Theorem 1/2 bounds are ``+inf`` for the unknown-input filter, see ``docs/theory.md``).

**Construction (relaxation of the measurement information).** In information form the
unknown-input filter's covariance map (eq. ``neat_update``, paper appendix) is

    ρ(Σ)⁻¹ = S(Π) + H,   Π = (A Σ Aᵀ + Q)⁻¹,   S(Π) = Π − Π G (Gᵀ Π G)⁻¹ Gᵀ Π,   H = Cᵀ R⁻¹ C.

1. ``Σ ↦ Π`` is order-reversing (``Σ ↦ A Σ Aᵀ + Q`` is monotone, inversion reverses order).
2. ``S`` is monotone: ``vᵀ S(Π) v = min_w (v + G w)ᵀ Π (v + G w)`` (the minimiser is
   ``w = −(GᵀΠG)⁻¹GᵀΠv``), a pointwise minimum of functions that are increasing in ``Π``.
3. ``H`` enters additively, so ``ρ(Σ)⁻¹`` is increasing in ``H``; with 1–2 it is decreasing
   in ``Σ``. Hence ``ρ`` is monotone in ``Σ`` (Lemma 1) and *decreasing* in ``H``: if
   ``Σ' ⪯ Σ`` and ``H' ⪰ H`` then ``ρ_{H'}(Σ') ⪯ ρ_H(Σ)``.

Let ``X_k`` be the set of robot states reachable at depth ``k`` (exactly, by breadth-first
search over the representative controls) and let ``H̄_k ⪰ H_k(x)`` for every ``x ∈ X_k``,
where ``H_k(x) = Cᵀ R(x, y_k)⁻¹ C`` is evaluated at the predicted target mean ``y_k`` exactly
as the planners evaluate it. Define ``Σ^lb_0 = Σ_0`` and ``Σ^lb_k = ρ_{H̄_k}(Σ^lb_{k−1})``. For
any control sequence ``σ`` with states ``x_k ∈ X_k``, induction with 3 gives
``Σ^lb_k ⪯ Σ_k(σ)`` for all ``k``; ``log det`` is monotone, so
``log det Σ^lb_N <= log det Σ_N(σ)`` for every ``σ``, i.e. ``log det Σ^lb_N <= J*``.

* ``cost="state+input"`` (eq. ``problem1``): ``ρᵈ(Σ)⁻¹ = Gᵀ (Π − Π (Π + H)⁻¹ Π) G``. The
  matrix ``Π − Π(Π + H)⁻¹Π = Cᵀ R̃⁻¹ C`` is the parallel sum ``(Π⁻¹ + H⁻¹)⁻¹`` (its limit when
  ``H`` is singular), increasing in ``Π`` and in ``H``; so ``ρᵈ`` is monotone in ``Σ`` and
  decreasing in ``H``, and ``Σᵈ_{N−1}(σ) ⪰ ρᵈ_{H̄_N}(Σ^lb_{N−1})``. Both terms of
  ``J = log det Σ_N + log det Σᵈ_{N−1}`` are bounded below for every ``σ``, hence their sum.
* ``filter="kalman"``: the Riccati map ``ρ(Σ) = ((A Σ Aᵀ + Q)⁻¹ + H)⁻¹`` has the same two
  monotonicities (drop ``S``, i.e. use ``S(Π) = Π``).

**H̄_k.** The sensor protocol has a state-independent ``C``. When every noise covariance at
the reachable states is a scalar multiple of one matrix, ``R(x) = r(x) R₀`` (the paper's
range sensor, ``R = r I``), every ``H(x) = H₀ / r(x)`` and the least upper bound
``H̄ = H₀ / min_x r(x)`` is used: the information of the *best* reachable state, i.e. the
planner's own ``(C, R)`` at that state. Otherwise two valid common upper bounds are formed
and the one of smaller trace is used: ``λ I`` with ``λ = max_x λ_max(H(x))``, and ``c M``
with ``M`` the mean of the ``H(x)`` (plus a ``1e-12`` relative ridge, so ``M ≻ 0``) and
``c = max_x λ_max(M^{-1/2} H(x) M^{-1/2})``. Either is an upper bound of every ``H(x)`` by
construction; the propagation then uses the equivalent sensor ``C̄ = H̄^{1/2}``, ``R̄ = I``
(``C̄ᵀ R̄⁻¹ C̄ = H̄``), so that the project's own covariance maps compute ``Σ^lb``.

**Tightening (depth).** With ``depth = t`` the exact search tree is expanded for the first
``t`` layers (the planners' engine, identical nodes merged). ``J* = min`` over the depth-``t``
nodes of the optimal cost of the remaining problem from that node, and each of those is
bounded below by the relaxation started at the node's ``(x_t, Σ_t)``; so the minimum over
nodes of their relaxed bounds is a valid lower bound. It never decreases with ``t`` in the
scalar-multiple case (the reachable sets from a node are subsets of those from the root, and
``Σ_t ⪰ Σ^lb_t``), and equals ``J*`` at ``t = N``.

**Round-off.** The argument is exact in real arithmetic; the floating-point maps differ from
it by round-off. The reported bound subtracts :data:`ROUNDOFF_ALLOWANCE` ``· (1 + |J_lb|)``,
far above the measured round-off (``docs/certificate.md``) and far below any gap of interest.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from .._validate import FloatArray
from ..errors import ModelError, PlanningError
from ..models.robot import MotionModel
from .problem import Plan, PlanningProblem
from .tree import Layer, expand, node_cost, root_layer

__all__ = [
    "CERTIFICATE_NODE_BUDGET",
    "DEFAULT_MAX_STATES",
    "ROUNDOFF_ALLOWANCE",
    "Certificate",
    "EquivalentSensor",
    "certificate",
    "certify",
    "check_certifiable",
    "information_matrices",
    "information_upper_bound",
    "optimal_cost_lower_bound",
    "reachable_states",
    "relaxed_cost",
    "step_sensor_bounds",
]

#: Relative round-off allowance subtracted from the bound (see the module docstring).
ROUNDOFF_ALLOWANCE = 1e-9
#: Default limit on the number of distinct robot states in one reachable layer.
DEFAULT_MAX_STATES = 2_000_000
#: Default limit on the number of tree nodes expanded for ``depth > 0``.
CERTIFICATE_NODE_BUDGET = 500_000
#: Relative tolerance of the scalar-multiple test ``R(x) = r(x) R₀``.
_SCALAR_RTOL = 1e-12
#: Ridge added to the mean information ``M`` (relative to the largest ``λ_max(H)``).
_RANGE_RTOL = 1e-12

BoundKind = Literal["scalar", "common"]


# --------------------------------------------------------------------------------------------
# Pure functions over batched arrays
# --------------------------------------------------------------------------------------------


def _sym(X: FloatArray) -> FloatArray:
    return 0.5 * (X + np.swapaxes(X, -1, -2))


def information_matrices(C: FloatArray, R: FloatArray) -> FloatArray:
    """``H = Cᵀ R⁻¹ C`` for a batch of noise covariances.

    Args:
        C: ``(p, n)`` observation matrix.
        R: ``(..., p, p)`` positive definite noise covariances.

    Returns:
        ``(..., n, n)`` measurement information matrices.
    """
    C = np.asarray(C, dtype=np.float64)
    R = np.asarray(R, dtype=np.float64)
    RiC = np.linalg.solve(R, np.broadcast_to(C, (*R.shape[:-2], *C.shape)))
    return _sym(np.swapaxes(C, -1, -2) @ RiC)


def _scalar_multiples(R: FloatArray) -> tuple[int, FloatArray] | None:
    """If every ``R[i] = r_i R[j]`` for the ``j`` of smallest trace, ``(j, r)``; else None."""
    tr = np.trace(R, axis1=-2, axis2=-1)
    j = int(np.argmin(tr))
    ref = R[j]
    r = tr / tr[j]
    err = np.max(np.abs(R - r[:, None, None] * ref), axis=(-2, -1))
    scale = np.max(np.abs(R), axis=(-2, -1))
    if np.all(err <= _SCALAR_RTOL * scale):
        return j, r
    return None


def information_upper_bound(H: FloatArray) -> tuple[FloatArray, str]:
    """A common upper bound ``H̄ ⪰ H[i]`` of a batch of information matrices.

    The smaller-trace of two valid bounds (module docstring): ``λ_max I`` with
    ``λ_max = max_i λ_max(H[i])``, and ``c M`` with ``M = mean_i H[i] + τ I`` (``τ`` a
    ``1e-12`` fraction of ``λ_max``, so ``M ≻ 0``) and ``c = max_i λ_max(M^{-1/2} H[i] M^{-1/2})``;
    both dominate every ``H[i]`` by construction.

    Args:
        H: ``(L, n, n)`` positive semi-definite matrices, ``L >= 1``.

    Returns:
        ``(H̄, description)``; ``H̄`` is ``(n, n)``.
    """
    H = _sym(np.asarray(H, dtype=np.float64))
    n = H.shape[-1]
    lam = float(np.max(np.linalg.eigvalsh(H)[:, -1]))
    best = lam * np.eye(n)
    how = f"λ_max I (λ_max = {lam:.6g})"
    M = _sym(np.mean(H, axis=0))
    # M + τ I ≻ 0 makes the generalised eigenvalue problem well posed; every H[i] ⪯ c (M + τ I)
    # holds by the definition of c, whatever round-off put into the null space of M.
    M = M + _RANGE_RTOL * max(lam, np.finfo(float).tiny) * np.eye(n)
    L = np.linalg.cholesky(M)
    Linv = np.linalg.inv(L)
    W = _sym(Linv[None] @ H @ Linv.T[None])  # L⁻¹ H[i] L⁻ᵀ
    c = float(np.max(np.linalg.eigvalsh(W)[:, -1]))
    if c * float(np.trace(M)) < float(np.trace(best)):
        best = c * M
        how = f"c·mean(H) (c = {c:.6g})"
    return _sym(best), how


def _sqrt_factor(Hbar: FloatArray) -> FloatArray:
    """``C̄`` with ``C̄ᵀ C̄ = H̄`` (``(..., n, n)``; negative round-off eigenvalues clipped)."""
    w, V = np.linalg.eigh(_sym(Hbar))
    return np.sqrt(np.clip(w, 0.0, None))[..., :, None] * np.swapaxes(V, -1, -2)


@dataclass(frozen=True, eq=False)
class EquivalentSensor:
    """``(C̄_k, R̄_k)`` with ``C̄ᵀ R̄⁻¹ C̄ ⪰ H_k(x)`` for every reachable ``x`` at each step.

    Attributes:
        C: ``(..., K, p̄, n)`` observation matrices, one per step (and per start node).
        R: ``(..., K, p̄, p̄)`` noise covariances.
        kind: ``"scalar"`` when every step used the least upper bound of scalar multiples
            (``C̄ = C``, ``R̄`` the sensor's own ``R`` at the best state), else ``"common"``
            (``C̄ = H̄^{1/2}``, ``R̄ = I``).
        reachable: ``(..., K)`` number of distinct reachable robot states per step.
        notes: per step, how ``H̄`` was formed (for the root only).
    """

    C: FloatArray
    R: FloatArray
    kind: BoundKind
    reachable: np.ndarray
    notes: tuple[str, ...] = ()


# --------------------------------------------------------------------------------------------
# Reachable sets and per-step information bounds
# --------------------------------------------------------------------------------------------


def _unique_rows(X: FloatArray) -> FloatArray:
    """Distinct rows (exact equality; ``-0.0`` and ``0.0`` identified), in lexicographic order.

    A lexicographic sort over columns and a comparison of neighbours: much faster than
    ``np.unique(axis=0)``, which sorts the rows as opaque byte strings.
    """
    X = np.asarray(X, dtype=np.float64) + 0.0
    if X.shape[0] <= 1:
        return X.copy()
    order = np.lexsort(X.T[::-1])
    S = X[order]
    keep = np.empty(S.shape[0], dtype=bool)
    keep[0] = True
    np.any(S[1:] != S[:-1], axis=1, out=keep[1:])
    return S[keep]


def reachable_states(
    robot: MotionModel,
    x0: FloatArray,
    steps: int,
    *,
    max_states: int = DEFAULT_MAX_STATES,
) -> list[FloatArray]:
    """The exact sets of robot states reachable after ``1..steps`` controls.

    Breadth-first search from ``x0`` over the robot's representative controls (one per class
    of controls with identical successors), de-duplicating equal states exactly.

    Args:
        robot: the motion model.
        x0: ``(n_x,)`` the start state.
        steps: how many steps.
        max_states: refuse a layer with more distinct states than this.

    Returns:
        ``[X_1, ..., X_steps]``, ``X_k`` of shape ``(S_k, n_x)``.

    Raises:
        PlanningError: if a layer exceeds ``max_states``.
    """
    x = np.asarray(x0, dtype=np.float64)[None]
    reps = np.unique(np.asarray(robot.control_representatives, dtype=np.intp))
    out: list[FloatArray] = []
    for k in range(1, int(steps) + 1):
        succ = robot.step(x)[:, reps].reshape(-1, x.shape[-1])
        x = _unique_rows(succ)
        if x.shape[0] > max_states:
            raise PlanningError(
                f"the reachable set at step {k} has {x.shape[0]:,} distinct robot states,"
                f" more than max_states={max_states:,}; pass a larger max_states or a shorter"
                " horizon"
            )
        out.append(x)
    return out


def _step_bound(
    problem: PlanningProblem, states: FloatArray, k: int
) -> tuple[BoundKind, FloatArray, FloatArray, str]:
    """``(kind, C̄, R̄, note)`` for the reachable states ``states`` at depth ``k``."""
    C = np.asarray(problem.sensor.C, dtype=np.float64)
    R = np.asarray(problem.sensor.noise_covariance(states, problem.target_means[k]), np.float64)
    R = np.broadcast_to(R, (states.shape[0], *R.shape[-2:]))
    sm = _scalar_multiples(R)
    if sm is not None:
        j, r = sm
        note = (
            f"R = r(x) R₀ at all {states.shape[0]} reachable states; best r/r_worst ="
            f" {1.0 / float(np.max(r)):.3g}"
        )
        return "scalar", C, np.array(R[j]), note
    Hbar, how = information_upper_bound(information_matrices(C, R))
    return "common", _sqrt_factor(Hbar), np.eye(Hbar.shape[-1]), f"H̄ = {how}"


def step_sensor_bounds(
    problem: PlanningProblem,
    x_start: FloatArray | None = None,
    k_start: int = 0,
    *,
    max_states: int = DEFAULT_MAX_STATES,
) -> EquivalentSensor:
    """Equivalent sensors ``(C̄_k, R̄_k)``, ``k = k_start+1..N``, from the robot state
    ``x_start`` at depth ``k_start`` (default: the problem's start).

    ``C̄_kᵀ R̄_k⁻¹ C̄_k ⪰ H_k(x)`` for every robot state ``x`` reachable at depth ``k`` from
    ``x_start``, ``H_k(x) = Cᵀ R(x, y_k)⁻¹ C`` (module docstring).
    """
    x0 = problem.x0 if x_start is None else x_start
    layers = reachable_states(
        problem.robot, x0, problem.horizon - k_start, max_states=max_states
    )
    parts = [_step_bound(problem, X, k_start + i + 1) for i, X in enumerate(layers)]
    counts = np.array([X.shape[0] for X in layers], dtype=np.intp)
    notes = tuple(p[3] for p in parts)
    if all(p[0] == "scalar" for p in parts):
        return EquivalentSensor(
            np.stack([p[1] for p in parts]), np.stack([p[2] for p in parts]), "scalar",
            counts, notes,
        )
    return _as_common(parts, counts, notes)


def _as_common(
    parts: list[tuple[BoundKind, FloatArray, FloatArray, str]], counts: np.ndarray,
    notes: tuple[str, ...],
) -> EquivalentSensor:
    """Every step in the ``"common"`` form ``C̄ = H̄^{1/2}``, ``R̄ = I`` (same ``H̄``)."""
    Cs = []
    for _, Cb, Rb, _ in parts:
        Hb = information_matrices(Cb, Rb[None])[0]
        Cs.append(_sqrt_factor(Hb))
    C = np.stack(Cs)
    R = np.broadcast_to(np.eye(C.shape[-1]), C.shape).copy()
    return EquivalentSensor(C, R, "common", counts, notes)


# --------------------------------------------------------------------------------------------
# Propagation
# --------------------------------------------------------------------------------------------


def relaxed_cost(
    problem: PlanningProblem,
    Sigma: FloatArray,
    C_bar: FloatArray,
    R_bar: FloatArray,
    k_start: int = 0,
) -> FloatArray:
    """The problem's cost after propagating ``Σ`` with the given sensors for every step.

    Runs the problem's own covariance map (``ρ``, ``ρᵈ`` or the Riccati map) with
    ``(C̄_k, R̄_k)`` at steps ``k = k_start+1..N`` and returns the problem's leaf cost
    (``log det Σ_N``, plus ``log det Σᵈ_{N−1}`` for ``cost="state+input"``). When
    ``C̄_kᵀ R̄_k⁻¹ C̄_k ⪰ H_k(x)`` for every reachable ``x`` (as from
    :func:`step_sensor_bounds`), this is a lower bound on the cost of every plan from
    ``(x, Σ)`` at depth ``k_start``; with other sensors it is just a number (the tests use
    this to show the bound fails when ``H̄`` is not an upper bound).

    Args:
        problem: the planning problem.
        Sigma: ``(B, n, n)`` covariances at depth ``k_start``.
        C_bar: ``(K, p̄, n)`` or ``(B, K, p̄, n)`` with ``K = N − k_start``.
        R_bar: ``(K, p̄, p̄)`` or ``(B, K, p̄, p̄)``.
        k_start: the depth of ``Sigma``.

    Returns:
        ``(B,)`` costs.
    """
    S = np.asarray(Sigma, dtype=np.float64)
    K = problem.horizon - k_start
    if K < 1:
        raise ModelError(f"k_start must be < horizon {problem.horizon}; got {k_start}")
    Cb = np.asarray(C_bar, dtype=np.float64)
    Rb = np.asarray(R_bar, dtype=np.float64)
    if Cb.shape[-3] != K or Rb.shape[-3] != K:
        raise ModelError(
            f"C_bar and R_bar must hold one matrix per step ({K}); got {Cb.shape}, {Rb.shape}"
        )
    Sd = np.full((*S.shape[:-2], problem.n_d, problem.n_d), np.nan)
    for i in range(K):
        k = k_start + i + 1
        S, Sd = problem.covariance_map(S, Cb[..., i, :, :], Rb[..., i, :, :], problem.k0 + k - 1)
    return np.asarray(node_cost(problem, S, Sd), dtype=np.float64)


def _allowance(value: float) -> float:
    return value - ROUNDOFF_ALLOWANCE * (1.0 + abs(value)) if math.isfinite(value) else value


# --------------------------------------------------------------------------------------------
# The certificate
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Certificate:
    """A lower bound on ``J*`` and how it was obtained.

    Attributes:
        lower_bound: ``J_lb <= J*`` (round-off allowance subtracted).
        depth: exact tree layers expanded before relaxing.
        start_nodes: depth-``depth`` nodes whose relaxed bounds were minimised over.
        kind: ``"scalar"`` (least upper bound of scalar multiples, exact at each step) or
            ``"common"`` (a common upper bound, see :func:`information_upper_bound`).
        reachable: distinct reachable robot states per step ``1..N`` from the root.
        notes: per step from the root, how ``H̄_k`` was formed.
    """

    lower_bound: float
    depth: int
    start_nodes: int
    kind: str
    reachable: tuple[int, ...]
    notes: tuple[str, ...]

    def __float__(self) -> float:
        return self.lower_bound


def check_certifiable(problem: PlanningProblem) -> None:
    """Refuse a problem whose covariance map the certificate's proof does not cover.

    The proof (``docs/certificate.md``) needs a map that is monotone in ``Σ`` and in the
    sensor information; a map declares this with its ``certifiable`` class attribute.

    Raises:
        ModelError: naming the filter, if its map is not marked certifiable.
    """
    cmap = problem.covariance_map
    if not getattr(cmap, "certifiable", False):
        raise ModelError(
            f"the certificate does not apply to filter {problem.filter!r}: its covariance map"
            f" {type(cmap).__name__} is not marked certifiable (the lower bound needs a map"
            " that is monotone in Σ and in the sensor information); plan with certify=False"
        )


def _check_depth(problem: PlanningProblem, depth: int) -> int:
    if isinstance(depth, bool) or not isinstance(depth, int | np.integer) or depth < 0:
        raise ModelError(f"depth must be an integer >= 0; got {depth!r}")
    return min(int(depth), problem.horizon)


def certificate(
    problem: PlanningProblem,
    depth: int = 0,
    *,
    max_states: int = DEFAULT_MAX_STATES,
    node_budget: int = CERTIFICATE_NODE_BUDGET,
) -> Certificate:
    """A lower bound on the optimal cost of ``problem``, with its provenance.

    Args:
        problem: the planning problem (any cost and filter).
        depth: exact tree layers to expand first (``0``: relax from the root; ``N``: the
            exhaustive optimum). The bound is valid for every depth.
        max_states: limit on distinct reachable robot states per layer.
        node_budget: limit on the tree nodes expanded for ``depth > 0``.

    Returns:
        A :class:`Certificate`.

    Raises:
        ModelError: on a negative or non-integer ``depth``.
        PlanningError: if a limit is exceeded.
    """
    check_certifiable(problem)
    t = _check_depth(problem, depth)
    root = step_sensor_bounds(problem, max_states=max_states)
    layer: Layer = root_layer(problem)
    m = int(problem.representative_controls.shape[0])
    expanded = 0
    for k in range(1, t + 1):
        expanded += len(layer) * m
        if expanded > node_budget:
            raise PlanningError(
                f"certificate depth {t} needs more than node_budget={node_budget:,} tree nodes"
                f" (at layer {k}); pass a smaller depth or a larger node_budget"
            )
        layer = expand(problem, layer, k, merge=True)
    if t == problem.horizon:  # the whole tree: the exact optimum
        value = float(np.min(layer.cost))
    elif t == 0:
        value = float(relaxed_cost(problem, problem.Sigma0[None], root.C, root.R)[0])
    else:
        value = _relaxed_from_layer(problem, layer, t, max_states)
    return Certificate(
        lower_bound=_allowance(value),
        depth=t,
        start_nodes=len(layer),
        kind=root.kind,
        reachable=tuple(int(c) for c in root.reachable),
        notes=root.notes,
    )


def _relaxed_from_layer(
    problem: PlanningProblem, layer: Layer, t: int, max_states: int
) -> float:
    """``min`` over the nodes of ``layer`` (depth ``t``) of their relaxed bounds."""
    states, group = np.unique(layer.states + 0.0, axis=0, return_inverse=True)
    group = np.asarray(group).reshape(-1)
    sensors = [step_sensor_bounds(problem, x, t, max_states=max_states) for x in states]
    if all(s.kind == "scalar" for s in sensors):
        C = np.stack([s.C for s in sensors])
        R = np.stack([s.R for s in sensors])
    else:
        common = [
            s if s.kind == "common" else _as_common(
                [("scalar", s.C[i], s.R[i], "") for i in range(s.C.shape[0])], s.reachable, ()
            )
            for s in sensors
        ]
        C = np.stack([s.C for s in common])
        R = np.stack([s.R for s in common])
    costs = relaxed_cost(problem, layer.Sigma, C[group], R[group], k_start=t)
    return float(np.min(costs))


def optimal_cost_lower_bound(problem: PlanningProblem, depth: int = 0) -> float:
    """A lower bound on the optimal cost ``J*`` of ``problem`` (see the module docstring).

    Args:
        problem: the planning problem (``cost`` ``"state"`` or ``"state+input"``, filter
            ``"uif"`` or ``"kalman"``).
        depth: exact tree layers expanded before relaxing (tighter, ``m^depth`` times the
            work; ``depth >= N`` gives the exhaustive optimum).

    Returns:
        ``J_lb <= J*``.
    """
    return certificate(problem, depth).lower_bound


def certify(plan: Plan, problem: PlanningProblem, depth: int = 0) -> Plan:
    """``plan`` with :attr:`Plan.lower_bound` set to a lower bound on the optimal cost.

    :attr:`Plan.gap_certificate` (``cost − lower_bound``) is then an upper bound on the
    plan's true suboptimality ``cost − J*``.

    Args:
        plan: a plan of ``problem`` (any planner).
        problem: the problem it was planned for.
        depth: see :func:`optimal_cost_lower_bound`.

    Raises:
        ModelError: if the plan's horizon differs from the problem's.
    """
    if plan.horizon != problem.horizon:
        raise ModelError(
            f"the plan has horizon {plan.horizon} but the problem has {problem.horizon};"
            " certify a plan with the problem it was planned for"
        )
    return dataclasses.replace(plan, lower_bound=optimal_cost_lower_bound(problem, depth))
