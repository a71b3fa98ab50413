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
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass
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
    "format_claims",
    "format_table",
    "has_paper_pair",
    "mean_and_band",
    "out_of_range_fraction",
    "paper_claims",
    "rmse",
    "summary_table",
    "time_stats",
]


# --------------------------------------------------------------------------------------------
# Pure array functions
# --------------------------------------------------------------------------------------------


def rmse(
    estimate: ArrayLike, truth: ArrayLike, components: Sequence[int] | None = None
) -> FloatArray:
    """Root-mean-square error over runs of the Euclidean error of selected components.

    Args:
        estimate: ``(runs, ..., n)`` estimates.
        truth: ``(runs, ..., n)`` true values (same shape).
        components: indices of the last axis to include (default all).

    Returns:
        ``(...)``: ``sqrt(mean over runs of sum over components of (estimate - truth)²)``.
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
    return np.sqrt(np.mean(np.sum(err**2, axis=-1), axis=0))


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
    """Per-policy curves of a study (``P`` policies, steps ``k = 0..T``, stages ``0..T-1``).

    Attributes:
        policies: policy names.
        runs: number of Monte-Carlo runs.
        position_rmse: ``(P, T+1)`` target position RMSE [m].
        velocity_rmse: ``(P, T+1)`` target velocity RMSE [m/s].
        input_rmse: ``(P, T)`` unknown-input RMSE [m/s²] (NaN where undefined).
        cost_mean: ``(P, T+1)`` mean of ``log det Σ_k`` over runs.
        cost_lower: ``(P, T+1)`` lower quantile of ``log det Σ_k``.
        cost_upper: ``(P, T+1)`` upper quantile of ``log det Σ_k``.
        out_of_range: ``(P,)`` fraction of steps with the target out of range.
        plan_median: ``(P,)`` median planning time per step [s].
        plan_p95: ``(P,)`` 95th percentile of the planning time per step [s].
        nodes_mean: ``(P,)`` mean nodes expanded per planning step (NaN if not recorded).
        quantiles: the quantiles of the cost band.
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

    @property
    def steps(self) -> NDArray[np.intp]:
        """Time steps ``0..T``."""
        return np.arange(self.position_rmse.shape[-1])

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
    n_pol = target.shape[1]
    if "plan_seconds" in ds:
        plan_med, plan_p95 = time_stats(_by_run_policy(ds, "plan_seconds"))
    else:
        plan_med = plan_p95 = np.full(n_pol, np.nan)
    if "nodes_expanded" in ds:
        nodes = _by_run_policy(ds, "nodes_expanded").astype(np.float64)
        nodes_mean = nodes.mean(axis=(0, -1))
    else:
        nodes_mean = np.full(n_pol, np.nan)
    if "in_range" in ds:
        oor = out_of_range_fraction(_by_run_policy(ds, "in_range"))
    else:
        oor = np.full(n_pol, np.nan)
    return StudyMetrics(
        policies=tuple(str(p) for p in ds["policy"].values),
        runs=int(target.shape[0]),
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
    )


def _nanmean(x: FloatArray) -> float:
    finite = x[np.isfinite(x)]
    return float(finite.mean()) if finite.size else float("nan")


def summary_table(m: StudyMetrics) -> list[dict[str, Any]]:
    """One row per policy: means over steps 1..T of the RMSEs and cost, and run statistics.

    Columns: ``policy``, ``position_rmse_m``, ``velocity_rmse_mps``, ``input_rmse_mps2``,
    ``cost_mean`` (mean of ``log det Σ_k``), ``cost_final`` (at ``k = T``),
    ``out_of_range_fraction``, ``plan_median_ms``, ``plan_p95_ms``, ``nodes_expanded_mean``.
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
        steps_compared: number of steps compared.
        worst_step: the step where the proposed policy's advantage is smallest.
        worst_margin: baseline minus proposed at that step (negative: proposed is worse).
        proposed_mean: mean over steps 1..T of the proposed policy's curve.
        baseline_mean: the same for the baseline.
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

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def has_paper_pair(m: StudyMetrics, proposed: str = "rvi", baseline: str = "greedy") -> bool:
    """Whether the study has both policies the paper compares."""
    return proposed in m.policies and baseline in m.policies


def paper_claims(m: StudyMetrics, proposed: str = "rvi", baseline: str = "greedy") -> list[Claim]:
    """Check the two claims of the paper's Section VI on a study.

    1. "RVI incurs much less cost than the greedy policy": the mean over steps 1..T of the
       mean trajectory cost ``log det Σ_k`` is lower for ``proposed``; also reported: at how
       many steps its mean cost is lower.
    2. "For all time steps our algorithm more successfully tracks target evolution": the
       position RMSE of ``proposed`` is lower at every step 1..T; reported: the number of
       steps where it is, and the worst step.
    """
    a, b = m.index(proposed), m.index(baseline)
    claims = []
    n, total, worst, margin = compare_curves(m.cost_mean[a, 1:], m.cost_mean[b, 1:])
    pa, pb = _nanmean(m.cost_mean[a, 1:]), _nanmean(m.cost_mean[b, 1:])
    claims.append(
        Claim(
            name="cost",
            statement=f"{proposed} has lower mean cost log det Σ_k than {baseline}",
            holds=pa < pb,
            steps_holding=n,
            steps_compared=total,
            worst_step=worst + 1,
            worst_margin=margin,
            proposed_mean=pa,
            baseline_mean=pb,
        )
    )
    n, total, worst, margin = compare_curves(m.position_rmse[a, 1:], m.position_rmse[b, 1:])
    claims.append(
        Claim(
            name="position_rmse",
            statement=f"{proposed} has lower position RMSE than {baseline} at every step",
            holds=n == total,
            steps_holding=n,
            steps_compared=total,
            worst_step=worst + 1,
            worst_margin=margin,
            proposed_mean=_nanmean(m.position_rmse[a, 1:]),
            baseline_mean=_nanmean(m.position_rmse[b, 1:]),
        )
    )
    return claims


# --------------------------------------------------------------------------------------------
# Text output
# --------------------------------------------------------------------------------------------

_COLUMNS = (
    ("policy", "policy", "{}"),
    ("position_rmse_m", "pos RMSE [m]", "{:.3f}"),
    ("velocity_rmse_mps", "vel RMSE [m/s]", "{:.3f}"),
    ("input_rmse_mps2", "input RMSE [m/s²]", "{:.3f}"),
    ("cost_mean", "mean log det Σ", "{:.2f}"),
    ("cost_final", "final log det Σ", "{:.2f}"),
    ("out_of_range_fraction", "out of range", "{:.1%}"),
    ("plan_median_ms", "plan median [ms]", "{:.2f}"),
    ("plan_p95_ms", "plan p95 [ms]", "{:.2f}"),
    ("nodes_expanded_mean", "nodes/step", "{:.0f}"),
)


def format_table(rows: Sequence[dict[str, Any]]) -> str:
    """The summary table as aligned plain text."""
    header = [title for _, title, _ in _COLUMNS]
    body = []
    for row in rows:
        cells = []
        for key, _, fmt in _COLUMNS:
            value = row.get(key)
            if isinstance(value, float) and not np.isfinite(value):
                cells.append("-")
            else:
                cells.append(fmt.format(value))
        body.append(cells)
    widths = [max(len(h), *(len(r[j]) for r in body)) for j, h in enumerate(header)]
    lines = [
        "  ".join(
            h.rjust(w) if j else h.ljust(w)
            for j, (h, w) in enumerate(zip(header, widths, strict=True))
        )
    ]
    for cells in body:
        lines.append(
            "  ".join(
                c.rjust(w) if j else c.ljust(w)
                for j, (c, w) in enumerate(zip(cells, widths, strict=True))
            )
        )
    return "\n".join(lines)


def format_claims(claims: Sequence[Claim]) -> str:
    """The paper-claims check as plain text, one claim per line."""
    lines = []
    for c in claims:
        verdict = "HOLDS" if c.holds else "DOES NOT HOLD"
        lines.append(
            f"[{verdict}] {c.statement}: {c.proposed_mean:.3f} vs {c.baseline_mean:.3f}"
            f" (mean over steps); better at {c.steps_holding}/{c.steps_compared} steps;"
            f" worst step k={c.worst_step} (margin {c.worst_margin:+.3f})"
        )
    return "\n".join(lines)
