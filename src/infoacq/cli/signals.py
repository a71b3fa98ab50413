"""Stop signals: SIGINT, SIGTERM and SIGHUP stop a command like Ctrl-C, with exit status
``128 + signal number``."""

from __future__ import annotations

import contextlib
import signal
from collections.abc import Iterator

__all__ = ["EXIT_INTERRUPTED", "STOP_SIGNALS"]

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


@contextlib.contextmanager
def _stop_signals_interrupt() -> Iterator[None]:
    """While the block runs, SIGINT, SIGTERM and SIGHUP raise :class:`_Stopped` (a
    ``KeyboardInterrupt``) once; later ones are ignored so that the shutdown they started
    (stopping workers, removing temporaries) is not cut short. Outside the main thread,
    nothing is changed."""
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    received: list[int] = []

    def stop(signum: int, frame: object) -> None:
        if not received:
            received.append(signum)
            raise _Stopped(signum)

    previous = {sig: signal.signal(sig, stop) for sig in STOP_SIGNALS}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
