"""The paper's range sensor (Section VI): ``h = C y``, ``R = r(x, y) I`` with a variance
growing with distance, raised in clouds, "infinite" beyond range (``docs/guide/sensors.md``).

:class:`RangeSensor` is a :class:`~infoacq.models.linear_sensor.LinearSensor` with a
:class:`~infoacq.models.sensor_view.View` (range disc, optional field of view and line of
sight). Its variance over the planners' batches (at most two leading axes) runs in the
compiled loop :func:`_range_variance_2d`, the array expressions' arithmetic bit for bit.
"""

# ruff: noqa: RUF009  (config_key() returns a dataclasses.field, like field() itself)
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numba import njit
from numpy.typing import NDArray

from .._validate import ArrayValueEquality, FloatArray, as_matrix
from ..errors import ModelError
from ._config import FROM_SCENARIO, check_declared, config_key
from .linear_sensor import LinearSensor
from .sensor_protocol import (
    BoolArray,
    batch_shape,
    check_indices,
    linear_measurement_labels,
    max_range_key,
    miss_variance_key,
)
from .sensor_view import (
    LineOfSight,
    View,
    check_view,
    field_of_view_key,
    occlusion_field,
    robot_heading_field,
    target_position_field,
)
from .target import constant_velocity_labels
from .world import Regions

__all__ = ["RangeSensor"]


@njit(cache=True, nogil=True, inline="always")
def _at(a: Any, p: int, q: int) -> Any:  # pragma: no cover - compiled
    """``a[p, q]`` of a ``(P, Q)`` view broadcast from ``a`` (an axis of size 1 repeats)."""
    return a[p if a.shape[0] > 1 else 0, q if a.shape[1] > 1 else 0]


@njit(cache=True, nogil=True)
def _range_variance_2d(
    px: FloatArray,
    py: FloatArray,
    tx: FloatArray,
    ty: FloatArray,
    inside: NDArray[np.bool_],
    r0: float,
    r_slope: float,
    cloud_factor: float,
    max_range: float,
    big: float,
    P: int,
    Q: int,
) -> FloatArray:  # pragma: no cover - compiled
    """:meth:`RangeSensor.variance` over the ``(P, Q)`` broadcast of two-axis views of the
    robot's and the target's positions and the cloud membership of the robot (each of
    shape ``(P or 1, Q or 1)``, not broadcast beforehand; ``P`` or ``Q`` may be 0):
    ``Δ = y − x``, ``d = √(Δ₁² + Δ₂²)``, ``r = r0 + r_slope d``, times ``cloud_factor`` in a
    cloud, ``big`` beyond ``max_range`` (the array expressions' operations, in their
    order)."""
    out = np.empty((P, Q))
    for p in range(P):
        for q in range(Q):
            d1 = _at(tx, p, q) - _at(px, p, q)
            d2 = _at(ty, p, q) - _at(py, p, q)
            dist = np.sqrt(d1 * d1 + d2 * d2)
            r = r0 + r_slope * dist
            if _at(inside, p, q):
                r = cloud_factor * r
            if dist > max_range:
                r = big
            out[p, q] = r
    return out


#: ``(1, 1)`` "outside every cloud" for :func:`_range_variance_2d` (read only).
_NOWHERE_INSIDE = np.zeros((1, 1), dtype=np.bool_)
_NOWHERE_INSIDE.flags.writeable = False


def _two_axes(a: FloatArray) -> FloatArray:
    """``a`` ``(..., c)`` with at most two leading axes as ``(P, Q, c)`` (size-1 axes put in
    front)."""
    return a.reshape((1,) * (3 - a.ndim) + a.shape) if a.ndim < 3 else a


@dataclass(frozen=True, eq=False)
class RangeSensor(LinearSensor, ArrayValueEquality):
    """The paper's sensor (Section VI): ``C`` (default ``I₄``), ``R = r I``.

    ``r = (r0 + r_slope · ‖p_robot − p_target‖)``, multiplied by ``cloud_factor`` when the
    robot is inside any of ``clouds``, and replaced by ``out_of_range_variance`` ("effectively
    infinite") when the distance exceeds ``max_range`` or the target is outside the field of
    view or hidden by ``occlusion`` (``docs/guide/sensors.md``).

    Attributes:
        r0: noise variance at zero distance, > 0.
        r_slope: growth of the variance per metre of distance, >= 0.
        cloud_factor: multiplier of the variance inside a cloud, >= 1.
        max_range: range limit in metres.
        out_of_range_variance: variance beyond ``max_range``.
        clouds: regions that raise the noise.
        observation: ``C``; default ``I₄`` (positions and velocities observed).
        robot_position: indices of the robot's position in its state.
        target_position: indices of the target's position in its state.
        field_of_view: degrees in ``(0, 360]`` centred on the robot's heading (360: all
            round, the paper's sensor; below 360 needs ``robot_heading``).
        occlusion: what blocks the line of sight (the scenario's map), or None.
        robot_heading: index of the heading in the robot's state, or None.

    The fields declared with :func:`~infoacq.models.config_key` are the ``[sensor]`` keys of
    a scenario (their range, meaning and default, declared here once); ``clouds`` come from
    the scenario's ``[[clouds]]`` and ``target_position`` from its target's
    ``position_index``; ``robot_position`` is not a key.
    """

    r0: float = config_key(
        0.1,
        kind="float",
        low=0.0,
        low_open=True,
        hint="the noise variance at zero distance",
        doc="noise variance at zero distance",
    )
    r_slope: float = config_key(
        0.05,
        kind="float",
        low=0.0,
        hint="the variance growth per metre",
        doc="growth of the variance per metre",
    )
    cloud_factor: float = config_key(
        10.0,
        kind="float",
        low=1.0,
        hint="clouds can only add noise",
        doc="variance multiplier inside a cloud",
    )
    max_range: float = max_range_key()
    out_of_range_variance: float = miss_variance_key()
    clouds: Regions = field(default_factory=Regions, metadata={FROM_SCENARIO: "clouds"})
    observation: FloatArray = config_key(
        factory=lambda: np.eye(4),
        kind="matrix",
        length=4,
        min_len=1,
        doc="the observation matrix C (rows of 4 numbers)",
    )
    robot_position: tuple[int, int] = (0, 1)
    target_position: tuple[int, int] = target_position_field()
    field_of_view: float = field_of_view_key()
    occlusion: LineOfSight | None = occlusion_field()
    robot_heading: int | None = robot_heading_field()

    def __post_init__(self) -> None:
        fov, heading, occlusion = check_view(self.field_of_view, self.robot_heading, self.occlusion)
        object.__setattr__(self, "field_of_view", fov)
        object.__setattr__(self, "robot_heading", heading)
        check_declared(self, "sensor")  # r0, r_slope, cloud_factor, the range and the miss
        cf = self.cloud_factor
        if not isinstance(self.clouds, Regions):
            raise ModelError(
                "sensor.clouds must be a Regions object, e.g. Regions((Disc(...),));"
                f" got {type(self.clouds).__name__}"
            )
        big = self.out_of_range_variance
        # The largest in-range variance: at max_range, inside a cloud if there are clouds.
        worst = (self.r0 + self.r_slope * self.max_range) * (cf if len(self.clouds) else 1.0)
        if big < worst:
            raise ModelError(
                "sensor.out_of_range_variance must be at least the largest in-range variance"
                f" (at max_range{', inside a cloud' if len(self.clouds) else ''}: {worst:g});"
                f" got {big:g}"
            )
        C = as_matrix("sensor.observation", self.observation)
        if C.shape[0] == 0 or C.shape[1] == 0:
            raise ModelError(f"sensor.observation C must not be empty; got shape {C.shape}")
        C.setflags(write=False)
        object.__setattr__(self, "observation", C)
        object.__setattr__(
            self,
            "robot_position",
            check_indices("sensor.robot_position", self.robot_position, None),
        )
        object.__setattr__(
            self,
            "target_position",
            check_indices("sensor.target_position", self.target_position, C.shape[1]),
        )
        view = View(
            self.robot_position,
            self.target_position,
            self.max_range,
            field_of_view=fov,
            robot_heading=heading,
            occlusion=occlusion,
        )
        object.__setattr__(self, "_view", view)

    @property
    def view(self) -> View:
        """Where the sensor sees: its range disc, field of view and line of sight."""
        view: View = self.__dict__["_view"]
        return view

    def _labels(self) -> tuple[tuple[str, ...], tuple[str, ...]]:
        """Names and units of the measurement's components: a ``C`` with 4 columns has one
        per component of the paper's target ``[px, py, vx, vy]`` (m, m/s); another target's
        components are named generically (``y<column>``, no unit)."""
        cv = constant_velocity_labels(2)
        n = self.observation.shape[1]
        if n != len(cv["state_names"]):
            generic = tuple(f"y{j}" for j in range(n))
            return linear_measurement_labels(self.observation, generic, ("",) * n)
        return linear_measurement_labels(self.observation, cv["state_names"], cv["state_units"])

    @property
    def measurement_names(self) -> tuple[str, ...]:
        """A name per measurement component: the target component a row of ``C`` picks
        (``px, py, vx, vy`` for ``C = I``), else ``z<row>``."""
        return self._labels()[0]

    @property
    def measurement_units(self) -> tuple[str, ...]:
        """A unit per measurement component (m, m/s; ``""`` for a row mixing both)."""
        return self._labels()[1]

    @property
    def _restricted(self) -> bool:
        """Whether a field of view below 360 or an occlusion can hide an in-range target
        (otherwise the paper's arithmetic runs unchanged)."""
        return not self.view.all_round or self.view.occlusion is not None

    def _offset(self, x: Any, y: Any) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Robot positions, and the target-minus-robot offsets' two coordinates."""
        return self.view.offset(x, y)

    def _distance(self, x: Any, y: Any) -> tuple[FloatArray, FloatArray]:
        """Robot positions and robot-target distances (``√(Δ₁² + Δ₂²)``)."""
        pr, d1, d2 = self._offset(x, y)
        return pr, np.sqrt(d1 * d1 + d2 * d2)

    def variance(self, x: Any, y: Any) -> FloatArray:
        """The scalar variance ``r(x, y)`` over broadcast leading axes.

        Batches that broadcast to at most two leading axes (the planners' robot states,
        alone or against target paths) run a compiled loop with the same arithmetic, bit
        for bit (:func:`_range_variance_2d`); others, and a sensor whose field of view or
        occlusion can hide the target, the array expressions of :meth:`_variance_reference`.
        """
        if not self._restricted:
            fast = self._compiled_variance(x, y)
            if fast is not None:
                return fast
        return self._variance_reference(x, y)

    def _compiled_variance(self, x: Any, y: Any) -> FloatArray | None:
        """:meth:`variance` by the compiled loop (batches of at most two leading axes,
        broadcast inside the loop), or None for batches it does not take."""
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        shape = np.broadcast_shapes(x.shape[:-1], y.shape[:-1])
        if len(shape) > 2:
            return None
        x2, y2 = _two_axes(x), _two_axes(y)
        (i, j), (a, b) = self.robot_position, self.target_position
        if len(self.clouds):
            pr = x2[..., i : i + 2] if j == i + 1 else x2[..., [i, j]]
            inside = np.asarray(self.clouds.contains(pr), dtype=np.bool_)
        else:
            inside = _NOWHERE_INSIDE
        out = _range_variance_2d(
            x2[..., i],
            x2[..., j],
            y2[..., a],
            y2[..., b],
            inside,
            self.r0,
            self.r_slope,
            self.cloud_factor,
            self.max_range,
            self.out_of_range_variance,
            *((1,) * (2 - len(shape)) + shape),
        )
        return out.reshape(shape)

    def _variance_reference(self, x: Any, y: Any) -> FloatArray:
        """:meth:`variance` as array expressions (any batch, field of view, occlusion)."""
        pr, dist = self._distance(x, y)
        r = self.r0 + self.r_slope * dist
        if len(self.clouds):
            r = np.where(self.clouds.contains(pr), self.cloud_factor * r, r)
        r = np.where(dist > self.max_range, self.out_of_range_variance, r)
        if self._restricted:
            _, d1, d2 = self.view.offset(x, y)
            r = np.where(self.view.in_sight(x, y, d1, d2), r, self.out_of_range_variance)
        return r

    def information_ceiling(self, y: Any) -> FloatArray:
        """``Cᵀ C / r0``: every variance is ``r >= r0`` (``r_slope >= 0``,
        ``cloud_factor >= 1``, ``out_of_range_variance >=`` the largest in-range variance),
        so ``Cᵀ R⁻¹ C = Cᵀ C / r <= Cᵀ C / r0`` at every robot state
        (:class:`~infoacq.models.sensor_protocol.InformationCeiling`)."""
        C = np.asarray(self.observation, dtype=np.float64)
        H = (C.T @ C) / self.r0
        shape = np.asarray(y).shape[:-1]
        return np.broadcast_to(H, (*shape, *H.shape))

    @classmethod
    def noise_variances(cls, keys: Any) -> tuple[dict[str, np.float64], np.float64]:
        """The variances of the keys ``r0``, ``r_slope`` (``r0 + r_slope · max_range``, the
        largest in range), ``cloud_factor`` (that, in a cloud) and ``out_of_range_variance``
        (the miss), in float64 (an overflow is ``inf``, not an error)
        (:class:`~infoacq.models.sensor_protocol.NoiseVariances`)."""
        with np.errstate(over="ignore", invalid="ignore"):
            worst = np.float64(keys.r0) + np.float64(keys.r_slope) * np.float64(keys.max_range)
            miss = np.float64(keys.out_of_range_variance)
            variances = {
                "r0": np.float64(keys.r0),
                "r_slope": worst,
                "cloud_factor": worst * np.float64(keys.cloud_factor),
                "out_of_range_variance": miss,
            }
        return variances, miss

    @property
    def variance_floor(self) -> float:
        """``r0``: no variance is smaller (see :meth:`information_ceiling`, which is
        ``Cᵀ C / variance_floor``); lets the certificate keep its ceiling in the scalar form
        ``(C, r0 I)`` of :class:`~infoacq.models.sensor_protocol.ScalarNoise`."""
        return float(self.r0)

    @property
    def noise_shape(self) -> FloatArray:
        """``I``: ``R = r(x, y) I`` (:class:`~infoacq.models.sensor_protocol.ScalarNoise`)."""
        return np.eye(self.n_z)

    def noise_covariance(self, x: Any, y: Any) -> FloatArray:
        """``R = r(x, y) I``."""
        r = self.variance(x, y)
        return r[..., None, None] * self.noise_shape

    def detects(self, x: Any, y: Any) -> BoolArray:
        """Whether the target is within ``max_range`` of the robot (and inside the field of
        view and in line of sight, when those are set)."""
        if self._restricted:
            return self.view.detects(x, y)
        return np.asarray(self._distance(x, y)[1] <= self.max_range)

    def miss_covariance(self, x: Any) -> FloatArray:
        """``out_of_range_variance · I`` (a reading beyond range carries no information)."""
        shape = np.asarray(x).shape[:-1]
        return np.broadcast_to(
            self.out_of_range_variance * np.eye(self.n_z), (*shape, self.n_z, self.n_z)
        )

    def detected_state(self, x: Any, y: Any) -> FloatArray:
        """``y`` with its position pulled radially onto the range disc around the robot.

        Positions beyond ``max_range`` are projected onto the disc, shrunk by one part in
        10⁹ so that they count as detected; other states are returned unchanged. With a field
        of view or an occlusion, :meth:`~infoacq.models.sensor_view.View.detected_state`
        also turns the bearing into the field of view and pulls hidden positions into sight.
        """
        if self._restricted:
            return self.view.detected_state(x, y)
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        rp, tp = list(self.robot_position), list(self.target_position)
        pr = x[..., rp]
        offset = y[..., tp] - pr
        dist = np.hypot(offset[..., 0], offset[..., 1])
        if y.ndim == 1 and x.ndim == 1:  # one state: the closed loop's case
            if dist <= self.max_range:
                return y
            out = y.copy()
            out[tp] = pr + offset * (self.max_range * (1.0 - 1e-9) / dist)
            return out
        out = np.array(np.broadcast_to(y, (*batch_shape(x, y), y.shape[-1])))
        far = dist > self.max_range
        scale = np.where(far, self.max_range * (1.0 - 1e-9) / np.where(far, dist, 1.0), 1.0)
        moved = pr + offset * scale[..., None]
        out[..., tp] = np.where(far[..., None], moved, np.broadcast_to(y[..., tp], moved.shape))
        return out
