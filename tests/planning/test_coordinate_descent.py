"""Coordinate descent for a team (issue 12) against the joint optimum and each robot alone.

References: the joint optimum by exhaustive search on the team problem (itself equal to a
brute force over joint sequences, tests/models/test_team.py); a joint sequence's cost
recomputed here with the NumPy Riccati map, C stacked and R block-diagonal; each robot's
optimum alone (its own sensor only).
"""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np
import pytest

from infoacq.errors import ModelError
from infoacq.estimation.kalman import kalman_covariance
from infoacq.estimation.uif import uif_covariance
from infoacq.models import (
    RangeSensor,
    SpeedHeadingRobot,
    TeamRobot,
    TeamSensor,
    constant_velocity_target,
)
from infoacq.planning import PlanningProblem, TrackedTarget, exhaustive, plan
from infoacq.planning.coordinate_descent import coordinate_descent

SMALL = SpeedHeadingRobot(speeds=(0.0, 1.0), headings=(0.0, np.pi / 2, np.pi, -np.pi / 2))


def team_problem(
    seed: int, robots: int, N: int, filt: str = "kalman", **kw: Any
) -> PlanningProblem:
    rng = np.random.default_rng(seed)
    team = TeamRobot(tuple(SMALL for _ in range(robots)))
    sensors = tuple(
        RangeSensor(r0=float(rng.uniform(0.05, 0.3)), r_slope=float(rng.uniform(0.05, 0.4)))
        for _ in range(robots)
    )
    x0 = np.concatenate([[*rng.uniform(-4, 4, 2), 0.0, 0.0] for _ in range(robots)])
    B = rng.standard_normal((4, 4))
    return PlanningProblem(
        robot=team,
        x0=x0,
        sensor=TeamSensor(team, sensors),
        targets=[
            TrackedTarget(
                constant_velocity_target(1.0, float(rng.uniform(0.05, 0.5))),
                np.concatenate([rng.uniform(-2, 2, 2), rng.uniform(-1, 1, 2)]),
                B @ B.T / 4 + 0.3 * np.eye(4),
            )
        ],
        horizon=N,
        filter=filt,
        **kw,
    )


def sequence_cost(p: PlanningProblem, joint: np.ndarray) -> float:
    """``log det Σ_N`` of one joint control sequence (Kalman filter, NumPy, stacked C)."""
    team, sensor = p.robot, p.sensor
    assert isinstance(team, TeamRobot) and isinstance(sensor, TeamSensor)
    x, S, y = p.x0[None], p.targets[0].Sigma0[None], p.targets[0].y0.copy()
    for k, j in enumerate(joint):
        x = team.step(x)[:, int(j)]
        A, _, Q = p.targets[0].model.matrices(k)
        y = A @ y
        S = kalman_covariance(
            S, A, sensor.observation_matrix(x, y), Q, sensor.noise_covariance(x, y)
        )
    return float(np.linalg.slogdet(S[0])[1])


def alone(p: PlanningProblem, r: int) -> float:
    """Robot ``r``'s optimum with its own sensor only."""
    team, sensor = p.robot, p.sensor
    assert isinstance(team, TeamRobot) and isinstance(sensor, TeamSensor)
    single = PlanningProblem(
        robot=team.robots[r],
        x0=p.x0[team.state_slices[r]],
        sensor=sensor.sensors[r],
        targets=[TrackedTarget(p.targets[0].model, p.targets[0].y0, p.targets[0].Sigma0)],
        horizon=p.horizon,
        filter=p.filter,
    )
    return exhaustive(single).cost


@pytest.mark.parametrize("seed", range(8))
def test_coordinate_descent_between_the_joint_optimum_and_each_robot_alone(seed: int) -> None:
    p = team_problem(seed, 2 + seed % 2, 2)
    best = exhaustive(p).cost
    cd = coordinate_descent(p, 0.0, 0.0)
    assert cd.cost >= best - 1e-9 * (1 + abs(best))
    assert abs(cd.cost - sequence_cost(p, cd.controls)) <= 1e-9 * (1 + abs(cd.cost))
    for r in range(p.robot.size):  # type: ignore[attr-defined]
        assert cd.cost <= alone(p, r) + 1e-9 * (1 + abs(cd.cost))


@pytest.mark.parametrize("seed", range(6))
def test_further_rounds_never_increase_the_cost(seed: int) -> None:
    p = team_problem(100 + seed, 3, 3)
    costs = [coordinate_descent(p, 0.1, 1.0, rounds=r).cost for r in (1, 2, 3, 4)]
    assert all(b <= a + 1e-12 for a, b in itertools.pairwise(costs))


def test_the_information_gain_is_at_least_half_the_optimum_on_these_problems() -> None:
    """The 2015 paper's guarantee (half the optimal gain) checked where it is measured here:
    the gain over the prior propagated without measurements, Kalman filter, exact
    best responses (docs/guide/teams.md says which of the paper's conditions hold)."""
    ratios = []
    for seed in range(12):
        p = team_problem(200 + seed, 2, 2)
        S = p.targets[0].Sigma0
        for k in range(p.horizon):
            A, _, Q = p.targets[0].model.matrices(k)
            S = A @ S @ A.T + Q
        prior = float(np.linalg.slogdet(S)[1])
        best = exhaustive(p).cost
        cd = coordinate_descent(p, 0.0, 0.0).cost
        ratios.append((prior - cd) / (prior - best))
    assert min(ratios) >= 0.5


def test_several_targets_and_the_certificate() -> None:
    base = team_problem(7, 2, 2)
    p = PlanningProblem(
        robot=base.robot,
        x0=base.x0,
        sensor=base.sensor,
        targets=[
            TrackedTarget(base.targets[0].model, base.targets[0].y0, base.targets[0].Sigma0),
            *[
                TrackedTarget(
                    constant_velocity_target(1.0, 0.2), np.array([3.0, -2.0, 0.0, 0.5]), np.eye(4)
                )
            ],
        ],
        horizon=2,
        filter="kalman",
    )
    best = exhaustive(p).cost
    cd = plan(p, "coordinate_descent", epsilon=0.0, delta=0.0, rounds=2)
    assert best - 1e-9 <= cd.cost
    assert cd.lower_bound <= best + 1e-9
    assert cd.covariances.shape == (3, 2, 4, 4)
    assert cd.method == "coordinate_descent" and cd.stats.nodes_expanded > 0


def test_one_robot_is_a_team_of_one() -> None:
    from infoacq.planning import rvi

    p = team_problem(3, 2, 3)
    single = PlanningProblem(
        robot=SMALL,
        x0=p.x0[:4],
        sensor=RangeSensor(),
        targets=[TrackedTarget(p.targets[0].model, p.targets[0].y0, p.targets[0].Sigma0)],
        horizon=3,
        filter="kalman",
    )
    a, b = coordinate_descent(single, 0.1, 1.0), rvi(single, 0.1, 1.0)
    np.testing.assert_array_equal(a.controls, b.controls)
    assert a.cost == b.cost and a.method == "coordinate_descent"


def test_bad_input_is_refused() -> None:
    p = team_problem(1, 2, 2)
    mixed = PlanningProblem(
        robot=p.robot,
        x0=p.x0,
        sensor=p.sensor.sensors[0],
        targets=[TrackedTarget(p.targets[0].model, p.targets[0].y0, p.targets[0].Sigma0)],
        horizon=2,
    )  # type: ignore[attr-defined]
    with pytest.raises(ModelError, match="coordinate_descent plans a team"):
        coordinate_descent(mixed)
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ModelError, match="rounds must be an integer >= 1"):
            coordinate_descent(p, rounds=bad)  # type: ignore[arg-type]


@pytest.mark.parametrize("seed", range(6))
def test_the_team_certificate_is_a_lower_bound(seed: int) -> None:
    from infoacq.planning.certification import certificate

    p = team_problem(300 + seed, 2 + seed % 2, 2, filt="uif" if seed % 2 else "kalman")
    best = exhaustive(p).cost
    cert = certificate(p)
    assert cert.lower_bound <= best + 1e-9 * (1 + abs(best))
    assert "team" in cert.notes[0]


def test_a_team_too_large_to_plan_jointly_is_refused_with_its_size() -> None:
    team = TeamRobot(tuple(SpeedHeadingRobot() for _ in range(4)))
    with pytest.raises(ModelError, match=r"20,736 joint controls .* coordinate_descent"):
        team.controls  # noqa: B018 - the property builds the joint table
    assert team.joint_control_count == 12**4


@pytest.mark.parametrize("seed", range(6))
def test_the_parallel_variant_keeps_what_it_guarantees(seed: int) -> None:
    p = team_problem(400 + seed, 2 + seed % 2, 2)
    best = exhaustive(p).cost
    costs = []
    for rounds in (1, 2, 3):
        par = coordinate_descent(p, 0.0, 0.0, rounds=rounds, parallel=True)
        assert par.cost >= best - 1e-9 * (1 + abs(best))
        assert abs(par.cost - sequence_cost(p, par.controls)) <= 1e-9 * (1 + abs(par.cost))
        for r in range(p.robot.size):  # type: ignore[attr-defined]
            assert par.cost <= alone(p, r) + 1e-9 * (1 + abs(par.cost))
        costs.append(par.cost)
    assert costs[1] <= costs[0] + 1e-12 and costs[2] <= costs[1] + 1e-12


@pytest.mark.parametrize("filt", ["uif", "kalman"])
def test_the_compressed_companions_give_the_stacked_sensors_covariances(filt: str) -> None:
    import dataclasses

    from infoacq.planning.coordinate_descent import CompanionSensor, TeamMember
    from infoacq.planning.tree import expand, root_layer

    p = team_problem(500, 3, 3, filt=filt)
    team, sensor = p.robot, p.sensor
    assert isinstance(team, TeamRobot) and isinstance(sensor, TeamSensor)
    fixed = np.array([[1, 2, 3], [4, 5, 6], [7, 0, 2]])
    member = TeamMember(team, 1, fixed)
    x0 = np.concatenate([p.x0, [0.0]])
    stacked = dataclasses.replace(p, robot=member, x0=x0)
    compressed = dataclasses.replace(stacked, sensor=CompanionSensor(team, sensor, 1, p.n_y))
    a, b = root_layer(stacked), root_layer(compressed)
    for k in range(1, 4):
        a, b = expand(stacked, a, k, merge=False), expand(compressed, b, k, merge=False)
        np.testing.assert_array_equal(a.states, b.states)
        np.testing.assert_allclose(b.Sigma, a.Sigma, rtol=1e-11, atol=1e-12)
        np.testing.assert_allclose(b.cost, a.cost, rtol=1e-11, atol=1e-11)
    # rows at two depths (not one call's layer) fall back to the stacked sensor
    rows = np.stack([a.states[0], a.states[0] + np.r_[np.zeros(12), 1.0]])
    y = p.targets[0].y0
    np.testing.assert_array_equal(
        compressed.sensor.observation_matrix(rows, y), sensor.observation_matrix(rows, y)
    )
    with pytest.raises(ModelError, match="measures nothing"):
        compressed.sensor.measurement(rows, y)


@pytest.mark.parametrize("parallel", [False, True])
def test_robots_that_see_the_input_only_together_plan_with_the_unknown_input_filter(
    parallel: bool,
) -> None:
    """Two bearing sensors: neither alone meets the UIF's rank(C G) = 2, both together do;
    the first round then plans each robot with the other present (holding control 0), and
    the plan is a joint plan of the team, never better than the joint optimum."""
    from infoacq.models import BearingSensor

    team = TeamRobot((SMALL, SMALL))
    sensor = TeamSensor(team, (BearingSensor(), BearingSensor()))
    x0 = np.array([-4.0, 3.0, 0.0, 0.0, 6.0, 5.0, 0.0, 0.0])
    target = constant_velocity_target(1.0, 0.1)
    p = PlanningProblem(
        robot=team,
        x0=x0,
        sensor=sensor,
        targets=[TrackedTarget(target, np.array([0, 0, 1.0, 0]), np.eye(4))],
        horizon=2,
    )
    with pytest.raises(ModelError, match="not observable"):  # one robot alone
        PlanningProblem(
            robot=SMALL,
            x0=x0[:4],
            sensor=BearingSensor(),
            targets=[TrackedTarget(target, p.targets[0].y0, np.eye(4))],
            horizon=2,
        )
    cd = coordinate_descent(p, 0.0, 0.0, parallel=parallel, rounds=2)
    assert exhaustive(p).cost <= cd.cost + 1e-9
    # its cost is that of its joint sequence under the UIF's map (the stacked sensor)
    x, S, y = x0, np.eye(4), p.targets[0].y0.copy()
    for k, j in enumerate(cd.controls):
        x = team.successor(x, int(j))
        A, G, Q = target.matrices(k)
        y = A @ y
        C, R = sensor.observation_matrix(x, y), sensor.noise_covariance(x, y)
        S = uif_covariance(S, A, G, C, Q, R)[0]
    assert float(np.linalg.slogdet(S)[1]) == pytest.approx(cd.cost, abs=1e-9)
