"""The batched matrix helpers every filter's numerics share (unchecked, float64)."""

from __future__ import annotations

from typing import Any, cast

import numpy as np

from .._validate import FloatArray


def _t(X: FloatArray) -> FloatArray:
    """The transposes of a batch of matrices (the array method: no dispatch per call)."""
    return np.asarray(X).swapaxes(-1, -2)


def _sym(X: np.ndarray[Any, np.dtype[np.floating[Any]]]) -> FloatArray:
    """The symmetric parts ``(X + Xᵀ) / 2`` of a batch of matrices."""
    return cast(FloatArray, 0.5 * (X + X.swapaxes(-1, -2)))


def _predicted_covariance(Sigma: Any, A: Any, Q: Any) -> FloatArray:
    """Unchecked :func:`predicted_covariance`."""
    A = np.asarray(A, dtype=np.float64)
    return _sym(A @ np.asarray(Sigma, dtype=np.float64) @ _t(A) + np.asarray(Q))
