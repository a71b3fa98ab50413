"""Panels (b)–(d) of a study's figures: curves over time, one per policy.

:func:`plot_cost` (``log det Σ_k``, mean and quantile band), :func:`plot_tracked` (the
fraction of runs still tracked), :func:`plot_state_rmse` (target position and velocity RMSE,
over the tracked runs and faintly over all runs) and :func:`plot_input_rmse` (unknown-input
RMSE over the tracked runs); why the curves are drawn over these runs: :mod:`infoacq.plots`.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from matplotlib.axes import Axes
from matplotlib.legend_handler import HandlerTuple
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.ticker import MaxNLocator, PercentFormatter

from ..sim.metrics import StudyMetrics
from .style import _label, _zorder, policy_color, policy_style

__all__ = ["plot_cost", "plot_input_rmse", "plot_state_rmse", "plot_tracked"]


def _policies(m: StudyMetrics) -> list[tuple[int, str, str]]:
    return [(i, p, policy_color(p, i)) for i, p in enumerate(m.policies)]


def _rmse_scale(ax: Axes, *curves: Any) -> None:
    """Linear from 0, or logarithmic when the curves span more than two decades (a lost
    target's RMSE would otherwise flatten every other curve to zero).

    The span is measured from the 5th percentile of the positive values, so that a few
    near-zero values (an input RMSE of a lost run between manoeuvres) do not switch it.
    """
    values = np.concatenate([np.ravel(np.asarray(c, dtype=np.float64)) for c in curves])
    positive = values[np.isfinite(values) & (values > 0)]
    if positive.size and positive.max() > 100.0 * np.percentile(positive, 5.0):
        ax.set_yscale("log")
    else:
        ax.set_ylim(bottom=0)


def _time_axis(ax: Axes) -> None:
    ax.set_xlabel("time step k")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.grid(True, alpha=0.3)


def plot_cost(ax: Axes, m: StudyMetrics) -> None:
    """Panel (b): ``log det Σ_k`` over time, mean over all runs (incl. lost ones) with the
    quantile band; the legend goes below the axes, so that it hides no curve."""
    steps = m.steps
    lo, hi = m.quantiles
    handles: list[Any] = []
    labels = []
    for i, policy, color in _policies(m):
        (line,) = ax.plot(
            steps,
            m.cost_mean[i],
            color=color,
            lw=1.6,
            ls=policy_style(policy, i),
            zorder=_zorder(policy, i),
        )
        ax.fill_between(steps, m.cost_lower[i], m.cost_upper[i], color=color, alpha=0.2, lw=0)
        handles.append((Patch(facecolor=color, alpha=0.2), line))
        labels.append(f"{_label(policy)}: mean, {lo:.0%}–{hi:.0%} of runs")
    ax.set_ylabel(r"cost $\log\det\Sigma_k$")
    _time_axis(ax)
    ax.legend(  # below the axes: inside, it would cover a curve's plateau
        handles,
        labels,
        handler_map={tuple: HandlerTuple(ndivide=1)},
        loc="upper center",
        bbox_to_anchor=(0.5, -0.14),
        fontsize=8,
        frameon=False,
    )


_FAINT = 0.35
"""Opacity of the all-runs (incl. lost) curves drawn behind the tracked-only ones."""


def _tracked_and_all(
    ax: Axes, x: Any, tracked: Any, all_runs: Any, policy: str, index: int, show: bool
) -> None:
    """One policy's error curve over the tracked runs (full) and over all runs (faint)."""
    color = policy_color(policy, index)
    style = policy_style(policy, index)
    zorder = _zorder(policy, index)
    if not show:  # losses unknown: only the all-runs curve, drawn in full
        ax.plot(x, all_runs, color=color, lw=1.6, ls=style, zorder=zorder)
        return
    ax.plot(x, all_runs, color=color, lw=1.0, ls=style, alpha=_FAINT, zorder=zorder - 0.5)
    ax.plot(x, tracked, color=color, lw=1.6, ls=style, zorder=zorder)


def _scope_key(
    ax: Axes, tracking: bool, loc: Literal["upper left", "upper right"] = "upper left"
) -> None:
    """The legend of the two kinds of curve (tracked runs, all runs incl. lost)."""
    if not tracking:
        return
    handles = [
        Line2D([], [], color="0.25", lw=1.6),
        Line2D([], [], color="0.25", lw=1.0, alpha=_FAINT),
    ]
    labels = ["runs still tracked", "all runs, incl. lost"]
    ax.legend(handles, labels, loc=loc, fontsize=8, framealpha=0.85)


def _policy_handles(m: StudyMetrics, suffix: dict[int, str] | None = None) -> list[Line2D]:
    return [
        Line2D(
            [],
            [],
            color=color,
            lw=1.6,
            ls=policy_style(policy, i),
            label=_label(policy) + (suffix or {}).get(i, ""),
        )
        for i, policy, color in _policies(m)
    ]


def plot_tracked(ax: Axes, m: StudyMetrics, legend: bool = True) -> None:
    """Panel: the fraction of runs still tracked (no out-of-range measurement yet) at each
    step, per policy; the right axis gives the number of runs. With several targets, of the
    tracks (run–target pairs): the fraction of targets kept."""
    steps = m.steps
    ax.set_ylabel("runs tracked" if m.targets == 1 else "targets kept")
    _time_axis(ax)
    ax.set_ylim(-0.03, 1.05)
    if not m.has_tracking:
        ax.text(
            0.5,
            0.5,
            "not recorded (no in_range)",
            ha="center",
            va="center",
            transform=ax.transAxes,
            color="0.4",
        )
        return
    for i, policy, color in _policies(m):
        ax.plot(
            steps,
            m.tracked_fraction[i],
            color=color,
            lw=1.6,
            ls=policy_style(policy, i),
            label=_label(policy),
            zorder=_zorder(policy, i),
            drawstyle="steps-mid",
        )
    ax.yaxis.set_major_formatter(PercentFormatter(1.0, decimals=0))
    runs = float(m.runs)

    def to_runs(f: Any) -> Any:
        return np.asarray(f, dtype=np.float64) * runs

    def to_fraction(n: Any) -> Any:
        return np.asarray(n, dtype=np.float64) / runs

    right = ax.secondary_yaxis("right", functions=(to_runs, to_fraction))
    right.set_ylabel(f"of {m.runs} runs" if m.targets == 1 else f"of {m.runs} tracks")
    right.yaxis.set_major_locator(MaxNLocator(nbins=5, integer=True))
    if legend:
        ax.legend(loc="lower left", fontsize=8, framealpha=0.85)


def plot_state_rmse(ax_position: Axes, ax_velocity: Axes, m: StudyMetrics) -> None:
    """Panel (c): target position RMSE [m] and velocity RMSE [m/s] over time: over the runs
    still tracked at each step (full lines; read with :func:`plot_tracked`, since lost runs
    drop out) and over all runs, incl. lost ones (faint)."""
    steps = m.steps
    tracking = m.has_tracking
    for i, policy, _ in _policies(m):
        _tracked_and_all(
            ax_position,
            steps,
            m.position_rmse_tracked[i],
            m.position_rmse[i],
            policy,
            i,
            tracking,
        )
        _tracked_and_all(
            ax_velocity,
            steps,
            m.velocity_rmse_tracked[i],
            m.velocity_rmse[i],
            policy,
            i,
            tracking,
        )
    ax_position.set_ylabel("position RMSE [m]")
    ax_velocity.set_ylabel("velocity RMSE [m/s]")
    for ax, curves in (
        (ax_position, (m.position_rmse, m.position_rmse_tracked)),
        (ax_velocity, (m.velocity_rmse, m.velocity_rmse_tracked)),
    ):
        _time_axis(ax)
        _rmse_scale(ax, *curves)
    ax_position.set_xlabel("")
    _scope_key(ax_position, tracking)
    ax_velocity.legend(handles=_policy_handles(m), loc="upper left", fontsize=8, framealpha=0.85)


def plot_input_rmse(ax: Axes, m: StudyMetrics) -> None:
    """Panel (d): RMSE of the unknown-input estimate over time, over the runs still tracked.

    Not over all runs: a filter that lost the target predicts ``d̂ = 0``, whose error is
    small between manoeuvres, so the policy that loses the target most would look best.
    Without tracking data (no ``in_range``) the curves are over all runs, and the y label
    says so.
    """
    stages = np.arange(m.input_rmse.shape[-1])
    curves = m.input_rmse_tracked if m.has_tracking else m.input_rmse
    missing: dict[int, str] = {}
    for i, policy, color in _policies(m):
        if not bool(np.any(np.isfinite(m.input_rmse[i]))):
            missing[i] = " (no input estimate)"
            continue
        ax.plot(
            stages,
            curves[i],
            color=color,
            lw=1.6,
            ls=policy_style(policy, i),
            zorder=_zorder(policy, i),
        )
    scope = "runs still tracked" if m.has_tracking else "all runs"
    ax.set_ylabel(f"input RMSE [m/s$^2$], {scope}")
    _time_axis(ax)
    ax.set_xlabel("time step k (input $d_k$)")
    _rmse_scale(ax, curves)
    ax.legend(handles=_policy_handles(m, missing), loc="upper left", fontsize=8, framealpha=0.85)
