"""Throughput of the batched covariance map ``(ρ(Σ), ρᵈ(Σ))`` (eq. ``neat_update``).

A planner's call: the paper's constant-velocity target (``n = 4``, ``n_d = 2``, shared
``A, G, Q``), ``C = I₄``, a batch of covariances ``Σ`` ``(B, 4, 4)`` and noises
``R = r I₄`` ``(B, 4, 4)`` with a different ``r`` per node (10 % of them "out of range",
``r = 1e6``). Every figure includes ``ρᵈ`` and the rank check.

Compared side by side in one process, single-threaded (the target is per core): the compiled
kernel on the planners' path, i.e. through the covariance map ``UnknownInputMap`` (steady
state, the size-specialised kernel; and the generic-size kernel that serves the first
``SPECIALISE_AFTER`` elements of a size triple), the same kernel through the public
``uif_covariance(..., backend="compiled")``, which first validates every input (shapes,
finiteness, symmetry and definiteness of ``Σ``, ``Q``, ``R``), and the NumPy references in
information and covariance form. The per-core target is for the planners' path. Updates per
second are medians over runs (each run repeats the call until it lasts about 50 ms), by wall
clock and by process CPU time; the per-core target (2,000,000 updates/s at B = 100,000) is
judged on CPU time, which other load on a shared machine does not dilute (the printed load
average says how shared it was). Then the first-call latency of the compiled kernels, with a
fresh numba cache and with a warm one, each measured in a new process.

Run: ``python benchmarks/bench_covariance_map.py`` (about a minute).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager, nullcontext
from functools import partial

import numpy as np
from threadpoolctl import threadpool_info, threadpool_limits

from infoacq.estimation import _kernels
from infoacq.estimation.uif import (
    UnknownInputMap,
    uif_covariance,
    uif_covariance_covariance_form,
    uif_covariance_information_form,
)
from infoacq.models import LinearTarget, constant_velocity_target

# The kernel is serial; this also keeps numba's own thread pool (if any) at one thread. numba
# is imported lazily, on the first compiled call, so setting it here is early enough.
os.environ.setdefault("NUMBA_NUM_THREADS", "1")

BATCHES = (1, 9, 100, 1_000, 100_000)
RUNS = 7
RUN_SECONDS = 0.05
TARGET = 2_000_000  # updates per second on one core, B = 100,000

Args = tuple[np.ndarray, ...]


def planner_inputs(size: int, seed: int = 0) -> Args:
    """``(Σ, A, G, C, Q, R)`` as a planner passes them for ``size`` tree nodes."""
    rng = np.random.default_rng(seed)
    A, G, Q = constant_velocity_target(tau=1.0, q=0.1).matrices()
    M = rng.standard_normal((size, 4, 6))
    Sigma = M @ np.swapaxes(M, -1, -2) / 6.0 + 0.01 * np.eye(4)
    r = np.where(rng.random(size) < 0.1, 1e6, rng.uniform(0.1, 5.0, size))
    R = r[:, None, None] * np.eye(4)
    return Sigma, A, G, np.eye(4), Q, R


def time_call(fn: Callable[[], object]) -> tuple[float, float]:
    """Median (wall, CPU) seconds per call over RUNS runs of about RUN_SECONDS each."""
    t0 = time.perf_counter()
    fn()
    once = max(time.perf_counter() - t0, 1e-7)
    reps = max(1, int(RUN_SECONDS / once))
    wall, cpu = [], []
    for _ in range(RUNS):
        w0, c0 = time.perf_counter(), time.process_time()
        for _ in range(reps):
            fn()
        cpu.append((time.process_time() - c0) / reps)
        wall.append((time.perf_counter() - w0) / reps)
    return float(np.median(wall)), float(np.median(cpu))


@contextmanager
def generic_kernel_only() -> Iterator[None]:
    """Make the public call use the generic-size kernel (as for a new size triple)."""
    saved = dict(_kernels._compiled), _kernels.SPECIALISE_AFTER
    _kernels._compiled.pop((4, 4, 2), None)
    _kernels.SPECIALISE_AFTER = sys.maxsize
    try:
        yield
    finally:
        _kernels._compiled.clear()
        _kernels._compiled.update(saved[0])
        _kernels.SPECIALISE_AFTER = saved[1]


def rel_err(got: np.ndarray, ref: np.ndarray) -> float:
    err = np.max(np.abs(got - ref), axis=(-2, -1))
    return float(np.max(err / np.max(np.abs(ref), axis=(-2, -1))))


_FIRST_CALL = """
import json, time
t0 = time.perf_counter()
import numba
t1 = time.perf_counter()
from infoacq.estimation import _kernels
from infoacq.estimation.uif import uif_covariance
import numpy as np
A = np.eye(4); A[0, 2] = A[1, 3] = 1.0
G = np.array([[0.5, 0.0], [0.0, 0.5], [1.0, 0.0], [0.0, 1.0]])
t2 = time.perf_counter()
uif_covariance(np.eye(4), A, G, np.eye(4), 0.1 * np.eye(4), np.eye(4))
t3 = time.perf_counter()
_kernels.compiled_kernel(4, 4, 2)
t4 = time.perf_counter()
print(json.dumps({"import": t1 - t0, "generic": t3 - t2, "special": t4 - t3}))
"""


def first_call_latency(cache_dir: str) -> dict[str, float]:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    out = subprocess.run(
        [sys.executable, "-c", _FIRST_CALL], env=env, capture_output=True, text=True, check=True
    )
    result: dict[str, float] = json.loads(out.stdout.strip().splitlines()[-1])
    return result


def main() -> None:
    maps: dict[bytes, UnknownInputMap] = {}

    def planners_path(a: Args) -> object:
        Sigma, A, G, C, Q, R = a
        key = A.tobytes() + G.tobytes() + Q.tobytes()
        if key not in maps:  # built once, as a planning problem does
            maps[key] = UnknownInputMap(LinearTarget(A, G, Q))
        return maps[key](Sigma, C, R)

    methods: dict[str, Callable[[Args], object]] = {
        "compiled": planners_path,
        "compiled, generic sizes": planners_path,
        "compiled, validated public": lambda a: uif_covariance(*a, backend="compiled"),
        "numpy information form": lambda a: uif_covariance_information_form(*a),
        "numpy covariance form": lambda a: uif_covariance_covariance_form(*a),
    }
    # Warm up: compile (or load) both kernels; a large call makes (4, 4, 2) specialised.
    uif_covariance(*planner_inputs(_kernels.SPECIALISE_AFTER), backend="compiled")
    _kernels.compiled_kernel()

    load = ", ".join(f"{x:.1f}" for x in os.getloadavg())
    with threadpool_limits(limits=1):
        pools = (
            ", ".join(f"{p['internal_api']}={p['num_threads']}" for p in threadpool_info())
            or "none"
        )
        print("Batched covariance map ρ, ρᵈ: n = 4, n_d = 2, C = I₄, R = r I₄ per node")
        print(
            f"single-threaded: NUMBA_NUM_THREADS={os.environ['NUMBA_NUM_THREADS']}, "
            f"BLAS/OpenMP threads limited by threadpoolctl ({pools}); "
            f"numpy {np.__version__}, python {sys.version.split()[0]}; load average {load}"
        )
        wall: dict[str, list[float]] = {m: [] for m in methods}
        cpu: dict[str, list[float]] = {m: [] for m in methods}
        for size in BATCHES:
            args = planner_inputs(size, seed=size)
            for name, fn in methods.items():
                generic = name == "compiled, generic sizes"
                with generic_kernel_only() if generic else nullcontext():
                    w, c = time_call(partial(fn, args))
                wall[name].append(size / w)
                cpu[name].append(size / c)
            if size == BATCHES[-1]:
                rho, rho_d = uif_covariance(*args, backend="compiled")
                ref, ref_d = uif_covariance_covariance_form(*args)
                accuracy = max(rel_err(rho, ref), rel_err(rho_d, ref_d))

    def table(title: str, data: dict[str, list[float]]) -> None:
        print(f"\n{title} (median of {RUNS} runs)")
        print(f"{'B':>26}" + "".join(f"{b:>13,}" for b in BATCHES))
        for name, row in data.items():
            print(f"{name:>26}" + "".join(f"{v:>13,.0f}" for v in row))
        for ref in ("numpy information form", "numpy covariance form"):
            ratio = [a / b for a, b in zip(data["compiled"], data[ref], strict=True)]
            label = "ratio compiled / " + ref.split()[1][:4]
            print(f"{label:>26}" + "".join(f"{v:>12.1f}x" for v in ratio))

    table("updates per second, wall clock", wall)
    table("updates per second, process CPU time", cpu)
    per_core, by_wall = cpu["compiled"][-1], wall["compiled"][-1]
    verdict = "meets" if per_core >= TARGET else "MISSES"
    print(
        f"\ncompiled at B = {BATCHES[-1]:,}: {per_core:,.0f} updates/s per core (CPU time),"
        f" {by_wall:,.0f} by wall clock: {verdict} the {TARGET:,}/s per-core target"
    )
    load = ", ".join(f"{x:.1f}" for x in os.getloadavg())
    print(f"load average now {load} on {os.cpu_count()} CPUs (wall clock < CPU time: shared)")
    print(f"max relative difference to the covariance form at B = {BATCHES[-1]:,}: {accuracy:.1e}")

    print("\nfirst-call latency in a new process (seconds)")
    with tempfile.TemporaryDirectory() as cache_dir:
        fresh = first_call_latency(cache_dir)
        warm = first_call_latency(cache_dir)
    print(f"{'':>28}{'fresh cache':>14}{'warm cache':>14}")
    for key, label in (
        ("import", "import numba"),
        ("generic", "first call (generic kernel)"),
        ("special", "specialised (4, 4, 2) kernel"),
    ):
        print(f"{label:>28}{fresh[key]:>14.2f}{warm[key]:>14.2f}")


if __name__ == "__main__":
    main()
