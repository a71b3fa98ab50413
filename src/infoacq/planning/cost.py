"""A planner's declared rough cost: the seconds of one plan, for the study-time estimate.

A :class:`PlannerSpec` declares its ``cost`` (one of these models, or any object with the
methods of :class:`PlanCost`), which :func:`infoacq.sim.config.estimate.study_estimate` reads
instead of the planner's name. The constants are fitted to the paper's scenario on a 2-core
machine and are rough (``docs/guide/extending.md``):

* :class:`TreeCost`: every node of the full tree, ``m + m² + … + m^N`` (``exhaustive``);
* :class:`StepCost`: ``N · m`` nodes, one step at a time (``greedy``);
* :class:`PowerLawCost`: ``c · N^p``, for searches that prune (``rvi``, ``anytime``);
* :class:`PerRobotCost`: one search per robot and round (``coordinate_descent``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

__all__ = [
    "ANYTIME_COST",
    "DEFAULT_COST",
    "EXHAUSTIVE_COST",
    "GREEDY_COST",
    "RVI_COST",
    "PerRobotCost",
    "PlanCost",
    "PowerLawCost",
    "StepCost",
    "TreeCost",
    "tree_nodes",
]


def tree_nodes(m_r: int, horizon: int) -> float:
    """``m_r + m_r² + … + m_r^N``: the nodes of the full search tree (exact while it has
    fewer than ``2**200`` nodes, ``inf`` beyond: a huge horizon costs no huge integer)."""
    if m_r <= 1:
        return float(horizon * m_r)
    if (horizon + 1) * math.log2(m_r) > 200:
        return math.inf
    return float((m_r ** (horizon + 1) - m_r) // (m_r - 1))


class PlanCost:
    """The rough cost of one plan; a planner's :attr:`~.options.PlannerSpec.cost`.

    A subclass implements :meth:`plan_seconds`; :meth:`full_tree_nodes` says whether the
    planner expands the whole tree (the study refuses a tree past its node limit).
    """

    def plan_seconds(
        self, horizon: int, distinct_controls: int, robots: int, options: Mapping[str, object]
    ) -> float:
        """Rough seconds of one plan at horizon ``N`` with ``distinct_controls`` controls of
        distinct successors (a team's joint ones, or the most of any one robot's for a
        planner that :attr:`~.options.PlannerSpec.decomposes_team`), for a team of ``robots``
        robots and the policy's ``options`` as given."""
        raise NotImplementedError

    def full_tree_nodes(self, horizon: int, distinct_controls: int) -> float | None:
        """The nodes of the full tree if the planner expands all of them, else None."""
        return None


@dataclass(frozen=True)
class TreeCost(PlanCost):
    """Every node of the full tree, ``seconds_per_node`` each (a ``node_budget`` option
    caps the nodes)."""

    seconds_per_node: float

    def plan_seconds(
        self, horizon: int, distinct_controls: int, robots: int, options: Mapping[str, object]
    ) -> float:
        nodes = tree_nodes(distinct_controls, horizon)
        budget = options.get("node_budget")
        if isinstance(budget, int):
            nodes = min(nodes, budget)
        return nodes * self.seconds_per_node

    def full_tree_nodes(self, horizon: int, distinct_controls: int) -> float | None:
        return tree_nodes(distinct_controls, horizon)


@dataclass(frozen=True)
class StepCost(PlanCost):
    """``N · m`` nodes (the best successor of each step), ``seconds_per_node`` each."""

    seconds_per_node: float

    def plan_seconds(
        self, horizon: int, distinct_controls: int, robots: int, options: Mapping[str, object]
    ) -> float:
        return horizon * distinct_controls * self.seconds_per_node


@dataclass(frozen=True)
class PowerLawCost(PlanCost):
    """``c · N^power`` seconds (a ``time_budget`` option caps it): a pruning search, whose
    cost depends on how much the problem lets it prune."""

    c: float
    power: float

    def plan_seconds(
        self, horizon: int, distinct_controls: int, robots: int, options: Mapping[str, object]
    ) -> float:
        cost = self.c * float(horizon) ** self.power
        budget = options.get("time_budget")
        return min(cost, float(budget)) if isinstance(budget, int | float) else cost


@dataclass(frozen=True)
class PerRobotCost(PlanCost):
    """One ``search`` per robot and round (the integer option ``rounds_option``, 1 if not
    given), each over one robot's controls."""

    search: PlanCost
    rounds_option: str = "rounds"

    def plan_seconds(
        self, horizon: int, distinct_controls: int, robots: int, options: Mapping[str, object]
    ) -> float:
        rounds = options.get(self.rounds_option, 1)
        searches = robots * (rounds if isinstance(rounds, int) else 1)
        return searches * self.search.plan_seconds(horizon, distinct_controls, 1, options)


#: The exhaustive search: a covariance update and its cost per node in a compiled batch
#: (measured 1.2-1.3 µs a node).
EXHAUSTIVE_COST = TreeCost(seconds_per_node=2e-6)
#: The greedy search: ``N · m`` nodes, one step at a time.
GREEDY_COST = StepCost(seconds_per_node=4e-5)
#: Reduced Value Iteration, fitted at N = 5 … 50 (rough: it depends on the pruning).
RVI_COST = PowerLawCost(c=1e-4, power=2.5)
#: Anytime RVI, fitted likewise.
ANYTIME_COST = PowerLawCost(c=2e-4, power=2.5)
#: The cost of a planner that declares none: like anytime RVI.
DEFAULT_COST: PlanCost = ANYTIME_COST
