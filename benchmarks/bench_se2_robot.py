"""The SE(2) robot on a planner's path: ``step`` and ``swept_path`` over a layer of 2 000
states with the default 15 motion primitives, and RVI plans (ε = 0.1, with the certificate)
over N = 8 with the paper's range sensor from random poses.

Medians over repeated calls (single process; a shared machine makes them slower, not
faster). Run: ``python benchmarks/bench_se2_robot.py`` (about a minute).
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from infoacq.models import RangeSensor, SE2Robot, constant_velocity_target
from infoacq.planning import PlanningProblem, TrackedTarget, plan

LAYER = 2000
REPEATS = 50
PLANS = 8
HORIZON = 8


def _median_ms(call: Callable[[], Any], repeats: int = REPEATS) -> float:
    call()  # compile / warm up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        call()
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def main() -> None:
    robot = SE2Robot()
    m = len(robot.controls)
    x = np.random.default_rng(0).uniform(-10.0, 10.0, (LAYER, 3))
    print(
        f"step        {LAYER} states x {m} primitives: {_median_ms(lambda: robot.step(x)):.3f} ms"
    )
    P = robot.swept_path(x)[0].shape[-2]
    ms = _median_ms(lambda: robot.swept_path(x))
    print(f"swept_path  {LAYER} states x {m} primitives x {P} points: {ms:.3f} ms")
    rng = np.random.default_rng(1)
    target = constant_velocity_target(1.0, 0.1)
    y0 = np.array([0.0, 0.0, 1.0, 0.0])
    for delta in (1.0, 3.0):
        times, expanded = [], []
        for _ in range(PLANS):
            x0 = np.array([*rng.uniform(-8.0, 8.0, 2), rng.uniform(-np.pi, np.pi)])
            problem = PlanningProblem(
                robot=robot,
                x0=x0,
                sensor=RangeSensor(),
                targets=[TrackedTarget(target, y0, np.eye(4))],
                horizon=HORIZON,
            )
            options = {"epsilon": 0.1, "delta": delta}
            times.append(_median_ms(lambda p=problem, o=options: plan(p, "rvi", **o), 1))
            expanded.append(plan(problem, "rvi", **options).stats.nodes_expanded)
        print(
            f"RVI N={HORIZON} ε=0.1 δ={delta:g} + certificate: median"
            f" {statistics.median(times):.1f} ms per plan, median"
            f" {statistics.median(expanded):.0f} nodes expanded"
            f" ({PLANS} random poses)"
        )


if __name__ == "__main__":
    main()
