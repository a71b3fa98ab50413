"""The exception family is as :mod:`infoacq.errors` describes it."""

from __future__ import annotations

import pytest

import infoacq
from infoacq.errors import ConfigError, InfoacqError, ModelError, PlanningError
from infoacq.planning import PlanningProblem, TrackedTarget, plan


def test_the_family_tree() -> None:
    assert issubclass(ModelError, InfoacqError) and issubclass(ModelError, ValueError)
    assert issubclass(ConfigError, ModelError)
    assert issubclass(PlanningError, InfoacqError) and issubclass(PlanningError, RuntimeError)
    assert not issubclass(PlanningError, ModelError)
    assert (infoacq.ModelError, infoacq.PlanningError) == (ModelError, PlanningError)


def test_a_request_over_budget_is_a_planning_error_not_a_model_error() -> None:
    from infoacq.models import RangeSensor, SpeedHeadingRobot, constant_velocity_target

    problem = PlanningProblem(
        robot=SpeedHeadingRobot(),
        x0=[0.0, 0.0, 0.0, 0.0],
        sensor=RangeSensor(),
        targets=[
            TrackedTarget(
                constant_velocity_target(1.0, 0.1),
                [5.0, 0.0, 0.0, 0.0],
                [[1.0, 0, 0, 0], [0, 1.0, 0, 0], [0, 0, 1.0, 0], [0, 0, 0, 1.0]],
            )
        ],
        horizon=3,
    )
    with pytest.raises(PlanningError) as info:
        plan(problem, "exhaustive", node_budget=1)
    assert not isinstance(info.value, ModelError)
    with pytest.raises(ModelError):
        plan(problem, "exhaustive", node_budget=0)
