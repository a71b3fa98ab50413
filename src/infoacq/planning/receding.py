"""Receding-horizon control: plan over ``N`` steps, apply the first control, re-plan.

The controller re-poses the planning problem from the current robot state, target
covariance, target mean and time index at every step (either from a template
:class:`PlanningProblem` or with a user-supplied builder) and returns the first control of
the new plan.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from .._validate import FloatArray
from .certification import certify as attach_certificate
from .execution import DEFAULT_EXECUTION, ExecutionOptions, check_execution
from .problem import PlanningProblem
from .registry import planner_spec
from .result import Plan

__all__ = ["PlannerFn", "ProblemBuilder", "RecedingHorizonController"]


#: ``builder(x, Sigma, y_mean, k) -> PlanningProblem``.
ProblemBuilder = Callable[[FloatArray, FloatArray, FloatArray, int], PlanningProblem]
#: ``planner(problem, method, **options) -> Plan``: a stand-in for :func:`~.registry.plan`.
PlannerFn = Callable[..., Plan]


class RecedingHorizonController:
    """Plan, apply the first control, re-plan at the next step.

    Args:
        problem: a template problem (its robot, target, sensor, horizon, cost and filter are
            reused; the start is replaced at every step) or a builder
            ``(x, Sigma, y_mean, k) -> PlanningProblem``.
        method: the planner (a name of :data:`~.registry.PLANNERS`).
        certify: attach the optimality certificate to every plan (see
            :func:`~.registry.plan`); off by default.
        certificate_depth: the certificate's exact depth.
        certificate_budget: the certificate's reachable-state budget (None: bounded by each
            plan's own work, see :func:`~.certification.certify`).
        execution: how every search and certificate runs
            (:class:`~.execution.ExecutionOptions`).
        planner: ``planner(problem, method, **options) -> Plan`` called in place of
            :func:`~.registry.plan` (e.g. a spy in tests); it receives the validated options
            and is responsible for any certificate, so ``certify``, ``certificate_depth``,
            ``certificate_budget`` and ``execution`` are not passed to it.
        **options: the planner's options (e.g. ``epsilon=0.1, delta=1.0``), validated once.

    Raises:
        ModelError: on an unknown method or option, or execution options the planner does
            not take (at construction).

    Example:
        >>> controller = RecedingHorizonController(problem, "rvi", epsilon=0.1, delta=1.0)
        >>> u, plan = controller.next_control(x, Sigma, y_mean, k)  # doctest: +SKIP
    """

    def __init__(
        self,
        problem: PlanningProblem | ProblemBuilder,
        method: str = "rvi",
        *,
        certify: bool = False,
        certificate_depth: int = 0,
        certificate_budget: int | None = None,
        execution: ExecutionOptions = DEFAULT_EXECUTION,
        planner: PlannerFn | None = None,
        **options: Any,
    ) -> None:
        spec = planner_spec(method)
        self.method = spec.name
        self.options = spec.check(options)
        self.execution = (
            spec.check_execution(execution) if planner is None else check_execution(execution)
        )
        self._spec = spec
        self.certify = bool(certify)
        self.certificate_depth = certificate_depth
        self.certificate_budget = certificate_budget
        self._planner = planner
        #: Wall seconds of the last plan's search and of its certificate (0 when not
        #: certified; with a ``planner`` stand-in, all its time counts as search).
        self.last_search_seconds = 0.0
        self.last_certificate_seconds = 0.0
        self._template = problem if isinstance(problem, PlanningProblem) else None
        self._builder = None if isinstance(problem, PlanningProblem) else problem
        self.last_plan: Plan | None = None

    def problem_at(
        self, x: Any, Sigma: Any, y_mean: Any, k: int, target_samples: Any = None
    ) -> PlanningProblem:
        """The planning problem posed at robot state ``x``, the targets' covariances
        ``Sigma`` ``(T, n_y, n_y)`` and means ``y_mean`` ``(T, n_y)`` and time index ``k``,
        with optional sampled target trajectories (None, or one entry per target: None or
        its ``(K, N + 1, n_y)`` samples, :attr:`TrackedTarget.samples`)."""
        if self._template is not None:
            return self._template.with_start(x, Sigma, y_mean, k, target_samples)
        assert self._builder is not None
        problem = self._builder(x, Sigma, y_mean, k)
        if target_samples is None:
            return problem
        return problem.with_start(
            problem.x0,
            np.stack([t.Sigma0 for t in problem.targets]),
            np.stack([t.y0 for t in problem.targets]),
            problem.k0,
            target_samples,
        )

    def next_control(
        self, x: Any, Sigma: Any, y_mean: Any, k: int, target_samples: Any = None
    ) -> tuple[int, Plan]:
        """Plan from the current situation (and sampled target trajectories, if given) and
        return ``(first control index, plan)``."""
        problem = self.problem_at(x, Sigma, y_mean, k, target_samples)
        t0 = time.perf_counter()
        if self._planner is not None:
            result = self._planner(problem, self.method, **self.options)
        else:  # what registry.plan does, with the options validated once at construction
            result = self._spec.run(problem, self.options, self.execution)
        t1 = time.perf_counter()
        if self._planner is None and self.certify:
            result = attach_certificate(
                result,
                problem,
                depth=self.certificate_depth,
                work_budget=self.certificate_budget,
                execution=self.execution,
            )
        self.last_search_seconds = t1 - t0
        self.last_certificate_seconds = time.perf_counter() - t1
        self.last_plan = result
        return int(result.controls[0]), result
