"""infoacq.interop.stonesoup: converters, the filter as a Stone Soup updater, the sensor
manager, the docs page and the message when Stone Soup is missing."""

from __future__ import annotations

import datetime
import importlib
import subprocess
import sys
import types
from typing import Any

import numpy as np
import pytest

pytest.importorskip("stonesoup")

from stonesoup.models.measurement.linear import LinearGaussian
from stonesoup.models.transition.linear import (
    CombinedLinearGaussianTransitionModel,
    ConstantVelocity,
)
from stonesoup.predictor.kalman import KalmanPredictor
from stonesoup.types.detection import Detection
from stonesoup.types.hypothesis import SingleHypothesis
from stonesoup.types.state import GaussianState
from stonesoup.types.track import Track
from stonesoup.updater.kalman import KalmanUpdater

from infoacq import ModelError
from infoacq.estimation import FILTERS
from infoacq.interop import stonesoup as iss
from infoacq.models import (
    LinearTarget,
    RangeSensor,
    SpeedHeadingRobot,
    constant_velocity_matrices,
    constant_velocity_target,
    simulate_target,
)
from infoacq.planning import ExecutionOptions, PlanningProblem, TrackedTarget
from infoacq.planning.registry import plan
from tests.helpers import REPO_ROOT, doc_code_blocks, run_doc_blocks
from tests.interop.stonesoup_helpers import START
from tests.interop.stonesoup_helpers import grid_platform as _platform


def _cv(q1: float, q2: float | None = None) -> Any:
    return CombinedLinearGaussianTransitionModel(
        [ConstantVelocity(q1), ConstantVelocity(q1 if q2 is None else q2)]
    )


# --------------------------------------------------------------------------- converters


def test_the_permutation_orders_stone_soup_states_as_infoacq() -> None:
    x_ss = np.array([1.0, 2.0, 3.0, 4.0])  # [x, vx, y, vy]
    np.testing.assert_array_equal(iss.STATE_PERMUTATION @ x_ss, [1.0, 3.0, 2.0, 4.0])
    np.testing.assert_array_equal(iss.STATE_PERMUTATION @ iss.STATE_PERMUTATION.T, np.eye(4))


@pytest.mark.parametrize("tau", [0.5, 1.0, 2.0])
def test_transition_model_is_infoacqs_constant_velocity_target(tau: float) -> None:
    target = iss.from_transition_model(_cv(0.3), datetime.timedelta(seconds=tau))
    A, G, Q = constant_velocity_matrices(tau, 0.3)
    np.testing.assert_allclose(target.A, A, rtol=0, atol=1e-15)
    np.testing.assert_allclose(target.G, G, rtol=0, atol=1e-15)
    np.testing.assert_allclose(target.Q, Q, rtol=1e-14, atol=1e-15)
    model, dt = iss.to_transition_model(target)
    assert dt == datetime.timedelta(seconds=tau)
    assert [m.noise_diff_coeff for m in model.model_list] == pytest.approx([0.3, 0.3])


def test_transition_round_trip_keeps_one_noise_intensity_per_axis() -> None:
    model, dt = iss.to_transition_model(iss.from_transition_model(_cv(0.2, 0.7), 1.5))
    assert dt.total_seconds() == 1.5
    assert [m.noise_diff_coeff for m in model.model_list] == pytest.approx([0.2, 0.7])
    # infoacq -> Stone Soup -> infoacq is the identity on constant-velocity targets.
    target = constant_velocity_target(0.5, 0.05)
    back = iss.from_transition_model(*iss.to_transition_model(target))
    for a, b in zip(target.matrices(), back.matrices(), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-15)


def test_transition_converters_refuse_other_models() -> None:
    with pytest.raises(ModelError, match="ConstantVelocity"):
        iss.from_transition_model(ConstantVelocity(0.1), 1.0)
    with pytest.raises(ModelError, match="positive"):
        iss.from_transition_model(_cv(0.1), 0.0)
    A, G, Q = constant_velocity_matrices(1.0, 0.1)
    with pytest.raises(ModelError, match="not a planar constant-velocity"):
        iss.to_transition_model(LinearTarget(0.9 * A, G, Q))


def test_gaussian_state_round_trip_and_ordering(rng: np.random.Generator) -> None:
    mean = rng.normal(size=4)
    L = rng.normal(size=(4, 4))
    cov = L @ L.T + np.eye(4)
    state = iss.to_gaussian_state(mean, cov, START)
    # Stone Soup's [x, vx, y, vy] holds infoacq's [p1, v1, p2, v2].
    np.testing.assert_array_equal(np.ravel(state.state_vector), mean[[0, 2, 1, 3]])
    np.testing.assert_array_equal(state.covar, cov[np.ix_([0, 2, 1, 3], [0, 2, 1, 3])])
    assert state.timestamp == START
    back_mean, back_cov = iss.from_gaussian_state(state)
    np.testing.assert_array_equal(back_mean, mean)
    np.testing.assert_array_equal(back_cov, cov)
    with pytest.raises(ModelError, match="four-dimensional"):
        iss.from_gaussian_state(GaussianState([[0.0], [1.0]], np.eye(2)))


@pytest.mark.parametrize(
    ("mapping", "C"),
    [((0, 2), np.eye(2, 4)), ((1, 3), np.eye(4)[2:]), ((0, 1, 2, 3), np.eye(4)[[0, 2, 1, 3]])],
)
def test_measurement_model_round_trip(mapping: tuple[int, ...], C: np.ndarray) -> None:
    p = len(mapping)
    R = np.diag(np.arange(1.0, p + 1))
    model = LinearGaussian(ndim_state=4, mapping=mapping, noise_covar=R)
    C_, R_ = iss.from_measurement_model(model)
    np.testing.assert_array_equal(C_, C)
    np.testing.assert_array_equal(R_, R)
    # The same measurement of a state in either ordering.
    x_ss = np.array([[1.0], [2.0], [3.0], [4.0]])
    np.testing.assert_array_equal(C_ @ (iss.STATE_PERMUTATION @ x_ss), model.matrix() @ x_ss)
    back = iss.to_measurement_model(C_, R_)
    assert tuple(back.mapping) == mapping
    np.testing.assert_array_equal(back.covar(), R)


def test_measurement_converter_refuses_a_general_matrix() -> None:
    with pytest.raises(ModelError, match="select state coordinates"):
        iss.to_measurement_model(np.array([[1.0, 1.0, 0.0, 0.0]]), np.eye(1))


# --------------------------------------------------------------------------- the updater


def _sequence(
    rng: np.random.Generator, tau: float, T: int
) -> tuple[LinearTarget, np.ndarray, np.ndarray, np.ndarray]:
    """A constant-velocity target under arbitrary accelerations (a random walk of them, with
    jumps), its measurements of position and one random noise covariance per step."""
    target = constant_velocity_target(tau, 0.1)
    inputs = np.cumsum(rng.normal(0.0, 1.0, (T, 2)), axis=0) + 5.0 * rng.choice([-1, 1], (T, 2))
    truth = simulate_target(target, np.array([0.0, 0.0, 1.0, -1.0]), inputs, rng)
    R_seq = np.empty((T, 2, 2))
    for t in range(T):
        L = rng.normal(size=(2, 2))
        R_seq[t] = 0.2 * L @ L.T + 0.1 * np.eye(2)
    Z = np.array([rng.multivariate_normal(truth[t + 1, :2], R_seq[t]) for t in range(T)])
    return target, Z, R_seq, truth


def _stone_soup_run(
    predictor: Any,
    updater: Any,
    y0: np.ndarray,
    S0: np.ndarray,
    Z: np.ndarray,
    R_seq: Any,
    tau: float,
) -> Track:
    step = datetime.timedelta(seconds=tau)
    track = Track([iss.to_gaussian_state(y0, S0, START)])
    for t, (z, R) in enumerate(zip(Z, R_seq, strict=True)):
        time = START + (t + 1) * step
        mm = LinearGaussian(ndim_state=4, mapping=(0, 2), noise_covar=R)
        detection = Detection(z[:, None], timestamp=time, measurement_model=mm)
        prediction = predictor.predict(track[-1], timestamp=time)
        track.append(updater.update(SingleHypothesis(prediction, detection)))
    return track


@pytest.mark.parametrize("predictor_type", [iss.UnknownInputPredictor, KalmanPredictor])
@pytest.mark.parametrize("name", ["uif", "kalman"])
@pytest.mark.parametrize("tau", [1.0, 0.5])
def test_updater_equals_infoacqs_filter_under_arbitrary_inputs(
    name: str, tau: float, predictor_type: Any, rng: np.random.Generator
) -> None:
    T = 40
    target, Z, R_seq, _ = _sequence(rng, tau, T)
    y0, S0 = np.array([0.5, -0.5, 1.0, -1.0]), 2.0 * np.eye(4)
    ref = FILTERS[name].make_filter(target).run(y0, S0, Z, np.eye(2, 4), R_seq)
    model = iss.to_transition_model(target)[0]
    updater = iss.UnknownInputUpdater(measurement_model=None, filter=name)
    # Stone Soup's KalmanPredictor also attaches the prior and transition model.
    track = _stone_soup_run(predictor_type(model), updater, y0, S0, Z, R_seq, tau)
    for t in range(T):
        post = track[t + 1]
        assert isinstance(post, iss.UnknownInputStateUpdate)
        mean, cov = iss.from_gaussian_state(post)
        np.testing.assert_allclose(mean, ref.states[t], rtol=0, atol=1e-12)
        np.testing.assert_allclose(cov, ref.covariances[t], rtol=0, atol=1e-12)
        np.testing.assert_allclose(
            post.metadata["input_estimate"], ref.input_estimates[t], rtol=0, atol=1e-12
        )
        np.testing.assert_allclose(
            post.metadata["input_covariance"], ref.input_covariances[t], rtol=0, atol=1e-12
        )


def test_kalman_updater_equals_stone_soups_own_kalman_filter(rng: np.random.Generator) -> None:
    target, Z, R_seq, _ = _sequence(rng, 1.0, 30)
    y0, S0 = np.zeros(4), np.eye(4)
    model = iss.to_transition_model(target)[0]
    ours = _stone_soup_run(
        iss.UnknownInputPredictor(model),
        iss.UnknownInputUpdater(measurement_model=None, filter="kalman"),
        y0,
        S0,
        Z,
        R_seq,
        1.0,
    )
    theirs = _stone_soup_run(
        KalmanPredictor(model), KalmanUpdater(measurement_model=None), y0, S0, Z, R_seq, 1.0
    )
    for a, b in zip(ours[1:], theirs[1:], strict=True):
        np.testing.assert_allclose(a.state_vector, b.state_vector, rtol=0, atol=1e-9)
        np.testing.assert_allclose(a.covar, b.covar, rtol=0, atol=1e-9)


def test_updater_refuses_a_filter_with_more_than_a_gaussian_belief() -> None:
    with pytest.raises(ModelError, match="'imm' carries more than a Gaussian"):
        iss.UnknownInputUpdater(measurement_model=None, filter="imm")
    with pytest.raises(ModelError, match="unknown filter"):
        iss.UnknownInputUpdater(measurement_model=None, filter="nope")


def test_updater_needs_the_prior_of_the_prediction() -> None:
    from stonesoup.types.prediction import GaussianStatePrediction

    prediction = GaussianStatePrediction([[0.0]] * 4, np.eye(4), timestamp=START)
    mm = LinearGaussian(ndim_state=4, mapping=(0, 2), noise_covar=np.eye(2))
    detection = Detection([[0.0], [0.0]], timestamp=START, measurement_model=mm)
    with pytest.raises(ModelError, match="UnknownInputPredictor"):
        iss.UnknownInputUpdater(measurement_model=None).update(
            SingleHypothesis(prediction, detection)
        )


# --------------------------------------------------------------------------- the manager


@pytest.mark.parametrize(
    ("method", "horizon", "options", "name"),
    [
        ("greedy", 1, {}, "kalman"),
        ("exhaustive", 2, {}, "uif"),
        ("rvi", 4, {"epsilon": 0.1, "delta": 1.0}, "uif"),
        ("anytime", 3, {"time_budget": 0.05}, "kalman"),
    ],
)
def test_manager_picks_the_first_action_of_plan(
    method: str, horizon: int, options: dict[str, Any], name: str
) -> None:
    model = _cv(0.1)
    sensor = RangeSensor(observation=np.eye(2, 4), r0=0.1, r_slope=0.2)
    platform = _platform((1.0, -2.0))
    manager = iss.InfoacqSensorManager(
        platforms={platform},
        transition_model=model,
        sensor_model=sensor,
        method=method,
        horizon=horizon,
        filter=name,
        options=options,
    )
    y0 = np.array([6.0, 3.0, -1.0, 0.5])  # infoacq order [p, v]
    S0 = np.diag([4.0, 1.0, 2.0, 3.0])
    track = Track([iss.to_gaussian_state(y0, S0, START)])
    time = START + datetime.timedelta(seconds=1)
    (config,) = manager.choose_actions({track}, time)
    ((actionable, actions),) = config.items()
    assert actionable is platform and len(actions) == 1
    # The same problem for plan(): the paper's robot has the same nine moves at speed 0-2.
    problem = PlanningProblem(
        robot=SpeedHeadingRobot(),
        x0=np.array([1.0, -2.0, 0.0, 0.0]),
        sensor=sensor,
        targets=[TrackedTarget(constant_velocity_target(1.0, 0.1), y0, S0)],
        horizon=horizon,
        filter=name,
    )
    ref = plan(problem, method, **options)
    np.testing.assert_allclose(np.ravel(actions[0].target_value), ref.states[1, :2], atol=1e-12)
    report = manager.last_plan
    assert report is not None and report.actions == actions
    assert report.execution == manager.execution == ExecutionOptions(riccati_kernel="compiled")
    if method != "anytime":  # the anytime planner's rounds depend on the clock
        assert report.reward == pytest.approx(-ref.cost, rel=1e-12)
    assert report.lower_bound <= -report.reward + 1e-12
    assert report.gap == pytest.approx(-report.reward - report.lower_bound)
    assert report.stats.nodes_expanded > 0 and report.moves.shape == (horizon, 2)
    # Acting on the configuration moves the platform where the plan said.
    for actionable, acts in config.items():
        actionable.add_actions(acts)
        actionable.act(time)
    np.testing.assert_allclose(np.ravel(platform.position), ref.states[1, :2])


@pytest.mark.parametrize("method", ["exhaustive", "rvi"])
def test_manager_plans_for_several_tracks_as_plan_does(method: str) -> None:
    """Three tracks are three targets of weight 1, in the order of the tracks' ids: the
    manager's first move, reward and bound are plan()'s on the several-target problem."""
    from infoacq.planning import TrackedTarget

    model = _cv(0.1)
    sensor = RangeSensor(observation=np.eye(2, 4), r0=0.1, r_slope=0.2)
    means = [np.array([6.0, 3.0, -1.0, 0.5]), np.array([-4.0, 5.0, 0.5, 0.0]), np.zeros(4)]
    covs = [np.diag([4.0, 1.0, 2.0, 3.0]), np.eye(4), np.diag([1.0, 3.0, 1.0, 1.0])]
    tracks = [Track([iss.to_gaussian_state(y, S, START)]) for y, S in zip(means, covs, strict=True)]
    options = {"epsilon": 0.1, "delta": 1.0} if method == "rvi" else {}
    manager = iss.InfoacqSensorManager(
        platforms={_platform((1.0, -2.0))},
        transition_model=model,
        sensor_model=sensor,
        method=method,
        horizon=2,
        filter="kalman",
        options=options,
    )
    time = START + datetime.timedelta(seconds=1)
    (config,) = manager.choose_actions(set(tracks), time)
    ((_, (action,)),) = config.items()
    order = sorted(range(3), key=lambda i: tracks[i].id)
    first, *rest = order
    problem = PlanningProblem(
        robot=SpeedHeadingRobot(),
        x0=np.array([1.0, -2.0, 0.0, 0.0]),
        sensor=sensor,
        targets=[
            TrackedTarget(constant_velocity_target(1.0, 0.1), means[first], covs[first]),
            *[TrackedTarget(constant_velocity_target(1.0, 0.1), means[i], covs[i]) for i in rest],
        ],
        horizon=2,
        filter="kalman",
    )
    ref = plan(problem, method, execution=manager.execution, **options)
    np.testing.assert_allclose(np.ravel(action.target_value), ref.states[1, :2], atol=1e-12)
    report = manager.last_plan
    assert report.problem.target_count == 3
    assert report.tracks == tuple(tracks[i] for i in order)
    assert report.reward == pytest.approx(-ref.cost, rel=1e-12)
    assert report.lower_bound == pytest.approx(ref.lower_bound, rel=1e-9)
    # The next decision re-poses the three-target problem from the new beliefs.
    for track, y in zip(tracks, means, strict=True):
        track.append(iss.to_gaussian_state(y + 0.5, np.eye(4), time))
    manager.choose_actions(set(tracks), time + datetime.timedelta(seconds=1))
    again = manager.last_plan.problem
    assert again is not report.problem
    for part, before in zip(again.target_blocks, report.problem.target_blocks, strict=True):
        assert part.covariance_map is before.covariance_map  # re-posed, not built again
    np.testing.assert_allclose(again.targets[0].y0, means[first] + 0.5)


def test_manager_refuses_what_it_cannot_plan() -> None:
    manager = iss.InfoacqSensorManager(platforms={_platform((0.0, 0.0))}, transition_model=_cv(0.1))
    track = Track([iss.to_gaussian_state(np.zeros(4), np.eye(4), START)])
    time = START + datetime.timedelta(seconds=1)
    with pytest.raises(ModelError, match="nchoose must be an integer >= 1"):
        manager.choose_actions({track}, time, nchoose=0)
    later = Track(
        [iss.to_gaussian_state(np.ones(4), np.eye(4), START + datetime.timedelta(seconds=0.5))]
    )
    with pytest.raises(ModelError, match=r"tracks end at 2 different times.*predict each track"):
        manager.choose_actions({track, later}, time)
    with pytest.raises(ModelError, match="needs at least one track"):
        manager.choose_actions(set(), time)
    states = [iss.to_gaussian_state(np.full(4, v), np.eye(4), START) for v in (0.0, 1.0)]
    with pytest.raises(ModelError, match="several targets must come as Stone Soup Tracks"):
        manager.choose_actions(states, time)
    bad = iss.InfoacqSensorManager(
        platforms={_platform((0.0, 0.0))}, transition_model=_cv(0.1), riccati_kernel="fast"
    )
    with pytest.raises(ModelError, match="riccati_kernel must be one of"):
        bad.choose_actions({track}, time)
    empty = iss.InfoacqSensorManager(transition_model=_cv(0.1))
    with pytest.raises(ModelError, match="needs an actionable platform with movement actions"):
        empty.choose_actions({track}, time)


def test_manager_re_poses_the_problem_of_an_earlier_decision() -> None:
    """A decision with the models of an earlier one of the same manager re-poses its problem
    from the new start: the same problem as one built afresh (plans bit for bit), sharing the
    earlier problem's derived parts; another sensor object gets a problem of its own, and so
    does another manager (the memory is each manager's own)."""
    model = _cv(0.1)
    sensor = RangeSensor(observation=np.eye(2, 4), r0=0.1, r_slope=0.2)

    def new_manager() -> Any:
        return iss.InfoacqSensorManager(
            transition_model=model,
            method="rvi",
            horizon=3,
            filter="uif",
            options={"epsilon": 0.1, "delta": 1.0},
        )

    manager = new_manager()

    def decide(
        position: tuple[float, float],
        y0: np.ndarray,
        S0: np.ndarray,
        sensor: Any,
        manager: Any = manager,
    ) -> Any:
        manager.platforms = {_platform(position)}
        manager.sensor_model = sensor
        track = Track([iss.to_gaussian_state(y0, S0, START)])
        manager.choose_actions({track}, START + datetime.timedelta(seconds=1))
        return manager.last_plan

    first = decide((1.0, -2.0), np.array([6.0, 3.0, -1.0, 0.5]), np.diag([4.0, 1, 2, 3]), sensor)
    y0, S0 = np.array([5.0, 2.5, -0.5, 0.25]), np.diag([2.0, 1.5, 1.0, 2.5])
    second = decide((2.0, -1.0), y0, S0, sensor)
    p1, p2 = first.problem, second.problem
    assert p2 is not p1 and p2.target_blocks[0].covariance_map is p1.target_blocks[0].covariance_map
    fresh = PlanningProblem(
        robot=p2.robot,
        x0=np.array([2.0, -1.0]),
        sensor=sensor,
        targets=[TrackedTarget(p2.targets[0].model, y0, S0)],
        horizon=3,
        filter="uif",
    )
    for name in ("x0", "root_covariances", "target_means"):
        np.testing.assert_array_equal(getattr(p2, name), getattr(fresh, name))
    np.testing.assert_array_equal(p2.targets[0].y0, fresh.targets[0].y0)
    want = plan(fresh, "rvi", epsilon=0.1, delta=1.0)
    assert second.plan.controls.tolist() == want.controls.tolist()
    assert second.plan.cost == want.cost and second.lower_bound == want.lower_bound
    np.testing.assert_array_equal(second.plan.covariances, want.covariances)
    other = RangeSensor(observation=np.eye(2, 4), r0=0.1, r_slope=0.2)  # equal, not the same
    third = decide((2.0, -1.0), y0, S0, other)
    assert (
        third.problem.sensor is other
        and third.problem.target_blocks[0].covariance_map is not p1.target_blocks[0].covariance_map
    )
    assert third.plan.cost == want.cost
    elsewhere = decide((2.0, -1.0), y0, S0, sensor, manager=new_manager())
    assert elsewhere.problem.sensor is sensor
    assert (
        elsewhere.problem.target_blocks[0].covariance_map is not p1.target_blocks[0].covariance_map
    )
    assert elsewhere.plan.controls.tolist() == want.controls.tolist()
    assert elsewhere.plan.cost == want.cost


def test_grid_moves_is_a_motion_model() -> None:
    from infoacq.models import MotionModel

    robot = iss.GridMoves(np.array([[0.0, 0.0], [1.0, 0.0], [0.0, -2.0]]))
    assert isinstance(robot, MotionModel)
    np.testing.assert_array_equal(
        robot.step(np.array([[1.0, 1.0]])), [[[1.0, 1.0], [2.0, 1.0], [1.0, -1.0]]]
    )
    with pytest.raises(ModelError, match="distinct"):
        iss.GridMoves(np.zeros((2, 2)))


def test_sensor_measures_with_the_infoacq_noise() -> None:
    sensor_model = RangeSensor(observation=np.eye(2, 4), r0=0.1, r_slope=0.5)
    platform = _platform((0.0, 0.0))
    sensor = iss.InfoacqSensor(model=sensor_model)
    platform.add_sensor(sensor)
    from stonesoup.types.groundtruth import GroundTruthState

    truth = GroundTruthState([[3.0], [1.0], [4.0], [0.0]], timestamp=START)
    (detection,) = sensor.measure({truth}, noise=False)
    np.testing.assert_allclose(np.ravel(detection.state_vector), [3.0, 4.0])
    np.testing.assert_allclose(detection.measurement_model.covar(), (0.1 + 0.5 * 5.0) * np.eye(2))


# --------------------------------------------------------------------------- docs, import


def test_the_docs_example_runs(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    doc = REPO_ROOT / "docs" / "guide" / "stonesoup.md"
    module = types.ModuleType("stonesoup_docs")
    monkeypatch.setitem(sys.modules, module.__name__, module)
    namespace = run_doc_blocks(doc, doc_code_blocks(doc), module)
    out = capsys.readouterr().out
    assert "certified gap" in out and "acceleration estimate" in out
    track, truth = namespace["track"], namespace["truth"]
    assert len(track) == len(truth) == 16
    # The manager moved the platform, and the track follows the target.
    assert len(namespace["platform"].movement_controller.states) == 16
    assert namespace["error"] < 3.0
    assert namespace["report"].gap >= 0
    # Two platforms steered as a team, each moved every step; the three best first moves.
    assert "team: position error" in out
    assert len(namespace["team_track"]) == 11 and namespace["team_error"] < 3.0
    for carrier in ("north", "south"):
        assert len(namespace[carrier].movement_controller.states) == 11
    best_three, ranking = namespace["best_three"], namespace["team_manager"].last_plan.ranking
    assert len(best_three) == 3 and len(ranking) == 81
    rewards = [r.reward for r in ranking]
    assert rewards == sorted(rewards, reverse=True)
    assert best_three == [r.config for r in ranking[:3]]
    # The range-bearing track follows its target; bearings only are refused in one line.
    assert len(namespace["radar_track"]) == 21 and namespace["radar_error"] < 1.0
    assert "error: UnknownInputUpdater(filter='uif') cannot use Cartesian2DToBearing" in out
    assert "bearing-only EKF update" in out
    # The pointed radar keeps the circling target in its beam; a fixed one mostly does not.
    seen = namespace["seen"]
    assert seen["pointed"] >= 16 and seen["fixed"] <= 8 and namespace["pointed_error"] < 3.0
    assert "planned with infoacq's RangeBearingSensor" in out
    assert float(namespace["pointed"].dwell_centre[0, 0]) != 0.0  # it turned
    # One beam, two targets half a turn apart: the plan attends to both.
    seen_each, errors = namespace["seen_each"], namespace["pair_errors"]
    assert min(seen_each) >= 4 and sum(seen_each) >= 15 and max(errors) < 8.0
    assert "two targets, one beam" in out


def test_missing_stone_soup_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    import infoacq.interop

    for name in list(sys.modules):
        if name == "stonesoup" or name.startswith("stonesoup."):
            monkeypatch.setitem(sys.modules, name, None)
    monkeypatch.delitem(sys.modules, "infoacq.interop.stonesoup")
    monkeypatch.delattr(infoacq.interop, "stonesoup", raising=False)
    with pytest.raises(ImportError, match=r'pip install "infoacq\[stonesoup\]"'):
        importlib.import_module("infoacq.interop.stonesoup")


@pytest.mark.slow
def test_importing_infoacq_does_not_import_stone_soup() -> None:
    code = (
        "import sys, infoacq, infoacq.interop, infoacq.planning, infoacq.sim;"
        " assert 'stonesoup' not in sys.modules, 'stonesoup imported'"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


# --------------------------------------------------------------------------- movement actions


def _grid_generator(position: tuple[float, float], **kwargs: Any) -> Any:
    from stonesoup.movable.grid import NStepDirectionalGridMovable
    from stonesoup.platform.base import FixedPlatform
    from stonesoup.types.state import State

    platform = FixedPlatform(
        movement_controller=NStepDirectionalGridMovable(
            states=[State([[position[0]], [position[1]]], timestamp=START)],
            position_mapping=(0, 1),
            **kwargs,
        )
    )
    (generator,) = platform.actions(START + datetime.timedelta(seconds=1))
    return generator


@pytest.mark.parametrize(
    ("position", "kwargs"),
    [
        ((0.0, 0.0), {"n_steps": 2, "step_size": 1, "resolution": 1.0}),
        ((1.5, -2.0), {"n_steps": 3, "step_size": 2, "resolution": 0.5}),
        ((0.0, 0.0), {"n_steps": 1, "step_size": 1, "resolution": 1.0, "action_mapping": (1, 0)}),
        (  # at a corner of the action space: the moves out of it are left out
            (4.0, -4.0),
            {
                "n_steps": 2,
                "step_size": 1,
                "resolution": 1.0,
                "action_space": np.array([[-4.0, 4.0], [-4.0, 4.0]]),
            },
        ),
    ],
)
def test_movement_actions_are_stone_soups_grid_actions(
    position: tuple[float, float], kwargs: dict[str, Any]
) -> None:
    """The grid generator's actions, computed without iterating it, are the actions its
    iteration makes: the same order, target values (bit for bit), generator and end time."""
    generator = _grid_generator(position, **kwargs)
    want = list(generator)
    got = iss.MovementActions.of(generator)
    assert len(got) == len(want)
    np.testing.assert_array_equal(
        got.targets, np.array([np.ravel(a.target_value) for a in want], dtype=float)
    )
    for mine, theirs in zip(got, want, strict=True):
        assert type(mine) is type(theirs)
        assert mine.generator is theirs.generator and mine.end_time == theirs.end_time
        np.testing.assert_array_equal(mine.target_value, theirs.target_value)
        assert type(mine.target_value) is type(theirs.target_value)
    assert got[0] is got[0] and got[-1] is got[len(got) - 1]  # made once, then kept
    assert [a.target_value.tolist() for a in got[1:3]] == [
        a.target_value.tolist() for a in want[1:3]
    ]
    with pytest.raises(IndexError):
        got[len(got)]


def test_movement_actions_of_another_generator_iterate_it() -> None:
    """A generator other than Stone Soup's own grid one (here a subclass, which may iterate
    otherwise) gives the actions of its iteration."""
    from stonesoup.movable.action.move_position_action import (
        NStepDirectionalGridActionGenerator,
    )

    class StayOnly(NStepDirectionalGridActionGenerator):
        def __iter__(self) -> Any:
            yield next(super().__iter__())

    base = _grid_generator((2.0, 3.0), n_steps=1)
    generator = StayOnly(
        owner=base.owner, attribute="position", start_time=None, end_time=base.end_time
    )
    got = iss.MovementActions.of(generator)
    assert len(got) == 1 and got.targets.tolist() == [[2.0, 3.0]]
    assert got[0].generator is generator


@pytest.mark.parametrize("kind", ["max_speed", "circle_sample"])
def test_manager_moves_platforms_of_stone_soups_other_movables(kind: str) -> None:
    """Any position action generator works (iterated): the moves of MaxSpeedActionableMovable
    (ranges x angles) and CircleSampleActionableMovable (random samples) are the controls,
    and the platform moves as plan() says on the same moves."""
    from stonesoup.movable.max_speed import MaxSpeedActionableMovable
    from stonesoup.movable.sample import CircleSampleActionableMovable
    from stonesoup.platform.base import FixedPlatform
    from stonesoup.types.state import State

    np.random.seed(4)  # the circle sampler draws with NumPy's global generator
    start = [State([[0.0], [0.0]], timestamp=START)]
    movable = (
        MaxSpeedActionableMovable(
            states=start, position_mapping=(0, 1), max_speed=2, angle_resolution=np.pi / 2
        )
        if kind == "max_speed"
        else CircleSampleActionableMovable(
            states=start, position_mapping=(0, 1), n_samples=8, maximum_travel=2
        )
    )
    platform = FixedPlatform(movement_controller=movable)
    manager = iss.InfoacqSensorManager(
        platforms={platform}, transition_model=_cv(0.1), method="exhaustive", horizon=2
    )
    y0 = np.array([6.0, 3.0, 0.0, 0.0])
    time = START + datetime.timedelta(seconds=1)
    (config,) = manager.choose_actions({Track([iss.to_gaussian_state(y0, np.eye(4), START)])}, time)
    problem = manager.last_plan.problem
    assert len(problem.robot.moves) == 9 and np.any(np.all(problem.robot.moves == 0.0, axis=1))
    ref = plan(problem, "exhaustive")
    platform.add_actions(config[platform])
    platform.act(time)
    np.testing.assert_allclose(np.ravel(platform.position), ref.states[1], atol=1e-12)
