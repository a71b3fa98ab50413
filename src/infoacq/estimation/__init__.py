"""Unknown-input filtering (Gillijns & De Moor 2007), a Kalman baseline and an IMM filter.

:mod:`~.base` holds what every filter shares (:class:`FilterStep`, :class:`Belief`,
:class:`CovarianceMap`, :class:`FilterBase`, :class:`FilterSpec`); each filter has one module
with its numerics, covariance map, filter class and registry entry (:mod:`~.uif`,
:mod:`~.kalman`, :mod:`~.imm`); :mod:`~.registry` lists them in :data:`FILTERS`.
"""

from .base import (
    Belief,
    CovarianceMap,
    FilterBase,
    FilterRun,
    FilterSpec,
    FilterStep,
    GaussianBelief,
    SequentialFilter,
)
from .imm import ImmFilter, ImmMap, MixtureBelief
from .kalman import KalmanFilter, KalmanMap, kalman_covariance, kalman_step
from .registry import FILTERS, filter_names, filter_spec, register_filter
from .uif import (
    UnknownInputFilter,
    UnknownInputMap,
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
