"""Tests of a policy's ``samples`` (planning over trajectories drawn from the predictor's
belief) and ``reacquire`` (the detection search after a miss) in the closed loop.

References: the run's own ``prediction`` stream replayed by hand against the beliefs the
episode recorded (the filter is its own predictor, so its belief is ``(ŷ_k, Σ_k)``), the
planner and the search called directly on the replayed draws, and the policy without the
keys (identical arrays).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from infoacq import ConfigError
from infoacq.estimation import GaussianBelief, KalmanFilter
from infoacq.planning import detection_search, plan
from infoacq.sim.episode import ARRAY_FIELDS, run_episode
from infoacq.sim.scenario import builtin_scenario, scenario_from_dict, with_overrides
from infoacq.sim.world import robot_model, run_streams, sensor_model, target_model
from tests.helpers import recording_planner

TIMING = {"plan_seconds"}


def paper(policies: list[dict[str, Any]], steps: int = 40) -> Any:
    """The paper scenario (misses happen: greedy loses the target at k ≈ 25)."""
    return with_overrides(builtin_scenario("paper"), policies=policies, steps=steps, runs=2)


def test_default_keys_change_nothing() -> None:
    """samples = 1 and reacquire = false given explicitly: the same arrays as omitting them."""
    base = {"name": "p", "method": "greedy", "filter": "kalman"}
    a = run_episode(paper([base], steps=12), "p", 0)
    b = run_episode(
        paper([base | {"samples": 1, "reacquire": False, "search_horizon": 2}], steps=12), "p", 0
    )
    for name in set(ARRAY_FIELDS) - TIMING:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


def test_samples_are_drawn_from_the_predictors_belief_by_the_prediction_stream() -> None:
    """Each plan's target_samples are the Kalman filter's sample_trajectories of its recorded
    belief, drawn in order from the run's prediction stream."""
    K, N = 4, 3
    scenario = paper(
        [{"name": "p", "method": "rvi", "filter": "kalman", "samples": K, "horizon": N}], steps=6
    )
    problems: list[Any] = []
    ep = run_episode(scenario, "p", 1, planner=recording_planner(problems))
    kf = KalmanFilter(target_model(scenario))
    rng = run_streams(scenario.study.seed, 1).prediction
    assert len(problems) == 6
    for k, problem in enumerate(problems):
        belief = GaussianBelief(ep.estimate[k, 0], ep.Sigma[k, 0])  # the one target
        expected = kf.sample_trajectories(belief, k, N, K, rng)
        assert problem.targets[0].samples is not None
        np.testing.assert_array_equal(problem.targets[0].samples, expected)
        np.testing.assert_array_equal(problem.targets[0].y0, ep.estimate[k, 0])
        assert ep.planned_cost[k] == pytest.approx(plan(problem, "rvi", certify=False).cost)


def test_sampled_episodes_are_reproducible() -> None:
    scenario = paper([{"name": "p", "method": "rvi", "filter": "kalman", "samples": 3}], steps=5)
    a, b = run_episode(scenario, "p", 0), run_episode(scenario, "p", 0)
    for name in set(ARRAY_FIELDS) - TIMING:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


def test_reacquisition_searches_after_every_miss_and_only_then() -> None:
    """A step after a miss is planned by detection_search on particles drawn from the
    predictor's belief (replayed here); every other step by the tracking planner."""
    H, M = 2, 16
    pol = {
        "name": "p",
        "method": "greedy",
        "filter": "kalman",
        "reacquire": True,
        "search_horizon": H,
        "search_particles": M,
    }
    scenario = paper([pol], steps=40)
    ep = run_episode(scenario, "p", 0)
    after_miss = np.concatenate([[False], ~ep.in_range[:-1, 0]])  # the one target
    assert after_miss.any(), "the scenario must produce misses for this test"
    np.testing.assert_array_equal(np.isnan(ep.planned_cost), after_miss)
    kf = KalmanFilter(target_model(scenario))
    robot, sensor = robot_model(scenario), sensor_model(scenario)
    rng = run_streams(scenario.study.seed, 0).prediction
    for k in np.flatnonzero(after_miss):
        particles = kf.sample_trajectories(
            GaussianBelief(ep.estimate[k, 0], ep.Sigma[k, 0]), k, H, M, rng
        )
        search = detection_search(robot, ep.robot[k], sensor, particles, H)
        assert ep.controls[k] == search.controls[0]
        assert ep.nodes_expanded[k] == search.nodes_expanded


def test_without_reacquisition_the_same_run_never_searches() -> None:
    scenario = paper([{"name": "p", "method": "greedy", "filter": "kalman"}], steps=40)
    ep = run_episode(scenario, "p", 0)
    assert not ep.in_range.all()
    assert np.isfinite(ep.planned_cost).all()


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("samples", 0, "samples"),
        ("samples", 1.5, "samples"),
        ("search_horizon", 0, "search_horizon"),
        ("search_horizon", 99, "search_horizon"),
        ("search_particles", 0, "search_particles"),
        ("reacquire", "yes", "reacquire"),
    ],
)
def test_bad_values_are_refused_with_the_key_named(key: str, value: Any, message: str) -> None:
    data = builtin_scenario("small").to_dict()
    data["policies"] = [{"name": "p", "method": "rvi", key: value}]
    with pytest.raises(ConfigError, match=message):
        scenario_from_dict(data)


def test_written_files_leave_default_keys_out_and_keep_given_ones() -> None:
    plain = paper([{"name": "p", "method": "rvi"}]).to_dict()
    assert not {"samples", "reacquire", "search_horizon", "search_particles"} & set(
        plain["policies"][0]
    )
    given = paper([{"name": "p", "method": "rvi", "samples": 8, "reacquire": True}])
    again = scenario_from_dict(given.to_dict())
    assert again.policy("p").samples == 8 and again.policy("p").reacquire
