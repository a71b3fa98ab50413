"""The planning problem (paper Section II-B): :class:`PlanningProblem` and its targets.

A :class:`PlanningProblem` bundles what the tree search needs: the robot, its start state
``x0``, the sensor, the targets (:class:`TrackedTarget`: each one's model, mean ``y0`` and
covariance ``Σ0`` at planning time, optional samples, weight), the horizon ``N``, the cost and
the filter. Every planner returns a :class:`~infoacq.planning.result.Plan`
(:mod:`~infoacq.planning.result` holds the result types; they still import from here). The
costs are defined in :mod:`~infoacq.planning.objective`; a problem's
:attr:`~PlanningProblem.objective` is the one the engine evaluates. How a search runs is not
part of the problem (:class:`~infoacq.planning.execution.ExecutionOptions`).

Sensor noise that depends on where the target is (``R(x, y)``, e.g. a range sensor) is
evaluated at the *predicted target mean* ``y_k = A_{k-1} y_{k-1}`` (``y_0`` given), i.e. the
mean propagated with the unknown input taken as zero: the planner cannot know ``d``, and the
covariances (hence the plan) must not depend on measurement values.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np

from .._validate import FloatArray, as_float_array, check_covariance, implements
from ..errors import ModelError
from ..estimation.base import CovarianceMap
from ..estimation.observability import check_input_observable
from ..estimation.registry import FILTERS, filter_spec
from ..models.obstacle_map import ObstacleMap
from ..models.robot import AdmissibleControls, MotionModel, SweptPath
from ..models.sensor_protocol import SensorModel
from ..models.target import LinearTarget
from .objective import (
    COSTS,
    CostName,
    Objective,
    block_cost_bound,
    check_cost,
    check_weights,
    has_input_term,
)
from .result import IntArray, Plan, PlanStats, plan_to_dict, summed_stats

__all__ = [
    "COSTS",
    "CostName",
    "Plan",
    "PlanStats",
    "PlanningProblem",
    "TargetBlocks",
    "TrackedTarget",
    "plan_to_dict",
    "predicted_target_means",
    "summed_stats",
]


def _check_index(name: str, value: Any, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise ModelError(f"{name} must be an integer >= {minimum}; got {value!r}")
    if int(value) < minimum:
        raise ModelError(f"{name} must be an integer >= {minimum}; got {value!r}")
    return int(value)


def predicted_target_means(target: LinearTarget, y0: FloatArray, k0: int, N: int) -> FloatArray:
    """``y_k = A_{k0+k-1} y_{k-1}`` for ``k = 0..N`` (unknown input taken as zero).

    Returns:
        ``(N + 1, n_y)``; row 0 is ``y0``.
    """
    out = np.empty((N + 1, y0.shape[0]))
    out[0] = y0
    for k in range(1, N + 1):
        A, _, _ = target.matrices(k0 + k - 1)
        out[k] = A @ out[k - 1]
    return out


@dataclass(frozen=True, eq=False)
class TrackedTarget:
    """One target of a planning problem: its model, its estimate at planning time, optional
    sampled trajectories and its weight in the cost.

    Targets are independent and their identities known (no data association): the belief is
    block-diagonal, one block per target (and per sampled trajectory of that target), and the
    cost is the weighted sum of the targets' costs (``docs/guide/several-targets.md``).

    Attributes:
        model: its model ``y' = A y + G d + w`` (every target of a problem has the same
            ``n_y`` and ``n_d``).
        y0: ``(n_y,)`` its mean at planning time (used for ``R(x, y)``).
        Sigma0: ``(n_y, n_y)`` its covariance at planning time (positive definite).
        samples: optional ``(K, N + 1, n_y)`` sampled trajectories of this target (row
            ``[i, 0]`` is sample ``i``'s state at planning time). With samples, ``C`` and
            ``R`` of block ``i`` at depth ``k`` are evaluated at ``samples[i, k]`` and the
            target's cost is the mean over its samples
            (``docs/research/expected-information.md``); None: one path, the predicted mean.
        weight: ``β > 0``, its weight in the cost (default 1).
    """

    model: LinearTarget
    y0: Any
    Sigma0: Any
    samples: Any = None
    weight: float = 1.0


@dataclass(frozen=True, eq=False)
class TargetBlocks:
    """What the search derives for one target of a problem: where its blocks sit on the
    nodes' block axis, its predicted means and its covariance map.

    Attributes:
        index: the target's position in :attr:`PlanningProblem.targets`.
        target: the (validated) target.
        means: ``(N + 1, n_y)`` its predicted means ``y_0..y_N`` (``d`` taken as zero).
        covariance_map: the map ``(Σ, C, R, k) -> (ρ(Σ), ρᵈ(Σ))`` of the problem's filter for
            this target's model.
        slice: its blocks on the block axis of the nodes' covariances.
    """

    index: int
    target: TrackedTarget
    means: FloatArray
    covariance_map: CovarianceMap
    slice: slice

    @property
    def count(self) -> int:
        """``K_t``: its number of blocks (its samples, else 1)."""
        return int(self.slice.stop - self.slice.start)

    @property
    def samples(self) -> FloatArray | None:
        """Its ``(K, N + 1, n_y)`` sampled trajectories, or None."""
        return cast(FloatArray | None, self.target.samples)

    @property
    def paths(self) -> FloatArray:
        """``(K_t, N + 1, n_y)`` the paths the sensor is evaluated along: its samples, or its
        predicted means as one path."""
        return self.means[None] if self.target.samples is None else self.target.samples


@dataclass(frozen=True, eq=False)
class PlanningProblem:
    """An instance of eq. ``problem_reduce`` (``cost="state"``) or ``problem1``.

    The tree search starts at ``(x0, Σ0)`` at time index ``k0``; layer ``k`` (``1..N``) holds
    the nodes ``(x_k, Σ_k, Σᵈ_{k-1})`` with ``x_k = f(x_{k-1}, u_{k-1})`` and
    ``(Σ_k, Σᵈ_{k-1}) = ρ(Σ_{k-1})`` evaluated with ``C`` and ``R(x_k, y_k)``, where ``y_k`` is
    a target's mean propagated by ``A`` with the unknown input taken as zero
    (``y_k = A_{k0+k-1} y_{k-1}``) — sensor noise depending on the target's position is
    planned against this predicted mean, not against the (unknown) true target.

    Every node carries ``B = Σ_t K_t`` covariance blocks: each target's (``K_t`` its samples,
    else 1), in the order of :attr:`targets` (:attr:`block_slices`). The cost is
    ``Σ_t β_t J_t(σ)``, ``J_t`` target ``t``'s cost (the mean over its blocks): the blocks'
    costs weighted by :attr:`block_weights` (:attr:`objective`). One target is a tuple of one.

    Attributes:
        robot: the sensing robot (finite control set ``U``; a team is one robot).
        x0: ``(n_x,)`` robot state at planning time.
        sensor: the sensor model (``C(x, y)`` and ``R(x, y)``).
        targets: the targets (:class:`TrackedTarget`, at least one), each with its model,
            estimate, optional samples and weight.
        horizon: the planning horizon ``N >= 1``.
        cost: a name of :data:`~infoacq.planning.objective.COSTS`: ``"state"``
            (``log det Σ_N``, eq. ``problem_reduce``, default) or ``"state+input"``
            (``log det Σ_N + log det Σᵈ_{N-1}``, eq. ``problem1``); :attr:`objective` is its
            :class:`~infoacq.planning.objective.Objective`.
        filter: a name of :data:`infoacq.estimation.FILTERS`: ``"uif"`` (unknown-input
            filter, eq. ``neat_update``; default) or ``"kalman"`` (the baseline that ignores
            ``d``; no input estimate, so only ``cost="state"``).
        k0: time index of planning time (matters for time-varying targets; the transition
            ``k → k+1`` of the tree uses ``model.matrices(k0 + k)``).
        filter_parameters: keyword parameters of the filter's covariance map
            (:attr:`~infoacq.estimation.registry.FilterSpec.parameters`, e.g. the IMM's
            ``transition`` and ``manoeuvre_variance``); default: the filter's defaults.
        obstacles: the obstacles (default: none). A control whose swept path
            (:class:`~infoacq.models.robot.SweptPath`) touches one is not a control there:
            the search drops it (:func:`~infoacq.models.obstacle_map.admissible_controls`); with the
            empty map nothing is checked.

    Raises:
        ModelError: on wrong shapes, a covariance that is not positive definite, ``N < 1``,
            an unknown cost or filter, ``"state+input"`` with the Kalman filter, a
            time-varying target not defined over the horizon, or an unobservable input
            (``rank(C G) < n_d`` with the unknown-input filter), or target samples that are
            not a finite ``(K, N + 1, n_y)`` array; ``obstacles`` that is not an
            :class:`~infoacq.models.obstacle_map.ObstacleMap`, or a non-empty map with a robot
            without ``swept_path`` (a start inside an obstacle is refused by the search: no control
            is admissible there); no targets, a weight that is not a finite number > 0, or
            targets with different ``n_y`` or ``n_d`` (the message names the target).
    """

    robot: MotionModel
    x0: FloatArray
    sensor: SensorModel
    targets: Sequence[TrackedTarget]
    horizon: int
    cost: CostName = "state"
    filter: str = "uif"
    k0: int = 0
    filter_parameters: Mapping[str, Any] = field(default_factory=dict)
    obstacles: ObstacleMap = field(default_factory=ObstacleMap)
    _derived: dict[str, Any] = field(init=False, repr=False, default_factory=dict)

    def __post_init__(self) -> None:
        if not implements(self.robot, MotionModel):
            raise ModelError(
                "problem.robot must implement the MotionModel protocol (controls, state_dim,"
                " control_representatives, step, distance, position, metric_coordinates)"
            )
        if not implements(self.sensor, SensorModel):
            raise ModelError(
                "problem.sensor must implement SensorModel (n_z, observation_matrix,"
                " noise_covariance, measurement, linearized_measurement, detects,"
                " miss_covariance, detected_state)"
            )
        n_x = int(self.robot.state_dim)
        x0 = as_float_array("problem.x0", self.x0, ndim=1)
        if x0.shape != (n_x,):
            raise ModelError(f"problem.x0 must have shape ({n_x},) (robot state); got {x0.shape}")
        x0 = x0.copy()
        x0.setflags(write=False)
        object.__setattr__(self, "x0", x0)
        _check_obstacles(self.obstacles, self.robot)
        N = _check_index("problem.horizon", self.horizon, 1)
        k0 = _check_index("problem.k0", self.k0, 0)
        object.__setattr__(self, "horizon", N)
        object.__setattr__(self, "k0", k0)
        check_cost(self.cost)
        if self.filter not in FILTERS:
            raise ModelError(
                f"problem.filter must be one of {', '.join(map(repr, FILTERS))}; got"
                f" {self.filter!r}"
            )
        spec = filter_spec(self.filter)
        if has_input_term(self.cost) and not spec.estimates_input:
            raise ModelError(
                f"cost {self.cost!r} needs the unknown-input estimate, which filter"
                f" {self.filter!r} does not produce; use a filter that estimates it (e.g."
                " filter='uif') or cost='state'"
            )
        parameters = dict(self.filter_parameters)
        object.__setattr__(self, "filter_parameters", parameters)
        observable: set[bytes] = set()
        self._derived.update(spec=spec, observable=observable)
        targets = tuple(self._checked_target(i, t) for i, t in enumerate(_target_tuple(self)))
        check_weights(
            [t.weight for t in targets],
            [block_cost_bound(int(t.model.n_y), int(t.model.n_d)) for t in targets],
            [f"problem.targets[{i}].weight" for i in range(len(targets))],
        )
        object.__setattr__(self, "targets", targets)
        maps = tuple(spec.make_map(t.model, **parameters) for t in targets)
        self._derived["maps"] = maps
        self._derived.update(_block_layout(self, targets, maps))

    def _checked_target(self, i: int, t: TrackedTarget) -> TrackedTarget:
        """Target ``i`` validated (read-only copies)."""
        name = f"problem.targets[{i}]"
        model = t.model
        for attr in ("n_y", "n_d", "matrices"):
            if not hasattr(model, attr):
                raise ModelError(
                    f"{name}.model must be a LinearTarget (it has no {attr!r}); got"
                    f" {type(model).__name__}"
                )
        n_y = int(model.n_y)
        if i > 0:
            first = self.targets[0].model
            if (n_y, int(model.n_d)) != (int(first.n_y), int(first.n_d)):
                raise ModelError(
                    f"{name} has n_y = {n_y}, n_d = {int(model.n_d)} but targets[0] has n_y ="
                    f" {int(first.n_y)}, n_d = {int(first.n_d)}; every target of a problem"
                    " needs the same state and input dimensions"
                )
        y0 = as_float_array(f"{name}.y0", t.y0, ndim=1)
        if y0.shape != (n_y,):
            raise ModelError(f"{name}.y0 must have shape ({n_y},) (target mean); got {y0.shape}")
        Sigma0 = check_covariance(f"{name}.Sigma0", t.Sigma0, n=n_y)
        C = np.asarray(self.sensor.observation_matrix(self.x0, y0))
        if C.ndim != 2 or C.shape[1] != n_y:
            raise ModelError(
                f"sensor.observation_matrix(x0, y0) must have shape (n_z, {n_y}) to observe"
                f" {name}; got {C.shape}"
            )
        y0, Sigma0 = y0.copy(), Sigma0.copy()
        y0.setflags(write=False)
        Sigma0.setflags(write=False)
        samples = _check_target_samples(f"{name}.samples", t.samples, self.horizon, n_y)
        weight = _check_weight(f"{name}.weight", t.weight)
        return TrackedTarget(model, y0, Sigma0, samples, weight)

    def _check_start(self, t: TrackedTarget, x0: FloatArray, k0: int) -> FloatArray:
        """Target ``t``'s predicted means from ``k0`` (read-only; also checks the time range)
        and, for a filter that needs it, ``rank(C G) = n_d`` along its paths."""
        means = predicted_target_means(t.model, t.y0, k0, self.horizon)
        means.setflags(write=False)
        if self._derived["spec"].needs_observable_input:
            paths = means[None] if t.samples is None else t.samples
            _check_observable(self, t.model, x0, k0, paths, self._derived["observable"])
        return means

    @property
    def n_y(self) -> int:
        """Target state dimension (the same for every target)."""
        return int(self.targets[0].model.n_y)

    @property
    def n_d(self) -> int:
        """Unknown-input dimension (the same for every target)."""
        return int(self.targets[0].model.n_d)

    @property
    def target_count(self) -> int:
        """``T``, the number of targets."""
        return len(self.targets)

    @property
    def target_blocks(self) -> tuple[TargetBlocks, ...]:
        """Per target, its blocks, predicted means and covariance map (in target order)."""
        return self._derived["parts"]

    @property
    def target_means(self) -> FloatArray:
        """``(T, N + 1, n_y)`` each target's predicted means ``y_0..y_N`` (``d`` taken as
        zero)."""
        return self._derived["means"]

    @property
    def blocks(self) -> int:
        """``B = Σ_t K_t``: covariance blocks per node (``K_t`` for a target with ``K_t``
        samples, else 1)."""
        return int(self._derived["blocks"])

    @property
    def block_slices(self) -> tuple[slice, ...]:
        """Per target, its blocks on the block axis of the nodes' covariances."""
        return tuple(part.slice for part in self.target_blocks)

    @property
    def objective(self) -> Objective:
        """The cost as the engine evaluates it: per block, combined over the blocks, and
        whether it needs the input covariance (:class:`~.objective.Objective`)."""
        return self._derived["objective"]

    @property
    def block_weights(self) -> FloatArray:
        """``(B,)`` each block's weight in the cost (:attr:`.Objective.block_weights`)."""
        return self.objective.block_weights

    @property
    def root_covariances(self) -> FloatArray:
        """``(B, n_y, n_y)`` the root's blocks: each target's ``Σ0`` in each of its blocks."""
        return self._derived["root"]

    @property
    def representative_controls(self) -> IntArray:
        """Sorted indices into ``U`` of one control per class of identical successors
        (computed on first use: a large team's joint controls are built only if planned
        jointly)."""
        reps = self._derived.get("reps")
        if reps is None:
            reps = np.unique(np.asarray(self.robot.control_representatives, dtype=np.intp))
            reps.setflags(write=False)
            self._derived["reps"] = reps
        return reps

    def with_start(
        self, x0: Any, Sigma0: Any, y0: Any, k0: int, samples: Any = None
    ) -> PlanningProblem:
        """The same problem re-posed from a new start (used by receding-horizon control).

        Args:
            x0: ``(n_x,)`` the robot's state.
            Sigma0: ``(T, n_y, n_y)`` each target's covariance, in target order.
            y0: ``(T, n_y)`` each target's mean.
            k0: the time index.
            samples: None (every target planned along its predicted mean) or a sequence of
                ``T`` entries, each None or that target's ``(K_t, N + 1, n_y)`` samples (they
                are not inherited).

        Only what the new start changes is checked and derived again: the shapes and values
        of ``x0``, ``y0`` and ``Σ0`` (symmetric, positive definite by a Cholesky
        factorisation), the predicted target means, and ``rank(C G) = n_d`` for pairs
        ``(C, G)`` not already checked for this problem (none, for a constant ``C`` and a
        time-invariant target). The models, the weights, the representative controls and the
        covariance maps are shared with this problem.
        """
        T, n_y = self.target_count, self.n_y
        x = _start_vector("problem.x0", x0, int(self.robot.state_dim), "robot state")
        k = _check_index("problem.k0", k0, 0)
        S = np.asarray(Sigma0, dtype=np.float64)
        y = np.asarray(y0, dtype=np.float64)
        if S.shape != (T, n_y, n_y):
            raise ModelError(
                f"problem.Sigma0 must have shape ({T}, {n_y}, {n_y}) (one covariance per"
                f" target); got {S.shape}"
            )
        if y.shape != (T, n_y):
            raise ModelError(
                f"problem.y0 must have shape ({T}, {n_y}) (one mean per target); got {y.shape}"
            )
        per_target = [None] * T if samples is None else list(samples)
        if len(per_target) != T:
            raise ModelError(
                f"samples must hold one entry per target ({T}: None or (K, N + 1, n_y)"
                f" samples); got {len(per_target)}"
            )
        new = object.__new__(PlanningProblem)
        for f in dataclasses.fields(PlanningProblem):
            if f.init:
                object.__setattr__(new, f.name, getattr(self, f.name))
        object.__setattr__(new, "x0", x)
        object.__setattr__(new, "k0", k)
        object.__setattr__(new, "_derived", dict(self._derived))
        targets = tuple(
            TrackedTarget(
                t.model,
                _start_vector(f"problem.targets[{i}].y0", y[i], n_y, "target mean"),
                _start_covariance(f"problem.targets[{i}].Sigma0", S[i], n_y),
                _check_target_samples(
                    f"problem.targets[{i}].samples", per_target[i], self.horizon, n_y
                ),
                t.weight,
            )
            for i, t in enumerate(self.targets)
        )
        object.__setattr__(new, "targets", targets)
        new._derived.update(_block_layout(new, targets, self._derived["maps"]))
        return new


def _target_tuple(problem: PlanningProblem) -> tuple[TrackedTarget, ...]:
    """``problem.targets`` as a non-empty tuple of :class:`TrackedTarget`."""
    value = problem.targets
    if isinstance(value, TrackedTarget) or not isinstance(value, Sequence) or not value:
        raise ModelError(
            "problem.targets must be a non-empty sequence of TrackedTarget(model, y0, Sigma0,"
            f" samples=None, weight=1.0) (a tuple of one for one target); got {value!r:.80}"
        )
    for i, t in enumerate(value):
        if not isinstance(t, TrackedTarget):
            raise ModelError(
                f"problem.targets[{i}] must be a TrackedTarget(model, y0, Sigma0,"
                f" samples=None, weight=1.0); got {type(t).__name__}"
            )
    # every target validated against the first's dimensions: set them before checking
    object.__setattr__(problem, "targets", tuple(value))
    return tuple(value)


def _check_weight(name: str, value: Any) -> float:
    """A finite weight ``> 0``."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise ModelError(f"{name} must be a finite number > 0; got {value!r}")
    w = float(value)
    if not (math.isfinite(w) and w > 0):
        raise ModelError(f"{name} must be a finite number > 0; got {value!r}")
    return w


def _block_layout(
    problem: PlanningProblem,
    targets: Sequence[TrackedTarget],
    maps: Sequence[CovarianceMap],
) -> dict[str, Any]:
    """The block axis of ``targets`` at ``problem``'s start: ``parts``
    (:class:`TargetBlocks`), ``means``, ``blocks``, the ``objective`` over the blocks and
    ``root``."""
    counts = [1 if t.samples is None else int(t.samples.shape[0]) for t in targets]
    edges = np.cumsum([0, *counts]).tolist()
    means = np.stack([problem._check_start(t, problem.x0, problem.k0) for t in targets])
    means.setflags(write=False)
    parts = tuple(
        TargetBlocks(i, t, means[i], cmap, slice(lo, hi))
        for i, (t, cmap, (lo, hi)) in enumerate(
            zip(targets, maps, itertools.pairwise(edges), strict=True)
        )
    )
    objective = Objective.for_targets(problem.cost, [t.weight for t in targets], counts)
    if len(targets) == 1 and counts[0] == 1:
        root = np.array(targets[0].Sigma0[None])
    else:
        root = np.concatenate(
            [np.repeat(t.Sigma0[None], K, axis=0) for K, t in zip(counts, targets, strict=True)]
        )
    root.setflags(write=False)
    return {
        "parts": parts,
        "means": means,
        "blocks": int(edges[-1]),
        "objective": objective,
        "root": root,
    }


def _check_obstacles(obstacles: Any, robot: Any) -> None:
    """An :class:`ObstacleMap`; a non-empty one needs a robot with ``swept_path``."""
    if not isinstance(obstacles, ObstacleMap):
        raise ModelError(
            "problem.obstacles must be an ObstacleMap (ObstacleMap() for none); got"
            f" {type(obstacles).__name__}"
        )
    checks = (SweptPath, AdmissibleControls)
    if not obstacles.is_empty and not any(implements(robot, c) for c in checks):
        raise ModelError(
            f"problem.obstacles: robot {type(robot).__name__} has no swept_path(x) to check its"
            " moves against the map; implement the SweptPath protocol or plan without obstacles"
        )


def _check_target_samples(name: str, value: Any, N: int, n_y: int) -> FloatArray | None:
    """A read-only float64 copy of finite ``(K, N + 1, n_y)`` target samples (or None)."""
    if value is None:
        return None
    try:
        S = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ModelError(
            f"{name} must be a numeric (K, {N + 1}, {n_y}) array of sampled"
            f" target trajectories; got {type(value).__name__}"
        ) from None
    if S.ndim != 3 or S.shape[0] < 1 or S.shape[1:] != (N + 1, n_y):
        raise ModelError(
            f"{name} must have shape (K, {N + 1}, {n_y}) with K >= 1 (K"
            f" trajectories of N + 1 target states); got {S.shape}"
        )
    if not np.all(np.isfinite(S)):
        raise ModelError(f"{name} contains NaN or infinite entries")
    S.setflags(write=False)
    return S


def _start_vector(name: str, value: Any, n: int, what: str) -> FloatArray:
    """A read-only copy of a finite ``(n,)`` start vector."""
    v = np.array(value, dtype=np.float64)
    if v.shape != (n,):
        raise ModelError(f"{name} must have shape ({n},) ({what}); got {v.shape}")
    if not np.all(np.isfinite(v)):
        raise ModelError(f"{name} contains NaN or infinite entries; got {v.tolist()}")
    v.setflags(write=False)
    return v


def _start_covariance(name: str, value: Any, n: int) -> FloatArray:
    """A read-only copy of a finite, symmetric, positive definite ``(n, n)`` covariance.

    The tolerances of :func:`~infoacq._validate.check_covariance`; definiteness by a
    Cholesky factorisation (the full check runs when a problem is first built).
    """
    S = np.array(value, dtype=np.float64)
    ok = S.shape == (n, n) and bool(np.all(np.isfinite(S)))
    if ok:
        scale = max(1.0, float(np.max(np.abs(S))))
        ok = bool(np.all(np.abs(S - S.T) <= 1e-12 * scale + 1e-9 * np.abs(S.T)))
    if ok:
        try:
            np.linalg.cholesky(S)
        except np.linalg.LinAlgError:
            ok = False
    if not ok:  # the full check names the problem (or accepts a borderline matrix)
        S = np.array(check_covariance(name, S, n=n))
    S.setflags(write=False)
    return S


def _check_observable(
    problem: PlanningProblem,
    model: LinearTarget,
    x0: FloatArray,
    k0: int,
    paths: FloatArray,
    checked: set[bytes],
) -> None:
    """``rank(C_k G_k) = n_d`` for ``k = 0..N-1``, with ``C_k = C(x0, y_{k+1})`` along every
    path of ``paths`` ``(P, N + 1, n_y)`` of a target with ``model``; pairs in ``checked``
    (their bytes) are skipped, and pairs that pass are added to it."""
    for k in range(problem.horizon):
        _, G, _ = model.matrices(k0 + k)
        C = np.asarray(problem.sensor.observation_matrix(x0, paths[:, k + 1]), dtype=np.float64)
        g = b"|" + np.asarray(G, dtype=np.float64).tobytes()
        for C_k in C.reshape(-1, *C.shape[-2:]):
            key = C_k.tobytes() + g
            if key not in checked:
                check_input_observable(C_k, G)
                checked.add(key)
