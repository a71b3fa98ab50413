"""Unknown-input filtering (Gillijns & De Moor 2007), a Kalman baseline and an IMM filter."""

from .filters import (
    Belief,
    FilterBase,
    FilterRun,
    GaussianBelief,
    KalmanFilter,
    SequentialFilter,
    UnknownInputFilter,
)
from .imm import ImmFilter, ImmMap, MixtureBelief
from .kalman import kalman_covariance, kalman_step
from .maps import CovarianceMap, KalmanMap, UnknownInputMap
from .registry import FILTERS, FilterSpec, filter_names, filter_spec, register_filter
from .uif import (
    FilterStep,
    predicted_covariance,
    uif_covariance,
    uif_covariance_covariance_form,
    uif_covariance_information_form,
    uif_gains,
    uif_step,
)

__all__ = [
    "FILTERS",
    "Belief",
    "CovarianceMap",
    "FilterBase",
    "FilterRun",
    "FilterSpec",
    "FilterStep",
    "GaussianBelief",
    "ImmFilter",
    "ImmMap",
    "KalmanFilter",
    "KalmanMap",
    "MixtureBelief",
    "SequentialFilter",
    "UnknownInputFilter",
    "UnknownInputMap",
    "filter_names",
    "filter_spec",
    "kalman_covariance",
    "kalman_step",
    "predicted_covariance",
    "register_filter",
    "uif_covariance",
    "uif_covariance_covariance_form",
    "uif_covariance_information_form",
    "uif_gains",
    "uif_step",
]
