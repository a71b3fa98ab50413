"""Robot (sensor platform) motion models with a finite control set.

``x[k+1] = f(x[k], u[k])``, ``u`` from a finite set ``U`` (paper eq. ``sensor_motion``).
Every model exposes its controls as an array, a step that applies *all* controls to a batch
of states at once, the metric ``d_X`` used for δ-crossing (Definition 1), and a map from each
control to a representative of its class of controls with identical successors, so that
planners can merge them.
"""

# ruff: noqa: RUF009  (config_key() returns a dataclasses.field, like field() itself)
from __future__ import annotations

import typing
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Literal, Protocol, runtime_checkable

import numpy as np
from numba import njit
from numpy.typing import NDArray

from .._validate import FloatArray, as_float_array, check_positive, implements
from ..errors import ModelError
from ._config import FROM_SCENARIO, config_key
from .world import Regions

__all__ = [
    "SLOWDOWN_KEY",
    "AdmissibleControls",
    "ControlLabels",
    "DescribeControl",
    "HeadingIndex",
    "IntArray",
    "MotionModel",
    "SpeedHeadingMetric",
    "SpeedHeadingRobot",
    "StateLabels",
    "SweptPath",
    "check_slowing",
    "heading_index",
    "padded_start",
    "slowdown_factor",
]

IntArray = NDArray[np.intp]

#: The ``[robot] slowdown`` key of every robot type that slows down in the clouds.
SLOWDOWN_KEY: dict[str, Any] = {
    "kind": "float",
    "low": 0.0,
    "low_open": True,
    "high": 1.0,
    "hint": "the speed factor in a cloud",
    "doc": "speed factor κ inside a cloud",
}

#: The metrics ``d_X`` of :class:`SpeedHeadingRobot`.
SpeedHeadingMetric = Literal["position", "full"]


def padded_start(
    entry: Sequence[float], where: str, n_x: int, lengths: tuple[int, ...], forms: str
) -> FloatArray:
    """An explicit start ``entry`` (a prefix of a state, in model units) padded with zeros
    to ``n_x`` entries.

    Args:
        entry: the start state as given.
        where: its key path, for the message.
        n_x: the state dimension.
        lengths: the accepted lengths of ``entry``.
        forms: the accepted forms in words (``"[p1, p2] or [p1, p2, v1, v2]"``).

    Raises:
        ModelError: naming ``where`` and ``forms`` if ``entry`` has another length.
    """
    n = len(entry)
    if n not in lengths:
        raise ModelError(f"{where} must be {forms}; got {n} {'entry' if n == 1 else 'entries'}")
    state = np.zeros(n_x)
    state[:n] = entry
    return state


def check_slowing(slowdown: float, slow_regions: Any) -> float:
    """The speed factor ``κ`` in the clouds, checked to be in ``(0, 1]``, and the clouds to be
    a :class:`~infoacq.models.world.Regions` union.

    Raises:
        ModelError: naming ``robot.slowdown`` or ``robot.slow_regions``.
    """
    slow = check_positive("robot.slowdown", slowdown)
    if slow > 1:
        raise ModelError(f"robot.slowdown must be in (0, 1]; got {slow}")
    if not isinstance(slow_regions, Regions):
        raise ModelError(
            "robot.slow_regions must be a Regions object, e.g. Regions((Disc(...),));"
            f" got {type(slow_regions).__name__}"
        )
    return slow


def slowdown_factor(slowdown: float, slow_regions: Regions, positions: Any) -> FloatArray:
    """``κ``: ``slowdown`` at positions ``(..., 2)`` inside ``slow_regions``, 1 elsewhere."""
    p = np.asarray(positions, dtype=np.float64)
    if len(slow_regions) == 0:
        return np.ones(p.shape[:-1])
    return np.where(slow_regions.contains(p), slowdown, 1.0)


@runtime_checkable
class MotionModel(Protocol):
    """What planners need of a robot.

    Optional capabilities, each a protocol checked with :func:`~infoacq._validate.implements`:
    :class:`HeadingIndex` (the index of the heading in the state, which a sensor's field of
    view turns with; :func:`heading_index` is None without it), :class:`SweptPath` and
    :class:`AdmissibleControls` (for obstacle checks), :class:`StateLabels` and
    :class:`ControlLabels` (a name and a unit per component of a state and of a control,
    which result files record; generic names and no units without them) and
    :class:`DescribeControl` (a readable name of a control; its values without it). A robot
    that scenarios can select (``[robot] type``) also has the
    class methods ``start_state(entry, where)`` (the state of an explicit ``start`` entry, as
    the file writes it; a one-line :class:`~infoacq.errors.ModelError` naming ``where`` for
    a wrong one) and ``start_at(position, target)`` (the state at a random start position,
    the target's initial position given), see :class:`SpeedHeadingRobot`.
    """

    @property
    def controls(self) -> FloatArray:
        """``(m, n_u)`` the finite control set ``U``."""
        ...

    @property
    def state_dim(self) -> int:
        """``n_x``."""
        ...

    @property
    def control_representatives(self) -> IntArray:
        """``(m,)``: for each control, the index of the first control with the same successor
        from every state (a representative of its equivalence class)."""
        ...

    def step(self, x: Any) -> FloatArray:
        """Successors ``f(x, u)`` for every ``u``: ``(..., n_x) -> (..., m, n_x)``."""
        ...

    def distance(self, x1: Any, x2: Any) -> FloatArray:
        """The metric ``d_X(x1, x2)`` over broadcast leading axes."""
        ...

    def position(self, x: Any) -> FloatArray:
        """The planar position ``(..., 2)`` of states ``(..., n_x)``."""
        ...

    def metric_coordinates(self, x: Any) -> FloatArray:
        """Coordinates ``(..., q)`` of states ``(..., n_x)`` whose Euclidean distance is ``d_X``.

        Planners index these with a k-d tree to find δ-crossing nodes (Definition 1).
        """
        ...


@runtime_checkable
class SweptPath(Protocol):
    """Optional: where a robot drives during one step, for collision checks against a map.

    Planners with a non-empty :class:`~infoacq.models.obstacle_map.ObstacleMap` need it
    (:func:`~infoacq.models.obstacle_map.admissible_controls`); a robot without it can only plan on
    the empty map.
    """

    def swept_path(self, x: Any) -> tuple[FloatArray, float]:
        """``(points, margin)`` for states ``x: (..., n_x)``: ``points: (..., m, P, 2)``, per
        control, a polyline (``P >= 2``, first point the start position, last the end
        position) such that the robot's planar path under that control over one step lies
        within ``margin`` of it."""
        ...


@runtime_checkable
class AdmissibleControls(Protocol):
    """Optional: a robot that decides itself which controls a map admits (a team: each
    robot's swept path), instead of :class:`SweptPath`."""

    def admissible_controls(self, obstacles: Any, x: Any) -> Any:
        """``(..., m)`` booleans at states ``x: (..., n_x)``, one per control: whether the
        control's move is not blocked by ``obstacles`` (an
        :class:`~infoacq.models.obstacle_map.ObstacleMap`)."""
        ...


@runtime_checkable
class StateLabels(Protocol):
    """Optional: a name and a unit per state component, which result files record (a
    robot's ``robot_state`` coordinate, a target's ``target_state``; a team prefixes each
    robot's names with the robot's). A model without it gets generic names and no units."""

    @property
    def state_names(self) -> tuple[str, ...]:
        """``n_x`` names, one per state component."""
        ...

    @property
    def state_units(self) -> tuple[str, ...]:
        """``n_x`` units, one per state component (``""``: unknown; an empty tuple: none
        known)."""
        ...


@runtime_checkable
class ControlLabels(Protocol):
    """Optional: a name and a unit per component of a control (a column of the controls),
    which result files record (the ``control_component`` coordinate). A robot without it
    gets generic names and no units."""

    @property
    def control_names(self) -> tuple[str, ...]:
        """``n_u`` names, one per control component."""
        ...

    @property
    def control_units(self) -> tuple[str, ...]:
        """``n_u`` units, one per control component (``""``: unknown; an empty tuple: none
        known)."""
        ...


@runtime_checkable
class DescribeControl(Protocol):
    """Optional: a readable name of a control, which plans and reports print (a robot
    without it is described by the control's values)."""

    def describe_control(self, index: int) -> str:
        """The name of control ``index`` (``"speed 2 heading 90°"``)."""
        ...


@runtime_checkable
class HeadingIndex(Protocol):
    """Optional: where the robot's state holds its heading, which a sensor's field of view
    turns with (the scenario fills the sensor's ``robot_heading`` from it)."""

    @property
    def heading_index(self) -> int | None:
        """The index of the heading in the state, or None (no heading)."""
        ...


def heading_index(robot: Any) -> int | None:
    """``robot.heading_index`` as a plain integer for a robot with :class:`HeadingIndex`,
    else None."""
    if not implements(robot, HeadingIndex):
        return None
    index = robot.heading_index
    return None if index is None else int(index)


@njit(cache=True, nogil=True)
def _speed_heading_successors(
    x: FloatArray, kappa: FloatArray, velocity: FloatArray, tau: float
) -> FloatArray:  # pragma: no cover
    """``(L, m, 4)`` successors of states ``x: (L, 4)`` under the controls' velocities at
    ``κ = 1``, ``velocity: (m, 2)``: ``v' = κ v`` and ``p' = p + τ v'`` (compiled; the same
    floating-point operations as the array expression, without its temporaries)."""
    L, m = x.shape[0], velocity.shape[0]
    out = np.empty((L, m, 4))
    for i in range(L):
        k = kappa[i]
        for j in range(m):
            v1 = k * velocity[j, 0]
            v2 = k * velocity[j, 1]
            out[i, j, 0] = x[i, 0] + tau * v1
            out[i, j, 1] = x[i, 1] + tau * v2
            out[i, j, 2] = v1
            out[i, j, 3] = v2
    return out


@dataclass(frozen=True)
class SpeedHeadingRobot:
    """The paper's robot (Section VI): state ``[p1, p2, v1, v2]``, control (speed, heading).

    ``p' = p + κ(x) s τ (cos θ, sin θ)``, ``v' = κ(x) s (cos θ, sin θ)``, where ``κ(x)`` is
    ``slowdown`` when the robot's position lies in one of ``slow_regions`` (clouds) and 1
    elsewhere. The control set is the product ``speeds × headings``.

    Attributes:
        speeds: admissible speeds (default ``{0, 1, 2}``).
        headings: admissible headings in radians (default ``{0, π/2, π, -π/2}``).
        tau: time step ``τ``.
        slowdown: ``κ`` inside a slow region, in ``(0, 1]``.
        slow_regions: where the robot slows down.
        metric: ``"position"`` (default; Euclidean distance of positions) or ``"full"``
            (Euclidean distance of the whole state) for ``d_X``.
    """

    speeds: tuple[float, ...] = config_key(
        (0.0, 1.0, 2.0), kind="floats", min_len=1, doc="admissible speeds (m/s)"
    )
    headings: tuple[float, ...] = config_key(
        (0.0, np.pi / 2, np.pi, -np.pi / 2),
        unit="degrees",
        kind="floats",
        min_len=1,
        doc="admissible headings in degrees",
    )
    tau: float = field(default=1.0, metadata={FROM_SCENARIO: "tau"})
    slowdown: float = config_key(0.5, **SLOWDOWN_KEY)
    slow_regions: Regions = field(default_factory=Regions, metadata={FROM_SCENARIO: "clouds"})
    metric: SpeedHeadingMetric = config_key(
        "position",
        kind="str",
        choices=typing.get_args(SpeedHeadingMetric),
        doc="d_X for δ-crossing: positions only or the full state",
    )

    def __post_init__(self) -> None:
        speeds = as_float_array("robot.speeds", self.speeds, ndim=1)
        headings = as_float_array("robot.headings", self.headings, ndim=1)
        if speeds.size == 0 or headings.size == 0:
            raise ModelError("robot.speeds and robot.headings must each have at least one value")
        if np.any(speeds < 0):
            raise ModelError(
                "robot.speeds must be >= 0 (the heading gives the direction); got"
                f" {float(speeds.min()):g}"
            )
        object.__setattr__(self, "speeds", tuple(float(s) for s in speeds))
        object.__setattr__(self, "headings", tuple(float(h) for h in headings))
        object.__setattr__(self, "tau", check_positive("robot.tau", self.tau))
        object.__setattr__(self, "slowdown", check_slowing(self.slowdown, self.slow_regions))
        if self.metric not in typing.get_args(SpeedHeadingMetric):
            raise ModelError(f"robot.metric must be 'position' or 'full'; got {self.metric!r}")
        s, h = np.meshgrid(np.array(self.speeds), np.array(self.headings), indexing="ij")
        controls = np.stack([s.ravel(), h.ravel()], axis=-1)
        controls.setflags(write=False)
        object.__setattr__(self, "_controls", controls)
        velocity = np.stack([s.ravel() * np.cos(h.ravel()), s.ravel() * np.sin(h.ravel())], -1)
        velocity = np.where(np.abs(velocity) < 1e-12, 0.0, velocity)
        velocity.setflags(write=False)
        object.__setattr__(self, "_velocity", velocity)
        reps = np.empty(len(controls), dtype=np.intp)
        for i in range(len(controls)):
            same = np.all(np.abs(velocity[: i + 1] - velocity[i]) < 1e-12, axis=-1)
            reps[i] = int(np.argmax(same))
        reps.setflags(write=False)
        object.__setattr__(self, "_reps", reps)

    @property
    def controls(self) -> FloatArray:
        return self._controls  # type: ignore[attr-defined]

    @property
    def state_dim(self) -> int:
        return 4

    @property
    def heading_index(self) -> int | None:
        """``None``: the state ``[p1, p2, v1, v2]`` holds no heading (a sensor's field of view
        cannot turn with this robot)."""
        return None

    @property
    def state_names(self) -> tuple[str, ...]:
        """Names of the state components (the results' ``robot_state`` coordinate)."""
        return ("px", "py", "vx", "vy")

    @property
    def state_units(self) -> tuple[str, ...]:
        """Units of the state components."""
        return ("m", "m", "m/s", "m/s")

    @property
    def control_names(self) -> tuple[str, ...]:
        """Names of a control's components (the columns of :attr:`controls`)."""
        return ("speed", "heading")

    @property
    def control_units(self) -> tuple[str, ...]:
        """Units of a control's components (the model's: headings in radians)."""
        return ("m/s", "rad")

    @classmethod
    def start_state(cls, entry: Sequence[float], where: str = "robot.start") -> FloatArray:
        """The state of an explicit start ``[p1, p2]`` (at rest) or ``[p1, p2, v1, v2]``.

        Raises:
            ModelError: naming ``where`` if ``entry`` has another length.
        """
        return padded_start(entry, where, 4, (2, 4), "[p1, p2] or [p1, p2, v1, v2]")

    @classmethod
    def start_at(cls, position: Any, target: Any) -> FloatArray:
        """The state of a random start at ``position``: at rest (``target``, the target's
        initial position, does not matter)."""
        p = np.asarray(position, dtype=np.float64)
        return np.array([p[0], p[1], 0.0, 0.0])

    @property
    def control_representatives(self) -> IntArray:
        return self._reps  # type: ignore[attr-defined]

    def slowdown_factor(self, x: Any) -> FloatArray:
        """``κ(x)``: ``slowdown`` inside a slow region, 1 elsewhere; ``(..., n_x) -> (...)``."""
        return slowdown_factor(self.slowdown, self.slow_regions, self.position(x))

    def step(self, x: Any) -> FloatArray:
        x = np.asarray(x, dtype=np.float64)
        if x.shape[-1] != 4:
            raise ModelError(f"robot states must have shape (..., 4); got {x.shape}")
        flat = np.ascontiguousarray(x.reshape(-1, 4))
        velocity = self._velocity  # type: ignore[attr-defined]  # (m, 2)
        if len(self.slow_regions):
            kappa = np.ascontiguousarray(self.slowdown_factor(flat), dtype=np.float64)
        else:
            kappa = np.ones(flat.shape[0])
        out = _speed_heading_successors(flat, kappa, velocity, self.tau)
        return out.reshape(*x.shape[:-1], velocity.shape[0], 4)

    def swept_path(self, x: Any) -> tuple[FloatArray, float]:
        """The straight segment from each start to its successor under every control
        (:class:`SweptPath`, margin 0): the robot moves at the constant velocity ``v'`` over
        the step, so its path is exactly the segment; the end is :meth:`step`'s (slowdown
        included), computed by the same arithmetic.

        Returns:
            ``(points (..., m, 2, 2), 0.0)``.
        """
        x = np.asarray(x, dtype=np.float64)
        end = self.step(x)[..., :2]
        start = np.broadcast_to(x[..., None, :2], end.shape)
        return np.stack([start, end], axis=-2), 0.0

    def distance(self, x1: Any, x2: Any) -> FloatArray:
        a = np.asarray(x1, dtype=np.float64)
        b = np.asarray(x2, dtype=np.float64)
        if self.metric == "position":
            a, b = a[..., :2], b[..., :2]
        return np.sqrt(np.sum((a - b) ** 2, axis=-1))

    def position(self, x: Any) -> FloatArray:
        return np.asarray(x, dtype=np.float64)[..., :2]

    def metric_coordinates(self, x: Any) -> FloatArray:
        """Positions (metric ``"position"``) or the whole state (``"full"``): ``d_X`` is their
        Euclidean distance, see :meth:`distance`."""
        x = np.asarray(x, dtype=np.float64)
        return x[..., :2] if self.metric == "position" else x

    def describe_control(self, index: int) -> str:
        """A readable name of control ``index``: ``"speed 2 heading 90°"``."""
        s, h = self.controls[index]
        return f"speed {s:g} heading {np.degrees(h):.0f}°"
