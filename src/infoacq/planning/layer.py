"""The nodes of one depth of the search tree (:class:`Layer`) and the merging of identical ones.

A :class:`Layer` holds the nodes ``(x_k, Σ_k, Σᵈ_{k-1})`` of one depth as arrays;
:func:`merge_identical` drops the nodes identical to a cheaper one (same robot state and same
``Σ``, compared exactly), which never changes the optimal cost: identical nodes have identical
futures. :func:`first_occurrences` is its compiled hash table over rows of floats. The
expansion engine that builds the layers is :mod:`infoacq.planning.tree`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit

from .._validate import FloatArray
from .result import IntArray

__all__ = [
    "Layer",
    "concatenate_layers",
    "first_occurrences",
    "merge_identical",
]


@dataclass(frozen=True, eq=False)
class Layer:
    """The nodes of one depth of the search tree, as arrays (``L`` nodes).

    Attributes:
        states: ``(L, n_x)`` robot states ``x_k``.
        Sigma: ``(L, B, n_y, n_y)`` target covariances ``Σ_k``, one block per target path
            (``B = 1`` without target samples).
        Sigma_input: ``(L, B, n_d, n_d)`` input covariances ``Σᵈ_{k-1}`` (NaN at the root
            and with the Kalman filter).
        parent: ``(L,)`` index of each node's parent in the previous layer (-1 at the root).
        control: ``(L,)`` index into ``U`` of the control that led here (-1 at the root).
        cost: ``(L,)`` cost of the node as a leaf (the problem's cost with ``N = k``).
    """

    states: FloatArray
    Sigma: FloatArray
    Sigma_input: FloatArray
    parent: IntArray
    control: IntArray
    cost: FloatArray

    def __len__(self) -> int:
        return int(self.cost.shape[0])

    def take(self, index: IntArray | Sequence[int]) -> Layer:
        """The sub-layer of nodes ``index`` (parents and controls unchanged)."""
        idx = np.asarray(index, dtype=np.intp)
        return Layer(
            self.states[idx],
            self.Sigma[idx],
            self.Sigma_input[idx],
            self.parent[idx],
            self.control[idx],
            self.cost[idx],
        )


def concatenate_layers(layers: Sequence[Layer]) -> Layer:
    """Stack layers that share the same previous layer."""
    if len(layers) == 1:
        return layers[0]
    return Layer(
        np.concatenate([la.states for la in layers]),
        np.concatenate([la.Sigma for la in layers]),
        np.concatenate([la.Sigma_input for la in layers]),
        np.concatenate([la.parent for la in layers]),
        np.concatenate([la.control for la in layers]),
        np.concatenate([la.cost for la in layers]),
    )


_SIGN_BIT = np.uint64(1 << 63)


@njit(cache=True, nogil=True, inline="always")
def _mix(h: np.uint64, bits: np.uint64, zero_sign: bool) -> np.uint64:  # pragma: no cover
    """Fold one column's bit pattern into hash ``h`` (splitmix64 finaliser); ``-0.0`` as
    ``0.0`` with ``zero_sign``."""
    if zero_sign and bits == _SIGN_BIT:
        bits = np.uint64(0)
    z = h ^ bits
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


@njit(cache=True, nogil=True, inline="always")
def _same_row(M: np.ndarray, k: int, i: int, zero_sign: bool) -> bool:  # pragma: no cover
    """Whether rows ``k`` and ``i`` of bit patterns ``M`` are equal (``-0.0`` as ``0.0``
    with ``zero_sign``)."""
    for c in range(M.shape[1]):
        a = M[k, c]
        b = M[i, c]
        if a != b and not (zero_sign and (a | b) == _SIGN_BIT):
            return False
    return True


@njit(cache=True, nogil=True)
def _first_occurrences(
    X: FloatArray, Y: FloatArray, hashed: int, zero_sign: bool
) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover - compiled
    """:func:`first_occurrences` of the rows of ``[X | Y]`` (the two arrays side by side,
    not copied)."""
    L = X.shape[0]
    nX = X.shape[1]
    n = nX + Y.shape[1]
    n_hash = n if hashed < 0 or hashed > n else hashed
    Xb = X.view(np.uint64)
    Yb = Y.view(np.uint64)
    size = 1
    while size < 2 * L:
        size *= 2
    mask = np.uint64(size - 1)
    table = np.full(size, -1, dtype=np.int64)
    first = np.empty(L, dtype=np.int64)
    inverse = np.empty(L, dtype=np.int64)
    count = 0
    for i in range(L):
        h = np.uint64(0x9E3779B97F4A7C15)
        for c in range(min(n_hash, nX)):
            h = _mix(h, Xb[i, c], zero_sign)
        for c in range(n_hash - nX):
            h = _mix(h, Yb[i, c], zero_sign)
        slot = h & mask
        while True:
            j = table[slot]
            if j < 0:
                table[slot] = count
                first[count] = i
                inverse[i] = count
                count += 1
                break
            k = first[j]
            if _same_row(Xb, k, i, zero_sign) and _same_row(Yb, k, i, zero_sign):
                inverse[i] = j
                break
            slot = (slot + np.uint64(1)) & mask
    return first[:count], inverse


def first_occurrences(
    X: FloatArray, hashed: int = -1, Y: FloatArray | None = None, *, zero_sign: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """``(first, inverse)``: the index of the first occurrence of each distinct row of ``X``
    (exact equality of the bit patterns), in row order, and for every row the position of
    its distinct row in ``first``. An open-addressing hash table over the rows (compiled);
    only the first ``hashed`` columns (all if negative) are hashed, every column is
    compared.

    Args:
        X: ``(L, a)`` contiguous float64 rows.
        hashed: the number of leading columns hashed (all if negative).
        Y: optional ``(L, b)`` contiguous float64 columns that continue the rows of ``X``
            (the rows of ``[X | Y]`` are compared, without forming it).
        zero_sign: identify ``-0.0`` with ``0.0`` (else every bit pattern is distinct, so
            columns that carry other data in float64 bits stay exact).
    """
    Y_ = np.empty((X.shape[0], 0)) if Y is None else Y
    return _first_occurrences(X, Y_, int(hashed), bool(zero_sign))


@njit(cache=True, nogil=True)
def _cheapest_of_groups(
    inverse: np.ndarray, cost: FloatArray, groups: int
) -> np.ndarray:  # pragma: no cover
    """Per group (``inverse[i]`` is row ``i``'s group), the row of least cost (NaN counts as
    the largest; ties: the first row)."""
    best = np.full(groups, -1, dtype=np.int64)
    for i in range(inverse.shape[0]):
        g = inverse[i]
        b = best[g]
        if b < 0 or cost[i] < cost[b] or (np.isnan(cost[b]) and not np.isnan(cost[i])):
            best[g] = i
    return best


def merge_identical(layer: Layer) -> Layer:
    """Drop nodes identical to a cheaper node (same robot state and ``Σ``, exact equality).

    Identical nodes have identical subtrees, so keeping the cheapest never changes the
    optimal cost (the cost depends on ``Σᵈ`` only at the last layer, where ties in ``(x, Σ)``
    keep the cheaper node). Identical nodes are grouped by a compiled hash table over their
    entries (``-0.0`` and ``0.0`` identified); each group keeps its cheapest node (the first
    among equal costs). Returns the kept nodes in their original order.
    """
    L = len(layer)
    if L < 2:
        return layer
    states = np.ascontiguousarray(layer.states, dtype=np.float64)
    blocks = np.ascontiguousarray(layer.Sigma, dtype=np.float64).reshape(L, -1)
    # Hash the robot state and the first block (the other blocks rarely tell nodes apart).
    first, inverse = first_occurrences(
        states, states.shape[1] + layer.Sigma[0, 0].size, blocks, zero_sign=True
    )
    if first.shape[0] == L:
        return layer
    best = _cheapest_of_groups(
        inverse, np.ascontiguousarray(layer.cost, dtype=np.float64), first.shape[0]
    )
    return layer.take(np.sort(best))
