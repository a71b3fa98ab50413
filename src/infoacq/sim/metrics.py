"""Metrics of a Monte-Carlo study: pure functions over the assembled arrays.

The bottom layer works on plain arrays whose first axis is the Monte-Carlo run; the top
layer (:func:`compute_metrics`) reads an assembled study dataset (see
:func:`infoacq.sim.montecarlo.assemble_dataset`) and returns per-policy, per-step curves,
from which :func:`summary_table` and :func:`paper_claims` derive the numbers reported by
``infoacq reproduce``.

Definitions (paper Section VI, Figure 1):

* RMSE at step k of a group of components (position, velocity, unknown input) is the root of
  the mean over runs of the squared Euclidean error norm,
  ``sqrt(mean_r ||ŝ_{r,k} - s_{r,k}||²)``.
* The trajectory cost at step k is ``log det Σ_k`` (eq. ``problem_reduce``), summarised over
  runs by its mean and a quantile band (10–90 % by default).
* Step 0 is the common prior (every policy starts from the same estimate and covariance), so
  comparisons between policies use steps 1..T.

Lost and tracked runs. ``in_range[j]`` says whether the measurement ``z_{j+1}`` (at step
``k = j + 1``) saw the target. A run is *lost* from its first out-of-range measurement on:
with ``k*`` the step of that first miss (``T + 1`` if there is none), step ``k`` of the run
is *tracked* when ``k < k*`` (step 0 always is), and the input estimate ``d̂_j`` (made from
``z_{j+1}``) is tracked when step ``j + 1`` is. After a loss the estimate's error is
arbitrary: it measures how far a lost prediction drifts, or the size of the noise the filter
was told about (``sensor.out_of_range_variance``), not how well the target was tracked. So
every all-runs mean (labelled "all runs, incl. lost") is reported next to

* the runs lost, with a 95 % Wilson score interval, the median step of the first miss (over
  lost runs) and the mean number of steps 1..T tracked;
* the RMSEs and the mean ``log det Σ`` pooled over the tracked run-steps ``k = 1..T``
  (``sqrt`` of the mean squared error norm over all (run, step) pairs before the first miss);
  per step, the RMSE over the runs still tracked at that step, with their number. Both have a
  survivorship bias (hard runs drop out), so read them with the runs lost;
* the median position error over all runs (robust while fewer than half the runs are lost).

``log det Σ`` is comparable only between policies that use the same filter: at the same
noise the Kalman filter's value is lower by construction than the unknown-input filter's.
"""

from __future__ import annotations

import math
import textwrap
import tomllib
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from statistics import NormalDist
from typing import Any

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike, NDArray

from .._validate import FloatArray
from ..errors import ConfigError

__all__ = [
    "Claim",
    "StudyMetrics",
    "compute_metrics",
    "first_miss_step",
    "format_claims",
    "format_table",
    "has_paper_pair",
    "masked_mean",
    "mcnemar_exact",
    "mean_and_band",
    "out_of_range_fraction",
    "paper_claims",
    "pooled_rmse",
    "rmse",
    "squared_error",
    "summary_table",
    "time_stats",
    "tracked_mask",
    "wilson_interval",
]


# --------------------------------------------------------------------------------------------
# Pure array functions
# --------------------------------------------------------------------------------------------


def squared_error(
    estimate: ArrayLike, truth: ArrayLike, components: Sequence[int] | None = None
) -> FloatArray:
    """Squared Euclidean error norm of selected components.

    Args:
        estimate: ``(runs, ..., n)`` estimates.
        truth: ``(runs, ..., n)`` true values (same shape).
        components: indices of the last axis to include (default all).

    Returns:
        ``(runs, ...)``: ``sum over components of (estimate - truth)²`` (NaN where an
        estimate is NaN).
    """
    est = np.asarray(estimate, dtype=np.float64)
    tru = np.asarray(truth, dtype=np.float64)
    if est.shape != tru.shape or est.ndim < 2:
        raise ConfigError(
            f"rmse needs estimate and truth of one shape (runs, ..., n); got {est.shape}"
            f" and {tru.shape}"
        )
    err = est - tru
    if components is not None:
        err = err[..., list(components)]
    return np.asarray(np.sum(err**2, axis=-1), dtype=np.float64)


def _mask(where: ArrayLike, shape: tuple[int, ...], what: str) -> NDArray[np.bool_]:
    mask = np.asarray(where, dtype=bool)
    if mask.shape != shape:
        raise ConfigError(
            f"{what} needs a mask of the shape of the values {shape}; got {mask.shape}"
        )
    return mask


def masked_mean(values: ArrayLike, where: ArrayLike, axis: int | tuple[int, ...] = 0) -> FloatArray:
    """Mean of ``values`` over ``axis``, counting only the entries where ``where`` is true.

    Args:
        values: the array.
        where: booleans of the shape of ``values``.
        axis: the axes averaged over.

    Returns:
        The means; NaN where no entry is selected (a selected NaN value gives NaN).
    """
    x = np.asarray(values, dtype=np.float64)
    mask = _mask(where, x.shape, "masked_mean")
    count = mask.sum(axis=axis)
    total = np.where(mask, x, 0.0).sum(axis=axis)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = total / count
    return np.asarray(np.where(count > 0, mean, np.nan), dtype=np.float64)


def rmse(
    estimate: ArrayLike,
    truth: ArrayLike,
    components: Sequence[int] | None = None,
    where: ArrayLike | None = None,
) -> FloatArray:
    """Root-mean-square error over runs of the Euclidean error of selected components.

    Args:
        estimate: ``(runs, ..., n)`` estimates.
        truth: ``(runs, ..., n)`` true values (same shape).
        components: indices of the last axis to include (default all).
        where: optional ``(runs, ...)`` booleans: at each index only the runs where it is true
            count (e.g. the runs still tracked at each step); NaN where no run does.

    Returns:
        ``(...)``: ``sqrt(mean over (selected) runs of sum over components of
        (estimate - truth)²)``.
    """
    sq = squared_error(estimate, truth, components)
    if where is None:
        return np.asarray(np.sqrt(np.mean(sq, axis=0)), dtype=np.float64)
    return np.sqrt(masked_mean(sq, _mask(where, sq.shape, "rmse"), axis=0))


def pooled_rmse(
    estimate: ArrayLike,
    truth: ArrayLike,
    where: ArrayLike,
    components: Sequence[int] | None = None,
) -> FloatArray:
    """RMSE pooled over runs and steps: over the selected (run, step) pairs.

    Args:
        estimate: ``(runs, ..., steps, n)`` estimates.
        truth: ``(runs, ..., steps, n)`` true values.
        where: ``(runs, ..., steps)`` booleans selecting the pairs (e.g. the tracked
            run-steps).
        components: indices of the last axis to include (default all).

    Returns:
        ``(...)``: ``sqrt(mean over selected (run, step) of the squared error norm)``; NaN
        where nothing is selected.
    """
    sq = squared_error(estimate, truth, components)
    if sq.ndim < 2:
        raise ConfigError(f"pooled_rmse needs (runs, ..., steps, n) arrays; got {sq.shape}")
    return np.sqrt(masked_mean(sq, _mask(where, sq.shape, "pooled_rmse"), axis=(0, -1)))


def first_miss_step(in_range: ArrayLike) -> NDArray[np.int64]:
    """The step of the first out-of-range measurement.

    Args:
        in_range: ``(..., T)`` booleans, entry ``j`` for the measurement ``z_{j+1}``.

    Returns:
        ``(...)``: the step ``k`` (``1..T``) of the first miss, ``T + 1`` if there is none.
    """
    inside = np.asarray(in_range, dtype=bool)
    if inside.ndim < 1 or inside.shape[-1] < 1:
        raise ConfigError(f"in_range must have shape (..., T) with T >= 1; got {inside.shape}")
    miss = ~inside
    T = inside.shape[-1]
    return np.where(miss.any(axis=-1), np.argmax(miss, axis=-1) + 1, T + 1).astype(np.int64)


def tracked_mask(first_miss: ArrayLike, steps: int) -> NDArray[np.bool_]:
    """Which steps ``k = 0..steps-1`` come before the first miss.

    Args:
        first_miss: ``(...)`` steps of the first miss (:func:`first_miss_step`).
        steps: the number of steps ``T + 1``.

    Returns:
        ``(..., steps)`` booleans ``k < first_miss``.
    """
    first = np.asarray(first_miss)
    return np.asarray(np.arange(steps) < first[..., None], dtype=bool)


def wilson_interval(
    successes: ArrayLike, trials: ArrayLike, confidence: float = 0.95
) -> tuple[FloatArray, FloatArray]:
    """Wilson score interval of a binomial proportion (Wilson 1927).

    The interval is the set of ``p`` with ``|p̂ - p| <= z sqrt(p (1 - p) / n)``, ``p̂ = x/n``,
    ``z`` the ``(1 + confidence)/2`` normal quantile::

        (p̂ + z²/(2n) ± z sqrt(p̂(1-p̂)/n + z²/(4n²))) / (1 + z²/n)

    Args:
        successes: ``(...)`` counts ``x``.
        trials: ``(...)`` counts ``n >= 1`` (broadcast against ``successes``).
        confidence: the coverage, in (0, 1).

    Returns:
        ``(lower, upper)``, each ``(...)``, within [0, 1].
    """
    if not 0.0 < confidence < 1.0:
        raise ConfigError(f"confidence must lie in (0, 1); got {confidence}")
    x = np.asarray(successes, dtype=np.float64)
    n = np.asarray(trials, dtype=np.float64)
    if np.any(n < 1) or np.any(x < 0) or np.any(x > n):
        raise ConfigError("wilson_interval needs 0 <= successes <= trials and trials >= 1")
    z = NormalDist().inv_cdf(0.5 + 0.5 * confidence)
    p = x / n
    denom = 1.0 + z**2 / n
    center = (p + z**2 / (2.0 * n)) / denom
    half = z * np.sqrt(p * (1.0 - p) / n + z**2 / (4.0 * n**2)) / denom
    return np.clip(center - half, 0.0, 1.0), np.clip(center + half, 0.0, 1.0)


def mcnemar_exact(only_first: int, only_second: int) -> float:
    """Two-sided exact McNemar test for paired binary outcomes.

    Under the null both kinds of discordant pair are equally likely, so the smaller count is
    Binomial(``b + c``, 1/2); the p-value is ``min(1, 2 P(X <= min(b, c)))``.

    Args:
        only_first: pairs where only the first member has the outcome (``b``).
        only_second: pairs where only the second has it (``c``).

    Returns:
        The p-value (1 when there are no discordant pairs).
    """
    b, c = int(only_first), int(only_second)
    if b < 0 or c < 0:
        raise ConfigError(f"McNemar counts must be >= 0; got {b} and {c}")
    n = b + c
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, i) for i in range(min(b, c) + 1)) / 2**n
    return min(1.0, 2.0 * tail)


def mean_and_band(
    values: ArrayLike, quantiles: tuple[float, float] = (0.1, 0.9)
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Mean and a quantile band over runs (axis 0): ``(mean, lower, upper)``, each ``(...)``."""
    x = np.asarray(values, dtype=np.float64)
    lo, hi = quantiles
    if not 0.0 <= lo <= hi <= 1.0:
        raise ConfigError(f"quantiles must satisfy 0 <= lower <= upper <= 1; got {quantiles}")
    return x.mean(axis=0), np.quantile(x, lo, axis=0), np.quantile(x, hi, axis=0)


def out_of_range_fraction(in_range: ArrayLike) -> FloatArray:
    """Fraction of (run, step) pairs with the target out of sensor range.

    Args:
        in_range: ``(runs, ..., steps)`` booleans.

    Returns:
        ``(...)`` fractions in [0, 1].
    """
    inside = np.asarray(in_range, dtype=bool)
    if inside.ndim < 2:
        raise ConfigError(f"in_range must have shape (runs, ..., steps); got {inside.shape}")
    return 1.0 - np.mean(inside, axis=(0, -1))


def time_stats(seconds: ArrayLike, percentile: float = 95.0) -> tuple[FloatArray, FloatArray]:
    """Median and ``percentile`` of per-step planning times over runs and steps.

    Args:
        seconds: ``(runs, ..., stages)`` wall times.
        percentile: the upper percentile reported (default p95).

    Returns:
        ``(median, p)``, each ``(...)``.
    """
    t = np.asarray(seconds, dtype=np.float64)
    if t.ndim < 2:
        raise ConfigError(f"plan times must have shape (runs, ..., stages); got {t.shape}")
    t = np.moveaxis(t, 0, -2).reshape(*t.shape[1:-1], -1)
    return np.median(t, axis=-1), np.percentile(t, percentile, axis=-1)


def compare_curves(proposed: ArrayLike, baseline: ArrayLike) -> tuple[int, int, int, float]:
    """Where ``proposed < baseline`` holds along a curve.

    Returns:
        ``(steps where it holds, steps compared, worst index, worst margin)`` with margin
        ``baseline - proposed`` (positive where the proposed policy is better); the worst index
        is where the margin is smallest.
    """
    a = np.asarray(proposed, dtype=np.float64)
    b = np.asarray(baseline, dtype=np.float64)
    margin = b - a
    worst = int(np.argmin(margin))
    return int(np.sum(margin > 0)), int(margin.size), worst, float(margin[worst])


# --------------------------------------------------------------------------------------------
# Dataset-level metrics
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class StudyMetrics:
    """Per-policy curves of a study (``P`` policies, ``R`` runs, steps ``k = 0..T``, stages
    ``0..T-1``).

    "All runs" curves include the runs after they lost the target; "tracked" ones use only
    the run-steps before the first miss (see the module docstring). Without ``in_range`` in
    the dataset every loss and tracked statistic is NaN.

    Attributes:
        policies: policy names.
        runs: number of Monte-Carlo runs.
        position_rmse: ``(P, T+1)`` target position RMSE over all runs [m].
        velocity_rmse: ``(P, T+1)`` target velocity RMSE over all runs [m/s].
        input_rmse: ``(P, T)`` unknown-input RMSE over all runs [m/s²] (NaN where undefined).
        cost_mean: ``(P, T+1)`` mean of ``log det Σ_k`` over all runs.
        cost_lower: ``(P, T+1)`` lower quantile of ``log det Σ_k``.
        cost_upper: ``(P, T+1)`` upper quantile of ``log det Σ_k``.
        out_of_range: ``(P,)`` fraction of steps with the target out of range.
        plan_median: ``(P,)`` median planning time per step [s].
        plan_p95: ``(P,)`` 95th percentile of the planning time per step [s].
        nodes_mean: ``(P,)`` mean nodes expanded per planning step (NaN if not recorded).
        quantiles: the quantiles of the cost band.
        filters: ``(P,)`` each policy's filter (``"uif"``, ``"kalman"``; ``""`` if unknown).
        lost: ``(R, P)`` whether the run lost the target (an out-of-range measurement).
        first_miss: ``(R, P)`` step of the first miss, ``T + 1`` for a run never lost.
        runs_lost: ``(P,)`` number of runs lost (NaN without ``in_range``).
        lost_lower: ``(P,)`` lower end of the 95 % Wilson interval of the fraction lost.
        lost_upper: ``(P,)`` upper end of that interval.
        first_miss_median: ``(P,)`` median step of the first miss over lost runs (NaN if none).
        steps_tracked_mean: ``(P,)`` mean over runs of the number of steps 1..T tracked.
        tracked_runs: ``(P, T+1)`` number of runs still tracked at step k.
        tracked_fraction: ``(P, T+1)`` ``tracked_runs / runs``.
        position_rmse_tracked: ``(P, T+1)`` position RMSE over the runs tracked at step k
            (NaN where none is).
        velocity_rmse_tracked: ``(P, T+1)`` the same for the velocity.
        input_rmse_tracked: ``(P, T)`` input RMSE over the runs whose ``d̂_j`` is tracked.
        position_error_median: ``(P, T+1)`` median over all runs of the position error norm.
        position_rmse_pooled: ``(P,)`` position RMSE over the tracked run-steps k = 1..T.
        velocity_rmse_pooled: ``(P,)`` the same for the velocity.
        input_rmse_pooled: ``(P,)`` input RMSE over the tracked run-stages.
        cost_tracked: ``(P,)`` mean ``log det Σ_k`` over the tracked run-steps k = 1..T.
        certificate_gap: ``(P, 3)`` median, 90th percentile and maximum over all planning
            steps of the certified gap ``planned cost − lower bound`` (an upper bound on each
            plan's suboptimality; NaN if the plans were not certified).
        certified_optimal: ``(P,)`` fraction of planning steps whose certified gap is below
            1e-6, i.e. the plan is proved optimal (NaN if not certified).
    """

    policies: tuple[str, ...]
    runs: int
    position_rmse: FloatArray
    velocity_rmse: FloatArray
    input_rmse: FloatArray
    cost_mean: FloatArray
    cost_lower: FloatArray
    cost_upper: FloatArray
    out_of_range: FloatArray
    plan_median: FloatArray
    plan_p95: FloatArray
    nodes_mean: FloatArray
    quantiles: tuple[float, float]
    filters: tuple[str, ...]
    lost: NDArray[np.bool_]
    first_miss: NDArray[np.int64]
    runs_lost: FloatArray
    lost_lower: FloatArray
    lost_upper: FloatArray
    first_miss_median: FloatArray
    steps_tracked_mean: FloatArray
    tracked_runs: FloatArray
    tracked_fraction: FloatArray
    position_rmse_tracked: FloatArray
    velocity_rmse_tracked: FloatArray
    input_rmse_tracked: FloatArray
    position_error_median: FloatArray
    position_rmse_pooled: FloatArray
    velocity_rmse_pooled: FloatArray
    input_rmse_pooled: FloatArray
    cost_tracked: FloatArray
    certificate_gap: FloatArray
    certified_optimal: FloatArray

    @property
    def steps(self) -> NDArray[np.intp]:
        """Time steps ``0..T``."""
        return np.arange(self.position_rmse.shape[-1])

    @property
    def has_tracking(self) -> bool:
        """Whether the study recorded ``in_range`` (so losses are known)."""
        return bool(np.all(np.isfinite(self.runs_lost)))

    def index(self, policy: str) -> int:
        """Row of ``policy``."""
        try:
            return self.policies.index(policy)
        except ValueError:
            raise ConfigError(
                f"policy {policy!r} is not in this study; it has {list(self.policies)}"
            ) from None


def _index_attr(ds: xr.Dataset, name: str, default: tuple[int, ...]) -> tuple[int, ...]:
    value = ds.attrs.get(name)
    if value is None:
        return default
    return tuple(int(v) for v in np.atleast_1d(value))


def _by_run_policy(ds: xr.Dataset, name: str) -> NDArray[Any]:
    if name not in ds:
        raise ConfigError(f"the study results lack the variable {name!r}; re-run the study")
    da = ds[name].transpose("run", "policy", ...)
    return np.asarray(da.values)


def _policy_filters(ds: xr.Dataset, policies: Sequence[str]) -> tuple[str, ...]:
    """Each policy's filter, from the resolved scenario in ``config_toml`` (``""`` if absent)."""
    try:
        config = tomllib.loads(str(ds.attrs.get("config_toml", "")))
    except tomllib.TOMLDecodeError:
        return tuple("" for _ in policies)
    entries = config.get("policies", [])
    found = {
        str(p.get("name")): str(p.get("filter", "uif"))
        for p in entries
        if isinstance(p, dict) and "name" in p
    }
    return tuple(found.get(p, "") for p in policies)


def _median_over_lost(first_miss: NDArray[np.int64], lost: NDArray[np.bool_]) -> FloatArray:
    out = np.full(first_miss.shape[1], np.nan)
    for i in range(first_miss.shape[1]):
        if lost[:, i].any():
            out[i] = float(np.median(first_miss[lost[:, i], i]))
    return out


def compute_metrics(
    ds: xr.Dataset,
    *,
    position: Sequence[int] | None = None,
    velocity: Sequence[int] | None = None,
    quantiles: tuple[float, float] = (0.1, 0.9),
) -> StudyMetrics:
    """All curves and per-policy statistics of an assembled study.

    Args:
        ds: the dataset of :func:`infoacq.sim.montecarlo.assemble_dataset`.
        position: target-state indices of the position (default from the dataset's
            ``target_position_index`` attribute, else ``(0, 1)``).
        velocity: target-state indices of the velocity (default ``target_velocity_index``,
            else ``(2, 3)``).
        quantiles: the band of the cost curves.
    """
    pos = (
        tuple(position)
        if position is not None
        else _index_attr(ds, "target_position_index", (0, 1))
    )
    vel = (
        tuple(velocity)
        if velocity is not None
        else _index_attr(ds, "target_velocity_index", (2, 3))
    )
    target = _by_run_policy(ds, "target")
    estimate = _by_run_policy(ds, "estimate")
    d_true = _by_run_policy(ds, "input_true")
    d_hat = _by_run_policy(ds, "input_estimate")
    logdet = _by_run_policy(ds, "logdet")
    cost_mean, cost_lo, cost_hi = mean_and_band(logdet, quantiles)
    n_runs, n_pol, n_steps = target.shape[:3]
    if "plan_seconds" in ds:
        plan_med, plan_p95 = time_stats(_by_run_policy(ds, "plan_seconds"))
    else:
        plan_med = plan_p95 = np.full(n_pol, np.nan)
    if "nodes_expanded" in ds:
        nodes = _by_run_policy(ds, "nodes_expanded").astype(np.float64)
        nodes_mean = nodes.mean(axis=(0, -1))
    else:
        nodes_mean = np.full(n_pol, np.nan)

    cert_gap, cert_optimal = certificate_statistics(ds, n_pol)

    unknown = np.full(n_pol, np.nan)
    if "in_range" in ds:
        in_range = _by_run_policy(ds, "in_range")
        oor = out_of_range_fraction(in_range)
        first = first_miss_step(in_range)
        lost = first < n_steps
        runs_lost = lost.sum(axis=0).astype(np.float64)
        lost_lo, lost_hi = wilson_interval(runs_lost, n_runs)
        first_median = _median_over_lost(first, lost)
        steps_tracked = (first - 1).mean(axis=0).astype(np.float64)
    else:
        oor = unknown
        first = np.full((n_runs, n_pol), n_steps, dtype=np.int64)
        lost = np.zeros((n_runs, n_pol), dtype=bool)
        runs_lost = lost_lo = lost_hi = first_median = steps_tracked = unknown
    # Without in_range nothing counts as tracked, so every tracked statistic is NaN.
    tracked = tracked_mask(first, n_steps) & ("in_range" in ds)
    tracked_runs = tracked.sum(axis=0).astype(np.float64)
    tracked_stage = tracked[..., 1:]
    sq_pos = squared_error(estimate, target, pos)
    return StudyMetrics(
        policies=tuple(str(p) for p in ds["policy"].values),
        runs=int(n_runs),
        position_rmse=rmse(estimate, target, pos),
        velocity_rmse=rmse(estimate, target, vel),
        input_rmse=rmse(d_hat, d_true),
        cost_mean=cost_mean,
        cost_lower=cost_lo,
        cost_upper=cost_hi,
        out_of_range=oor,
        plan_median=plan_med,
        plan_p95=plan_p95,
        nodes_mean=nodes_mean,
        quantiles=quantiles,
        filters=_policy_filters(ds, [str(p) for p in ds["policy"].values]),
        lost=lost,
        first_miss=first,
        runs_lost=runs_lost,
        lost_lower=lost_lo,
        lost_upper=lost_hi,
        first_miss_median=first_median,
        steps_tracked_mean=steps_tracked,
        tracked_runs=tracked_runs if "in_range" in ds else np.full_like(tracked_runs, np.nan),
        tracked_fraction=(tracked_runs / n_runs) if "in_range" in ds else tracked_runs * np.nan,
        position_rmse_tracked=rmse(estimate, target, pos, where=tracked),
        velocity_rmse_tracked=rmse(estimate, target, vel, where=tracked),
        input_rmse_tracked=rmse(d_hat, d_true, where=tracked_stage),
        position_error_median=np.median(np.sqrt(sq_pos), axis=0),
        position_rmse_pooled=pooled_rmse(estimate[:, :, 1:], target[:, :, 1:], tracked_stage, pos),
        velocity_rmse_pooled=pooled_rmse(estimate[:, :, 1:], target[:, :, 1:], tracked_stage, vel),
        input_rmse_pooled=pooled_rmse(d_hat, d_true, tracked_stage),
        cost_tracked=masked_mean(logdet[:, :, 1:], tracked_stage, axis=(0, -1)),
        certificate_gap=cert_gap,
        certified_optimal=cert_optimal,
    )


#: A certified gap below this proves the plan optimal (round-off of the bound is ~1e-9).
CERTIFIED_OPTIMAL_GAP = 1e-6


def certificate_statistics(ds: xr.Dataset, n_policies: int) -> tuple[FloatArray, FloatArray]:
    """Distribution of the plans' certified gaps ``planned_cost − lower_bound`` per policy.

    Returns:
        ``(P, 3)`` median, 90th percentile and maximum over all runs and planning steps, and
        ``(P,)`` the fraction of plans with a gap below :data:`CERTIFIED_OPTIMAL_GAP` (proved
        optimal); NaN for a policy whose plans carry no certificate.
    """
    gaps = np.full((n_policies, 3), np.nan)
    optimal = np.full(n_policies, np.nan)
    if "lower_bound" not in ds or "planned_cost" not in ds:
        return gaps, optimal
    gap = _by_run_policy(ds, "planned_cost") - _by_run_policy(ds, "lower_bound")
    for i in range(n_policies):
        g = gap[:, i].ravel()
        g = g[np.isfinite(g)]
        if g.size:
            gaps[i] = np.quantile(g, [0.5, 0.9, 1.0])
            optimal[i] = float(np.mean(g < CERTIFIED_OPTIMAL_GAP))
    return gaps, optimal


def _nanmean(x: FloatArray) -> float:
    finite = x[np.isfinite(x)]
    return float(finite.mean()) if finite.size else float("nan")


def _count(x: float) -> int | float:
    """A count as an ``int``, or NaN when it is unknown."""
    return int(x) if np.isfinite(x) else float("nan")


def summary_table(m: StudyMetrics) -> list[dict[str, Any]]:
    """One row per policy: means over steps 1..T of the RMSEs and cost, and run statistics.

    All-runs columns (every run, including its steps after a loss): ``position_rmse_m``,
    ``velocity_rmse_mps``, ``input_rmse_mps2`` (means over steps of the per-step RMSEs),
    ``cost_mean`` (mean of ``log det Σ_k``), ``cost_final`` (at ``k = T``),
    ``out_of_range_fraction``; computation: ``plan_median_ms``, ``plan_p95_ms``,
    ``nodes_expanded_mean``. Then ``filter``; losses: ``runs``, ``runs_lost``,
    ``runs_lost_fraction`` with its 95 % Wilson interval ``runs_lost_ci_low`` /
    ``runs_lost_ci_high``, ``first_miss_median_step`` (over lost runs),
    ``steps_tracked_mean``, ``tracked_runs_final`` (still tracked at ``k = T``); tracked
    run-steps only (k = 1..T before the first miss): ``position_rmse_tracked_m``,
    ``velocity_rmse_tracked_mps``, ``input_rmse_tracked_mps2``, ``cost_mean_tracked``; and
    ``position_error_median_m`` (mean over steps of the median over all runs); the plans'
    optimality certificates (:func:`certificate_statistics`): ``certificate_gap_median``,
    ``certificate_gap_p90``, ``certificate_gap_max``, ``certified_optimal_fraction``.
    """
    rows = []
    for i, policy in enumerate(m.policies):
        rows.append(
            {
                "policy": policy,
                "position_rmse_m": _nanmean(m.position_rmse[i, 1:]),
                "velocity_rmse_mps": _nanmean(m.velocity_rmse[i, 1:]),
                "input_rmse_mps2": _nanmean(m.input_rmse[i]),
                "cost_mean": _nanmean(m.cost_mean[i, 1:]),
                "cost_final": float(m.cost_mean[i, -1]),
                "out_of_range_fraction": float(m.out_of_range[i]),
                "plan_median_ms": 1e3 * float(m.plan_median[i]),
                "plan_p95_ms": 1e3 * float(m.plan_p95[i]),
                "nodes_expanded_mean": float(m.nodes_mean[i]),
                "filter": m.filters[i],
                "runs": m.runs,
                "runs_lost": _count(m.runs_lost[i]),
                "runs_lost_fraction": float(m.runs_lost[i]) / m.runs,
                "runs_lost_ci_low": float(m.lost_lower[i]),
                "runs_lost_ci_high": float(m.lost_upper[i]),
                "first_miss_median_step": float(m.first_miss_median[i]),
                "steps_tracked_mean": float(m.steps_tracked_mean[i]),
                "tracked_runs_final": _count(m.tracked_runs[i, -1]),
                "position_rmse_tracked_m": float(m.position_rmse_pooled[i]),
                "velocity_rmse_tracked_mps": float(m.velocity_rmse_pooled[i]),
                "input_rmse_tracked_mps2": float(m.input_rmse_pooled[i]),
                "cost_mean_tracked": float(m.cost_tracked[i]),
                "position_error_median_m": _nanmean(m.position_error_median[i, 1:]),
                "certificate_gap_median": float(m.certificate_gap[i, 0]),
                "certificate_gap_p90": float(m.certificate_gap[i, 1]),
                "certificate_gap_max": float(m.certificate_gap[i, 2]),
                "certified_optimal_fraction": float(m.certified_optimal[i]),
            }
        )
    return rows


@dataclass(frozen=True)
class Claim:
    """The outcome of checking one claim of the paper on a study.

    Attributes:
        name: short identifier.
        statement: the claim in words.
        holds: whether the study supports it.
        steps_holding: steps (of 1..T) where the proposed policy is better.
        steps_compared: number of steps compared (0 for a claim about whole runs).
        worst_step: the step where the proposed policy's advantage is smallest (0 for a
            claim about whole runs).
        worst_margin: baseline minus proposed at that step (negative: proposed is worse); for
            a claim about whole runs, baseline minus proposed value.
        proposed_mean: mean over the steps compared of the proposed policy's curve (for a
            claim about whole runs, its value).
        baseline_mean: the same for the baseline.
        note: how to read the numbers (what they include, caveats, counts).
        proposed_interval: a 95 % interval of ``proposed_mean`` if one is computed.
        baseline_interval: the same for the baseline.
    """

    name: str
    statement: str
    holds: bool
    steps_holding: int
    steps_compared: int
    worst_step: int
    worst_margin: float
    proposed_mean: float
    baseline_mean: float
    note: str = ""
    proposed_interval: tuple[float, float] | None = None
    baseline_interval: tuple[float, float] | None = None

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def has_paper_pair(m: StudyMetrics, proposed: str = "rvi", baseline: str = "greedy") -> bool:
    """Whether the study has both policies the paper compares."""
    return proposed in m.policies and baseline in m.policies


def _filter_note(m: StudyMetrics, a: int, b: int) -> str:
    fa, fb = m.filters[a], m.filters[b]
    pa, pb = m.policies[a], m.policies[b]
    if not fa or not fb:
        return (
            "log det Σ is comparable only between policies with the same filter; the filters"
            " of these policies are not recorded"
        )
    if fa != fb:
        return (
            f"NOT comparable: log det Σ is comparable only between policies with the same"
            f" filter, and {pa} uses {fa!r}, {pb} {fb!r}"
        )
    others = [p for p, f in zip(m.policies, m.filters, strict=True) if f and f != fa]
    text = (
        f"log det Σ is comparable only between policies with the same filter; {pa} and {pb}"
        f" both use {fa!r}"
    )
    if others:
        text += f" (not comparable with {', '.join(others)})"
    return text


def _cost_claim(m: StudyMetrics, a: int, b: int) -> Claim:
    proposed, baseline = m.policies[a], m.policies[b]
    n, total, worst, margin = compare_curves(m.cost_mean[a, 1:], m.cost_mean[b, 1:])
    pa, pb = _nanmean(m.cost_mean[a, 1:]), _nanmean(m.cost_mean[b, 1:])
    note = _filter_note(m, a, b) + "; means over all runs, incl. lost"
    if m.has_tracking:
        ta, tb = m.cost_tracked[a], m.cost_tracked[b]
        note += f"; over tracked run-steps only: {ta:.3f} vs {tb:.3f}"
    return Claim(
        name="cost",
        statement=f"{proposed} has lower mean cost log det Σ_k than {baseline}",
        holds=pa < pb,
        steps_holding=n,
        steps_compared=total,
        worst_step=worst + 1,
        worst_margin=margin,
        proposed_mean=pa,
        baseline_mean=pb,
        note=note,
    )


def _rmse_claim(m: StudyMetrics, a: int, b: int) -> Claim:
    proposed, baseline = m.policies[a], m.policies[b]
    n, total, worst, margin = compare_curves(m.position_rmse[a, 1:], m.position_rmse[b, 1:])
    return Claim(
        name="position_rmse",
        statement=(
            f"{proposed} has lower position RMSE than {baseline} at every step"
            " (all runs, incl. lost)"
        ),
        holds=n == total,
        steps_holding=n,
        steps_compared=total,
        worst_step=worst + 1,
        worst_margin=margin,
        proposed_mean=_nanmean(m.position_rmse[a, 1:]),
        baseline_mean=_nanmean(m.position_rmse[b, 1:]),
        note=(
            "after a run's first out-of-range measurement its error no longer measures"
            " tracking (it depends on how long the run has been lost and on how the filter"
            " treats a miss); see the tracked-only and runs-lost checks"
        ),
    )


def _tracked_rmse_claim(m: StudyMetrics, a: int, b: int) -> Claim:
    proposed, baseline = m.policies[a], m.policies[b]
    T = m.position_rmse.shape[-1] - 1
    ca, cb = m.tracked_runs[a, 1:], m.tracked_runs[b, 1:]
    both = (ca > 0) & (cb > 0)
    ks = np.flatnonzero(both) + 1
    ra, rb = m.position_rmse_tracked[a, 1:][both], m.position_rmse_tracked[b, 1:][both]
    if ks.size:
        n, total, worst, margin = compare_curves(ra, rb)
        worst_step = int(ks[worst])
        na, nb = ca[worst_step - 1], cb[worst_step - 1]
        at_worst = f"; at k={worst_step}: {na:.0f} vs {nb:.0f} runs"
    else:
        n, total, worst_step, margin, at_worst = 0, 0, 0, float("nan"), ""
    note = (
        f"RMSE at each step over the runs still tracked there; compared at the {total} of {T}"
        f" steps where both policies still track a run; runs tracked at k={T}:"
        f" {ca[-1]:.0f}/{m.runs} vs {cb[-1]:.0f}/{m.runs}{at_worst}; survivorship bias (lost"
        " runs drop out), so read it with the runs-lost check"
    )
    return Claim(
        name="position_rmse_tracked",
        statement=(
            f"{proposed} has lower position RMSE than {baseline} at every step (tracked runs only)"
        ),
        holds=total > 0 and n == total,
        steps_holding=n,
        steps_compared=total,
        worst_step=worst_step,
        worst_margin=margin,
        proposed_mean=_nanmean(ra),
        baseline_mean=_nanmean(rb),
        note=note,
    )


def _lost_claim(m: StudyMetrics, a: int, b: int) -> Claim:
    proposed, baseline = m.policies[a], m.policies[b]
    la, lb = m.lost[:, a], m.lost[:, b]
    only_a, only_b = int(np.sum(la & ~lb)), int(np.sum(lb & ~la))
    fa, fb = float(la.mean()), float(lb.mean())
    p = mcnemar_exact(only_a, only_b)
    note = (
        f"{int(la.sum())}/{m.runs} vs {int(lb.sum())}/{m.runs} runs lost (a run is lost from"
        f" its first out-of-range measurement on), 95% Wilson intervals"
        f" {m.lost_lower[a]:.0%}–{m.lost_upper[a]:.0%} vs {m.lost_lower[b]:.0%}–"
        f"{m.lost_upper[b]:.0%}; paired runs: {only_a} lost by {proposed} only, {only_b} by"
        f" {baseline} only, exact McNemar p = {p:.2g}"
    )
    return Claim(
        name="runs_lost",
        statement=f"{proposed} loses the target in fewer runs than {baseline}",
        holds=fa < fb,
        steps_holding=0,
        steps_compared=0,
        worst_step=0,
        worst_margin=fb - fa,
        proposed_mean=fa,
        baseline_mean=fb,
        note=note,
        proposed_interval=(float(m.lost_lower[a]), float(m.lost_upper[a])),
        baseline_interval=(float(m.lost_lower[b]), float(m.lost_upper[b])),
    )


def paper_claims(m: StudyMetrics, proposed: str = "rvi", baseline: str = "greedy") -> list[Claim]:
    """Check the two claims of the paper's Section VI on a study.

    1. ``cost`` — "RVI incurs much less cost than the greedy policy": the mean over steps
       1..T of the mean trajectory cost ``log det Σ_k`` is lower for ``proposed``; also
       reported: at how many steps its mean cost is lower, the means over tracked run-steps,
       and whether the two policies' filters make ``log det Σ`` comparable at all.
    2. "For all time steps our algorithm more successfully tracks target evolution", checked
       three ways:

       * ``position_rmse`` — the position RMSE over all runs (incl. lost) of ``proposed`` is
         lower at every step 1..T; reported: the number of steps where it is, the worst step;
       * ``position_rmse_tracked`` — the same for the RMSE over the runs still tracked at each
         step, compared at the steps where both policies still track a run (with the counts);
       * ``runs_lost`` — ``proposed`` loses the target in fewer runs (with 95 % Wilson
         intervals and the paired exact McNemar test).

       The last two need ``in_range`` in the study and are left out without it.
    """
    a, b = m.index(proposed), m.index(baseline)
    claims = [_cost_claim(m, a, b), _rmse_claim(m, a, b)]
    if m.has_tracking:
        claims += [_tracked_rmse_claim(m, a, b), _lost_claim(m, a, b)]
    return claims


# --------------------------------------------------------------------------------------------
# Text output
# --------------------------------------------------------------------------------------------


def _lost_cell(row: dict[str, Any]) -> str:
    lost, runs = row.get("runs_lost"), row.get("runs")
    lo, hi = row.get("runs_lost_ci_low"), row.get("runs_lost_ci_high")
    if not isinstance(lost, float | int) or not isinstance(runs, int) or not np.isfinite(lost):
        return "-"
    text = f"{lost:.0f}/{runs} {lost / runs:.0%}"
    if isinstance(lo, float) and isinstance(hi, float):
        text += f" ({100 * lo:.0f}–{100 * hi:.0f}%)"
    return text


# (key, title, format); a format None means a custom cell.
_TRACKED_COLUMNS: tuple[tuple[str, str, str | None], ...] = (
    ("policy", "policy", "{}"),
    ("filter", "filter", "{}"),
    ("runs_lost", "runs lost (95% CI)", None),
    ("first_miss_median_step", "first miss k", "{:g}"),
    ("steps_tracked_mean", "steps tracked", "{:.1f}"),
    ("position_rmse_tracked_m", "tracked pos RMSE [m]", "{:.3f}"),
    ("velocity_rmse_tracked_mps", "tracked vel RMSE [m/s]", "{:.3f}"),
    ("input_rmse_tracked_mps2", "tracked input RMSE [m/s²]", "{:.3f}"),
    ("cost_mean_tracked", "tracked log det Σ", "{:.2f}"),
    ("position_error_median_m", "median pos err [m]", "{:.3f}"),
)
_ALL_RUNS_COLUMNS: tuple[tuple[str, str, str | None], ...] = (
    ("policy", "all runs, incl. lost", "{}"),
    ("position_rmse_m", "pos RMSE [m]", "{:.3f}"),
    ("velocity_rmse_mps", "vel RMSE [m/s]", "{:.3f}"),
    ("input_rmse_mps2", "input RMSE [m/s²]", "{:.3f}"),
    ("cost_mean", "mean log det Σ", "{:.2f}"),
    ("cost_final", "final log det Σ", "{:.2f}"),
    ("out_of_range_fraction", "out of range", "{:.1%}"),
    ("plan_median_ms", "plan median [ms]", "{:.2f}"),
    ("plan_p95_ms", "plan p95 [ms]", "{:.2f}"),
    ("nodes_expanded_mean", "nodes/step", "{:.0f}"),
    ("certificate_gap_median", "cert gap med", "{:.3g}"),
    ("certificate_gap_p90", "cert gap p90", "{:.3g}"),
    ("certified_optimal_fraction", "proved optimal", "{:.0%}"),
)
_TRACKED_NOTE = (
    "runs lost: from the first out-of-range measurement on (95% Wilson interval); first miss:"
    " median step over lost runs; steps tracked: mean number of steps 1..T before the first"
    " miss; tracked RMSE and log det Σ: pooled over the run-steps k = 1..T before the first"
    " miss (survivorship bias: read with the runs lost); median pos err: median over all runs"
    " at each step, mean over k = 1..T."
)
_ALL_RUNS_NOTE = (
    "all runs, incl. lost: means over k = 1..T of the per-step RMSE and mean over every run,"
    " including the steps after a loss, where the error no longer measures tracking; cert gap:"
    " planned cost minus the plan's certified lower bound on the optimum (an upper bound on its"
    " suboptimality), over all planning steps; proved optimal: plans with a gap below 1e-6."
)


def _cell(row: dict[str, Any], key: str, fmt: str | None) -> str:
    if fmt is None:
        return _lost_cell(row)
    value = row.get(key)
    if value is None or value == "" or (isinstance(value, float) and not np.isfinite(value)):
        return "-"
    return fmt.format(value)


def _aligned(
    rows: Sequence[dict[str, Any]], columns: Sequence[tuple[str, str, str | None]]
) -> list[str]:
    header = [title for _, title, _ in columns]
    body = [[_cell(row, key, fmt) for key, _, fmt in columns] for row in rows]
    widths = [max(len(h), *(len(r[j]) for r in body)) for j, h in enumerate(header)]
    return [
        "  ".join(
            c.rjust(w) if j else c.ljust(w)
            for j, (c, w) in enumerate(zip(cells, widths, strict=True))
        )
        for cells in (header, *body)
    ]


def _filter_groups(rows: Sequence[dict[str, Any]]) -> str:
    groups: dict[str, list[str]] = {}
    for row in rows:
        if row.get("filter"):
            groups.setdefault(str(row["filter"]), []).append(str(row["policy"]))
    if len(groups) < 2:
        return ""
    listed = "; ".join(f"{f}: {', '.join(ps)}" for f, ps in groups.items())
    return f"log det Σ is comparable only between policies with the same filter ({listed})."


def _wrapped(text: str, width: int = 100) -> list[str]:
    return textwrap.wrap(
        text,
        width=width,
        initial_indent="  ",
        subsequent_indent="    ",
        break_on_hyphens=False,
    )


def format_table(rows: Sequence[dict[str, Any]]) -> str:
    """The summary table as aligned plain text: the tracking block (losses, tracked-only
    errors, median error) and the all-runs block (incl. lost runs, and planning effort), each
    with a note on its definitions."""
    if not rows:
        return ""
    lines = _aligned(rows, _TRACKED_COLUMNS)
    lines += _wrapped(_TRACKED_NOTE)
    lines.append("")
    lines += _aligned(rows, _ALL_RUNS_COLUMNS)
    lines += _wrapped(_ALL_RUNS_NOTE)
    filters = _filter_groups(rows)
    if filters:
        lines += _wrapped(filters)
    return "\n".join(lines)


def format_claims(claims: Sequence[Claim]) -> str:
    """The paper-claims check as plain text: one line per claim, then its note indented."""
    lines = []
    for c in claims:
        verdict = "HOLDS" if c.holds else "DOES NOT HOLD"
        if c.steps_compared:
            lines.append(
                f"[{verdict}] {c.statement}: {c.proposed_mean:.3f} vs {c.baseline_mean:.3f}"
                f" (mean over the steps compared); better at {c.steps_holding}/"
                f"{c.steps_compared} steps; worst step k={c.worst_step}"
                f" (margin {c.worst_margin:+.3f})"
            )
        elif c.proposed_interval is not None or c.name == "runs_lost":
            lines.append(
                f"[{verdict}] {c.statement}: {c.proposed_mean:.1%} vs {c.baseline_mean:.1%}"
            )
        else:
            lines.append(f"[{verdict}] {c.statement}: no step to compare")
        if c.note:
            lines += _wrapped(c.note)
    return "\n".join(lines)
