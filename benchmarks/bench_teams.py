"""Team plans: coordinate descent with the certificate against team size, and joint planning.

Robots with the paper's motion model and range sensor, spread around four constant-velocity
targets (random placements), horizon N = 5, Kalman filter, coordinate descent (one round,
each robot RVI ε = 0.1, δ = 1) with the certificate attached (``plan(...)``), for teams of
1, 2, 3, 4, 6 and 8 robots; the joint planner (RVI on the product of the control sets) at
2 robots for comparison. Issue 12's target: 4 robots, 4 targets, N = 5: **≤ 200 ms per
team plan**, growing linearly with the team (the slope of a least-squares line through the
medians).

Medians over placements (each planned :data:`REPEATS` times after a warm-up, its median
taken; a shared machine makes them slower, not faster). Run:
``python benchmarks/bench_teams.py`` (about two minutes); ``--figure team-plan-time.png``
also draws plan time against team size.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from infoacq.models import (
    RangeSensor,
    SpeedHeadingRobot,
    TeamRobot,
    TeamSensor,
    constant_velocity_target,
)
from infoacq.planning import PlanningProblem, TrackedTarget, plan

PLACEMENTS = 6
#: Plans of each placement by coordinate descent (their median is the placement's time).
REPEATS = 3
HORIZON = 5
TARGETS = 4
TARGET_MS = 200.0


def team_problem(robots: int, seed: int) -> PlanningProblem:
    """``robots`` paper robots 3–10 m around four targets placed in a 20 m square."""
    rng = np.random.default_rng(seed)
    team = TeamRobot(tuple(SpeedHeadingRobot() for _ in range(robots)))
    sensor = TeamSensor(team, tuple(RangeSensor() for _ in range(robots)))
    model = constant_velocity_target(1.0, 0.1)
    means = [np.array([*rng.uniform(-10, 10, 2), *rng.normal(0, 0.5, 2)]) for _ in range(TARGETS)]
    x0 = []
    for r in range(robots):
        c = means[r % TARGETS][:2]
        a, d = rng.uniform(-np.pi, np.pi), rng.uniform(3.0, 10.0)
        x0.append([c[0] + d * np.cos(a), c[1] + d * np.sin(a), 0.0, 0.0])
    return PlanningProblem(
        robot=team,
        x0=np.concatenate(x0),
        sensor=sensor,
        targets=[
            TrackedTarget(model, means[0], np.eye(4)),
            *[TrackedTarget(model, m, np.eye(4)) for m in means[1:]],
        ],
        horizon=HORIZON,
        filter="kalman",
    )


def plan_times(
    robots: int, method: str, **options: float
) -> tuple[list[float], list[float], float]:
    """Per placement, ms per team plan with the certificate and ms of the search alone
    (``Plan.stats.seconds``; medians of :data:`REPEATS` plans by coordinate descent, one
    joint plan), and the median nodes expanded."""
    problems = [team_problem(robots, seed) for seed in range(PLACEMENTS)]
    plan(problems[0], method, **options)  # warm up
    times, searches, nodes = [], [], []
    for p in problems:
        total, search = [], []
        for _ in range(REPEATS if method == "coordinate_descent" else 1):
            t0 = time.perf_counter()
            result = plan(p, method, **options)
            total.append(1e3 * (time.perf_counter() - t0))
            search.append(1e3 * result.stats.seconds)
        times.append(statistics.median(total))
        searches.append(statistics.median(search))
        nodes.append(result.stats.nodes_expanded)
    return times, searches, statistics.median(nodes)


def draw_figure(
    path: str,
    sizes: tuple[int, ...],
    times: list[list[float]],
    searches: list[list[float]],
    joint: list[float],
) -> None:
    """Plan time against team size: the medians over placements (and their range), the
    search alone, the least-squares line, and the joint planner at 2 robots."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    x = np.array(sizes, dtype=float)
    med = np.array([statistics.median(t) for t in times])
    lo, hi = np.array([min(t) for t in times]), np.array([max(t) for t in times])
    search = np.array([statistics.median(t) for t in searches])
    slope, intercept = np.polyfit(x, med, 1)
    fig, (ax, per) = plt.subplots(1, 2, figsize=(10, 4))
    ax.fill_between(x, lo, hi, color="C0", alpha=0.2, label="range over placements")
    ax.plot(x, med, "o-", color="C0", label="coordinate descent + certificate (median)")
    ax.plot(x, search, "s--", color="C1", label="its search alone (median)")
    ax.plot(
        x, slope * x + intercept, ":", color="0.3", label=f"least squares: {slope:.1f} ms/robot"
    )
    ax.axhline(TARGET_MS, color="C3", lw=0.8, label=f"target at 4 robots: {TARGET_MS:g} ms")
    ax.plot(
        [], [], " ", label=f"joint RVI, 2 robots: {statistics.median(joint):,.0f} ms (off scale)"
    )
    ax.set_ylim(0, 1.15 * max(float(hi.max()), TARGET_MS))
    ax.set_xlabel("robots in the team")
    ax.set_ylabel("ms per team plan")
    ax.set_xticks(x)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    per.plot(x, med / x, "o-", color="C0", label="coordinate descent + certificate")
    per.plot(x, search / x, "s--", color="C1", label="search alone")
    per.set_ylim(bottom=0)
    per.set_xlabel("robots in the team")
    per.set_ylabel("ms per robot (median / robots)")
    per.set_xticks(x)
    per.grid(True, alpha=0.3)
    per.legend(fontsize=7)
    fig.suptitle(
        f"Team plans: {TARGETS} targets, N = {HORIZON}, Kalman filter, {PLACEMENTS} placements"
    )
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    print(f"  figure: {path}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--figure", help="also draw plan time against team size to this PNG")
    args = parser.parse_args()
    print(
        f"{TARGETS} targets, N = {HORIZON}, Kalman filter, paper robots and range sensors,"
        f" {PLACEMENTS} placements, certificate on"
    )
    sizes = (1, 2, 3, 4, 6, 8)
    times, searches = [], []
    for robots in sizes:
        t, search, nodes = plan_times(robots, "coordinate_descent", epsilon=0.1, delta=1.0)
        times.append(t)
        searches.append(search)
        ms, per = statistics.median(t), statistics.median(t) / robots
        print(
            f"  coordinate descent, {robots} robot(s): median {ms:7.1f} ms ({per:5.1f} ms a"
            f" robot; search {statistics.median(search):6.1f} ms), {nodes:7.0f} nodes"
        )
    medians = np.array([statistics.median(t) for t in times])
    slope, intercept = np.polyfit(np.array(sizes, dtype=float), medians, 1)
    print(f"  least-squares line: {slope:.1f} ms per robot + {intercept:.1f} ms")
    growth = medians[-1] / sizes[-1] / medians[0]
    print(f"  ms a robot at {sizes[-1]} robots / at 1 robot: {growth:.2f}")
    joint, _, nodes = plan_times(2, "rvi", epsilon=0.1, delta=1.0)
    print(f"  joint RVI, 2 robots: median {statistics.median(joint):7.1f} ms, {nodes:7.0f} nodes")
    four = float(medians[sizes.index(4)])
    ok = "PASS" if four <= TARGET_MS else "FAIL"
    print(f"{ok}: 4 robots, {TARGETS} targets: {four:.1f} ms (target ≤ {TARGET_MS:g} ms)")
    if args.figure:
        draw_figure(args.figure, sizes, times, searches, joint)


if __name__ == "__main__":
    main()
