"""Ranking first controls (``rank_first_controls``) against a brute force over every control
sequence, written with the Kalman covariance form: one and two targets, a map that blocks
some first moves, a team; ``N = 1``; refusals."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from infoacq.errors import ModelError
from infoacq.estimation.kalman import kalman_covariance
from infoacq.models import (
    RangeSensor,
    SpeedHeadingRobot,
    TeamRobot,
    TeamSensor,
    constant_velocity_target,
)
from infoacq.models.obstacle_map import ObstacleMap, admissible_controls
from infoacq.planning import PlanningProblem, TrackedTarget, plan, rank_first_controls

SMALL = SpeedHeadingRobot(speeds=(0.0, 1.0), headings=(0.0, np.pi / 2, np.pi, -np.pi / 2))
TARGET = constant_velocity_target(1.0, 0.2)


def _problem(
    seed: int, *, targets: int = 1, N: int = 2, obstacles: ObstacleMap | None = None
) -> PlanningProblem:
    rng = np.random.default_rng(seed)
    means = [np.array([*rng.uniform(-3, 3, 2), *rng.uniform(-1, 1, 2)]) for _ in range(targets)]
    return PlanningProblem(
        robot=SMALL,
        x0=np.array([*rng.uniform(-3, 3, 2), 0.0, 0.0]),
        sensor=RangeSensor(r0=0.1, r_slope=float(rng.uniform(0.1, 0.5))),
        targets=[
            TrackedTarget(TARGET, means[0], np.eye(4)),
            *[
                TrackedTarget(TARGET, m, 2.0 * np.eye(4), weight=0.5 + t)
                for t, m in enumerate(means[1:])
            ],
        ],
        horizon=N,
        filter="kalman",
        obstacles=ObstacleMap() if obstacles is None else obstacles,
    )


def _brute_force(p: PlanningProblem) -> dict[int, float]:
    """``Q*(u)`` for every admissible representative first control: the least weighted
    ``Σ_t β_t log det Σ_N,t`` over every admissible sequence that starts with ``u``."""
    reps = np.unique(np.asarray(p.robot.control_representatives))
    views = p.target_blocks
    weights = [t.weight for t in p.targets]
    best: dict[int, float] = {}
    for seq in itertools.product(reps.tolist(), repeat=p.horizon):
        x, covs, ok = p.x0, [v.target.Sigma0 for v in views], True
        for k, u in enumerate(seq):
            if not p.obstacles.is_empty and not admissible_controls(p.robot, p.obstacles, x)[u]:
                ok = False
                break
            x = p.robot.step(x)[u]
            A, _, Q = TARGET.matrices(k)
            covs = [
                kalman_covariance(
                    S,
                    A,
                    p.sensor.observation_matrix(x, v.means[k + 1]),
                    Q,
                    p.sensor.noise_covariance(x, v.means[k + 1]),
                )
                for S, v in zip(covs, views, strict=True)
            ]
        if not ok:
            continue
        cost = sum(w * float(np.linalg.slogdet(S)[1]) for w, S in zip(weights, covs, strict=True))
        best[seq[0]] = min(best.get(seq[0], np.inf), cost)
    return best


def _check_against_brute_force(p: PlanningProblem) -> None:
    result, ranked = rank_first_controls(p, "exhaustive")
    expected = _brute_force(p)
    assert sorted(r.control for r in ranked) == sorted(expected)
    for r in ranked:
        assert r.value == pytest.approx(expected[r.control], abs=1e-9)
        assert r.lower_bound <= r.value + 1e-9
    values = [r.value for r in ranked]
    assert values == sorted(values)
    assert int(result.controls[0]) == ranked[0].control
    assert result.cost == pytest.approx(min(expected.values()), abs=1e-9)
    assert result.cost == pytest.approx(plan(p, "exhaustive", certify=False).cost, abs=1e-9)
    assert len(result.controls) == p.horizon and result.states.shape[0] == p.horizon + 1


@pytest.mark.parametrize("seed", range(3))
def test_one_target(seed: int) -> None:
    _check_against_brute_force(_problem(seed))


@pytest.mark.parametrize("seed", range(3))
def test_two_targets_with_weights(seed: int) -> None:
    p = _problem(seed, targets=2)
    _check_against_brute_force(p)
    result, _ = rank_first_controls(p, "exhaustive")
    assert result.covariances.shape == (3, 2, 4, 4)  # a block per target


def test_a_map_drops_the_blocked_first_moves() -> None:
    p = _problem(0)
    x, y = p.x0[:2]
    wall = np.array(
        [[x + 0.5, y - 5.0], [x + 0.7, y - 5.0], [x + 0.7, y + 5.0], [x + 0.5, y + 5.0]]
    )
    walled = _problem(0, obstacles=ObstacleMap(polygons=(wall,)))
    admissible = admissible_controls(walled.robot, walled.obstacles, walled.x0)
    assert not admissible.all()  # the wall blocks the move east
    _, ranked = rank_first_controls(walled, "exhaustive")
    assert all(admissible[r.control] for r in ranked)
    _check_against_brute_force(walled)


def test_one_step_values_are_the_childrens_costs() -> None:
    p = _problem(1, N=1)
    _, ranked = rank_first_controls(p, "greedy")
    expected = _brute_force(p)
    for r in ranked:
        assert r.value == pytest.approx(expected[r.control], abs=1e-12)
        assert r.lower_bound == r.value


def test_a_team_ranks_its_joint_first_moves() -> None:
    team = TeamRobot((SMALL, SMALL))
    sensor = TeamSensor(team, (RangeSensor(), RangeSensor(r_slope=0.3)))
    p = PlanningProblem(
        robot=team,
        x0=np.array([-2.0, 1.0, 0.0, 0.0, 3.0, -1.0, 0.0, 0.0]),
        sensor=sensor,
        targets=[TrackedTarget(TARGET, np.array([0.0, 0.0, 0.5, 0.0]), np.eye(4))],
        horizon=2,
        filter="kalman",
    )
    _check_against_brute_force(p)


def test_sampled_problems_are_refused() -> None:
    p = _problem(0)
    sampled = p.with_start(
        p.x0,
        p.targets[0].Sigma0[None],
        p.targets[0].y0[None],
        0,
        [np.repeat(p.target_means[0][None], 2, axis=0)],
    )
    with pytest.raises(ModelError, match="without target samples"):
        rank_first_controls(sampled, "exhaustive")
