"""Planning for two targets in the office world: the breadth issue's performance target.

Two constant-velocity targets, the office occupancy map (``scenarios/maps/office.png``), an
SE(2) robot with 15 motion primitives and a range-bearing sensor with a 90° field of view
(the models of ``scenarios/office-se2.toml``), horizon N = 8, RVI (ε = 0.1) with its
certificate (default work budget), the Kalman filter (the office scenario's: with a
range-bearing sensor, n_z = n_d = 2, the unknown-input filter spends every measurement on
the input, its covariances grow without bound and RVI prunes almost nothing — N = 4 already
takes 10–50 s a plan), from random robot poses in free space with the targets placed 3–8 m
away in free space. Target: **≤ 50 ms median per plan**, checked at δ = 3 (the setup of the
field's gym benchmark for anytime RVI) and reported at δ = 2 (the office scenario's) too; one
target for comparison, nodes expanded and kept. δ = 1 is left out: about 0.9 s a plan.

Each configuration plans every pose once per round, rounds interleaved (three), and the
figure is the median over poses of each pose's median over rounds (single process; a shared
machine makes the figures slower, not faster). Run:
``python benchmarks/bench_several_targets.py`` (about a minute).
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path
from typing import Any

import numpy as np

from infoacq.planning import PlanningProblem, TrackedTarget, plan
from infoacq.sim.scenario import Scenario, load_scenario
from infoacq.sim.world import obstacle_map, robot_model, sensor_model, target_models

POSES = 12
ROUNDS = 3
HORIZON = 8
TARGET_MS = 50.0
SCENARIO = Path(__file__).resolve().parent.parent / "scenarios" / "office-se2.toml"


def _free_point(scenario: Scenario, rng: np.random.Generator, near: Any = None) -> np.ndarray:
    """A point in free space: anywhere on the map, or 3–8 m from ``near``."""
    obstacles = obstacle_map(scenario)
    for _ in range(10_000):
        if near is None:
            p = rng.uniform([1.0, 1.0], [39.0, 29.0])
        else:
            r, a = rng.uniform(3.0, 8.0), rng.uniform(-np.pi, np.pi)
            p = np.asarray(near) + r * np.array([np.cos(a), np.sin(a)])
        if not bool(obstacles.contains(p)):
            return p
    raise RuntimeError("no free point found")


def problems(targets: int, filt: str, seed: int = 0) -> list[PlanningProblem]:
    """``POSES`` problems with ``targets`` targets (the same poses for every call)."""
    scenario = load_scenario(SCENARIO)
    robot = robot_model(scenario)
    sensor = sensor_model(scenario, robot)
    obstacles = obstacle_map(scenario)
    models = target_models(scenario)
    model = models[0]
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < POSES:
        p = _free_point(scenario, rng)
        x0 = np.array([*p, rng.uniform(-np.pi, np.pi)])
        means = []
        for _ in range(2):
            q = _free_point(scenario, rng, near=p)
            means.append(np.array([*q, *rng.normal(0.0, 0.5, 2)]))
        try:
            problem = PlanningProblem(
                robot=robot,
                x0=x0,
                sensor=sensor,
                targets=[
                    TrackedTarget(model, means[0], 0.5 * np.eye(4)),
                    *[TrackedTarget(model, m, 0.5 * np.eye(4)) for m in means[1:targets]],
                ],
                horizon=HORIZON,
                filter=filt,
                obstacles=obstacles,
            )
            plan(problem, "greedy", certify=False)  # a path exists
        except Exception:  # a pose boxed in by walls: draw another
            continue
        out.append(problem)
    return out


def measure(ps: list[PlanningProblem], delta: float) -> tuple[list[float], float, float]:
    """Per-pose ms of one RVI plan (ε = 0.1, with the certificate), and the median nodes
    expanded and kept."""
    times, expanded, kept = [], [], []
    for p in ps:
        t0 = time.perf_counter()
        result = plan(p, "rvi", epsilon=0.1, delta=delta)
        times.append(1e3 * (time.perf_counter() - t0))
        expanded.append(result.stats.nodes_expanded)
        kept.append(result.stats.nodes_kept)
    return times, statistics.median(expanded), statistics.median(kept)


def main() -> None:
    print(
        f"office map, SE(2) robot (15 primitives), range-bearing sensor (90° FOV), N = {HORIZON},"
        f" Kalman filter, RVI ε = 0.1 + certificate, {POSES} random poses, {ROUNDS} rounds"
    )
    sets = {count: problems(count, "kalman") for count in (1, 2)}
    plan(sets[2][0], "rvi", epsilon=0.1, delta=3.0)  # compile / warm up
    configs = [(delta, count) for delta in (2.0, 3.0) for count in (2, 1)]
    rounds: dict[tuple[float, int], list[list[float]]] = {c: [] for c in configs}
    nodes: dict[tuple[float, int], tuple[float, float]] = {}
    for _ in range(ROUNDS):
        for delta, count in configs:
            times, exp, kept = measure(sets[count], delta)
            rounds[(delta, count)].append(times)
            nodes[(delta, count)] = (exp, kept)
    verdict = ""
    for delta, count in configs:
        per_pose = np.median(np.array(rounds[(delta, count)]), axis=0)
        med, p90 = float(np.median(per_pose)), float(np.percentile(per_pose, 90))
        exp, kept = nodes[(delta, count)]
        print(
            f"  δ={delta:g} {count} target(s): median {med:6.1f} ms (p90 {p90:6.1f}),"
            f" nodes expanded {exp:6.0f}, kept {kept:6.0f}"
        )
        if count == 2:
            ok = "PASS" if med <= TARGET_MS else "FAIL"
            verdict += (
                f"{ok}: two targets, δ = {delta:g}: {med:.1f} ms (target ≤ {TARGET_MS:g} ms)\n"
            )
    print(verdict.rstrip())


if __name__ == "__main__":
    main()
