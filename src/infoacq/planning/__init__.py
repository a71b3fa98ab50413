"""Informative path planning: Reduced Value Iteration, its exact pruning test, the certificate.

Every planner runs on one node-expansion engine (:mod:`infoacq.planning.tree`), returns one
result type (:class:`Plan`) and is listed once, in :data:`PLANNERS`
(:mod:`infoacq.planning.registry`):

* ``greedy`` (:mod:`~.greedy_search`) — minimise the next step's cost, ``N`` times;
* ``exhaustive`` (:mod:`~.exhaustive_search`) — value iteration without pruning (the optimum);
* ``rvi`` (:mod:`~.reduced_value_iteration`) — Algorithm 1 of the paper, exact pruning;
* ``anytime`` (:mod:`~.anytime_rvi`) — anytime RVI, coarse-to-fine pruning;
* :func:`~.search.detection_search` — after a miss, the controls most likely to detect the
  target again (re-acquisition; not a registered planner: it optimises detection, not
  information);
* :func:`~.ranking.rank_first_controls` — every first control with the cost of the best
  plan that starts with it (a manager's ``k`` best actions);
* :func:`plan` — dispatch by name, with the optimality certificate
  (:mod:`~.certification`); :class:`RecedingHorizonController` — re-plan each step.

A planner's :class:`PlannerSpec` also declares its capabilities: its rough cost
(:class:`PlanCost`, :mod:`~.cost`), whether it prunes and whether it plans a team robot by
robot. A problem's cost is its :class:`Objective` (:mod:`~.objective`); how a search runs, not part
of the problem, is :class:`ExecutionOptions` (:mod:`~.execution`), passed to :func:`plan`.
"""

from .anytime_rvi import anytime
from .certification import Certificate, certificate, certify, optimal_cost_lower_bound
from .cost import PerRobotCost, PlanCost, PowerLawCost, StepCost, TreeCost
from .execution import ExecutionOptions
from .exhaustive_search import exhaustive, tree_size
from .greedy_search import greedy
from .layer import Layer
from .objective import Objective
from .options import Key, OptionSpec, PlannerSpec
from .problem import PlanningProblem, TargetBlocks, TrackedTarget
from .ranking import RankedControl, rank_first_controls
from .receding import RecedingHorizonController
from .reduced_value_iteration import PruneEvent, rvi
from .redundancy import RedundancyDecision, is_algebraically_redundant, redundancy_margin
from .registry import PLANNERS, plan, planner_names, planner_spec, register_planner
from .result import Plan, PlanStats, plan_to_dict
from .search import SearchPlan, detection_search
from .tree import backtrack, expand, root_layer

__all__ = [
    "PLANNERS",
    "Certificate",
    "ExecutionOptions",
    "Key",
    "Layer",
    "Objective",
    "OptionSpec",
    "PerRobotCost",
    "Plan",
    "PlanCost",
    "PlanStats",
    "PlannerSpec",
    "PlanningProblem",
    "PowerLawCost",
    "PruneEvent",
    "RankedControl",
    "RecedingHorizonController",
    "RedundancyDecision",
    "SearchPlan",
    "StepCost",
    "TargetBlocks",
    "TrackedTarget",
    "TreeCost",
    "anytime",
    "backtrack",
    "certificate",
    "certify",
    "detection_search",
    "exhaustive",
    "expand",
    "greedy",
    "is_algebraically_redundant",
    "optimal_cost_lower_bound",
    "plan",
    "plan_to_dict",
    "planner_names",
    "planner_spec",
    "rank_first_controls",
    "redundancy_margin",
    "register_planner",
    "root_layer",
    "rvi",
    "tree_size",
]
