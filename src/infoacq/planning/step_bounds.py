"""The certificate's equivalent sensors: ``(C̄_k, R̄_k)`` per step from the reachable sets.

The certificate (:mod:`~.certification`) propagates ``Σ_0`` with an upper bound
``H̄_k = C̄_kᵀ R̄_k⁻¹ C̄_k`` of the information ``H_k(x) = Cᵀ R(x, y_k)⁻¹ C`` at every robot
state ``x`` reachable at depth ``k`` (:mod:`~.reachable_sets`; the bounds over a set of
states are :mod:`~.information_bounds`). :func:`step_sensor_bounds` forms them, one
:class:`~.information_bounds.EquivalentSensor` per target path; past a work budget the
sensor's information ceiling replaces the reachable sets. A team's bound is the sum of its
robots' bounds over their own reachable sets. Why these bound every plan's covariance from
below: ``docs/research/certificate.md``.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, cast

import numpy as np

from .._validate import FloatArray, implements
from ..errors import ModelError, PlanningError
from ..models.sensor_protocol import InformationCeiling, ScalarNoise, VarianceFloor
from ..models.team import member_sensors, member_states, members
from .information_bounds import (
    BoundKind,
    EquivalentSensor,
    _scalar_multiples,
    _sqrt_factor,
    _sym,
    information_matrices,
    sensor_information_upper_bound,
)
from .problem import PlanningProblem, TargetBlocks
from .reachable_sets import DEFAULT_MAX_STATES, reachable_prefix

__all__ = ["step_sensor_bounds", "target_paths"]


class _NoCeilingError(Exception):
    """The work budget binds and the sensor has no information ceiling."""


@dataclass
class _Work:
    """The reachable-state budget shared by the relaxations of one certificate."""

    budget: int | None
    used: int = 0

    def remaining(self) -> int | None:
        return None if self.budget is None else max(self.budget - self.used, 0)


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
    robots = members(problem.robot)
    x0 = problem.x0 if x_start is None else x_start
    each = zip(
        robots, member_sensors(problem.sensor), member_states(problem.robot, x0), strict=True
    )
    per_robot = [
        _step_sensor_bounds(
            cast(
                PlanningProblem,
                _RobotView(
                    robot, sensor, x0_r, problem.horizon, problem.obstacles, problem.target_blocks
                ),
            ),
            None,
            k_start,
            max_states,
            work,
        )
        for robot, sensor, x0_r in each
    ]
    out = []
    for sensors in zip(*per_robot, strict=True):  # one path, every robot
        H = sum(information_matrices(s.C, s.R) for s in sensors)
        C = _sqrt_factor(np.asarray(H))
        R = np.broadcast_to(np.eye(C.shape[-1]), C.shape).copy()
        shortest = min(len(s.reachable) for s in sensors)  # the steps every robot enumerated
        counts = np.sum([s.reachable[:shortest] for s in sensors], axis=0).astype(np.intp)
        note = f"team: Σ of {len(robots)} robots' H̄ over their own reachable sets"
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
    :func:`_team_sensor_bounds`, for a sensor of several robots' sensors)."""
    if len(member_sensors(problem.sensor)) > 1:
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
    floor = sensor.variance_floor if implements(sensor, VarianceFloor) else None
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
