"""Informative path planning: Reduced Value Iteration and its exact pruning test.

Every planner runs on one node-expansion engine (:mod:`infoacq.planning.tree`) and returns
one result type (:class:`Plan`):

* :func:`greedy` — minimise the next step's cost, ``N`` times (the paper's baseline);
* :func:`exhaustive` — forward value iteration without pruning (exact optimum);
* :func:`rvi` — Algorithm 1 of the paper (RVI with exact ε-algebraic-redundancy pruning);
* :func:`anytime` — anytime RVI (Schlotfeldt et al. 2018), coarse-to-fine pruning;
* :func:`plan` — dispatch by name; :class:`RecedingHorizonController` — re-plan each step.
"""

from .anytime import anytime
from .dispatch import PLANNERS, plan
from .exhaustive import exhaustive, tree_size
from .greedy import greedy
from .problem import Plan, PlanningProblem, PlanStats, plan_to_dict
from .receding import RecedingHorizonController
from .redundancy import RedundancyDecision, is_algebraically_redundant, redundancy_margin
from .rvi import PruneEvent, rvi
from .tree import Layer, backtrack, expand, root_layer

__all__ = [
    "PLANNERS",
    "Layer",
    "Plan",
    "PlanStats",
    "PlanningProblem",
    "PruneEvent",
    "RecedingHorizonController",
    "RedundancyDecision",
    "anytime",
    "backtrack",
    "exhaustive",
    "expand",
    "greedy",
    "is_algebraically_redundant",
    "plan",
    "plan_to_dict",
    "redundancy_margin",
    "root_layer",
    "rvi",
    "tree_size",
]
