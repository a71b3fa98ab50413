"""Fault tests of ``python -m infoacq run``: stop signals, ``kill -9``, two studies at once,
a full disk.

Each test runs a real study in a subprocess in its own process group (as a shell job is),
acts on it once its first run file appears and then checks what the user sees (the exit
status, the one line on stderr), that no process of the group is left behind (none keeps the
caller's pipes open: ``communicate`` returns) and that re-running the same command resumes
to arrays equal to an uninterrupted study's. Every wait is bounded.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

import infoacq
from infoacq.cli import main
from infoacq.sim.store import RESULTS_FILE, finished_runs, load_results
from tests.helpers import assert_identical, default_stop_signals

pytestmark = pytest.mark.slow

SRC = str(Path(infoacq.__file__).resolve().parents[1])
RUNS = 30
PAPER_POLICIES = "greedy,rvi,rvi-kalman"
TIMEOUT = 600.0  # seconds: the bound of every wait (generous: only a hang reaches it)


def study_args(out: Path) -> list[str]:
    """The study of the tests: the built-in small scenario's three paper policies (its
    ``recommended`` plans ten times slower and adds nothing to what these tests check),
    30 runs on 2 workers (about 8 s on a quiet machine: long enough to be stopped part way,
    as each test does once the first run file appears)."""
    return [
        "run",
        "small",
        "--runs",
        str(RUNS),
        "--policies",
        PAPER_POLICIES,
        "--out",
        str(out),
        "--workers",
        "2",
        "--quiet",
    ]


def start_study(out: Path) -> subprocess.Popen[str]:
    env = {**os.environ, "PYTHONPATH": SRC}
    return subprocess.Popen(
        [sys.executable, "-m", "infoacq", *study_args(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        start_new_session=True,  # its own process group, pgid = pid
        preexec_fn=default_stop_signals,  # not an inherited nohup or background-job SIG_IGN
    )


def wait_for(condition: Callable[[], bool], what: str, timeout: float = TIMEOUT) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.02)


def group_members(pgid: int) -> list[int]:
    """Live (not zombie) processes of group ``pgid``: zombies whose parent died are reaped by
    init, which some containers lack, and they hold no resources."""
    proc = Path("/proc")
    if not proc.is_dir():  # pragma: no cover - not Linux
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return []
        return [pgid]
    found = []
    for entry in proc.iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            fields = stat[stat.rindex(")") + 2 :].split()  # state, ppid, pgrp, ...
            if int(fields[2]) == pgid and fields[0] != "Z":
                found.append(int(entry.name))
    return found


def group_gone(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return True
    return False


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The same study, uninterrupted, in this process."""
    out = tmp_path_factory.mktemp("faults") / "reference"
    assert main([*study_args(out)[:-3], "--workers", "1", "--quiet"]) == 0
    return out


def resume_and_compare(out: Path, reference: Path) -> None:
    """Re-run the same command: it completes, and its arrays equal the uninterrupted ones."""
    done = len(finished_runs(out))
    proc = start_study(out)
    _, err = proc.communicate(timeout=TIMEOUT)
    assert proc.returncode == 0, err
    assert_identical(load_results(out), load_results(reference))
    assert done >= 1


@pytest.mark.parametrize(
    ("signum", "to_group", "status"),
    [
        (signal.SIGTERM, False, 143),  # kill PID, Popen.terminate()
        (signal.SIGINT, True, 130),  # Ctrl-C in a terminal: the whole group
        (signal.SIGHUP, True, 129),  # the terminal closes: the whole group
        (signal.SIGTERM, True, 143),  # e.g. timeout(1) or a service manager: the whole group
    ],
    ids=["sigterm", "sigint-group", "sighup-group", "sigterm-group"],
)
def test_a_stop_signal_stops_every_process_keeps_the_runs_and_says_how_to_resume(
    signum: int, to_group: bool, status: int, reference: Path, tmp_path: Path
) -> None:
    out = tmp_path / "study"
    proc = start_study(out)
    try:
        wait_for(lambda: bool(finished_runs(out)) or proc.poll() is not None, "a run file")
        (os.killpg if to_group else os.kill)(proc.pid, signum)
        # Returns only when every holder of the pipes (forkserver, workers) is gone.
        _, err = proc.communicate(timeout=TIMEOUT)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=10)
    assert proc.returncode == status, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"infoacq: interrupted ({signal.Signals(signum).name});")
    assert f"of {RUNS} runs are saved in {out}" in lines[0]
    assert lines[0].endswith("re-run the same command to resume")
    wait_for(lambda: group_gone(proc.pid), "the process group to end")
    assert not (out / RESULTS_FILE).exists()
    assert not [p for p in out.rglob(".*") if ".tmp-" in p.name]
    resume_and_compare(out, reference)


def test_kill_9_of_the_whole_group_then_resume_gives_equal_arrays(
    reference: Path, tmp_path: Path
) -> None:
    out = tmp_path / "study"
    proc = start_study(out)
    try:
        wait_for(lambda: bool(finished_runs(out)) or proc.poll() is not None, "a run file")
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate(timeout=TIMEOUT)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
    assert proc.returncode == -signal.SIGKILL
    wait_for(lambda: not group_members(proc.pid), "the killed group to end")
    resume_and_compare(out, reference)


def test_kill_9_of_the_main_process_alone_ends_its_workers_and_frees_the_folder(
    reference: Path, tmp_path: Path
) -> None:
    """What the OOM killer does: only the study's own process is killed. Its workers (and
    helper processes) end within seconds, and the same command resumes at once."""
    out = tmp_path / "study"
    proc = start_study(out)
    try:
        wait_for(lambda: bool(finished_runs(out)) or proc.poll() is not None, "a run file")
        others = [pid for pid in group_members(proc.pid) if pid != proc.pid]
        assert others, "the study should run worker processes"
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=TIMEOUT)
        # The kernel kills them when their parent dies: seconds even on a loaded machine.
        wait_for(lambda: not group_members(proc.pid), "the workers to end", timeout=60)
        proc.communicate(timeout=TIMEOUT)  # no process is left holding the caller's pipes
    finally:
        if group_members(proc.pid):
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == -signal.SIGKILL
    resume_and_compare(out, reference)


def test_a_second_study_into_the_same_folder_refuses_at_once(
    reference: Path, tmp_path: Path
) -> None:
    out = tmp_path / "study"
    first = start_study(out)
    try:
        wait_for(lambda: bool(finished_runs(out)) or first.poll() is not None, "a run file")
        assert first.poll() is None, "the first study ended too soon for this test"
        second = start_study(out)
        _, err = second.communicate(timeout=TIMEOUT)
        # At once: refused while the first still runs (it did not wait for it).
        assert first.poll() is None, "the first study ended before the second was refused"
        _, first_err = first.communicate(timeout=TIMEOUT)
    finally:
        for proc in (first,):
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(timeout=10)
    assert second.returncode == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("infoacq: error: "), err
    assert f"{out} is in use by another study (pid {first.pid} on " in lines[0]
    assert first.returncode == 0, first_err
    assert_identical(load_results(out), load_results(reference))


@pytest.fixture
def small_disk(tmp_path: Path) -> Iterator[Path]:
    """A real 8 MiB file system (tmpfs), if this process may mount one (root on Linux)."""
    disk = tmp_path / "disk"
    disk.mkdir()
    if sys.platform != "linux" or os.geteuid() != 0 or shutil.which("mount") is None:
        pytest.skip("mounting a small tmpfs needs root on Linux")
    mounted = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=8m", "tmpfs", str(disk)],
        capture_output=True,
        text=True,
        timeout=30,
    )
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {mounted.stderr.strip()}")
    try:
        yield disk
    finally:
        subprocess.run(["umount", "-l", str(disk)], capture_output=True, timeout=30)


def fill(disk: Path) -> Path:
    """Fill ``disk`` up to its last byte with one file; returns it."""
    filler = disk / "filler"
    with open(filler, "wb", buffering=0) as fh:  # unbuffered: nothing left to flush at close
        for size in (65536, 1):
            with contextlib.suppress(OSError):
                while fh.write(b"\0" * size):
                    pass
    return filler


def test_a_really_full_disk_while_writing_results_is_a_clean_exit_2_then_resumes(
    small_disk: Path,
) -> None:
    out = small_disk / "study"
    env = {**os.environ, "PYTHONPATH": SRC}
    command = [sys.executable, "-m", "infoacq", "run", "small", "--out", str(out), "--quiet"]
    assert subprocess.run(command, env=env, capture_output=True, timeout=TIMEOUT).returncode == 0
    expected = load_results(out)
    (out / RESULTS_FILE).unlink()
    filler = fill(small_disk)
    full = subprocess.run(command, env=env, capture_output=True, text=True, timeout=TIMEOUT)
    assert full.returncode == 2, full.stderr  # not 139 (a segfault in libhdf5)
    assert full.stderr.strip() == (
        f"infoacq: error: {out / RESULTS_FILE}: no space left on device;"
        " free space and re-run to resume"
    )
    assert not (out / RESULTS_FILE).exists()
    assert not [p for p in out.rglob(".*") if ".tmp-" in p.name]
    filler.unlink()
    again = subprocess.run(command, env=env, capture_output=True, text=True, timeout=TIMEOUT)
    assert again.returncode == 0, again.stderr
    assert_identical(load_results(out), expected)
