"""infoacq's filter step in a standard Stone Soup predict-update loop.

:class:`UnknownInputPredictor` and :class:`UnknownInputUpdater` run the unknown-input filter
(Gillijns & De Moor 2007, paper Section II-A) or any filter of
:data:`infoacq.estimation.FILTERS` with a Gaussian belief; the update is an
:class:`UnknownInputStateUpdate` carrying the input estimate.
"""

from __future__ import annotations

import datetime
from typing import Any

import numpy as np
from stonesoup.base import Property
from stonesoup.predictor.base import Predictor
from stonesoup.types.array import CovarianceMatrix, StateVector
from stonesoup.types.prediction import GaussianStatePrediction
from stonesoup.types.update import GaussianStateUpdate
from stonesoup.updater.kalman import ExtendedKalmanUpdater

from ...errors import ModelError
from ...estimation.base import GaussianBelief
from ...estimation.observability import check_sensor_sees_input
from ...estimation.registry import filter_spec
from ...models.target import constant_velocity_target
from .convert import _PI, _check_constant_velocity, from_gaussian_state, from_transition_model
from .sensor import linearized_reading

__all__ = ["UnknownInputPredictor", "UnknownInputStateUpdate", "UnknownInputUpdater"]


class UnknownInputPredictor(Predictor):
    """The prediction half of infoacq's filter step, for :class:`UnknownInputUpdater`.

    The unknown-input filter estimates ``d̂_{k-1}`` from ``z_k`` before it predicts the state
    (eqs. ``pre_without``–``unbias_x_est``), so the prediction cannot be completed without the
    measurement. This predictor returns the input-free prediction ``F x̂``, ``P = F Σ Fᵀ + Q``
    (a ``GaussianStatePrediction`` with its ``prior`` and ``transition_model`` set); the
    updater completes the step from ``prediction.prior`` and the detection. Its covariance
    ``P`` is the one the UIF's gains use.
    """

    transition_model: Any = Property(
        doc="CombinedLinearGaussianTransitionModel of two ConstantVelocity models"
    )

    def predict(self, prior: Any, timestamp: datetime.datetime | None = None, **kwargs: Any) -> Any:
        """The input-free prediction of ``prior`` to ``timestamp`` (see the class)."""
        _check_constant_velocity(self.transition_model)
        dt = timestamp - prior.timestamp
        F = np.asarray(self.transition_model.matrix(time_interval=dt), dtype=np.float64)
        Q = np.asarray(self.transition_model.covar(time_interval=dt), dtype=np.float64)
        x = np.asarray(prior.state_vector, dtype=np.float64)
        P = F @ np.asarray(prior.covar, dtype=np.float64) @ F.T + Q
        return GaussianStatePrediction(
            StateVector(F @ x),
            CovarianceMatrix(0.5 * (P + P.T)),
            timestamp=timestamp,
            transition_model=self.transition_model,
            prior=prior,
        )


class _CarriesInputEstimate:
    """Marker base: keeps :class:`UnknownInputStateUpdate` out of Stone Soup's
    ``from_state`` type mapping (a second base that is not a ``State``), so that Stone Soup
    still makes plain ``GaussianStateUpdate``s elsewhere."""


class UnknownInputStateUpdate(GaussianStateUpdate, _CarriesInputEstimate):
    """A ``GaussianStateUpdate`` that also carries the filter's unknown-input estimate."""

    metadata: dict = Property(
        default=None,
        doc="'input_estimate': (n_d,) d̂_{k-1}, the acceleration estimate [ax, ay];"
        " 'input_covariance': (n_d, n_d) its error covariance Σᵈ_{k-1} (NaN for the Kalman"
        " filter); 'filter': the infoacq filter's name",
    )


class UnknownInputUpdater(ExtendedKalmanUpdater):
    """infoacq's filter step as a Stone Soup updater (default: the unknown-input filter).

    Used with :class:`UnknownInputPredictor` in the usual loop::

        prediction = predictor.predict(track[-1], timestamp=detection.timestamp)
        post = updater.update(SingleHypothesis(prediction, detection))

    ``post`` equals infoacq's ``filter_spec(filter).make_filter(target).step(ŷ, Σ, z, C, R)``
    from the prediction's prior, with the target of the transition model over the interval
    (:func:`from_transition_model`) and ``(z, C, R)`` of the detection's (else the
    updater's) measurement model: a linear one (:func:`from_measurement_model`), or
    ``CartesianToBearingRange`` / ``Cartesian2DToBearing`` linearised at the input-free
    prediction as infoacq's closed loop does (:func:`linearized_reading`; the Jacobian is
    infoacq's sensor's, :func:`from_nonlinear_model`). It is an
    :class:`UnknownInputStateUpdate`, whose ``metadata`` holds the input estimate and its
    covariance. ``predict_measurement`` is Stone Soup's extended Kalman updater's (its own
    Jacobian for a nonlinear model). Any predictor whose
    predictions carry ``prior`` and ``transition_model`` works (Stone Soup's
    ``KalmanPredictor`` too): the step depends on the prior, not on the prediction's mean.
    """

    filter: str = Property(
        default="uif",
        doc="a name of infoacq.estimation.FILTERS with a Gaussian belief: 'uif' or 'kalman'",
    )

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        probe = filter_spec(self.filter).make_filter(constant_velocity_target())
        if not isinstance(probe.initial_belief(np.zeros(4), np.eye(4)), GaussianBelief):
            raise ModelError(
                f"filter {self.filter!r} carries more than a Gaussian between steps (e.g. mode"
                " probabilities), which a Stone Soup GaussianState cannot hold; use a Gaussian"
                " filter such as 'uif' or 'kalman'"
            )

    def update(self, hypothesis: Any, **kwargs: Any) -> Any:
        """The filter step from ``hypothesis.prediction.prior`` with the detection."""
        prediction = hypothesis.prediction
        prior = getattr(prediction, "prior", None)
        model = getattr(prediction, "transition_model", None)
        if prior is None or model is None:
            raise ModelError(
                "UnknownInputUpdater needs a prediction with its prior and transition model;"
                " predict with UnknownInputPredictor"
            )
        detection = hypothesis.measurement
        target = from_transition_model(model, prediction.timestamp - prior.timestamp)
        y, S = from_gaussian_state(prior)
        measurement_model = self._check_measurement_model(
            getattr(detection, "measurement_model", None)
        )
        z, C, R, sensor = linearized_reading(
            measurement_model,
            target,
            y,
            np.asarray(detection.state_vector, dtype=np.float64).ravel(),
        )
        spec = filter_spec(self.filter)
        if sensor is not None and spec.needs_observable_input:
            try:
                check_sensor_sees_input(sensor, target.G)
            except ModelError as exc:
                raise ModelError(
                    f"UnknownInputUpdater(filter={self.filter!r}) cannot use"
                    f" {type(measurement_model).__name__}: {exc}"
                ) from None
        res = spec.make_filter(target).step(y, S, z, C, R, 0)
        return UnknownInputStateUpdate(
            StateVector(_PI.T @ res.state),
            CovarianceMatrix(_PI.T @ res.covariance @ _PI),
            hypothesis=hypothesis,
            timestamp=prediction.timestamp,
            metadata={
                "input_estimate": np.asarray(res.input_estimate),
                "input_covariance": np.asarray(res.input_covariance),
                "filter": self.filter,
            },
        )
