"""Two halves of a large batch on two threads (for compiled kernels that release the GIL).

The planners' compiled kernels (``numba`` with ``nogil=True``) loop over a batch one element
at a time; running two halves of a large batch on two threads halves the wall time on a
machine with two free cores and leaves every element's arithmetic, hence every result bit,
unchanged. Small batches, and processes restricted to one core, run on the calling thread.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable
from typing import TypeVar

__all__ = ["PARALLEL_MIN_BATCH", "halves", "usable_cores"]

#: Batches of at least this many elements are split over two threads.
PARALLEL_MIN_BATCH = 1 << 12

T = TypeVar("T")


def usable_cores() -> int:
    """The cores this process may run on (its affinity mask where the platform has one)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - platforms without affinity masks
        return os.cpu_count() or 1


def halves(run: Callable[[int, int], T], size: int, *, work: int | None = None) -> list[T]:
    """``[run(0, size)]``, or ``[run(0, h), run(h, size)]`` with ``h = size // 2`` on two
    threads when ``work`` (the batch elements behind the ``size`` items; default ``size``)
    is at least ``PARALLEL_MIN_BATCH``, ``size >= 2`` and two cores are usable.

    ``run(lo, hi)`` must process batch elements ``lo..hi-1`` only, without the GIL for its
    bulk (a compiled ``nogil`` kernel), and be safe to run concurrently with itself on a
    disjoint range. The second half runs on a short-lived thread that has ended when this
    returns (no thread outlives the call, so e.g. forking worker processes stays safe).
    """
    if (size if work is None else work) < PARALLEL_MIN_BATCH or size < 2 or usable_cores() < 2:
        return [run(0, size)]
    h = size // 2
    box: list[T] = []
    errors: list[BaseException] = []

    def second() -> None:
        try:
            box.append(run(h, size))
        except BaseException as exc:  # re-raised in the calling thread
            errors.append(exc)

    worker = threading.Thread(target=second, name="infoacq-half", daemon=True)
    worker.start()
    try:
        first = run(0, h)
    finally:
        worker.join()
    if errors:
        raise errors[0]
    return [first, box[0]]
