"""Re-acquisition search: after a miss, plan to detect the target again.

Once the sensor has missed the target, ``log det Σ`` no longer guides the robot (an
out-of-range measurement carries no information). :func:`detection_search` maximises
instead the probability that the target is detected within the horizon, estimated over
``M`` sampled target trajectories (particles): lexicographically, the particles detected,
then the earliest first detections, then the distance to the particles' mean at the
horizon, then control order. It expands every representative control depth by depth and
merges nodes of the same robot state AND detected set, which is exact: it returns the
optimum over all ``m_r^N`` sequences, in ``O(M m_r^N)`` time and memory at worst.
:data:`DEFAULT_SEARCH_HORIZON` is 3. The objective, the proof of exactness and the
measured times: ``docs/guide/how-it-works.md``, "The re-acquisition search".
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._validate import FloatArray, as_float_array, implements
from ..budget import check_memory, detection_search_bytes, largest_fitting, memory_budget
from ..errors import ModelError, PlanningError
from ..models.obstacle_map import ObstacleMap, admissible_controls
from ..models.robot import MotionModel
from ..models.sensor_protocol import SensorModel
from .layer import first_occurrences
from .result import IntArray

__all__ = [
    "DEFAULT_SEARCH_HORIZON",
    "DEFAULT_SEARCH_MAX_NODES",
    "SearchPlan",
    "check_search_memory",
    "detection_search",
]

BoolArray = NDArray[np.bool_]

#: The default horizon of the re-acquisition search (see the module docstring).
DEFAULT_SEARCH_HORIZON = 3

#: The default bound on the nodes of one depth of the search (after merging).
DEFAULT_SEARCH_MAX_NODES = 1_000_000


@dataclass(frozen=True)
class SearchPlan:
    """The control sequence that maximises the probability of detecting the target.

    Attributes:
        controls: ``(N,)`` indices into the robot's control set ``U`` (representatives).
        control_values: ``(N, n_u)`` the controls themselves.
        states: ``(N + 1, n_x)`` robot states ``x_0..x_N``.
        probability: the fraction of particles detected at least once at depths ``1..N``
            (a Monte-Carlo estimate of P(detect within the horizon)).
        expected_detection_step: the mean over the detected particles of the depth (``1..N``)
            of their first detection, i.e. the expected first detection step given a
            detection; NaN when no particle is detected.
        detected: ``(M,)`` which particles the plan detects.
        final_distance: distance from the robot's position at ``x_N`` to the particles' mean
            position at depth ``N`` (the last tie-break).
        nodes_expanded: successor nodes generated over all depths (before merging).
    """

    controls: IntArray
    control_values: FloatArray
    states: FloatArray
    probability: float
    expected_detection_step: float
    detected: BoolArray
    final_distance: float
    nodes_expanded: int

    @property
    def horizon(self) -> int:
        """``N``."""
        return int(self.controls.shape[0])


def _check_horizon(horizon: Any) -> int:
    if isinstance(horizon, bool) or not isinstance(horizon, int | np.integer) or horizon < 1:
        raise ModelError(f"search horizon must be an integer >= 1; got {horizon!r}")
    return int(horizon)


def _check_inputs(
    robot: MotionModel,
    x0: Any,
    particles: Any,
    horizon: Any,
    target_position: tuple[int, int],
    max_nodes: Any,
) -> tuple[FloatArray, FloatArray, int, int]:
    """Validated ``x0``, ``particles``, ``horizon`` and ``max_nodes`` (one-line errors)."""
    if not implements(robot, MotionModel):
        raise ModelError(
            "search robot must implement the MotionModel protocol (controls, state_dim,"
            " control_representatives, step, distance, position, metric_coordinates)"
        )
    N = _check_horizon(horizon)
    n_x = int(robot.state_dim)
    x = as_float_array("search x0", x0, ndim=1)
    if x.shape != (n_x,):
        raise ModelError(f"search x0 must have shape ({n_x},) (robot state); got {x.shape}")
    p = as_float_array("search particles", particles)
    if p.ndim != 3 or p.shape[0] < 1 or p.shape[1] != N + 1 or p.shape[2] < 1:
        raise ModelError(
            f"search particles must have shape (M, horizon + 1 = {N + 1}, n_y) with M >= 1"
            f" (sampled target trajectories, row 0 at planning time); got {p.shape}"
        )
    if (
        len(target_position) != 2
        or any(isinstance(i, bool) or not isinstance(i, int | np.integer) for i in target_position)
        or not all(0 <= i < p.shape[2] for i in target_position)
    ):
        raise ModelError(
            f"search target_position must be two indices below n_y = {p.shape[2]} (the"
            f" target's planar position in its state); got {target_position!r}"
        )
    if isinstance(max_nodes, bool) or not isinstance(max_nodes, int | np.integer) or max_nodes < 1:
        raise ModelError(f"search max_nodes must be an integer >= 1; got {max_nodes!r}")
    return x, p, N, int(max_nodes)


def _detections(sensor: SensorModel, states: FloatArray, targets: FloatArray) -> BoolArray:
    """``(L, M)``: whether each of ``L`` robot states detects each of ``M`` target states."""
    hit = np.asarray(sensor.detects(states[:, None, :], targets[None, :, :]), dtype=bool)
    shape = (states.shape[0], targets.shape[0])
    if hit.shape != shape:
        raise ModelError(
            f"sensor.detects(x, y) must broadcast robot states (L, 1, n_x) and target states"
            f" (1, M, n_y) to (L, M) = {shape}; got {hit.shape}"
        )
    return hit


def _node_features(states: FloatArray, detected: BoolArray) -> FloatArray:
    """``(L, n_x + ⌈M/64⌉)`` rows equal exactly when the nodes' states (``-0.0`` as ``0.0``)
    and detected sets are equal: the states, then the sets packed into 64-bit words (their
    bit patterns carried in float64 columns)."""
    L, M = detected.shape
    packed = np.packbits(detected, axis=1, bitorder="little")
    words = np.zeros((L, 8 * ((M + 63) // 64)), dtype=np.uint8)
    words[:, : packed.shape[1]] = packed
    sets = words.view(np.uint64).view(np.float64)
    return np.ascontiguousarray(np.concatenate([states + 0.0, sets], axis=1))


def _merge(states: FloatArray, detected: BoolArray, depth_sum: IntArray) -> IntArray:
    """Indices (sorted) of the nodes kept: of each group of nodes with equal state and
    detected set, the one with the smallest sum of first detection steps, the first among
    equals (exact; see the module docstring)."""
    L = states.shape[0]
    if L < 2:
        return np.arange(L, dtype=np.intp)
    _, inverse = first_occurrences(_node_features(states, detected))
    order = np.lexsort((np.arange(L), depth_sum, inverse))
    group = inverse[order]
    leads = np.ones(L, dtype=bool)
    leads[1:] = group[1:] != group[:-1]
    return np.sort(order[leads]).astype(np.intp)


def check_search_memory(nodes: int, particles: int, n_x: int, k: int) -> None:
    """Refuse depth ``k`` of the search, ``nodes`` successors against ``particles``
    particles, if :func:`infoacq.budget.detection_search_bytes` exceeds the memory budget,
    naming the most particles that fit.

    Raises:
        MemoryBudgetError: before the depth is computed.
    """
    need = detection_search_bytes(nodes, particles, n_x)
    budget = memory_budget()
    if need <= budget:
        return
    fit = largest_fitting(lambda m: detection_search_bytes(nodes, m, n_x), budget, particles)
    check_memory(
        f"depth {k} of the re-acquisition search ({nodes:,} nodes × {particles:,} particles)",
        need,
        f"at most {fit} particles fit at this depth (search_particles), or lower the"
        f" search_horizon below {k}",
        budget,
    )


def detection_search(
    robot: MotionModel,
    x0: Any,
    sensor: SensorModel,
    particles: Any,
    horizon: int = DEFAULT_SEARCH_HORIZON,
    *,
    target_position: tuple[int, int] = (0, 1),
    max_nodes: int = DEFAULT_SEARCH_MAX_NODES,
    obstacles: ObstacleMap | None = None,
) -> SearchPlan:
    """The control sequence that maximises the probability of detecting the target.

    Exact search over all sequences of representative controls (``robot.step`` over
    ``robot.control_representatives``) with merging of identical nodes (same robot state and
    same set of particles already detected); the objective, its tie-breaks, the exactness
    argument and the complexity are in the module docstring.

    Args:
        robot: the sensing robot (finite control set ``U``).
        x0: ``(n_x,)`` robot state at planning time.
        sensor: the sensor; ``sensor.detects(x, y)`` decides each detection.
        particles: ``(M, horizon + 1, n_y)`` sampled target trajectories; row ``[i, 0]`` is
            particle ``i`` at planning time (not tested: detections count at depths
            ``1..horizon``).
        horizon: the number of steps ``N >= 1`` (default :data:`DEFAULT_SEARCH_HORIZON`).
        target_position: the indices of the target's planar position in its state (for the
            distance tie-break; the paper's sensor's ``target_position``).
        max_nodes: the most nodes one depth may hold after merging.
        obstacles: the obstacles (None or the empty map: none); a control whose swept path
            is blocked (:func:`~infoacq.models.obstacle_map.admissible_controls`) is not taken.

    Returns:
        The optimal :class:`SearchPlan`.

    Raises:
        ModelError: on a robot that is not a :class:`MotionModel`, wrong shapes, NaN or
            infinite values, a horizon below 1, or a sensor whose ``detects`` does not
            broadcast.
        PlanningError: if a depth would hold more than ``max_nodes`` nodes (lower the
            horizon or the number of particles), or if obstacles block every path of
            ``horizon`` steps.
        MemoryBudgetError: if a depth would exceed the memory budget
            (:func:`check_search_memory`, before it is computed).
    """
    x, p, N, budget = _check_inputs(robot, x0, particles, horizon, target_position, max_nodes)
    obstacles = ObstacleMap() if obstacles is None else obstacles
    M = p.shape[0]
    reps = np.unique(np.asarray(robot.control_representatives, dtype=np.intp))
    m_r = reps.shape[0]
    states = x[None, :]
    detected = np.zeros((1, M), dtype=bool)
    depth_sum = np.zeros(1, dtype=np.int64)
    parents: list[IntArray] = []
    controls: list[IntArray] = []
    layers = [states]
    expanded = 0
    for k in range(1, N + 1):
        L = states.shape[0]
        check_search_memory(L * m_r, M, int(x.shape[0]), k)
        succ = np.asarray(robot.step(states), dtype=np.float64)[:, reps].reshape(L * m_r, -1)
        parent = np.repeat(np.arange(L, dtype=np.intp), m_r)
        control = np.tile(reps, L)
        if not obstacles.is_empty:
            open_ = admissible_controls(robot, obstacles, states)[:, reps].reshape(-1)
            if not open_.any():
                raise PlanningError(
                    f"the detection search finds no path of {N} steps that avoids the"
                    f" obstacles (every move at depth {k} is blocked); lower the horizon"
                )
            succ, parent, control = succ[open_], parent[open_], control[open_]
        expanded += succ.shape[0]
        hit = _detections(sensor, succ, p[:, k])
        before = detected[parent]
        sums = depth_sum[parent] + k * np.count_nonzero(hit & ~before, axis=1)
        after = before | hit
        kept = _merge(succ, after, sums)
        if kept.shape[0] > budget:
            raise PlanningError(
                f"the detection search holds {kept.shape[0]} nodes at depth {k}, above"
                f" max_nodes = {budget}; lower the horizon ({N}) or the particles ({M})"
            )
        states, detected, depth_sum = succ[kept], after[kept], sums[kept]
        parents.append(parent[kept])
        controls.append(control[kept])
        layers.append(states)

    count = detected.sum(axis=1)
    mean = p[:, N][:, list(target_position)].mean(axis=0)
    offset = robot.position(states) - mean
    distance = np.sqrt(np.sum(offset * offset, axis=-1))
    # lexsort: the last key is the primary one; the node index (control order) breaks ties.
    best = int(np.lexsort((np.arange(count.shape[0]), distance, depth_sum, -count))[0])
    return _backtrack(
        robot, layers, parents, controls, best, detected, depth_sum, distance, expanded
    )


def _backtrack(
    robot: MotionModel,
    layers: list[FloatArray],
    parents: list[IntArray],
    controls: list[IntArray],
    leaf: int,
    detected: BoolArray,
    depth_sum: NDArray[np.int64],
    distance: FloatArray,
    expanded: int,
) -> SearchPlan:
    """The plan of node ``leaf`` of the last depth, followed back to the root."""
    N = len(parents)
    path = np.empty(N, dtype=np.intp)
    states = np.empty((N + 1, layers[0].shape[1]))
    node = leaf
    for k in range(N, 0, -1):
        states[k] = layers[k][node]
        path[k - 1] = controls[k - 1][node]
        node = int(parents[k - 1][node])
    states[0] = layers[0][0]
    found = detected[leaf].copy()
    hits = int(found.sum())
    return SearchPlan(
        controls=path,
        control_values=np.asarray(robot.controls, dtype=np.float64)[path],
        states=states,
        probability=hits / found.shape[0],
        expected_detection_step=float(depth_sum[leaf]) / hits if hits else float("nan"),
        detected=found,
        final_distance=float(distance[leaf]),
        nodes_expanded=expanded,
    )
