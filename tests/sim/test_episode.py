"""The closed-loop episode: shapes, determinism, common random numbers across policies, and
that the filter and the planner only ever see the filter's own belief."""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import infoacq.sim.world.models as world_models
import infoacq.sim.world.starts as world_starts
import infoacq.sim.world.world as world_mod
from infoacq.cli import main as cli_main
from infoacq.errors import ConfigError
from infoacq.estimation import KalmanFilter, UnknownInputFilter
from infoacq.models import RangeSensor
from infoacq.planning import plan as real_plan
from infoacq.sim.episode import (
    ARRAY_FIELDS,
    EpisodeResult,
    episode_world,
    run_episode,
    run_streams,
)
from infoacq.sim.scenario import Scenario, builtin_scenario, with_overrides
from infoacq.sim.world import build_world, initial_problem, robot_model, sensor_model, target_model

STEPS = 8


@pytest.fixture(scope="module")
def small() -> Scenario:
    # horizon 2 keeps every planner call cheap; a new target trajectory in every run.
    return with_overrides(builtin_scenario("small"), steps=STEPS, horizon=2)


@pytest.fixture(scope="module")
def episodes(small: Scenario) -> dict[str, EpisodeResult]:
    return {p: run_episode(small, p, 1) for p in small.policy_names}


def _stationary_planner(problem: Any, method: str, **options: Any) -> Any:
    """A planner that always plans 'stand still' (control 0 has speed 0)."""

    class _Stats:
        nodes_expanded = 0

    class _Plan:
        controls = np.zeros(problem.horizon, dtype=np.intp)
        cost = float("nan")
        lower_bound = float("nan")
        stats = _Stats()

    return _Plan()


def _spy_on_update(
    monkeypatch: pytest.MonkeyPatch, cls: type[Any], calls: list[dict[str, Any]]
) -> None:
    """Record the arguments of every ``cls.update`` call (the episode's filter step)."""
    real = cls.update

    def spy(self: Any, y: Any, S: Any, z: Any, C: Any, R: Any, k: int) -> Any:
        calls.append(
            {
                "y_hat": np.array(y),
                "Sigma": np.array(S),
                "z": np.array(z),
                "C": np.array(C),
                "R": np.array(R),
                "k": k,
            }
        )
        return real(self, y, S, z, C, R, k)

    monkeypatch.setattr(cls, "update", spy)


def test_shapes_and_types(small: Scenario, episodes: dict[str, EpisodeResult]) -> None:
    # One target: the per-target arrays have a target axis of size 1 after the time axis.
    T, n_x, n_y, n_d, n_z = STEPS, 4, 4, 2, 4
    expected = {
        "robot": (T + 1, n_x),
        "target": (T + 1, 1, n_y),
        "estimate": (T + 1, 1, n_y),
        "input_true": (T, 1, n_d),
        "input_estimate": (T, 1, n_d),
        "Sigma": (T + 1, 1, n_y, n_y),
        "Sigma_input": (T, 1, n_d, n_d),
        "logdet": (T + 1, 1),
        "planned_cost": (T,),
        "lower_bound": (T,),
        "plan_seconds": (T,),
        "nodes_expanded": (T,),
        "in_range": (T, 1),
        "controls": (T,),
        "control_values": (T, 2),
        "measurements": (T, 1, n_z),
    }
    assert set(expected) == set(ARRAY_FIELDS)
    for name, e in episodes.items():
        assert e.policy == name and e.run_index == 1 and e.steps == T
        arrays = e.to_arrays()
        for key, shape in expected.items():
            assert arrays[key].shape == shape, (name, key)
        assert e.in_range.dtype == bool
        assert np.issubdtype(e.controls.dtype, np.integer)
        assert np.issubdtype(e.nodes_expanded.dtype, np.integer)
        assert (e.nodes_expanded > 0).all() and (e.plan_seconds > 0).all()
        np.testing.assert_allclose(e.logdet, np.linalg.slogdet(e.Sigma)[1])
        assert np.isfinite(e.planned_cost).all()
    assert np.isfinite(episodes["rvi"].input_estimate).all()
    assert np.isfinite(episodes["rvi"].Sigma_input).all()
    assert np.isnan(episodes["rvi-kalman"].input_estimate).all()
    assert np.isnan(episodes["rvi-kalman"].Sigma_input).all()


def test_robot_follows_the_applied_controls(
    small: Scenario, episodes: dict[str, EpisodeResult]
) -> None:
    robot = robot_model(small)
    for e in episodes.values():
        for k in range(STEPS):
            np.testing.assert_array_equal(e.robot[k + 1], robot.step(e.robot[k])[e.controls[k]])
            np.testing.assert_array_equal(e.control_values[k], robot.controls[e.controls[k]])


def test_deterministic_given_seed_and_run(
    small: Scenario, episodes: dict[str, EpisodeResult]
) -> None:
    again = run_episode(small, "rvi", 1)
    first = episodes["rvi"].to_arrays()
    for key, value in again.to_arrays().items():
        if key != "plan_seconds":
            np.testing.assert_array_equal(value, first[key], err_msg=key)
    other = run_episode(small, "rvi", 2)
    assert not np.array_equal(other.target, episodes["rvi"].target)
    assert not np.array_equal(other.robot[0], episodes["rvi"].robot[0])
    # Another study seed: another world.
    reseeded = run_episode(with_overrides(small, seed=1), "rvi", 1)
    assert not np.array_equal(reseeded.target, episodes["rvi"].target)


def test_runs_do_not_depend_on_order(small: Scenario) -> None:
    a = episode_world(small, 2)
    episode_world(small, 0)
    b = episode_world(small, 2)
    np.testing.assert_array_equal(a.start, b.start)
    for x, y in zip(a.targets[0], b.targets[0], strict=True):
        np.testing.assert_array_equal(x, y)
    s0, s1 = run_streams(0, 0), run_streams(0, 1)
    assert s0.start.random() != s1.start.random()
    with pytest.raises(ConfigError, match=r"^run_index must be >= 0"):
        run_streams(0, -1)


def test_all_policies_see_the_same_world(
    small: Scenario, episodes: dict[str, EpisodeResult]
) -> None:
    world = episode_world(small, 1)
    drawn = world.targets[0]  # the one target
    sensor = sensor_model(small)
    # A robot that stands still moves differently from the planned ones (otherwise this
    # test would prove nothing): its world must be the same all the same.
    still = run_episode(small, "rvi", 1, planner=_stationary_planner)
    assert not np.array_equal(still.robot, episodes["rvi"].robot)
    for e in [*episodes.values(), still]:
        target, z = e.target[:, 0], e.measurements[:, 0]  # the one target
        np.testing.assert_array_equal(target, drawn.target)
        np.testing.assert_array_equal(e.input_true[:, 0], drawn.inputs)
        np.testing.assert_array_equal(e.robot[0], world.start)
        np.testing.assert_array_equal(e.estimate[0, 0], drawn.estimate0)
        # Recover the standard normals from each policy's own measurements: z = C y + √r e.
        r = sensor.variance(e.robot[1:], target[1:])
        e_rec = (z - target[1:] @ sensor.observation.T) / np.sqrt(r)[:, None]
        np.testing.assert_allclose(e_rec, drawn.noise, rtol=1e-9, atol=1e-9)


def test_true_target_obeys_its_model(small: Scenario, episodes: dict[str, EpisodeResult]) -> None:
    # The process noise w_k = y_{k+1} - A y_k - G d_k is zero-mean with covariance Q; check
    # the inputs enter exactly by comparing with the same world without inputs.
    e = episodes["greedy"]
    y, d = e.target[:, 0], e.input_true[:, 0]  # the one target
    target = target_model(small)
    no_inputs = with_overrides(small, **{"inputs.steps": [], "inputs.accelerations": None})
    y_free = episode_world(no_inputs, 1).targets[0].target
    drift = np.zeros(4)
    for k in range(STEPS):
        w = y[k + 1] - target.A @ y[k] - target.G @ d[k]
        w_free = y_free[k + 1] - target.A @ y_free[k]
        np.testing.assert_allclose(w, w_free, atol=1e-12)
        drift = target.A @ drift + target.G @ d[k]
        np.testing.assert_allclose(y[k + 1] - y_free[k + 1], drift, atol=1e-12)
    assert np.abs(d).sum() > 0


def test_filter_uses_R_at_its_own_prediction(
    small: Scenario, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Spy on the filter steps: R must be R(x_{k+1}, A ŷ_k), never R at the truth."""
    calls: list[dict[str, Any]] = []
    for cls in (UnknownInputFilter, KalmanFilter):
        _spy_on_update(monkeypatch, cls, calls)
    sensor, A = sensor_model(small), target_model(small).A
    for policy in ("rvi", "rvi-kalman"):
        calls.clear()
        e = run_episode(small, policy, 1)
        assert len(calls) == STEPS and e.in_range.all()
        differs = 0
        for k, call in enumerate(calls):
            np.testing.assert_array_equal(call["y_hat"], e.estimate[k, 0])
            np.testing.assert_array_equal(call["Sigma"], e.Sigma[k, 0])
            R_own = sensor.noise_covariance(e.robot[k + 1], A @ e.estimate[k, 0])
            np.testing.assert_array_equal(call["R"], R_own)
            R_truth = sensor.noise_covariance(e.robot[k + 1], e.target[k + 1, 0])
            differs += not np.allclose(call["R"], R_truth, rtol=1e-6)
        assert differs == STEPS  # the estimate is never exactly the truth


def test_planner_plans_against_the_belief(small: Scenario) -> None:
    seen: list[Any] = []

    def spy(problem: Any, method: str, **options: Any) -> Any:
        seen.append((problem, method, options))
        return real_plan(problem, method, **options)

    e = run_episode(small, "rvi", 1, planner=spy)
    pol = small.policy("rvi")
    assert len(seen) == STEPS
    for k, (problem, method, options) in enumerate(seen):
        assert method == "rvi" and options == {"epsilon": pol.epsilon, "delta": pol.delta}
        assert problem.k0 == k and problem.horizon == pol.horizon and problem.filter == "uif"
        np.testing.assert_array_equal(problem.x0, e.robot[k])
        np.testing.assert_array_equal(problem.targets[0].y0, e.estimate[k, 0])
        np.testing.assert_array_equal(problem.targets[0].Sigma0, e.Sigma[k, 0])
    greedy_seen: list[dict[str, Any]] = []

    def spy_greedy(problem: Any, method: str, **options: Any) -> Any:
        greedy_seen.append(options)
        return real_plan(problem, method, **options)

    run_episode(small, "greedy", 1, planner=spy_greedy)
    assert greedy_seen == [{}] * STEPS


def test_only_the_first_control_is_applied(small: Scenario) -> None:
    def plan_two(problem: Any, method: str, **options: Any) -> Any:
        result = _stationary_planner(problem, method)
        result.controls = np.array([1] + [5] * (problem.horizon - 1))  # only 1 is applied
        return result

    e = run_episode(small, "greedy", 0, planner=plan_two)
    assert (e.controls == 1).all()


def test_missed_detections_are_reported_to_the_filter(
    small: Scenario, monkeypatch: pytest.MonkeyPatch
) -> None:
    # A robot that never moves and a range so short that the target leaves it.
    scen = with_overrides(
        small, **{"sensor.max_range": 6.0, "robot.start": [[-3.0, 0.0]], "target.estimate": "truth"}
    )
    calls: list[dict[str, Any]] = []
    _spy_on_update(monkeypatch, UnknownInputFilter, calls)
    e = run_episode(scen, "rvi", 0, planner=_stationary_planner)
    recorded = [c["R"] for c in calls]
    seen = e.in_range[:, 0]  # the one target
    assert seen.any() and not seen.all()
    sensor, A = sensor_model(scen), target_model(scen).A
    big = scen.sensor.out_of_range_variance
    for k, R in enumerate(recorded):
        if not seen[k]:
            np.testing.assert_array_equal(R, big * np.eye(4))
        else:
            pred = A @ e.estimate[k, 0]
            offset = pred[:2] - e.robot[k + 1, :2]
            dist = np.linalg.norm(offset)
            if dist > 6.0:  # detected, so in range: R at the prediction pulled into range
                pred[:2] = e.robot[k + 1, :2] + offset * 6.0 * (1 - 1e-9) / dist
            np.testing.assert_allclose(R, sensor.noise_covariance(e.robot[k + 1], pred))
            assert R[0, 0] < big
    # Without reports the filter uses R at its raw prediction.
    calls.clear()
    blind = with_overrides(scen, **{"sensor.report_out_of_range": False})
    f = run_episode(blind, "rvi", 0, planner=_stationary_planner)
    assert len(calls) == STEPS
    for k, R in enumerate(c["R"] for c in calls):
        R_own = sensor.noise_covariance(f.robot[k + 1], A @ f.estimate[k, 0])
        np.testing.assert_array_equal(R, R_own)


@pytest.mark.parametrize("policy", ["rvi", "rvi-kalman"])
def test_a_missed_detection_predicts_or_measures(small: Scenario, policy: str) -> None:
    """``sensor.miss = "predict"``: on a miss the filter gets no reading, so its mean is its
    own prediction ``A ŷ`` and ``d̂ = 0``; ``"measure"``: it processes the noisy reading, so
    its mean moves off the prediction by the scale of ``out_of_range_variance``."""
    base = with_overrides(
        small, **{"sensor.max_range": 6.0, "robot.start": [[-3.0, 0.0]], "target.estimate": "truth"}
    )
    A = target_model(base).A
    predicted = run_episode(base, policy, 0, planner=_stationary_planner)
    assert base.sensor.miss == "predict"
    y_hat = predicted.estimate[:, 0]  # the one target
    missed = np.flatnonzero(~predicted.in_range[:, 0])
    assert missed.size > 0 and predicted.in_range.any()
    for k in missed:
        np.testing.assert_allclose(y_hat[k + 1], A @ y_hat[k], rtol=0, atol=1e-9)
        if policy == "rvi":
            np.testing.assert_allclose(predicted.input_estimate[k], 0.0, atol=1e-9)
    measured = run_episode(
        with_overrides(base, **{"sensor.miss": "measure"}), policy, 0, planner=_stationary_planner
    )
    k = int(missed[0])
    np.testing.assert_array_equal(measured.estimate[: k + 1], predicted.estimate[: k + 1])
    jump = np.linalg.norm(measured.estimate[k + 1, 0, :2] - A[:2] @ measured.estimate[k, 0])
    if policy == "rvi":  # no prior on d: the reading (1 km standard deviation) is taken in
        assert jump > 1.0
    else:  # the Kalman gain for that reading is tiny, but it is used
        assert 0.0 < jump < 1.0


@pytest.mark.slow
def test_filter_is_consistent_in_closed_loop(small: Scenario) -> None:
    """Monte-Carlo check of the measurement model and the filters: with constant R (no
    distance term, no clouds) both filters are exact, so the normalised estimation error
    squared ε_k = eᵀ Σ⁻¹ e is χ²(4) at every step. Over 150 runs × 8 steps (1200 values,
    dependent within a run) the mean of χ²(4) has std ≤ sqrt(8 / 150) = 0.23 even if the
    8 steps of a run were fully dependent; |mean − 4| < 1 is a > 4σ bound."""
    scen = with_overrides(
        small,
        clouds=[],
        **{"sensor.r_slope": 0.0, "inputs.steps": [], "inputs.accelerations": None},
    )
    for policy in ("rvi", "rvi-kalman"):
        nees = []
        for run in range(150):
            e = run_episode(scen, policy, run, planner=_stationary_planner)
            err = e.estimate[1:, 0] - e.target[1:, 0]
            nees.append(np.einsum("ki,kij,kj->k", err, np.linalg.inv(e.Sigma[1:, 0]), err))
        assert abs(np.mean(nees) - 4.0) < 1.0, policy


def test_to_arrays_from_arrays_round_trip(episodes: dict[str, EpisodeResult]) -> None:
    e = episodes["rvi"]
    arrays = e.to_arrays()
    assert set(arrays) == set(ARRAY_FIELDS)
    back = EpisodeResult.from_arrays(arrays, policy=e.policy, run_index=e.run_index)
    assert (back.policy, back.run_index) == (e.policy, e.run_index)
    for key in ARRAY_FIELDS:
        np.testing.assert_array_equal(getattr(back, key), getattr(e, key))
        assert getattr(back, key).dtype == getattr(e, key).dtype
    with_meta = dict(arrays, policy=np.array("rvi"), run_index=np.array(1))
    again = EpisodeResult.from_arrays(with_meta)
    assert (again.policy, again.run_index) == ("rvi", 1)
    with pytest.raises(ConfigError, match=r"^episode arrays lack \['logdet'\]"):
        EpisodeResult.from_arrays({k: v for k, v in arrays.items() if k != "logdet"}, "x", 0)
    with pytest.raises(ConfigError, match=r"^from_arrays needs the policy name"):
        EpisodeResult.from_arrays(arrays)


def test_unknown_policy(small: Scenario) -> None:
    with pytest.raises(ConfigError, match=r"^policies: no policy named 'astar'"):
        run_episode(small, "astar", 0)


def test_fixed_target_trajectory_across_runs(small: Scenario) -> None:
    fixed = with_overrides(small, **{"target.noise_seed": 3})
    a, b = episode_world(fixed, 0), episode_world(fixed, 1)
    np.testing.assert_array_equal(a.targets[0].target, b.targets[0].target)
    assert not np.array_equal(a.targets[0].noise, b.targets[0].noise)
    assert not np.array_equal(a.start, b.start)


# --------------------------------------------------------------------------- the world


def _same_record(a: EpisodeResult, b: EpisodeResult) -> None:
    for key, value in a.to_arrays().items():
        if key != "plan_seconds":
            np.testing.assert_array_equal(value, b.to_arrays()[key], err_msg=key)


@pytest.mark.slow
def test_a_prebuilt_world_gives_the_same_episodes_without_rebuilding_models(
    small: Scenario, episodes: dict[str, EpisodeResult], monkeypatch: pytest.MonkeyPatch
) -> None:
    world = build_world(small)
    fresh = with_overrides(small, seed=11)  # a scenario no episode has run yet
    copy = with_overrides(small, seed=11)  # an equal copy (each task of a study has one)
    assert copy == fresh and copy is not fresh
    assert set(world.setups) == set(small.policy_names)
    for name, setup in world.setups.items():  # every template shares the world's models
        assert setup.template.robot is world.robot and setup.template.sensor is world.sensor
        assert setup.template.targets[0].model is world.targets[0]
        assert setup.filter.name == small.policy(name).filter
    built: list[str] = []
    for builder in ("target_model", "robot_model", "sensor_model", "problem_at"):
        for module in (world_models, world_starts, world_mod):  # wherever the name is bound
            real = getattr(module, builder, None)
            if real is None:
                continue

            def counting(
                scenario: Scenario, *a: Any, _real: Any = real, _n: str = builder, **k: Any
            ) -> Any:
                built.append(_n)
                return _real(scenario, *a, **k)

            monkeypatch.setattr(module, builder, counting)
    for policy, expected in episodes.items():
        _same_record(run_episode(small, policy, 1, world=world), expected)
    assert built == []
    for policy in fresh.policy_names:  # without a world: built once per process, then reused
        run_episode(fresh, policy, 0)
        run_episode(copy, policy, 1)
    assert sorted(built) == ["robot_model", "sensor_model", "target_model"]


def test_timings_are_recorded_without_changing_the_episode(
    small: Scenario, episodes: dict[str, EpisodeResult]
) -> None:
    timings: dict[str, float] = {}
    e = run_episode(small, "rvi", 1, timings=timings)
    _same_record(e, episodes["rvi"])
    assert set(timings) == {"search", "certificate", "filter"}
    assert all(v > 0 for v in timings.values())
    # Both parts of planning happen inside the timed planning step.
    assert timings["search"] + timings["certificate"] <= float(e.plan_seconds.sum())


def test_a_world_must_match_the_scenario_and_hold_the_policy(small: Scenario) -> None:
    only_rvi = build_world(small, ["rvi"])
    with pytest.raises(ConfigError, match="built without policy 'greedy'"):
        run_episode(small, "greedy", 0, world=only_rvi)
    with pytest.raises(ConfigError, match="no policy named 'astar'"):
        only_rvi.setup("astar")
    with pytest.raises(ConfigError, match="another scenario"):
        run_episode(with_overrides(small, seed=5), "rvi", 0, world=only_rvi)


def test_initial_problem_is_step_0_of_the_episode_and_never_simulates(
    small: Scenario, monkeypatch: pytest.MonkeyPatch
) -> None:
    seen: list[Any] = []

    def spy(problem: Any, method: str, **options: Any) -> Any:
        seen.append(problem)
        return _stationary_planner(problem, method)

    run_episode(small, "rvi", 3, planner=spy)
    draw = episode_world(small, 3)

    def no_simulation(*args: Any, **kwargs: Any) -> Any:
        raise AssertionError("initial_problem simulated the target")

    monkeypatch.setattr(world_mod, "simulate_target", no_simulation)
    long = with_overrides(small, steps=10**6)
    problem = initial_problem(long, "rvi", 3)
    np.testing.assert_array_equal(problem.x0, seen[0].x0)
    for attr in ("y0", "Sigma0"):
        np.testing.assert_array_equal(
            getattr(problem.targets[0], attr), getattr(seen[0].targets[0], attr)
        )
    np.testing.assert_array_equal(problem.x0, draw.start)
    np.testing.assert_array_equal(problem.targets[0].y0, draw.targets[0].estimate0)
    assert problem.horizon == seen[0].horizon and problem.filter == "uif" and problem.k0 == 0


def test_the_plan_command_never_simulates_the_episode(
    small: Scenario,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    path = tmp_path / "long.toml"
    with_overrides(small, steps=10**6).to_toml(path)

    def no_simulation(*args: Any, **kwargs: Any) -> Any:
        raise AssertionError("infoacq plan simulated the target")

    monkeypatch.setattr(world_mod, "simulate_target", no_simulation)
    assert cli_main(["plan", str(path), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    expected = real_plan(
        initial_problem(small, "rvi", 0), "rvi", **small.policy("rvi").plan_options()
    )
    assert data["controls"] == [int(u) for u in expected.controls]


@dataclass(frozen=True, eq=False)
class ShiftedSensor:
    """The range sensor with an affine measurement ``h(x, y) = C y + b`` (Jacobian ``C``):
    the episode must measure with ``h`` and hand the filter the linearised measurement."""

    base: RangeSensor
    b: np.ndarray

    @property
    def n_z(self) -> int:
        return self.base.n_z

    def observation_matrix(self, x: Any, y: Any) -> Any:
        return self.base.observation_matrix(x, y)

    def noise_covariance(self, x: Any, y: Any) -> Any:
        return self.base.noise_covariance(x, y)

    def measurement(self, x: Any, y: Any) -> Any:
        return self.base.measurement(x, y) + self.b

    def linearized_measurement(self, x: Any, y_ref: Any, z: Any) -> Any:
        C = self.observation_matrix(x, y_ref)
        return np.asarray(z) - self.measurement(x, y_ref) + C @ np.asarray(y_ref)

    def detects(self, x: Any, y: Any) -> Any:
        return self.base.detects(x, y)

    def miss_covariance(self, x: Any) -> Any:
        return self.base.miss_covariance(x)

    def detected_state(self, x: Any, y: Any) -> Any:
        return self.base.detected_state(x, y)


@pytest.mark.parametrize("policy", ["rvi", "rvi-kalman"])
def test_the_episode_uses_only_the_sensor_protocol(small: Scenario, policy: str) -> None:
    """A sensor whose measurement is offset by ``b``: the readings move by ``b``, the filter
    (fed the linearised measurement) gives the same estimates, and nothing else changes."""
    scen = with_overrides(
        small, **{"sensor.max_range": 6.0, "robot.start": [[-3.0, 0.0]], "target.estimate": "truth"}
    )
    world = build_world(scen)
    b = np.array([5.0, -3.0, 1.0, 2.0])
    shifted = dataclasses.replace(world, sensor=ShiftedSensor(world.sensor, b))
    base = run_episode(scen, policy, 0, planner=_stationary_planner, world=world)
    moved = run_episode(scen, policy, 0, planner=_stationary_planner, world=shifted)
    assert base.in_range.any() and not base.in_range.all()  # detections and misses
    np.testing.assert_allclose(moved.measurements, base.measurements + b, rtol=0, atol=1e-12)
    np.testing.assert_allclose(moved.estimate, base.estimate, rtol=0, atol=1e-9)
    # R is evaluated at the estimate, so Σ follows it to round-off.
    np.testing.assert_allclose(moved.Sigma, base.Sigma, rtol=1e-12, atol=1e-14)
    for key in ("robot", "target", "in_range", "controls"):
        np.testing.assert_array_equal(getattr(moved, key), getattr(base, key), err_msg=key)
