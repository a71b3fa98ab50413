"""Executors of a study: in-process tasks, and one BLAS thread per worker process."""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import multiprocessing
import os
import sys
import threading
import time
from pathlib import Path

import pytest
from threadpoolctl import threadpool_info

from infoacq.sim.executors import (
    InlineExecutor,
    fork_safe,
    process_pool,
    study_executor,
    worker_start_method,
)


def _blas_threads() -> list[int]:
    return [pool["num_threads"] for pool in threadpool_info() if pool["user_api"] == "blas"]


def _pid() -> int:
    return os.getpid()


@pytest.mark.slow
def test_worker_processes_use_one_blas_thread() -> None:
    import numpy as np

    np.ones(1) @ np.ones(1)  # make sure numpy's BLAS is loaded here too
    assert _blas_threads(), "numpy should expose its BLAS to threadpoolctl"
    pool = process_pool(1)
    try:
        in_worker = pool.submit(_blas_threads).result(timeout=120)
        assert in_worker and all(n == 1 for n in in_worker)
        assert pool.submit(_pid).result(timeout=60) != os.getpid()
    finally:
        pool.shutdown(wait=True)


#: Set by a test in this process after import: a forked worker sees the parent's value.
_PARENT_STATE: list[str] = []


def _parent_state() -> list[str]:
    return list(_PARENT_STATE)


def test_start_method_forks_only_while_single_threaded() -> None:
    methods = multiprocessing.get_all_start_methods()
    other = "forkserver" if "forkserver" in methods else "spawn"
    single = threading.active_count() == 1
    expected = "fork" if single and sys.platform == "linux" and "fork" in methods else other
    assert worker_start_method() == expected
    release = threading.Event()
    helper = threading.Thread(target=release.wait)
    helper.start()
    try:
        assert worker_start_method() == other
    finally:
        release.set()
        helper.join()
    # A thread declared fork-safe (the CLI's stop-signal watcher) does not count.
    release.clear()
    watcher = threading.Thread(target=release.wait)
    fork_safe(watcher)
    watcher.start()
    try:
        assert worker_start_method() == expected
    finally:
        release.set()
        watcher.join()


@pytest.mark.skipif(
    sys.platform != "linux" or threading.active_count() != 1, reason="forked workers only"
)
def test_forked_workers_start_with_the_parents_state() -> None:
    _PARENT_STATE[:] = ["set after import"]
    try:
        pool = process_pool(2)
        try:
            assert len(pool._processes) == 2  # started when the pool was created
            assert pool.submit(_parent_state).result(timeout=60) == ["set after import"]
        finally:
            pool.shutdown(wait=True)
    finally:
        _PARENT_STATE.clear()


def test_inline_executor_runs_at_submit_and_keeps_exceptions() -> None:
    done = InlineExecutor().submit(_pid)
    assert done.done() and done.result() == os.getpid()
    failed = InlineExecutor().submit(int, "not a number")
    assert isinstance(failed.exception(), ValueError)


def test_study_executor_choice() -> None:
    with contextlib.ExitStack() as stack, cf.ThreadPoolExecutor(1) as given:
        chosen = study_executor(
            stack, executor=given, cluster=None, workers=4, tasks=9, max_in_flight=None
        )
        assert (chosen.pool, chosen.window, chosen.own_pool) == (given, 64, None)
        inline = study_executor(
            stack, executor=None, cluster=None, workers=4, tasks=1, max_in_flight=None
        )
        assert isinstance(inline.pool, InlineExecutor) and inline.window == 1
        own = study_executor(
            stack, executor=None, cluster=None, workers=2, tasks=5, max_in_flight=3
        )
        try:
            assert own.pool is own.own_pool and own.window == 3
        finally:
            assert own.own_pool is not None
            own.own_pool.shutdown(wait=True)


@pytest.mark.parametrize("cluster", ["nowhere", "local:2"])
@pytest.mark.slow
def test_a_bad_cluster_address_is_a_config_error(cluster: str) -> None:
    from infoacq.errors import ConfigError

    with contextlib.ExitStack() as stack, pytest.raises(ConfigError, match="cluster must be"):
        study_executor(
            stack, executor=None, cluster=cluster, workers=1, tasks=2, max_in_flight=None
        )


def _signal_masks(pid: int | None = None) -> tuple[int, int, int]:
    """The ``SigIgn``, ``SigBlk`` and ``SigCgt`` masks of process ``pid`` (this one by
    default)."""
    fields = dict(
        line.split(":\t", 1)
        for line in Path(f"/proc/{pid or 'self'}/status").read_text().splitlines()
        if ":\t" in line
    )
    return int(fields["SigIgn"], 16), int(fields["SigBlk"], 16), int(fields["SigCgt"], 16)


def _ignored_and_blocked(pid: int | None = None) -> tuple[int, int]:
    """The ``SigIgn`` and ``SigBlk`` masks of process ``pid`` (this one by default)."""
    return _signal_masks(pid)[:2]


@pytest.mark.slow
@pytest.mark.skipif(not os.path.isdir("/proc"), reason="reads signal masks from /proc")
@pytest.mark.parametrize("method", ["forkserver", "fork"])
def test_workers_and_the_forkserver_leave_stop_signals_to_the_parent(
    method: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    import signal
    from multiprocessing import forkserver

    from infoacq.sim import executors
    from infoacq.sim.executors import stop_forkserver, stop_process_pool

    if method not in multiprocessing.get_all_start_methods():
        pytest.skip(f"no {method} start method here")
    # Both ways a pool starts its workers (fork while single-threaded, else the forkserver).
    monkeypatch.setattr(executors, "worker_start_method", lambda: method)
    before = signal.pthread_sigmask(signal.SIG_BLOCK, [])
    pool = process_pool(1)
    server = None
    try:
        ignored, blocked, caught = pool.submit(_signal_masks).result(timeout=120)
        worker = pool.submit(_pid).result(timeout=60)
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
            os.kill(worker, sig)  # left to this process: the worker carries on
        assert pool.submit(_pid).result(timeout=60) == worker
        if method == "forkserver":
            server = forkserver._forkserver._forkserver_pid  # type: ignore[attr-defined]
            server_ignored, server_blocked = _ignored_and_blocked(server)
    finally:
        stop_process_pool(pool)
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        bit = 1 << (sig - 1)
        # worker_init: caught (ignored while the parent lives, an exit once it has ended),
        # not blocked, so that a worker whose parent died ends on a stop signal.
        assert caught & bit and not (ignored | blocked) & bit, sig.name
        if server is not None:
            assert (server_ignored | server_blocked) & bit, sig.name
    assert signal.pthread_sigmask(signal.SIG_BLOCK, []) == before  # restored here
    # stop_process_pool also stopped the forkserver (if one ran), and reaped it.
    assert forkserver._forkserver._forkserver_pid is None  # type: ignore[attr-defined]
    if server is not None:
        with pytest.raises(ChildProcessError):
            os.waitpid(server, os.WNOHANG)
    stop_forkserver()  # stopping a stopped one is harmless


def test_a_cluster_without_dask_is_refused_before_anything_is_written(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import importlib.util

    from infoacq.errors import ConfigError
    from infoacq.sim.study import run_study
    from tests.helpers import tiny_scenario

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util,
        "find_spec",
        lambda name, *a: None if name == "distributed" else real(name, *a),
    )
    out = tmp_path / "study"
    with pytest.raises(ConfigError, match=r"infoacq\[dask\]"):
        run_study(tiny_scenario(), out, cluster="local", progress=False)
    assert not out.exists()


def _bytes(size: int) -> bytes:
    return b"x" * size


@pytest.mark.slow
@pytest.mark.skipif(not os.path.isdir("/proc"), reason="reads a worker's wait channel from /proc")
def test_stopping_a_pool_whose_worker_is_writing_its_result_ends_the_manager_thread() -> None:
    """A worker killed part way through writing its result left the pool's manager thread
    waiting for the rest of the message for ever (this process holds the pipe's write end),
    and the interpreter's exit waiting for that thread: a stopped study printed its line and
    then never ended."""
    from infoacq.sim.executors import stop_process_pool

    pool = process_pool(1)
    worker = pool.submit(_pid).result(timeout=120)
    manager = pool._executor_manager_thread  # type: ignore[attr-defined]
    assert manager is not None
    interval = sys.getswitchinterval()
    sys.setswitchinterval(0.05)  # the manager thread reads slowly while this one computes
    try:
        future = pool.submit(_bytes, 300_000_000)
        deadline = time.monotonic() + 120
        wchan = Path(f"/proc/{worker}/wchan")
        while "pipe_write" not in wchan.read_text() and time.monotonic() < deadline:
            sum(range(10_000))  # holds the GIL most of the time
        writing = "pipe_write" in wchan.read_text()
        stop_process_pool(pool)  # kills the worker in the middle of its write
    finally:
        sys.setswitchinterval(interval)
    assert writing, "the worker never blocked writing its result"
    assert not (future.done() and not future.cancelled() and future.exception() is None)
    manager.join(timeout=30)
    assert not manager.is_alive()
