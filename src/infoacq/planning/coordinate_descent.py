"""Coordinate descent for a team of robots (issue 12; Atanasov, Le Ny, Daniilidis & Pappas,
ICRA 2015, "Decentralized active information acquisition").

The robots plan one after another, each with RVI against the plans of those before it: in
the first round robot ``i`` plans for the team of robots ``0..i`` (the later ones have no
plan yet and are left out; where robots ``0..i`` alone make no valid problem, e.g. bearing
sensors that together with the later robots', but not by themselves, see the unknown input
as the unknown-input filter needs, the later robots are present, holding control 0), the
others' controls fixed to their plans; in every further
round each robot plans again against all the others' current plans and keeps its new plan
only if it lowers the team's cost, so further rounds never increase it. Each robot's search
is the one-robot engine run on a :class:`TeamMember`: the team's state with a depth counter,
the member's controls, and the other robots moving by their plans.

The returned plan is the team's joint plan (joint control indices of
:class:`~infoacq.models.team.TeamRobot`), its cost the team problem's cost of that plan
(evaluated by the engine with every robot's controls fixed), its statistics summed over the
robots' searches. ``plan(..., certify=True)`` certifies it against the joint optimum of the
team problem.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from .._keys import Key
from .._validate import FloatArray
from ..errors import ModelError, UnobservableInputError
from ..models.obstacle_map import ObstacleMap, admissible_controls
from ..models.team import TeamRobot, TeamSensor, member_sensors, members
from .cost import RVI_COST, PerRobotCost
from .execution import DEFAULT_EXECUTION, ExecutionOptions
from .exhaustive_search import exhaustive
from .information_bounds import _sqrt_factor, information_matrices
from .options import MERGE_OPTION, PlannerSpec
from .problem import PlanningProblem
from .reduced_value_iteration import check_pruning_parameters, rvi
from .result import IntArray, Plan, PlanStats, summed_stats

__all__ = ["SPEC", "CompanionSensor", "TeamMember", "coordinate_descent"]


@dataclass(frozen=True, eq=False)
class TeamMember:
    """One robot of a team planning while the others follow fixed plans (a motion model).

    The state is the team's state and the depth ``k`` (a last coordinate): a successor moves
    the ``member`` by each of its own controls and every other robot ``r`` by ``fixed[k, r]``
    (``member = None``: every robot by its fixed control; one control). The metric is the
    member's (at one depth the others' states are the same in every node).

    Attributes:
        team: the team (its sensor is a :class:`~infoacq.models.team.TeamSensor` of it).
        member: the planning robot's index, or None.
        fixed: ``(N, R)`` each robot's control at each depth (the member's column unused).
    """

    team: TeamRobot
    member: int | None
    fixed: IntArray
    _derived: dict[str, Any] = field(init=False, repr=False, default_factory=dict)

    def __post_init__(self) -> None:
        fixed = np.array(self.fixed, dtype=np.intp)
        if fixed.ndim != 2 or fixed.shape[1] != self.team.size:
            raise ModelError(
                f"fixed controls must be (N, {self.team.size}) per depth and robot; got"
                f" {fixed.shape}"
            )
        fixed.setflags(write=False)
        object.__setattr__(self, "fixed", fixed)

    @property
    def _own(self) -> Any:
        return None if self.member is None else self.team.robots[self.member]

    @property
    def state_dim(self) -> int:
        return self.team.state_dim + 1

    @property
    def controls(self) -> FloatArray:
        own = self._own
        return np.zeros((1, 1)) if own is None else np.asarray(own.controls)

    @property
    def control_representatives(self) -> IntArray:
        own = self._own
        if own is None:
            return np.zeros(1, dtype=np.intp)
        return np.asarray(own.control_representatives, dtype=np.intp)

    def step(self, x: Any) -> FloatArray:
        """``(..., n_x + 1) -> (..., m, n_x + 1)``."""
        x = np.asarray(x, dtype=np.float64)
        base, depth = x[..., :-1], x[..., -1]
        k = np.clip(depth.astype(np.intp), 0, self.fixed.shape[0] - 1)
        m = int(self.controls.shape[0])
        lead = x.shape[:-1]
        parts = []
        for r, (robot, sl) in enumerate(zip(self.team.robots, self.team.state_slices, strict=True)):
            succ = np.asarray(robot.step(base[..., sl]), dtype=np.float64)  # (..., m_r, n_r)
            if r == self.member:
                parts.append(succ)
                continue
            c = self.fixed[k, r][..., None, None]
            chosen = np.take_along_axis(succ, c, axis=-2)  # (..., 1, n_r)
            parts.append(np.broadcast_to(chosen, (*lead, m, succ.shape[-1])))
        parts.append(np.broadcast_to((depth + 1.0)[..., None, None], (*lead, m, 1)))
        return np.concatenate(parts, axis=-1)

    def _member_states(self, x: Any) -> FloatArray:
        r = 0 if self.member is None else self.member
        return np.asarray(x, dtype=np.float64)[..., self.team.state_slices[r]]

    def metric_coordinates(self, x: Any) -> FloatArray:
        r = 0 if self.member is None else self.member
        return np.asarray(
            self.team.robots[r].metric_coordinates(self._member_states(x)), dtype=np.float64
        )

    def distance(self, x1: Any, x2: Any) -> FloatArray:
        d = self.metric_coordinates(x1) - self.metric_coordinates(x2)
        return np.asarray(np.sqrt(np.sum(d * d, axis=-1)), dtype=np.float64)

    def position(self, x: Any) -> FloatArray:
        r = 0 if self.member is None else self.member
        return np.asarray(self.team.robots[r].position(self._member_states(x)), dtype=np.float64)

    def admissible_controls(self, obstacles: ObstacleMap, x: Any) -> Any:
        """The member's admissible controls (the others follow plans that were)."""
        own = self._own
        x = np.asarray(x, dtype=np.float64)
        if own is None:
            return np.ones((*x.shape[:-1], 1), dtype=bool)
        return admissible_controls(own, obstacles, self._member_states(x))


@dataclass(frozen=True, eq=False)
class CompanionSensor:
    """The sensor of a :class:`TeamMember`'s search: the member's own sensor, with the other
    robots' measurements compressed into one pseudo-measurement of the same information.

    At one depth the other robots' states are the same in every node, so their information
    ``H_o = Σ_{r≠i} C_rᵀ R_r⁻¹ C_r`` (at the target states given) is computed once per call
    and measured as ``C_o = H_o^{1/2}`` (``n_y`` rows) with ``R = I``. The filters' covariance
    maps depend on ``(C, R)`` only through ``Cᵀ R⁻¹ C`` (the Riccati map, and the UIF's: its
    gains use ``Cᵀ (C P Cᵀ + R)⁻¹ C``, a function of it by the Woodbury identity), so the
    search's covariances are the stacked team sensor's, to round-off (tested to 1e-12), and
    a search's cost no longer grows with the number of robots. Rows that do not share the
    others' states (not one depth) fall back to the stacked sensor. For planning only: it
    has no measurements of its own.

    Attributes:
        team: the (sub-)team the member plans in.
        sensor: the team's sensor.
        member: the member's index in ``team``.
        n_y: the target state dimension.
    """

    team: TeamRobot
    sensor: TeamSensor
    member: int
    n_y: int
    #: Each robot's information ``C_rᵀ R_r⁻¹ C_r`` by (robot, its state, target states):
    #: shared by the searches of one coordinate descent (a robot whose plan did not change
    #: is not evaluated again), so a round's companion work grows linearly with the team.
    informations: dict[tuple[Any, bytes, bytes], FloatArray] = field(
        default_factory=dict, repr=False
    )
    _companions: dict[bytes, FloatArray] = field(init=False, repr=False, default_factory=dict)

    @property
    def n_z(self) -> int:
        return int(self.sensor.sensors[self.member].n_z) + self.n_y

    def _at_one_depth(self, x: FloatArray) -> tuple[FloatArray, NDArray[np.bool_]] | None:
        """``(first row, mask of the others' columns)`` when every row of ``x`` has the other
        robots (and the depth) in the same state, else None."""
        rows = x.reshape(-1, x.shape[-1])
        others = np.ones(x.shape[-1], dtype=bool)
        others[self.team.state_slices[self.member]] = False
        if not np.all(rows[:, others] == rows[:1, others]):
            return None
        return rows[0], others

    def _lead(self, x: FloatArray, y: Any, own: FloatArray) -> tuple[int, ...]:
        return np.broadcast_shapes(x.shape[:-1], np.asarray(y).shape[:-1], own.shape[:-2])

    def _companion_factor(self, first: FloatArray, others: Any, y: Any) -> FloatArray:
        """``H_o^{1/2}`` of the other robots at their states in ``first`` (remembered per
        depth and target states: a layer's chunks and its last layer's passes ask again)."""
        y_ = np.asarray(y, dtype=np.float64)
        key = first[others].tobytes() + b"|" + y_.tobytes() + repr(y_.shape).encode()
        found = self._companions.get(key)
        if found is None:
            target = y_.tobytes() + repr(y_.shape).encode()
            H = sum(
                self._information(r, first[self.team.state_slices[r]], y_, target)
                for r in range(self.team.size)
                if r != self.member
            )
            found = self._companions[key] = _sqrt_factor(np.asarray(H))
        return found

    def _information(self, r: int, x_r: FloatArray, y: FloatArray, target: bytes) -> FloatArray:
        """``C_rᵀ R_r⁻¹ C_r`` of robot ``r`` at its state ``x_r`` and target states ``y``
        (remembered in :attr:`informations`, keyed by the robot's name and state)."""
        key = (self.team.names[r], x_r.tobytes(), target)
        found = self.informations.get(key)
        if found is None:
            s = self.sensor.sensors[r]
            found = self.informations[key] = information_matrices(
                np.asarray(s.observation_matrix(x_r, y)), np.asarray(s.noise_covariance(x_r, y))
            )
        return found

    def observation_matrix(self, x: Any, y: Any) -> FloatArray:
        """``[C_i(x_i, y); H_o^{1/2}]`` (the stacked team ``C`` when not at one depth)."""
        x = np.asarray(x, dtype=np.float64)
        depth = self._at_one_depth(x)
        if depth is None:
            return self.sensor.observation_matrix(x, y)
        own = self.team.state_slices[self.member]
        mine = self.sensor.sensors[self.member]
        C_i = np.asarray(mine.observation_matrix(x[..., own], y), dtype=np.float64)
        C_o = self._companion_factor(*depth, y)
        lead, p = self._lead(x, y, C_i), C_i.shape[-2]
        return np.concatenate(
            [
                np.broadcast_to(C_i, (*lead, p, self.n_y)),
                np.broadcast_to(C_o, (*lead, self.n_y, self.n_y)),
            ],
            axis=-2,
        )

    def noise_covariance(self, x: Any, y: Any) -> FloatArray:
        """``diag(R_i(x_i, y), I)`` (the stacked team ``R`` when not at one depth)."""
        x = np.asarray(x, dtype=np.float64)
        if self._at_one_depth(x) is None:
            return self.sensor.noise_covariance(x, y)
        own = self.team.state_slices[self.member]
        mine = self.sensor.sensors[self.member]
        R_i = np.asarray(mine.noise_covariance(x[..., own], y), dtype=np.float64)
        lead, p = self._lead(x, y, R_i), R_i.shape[-1]
        R = np.zeros((*lead, p + self.n_y, p + self.n_y))
        R[..., :p, :p] = R_i
        R[..., p:, p:] = np.eye(self.n_y)
        return R

    def _not_here(self, *_: Any) -> Any:
        raise ModelError("CompanionSensor is for a team member's search only; it measures nothing")

    measurement = linearized_measurement = detects = miss_covariance = detected_state = _not_here


def _team_of(problem: PlanningProblem) -> tuple[TeamRobot, TeamSensor]:
    """The problem's team and its sensor: with as many member sensors as robots, and more
    than one (:func:`~infoacq.models.team.members`), they are a team and its sensor."""
    robot, sensor = problem.robot, problem.sensor
    robots, sensors = len(members(robot)), len(member_sensors(sensor))
    if robots != sensors:
        raise ModelError(
            "coordinate_descent plans a team: the problem's robot must be a TeamRobot and its"
            f" sensor a TeamSensor of it (or neither, for one robot); got"
            f" {type(robot).__name__} of {robots} robots and {type(sensor).__name__} of"
            f" {sensors} sensors"
        )
    team, team_sensor = cast(TeamRobot, robot), cast(TeamSensor, sensor)
    if team_sensor.team is not team:
        raise ModelError("the problem's TeamSensor must be built on the problem's TeamRobot")
    return team, team_sensor


def _member_problem(
    problem: PlanningProblem,
    team: TeamRobot,
    sensor: TeamSensor,
    member: int | None,
    fixed: IntArray,
    present: tuple[int, ...],
    informations: dict[tuple[Any, bytes, bytes], FloatArray] | None = None,
) -> PlanningProblem:
    """The problem of robot ``member`` planning with the robots ``present`` (the others
    absent), those robots following ``fixed`` (``informations``: the robots' information
    matrices computed by earlier searches, :attr:`CompanionSensor.informations`)."""
    if present == tuple(range(team.size)):
        sub, sub_sensor = team, sensor
    else:
        sub = TeamRobot(
            tuple(team.robots[j] for j in present), tuple(team.names[j] for j in present)
        )
        sub_sensor = TeamSensor(sub, tuple(sensor.sensors[j] for j in present))
    own = None if member is None else present.index(member)
    robot = TeamMember(sub, own, fixed[:, list(present)])
    if own is not None and len(present) > 1:  # the others' information in one block
        shared = {} if informations is None else informations
        sub_sensor = CompanionSensor(sub, sub_sensor, own, problem.n_y, shared)  # type: ignore[assignment]
    x0 = np.concatenate([*(problem.x0[team.state_slices[j]] for j in present), [0.0]])
    return dataclasses.replace(problem, robot=robot, sensor=sub_sensor, x0=x0)


def coordinate_descent(
    problem: PlanningProblem,
    epsilon: float = 0.1,
    delta: float = 1.0,
    *,
    rounds: int = 1,
    parallel: bool = False,
    merge: bool = True,
    convex: bool = True,
    execution: ExecutionOptions = DEFAULT_EXECUTION,
) -> Plan:
    """A team's plan by coordinate descent (module docstring).

    Args:
        problem: a team problem (robot a :class:`~infoacq.models.team.TeamRobot`, sensor a
            :class:`~infoacq.models.team.TeamSensor` of it; any targets, filter and cost);
            a one-robot problem is a team of one (its RVI plan).
        epsilon, delta: each robot's RVI pruning (``0, 0``: each robot's best response is
            exact).
        rounds: rounds over the robots (``>= 1``); rounds after the first stop early once
            no robot improves (sequential) or changes its plan (parallel).
        parallel: every robot plans at once against the others' plans of the round before
            (each robot alone in the first round); the best team plan of the rounds is
            returned. It guarantees only what the first round gives: never worse than any
            robot planning alone (``docs/guide/teams.md``); a later round may be worse than the
            one before (the best is kept).
        merge, convex: as :func:`~.reduced_value_iteration.rvi`.
        execution: how every search runs (:class:`~.execution.ExecutionOptions`).

    Returns:
        The team's :class:`Plan` (``method="coordinate_descent"``; ``controls`` are joint
        control indices, ``stats.rounds`` the rounds run).

    Raises:
        ModelError: for a team robot without a team sensor (or the reverse), or bad
            options.
    """
    eps, dlt = check_pruning_parameters(epsilon, delta)
    if isinstance(rounds, bool) or not isinstance(rounds, int | np.integer) or rounds < 1:
        raise ModelError(f"rounds must be an integer >= 1; got {rounds!r}")
    if len(members(problem.robot)) == len(member_sensors(problem.sensor)) == 1:
        # one robot is a team of one: its coordinate descent is its RVI plan
        alone = rvi(problem, eps, dlt, merge=merge, convex=convex, execution=execution)
        return dataclasses.replace(alone, method="coordinate_descent")
    team, sensor = _team_of(problem)
    R = team.size
    everyone = tuple(range(R))
    searches: list[PlanStats] = []  # every best response's
    evaluation_seconds = 0.0  # the team plans' forced evaluations
    informations: dict[tuple[Any, bytes, bytes], FloatArray] = {}

    def best_response(i: int, fixed: IntArray, present: tuple[int, ...]) -> Plan:
        try:
            member = _member_problem(problem, team, sensor, i, fixed, present, informations)
        except UnobservableInputError:  # the robots so far cannot see the unknown input
            if present == everyone:
                raise
            member = _member_problem(problem, team, sensor, i, fixed, everyone, informations)
        result = rvi(member, eps, dlt, merge=merge, convex=convex, execution=execution)
        searches.append(result.stats)
        return result

    def evaluate(fixed: IntArray) -> Plan:
        nonlocal evaluation_seconds
        forced = exhaustive(
            _member_problem(problem, team, sensor, None, fixed, everyone), execution=execution
        )
        evaluation_seconds += forced.stats.seconds
        return forced

    fixed = np.zeros((problem.horizon, R), dtype=np.intp)
    done = 0
    if parallel:
        best: tuple[float, IntArray, Plan] | None = None
        for rnd in range(int(rounds)):
            previous = fixed.copy()
            for i in range(R):
                present = (i,) if rnd == 0 else everyone
                fixed[:, i] = best_response(i, previous, present).controls
            done = rnd + 1
            team_plan = evaluate(fixed)
            if best is None or team_plan.cost < best[0]:
                best = (team_plan.cost, fixed.copy(), team_plan)
            if rnd > 0 and np.array_equal(fixed, previous):
                break
        assert best is not None
        _, fixed, final = best
    else:
        cost = np.inf
        for rnd in range(int(rounds)):
            improved = False
            for i in range(R):
                present = tuple(range(i + 1)) if rnd == 0 else everyone
                result = best_response(i, fixed, present)
                if rnd == 0 or result.cost < cost:
                    improved = improved or rnd > 0
                    fixed[:, i] = result.controls
                    if len(present) == R:
                        cost = result.cost
            done = rnd + 1
            if rnd > 0 and not improved:
                break
        final = evaluate(fixed)
    joint = team.joint_index(fixed)
    joint.setflags(write=False)
    total = summed_stats(searches)
    return Plan(
        controls=joint,
        control_values=team.control_values(fixed),
        states=final.states[:, :-1],
        covariances=final.covariances,
        input_covariances=final.input_covariances,
        cost=final.cost,
        stats=dataclasses.replace(
            total,
            seconds=total.seconds + evaluation_seconds,
            rounds=done,
            epsilon=eps,
            delta=dlt,
        ),
        method="coordinate_descent",
    )


SPEC = PlannerSpec(
    name="coordinate_descent",
    function=coordinate_descent,
    summary="a team's plan by coordinate descent: robots in order, each RVI given the others'"
    " plans (Atanasov et al. 2015)",
    options=(
        Key("float", "each robot's RVI slack ε", name="epsilon", low=0.0, allow_inf=True),
        Key("float", "each robot's RVI crossing distance δ", name="delta", low=0.0, allow_inf=True),
        Key(
            "int",
            "rounds over the robots (later ones stop once none improves)",
            name="rounds",
            low=1,
        ),
        Key(
            "bool",
            "every robot plans at once against the others' plans of the round before",
            name="parallel",
        ),
        MERGE_OPTION,
        Key("bool", "each robot's RVI prunes by convex combinations", name="convex"),
    ),
    cost=PerRobotCost(RVI_COST),
    decomposes_team=True,
)
