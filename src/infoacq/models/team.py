"""A team of robots as one robot, and their sensors as one sensor (issue 12, teams).

:class:`TeamRobot` joins robots into one motion model: its state is the robots' states side
by side and its controls are the product of their control sets, so that every planner plans
for the team jointly (the ``joint`` planner of a team: exact, ``∏ m_r`` controls a step).
:class:`TeamSensor` joins the robots' sensors: one centralised filter fuses every robot's
measurement at each step, ``C`` stacked and ``R`` block-diagonal, each robot detecting or
missing the target by its own sensor's rules. The measurement information of the team is the
sum of the robots' (``Cᵀ R⁻¹ C = Σ_r C_rᵀ R_r⁻¹ C_r``), which the certificate's bounds use.

Every robot is a team of its members and every sensor of its member sensors
(:func:`members`, :func:`member_sensors` and the views built on them): code over a team's
robots takes the same path for one robot, viewed as ``(robot,)``.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from .._validate import FloatArray, implements
from ..errors import ModelError
from .obstacle_map import ObstacleMap, admissible_controls
from .robot import ControlLabels, DescribeControl, MotionModel, StateLabels
from .sensor_protocol import InformationCeiling, MeasurementLabels, SensorModel

__all__ = [
    "JOINT_CONTROLS_MAX",
    "JOINT_INDEX_MAX",
    "TeamRobot",
    "TeamSensor",
    "block_diagonal",
    "control_blocked",
    "control_counts",
    "control_dim",
    "control_text",
    "control_values",
    "detects_each",
    "joint_tree_size",
    "measurement_rows",
    "member_controls",
    "member_positions",
    "member_sensors",
    "member_states",
    "members",
    "sensor_states",
    "state_slices",
    "successor",
]

#: The most joint controls a team may plan jointly (the product of its control sets); a
#: larger team is refused with the count, and planned with coordinate descent.
JOINT_CONTROLS_MAX = 20_000

#: The most joint controls a team may have: a plan and a run's results name a team's control
#: by its joint index ``ravel_multi_index(c, (m_0, …, m_{R-1}))``, a NumPy ``intp``
#: (``2⁶³ − 1`` on 64-bit machines); coordinate descent needs it too.
JOINT_INDEX_MAX = int(np.iinfo(np.intp).max)

BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.intp]


def members(robot: Any) -> tuple[MotionModel, ...]:
    """The robots ``robot`` moves: a :class:`TeamRobot`'s robots, any other robot alone.

    Every robot is a team of its members, so code over a team's robots takes one path for
    one robot too. This is the one place a team is told from one robot: one robot is viewed
    as ``(robot,)``, never wrapped in a team of one, whose joint control tables would cost
    the planners time and could change their arithmetic.
    """
    return robot.robots if isinstance(robot, TeamRobot) else (robot,)


def state_slices(robot: Any) -> tuple[slice, ...]:
    """Per member (:func:`members`), its part of ``robot``'s state (one robot's: all)."""
    return _slices([int(m.state_dim) for m in members(robot)])


def member_positions(robot: Any, x: Any) -> FloatArray:
    """Each member's planar position ``(R, 2)`` at the state ``x`` ``(n_x,)`` of ``robot``."""
    pairs = zip(members(robot), member_states(robot, x), strict=True)
    return np.stack([np.asarray(m.position(s), dtype=np.float64) for m, s in pairs])


def member_states(robot: Any, x: Any) -> tuple[FloatArray, ...]:
    """Each member's part ``(..., n_x,r)`` of ``robot`` states ``x`` ``(..., n_x)``."""
    x = np.asarray(x, dtype=np.float64)
    return tuple(x[..., sl] for sl in state_slices(robot))


def control_counts(robot: Any) -> tuple[int, ...]:
    """``(m_0, …, m_{R-1})``: each member's controls."""
    return tuple(int(np.asarray(m.controls).shape[0]) for m in members(robot))


def member_controls(robot: Any, u: Any) -> IntArray:
    """Each member's control ``(..., R)`` of controls ``u`` ``(...)`` of ``robot`` (a
    team's joint controls, :meth:`TeamRobot.robot_controls`; one robot's, its own)."""
    return _unravel(u, control_counts(robot))


def successor(robot: Any, x: Any, u: Any) -> FloatArray:
    """``(n_x,)``: ``robot``'s state after control ``u`` from ``x`` ``(n_x,)``, each member
    stepped under its own control (no joint table needed)."""
    own = member_controls(robot, u).tolist()
    parts = zip(members(robot), member_states(robot, x), own, strict=True)
    return np.concatenate([np.asarray(m.step(xm), dtype=np.float64)[c] for m, xm, c in parts])


def control_blocked(robot: Any, obstacles: ObstacleMap, x: Any, u: Any) -> bool:
    """Whether control ``u`` of ``robot`` from state ``x`` ``(n_x,)`` drives a member into
    ``obstacles``: its swept path over the step touches the map
    (:func:`~infoacq.models.obstacle_map.admissible_controls` of each member's own control,
    without building a team's joint controls)."""
    if obstacles.is_empty:
        return False
    own = member_controls(robot, u).tolist()
    parts = zip(members(robot), member_states(robot, x), own, strict=True)
    return not all(bool(admissible_controls(m, obstacles, xm)[c]) for m, xm, c in parts)


def control_dim(robot: Any) -> int:
    """``n_u``: the components of one control of ``robot`` (a team's: every robot's, without
    building its joint controls)."""
    return sum(int(np.asarray(m.controls).shape[-1]) for m in members(robot))


def control_values(robot: Any, index: Any) -> FloatArray:
    """The values of control ``index`` of ``robot`` (a team's joint control: every robot's
    values side by side, without building its joint controls)."""
    own = member_controls(robot, index)
    return np.concatenate(
        [
            np.asarray(m.controls, dtype=np.float64)[own[..., r]]
            for r, m in enumerate(members(robot))
        ],
        axis=-1,
    )


def control_text(robot: Any, index: int) -> str:
    """A readable name of control ``index`` of ``robot``: its own
    (:class:`~infoacq.models.robot.DescribeControl`), or else the control's values
    (:func:`control_values`, ``"[2.0, 1.5707963267948966]"``)."""
    if implements(robot, DescribeControl):
        return robot.describe_control(index)
    return str(control_values(robot, index).tolist())


def _sensor_parts(sensor: Any) -> tuple[tuple[SensorModel, ...], tuple[slice, ...]]:
    """The member sensors of ``sensor`` and the part of the robot state each reads: a
    :class:`TeamSensor`'s sensors at their robots' parts, any other sensor alone at the
    whole state (the one place a team's sensor is told from one robot's, as :func:`members`)."""
    if isinstance(sensor, TeamSensor):
        return sensor.sensors, sensor.team.state_slices
    return (sensor,), (slice(None),)


def member_sensors(sensor: Any) -> tuple[SensorModel, ...]:
    """The sensors ``sensor`` fuses: a :class:`TeamSensor`'s, any other sensor alone."""
    return _sensor_parts(sensor)[0]


def sensor_states(sensor: Any, x: Any) -> tuple[FloatArray, ...]:
    """Per member sensor (:func:`member_sensors`), the part of robot states ``x`` it reads."""
    x = np.asarray(x, dtype=np.float64)
    return tuple(x[..., sl] for sl in _sensor_parts(sensor)[1])


def measurement_rows(sensor: Any) -> tuple[slice, ...]:
    """Per member sensor, its rows of ``sensor``'s measurement (one sensor's: all)."""
    return _slices([int(s.n_z) for s in member_sensors(sensor)])


def detects_each(sensor: Any, x: Any, y: Any) -> BoolArray:
    """``(..., R)``: whether each member sensor detects the target (``R = 1`` for one)."""
    parts = zip(member_sensors(sensor), sensor_states(sensor, x), strict=True)
    return np.stack([np.asarray(s.detects(xs, y), dtype=bool) for s, xs in parts], axis=-1)


def block_diagonal(parts: Any) -> FloatArray:
    """``diag(parts[0], parts[1], …)``, ``(..., n, n)``, of square blocks ``(..., n_r, n_r)``
    (leading axes broadcast)."""
    blocks = [np.asarray(p, dtype=np.float64) for p in parts]
    if len(blocks) == 1:  # one block: itself (a copy)
        return blocks[0].copy()
    lead = np.broadcast_shapes(*(p.shape[:-2] for p in blocks))
    rows = _slices([p.shape[-1] for p in blocks])
    n = rows[-1].stop
    out = np.zeros((*lead, n, n))
    for sl, p in zip(rows, blocks, strict=True):
        out[..., sl, sl] = p
    return out


def _unravel(u: Any, counts: tuple[int, ...]) -> IntArray:
    """Per member, its control ``(..., R)`` of the controls ``u`` over ``counts`` (member 0's
    index varies slowest)."""
    j = np.asarray(u, dtype=np.intp)
    if len(counts) == 1:  # one robot: its own controls (in range, as unravel_index checks)
        if np.any(j < 0) or np.any(j >= counts[0]):
            raise ValueError(f"control index {u} is out of bounds for {counts[0]} controls")
        return j[..., None].copy()
    return np.stack(np.unravel_index(j, counts), axis=-1).astype(np.intp)


def _declared(model: Any, labels: type, attribute: str) -> Any:
    """``model``'s ``attribute`` (a member of the protocol ``labels``), or None when it does
    not implement ``labels``."""
    return getattr(model, attribute) if implements(model, labels) else None


def _prefixed(
    models: tuple[Any, ...], names: tuple[str, ...], labels: type, attribute: str, size: Any
) -> tuple[str, ...]:
    """Every model's ``attribute`` names, a member of its ``labels`` protocol (generic
    ``x0, x1, …`` where it declares none of the right length ``size(model)``), each prefixed
    with its name and a dot."""
    out: list[str] = []
    for name, m in zip(names, models, strict=True):
        n = int(size(m))
        own = _declared(m, labels, attribute)
        parts = (
            tuple(own) if own is not None and len(own) == n else tuple(f"x{i}" for i in range(n))
        )
        out += [f"{name}.{p}" for p in parts]
    return tuple(out)


def _units(models: tuple[Any, ...], labels: type, attribute: str, size: Any) -> tuple[str, ...]:
    """Every model's ``attribute`` units, a member of its ``labels`` protocol, side by side
    (``""`` where it declares none of the right length ``size(model)``)."""
    out: list[str] = []
    for m in models:
        n = int(size(m))
        own = _declared(m, labels, attribute)
        out += list(own) if own is not None and len(own) == n else [""] * n
    return tuple(out)


def _slices(sizes: list[int]) -> tuple[slice, ...]:
    edges = list(itertools.accumulate(sizes, initial=0))
    return tuple(slice(lo, hi) for lo, hi in itertools.pairwise(edges))


def _check_joint_index(sizes: tuple[int, ...]) -> None:
    """Refuse a team whose joint controls ``∏ m_r`` exceed :data:`JOINT_INDEX_MAX`, naming
    how many of its robots fit (the first ``k`` whose product does)."""
    total = math.prod(sizes)
    if total <= JOINT_INDEX_MAX:
        return
    fit = next(k for k in range(len(sizes), 0, -1) if math.prod(sizes[:k]) <= JOINT_INDEX_MAX)
    product = f"{sizes[0]}^{len(sizes)}" if len(set(sizes)) == 1 else " x ".join(map(str, sizes))
    raise ModelError(
        f"a team of {len(sizes)} robots has {float(total):.3g} joint controls"
        f" ({product}), more than a joint control index holds"
        f" ({JOINT_INDEX_MAX:.3g}, the largest {np.dtype(np.intp).name}); plans and results"
        f" name a team's control by that index: use at most {fit} of these robots"
    )


@dataclass(frozen=True, eq=False)
class TeamRobot:
    """Robots ``0..R-1`` as one motion model (:class:`~infoacq.models.robot.MotionModel`).

    The state is ``[x_0, x_1, …]`` (:attr:`state_slices`); joint control ``j`` applies control
    ``c_r`` to robot ``r`` with ``(c_0, …, c_{R-1}) = unravel_index(j, (m_0, …, m_{R-1}))``
    (robot 0's index varies slowest, :meth:`joint_index`). Two joint controls have the same
    successor from every state when each robot's do, so the representatives are the
    products of the robots' representatives. The metric is ``d((x_r), (x'_r))² = Σ_r
    d_r(x_r, x'_r)²`` (the robots' metric coordinates side by side). A joint control is
    admissible on a map when every robot's is (:meth:`admissible_controls`).

    Attributes:
        robots: the robots, each a motion model.
        names: a name per robot (default ``robot 1``, ``robot 2``, …); distinct.
    """

    robots: tuple[MotionModel, ...]
    names: tuple[str, ...] = ()
    _derived: dict[str, Any] = field(init=False, repr=False, default_factory=dict)

    def __post_init__(self) -> None:
        robots = tuple(self.robots)
        if len(robots) < 1:
            raise ModelError("a team needs at least one robot; got none")
        for i, r in enumerate(robots):
            if not implements(r, MotionModel):
                raise ModelError(
                    f"team robot {i + 1} must implement the MotionModel protocol; got"
                    f" {type(r).__name__}"
                )
        names = tuple(self.names) or tuple(f"robot {i + 1}" for i in range(len(robots)))
        if len(names) != len(robots):
            raise ModelError(
                f"a team of {len(robots)} robots needs {len(robots)} names; got {names}"
            )
        for i, n in enumerate(names):
            if n in names[:i]:
                raise ModelError(f"team robot name {n!r} is used twice; give each robot its own")
        object.__setattr__(self, "robots", robots)
        object.__setattr__(self, "names", names)
        sizes = control_counts(self)
        _check_joint_index(sizes)
        self._derived.update(sizes=sizes, slices=state_slices(self))

    def _joint(self) -> dict[str, Any]:
        """The joint control tables, built on first use (joint planning only; refused for a
        team whose product of control sets exceeds :data:`JOINT_CONTROLS_MAX`)."""
        d = self._derived
        if "controls" in d:
            return d
        sizes = list(d["sizes"])
        total = math.prod(sizes)
        if total > JOINT_CONTROLS_MAX:
            raise ModelError(
                f"a team of {self.size} robots has {total:,} joint controls"
                f" ({' x '.join(map(str, sizes))}), more than {JOINT_CONTROLS_MAX:,}: too many"
                f" to plan jointly (with {joint_tree_size(self, 1):,.0f} distinct joint moves"
                f" a step, an exhaustive tree of horizon N has about"
                f" {joint_tree_size(self, 1):,.0f}^N nodes); plan it with coordinate_descent"
            )
        grids = np.indices(sizes).reshape(len(sizes), -1)  # (R, M): each robot's control
        tables = [np.asarray(r.controls, dtype=np.float64) for r in self.robots]
        controls = np.concatenate([t[g] for t, g in zip(tables, grids, strict=True)], axis=1)
        controls.setflags(write=False)
        reps = [np.asarray(r.control_representatives, dtype=np.intp) for r in self.robots]
        rep_each = np.stack([rep[g] for rep, g in zip(reps, grids, strict=True)])
        joint_reps = np.ravel_multi_index(tuple(rep_each), sizes).astype(np.intp)
        joint_reps.setflags(write=False)
        d.update(grids=grids, controls=controls, reps=joint_reps)
        return d

    @property
    def size(self) -> int:
        """``R``, the robots of the team."""
        return len(self.robots)

    @property
    def state_dim(self) -> int:
        """``Σ_r n_x,r``."""
        return int(self._derived["slices"][-1].stop)

    @property
    def state_slices(self) -> tuple[slice, ...]:
        """Per robot, its part of the team state."""
        return self._derived["slices"]

    @property
    def control_counts(self) -> tuple[int, ...]:
        """``(m_0, …, m_{R-1})``."""
        return self._derived["sizes"]

    @property
    def joint_control_count(self) -> int:
        """``∏ m_r``, the joint controls (without building them)."""
        return math.prod(self.control_counts)

    @property
    def controls(self) -> FloatArray:
        """``(∏ m_r, Σ_r n_u,r)``: every robot's control side by side, per joint control.

        Raises:
            ModelError: for a team with more than :data:`JOINT_CONTROLS_MAX` joint controls
                (plan it with coordinate descent).
        """
        return self._joint()["controls"]

    @property
    def control_representatives(self) -> IntArray:
        """The joint control of each robot's representative control (as :attr:`controls`,
        refused for too large a team)."""
        return self._joint()["reps"]

    def control_values(self, per_robot: Any) -> FloatArray:
        """Every robot's control values side by side for robot controls ``(..., R)`` (no
        joint table needed)."""
        c = np.asarray(per_robot, dtype=np.intp)
        return np.concatenate(
            [
                np.asarray(r.controls, dtype=np.float64)[c[..., i]]
                for i, r in enumerate(self.robots)
            ],
            axis=-1,
        )

    @property
    def control_dim(self) -> int:
        """``Σ_r n_u,r``, the components of a joint control's values."""
        return control_dim(self)

    @property
    def state_names(self) -> tuple[str, ...]:
        """Each robot's state names prefixed with its name (``"robot 1.p1"``)."""
        return _prefixed(self.robots, self.names, StateLabels, "state_names", lambda r: r.state_dim)

    @property
    def state_units(self) -> tuple[str, ...]:
        """Each robot's state units (``""`` where it declares none)."""
        return _units(self.robots, StateLabels, "state_units", lambda r: r.state_dim)

    @property
    def control_names(self) -> tuple[str, ...]:
        """Each robot's control names prefixed with its name."""
        return _prefixed(self.robots, self.names, ControlLabels, "control_names", control_dim)

    @property
    def control_units(self) -> tuple[str, ...]:
        """Each robot's control units (``""`` where it declares none)."""
        return _units(self.robots, ControlLabels, "control_units", control_dim)

    def describe_control(self, index: int) -> str:
        """A readable name of joint control ``index``: each robot's control by its name
        (``"robot 1: speed 2 heading 90°; robot 2: …"``, :func:`control_text`)."""
        own = self.robot_controls(index)
        parts = zip(self.names, self.robots, own.tolist(), strict=True)
        return "; ".join(f"{name}: {control_text(robot, c)}" for name, robot, c in parts)

    def joint_index(self, per_robot: Any) -> IntArray:
        """The joint control of robot controls ``(..., R)``."""
        c = np.asarray(per_robot, dtype=np.intp)
        if c.shape[-1:] != (self.size,):
            raise ModelError(f"per-robot controls need a last axis of {self.size}; got {c.shape}")
        return np.asarray(
            np.ravel_multi_index(tuple(np.moveaxis(c, -1, 0)), self.control_counts),
            dtype=np.intp,
        )

    def robot_controls(self, joint: Any) -> IntArray:
        """Robot controls ``(..., R)`` of joint controls ``(...)``."""
        return _unravel(joint, self.control_counts)

    def robot_states(self, x: Any, r: int) -> FloatArray:
        """Robot ``r``'s part ``(..., n_x,r)`` of team states ``(..., n_x)``."""
        return np.asarray(x, dtype=np.float64)[..., self.state_slices[r]]

    def step(self, x: Any) -> FloatArray:
        """``(..., n_x) -> (..., ∏ m_r, n_x)``: every robot's successors, per joint control."""
        x = np.asarray(x, dtype=np.float64)
        grids = self._joint()["grids"]
        parts = [
            np.asarray(robot.step(x[..., sl]))[..., g, :]
            for robot, sl, g in zip(self.robots, self.state_slices, grids, strict=True)
        ]
        return np.concatenate(parts, axis=-1)

    def successor(self, x: Any, joint: int) -> FloatArray:
        """``(n_x,)``: the team state after joint control ``joint`` from ``x`` ``(n_x,)``,
        each robot stepped under its own control (no joint table needed; equals
        ``step(x)[joint]``)."""
        return successor(self, x, joint)

    def metric_coordinates(self, x: Any) -> FloatArray:
        """The robots' metric coordinates side by side (their Euclidean distance is
        ``sqrt(Σ_r d_r²)``)."""
        x = np.asarray(x, dtype=np.float64)
        return np.concatenate(
            [
                np.asarray(r.metric_coordinates(x[..., sl]), dtype=np.float64)
                for r, sl in zip(self.robots, self.state_slices, strict=True)
            ],
            axis=-1,
        )

    def distance(self, x1: Any, x2: Any) -> FloatArray:
        """``sqrt(Σ_r d_r(x1_r, x2_r)²)``."""
        d = self.metric_coordinates(x1) - self.metric_coordinates(x2)
        return np.asarray(np.sqrt(np.sum(d * d, axis=-1)), dtype=np.float64)

    def position(self, x: Any) -> FloatArray:
        """Robot 1's planar position ``(..., 2)`` (:meth:`positions` gives every robot's)."""
        return np.asarray(self.robots[0].position(self.robot_states(x, 0)), dtype=np.float64)

    def positions(self, x: Any) -> FloatArray:
        """Every robot's planar position, ``(..., R, 2)``."""
        return np.stack(
            [
                np.asarray(r.position(self.robot_states(x, i)), dtype=np.float64)
                for i, r in enumerate(self.robots)
            ],
            axis=-2,
        )

    def admissible_controls(self, obstacles: ObstacleMap, x: Any) -> BoolArray:
        """``(..., ∏ m_r)``: joint controls whose every robot's control is admissible
        (:func:`~infoacq.models.obstacle_map.admissible_controls` of each robot)."""
        x = np.asarray(x, dtype=np.float64)
        ok = np.ones((*x.shape[:-1], self.joint_control_count), dtype=bool)
        for r, (robot, g) in enumerate(zip(self.robots, self._joint()["grids"], strict=True)):
            ok &= admissible_controls(robot, obstacles, self.robot_states(x, r))[..., g]
        return ok


@dataclass(frozen=True, eq=False)
class TeamSensor:
    """The sensors of a :class:`TeamRobot`'s robots as one sensor
    (:class:`~infoacq.models.sensor_protocol.SensorModel`): measurement ``z = [z_0; z_1; …]``,
    ``C = [C_0; C_1; …]`` stacked, ``R = diag(R_0, R_1, …)`` (independent noises), each
    robot's part evaluated at its own state. The target is detected when any robot detects
    it (:meth:`detects_each` says which); a miss covariance and a detected state are per
    robot.

    Attributes:
        team: the team.
        sensors: one sensor per robot, in the team's order.
    """

    team: TeamRobot
    sensors: tuple[SensorModel, ...]
    _derived: dict[str, Any] = field(init=False, repr=False, default_factory=dict)

    def __post_init__(self) -> None:
        sensors = tuple(self.sensors)
        if len(sensors) != self.team.size:
            raise ModelError(
                f"a team of {self.team.size} robots needs {self.team.size} sensors; got"
                f" {len(sensors)}"
            )
        for i, s in enumerate(sensors):
            if not implements(s, SensorModel):
                raise ModelError(
                    f"team sensor {i + 1} must implement the SensorModel protocol; got"
                    f" {type(s).__name__}"
                )
        object.__setattr__(self, "sensors", sensors)
        self._derived["rows"] = measurement_rows(self)

    @property
    def n_z(self) -> int:
        """``Σ_r n_z,r``."""
        return int(self._derived["rows"][-1].stop)

    @property
    def measurement_names(self) -> tuple[str, ...]:
        """Each robot's measurement names prefixed with its robot's name."""
        return _prefixed(
            self.sensors, self.team.names, MeasurementLabels, "measurement_names", lambda s: s.n_z
        )

    @property
    def measurement_units(self) -> tuple[str, ...]:
        """Each robot's measurement units (``""`` where it declares none)."""
        return _units(self.sensors, MeasurementLabels, "measurement_units", lambda s: s.n_z)

    @property
    def measurement_slices(self) -> tuple[slice, ...]:
        """Per robot, its rows of the team measurement."""
        return self._derived["rows"]

    def _each(self, method: str, x: Any, *args: Any) -> list[FloatArray]:
        parts = zip(self.sensors, sensor_states(self, x), strict=True)
        return [np.asarray(getattr(s, method)(xs, *args), dtype=np.float64) for s, xs in parts]

    def observation_matrix(self, x: Any, y: Any) -> FloatArray:
        """``C = [C_0(x_0, y); C_1(x_1, y); …]``, ``(..., n_z, n_y)``."""
        parts = self._each("observation_matrix", x, y)
        lead = np.broadcast_shapes(*(p.shape[:-2] for p in parts))
        return np.concatenate([np.broadcast_to(p, (*lead, *p.shape[-2:])) for p in parts], axis=-2)

    def block_diagonal(self, parts: list[FloatArray]) -> FloatArray:
        """``diag(parts[0], parts[1], …)``, ``(..., n_z, n_z)``: robot ``r``'s block in its
        rows and columns (:attr:`measurement_slices`; leading axes broadcast)."""
        return block_diagonal(parts)

    def noise_covariance(self, x: Any, y: Any) -> FloatArray:
        """``R = diag(R_0(x_0, y), R_1(x_1, y), …)``, ``(..., n_z, n_z)``."""
        return self.block_diagonal(self._each("noise_covariance", x, y))

    def measurement(self, x: Any, y: Any) -> FloatArray:
        """``[h_0(x_0, y); h_1(x_1, y); …]``."""
        return np.concatenate(self._each("measurement", x, y), axis=-1)

    def linearized_measurement(self, x: Any, y_ref: Any, z: Any) -> FloatArray:
        """Each robot's linearised reading of its rows of ``z``, side by side."""
        z = np.asarray(z, dtype=np.float64)
        return np.concatenate(
            [
                np.asarray(
                    s.linearized_measurement(self.team.robot_states(x, r), y_ref, z[..., sl]),
                    dtype=np.float64,
                )
                for r, (s, sl) in enumerate(zip(self.sensors, self.measurement_slices, strict=True))
            ],
            axis=-1,
        )

    def detects_each(self, x: Any, y: Any) -> BoolArray:
        """``(..., R)``: whether each robot detects the target."""
        return detects_each(self, x, y)

    def detects(self, x: Any, y: Any) -> BoolArray:
        """Whether any robot detects the target."""
        return np.asarray(np.any(self.detects_each(x, y), axis=-1))

    def miss_covariance(self, x: Any) -> FloatArray:
        """Every robot's miss covariance, block-diagonal."""
        return self.block_diagonal(self._each("miss_covariance", x))

    def detected_state(self, x: Any, y: Any) -> FloatArray:
        """Robot 1's detected state (per robot: each sensor's own ``detected_state``)."""
        return np.asarray(
            self.sensors[0].detected_state(self.team.robot_states(x, 0), y), dtype=np.float64
        )

    def information_ceiling(self, y: Any) -> FloatArray:
        """``Σ_r`` of the robots' information ceilings (an upper bound on the team's
        information ``Σ_r C_rᵀ R_r⁻¹ C_r`` at every state).

        Raises:
            ModelError: if a robot's sensor has no ``information_ceiling``.
        """
        total: FloatArray | None = None
        for r, s in enumerate(self.sensors):
            if not implements(s, InformationCeiling):
                raise ModelError(
                    f"team sensor {r + 1} ({type(s).__name__}) has no information_ceiling(y);"
                    " the team's ceiling needs every robot's"
                )
            H = np.asarray(cast(Any, s).information_ceiling(y), dtype=np.float64)
            total = H if total is None else total + H
        return cast(FloatArray, total)


def joint_tree_size(robot: Any, horizon: int) -> float:
    """The exhaustive tree of a team's joint plan: ``Σ_{k=1..N} m^k`` nodes with
    ``m = ∏_r m_r`` representative joint controls (before merging; one robot's, its own)."""
    m = float(math.prod(len(np.unique(r.control_representatives)) for r in members(robot)))
    return float(sum(m**k for k in range(1, horizon + 1))) if m > 1 else float(horizon)
