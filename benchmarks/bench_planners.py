"""Planners side by side on the paper's scenario (Section VI): time, nodes, cost gap.

Scenario: constant-velocity target (τ = 1, q = 0.1) at the origin moving at 1 m/s along x,
Σ0 = I; the paper's robot (speeds {0, 1, 2}, headings {0, ±π/2, π}, half speed in clouds);
RangeSensor with C = I₄, r0 = 0.1, r_slope = 0.05, cloud factor 10, max range 20 m and two
clouds; the robot starts 2–6 m from the target (seeded random start states).

For every planner and horizon N it prints the median and 90th-percentile wall time of a plan
over start states (each start's time is the median of ``--repeats`` runs), the median CPU
time of this process (less sensitive to other load on a shared machine), the median number
of nodes expanded, and the median and maximum cost gap to the optimum (log det) and the
share of start states within 0.05 of it. The optimum is exhaustive search's where it runs
(N <= 6) and otherwise RVI's with ε = δ = 0, which prunes only provably dominated nodes and
so is exact too (the tests check it against exhaustive search and brute force); the ``ref``
column says which. Then it checks the project's speed targets.

Usage::

    python benchmarks/bench_planners.py [--starts 24] [--repeats 3] [--horizons 1,3,5,8,12]
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from infoacq.models import Disc, RangeSensor, Regions, SpeedHeadingRobot, constant_velocity_target
from infoacq.planning import (
    Plan,
    PlanningProblem,
    TrackedTarget,
    anytime,
    exhaustive,
    greedy,
    rvi,
    tree_size,
)

CLOUDS = Regions((Disc(np.array([5.0, 1.0]), 2.0), Disc(np.array([-2.0, -3.0]), 1.5)))
EXHAUSTIVE_MAX_NODES = 700_000  # N <= 6 with 9 distinct controls

PLANNERS: dict[str, Callable[[PlanningProblem], Plan]] = {
    "greedy": greedy,
    "exhaustive": exhaustive,
    "rvi(0.1,1)": lambda p: rvi(p, epsilon=0.1, delta=1.0),
    "rvi(0.1,0)": lambda p: rvi(p, epsilon=0.1, delta=0.0),
    "rvi(0,0)": lambda p: rvi(p, epsilon=0.0, delta=0.0),
    "anytime": lambda p: anytime(p, node_budget=100_000),
}
REFERENCE_FALLBACK = "rvi(0,0)"  # exact (equals exhaustive up to the test's tolerance)


def scenario(x0: np.ndarray, N: int) -> PlanningProblem:
    """The paper's scenario from robot state ``x0`` with horizon ``N``."""
    return PlanningProblem(
        robot=SpeedHeadingRobot(slow_regions=CLOUDS),
        x0=x0,
        sensor=RangeSensor(r0=0.1, r_slope=0.05, cloud_factor=10.0, max_range=20.0, clouds=CLOUDS),
        targets=[
            TrackedTarget(
                constant_velocity_target(1.0, 0.1), np.array([0.0, 0.0, 1.0, 0.0]), np.eye(4)
            )
        ],
        horizon=N,
    )


def start_states(count: int, seed: int = 0) -> list[np.ndarray]:
    """Robot states 2–6 m from the target, at rest."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        r, th = rng.uniform(2.0, 6.0), rng.uniform(-math.pi, math.pi)
        out.append(np.array([r * math.cos(th), r * math.sin(th), 0.0, 0.0]))
    return out


def timed(
    fn: Callable[[PlanningProblem], Plan], p: PlanningProblem, repeats: int
) -> tuple[float, float, Plan]:
    """Median wall time and median CPU time of this process over ``repeats`` runs."""
    wall, cpu = [], []
    plan = None
    for _ in range(repeats):
        t, c = time.perf_counter(), time.process_time()
        plan = fn(p)
        wall.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    assert plan is not None
    return statistics.median(wall), statistics.median(cpu), plan


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--starts", type=int, default=24)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--horizons", default="1,3,5,8,12")
    args = ap.parse_args()
    horizons = [int(h) for h in args.horizons.split(",")]
    starts = start_states(args.starts)

    # Warm-up: numba kernels (compiled or loaded from cache) and imports.
    for fn in PLANNERS.values():
        fn(scenario(starts[0], 3))

    print(f"load average at start: {os.getloadavg()[0]:.2f} (2 cores shared)")
    print(f"{args.starts} start states, {args.repeats} repeats each\n")
    header = (
        f"{'planner':<12} {'N':>3} {'median ms':>10} {'p90 ms':>8} {'cpu ms':>8} {'nodes':>9}"
        f" {'gap med':>9} {'gap max':>9} {'<=0.05':>7}  ref"
    )
    print(header)
    print("-" * len(header))
    results: dict[tuple[str, int], dict[str, Any]] = {}
    for N in horizons:
        feasible = tree_size(9, N) <= EXHAUSTIVE_MAX_NODES
        ref_name = "exhaustive" if feasible else REFERENCE_FALLBACK
        order = [ref_name] + [name for name in PLANNERS if name != ref_name]
        optimum: list[float] = []
        rows = {}
        for name in order:
            fn = PLANNERS[name]
            if name == "exhaustive" and not feasible:
                rows[name] = f"{name:<12} {N:>3}  skipped: {tree_size(9, N):,} nodes"
                continue
            times, cpus, nodes, costs = [], [], [], []
            for x0 in starts:
                t, c, plan = timed(fn, scenario(x0, N), args.repeats)
                times.append(t)
                cpus.append(c)
                nodes.append(plan.stats.nodes_expanded)
                costs.append(plan.cost)
            if name == ref_name:
                optimum = costs
            gaps = np.array(costs) - np.array(optimum)
            row: dict[str, Any] = {
                "median_ms": 1e3 * statistics.median(times),
                "p90_ms": 1e3 * float(np.quantile(times, 0.9)),
                "cpu_ms": 1e3 * statistics.median(cpus),
                "nodes": statistics.median(nodes),
                "gap_median": float(np.median(gaps)),
                "gap_max": float(gaps.max()),
                "within": float(np.mean(gaps <= 0.05)),
            }
            results[(name, N)] = row
            rows[name] = (
                f"{name:<12} {N:>3} {row['median_ms']:>10.2f} {row['p90_ms']:>8.2f}"
                f" {row['cpu_ms']:>8.2f}"
                f" {row['nodes']:>9,.0f} {row['gap_median']:>9.4f} {row['gap_max']:>9.4f}"
                f" {100 * row['within']:>6.0f}%  {'exh' if feasible else 'rvi0'}"
            )
        for name in PLANNERS:
            print(rows[name])
        print()

    print("targets:")

    def check(label: str, key: tuple[str, int], ok: Callable[[dict[str, Any]], bool]) -> None:
        row = results.get(key)
        verdict = "not run" if row is None else ("met" if ok(row) else "NOT met")
        print(f"  {label:<62} {verdict}")

    check(
        "rvi(0.1,1) N=5: median <= 5 ms (wall)",
        ("rvi(0.1,1)", 5),
        lambda r: r["median_ms"] <= 5.0,
    )
    check(
        "rvi(0.1,1) N=5: median <= 5 ms (CPU)",
        ("rvi(0.1,1)", 5),
        lambda r: r["cpu_ms"] <= 5.0,
    )
    check(
        "rvi(0.1,1) N=5: within 0.05 of optimum on >= 95% of starts",
        ("rvi(0.1,1)", 5),
        lambda r: r.get("within", 0.0) >= 0.95,
    )
    check(
        "exhaustive N=5: median <= 100 ms (wall)",
        ("exhaustive", 5),
        lambda r: r["median_ms"] <= 100,
    )
    check("exhaustive N=5: median <= 100 ms (CPU)", ("exhaustive", 5), lambda r: r["cpu_ms"] <= 100)
    check(
        "rvi(0.1,1) N=12: median < 100 ms (wall)",
        ("rvi(0.1,1)", 12),
        lambda r: r["median_ms"] < 100,
    )
    check("rvi(0.1,1) N=12: median < 100 ms (CPU)", ("rvi(0.1,1)", 12), lambda r: r["cpu_ms"] < 100)


if __name__ == "__main__":
    main()
