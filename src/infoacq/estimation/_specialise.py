"""Size-specialised compiled kernels kept in numba's on-disk cache, and a word when they
are compiled.

A kernel generated for sizes baked in as closure constants (``make_kernel(n, p, n_d)``)
is, to numba's cache, one function: its index file is named by the module, the qualified
name and the line, and its data files are numbered in the order sizes were added to that
index. Two processes that compile two sizes at once (a parallel first run) each add their
size as entry 1 and write their code to the same data file, so one size's entry can load
the other's machine code. :func:`own_cache_entry` names each size's function apart, so
that each has its own index and data files (numba's key also includes the closure
constants): processes that compile the same size at once write the same entry, atomically.

:func:`announce_compiling` prints one line when a kernel is about to be compiled rather
than loaded from the cache (numba's ``numba:compile`` event fires on cache misses only).
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import Any, TypeVar

__all__ = ["COMPILE_SECONDS", "announce_compiling", "own_cache_entry"]

F = TypeVar("F", bound=Callable[..., Any])

#: What the first study after an install spends compiling the kernels, which the line says:
#: the small scenario with every policy in a fresh cache took 85 s on a 2-core machine and
#: 95-100 s on a loaded one (a warm cache: 8-10 s).
COMPILE_SECONDS = 90


def own_cache_entry(body: F, sizes: tuple[int, ...]) -> F:
    """``body`` (a kernel body generated for ``sizes``; ``-1``: read from the arrays) renamed
    so that numba's on-disk cache keeps it apart from the other sizes' bodies."""
    tag = "_".join("any" if size < 0 else str(size) for size in sizes)
    body.__qualname__ = f"{body.__qualname__}_{tag}"
    body.__name__ = f"{body.__name__}_{tag}"
    return body


_announced = {"listener": False}


def announce_compiling(line: str | None = None) -> None:
    """From now on, print ``line`` (default: that the kernels are being compiled, once per
    install, about :data:`COMPILE_SECONDS` s) on stderr before the first compilation of one
    of infoacq's kernels (a kernel loaded from numba's cache says nothing). Processes forked
    later (a study's workers) inherit this and share its "said": the line comes once."""
    if _announced["listener"]:
        return
    import multiprocessing

    from numba.core import event

    said = multiprocessing.RawValue("b", 0)  # shared with the processes forked later

    text = line or (
        "infoacq: compiling the planning kernels (once per install, about"
        f" {COMPILE_SECONDS} s; later runs load them from numba's cache)"
    )

    class _Announce(event.Listener):
        def on_start(self, ev: Any) -> None:
            dispatcher = (ev.data or {}).get("dispatcher")
            module = getattr(getattr(dispatcher, "py_func", None), "__module__", "") or ""
            if not said.value and module.startswith("infoacq."):
                said.value = 1
                print(text, file=sys.stderr, flush=True)

        def on_end(self, ev: Any) -> None:
            pass

    event.register("numba:compile", _Announce())
    _announced["listener"] = True
