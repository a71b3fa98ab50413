"""Metrics of a Monte-Carlo study: the per-policy curves and statistics of its dataset.

:func:`compute_metrics` reads an assembled study dataset
(:func:`infoacq.sim.dataset.assemble_dataset`) and returns per-policy, per-step curves
(:class:`StudyMetrics`), from which :func:`infoacq.sim.summary.summary_table` and
:func:`infoacq.sim.claims.paper_claims` derive the numbers of ``infoacq reproduce``; each
policy's filter comes from the dataset's ``filter`` coordinate. RMSE and ``log det Σ`` are
those of the paper (Section VI, Figure 1; step 0 is the common prior). A run is lost from
its first out-of-range measurement on, so every all-runs mean is reported next to the runs
lost (95 % Wilson interval), the statistics pooled over tracked run-steps, the median
position error and the re-acquisition statistics. ``log det Σ`` is comparable only between
policies with the same filter. The definitions in full: ``docs/guide/how-it-works.md``,
"The metrics of a study".
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import xarray as xr
from numpy.typing import NDArray

from .._validate import FloatArray
from ..errors import ConfigError
from .dataset import (
    FILTER_COORD,
    PER_TARGET,
    TARGET_DIM,
    recorded_layout,
    target_count,
)
from .stats import (
    masked_mean,
    mean_and_band,
    pooled_rmse,
    rmse,
    squared_error,
    time_stats,
    wilson_interval,
)
from .tracking import (
    Reacquisition,
    first_miss_step,
    median_first_miss,
    out_of_range_fraction,
    reacquisition_statistics,
    tracked_mask,
)

__all__ = [
    "CERTIFIED_OPTIMAL_GAP",
    "StudyMetrics",
    "certificate_statistics",
    "compute_metrics",
    "fold_targets",
    "tracking_plan_seconds",
]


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
        reacquisition: of the lost runs, the fraction re-acquired with its Wilson interval,
            and the detected steps
            (:func:`~infoacq.sim.tracking.reacquisition_statistics`; NaN without
            ``in_range``).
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
        targets: ``M``, the targets of each run. Every run–target pair is one *track*:
            the curves and loss statistics above pool the ``R · M`` tracks (``runs`` counts
            them, ``runs_lost`` counts the tracks lost, ``tracked_fraction`` is the fraction
            of targets kept; with one target the tracks are the runs), while the plan
            statistics (times, nodes, certificate) are the plans' own, one per run and step.
        per_target: with ``M > 1``, the metrics of each target alone (its ``R`` runs), in
            target order; empty with one target (whose metrics are these).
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
    reacquisition: Reacquisition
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
    targets: int = 1
    per_target: tuple[StudyMetrics, ...] = ()

    @property
    def targets_kept(self) -> FloatArray:
        """``(P,)`` the fraction of targets never lost (of the ``R · M`` tracks; of the
        runs with one target)."""
        return np.asarray(1.0 - self.runs_lost / self.runs, dtype=np.float64)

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


def _by_run_policy(ds: xr.Dataset, name: str) -> NDArray[Any]:
    if name not in ds:
        raise ConfigError(f"the study results lack the variable {name!r}; re-run the study")
    da = ds[name].transpose("run", "policy", ...)
    return np.asarray(da.values)


def _policy_filters(ds: xr.Dataset) -> tuple[str, ...]:
    """Each policy's filter, from the dataset's ``filter`` coordinate (``""`` if absent)."""
    if FILTER_COORD not in ds.coords:
        return tuple("" for _ in ds["policy"].values)
    return tuple(str(f) for f in ds[FILTER_COORD].values)


def fold_targets(ds: xr.Dataset) -> xr.Dataset:
    """A study as a study of its tracks, without a target axis: the target dimension
    (:data:`~infoacq.sim.dataset.TARGET_DIM`) of the per-target variables
    (:data:`~infoacq.sim.dataset.PER_TARGET`) folded into ``run`` (track ``r · M + t`` is
    target ``t`` of run ``r``), the other variables (the robot, the plans) repeated for
    every target of their run. With one target the tracks are the runs."""
    M, R = target_count(ds), int(ds.sizes["run"])
    data: dict[str, Any] = {}
    for name, da in ds.data_vars.items():
        if name in PER_TARGET:
            da = da.transpose("run", TARGET_DIM, ...)
            data[str(name)] = (
                ("run", *da.dims[2:]),
                np.asarray(da.values).reshape(R * M, *da.shape[2:]),
                da.attrs,
            )
        else:
            da = da.transpose("run", ...)
            data[str(name)] = (da.dims, np.repeat(np.asarray(da.values), M, axis=0), da.attrs)
    coords = {str(k): v for k, v in ds.coords.items() if not {"run", TARGET_DIM} & set(v.dims)}
    coords["run"] = np.arange(R * M)
    return xr.Dataset(data, coords=coords, attrs=ds.attrs)


def compute_metrics(
    ds: xr.Dataset,
    *,
    position: Sequence[int] | None = None,
    velocity: Sequence[int] | None = None,
    quantiles: tuple[float, float] = (0.1, 0.9),
) -> StudyMetrics:
    """All curves and per-policy statistics of an assembled study.

    The curves and losses are those of the tracks (:func:`fold_targets`: the runs, with one
    target), the plan statistics those of the plans; with several targets
    :attr:`StudyMetrics.per_target` holds each target's own metrics.

    Args:
        ds: the dataset of :func:`infoacq.sim.dataset.assemble_dataset` (or of
            :func:`infoacq.sim.store.load_results`).
        position: target-state indices of the position (default from the dataset's
            ``target_position_index`` attribute, else the paper target's:
            :func:`~infoacq.sim.dataset.recorded_layout`).
        velocity: target-state indices of the velocity (default ``target_velocity_index``,
            else the paper target's; empty for a target without one: the velocity errors
            are NaN).
        quantiles: the band of the cost curves.
    """
    M = target_count(ds)
    kw: dict[str, Any] = {"position": position, "velocity": velocity, "quantiles": quantiles}
    per = (
        tuple(_track_metrics(ds.isel({TARGET_DIM: t}, drop=True), ds, **kw) for t in range(M))
        if M > 1
        else ()
    )
    pooled = _track_metrics(fold_targets(ds), ds, **kw)
    return dataclasses.replace(pooled, targets=M, per_target=per)


def _track_metrics(
    ds: xr.Dataset,
    plans: xr.Dataset,
    *,
    position: Sequence[int] | None,
    velocity: Sequence[int] | None,
    quantiles: tuple[float, float],
) -> StudyMetrics:
    """:func:`compute_metrics` of the tracks ``ds`` (a study without a target axis), with
    the plan statistics of the study ``plans`` (one entry per plan)."""
    recorded_position, recorded_velocity = recorded_layout(ds)
    pos = recorded_position if position is None else tuple(position)
    vel = recorded_velocity if velocity is None else tuple(velocity)
    target = _by_run_policy(ds, "target")
    estimate = _by_run_policy(ds, "estimate")
    d_true = _by_run_policy(ds, "input_true")
    d_hat = _by_run_policy(ds, "input_estimate")
    logdet = _by_run_policy(ds, "logdet")
    cost_mean, cost_lo, cost_hi = mean_and_band(logdet, quantiles)
    n_runs, n_pol, n_steps = target.shape[:3]
    if "plan_seconds" in plans:
        plan_med, plan_p95 = time_stats(tracking_plan_seconds(plans))
    else:
        plan_med = plan_p95 = np.full(n_pol, np.nan)
    if "nodes_expanded" in plans:
        nodes = _by_run_policy(plans, "nodes_expanded").astype(np.float64)
        nodes_mean = nodes.mean(axis=(0, -1))
    else:
        nodes_mean = np.full(n_pol, np.nan)

    cert_gap, cert_optimal = certificate_statistics(plans, n_pol)

    unknown = np.full(n_pol, np.nan)
    if "in_range" in ds:
        in_range = _by_run_policy(ds, "in_range")
        oor = out_of_range_fraction(in_range)
        first = first_miss_step(in_range)
        lost = first < n_steps
        runs_lost = lost.sum(axis=0).astype(np.float64)
        lost_lo, lost_hi = wilson_interval(runs_lost, n_runs)
        first_median = median_first_miss(first, lost)
        steps_tracked = (first - 1).mean(axis=0).astype(np.float64)
        reacq = reacquisition_statistics(in_range)
    else:
        oor = unknown
        first = np.full((n_runs, n_pol), n_steps, dtype=np.int64)
        lost = np.zeros((n_runs, n_pol), dtype=bool)
        runs_lost = lost_lo = lost_hi = first_median = steps_tracked = unknown
        reacq = Reacquisition(lost, *(unknown,) * 7)
    # Without in_range nothing counts as tracked, so every tracked statistic is NaN.
    tracked = tracked_mask(first, n_steps) & ("in_range" in ds)
    tracked_runs = tracked.sum(axis=0).astype(np.float64)
    tracked_stage = tracked[..., 1:]
    sq_pos = squared_error(estimate, target, pos)

    def velocity_error(error: FloatArray) -> FloatArray:
        """NaN for a target without a velocity (no components to compare)."""
        return error if vel else np.full_like(error, np.nan)

    return StudyMetrics(
        policies=tuple(str(p) for p in ds["policy"].values),
        runs=int(n_runs),
        position_rmse=rmse(estimate, target, pos),
        velocity_rmse=velocity_error(rmse(estimate, target, vel)),
        input_rmse=rmse(d_hat, d_true),
        cost_mean=cost_mean,
        cost_lower=cost_lo,
        cost_upper=cost_hi,
        out_of_range=oor,
        plan_median=plan_med,
        plan_p95=plan_p95,
        nodes_mean=nodes_mean,
        quantiles=quantiles,
        filters=_policy_filters(ds),
        lost=lost,
        first_miss=first,
        runs_lost=runs_lost,
        lost_lower=lost_lo,
        lost_upper=lost_hi,
        first_miss_median=first_median,
        steps_tracked_mean=steps_tracked,
        reacquisition=reacq,
        tracked_runs=tracked_runs if "in_range" in ds else np.full_like(tracked_runs, np.nan),
        tracked_fraction=(tracked_runs / n_runs) if "in_range" in ds else tracked_runs * np.nan,
        position_rmse_tracked=rmse(estimate, target, pos, where=tracked),
        velocity_rmse_tracked=velocity_error(rmse(estimate, target, vel, where=tracked)),
        input_rmse_tracked=rmse(d_hat, d_true, where=tracked_stage),
        position_error_median=np.median(np.sqrt(sq_pos), axis=0),
        position_rmse_pooled=pooled_rmse(estimate[:, :, 1:], target[:, :, 1:], tracked_stage, pos),
        velocity_rmse_pooled=velocity_error(
            pooled_rmse(estimate[:, :, 1:], target[:, :, 1:], tracked_stage, vel)
        ),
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


def tracking_plan_seconds(ds: xr.Dataset) -> FloatArray:
    """``(R, P, T)`` plan times of the tracking plans, NaN at re-acquisition search steps
    (whose planned cost is NaN, :mod:`infoacq.sim.episode`), so that the fast search steps
    of a policy that lost the target do not flatter its plan-time statistics."""
    seconds = _by_run_policy(ds, "plan_seconds").astype(np.float64)
    if "planned_cost" in ds:
        seconds = np.where(np.isnan(_by_run_policy(ds, "planned_cost")), np.nan, seconds)
    return np.asarray(seconds, dtype=np.float64)
