"""Reduced Value Iteration with unknown inputs (paper Algorithm 1; Atanasov et al. 2014).

Per layer ``k = 1..N``:

1. expand every kept node of layer ``k - 1`` by every control (lines 3–5; shared engine,
   :func:`~infoacq.planning.tree.expand`, which also merges identical successors);
2. keep the minimum-cost node (lines 6–7);
3. for every other node, in increasing cost order, collect the Σ's of the nodes *kept so
   far* whose robot states δ-cross it (``d_X ≤ δ``, Definition 1, over
   :meth:`MotionModel.metric_coordinates`; found by a compiled sweep, and listed in a k-d
   tree's order for the nodes the exact test decides), and drop the node only if it is
   ε-algebraically redundant with respect to them (Definition 2, decided exactly by
   :func:`~infoacq.planning.redundancy.is_algebraically_redundant`) (lines 8–11);

and return the cheapest leaf (line 12). Pruning the last layer cannot change the returned
leaf (its minimum is always kept), so the last layer is only expanded, not pruned.

With ``ε = δ = 0`` only nodes whose future is provably no better than a kept node's are
pruned, so the result equals exhaustive search (for both costs: ``ρ`` and ``ρᵈ`` are
monotone and concave, Lemmas 1 and 4, and ``log det`` is concave).

With target samples a node's blocks form one block-diagonal covariance; the blockwise map
is monotone and concave on block-diagonal matrices and the cost is ``1/K`` times ``log det``
of the block-diagonal, so the same test on the block-diagonal matrices (one ``α`` shared by
all blocks) keeps the pruning exact (``docs/research/expected-information.md``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from .._keys import Key
from .._validate import FloatArray
from ..errors import ModelError
from ._scan import SWEEP_MAX_DIM, crossing_neighbours, earlier_neighbours, scan_layer
from .cost import RVI_COST
from .execution import DEFAULT_EXECUTION, ExecutionOptions
from .layer import Layer
from .options import MERGE_OPTION, TOL_OPTION, PlannerSpec
from .problem import PlanningProblem
from .redundancy import RedundancyDecision, block_diagonal, decide_block_redundancy
from .result import Plan
from .tree import SearchCounter, backtrack, best_successor, expand_counted, root_layer

__all__ = [
    "SPEC",
    "BudgetExhausted",
    "PruneCallback",
    "PruneEvent",
    "SearchBudget",
    "check_pruning_parameters",
    "crossing_pairs",
    "prune_layer",
    "rvi",
    "rvi_search",
]


@dataclass(frozen=True, eq=False)
class PruneEvent:
    """A node that RVI pruned, with the evidence (passed to ``on_prune``).

    Attributes:
        k: the layer (depth) of the node.
        Sigma: ``(n, n)`` the pruned node's covariance; with ``B`` target samples the dense
            block-diagonal covariance ``(B n, B n)`` of its blocks.
        others: ``(K, n, n)`` (or ``(K, B n, B n)``) the covariances of the kept δ-crossing
            nodes it was tested against.
        epsilon: the ε used.
        decision: the redundancy test's decision (``alpha`` certifies it).
    """

    k: int
    Sigma: FloatArray
    others: FloatArray
    epsilon: float
    decision: RedundancyDecision


PruneCallback = Callable[[PruneEvent], None]


class BudgetExhausted(Exception):  # noqa: N818 (a control-flow signal, not an error)
    """Raised inside a search when its :class:`SearchBudget` runs out."""


@dataclass
class SearchBudget:
    """Node and wall-time limits of a search (used by anytime planning).

    Attributes:
        nodes: nodes that may still be generated (``inf``: unlimited).
        deadline: ``time.perf_counter()`` value after which the search stops (``inf``: none).
    """

    nodes: float = math.inf
    deadline: float = math.inf

    def charge(self, n: int) -> None:
        """Reserve ``n`` nodes before generating them, or raise :class:`BudgetExhausted`."""
        self.check_time()
        if n > self.nodes:
            raise BudgetExhausted
        self.nodes -= n

    def check_time(self) -> None:
        """Raise :class:`BudgetExhausted` if the deadline has passed."""
        if time.perf_counter() > self.deadline:
            raise BudgetExhausted


def check_pruning_parameters(epsilon: float, delta: float) -> tuple[float, float]:
    """Validate ``ε`` and ``δ`` (each ``>= 0``, may be ``inf``; not NaN)."""
    try:
        eps = float(epsilon)
        dlt = float(delta)
    except (TypeError, ValueError):
        raise ModelError(
            f"epsilon and delta must be numbers; got epsilon={epsilon!r}, delta={delta!r}"
        ) from None
    if math.isnan(eps) or eps < 0.0:
        raise ModelError(
            f"epsilon must be >= 0 (0 = exact, inf = any kept neighbour prunes); got {epsilon!r}"
        )
    if math.isnan(dlt) or dlt < 0.0:
        raise ModelError(f"delta must be >= 0 (0 = exact, inf = any distance); got {delta!r}")
    return eps, dlt


def rvi(
    problem: PlanningProblem,
    epsilon: float = 0.1,
    delta: float = 1.0,
    *,
    merge: bool = True,
    tol: float = 1e-9,
    on_prune: PruneCallback | None = None,
    prescreen: bool = True,
    convex: bool = True,
    execution: ExecutionOptions = DEFAULT_EXECUTION,
) -> Plan:
    """Reduced Value Iteration with unknown inputs (Algorithm 1 of the paper).

    Args:
        problem: the planning problem.
        epsilon: redundancy slack ``ε >= 0`` (Definition 2); 0 prunes only dominated nodes.
            ``inf`` makes every node with a kept δ-crossing node redundant, so each layer
            keeps the cheapest node of every δ-neighbourhood (purely spatial pruning, as
            InfoPlanner's anytime-RVI baseline runs it); no covariance is compared.
        delta: crossing distance ``δ >= 0`` under ``d_X`` (Definition 1); ``inf`` compares
            with every kept node.
        merge: merge identical successors before pruning (never changes the result).
        tol: relative tolerance of the redundancy test.
        on_prune: called with a :class:`PruneEvent` for every pruned node.
        prescreen: decide easy nodes (no kept neighbour, or dominated by a single one) in a
            compiled scan before calling the exact test (same decisions; off for testing).
        convex: test convex combinations of the kept δ-crossing nodes (Definition 2, decided
            exactly by a conic program). ``False`` prunes a node only if a *single* kept
            δ-crossing node ε-dominates it (``α`` a vertex of the simplex): a subset of what
            Definition 2 prunes, so the pruning stays sound (``rvi(0, 0)`` still equals
            exhaustive search) and no conic program is solved; more nodes are kept. Worth it
            with many target samples (``docs/research/expected-information.md``), where the conic
            test over ``K`` blocks dominates the plan time.
        execution: how the search runs (:class:`~.execution.ExecutionOptions`).

    Returns:
        A :class:`Plan` with ``method="rvi"``; ``stats.pruned`` counts ``"merged"`` and
        ``"redundant"`` nodes and ``stats.redundancy_checks`` the deciding test paths.

    Raises:
        ModelError: on a negative or non-finite ``epsilon`` or a negative ``delta``.
    """
    eps, dlt = check_pruning_parameters(epsilon, delta)
    counter = SearchCounter()
    return rvi_search(
        problem,
        eps,
        dlt,
        counter,
        merge=merge,
        tol=tol,
        on_prune=on_prune,
        prescreen=prescreen,
        convex=convex,
        execution=execution,
    )


def rvi_search(
    problem: PlanningProblem,
    epsilon: float,
    delta: float,
    counter: SearchCounter,
    *,
    merge: bool = True,
    tol: float = 1e-9,
    budget: SearchBudget | None = None,
    on_prune: PruneCallback | None = None,
    prescreen: bool = True,
    convex: bool = True,
    method: str = "rvi",
    execution: ExecutionOptions = DEFAULT_EXECUTION,
) -> Plan:
    """The search of :func:`rvi` with validated parameters, tallying into ``counter``.

    Raises:
        BudgetExhausted: if ``budget`` runs out (``counter`` then holds the partial tallies).
    """
    m = int(problem.representative_controls.shape[0])
    N = problem.horizon
    layers: list[Layer] = [root_layer(problem)]
    for k in range(1, N):
        if budget is not None:
            budget.charge(len(layers[-1]) * m)
        succ = expand_counted(problem, layers[-1], k, counter, merge=merge, execution=execution)
        layers.append(
            prune_layer(
                problem,
                succ,
                k,
                epsilon,
                delta,
                counter,
                tol=tol,
                budget=budget,
                on_prune=on_prune,
                prescreen=prescreen,
                convex=convex,
            )
        )
    if budget is not None:
        budget.charge(len(layers[-1]) * m)
    leaf = best_successor(problem, layers[-1], N, counter, execution=execution)
    stats = counter.stats(epsilon=epsilon, delta=delta)
    return backtrack(problem, layers, leaf, method=method, stats=stats)


def crossing_pairs(coords: FloatArray, delta: float) -> np.ndarray:
    """``(P, 2)`` index pairs ``i < j`` with ``‖coords_i − coords_j‖ ≤ δ`` (k-d tree)."""
    L = coords.shape[0]
    if L < 2:
        return np.zeros((0, 2), dtype=np.intp)
    if math.isinf(delta):
        i, j = np.triu_indices(L, 1)
        return np.stack([i, j], axis=1).astype(np.intp)
    pairs = cKDTree(coords).query_pairs(delta, output_type="ndarray")
    return np.asarray(pairs, dtype=np.intp).reshape(-1, 2)


def prune_layer(
    problem: PlanningProblem,
    layer: Layer,
    k: int,
    epsilon: float,
    delta: float,
    counter: SearchCounter,
    *,
    tol: float = 1e-9,
    budget: SearchBudget | None = None,
    on_prune: PruneCallback | None = None,
    prescreen: bool = True,
    convex: bool = True,
) -> Layer:
    """Algorithm 1, lines 6–11, on one layer: returns the kept nodes (in cost order).

    Args:
        problem: the planning problem.
        layer: the (merged) successors at depth ``k``.
        k: the depth.
        epsilon: ``ε`` of Definition 2.
        delta: ``δ`` of Definition 1.
        counter: tallies of pruned nodes and redundancy checks.
        tol: relative tolerance of the redundancy test.
        budget: time budget, checked during the loop.
        on_prune: called for every pruned node.
        prescreen: let the compiled scan (:mod:`infoacq.planning._scan`) decide nodes without
            kept neighbours and pairwise-dominated nodes, calling the exact test only for the
            rest (same decisions as calling the test on every node; off for testing).
        convex: decide the nodes the scan leaves with the exact test of Definition 2
            (convex combinations); ``False`` keeps them (single dominance only, see
            :func:`rvi`; the scan then always runs).
    """
    L = len(layer)
    if L < 2:
        return layer
    order = np.argsort(layer.cost, kind="stable")
    coords = np.asarray(problem.robot.metric_coordinates(layer.states), dtype=np.float64)
    coords = coords.reshape(L, -1)
    # Work in cost-rank space: node of rank r is tested against kept nodes of lower rank.
    rank = np.empty(L, dtype=np.intp)
    rank[order] = np.arange(L)
    # The scan decides from the *sets* of kept δ-crossing neighbours, which a sweep finds
    # quickly; the exact test (and on_prune's evidence) takes them in the k-d tree's order,
    # so the layer's k-d tree is built only if one node needs them (rarely).
    swept = (
        (prescreen or not convex)
        and on_prune is None
        and math.isfinite(delta)
        and coords.shape[1] <= SWEEP_MAX_DIM
        and bool(np.isfinite(coords).all())
    )
    in_tree_order: tuple[np.ndarray, np.ndarray] | None = None
    if swept:
        bounds, earlier = crossing_neighbours(coords, rank, delta)
    else:
        in_tree_order = bounds, earlier = earlier_neighbours(crossing_pairs(coords, delta), rank)
    Sigma = np.ascontiguousarray(layer.Sigma)  # node of rank r: Sigma[order[r]]
    kept = np.zeros(L, dtype=np.uint8)
    kept[0] = 1
    partner = np.full(L, -1, dtype=np.intp)
    r = 1
    while r < L:
        if prescreen or not convex:
            # Compiled: keep nodes without kept neighbours, prune pairwise-dominated ones,
            # stop at the first node that needs the exact test (see _scan).
            r = scan_layer(
                Sigma,
                bounds,
                earlier,
                kept,
                partner,
                r,
                epsilon,
                tol,
                keep_undecided=not convex,
                order=order,
            )
            if r >= L:
                break
        if in_tree_order is None:
            in_tree_order = earlier_neighbours(crossing_pairs(coords, delta), rank)
        tree_bounds, tree_earlier = in_tree_order
        nb = tree_earlier[tree_bounds[r] : tree_bounds[r + 1]]
        nb = nb[kept[nb] == 1]
        if nb.shape[0] == 0 or not convex:
            kept[r] = 1
        else:
            if budget is not None:
                budget.check_time()
            others = Sigma[order[nb]]
            decision = decide_block_redundancy(Sigma[order[r]], others, epsilon, tol)
            counter.checks[decision.method] += 1
            if decision.redundant:
                counter.pruned["redundant"] += 1
                if on_prune is not None:
                    on_prune(
                        PruneEvent(k, _dense(Sigma[order[r]]), _dense(others), epsilon, decision)
                    )
            else:
                kept[r] = 1
        r += 1
    by_scan = np.flatnonzero(partner >= 0)
    if by_scan.size:
        counter.checks["dominance"] += int(by_scan.size)
        counter.pruned["redundant"] += int(by_scan.size)
        if on_prune is not None:
            for r in by_scan.tolist():
                nb = earlier[bounds[r] : bounds[r + 1]]
                nb = nb[kept[nb] == 1]  # earlier nodes' status is final: as at decision time
                alpha = (nb == partner[r]).astype(np.float64)
                S_r = _dense(Sigma[order[r]])
                if math.isinf(epsilon):
                    margin = math.inf
                else:
                    M = S_r + epsilon * np.eye(S_r.shape[-1])
                    margin = float(np.linalg.eigvalsh(M - _dense(Sigma[order[partner[r]]]))[0])
                decision = RedundancyDecision(True, "dominance", margin, alpha)
                on_prune(PruneEvent(k, S_r, _dense(Sigma[order[nb]]), epsilon, decision))
    return layer.take(order[kept == 1])


def _dense(blocks: FloatArray) -> FloatArray:
    """``(..., B, n, n)`` blocks as the ``(..., n, n)`` matrix (one block) or the dense
    block-diagonal ``(..., B n, B n)``."""
    return blocks[..., 0, :, :] if blocks.shape[-3] == 1 else block_diagonal(blocks)


SPEC = PlannerSpec(
    name="rvi",
    function=rvi,
    summary="Reduced Value Iteration with exact ε-algebraic-redundancy pruning (Algorithm 1)",
    options=(
        Key(
            "float",
            "the redundancy slack ε of Definition 2 (inf: any kept δ-crossing node prunes)",
            name="epsilon",
            low=0.0,
            allow_inf=True,
        ),
        Key(
            "float",
            "the crossing distance δ of Definition 1",
            name="delta",
            low=0.0,
            allow_inf=True,
        ),
        MERGE_OPTION,
        TOL_OPTION,
        Key("callable", "called with every pruned node", name="on_prune", nullable=True),
        Key("bool", "decide easy nodes in a compiled scan first", name="prescreen"),
        Key(
            "bool",
            "prune by convex combinations of kept nodes (Definition 2, a conic program);"
            " false: by single dominance only (sound, no solver, more nodes kept)",
            name="convex",
        ),
    ),
    cost=RVI_COST,
    prunes=True,
)
