"""The node-expansion engine shared by every planner (paper Algorithm 1, lines 3–5).

:func:`expand` applies every *representative* control (one per class of controls with
identical successors, :attr:`MotionModel.control_representatives`) to every node of a
:class:`~infoacq.planning.layer.Layer` with a single batched call of the covariance map (one
call per :data:`CHUNK` successors for very large layers), evaluating ``C`` and ``R`` at every
successor robot state and the predicted target mean ``y_k``, then merges successors that are
identical (:func:`~infoacq.planning.layer.merge_identical`). :func:`backtrack` turns a leaf
into a :class:`~infoacq.planning.result.Plan`.

Every node carries ``B`` covariance blocks, each target's side by side
(:attr:`PlanningProblem.target_blocks`): one per target, or, for a target with samples,
one block ``Σ^(i)`` per sampled trajectory, ``C`` and ``R`` of block ``i`` at depth ``k``
evaluated at ``samples[i, k]``. The blocks form one block-diagonal covariance, each
target's blocks mapped by its own covariance map, and a node's cost is the problem's
:attr:`~PlanningProblem.objective` of its blocks (the mean over a target's blocks, the
targets weighted by ``β_t``; ``docs/research/expected-information.md``,
``docs/guide/several-targets.md``). The search's :class:`~.execution.ExecutionOptions` choose
the Riccati kernel. The layer type and the merging of identical nodes are in
:mod:`infoacq.planning.layer` (their names still import from here).
"""

from __future__ import annotations

import math
import time
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np

from .._validate import FloatArray, implements
from ..budget import check_memory, expansion_bytes, largest_fitting, layer_bytes, memory_budget
from ..errors import ModelError, PlanningError
from ..estimation.kalman import ScaledNoise
from ..models.obstacle_map import admissible_controls
from ..models.sensor_protocol import ScalarNoise
from .execution import DEFAULT_EXECUTION, ExecutionOptions
from .layer import Layer, concatenate_layers, first_occurrences, merge_identical
from .objective import log_det
from .problem import PlanningProblem, TargetBlocks
from .result import IntArray, Plan, PlanStats

__all__ = [
    "CHUNK",
    "Layer",
    "SearchCounter",
    "backtrack",
    "best_successor",
    "check_expansion",
    "compiled_riccati",
    "concatenate_layers",
    "expand",
    "expand_counted",
    "expansion_need",
    "first_occurrences",
    "log_det",
    "merge_identical",
    "root_blocks",
    "root_layer",
    "sensor_at_depth",
]


#: Successors computed per covariance-map call (bounds memory; large enough for the kernel).
CHUNK = 1 << 15


def root_blocks(problem: PlanningProblem) -> FloatArray:
    """The root's ``(B, n, n)`` covariance blocks: each target's ``Σ0`` in each of its
    blocks (:attr:`PlanningProblem.root_covariances`, a new array)."""
    return np.array(problem.root_covariances)


def root_layer(problem: PlanningProblem) -> Layer:
    """Layer 0: the single node ``(x0, Σ0)`` (each target's ``Σ0`` in each of its blocks)."""
    n_d = problem.n_d
    Sigma = root_blocks(problem)[None]
    Sigma_input = np.full((1, problem.blocks, n_d, n_d), np.nan)
    return Layer(
        states=problem.x0[None].copy(),
        Sigma=Sigma,
        Sigma_input=Sigma_input,
        parent=np.full(1, -1, dtype=np.intp),
        control=np.full(1, -1, dtype=np.intp),
        cost=problem.objective.combine(log_det(Sigma)),
    )


def sensor_at_depth(
    problem: PlanningProblem,
    part: TargetBlocks,
    states: FloatArray,
    k: int,
    *,
    scaled: bool = False,
) -> tuple[FloatArray, FloatArray | ScaledNoise]:
    """``(C, R)`` at robot states ``(S, n_x)`` and depth ``k``, per block of one target.

    Without samples the sensor is evaluated at the target's predicted mean ``y_k``; with
    them, at every ``samples[i, k]`` (robot states ``(S, 1, n_x)`` broadcast against
    target states ``(K, n_y)``). A result with leading axes gets the block axis (``(S, K,
    r, c)``); a constant ``(r, c)`` is returned as is (the covariance maps broadcast it).
    With ``scaled`` and a sensor with :class:`~infoacq.models.sensor_protocol.ScalarNoise`, ``R`` is
    its :class:`~infoacq.estimation.kalman.ScaledNoise` (variances ``(S, K)``; the same
    ``R`` without forming it).
    """
    sensor = problem.sensor
    samples = part.samples
    if samples is None:
        x, y = states, part.means[k]
        C = _with_block_axis(np.asarray(sensor.observation_matrix(x, y)))
    else:
        x, y = states[:, None, :], samples[:, k]
        C = np.asarray(sensor.observation_matrix(x, y))
    if scaled and implements(sensor, ScalarNoise):
        scalar = cast(ScalarNoise, sensor)
        variance = np.asarray(scalar.variance(x, y), dtype=np.float64)
        if samples is None:
            variance = variance[..., None]
        return C, ScaledNoise(variance, np.asarray(scalar.noise_shape, dtype=np.float64))
    R = np.asarray(sensor.noise_covariance(x, y))
    return C, _with_block_axis(R) if samples is None else R


def _with_block_axis(M: FloatArray) -> FloatArray:
    """``(..., r, c)`` with a block axis of size 1 before the matrices (not for ``(r, c)``)."""
    return M if M.ndim == 2 else M[..., None, :, :]


def _successors(
    problem: PlanningProblem,
    layer: Layer,
    k: int,
    lo: int,
    hi: int,
    execution: ExecutionOptions,
) -> Layer:
    """Successors of nodes ``lo..hi-1`` of ``layer`` (at depth ``k - 1``) under every
    representative control, in one batched covariance-map call per target; with obstacles,
    the (node, control) pairs whose swept path is blocked are dropped after the call (the
    kept successors are the same numbers as without the map; the empty map checks nothing).
    """
    reps = problem.representative_controls
    m = reps.shape[0]
    L = hi - lo
    n_x = layer.states.shape[1]
    states = problem.robot.step(layer.states[lo:hi])
    if m != states.shape[1]:  # some controls have the same successors as others
        states = states[:, reps]
    states = states.reshape(L * m, n_x)
    # several-target plans always ran the compiled Riccati kernel; one target, as `execution` says
    compiled = execution.compiled_riccati or problem.target_count > 1
    parts = [
        _target_successors(problem, part, layer.Sigma[lo:hi, part.slice], states, m, k, compiled)
        for part in problem.target_blocks
    ]
    Sigma, Sigma_input = _joined([p[0] for p in parts]), _joined([p[1] for p in parts])
    objective = problem.objective
    costs = [objective.block_cost(S, Sd) if c is None else c for S, Sd, c in parts]
    cost = objective.combine(_joined(costs, axis=-1))
    out = Layer(
        states=states,
        Sigma=Sigma,
        Sigma_input=Sigma_input,
        parent=np.arange(lo, hi, dtype=np.intp).repeat(m),
        control=_tiled(reps, L),
        cost=cost,
    )
    if problem.obstacles.is_empty:
        return out
    admissible = admissible_controls(problem.robot, problem.obstacles, layer.states[lo:hi])
    keep = admissible[:, reps].reshape(L * m)
    return out if keep.all() else out.take(np.flatnonzero(keep))


def _tiled(reps: IntArray, L: int) -> IntArray:
    """``np.tile(reps, L)`` (a new array) without its per-call overhead."""
    out = np.empty((L, reps.shape[0]), dtype=reps.dtype)
    out[:] = reps
    return out.reshape(-1)


def _joined(arrays: Sequence[FloatArray], axis: int = 1) -> FloatArray:
    """The targets' parts side by side on the block axis (one target's part as it is)."""
    return arrays[0] if len(arrays) == 1 else np.concatenate(arrays, axis=axis)


def _target_successors(
    problem: PlanningProblem,
    part: TargetBlocks,
    parents: FloatArray,
    states: FloatArray,
    m: int,
    k: int,
    compiled: bool,
) -> tuple[FloatArray, FloatArray, FloatArray | None]:
    """``(Σ, Σᵈ, per-block log det or None)`` of the ``m`` successors (robot states
    ``states``, row ``l m + j``) of each of the ``L`` nodes' blocks ``parents``
    ``(L, K_t, n, n)`` of one target (``part``).

    A map with ``fused_successors`` (Kalman, IMM) takes the parents and the number of
    controls itself and, for sampled plans, returns the blocks' ``log det`` from the same
    compiled pass (with ``compiled``, for one block too); any other map gets every parent
    repeated once per control
    (:meth:`~infoacq.estimation.base.CovarianceMap.successors_with_log_det`)."""
    cmap = part.covariance_map
    k_map = problem.k0 + k - 1
    if cmap.fused_successors and not problem.objective.needs_input_covariance:
        C, R = sensor_at_depth(problem, part, states, k, scaled=part.count > 1 or compiled)
        return cmap.successors_with_log_det(parents, m, C, R, k_map, compiled=compiled)
    C, R = sensor_at_depth(problem, part, states, k)
    return cmap.successors_with_log_det(parents, m, C, R, k_map)


def compiled_riccati(
    problem: PlanningProblem, part: TargetBlocks, execution: ExecutionOptions
) -> Any:
    """Target ``part``'s fused Riccati step (its map's ``successors_with_log_det``) when
    ``execution`` runs the compiled kernel for it (``riccati_kernel="compiled"``, a map with
    ``fused_successors``, an objective without the input covariance); else None."""
    if not execution.compiled_riccati or problem.objective.needs_input_covariance:
        return None
    cmap = part.covariance_map
    return cmap.successors_with_log_det if cmap.fused_successors else None


def _no_admissible_successor(problem: PlanningProblem, layer: Layer, k: int) -> PlanningError:
    start = np.asarray(problem.robot.position(problem.x0))
    if k == 1 and bool(problem.obstacles.contains(start)):
        return PlanningError(
            f"the robot's start {start.tolist()} lies in an obstacle, so no control is"
            " admissible there; start it in free space"
        )
    return PlanningError(
        f"no path of {k} steps avoids the obstacles: every control from the {len(layer)}"
        f" node(s) at depth {k - 1} sweeps through an obstacle; shorten the horizon, move the"
        " start or the obstacles, or give the robot a control that stays (speed 0)"
    )


def _chunks(problem: PlanningProblem, layer: Layer) -> list[tuple[int, int]]:
    step = max(1, CHUNK // problem.representative_controls.shape[0])
    return [(lo, min(lo + step, len(layer))) for lo in range(0, len(layer), step)]


def expansion_need(
    problem: PlanningProblem, layer: Layer, blocks: int | None = None, *, chunked: bool = False
) -> int:
    """Estimated peak bytes of :func:`expand` on ``layer`` (:func:`infoacq.budget.expansion_bytes`
    plus the layer itself), with ``blocks`` covariance blocks per node (default: the
    layer's); with ``chunked``, of :func:`best_successor`, which holds one chunk of
    successors at a time."""
    L, B, n_y = layer.Sigma.shape[:3]
    n_d = layer.Sigma_input.shape[2]
    n_x = layer.states.shape[1]
    m = int(problem.representative_controls.shape[0])
    b = B if blocks is None else blocks
    n_z = int(problem.sensor.n_z)
    parents = min(L, max(1, CHUNK // m)) if chunked else L
    return expansion_bytes(parents, m, n_x, b, n_y, n_d, n_z, CHUNK) + layer_bytes(
        L, n_x, b, n_y, n_d
    )


def check_expansion(
    problem: PlanningProblem, layer: Layer, k: int, *, chunked: bool = False
) -> None:
    """Refuse to expand ``layer`` (depth ``k - 1``) if :func:`expansion_need` exceeds the
    memory budget (:func:`infoacq.budget.check_memory`), naming the largest number of target
    samples, or the horizon, that fits.

    Raises:
        MemoryBudgetError: before anything is allocated.
    """
    need = expansion_need(problem, layer, chunked=chunked)
    budget = memory_budget()
    if need <= budget:
        return
    L, B = layer.Sigma.shape[:2]
    m = int(problem.representative_controls.shape[0])
    what = f"depth {k} of the search ({L:,} nodes × {m} controls × {B} covariance blocks)"
    if B > 1:
        fit = largest_fitting(
            lambda b: expansion_need(problem, layer, b, chunked=chunked), budget, B
        )
        fix = f"at most {fit} target samples fit at this depth (samples)"
    else:
        fix = f"the search reached depth {k - 1} within it (horizon at most {k - 1})"
    check_memory(what, need, fix, budget)


def expand(
    problem: PlanningProblem,
    layer: Layer,
    k: int,
    *,
    merge: bool = True,
    execution: ExecutionOptions = DEFAULT_EXECUTION,
) -> Layer:
    """Expand every node of ``layer`` (depth ``k - 1``) by every representative control.

    Algorithm 1, lines 3–5: ``S_k ← {(f(x, u), ρ_u(Σ), ρᵈ_u(Σ))}``. Successors are computed
    with batched covariance-map calls (``C`` and ``R(x_k, y_k)`` at every successor state and
    the predicted target mean), at most :data:`CHUNK` successors per call.

    Args:
        problem: the planning problem.
        layer: the nodes at depth ``k - 1``.
        k: the depth of the successors, ``1..N``.
        merge: merge identical successors (same robot state and ``Σ``, exactly), keeping the
            cheapest; this never changes the optimal cost.
        execution: how the covariance maps are evaluated (the Riccati kernel).

    Returns:
        The successors, ``len(layer) · m_r`` of them minus those whose swept path is blocked
        by :attr:`PlanningProblem.obstacles` and those merged, in generation order.

    Raises:
        PlanningError: if obstacles block every successor of a non-empty layer (no path of
            ``k`` steps exists from the nodes).
        MemoryBudgetError: if the successors would exceed the memory budget
            (:func:`check_expansion`, before they are computed).
    """
    check_expansion(problem, layer, k)
    parts = [
        _successors(problem, layer, k, lo, hi, execution) for lo, hi in _chunks(problem, layer)
    ]
    out = concatenate_layers(parts)
    if len(out) == 0 and len(layer) > 0:
        raise _no_admissible_successor(problem, layer, k)
    return merge_identical(out) if merge else out


def expand_counted(
    problem: PlanningProblem,
    layer: Layer,
    k: int,
    counter: SearchCounter,
    *,
    merge: bool = True,
    execution: ExecutionOptions = DEFAULT_EXECUTION,
) -> Layer:
    """:func:`expand` tallying into ``counter`` (the searches' expansion step).

    Every successor counts in ``counter.expanded`` and, with ``merge``, every successor
    dropped by :func:`merge_identical` in ``counter.pruned["merged"]``.
    """
    succ = expand(problem, layer, k, merge=False, execution=execution)
    counter.expanded += len(succ)
    if merge:
        kept = merge_identical(succ)
        counter.pruned["merged"] += len(succ) - len(kept)
        succ = kept
    return succ


def best_successor(
    problem: PlanningProblem,
    layer: Layer,
    k: int,
    counter: SearchCounter | None = None,
    *,
    execution: ExecutionOptions = DEFAULT_EXECUTION,
) -> Layer:
    """The cheapest successor of ``layer`` (first in generation order among ties).

    Equivalent to ``expand(problem, layer, k, merge=False)`` followed by an argmin, but keeps
    only one chunk of successors in memory (used for the last layer of a search). With
    ``counter``, every successor generated counts in ``counter.expanded``.
    """
    best: Layer | None = None
    for lo, hi in _chunks(problem, layer):
        succ = _successors(problem, layer, k, lo, hi, execution)
        if counter is not None:
            counter.expanded += len(succ)
        if len(succ) == 0:
            continue
        i = int(np.argmin(succ.cost))
        if best is None or succ.cost[i] < best.cost[0]:
            best = succ.take([i])
    if best is None:
        raise _no_admissible_successor(problem, layer, k)
    return best


def backtrack(
    problem: PlanningProblem,
    layers: Sequence[Layer],
    leaf: Layer,
    *,
    method: str,
    stats: PlanStats,
) -> Plan:
    """Follow parents from a leaf (a one-node layer at depth ``N``) to the root.

    Args:
        problem: the planning problem.
        layers: layers ``0..N-1`` of the search (``layers[k]`` at depth ``k``); ``leaf.parent``
            indexes ``layers[N - 1]``.
        leaf: the chosen leaf.
        method: the planner's name.
        stats: the search statistics.
    """
    N = problem.horizon
    if len(layers) != N or len(leaf) != 1:
        raise ModelError(
            f"backtrack needs layers 0..N-1 ({N} of them) and a one-node leaf; got"
            f" {len(layers)} layers and a leaf of {len(leaf)} nodes"
        )
    nodes = [(leaf, 0)]
    idx = int(leaf.parent[0])
    for k in range(N - 1, 0, -1):
        nodes.append((layers[k], idx))
        idx = int(layers[k].parent[idx])
    nodes.append((layers[0], 0))
    nodes.reverse()
    controls = np.array([la.control[i] for la, i in nodes[1:]], dtype=np.intp)
    controls.setflags(write=False)
    covariances = np.stack([la.Sigma[i] for la, i in nodes])
    input_covariances = np.stack([la.Sigma_input[i] for la, i in nodes[1:]])
    return Plan(
        controls=controls,
        control_values=np.asarray(problem.robot.controls)[controls],
        states=np.stack([la.states[i] for la, i in nodes]),
        covariances=covariances,
        input_covariances=input_covariances,
        cost=float(leaf.cost[0]),
        stats=stats,
        method=method,
    )


@dataclass
class SearchCounter:
    """Mutable tallies of a running search, turned into :class:`PlanStats` at the end."""

    expanded: int = 0
    pruned: Counter[str] = field(default_factory=Counter)
    checks: Counter[str] = field(default_factory=Counter)
    start: float = field(default_factory=time.perf_counter)

    def add(self, other: SearchCounter) -> None:
        """Add another search's tallies (not its time)."""
        self.expanded += other.expanded
        self.pruned.update(other.pruned)
        self.checks.update(other.checks)

    def stats(
        self, *, rounds: int = 1, epsilon: float = math.nan, delta: float = math.nan
    ) -> PlanStats:
        """The statistics so far; ``nodes_kept = expanded − Σ pruned``."""
        pruned = {k: int(v) for k, v in sorted(self.pruned.items())}
        return PlanStats(
            nodes_expanded=int(self.expanded),
            nodes_kept=int(self.expanded - sum(pruned.values())),
            pruned=pruned,
            redundancy_checks={k: int(v) for k, v in sorted(self.checks.items())},
            seconds=time.perf_counter() - self.start,
            rounds=rounds,
            epsilon=epsilon,
            delta=delta,
        )
