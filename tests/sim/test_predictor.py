"""Tests of the policies' ``predictor`` and the ``[filters.imm]`` scenario section.

References: a Kalman filter run by hand along a finished episode (the predictor's belief the
planner must have used), the same policy without ``predictor`` (identical results), and the
IMM filter built directly from the file's parameters.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from infoacq import ConfigError
from infoacq.estimation import ImmFilter, KalmanFilter
from infoacq.sim.episode import ARRAY_FIELDS, run_episode
from infoacq.sim.scenario import builtin_scenario, scenario_from_dict, with_overrides
from infoacq.sim.world import build_world, sensor_model, target_model
from tests.helpers import recording_planner


def small(policies: list[dict[str, Any]], **overrides: Any) -> Any:
    """The built-in small scenario with a wide range (no misses) and these policies."""
    return with_overrides(
        builtin_scenario("small"),
        policies=policies,
        **{"sensor.max_range": 200.0, "steps": 8},
        **overrides,
    )


def test_the_planner_places_the_target_from_the_predictors_mean() -> None:
    """filter = uif, predictor = kalman: each problem's y0 is the Kalman filter's estimate
    (run here along the episode's measurements), its Σ0 the unknown-input filter's."""
    scenario = small([{"name": "p", "method": "rvi", "filter": "uif", "predictor": "kalman"}])
    problems: list[Any] = []
    ep = run_episode(scenario, "p", 0, planner=recording_planner(problems))
    sensor, target = sensor_model(scenario), target_model(scenario)
    kf = KalmanFilter(target)
    y, S = ep.estimate[0, 0], ep.Sigma[0, 0]  # the one target
    for k, problem in enumerate(problems):
        np.testing.assert_allclose(problem.targets[0].y0, y, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(problem.targets[0].Sigma0, ep.Sigma[k, 0])
        assert bool(ep.in_range[k, 0])
        x1 = ep.robot[k + 1]
        y_pred = target.matrices(k)[0] @ y
        R = sensor.noise_covariance(x1, sensor.detected_state(x1, y_pred))
        C = sensor.observation_matrix(x1, y_pred)
        z = sensor.linearized_measurement(x1, y_pred, ep.measurements[k, 0])
        y, S = kf.step(y, S, z, C, R, k)[:2]
    # the two beliefs differ, so the check above could fail
    assert (
        max(np.abs(p.targets[0].y0 - ep.estimate[k, 0]).max() for k, p in enumerate(problems))
        > 1e-3
    )


def test_an_explicit_predictor_equal_to_the_filter_changes_nothing() -> None:
    scenario = small(
        [
            {"name": "implicit", "method": "rvi", "filter": "uif"},
            {"name": "explicit", "method": "rvi", "filter": "uif", "predictor": "uif"},
        ]
    )
    world = build_world(scenario)
    assert world.setup("explicit").predictors[0] is world.setup("explicit").estimators[0]
    a = run_episode(scenario, "implicit", 1, world=world)
    b = run_episode(scenario, "explicit", 1, world=world)
    for name in ARRAY_FIELDS:
        if name != "plan_seconds":
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


def test_the_imm_predictor_uses_the_files_parameters() -> None:
    imm = {"transition": [[0.8, 0.2], [0.5, 0.5]], "manoeuvre_variance": 2.5}
    scenario = small(
        [{"name": "p", "method": "rvi", "filter": "uif", "predictor": "imm"}], filters={"imm": imm}
    )
    setup = build_world(scenario).setup("p")
    assert setup.predictors[0] == ImmFilter(
        target_model(scenario), transition=((0.8, 0.2), (0.5, 0.5)), manoeuvre_variance=2.5
    )
    ep = run_episode(scenario, "p", 0)
    assert np.all(np.isfinite(ep.estimate)) and ep.steps == 8
    # written and read back with the section
    assert scenario_from_dict(scenario.to_dict()) == scenario
    assert scenario.to_dict()["filters"]["imm"]["manoeuvre_variance"] == 2.5


def test_old_files_mean_the_same() -> None:
    paper = builtin_scenario("paper")
    assert "imm" not in paper.to_dict() and "filters" not in paper.to_dict()
    before = [p for p in paper.to_dict()["policies"] if p["name"] != "recommended"]
    assert before and all("predictor" not in p for p in before)
    pol = paper.policy("rvi")
    assert pol.predictor is None and pol.predictor_filter == pol.filter


def test_imm_as_the_planning_filter_plans_with_the_files_parameters() -> None:
    """filter = "imm": the planning problems' map is the IMM map of the file's [filters.imm]
    parameters (its mode-averaged process noise), and the episode runs."""
    from infoacq.estimation import ImmMap

    scenario = small(
        [{"name": "p", "method": "rvi", "filter": "imm"}],
        filters={"imm": {"manoeuvre_variance": 2.0}},
    )
    problems: list[Any] = []
    ep = run_episode(scenario, "p", 0, planner=recording_planner(problems))
    assert np.all(np.isnan(ep.input_estimate))
    target = target_model(scenario)
    want = ImmMap(target, manoeuvre_variance=2.0)
    default = ImmMap(target)
    for problem in problems:
        got = problem.target_blocks[0].covariance_map
        np.testing.assert_array_equal(got.mean_noise(0), want.mean_noise(0))
        assert not np.array_equal(got.mean_noise(0), default.mean_noise(0))


@pytest.mark.parametrize(
    ("imm", "pattern"),
    [
        (
            {"transition": [[0.9, 0.2], [0.1, 0.9]]},
            r"^filters\.imm\.transition: row 0 sums to 1\.1; each row \(the probabilities of"
            r" the next mode\) must sum to 1$",
        ),
        ({"transition": [[0.9, 0.1]]}, r"^filters\.imm\.transition: "),
        (
            {"transition": [[1.5, -0.5], [0.1, 0.9]]},
            r"^filters\.imm\.transition: must have entries >= 0",
        ),
        ({"manoeuvre_variance": -1.0}, r"^filters\.imm\.manoeuvre_variance: "),
        ({"manoeuvre_varience": 1.0}, r"did you mean manoeuvre_variance"),
    ],
)
def test_bad_imm_keys_are_refused_in_one_line(imm: dict[str, Any], pattern: str) -> None:
    with pytest.raises(ConfigError, match=pattern) as info:
        small([{"name": "p", "method": "rvi", "predictor": "imm"}], filters={"imm": imm})
    assert "\n" not in str(info.value)


def test_an_unknown_predictor_is_refused() -> None:
    with pytest.raises(ConfigError, match=r"policies\[0\]\.predictor: .*'uif', 'kalman', 'imm'"):
        small([{"name": "p", "method": "rvi", "predictor": "ukf"}])
