"""Sensor models: ``z = C(x) y + v``, ``v ~ N(0, R(x))`` (paper eq. ``sensor_mea``).

A sensor model gives the observation matrix ``C`` and noise covariance ``R`` for a batch of
robot states and target positions at once. ``R`` may depend on where the target is; planners
evaluate it at the predicted target mean, filters at their own estimate.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from .._validate import ArrayValueEquality, FloatArray, as_matrix, check_positive
from ..errors import ModelError
from .world import Regions


@runtime_checkable
class SensorModel(Protocol):
    """What filters and planners need of a sensor."""

    @property
    def n_z(self) -> int:
        """Measurement dimension."""
        ...

    @property
    def C(self) -> FloatArray:
        """``(n_z, n_y)`` observation matrix (state-independent in this protocol)."""
        ...

    def noise_covariance(self, x: Any, y: Any) -> FloatArray:
        """``R(x, y)``: robot states ``(..., n_x)``, target states ``(..., n_y)`` broadcast to
        ``(..., n_z, n_z)``."""
        ...


def _check_indices(name: str, value: Any, size: int | None) -> tuple[int, int]:
    """Two distinct non-negative integer indices (below ``size`` when it is known)."""
    try:
        items = tuple(value)
    except TypeError:
        items = ()
    ok = len(items) == 2 and all(
        isinstance(i, int | np.integer) and not isinstance(i, bool) and i >= 0 for i in items
    )
    if not ok or items[0] == items[1] or (size is not None and max(items) >= size):
        bound = f" below {size}" if size is not None else ""
        raise ModelError(
            f"{name} must be two distinct non-negative integer indices{bound} (the x and y"
            f" coordinates in the state); got {value!r}"
        )
    return int(items[0]), int(items[1])


@dataclass(frozen=True, eq=False)
class RangeSensor(ArrayValueEquality):
    """The paper's sensor (Section VI): ``C`` (default ``I₄``), ``R = r I``.

    ``r = (r0 + r_slope · ‖p_robot − p_target‖)``, multiplied by ``cloud_factor`` when the
    robot is inside any of ``clouds``, and replaced by ``out_of_range_variance`` ("effectively
    infinite") when the distance exceeds ``max_range``.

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
    """

    r0: float = 0.1
    r_slope: float = 0.05
    cloud_factor: float = 10.0
    max_range: float = 20.0
    out_of_range_variance: float = 1e6
    clouds: Regions = field(default_factory=Regions)
    observation: FloatArray = field(default_factory=lambda: np.eye(4))
    robot_position: tuple[int, int] = (0, 1)
    target_position: tuple[int, int] = (0, 1)

    def __post_init__(self) -> None:
        object.__setattr__(self, "r0", check_positive("sensor.r0", self.r0))
        object.__setattr__(
            self, "r_slope", check_positive("sensor.r_slope", self.r_slope, allow_zero=True)
        )
        cf = check_positive("sensor.cloud_factor", self.cloud_factor)
        if cf < 1:
            raise ModelError(f"sensor.cloud_factor must be >= 1 (clouds add noise); got {cf}")
        object.__setattr__(self, "cloud_factor", cf)
        object.__setattr__(self, "max_range", check_positive("sensor.max_range", self.max_range))
        if not isinstance(self.clouds, Regions):
            raise ModelError(
                "sensor.clouds must be a Regions object, e.g. Regions((Disc(...),));"
                f" got {type(self.clouds).__name__}"
            )
        big = check_positive("sensor.out_of_range_variance", self.out_of_range_variance)
        # The largest in-range variance: at max_range, inside a cloud if there are clouds.
        worst = (self.r0 + self.r_slope * self.max_range) * (cf if len(self.clouds) else 1.0)
        if big < worst:
            raise ModelError(
                "sensor.out_of_range_variance must be at least the largest in-range variance"
                f" (at max_range{', inside a cloud' if len(self.clouds) else ''}: {worst:g});"
                f" got {big:g}"
            )
        object.__setattr__(self, "out_of_range_variance", big)
        C = as_matrix("sensor.observation", self.observation)
        if C.shape[0] == 0 or C.shape[1] == 0:
            raise ModelError(f"sensor.observation C must not be empty; got shape {C.shape}")
        C.setflags(write=False)
        object.__setattr__(self, "observation", C)
        object.__setattr__(
            self,
            "robot_position",
            _check_indices("sensor.robot_position", self.robot_position, None),
        )
        object.__setattr__(
            self,
            "target_position",
            _check_indices("sensor.target_position", self.target_position, C.shape[1]),
        )

    @property
    def n_z(self) -> int:
        return int(self.observation.shape[0])

    @property
    def C(self) -> FloatArray:
        return self.observation

    def variance(self, x: Any, y: Any) -> FloatArray:
        """The scalar variance ``r(x, y)`` over broadcast leading axes."""
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        pr = x[..., list(self.robot_position)]
        pt = y[..., list(self.target_position)]
        dist = np.sqrt(np.sum((pr - pt) ** 2, axis=-1))
        r = self.r0 + self.r_slope * dist
        if len(self.clouds):
            r = np.where(self.clouds.contains(pr), self.cloud_factor * r, r)
        return np.where(dist > self.max_range, self.out_of_range_variance, r)

    def noise_covariance(self, x: Any, y: Any) -> FloatArray:
        r = self.variance(x, y)
        return r[..., None, None] * np.eye(self.n_z)

    def in_range(self, x: Any, y: Any) -> Any:
        """Whether the target is within ``max_range`` of the robot."""
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        d = x[..., list(self.robot_position)] - y[..., list(self.target_position)]
        return np.sqrt(np.sum(d**2, axis=-1)) <= self.max_range
