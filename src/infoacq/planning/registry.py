"""The planner registry: the one list of planner names, their options and ``plan()``.

Each planner module declares its function and a :class:`PlannerSpec` (its options with types,
ranges and meaning; the defaults are read from the function's signature, so they are declared
once). :data:`PLANNERS` collects the specs; the scenario schema, the CLI and
:func:`plan` read it. Adding a planner is one new module plus one entry in
:data:`PLANNERS` (``docs/guide/extending.md``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from .._registry import Registry
from ..errors import ModelError
from .anytime_rvi import SPEC as _ANYTIME
from .certification import certify as _certify
from .coordinate_descent import SPEC as _COORDINATE_DESCENT
from .execution import DEFAULT_EXECUTION, ExecutionOptions
from .exhaustive_search import SPEC as _EXHAUSTIVE
from .greedy_search import SPEC as _GREEDY
from .options import Key, OptionSpec, PlannerSpec
from .problem import PlanningProblem
from .reduced_value_iteration import SPEC as _RVI
from .result import Plan

__all__ = [
    "PLANNERS",
    "Key",
    "OptionSpec",
    "PlannerSpec",
    "check_options",
    "get_planner",
    "plan",
    "planner_names",
    "planner_options",
    "planner_spec",
    "register_planner",
]

#: The planners by name: the only list of them.
PLANNERS: Registry[PlannerSpec] = Registry(
    "planner",
    ((s.name, s) for s in (_GREEDY, _EXHAUSTIVE, _RVI, _ANYTIME, _COORDINATE_DESCENT)),
    unknown="planning method",
)


def register_planner(spec: PlannerSpec, *, replace: bool = False) -> PlannerSpec:
    """Add a planner to :data:`PLANNERS` (for planners defined outside infoacq).

    In-tree planners are listed in :data:`PLANNERS` directly; code that defines a planner in
    its own package calls this once, after which :func:`plan`, scenario files and the CLI
    accept its name.

    Raises:
        ModelError: if the name is taken and ``replace`` is false.
    """
    if not isinstance(spec, PlannerSpec):
        raise ModelError(f"register_planner needs a PlannerSpec; got {type(spec).__name__}")
    return PLANNERS.register(spec, replace=replace)


def planner_names() -> tuple[str, ...]:
    """The registered planner names, in registry order."""
    return PLANNERS.names()


def planner_spec(method: str) -> PlannerSpec:
    """The spec of planner ``method``, or a :class:`ModelError` naming the choices."""
    return PLANNERS.lookup(method)


def get_planner(method: str) -> Callable[..., Plan]:
    """The planner function called ``method``."""
    return planner_spec(method).function


def planner_options(method: str) -> tuple[str, ...]:
    """The keyword options planner ``method`` accepts (current names, no aliases)."""
    return tuple(o.name for o in planner_spec(method).options)


def check_options(method: str, options: Mapping[str, Any]) -> dict[str, Any]:
    """Validate ``options`` for planner ``method`` (see :meth:`PlannerSpec.check`)."""
    return planner_spec(method).check(options)


def plan(
    problem: PlanningProblem,
    method: str = "rvi",
    *,
    certify: bool = True,
    certificate_depth: int = 0,
    certificate_budget: int | None = None,
    execution: ExecutionOptions = DEFAULT_EXECUTION,
    **options: Any,
) -> Plan:
    """Plan with the named method (a key of :data:`PLANNERS`).

    Args:
        problem: the planning problem.
        method: the planner's name: ``"greedy"``, ``"exhaustive"``, ``"rvi"`` or
            ``"anytime"``.
        certify: attach the optimality certificate: :attr:`Plan.lower_bound` is set to a
            valid lower bound on the optimal cost
            (:func:`infoacq.planning.certification.optimal_cost_lower_bound`), so
            :attr:`Plan.gap_certificate` bounds the plan's true suboptimality. Its work is
            bounded by the plan's: at most ``max(20 000, 50 · nodes_expanded)`` reachable
            robot states (past that, a looser but still valid bound; see
            :func:`infoacq.planning.certification.certify`).
        certificate_depth: exact tree depth used by the certificate before relaxing.
        certificate_budget: the certificate's reachable-state budget (None: the default
            above).
        execution: how the search (and the certificate) runs, not what it solves
            (:class:`~.execution.ExecutionOptions`, e.g. the Riccati kernel).
        **options: the planner's keyword options (e.g. ``epsilon=0.1, delta=1.0`` for RVI),
            checked against its :class:`PlannerSpec`.

    Raises:
        ModelError: on an unknown method, an invalid option or execution options, or (with
            ``certify``) a filter whose covariance map is not certifiable.
    """
    spec = planner_spec(method)
    execution = spec.check_execution(execution)
    result = spec.run(problem, spec.check(options), execution)
    if not certify:
        return result
    return _certify(
        result,
        problem,
        depth=certificate_depth,
        work_budget=certificate_budget,
        execution=execution,
    )
