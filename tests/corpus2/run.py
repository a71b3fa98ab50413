"""Run the second bad-input corpus under a time and memory cap and classify every outcome.

``python -m tests.corpus2.run [--jobs 2] [--only TEXT] [--json FILE]`` prints one line per
case that did not get its expected outcome, then the count of cases per class, and exits 1
if any case did not. Each case runs in a child forked from this process after infoacq is
imported and its kernels are compiled (so a case costs what its input costs, not the
import): the child starts a process group of its own, gets an address-space limit of
:data:`MEMORY_BUDGET` above this process's (``RLIMIT_AS``, what ``prlimit --as`` sets),
changes into the case's folder and calls :func:`infoacq.cli.main` with the case's arguments.

The classes (:func:`classify`), decided in this order:

* ``hang``: still running after the time limit (its process group is killed);
* ``signal``: ended by a signal (a crash, or the kernel's OOM killer);
* ``memory``: a ``MemoryError`` (or "Cannot allocate memory") in its error output;
* ``traceback``: a Python traceback, an error of more than one line, or an exit status that
  is neither 0 nor 2 (``verify``: nor 1 or 3, its check results);
* ``partial``: refused (exit 2), but with files left in ``--out`` or new files beside the
  results it read, or processes of its group still alive after it ended (orphaned workers);
* ``accepted``: exit 0 (``verify``: 0, 1 or 3);
* ``clean``: exit 2 with one line on stderr (warnings before it aside) and nothing written.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # no BLAS threads in the forked children
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import contextlib
import io
import json
import resource
import shutil
import signal
import sys
import tempfile
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

from infoacq.cli import main

from .cases import CLASSES, RESULTS_SCENARIO, Case, FileSpec, all_cases

#: The memory a case may use above this process's address space (the budget's default).
MEMORY_BUDGET = 2 << 30
#: Seconds after which a case counts as hung.
TIME_LIMIT = 30.0
#: A refusal should come within this many seconds (slower ones are listed).
PROMPT = 10.0


@dataclass
class Outcome:
    """What one case did."""

    id: str
    expect: str
    got: str
    status: int | None
    seconds: float
    message: str

    @property
    def ok(self) -> bool:
        return self.got == self.expect


def _vm_size() -> int:
    """This process's address space in bytes (``VmSize``)."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmSize:"):
            return int(line.split()[1]) * 1024
    raise RuntimeError("no VmSize in /proc/self/status")


def materialise(name: str, spec: FileSpec, folder: Path) -> None:
    """Write file ``name`` of a case into ``folder``."""
    path = folder / name
    path.parent.mkdir(parents=True, exist_ok=True)
    if isinstance(spec, bytes):
        path.write_bytes(spec)
    elif callable(spec):
        path.write_bytes(spec())
    elif isinstance(spec, tuple):
        kind, size = spec
        assert kind == "sparse"
        with open(path, "wb") as f:
            f.truncate(size)
    elif spec == "fifo":
        os.mkfifo(path)
    elif spec == "devzero":
        path.symlink_to("/dev/zero")
    elif spec == "dir":
        path.mkdir()
    elif spec == "dangling":
        path.symlink_to(folder / "nothing-here")
    elif spec == "loop":
        path.symlink_to(path)
    else:
        raise ValueError(f"unknown special file {spec!r}")


def damage(results: Path, how: str) -> None:
    """Damage the ``results.nc`` of the study folder ``results`` as ``how`` says."""
    if how == "intact":
        return
    nc = results / "results.nc"
    data = bytearray(nc.read_bytes())
    if how == "flip-4-KiB":
        middle = len(data) // 2
        for i in range(middle, min(middle + 4096, len(data))):
            data[i] ^= 0xFF
    elif how == "truncated":
        data = data[: len(data) // 2]
    elif how == "garbage":
        data = bytearray(b"not a netCDF file\n" * 100)
    else:
        raise ValueError(f"unknown damage {how!r}")
    nc.write_bytes(bytes(data))


def _listing(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*")} if folder.is_dir() else set()


class Running:
    """A case's child process and what to check once it ends."""

    def __init__(self, case: Case, root: Path, study: Path | None, cap: int) -> None:
        self.case = case
        self.folder = root / case.id.replace("/", "--")
        self.folder.mkdir(parents=True)
        for name, spec in case.files.items():
            materialise(name, spec, self.folder)
        self.results = self.folder / "results"
        if case.results:
            assert study is not None
            shutil.copytree(study, self.results)
            damage(self.results, case.results)
        self.before = _listing(self.results)
        self.out = self.folder / "out"
        self.stderr = self.folder / "stderr.txt"
        argv = [
            a.format(scenario="scenario.toml", out=str(self.out), results=str(self.results))
            for a in case.argv
        ]
        self.start = time.monotonic()
        pid = os.fork()
        if pid == 0:  # the child: never returns
            _child(argv, self.folder, self.stderr, cap)
        self.pid = pid

    def poll(self) -> int | None:
        """The raw wait status once the child has ended, else None."""
        done, status = os.waitpid(self.pid, os.WNOHANG)
        return status if done else None

    def kill(self) -> None:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(self.pid, signal.SIGKILL)
        os.waitpid(self.pid, 0)

    def orphans(self) -> bool:
        """Whether processes of the case's group outlived it (they are killed)."""
        try:
            os.killpg(self.pid, 0)
        except ProcessLookupError:
            return False
        time.sleep(0.5)  # workers that are exiting on their own
        try:
            os.killpg(self.pid, signal.SIGKILL)
        except ProcessLookupError:
            return False
        return True


def _child(argv: list[str], folder: Path, stderr: Path, cap: int) -> None:
    status = 70
    try:
        os.setpgid(0, 0)
        resource.setrlimit(resource.RLIMIT_AS, (cap, cap))
        os.chdir(folder)
        fd = os.open(stderr, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        os.dup2(fd, 2)
        null = os.open(os.devnull, os.O_RDWR)
        os.dup2(null, 0)
        os.dup2(null, 1)
        sys.stderr = io.TextIOWrapper(os.fdopen(2, "wb", buffering=0), write_through=True)
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115
        try:
            status = int(main(argv) or 0)
        except SystemExit as exc:
            status = exc.code if isinstance(exc.code, int) else 1
        except BaseException:
            import traceback

            traceback.print_exc()
            status = 71
        sys.stderr.flush()
    finally:
        os._exit(status)


def classify(run: Running, status: int | None, hung: bool) -> tuple[str, int | None, str]:
    """The class of a finished (or killed) case, its exit status and its last error line."""
    text = run.stderr.read_text(encoding="utf-8", errors="replace") if run.stderr.exists() else ""
    lines = [line for line in text.splitlines() if line.strip()]
    errors = [line for line in lines if "warning" not in line.lower()[:40]]
    message = errors[-1] if errors else (lines[-1] if lines else "")
    if hung:
        return "hang", None, message
    assert status is not None
    if os.WIFSIGNALED(status):
        return "signal", -os.WTERMSIG(status), message
    code = os.WEXITSTATUS(status)
    if "MemoryError" in text or "Cannot allocate memory" in text:
        return "memory", code, message
    results_codes = (0, 1, 3) if run.case.argv[0] == "verify" else (0,)
    if "Traceback" in text or code not in (*results_codes, 2) or (code == 2 and len(errors) > 1):
        return "traceback", code, message
    orphans = run.orphans()
    written = bool(_listing(run.out)) or bool(_listing(run.results) - run.before)
    if code in results_codes:
        return ("partial" if orphans else "accepted"), code, message
    if orphans or written or not errors:
        return "partial", code, message
    return "clean", code, message


def _stored_study(root: Path) -> Path:
    """A finished one-run study of :data:`RESULTS_SCENARIO` for the results cases."""
    study = root / "_study"
    args = ["run", RESULTS_SCENARIO, "--runs", "1", "--steps", "3", "--out", str(study)]
    with contextlib.redirect_stderr(io.StringIO()), contextlib.redirect_stdout(io.StringIO()):
        status = main([*args, "--workers", "1", "--quiet"])
    if status != 0:
        raise RuntimeError(f"the results cases' study failed: infoacq {' '.join(args)}")
    return study


def _warm_up() -> None:
    """Compile the kernels the cases use, so that no child compiles them."""
    with contextlib.redirect_stderr(io.StringIO()), contextlib.redirect_stdout(io.StringIO()):
        for name in ("small", "office-se2", "team-2", "bearing-only", "two-targets"):
            main(["plan", name, "--json"])


def run_corpus(cases: list[Case], jobs: int, time_limit: float) -> list[Outcome]:
    """Run ``cases``, ``jobs`` at a time; their outcomes in case order."""
    outcomes: dict[str, Outcome] = {}
    with tempfile.TemporaryDirectory(prefix="infoacq-corpus2-") as tmp:
        root = Path(tmp)
        _warm_up()
        study = _stored_study(root)  # also compiles what a study's runs use
        cap = _vm_size() + MEMORY_BUDGET
        pending = list(cases)
        running: list[Running] = []
        while pending or running:
            while pending and len(running) < jobs:
                running.append(Running(pending.pop(0), root, study, cap))
            time.sleep(0.02)
            for run in list(running):
                status = run.poll()
                elapsed = time.monotonic() - run.start
                hung = status is None and elapsed > time_limit
                if status is None and not hung:
                    continue
                if hung:
                    run.kill()
                got, code, message = classify(run, status, hung)
                outcomes[run.case.id] = Outcome(
                    run.case.id, run.case.expect, got, code, elapsed, message
                )
                running.remove(run)
                shutil.rmtree(run.folder, ignore_errors=True)
    return [outcomes[c.id] for c in cases]


def report(outcomes: list[Outcome]) -> str:
    """The cases that missed their outcome, the slow refusals, and the count per class."""
    lines = []
    for o in outcomes:
        if not o.ok:
            lines.append(
                f"{o.id}: expected {o.expect}, got {o.got} ({o.seconds:.1f} s): {o.message}"
            )
    for o in outcomes:
        if o.ok and o.got == "clean" and o.seconds > PROMPT:
            lines.append(f"{o.id}: refused after {o.seconds:.1f} s (> {PROMPT:.0f} s)")
    counts = Counter(o.got for o in outcomes)
    lines.append(f"{len(outcomes)} cases: " + ", ".join(f"{k} {counts.get(k, 0)}" for k in CLASSES))
    return "\n".join(lines)


def _parse(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", type=int, default=2, help="cases run at once (default 2)")
    parser.add_argument("--only", default="", help="run only the cases whose id contains this")
    parser.add_argument("--time-limit", type=float, default=TIME_LIMIT, help="seconds per case")
    parser.add_argument("--json", default="", help="write every outcome to this JSON file")
    return parser.parse_args(argv)


def cli(argv: list[str] | None = None) -> int:
    """Run the corpus; 0 if every case got its expected outcome."""
    args = _parse(argv)
    cases = [c for c in all_cases() if args.only in c.id]
    outcomes = run_corpus(cases, args.jobs, args.time_limit)
    print(report(outcomes))
    if args.json:
        Path(args.json).write_text(
            json.dumps([o.__dict__ for o in outcomes], indent=1), encoding="utf-8"
        )
    return 0 if all(o.ok for o in outcomes) else 1


if __name__ == "__main__":
    sys.exit(cli())
