"""RVI over sampled target trajectories on the paper scenario: plan time with the certificate.

Beliefs: the paper scenario's planning problems at step 0 of runs ``0..runs-1``
(:func:`infoacq.sim.world.initial_problem`) and mid-episode beliefs of the same runs (the
``rvi`` policy run in closed loop, its robot state and the filter's ``(ŷ_k, Σ_k)`` at steps
``--steps``, tracked steps only). Each belief is re-posed with horizon ``N`` and ``K``
target trajectories drawn from ``N(ŷ, Σ)`` and propagated with the scenario's
constant-velocity model (its process noise included), seeded per belief.

For each configuration it prints the median and 90th percentile over beliefs of the wall
time and the CPU time of one ``plan(problem, "rvi", certify=True, epsilon, delta)`` call
(each belief's time is the median of ``--repeats`` calls), the median nodes expanded and
the median certified gap. The target of issue 10 is ``N = 8, K = 16``: median <= 20 ms.

Usage::

    python benchmarks/bench_samples.py [--runs 6] [--steps 10,25,40] [--repeats 5]
        [--configs 8x1,8x16,5x16]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import time

import numpy as np

from infoacq.planning import PlanningProblem, plan
from infoacq.sim.config.loading import builtin_scenario
from infoacq.sim.episode import run_episode
from infoacq.sim.world import initial_problem, problem_at

EPSILON, DELTA = 0.1, 1.0
DEFAULT_CONFIGS = "8x1,8x16,5x16"  # horizon x samples; 8x16 is issue 10's target


def parse_configs(text: str) -> list[tuple[int, int]]:
    """``"8x1,8x16"`` -> ``[(8, 1), (8, 16)]`` (horizon ``N``, samples ``K``)."""
    return [(int(n), int(k)) for n, k in (c.split("x") for c in text.split(","))]


def draw_trajectories(problem: PlanningProblem, K: int, rng: np.random.Generator) -> np.ndarray:
    """``(K, N + 1, n_y)``: row 0 from ``N(y0, Σ0)``, then ``y' = A y + w``, ``w ~ N(0, Q)``."""
    N, n_y = problem.horizon, problem.n_y
    out = np.empty((K, N + 1, n_y))
    out[:, 0] = rng.multivariate_normal(problem.targets[0].y0, problem.targets[0].Sigma0, size=K)
    for k in range(N):
        A, _, Q = problem.targets[0].model.matrices(problem.k0 + k)
        out[:, k + 1] = out[:, k] @ A.T + rng.multivariate_normal(np.zeros(n_y), Q, size=K)
    return out


def beliefs(runs: int, steps: list[int]) -> list[PlanningProblem]:
    """Start problems and tracked mid-episode problems of the paper scenario's ``rvi``."""
    scenario = builtin_scenario("paper")
    out = [initial_problem(scenario, "rvi", r) for r in range(runs)]
    for r in range(runs):
        ep = run_episode(scenario, "rvi", r)
        for k in steps:
            if k < ep.steps and bool(np.all(ep.in_range[:k])):
                y, Sigma = ep.estimate[k, 0], ep.Sigma[k, 0]  # the one target
                out.append(problem_at(scenario, ep.robot[k], y, Sigma, k, "rvi"))
    return out


def posed(base: PlanningProblem, N: int, K: int, seed: int) -> PlanningProblem:
    """``base`` with horizon ``N`` and ``K`` sampled trajectories (none for ``K = 1``)."""
    p = dataclasses.replace(base, horizon=N)
    if K == 1:
        return p
    samples = draw_trajectories(p, K, np.random.default_rng(seed))
    return p.with_start(p.x0, p.targets[0].Sigma0[None], p.targets[0].y0[None], p.k0, [samples])


def timed(p: PlanningProblem, repeats: int) -> tuple[float, float, int, float]:
    """Median wall and CPU seconds of a certified RVI plan, its nodes and gap."""
    wall, cpu = [], []
    result = None
    for _ in range(repeats):
        t, c = time.perf_counter(), time.process_time()
        result = plan(p, "rvi", certify=True, epsilon=EPSILON, delta=DELTA)
        wall.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    assert result is not None
    return (
        statistics.median(wall),
        statistics.median(cpu),
        result.stats.nodes_expanded,
        result.gap_certificate,
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=6)
    ap.add_argument("--steps", default="10,25,40")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--configs", default=DEFAULT_CONFIGS, help="NxK,... (horizon x samples)")
    args = ap.parse_args()
    configs = parse_configs(args.configs)
    problems = beliefs(args.runs, [int(s) for s in args.steps.split(",")])
    for N, K in configs:  # warm-up (numba caches, imports)
        timed(posed(problems[0], N, K, 0), 1)
    print(f"load average at start: {os.getloadavg()[0]:.2f} (2 cores shared)")
    print(
        f"{len(problems)} beliefs ({args.runs} starts + tracked mid-episode), {args.repeats}"
        f" repeats each; rvi(ε={EPSILON}, δ={DELTA}) with the certificate\n"
    )
    header = (
        f"{'N':>3} {'K':>3} {'median ms':>10} {'p90 ms':>8} {'cpu med':>8} {'cpu p90':>8}"
        f" {'nodes':>7} {'gap med':>8}"
    )
    print(header)
    print("-" * len(header))
    medians: dict[tuple[int, int], tuple[float, float]] = {}
    for N, K in configs:
        rows = [timed(posed(p, N, K, 1000 + i), args.repeats) for i, p in enumerate(problems)]
        wall = np.array([r[0] for r in rows]) * 1e3
        cpu = np.array([r[1] for r in rows]) * 1e3
        medians[(N, K)] = (float(np.median(wall)), float(np.median(cpu)))
        print(
            f"{N:>3} {K:>3} {np.median(wall):>10.2f} {np.quantile(wall, 0.9):>8.2f}"
            f" {np.median(cpu):>8.2f} {np.quantile(cpu, 0.9):>8.2f}"
            f" {np.median([r[2] for r in rows]):>7.0f} {np.median([r[3] for r in rows]):>8.3f}"
        )
    if (8, 16) not in medians:
        return
    w, c = medians[(8, 16)]
    print(
        f"\ntarget N=8, K=16: median <= 20 ms: wall {w:.2f} ms"
        f" {'met' if w <= 20 else 'NOT met'}, CPU {c:.2f} ms {'met' if c <= 20 else 'NOT met'}"
    )


if __name__ == "__main__":
    main()
