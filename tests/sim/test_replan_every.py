"""``replan_every``: a plan's first ``r`` controls are applied before the next plan.

References: the plans the episode asked for (recorded by a planner hook) against the
controls it applied, step by step; the default (``r = 1``) against the policy without the key.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from infoacq import ConfigError
from infoacq.sim.episode import ARRAY_FIELDS, run_episode
from infoacq.sim.scenario import builtin_scenario, with_overrides
from tests.helpers import recording_planner

TIMING = {"plan_seconds"}


def small(policies: list[dict[str, Any]], steps: int = 12) -> Any:
    return with_overrides(builtin_scenario("small"), policies=policies, steps=steps, runs=1)


def test_replan_every_one_is_the_receding_horizon() -> None:
    base = {"name": "p", "method": "rvi", "filter": "kalman"}
    a = run_episode(small([base]), "p", 0)
    b = run_episode(small([base | {"replan_every": 1}]), "p", 0)
    for name in set(ARRAY_FIELDS) - TIMING:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


@pytest.mark.parametrize("r", [2, 3])
def test_each_plan_is_applied_for_r_steps(r: int) -> None:
    T = 11
    policy = {"name": "p", "method": "rvi", "filter": "kalman", "replan_every": r}
    scenario = small([policy], steps=T)
    problems: list[Any] = []
    plans: list[Any] = []

    def planner(problem: Any, method: str, **options: Any) -> Any:
        result = recording_planner(problems)(problem, method, **options)
        plans.append(result)
        return result

    ep = run_episode(scenario, "p", 0, planner=planner)
    starts = list(range(0, T, r))
    assert [p.k0 for p in problems] == starts
    for plan_, k in zip(plans, starts, strict=True):
        applied = ep.controls[k : k + r]
        np.testing.assert_array_equal(applied, plan_.controls[: len(applied)])
        assert ep.planned_cost[k] == plan_.cost
        between = list(range(k + 1, min(k + r, T)))
        assert np.all(np.isnan(ep.planned_cost[between]))
        assert np.all(ep.nodes_expanded[between] == 0)


def test_replan_every_beyond_the_horizon_is_refused() -> None:
    with pytest.raises(ConfigError, match=r"^policies\[0\]\.replan_every: 4 controls per plan"):
        small([{"name": "p", "method": "rvi", "horizon": 3, "replan_every": 4}])
    with pytest.raises(ConfigError, match=r"^policies\[0\]\.replan_every: must be >= 1"):
        small([{"name": "p", "method": "rvi", "replan_every": 0}])
