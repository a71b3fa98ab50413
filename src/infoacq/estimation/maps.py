"""Covariance maps bound to a target model, as used by planners.

A covariance map takes ``(Σ_{k-1}, C_k, R_k, k-1)`` to ``(Σ_k, Σᵈ_{k-1})``; planners treat it
as a black box, so the same planner runs with the unknown-input filter (the paper) or with
the Kalman baseline that ignores ``d``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from .._validate import FloatArray
from ..models.target import LinearTarget
from .kalman import kalman_covariance
from .uif import Form, uif_covariance


class CovarianceMap(Protocol):
    """``(Σ, C, R, k) -> (ρ(Σ), ρᵈ(Σ))`` batched over leading axes."""

    @property
    def estimates_input(self) -> bool:
        """Whether ``ρᵈ`` is meaningful (False for filters that ignore ``d``)."""
        ...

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

    @property
    def estimates_input(self) -> bool:
        return True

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

    @property
    def estimates_input(self) -> bool:
        return False

    @property
    def n_d(self) -> int:
        return self.target.n_d

    def __call__(self, Sigma: Any, C: Any, R: Any, k: int = 0) -> tuple[FloatArray, FloatArray]:
        A, _, Q = self.target.matrices(k)
        Sigma_next = kalman_covariance(Sigma, A, C, Q, R)
        n_d = self.target.n_d
        return Sigma_next, np.full((*Sigma_next.shape[:-2], n_d, n_d), np.nan)
