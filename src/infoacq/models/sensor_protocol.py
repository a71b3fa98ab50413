"""The sensor protocol: ``z = h(x, y) + v``, ``v ~ N(0, R(x, y))`` (paper eq. ``sensor_mea``).

A sensor model (:class:`SensorModel`) gives, batched over leading axes (robot states
``(..., n_x)`` and target states ``(..., n_y)`` broadcast against each other):

* the noise-free measurement ``h(x, y)`` and its Jacobian ``C(x, ŷ) = ∂h/∂y`` (the
  observation matrix; constant for the paper's linear sensor ``h = C y``),
* the noise covariance ``R(x, ŷ)``,
* whether the target is detected, what a filter uses on a reported miss, and where a filter
  evaluates ``R`` after a detection.

Planners evaluate ``C`` and ``R`` at the predicted target mean; filters at their own
prediction. The closed loop (:mod:`infoacq.sim.episode`) uses only these methods, so a new
sensor is one class implementing them (``docs/guide/extending.md``). Here also: the optional
capabilities the certificate, the scenario checks and the result files read
(:class:`InformationCeiling`, :class:`ScalarNoise`, :class:`VarianceFloor`,
:class:`NoiseVariances`, :class:`RobotHeading`, :class:`MeasurementLabels`), checked with
:func:`~infoacq._validate.implements`, and the helpers every sensor type shares (the
``max_range`` and ``out_of_range_variance`` keys, position indices, measurement labels).
What a sensor can see is
:mod:`infoacq.models.sensor_view`; :class:`~infoacq.models.linear_sensor.LinearSensor` gives
the methods of a linear, always-detecting sensor to build on.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from .._validate import FloatArray
from ..errors import ModelError
from ._config import config_key

__all__ = [
    "BoolArray",
    "InformationCeiling",
    "MeasurementLabels",
    "NoiseVariances",
    "RobotHeading",
    "ScalarNoise",
    "SensorModel",
    "VarianceFloor",
    "batch_shape",
    "check_indices",
    "common_observation_matrix",
    "linear_measurement_labels",
    "max_range_key",
    "miss_variance_key",
]

#: Boolean arrays (detections, lines of sight).
BoolArray = NDArray[np.bool_]


def max_range_key() -> Any:
    """The ``max_range`` field of a sensor (declared once for every sensor type)."""
    return config_key(
        20.0,
        kind="float",
        low=0.0,
        low_open=True,
        hint="the range limit in m",
        doc="range limit (m)",
    )


def miss_variance_key() -> Any:
    """The ``out_of_range_variance`` field: the "effectively infinite" variance of a reading
    that misses the target (declared once for every sensor type)."""
    return config_key(
        1e6,
        kind="float",
        low=0.0,
        low_open=True,
        doc="variance of a miss (beyond max_range, outside the field of view, hidden),"
        " at least the largest in-range variance",
    )


@runtime_checkable
class SensorModel(Protocol):
    """What filters, planners and the closed loop need of a sensor.

    Every method is batched: robot states ``x: (..., n_x)`` and target states
    ``y: (..., n_y)`` broadcast against each other to the leading axes ``(...)``. A result
    that does not depend on the states may be returned unbroadcast (e.g. a constant ``C`` as
    ``(n_z, n_y)``); callers broadcast it.

    Optional: :class:`MeasurementLabels` (a name and a unit per component of ``z``, which
    result files record; generic names and no units without it).
    """

    @property
    def n_z(self) -> int:
        """Measurement dimension."""
        ...

    def observation_matrix(self, x: Any, y: Any) -> FloatArray:
        """``C(x, ŷ)``: ``(..., n_z, n_y)``, the Jacobian ``∂h/∂y`` at ``ŷ`` (constant for a
        linear sensor)."""
        ...

    def noise_covariance(self, x: Any, y: Any) -> FloatArray:
        """``R(x, ŷ)``: ``(..., n_z, n_z)``, symmetric positive definite."""
        ...

    def measurement(self, x: Any, y: Any) -> FloatArray:
        """The noise-free measurement ``h(x, y)``: ``(..., n_z)``."""
        ...

    def linearized_measurement(self, x: Any, y_ref: Any, z: Any) -> FloatArray:
        """The measurement a linear filter processes with ``C(x, y_ref)`` in place of ``z``.

        ``z − h(x, y_ref) + C(x, y_ref) y_ref`` (first-order expansion of ``h`` at
        ``y_ref``); a linear sensor returns ``z`` itself.
        """
        ...

    def detects(self, x: Any, y: Any) -> BoolArray:
        """``(...)`` booleans: whether a target at ``y`` is detected from ``x``."""
        ...

    def miss_covariance(self, x: Any) -> FloatArray:
        """``(..., n_z, n_z)``: the ``R`` a filter uses when the sensor reports a miss (the
        "effectively infinite" noise of a measurement that carries no information)."""
        ...

    def detected_state(self, x: Any, y: Any) -> FloatArray:
        """``(..., n_y)``: the target state nearest to ``y`` that is detected from ``x``.

        ``y`` itself where ``detects(x, y)``. After a detection a filter evaluates ``R`` here
        rather than at its prediction ``y``: the detection says the target is detectable, so
        a prediction that would not be detected is moved to where it would be.
        """
        ...


@runtime_checkable
class MeasurementLabels(Protocol):
    """An optional sensor member: a name and a unit per component of ``z``, which result
    files record (the ``measurement`` coordinate; a team's sensor prefixes each robot's
    names with the robot's). A sensor without it gets generic names and no units."""

    @property
    def measurement_names(self) -> tuple[str, ...]:
        """``n_z`` names, one per measurement component."""
        ...

    @property
    def measurement_units(self) -> tuple[str, ...]:
        """``n_z`` units, one per measurement component (``""``: unknown; an empty tuple:
        none known)."""
        ...


@runtime_checkable
class InformationCeiling(Protocol):
    """An optional sensor method: a bound on the information one measurement can carry.

    The certificate (``infoacq.planning.certification``) uses it for the steps past its work
    budget, where the exact reachable robot states are not enumerated; a sensor without it
    is then not certified (the bound is NaN), never bounded wrongly.
    """

    def information_ceiling(self, y: Any) -> FloatArray:
        """``H̄(ŷ)``: ``(..., n_y, n_y)`` with ``C(x, ŷ)ᵀ R(x, ŷ)⁻¹ C(x, ŷ) ⪯ H̄(ŷ)`` for
        EVERY robot state ``x`` (not only the reachable ones)."""
        ...


@runtime_checkable
class ScalarNoise(Protocol):
    """An optional sensor method: noise that is a scalar multiple of one fixed matrix.

    ``noise_covariance(x, y) = variance(x, y)[..., None, None] * noise_shape`` exactly (the
    same floating-point products). The certificate uses it to bound the information over
    many robot and target states from the variances alone, without forming every ``R``.

    A sensor may also give :class:`VarianceFloor`; the certificate then keeps its
    :class:`InformationCeiling` in this scalar form past its work budget
    (:class:`~infoacq.models.range_sensor.RangeSensor` does).
    """

    @property
    def noise_shape(self) -> FloatArray:
        """``R₀``: ``(n_z, n_z)`` with ``R(x, y) = variance(x, y) R₀``."""
        ...

    def variance(self, x: Any, y: Any) -> FloatArray:
        """``r(x, y)`` over the broadcast leading axes of ``x (..., n_x)`` and ``y (..., n_y)``."""
        ...


@runtime_checkable
class VarianceFloor(Protocol):
    """An optional member of a :class:`ScalarNoise` sensor: a variance no ``r(x, y)`` is
    below, such that its :class:`InformationCeiling` is ``Cᵀ R₀⁻¹ C / variance_floor``."""

    @property
    def variance_floor(self) -> float | None:
        """The floor (None: none known; the certificate then uses the ceiling as a matrix)."""
        ...


@runtime_checkable
class RobotHeading(Protocol):
    """An optional sensor member: the index of the heading in the robot's state that its
    field of view turns with (None: it does not turn with the robot)."""

    @property
    def robot_heading(self) -> int | None:
        """The heading's index in the robot state, or None."""
        ...


@runtime_checkable
class NoiseVariances(Protocol):
    """An optional sensor class method: the measurement-noise variances its scenario keys
    give, which the scenario checks (``check_numbers``) keep within the filter's
    floating-point scale, each refused naming its key.

    A sensor class without it has its numbers checked by its own model only. It is a class
    method, so a scenario checks it on the class (``issubclass(cls, NoiseVariances)``)
    before building anything.
    """

    @classmethod
    def noise_variances(cls, keys: Any) -> tuple[dict[str, np.float64], np.float64]:
        """``(variances, miss)`` from ``keys`` (the sensor's scenario section, or any object
        with its keys as attributes): the largest variance each key can make, by key name
        (``{"r0": …, "out_of_range_variance": …}``), and the variance of a miss, which the
        scenario adds to the open-loop covariance bound."""
        ...


def common_observation_matrix(sensor: SensorModel, x: Any, y: Any) -> FloatArray:
    """The one ``(n_z, n_y)`` observation matrix ``C`` shared by the given states.

    For analyses that assume a state-independent ``C`` (the paper's bounds).

    Raises:
        ModelError: if ``C(x, y)`` differs between the given states.
    """
    C = np.asarray(sensor.observation_matrix(x, y), dtype=np.float64)
    if C.ndim == 2:
        return C
    flat = C.reshape(-1, *C.shape[-2:])
    if not np.all(flat == flat[:1]):
        raise ModelError(
            "this analysis assumes a state-independent observation matrix C, but the sensor's"
            " C(x, y) varies with the state; use a sensor with a constant C"
        )
    return np.array(flat[0])


def linear_measurement_labels(
    C: Any, state_names: tuple[str, ...], state_units: tuple[str, ...]
) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """A name and a unit per component of ``z = C y``, from the target state's.

    A row of ``C`` that picks one state component (a single 1) takes its name and unit; any
    other row ``i`` is named ``z<i>``, with the unit its nonzero columns share (``""``,
    unknown, when they differ).

    Args:
        C: ``(n_z, n_y)`` the observation matrix.
        state_names, state_units: ``n_y`` names and units of the target state.
    """
    names: list[str] = []
    units: list[str] = []
    for i, row in enumerate(np.asarray(C, dtype=np.float64)):
        cols = np.flatnonzero(row)
        if cols.size == 1 and row[cols[0]] == 1.0:
            names.append(state_names[cols[0]])
        else:
            names.append(f"z{i}")
        shared = {state_units[j] for j in cols}
        units.append(shared.pop() if len(shared) == 1 else "")
    return tuple(names), tuple(units)


def batch_shape(x: FloatArray, y: FloatArray) -> tuple[int, ...]:
    """The broadcast leading axes of robot states ``x (..., n_x)`` and target states
    ``y (..., n_y)``."""
    return tuple(np.broadcast_shapes(x.shape[:-1], y.shape[:-1]))


def check_indices(name: str, value: Any, size: int | None) -> tuple[int, int]:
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
