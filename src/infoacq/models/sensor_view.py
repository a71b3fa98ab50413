"""What a sensor can see: a range annulus, a field of view and a line of sight
(``docs/guide/sensors.md``).

:class:`View` decides detection (``min_range <= d <= max_range``, the bearing relative to the
robot's heading within half the field of view, the segment robot-target clear of the
:class:`LineOfSight`) and moves an undetected target state to the nearest detected one
(what a filter evaluates ``R`` at after a detection). The field declarations
(:func:`field_of_view_key`, :func:`occlusion_field`, :func:`robot_heading_field`) and
:func:`check_view` are shared by every sensor type with a view.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from .._validate import FloatArray
from ..errors import ModelError
from ._config import FROM_SCENARIO, config_key
from .angles import wrap_angle
from .sensor_protocol import BoolArray

__all__ = [
    "HasView",
    "LineOfSight",
    "View",
    "check_view",
    "field_of_view_key",
    "occlusion_field",
    "robot_heading_field",
    "target_position_field",
]


def field_of_view_key() -> Any:
    """The ``field_of_view`` field: degrees in ``(0, 360]``, centred on the robot's heading;
    360 (the default) sees all round and needs no heading."""
    return config_key(
        360.0,
        kind="float",
        low=0.0,
        low_open=True,
        high=360.0,
        hint="the field of view in degrees",
        doc="field of view in degrees, centred on the robot's heading (360: all round)",
        omit_default=True,
    )


def occlusion_field() -> Any:
    """The ``occlusion`` field: a :class:`LineOfSight` (the scenario's map) or None."""
    return field(default=None, metadata={FROM_SCENARIO: "map"})


def robot_heading_field() -> Any:
    """The ``robot_heading`` field: the index of the heading in the robot's state, or None
    (filled from the scenario robot's ``heading_index``)."""
    return field(default=None, metadata={FROM_SCENARIO: "robot_heading"})


def target_position_field() -> Any:
    """The ``target_position`` field: the indices of the position in the target's state,
    default ``(0, 1)`` (filled from the scenario target's ``position_index``)."""
    return field(default=(0, 1), metadata={FROM_SCENARIO: "target_position"})


@runtime_checkable
class LineOfSight(Protocol):
    """What blocks a sensor's view (an obstacle map): ``visible(a, b)`` is true where the
    straight segment from ``a (..., 2)`` to ``b (..., 2)`` crosses no obstacle."""

    def visible(self, a: Any, b: Any) -> BoolArray:
        """``(...)`` booleans: line of sight from ``a`` to ``b``."""
        ...


def check_view(
    field_of_view: Any, robot_heading: Any, occlusion: Any
) -> tuple[float, int | None, LineOfSight | None]:
    """The validated ``(field_of_view, robot_heading, occlusion)`` of a sensor.

    Raises:
        ModelError: for a field of view outside ``(0, 360]``, one below 360 without a robot
            heading, a heading that is not a non-negative integer index, or an occlusion
            without ``visible(a, b)``.
    """
    try:
        fov = float(field_of_view)
    except (TypeError, ValueError):
        fov = float("nan")
    if not (0.0 < fov <= 360.0):
        raise ModelError(f"sensor.field_of_view must be in (0, 360] degrees; got {field_of_view!r}")
    if robot_heading is not None and (
        not isinstance(robot_heading, int | np.integer)
        or isinstance(robot_heading, bool)
        or robot_heading < 0
    ):
        raise ModelError(
            "sensor.robot_heading must be None or the non-negative index of the heading in"
            f" the robot's state; got {robot_heading!r}"
        )
    if fov < 360.0 and robot_heading is None:
        raise ModelError(
            f"sensor.field_of_view = {fov:g} < 360 turns with the robot, but the robot has no"
            ' heading in its state; use a robot with a heading (e.g. type = "se2") or'
            " field_of_view = 360"
        )
    if occlusion is not None and not isinstance(occlusion, LineOfSight):
        raise ModelError(
            "sensor.occlusion must be None or an object with visible(a, b) (an obstacle map);"
            f" got {type(occlusion).__name__}"
        )
    return fov, None if robot_heading is None else int(robot_heading), occlusion


@dataclass(frozen=True)
class View:
    """Where a sensor can see: a range annulus ``min_range <= d <= max_range``, a field of
    view centred on the robot's heading, and a line of sight (``docs/guide/sensors.md``).

    Attributes:
        robot_position: indices of the robot's position in its state.
        target_position: indices of the target's position in its state.
        max_range: range limit.
        min_range: the target is not detected nearer than this (0: no limit).
        field_of_view: degrees in ``(0, 360]``.
        robot_heading: index of the heading in the robot's state, or None.
        occlusion: what blocks the line of sight, or None.
    """

    robot_position: tuple[int, int]
    target_position: tuple[int, int]
    max_range: float
    min_range: float = 0.0
    field_of_view: float = 360.0
    robot_heading: int | None = None
    occlusion: LineOfSight | None = None

    @property
    def all_round(self) -> bool:
        """Whether the field of view is 360 degrees."""
        return self.field_of_view >= 360.0

    @property
    def half_angle(self) -> float:
        """Half the field of view, in radians."""
        return float(np.radians(self.field_of_view) / 2.0)

    def heading(self, x: FloatArray) -> FloatArray | float:
        """The robot's heading (radians; 0 for a robot without one)."""
        return 0.0 if self.robot_heading is None else x[..., self.robot_heading]

    def offset(self, x: Any, y: Any) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Robot positions ``(..., 2)`` and the target-minus-robot offset's coordinates."""
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        (i, j), (a, b) = self.robot_position, self.target_position
        pr = x[..., i : i + 2] if j == i + 1 else x[..., [i, j]]
        return pr, y[..., a] - x[..., i], y[..., b] - x[..., j]

    def in_sight(self, x: Any, y: Any, d1: FloatArray, d2: FloatArray) -> BoolArray:
        """Inside the field of view and not hidden (ignores the range limits)."""
        x = np.asarray(x, dtype=np.float64)
        seen = np.ones(np.broadcast_shapes(d1.shape, d2.shape), dtype=bool)
        if not self.all_round:
            bearing = wrap_angle(np.arctan2(d2, d1) - self.heading(x))
            seen &= np.abs(bearing) <= self.half_angle
        if self.occlusion is not None:
            pr, _, _ = self.offset(x, y)
            pt = np.stack([pr[..., 0] + d1, pr[..., 1] + d2], axis=-1)
            pr = np.broadcast_to(pr, pt.shape)
            seen &= np.asarray(self.occlusion.visible(pr, pt), dtype=bool)
        return seen

    def detects(self, x: Any, y: Any) -> BoolArray:
        """Within the range annulus, inside the field of view and in line of sight."""
        _, d1, d2 = self.offset(x, y)
        dist = np.sqrt(d1 * d1 + d2 * d2)
        hit = dist <= self.max_range
        if self.min_range > 0.0:
            hit &= dist >= self.min_range
        if self.all_round and self.occlusion is None:
            return np.asarray(hit)
        return np.asarray(hit & self.in_sight(x, y, d1, d2))

    def detected_state(self, x: Any, y: Any) -> FloatArray:
        """``y`` with its position moved to where it would be detected (``docs/guide/sensors.md``).

        The distance is clamped to ``[min_range, max_range]`` (radially, by one part in 10⁹
        inside), the bearing to the field of view (a rotation about the robot, keeping the
        distance); a position hidden by ``occlusion`` is then pulled along the line of sight
        towards the robot to the farthest visible point (bisection; the visible part of a ray
        from the robot is an interval). A ray hidden nearer than ``min_range`` has no
        detected state; its point stays where it is (not detected). Detected states are
        returned unchanged.
        """
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        tp = list(self.target_position)
        pr, d1, d2 = self.offset(x, y)
        shape = np.broadcast_shapes(pr.shape[:-1], d1.shape)
        out = np.array(np.broadcast_to(y, (*shape, y.shape[-1])))
        pr = np.broadcast_to(pr, (*shape, 2))
        dist = np.sqrt(d1 * d1 + d2 * d2)
        phi = np.arctan2(d2, d1)
        near = dist < self.min_range if self.min_range > 0.0 else np.zeros(shape, dtype=bool)
        far = dist > self.max_range
        new_dist = np.where(far, self.max_range * (1.0 - 1e-9), dist)
        new_dist = np.where(near, self.min_range * (1.0 + 1e-9), new_dist)
        moved = far | near
        if not self.all_round:
            heading = self.heading(x)
            rel = wrap_angle(phi - heading)
            limit = self.half_angle * (1.0 - 1e-9)
            outside = np.abs(rel) > self.half_angle
            phi = np.where(outside, heading + np.clip(rel, -limit, limit), phi)
            moved = moved | outside
        target = np.where(
            moved[..., None],
            pr + new_dist[..., None] * np.stack([np.cos(phi), np.sin(phi)], axis=-1),
            out[..., tp],
        )
        if self.occlusion is not None:
            target = self._into_sight(pr, target)
        out[..., tp] = target
        return out

    def _into_sight(self, pr: FloatArray, target: FloatArray, steps: int = 48) -> FloatArray:
        """Hidden points pulled towards the robot to the farthest visible point."""
        assert self.occlusion is not None
        hidden = ~np.asarray(self.occlusion.visible(pr, target), dtype=bool)
        if not np.any(hidden):
            return target
        a, b = pr[hidden], target[hidden]
        lo, hi = np.zeros(a.shape[0]), np.ones(a.shape[0])
        for _ in range(steps):
            mid = 0.5 * (lo + hi)
            ok = np.asarray(self.occlusion.visible(a, a + mid[:, None] * (b - a)), dtype=bool)
            lo, hi = np.where(ok, mid, lo), np.where(ok, hi, mid)
        pulled = a + lo[:, None] * (b - a)
        dist = np.hypot(*(pulled - a).T)
        reachable = dist >= self.min_range
        out = np.array(target)
        out[hidden] = np.where(reachable[:, None], pulled, b)
        return out


@runtime_checkable
class HasView(Protocol):
    """An optional sensor member: where it sees (its :class:`View`), which result files
    record and the trajectory figure draws (the planar sensors have it)."""

    @property
    def view(self) -> View:
        """The sensor's range annulus, field of view and line of sight."""
        ...
