"""``plan(problem, method=..., **options)``: one entry point for every planner."""

from __future__ import annotations

import inspect
from collections.abc import Callable
from typing import Any

from ..errors import ModelError
from .anytime import anytime
from .exhaustive import exhaustive
from .greedy import greedy
from .problem import Plan, PlanningProblem
from .rvi import rvi

#: The planners by name.
PLANNERS: dict[str, Callable[..., Plan]] = {
    "greedy": greedy,
    "exhaustive": exhaustive,
    "rvi": rvi,
    "anytime": anytime,
}


def planner_options(method: str) -> tuple[str, ...]:
    """The keyword options planner ``method`` accepts."""
    fn = get_planner(method)
    params = list(inspect.signature(fn).parameters.values())[1:]
    return tuple(p.name for p in params)


def get_planner(method: str) -> Callable[..., Plan]:
    """The planner called ``method``, or a :class:`ModelError` naming the choices."""
    try:
        return PLANNERS[method]
    except (KeyError, TypeError):
        raise ModelError(
            f"unknown planning method {method!r}; choose one of {sorted(PLANNERS)}"
        ) from None


def check_options(method: str, options: dict[str, Any]) -> None:
    """Refuse options that planner ``method`` does not take."""
    allowed = planner_options(method)
    unknown = sorted(set(options) - set(allowed))
    if unknown:
        raise ModelError(
            f"planner {method!r} does not take option(s) {unknown}; its options are {list(allowed)}"
        )


def plan(
    problem: PlanningProblem,
    method: str = "rvi",
    *,
    certify: bool = True,
    certificate_depth: int = 0,
    **options: Any,
) -> Plan:
    """Plan with the named method: ``"greedy"``, ``"exhaustive"``, ``"rvi"`` or ``"anytime"``.

    Args:
        problem: the planning problem.
        method: the planner's name (see :data:`PLANNERS`).
        certify: attach the optimality certificate: :attr:`Plan.lower_bound` is set to a
            valid lower bound on the optimal cost (:func:`infoacq.theory.certificate.
            optimal_cost_lower_bound`), so :attr:`Plan.gap_certificate` bounds the plan's
            true suboptimality. Costs about as much as one RVI plan at ``N = 5``.
        certificate_depth: exact tree depth used by the certificate before relaxing.
        **options: the planner's keyword options (e.g. ``epsilon=0.1, delta=1.0`` for RVI).

    Raises:
        ModelError: on an unknown method or option.
    """
    fn = get_planner(method)
    check_options(method, options)
    result = fn(problem, **options)
    if not certify:
        return result
    from ..theory.certificate import certify as attach_certificate

    return attach_certificate(result, problem, depth=certificate_depth)
