"""Unknown-input filtering (Gillijns & De Moor 2007) and a Kalman baseline."""

from .filters import FilterBase, FilterRun, KalmanFilter, SequentialFilter, UnknownInputFilter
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
    "CovarianceMap",
    "FilterBase",
    "FilterRun",
    "FilterSpec",
    "FilterStep",
    "KalmanFilter",
    "KalmanMap",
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
