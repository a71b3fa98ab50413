"""Where a study's tasks execute: in-process, on a local process pool, or on Dask.

Each executor is a ``concurrent.futures.Executor``; :func:`study_executor` picks one from the
arguments of :func:`infoacq.sim.study.run_study` and says how many tasks to keep in flight.
Worker processes leave Ctrl-C, SIGTERM and SIGHUP to the parent while it lives (it handles
them and stops the workers and the forkserver, so that none is left behind), end when the
parent ends however it ends (``kill -9``, the OOM killer; :func:`worker_init`), and use one
BLAS thread each (``threadpoolctl``), so that ``W`` workers on ``W`` cores do not
oversubscribe them.

On Linux, a pool created while the parent runs a single thread forks its workers from the
parent (:func:`worker_start_method`): they start at once with everything the parent has
imported, instead of waiting for a fork server to import the study's modules again (about
as long as a dozen episodes). The workers are started when the pool is created, before the
study starts its progress-bar thread. Elsewhere, or with other threads running, the fork
server (or ``spawn``) is used.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import multiprocessing
import os
import re
import signal
import sys
import threading
import weakref
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

from threadpoolctl import threadpool_limits

from ..errors import ConfigError

__all__ = [
    "InlineExecutor",
    "StudyExecutor",
    "check_dask_available",
    "dask_executor",
    "fork_safe",
    "process_pool",
    "stop_forkserver",
    "stop_process_pool",
    "study_executor",
    "worker_init",
    "worker_start_method",
]

#: Modules a forkserver imports once, so that each new worker starts with them loaded.
_WORKER_PRELOAD = ["infoacq.sim.study", "infoacq.sim.episode"]


class InlineExecutor(cf.Executor):
    """Runs each task in the calling process when it is submitted (``workers=1``)."""

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> cf.Future[Any]:
        future: cf.Future[Any] = cf.Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except Exception as exc:
            future.set_exception(exc)
        return future


#: Signals a worker leaves to the parent: Ctrl-C, ``kill``, a closed terminal.
_PARENT_SIGNALS = tuple(
    getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name)
)

#: Seconds between two checks of the portable fallback of :func:`_die_with_parent`.
ORPHAN_POLL_SECONDS = 0.5

_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


def worker_init(parent: int | None = None) -> None:
    """Initialise a worker process: leave the stop signals to the parent, end with the
    parent, use one BLAS thread.

    Ctrl-C (and a closed terminal's SIGHUP, or a SIGTERM sent to the whole group) reaches
    every process of the group; only the parent acts on it and then kills the workers
    (:func:`stop_process_pool`), so that a study stops cleanly, says so in one line and
    prints no traceback per worker. A worker therefore does nothing on a stop signal while
    its parent lives; once the parent has ended it exits on one (:func:`_orphan_exit`).
    Workers compute episodes and write nothing, so killing them loses nothing.

    A parent that ends without stopping its workers (``kill -9``, the OOM killer) takes
    them with it (:func:`_die_with_parent`), so that none keeps computing or holds the
    study's folder.

    Args:
        parent: the PID of the process that created the pool (default: this process's
            parent); a worker whose creator has already ended exits at once.
    """
    _die_with_parent(parent)
    for sig in _PARENT_SIGNALS:
        signal.signal(sig, _orphan_exit)
    unblock = getattr(signal, "pthread_sigmask", None)
    if unblock is not None:  # blocked while the pool started (_helpers_block_stop_signals)
        unblock(signal.SIG_UNBLOCK, _PARENT_SIGNALS)
    threadpool_limits(limits=1)  # BLAS and OpenMP pools alike


#: The parent PID a worker saw when it started (:func:`_die_with_parent`).
_started_under: list[int] = []


def _orphaned() -> bool:
    """Whether this worker's parent has ended (it was re-parented since it started)."""
    return bool(_started_under) and os.getppid() != _started_under[0]


def _orphan_exit(signum: int, frame: object) -> None:
    """A worker's handler of the stop signals: nothing while the parent lives (the parent
    handles the signal and stops the pool), exit with ``128 + signum`` once it has ended."""
    if _orphaned():
        os._exit(128 + signum)


def _die_with_parent(creator: int | None) -> None:
    """Make this worker end when its parent process ends.

    On Linux the kernel sends it SIGKILL then (``prctl(PR_SET_PDEATHSIG)``; a forkserver's
    workers' parent is the forkserver, which ends with the study). Elsewhere a daemon thread
    checks every :data:`ORPHAN_POLL_SECONDS` whether the worker was re-parented and then
    exits. A worker whose parent (or ``creator``) ended before this ran exits at once.
    """
    _started_under[:] = [os.getppid()]
    armed = False
    if sys.platform == "linux":
        with contextlib.suppress(Exception):
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            armed = libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0
    if not _alive(creator) or (creator == _started_under[0] and os.getppid() != creator):
        os._exit(128 + signal.SIGKILL)
    if not armed:
        threading.Thread(target=_watch_parent, name="infoacq-orphan-watch", daemon=True).start()


def _alive(pid: int | None) -> bool:
    """Whether process ``pid`` exists (``None``: not known, taken as alive)."""
    if pid is None:
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # it exists, but belongs to someone else
        return True
    return True


def _watch_parent() -> None:  # pragma: no cover - where prctl is missing (not Linux)
    """The portable fallback of :func:`_die_with_parent`: exit once re-parented."""
    import time

    while not _orphaned():
        time.sleep(ORPHAN_POLL_SECONDS)
    os._exit(128 + signal.SIGTERM)


def _ready() -> None:
    """A task that does nothing (submitted to start a pool's workers)."""


#: Threads that hold no lock a forked child could need (:func:`fork_safe`).
_fork_safe_threads: weakref.WeakSet[threading.Thread] = weakref.WeakSet()


def fork_safe(thread: threading.Thread) -> None:
    """Declare that ``thread`` holds no lock a forked child could need (it only waits in a
    system call), so that it does not stop :func:`worker_start_method` from forking."""
    _fork_safe_threads.add(thread)


def worker_start_method() -> str:
    """How a new pool starts its workers: ``"fork"`` on Linux while this process runs a
    single thread besides those declared :func:`fork_safe` (forking a process with other
    threads can leave a lock held in the child), else ``"forkserver"`` where available (safe
    with threads, such as a progress bar or a Dask client), else ``"spawn"``."""
    methods = multiprocessing.get_all_start_methods()
    others = [t for t in threading.enumerate() if t not in _fork_safe_threads]
    if sys.platform == "linux" and "fork" in methods and len(others) == 1:
        return "fork"
    return "forkserver" if "forkserver" in methods else "spawn"


def process_pool(workers: int) -> cf.ProcessPoolExecutor:
    """A local pool of ``workers`` processes initialised by :func:`worker_init`.

    The workers are started with :func:`worker_start_method`; forked workers are started
    here, before the caller can start a thread. Helper processes (the resource tracker, the
    forkserver) and forked workers start with the stop signals blocked
    (:func:`_helpers_block_stop_signals`).
    """
    method = worker_start_method()
    ctx: Any = multiprocessing.get_context(method)
    with _helpers_block_stop_signals():
        if method == "forkserver":
            from multiprocessing import forkserver

            ctx.set_forkserver_preload(_WORKER_PRELOAD)
            forkserver.ensure_running()
        pool = cf.ProcessPoolExecutor(
            max_workers=workers,
            mp_context=ctx,
            initializer=worker_init,
            initargs=(os.getpid(),),
        )
        if method == "fork":
            pool.submit(_ready)  # forks every worker now (then starts the pool's own thread)
    return pool


@contextlib.contextmanager
def _helpers_block_stop_signals() -> Iterator[None]:
    """Start multiprocessing's helper processes (the resource tracker and the forkserver)
    with the stop signals blocked, which they inherit: a Ctrl-C or a closed terminal's SIGHUP
    reaches the whole process group, and only the parent must act on it (the helpers end
    when it stops them or exits). In this process a signal that arrives meanwhile is only
    delayed, not lost. Without ``pthread_sigmask`` (Windows) nothing is changed."""
    from multiprocessing import resource_tracker

    block = getattr(signal, "pthread_sigmask", None)
    if block is None:  # pragma: no cover - not on POSIX
        yield
        return
    previous = block(signal.SIG_BLOCK, _PARENT_SIGNALS)
    try:
        resource_tracker.ensure_running()  # (it unblocks SIGINT and SIGTERM when done)
        block(signal.SIG_BLOCK, _PARENT_SIGNALS)
        yield
    finally:
        block(signal.SIG_SETMASK, previous)


def stop_process_pool(pool: cf.ProcessPoolExecutor) -> None:
    """Cancel the pending tasks, kill the pool's processes and wait for them (after Ctrl-C,
    a termination signal or an error), then stop the forkserver (:func:`stop_forkserver`)."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    # Taken before shutdown(), which forgets them (sets the attributes to None).
    manager = getattr(pool, "_executor_manager_thread", None)
    result_queue = getattr(pool, "_result_queue", None)
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in processes:
        with contextlib.suppress(Exception):
            proc.kill()  # workers leave SIGTERM to this process (worker_init)
    for proc in processes:
        with contextlib.suppress(Exception):
            proc.join(timeout=5)
    # A worker killed while it wrote its result leaves part of a message in the result pipe,
    # and the manager thread would wait for the rest for ever (and this interpreter's exit
    # for the thread): this process holds the pipe's write end too. With the workers gone,
    # close it: the thread then reads the end of the pipe and stops.
    with contextlib.suppress(Exception):
        result_queue._writer.close()  # type: ignore[union-attr]
    # The pool's manager thread closes its wake-up pipe when it sees the workers gone; at
    # interpreter exit CPython 3.11 writes to that pipe unlocked, so a thread still closing
    # it then prints an ignored OSError (EBADF) after the one-line message. Take the thread
    # out of that exit hook's list, then wait for it.
    if manager is not None:
        from concurrent.futures import process as cf_process

        with contextlib.suppress(Exception):
            cf_process._threads_wakeups.pop(manager, None)
        with contextlib.suppress(Exception):
            manager.join(timeout=5)
    stop_forkserver()


def stop_forkserver() -> None:
    """Stop this process's ``forkserver`` (if it runs) and wait for it.

    The forkserver holds the caller's stdout and stderr; it would otherwise live until this
    process exits. The next process pool starts a new one.
    """
    from multiprocessing import forkserver

    server = getattr(forkserver, "_forkserver", None)
    stop = getattr(server, "_stop", None)  # CPython >= 3.8
    if stop is not None:
        with contextlib.suppress(Exception):
            stop()


def check_dask_available(cluster: str | None) -> None:
    """Refuse ``cluster`` at once if Dask distributed is not installed (before a study writes
    anything).

    Raises:
        ConfigError: naming the extra to install.
    """
    if cluster is None:
        return
    import importlib.util

    if importlib.util.find_spec("distributed") is None:
        raise ConfigError(
            f"cluster={cluster!r} needs Dask distributed; install it with"
            " pip install 'infoacq[dask]'"
        )


@contextlib.contextmanager
def dask_executor(cluster: str, workers: int) -> Iterator[tuple[cf.Executor, int]]:
    """A Dask ``ClientExecutor`` and the cluster's total number of worker threads.

    Args:
        cluster: ``"local"`` starts a ``distributed.LocalCluster`` of ``workers`` processes
            with one thread each; ``"tcp://host:port"`` connects to a running scheduler.
        workers: the size of a local cluster.
    """
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise ConfigError(
            f"cluster={cluster!r} needs Dask distributed; install it with"
            " pip install 'infoacq[dask]'"
        ) from None
    local = None
    try:
        if cluster == "local":
            local = LocalCluster(
                n_workers=max(1, workers),
                threads_per_worker=1,
                processes=True,
                dashboard_address=":0",
            )
            client = Client(local)
        elif re.match(r"^[a-z]+://", cluster):
            client = Client(cluster, timeout="20s")
        else:
            raise ConfigError(
                f"cluster must be 'local' or a scheduler address like tcp://host:8786;"
                f" got {cluster!r}"
            )
    except OSError as exc:
        if local is not None:
            local.close()
        raise ConfigError(f"cannot connect to the Dask scheduler at {cluster}: {exc}") from None
    try:
        threads = sum(client.nthreads().values()) or max(1, workers)
        yield client.get_executor(pure=False), threads
    finally:
        client.close()
        if local is not None:
            local.close()


@dataclass(frozen=True)
class StudyExecutor:
    """The executor of a study and how to drive it.

    Attributes:
        pool: where tasks are submitted.
        window: most tasks submitted but not finished at once.
        own_pool: the process pool the study started (it stops it), else ``None``.
    """

    pool: cf.Executor
    window: int
    own_pool: cf.ProcessPoolExecutor | None = None


def study_executor(
    stack: contextlib.ExitStack,
    *,
    executor: cf.Executor | None,
    cluster: str | None,
    workers: int,
    tasks: int,
    max_in_flight: int | None,
) -> StudyExecutor:
    """Choose the executor of a study (see :func:`infoacq.sim.study.run_study`).

    A caller's ``executor`` is used as given (not shut down), ``cluster`` opens a Dask client
    on ``stack``, ``workers == 1`` (or a single task) runs in-process, else a local process
    pool of ``min(workers, tasks)`` processes is started; the caller stops it.
    """
    if executor is not None:
        return StudyExecutor(executor, max_in_flight or 64)
    if cluster is not None:
        pool, threads = stack.enter_context(dask_executor(cluster, workers))
        return StudyExecutor(pool, max_in_flight or 2 * threads)
    if workers == 1 or tasks == 1:
        return StudyExecutor(InlineExecutor(), 1)
    own = process_pool(min(workers, tasks))
    return StudyExecutor(own, max_in_flight or 2 * workers, own)
