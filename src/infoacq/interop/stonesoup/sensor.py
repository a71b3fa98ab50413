"""Stone Soup's nonlinear measurement models, rotating radars and sensors ↔ infoacq's.

Stone Soup's ``CartesianToBearingRange`` / ``Cartesian2DToBearing`` ↔ infoacq's
:class:`~infoacq.models.RangeBearingSensor` / :class:`~infoacq.models.BearingSensor` and the
robot pose they measure from; a rotating radar's infoacq sensor (:func:`from_radar`); the
linearised reading infoacq's filter processes (:func:`linearized_reading`); and
:class:`InfoacqSensor`, a Stone Soup sensor that measures with an infoacq sensor model (e.g.
:class:`~infoacq.models.RangeSensor`'s distance-dependent noise).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any, cast

import numpy as np
from stonesoup.base import Property
from stonesoup.models.measurement.nonlinear import (
    Cartesian2DToBearing,
    CartesianToBearingRange,
)
from stonesoup.sensor.radar.radar import RadarRotatingBearing, RadarRotatingBearingRange
from stonesoup.sensor.sensor import Sensor
from stonesoup.types.array import CovarianceMatrix, StateVector
from stonesoup.types.detection import TrueDetection

from ..._validate import FloatArray, as_float_array, implements
from ...errors import ModelError
from ...models.angles import wrap_angle
from ...models.bearing_sensor import BearingSensor
from ...models.planar_sensor import PlanarSensor
from ...models.range_bearing_sensor import RangeBearingSensor
from ...models.range_sensor import RangeSensor
from ...models.sensor_protocol import RobotHeading
from ...models.target import LinearTarget
from ._memo import remember
from .convert import _PI, _SS_INDEX, from_measurement_model, to_measurement_model

__all__ = [
    "NONLINEAR_MODELS",
    "ROTATING_RADARS",
    "UNLIMITED_RANGE",
    "InfoacqSensor",
    "default_sensor_model",
    "from_nonlinear_model",
    "from_radar",
    "linearized_reading",
    "to_nonlinear_model",
]

#: Stone Soup's planar nonlinear measurement models, the components each measures in its
#: order (bearing first; infoacq stacks range first, ``models/planar_sensor.py``), and the
#: infoacq sensor type measuring the same components.
NONLINEAR_MODELS: dict[type, tuple[tuple[str, ...], type[PlanarSensor]]] = {
    CartesianToBearingRange: (("bearing", "range"), RangeBearingSensor),
    Cartesian2DToBearing: (("bearing",), BearingSensor),
}

#: The range limits of a sensor converted from a Stone Soup model (which has none): it
#: detects from ``min_range`` (a bearing's Jacobian is evaluated no nearer) to ``max_range``.
#: Override them with the converter's keyword arguments.
UNLIMITED_RANGE: Mapping[str, float] = {"min_range": 1e-6, "max_range": 1e6}


def _nonlinear_kind(model: Any) -> tuple[tuple[str, ...], type[PlanarSensor]] | None:
    """The Stone Soup components and infoacq sensor type of ``model``, or None."""
    for model_type, kind in NONLINEAR_MODELS.items():
        if isinstance(model, model_type):
            return kind
    return None


def _component_order(source: tuple[str, ...], target: tuple[str, ...]) -> list[int]:
    """Indices into a vector of ``source`` components that give the ``target`` order."""
    return [source.index(c) for c in target]


def from_nonlinear_model(model: Any, **fields: Any) -> tuple[PlanarSensor, FloatArray]:
    """infoacq's planar sensor and robot pose for Stone Soup's ``CartesianToBearingRange``
    or ``Cartesian2DToBearing``.

    The sensor (:class:`~infoacq.models.RangeBearingSensor` or
    :class:`~infoacq.models.BearingSensor`) measures the same ``h`` with the components in
    infoacq's order (range, then bearing): its ``target_position`` is the model's
    ``mapping`` in infoacq's state order, its noise the model's (constant: ``σ0`` from the
    diagonal of ``noise_covar``, ``σ1 = 0``; bearing in degrees), its range limits
    :data:`UNLIMITED_RANGE` unless ``fields`` say otherwise. The robot state is the model's
    ``translation_offset`` ``[px, py]``, with the rotation about the vertical axis appended
    as the heading (``robot_heading = 2``, wrapped to ``(−π, π]``,
    :mod:`infoacq.models.angles`) when it is not zero or when ``fields`` give a
    ``field_of_view`` below 360 (which turns with the heading): Stone Soup's bearing
    ``atan2(Δ₂, Δ₁) − θ`` is infoacq's relative to the heading.

    Args:
        model: the Stone Soup measurement model of a state ``[x, vx, y, vy]``.
        **fields: further fields of the sensor (e.g. ``max_range``, ``field_of_view``).

    Returns:
        ``(sensor, robot_state)``.

    Raises:
        ModelError: for another model, a 3-D rotation, a ``noise_covar`` with correlated
            components, or a state that is not four-dimensional.
    """
    kind = _nonlinear_kind(model)
    if kind is None:
        known = ", ".join(t.__name__ for t in NONLINEAR_MODELS)
        raise ModelError(
            f"{type(model).__name__} has no infoacq sensor; the nonlinear models that map are"
            f" {known} (linear models: from_measurement_model)"
        )
    components, sensor_type = kind
    mapping = tuple(int(i) for i in model.mapping)
    if model.ndim_state != 4 or len(mapping) != 2 or not set(mapping) <= {0, 1, 2, 3}:
        raise ModelError(
            f"{type(model).__name__} must measure a state [x, vx, y, vy] (ndim_state=4,"
            f" mapping of two position indices, e.g. (0, 2)); got ndim_state={model.ndim_state},"
            f" mapping={mapping}"
        )
    rotation = np.asarray(model.rotation_offset, dtype=np.float64).ravel()
    if rotation.shape != (3,) or rotation[0] != 0.0 or rotation[1] != 0.0:
        raise ModelError(
            f"{type(model).__name__}.rotation_offset must be a rotation about the vertical axis"
            f" only ([0, 0, θ]) for a planar sensor; got {rotation.tolist()}"
        )
    R = np.asarray(model.covar(), dtype=np.float64)
    if R.shape != (len(components),) * 2 or np.count_nonzero(R - np.diag(np.diag(R))):
        raise ModelError(
            f"{type(model).__name__}.noise_covar must be diagonal ({len(components)} x"
            " independent components) to be an infoacq planar sensor's noise; got"
            f" {R.tolist()}"
        )
    sigma = dict(zip(components, np.sqrt(np.diag(R)), strict=True))
    noise: dict[str, Any] = {
        "bearing_sigma0": math.degrees(sigma["bearing"]),
        "bearing_sigma1": 0.0,
    }
    if "range" in sigma:
        noise |= {"range_sigma0": float(sigma["range"]), "range_sigma1": 0.0}
    offset = np.asarray(model.translation_offset, dtype=np.float64).ravel()[:2]
    heading = float(rotation[2])
    derived: dict[str, Any] = {
        **noise,
        "target_position": (_SS_INDEX.index(mapping[0]), _SS_INDEX.index(mapping[1])),
        "robot_heading": 2 if heading != 0.0 else None,
    }
    if clash := sorted(set(fields) & set(derived)):
        raise ModelError(
            f"{', '.join(clash)} come(s) from the Stone Soup model; pass only other sensor"
            " fields (e.g. max_range, min_range, field_of_view)"
        )
    if derived["robot_heading"] is None and fields.get("field_of_view", 360.0) < 360.0:
        derived["robot_heading"] = 2  # a field of view turns with the heading, even at 0
    given: dict[str, Any] = {**UNLIMITED_RANGE, **fields}
    sensor = sensor_type(**given, **derived)
    robot_state = (
        offset.copy()
        if derived["robot_heading"] is None
        else np.append(offset, wrap_angle(heading))  # infoacq's heading, in (−π, π]
    )
    return sensor, robot_state


#: Stone Soup's rotating radars whose dwell centre a sensor manager points.
ROTATING_RADARS: tuple[type, ...] = (RadarRotatingBearingRange, RadarRotatingBearing)


def from_radar(radar: Any) -> tuple[PlanarSensor, FloatArray]:
    """infoacq's sensor and robot state ``[px, py, θ]`` for Stone Soup's rotating radar.

    ``RadarRotatingBearingRange`` gives a :class:`~infoacq.models.RangeBearingSensor`,
    ``RadarRotatingBearing`` a :class:`~infoacq.models.BearingSensor`: the sensor of the
    radar's measurement model (:func:`from_nonlinear_model`: its noise, the target's
    position), with the radar's ``fov_angle`` as its ``field_of_view`` (degrees) centred on
    the heading ``θ = yaw + dwell centre`` (``robot_heading = 2``) and the radar's
    ``max_range`` (:data:`UNLIMITED_RANGE`'s when infinite).

    Raises:
        ModelError: for another sensor, or what :func:`from_nonlinear_model` refuses.
    """
    if not isinstance(radar, ROTATING_RADARS):
        names = ", ".join(t.__name__ for t in ROTATING_RADARS)
        raise ModelError(f"from_radar takes Stone Soup's {names}; got {type(radar).__name__}")
    radar = cast(Any, radar)
    max_range = float(radar.max_range)
    fields: dict[str, Any] = {"field_of_view": min(math.degrees(float(radar.fov_angle)), 360.0)}
    if math.isfinite(max_range):
        fields["max_range"] = max_range
    sensor, state = from_nonlinear_model(radar.measurement_model, **fields)
    if sensor.robot_heading is None:  # an all-round radar pointing along x
        sensor = dataclasses.replace(sensor, robot_heading=2)
        state = np.append(state, 0.0)
    return sensor, state


def to_nonlinear_model(sensor: Any, robot_state: Any, target_state: Any = None) -> Any:
    """Stone Soup's model of a measurement by infoacq's planar sensor from ``robot_state``.

    ``CartesianToBearingRange`` for a :class:`~infoacq.models.RangeBearingSensor`,
    ``Cartesian2DToBearing`` for a :class:`~infoacq.models.BearingSensor` (Stone Soup has no
    planar range-only model): ``translation_offset`` the robot's position,
    ``rotation_offset = [0, 0, θ]`` with ``θ`` the robot's heading (0 without one),
    ``mapping`` the target's position in Stone Soup's state order, and ``noise_covar`` the
    sensor's ``R`` reordered (bearing first) at ``target_state`` (infoacq order, e.g. the
    true or the predicted target; the miss variance where it is not detected), or at zero
    distance (``σ0²``, the sensor's best case) without one. The Stone Soup model has no
    range limit, field of view or occlusion; they enter only through ``R`` at
    ``target_state``.

    Raises:
        ModelError: for a sensor without a Stone Soup model, or states of the wrong size.
    """
    kinds = {sensor_type: comps for comps, sensor_type in NONLINEAR_MODELS.values()}
    model_types = {sensor_type: t for t, (_, sensor_type) in NONLINEAR_MODELS.items()}
    if type(sensor) not in kinds:
        raise ModelError(
            f"{type(sensor).__name__} has no Stone Soup measurement model; RangeBearingSensor"
            " (CartesianToBearingRange) and BearingSensor (Cartesian2DToBearing) have (Stone"
            " Soup has no planar range-only model)"
        )
    components = kinds[type(sensor)]
    x = as_float_array("robot_state", robot_state, ndim=1)
    heading_at = -1 if sensor.robot_heading is None else sensor.robot_heading
    needed = max(*sensor.robot_position, heading_at)
    if x.shape[0] <= needed:
        raise ModelError(
            f"robot_state must have the robot's position at {sensor.robot_position} (and its"
            f" heading at {sensor.robot_heading}); got {x.shape[0]} entries"
        )
    if target_state is None:
        R = np.diag(sensor._sigmas(np.zeros(())) ** 2)  # σ(0)²
    else:
        y = as_float_array("target_state", target_state, ndim=1)
        if y.shape[0] <= max(sensor.target_position):
            raise ModelError(
                f"target_state must have the target's position at {sensor.target_position};"
                f" got {y.shape[0]} entries"
            )
        R = sensor.noise_covariance(x, y)
    order = _component_order(sensor.components, components)
    heading = 0.0 if sensor.robot_heading is None else float(x[sensor.robot_heading])
    return model_types[type(sensor)](
        ndim_state=4,
        mapping=tuple(_SS_INDEX[a] for a in sensor.target_position),
        noise_covar=CovarianceMatrix(R[np.ix_(order, order)]),
        translation_offset=StateVector(x[list(sensor.robot_position)]),
        rotation_offset=StateVector([0.0, 0.0, heading]),
    )


def linearized_reading(
    model: Any, target: LinearTarget, y_hat: FloatArray, z: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, PlanarSensor | None]:
    """``(z, C, R, sensor)`` infoacq's filter processes for the detection ``z`` of ``model``
    after the estimate ``ŷ_k`` (infoacq order).

    A linear model gives ``(z, C, R)`` of :func:`from_measurement_model`. A nonlinear one is
    linearised as infoacq's closed loop does (:mod:`infoacq.sim.episode`): at the input-free
    prediction ``ŷ⁻ = A ŷ_k``, ``C = ∂h/∂y(ŷ⁻)`` and ``z̃ = wrap(z − h(ŷ⁻)) + C ŷ⁻``
    (:meth:`~infoacq.models.planar_sensor.PlanarSensor.linearized_measurement`, the
    bearing's innovation wrapped), ``z`` and ``R`` (the model's ``noise_covar``) in infoacq's
    component order; ``sensor`` is then the converted sensor (else None).
    """
    kind = _nonlinear_kind(model)
    if kind is None:
        C, R = from_measurement_model(model)
        return z, C, R, None
    sensor, x = from_nonlinear_model(model)
    order = _component_order(kind[0], sensor.components)
    y_pred = np.asarray(target.matrices(0)[0], dtype=np.float64) @ y_hat
    R = np.asarray(model.covar(), dtype=np.float64)[np.ix_(order, order)]
    C = sensor.observation_matrix(x, y_pred)
    return sensor.linearized_measurement(x, y_pred, z[order]), C, R, sensor


class InfoacqSensor(Sensor):
    """A Stone Soup sensor measuring with an infoacq sensor model.

    Each detection carries the Stone Soup model of the infoacq model's measurement from the
    sensor's pose of the true target ``y``: for a sensor of constant ``C`` a
    ``LinearGaussian`` with the noise ``R(x, y)`` (e.g. :class:`~infoacq.models.RangeSensor`:
    ``(r0 + r_slope·distance) I``, ``cloud_factor`` times that in fog,
    ``out_of_range_variance`` beyond ``max_range``); for a
    :class:`~infoacq.models.RangeBearingSensor` or :class:`~infoacq.models.BearingSensor`
    the ``CartesianToBearingRange`` or ``Cartesian2DToBearing`` of :func:`to_nonlinear_model`.
    Mount it on a platform; its position is the platform's, and a model with a
    ``robot_heading`` measures bearings relative to the yaw of the sensor's orientation.
    """

    model: Any = Property(
        default=None, doc="the infoacq sensor model (default: RangeSensor observing position)"
    )
    seed: int = Property(default=None, doc="seed of the measurement noise (None: NumPy's global)")

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        if self.model is None:
            self.model = default_sensor_model()
        self.random_state = None if self.seed is None else np.random.RandomState(self.seed)

    def robot_state(self) -> FloatArray:
        """The robot state the infoacq model measures from: the sensor's position at the
        model's ``robot_position`` and, for a model with a ``robot_heading``, the yaw of the
        sensor's orientation there (wrapped to ``(−π, π]``)."""
        i, j = self.model.robot_position
        heading = self.model.robot_heading if implements(self.model, RobotHeading) else None
        x = np.zeros(max(i, j, -1 if heading is None else heading) + 1)
        x[i], x[j] = np.asarray(self.position, dtype=np.float64).ravel()[:2]
        if heading is not None:
            yaw = float(np.asarray(self.orientation, dtype=np.float64).ravel()[2])
            x[heading] = float(wrap_angle(yaw))
        return x

    @property
    def measurement_model(self) -> Any:
        """The model at zero distance (its best case): a ``LinearGaussian`` of ``(C, R)``,
        or a nonlinear sensor's model from the sensor's pose (:func:`to_nonlinear_model`)."""
        if isinstance(self.model, PlanarSensor):
            return to_nonlinear_model(self.model, self.robot_state())
        x = np.zeros(2)
        return to_measurement_model(
            self.model.observation_matrix(x, np.zeros(4)),
            self.model.noise_covariance(x, np.zeros(4)),
        )

    def measurement_model_at(self, target_state: Any) -> Any:
        """The Stone Soup model for a target at ``target_state`` (``[x, vx, y, vy]``)."""
        x = self.robot_state()
        y = _PI @ np.asarray(target_state, dtype=np.float64).ravel()
        if isinstance(self.model, PlanarSensor):
            return to_nonlinear_model(self.model, x, y)
        return to_measurement_model(
            self.model.observation_matrix(x, y), self.model.noise_covariance(x, y)
        )

    def measure(self, ground_truths: Any, noise: Any = True, **kwargs: Any) -> set[Any]:
        """One ``TrueDetection`` per ground truth, with its own measurement model."""
        detections = set()
        for truth in ground_truths:
            mm = self.measurement_model_at(truth.state_vector)
            kwargs.setdefault("random_state", self.random_state)
            z = mm.function(truth, noise=noise, **kwargs)
            detections.add(
                TrueDetection(
                    z, measurement_model=mm, timestamp=truth.timestamp, groundtruth_path=truth
                )
            )
        return detections


def default_sensor_model() -> RangeSensor:
    """infoacq's :class:`~infoacq.models.RangeSensor` observing the target's position
    (``C = [I 0]``, ``rank(C G) = 2``: the unknown-input filter can run on it)."""
    return RangeSensor(observation=np.eye(2, 4))


#: infoacq's sensors of recent rotating radars, by what :func:`from_radar` reads (the same
#: object for the same radar, so that a manager's next decision re-poses its problem).
#: A radar's description: its type, noise, field of view, range, mapping, state size and
#: orientation.
_RadarKey = tuple[type, bytes, float, float, tuple[int, ...], int, tuple[float, ...]]
_RADAR_SENSORS: dict[_RadarKey, PlanarSensor] = {}
_RADAR_SENSORS_SIZE = 16


def _radar_sensor(radar: Any) -> PlanarSensor:
    """:func:`from_radar`'s sensor of ``radar``, one object per radar description."""
    key: _RadarKey = (
        type(radar),
        np.asarray(radar.noise_covar, dtype=np.float64).tobytes(),
        float(radar.fov_angle),
        float(radar.max_range),
        tuple(int(i) for i in radar.position_mapping),
        int(radar.ndim_state),
        tuple(float(a) for a in np.asarray(radar.orientation, dtype=np.float64).ravel()[:2]),
    )
    return remember(_RADAR_SENSORS, _RADAR_SENSORS_SIZE, key, lambda: from_radar(radar)[0])
