"""Exact reachable sets of robot states, remembered across receding-horizon steps.

:func:`reachable_states` gives the sets ``X_1 .. X_N`` of distinct robot states reachable
from a start after ``1..N`` controls (breadth-first over the representative controls,
duplicates dropped exactly, rows in lexicographic order); the certificate
(:mod:`~infoacq.planning.certification`) bounds the sensor information over them. Receding
horizon control starts each plan from a successor of the previous start, whose sets are
nested in the previous ones, so the sets of recent starts are kept with their successor
structure and a successor's sets are read off them; only the missing last layer is
expanded.
"""

from __future__ import annotations

import math
import threading
import weakref
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._validate import FloatArray
from ..errors import PlanningError
from ..models.obstacle_map import ObstacleMap, admissible_controls
from ..models.robot import MotionModel
from .layer import first_occurrences

__all__ = [
    "DEFAULT_MAX_STATES",
    "forget_reachable_sets",
    "longest_admissible_path",
    "reachable_prefix",
    "reachable_states",
]

#: Default limit on the number of distinct robot states in one reachable layer.
DEFAULT_MAX_STATES = 2_000_000


def _unique_rows_inverse(X: FloatArray) -> tuple[FloatArray, np.ndarray]:
    """Distinct rows of ``X`` in lexicographic order and, for every row, the index of its
    distinct row (exact equality; ``-0.0`` and ``0.0`` identified).

    Duplicates are dropped by a compiled hash table, then the (far fewer) distinct rows are
    sorted lexicographically over the columns: much faster than ``np.unique(axis=0)``, which
    sorts the rows as opaque byte strings, and than sorting every row first.
    """
    X = np.ascontiguousarray(np.asarray(X, dtype=np.float64) + 0.0)
    if X.shape[0] == 0:
        return X.copy(), np.zeros(0, dtype=np.intp)
    first, inverse = first_occurrences(X)
    U = X[first]
    order = np.lexsort(U.T[::-1])
    rank = np.empty(order.shape[0], dtype=np.intp)
    rank[order] = np.arange(order.shape[0])
    return U[order], rank[inverse]


def _unique_rows(X: FloatArray) -> FloatArray:
    """Distinct rows (exact equality; ``-0.0`` and ``0.0`` identified), in lexicographic order."""
    return _unique_rows_inverse(X)[0]


@dataclass(frozen=True, eq=False)
class _Reach:
    """The reachable sets from one start, with their successor structure.

    ``layers[j]`` is ``X_{j+1}`` (sorted distinct rows); ``links[j]`` is ``(|X_j|, m)``: the
    index in ``X_{j+1}`` of each successor of each state of ``X_j`` (``X_0`` = the start), -1
    where an obstacle blocks the control.
    """

    layers: tuple[FloatArray, ...]
    links: tuple[np.ndarray, ...]


#: Reachable sets of recent starts, per motion model (receding-horizon control starts each
#: plan from a successor of the previous start, whose sets are nested in the previous ones).
_REACH_CACHE: weakref.WeakKeyDictionary[Any, OrderedDict[bytes, _Reach]] = (
    weakref.WeakKeyDictionary()
)
#: Starts remembered per motion model.
_REACH_CACHE_SIZE = 8
_REACH_LOCK = threading.Lock()
#: The same per obstacle map (the sets with obstacles depend on the map too).
_MAP_REACH_CACHE: weakref.WeakKeyDictionary[
    ObstacleMap, weakref.WeakKeyDictionary[Any, OrderedDict[bytes, _Reach]]
] = weakref.WeakKeyDictionary()


def forget_reachable_sets() -> None:
    """Forget every remembered reachable set (the process's state of a fresh start)."""
    with _REACH_LOCK:
        _REACH_CACHE.clear()
        _MAP_REACH_CACHE.clear()


def _too_many_states(k: int, count: int, max_states: int) -> PlanningError:
    return PlanningError(
        f"the reachable set at step {k} has {count:,} distinct robot states, more than"
        f" max_states={max_states:,}; pass a larger max_states or a shorter horizon"
    )


def _expand_reach(
    robot: MotionModel,
    reps: np.ndarray,
    frontier: FloatArray,
    k: int,
    max_states: int,
    obstacles: ObstacleMap,
) -> tuple[FloatArray, np.ndarray]:
    """``(X_k, links)``: the distinct successors of ``frontier`` under its admissible
    controls and each one's index (-1 for a control blocked by ``obstacles``)."""
    succ = robot.step(frontier)[:, reps].reshape(-1, frontier.shape[-1])
    if obstacles.is_empty:
        X, inverse = _unique_rows_inverse(succ)
    else:
        keep = admissible_controls(robot, obstacles, frontier)[:, reps].reshape(-1)
        X, kept = _unique_rows_inverse(succ[keep])
        inverse = np.full(succ.shape[0], -1, dtype=np.intp)
        inverse[keep] = kept
    if X.shape[0] > max_states:
        raise _too_many_states(k, X.shape[0], max_states)
    return X, inverse.reshape(frontier.shape[0], reps.shape[0])


def _from_parent(parent: _Reach, i: int, steps: int) -> tuple[list[FloatArray], list[np.ndarray]]:
    """Up to ``steps`` layers (and links) from state ``i`` of the parent's ``X_1``: its
    descendants in the parent's later layers (the same rows in the same order as a fresh
    search, since sorted indices keep the rows' lexicographic order)."""
    layers: list[FloatArray] = []
    links: list[np.ndarray] = []
    current = np.array([i], dtype=np.intp)
    for j in range(1, min(steps, len(parent.layers) - 1) + 1):
        successors = parent.links[j][current]  # indices into the parent's layer j + 1
        open_ = successors >= 0  # controls not blocked by an obstacle
        reached = np.zeros(parent.layers[j].shape[0], dtype=bool)
        reached[successors[open_]] = True
        chosen = np.flatnonzero(reached)  # sorted indices
        position = np.cumsum(reached) - 1  # index of each chosen row in the new layer
        layer = parent.layers[j][chosen]
        layer.setflags(write=False)
        layers.append(layer)
        links.append(np.where(open_, position[np.maximum(successors, 0)], -1))
        current = chosen
    return layers, links


def _check_sizes(layers: Sequence[FloatArray], max_states: int) -> None:
    for k, X in enumerate(layers, start=1):
        if X.shape[0] > max_states:
            raise _too_many_states(k, X.shape[0], max_states)


def _known_start(
    cache: OrderedDict[bytes, _Reach], key: bytes, start: FloatArray, steps: int
) -> tuple[list[FloatArray], list[np.ndarray]]:
    """The layers (and links) already known for ``start``: its own, or those of a cached
    start of which it is a successor; empty lists if none."""
    hit = cache.get(key)
    if hit is not None:
        cache.move_to_end(key)
        return list(hit.layers[:steps]), list(hit.links[:steps])
    for parent in reversed(cache.values()):
        match = np.flatnonzero(np.all(parent.layers[0] == start, axis=1))
        if match.size:
            return _from_parent(parent, int(match[0]), steps)
    return [], []


def reachable_states(
    robot: MotionModel,
    x0: FloatArray,
    steps: int,
    *,
    max_states: int = DEFAULT_MAX_STATES,
    obstacles: ObstacleMap | None = None,
) -> list[FloatArray]:
    """The exact sets of robot states reachable after ``1..steps`` admissible controls.

    Breadth-first search from ``x0`` over the robot's representative controls (one per class
    of controls with identical successors), de-duplicating equal states exactly. The sets of
    recent starts are remembered per motion model: when ``x0`` is one of them or one of their
    successors (as in receding-horizon control), the known layers are its descendants there
    and only the missing layers are expanded (the same rows in the same order as a fresh
    search). With ``obstacles``, a control whose swept path is blocked
    (:func:`~infoacq.models.obstacle_map.admissible_controls`) is not taken, so the sets hold only
    states the planner can reach.

    Args:
        robot: the motion model.
        x0: ``(n_x,)`` the start state.
        steps: how many steps.
        max_states: refuse a layer with more distinct states than this.
        obstacles: the obstacles (None or the empty map: none).

    Returns:
        ``[X_1, ..., X_steps]``, ``X_k`` of shape ``(S_k, n_x)`` (read-only arrays).

    Raises:
        PlanningError: if a layer exceeds ``max_states``.
    """
    return reachable_prefix(robot, x0, steps, max_states=max_states, obstacles=obstacles)


def reachable_prefix(
    robot: MotionModel,
    x0: FloatArray,
    steps: int,
    *,
    max_states: int = DEFAULT_MAX_STATES,
    max_work: int | None = None,
    obstacles: ObstacleMap | None = None,
) -> list[FloatArray]:
    """The first exact reachable sets ``X_1, ..., X_K`` (``K <= steps``) whose sizes sum to
    at most ``max_work`` (all ``steps`` of them when ``max_work`` is None).

    A layer ``X_{k+1}`` is expanded only if ``|X_1| + … + |X_k| + m |X_k| <= max_work``
    and, with a budget, ``m |X_k| <= max_states`` (``m`` representative controls;
    ``|X_{k+1}| <= m |X_k|``), so the states visited — and the successors generated — never
    exceed the budget, and under a budget no layer can exceed ``max_states`` (the certificate
    relaxes the later steps instead); the layers returned are exactly those of
    :func:`reachable_states` (a prefix of them). Remembered layers (expanded earlier, maybe
    under a larger budget) are cut by the same rule, so the result is that of a fresh search
    whatever ran before in the process.

    Args:
        robot: the motion model.
        x0: ``(n_x,)`` the start state.
        steps: how many steps at most.
        max_states: refuse a layer with more distinct states than this.
        max_work: the budget on ``|X_1| + … + |X_K|``; None: no budget.
        obstacles: the obstacles (None or the empty map: none).

    Returns:
        ``[X_1, ..., X_K]`` (read-only arrays), ``0 <= K <= steps``.

    Raises:
        PlanningError: without a budget, if a layer exceeds ``max_states``.
    """
    steps = int(steps)
    budget = math.inf if max_work is None else int(max_work)
    start = np.ascontiguousarray(np.asarray(x0, dtype=np.float64).reshape(1, -1) + 0.0)
    key = start.tobytes()
    obstacles = ObstacleMap() if obstacles is None else obstacles
    with _REACH_LOCK:
        caches = (
            _REACH_CACHE
            if obstacles.is_empty
            else _MAP_REACH_CACHE.setdefault(obstacles, weakref.WeakKeyDictionary())
        )
        try:
            cache = caches.setdefault(robot, OrderedDict())
        except TypeError:  # a motion model that cannot be weakly referenced: no memory
            cache = OrderedDict()
        layers, links = _known_start(cache, key, start[0], steps)
    reps = np.unique(np.asarray(robot.control_representatives, dtype=np.intp))
    m, bounded = reps.shape[0], max_work is not None
    # Remembered layers obey the rule of fresh ones (whatever budget they were expanded under).
    keep = _fresh_length([X.shape[0] for X in layers], m, budget, max_states, bounded)
    layers, links = layers[:keep], links[:keep]
    _check_sizes(layers, max_states)
    if len(layers) < steps:
        frontier = layers[-1] if layers else start
        work = sum(X.shape[0] for X in layers)
        expanded = False
        while len(layers) < steps and _may_expand(
            work, frontier.shape[0], m, budget, max_states, bounded
        ):
            X, link = _expand_reach(robot, reps, frontier, len(layers) + 1, max_states, obstacles)
            X.setflags(write=False)
            layers.append(X)
            links.append(link)
            frontier = X
            work += X.shape[0]
            expanded = True
        if expanded:
            with _REACH_LOCK:
                known = cache.get(key)
                if known is None or len(known.layers) < len(layers):
                    cache[key] = _Reach(tuple(layers), tuple(links))
                cache.move_to_end(key)
                while len(cache) > _REACH_CACHE_SIZE:
                    cache.popitem(last=False)
    return layers


def _may_expand(
    work: int, frontier: int, m: int, budget: float, max_states: int, bounded: bool
) -> bool:
    """Whether the budget rule of :func:`reachable_prefix` expands the next layer: after
    ``work = |X_1| + … + |X_k|`` states, from ``frontier = |X_k|`` states (``|X_0| = 1``) with
    ``m`` representative controls, ``work + m |X_k| <= budget`` and, under a budget,
    ``m |X_k| <= max_states``."""
    return work + m * frontier <= budget and (not bounded or m * frontier <= max_states)


def _fresh_length(
    sizes: Sequence[int], m: int, budget: float, max_states: int, bounded: bool
) -> int:
    """How many of the layers of sizes ``sizes`` (``|X_1|, |X_2|, …``) a fresh search under
    the same rule (:func:`_may_expand`) expands: the remembered layers of a start may have
    been expanded under a larger budget, and a certificate must not depend on that."""
    work, frontier = 0, 1
    for k, size in enumerate(sizes):
        if not _may_expand(work, frontier, m, budget, max_states, bounded):
            return k
        work, frontier = work + size, size
    return len(sizes)


def _admissible_successors(
    robot: MotionModel, reps: np.ndarray, x: FloatArray, obstacles: ObstacleMap
) -> FloatArray:
    """The distinct successors of state ``x`` under its admissible representative controls,
    in control order (one row per distinct state)."""
    succ = np.asarray(robot.step(x[None]), dtype=np.float64)[0][reps] + 0.0
    succ = succ[admissible_controls(robot, obstacles, x[None])[0][reps]]
    _, first = np.unique(succ, axis=0, return_index=True)
    return succ[np.sort(first)]


@dataclass
class _Frame:
    """A state on the depth-first search's path: its successors still to try and the longest
    path found from it so far."""

    key: bytes
    children: FloatArray
    next: int = 0
    longest: int = 0


def longest_admissible_path(
    robot: MotionModel, x0: FloatArray, steps: int, obstacles: ObstacleMap | None = None
) -> int:
    """The most admissible controls in a row from ``x0``, up to ``steps``: ``steps`` if a
    path of ``steps`` controls avoids the obstacles, else ``K < steps`` where every path of
    ``K + 1`` controls is blocked (``X_{K+1}`` of :func:`reachable_states` is empty).

    This is when the planners' expansion refuses: it drops the (node, control) pairs that
    :func:`~infoacq.models.obstacle_map.admissible_controls` blocks, and a full search tree's
    robot states at depth ``k`` are ``X_k``, so a plan of ``steps`` controls exists from
    ``x0`` exactly when this returns ``steps``. A depth-first search with the longest path of
    every exhausted state remembered: a free world costs ``steps`` expansions, a trapped
    one at most one per reachable state.

    Args:
        robot: the motion model.
        x0: ``(n_x,)`` the start state.
        steps: the horizon ``N >= 0``.
        obstacles: the obstacles (None or the empty map: none, every path is free).
    """
    steps = int(steps)
    obstacles = ObstacleMap() if obstacles is None else obstacles
    if obstacles.is_empty or steps <= 0:
        return max(steps, 0)
    reps = np.unique(np.asarray(robot.control_representatives, dtype=np.intp))
    start = np.asarray(x0, dtype=np.float64) + 0.0
    known: dict[bytes, int] = {}  # exhausted states: their longest path (exact, < their cap)
    path = [_Frame(start.tobytes(), _admissible_successors(robot, reps, start, obstacles))]
    while True:
        frame = path[-1]
        if frame.next < frame.children.shape[0]:
            child = frame.children[frame.next]
            frame.next += 1
            depth = len(path)  # the child's
            if depth == steps:
                return steps
            key = child.tobytes()
            if key in known:
                if depth + known[key] >= steps:
                    return steps
                frame.longest = max(frame.longest, 1 + known[key])
                continue
            path.append(_Frame(key, _admissible_successors(robot, reps, child, obstacles)))
            continue
        path.pop()
        known[frame.key] = frame.longest  # no path of its cap: exact (so no cycle either)
        if not path:
            return frame.longest
        path[-1].longest = max(path[-1].longest, 1 + frame.longest)
