"""What a planner declares on its PlannerSpec, and that the study estimate, the policy
settings and ``infoacq verify`` read those declarations rather than the planner's name."""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import Any

import pytest

from infoacq.errors import ConfigError
from infoacq.planning import PLANNERS, PlannerSpec, register_planner
from infoacq.planning.anytime_rvi import SPEC as ANYTIME
from infoacq.planning.cost import (
    ANYTIME_COST,
    DEFAULT_COST,
    EXHAUSTIVE_COST,
    GREEDY_COST,
    RVI_COST,
    PerRobotCost,
    PlanCost,
    PowerLawCost,
    StepCost,
    TreeCost,
    tree_nodes,
)
from infoacq.planning.greedy_search import greedy
from infoacq.planning.options import Key
from infoacq.planning.registry import planner_spec
from infoacq.sim.config import PRUNING_OPTIONS
from infoacq.sim.config.estimate import study_estimate
from infoacq.sim.scenario import builtin_scenario, with_overrides
from infoacq.sim.verification import setup_from_scenario
from infoacq.sim.world import robot_model


@pytest.fixture
def clean_planners() -> Iterator[None]:
    saved = dict(PLANNERS)
    yield
    PLANNERS.clear()
    PLANNERS.update(saved)


def _mine(problem: Any, *, epsilon: float = 0.5) -> Any:
    return greedy(problem)


class _Linear(PlanCost):
    """A user's own cost model: ``seconds · N · m · robots``."""

    def __init__(self, seconds: float) -> None:
        self.seconds = seconds

    def plan_seconds(
        self, horizon: int, distinct_controls: int, robots: int, options: Mapping[str, object]
    ) -> float:
        return self.seconds * horizon * distinct_controls * robots


def _register(**capabilities: Any) -> PlannerSpec:
    spec = PlannerSpec(
        name="mine",
        function=_mine,
        summary="greedy under another name",
        options=(Key("float", "a slack", name="epsilon", low=0.0),),
        **capabilities,
    )
    return register_planner(spec)


def _policies(*methods: str) -> list[dict[str, Any]]:
    return [{"name": f"p{i}", "method": m} for i, m in enumerate(methods)]


def test_the_builtin_planners_declare_their_capabilities() -> None:
    spec = {name: planner_spec(name) for name in PLANNERS}
    assert spec["exhaustive"].cost is EXHAUSTIVE_COST
    assert spec["greedy"].cost is GREEDY_COST
    assert spec["rvi"].cost is RVI_COST and spec["anytime"].cost is ANYTIME_COST
    assert spec["coordinate_descent"].cost == PerRobotCost(RVI_COST)
    assert [n for n, s in spec.items() if s.prunes] == ["rvi", "anytime"]
    assert [n for n, s in spec.items() if s.decomposes_team] == ["coordinate_descent"]
    assert spec["rvi"].pruning_options == ("epsilon", "delta")
    assert spec["coordinate_descent"].pruning_options == ("epsilon", "delta")
    assert ANYTIME.pruning_options == ()  # initial_epsilon; epsilon only as an alias
    assert spec["greedy"].pruning_options == ()


def test_the_cost_models() -> None:
    assert EXHAUSTIVE_COST.full_tree_nodes(3, 4) == 4 + 16 + 64
    assert EXHAUSTIVE_COST.plan_seconds(3, 4, 1, {}) == 84 * 2e-6
    assert EXHAUSTIVE_COST.plan_seconds(3, 4, 1, {"node_budget": 10}) == 10 * 2e-6
    assert GREEDY_COST.full_tree_nodes(3, 4) is None
    assert GREEDY_COST.plan_seconds(3, 4, 1, {}) == 3 * 4 * 4e-5
    assert PowerLawCost(1.0, 2.0).plan_seconds(3, 4, 1, {}) == 9.0
    assert PowerLawCost(1.0, 2.0).plan_seconds(3, 4, 1, {"time_budget": 2}) == 2.0
    per_robot = PerRobotCost(StepCost(1.0))
    assert per_robot.plan_seconds(3, 4, 2, {}) == 2 * 12.0
    assert per_robot.plan_seconds(3, 4, 2, {"rounds": 3}) == 6 * 12.0
    assert tree_nodes(4, 3) == 84.0
    assert planner_spec("rvi").cost is not DEFAULT_COST and DEFAULT_COST is ANYTIME_COST


def test_a_user_planner_is_estimated_by_its_declared_cost(clean_planners: None) -> None:
    _register(cost=_Linear(0.25))
    s = with_overrides(builtin_scenario("small"), policies=_policies("mine"))
    reps = robot_model(s).control_representatives
    m_r = len(set(reps.tolist()))
    est = study_estimate(s)
    assert est.plan_seconds["p0"] == 0.25 * s.policy("p0").horizon * m_r
    assert est.nodes == {}


def test_a_planner_without_a_cost_is_costed_like_anytime(clean_planners: None) -> None:
    _register()
    s = with_overrides(builtin_scenario("small"), policies=_policies("mine", "anytime"))
    est = study_estimate(s)
    assert est.plan_seconds["p0"] == est.plan_seconds["p1"]


def test_a_full_tree_planner_is_refused_past_the_node_limit(clean_planners: None) -> None:
    _register(cost=TreeCost(1e-9))
    s = with_overrides(builtin_scenario("paper"), runs=1, policies=_policies("mine"))
    assert study_estimate(s).nodes["p0"] == EXHAUSTIVE_COST.full_tree_nodes(
        s.policy("p0").horizon, len(set(robot_model(s).control_representatives.tolist()))
    )
    with pytest.raises(ConfigError, match=r"^planner\.horizon: an exhaustive plan of horizon 50"):
        with_overrides(s, horizon=50)


def test_a_team_planner_that_decomposes_is_costed_per_robot(clean_planners: None) -> None:
    team = builtin_scenario("team-2")
    counts = [len(set(r.control_representatives.tolist())) for r in robot_model(team).robots]
    for decomposes, m in ((True, max(counts)), (False, counts[0] * counts[1])):
        PLANNERS.pop("mine", None)
        _register(cost=_Linear(1.0), decomposes_team=decomposes)
        s = with_overrides(team, policies=_policies("mine"))
        horizon = s.policy("p0").horizon
        assert study_estimate(s).plan_seconds["p0"] == horizon * m * 2


def test_pruning_settings_and_verify_follow_the_declarations(clean_planners: None) -> None:
    _register(prunes=True)
    assert PRUNING_OPTIONS["mine"] == ("epsilon",)
    policies = [
        *_policies("greedy"),
        {"name": "m", "method": "mine", "epsilon": 0.3},
        {"name": "r", "method": "rvi"},
    ]
    s = with_overrides(builtin_scenario("small"), policies=policies)
    assert setup_from_scenario(s, samples=1).epsilon == 0.3
    PLANNERS.pop("mine")
    _register(prunes=False)
    s = with_overrides(
        builtin_scenario("small"),
        policies=[*_policies("greedy", "mine"), {"name": "r", "method": "rvi", "epsilon": 0.25}],
    )
    assert setup_from_scenario(s, samples=1).epsilon == 0.25
