"""Team plans: coordinate descent with the certificate against team size, and joint planning.

Robots with the paper's motion model and range sensor, spread around four constant-velocity
targets (random placements), horizon N = 5, Kalman filter, coordinate descent (one round,
each robot RVI ε = 0.1, δ = 1) with the certificate attached (``plan(...)``), for teams of
1, 2, 4 and 8 robots; the joint planner (RVI on the product of the control sets) at 2 robots
for comparison. Issue 12's target: 4 robots, 4 targets, N = 5: **≤ 200 ms per team plan**,
growing linearly with the team (the slope of a least-squares line through the medians).

Medians over placements (each planned once after a warm-up; a shared machine makes them
slower, not faster). Run: ``python benchmarks/bench_teams.py`` (about a minute).
"""

from __future__ import annotations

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
        team,
        np.concatenate(x0),
        model,
        sensor,
        np.eye(4),
        means[0],
        HORIZON,
        filter="kalman",
        other_targets=[TrackedTarget(model, m, np.eye(4)) for m in means[1:]],
    )


def median_ms(robots: int, method: str, **options: float) -> tuple[float, float]:
    """Median ms per team plan (with the certificate) and median nodes expanded."""
    problems = [team_problem(robots, seed) for seed in range(PLACEMENTS)]
    plan(problems[0], method, **options)  # warm up
    times, nodes = [], []
    for p in problems:
        t0 = time.perf_counter()
        result = plan(p, method, **options)
        times.append(1e3 * (time.perf_counter() - t0))
        nodes.append(result.stats.nodes_expanded)
    return statistics.median(times), statistics.median(nodes)


def main() -> None:
    print(
        f"{TARGETS} targets, N = {HORIZON}, Kalman filter, paper robots and range sensors,"
        f" {PLACEMENTS} placements, certificate on"
    )
    sizes = (1, 2, 4, 8)
    medians = []
    for robots in sizes:
        ms, nodes = median_ms(robots, "coordinate_descent", epsilon=0.1, delta=1.0)
        medians.append(ms)
        print(f"  coordinate descent, {robots} robot(s): median {ms:7.1f} ms, {nodes:7.0f} nodes")
    slope, intercept = np.polyfit(np.array(sizes, dtype=float), np.array(medians), 1)
    print(f"  least-squares line: {slope:.1f} ms per robot + {intercept:.1f} ms")
    ms, nodes = median_ms(2, "rvi", epsilon=0.1, delta=1.0)
    print(f"  joint RVI, 2 robots: median {ms:7.1f} ms, {nodes:7.0f} nodes")
    four = medians[sizes.index(4)]
    ok = "PASS" if four <= TARGET_MS else "FAIL"
    print(f"{ok}: 4 robots, {TARGETS} targets: {four:.1f} ms (target ≤ {TARGET_MS:g} ms)")


if __name__ == "__main__":
    main()
