"""Peak memory of a few plans per policy of every shipped scenario, under an address-space cap.

For each shipped scenario (``scenarios/*.toml``) and each of its policies, a fresh process
runs run 0 of the policy in closed loop for ``--steps`` steps (a plan, its certificate and,
for a policy that re-acquires, the re-acquisition search at every step) under
``prlimit --as=CAP``, where ``CAP`` is the scenario's budget (``[planner] memory``, 2 GiB by
default) plus ``--baseline`` GiB for the interpreter and its libraries' mappings (address
space, not memory: NumPy, SciPy, numba and LLVM reserve far more than they touch). It prints
the process's peak RSS (``ru_maxrss``), the baseline RSS of the same process after its
imports, and how the run ended: ``ok``, ``refused`` (the budget's one-line refusal, quoted),
``MemoryError`` or a signal. The last rows are the case that ran out of memory before the
budget existed: the bearing-only world with the paper's ``recommended`` policy (N = 8,
K = 16, IMM predictor, re-acquisition), at the default budget and at 0.25 GiB.

Usage::

    python benchmarks/bench_memory.py [--steps 3] [--baseline 1.5] [--only NAME,...]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GIB = 2**30

#: The child: imports, records its baseline RSS, runs the episode, prints one result line.
CHILD = textwrap.dedent(
    """
    import resource, sys
    from infoacq.errors import InfoacqError
    from infoacq.sim.config import load_scenario, with_overrides
    from infoacq.sim.episode import run_episode
    base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    path, policy, steps = sys.argv[1], sys.argv[2], int(sys.argv[3])
    status = "ok"
    try:
        scenario = with_overrides(load_scenario(path), steps=steps, runs=1)
        run_episode(scenario, policy, 0)
    except InfoacqError as exc:
        status = "refused: " + str(exc)
    except MemoryError:
        status = "MemoryError"
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    print(f"RESULT {base} {peak} {status}")
    """
)

RECOMMENDED = """
[[policies]]
name = "recommended"
method = "rvi"
filter = "kalman"
predictor = "imm"
horizon = 8
samples = 16
epsilon = 0.1
delta = 1.0
reacquire = true
"""


def bearing_only_recommended(folder: Path, memory_gib: float | None) -> Path:
    """``scenarios/bearing-only.toml`` with only the ``recommended`` policy and one run, in
    ``folder``, at a budget of ``memory_gib`` (None: the default)."""
    text = (ROOT / "scenarios" / "bearing-only.toml").read_text(encoding="utf-8")
    head, _, rest = text.partition("[[policies]]")
    study = ("[study]" + rest.split("[study]")[1]).replace("runs = 10", "runs = 1")
    if memory_gib is not None:
        head = head.replace("[planner]", f"[planner]\nmemory = {memory_gib!r}", 1)
    name = f"bearing-only-recommended-{memory_gib or 'default'}.toml"
    path = folder / name
    path.write_text(head + RECOMMENDED + "\n" + study, encoding="utf-8")
    return path


def measure(path: Path, policy: str, steps: int, cap: int, timeout: float) -> str:
    """One row: peak and baseline RSS in MiB and the outcome."""
    cmd = ["prlimit", f"--as={cap}", sys.executable, "-c", CHILD, str(path), policy, str(steps)]
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env)
    except subprocess.TimeoutExpired:
        return f"{'':>9} {'':>9}  hang (> {timeout:.0f} s)"
    lines = [ln for ln in done.stdout.splitlines() if ln.startswith("RESULT ")]
    if not lines:
        tail = (done.stderr.strip().splitlines() or ["no output"])[-1]
        return f"{'':>9} {'':>9}  exit {done.returncode}: {tail[:120]}"
    _, base, peak, status = lines[-1].split(" ", 3)
    return f"{int(peak) / 1024:9.0f} {int(base) / 1024:9.0f}  {status[:150]}"


def budget_of(path: Path) -> int:
    from infoacq.sim.config import load_scenario

    return int(load_scenario(path).planner.memory * GIB)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=3, help="closed-loop steps per policy")
    ap.add_argument("--baseline", type=float, default=1.5, help="GiB added to the budget")
    ap.add_argument("--timeout", type=float, default=600.0, help="seconds per policy")
    ap.add_argument("--only", default="", help="comma-separated scenario names")
    args = ap.parse_args()
    from infoacq.sim.config import load_scenario

    only = {n for n in args.only.split(",") if n}
    files = sorted(p for p in (ROOT / "scenarios").glob("*.toml") if not only or p.stem in only)
    with tempfile.TemporaryDirectory() as tmp:
        extra = [bearing_only_recommended(Path(tmp), m) for m in (None, 0.25)]
        if only:
            extra = [p for p in extra if "bearing-only-recommended" in only]
        print(f"{args.steps} steps of run 0 per policy; cap = budget + {args.baseline} GiB")
        head = f"{'cap GiB':>7} {'peak MiB':>9} {'base MiB':>9}  end"
        print(f"{'scenario':<36} {'policy':<18} {head}")
        for path in files + extra:
            scenario = load_scenario(path)
            cap = budget_of(path) + int(args.baseline * GIB)
            for policy in scenario.policy_names:
                row = measure(path, policy, args.steps, cap, args.timeout)
                print(f"{path.stem:<36} {policy:<18} {cap / GIB:7.2f} {row}", flush=True)


if __name__ == "__main__":
    main()
