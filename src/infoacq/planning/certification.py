"""An optimality certificate: a lower bound ``J_lb <= J*`` on the optimal planning cost.

Every plan ``σ`` has ``J(σ) >= J*``, so ``J(σ) − J_lb`` bounds its true suboptimality:
:func:`certify` stores ``J_lb`` in :attr:`Plan.lower_bound` and
:attr:`Plan.gap_certificate` is that bound, for any planner (the paper's Theorem 1/2 bounds
are ``+inf`` with an unknown input, ``docs/research/theory.md``).

The bound relaxes the measurement information: the covariance maps (eq. ``neat_update``, the
Kalman and IMM Riccati maps) are monotone in ``Σ`` and decreasing in ``H = Cᵀ R⁻¹ C``, so
propagating ``Σ_0`` with an upper bound ``H̄_k`` of the information at every robot state
reachable at depth ``k`` bounds every plan's covariance from below. Options: an exact tree of
``depth`` layers first (tighter), a work budget past which the sensor's information ceiling
replaces the reachable sets, the mean over sampled target trajectories, and a round-off
allowance (:data:`ROUNDOFF_ALLOWANCE`). The proofs, the choice of ``H̄_k``, the budget rule
and the measured tightness are in ``docs/research/certificate.md``.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, cast

import numpy as np

from .._validate import FloatArray, implements
from ..errors import ModelError, PlanningError
from ..models.sensor_protocol import InformationCeiling, ScalarNoise
from ..models.team import TeamRobot, TeamSensor
from .execution import DEFAULT_EXECUTION, ExecutionOptions, check_execution
from .information_bounds import (
    BoundKind,
    EquivalentSensor,
    _scalar_multiples,
    _sqrt_factor,
    _sym,
    information_matrices,
    information_upper_bound,
    sensor_information_upper_bound,
)
from .layer import Layer
from .problem import PlanningProblem, TargetBlocks
from .reachable_sets import DEFAULT_MAX_STATES, reachable_prefix, reachable_states
from .result import Plan
from .tree import compiled_riccati, expand, root_blocks, root_layer

__all__ = [
    "CERTIFICATE_MIN_WORK",
    "CERTIFICATE_NODE_BUDGET",
    "CERTIFICATE_WORK_FACTOR",
    "DEFAULT_MAX_STATES",
    "ROUNDOFF_ALLOWANCE",
    "Certificate",
    "EquivalentSensor",
    "certificate",
    "certify",
    "check_certifiable",
    "default_work_budget",
    "information_matrices",
    "information_upper_bound",
    "optimal_cost_lower_bound",
    "reachable_states",
    "relaxed_cost",
    "step_sensor_bounds",
]

#: Relative round-off allowance subtracted from the bound (see the module docstring).
ROUNDOFF_ALLOWANCE = 1e-9
#: Default limit on the number of tree nodes expanded for ``depth > 0``.
CERTIFICATE_NODE_BUDGET = 500_000
#: :func:`certify`'s reachable-state budget per expanded node of the plan it certifies.
CERTIFICATE_WORK_FACTOR = 50
#: :func:`certify`'s smallest reachable-state budget (the paper's ``N = 5`` needs ~7 000).
CERTIFICATE_MIN_WORK = 20_000


class _NoCeilingError(Exception):
    """The work budget binds and the sensor has no information ceiling."""


@dataclass
class _Work:
    """The reachable-state budget shared by the relaxations of one certificate."""

    budget: int | None
    used: int = 0

    def remaining(self) -> int | None:
        return None if self.budget is None else max(self.budget - self.used, 0)


# --------------------------------------------------------------------------------------------
# Reachable sets and per-step information bounds
# --------------------------------------------------------------------------------------------


def _step_bound(
    C: FloatArray, R: FloatArray, multiples: tuple[int, float] | None
) -> tuple[BoundKind, FloatArray, FloatArray, str]:
    """``(kind, C̄, R̄, note)`` for the sensor at the reachable states of one depth.

    Args:
        C: ``(p, n)`` (shared by every state) or ``(S, p, n)`` observation matrices.
        R: ``(S, p, p)`` noise covariances at the ``S`` states.
        multiples: ``(j, max_i r_i)`` if ``R[i] = r_i R[j]`` for every ``i`` (else None).

    ``"scalar"`` needs one ``C`` shared by all the states; a ``C`` that varies with the state
    gives per-state information matrices and the ``"common"`` bound.
    """
    if C.ndim == 3:  # C varies with the state: per-state information matrices
        Hbar, how = sensor_information_upper_bound(C, R)
        return "common", _sqrt_factor(Hbar), np.eye(Hbar.shape[-1]), f"H̄ = {how}, C(x) varies"
    if multiples is not None:
        j, r_max = multiples
        note = (
            f"R = r(x) R₀ at all {R.shape[0]} reachable states; best r/r_worst = {1.0 / r_max:.3g}"
        )
        return "scalar", C, np.array(R[j]), note
    Hbar, how = sensor_information_upper_bound(C, R)
    return "common", _sqrt_factor(Hbar), np.eye(Hbar.shape[-1]), f"H̄ = {how}"


def target_paths(problem: PlanningProblem) -> FloatArray:
    """``(P, N + 1, n_y)`` target paths the planners evaluate the sensor along, one per
    covariance block, in block order: each target's samples, or its predicted means as one
    path."""
    return np.concatenate([part.paths for part in problem.target_blocks])


def _layer_bounds(
    problem: PlanningProblem, layers: Sequence[FloatArray], k_start: int, path: FloatArray
) -> list[tuple[BoundKind, FloatArray, FloatArray, str]]:
    """:func:`_step_bound` of each layer (depths ``k_start + 1, …``), with the sensor
    evaluated once over all layers at the states and each depth's target state on ``path``
    ``(N + 1, n_y)``."""
    counts = [X.shape[0] for X in layers]
    edges = list(itertools.pairwise(np.cumsum([0, *counts]).tolist()))
    states = np.concatenate(layers)
    means = path[k_start + 1 : k_start + 1 + len(layers)]
    targets = np.repeat(means, counts, axis=0)
    C_all = np.asarray(problem.sensor.observation_matrix(states, targets), dtype=np.float64)
    R_all = np.asarray(problem.sensor.noise_covariance(states, targets), dtype=np.float64)
    R_all = np.broadcast_to(R_all, (states.shape[0], *R_all.shape[-2:]))
    if C_all.ndim > 2:
        C_all = np.broadcast_to(C_all, (states.shape[0], *C_all.shape[-2:]))
    multiples = _scalar_multiples(R_all, edges)
    return [
        _step_bound(
            C_all if C_all.ndim == 2 else _shared_observation(C_all[lo:hi], hi - lo),
            R_all[lo:hi],
            sm,
        )
        for (lo, hi), sm in zip(edges, multiples, strict=True)
    ]


def _shared_observation(C: FloatArray, count: int) -> FloatArray:
    """``(p, n)`` if the observation matrices of ``count`` states are all equal, else them
    all as ``(count, p, n)``."""
    C = np.asarray(C, dtype=np.float64)
    if C.ndim == 2:
        return C
    C = np.broadcast_to(C, (count, *C.shape[-2:]))
    return np.array(C[0]) if bool(np.all(C[:1] == C)) else C


def step_sensor_bounds(
    problem: PlanningProblem,
    x_start: FloatArray | None = None,
    k_start: int = 0,
    *,
    max_states: int = DEFAULT_MAX_STATES,
    max_work: int | None = None,
    sample: int = 0,
) -> EquivalentSensor:
    """Equivalent sensors ``(C̄_k, R̄_k)``, ``k = k_start+1..N``, from the robot state
    ``x_start`` at depth ``k_start`` (default: the problem's start).

    ``C̄_kᵀ R̄_k⁻¹ C̄_k ⪰ H_k(x)`` for every robot state ``x`` reachable at depth ``k`` from
    ``x_start``, ``H_k(x) = Cᵀ R(x, y_k)⁻¹ C`` (module docstring), with ``y_k`` the
    predicted mean or, with target samples, ``target_samples[sample, k]``. The reachable
    sets are enumerated while their sizes sum to at most ``max_work`` (None: all of them);
    later steps use the sensor's information ceiling.

    Raises:
        PlanningError: if the budget binds and the sensor has no ``information_ceiling``.
        ModelError: if ``sample`` is not the index of a target path.
    """
    P = target_paths(problem).shape[0]
    if isinstance(sample, bool) or not isinstance(sample, int | np.integer) or not 0 <= sample < P:
        raise ModelError(f"sample must be an integer in [0, {P}) (a target path); got {sample!r}")
    try:
        return _step_sensor_bounds(problem, x_start, k_start, max_states, _Work(max_work))[
            int(sample)
        ]
    except _NoCeilingError as exc:
        raise PlanningError(str(exc)) from None


@dataclass(frozen=True)
class _RobotView:
    """What the sensor bounds read of a problem, for one robot of a team."""

    robot: Any
    sensor: Any
    x0: FloatArray
    horizon: int
    obstacles: Any
    target_blocks: tuple[TargetBlocks, ...]


def _team_sensor_bounds(
    problem: PlanningProblem,
    x_start: FloatArray | None,
    k_start: int,
    max_states: int,
    work: _Work,
) -> list[EquivalentSensor]:
    """:func:`_step_sensor_bounds` of a team: each robot's bound over its own reachable set,
    summed. The team's information at a joint state is ``Σ_r H_r(x_r)`` (``C`` stacked,
    ``R`` block-diagonal), and every joint state reachable at depth ``k`` has each ``x_r``
    in robot ``r``'s reachable set, so ``Σ_r H̄_r ⪰`` it (``docs/guide/teams.md``)."""
    team, sensor = problem.robot, problem.sensor
    assert isinstance(team, TeamRobot) and isinstance(sensor, TeamSensor)
    x0 = problem.x0 if x_start is None else x_start
    per_robot = [
        _step_sensor_bounds(
            cast(
                PlanningProblem,
                _RobotView(
                    robot,
                    sensor.sensors[r],
                    np.asarray(x0)[team.state_slices[r]],
                    problem.horizon,
                    problem.obstacles,
                    problem.target_blocks,
                ),
            ),
            None,
            k_start,
            max_states,
            work,
        )
        for r, robot in enumerate(team.robots)
    ]
    out = []
    for sensors in zip(*per_robot, strict=True):  # one path, every robot
        H = sum(information_matrices(s.C, s.R) for s in sensors)
        C = _sqrt_factor(np.asarray(H))
        R = np.broadcast_to(np.eye(C.shape[-1]), C.shape).copy()
        shortest = min(len(s.reachable) for s in sensors)  # the steps every robot enumerated
        counts = np.sum([s.reachable[:shortest] for s in sensors], axis=0).astype(np.intp)
        note = f"team: Σ of {team.size} robots' H̄ over their own reachable sets"
        out.append(EquivalentSensor(C, R, "common", counts, (note,) * C.shape[0]))
    return out


def _step_sensor_bounds(
    problem: PlanningProblem,
    x_start: FloatArray | None,
    k_start: int,
    max_states: int,
    work: _Work,
) -> list[EquivalentSensor]:
    """One :class:`EquivalentSensor` per target path (:func:`target_paths`); the reachable
    sets are enumerated once and shared by the paths (for a team, each robot's,
    :func:`_team_sensor_bounds`)."""
    if isinstance(problem.robot, TeamRobot) and isinstance(problem.sensor, TeamSensor):
        return _team_sensor_bounds(problem, x_start, k_start, max_states, work)
    x0 = problem.x0 if x_start is None else x_start
    steps = problem.horizon - k_start
    layers = reachable_prefix(
        problem.robot,
        x0,
        steps,
        max_states=max_states,
        max_work=work.remaining(),
        obstacles=problem.obstacles,
    )
    counts = np.array([X.shape[0] for X in layers], dtype=np.intp)
    work.used += int(counts.sum())
    paths = target_paths(problem)
    per_path: list[list[tuple[BoundKind, FloatArray, FloatArray, str]]]
    if not layers:
        per_path = [[] for _ in paths]
    else:
        scalar = _scalar_noise_bounds(problem, layers, k_start, paths)
        per_path = scalar or [_layer_bounds(problem, layers, k_start, path) for path in paths]
    return [
        _path_sensor(problem, parts, counts, k_start, steps, len(layers), path)
        for parts, path in zip(per_path, paths, strict=True)
    ]


def _scalar_noise_bounds(
    problem: PlanningProblem, layers: Sequence[FloatArray], k_start: int, paths: FloatArray
) -> list[list[tuple[BoundKind, FloatArray, FloatArray, str]]] | None:
    """The ``"scalar"`` bounds of every path and layer from the variances alone, for a
    :class:`~infoacq.models.sensor_protocol.ScalarNoise` sensor with a constant ``C``
    (``R(x, y) = r(x, y) R₀``: ``H̄ = Cᵀ C / min_x r`` is ``(C, r_min R₀)``, exactly what
    :func:`_step_bound` gives from the ``R`` matrices); None for other sensors."""
    if not implements(problem.sensor, ScalarNoise):
        return None
    sensor = cast(Any, problem.sensor)  # a SensorModel with ScalarNoise
    counts = [X.shape[0] for X in layers]
    states = np.concatenate(layers)
    depth = paths[:, k_start + 1 : k_start + 1 + len(layers)]
    C = np.asarray(sensor.observation_matrix(states, depth[0, 0]), dtype=np.float64)
    if C.ndim != 2:
        return None
    targets = np.repeat(depth, counts, axis=1)  # (P, S, n_y)
    r = np.asarray(sensor.variance(states[None], targets), dtype=np.float64)
    R0 = np.asarray(sensor.noise_shape, dtype=np.float64)
    starts = np.cumsum([0, *counts[:-1]])
    best = np.minimum.reduceat(r, starts, axis=1)  # (P, layers): the least variance
    worst = np.maximum.reduceat(r, starts, axis=1)
    return [
        [
            (
                "scalar",
                C,
                best[i, k] * R0,
                f"R = r(x) R₀ at all {counts[k]} reachable states; best r/r_worst ="
                f" {best[i, k] / worst[i, k]:.3g}",
            )
            for k in range(len(counts))
        ]
        for i in range(r.shape[0])
    ]


def _path_sensor(
    problem: PlanningProblem,
    parts: list[tuple[BoundKind, FloatArray, FloatArray, str]],
    counts: np.ndarray,
    k_start: int,
    steps: int,
    enumerated: int,
    path: FloatArray,
) -> EquivalentSensor:
    """The equivalent sensors of one target path: ``parts`` for the ``enumerated`` steps
    whose reachable sets were enumerated, the information ceiling for the rest."""
    if enumerated < steps:
        parts = parts + _ceiling_bounds(problem, k_start + enumerated, steps - enumerated, path)
    notes = tuple(p[3] for p in parts)
    if all(p[0] == "scalar" for p in parts):
        return EquivalentSensor(
            np.stack([p[1] for p in parts]),
            np.stack([p[2] for p in parts]),
            "scalar",
            counts,
            notes,
        )
    return _as_common(parts, counts, notes)


def _ceiling_bounds(
    problem: PlanningProblem, k_last: int, count: int, path: FloatArray
) -> list[tuple[BoundKind, FloatArray, FloatArray, str]]:
    """The ``"common"`` bounds ``H̄_k = information_ceiling(y_k)`` of steps
    ``k_last+1..k_last+count`` (valid for every robot state, so for every reachable one)."""
    sensor = cast(Any, problem.sensor)  # a SensorModel, maybe with these protocols
    if not implements(sensor, InformationCeiling):
        raise _NoCeilingError(
            f"not certified: the reachable sets after step {k_last} exceed the certificate's"
            f" work budget and sensor {type(sensor).__name__} has no information_ceiling(y)"
            " to bound the later steps; give it one, or pass a larger budget"
        )
    means = path[k_last + 1 : k_last + 1 + count]
    floor = getattr(sensor, "variance_floor", None)
    if implements(sensor, ScalarNoise) and floor is not None:
        C = np.asarray(sensor.observation_matrix(problem.x0, means[0]), dtype=np.float64)
        if C.ndim == 2:  # H̄ = Cᵀ C / r_floor as the scalar sensor (C, r_floor R₀)
            R = float(floor) * np.asarray(sensor.noise_shape, dtype=np.float64)
            note = "H̄ = Cᵀ C / r_floor, the information ceiling (past the work budget)"
            return [("scalar", C, R, note) for _ in range(count)]
    H = _sym(np.asarray(sensor.information_ceiling(means), dtype=np.float64))
    H = np.broadcast_to(H, (count, *H.shape[-2:]))
    eye = np.eye(H.shape[-1])
    return [
        ("common", _sqrt_factor(H[i]), eye, "H̄ = information ceiling (past the work budget)")
        for i in range(count)
    ]


def _as_common(
    parts: list[tuple[BoundKind, FloatArray, FloatArray, str]],
    counts: np.ndarray,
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
    *,
    execution: ExecutionOptions = DEFAULT_EXECUTION,
) -> FloatArray:
    """The problem's cost after propagating ``Σ`` with the given sensors for every step.

    Runs the problem's own covariance map (``ρ``, ``ρᵈ`` or the Riccati map) with
    ``(C̄_k, R̄_k)`` at steps ``k = k_start+1..N`` and returns the problem's leaf cost
    (``log det Σ_N``, plus ``log det Σᵈ_{N−1}`` for ``cost="state+input"``). When
    ``C̄_kᵀ R̄_k⁻¹ C̄_k ⪰ H_k(x)`` for every reachable ``x`` (as from
    :func:`step_sensor_bounds`), this is a lower bound on the cost of every plan from
    ``(x, Σ)`` at depth ``k_start``; with other sensors it is just a number (the tests use
    this to show the bound fails when ``H̄`` is not an upper bound).

    ``Sigma`` holds nodes' blocks, ``(..., B, n, n)`` in the order of
    :attr:`PlanningProblem.block_slices`, and each target's blocks are propagated by that
    target's map (the cost of each block is returned;
    :meth:`~.objective.Objective.combine` weighs them).

    Args:
        problem: the planning problem.
        Sigma: ``(..., B, n, n)`` covariance blocks at depth ``k_start``.
        C_bar: ``(K, p̄, n)`` (every block) or ``(..., B, K, p̄, n)`` with ``K = N − k_start``.
        R_bar: ``(K, p̄, p̄)`` or ``(..., B, K, p̄, p̄)``.
        k_start: the depth of ``Sigma``.
        execution: the search's execution options (the Riccati kernel it runs).

    Returns:
        ``(..., B)`` costs.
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
    if S.ndim < 3 or S.shape[-3] != problem.blocks:
        raise ModelError(
            f"Sigma must hold the {problem.blocks} blocks of a node of this problem,"
            f" (..., {problem.blocks}, n, n); got {S.shape}"
        )
    lead = S.shape[:-2]
    out = np.empty(lead)
    for part in problem.target_blocks:
        sl = part.slice
        S_t = S[..., sl, :, :]
        out[..., sl] = _propagated_cost(
            problem,
            part,
            S_t.reshape(-1, *S.shape[-2:]),
            _blocks_of(Cb, lead, sl),
            _blocks_of(Rb, lead, sl),
            k_start,
            execution,
        ).reshape(S_t.shape[:-2])
    return out


def _blocks_of(M: FloatArray, lead: tuple[int, ...], sl: slice) -> FloatArray:
    """Per-step matrices ``(K, ·, ·)`` shared by every block as they are, or those of blocks
    ``sl`` of per-block ``(..., B, K, ·, ·)`` flattened to ``(P, K, ·, ·)``."""
    if M.ndim == 3:
        return M
    M = np.broadcast_to(M, (*lead, *M.shape[-3:]))
    return M[..., sl, :, :, :].reshape(-1, *M.shape[-3:])


def _propagated_cost(
    problem: PlanningProblem,
    part: TargetBlocks,
    S: FloatArray,
    Cb: FloatArray,
    Rb: FloatArray,
    k_start: int,
    execution: ExecutionOptions,
) -> FloatArray:
    """:func:`relaxed_cost` of one target's blocks ``S`` ``(P, n, n)`` with ``(C̄, R̄)``
    ``(P, K, ·, ·)`` (the map of its own model; with the compiled Riccati kernel,
    :func:`_compiled_propagated_cost`)."""
    fused = compiled_riccati(problem, part, execution)
    if fused is not None:
        return _compiled_propagated_cost(problem, fused, S, Cb, Rb, k_start)
    cmap = part.covariance_map
    Sd = np.full((*S.shape[:-2], problem.n_d, problem.n_d), np.nan)
    for i in range(problem.horizon - k_start):
        k = k_start + i + 1
        S, Sd = cmap(S, Cb[..., i, :, :], Rb[..., i, :, :], problem.k0 + k - 1)
    return np.asarray(problem.objective.block_cost(S, Sd), dtype=np.float64)


def _compiled_propagated_cost(
    problem: PlanningProblem,
    fused: Any,
    S: FloatArray,
    Cb: FloatArray,
    Rb: FloatArray,
    k_start: int,
) -> FloatArray:
    """:func:`_propagated_cost` of blocks ``S`` ``(B, n, n)`` with ``(C̄_k, R̄_k)`` of
    shapes ``(K, ·, ·)`` (all blocks) or ``(B, K, ·, ·)`` (per block), by the compiled kernel
    the search runs (``riccati_kernel="compiled"``, :class:`~.execution.ExecutionOptions`): the
    same map to round-off, and ``log det Σ_N`` from its Cholesky factor."""
    B, n = S.shape[0], S.shape[-1]
    parents = S[None]
    logdet: Any = None
    for i in range(problem.horizon - k_start):
        k = k_start + i + 1
        C = Cb[i] if Cb.ndim == 3 else Cb[None, :, i]
        R = np.broadcast_to(Rb[i] if Rb.ndim == 3 else Rb[:, i], (1, B, *Rb.shape[-2:]))
        parents, _, logdet = fused(parents, 1, C, R, problem.k0 + k - 1, compiled=True)
        parents = parents.reshape(1, B, n, n)
    return np.asarray(logdet, dtype=np.float64).reshape(B)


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
        reachable: distinct reachable robot states per step ``1..K`` from the root, for the
            steps whose reachable sets were enumerated (``K = N`` unless the work budget
            bound; the later steps use the sensor's information ceiling).
        notes: per step from the root, how ``H̄_k`` was formed.
        work: reachable robot states visited (over all the relaxations).
        work_budget: the budget on ``work`` (None: unbounded).
        reason: why ``lower_bound`` is NaN (empty when it is a bound).
    """

    lower_bound: float
    depth: int
    start_nodes: int
    kind: str
    reachable: tuple[int, ...]
    notes: tuple[str, ...]
    work: int = 0
    work_budget: int | None = None
    reason: str = ""

    def __float__(self) -> float:
        return self.lower_bound


def check_certifiable(problem: PlanningProblem) -> None:
    """Refuse a problem whose covariance map the certificate's proof does not cover.

    The proof (``docs/research/certificate.md``) needs a map that is monotone in ``Σ`` and in the
    sensor information; a map declares this with its ``certifiable`` class attribute.

    Raises:
        ModelError: naming the filter, if its map is not marked certifiable.
    """
    cmap = problem.target_blocks[0].covariance_map  # every target's map is of this filter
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
    work_budget: int | None = None,
    execution: ExecutionOptions = DEFAULT_EXECUTION,
) -> Certificate:
    """A lower bound on the optimal cost of ``problem``, with its provenance.

    Args:
        problem: the planning problem (any cost and filter).
        depth: exact tree layers to expand first (``0``: relax from the root; ``N``: the
            exhaustive optimum). The bound is valid for every depth.
        max_states: limit on distinct reachable robot states per layer.
        node_budget: limit on the tree nodes expanded for ``depth > 0``.
        work_budget: limit on the reachable robot states visited (summed over the steps and,
            for ``depth > 0``, over the start nodes); past it the sensor's information ceiling
            bounds the remaining steps (module docstring). None: the exact sets throughout.
        execution: the search's execution options (the exact layers and the relaxation
            run the Riccati kernel the search runs).

    Returns:
        A :class:`Certificate`; its ``lower_bound`` is NaN (with the ``reason``) if the
        budget binds and the sensor has no information ceiling.

    Raises:
        ModelError: on a negative or non-integer ``depth`` or ``work_budget``.
        PlanningError: if a limit is exceeded.
    """
    check_certifiable(problem)
    execution = check_execution(execution)
    t = _check_depth(problem, depth)
    if work_budget is not None and (
        isinstance(work_budget, bool) or not isinstance(work_budget, int | np.integer)
    ):
        raise ModelError(f"work_budget must be an integer or None; got {work_budget!r}")
    work = _Work(None if work_budget is None else max(int(work_budget), 0))
    if t == 0:  # the paths' relaxed costs from the root's blocks
        return _root_certificate(problem, root_blocks(problem), max_states, work, execution)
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
        layer = expand(problem, layer, k, merge=True, execution=execution)
    try:
        roots = _step_sensor_bounds(problem, None, 0, max_states, work)
        if t == problem.horizon:  # the whole tree: the exact optimum
            value = float(np.min(layer.cost))
        else:
            value = _relaxed_from_layer(problem, layer, t, max_states, work, execution)
    except _NoCeilingError as exc:
        return _uncertified(t, len(layer), work, exc)
    return _certified(value, t, len(layer), roots, work)


def _root_certificate(
    problem: PlanningProblem,
    Sigma0: FloatArray,
    max_states: int,
    work: _Work,
    execution: ExecutionOptions,
) -> Certificate:
    """:func:`certificate` with ``depth = 0``: the paths' relaxed costs from the root's
    blocks ``Sigma0`` (``Σ0`` of each target per path), combined as the blocks' costs."""
    try:
        roots = _step_sensor_bounds(problem, None, 0, max_states, work)
        C, R = _stacked(roots)
        costs = relaxed_cost(problem, Sigma0, C, R, execution=execution)
        value = float(problem.objective.combine(costs))
    except _NoCeilingError as exc:
        return _uncertified(0, 1, work, exc)
    return _certified(value, 0, 1, roots, work)


def _certified(
    value: float, depth: int, start_nodes: int, roots: list[EquivalentSensor], work: _Work
) -> Certificate:
    """The :class:`Certificate` of a relaxed (or exact) optimal cost ``value``."""
    return Certificate(
        lower_bound=_allowance(value),
        depth=depth,
        start_nodes=start_nodes,
        kind="scalar" if all(r.kind == "scalar" for r in roots) else "common",
        reachable=tuple(int(c) for c in roots[0].reachable),
        notes=roots[0].notes,
        work=work.used,
        work_budget=work.budget,
    )


def _uncertified(depth: int, start_nodes: int, work: _Work, exc: Exception) -> Certificate:
    """The :class:`Certificate` without a bound (NaN), with the reason."""
    return Certificate(
        lower_bound=math.nan,
        depth=depth,
        start_nodes=start_nodes,
        kind="none",
        reachable=(),
        notes=(),
        work=work.used,
        work_budget=work.budget,
        reason=str(exc),
    )


def _relaxed_from_layer(
    problem: PlanningProblem,
    layer: Layer,
    t: int,
    max_states: int,
    work: _Work,
    execution: ExecutionOptions,
) -> float:
    """``min`` over the nodes of ``layer`` (depth ``t``) of their relaxed bounds (each the
    paths' relaxed costs from the node's blocks, combined as the blocks' costs)."""
    states, group = np.unique(layer.states + 0.0, axis=0, return_inverse=True)
    group = np.asarray(group).reshape(-1)
    sensors = [s for x in states for s in _step_sensor_bounds(problem, x, t, max_states, work)]
    C, R = _stacked(sensors)
    L, P = layer.Sigma.shape[:2]
    C = C.reshape(states.shape[0], P, *C.shape[1:])[group].reshape(L * P, *C.shape[1:])
    R = R.reshape(states.shape[0], P, *R.shape[1:])[group].reshape(L * P, *R.shape[1:])
    C = C.reshape(L, P, *C.shape[1:])
    R = R.reshape(L, P, *R.shape[1:])
    costs = relaxed_cost(problem, layer.Sigma, C, R, k_start=t, execution=execution)
    return float(np.min(problem.objective.combine(costs)))


def _stacked(sensors: Sequence[EquivalentSensor]) -> tuple[FloatArray, FloatArray]:
    """``(C̄, R̄)`` of several equivalent sensors stacked, ``(S, steps, p̄, ·)``; all in the
    ``"common"`` form unless every one is ``"scalar"`` (same ``H̄`` either way)."""
    if not all(s.kind == "scalar" for s in sensors):
        sensors = [
            s
            if s.kind == "common"
            else _as_common(
                [("scalar", s.C[i], s.R[i], "") for i in range(s.C.shape[0])], s.reachable, ()
            )
            for s in sensors
        ]
    return np.stack([s.C for s in sensors]), np.stack([s.R for s in sensors])


def optimal_cost_lower_bound(
    problem: PlanningProblem, depth: int = 0, *, execution: ExecutionOptions = DEFAULT_EXECUTION
) -> float:
    """A lower bound on the optimal cost ``J*`` of ``problem`` (see the module docstring).

    Args:
        problem: the planning problem (``cost`` ``"state"`` or ``"state+input"``, filter
            ``"uif"`` or ``"kalman"``).
        depth: exact tree layers expanded before relaxing (tighter, ``m^depth`` times the
            work; ``depth >= N`` gives the exhaustive optimum).
        execution: see :func:`certificate`.

    Returns:
        ``J_lb <= J*``.
    """
    return certificate(problem, depth, execution=execution).lower_bound


def default_work_budget(nodes_expanded: int, samples: int = 1) -> int:
    """:func:`certify`'s reachable-state budget for a plan that expanded ``nodes_expanded``
    tree nodes over ``samples`` target trajectories:
    ``max(CERTIFICATE_MIN_WORK, CERTIFICATE_WORK_FACTOR · nodes_expanded / samples)``.

    With ``K`` samples a sampled plan expands about as many nodes as a single-path one, each
    ``K`` times as costly, while the reachable states (shared by the samples) cost about the
    same as without samples; dividing by ``K`` keeps the certificate's work near the
    single-path ratio. Measured on the paper scenario (RVI, ``N = 8``, ``K = 16``, six start
    beliefs): the median certified gap is 0.68 both at ``50 · nodes`` (about 200 000 states,
    27 ms) and at the 20 000-state floor (7 ms).
    """
    k = max(int(samples), 1)
    return max(CERTIFICATE_MIN_WORK, CERTIFICATE_WORK_FACTOR * max(int(nodes_expanded), 0) // k)


def certify(
    plan: Plan,
    problem: PlanningProblem,
    depth: int = 0,
    *,
    work_budget: int | None = None,
    execution: ExecutionOptions = DEFAULT_EXECUTION,
) -> Plan:
    """``plan`` with :attr:`Plan.lower_bound` set to a lower bound on the optimal cost.

    :attr:`Plan.gap_certificate` (``cost − lower_bound``) is then an upper bound on the
    plan's true suboptimality ``cost − J*``. The certificate's cost is bounded by the plan's:
    it visits at most ``work_budget`` reachable robot states, by default
    :func:`default_work_budget` of the plan's ``stats.nodes_expanded`` (at most
    ``CERTIFICATE_WORK_FACTOR = 50`` states per expanded node, divided by the number of
    target samples, beyond a floor of ``CERTIFICATE_MIN_WORK = 20 000`` states); past it the
    bound is relaxed soundly (module docstring). The lower bound is NaN if the budget binds
    and the sensor has no ``information_ceiling`` (:func:`certificate` gives the reason).

    Args:
        plan: a plan of ``problem`` (any planner).
        problem: the problem it was planned for.
        depth: see :func:`optimal_cost_lower_bound`.
        work_budget: the reachable-state budget (None: the default above).
        execution: the execution options the plan was searched with (:func:`certificate`).

    Raises:
        ModelError: if the plan's horizon differs from the problem's.
    """
    if plan.horizon != problem.horizon:
        raise ModelError(
            f"the plan has horizon {plan.horizon} but the problem has {problem.horizon};"
            " certify a plan with the problem it was planned for"
        )
    if work_budget is None:
        work_budget = default_work_budget(plan.stats.nodes_expanded, problem.blocks)
    cert = certificate(problem, depth, work_budget=work_budget, execution=execution)
    if cert.reason:
        warnings.warn(
            f"plan not certified (lower_bound NaN): the certificate's work budget binds and"
            f" sensor {type(problem.sensor).__name__} has no information_ceiling(y)",
            RuntimeWarning,
            stacklevel=2,
        )
    return dataclasses.replace(plan, lower_bound=cert.lower_bound)
