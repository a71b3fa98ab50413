"""InfoacqSensorManager with several platforms (a team) and with ``nchoose > 1`` (the best
first moves, ranked), checked against infoacq's own team problems and a brute force over
every plan."""

from __future__ import annotations

import datetime
import itertools
from typing import Any

import numpy as np
import pytest

pytest.importorskip("stonesoup")

from stonesoup.models.transition.linear import (
    CombinedLinearGaussianTransitionModel,
    ConstantVelocity,
)
from stonesoup.platform.base import FixedPlatform
from stonesoup.types.state import State
from stonesoup.types.track import Track

from infoacq import ModelError
from infoacq.interop import stonesoup as iss
from infoacq.models import (
    RangeSensor,
    SpeedHeadingRobot,
    TeamRobot,
    TeamSensor,
    constant_velocity_target,
)
from infoacq.planning import PlanningProblem, TrackedTarget
from infoacq.planning.registry import plan
from tests.interop.stonesoup_helpers import START
from tests.interop.stonesoup_helpers import grid_platform as _platform

TIME = START + datetime.timedelta(seconds=1)
Y0 = np.array([6.0, 3.0, -1.0, 0.5])  # infoacq order [p, v]
S0 = np.diag([4.0, 1.0, 2.0, 3.0])
SENSORS = {
    "a": RangeSensor(observation=np.eye(2, 4), r0=0.1, r_slope=0.2),
    "b": RangeSensor(observation=np.eye(2, 4), r0=0.3, r_slope=0.05),
}
STARTS = {"a": (1.0, -2.0), "b": (8.0, 4.0)}


def _cv(q: float) -> Any:
    return CombinedLinearGaussianTransitionModel([ConstantVelocity(q), ConstantVelocity(q)])


def _track() -> Any:
    return Track([iss.to_gaussian_state(Y0, S0, START)])


def _team_manager(method: str, horizon: int, name: str, **kwargs: Any) -> tuple[Any, dict]:
    platforms = {n: _platform(STARTS[n], n) for n in ("b", "a")}  # not in the team's order
    manager = iss.InfoacqSensorManager(
        platforms=set(platforms.values()),
        transition_model=_cv(0.1),
        sensor_models={platforms[n]: SENSORS[n] for n in platforms},
        method=method,
        horizon=horizon,
        filter=name,
        **kwargs,
    )
    return manager, platforms


def _paper_team_problem(horizon: int, name: str, cost: str = "state") -> PlanningProblem:
    """The same team for plan(): the paper's robot has the grid's nine moves (speed 0-2 m
    per step along the axes), in another order."""
    team = TeamRobot((SpeedHeadingRobot(), SpeedHeadingRobot()), ("a", "b"))
    return PlanningProblem(
        robot=team,
        x0=np.array([*STARTS["a"], 0.0, 0.0, *STARTS["b"], 0.0, 0.0]),
        sensor=TeamSensor(team, (SENSORS["a"], SENSORS["b"])),
        targets=[TrackedTarget(constant_velocity_target(1.0, 0.1), Y0, S0)],
        horizon=horizon,
        filter=name,
        cost=cost,
    )


def _first_positions(problem: PlanningProblem, states1: Any) -> dict[str, np.ndarray]:
    team = problem.robot
    assert isinstance(team, TeamRobot)
    return {n: team.robot_states(states1, r)[:2] for r, n in enumerate(team.names)}


def _targets(config: dict) -> dict[str, np.ndarray]:
    return {p.id: np.ravel(actions[0].target_value) for p, actions in config.items()}


# --------------------------------------------------------------------------- teams


@pytest.mark.parametrize(
    ("method", "horizon", "options", "name"),
    [
        ("greedy", 1, {}, "kalman"),
        ("exhaustive", 2, {}, "uif"),
        ("rvi", 2, {"epsilon": 0.0, "delta": 0.0}, "kalman"),
    ],
)
def test_two_platforms_planned_jointly_pick_the_first_moves_of_plan(
    method: str, horizon: int, options: dict[str, Any], name: str
) -> None:
    manager, platforms = _team_manager(method, horizon, name, options=options)
    (config,) = manager.choose_actions({_track()}, TIME)
    assert list(config) == [platforms["a"], platforms["b"]]  # the team's order: by id
    ref = plan(_paper_team_problem(horizon, name), method, **options)
    expected = _first_positions(_paper_team_problem(horizon, name), ref.states[1])
    for n, target in _targets(config).items():
        np.testing.assert_allclose(target, expected[n], atol=1e-12)
    report = manager.last_plan
    assert report is not None
    assert report.actionables == (platforms["a"], platforms["b"])
    assert report.actions == (config[platforms["a"]][0], config[platforms["b"]][0])
    assert report.reward == pytest.approx(-ref.cost, rel=1e-12)
    assert report.lower_bound <= -report.reward + 1e-12
    assert report.moves.shape == (horizon, 4) and report.ranking == ()
    assert isinstance(report.problem.robot, TeamRobot)
    assert report.problem.robot.names == ("a", "b")
    for platform, actions in config.items():  # acting moves each platform where planned
        platform.add_actions(actions)
        platform.act(TIME)
        np.testing.assert_allclose(np.ravel(platform.position), expected[platform.id])


def test_coordinate_descent_through_the_manager_equals_coordinate_descent() -> None:
    options = {"epsilon": 0.0, "delta": 0.0, "rounds": 2}
    manager, _ = _team_manager("coordinate_descent", 2, "uif", options=options)
    (config,) = manager.choose_actions({_track()}, TIME)
    problem = _paper_team_problem(2, "uif")
    ref = plan(problem, "coordinate_descent", **options)
    expected = _first_positions(problem, ref.states[1])
    for n, target in _targets(config).items():
        np.testing.assert_allclose(target, expected[n], atol=1e-12)
    report = manager.last_plan
    assert report is not None and report.plan.method == "coordinate_descent"
    assert report.reward == pytest.approx(-ref.cost, rel=1e-12)
    assert report.stats.rounds == ref.stats.rounds
    assert report.lower_bound == pytest.approx(ref.lower_bound, rel=1e-9)
    # never better than the joint optimum
    joint = plan(problem, "exhaustive", certify=False)
    assert -report.reward >= joint.cost - 1e-9


def test_a_team_too_large_to_plan_jointly_is_refused_with_the_advice() -> None:
    platforms = {_platform((3.0 * i, 0.0), f"p{i}") for i in range(5)}  # 9^5 joint moves
    manager = iss.InfoacqSensorManager(
        platforms=platforms, transition_model=_cv(0.1), method="greedy", filter="kalman"
    )
    with pytest.raises(ModelError, match=r"59,049 joint controls.*coordinate_descent"):
        manager.choose_actions({_track()}, TIME)
    manager.method, manager.options = "coordinate_descent", {}
    (config,) = manager.choose_actions({_track()}, TIME)
    assert len(config) == 5
    with pytest.raises(ModelError, match=r"ranks every joint first move.*59,049.*nchoose=1"):
        manager.choose_actions({_track()}, TIME, nchoose=2)


# --------------------------------------------------------------------------- nchoose


def _brute_force_values(problem: PlanningProblem) -> dict[tuple[float, ...], float]:
    """For each first position of the robot(s), the least cost of every plan starting there:
    every control sequence evaluated by the filter's covariance map, depth by depth."""
    robot, sensor, cmap = problem.robot, problem.sensor, problem.target_blocks[0].covariance_map
    m = int(np.asarray(robot.controls).shape[0])
    seqs = np.array(list(itertools.product(range(m), repeat=problem.horizon)))
    rows = np.arange(len(seqs))
    x = np.repeat(problem.x0[None], len(seqs), axis=0)
    S = np.repeat(problem.targets[0].Sigma0[None], len(seqs), axis=0)
    for k in range(problem.horizon):
        x = np.asarray(robot.step(x))[rows, seqs[:, k]]
        y = problem.target_means[0][k + 1]
        S, S_input = cmap(S, sensor.observation_matrix(x, y), sensor.noise_covariance(x, y), k)
        if k == 0:
            firsts = np.round(robot_positions(problem, x).reshape(len(seqs), -1), 9)
    costs = np.linalg.slogdet(S)[1]
    if problem.objective.needs_input_covariance:
        costs = costs + np.linalg.slogdet(S_input)[1]
    values: dict[tuple[float, ...], float] = {}
    for first, cost in zip(map(tuple, firsts), costs, strict=True):
        values[first] = min(values.get(first, np.inf), float(cost))
    return values


def robot_positions(problem: PlanningProblem, x: Any) -> np.ndarray:
    robot = problem.robot
    if isinstance(robot, TeamRobot):
        return robot.positions(x)
    return np.asarray(robot.position(x))


def _single_problem(horizon: int, name: str, cost: str) -> PlanningProblem:
    return PlanningProblem(
        robot=SpeedHeadingRobot(),
        x0=np.array([*STARTS["a"], 0.0, 0.0]),
        sensor=SENSORS["a"],
        targets=[TrackedTarget(constant_velocity_target(1.0, 0.1), Y0, S0)],
        horizon=horizon,
        filter=name,
        cost=cost,
    )


def _config_key(config: dict) -> tuple[float, ...]:
    ordered = sorted(config.items(), key=lambda item: item[0].id)
    return tuple(
        np.round(np.concatenate([np.ravel(acts[0].target_value) for _, acts in ordered]), 9)
    )


@pytest.mark.parametrize(
    ("method", "horizon", "options", "name", "cost", "k"),
    [
        ("greedy", 1, {}, "kalman", "state", 9),
        ("exhaustive", 3, {}, "uif", "state+input", 5),
        ("rvi", 2, {"epsilon": 0.0, "delta": 0.0}, "kalman", "state", 3),
    ],
)
def test_nchoose_returns_the_best_first_moves_in_order_of_their_exact_cost(
    method: str, horizon: int, options: dict[str, Any], name: str, cost: str, k: int
) -> None:
    platform = _platform(STARTS["a"], "a")
    manager = iss.InfoacqSensorManager(
        platforms={platform},
        transition_model=_cv(0.1),
        sensor_model=SENSORS["a"],
        method=method,
        horizon=horizon,
        filter=name,
        cost=cost,
        options=options,
    )
    configs = manager.choose_actions({_track()}, TIME, nchoose=k)
    brute = _brute_force_values(_single_problem(horizon, name, cost))
    _check_ranking(configs, k, brute, manager.last_plan)


@pytest.mark.slow
def test_nchoose_ranks_the_joint_first_moves_of_two_platforms() -> None:
    manager, _ = _team_manager("exhaustive", 2, "kalman")
    configs = manager.choose_actions({_track()}, TIME, nchoose=4)
    brute = _brute_force_values(_paper_team_problem(2, "kalman"))
    assert len(brute) == 81
    _check_ranking(configs, 4, brute, manager.last_plan)


def _check_ranking(configs: list, k: int, brute: dict, report: Any) -> None:
    assert len(configs) == k
    exact = sorted(brute.values())
    got = [brute[_config_key(c)] for c in configs]
    assert len({_config_key(c) for c in configs}) == k  # distinct first moves
    np.testing.assert_allclose(got, exact[:k], rtol=1e-10, atol=1e-10)  # the k best, in order
    assert report is not None and len(report.ranking) == len(brute)
    for ranked in report.ranking:
        assert -ranked.reward == pytest.approx(brute[_config_key(ranked.config)], abs=1e-9)
        assert ranked.lower_bound <= -ranked.reward + 1e-9
    assert [r.config for r in report.ranking[:k]] == configs
    # the report is the best first move's plan, its bound a lower bound on the optimum
    assert report.reward == pytest.approx(-exact[0], abs=1e-9)
    assert report.actions == tuple(acts[0] for acts in configs[0].values())
    assert report.lower_bound <= exact[0] + 1e-9
    assert report.stats.nodes_expanded == report.stats.nodes_kept + sum(
        report.stats.pruned.values()
    )


def test_ranking_with_rvi_slack_is_by_real_plans_within_their_certificates() -> None:
    platform = _platform(STARTS["a"], "a")
    manager = iss.InfoacqSensorManager(
        platforms={platform},
        transition_model=_cv(0.1),
        sensor_model=SENSORS["a"],
        method="rvi",
        horizon=3,
        filter="uif",
        options={"epsilon": 0.5, "delta": 2.0},
    )
    manager.choose_actions({_track()}, TIME, nchoose=9)
    brute = _brute_force_values(_single_problem(3, "uif", "state"))
    report = manager.last_plan
    assert report is not None
    values = [-r.reward for r in report.ranking]
    assert values == sorted(values)
    for ranked in report.ranking:  # each value is a real plan's: at least the best after it
        best = brute[_config_key(ranked.config)]
        assert ranked.lower_bound - 1e-9 <= best <= -ranked.reward + 1e-9


# --------------------------------------------------------------------------- refusals


def test_the_manager_refuses_what_it_cannot_plan_for_several_platforms() -> None:
    track = _track()
    same = iss.InfoacqSensorManager(
        platforms={_platform((0.0, 0.0), "twin"), _platform((5.0, 0.0), "twin")},
        transition_model=_cv(0.1),
    )
    with pytest.raises(ModelError, match="two moving platforms have the id 'twin'"):
        same.choose_actions({track}, TIME)
    still = FixedPlatform(
        states=[State([[0.0], [0.0]], timestamp=START)], position_mapping=(0, 1), id="still"
    )
    frozen = iss.InfoacqSensorManager(
        platforms={_platform((0.0, 0.0), "mover"), still}, transition_model=_cv(0.1)
    )
    with pytest.raises(ModelError, match="platform 'still' has no movement action generator"):
        frozen.choose_actions({track}, TIME)
    one = iss.InfoacqSensorManager(
        platforms={_platform((0.0, 0.0), "a")},
        transition_model=_cv(0.1),
        sensor_models={still: SENSORS["a"]},
    )
    with pytest.raises(ModelError, match="sensor_models has a key the manager does not move"):
        one.choose_actions({track}, TIME)
    single = iss.InfoacqSensorManager(
        platforms={_platform((0.0, 0.0))}, transition_model=_cv(0.1), method="greedy"
    )
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ModelError, match="nchoose must be an integer >= 1"):
            single.choose_actions({track}, TIME, nchoose=bad)
    with pytest.raises(ModelError, match="nchoose=10 but there are 9 distinct first moves"):
        single.choose_actions({track}, TIME, nchoose=10)
    team, _ = _team_manager("greedy", 1, "kalman")
    with pytest.raises(ModelError, match="team_problem"):
        team.problem({track}, TIME)


def test_ranking_refuses_problems_it_does_not_rank() -> None:
    problem = _single_problem(2, "kalman", "state")
    sampled = PlanningProblem(
        robot=problem.robot,
        x0=problem.x0,
        sensor=problem.sensor,
        targets=[
            TrackedTarget(
                problem.targets[0].model,
                Y0,
                S0,
                samples=np.repeat(problem.target_means[0][None], 3, axis=0),
            )
        ],
        horizon=2,
        filter="kalman",
    )
    with pytest.raises(ModelError, match="ranks problems without target samples"):
        iss.rank_first_actions(sampled, "exhaustive")
    result, ranked = iss.rank_first_actions(problem, "exhaustive", certify=False)
    assert len(ranked) == 9 and np.isnan(result.lower_bound)
    assert result.cost == pytest.approx(plan(problem, "exhaustive", certify=False).cost, abs=1e-9)


def test_two_bearing_only_platforms_run_the_unknown_input_filter_as_a_team() -> None:
    """The team is checked as one problem: two bearing-only platforms see the unknown input
    together (rank(C G) = 2 stacked) although neither does alone, which is refused."""
    from infoacq.errors import UnobservableInputError
    from infoacq.models import BearingSensor

    bearing = BearingSensor(bearing_sigma0=0.5, max_range=50.0, min_range=0.5)
    track = Track([iss.to_gaussian_state(np.zeros(4), np.eye(4), START)])

    def manager(*names: str) -> Any:
        places = {"a": (0.0, -6.0), "b": (6.0, 0.0)}
        return iss.InfoacqSensorManager(
            platforms={_platform(places[n], n) for n in names},
            transition_model=_cv(0.1),
            sensor_model=bearing,
            method="coordinate_descent" if len(names) > 1 else "exhaustive",
            horizon=2,
            filter="uif",
        )

    with pytest.raises(UnobservableInputError, match="rank"):
        manager("a").choose_actions({track}, TIME)
    team = manager("a", "b")
    team.choose_actions({track}, TIME)
    report = team.last_plan
    assert isinstance(report.problem.sensor, TeamSensor) and report.problem.filter == "uif"
    again = plan(report.problem, "coordinate_descent", execution=report.execution)
    assert report.plan.cost == again.cost
