"""Two halves of a large batch on two threads (for compiled kernels that release the GIL).

The planners' compiled kernels (``numba`` with ``nogil=True``) loop over a batch one element
at a time; running two halves of a large batch on two threads halves the wall time on a
machine with two free cores and leaves every element's arithmetic, hence every result bit,
unchanged. Small batches, and processes restricted to one core, run on the calling thread.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import TypeVar

__all__ = ["PARALLEL_MIN_BATCH", "halves", "usable_cores"]

#: Batches of at least this many elements are split over two threads.
PARALLEL_MIN_BATCH = 1 << 12

T = TypeVar("T")
_POOL: dict[str, ThreadPoolExecutor] = {}


def usable_cores() -> int:
    """The cores this process may run on (its affinity mask where the platform has one)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - platforms without affinity masks
        return os.cpu_count() or 1


def halves(run: Callable[[int, int], T], size: int) -> list[T]:
    """``[run(0, size)]``, or ``[run(0, h), run(h, size)]`` with ``h = size // 2`` on two
    threads when ``size >= PARALLEL_MIN_BATCH`` and two cores are usable.

    ``run(lo, hi)`` must process batch elements ``lo..hi-1`` only, without the GIL for its
    bulk (a compiled ``nogil`` kernel), and be safe to run concurrently with itself on a
    disjoint range.
    """
    if size < PARALLEL_MIN_BATCH or usable_cores() < 2:
        return [run(0, size)]
    h = size // 2
    pool = _POOL.get("pool")
    if pool is None:
        pool = _POOL["pool"] = ThreadPoolExecutor(max_workers=1, thread_name_prefix="infoacq")
    later = pool.submit(run, h, size)
    first = run(0, h)
    return [first, later.result()]
