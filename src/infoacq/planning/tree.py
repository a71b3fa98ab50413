"""The node-expansion engine shared by every planner (paper Algorithm 1, lines 3–5).

A :class:`Layer` holds the nodes ``(x_k, Σ_k, Σᵈ_{k-1})`` of one depth of the search tree as
arrays. :func:`expand` applies every *representative* control (one per class of controls
with identical successors, :attr:`MotionModel.control_representatives`) to every node of a
layer with a single batched call of the covariance map (one call per :data:`CHUNK`
successors for very large layers), evaluating ``C`` and ``R`` at every successor robot state
and the predicted target mean ``y_k``, then merges successors that are
identical (same robot state and same ``Σ``, compared exactly), keeping the cheapest. Merging
never changes the optimal cost: identical nodes have identical futures. :func:`backtrack`
turns a leaf into a :class:`~infoacq.planning.problem.Plan`.

Every node carries ``B`` covariance blocks, each target's side by side
(:attr:`PlanningProblem.target_blocks`): one per target, or, for a target with samples,
one block ``Σ^(i)`` per sampled trajectory, ``C`` and ``R`` of block ``i`` at depth ``k``
evaluated at ``samples[i, k]``. The blocks form one block-diagonal covariance, each
target's blocks mapped by its own covariance map, and a node's cost is the problem's
:attr:`~PlanningProblem.objective` of its blocks (the mean over a target's blocks, the
targets weighted by ``β_t``; ``docs/research/expected-information.md``,
``docs/guide/several-targets.md``). The search's :class:`~.execution.ExecutionOptions` choose
the Riccati kernel.
"""

from __future__ import annotations

import math
import time
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np
from numba import njit

from .._validate import FloatArray, implements
from ..errors import ModelError, PlanningError
from ..estimation.kalman import ScaledNoise
from ..models.obstacle_map import admissible_controls
from ..models.sensor_protocol import ScalarNoise
from .execution import DEFAULT_EXECUTION, ExecutionOptions
from .objective import log_det
from .problem import PlanningProblem, TargetBlocks
from .result import IntArray, Plan, PlanStats

__all__ = [
    "CHUNK",
    "Layer",
    "SearchCounter",
    "backtrack",
    "best_successor",
    "compiled_riccati",
    "concatenate_layers",
    "expand",
    "expand_counted",
    "first_occurrences",
    "log_det",
    "merge_identical",
    "root_blocks",
    "root_layer",
    "sensor_at_depth",
]


#: Successors computed per covariance-map call (bounds memory; large enough for the kernel).
CHUNK = 1 << 15


@dataclass(frozen=True, eq=False)
class Layer:
    """The nodes of one depth of the search tree, as arrays (``L`` nodes).

    Attributes:
        states: ``(L, n_x)`` robot states ``x_k``.
        Sigma: ``(L, B, n_y, n_y)`` target covariances ``Σ_k``, one block per target path
            (``B = 1`` without target samples).
        Sigma_input: ``(L, B, n_d, n_d)`` input covariances ``Σᵈ_{k-1}`` (NaN at the root
            and with the Kalman filter).
        parent: ``(L,)`` index of each node's parent in the previous layer (-1 at the root).
        control: ``(L,)`` index into ``U`` of the control that led here (-1 at the root).
        cost: ``(L,)`` cost of the node as a leaf (the problem's cost with ``N = k``).
    """

    states: FloatArray
    Sigma: FloatArray
    Sigma_input: FloatArray
    parent: IntArray
    control: IntArray
    cost: FloatArray

    def __len__(self) -> int:
        return int(self.cost.shape[0])

    def take(self, index: IntArray | Sequence[int]) -> Layer:
        """The sub-layer of nodes ``index`` (parents and controls unchanged)."""
        idx = np.asarray(index, dtype=np.intp)
        return Layer(
            self.states[idx],
            self.Sigma[idx],
            self.Sigma_input[idx],
            self.parent[idx],
            self.control[idx],
            self.cost[idx],
        )


def concatenate_layers(layers: Sequence[Layer]) -> Layer:
    """Stack layers that share the same previous layer."""
    if len(layers) == 1:
        return layers[0]
    return Layer(
        np.concatenate([la.states for la in layers]),
        np.concatenate([la.Sigma for la in layers]),
        np.concatenate([la.Sigma_input for la in layers]),
        np.concatenate([la.parent for la in layers]),
        np.concatenate([la.control for la in layers]),
        np.concatenate([la.cost for la in layers]),
    )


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
    """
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


_SIGN_BIT = np.uint64(1 << 63)


@njit(cache=True, nogil=True, inline="always")
def _mix(h: np.uint64, bits: np.uint64, zero_sign: bool) -> np.uint64:  # pragma: no cover
    """Fold one column's bit pattern into hash ``h`` (splitmix64 finaliser); ``-0.0`` as
    ``0.0`` with ``zero_sign``."""
    if zero_sign and bits == _SIGN_BIT:
        bits = np.uint64(0)
    z = h ^ bits
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


@njit(cache=True, nogil=True, inline="always")
def _same_row(M: np.ndarray, k: int, i: int, zero_sign: bool) -> bool:  # pragma: no cover
    """Whether rows ``k`` and ``i`` of bit patterns ``M`` are equal (``-0.0`` as ``0.0``
    with ``zero_sign``)."""
    for c in range(M.shape[1]):
        a = M[k, c]
        b = M[i, c]
        if a != b and not (zero_sign and (a | b) == _SIGN_BIT):
            return False
    return True


@njit(cache=True, nogil=True)
def _first_occurrences(
    X: FloatArray, Y: FloatArray, hashed: int, zero_sign: bool
) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover - compiled
    """:func:`first_occurrences` of the rows of ``[X | Y]`` (the two arrays side by side,
    not copied)."""
    L = X.shape[0]
    nX = X.shape[1]
    n = nX + Y.shape[1]
    n_hash = n if hashed < 0 or hashed > n else hashed
    Xb = X.view(np.uint64)
    Yb = Y.view(np.uint64)
    size = 1
    while size < 2 * L:
        size *= 2
    mask = np.uint64(size - 1)
    table = np.full(size, -1, dtype=np.int64)
    first = np.empty(L, dtype=np.int64)
    inverse = np.empty(L, dtype=np.int64)
    count = 0
    for i in range(L):
        h = np.uint64(0x9E3779B97F4A7C15)
        for c in range(min(n_hash, nX)):
            h = _mix(h, Xb[i, c], zero_sign)
        for c in range(n_hash - nX):
            h = _mix(h, Yb[i, c], zero_sign)
        slot = h & mask
        while True:
            j = table[slot]
            if j < 0:
                table[slot] = count
                first[count] = i
                inverse[i] = count
                count += 1
                break
            k = first[j]
            if _same_row(Xb, k, i, zero_sign) and _same_row(Yb, k, i, zero_sign):
                inverse[i] = j
                break
            slot = (slot + np.uint64(1)) & mask
    return first[:count], inverse


def first_occurrences(
    X: FloatArray, hashed: int = -1, Y: FloatArray | None = None, *, zero_sign: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """``(first, inverse)``: the index of the first occurrence of each distinct row of ``X``
    (exact equality of the bit patterns), in row order, and for every row the position of
    its distinct row in ``first``. An open-addressing hash table over the rows (compiled);
    only the first ``hashed`` columns (all if negative) are hashed, every column is
    compared.

    Args:
        X: ``(L, a)`` contiguous float64 rows.
        hashed: the number of leading columns hashed (all if negative).
        Y: optional ``(L, b)`` contiguous float64 columns that continue the rows of ``X``
            (the rows of ``[X | Y]`` are compared, without forming it).
        zero_sign: identify ``-0.0`` with ``0.0`` (else every bit pattern is distinct, so
            columns that carry other data in float64 bits stay exact).
    """
    Y_ = np.empty((X.shape[0], 0)) if Y is None else Y
    return _first_occurrences(X, Y_, int(hashed), bool(zero_sign))


@njit(cache=True, nogil=True)
def _cheapest_of_groups(
    inverse: np.ndarray, cost: FloatArray, groups: int
) -> np.ndarray:  # pragma: no cover
    """Per group (``inverse[i]`` is row ``i``'s group), the row of least cost (NaN counts as
    the largest; ties: the first row)."""
    best = np.full(groups, -1, dtype=np.int64)
    for i in range(inverse.shape[0]):
        g = inverse[i]
        b = best[g]
        if b < 0 or cost[i] < cost[b] or (np.isnan(cost[b]) and not np.isnan(cost[i])):
            best[g] = i
    return best


def merge_identical(layer: Layer) -> Layer:
    """Drop nodes identical to a cheaper node (same robot state and ``Σ``, exact equality).

    Identical nodes have identical subtrees, so keeping the cheapest never changes the
    optimal cost (the cost depends on ``Σᵈ`` only at the last layer, where ties in ``(x, Σ)``
    keep the cheaper node). Identical nodes are grouped by a compiled hash table over their
    entries (``-0.0`` and ``0.0`` identified); each group keeps its cheapest node (the first
    among equal costs). Returns the kept nodes in their original order.
    """
    L = len(layer)
    if L < 2:
        return layer
    states = np.ascontiguousarray(layer.states, dtype=np.float64)
    blocks = np.ascontiguousarray(layer.Sigma, dtype=np.float64).reshape(L, -1)
    # Hash the robot state and the first block (the other blocks rarely tell nodes apart).
    first, inverse = first_occurrences(
        states, states.shape[1] + layer.Sigma[0, 0].size, blocks, zero_sign=True
    )
    if first.shape[0] == L:
        return layer
    best = _cheapest_of_groups(
        inverse, np.ascontiguousarray(layer.cost, dtype=np.float64), first.shape[0]
    )
    return layer.take(np.sort(best))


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
