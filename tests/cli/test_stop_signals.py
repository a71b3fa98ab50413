"""Stop signals while the main thread is in a long compiled loop (a big plan with one
worker): Python runs no signal handler there until the loop returns, so the watching thread
of :mod:`infoacq.cli.signals` ends the command with its usual line and status."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import infoacq
from infoacq.cli.signals import STOP_GRACE_SECONDS
from tests.helpers import default_stop_signals

pytestmark = pytest.mark.slow

SRC = str(Path(infoacq.__file__).resolve().parents[1])

#: A study command whose run_study is one compiled loop of hours (it never returns in time).
STUCK_STUDY = """
import sys
from numba import njit

@njit(nogil=True)
def spin(n):
    acc = 0.0
    for i in range(n):
        acc += (i % 7) * 1e-9
    return acc

import infoacq.sim.study as study
from infoacq.cli import main

def stuck(*args, **kwargs):
    spin(10)
    print("in the compiled loop", file=sys.stderr, flush=True)
    spin(10**14)

study.run_study = stuck
sys.exit(main(["run", "small", "--out", sys.argv[1], "--workers", "1", "--quiet"]))
"""


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP, signal.SIGINT])
def test_a_stop_signal_ends_a_command_stuck_in_compiled_code_with_its_usual_line(
    signum: int, tmp_path: Path
) -> None:
    out = tmp_path / "study"
    proc = subprocess.Popen(
        [sys.executable, "-c", STUCK_STUDY, str(out)],
        env={**os.environ, "PYTHONPATH": SRC},
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=default_stop_signals,  # not an inherited nohup or background-job SIG_IGN
    )
    try:
        assert proc.stderr is not None
        assert proc.stderr.readline().strip() == "in the compiled loop"
        sent = time.monotonic()
        proc.send_signal(signum)
        err = proc.stderr.read()  # until the process (the only holder of the pipe) ends
        proc.wait(timeout=120)
        seconds = time.monotonic() - sent
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=30)
    name = signal.Signals(signum).name
    assert proc.returncode == 128 + signum, err
    assert err.strip() == (
        f"infoacq: interrupted ({name}); 0 of 3 runs are saved in {out};"
        " re-run the same command to resume"
    )
    # Not the hours of the loop: the grace period and the scheduler's delays (generous, for a
    # loaded machine). No lower bound: a signal that lands between the line and the loop's
    # first instruction is handled by the main thread at once, with the same line.
    assert seconds < 60 + STOP_GRACE_SECONDS
