"""Covariance maps bound to a target model, as used by planners.

A covariance map takes ``(Σ_{k-1}, C_k, R_k, k-1)`` to ``(Σ_k, Σᵈ_{k-1})``; planners treat it
as a black box, so the same planner runs with the unknown-input filter (the paper) or with
the Kalman baseline that ignores ``d``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar, Protocol

import numpy as np

from .._validate import FloatArray
from ..models.target import LinearTarget
from .kalman import kalman_covariance
from .uif import Form, uif_covariance


class CovarianceMap(Protocol):
    """``(Σ, C, R, k) -> (ρ(Σ), ρᵈ(Σ))`` batched over leading axes.

    Class attributes declare what planners and the certificate may assume:
    ``estimates_input`` (``ρᵈ`` is meaningful), ``certifiable`` (the map is monotone and
    concave in ``Σ`` and monotone in the sensor information, which the certificate's proof
    needs, ``docs/certificate.md``) and ``needs_observable_input`` (``rank(C G) = n_d`` is
    required at every step).
    """

    estimates_input: ClassVar[bool]
    certifiable: ClassVar[bool]
    needs_observable_input: ClassVar[bool]

    @property
    def n_d(self) -> int:
        """Dimension of the unknown input."""
        ...

    def __call__(self, Sigma: Any, C: Any, R: Any, k: int = 0) -> tuple[FloatArray, FloatArray]:
        ...


@dataclass(frozen=True)
class UnknownInputMap:
    """``ρ`` and ``ρᵈ`` of the unknown-input filter (eq. ``neat_update``) for ``target``."""

    target: LinearTarget
    form: Form = "information"

    #: ``ρᵈ`` is the input error covariance (eq. ``neat_update``).
    estimates_input: ClassVar[bool] = True
    #: Monotone and concave (Lemmas 1 and 3; tests/estimation): the certificate applies.
    certifiable: ClassVar[bool] = True
    #: No unknown-input filter exists unless ``rank(C G) = n_d``.
    needs_observable_input: ClassVar[bool] = True

    @property
    def n_d(self) -> int:
        return self.target.n_d

    def __call__(self, Sigma: Any, C: Any, R: Any, k: int = 0) -> tuple[FloatArray, FloatArray]:
        A, G, Q = self.target.matrices(k)
        return uif_covariance(Sigma, A, G, C, Q, R, form=self.form)


@dataclass(frozen=True)
class KalmanMap:
    """The Riccati map of the Kalman baseline; ``ρᵈ`` is NaN (the input is not estimated)."""

    target: LinearTarget

    #: The Kalman baseline ignores ``d``: ``ρᵈ`` is NaN.
    estimates_input: ClassVar[bool] = False
    #: The Riccati map is monotone and concave in ``Σ`` and in ``CᵀR⁻¹C``.
    certifiable: ClassVar[bool] = True
    #: The Kalman filter runs whatever ``C G`` is.
    needs_observable_input: ClassVar[bool] = False

    @property
    def n_d(self) -> int:
        return self.target.n_d

    def __call__(self, Sigma: Any, C: Any, R: Any, k: int = 0) -> tuple[FloatArray, FloatArray]:
        A, _, Q = self.target.matrices(k)
        Sigma_next = kalman_covariance(Sigma, A, C, Q, R)
        n_d = self.target.n_d
        return Sigma_next, np.full((*Sigma_next.shape[:-2], n_d, n_d), np.nan)
