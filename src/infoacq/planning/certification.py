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

This module is the driver (:func:`certificate`, :func:`certify`); the equivalent sensors
``(C̄_k, R̄_k)`` are formed in :mod:`~.step_bounds`, the relaxed cost in :mod:`~.relaxation`
(their public names still import from here).
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass

import numpy as np

from .._validate import FloatArray
from ..budget import certificate_states, memory_budget
from ..errors import ModelError, PlanningError
from .execution import DEFAULT_EXECUTION, ExecutionOptions, check_execution
from .information_bounds import EquivalentSensor, information_matrices, information_upper_bound
from .layer import Layer
from .problem import PlanningProblem
from .reachable_sets import DEFAULT_MAX_STATES, reachable_states
from .relaxation import relaxed_cost
from .result import Plan
from .step_bounds import (
    _NoCeilingError,
    _stacked,
    _step_sensor_bounds,
    _Work,
    step_sensor_bounds,
    target_paths,
)
from .tree import expand, root_blocks, root_layer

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
    "target_paths",
]

#: Relative round-off allowance subtracted from the bound (see the module docstring).
ROUNDOFF_ALLOWANCE = 1e-9
#: Default limit on the number of tree nodes expanded for ``depth > 0``.
CERTIFICATE_NODE_BUDGET = 500_000
#: :func:`certify`'s reachable-state budget per expanded node of the plan it certifies.
CERTIFICATE_WORK_FACTOR = 50
#: :func:`certify`'s smallest reachable-state budget (the paper's ``N = 5`` needs ~7 000).
CERTIFICATE_MIN_WORK = 20_000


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
    if not cmap.certifiable:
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
    target samples, beyond a floor of ``CERTIFICATE_MIN_WORK = 20 000`` states), and no more
    than fit the memory budget (:func:`infoacq.budget.certificate_states`); past it the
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
        work_budget = min(
            default_work_budget(plan.stats.nodes_expanded, problem.blocks),
            certificate_states(
                memory_budget(),
                problem.robot.state_dim,
                problem.n_y,
                int(problem.sensor.n_z),
                problem.blocks,
            ),
        )
    cert = certificate(problem, depth, work_budget=work_budget, execution=execution)
    if cert.reason:
        warnings.warn(
            f"plan not certified (lower_bound NaN): the certificate's work budget binds and"
            f" sensor {type(problem.sensor).__name__} has no information_ceiling(y)",
            RuntimeWarning,
            stacklevel=2,
        )
    return dataclasses.replace(plan, lower_bound=cert.lower_bound)
