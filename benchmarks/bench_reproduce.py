"""Benchmark: the full reproduction of the paper's experiment (Section VI).

Target: 150 runs × 51 steps of the policies greedy, rvi and rvi-kalman (the built-in
``paper`` scenario, a certificate on every plan), data and figures, in at most 45 s wall
time on a 2-core machine with 2 workers, with peak memory below 1 GiB.

Usage::

    python benchmarks/bench_reproduce.py                 # the full study, median of 3
    python benchmarks/bench_reproduce.py --repeats 1     # the full study, once
    python benchmarks/bench_reproduce.py --fraction 0.2  # 30 runs, extrapolated to 150
    python benchmarks/bench_reproduce.py --policies greedy,rvi
    python benchmarks/bench_reproduce.py --policies all  # also the recommended policy

Prints the wall time (study and figures; the median over ``--repeats`` studies), the time
per episode (one policy on one run), where the time goes and peak memory. The shares are
measured with light instrumentation that does not change any result: the workers add up
the wall time of the planners' searches, of the certificates and of the filter steps
(``run_episode(..., timings=...)``), the parent the time spent writing run files and
``results.nc``; they are given as shares of the workers' total time (wall × workers) and of
the study's wall time (I/O). Peak memory: the largest resident set of this process and of
its waited-for children (``resource.getrusage``), and the largest totals over the whole
process tree (this process, a fork server if one is used, and every worker) of the resident
set (Rss, sampled every 0.1 s) and of the proportional set (Pss, shared pages divided among
their sharers, sampled every 1 s). The sampler is a separate process, not a thread, so that
this process runs a single thread when the study starts its workers, as ``infoacq
reproduce`` does (see :func:`infoacq.sim.executors.worker_start_method`).

With ``--fraction f < 1`` only ``ceil(f · runs)`` runs are computed and the wall time is
extrapolated linearly in the number of runs (fixed costs such as starting the workers and
drawing the figures are scaled too, so the extrapolation over-estimates); the output labels
such figures "EXTRAPOLATED".
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import infoacq.sim.store as store
from infoacq.plots import save_figures
from infoacq.sim.episode import EpisodeResult, run_episode
from infoacq.sim.scenario import Scenario, builtin_scenario, load_scenario, with_overrides
from infoacq.sim.study import run_study

#: Environment variable naming the folder where workers leave their timings.
#: The policies the 45 s target was set for (the paper's greedy and RVI, and RVI with the
#: Kalman filter); the scenario's ``recommended`` plans about ten times slower.
PAPER_POLICIES = "greedy,rvi,rvi-kalman"
TIMINGS_ENV = "INFOACQ_BENCH_TIMINGS"
_worker_timings: dict[str, float] = {}


def timed_episode(scenario: Any, policy: str, run_index: int) -> EpisodeResult:
    """:func:`run_episode` that adds its search, certificate and filter times to this
    process's totals and leaves them in ``$INFOACQ_BENCH_TIMINGS/<pid>.json``."""
    result = run_episode(scenario, policy, run_index, timings=_worker_timings)
    folder = os.environ.get(TIMINGS_ENV)
    if folder:
        path = Path(folder) / f"{os.getpid()}.json"
        path.write_text(json.dumps(_worker_timings), encoding="ascii")
    return result


def collect_timings(folder: Path) -> dict[str, float]:
    """The workers' totals, summed over processes (files are removed)."""
    total: dict[str, float] = {}
    for path in folder.glob("*.json"):
        for key, value in json.loads(path.read_text(encoding="ascii")).items():
            total[key] = total.get(key, 0.0) + float(value)
        path.unlink()
    return total


class TimedIO:
    """Adds up the wall time of the study's writers and readers (run files, ``results.nc``)."""

    NAMES = ("write_run", "write_dataset", "read_run", "load_results")

    def __init__(self) -> None:
        self.seconds = 0.0
        self._saved: dict[str, Any] = {}

    def __enter__(self) -> TimedIO:
        for name in self.NAMES:
            original = getattr(store, name)
            self._saved[name] = original
            setattr(store, name, self._timed(original))
        return self

    def _timed(self, fn: Any) -> Any:
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            t0 = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                self.seconds += time.perf_counter() - t0

        return wrapper

    def __exit__(self, *exc: object) -> None:
        for name, original in self._saved.items():
            setattr(store, name, original)


#: The memory sampler, run as ``python -c SAMPLER ROOT_PID``: samples the total Rss (every
#: 0.1 s) and Pss (every 1 s) of ROOT_PID's process tree, itself excluded, until its stdin
#: closes, then prints the peaks in bytes. Pss divides shared pages (the workers' pages shared
#: with the process they were forked from) among their sharers, so its sum is the tree's
#: real footprint; reading it walks the page tables, hence less often.
SAMPLER = r"""
import os, sys, threading

def tree(root):
    found, todo = [], [root]
    while todo:
        pid = todo.pop()
        found.append(pid)
        try:
            for tid in os.listdir(f"/proc/{pid}/task"):
                with open(f"/proc/{pid}/task/{tid}/children", encoding="ascii") as fh:
                    todo.extend(int(c) for c in fh.read().split())
        except OSError:
            continue
    return [p for p in found if p != os.getpid()]

def rss(pid):
    try:
        with open(f"/proc/{pid}/statm", encoding="ascii") as fh:
            return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, IndexError, ValueError):
        return 0

def pss(pid):
    try:
        with open(f"/proc/{pid}/smaps_rollup", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Pss:"):
                    return 1024 * int(line.split()[1])
    except (OSError, IndexError, ValueError):
        pass
    return 0

root, stop = int(sys.argv[1]), threading.Event()
threading.Thread(target=lambda: (sys.stdin.read(), stop.set()), daemon=True).start()
peak_rss = peak_pss = tick = 0
while not stop.is_set():
    pids = tree(root)
    peak_rss = max(peak_rss, sum(rss(p) for p in pids))
    if tick % 10 == 0:
        peak_pss = max(peak_pss, sum(pss(p) for p in pids))
    tick += 1
    stop.wait(0.1)
print(peak_rss, peak_pss, flush=True)
"""


class TreeMemory:
    """Peak total Rss and Pss of this process tree, from a sampler process (:data:`SAMPLER`)."""

    def __init__(self) -> None:
        self.peak_rss = 0
        self.peak_pss = 0
        self._sampler: subprocess.Popen[str] | None = None

    def __enter__(self) -> TreeMemory:
        if os.path.isdir("/proc"):
            self._sampler = subprocess.Popen(
                [sys.executable, "-c", SAMPLER, str(os.getpid())],
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                text=True,
            )
        return self

    def __exit__(self, *exc: object) -> None:
        if self._sampler is not None:
            out, _ = self._sampler.communicate("", timeout=60)
            self.peak_rss, self.peak_pss = (int(v) for v in out.split())


def paper_study(
    runs: int, steps: int, source: str | None = None, policies: str | None = None
) -> Scenario:
    """The built-in paper scenario (or ``source``), optionally with a subset of its policies."""
    scenario = builtin_scenario("paper") if source is None else load_scenario(source)
    changes: dict[str, Any] = {"runs": runs, "steps": steps}
    if policies:
        wanted = policies.split(",")
        changes["policies"] = [p for p in scenario.to_dict()["policies"] if p["name"] in wanted]
    return with_overrides(scenario, **changes)


def one_study(scenario: Scenario, workers: int, timings: Path) -> dict[str, float]:
    """Run a fresh study and draw its figures; return its wall times and time shares."""
    with tempfile.TemporaryDirectory(prefix="bench-reproduce-") as tmp, TimedIO() as io:
        t0 = time.perf_counter()
        result = run_study(
            scenario, Path(tmp) / "study", workers=workers, progress=False, episode=timed_episode
        )
        t1 = time.perf_counter()
        save_figures(result.dataset, Path(tmp) / "study" / "figures")
        t2 = time.perf_counter()
    return {"study": t1 - t0, "figures": t2 - t1, "io": io.seconds, **collect_timings(timings)}


def _share(part: float, whole: float) -> str:
    return f"{100.0 * part / whole:5.1f}%" if whole > 0 else "    -"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=150)
    parser.add_argument("--steps", type=int, default=51)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument(
        "--fraction",
        type=float,
        default=1.0,
        help="compute this fraction of the runs and extrapolate",
    )
    parser.add_argument("--repeats", type=int, default=3, help="studies to take the median of")
    parser.add_argument("--scenario", help="a scenario file instead of the built-in paper one")
    parser.add_argument(
        "--policies",
        help="comma-separated subset of the scenario's policies (default: the paper's three,"
        f" {PAPER_POLICIES}, for which the 45 s target was set, on the built-in scenario;"
        " every policy of a --scenario file; 'all' for every policy)",
    )
    args = parser.parse_args()
    if not 0 < args.fraction <= 1:
        parser.error("--fraction must be in (0, 1]")

    measured = max(1, math.ceil(args.fraction * args.runs))
    policies = args.policies
    if policies is None and args.scenario is None:
        policies = PAPER_POLICIES
    elif policies == "all":
        policies = None
    scenario = paper_study(measured, args.steps, args.scenario, policies)
    n_policies = len(scenario.policy_names)
    print(
        f"{scenario.name} scenario: {measured} of {args.runs} runs x {args.steps} steps, policies"
        f" {', '.join(scenario.policy_names)}, {args.workers} workers,"
        f" {args.repeats} repeat(s); cores available: {len(os.sched_getaffinity(0))}"
    )

    studies: list[dict[str, float]] = []
    with tempfile.TemporaryDirectory(prefix="bench-timings-") as folder, TreeMemory() as memory:
        os.environ[TIMINGS_ENV] = folder  # inherited by the worker processes
        for _ in range(args.repeats):
            studies.append(one_study(scenario, args.workers, Path(folder)))
    self_rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    child_rss = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024

    study_times = [s["study"] for s in studies]
    study = statistics.median(study_times)
    median = studies[study_times.index(study)] if args.repeats % 2 else studies[-1]
    figures = statistics.median(s["figures"] for s in studies)
    scale = args.runs / measured
    label = "" if measured == args.runs else f"  [EXTRAPOLATED x{scale:.2f} from {measured} runs]"
    episodes = measured * n_policies
    print(
        f"study wall time (median)       {study:8.2f} s  (all: "
        f"{', '.join(f'{t:.2f}' for t in study_times)})"
    )
    print(f"figures wall time (median)     {figures:8.2f} s")
    print(
        f"time per episode (wall)        {1e3 * study / episodes:8.1f} ms"
        f"  ({episodes} episodes = runs x policies, {args.workers} workers)"
    )
    print(
        f"worker time per episode       {1e3 * study * args.workers / episodes:8.1f} ms"
        "  (wall x workers / episodes)"
    )
    worker = median["study"] * args.workers
    parts = {k: median.get(k, 0.0) for k in ("search", "certificate", "filter")}
    print("where the time goes (the median study):")
    rows = [
        ("planning (search)", parts["search"], worker, "worker time"),
        ("certificate", parts["certificate"], worker, "worker time"),
        ("filtering", parts["filter"], worker, "worker time"),
        ("rest of the episodes, idle", worker - sum(parts.values()), worker, "worker time"),
        ("I/O (run files, results.nc)", median["io"], median["study"], "study wall time"),
    ]
    for name, seconds, whole, of in rows:
        print(f"  {name:<28s} {seconds:8.2f} s  {_share(seconds, whole)} of {of}")
    print(
        f"full reproduction wall time    {scale * study + figures:8.2f} s  (target <= 45 s){label}"
    )
    print(f"peak RSS, this process         {self_rss / 2**20:8.1f} MiB")
    print(f"peak RSS, largest child        {child_rss / 2**20:8.1f} MiB (waited-for children)")
    if memory.peak_rss:
        print(
            f"peak RSS, whole process tree   {memory.peak_rss / 2**20:8.1f} MiB"
            "  (sum over processes; shared pages counted in each)"
        )
        print(
            f"peak PSS, whole process tree   {memory.peak_pss / 2**20:8.1f} MiB"
            "  (real footprint; target < 1024 MiB)"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
