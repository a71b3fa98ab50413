"""infoacq's planners as a Stone Soup ``SensorManager``.

:class:`InfoacqSensorManager` poses a :class:`~infoacq.planning.problem.PlanningProblem`
from the tracks and the actionables (grid movable platforms, pointed sensors; one, or several
planned as a team), plans it and returns the plan's first move as Stone Soup actions, with the
plan's reward, certificate and statistics on :attr:`InfoacqSensorManager.last_plan`
(:class:`PlanReport`); ``nchoose > 1`` ranks the first moves (:func:`rank_first_actions`).
"""

from __future__ import annotations

import datetime
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np
from stonesoup.base import Property
from stonesoup.sensormanager.base import SensorManager

from ..._validate import FloatArray, implements
from ...errors import ModelError
from ...models.angles import wrap_angle
from ...models.robot import MotionModel
from ...models.sensor_protocol import RobotHeading
from ...models.target import LinearTarget
from ...models.team import (
    JOINT_CONTROLS_MAX,
    TeamRobot,
    TeamSensor,
    control_counts,
    member_controls,
    members,
)
from ...planning.execution import DEFAULT_EXECUTION, ExecutionOptions, RiccatiKernel
from ...planning.problem import PlanningProblem, TrackedTarget
from ...planning.ranking import rank_first_controls
from ...planning.registry import plan as infoacq_plan
from ...planning.result import Plan, PlanStats
from .actions import (
    MovementActions,
    Mover,
    PointingActions,
    _generators_by_kind,
    _name,
    _team_order,
    grid_moves,
    pointing_moves,
)
from .convert import from_gaussian_state, from_transition_model
from .sensor import ROTATING_RADARS, _radar_sensor, default_sensor_model

__all__ = ["InfoacqSensorManager", "PlanReport", "RankedAction", "rank_first_actions"]


class _ProblemCache:
    """The planning problems one manager posed, found again by the identities of their
    robot, target and sensor and by their horizon, cost, filter and number of targets: a new
    decision with the same models re-poses one from its start
    (:meth:`~infoacq.planning.problem.PlanningProblem.with_start`: only the start is checked
    and derived again). Each stored problem holds its models, so no other object can be taken
    for one of them. At most :attr:`SIZE` problems; the oldest goes first."""

    SIZE = 16

    def __init__(self) -> None:
        self._problems: list[tuple[tuple[Any, ...], PlanningProblem]] = []

    def pose(
        self,
        robot: MotionModel,
        x0: FloatArray,
        target: LinearTarget,
        sensor: Any,
        beliefs: Sequence[tuple[FloatArray, FloatArray]],
        horizon: int,
        cost: Any,
        filter_name: str,
    ) -> PlanningProblem:
        """The planning problem of ``robot`` at ``x0`` tracking one target of model
        ``target`` per belief ``(y0, Σ0)`` of ``beliefs`` with ``sensor``, re-posed from a
        problem posed before with the same models and settings when there is one."""
        settings = (horizon, str(cost), str(filter_name), len(beliefs))
        means = np.stack([y for y, _ in beliefs])
        covariances = np.stack([S for _, S in beliefs])
        for known_settings, known in self._problems:
            if known_settings == settings and (
                known.robot is robot and known.targets[0].model is target and known.sensor is sensor
            ):
                return known.with_start(x0, covariances, means, 0)
        problem = PlanningProblem(
            robot=robot,
            x0=x0,
            sensor=sensor,
            targets=[TrackedTarget(target, y, S) for y, S in beliefs],
            horizon=horizon,
            cost=cost,
            filter=filter_name,
        )
        self._problems.append((settings, problem))
        del self._problems[: -self.SIZE]
        return problem


@dataclass(frozen=True)
class RankedAction:
    """One first action of :meth:`InfoacqSensorManager.choose_actions`'s ranking (``nchoose
    > 1``).

    Attributes:
        config: Stone Soup's ``{actionable: (action,)}`` of every moving actionable.
        control: the first control (a joint control index for several actionables).
        reward: ``−cost`` of the plan that starts with this action and continues with the
            manager's planner from the node it leads to (``−`` the best cost achievable after
            it when that planner is exact: ``exhaustive``, ``rvi`` with ``ε = δ = 0``).
        lower_bound: a lower bound on the best cost achievable after this action (NaN
            without certification); ``−reward − lower_bound`` bounds how far ``reward`` can
            be from the best.
    """

    config: dict[Any, tuple[Any, ...]]
    control: int
    reward: float
    lower_bound: float


@dataclass(frozen=True)
class PlanReport:
    """What :meth:`InfoacqSensorManager.choose_actions` planned.

    Attributes:
        plan: infoacq's :class:`~infoacq.planning.problem.Plan`.
        problem: the planning problem it solved.
        execution: the execution options it was planned with
            (``plan(problem, method, execution=execution, ...)`` plans it again).
        actions: the chosen Stone Soup actions (the plan's first move): one per actionable
            acted on, in :attr:`actionables`' order.
        reward: ``−cost`` (``−log det Σ_N`` for ``cost="state"``).
        lower_bound: a lower bound on the optimal cost (NaN without certification).
        gap: ``cost − lower_bound``: how far from optimal the plan can be.
        stats: the search statistics.
        moves: ``(N, ·)`` the planned controls of the robots side by side: a platform's
            displacement ``[Δx, Δy]``, a pointed sensor's ``[Δx, Δy, Δθ]`` (``(N, 2)`` for
            one platform).
        actionables: the actionables acted on, in the team's order (sorted by ``id``; a
            platform before the sensor it points).
        ranking: with ``nchoose > 1``, every first action ranked best first
            (:class:`RankedAction`); empty otherwise.
        tracks: the tracks planned for, in the problem's target order (sorted by the
            tracks' ids).
    """

    plan: Plan
    problem: PlanningProblem
    execution: ExecutionOptions
    actions: tuple[Any, ...]
    reward: float
    lower_bound: float
    gap: float
    stats: PlanStats
    moves: FloatArray = field(repr=False)
    actionables: tuple[Any, ...] = ()
    ranking: tuple[RankedAction, ...] = field(default=(), repr=False)
    tracks: tuple[Any, ...] = field(default=(), repr=False)


def _last_state(track: Any) -> Any:
    """A track's last state (a bare state is its own)."""
    return track[-1] if hasattr(track, "states") else track


def _ordered_tracks(tracks: Any) -> list[Any]:
    """The tracks (Stone Soup ``Track``s, or one bare state) as a list in the targets'
    order: sorted by their ids; refuses none, several without ids, and tracks that do not
    end at the same time."""
    items: list[Any] = list(tracks)
    if not items:
        raise ModelError("InfoacqSensorManager needs at least one track to plan for; got none")
    if len(items) > 1:
        if any(not isinstance(getattr(t, "id", None), str) for t in items):
            raise ModelError(
                "several targets must come as Stone Soup Tracks: their ids order the targets"
            )
        items.sort(key=lambda t: t.id)
        ends = sorted({_last_state(t).timestamp for t in items})
        if len(ends) > 1:
            raise ModelError(
                f"the tracks end at {len(ends)} different times ({ends[0]} to {ends[-1]}); the"
                " planner steps every target by the same interval, so predict each track to"
                " the same time first"
            )
    return items


def _heading(sensor: Any) -> float:
    """A pointing sensor's heading in the world frame: its yaw plus its dwell centre."""
    yaw = float(np.asarray(sensor.orientation, dtype=np.float64).ravel()[2])
    dwell = float(np.asarray(sensor.dwell_centre, dtype=np.float64).ravel()[0])
    return float(wrap_angle(yaw + dwell))


def _check_nchoose(nchoose: Any) -> int:
    if isinstance(nchoose, bool) or not isinstance(nchoose, int | np.integer) or nchoose < 1:
        raise ModelError(
            f"nchoose must be an integer >= 1 (how many configurations to return); got {nchoose!r}"
        )
    return int(nchoose)


def rank_first_actions(
    problem: PlanningProblem,
    method: str,
    *,
    certify: bool = True,
    execution: ExecutionOptions = DEFAULT_EXECUTION,
    **options: Any,
) -> tuple[Plan, list[tuple[int, float, float]]]:
    """Every distinct first control of ``problem`` with the cost of its best continuation:
    :func:`infoacq.planning.rank_first_controls` (the root expanded by the planners' engine,
    ``method`` planning the remaining ``N − 1`` steps from each child), as the plan of the
    best first control and ``(u, value, lower bound)`` per first control, best first.

    Raises:
        ModelError: for a problem with target samples, or what the planner or the problem
            refuses.
    """
    result, ranked = rank_first_controls(
        problem, method, certify=certify, execution=execution, **options
    )
    return result, [(r.control, r.value, r.lower_bound) for r in ranked]


class InfoacqSensorManager(SensorManager):
    """A Stone Soup ``SensorManager`` that plans the moves of grid platforms with infoacq.

    ``choose_actions(tracks, timestamp)`` builds a
    :class:`~infoacq.planning.problem.PlanningProblem` from the tracks (each one's last
    state, reordered; several tracks are several targets, ordered by their ids, each of
    weight 1: the cost is the sum of their ``log det Σ_N``, ``docs/guide/several-targets.md``), the
    transition model over ``timestamp − track.timestamp`` (the step ``τ`` of every layer of
    the tree; the tracks must end at the same time), the platforms' moves at ``timestamp``
    (:class:`~infoacq.models.GridMoves`; the same moves are assumed over the horizon) and
    their infoacq sensor models, plans with ``method`` over ``horizon`` steps, and returns
    the plan's first move as Stone Soup's ``[{platform: (action,), …}]``. :attr:`last_plan`
    holds the :class:`PlanReport` (reward ``−cost``, certificate, statistics).

    **Several platforms.** Each moving actionable (every platform must have one position
    action generator, e.g. ``NStepDirectionalGridMovable``) is a robot of a
    :class:`~infoacq.models.TeamRobot` named by its ``id`` and ordered by it, measuring with
    its own model (``sensor_models[platform]``, default ``sensor_model``) through a
    :class:`~infoacq.models.TeamSensor`: one centralised filter fuses every platform's
    measurement. ``greedy``, ``exhaustive``, ``rvi`` and ``anytime`` plan the team jointly
    (exact over the product of the move sets, refused beyond
    :data:`~infoacq.models.team.JOINT_CONTROLS_MAX` joint moves);
    ``method="coordinate_descent"`` plans platform by platform (``docs/guide/teams.md``). The
    configuration gives every platform its action.

    **Pointing sensors.** A sensor with a dwell-centre action generator (Stone Soup's
    ``RadarRotatingBearingRange``, ``RadarRotatingBearing``) is pointed: alone (in
    ``sensors``) it is a robot that stays and turns, carried by a moving platform it turns
    while the platform moves (one robot, :class:`~infoacq.models.PointingMoves`: every move
    with every distinct turn, :class:`PointingActions`; one pointed sensor per platform).
    Its infoacq model is ``sensor_models[sensor]`` (or ``[platform]``), else the radar's own
    (:func:`from_radar`); it must turn with the heading (``robot_heading = 2``). The
    configuration gives the platform its move and the sensor its dwell centre.

    **nchoose > 1** returns the ``nchoose`` best distinct first moves (joint moves for
    several platforms), best first, each ranked by the cost of the plan that starts with it
    and continues with ``method`` from where it leads (:func:`rank_first_actions`). With an
    exact planner (``exhaustive``, or ``rvi`` with ``ε = δ = 0``) that is the best cost
    achievable after the move, so the order is the exact one (ties by move index). With RVI
    ``ε, δ > 0`` each value is the cost of a real plan starting with the move, at least its
    best; RVI's a-priori bounds on the difference are infinite for these problems
    (``docs/research/theory.md``), so the order may differ from the exact one, by no more than the
    certificate says: each :class:`RankedAction` carries a lower bound, and two moves whose
    intervals ``[lower_bound, −reward]`` do not overlap are in the exact order. It costs one
    search of ``N − 1`` steps per first move. :attr:`PlanReport.ranking` holds every move's
    value; :attr:`PlanReport.plan` is the best move's plan.

    **Riccati kernel.** The manager plans the Kalman and IMM Riccati maps with the compiled
    kernel (``riccati_kernel="compiled"``, about twice as fast on small problems);
    ``"reference"`` gives the NumPy numbers of infoacq's own studies. It is passed to the
    planner as :attr:`execution`
    (:attr:`~infoacq.planning.execution.ExecutionOptions.riccati_kernel`).

    **Re-posing.** A manager keeps the last 16 problems it posed: a decision with the same
    motion model, target model and sensor model objects (a tracking loop's next step: the
    conversions return the same object for the same values) and the same settings re-poses
    one from the new start instead of building it. The memory is the manager's own.
    """

    transition_model: Any = Property(
        doc="the target's CombinedLinearGaussianTransitionModel of two ConstantVelocity models"
    )
    sensor_model: Any = Property(
        default=None,
        doc="the infoacq sensor model planned with (default: RangeSensor observing position)",
    )
    sensor_models: Mapping = Property(
        default=None,
        doc="per moving platform or pointed sensor (key) its own infoacq sensor model"
        " (default: sensor_model; a rotating radar's own, from_radar)",
    )
    method: str = Property(
        default="rvi",
        doc="an infoacq planner: 'greedy', 'exhaustive', 'rvi', 'anytime' or, for several"
        " platforms, 'coordinate_descent'",
    )
    horizon: int = Property(default=1, doc="the planning horizon N")
    filter: str = Property(default="uif", doc="a name of infoacq.estimation.FILTERS")
    cost: str = Property(default="state", doc="'state' (log det Σ_N) or 'state+input'")
    options: Mapping = Property(
        default=None, doc="the planner's options, e.g. {'epsilon': 0.1, 'delta': 1.0}"
    )
    certify: bool = Property(default=True, doc="attach the optimality certificate")
    riccati_kernel: str = Property(
        default="compiled",
        doc="how the planner evaluates the Kalman and IMM Riccati maps: 'compiled' (default,"
        " the faster kernel) or 'reference' (NumPy; see ExecutionOptions.riccati_kernel)",
    )

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        if self.sensor_model is None:
            self.sensor_model = default_sensor_model()
        if self.options is None:
            self.options = {}
        if self.sensor_models is None:
            self.sensor_models = {}
        self.last_plan: PlanReport | None = None
        self._problems = _ProblemCache()

    @property
    def execution(self) -> ExecutionOptions:
        """The execution options the manager plans with (from :attr:`riccati_kernel`).

        Raises:
            ModelError: for a Riccati kernel that is not one of the kernels.
        """
        return ExecutionOptions(riccati_kernel=cast(RiccatiKernel, self.riccati_kernel))

    def movers(self, timestamp: datetime.datetime) -> list[Mover]:
        """The robots at ``timestamp``: each moving platform (with the pointing sensor it
        carries, if any) and each pointing sensor no moving platform carries, with their
        actions (sorted by ``id`` when there are several).

        Raises:
            ModelError: for a platform without a movement action generator, an actionable
                with another kind of action, none that moves or points, a platform carrying
                several pointing sensors, several robots without ids or with the same id, or
                a ``sensor_models`` key that is not a robot's platform or pointed sensor.
        """
        moving: dict[int, tuple[Any, MovementActions]] = {}
        pointing: dict[int, tuple[Any, PointingActions]] = {}
        for actionable in self.actionables:
            generators = actionable.actions(timestamp)
            if not generators:
                if actionable in self.platforms:
                    raise ModelError(
                        f"platform {getattr(actionable, 'id', '')!r} has no movement action"
                        " generator; give it a movement_controller such as"
                        " NStepDirectionalGridMovable, or leave it out of platforms"
                    )
                continue
            kinds = _generators_by_kind(actionable, generators)
            if "position" in kinds:
                moving[id(actionable)] = (actionable, MovementActions.of(kinds["position"]))
            if "dwell_centre" in kinds:
                pointing[id(actionable)] = (actionable, PointingActions.of(kinds["dwell_centre"]))
        movers = []
        for platform, moves in moving.values():
            carried = [
                pointing.pop(id(s)) for s in getattr(platform, "sensors", ()) if id(s) in pointing
            ]
            if len(carried) > 1:
                raise ModelError(
                    f"platform {getattr(platform, 'id', '')!r} carries {len(carried)} pointing"
                    " sensors; InfoacqSensorManager points one sensor per platform"
                )
            pointer, turns = carried[0] if carried else (None, None)
            movers.append(Mover(platform, moves, pointer, turns))
        movers += [Mover(sensor, None, sensor, turns) for sensor, turns in pointing.values()]
        if not movers:
            raise ModelError(
                "InfoacqSensorManager needs an actionable platform with movement actions or a"
                " sensor with dwell-centre actions; got none (pass platforms={platform} with"
                " e.g. NStepDirectionalGridMovable, or sensors={RadarRotatingBearingRange(...)})"
            )
        robots = {id(m.actionable) for m in movers}
        robots |= {id(m.pointer) for m in movers if m.pointer is not None}
        if any(id(key) not in robots for key in self.sensor_models):
            raise ModelError(
                "sensor_models has a key the manager does not move or point; key it by the"
                " moving platforms or the pointed sensors"
            )
        return movers if len(movers) == 1 else _team_order(movers)

    def _mover(self, timestamp: datetime.datetime) -> Mover:
        """The one robot at ``timestamp``."""
        movers = self.movers(timestamp)
        if len(movers) != 1:
            raise ModelError(
                f"problem() plans for one moving actionable; got {len(movers)}: use team_problem()"
            )
        return movers[0]

    def _sensor_of(self, mover: Mover) -> Any:
        """The infoacq sensor model planned with for ``mover``: ``sensor_models``' entry of
        its pointed sensor or its platform; else, for a rotating radar, the radar's own
        (:func:`from_radar`); else ``sensor_model``. A pointed sensor's model must turn with
        the heading (``robot_heading = 2``)."""
        models = self.sensor_models
        if mover.pointer is None:
            return models.get(mover.actionable, self.sensor_model)
        if mover.pointer in models:
            model = models[mover.pointer]
        elif mover.actionable in models:
            model = models[mover.actionable]
        elif isinstance(mover.pointer, ROTATING_RADARS):
            model = _radar_sensor(mover.pointer)
        else:
            model = self.sensor_model
        if not implements(model, RobotHeading) or model.robot_heading != 2:
            raise ModelError(
                f"the infoacq model of the pointed {type(mover.pointer).__name__} must turn with"
                " its heading: give it robot_heading=2 (the planner's state is [x, y, heading])"
                " and a field_of_view"
            )
        return model

    def _robot_of(self, mover: Mover) -> tuple[Any, FloatArray, Any]:
        """``(motion model, start state, infoacq sensor model)`` of one robot: a moving
        platform's :class:`~infoacq.models.GridMoves` from its position, a pointed sensor's
        (on a moving platform or not) :class:`~infoacq.models.PointingMoves` from the sensor's
        position and heading."""
        moves = np.zeros((1, 2))
        at: FloatArray | None = None  # the moving platform's position (read once)
        if mover.moves is not None:
            at = np.asarray(mover.actionable.position, dtype=np.float64).ravel()[:2]
            targets = mover.moves.targets  # positions: the generator moves `position`
            count = len(mover.moves)
            moves = targets.reshape(count, -1)[:, :2] - at if count else targets
        if mover.pointer is None:
            assert at is not None  # a robot that points nothing moves
            return grid_moves(moves), at, self._sensor_of(mover)
        robot = pointing_moves(moves, mover.turns.turns if mover.turns else np.zeros(1))
        position = np.asarray(mover.pointer.position, dtype=np.float64).ravel()[:2]
        return robot, np.append(position, _heading(mover.pointer)), self._sensor_of(mover)

    def _posed(
        self, tracks: Any, timestamp: datetime.datetime, robot: Any, x0: FloatArray, sensor: Any
    ) -> PlanningProblem:
        """The planning problem of ``robot`` (from ``x0``, measuring with ``sensor``) for the
        tracks at ``timestamp``: one target per track, in :func:`_ordered_tracks`' order;
        re-posed from one this manager posed before when it can (:class:`_ProblemCache`)."""
        states = [_last_state(track) for track in _ordered_tracks(tracks)]
        target = from_transition_model(self.transition_model, timestamp - states[0].timestamp)
        return self._problems.pose(
            robot,
            x0,
            target,
            sensor,
            [from_gaussian_state(s) for s in states],
            self.horizon,
            self.cost,
            self.filter,
        )

    def problem(
        self,
        tracks: Any,
        timestamp: datetime.datetime,
        movers: list[Mover] | None = None,
    ) -> tuple[PlanningProblem, Mover]:
        """The planning problem at ``timestamp`` and its robot (one robot: ``movers``,
        default :meth:`movers` at ``timestamp``; see :meth:`_robot_of`)."""
        mover = movers[0] if movers else self._mover(timestamp)
        return self._posed(tracks, timestamp, *self._robot_of(mover)), mover

    def team_problem(
        self,
        tracks: Any,
        timestamp: datetime.datetime,
        movers: list[Mover] | None = None,
    ) -> tuple[PlanningProblem, tuple[Mover, ...]]:
        """The team's planning problem at ``timestamp`` (robot a
        :class:`~infoacq.models.TeamRobot` of the robots' motion models, sensor a
        :class:`~infoacq.models.TeamSensor` of their models) and its robots in the team's
        order (``movers``: default :meth:`movers`). The team is checked as one problem: two
        bearing-only platforms can run the unknown-input filter, which neither can alone."""
        movers = self.movers(timestamp) if movers is None else movers
        parts = [self._robot_of(mover) for mover in movers]
        team = TeamRobot(tuple(r for r, _, _ in parts), tuple(_name(m.actionable) for m in movers))
        sensor = TeamSensor(team, tuple(s for _, _, s in parts))
        x0 = np.concatenate([x for _, x, _ in parts])
        return self._posed(tracks, timestamp, team, x0, sensor), tuple(movers)

    def choose_actions(
        self, tracks: Any, timestamp: datetime.datetime, nchoose: int = 1, **kwargs: Any
    ) -> list[dict[Any, tuple[Any, ...]]]:
        """The first moves as ``[{actionable: (action,), …}, …]``: the plan's for
        ``nchoose = 1``, else the ``nchoose`` best first moves, best first (see the class).

        Raises:
            ModelError: for ``nchoose`` not an integer in ``1..`` the number of distinct first
                moves, no track, several tracks without ids or ending at different times, no
                moving platform or pointed sensor, a platform
                without a movement action generator, several platforms without distinct ids,
                or what the planning problem or planner refuses.
        """
        nchoose = _check_nchoose(nchoose)
        execution = self.execution
        tracks = _ordered_tracks(tracks)
        movers = self.movers(timestamp)
        robots: tuple[Mover, ...]
        if len(movers) == 1:
            problem, mover = self.problem(tracks, timestamp, movers)
            robots = (mover,)
        else:
            problem, robots = self.team_problem(tracks, timestamp, movers)

        def chosen(control: Any) -> dict[Any, Any]:
            team = problem.robot
            each = zip(members(team), member_controls(team, control).tolist(), strict=True)
            out: dict[Any, Any] = {}
            for mover, (robot, c) in zip(robots, each, strict=True):
                out |= mover.acting(robot, int(c))
            return out

        def config(acts: dict[Any, Any]) -> dict[Any, tuple[Any, ...]]:
            return {a: (act,) for a, act in acts.items()}

        ranking: tuple[RankedAction, ...] = ()
        if nchoose == 1:
            result = infoacq_plan(
                problem,
                self.method,
                certify=self.certify,
                execution=execution,
                **dict(self.options),
            )
        else:
            self._check_first_moves(problem, nchoose)
            result, ranked = rank_first_actions(
                problem,
                self.method,
                certify=self.certify,
                execution=execution,
                **dict(self.options),
            )
            ranking = tuple(
                RankedAction(config(chosen(u)), u, -value, lb) for u, value, lb in ranked
            )
        first = chosen(result.controls[0])
        self.last_plan = PlanReport(
            plan=result,
            problem=problem,
            execution=execution,
            actions=tuple(first.values()),
            reward=-float(result.cost),
            lower_bound=float(result.lower_bound),
            gap=float(result.gap_certificate),
            stats=result.stats,
            moves=np.asarray(result.control_values),
            actionables=tuple(first),
            ranking=ranking,
            tracks=tuple(tracks),
        )
        if nchoose == 1:
            return [config(first)]
        return [r.config for r in ranking[:nchoose]]

    @staticmethod
    def _check_first_moves(problem: PlanningProblem, nchoose: int) -> None:
        """Refuse an ``nchoose`` beyond the distinct first moves (or a team too large to
        enumerate them)."""
        # one platform's moves are its control table; several platforms' joint moves are
        # built to be ranked, which is refused above the cap
        size, joint = len(members(problem.robot)), math.prod(control_counts(problem.robot))
        if size > 1 and joint > JOINT_CONTROLS_MAX:
            raise ModelError(
                f"nchoose > 1 ranks every joint first move, and these {size} platforms"
                f" have {joint:,}, more than {JOINT_CONTROLS_MAX:,}; use nchoose=1"
            )
        count = int(problem.representative_controls.shape[0])
        if nchoose > count:
            raise ModelError(
                f"nchoose={nchoose} but there are {count} distinct first moves; ask for at"
                f" most {count}"
            )
