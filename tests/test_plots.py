"""Figures: legends agree with what they label and cover no data; the input-RMSE panel is
over the runs still tracked."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import to_rgba
from matplotlib.figure import Figure

from infoacq.plots import figure_combined, plot_cost, plot_input_rmse, plot_trajectory
from infoacq.sim.dataset import TARGET_DIM
from infoacq.sim.metrics import compute_metrics
from infoacq.sim.store import load_results, write_dataset
from tests.helpers import LOST, lost_study


def test_the_robot_start_marker_has_the_colour_of_its_legend_entry() -> None:
    ax = Figure().add_subplot()
    plot_trajectory(ax, lost_study(), run=0)
    starts = [line for line in ax.get_lines() if line.get_marker() == "^"]
    entry = next(
        h for h, t in zip(*ax.get_legend_handles_labels(), strict=True) if t == "robot start"
    )
    assert len(starts) == 3  # one per policy (at their shared start) and the legend entry
    for line in starts:
        assert to_rgba(line.get_color()) == to_rgba(entry.get_color())
        assert to_rgba(line.get_markeredgecolor()) == to_rgba(entry.get_markeredgecolor())


def test_the_cost_legend_covers_no_curve() -> None:
    fig = Figure(layout="constrained")
    ax = fig.add_subplot()
    plot_cost(ax, compute_metrics(lost_study()))
    renderer = FigureCanvasAgg(fig).get_renderer()
    fig.draw(renderer)
    legend = ax.get_legend().get_window_extent(renderer)
    axes = ax.get_window_extent(renderer)
    assert legend.y1 <= axes.y0  # below the axes, so over no data


def test_the_input_rmse_panel_is_over_tracked_runs_only() -> None:
    m = compute_metrics(lost_study())
    ax = Figure().add_subplot()
    plot_input_rmse(ax, m)
    lines = ax.get_lines()
    assert len(lines) == 2  # one curve per policy, no all-runs curve
    for i, line in enumerate(lines):
        np.testing.assert_allclose(line.get_ydata(), m.input_rmse_tracked[i])
        assert np.nanmax(line.get_ydata()) < LOST  # a lost run's error never enters
    assert "runs still tracked" in ax.get_ylabel()
    titles = [a.get_title(loc="left") for a in figure_combined(lost_study(), metrics=m).axes]
    assert "(d) unknown-input RMSE (runs still tracked)" in titles
    # Without tracking data the curves are over all runs, and the label says so.
    untracked = compute_metrics(lost_study().drop_vars("in_range"))
    ax = Figure().add_subplot()
    plot_input_rmse(ax, untracked)
    np.testing.assert_allclose(ax.get_lines()[0].get_ydata(), untracked.input_rmse[0])
    assert "all runs" in ax.get_ylabel()


def test_a_robot_with_a_heading_gets_arrows_at_the_start_and_end_of_its_paths() -> None:
    from matplotlib.quiver import Quiver

    ds = lost_study()
    ax = Figure().add_subplot()
    plot_trajectory(ax, ds, run=0)
    assert not [c for c in ax.collections if isinstance(c, Quiver)]  # no heading: no arrows
    # The same paths as a robot whose state index 2 is its heading.
    ds = ds.assign_attrs(robot_heading_index=2)
    ax = Figure().add_subplot()
    plot_trajectory(ax, ds, run=0)
    arrows = [c for c in ax.collections if isinstance(c, Quiver)]
    assert len(arrows) == ds.sizes["policy"]
    for i, q in enumerate(arrows):
        states = ds["robot"].isel(run=0, policy=i).values[[0, -1]]
        np.testing.assert_allclose(q.get_offsets(), states[:, :2])
        theta = states[:, 2]
        np.testing.assert_allclose(np.arctan2(q.V, q.U), np.arctan2(np.sin(theta), np.cos(theta)))


def _drawn(fig: Figure) -> list[list[tuple[str, Any]]]:
    """Every axis's lines (label and data) and legend entries."""
    out = []
    for ax in fig.axes:
        legend = ax.get_legend()
        entries = [t.get_text() for t in legend.get_texts()] if legend is not None else []
        lines = [(str(ln.get_label()), np.asarray(ln.get_xydata())) for ln in ax.get_lines()]
        out.append([("legend", entries), *lines])
    return out


def test_a_results_file_without_the_target_axis_draws_the_figures_of_the_new_layout(
    tmp_path: Path,
) -> None:
    new = lost_study()
    new["target"].values[:, :, :, 0, 0] = np.arange(5.0)  # a target that moves
    new["input_true"].values[:, :, 2, 0, 0] = 1.0  # and manoeuvres once
    write_dataset(new.isel({TARGET_DIM: 0}, drop=True), tmp_path / "results.nc")  # as before
    old = load_results(tmp_path)
    drawn, expected = _drawn(figure_combined(old)), _drawn(figure_combined(new))
    assert len(drawn) == len(expected)
    for got, want in zip(drawn, expected, strict=True):
        assert [label for label, _ in got] == [label for label, _ in want]
        for (label, a), (_, b) in zip(got, want, strict=True):
            np.testing.assert_array_equal(np.asarray(a), np.asarray(b), err_msg=label)
    trajectory = dict(drawn[0][1:])  # panel (a): the one target is "target", not "target 1"
    np.testing.assert_array_equal(trajectory["target"][:, 0], np.arange(5.0))
    assert "target 1" not in drawn[0][0][1] and "manoeuvre" in drawn[0][0][1]
