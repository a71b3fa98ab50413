"""The target types with their own motion (issue 24): the coordinated turn and the path
through waypoints, against their closed forms, their statistics, a study of each and their
one-line errors."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy import stats

from infoacq.errors import ConfigError, ModelError
from infoacq.models import CoordinatedTurnTarget, WaypointsTarget
from infoacq.models.coordinated_turn import turn_step_coefficients
from infoacq.models.registry import TARGETS
from infoacq.models.truth import OwnTruth, implied_inputs
from infoacq.sim.montecarlo import run_study
from infoacq.sim.scenario import scenario_from_dict
from infoacq.sim.world import build_world

Y0 = np.array([3.0, -2.0, 1.2, 0.9])  # speed 1.5


def _headings(path: np.ndarray) -> np.ndarray:
    return np.arctan2(path[:, 3], path[:, 2])


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + math.pi) % (2 * math.pi) - math.pi


# --------------------------------------------------------------------------- coordinated turn


def test_the_types_are_registered_and_own_their_truth() -> None:
    assert TARGETS["coordinated_turn"] is CoordinatedTurnTarget
    assert TARGETS["waypoints"] is WaypointsTarget
    assert isinstance(CoordinatedTurnTarget(), OwnTruth)
    assert isinstance(WaypointsTarget(), OwnTruth)
    # the filters' model is the constant-velocity one; the motion's keys are not its
    assert CoordinatedTurnTarget(q=0.2, tau=0.5) == TARGETS["constant_velocity"](q=0.2, tau=0.5)


@pytest.mark.parametrize("degrees", [10.0, -25.0])
def test_a_constant_turn_stays_on_its_circle(degrees: float) -> None:
    omega, tau, steps = math.radians(degrees), 0.5, 200
    target = CoordinatedTurnTarget(
        tau=tau, turn_rate=omega, turn_rate_noise=0.0, max_turn_rate=math.radians(30.0)
    )
    path = target.true_path(Y0, steps, 0, np.random.default_rng(0))
    assert path.shape == (steps + 1, 4)
    np.testing.assert_array_equal(path[0], Y0)
    speed = math.hypot(Y0[2], Y0[3])
    # the centre is a quarter turn to the left of the velocity (right for ω < 0)
    centre = Y0[:2] + np.array([-Y0[3], Y0[2]]) / omega
    radius = np.hypot(*(path[:, :2] - centre).T)
    np.testing.assert_allclose(radius, speed / abs(omega), rtol=1e-12)
    np.testing.assert_allclose(np.hypot(path[:, 2], path[:, 3]), speed, rtol=1e-13)
    np.testing.assert_allclose(_wrap(np.diff(_headings(path)) - omega * tau), 0.0, atol=1e-12)
    # the velocity is tangent to the circle
    np.testing.assert_allclose(np.sum((path[:, :2] - centre) * path[:, 2:], axis=1), 0, atol=1e-9)


def test_the_straight_line_limit_is_stable() -> None:
    along, across = turn_step_coefficients(np.array([0.0, 1e-300, 1e-9, -1e-9]), 0.5)
    np.testing.assert_allclose(along, 0.5, rtol=1e-15)
    # (1 - cos ωτ)/ω = ωτ²/2 to first order
    np.testing.assert_allclose(across, [0.0, 1.25e-301, 1.25e-10, -1.25e-10], rtol=1e-12, atol=0)
    steps = 50
    line = Y0 + np.outer(np.arange(steps + 1), np.r_[Y0[2:], 0.0, 0.0])
    for omega in (0.0, 1e-12):
        target = CoordinatedTurnTarget(turn_rate=omega, turn_rate_noise=0.0)
        path = target.true_path(Y0, steps, 0, np.random.default_rng(0))
        np.testing.assert_allclose(
            path, line, rtol=0, atol=1e-12 + 1.5 * omega * steps**2
        )  # s ω t²/2 off it


def test_turn_rate_increments_have_the_declared_variance() -> None:
    # ω from the path's headings; its increments are σ² τ ε²: a chi-square test at 99.9 %
    sigma, tau, steps = math.radians(0.5), 0.5, 4000
    target = CoordinatedTurnTarget(
        tau=tau, turn_rate=0.0, turn_rate_noise=sigma, max_turn_rate=math.radians(1000.0)
    )
    path = target.true_path(Y0, steps, 0, np.random.default_rng(7))
    omega = _wrap(np.diff(_headings(path))) / tau
    assert np.abs(omega).max() < 0.05 * target.max_turn_rate  # the clip is far away
    np.testing.assert_allclose(omega, target.turn_rates(steps, np.random.default_rng(7)), atol=1e-9)
    increments = np.diff(omega)
    n = increments.size
    statistic = np.sum(increments**2) / (sigma**2 * tau)  # ~ chi2(n): the mean is known, 0
    low, high = stats.chi2.ppf([0.0005, 0.9995], n)
    assert low < statistic < high
    assert abs(increments.mean()) < 3.3 * sigma * math.sqrt(tau / n)


def test_the_turn_rate_is_clipped() -> None:
    target = CoordinatedTurnTarget(
        turn_rate=0.0, turn_rate_noise=math.radians(5.0), max_turn_rate=math.radians(3.0)
    )
    omega = target.turn_rates(500, np.random.default_rng(1))
    assert np.abs(omega).max() == pytest.approx(math.radians(3.0), rel=0, abs=0)
    assert np.mean(np.abs(omega) == target.max_turn_rate) > 0.3


def _scenario(target: dict[str, Any], runs: int = 2, steps: int = 10) -> Any:
    return scenario_from_dict(
        {
            "name": "motion",
            "target": {"y0": [0.0, 0.0, 1.0, 0.0], **target},
            "robot": {"start": {"around_target": True, "min_distance": 4.0, "max_distance": 6.0}},
            "planner": {"horizon": 2},
            "policies": [{"name": "greedy", "method": "greedy", "filter": "kalman"}],
            "study": {"runs": runs, "steps": steps, "seed": 3},
        }
    )


def test_noise_seed_fixes_the_turn_and_runs_differ_without_it() -> None:
    turn = {"type": "coordinated_turn", "turn_rate": 5.0, "turn_rate_noise": 2.0}
    fixed = build_world(_scenario({**turn, "noise_seed": 11}, runs=3))
    paths = [fixed.draw(run).targets[0].target for run in range(3)]
    np.testing.assert_array_equal(paths[0], paths[2])
    np.testing.assert_array_equal(
        paths[0],
        fixed.targets[0].true_path(np.array([0.0, 0, 1, 0]), 10, 0, np.random.default_rng(11)),
    )
    free = build_world(_scenario(turn, runs=3))
    a, b = (free.draw(run).targets[0].target for run in (0, 1))
    assert not np.array_equal(a, b)
    np.testing.assert_array_equal(a, build_world(_scenario(turn, runs=3)).draw(0).targets[0].target)


# --------------------------------------------------------------------------- waypoints

POINTS = [[0.0, 0.0], [3.0, 4.0], [3.0, 10.0], [-5.0, 10.0]]  # legs of 5, 6 and 8 m


def _distance_to_polyline(p: np.ndarray, points: np.ndarray) -> np.ndarray:
    a, b = points[:-1], points[1:]
    ab = b - a
    t = np.clip(np.einsum("kij,ij->ki", p[:, None] - a, ab) / np.sum(ab**2, axis=1), 0, 1)
    nearest = a + t[..., None] * ab
    return np.min(np.linalg.norm(p[:, None] - nearest, axis=-1), axis=1)


@pytest.mark.parametrize("speeds", [(1.0, 2.0, 0.5), (0.7, 1.3, 0.9), 1.1])
def test_waypoints_are_reached_at_distance_over_speed(speeds: Any) -> None:
    target = WaypointsTarget(waypoints=POINTS, speeds=speeds)
    legs = np.array([5.0, 6.0, 8.0])
    want = np.concatenate([[0.0], np.cumsum(legs / np.broadcast_to(speeds, (3,)))])
    np.testing.assert_allclose(target.arrival_times, want, rtol=1e-15)
    reached = target.state_at(target.arrival_times)
    np.testing.assert_allclose(reached[:, :2], POINTS, rtol=0, atol=1e-12)


def test_a_waypoint_path_moves_at_the_leg_speed_on_the_polyline_and_stops() -> None:
    target = WaypointsTarget(tau=0.75, waypoints=POINTS, speeds=(1.0, 2.0, 0.5))
    path = target.true_path(np.zeros(4), 40, 0, np.random.default_rng(0))  # t up to 30 > 24
    np.testing.assert_array_equal(path[0], [0.0, 0.0, 0.6, 0.8])
    assert _distance_to_polyline(path[:, :2], np.array(POINTS)).max() < 1e-12
    t = 0.75 * np.arange(41)
    # at integer arrival times (5, 8, 24: multiples of 0.75 only at 24) the state is exact
    np.testing.assert_allclose(path[32, :2], POINTS[-1], atol=1e-12)
    # a step over a corner carries the distance on: t = 5.25 is 0.25 s into the second leg
    k = int(np.argmax(t > 5.0))
    np.testing.assert_allclose(path[k], [3.0, 4.0 + 2.0 * (t[k] - 5.0), 0.0, 2.0], atol=1e-12)
    speed = np.hypot(path[:, 2], path[:, 3])
    expected = np.select([t < 5, t < 8, t < 24], [1.0, 2.0, 0.5], 0.0)
    np.testing.assert_allclose(speed, expected, atol=1e-12)
    np.testing.assert_array_equal(path[t >= 24], np.tile([-5.0, 10.0, 0.0, 0.0], (9, 1)))
    assert target.true_path(np.zeros(4), 40, 5, np.random.default_rng(9)) == pytest.approx(path)


def test_a_looping_path_goes_back_to_the_first_waypoint() -> None:
    target = WaypointsTarget(waypoints=POINTS, speeds=(1.0, 2.0, 0.5, 1.0), loop=True)
    period = target.arrival_times[-1]
    assert period == pytest.approx(24.0 + math.hypot(5.0, 10.0))
    np.testing.assert_allclose(target.state_at(period)[:2], POINTS[0], atol=1e-12)
    t = np.linspace(0.0, period, 97)
    np.testing.assert_allclose(target.state_at(t + 2 * period), target.state_at(t), atol=1e-12)
    closed = np.array([*POINTS, POINTS[0]])
    assert _distance_to_polyline(target.state_at(t)[:, :2], closed).max() < 1e-12


# --------------------------------------------------------------------------- studies


@pytest.mark.parametrize(
    "target",
    [
        {"type": "coordinated_turn", "turn_rate": 8.0, "turn_rate_noise": 1.0, "noise_seed": 4},
        {"type": "waypoints", "waypoints": [[0.0, 0.0], [6.0, 0.0], [6.0, 6.0]], "speeds": 1.5},
    ],
    ids=["coordinated_turn", "waypoints"],
)
def test_a_study_runs_and_records_the_true_path(target: dict[str, Any], tmp_path: Path) -> None:
    s = _scenario(target)
    ds = run_study(s, tmp_path / "study", workers=1, progress=False).dataset
    model = build_world(s).targets[0]
    y0 = np.array(s.targets[0].y0)
    for run in range(2):
        want = model.true_path(y0, 10, run, np.random.default_rng(4))
        np.testing.assert_array_equal(ds["target"].values[run, 0, :, 0], want)
        np.testing.assert_allclose(
            ds["input_true"].values[run, 0, :, 0], implied_inputs(model, want), atol=1e-12
        )
    assert np.isfinite(ds["estimate"].values).all()


# --------------------------------------------------------------------------- bad keys


@pytest.mark.parametrize(
    ("target", "message"),
    [
        (
            {"type": "coordinated_turn", "turn_rate": 30.0},
            r"target\.turn_rate: must be within ±max_turn_rate \(20 degrees/s\); got 30$",
        ),
        ({"type": "coordinated_turn", "turn_rate_noise": -1.0}, r"target\.turn_rate_noise: "),
        ({"type": "coordinated_turn", "max_turn_rate": "x"}, r"target\.max_turn_rate: "),
        ({"type": "waypoints", "waypoints": [[0.0, 0.0]]}, r"target\.waypoints: "),
        ({"type": "waypoints", "waypoints": [[0, 0, 1], [1, 1, 1]]}, r"target\.waypoints\[0\]: "),
        (
            {"type": "waypoints", "waypoints": [[0, 0], [1, 0], [1, 0]]},
            r"target\.waypoints: must have distinct consecutive points; points 1 and 2 coincide",
        ),
        (
            {"type": "waypoints", "waypoints": [[0, 0], [1, 0], [0, 0]], "loop": True},
            r"target\.waypoints: .* points 2 and 0 coincide",
        ),
        (
            {"type": "waypoints", "speeds": [1.0, 2.0, 3.0]},
            r"target\.speeds: must be one number or 2 \(one per leg\); got 3$",
        ),
        ({"type": "waypoints", "speeds": -1.0}, r"target\.speeds: must be finite and > 0"),
        ({"type": "waypoints", "speeds": [1.0, 0.0]}, r"target\.speeds\[1\]: must be finite"),
        ({"type": "waypoints", "loop": 1}, r"target\.loop: must be a boolean"),
        ({"type": "waypoints", "wayponts": []}, r"target\.wayponts: unknown key"),
    ],
)
def test_bad_keys_are_refused_in_one_line(target: dict[str, Any], message: str) -> None:
    with pytest.raises(ConfigError, match=f"^{message}") as info:
        _scenario(target)
    assert "\n" not in str(info.value)


def test_bad_models_are_refused_in_python_too() -> None:
    with pytest.raises(ModelError, match=r"^target\.speeds must be one number or 4"):
        WaypointsTarget(waypoints=POINTS, speeds=(1.0, 1.0, 1.0), loop=True)
    with pytest.raises(ModelError, match=r"^target\.waypoints must be at least 2 points"):
        WaypointsTarget(waypoints=[[1.0, 2.0]])
    with pytest.raises(ModelError, match=r"^target\.turn_rate_noise must be finite and >= 0"):
        CoordinatedTurnTarget(turn_rate_noise=-0.1)
    with pytest.raises(ModelError, match=r"^target\.dim must be 2"):
        CoordinatedTurnTarget(dim=3)


def test_the_turning_scenario_is_the_paper_world_with_a_turning_target() -> None:
    from infoacq.sim.scenario import builtin_scenario

    paper, turning = builtin_scenario("paper"), builtin_scenario("turning")
    for part in ("robots", "sensor", "clouds", "planner", "policies"):
        assert getattr(turning, part) == getattr(paper, part), part
    target = turning.targets[0]
    assert target.type == "coordinated_turn" and target.noise_seed is None
    assert (target.tau, target.q, target.y0) == (1.0, 0.1, paper.targets[0].y0)
