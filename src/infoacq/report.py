"""Plain-text reports of a study: the summary table and the paper-claims check.

This module holds infoacq's one table renderer, :func:`render_table`; :func:`format_table`
prints the rows of :func:`infoacq.sim.summary.summary_table` with it, :func:`format_claims`
the checks of :func:`infoacq.sim.claims.paper_claims`.
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Sequence
from typing import Any

import numpy as np

from .errors import ConfigError
from .sim.claims import Claim
from .sim.reference import REFERENCE_FILTERS
from .sim.summary import reference_key
from .theory.evidence import VerifyReport

__all__ = ["format_claims", "format_table", "format_value", "format_verify_table", "render_table"]


def _proportion_cell(row: dict[str, Any], count: str, trials: str, low: str, high: str) -> str:
    """``"x/n p% (lo–hi%)"`` from a row's count, trials and interval; ``-`` if unknown."""
    x, n = row.get(count), row.get(trials)
    lo, hi = row.get(low), row.get(high)
    if not (isinstance(x, float | int) and isinstance(n, float | int)):
        return "-"
    if not (np.isfinite(x) and np.isfinite(n) and n > 0):
        return "-"
    text = f"{x:.0f}/{n:.0f} {x / n:.0%}"
    if isinstance(lo, float) and isinstance(hi, float) and np.isfinite(lo) and np.isfinite(hi):
        text += f" ({100 * lo:.0f}–{100 * hi:.0f}%)"
    return text


#: The cells made from several columns of a row, by the key of their column.
_PROPORTION_CELLS: dict[str, tuple[str, str, str, str]] = {
    "runs_lost": ("runs_lost", "runs", "runs_lost_ci_low", "runs_lost_ci_high"),
    "runs_reacquired": (
        "runs_reacquired",
        "runs_lost",
        "reacquired_ci_low",
        "reacquired_ci_high",
    ),
}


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
_REACQUISITION_COLUMNS: tuple[tuple[str, str, str | None], ...] = (
    ("policy", "re-acquisition", "{}"),
    ("runs_reacquired", "lost runs re-acquired (95% CI)", None),
    ("steps_detected_mean", "steps detected", "{:.1f}"),
    ("steps_detected_after_loss_mean", "detected after loss", "{:.1f}"),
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
_REFERENCE_NOTE = (
    "re-scored by one filter: each policy's robot path scored by the reference filter's"
    " covariance recursion along the true measurement noise (R at the true target positions),"
    " from the common prior, over each run's window: the steps k = 1..w before any policy's"
    " first miss (the same steps for every policy; {runs} runs with w >= 1). Mean: mean over"
    " runs of the window's mean log det Σ; final: of its value at k = w; 95% Student-t"
    " interval of the mean over runs. Unlike the own filter's log det Σ this is comparable"
    " across policies with different filters."
)


def _known(value: Any) -> bool:
    return not (
        value is None or value == "" or (isinstance(value, float) and not np.isfinite(value))
    )


def _interval_cell(row: dict[str, Any], key: str) -> str:
    """``mean [low, high]`` of the columns ``key``, ``key_ci_low`` and ``key_ci_high``."""
    mean, lo, hi = (row.get(key + suffix) for suffix in ("", "_ci_low", "_ci_high"))
    if not _known(mean):
        return "-"
    if not (_known(lo) and _known(hi)):
        return f"{mean:.2f}"
    return f"{mean:.2f} [{lo:.2f}, {hi:.2f}]"


def _window_cell(row: dict[str, Any]) -> str:
    mean = row.get("reference_window_steps_mean")
    lo, hi = row.get("reference_window_steps_min"), row.get("reference_window_steps_max")
    if not _known(mean):
        return "-"
    return f"{mean:.1f} ({lo:g}–{hi:g})"


_REACQUISITION_NOTE = (
    "lost runs re-acquired: lost runs with an in-range measurement after the first miss, of"
    " the runs lost (95% Wilson interval); steps detected: in-range measurements per run, mean"
    " over all runs; detected after loss: in-range measurements after the first miss, mean"
    " over the lost runs."
)


def _cell(row: dict[str, Any], key: str, fmt: str | None) -> str:
    if fmt is None:
        if key in _PROPORTION_CELLS:
            return _proportion_cell(row, *_PROPORTION_CELLS[key])
        if key == "reference_window_steps_mean":
            return _window_cell(row)
        return _interval_cell(row, key)
    value = row.get(key)
    if not _known(value):
        return "-"
    return fmt.format(value)


def _reference_columns(rows: Sequence[dict[str, Any]]) -> list[tuple[str, str, str | None]]:
    """The re-scoring block's columns for the reference filters the rows carry (none for
    summaries without them)."""
    present = [f for f in REFERENCE_FILTERS if any(reference_key(f, "mean") in r for r in rows)]
    if not present:
        return []
    columns: list[tuple[str, str, str | None]] = [
        ("policy", "re-scored by one filter", "{}"),
        ("filter", "own filter", "{}"),
        ("reference_window_steps_mean", "window steps (min–max)", None),
    ]
    for f in present:
        columns += [
            (reference_key(f, "mean"), f"{f}: mean log det Σ (95% CI)", None),
            (reference_key(f, "final"), f"{f}: final log det Σ (95% CI)", None),
        ]
    return columns


def render_table(header: Sequence[str], body: Sequence[Sequence[str]]) -> list[str]:
    """A plain-text table: one line per row, columns separated by two spaces, the first
    column left-aligned and the others right-aligned, each as wide as its widest cell.

    Args:
        header: the column titles.
        body: the rows' cells (already formatted), each as long as ``header``.

    Returns:
        The header line, then one line per row (no trailing newline).
    """
    if any(len(row) != len(header) for row in body):
        raise ConfigError(f"every table row needs {len(header)} cells, one per column title")
    widths = [max(len(h), *(len(r[j]) for r in body)) for j, h in enumerate(header)]
    return [
        "  ".join(
            c.rjust(w) if j else c.ljust(w)
            for j, (c, w) in enumerate(zip(cells, widths, strict=True))
        )
        for cells in (header, *body)
    ]


def _aligned(
    rows: Sequence[dict[str, Any]], columns: Sequence[tuple[str, str, str | None]]
) -> list[str]:
    header = [title for _, title, _ in columns]
    return render_table(header, [[_cell(row, key, fmt) for key, _, fmt in columns] for row in rows])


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


_TARGETS_NOTE = (
    "several targets: each run and target is one track, and the blocks above pool the"
    " {tracks} tracks ({runs} runs × {targets} targets; 'runs lost' counts tracks lost);"
    " targets kept: tracks never lost; per target: runs lost, tracked position RMSE [m] and"
    " mean log det Σ of that target's own runs."
)


def _target_columns(rows: Sequence[dict[str, Any]]) -> list[tuple[str, str, str | None]]:
    """The several-target block: targets kept, then each target's columns."""
    targets = int(rows[0].get("targets", 1))
    columns: list[tuple[str, str, str | None]] = [
        ("policy", "targets", "{}"),
        ("targets_kept_fraction", "targets kept", "{:.0%}"),
    ]
    for t in range(1, targets + 1):
        columns += [
            (f"target{t}_runs_lost", f"t{t} lost", "{}"),
            (f"target{t}_position_rmse_tracked_m", f"t{t} pos RMSE", "{:.3f}"),
            (f"target{t}_cost_mean", f"t{t} log det Σ", "{:.2f}"),
        ]
    return columns


def format_table(rows: Sequence[dict[str, Any]]) -> str:
    """The summary table as aligned plain text: the tracking block (losses, tracked-only
    errors, median error), the all-runs block (incl. lost runs, and planning effort) and the
    re-acquisition block (lost runs found again, detected steps), each with a note on its
    definitions."""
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
    lines.append("")
    lines += _aligned(rows, _REACQUISITION_COLUMNS)
    lines += _wrapped(_REACQUISITION_NOTE)
    reference = _reference_columns(rows)
    if reference:
        lines.append("")
        lines += _aligned(rows, reference)
        lines += _wrapped(_REFERENCE_NOTE.format(runs=rows[0].get("reference_window_runs")))
    targets = int(rows[0].get("targets", 1))
    if targets > 1:
        tracks = int(rows[0]["runs"])
        lines.append("")
        lines += _aligned(rows, _target_columns(rows))
        note = _TARGETS_NOTE.format(tracks=tracks, runs=tracks // targets, targets=targets)
        lines += _wrapped(note)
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


# --------------------------------------------------------------------------------------------
# infoacq verify's report (plain text; the command line renders the same cells with rich)
# --------------------------------------------------------------------------------------------


def format_value(v: float) -> str:
    """A check's value as a table cell: 4 significant digits, ``—`` for ``nan``, ``±inf``."""
    if math.isnan(v):
        return "—"
    if math.isinf(v):
        return "+inf" if v > 0 else "-inf"
    return f"{v:.4g}"


def format_verify_table(report: VerifyReport) -> str:
    """The report as a plain-text table, followed by :attr:`VerifyReport.verdict`."""
    w = max(len(c.name) for c in report.checks)
    s = max(len(c.status) for c in report.checks)
    lines = [f"{'check':<{w}}  {'status':<{s}}  {'value':>10}  evidence"]
    for c in report.checks:
        lines.append(f"{c.name:<{w}}  {c.status:<{s}}  {format_value(c.value):>10}  {c.evidence}")
    return "\n".join([*lines, report.verdict])
