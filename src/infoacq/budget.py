"""The work-and-memory budget: one limit, estimated before allocating.

A scenario declares its budget once, ``[planner] memory`` (GiB, default
:data:`DEFAULT_MEMORY_GIB`): the most memory one plan may take, re-acquisition search and
sampled target paths included; map files are held to it too. Every component that can
allocate in proportion to a user's numbers estimates its bytes with a pure, cheap function of
those numbers *before* allocating, and :func:`check_memory` compares the estimate with the
budget and refuses in one line that names the key to change and the largest value that fits:

* :func:`layer_bytes` / :func:`expansion_bytes`: the nodes of a search layer and the
  expansion of a layer into its successors (every planner, and the certificate's exact
  layers, expand through :func:`infoacq.planning.tree.expand`; a target with ``K`` samples
  multiplies each node's covariance blocks by ``K``);
* :func:`certificate_state_bytes`: the certificate per reachable state it visits; its work
  budget is capped by :func:`certificate_states`, so it never exceeds the budget (past its
  work budget the bound is relaxed soundly);
* :func:`detection_search_bytes`: one depth of the re-acquisition search (nodes × particles);
* :func:`grid_bytes`: loading an occupancy grid of a given cell count (``.npy`` header or
  PNG size read before the file);
* :func:`max_scenario_bytes`: the largest scenario file read;
* :func:`plan_floor_bytes`: what a plan of horizon ``N`` holds per depth whatever it prunes
  (the path, the target paths, the certificate's per-depth bounds), for the load-time horizon
  limit.

The budget in force is a context variable (:func:`memory_budget`, set with
:func:`using_memory`), so that the one declared value reaches every planner without a
parameter on each of them; outside any :func:`using_memory` block it is the default.
Anytime planners catch :class:`~infoacq.errors.MemoryBudgetError` and return their best plan
so far; exact ones let it through (a one-line refusal).
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from contextvars import ContextVar

from .errors import MemoryBudgetError

__all__ = [
    "CERTIFICATE_COPIES",
    "DEFAULT_MEMORY",
    "DEFAULT_MEMORY_GIB",
    "EXPANSION_COPIES",
    "FLOAT_BYTES",
    "GIB",
    "GRID_BYTES_PER_CELL",
    "MEMORY_KEY",
    "PLAN_BYTES_PER_DEPTH",
    "PLAN_BYTES_PER_DEPTH_BLOCK",
    "PNG_BYTES_PER_PIXEL",
    "SCENARIO_BYTES_PER_BYTE",
    "SEARCH_BYTES_PER_PAIR",
    "budget_text",
    "certificate_state_bytes",
    "certificate_states",
    "check_memory",
    "detection_search_bytes",
    "expansion_bytes",
    "format_bytes",
    "grid_bytes",
    "largest_fitting",
    "layer_bytes",
    "max_scenario_bytes",
    "memory_budget",
    "node_bytes",
    "plan_floor_bytes",
    "using_memory",
]

GIB = 2**30
#: The default budget, in GiB (``[planner] memory``).
DEFAULT_MEMORY_GIB = 2.0
#: The default budget in bytes.
DEFAULT_MEMORY = int(DEFAULT_MEMORY_GIB * GIB)
#: The scenario key that sets the budget (named by every refusal).
MEMORY_KEY = "planner.memory"
#: Bytes of one float64 (and of one index).
FLOAT_BYTES = 8

#: Copies of the successor layer alive at the peak of an expansion: the per-chunk parts, their
#: concatenation and the merged sub-layer (measured: ``tests/test_budget.py``).
EXPANSION_COPIES = 3
#: Bytes per (robot node, particle) pair of one depth of the re-acquisition search: the
#: detections, their packed sets and the sensor's broadcast temporaries (two float64 planar
#: differences and the squared distances; measured: ``tests/test_budget.py``).
SEARCH_BYTES_PER_PAIR = 48
#: Bytes per cell of loading a grid besides the file's own array: the comparison with 0, the
#: boolean grid and its read-only copy (measured: ``tests/test_budget.py``).
GRID_BYTES_PER_CELL = 3
#: Bytes per pixel of a PNG once read: float32 RGBA (16), as float64 (32), its grey level
#: and the alpha-composited grey (8 + 8).
PNG_BYTES_PER_PIXEL = 64
#: Bytes a plan holds per depth of its horizon, whatever it prunes: the plan's path, the
#: sensor matrices along the target's path and the certificate's reachable-set tallies and
#: per-depth equivalent sensors (the certificate's work budget caps its reachable sets, so
#: this stays flat in ``N``; measured for the paper's greedy plan: ``tests/test_budget.py``).
PLAN_BYTES_PER_DEPTH = 48 * 1024
#: Bytes a plan holds per depth and covariance block (a sampled target path, its sensor
#: matrices and its equivalent sensor at each depth).
PLAN_BYTES_PER_DEPTH_BLOCK = 1024

#: Copies of the certificate's per-state arrays alive at its peak (the reachable layers, their
#: concatenation and the sensor matrices evaluated on them).
CERTIFICATE_COPIES = 2

#: Bytes of memory per byte of a scenario file while it is parsed and validated (TOML's
#: parser takes 9-20 bytes per byte of text: measured, ``tests/test_budget.py``; the rest is
#: headroom for validation).
SCENARIO_BYTES_PER_BYTE = 64


def max_scenario_bytes(budget: int = DEFAULT_MEMORY) -> int:
    """The largest scenario file read under ``budget`` (the file is read before its own
    ``[planner] memory`` is known, so under the default): ``budget //``
    :data:`SCENARIO_BYTES_PER_BYTE` (32 MiB by default)."""
    return int(budget) // SCENARIO_BYTES_PER_BYTE


_budget: ContextVar[int] = ContextVar("infoacq_memory_budget", default=DEFAULT_MEMORY)


def memory_budget() -> int:
    """The budget in force, in bytes (:func:`using_memory`; default :data:`DEFAULT_MEMORY`)."""
    return _budget.get()


@contextlib.contextmanager
def using_memory(nbytes: int | None) -> Iterator[int]:
    """Run a block under a budget of ``nbytes`` bytes (None: the one in force)."""
    if nbytes is None:
        yield _budget.get()
        return
    token = _budget.set(int(nbytes))
    try:
        yield int(nbytes)
    finally:
        _budget.reset(token)


def format_bytes(n: float) -> str:
    """``n`` bytes in words (``1.5 GiB``)."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if abs(n) < 1024 or unit == "PiB":
            return f"{n:.3g} {unit}"
        n /= 1024
    raise AssertionError("unreachable")


def budget_text(budget: int) -> str:
    """``planner.memory = 2 GiB`` for a budget of ``budget`` bytes."""
    return f"{MEMORY_KEY} = {budget / GIB:.4g} GiB"


def check_memory(what: str, need: float, fix: str, budget: int | None = None) -> None:
    """Refuse ``what`` if its estimated ``need`` (bytes) exceeds the budget.

    Args:
        what: what would be allocated, e.g. ``"layer 5 of the search (6,219 nodes × 16
            blocks)"``.
        need: its estimated bytes (:func:`expansion_bytes` and the others).
        fix: the key to change and the largest value that fits, e.g. ``"at most 3 samples
            fit (policies[0].samples)"``.
        budget: the budget in bytes (default: :func:`memory_budget`).

    Raises:
        MemoryBudgetError: one line: what, its size, the budget and the fix.
    """
    limit = memory_budget() if budget is None else int(budget)
    if need > limit:
        raise MemoryBudgetError(
            f"{what} needs about {format_bytes(need)}, more than {budget_text(limit)}; {fix},"
            f" or raise {MEMORY_KEY}"
        )


def largest_fitting(estimate: Callable[[int], float], budget: int, upper: int) -> int:
    """The largest ``v`` in ``0..upper`` with ``estimate(v) <= budget`` (``estimate``
    non-decreasing; 0 if even ``estimate(1)`` exceeds it), by bisection."""
    if upper < 1 or estimate(1) > budget:
        return 0
    lo, hi = 1, int(upper)
    if estimate(hi) <= budget:
        return hi
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if estimate(mid) <= budget:
            lo = mid
        else:
            hi = mid
    return lo


def node_bytes(n_x: int, blocks: int, n_y: int, n_d: int) -> int:
    """Bytes of one node of a search layer (:class:`~infoacq.planning.layer.Layer`): its
    robot state, ``blocks`` covariance blocks ``Σ`` (``n_y × n_y``) and ``Σᵈ``
    (``n_d × n_d``), its cost, parent and control."""
    return FLOAT_BYTES * (n_x + blocks * (n_y * n_y + n_d * n_d) + 3)


def layer_bytes(nodes: int, n_x: int, blocks: int, n_y: int, n_d: int) -> int:
    """Bytes of a layer of ``nodes`` nodes (:func:`node_bytes` each)."""
    return int(nodes) * node_bytes(n_x, blocks, n_y, n_d)


def expansion_bytes(
    parents: int, controls: int, n_x: int, blocks: int, n_y: int, n_d: int, n_z: int, chunk: int
) -> int:
    """Peak bytes of expanding ``parents`` nodes by ``controls`` controls.

    The ``S = parents · controls`` successors are alive :data:`EXPANSION_COPIES` times (the
    chunks, their concatenation, the merged sub-layer), and one chunk of at most ``chunk``
    successors holds its sensor matrices ``C`` (``n_z × n_y``) and ``R`` (``n_z × n_z``) per
    block and the Riccati kernel's temporaries (four ``n_y × n_y`` matrices per block).
    """
    S = int(parents) * int(controls)
    per_block = n_z * n_y + n_z * n_z + 4 * n_y * n_y
    temporaries = min(S, int(chunk)) * blocks * per_block * FLOAT_BYTES
    return EXPANSION_COPIES * layer_bytes(S, n_x, blocks, n_y, n_d) + temporaries


def detection_search_bytes(nodes: int, particles: int, n_x: int) -> int:
    """Peak bytes of one depth of the re-acquisition search with ``nodes`` successor nodes
    and ``particles`` particles: :data:`SEARCH_BYTES_PER_PAIR` per pair, and the nodes'
    states and merge keys (two copies of ``n_x`` floats and the packed sets)."""
    words = (particles + 63) // 64
    return int(nodes) * (
        int(particles) * SEARCH_BYTES_PER_PAIR + FLOAT_BYTES * (2 * n_x + 2 * words + 4)
    )


def grid_bytes(cells: int, itemsize: int = PNG_BYTES_PER_PIXEL) -> int:
    """Peak bytes of loading a grid of ``cells`` cells whose file takes ``itemsize`` bytes per
    cell once read (a PNG: :data:`PNG_BYTES_PER_PIXEL`; an ``.npy``: its dtype's size), plus
    :data:`GRID_BYTES_PER_CELL`."""
    return int(cells) * (GRID_BYTES_PER_CELL + max(int(itemsize), 1))


def plan_floor_bytes(horizon: int, blocks: int) -> int:
    """Bytes a plan of horizon ``N`` with ``blocks`` covariance blocks holds whatever it
    prunes: ``N (PLAN_BYTES_PER_DEPTH + blocks · PLAN_BYTES_PER_DEPTH_BLOCK)``."""
    per_depth = PLAN_BYTES_PER_DEPTH + max(int(blocks), 1) * PLAN_BYTES_PER_DEPTH_BLOCK
    return int(horizon) * per_depth


def certificate_state_bytes(n_x: int, n_y: int, n_z: int, paths: int) -> int:
    """Bytes the certificate takes per reachable robot state it visits: the state and its
    index, and per target path the sensor's ``C`` (``n_z × n_y``) and ``R`` (``n_z × n_z``)
    there, :data:`CERTIFICATE_COPIES` times (measured: ``tests/test_budget.py``)."""
    per_path = n_z * n_y + n_z * n_z
    return CERTIFICATE_COPIES * FLOAT_BYTES * (n_x + 1 + max(int(paths), 1) * per_path)


def certificate_states(budget: int, n_x: int, n_y: int, n_z: int, paths: int) -> int:
    """The most reachable states the certificate may visit within ``budget`` bytes (its
    work budget: past it the bound is relaxed soundly, never wrong)."""
    return max(int(budget) // certificate_state_bytes(n_x, n_y, n_z, paths), 1)
