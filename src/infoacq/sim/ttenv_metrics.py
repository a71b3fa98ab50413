"""ttenv's evaluation metrics (``coco66/ttenv``), as pure functions over an episode's arrays.

ttenv's evaluation script (``origin/dev:pub/eval_anytime_planner.py``, the branch that still
holds it) scores an episode of 100 steps by:

* the **normalised −log det** (l. 130-132, 159, 163): the sum over the steps of
  ``−mean_i log det Σ_i`` of the *predicted* covariances the observation carries
  (:func:`episode_nlogdetcov`), mapped by ``(total − lb) / (ub − lb)`` with ttenv's bounds
  (:func:`nlogdetcov_bounds`, ``util.get_nlogdetcov_bounds``, ``ttenv/util.py:168-192``):
  0 for an episode that never measures a target, 1 at the sum of ``−log det W``;
* the **collisions** (l. 165): the steps whose end point failed the wall test (attempts);
* the **visit ratio** (l. 167-169, :func:`visit_ratio`): the free cells of the grid the
  sensor's rays swept at steps that observed no target, over the free cells (grid maps only);
* a **resilience rate** (l. 171-177) whose function ttenv never committed (its
  ``pub/test_util.py`` is in no branch). :func:`recovery_rate` is **infoacq's definition**:
  of the losses of a track (a detection followed by a miss), the fraction followed by a
  detection again before the episode ends.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .._validate import as_float_array, as_matrix
from ..errors import ConfigError

__all__ = [
    "episode_nlogdetcov",
    "nlogdetcov_bounds",
    "normalised_nlogdetcov",
    "recovery_rate",
    "visit_ratio",
]


def nlogdetcov_bounds(P0: Any, A: Any, W: Any, steps: int) -> tuple[float, float]:
    """ttenv's bounds ``(lb, ub)`` of an episode's sum of ``−log det Σ``
    (``get_nlogdetcov_bounds``, ``ttenv/util.py:168-192``).

    ``ub = −T log det W`` (the covariance of a step that knows the state exactly before its
    prediction, the docstring's "Theorem 4 of Sinopoli et al." with every measurement
    arriving); ``lb = Σ_{k=2}^{T+1} −log det X_k`` along the prediction-only path
    ``X_1 = A P0 Aᵀ + W``, ``X_{k+1} = A X_k Aᵀ + W`` (ttenv's loop starts one prediction
    after ``X_1``, l. 186-190): the sum of an episode without a measurement, whose step
    ``t`` carries ``X_{t+1}`` (the reset's observation carries ``X_1``).

    Args:
        P0: ``(n, n)`` the prior covariance (ttenv: ``target_init_cov · I``).
        A: ``(n, n)`` the belief's transition (``targetA``).
        W: ``(n, n)`` its process noise covariance (``target_noise_cov``).
        steps: ``T``, the episode's steps (ttenv's evaluation: 100, l. 132).

    Raises:
        ModelError: for matrices that are not square of one size, non-finite, a ``W`` or a
            path covariance without a positive determinant, or ``steps < 1``.
    """
    P = as_matrix("P0", P0)
    n = P.shape[0]
    A_ = as_matrix("A", A, n, n)
    W_ = as_matrix("W", W, n, n)
    if P.shape != (n, n):
        raise ConfigError(f"P0 must be square; got shape {P.shape}")
    if isinstance(steps, bool) or not isinstance(steps, int | np.integer) or steps < 1:
        raise ConfigError(f"steps must be an integer >= 1; got {steps!r}")
    det_w = float(np.linalg.det(W_))
    if not det_w > 0:
        raise ConfigError(f"W must have a positive determinant; got det W = {det_w:g}")
    upper = -int(steps) * math.log(det_w)
    lower = 0.0
    X = np.matmul(np.matmul(A_, P), A_.T) + W_
    for _ in range(int(steps)):
        X = np.matmul(np.matmul(A_, X), A_.T) + W_
        det_x = float(np.linalg.det(X))
        if not det_x > 0:
            raise ConfigError(
                f"the prediction-only covariance lost its positive determinant ({det_x:g});"
                " P0 and W must be covariances"
            )
        lower += -math.log(det_x)
    return lower, upper


def episode_nlogdetcov(logdets: Any) -> float:
    """An episode's ``Σ_t −mean_i log det Σ_i`` from ``logdets: (T, M)`` (steps, targets),
    summed in step order as ttenv's evaluation does (``total_nlogdetcov +=
    −np.mean(...)``, ``eval_anytime_planner.py:159``).

    Raises:
        ModelError: for an array that is not ``(T, M)`` with ``T, M >= 1``, or NaN.
    """
    values = as_float_array("logdets", logdets)
    if values.ndim != 2 or 0 in values.shape:
        raise ConfigError(f"logdets must be (steps, targets), none 0; got shape {values.shape}")
    total = 0.0
    for row in values:
        total += -float(np.mean(row))
    return total


def normalised_nlogdetcov(total: float, bounds: tuple[float, float]) -> float:
    """``(total − lb) / (ub − lb)`` (``eval_anytime_planner.py:163``) of an episode's
    :func:`episode_nlogdetcov` with :func:`nlogdetcov_bounds`.

    Raises:
        ModelError: for a non-finite total or bounds with ``ub <= lb``.
    """
    lower, upper = (float(b) for b in bounds)
    if not (math.isfinite(float(total)) and math.isfinite(lower) and math.isfinite(upper)):
        raise ConfigError(f"the total and bounds must be finite; got {total!r}, {bounds!r}")
    if not upper > lower:
        raise ConfigError(f"the bounds must have ub > lb; got lb = {lower:g}, ub = {upper:g}")
    return (float(total) - lower) / (upper - lower)


def recovery_rate(detected: Any) -> float:
    """infoacq's recovery rate after a loss (ttenv's ``resilience_rate`` was never published,
    module docstring) of ``detected: (T,)`` or ``(T, M)`` (steps, targets) flags.

    Per target: a *loss* is a step ``t`` with ``detected[t − 1]`` and not ``detected[t]``;
    it is *recovered* if a later step detects the target again. The target's rate is
    recovered losses over losses; the episode's is the mean over the targets that had a loss
    (ttenv's evaluation averages its rate over the targets, l. 175-177), NaN when none had.
    ttenv's evaluation passes the flags of the reset and of the steps ``1 … T − 1`` (recorded
    before each step, l. 144-145).

    Raises:
        ModelError: for an array that is not ``(T,)`` or ``(T, M)`` with ``T, M >= 1``.
    """
    flags = np.asarray(detected)
    if flags.ndim == 1:
        flags = flags[:, None]
    if flags.ndim != 2 or 0 in flags.shape or flags.dtype.kind not in "biuf":
        raise ConfigError(
            f"detected must be (steps,) or (steps, targets) booleans; got shape {flags.shape}"
        )
    if flags.dtype.kind == "f" and not np.isfinite(flags).all():
        raise ConfigError("detected contains NaN; pass booleans")
    seen = flags.astype(bool)
    losses = seen[:-1] & ~seen[1:]  # (T - 1, M): a loss at step t + 1
    # seen again after the loss at t + 1: some detection at a step > t + 1
    later = np.flip(np.cumsum(np.flip(seen, axis=0), axis=0), axis=0) > 0  # seen at >= t
    again = np.zeros_like(later)
    again[:-1] = later[1:]  # seen at > t
    recovered = losses & again[1:]
    n_losses = losses.sum(axis=0)
    rates = recovered.sum(axis=0)[n_losses > 0] / n_losses[n_losses > 0]
    return float(np.mean(rates)) if rates.size else math.nan


def visit_ratio(visited: Any, grid: Any) -> float:
    """The visited fraction of a grid's free cells: ``count(visited & free) / count(free)``
    (``eval_anytime_planner.py:167-169``: ``sum(visit_map > 0) / sum(map == 0)``; the
    visit map holds only free cells, the rays stop before an occupied one).

    Args:
        visited: ``(rows, columns)`` booleans, the cells swept
            (:func:`infoacq.models.ttenv_map.seen_cells`, accumulated).
        grid: ``(rows, columns)`` the occupancy grid (True = occupied), or None.

    Raises:
        ModelError: for a map without a grid (ttenv's ratio divides by zero there), shapes
            that differ, or a grid without a free cell.
    """
    if grid is None:
        raise ConfigError(
            "the visit ratio is defined on a grid map only (ttenv divides by the grid's free"
            " cells); this map is a box without a grid: give the scenario a [map] grid"
        )
    occupied = np.asarray(grid, dtype=bool)
    seen = np.asarray(visited, dtype=bool)
    if seen.shape != occupied.shape or occupied.ndim != 2:
        raise ConfigError(
            f"visited and grid must be (rows, columns) of one shape; got {seen.shape} and"
            f" {occupied.shape}"
        )
    free = ~occupied
    if not free.any():
        raise ConfigError("the grid has no free cell; the visit ratio is undefined")
    return float(np.count_nonzero(seen & free) / np.count_nonzero(free))
