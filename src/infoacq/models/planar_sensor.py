"""Nonlinear planar sensors: range and bearing of the target from the robot
(``docs/guide/sensors.md``).

A :class:`PlanarSensor` measures some of the components

* range ``ρ = ‖p_t − p_r‖ = d``,
* bearing ``β = wrap(atan2(Δ₂, Δ₁) − θ)`` (relative to the robot's heading ``θ`` when
  ``robot_heading`` is set, absolute otherwise; wrapped to ``(−π, π]`` by the library's one
  convention, :mod:`infoacq.models.angles`),

with ``Δ = p_t − p_r`` the target-minus-robot offset. Each component's noise standard
deviation grows with distance, ``σ = σ0 + σ1·d``; the components are independent, so
``R = diag(σ²)``. The Jacobian ``C(x, ŷ) = ∂h/∂y`` has the rows ``uᵀ`` (range) and ``nᵀ/d``
(bearing) in the target's position columns, with ``u = Δ/d`` and ``n = (−u₂, u₁)``.

The target is detected within ``min_range <= d <= max_range``, inside the field of view and in
line of sight (:class:`~infoacq.models.sensor_view.View`); elsewhere ``R`` is the miss variance
``out_of_range_variance · I``. Nearer than ``min_range`` the bearing's Jacobian is evaluated at
``d = min_range`` (same direction), so ``C`` stays bounded (``‖nᵀ/d‖ <= 1/min_range``); a
sensor measuring bearing needs ``min_range > 0``. At ``d = 0`` the direction is undefined and
the range row is zero.

The sensor types (registered in :mod:`infoacq.models.registry`) combine the components:
:class:`~infoacq.models.range_only_sensor.RangeOnlySensor`,
:class:`~infoacq.models.bearing_sensor.BearingSensor` and
:class:`~infoacq.models.range_bearing_sensor.RangeBearingSensor`. Their noise keys are
declared once, on :class:`RangeNoise` and :class:`BearingNoise` (bearing in degrees in the
configuration and the fields, radians in the model's arithmetic).
"""

# ruff: noqa: RUF009  (config_key() returns a dataclasses.field, like field() itself)
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from .._validate import ArrayValueEquality, FloatArray
from ..errors import ModelError
from ._config import check_declared, config_key
from .angles import wrap_angle
from .sensor_protocol import BoolArray, check_indices, max_range_key, miss_variance_key
from .sensor_view import (
    LineOfSight,
    View,
    check_view,
    field_of_view_key,
    occlusion_field,
    robot_heading_field,
    target_position_field,
)

__all__ = ["BearingNoise", "PlanarSensor", "RangeNoise", "ScalarReading"]

#: The measurement components a planar sensor can have, in the order they are stacked.
COMPONENTS = ("range", "bearing")

#: The unit of each component (the model's: bearings in radians).
COMPONENT_UNITS = {"range": "m", "bearing": "rad"}


@dataclass(frozen=True, eq=False)
class PlanarSensor(ArrayValueEquality):
    """The shared geometry of the range / bearing sensors (see the module docstring).

    A subclass sets :attr:`components` and inherits the noise fields of its components
    (:class:`RangeNoise`, :class:`BearingNoise`).

    Attributes:
        max_range: range limit (m).
        min_range: the target is not detected nearer than this (m); > 0 for bearing.
        out_of_range_variance: the variance of a miss, in the model's units (m², rad²).
        field_of_view: degrees in ``(0, 360]``, centred on the robot's heading.
        occlusion: what blocks the line of sight (the scenario's map), or None.
        robot_heading: index of the heading in the robot's state, or None.
        robot_position: indices of the robot's position in its state.
        target_position: indices of the target's position in its state.
    """

    #: The measured components, a subsequence of :data:`COMPONENTS`.
    components: ClassVar[tuple[str, ...]] = ()

    max_range: float = max_range_key()
    min_range: float = config_key(
        0.1,
        kind="float",
        low=0.0,
        hint="the least detected distance in m",
        doc="the target is not detected nearer than this (m); > 0 when bearing is measured",
    )
    out_of_range_variance: float = miss_variance_key()
    field_of_view: float = field_of_view_key()
    occlusion: LineOfSight | None = occlusion_field()
    robot_heading: int | None = robot_heading_field()
    robot_position: tuple[int, int] = (0, 1)
    target_position: tuple[int, int] = target_position_field()

    def __post_init__(self) -> None:
        fov, heading, occlusion = check_view(self.field_of_view, self.robot_heading, self.occlusion)
        object.__setattr__(self, "field_of_view", fov)
        object.__setattr__(self, "robot_heading", heading)
        check_declared(self, "sensor")  # every noise and range key, as declared
        far, near = self.max_range, self.min_range
        if "bearing" in self.components and near == 0.0:
            raise ModelError(
                "sensor.min_range must be > 0 for a sensor measuring bearing (its Jacobian"
                " grows as 1/distance); give e.g. min_range = 0.1"
            )
        if near >= far:
            raise ModelError(f"sensor.min_range must be below max_range = {far:g}; got {near:g}")
        for name in ("robot_position", "target_position"):
            object.__setattr__(
                self, name, check_indices(f"sensor.{name}", getattr(self, name), None)
            )
        big = self.out_of_range_variance
        with np.errstate(over="ignore"):  # an overflow: refused below, and by noise_variances
            worst = float(np.max(self._sigmas(np.array(far)) ** 2))
        if not math.isfinite(worst):
            names = " and ".join(f"{c}_sigma0/{c}_sigma1" for c in self.components)
            raise ModelError(
                f"sensor.{names}: the noise variance at max_range = {far:g} overflows; give"
                " noise standard deviations closer to 1 (change the units)"
            )
        if big < worst:
            raise ModelError(
                "sensor.out_of_range_variance must be at least the largest in-range variance"
                f" (at max_range: {worst:g}); got {big:g}"
            )
        view = View(
            self.robot_position,
            self.target_position,
            far,
            min_range=near,
            field_of_view=fov,
            robot_heading=heading,
            occlusion=occlusion,
        )
        object.__setattr__(self, "_view", view)

    @classmethod
    def noise_variances(cls, keys: Any) -> tuple[dict[str, np.float64], np.float64]:
        """The variances the noise keys of each measured component make (``σ = σ₀ + σ₁ d``
        squared, bearings in rad²): ``*_sigma0`` alone (``d = 0``: no variance is smaller),
        ``*_sigma1`` at ``max_range`` (the largest); and ``out_of_range_variance`` (the miss);
        in float64 (an overflow is ``inf``, an underflow ``0``, not an error)
        (:class:`~infoacq.models.sensor_protocol.NoiseVariances`)."""
        variances: dict[str, np.float64] = {}
        with np.errstate(over="ignore", under="ignore", invalid="ignore"):
            far = np.float64(keys.max_range)
            for c in cls.components:
                s0 = np.float64(getattr(keys, f"{c}_sigma0"))
                s1 = np.float64(getattr(keys, f"{c}_sigma1"))
                scale = np.float64(math.pi / 180.0 if c == "bearing" else 1.0)
                variances[f"{c}_sigma0"] = (s0 * scale) ** 2
                variances[f"{c}_sigma1"] = ((s0 + s1 * far) * scale) ** 2
            miss = np.float64(keys.out_of_range_variance)
        variances["out_of_range_variance"] = miss
        return variances, miss

    # ---- what subclasses give (through the noise mixins) -------------------------------

    def _sigmas(self, dist: FloatArray) -> FloatArray:
        """``(..., n_z)`` standard deviations at distances ``dist (...)``, model units."""
        return np.stack([self._sigma(c, dist) for c in self.components], axis=-1)

    def _sigma(self, component: str, dist: FloatArray) -> FloatArray:
        raise NotImplementedError(component)  # pragma: no cover

    # ---- the sensor model ----------------------------------------------------------------

    @property
    def view(self) -> View:
        """Where the sensor sees: its range annulus, field of view and line of sight."""
        view: View = self.__dict__["_view"]
        return view

    @property
    def n_z(self) -> int:
        """Measurement dimension (the number of components)."""
        return len(self.components)

    @property
    def measurement_names(self) -> tuple[str, ...]:
        """A name per measurement component (:attr:`components`)."""
        return self.components

    @property
    def measurement_units(self) -> tuple[str, ...]:
        """A unit per measurement component: range in m, bearing in rad."""
        return tuple(COMPONENT_UNITS[c] for c in self.components)

    def _geometry(
        self, x: Any, y: Any
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray | float]:
        """Offsets ``Δ₁, Δ₂``, distances and the robot's heading."""
        x = np.asarray(x, dtype=np.float64)
        _, d1, d2 = self.view.offset(x, y)
        return d1, d2, np.sqrt(d1 * d1 + d2 * d2), self.view.heading(x)

    def measurement(self, x: Any, y: Any) -> FloatArray:
        """``h(x, y)``: ``(..., n_z)``, range in m and bearing in radians in ``(-π, π]``."""
        d1, d2, dist, heading = self._geometry(x, y)
        parts = {
            "range": lambda: dist,
            "bearing": lambda: wrap_angle(np.arctan2(d2, d1) - heading),
        }
        return np.stack([parts[c]() for c in self.components], axis=-1)

    def observation_matrix(self, x: Any, y: Any) -> FloatArray:
        """``C(x, ŷ) = ∂h/∂y``: ``(..., n_z, n_y)``; rows ``uᵀ`` (range) and ``nᵀ/d``
        (bearing, ``d`` at least ``min_range``) in the target's position columns."""
        y = np.asarray(y, dtype=np.float64)
        d1, d2, dist, _ = self._geometry(x, y)
        safe = np.where(dist > 0.0, dist, 1.0)
        u1 = np.where(dist > 0.0, d1 / safe, 0.0)
        u2 = np.where(dist > 0.0, d2 / safe, 0.0)
        rows = []
        for c in self.components:
            if c == "range":
                rows.append((u1, u2))
            else:
                lever = np.maximum(dist, self.min_range)
                rows.append((-u2 / lever, u1 / lever))
        C = np.zeros((*dist.shape, self.n_z, y.shape[-1]))
        a, b = self.target_position
        for i, (row_a, row_b) in enumerate(rows):
            C[..., i, a] = row_a
            C[..., i, b] = row_b
        return C

    def _variances(self, x: Any, y: Any) -> FloatArray:
        """``(..., n_z)`` variances: ``σ(d)²`` where detected, the miss variance elsewhere."""
        dist = self._geometry(x, y)[2]
        sigma = self._sigmas(dist)
        seen = self.view.detects(x, y)
        return np.where(seen[..., None], sigma * sigma, self.out_of_range_variance)

    def noise_covariance(self, x: Any, y: Any) -> FloatArray:
        """``R(x, ŷ) = diag(σ(d)²)`` where ``ŷ`` is detected, the miss covariance elsewhere
        (the planners' model of a miss)."""
        v = self._variances(x, y)
        R = np.zeros((*v.shape, self.n_z))
        diagonal = np.arange(self.n_z)
        R[..., diagonal, diagonal] = v
        return R

    def linearized_measurement(self, x: Any, y_ref: Any, z: Any) -> FloatArray:
        """``wrap(z − h(x, y_ref)) + C(x, y_ref) y_ref`` (bearing differences wrapped, so a
        reading just across ±π is a small innovation)."""
        y_ref = np.asarray(y_ref, dtype=np.float64)
        innovation = np.asarray(z, dtype=np.float64) - self.measurement(x, y_ref)
        if "bearing" in self.components:
            i = self.components.index("bearing")
            innovation = np.array(innovation)
            innovation[..., i] = wrap_angle(innovation[..., i])
        C = self.observation_matrix(x, y_ref)
        return innovation + np.matmul(C, y_ref[..., None])[..., 0]

    def detects(self, x: Any, y: Any) -> BoolArray:
        """Within ``[min_range, max_range]``, inside the field of view, in line of sight."""
        return self.view.detects(x, y)

    def miss_covariance(self, x: Any) -> FloatArray:
        """``out_of_range_variance · I`` (a miss carries no information)."""
        shape = np.asarray(x).shape[:-1]
        return np.broadcast_to(
            self.out_of_range_variance * np.eye(self.n_z), (*shape, self.n_z, self.n_z)
        )

    def detected_state(self, x: Any, y: Any) -> FloatArray:
        """The nearest detected state (:meth:`~infoacq.models.sensor_view.View.detected_state`)."""
        y = np.asarray(y, dtype=np.float64)
        if np.asarray(x).ndim == 1 and y.ndim == 1 and bool(self.detects(x, y)):
            return y
        return self.view.detected_state(x, y)

    def information_ceiling(self, y: Any) -> FloatArray:
        """``H̄ = h̄ P`` with ``P`` the projector on the target's position and
        ``h̄ = max_c max_d J_c(d)``: every row's information ``J(d) = ‖row‖²/σ(d)²`` is
        largest at ``d = min_range`` (range ``1/σ_ρ²``, bearing ``1/(d² σ_β²)``, both
        decreasing in ``d``; a miss has a larger variance and the same bounded rows), and the
        range and bearing rows are orthogonal, so ``Cᵀ R⁻¹ C ⪯ H̄`` at every robot state."""
        y = np.asarray(y, dtype=np.float64)
        near = np.array(self.min_range)
        sigma = self._sigmas(near)
        lever = np.array([1.0 if c == "range" else float(near) for c in self.components])
        peak = float(np.max(1.0 / (lever * sigma) ** 2))
        H = np.zeros((y.shape[-1], y.shape[-1]))
        for a in self.target_position:
            H[a, a] = peak
        return np.broadcast_to(H, (*y.shape[:-1], *H.shape))


@dataclass(frozen=True, eq=False)
class RangeNoise(PlanarSensor):
    """The range component's noise: ``σ_ρ = range_sigma0 + range_sigma1 · d`` (m)."""

    range_sigma0: float = config_key(
        0.1,
        kind="float",
        low=0.0,
        low_open=True,
        hint="the range noise at zero distance in m",
        doc="range noise standard deviation at zero distance (m)",
    )
    range_sigma1: float = config_key(
        0.01,
        kind="float",
        low=0.0,
        hint="the range noise growth per metre",
        doc="growth of the range noise standard deviation per metre of distance",
    )

    def _sigma(self, component: str, dist: FloatArray) -> FloatArray:
        if component == "range":
            return np.asarray(self.range_sigma0 + self.range_sigma1 * dist)
        return super()._sigma(component, dist)


@dataclass(frozen=True, eq=False)
class BearingNoise(PlanarSensor):
    """The bearing component's noise: ``σ_β = bearing_sigma0 + bearing_sigma1 · d``, given
    in degrees (and degrees per metre), used in radians."""

    bearing_sigma0: float = config_key(
        1.0,
        kind="float",
        low=0.0,
        low_open=True,
        hint="the bearing noise at zero distance in degrees",
        doc="bearing noise standard deviation at zero distance (degrees)",
    )
    bearing_sigma1: float = config_key(
        0.1,
        kind="float",
        low=0.0,
        hint="the bearing noise growth in degrees per metre",
        doc="growth of the bearing noise standard deviation per metre (degrees)",
    )

    def _sigma(self, component: str, dist: FloatArray) -> FloatArray:
        if component == "bearing":
            scale = math.pi / 180.0
            return np.asarray((self.bearing_sigma0 + self.bearing_sigma1 * dist) * scale)
        return super()._sigma(component, dist)


class ScalarReading:
    """:class:`~infoacq.models.sensor_protocol.ScalarNoise` for a one-component planar sensor:
    ``R = r(x, y) · [[1]]`` with ``r`` the component's variance (or the miss variance)."""

    @property
    def noise_shape(self) -> FloatArray:
        """``[[1]]``."""
        return np.eye(1)

    def variance(self, x: Any, y: Any) -> FloatArray:
        """``r(x, y) = σ(d)²`` where detected, the miss variance elsewhere."""
        v: FloatArray = self._variances(x, y)[..., 0]  # type: ignore[attr-defined]
        return v
