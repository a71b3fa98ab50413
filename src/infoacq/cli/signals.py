"""Stop signals: SIGINT, SIGTERM and SIGHUP stop a command like Ctrl-C, with exit status
``128 + signal number``.

Python runs a signal handler in the main thread between two bytecodes, so a long compiled
(numba) loop there, such as a big plan, would delay it until the loop returns. A stop signal
that the main thread has not acted on within :data:`STOP_GRACE_SECONDS` therefore ends the
process from a watching thread, with the same line and exit status (:func:`stop_line`).
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
from collections.abc import Callable, Iterator

__all__ = ["EXIT_INTERRUPTED", "STOP_GRACE_SECONDS", "STOP_SIGNALS", "stop_line"]

EXIT_INTERRUPTED = 128 + signal.SIGINT
"""Exit status after Ctrl-C; after another stop signal it is ``128 + its number``."""


#: Signals that stop a command like Ctrl-C (those this platform has).
STOP_SIGNALS = tuple(
    getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name)
)


class _Stopped(KeyboardInterrupt):
    """A stop signal (SIGINT, SIGTERM, SIGHUP) raised in the main thread like Ctrl-C."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _exit_status(exc: KeyboardInterrupt) -> int:
    return 128 + exc.signum if isinstance(exc, _Stopped) else EXIT_INTERRUPTED


def _signal_name(exc: KeyboardInterrupt) -> str:
    return signal.Signals(exc.signum).name if isinstance(exc, _Stopped) else "SIGINT"


#: Seconds the main thread has to act on a stop signal before a watching thread ends the
#: process in its place (the main thread is then busy in compiled code).
STOP_GRACE_SECONDS = 2.0

#: What a command says when a stop signal ends it (:func:`stop_line`), innermost last.
_stop_lines: list[Callable[[str], str]] = []


@contextlib.contextmanager
def stop_line(line: Callable[[str], str]) -> Iterator[None]:
    """While the block runs, ``line(signal_name)`` (e.g. "infoacq: interrupted (SIGTERM);
    12 of 30 runs are saved ...") is the line printed when a stop signal has to end the
    process without the main thread (:func:`_stop_signals_interrupt`)."""
    _stop_lines.append(line)
    try:
        yield
    finally:
        _stop_lines.remove(line)


def _interrupted_line(name: str) -> str:
    return _stop_lines[-1](name) if _stop_lines else f"infoacq: interrupted ({name})"


@contextlib.contextmanager
def _stop_signals_interrupt() -> Iterator[None]:
    """While the block runs, SIGINT, SIGTERM and SIGHUP raise :class:`_Stopped` (a
    ``KeyboardInterrupt``) once; later ones are ignored so that the shutdown they started
    (stopping workers, removing temporaries) is not cut short. Outside the main thread,
    nothing is changed.

    A stop signal whose handler has not run within :data:`STOP_GRACE_SECONDS` (the main
    thread is in a long compiled loop) ends the process from a watching thread woken by the
    signal (``signal.set_wakeup_fd``): it prints :func:`stop_line`'s line and exits with
    ``128 + signal number``. Files are written atomically and stale temporaries are removed
    when a study resumes, worker processes end with their parent
    (:func:`infoacq.sim.executors.worker_init`) and the study lock with the process.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    received: list[int] = []
    handled = threading.Event()

    def stop(signum: int, frame: object) -> None:
        handled.set()
        if not received:
            received.append(signum)
            raise _Stopped(signum)

    previous = {sig: signal.signal(sig, stop) for sig in STOP_SIGNALS}
    try:
        with _watch_stop_signals(handled):
            yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


@contextlib.contextmanager
def _watch_stop_signals(handled: threading.Event) -> Iterator[None]:
    """Run :func:`_end_if_not_handled` in a thread woken by every signal while the block runs."""
    read_fd, write_fd = os.pipe()
    os.set_blocking(write_fd, False)
    try:
        previous = signal.set_wakeup_fd(write_fd, warn_on_full_buffer=False)
    except (ValueError, OSError):  # pragma: no cover - no wake-up descriptor here
        os.close(read_fd)
        os.close(write_fd)
        yield
        return
    _own_wakeup_fds.add(write_fd)
    watcher = threading.Thread(
        target=_end_if_not_handled,
        args=(read_fd, handled),
        name="infoacq-stop-signals",
        daemon=True,
    )
    from ..sim.executors import fork_safe

    fork_safe(watcher)  # it only waits in os.read: forking beside it is safe
    watcher.start()
    try:
        yield
    finally:
        signal.set_wakeup_fd(previous)
        _own_wakeup_fds.discard(write_fd)
        os.close(write_fd)  # the watcher reads the end of the pipe and returns
        watcher.join(timeout=5)
        os.close(read_fd)


def _end_if_not_handled(read_fd: int, handled: threading.Event) -> None:
    """Wait for a stop signal on ``read_fd``; unless its handler runs within
    :data:`STOP_GRACE_SECONDS`, print the command's stop line and end the process."""
    while True:
        try:
            data = os.read(read_fd, 64)
        except OSError:  # pragma: no cover - the pipe closed under us
            return
        if not data:
            return
        stops = [signum for signum in data if signum in STOP_SIGNALS]
        if not stops:
            continue
        if handled.wait(STOP_GRACE_SECONDS):
            return  # the main thread acts on it (and ignores later ones)
        line = _interrupted_line(signal.Signals(stops[0]).name)
        with contextlib.suppress(OSError):
            os.write(2, f"{line}\n".encode())
        os._exit(128 + stops[0])


#: Wake-up descriptors this process set (:func:`_watch_stop_signals`).
_own_wakeup_fds: set[int] = set()


def _forget_wakeup_in_child() -> None:
    """A process forked while a command runs (a pool worker) must not wake the parent's
    watcher with its own signals: clear the wake-up descriptor it inherited."""
    if _own_wakeup_fds:
        with contextlib.suppress(ValueError, OSError):
            signal.set_wakeup_fd(-1)
        _own_wakeup_fds.clear()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_wakeup_in_child)
