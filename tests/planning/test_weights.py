"""Target weights the weighted cost can carry (issue 27): ``Σ_t β_t J_t`` and the difference
of two such costs stay finite in float64 for every weight that is accepted, and a weight
over the limit is refused (in a problem, and at load in a scenario file) in one line that
names the key and the largest value that works."""

from __future__ import annotations

import math
import re
import sys
import tomllib
from importlib import resources

import numpy as np
import pytest

from infoacq.errors import ConfigError, ModelError
from infoacq.planning import PlanningProblem, TrackedTarget, plan
from infoacq.planning.objective import (
    BLOCK_COST_PER_DIM,
    Objective,
    block_cost_bound,
    check_weights,
    log_det,
)
from infoacq.sim.config import scenario_from_dict
from infoacq.sim.world import initial_problem

from .test_exactness import random_problem

F = sys.float_info.max
LARGEST = re.compile(
    r"the largest weight that works(?: with the other targets' weights as given)? is (\S+) "
)


def test_the_bound_of_a_block_cost_holds_at_the_extremes_of_float64() -> None:
    """``|log det S| <= n · BLOCK_COST_PER_DIM`` at the largest and the smallest covariances
    (diagonal: ``log det`` is the sum of the logs of the variances, by hand)."""
    assert pytest.approx(-2.0 * math.log(5e-324), rel=1e-15) == BLOCK_COST_PER_DIM
    for v in (F, 5e-324, 2.0**-1022):
        S = np.diag([v] * 4)
        got = float(log_det(S))
        assert math.isfinite(got) and abs(got) <= 4 * BLOCK_COST_PER_DIM
        assert got == pytest.approx(4 * math.log(v), rel=1e-12)
    assert block_cost_bound(4, 2) == 6 * BLOCK_COST_PER_DIM


@pytest.mark.parametrize(
    ("weights", "dims"),
    [([1e308], [(4, 2)]), ([1.0, 1e305], [(4, 2), (4, 2)]), ([1e303] * 30, [(4, 2)] * 30)],
)
def test_the_largest_weight_named_works_and_twice_it_does_not(
    weights: list[float], dims: list[tuple[int, int]]
) -> None:
    bounds = [block_cost_bound(n, d) for n, d in dims]
    names = [f"t{i}.weight" for i in range(len(weights))]
    with pytest.raises(ModelError, match="could overflow") as refused:
        check_weights(weights, bounds, names)
    match = LARGEST.search(str(refused.value))
    if match is None:  # the others alone are over: all must be scaled down
        assert "together are too large" in str(refused.value)
        return
    name = str(refused.value).split(":")[0]
    i = names.index(name)
    largest = float(match.group(1))  # printed to 4 digits, rounded: take the next one below
    largest = float(f"{largest * (1 - 1e-3):.4g}")
    fixed = [*weights[:i], largest, *weights[i + 1 :]]
    check_weights(fixed, bounds, names)  # accepted
    # The worst weighted costs of that weighting, and their difference, are finite.
    objective = Objective.for_targets("state+input", fixed, [1] * len(fixed))
    high = float(objective.combine(np.array(bounds)))
    low = float(objective.combine(-np.array(bounds)))
    assert math.isfinite(high) and math.isfinite(low) and math.isfinite(high - low)
    with pytest.raises(ModelError):
        check_weights([*weights[:i], 2 * largest, *weights[i + 1 :]], bounds, names)


def test_a_problem_with_an_overflowing_weight_is_refused() -> None:
    """Weight 1e308: the cost was −inf and the plan arbitrary; now a one-line refusal."""
    base = random_problem(np.random.default_rng(0), 2)
    t = base.targets[0]

    def problem(weight: float) -> PlanningProblem:
        return PlanningProblem(
            robot=base.robot,
            x0=base.x0,
            sensor=base.sensor,
            targets=[TrackedTarget(t.model, t.y0, t.Sigma0, weight=weight)],
            horizon=2,
        )

    with pytest.raises(ModelError, match=r"problem.targets\[0\].weight: 1e\+308 is too large") as e:
        problem(1e308)
    assert "\n" not in str(e.value)
    largest = float(LARGEST.search(str(e.value)).group(1))  # type: ignore[union-attr]
    assert largest == pytest.approx(F / 2 / block_cost_bound(4, 2), rel=1e-3)
    ok = plan(problem(largest * 0.999), "greedy")
    one = plan(problem(1.0), "greedy")
    assert math.isfinite(ok.cost) and np.array_equal(ok.controls, one.controls)
    assert ok.cost == pytest.approx(one.cost * largest * 0.999, rel=1e-12)


def test_a_scenario_with_an_overflowing_weight_is_refused_at_load() -> None:
    text = (resources.files("infoacq") / "scenarios" / "two-targets.toml").read_text()
    config = tomllib.loads(text)
    config["targets"][0]["weight"] = 1e308
    with pytest.raises(ConfigError, match=r"^targets\[0\]\.weight: 1e\+308 is too large") as e:
        scenario_from_dict(config)
    largest = float(LARGEST.search(str(e.value)).group(1))  # type: ignore[union-attr]
    config["targets"][0]["weight"] = float(f"{largest * (1 - 1e-3):.4g}")
    scenario = scenario_from_dict(config)
    policy = scenario.policy_names[0]
    result = plan(initial_problem(scenario, policy, 0), scenario.policy(policy).method)
    assert math.isfinite(result.cost)
