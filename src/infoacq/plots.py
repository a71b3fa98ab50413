"""Figures of a Monte-Carlo study, after the paper's Figure 1 (Section VI).

(a) an example trajectory of each policy (target path, robot paths, clouds shaded grey,
initial robot positions marked by triangles); (b) the trajectory cost ``log det Σ_k`` over
time, mean over all runs with a quantile band; (c) the fraction of runs still tracked (before
their first out-of-range measurement) and the target position and velocity RMSE over time;
(d) unknown-input RMSE over time. The state RMSE is drawn over the runs still tracked at each
step (full lines) and over all runs, including lost ones (faint): after a loss the error is
arbitrary, and the tracked-only curve has a survivorship bias, so it always comes with the
tracked fraction (:mod:`infoacq.sim.tracking`). The input RMSE is drawn over the tracked runs
only: a lost filter predicts ``d̂ = 0``, so over all runs the policy that loses the target
most would look best between manoeuvres. :func:`save_figures` writes the combined figure
and each panel on its own, as PNG and PDF.

Figures are drawn on :class:`matplotlib.figure.Figure` objects (Agg rendering), never through
``pyplot``, so nothing here touches global matplotlib state or needs a display.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np
import xarray as xr
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.legend_handler import HandlerTuple
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch, Polygon, Rectangle, Wedge
from matplotlib.ticker import MaxNLocator, PercentFormatter

from ._atomic import atomic_path
from .errors import ConfigError
from .models.obstacle_map import ObstacleMap
from .sim.dataset import (
    TARGET_DIM,
    RobotDescription,
    WorldDescription,
    recorded_layout,
    target_count,
)
from .sim.metrics import StudyMetrics, compute_metrics

__all__ = [
    "FIGURES",
    "draw_field_of_view",
    "draw_obstacles",
    "figure_combined",
    "plot_cost",
    "plot_input_rmse",
    "plot_state_rmse",
    "plot_tracked",
    "plot_trajectory",
    "policy_color",
    "policy_style",
    "save_figures",
]

FIGURES = ("figure1", "trajectory", "cost", "tracked", "state_rmse", "input_rmse")
"""Names of the figures written by :func:`save_figures`."""

_COLORS = {
    "rvi": "#1f77b4",
    "greedy": "#d62728",
    "rvi-kalman": "#ff7f0e",
    "exhaustive": "#2ca02c",
    "anytime": "#9467bd",
}
_CYCLE = ("#8c564b", "#e377c2", "#17becf", "#bcbd22", "#7f7f7f")
_LABELS = {
    "rvi": "RVI",
    "greedy": "Greedy",
    "exhaustive": "Exhaustive",
    "anytime": "Anytime RVI",
    "rvi-kalman": "RVI, Kalman filter",
}


def policy_color(policy: str, index: int = 0) -> str:
    """A fixed colour per known policy (RVI blue, greedy red), else from a cycle."""
    return _COLORS.get(policy, _CYCLE[index % len(_CYCLE)])


_STYLES = {"rvi": "-", "greedy": "--"}
_STYLE_CYCLE = ("-.", ":", (0, (5, 1, 1, 1)), (0, (3, 1, 1, 1, 1, 1)))


def policy_style(policy: str, index: int = 0) -> Any:
    """A fixed line style per known policy (RVI solid, greedy dashed), else from a cycle, so
    that overlapping curves and paths stay distinguishable."""
    return _STYLES.get(policy, _STYLE_CYCLE[index % len(_STYLE_CYCLE)])


def _zorder(policy: str, index: int, base: float = 2.0) -> float:
    # Broken lines above solid ones, so that identical curves of two policies both show.
    return base + 0.1 * (policy_style(policy, index) != "-")


def _label(policy: str) -> str:
    return _LABELS.get(policy, policy)


def _draw_regions(ax: Axes, regions: Sequence[dict[str, Any]]) -> bool:
    drawn = False
    for i, r in enumerate(regions):
        label = "cloud" if i == 0 else None
        style: dict[str, Any] = {"facecolor": "0.8", "edgecolor": "0.6", "zorder": 0}
        if r.get("shape") == "rectangle":
            lo, hi = np.asarray(r["lower"], float), np.asarray(r["upper"], float)
            ax.add_patch(Rectangle(tuple(lo), *(hi - lo), label=label, **style))
            drawn = True
        elif r.get("shape") == "disc":
            ax.add_patch(Circle(tuple(r["center"]), float(r["radius"]), label=label, **style))
            drawn = True
    return drawn


#: How obstacles look: dark, under every path.
_OBSTACLE_COLOR = "0.25"


def draw_obstacles(ax: Axes, obstacles: ObstacleMap) -> bool:
    """Draw a map under the paths: the occupancy grid as an image over its extent (occupied
    cells dark, free cells transparent), polygons filled. Returns whether anything was drawn.
    """
    drawn = False
    extent = obstacles.grid_extent
    if obstacles.grid is not None and extent is not None and obstacles.grid.any():
        rgba = np.zeros((*obstacles.grid.shape, 4))
        rgba[obstacles.grid] = (0.25, 0.25, 0.25, 1.0)
        ax.imshow(
            rgba, origin="lower", extent=extent, interpolation="nearest", zorder=0.5, aspect="auto"
        )
        ax.add_patch(
            Rectangle((extent[0], extent[2]), 0, 0, color=_OBSTACLE_COLOR, label="obstacle")
        )
        drawn = True
    for i, vertices in enumerate(obstacles.polygons):
        label = "obstacle" if i == 0 and not drawn else None
        ax.add_patch(
            Polygon(
                vertices,
                closed=True,
                facecolor=_OBSTACLE_COLOR,
                edgecolor="black",
                lw=0.5,
                zorder=0.5,
                label=label,
            )
        )
    return drawn or bool(obstacles.polygons)


_START_MARKER: dict[str, Any] = {"marker": "^", "color": "0.5", "mec": "black", "ms": 9}
"""The robot's start in panel (a) and in its legend: one marker, since a run's policies share
their start."""


def _draw_headings(ax: Axes, states: Any, heading: int, color: str) -> None:
    """Arrows along the robot's heading ``states[:, heading]`` at the positions
    ``states[:, :2]`` (the start and end of a path of a robot with a heading)."""
    theta = states[:, heading]
    ax.quiver(
        states[:, 0],
        states[:, 1],
        np.cos(theta),
        np.sin(theta),
        color=color,
        angles="xy",
        pivot="tail",
        scale=25,
        width=0.006,
        zorder=6,
    )


#: Colours of the targets' true paths in a several-target study (target 1 black as with one).
_TARGET_COLORS: tuple[str, ...] = (
    "black",
    "#7b3294",
    "#008837",
    "#a6611a",
    "#0571b0",
    "#e66101",
    "#878787",
    "#b2182b",
    "#4dac26",
    "#542788",
)
#: Line styles of the targets' true paths, one per round of :data:`_TARGET_COLORS`.
_TARGET_STYLES: tuple[str, ...] = ("-", "--", ":")


def _target_paths(ds: xr.Dataset, run: int) -> list[tuple[Any, Any]]:
    """Each target's true positions ``(T+1, 2)`` in run ``run`` (the state components the
    results record as the position) and its inputs ``(T, n_d)`` (None if not recorded), in
    target order (one pair for a one-target study)."""
    position = list(recorded_layout(ds)[0])
    sel = {"run": run, "policy": 0}
    target = ds["target"].isel(sel)
    inputs = ds["input_true"].isel(sel) if "input_true" in ds else None
    return [
        (
            np.asarray(target.isel({TARGET_DIM: t}).values)[:, position],
            None if inputs is None else np.asarray(inputs.isel({TARGET_DIM: t}).values),
        )
        for t in range(target_count(ds))
    ]


def _draw_target(ax: Axes, target: Any, inputs: Any, index: int, *, several: bool) -> None:
    """One target's true path, its start and its manoeuvres (labelled once per kind)."""
    color = _TARGET_COLORS[index % len(_TARGET_COLORS)]
    style = _TARGET_STYLES[index // len(_TARGET_COLORS) % len(_TARGET_STYLES)]
    name = f"target {index + 1}" if several else "target"
    ax.plot(target[:, 0], target[:, 1], color=color, ls=style, lw=1.6, label=name, zorder=3)
    ax.plot(
        *target[0],
        marker="o",
        color=color,
        ms=6,
        zorder=4,
        linestyle="none",
        label="target start" if index == 0 else None,
    )
    if inputs is None:
        return
    jumps = np.flatnonzero(np.linalg.norm(inputs, axis=-1) > 0)
    jumps = jumps[jumps + 1 < target.shape[0]]
    if jumps.size:
        ax.plot(
            target[jumps + 1, 0],
            target[jumps + 1, 1],
            "x",
            color=color,
            ms=7,
            mew=1.5,
            zorder=4,
            linestyle="none",
            label="manoeuvre" if index == 0 else None,
        )


def draw_field_of_view(
    ax: Axes,
    states: Any,
    heading: int,
    view: tuple[float, float, float],
    color: str,
    label: str | None = None,
) -> None:
    """The sensor's field of view at robot states ``(K, n_x)``: a wedge of the range annulus
    ``min_range..max_range`` centred on the heading ``states[:, heading]``, ``fov`` degrees
    wide (lightly shaded; what the map hides is not cut out)."""
    fov, far, near = view
    for i, x in enumerate(np.asarray(states, dtype=np.float64)):
        centre = np.degrees(x[heading])
        ax.add_patch(
            Wedge(
                (float(x[0]), float(x[1])),
                far,
                centre - fov / 2.0,
                centre + fov / 2.0,
                width=far - near,
                facecolor=color,
                edgecolor=color,
                alpha=0.12,
                lw=0.8,
                zorder=1,
                label=label if i == 0 else None,
            )
        )


def _drawn_view(robot: RobotDescription) -> tuple[float, float, float] | None:
    """``(field of view in degrees, max range, min range)`` of a robot's sensor, drawn at
    its heading: None without a heading, or when the sensor sees all round."""
    if robot.heading is None or robot.view is None:
        return None
    return (robot.view.field_of_view, robot.view.max_range, robot.view.min_range)


def plot_trajectory(ax: Axes, ds: xr.Dataset, run: int = 0) -> None:
    """Panel (a): target and robot paths of run ``run`` for every policy, over the clouds
    and the obstacles (:func:`draw_obstacles`) of the dataset's world
    (:class:`~infoacq.sim.dataset.WorldDescription`); for a robot with a heading arrows
    show it at the start and end of each path, and a sensor that sees less than all round
    its field of view there (:func:`draw_field_of_view`). Every target of a several-target
    study is drawn, each in its own colour; every robot of a team, its name at the end of
    the first policy's path.

    The legend goes to the right of the axes, so that it never hides a path.
    """
    if not 0 <= run < ds.sizes["run"]:
        raise ConfigError(f"run {run} is not in the study; pick 0..{ds.sizes['run'] - 1}")
    world = WorldDescription.from_attrs(ds.attrs)
    _draw_regions(ax, world.regions)
    draw_obstacles(ax, world.obstacles)
    policies = [str(p) for p in ds["policy"].values]
    paths = _target_paths(ds, run)
    for t, (target, inputs) in enumerate(paths):
        _draw_target(ax, target, inputs, t, several=len(paths) > 1)
    robots = world.robots
    word = "robot" if len(robots) == 1 else "team"
    views = [_drawn_view(robot) for robot in robots]
    first_view = next((r for r, view in enumerate(views) if view is not None), None)
    for i, policy in enumerate(policies):
        states = np.asarray(ds["robot"].isel(run=run, policy=i).values)
        color = policy_color(policy, i)
        for r, (robot, view) in enumerate(zip(robots, views, strict=True)):
            own = states[:, robot.offset :]
            if robot.heading is not None:
                index = robot.heading
                _draw_headings(ax, own[[0, -1]], index, color)
                if view is not None:  # at the end of the path (the start is shared)
                    label = "field of view" if i == 0 and r == first_view else None
                    draw_field_of_view(ax, own[[-1]], index, view, color, label)
                    if i == 0:
                        draw_field_of_view(ax, own[[0]], index, view, "0.5")
            ax.plot(
                own[:, 0],
                own[:, 1],
                color=color,
                lw=1.4,
                ls=policy_style(policy, i),
                label=f"{word} ({_label(policy)})" if r == 0 else None,
                zorder=_zorder(policy, i),
            )
            ax.plot(*own[0, :2], linestyle="none", zorder=5, **_START_MARKER)  # shared
            if i == 0 and len(robots) > 1:  # at the end of the path: starts are close
                ax.annotate(
                    robot.name,
                    (float(own[-1, 0]), float(own[-1, 1])),
                    xytext=(3, 3),
                    textcoords="offset points",
                    fontsize=7,
                    color=color,
                    zorder=6,
                )
    ax.plot([], [], linestyle="none", label=f"{word} start", **_START_MARKER)
    ax.set_xlabel("x position [m]")
    ax.set_ylabel("y position [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, fontsize=8)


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


def _title(ds: xr.Dataset) -> str:
    runs = int(ds.sizes["run"])
    steps = int(ds.sizes["step"]) - 1
    return f"{runs} Monte-Carlo run{'s' if runs != 1 else ''}, {steps} steps"


def figure_combined(ds: xr.Dataset, run: int = 0, metrics: StudyMetrics | None = None) -> Figure:
    """All panels in one figure (the layout of the paper's Figure 1, plus the fraction of runs
    tracked and the input RMSE)."""
    m = metrics if metrics is not None else compute_metrics(ds)
    fig = Figure(figsize=(12, 10.5), layout="constrained")
    outer = fig.add_gridspec(2, 2, height_ratios=(1.0, 1.3))
    ax_traj = fig.add_subplot(outer[0, 0])
    ax_cost = fig.add_subplot(outer[0, 1])
    inner = outer[1, 0].subgridspec(3, 1, height_ratios=(0.7, 1.0, 1.0), hspace=0.05)
    ax_track = fig.add_subplot(inner[0])
    ax_pos = fig.add_subplot(inner[1], sharex=ax_track)
    ax_vel = fig.add_subplot(inner[2], sharex=ax_track)
    ax_in = fig.add_subplot(outer[1, 1])
    plot_trajectory(ax_traj, ds, run)
    plot_cost(ax_cost, m)
    plot_tracked(ax_track, m, legend=False)
    plot_state_rmse(ax_pos, ax_vel, m)
    plot_input_rmse(ax_in, m)
    for ax in (ax_track, ax_pos):
        ax.tick_params(labelbottom=False)
        ax.set_xlabel("")
    ax_traj.set_title(f"(a) example trajectory (run {run})", loc="left")
    ax_cost.set_title("(b) trajectory cost (all runs, incl. lost)", loc="left")
    ax_track.set_title("(c) runs still tracked; target state RMSE", loc="left")
    scope = "runs still tracked" if m.has_tracking else "all runs"
    ax_in.set_title(f"(d) unknown-input RMSE ({scope})", loc="left")
    fig.suptitle(_title(ds))
    return fig


def _single(draw: str, ds: xr.Dataset, m: StudyMetrics, run: int) -> Figure:
    if draw == "state_rmse":
        fig = Figure(figsize=(6.4, 7.6), layout="constrained")
        ax_track, ax_pos, ax_vel = fig.subplots(
            3, 1, sharex=True, gridspec_kw={"height_ratios": (0.7, 1.0, 1.0)}
        )
        plot_tracked(ax_track, m, legend=False)
        plot_state_rmse(ax_pos, ax_vel, m)
        for ax in (ax_track, ax_pos):
            ax.set_xlabel("")
        ax_track.set_title(f"Target state RMSE ({_title(ds)})", loc="left")
        return fig
    fig = Figure(figsize=(6.4, 5.2 if draw == "trajectory" else 4.4), layout="constrained")
    ax = fig.add_subplot()
    if draw == "trajectory":
        plot_trajectory(ax, ds, run)
        ax.set_title(f"Example trajectory (run {run})", loc="left")
    elif draw == "cost":
        plot_cost(ax, m)
        ax.set_title(f"Trajectory cost, all runs incl. lost ({_title(ds)})", loc="left")
    elif draw == "tracked":
        plot_tracked(ax, m)
        ax.set_title(f"Runs still tracked ({_title(ds)})", loc="left")
    else:
        plot_input_rmse(ax, m)
        ax.set_title(f"Unknown-input RMSE ({_title(ds)})", loc="left")  # scope: y label
    return fig


def _save(fig: Figure, final: Path, fmt: str) -> None:
    with atomic_path(final) as tmp:
        fig.savefig(tmp, format=fmt, dpi=150)


def save_figures(
    ds: xr.Dataset,
    out_dir: str | os.PathLike[str],
    *,
    run: int = 0,
    formats: Sequence[str] = ("png", "pdf"),
) -> list[Path]:
    """Write the combined figure and each panel to ``out_dir`` in every format.

    Args:
        ds: an assembled study (:func:`infoacq.sim.store.load_results`).
        out_dir: destination folder (created if needed).
        run: the run shown as the example trajectory.
        formats: file formats (extensions) understood by matplotlib.

    Returns:
        The paths written, ``<name>.<format>`` for ``name`` in :data:`FIGURES`.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    m = compute_metrics(ds)
    written = []
    for name in FIGURES:
        fig = figure_combined(ds, run, m) if name == "figure1" else _single(name, ds, m, run)
        for fmt in formats:
            path = out / f"{name}.{fmt}"
            _save(fig, path, fmt)
            written.append(path)
    return written
