"""infoacq.interop.stonesoup with Stone Soup's nonlinear measurement models
(``CartesianToBearingRange``, ``Cartesian2DToBearing``): converters to and from infoacq's
planar sensors, the updater against infoacq's own linearised filter step, the sensor, the
manager, and the memory that serves repeated decisions."""

from __future__ import annotations

import datetime
import math
from typing import Any

import numpy as np
import pytest

pytest.importorskip("stonesoup")

from stonesoup.models.measurement.nonlinear import (
    Cartesian2DToBearing,
    CartesianToBearingRange,
    CartesianToElevationBearingRange,
)
from stonesoup.models.transition.linear import (
    CombinedLinearGaussianTransitionModel,
    ConstantVelocity,
)
from stonesoup.predictor.kalman import KalmanPredictor
from stonesoup.types.detection import Detection
from stonesoup.types.groundtruth import GroundTruthState
from stonesoup.types.hypothesis import SingleHypothesis
from stonesoup.types.state import State
from stonesoup.types.track import Track
from stonesoup.updater.kalman import ExtendedKalmanUpdater

from infoacq import ModelError
from infoacq.estimation import FILTERS
from infoacq.interop import stonesoup as iss
from infoacq.interop.stonesoup.convert import _TARGET_CACHE, _TARGET_CACHE_SIZE
from infoacq.models import (
    BearingSensor,
    RangeBearingSensor,
    RangeOnlySensor,
    SpeedHeadingRobot,
    constant_velocity_target,
    simulate_target,
)
from infoacq.planning import PlanningProblem, TrackedTarget
from infoacq.planning.registry import plan
from tests.interop.stonesoup_helpers import START
from tests.interop.stonesoup_helpers import grid_platform as _platform

#: Stone Soup's state [x, vx, y, vy] from infoacq's [p1, p2, v1, v2], written out.
SS_FROM_INFOACQ = [0, 2, 1, 3]


def _cv(q: float) -> Any:
    return CombinedLinearGaussianTransitionModel([ConstantVelocity(q), ConstantVelocity(q)])


def _wrap(a: Any) -> Any:
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def _bearing_range(
    position: Any, heading: float, sigma_bearing: float, sigma_range: float, mapping: Any = (0, 2)
) -> Any:
    return CartesianToBearingRange(
        ndim_state=4,
        mapping=mapping,
        noise_covar=np.diag([sigma_bearing**2, sigma_range**2]),
        translation_offset=np.array(position, dtype=float).reshape(2, 1),
        rotation_offset=np.array([[0.0], [0.0], [heading]]),
    )


def _bearing(position: Any, heading: float, sigma_bearing: float) -> Any:
    return Cartesian2DToBearing(
        ndim_state=4,
        mapping=(0, 2),
        noise_covar=np.array([[sigma_bearing**2]]),
        translation_offset=np.array(position, dtype=float).reshape(2, 1),
        rotation_offset=np.array([[0.0], [0.0], [heading]]),
    )


# --------------------------------------------------------------------------- converters


@pytest.mark.parametrize("heading", [0.0, 0.8, -2.9])
@pytest.mark.parametrize("mapping", [(0, 2), (2, 0)])
@pytest.mark.parametrize("kind", ["bearing_range", "bearing"])
def test_converted_sensor_measures_what_stone_soup_measures(
    kind: str, mapping: tuple[int, int], heading: float, rng: np.random.Generator
) -> None:
    position = rng.normal(0.0, 3.0, 2)
    if kind == "bearing_range":
        model = _bearing_range(position, heading, 0.02, 0.4, mapping)
    else:
        model = Cartesian2DToBearing(
            ndim_state=4,
            mapping=mapping,
            noise_covar=np.array([[0.02**2]]),
            translation_offset=position.reshape(2, 1),
            rotation_offset=np.array([[0.0], [0.0], [heading]]),
        )
    sensor, x = iss.from_nonlinear_model(model)
    assert isinstance(sensor, RangeBearingSensor if kind == "bearing_range" else BearingSensor)
    np.testing.assert_array_equal(x[:2], position)
    assert (len(x) == 3 and x[2] == heading) if heading else len(x) == 2
    for _ in range(20):
        ss = rng.normal(0.0, 8.0, 4)
        z_ss = np.asarray(model.function(State(ss[:, None])), dtype=float).ravel()
        z = sensor.measurement(x, ss[SS_FROM_INFOACQ])
        # Stone Soup stacks (bearing, range), infoacq (range, bearing).
        np.testing.assert_allclose(_wrap(z[-1] - z_ss[0]), 0.0, atol=1e-12)
        if kind == "bearing_range":
            np.testing.assert_allclose(z[0], z_ss[1], rtol=1e-13)
        # The Jacobian: infoacq's analytic one against Stone Soup's numerical one.
        H = np.asarray(model.jacobian(State(ss[:, None])), dtype=float)
        C = sensor.observation_matrix(x, ss[SS_FROM_INFOACQ])
        np.testing.assert_allclose(C[::-1] @ iss.STATE_PERMUTATION, H, atol=1e-6)
    R = sensor.noise_covariance(x, rng.normal(0.0, 8.0, 4))
    np.testing.assert_allclose(R[::-1, ::-1], model.covar(), rtol=1e-12)


def test_stone_soup_model_round_trip() -> None:
    model = _bearing_range([1.5, -2.0], 0.6, 0.01, 0.3)
    back = iss.to_nonlinear_model(*iss.from_nonlinear_model(model))
    assert type(back) is CartesianToBearingRange and tuple(back.mapping) == (0, 2)
    np.testing.assert_array_equal(back.translation_offset, model.translation_offset)
    np.testing.assert_array_equal(back.rotation_offset, model.rotation_offset)
    np.testing.assert_allclose(back.covar(), model.covar(), rtol=1e-12)
    bearing = _bearing([0.0, 3.0], 0.0, 0.05)
    back = iss.to_nonlinear_model(*iss.from_nonlinear_model(bearing))
    assert type(back) is Cartesian2DToBearing
    np.testing.assert_allclose(back.covar(), bearing.covar(), rtol=1e-12)
    np.testing.assert_array_equal(back.rotation_offset, np.zeros((3, 1)))


def test_infoacq_sensor_round_trip_at_a_target(rng: np.random.Generator) -> None:
    sensor = RangeBearingSensor(
        range_sigma0=0.2, range_sigma1=0.05, bearing_sigma0=2.0, bearing_sigma1=0.3
    )
    x, y = np.array([1.0, 2.0]), np.array([6.0, -1.0, 0.5, 0.5])
    model = iss.to_nonlinear_model(sensor, x, y)
    # The noise at the target's distance, reordered to (bearing, range).
    d = math.hypot(5.0, 3.0)
    expected = np.diag([math.radians(2.0 + 0.3 * d) ** 2, (0.2 + 0.05 * d) ** 2])
    np.testing.assert_allclose(model.covar(), expected, rtol=1e-12)
    # Without a target: the noise at zero distance.
    np.testing.assert_allclose(
        iss.to_nonlinear_model(sensor, x).covar(),
        np.diag([math.radians(2.0) ** 2, 0.2**2]),
        rtol=1e-12,
    )
    back, x_back = iss.from_nonlinear_model(model)
    np.testing.assert_array_equal(x_back, x)
    for _ in range(10):
        target = rng.normal(0.0, 5.0, 4)
        np.testing.assert_allclose(
            back.measurement(x_back, target), sensor.measurement(x, target), atol=1e-12
        )
        np.testing.assert_allclose(
            back.observation_matrix(x_back, target),
            sensor.observation_matrix(x, target),
            atol=1e-12,
        )
    np.testing.assert_allclose(back.noise_covariance(x, y), sensor.noise_covariance(x, y))


def test_converted_sensor_takes_further_fields() -> None:
    sensor, _ = iss.from_nonlinear_model(_bearing_range([0, 0], 0.0, 0.01, 0.1), max_range=30.0)
    assert sensor.max_range == 30.0
    assert sensor.min_range == iss.UNLIMITED_RANGE["min_range"]
    assert not sensor.detects(np.zeros(2), np.array([31.0, 0.0, 0.0, 0.0]))


def test_a_heading_becomes_the_rotation_offset() -> None:
    sensor = BearingSensor(robot_heading=2, field_of_view=360.0)
    model = iss.to_nonlinear_model(sensor, np.array([1.0, 1.0, 0.4]))
    np.testing.assert_array_equal(np.ravel(model.rotation_offset), [0.0, 0.0, 0.4])
    truth = np.array([4.0, 5.0, 0.0, 0.0])  # infoacq order: at (4, 5)
    z_ss = float(model.function(State(truth[SS_FROM_INFOACQ][:, None]))[0, 0])
    assert z_ss == pytest.approx(math.atan2(4.0, 3.0) - 0.4, abs=1e-12)


def test_converters_refuse_what_does_not_map() -> None:
    with pytest.raises(ModelError, match="Stone Soup has no planar range-only model"):
        iss.to_nonlinear_model(RangeOnlySensor(), np.zeros(2))
    correlated = CartesianToBearingRange(
        ndim_state=4, mapping=(0, 2), noise_covar=np.array([[0.1, 0.01], [0.01, 0.2]])
    )
    with pytest.raises(ModelError, match="noise_covar must be diagonal"):
        iss.from_nonlinear_model(correlated)
    tilted = CartesianToBearingRange(
        ndim_state=4,
        mapping=(0, 2),
        noise_covar=np.eye(2),
        rotation_offset=np.array([[0.1], [0.0], [0.0]]),
    )
    with pytest.raises(ModelError, match="vertical axis only"):
        iss.from_nonlinear_model(tilted)
    spatial = CartesianToElevationBearingRange(
        ndim_state=6, mapping=(0, 2, 4), noise_covar=np.eye(3)
    )
    with pytest.raises(ModelError, match="CartesianToElevationBearingRange has no infoacq"):
        iss.from_nonlinear_model(spatial)
    with pytest.raises(ModelError, match="robot_heading come"):
        iss.from_nonlinear_model(_bearing([0, 0], 0.0, 0.1), robot_heading=2)
    with pytest.raises(ModelError, match="ndim_state=4"):
        iss.from_nonlinear_model(
            CartesianToBearingRange(ndim_state=6, mapping=(0, 3), noise_covar=np.eye(2))
        )


# --------------------------------------------------------------------------- the updater


def _poses(rng: np.random.Generator, T: int) -> np.ndarray:
    """A sensor that moves and turns: ``(T, 3)`` poses ``[px, py, θ]``."""
    path = np.cumsum(rng.normal(0.0, 0.5, (T, 2)), axis=0) - np.array([6.0, 0.0])
    return np.column_stack([path, rng.uniform(-np.pi, np.pi, T)])


def _nonlinear_run(
    kind: str, name: str, predictor_type: Any, rng: np.random.Generator, T: int = 40
) -> None:
    """Stone Soup's loop with nonlinear detections against infoacq's own linearised steps
    (``C(x, ŷ⁻)``, ``z̃ = wrap(z − h(ŷ⁻)) + C ŷ⁻`` at ``ŷ⁻ = A ŷ``), under arbitrary inputs."""
    tau, sigma_b, sigma_r = 1.0, 0.02, 0.3
    target = constant_velocity_target(tau, 0.1)
    inputs = np.cumsum(rng.normal(0.0, 0.3, (T, 2)), axis=0) + rng.choice([-1.0, 1.0], (T, 2))
    truth = simulate_target(target, np.array([0.0, 0.0, 1.0, -0.5]), inputs, rng)
    poses = _poses(rng, T)
    # infoacq's reference sensor, built here (not by the converter).
    if kind == "bearing_range":
        ref_sensor: Any = RangeBearingSensor(
            range_sigma0=sigma_r,
            range_sigma1=0.0,
            bearing_sigma0=math.degrees(sigma_b),
            bearing_sigma1=0.0,
            robot_heading=2,
        )
        R = np.diag([sigma_r**2, sigma_b**2])
    else:
        ref_sensor = BearingSensor(
            bearing_sigma0=math.degrees(sigma_b), bearing_sigma1=0.0, robot_heading=2
        )
        R = np.array([[sigma_b**2]])
    y0, S0 = np.array([0.5, -0.5, 1.0, -1.0]), 2.0 * np.eye(4)
    flt = FILTERS[name].make_filter(target)
    y, S = y0, S0
    A = target.A
    predictor = predictor_type(iss.to_transition_model(target)[0])
    updater = iss.UnknownInputUpdater(measurement_model=None, filter=name)
    track = Track([iss.to_gaussian_state(y0, S0, START)])
    for t in range(T):
        x = poses[t]
        z = ref_sensor.measurement(x, truth[t + 1]) + rng.multivariate_normal(np.zeros(len(R)), R)
        # infoacq's step.
        y_pred = A @ y
        C = ref_sensor.observation_matrix(x, y_pred)
        ref = flt.step(y, S, ref_sensor.linearized_measurement(x, y_pred, z), C, R)
        y, S = ref.state, ref.covariance
        # Stone Soup's loop, with the detection in its own order (bearing first).
        if kind == "bearing_range":
            mm = _bearing_range(x[:2], x[2], sigma_b, sigma_r)
            z_ss = np.array([z[1], z[0]])
        else:
            mm, z_ss = _bearing(x[:2], x[2], sigma_b), z
        time = START + (t + 1) * datetime.timedelta(seconds=tau)
        detection = Detection(z_ss[:, None], timestamp=time, measurement_model=mm)
        prediction = predictor.predict(track[-1], timestamp=time)
        track.append(updater.update(SingleHypothesis(prediction, detection)))
        mean, cov = iss.from_gaussian_state(track[-1])
        np.testing.assert_allclose(mean, ref.state, rtol=0, atol=1e-12)
        np.testing.assert_allclose(cov, ref.covariance, rtol=0, atol=1e-12)
        meta = track[-1].metadata
        np.testing.assert_allclose(meta["input_estimate"], ref.input_estimate, atol=1e-12)
        np.testing.assert_allclose(meta["input_covariance"], ref.input_covariance, atol=1e-12)


@pytest.mark.parametrize("predictor_type", [iss.UnknownInputPredictor, KalmanPredictor])
@pytest.mark.parametrize("name", ["uif", "kalman"])
def test_updater_equals_infoacqs_linearised_step_with_bearing_range(
    name: str, predictor_type: Any, rng: np.random.Generator
) -> None:
    _nonlinear_run("bearing_range", name, predictor_type, rng)


def test_kalman_updater_with_bearings_only_equals_infoacqs_step(rng: np.random.Generator) -> None:
    _nonlinear_run("bearing", "kalman", iss.UnknownInputPredictor, rng)


def test_kalman_path_is_stone_soups_extended_kalman_filter(rng: np.random.Generator) -> None:
    """With the Kalman filter the step is the EKF; Stone Soup's differs only by its
    numerical Jacobian."""
    model = _cv(0.1)
    start = iss.to_gaussian_state(np.array([3.0, 4.0, 0.5, -0.2]), np.eye(4), START)
    ours, theirs = Track([start]), Track([start])
    predictor = iss.UnknownInputPredictor(model)
    updater = iss.UnknownInputUpdater(measurement_model=None, filter="kalman")
    ss_predictor, ss_updater = KalmanPredictor(model), ExtendedKalmanUpdater(None)
    for t, pose in enumerate(_poses(rng, 20)):
        time = START + (t + 1) * datetime.timedelta(seconds=1)
        mm = _bearing_range(pose[:2], pose[2], 0.02, 0.3)
        truth = State(np.array([[3.0 + 0.5 * t], [0.5], [4.0 - 0.2 * t], [-0.2]]))
        z = mm.function(truth, noise=True, random_state=np.random.RandomState(t))
        detection = Detection(z, timestamp=time, measurement_model=mm)
        ours.append(updater.update(SingleHypothesis(predictor.predict(ours[-1], time), detection)))
        prediction = ss_predictor.predict(theirs[-1], timestamp=time)
        theirs.append(ss_updater.update(SingleHypothesis(prediction, detection)))
        np.testing.assert_allclose(ours[-1].state_vector, theirs[-1].state_vector, atol=1e-5)
        np.testing.assert_allclose(ours[-1].covar, theirs[-1].covar, atol=1e-5)
    # predict_measurement is Stone Soup's EKF's (works on nonlinear models).
    prediction = predictor.predict(ours[-1], START + datetime.timedelta(seconds=30))
    assert updater.predict_measurement(prediction, mm).state_vector.shape == (2, 1)


def test_bearing_only_with_the_unknown_input_filter_says_why_and_what_to_use() -> None:
    predictor = iss.UnknownInputPredictor(_cv(0.1))
    updater = iss.UnknownInputUpdater(measurement_model=None, filter="uif")
    prior = iss.to_gaussian_state(np.array([3.0, 4.0, 0.0, 0.0]), np.eye(4), START)
    time = START + datetime.timedelta(seconds=1)
    detection = Detection([[0.9]], timestamp=time, measurement_model=_bearing([0, 0], 0, 0.02))
    with pytest.raises(ModelError) as info:
        updater.update(SingleHypothesis(predictor.predict(prior, time), detection))
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith("UnknownInputUpdater(filter='uif') cannot use Cartesian2DToBearing")
    assert "rank(C G) < n_d = 2" in message and "sensor type 'bearing'" in message
    assert '"kalman"' in message


# --------------------------------------------------------------------------- sensor, manager


def test_sensor_with_a_range_bearing_model_attaches_stone_soups_model() -> None:
    model = RangeBearingSensor(
        range_sigma0=0.1, range_sigma1=0.02, bearing_sigma0=1.0, bearing_sigma1=0.1
    )
    platform = _platform((1.0, 2.0))
    sensor = iss.InfoacqSensor(model=model, seed=3)
    platform.add_sensor(sensor)
    truth = GroundTruthState([[4.0], [1.0], [6.0], [0.0]], timestamp=START)
    (detection,) = sensor.measure({truth}, noise=False)
    mm = detection.measurement_model
    assert isinstance(mm, CartesianToBearingRange)
    np.testing.assert_array_equal(np.ravel(mm.translation_offset), [1.0, 2.0])
    np.testing.assert_allclose(
        np.asarray(detection.state_vector, dtype=float).ravel(),
        [math.atan2(4.0, 3.0), 5.0],
        atol=1e-12,
    )
    expected = np.diag([math.radians(1.0 + 0.1 * 5.0) ** 2, (0.1 + 0.02 * 5.0) ** 2])
    np.testing.assert_allclose(mm.covar(), expected, rtol=1e-12)
    assert isinstance(sensor.measurement_model, CartesianToBearingRange)


@pytest.mark.parametrize(("method", "horizon"), [("exhaustive", 2), ("rvi", 3)])
def test_manager_plans_with_a_range_bearing_sensor(method: str, horizon: int) -> None:
    sensor = RangeBearingSensor(
        range_sigma0=0.2, range_sigma1=0.05, bearing_sigma0=2.0, bearing_sigma1=0.5
    )
    options = {"epsilon": 0.1, "delta": 1.0} if method == "rvi" else {}
    platform = _platform((1.0, -2.0))
    manager = iss.InfoacqSensorManager(
        platforms={platform},
        transition_model=_cv(0.1),
        sensor_model=sensor,
        method=method,
        horizon=horizon,
        filter="uif",
        options=options,
    )
    y0, S0 = np.array([6.0, 3.0, -1.0, 0.5]), np.diag([4.0, 1.0, 2.0, 3.0])
    track = Track([iss.to_gaussian_state(y0, S0, START)])
    (config,) = manager.choose_actions({track}, START + datetime.timedelta(seconds=1))
    ((_, actions),) = config.items()
    problem = PlanningProblem(
        robot=SpeedHeadingRobot(),
        x0=np.array([1.0, -2.0, 0.0, 0.0]),
        sensor=sensor,
        targets=[TrackedTarget(constant_velocity_target(1.0, 0.1), y0, S0)],
        horizon=horizon,
        filter="uif",
    )
    ref = plan(problem, method, **options)
    np.testing.assert_allclose(np.ravel(actions[0].target_value), ref.states[1, :2], atol=1e-12)
    assert manager.last_plan is not None
    assert manager.last_plan.reward == pytest.approx(-ref.cost, rel=1e-12)


def test_manager_with_bearings_only_needs_a_filter_without_the_rank_condition() -> None:
    track = Track([iss.to_gaussian_state(np.array([6.0, 3.0, 0.0, 0.0]), np.eye(4), START)])
    time = START + datetime.timedelta(seconds=1)

    def manager(name: str) -> Any:
        return iss.InfoacqSensorManager(
            platforms={_platform((0.0, 0.0))},
            transition_model=_cv(0.1),
            sensor_model=BearingSensor(),
            method="greedy",
            filter=name,
        )

    with pytest.raises(ModelError, match=r"rank\(C G\) < n_d = 2.*\"kalman\""):
        manager("uif").choose_actions({track}, time)
    (config,) = manager("kalman").choose_actions({track}, time)
    assert len(config) == 1


# --------------------------------------------------------------------------- memory


def test_targets_are_kept_per_intensities_and_interval() -> None:
    a = iss.from_transition_model(_cv(0.1), datetime.timedelta(seconds=1))
    assert iss.from_transition_model(_cv(0.1), 1.0) is a
    assert iss.from_transition_model(_cv(0.2), 1.0) is not a
    assert iss.from_transition_model(_cv(0.1), 2.0) is not a

    class Faster(ConstantVelocity):
        def matrix(self, time_interval: datetime.timedelta, **kwargs: Any) -> Any:
            return 2.0 * super().matrix(time_interval, **kwargs)

    other = iss.from_transition_model(
        CombinedLinearGaussianTransitionModel([Faster(0.1), Faster(0.1)]), 1.0
    )
    np.testing.assert_array_equal(other.A, 2.0 * a.A)  # a subclass is not taken for its base
    for seconds in range(1, 60):  # the memory is bounded
        iss.from_transition_model(_cv(0.1), float(seconds))
    assert len(_TARGET_CACHE) <= _TARGET_CACHE_SIZE


def test_grid_moves_are_equal_by_value_and_one_object_per_move_set() -> None:
    moves = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, -1.0]])
    assert iss.GridMoves(moves) == iss.GridMoves(moves.copy())
    assert hash(iss.GridMoves(moves)) == hash(iss.GridMoves(moves.copy()))
    assert iss.GridMoves(moves) != iss.GridMoves(moves[:2])
    assert iss.grid_moves(moves) is iss.grid_moves(moves.copy())
    signed = moves.copy()
    signed[0] = [-0.0, -0.0]  # the same move
    assert iss.grid_moves(signed) is iss.grid_moves(moves)


def test_repeated_decisions_plan_the_same() -> None:
    sensor = RangeBearingSensor()
    manager = iss.InfoacqSensorManager(
        platforms={_platform((0.0, 0.0))},
        transition_model=_cv(0.1),
        sensor_model=sensor,
        method="rvi",
        horizon=4,
        options={"epsilon": 0.1, "delta": 1.0},
    )
    track = Track([iss.to_gaussian_state(np.array([5.0, 2.0, 0.0, 0.5]), np.eye(4), START)])
    time = START + datetime.timedelta(seconds=1)
    reports = []
    for _ in range(3):
        manager.choose_actions({track}, time)
        assert manager.last_plan is not None
        reports.append(manager.last_plan)
    first = reports[0]
    for report in reports[1:]:
        np.testing.assert_array_equal(report.plan.controls, first.plan.controls)
        assert report.reward == first.reward and report.lower_bound == first.lower_bound
    fresh = plan(first.problem, "rvi", execution=first.execution, epsilon=0.1, delta=1.0)
    np.testing.assert_array_equal(fresh.controls, first.plan.controls)
    assert -fresh.cost == first.reward
