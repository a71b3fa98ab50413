"""Receding-horizon control: plan over ``N`` steps, apply the first control, re-plan.

The controller re-poses the planning problem from the current robot state, target
covariance, target mean and time index at every step (either from a template
:class:`PlanningProblem` or with a user-supplied builder) and returns the first control of
the new plan.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from .._validate import FloatArray
from .dispatch import check_options, get_planner
from .problem import Plan, PlanningProblem

#: ``builder(x, Sigma, y_mean, k) -> PlanningProblem``.
ProblemBuilder = Callable[[FloatArray, FloatArray, FloatArray, int], PlanningProblem]


class RecedingHorizonController:
    """Plan, apply the first control, re-plan at the next step.

    Args:
        problem: a template problem (its robot, target, sensor, horizon, cost and filter are
            reused; the start is replaced at every step) or a builder
            ``(x, Sigma, y_mean, k) -> PlanningProblem``.
        method: the planner (``"greedy"``, ``"exhaustive"``, ``"rvi"``, ``"anytime"``).
        **options: the planner's options (e.g. ``epsilon=0.1, delta=1.0``).

    Raises:
        ModelError: on an unknown method or option (at construction).

    Example:
        >>> controller = RecedingHorizonController(problem, "rvi", epsilon=0.1, delta=1.0)
        >>> u, plan = controller.next_control(x, Sigma, y_mean, k)  # doctest: +SKIP
    """

    def __init__(
        self, problem: PlanningProblem | ProblemBuilder, method: str = "rvi", **options: Any
    ) -> None:
        self._planner = get_planner(method)
        check_options(method, options)
        self.method = method
        self.options = dict(options)
        self._template = problem if isinstance(problem, PlanningProblem) else None
        self._builder = None if isinstance(problem, PlanningProblem) else problem
        self.last_plan: Plan | None = None

    def problem_at(self, x: Any, Sigma: Any, y_mean: Any, k: int) -> PlanningProblem:
        """The planning problem posed at robot state ``x``, target covariance ``Sigma``,
        target mean ``y_mean`` and time index ``k``."""
        if self._template is not None:
            return self._template.with_start(x, Sigma, y_mean, k)
        assert self._builder is not None
        return self._builder(x, Sigma, y_mean, k)

    def next_control(self, x: Any, Sigma: Any, y_mean: Any, k: int) -> tuple[int, Plan]:
        """Plan from the current situation and return ``(first control index, plan)``."""
        plan = self._planner(self.problem_at(x, Sigma, y_mean, k), **self.options)
        self.last_plan = plan
        return int(plan.controls[0]), plan
