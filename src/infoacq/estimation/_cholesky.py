"""Compiled (numba) Cholesky pieces shared by the compiled kernels of the filters' maps
(:mod:`infoacq.estimation.kalman`) and of the planners' scan and ``log det``
(:mod:`infoacq.planning._scan`): one factorisation, so that a ``log det`` computed inside a
covariance-map kernel is bit for bit the one the planners compute separately.
"""

from __future__ import annotations

import math
from typing import Any

from numba import njit

__all__ = ["cholesky_in_place", "log_det_of_factor"]


@njit(cache=True, nogil=True)
def cholesky_in_place(D: Any, n: int) -> bool:  # pragma: no cover - compiled
    """In-place Cholesky ``D = L Lᵀ`` of the lower triangle of ``D[:n, :n]`` (the upper
    triangle is not read); whether every pivot is ``> 0`` (the factorisation stops at the
    first that is not)."""
    for j in range(n):
        d = D[j, j]
        for k in range(j):
            d -= D[j, k] * D[j, k]
        if not d > 0.0:
            return False
        d = math.sqrt(d)
        D[j, j] = d
        for i in range(j + 1, n):
            acc = D[i, j]
            for k in range(j):
                acc -= D[i, k] * D[j, k]
            D[i, j] = acc / d
    return True


@njit(cache=True, nogil=True)
def log_det_of_factor(D: Any, n: int) -> float:  # pragma: no cover - compiled
    """``log det (L Lᵀ) = 2 Σ_i log L_ii`` of a factor left by :func:`cholesky_in_place`."""
    acc = 0.0
    for i in range(n):
        acc += math.log(D[i, i])
    return 2.0 * acc
