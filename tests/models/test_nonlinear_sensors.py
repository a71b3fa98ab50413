"""The range-only, bearing and range-bearing sensors, and the field of view and occlusion of
every sensor, against independent references (finite differences, per-pair brute force,
Monte Carlo) (``docs/guide/sensors.md``)."""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np
import pytest
from scipy.stats import chi2

from infoacq.errors import ConfigError, ModelError
from infoacq.estimation import KalmanFilter, UnknownInputFilter
from infoacq.estimation.uif import uif_covariance_covariance_form
from infoacq.models import RangeSensor, SpeedHeadingRobot, constant_velocity_target
from infoacq.models.bearing_sensor import BearingSensor
from infoacq.models.planar_sensor import PlanarSensor
from infoacq.models.range_bearing_sensor import RangeBearingSensor
from infoacq.models.range_only_sensor import RangeOnlySensor
from infoacq.models.registry import SENSORS
from infoacq.models.sensor_protocol import InformationCeiling, ScalarNoise, SensorModel
from infoacq.planning import PlanningProblem, TrackedTarget, plan
from infoacq.sim.scenario import builtin_scenario, scenario_from_dict
from infoacq.sim.world import build_world, check_runnable, sensor_model

PLANAR = (RangeOnlySensor, BearingSensor, RangeBearingSensor)
HEADING = 2  # robot states (p1, p2, θ) in these tests


class DiscWall:
    """Test double of an obstacle map: one disc obstacle; ``visible(a, b)`` is true where
    the segment a→b stays outside the disc (closest-point formula)."""

    def __init__(self, center: tuple[float, float], radius: float) -> None:
        self.center, self.radius = np.asarray(center, dtype=np.float64), radius

    def visible(self, a: Any, b: Any) -> np.ndarray:
        a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
        ab, ac = b - a, self.center - a
        t = np.clip(np.sum(ac * ab, -1) / np.maximum(np.sum(ab * ab, -1), 1e-300), 0.0, 1.0)
        closest = a + t[..., None] * ab
        return np.asarray(np.linalg.norm(closest - self.center, axis=-1) > self.radius)


def _states(rng: np.random.Generator, n: int, spread: float = 8.0) -> np.ndarray:
    """Robot states (p1, p2, θ)."""
    return np.column_stack([rng.uniform(-spread, spread, (n, 2)), rng.uniform(-4, 4, n)])


def _targets(rng: np.random.Generator, n: int, spread: float = 12.0) -> np.ndarray:
    return np.column_stack([rng.uniform(-spread, spread, (n, 2)), rng.normal(size=(n, 2))])


def _wrap(a: float) -> float:
    """Independent wrap to (-π, π] with math.remainder (ties: +π)."""
    w = math.remainder(a, 2.0 * math.pi)
    return math.pi if w == -math.pi else w


# --------------------------------------------------------------------------- h and C


@pytest.mark.parametrize("cls", PLANAR)
@pytest.mark.parametrize("heading", [None, HEADING])
def test_jacobian_matches_central_differences_also_across_pi(cls: type, heading: Any) -> None:
    rng = np.random.default_rng(1)
    sensor = cls(robot_heading=heading, min_range=0.1)
    x = _states(rng, 40)
    y = _targets(rng, 40)
    # Targets just either side of the robot's backward direction: bearing ≈ ±π.
    back = (x[:20, 2] if heading is not None else np.zeros(20)) + math.pi
    dist = rng.uniform(1.0, 10.0, 20)
    side = np.where(np.arange(20) % 2 == 0, 1e-7, -1e-7)
    y[:20, 0] = x[:20, 0] + dist * np.cos(back + side)
    y[:20, 1] = x[:20, 1] + dist * np.sin(back + side)
    h = 1e-6
    C = sensor.observation_matrix(x, y)
    assert C.shape == (40, sensor.n_z, 4)
    for j in range(4):
        e = np.zeros(4)
        e[j] = h
        diff = sensor.measurement(x, y + e) - sensor.measurement(x, y - e)
        if "bearing" in sensor.components:
            i = sensor.components.index("bearing")
            diff[:, i] = [_wrap(v) for v in diff[:, i]]
        np.testing.assert_allclose(C[..., j], diff / (2 * h), rtol=1e-5, atol=1e-7)


@pytest.mark.parametrize("cls", PLANAR)
def test_measurement_against_per_pair_formulas(cls: type) -> None:
    rng = np.random.default_rng(2)
    sensor = cls(robot_heading=HEADING)
    x, y = _states(rng, 30), _targets(rng, 30)
    z = sensor.measurement(x, y)
    for k in range(30):
        dx, dy = y[k, 0] - x[k, 0], y[k, 1] - x[k, 1]
        expect = {"range": math.hypot(dx, dy), "bearing": _wrap(math.atan2(dy, dx) - x[k, 2])}
        assert z[k] == pytest.approx([expect[c] for c in sensor.components], abs=1e-12)
        if "bearing" in sensor.components:
            assert -math.pi < z[k][-1] <= math.pi


@pytest.mark.parametrize("cls", [BearingSensor, RangeBearingSensor])
def test_linearized_measurement_wraps_a_reading_across_pi(cls: type) -> None:
    sensor = cls()  # absolute bearing
    x = np.zeros(3)
    y_ref = np.array([-5.0, 1e-3, 0.0, 0.0])  # bearing just below +π
    z = sensor.measurement(x, y_ref)
    i = sensor.components.index("bearing")
    assert z[i] > 3.14
    z_across = np.array(z)
    z_across[i] = -math.pi + 1e-3  # a reading just across ±π, about 1.2e-3 rad away
    lin = sensor.linearized_measurement(x, y_ref, z_across)
    innovation = lin - sensor.observation_matrix(x, y_ref) @ y_ref
    expected = _wrap(z_across[i] - z[i])
    assert abs(expected) < 2e-3
    assert innovation[i] == pytest.approx(expected, abs=1e-12)
    # Batched: (S, 1, n_x) robots against (K, n_y) targets.
    xs, ys = np.zeros((3, 1, 3)), np.tile(y_ref, (5, 1))
    zs = np.broadcast_to(z_across, (3, 5, sensor.n_z))
    assert sensor.linearized_measurement(xs, ys, zs).shape == (3, 5, sensor.n_z)


def test_bearing_is_relative_to_the_heading_and_absolute_without_one() -> None:
    x = np.array([0.0, 0.0, math.pi / 2])
    y = np.array([0.0, 3.0, 0.0, 0.0])
    assert BearingSensor(robot_heading=HEADING).measurement(x, y)[0] == pytest.approx(0.0)
    assert BearingSensor().measurement(x, y)[0] == pytest.approx(math.pi / 2)


# --------------------------------------------------------------------------- detection


def _brute_detects(sensor: Any, x: np.ndarray, y: np.ndarray, wall: DiscWall | None) -> bool:
    dx, dy = y[0] - x[0], y[1] - x[1]
    d = math.hypot(dx, dy)
    near = getattr(sensor, "min_range", 0.0)
    if not near <= d <= sensor.max_range:
        return False
    fov = sensor.field_of_view
    off = math.degrees(_wrap(math.atan2(dy, dx) - x[2]))
    if fov < 360 and abs(off) > fov / 2:
        return False
    if wall is not None:  # dense sampling of the segment against the disc
        t = np.linspace(0.0, 1.0, 4001)
        pts = x[:2] + t[:, None] * np.array([dx, dy])
        if np.any(np.linalg.norm(pts - wall.center, axis=1) <= wall.radius):
            return False
    return True


@pytest.mark.parametrize("cls", [*PLANAR, RangeSensor])
@pytest.mark.parametrize("fov", [360.0, 90.0, 200.0])
@pytest.mark.parametrize("walled", [False, True])
@pytest.mark.slow
def test_detects_matches_a_brute_force_check(cls: type, fov: float, walled: bool) -> None:
    rng = np.random.default_rng(3)
    wall = DiscWall((1.0, 2.0), 2.5) if walled else None
    kwargs: dict[str, Any] = {"max_range": 9.0, "field_of_view": fov, "robot_heading": HEADING}
    if cls is RangeSensor:
        kwargs["observation"] = np.eye(4)
    else:
        kwargs["min_range"] = 1.5
    sensor = cls(**kwargs, occlusion=wall)
    x = _states(rng, 25)
    y = _targets(rng, 60)
    hit = sensor.detects(x[:, None, :], y[None, :, :])
    assert hit.shape == (25, 60)
    brute = np.array([[_brute_detects(sensor, a, b, wall) for b in y] for a in x])
    assert 0 < brute.sum() < brute.size
    np.testing.assert_array_equal(hit, brute)
    # The planners' model of a miss: R is the miss variance where not detected.
    R = sensor.noise_covariance(x[:, None, :], y[None, :, :])
    miss = R[..., 0, 0] == sensor.out_of_range_variance
    np.testing.assert_array_equal(miss, ~brute)


@pytest.mark.parametrize("cls", [*PLANAR, RangeSensor])
def test_detected_state_is_detected_and_keeps_detected_states(cls: type) -> None:
    rng = np.random.default_rng(4)
    wall = DiscWall((2.0, -1.0), 1.5)
    extra = {} if cls is RangeSensor else {"min_range": 1.0}
    sensor = cls(max_range=8.0, field_of_view=120.0, robot_heading=HEADING, occlusion=wall, **extra)
    x = _states(rng, 200, spread=3.0)
    inside = np.linalg.norm(x[:, :2] - wall.center, axis=1) <= wall.radius
    x, y = x[~inside], _targets(rng, 200)[~inside]
    moved = sensor.detected_state(x, y)
    before, after = sensor.detects(x, y), sensor.detects(x, moved)
    np.testing.assert_array_equal(moved[before], y[before])
    np.testing.assert_array_equal(moved[:, 2:], y[:, 2:])
    # A target hidden nearer than min_range on its ray has no detected state; all others do.
    assert after.mean() > 0.9
    for k in np.flatnonzero(~after):
        d = np.linalg.norm(moved[k, :2] - x[k, :2])
        assert not wall.visible(x[k, :2], moved[k, :2]) or d < sensor.view.min_range
    # One state (the closed loop's case) gives the same as the batch.
    for k in range(5):
        np.testing.assert_array_equal(sensor.detected_state(x[k], y[k]), moved[k])


def test_detected_state_projects_radially_and_into_the_sector() -> None:
    sensor = RangeBearingSensor(max_range=5.0, min_range=1.0, field_of_view=90.0, robot_heading=2)
    x = np.array([0.0, 0.0, 0.0])
    far = sensor.detected_state(x, np.array([10.0, 0.0, 1.0, 2.0]))
    assert far[:2] == pytest.approx([5.0, 0.0], rel=1e-8) and far[2:].tolist() == [1.0, 2.0]
    near = sensor.detected_state(x, np.array([0.5, 0.0, 0.0, 0.0]))
    assert near[:2] == pytest.approx([1.0, 0.0], rel=1e-8)
    aside = sensor.detected_state(x, np.array([0.0, 3.0, 0.0, 0.0]))  # 90° off, edge at 45°
    assert np.hypot(*aside[:2]) == pytest.approx(3.0)
    assert math.degrees(math.atan2(aside[1], aside[0])) == pytest.approx(45.0, abs=1e-6)
    assert sensor.detects(x, far) and sensor.detects(x, near) and sensor.detects(x, aside)


# --------------------------------------------------------------------------- validation


@pytest.mark.parametrize("cls", [*PLANAR, RangeSensor])
@pytest.mark.parametrize("fov", [0.0, -10.0, 360.5, float("nan"), "wide"])
def test_field_of_view_outside_0_360_is_refused(cls: type, fov: Any) -> None:
    with pytest.raises(ModelError, match=r"^sensor\.field_of_view must be in \(0, 360\]"):
        cls(field_of_view=fov, robot_heading=HEADING)


@pytest.mark.parametrize("cls", [*PLANAR, RangeSensor])
def test_a_field_of_view_below_360_needs_a_robot_heading(cls: type) -> None:
    with pytest.raises(ModelError, match=r"field_of_view = 90 < 360.*heading.*se2") as info:
        cls(field_of_view=90.0)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"min_range": 0.0}, r"^sensor\.min_range must be > 0 for a sensor measuring bearing"),
        ({"min_range": 30.0}, r"^sensor\.min_range must be below max_range"),
        ({"bearing_sigma0": 0.0}, r"^sensor\.bearing_sigma0 must be finite and > 0"),
        ({"range_sigma1": -1.0}, r"^sensor\.range_sigma1 must be finite and >= 0"),
        ({"out_of_range_variance": 0.01}, r"^sensor\.out_of_range_variance must be at least"),
        ({"occlusion": object()}, r"^sensor\.occlusion must be None or an object with visible"),
        ({"robot_heading": -1}, r"^sensor\.robot_heading must be None or the non-negative"),
    ],
)
def test_bad_sensor_values_get_one_line_errors(kwargs: dict[str, Any], message: str) -> None:
    with pytest.raises(ModelError, match=message):
        RangeBearingSensor(**kwargs)


def test_range_only_accepts_min_range_zero_and_stays_finite_at_the_robot() -> None:
    sensor = RangeOnlySensor(min_range=0.0)
    x, y = np.zeros(3), np.zeros(4)
    assert sensor.detects(x, y)
    assert np.all(np.isfinite(sensor.observation_matrix(x, y)))
    assert np.all(np.isfinite(sensor.information_ceiling(y)))


def test_scenario_field_of_view_key_is_checked_with_its_path() -> None:
    d = builtin_scenario("small").to_dict()
    d["sensor"]["field_of_view"] = 400.0
    with pytest.raises(ConfigError, match=r"^sensor\.field_of_view: must be"):
        scenario_from_dict(d)
    d["sensor"]["field_of_view"] = 90.0  # the paper's robot has no heading
    with pytest.raises(ConfigError, match=r"^sensor\.field_of_view: .*se2"):
        scenario_from_dict(d)


# --------------------------------------------------------------------------- noise and ceiling


@pytest.mark.parametrize("cls", PLANAR)
def test_information_ceiling_bounds_every_robot_state(cls: type) -> None:
    rng = np.random.default_rng(5)
    noise = {"range_sigma1": 0.05} if "range" in cls.components else {"bearing_sigma1": 0.3}
    sensor = cls(min_range=0.5, max_range=15.0, robot_heading=HEADING, **noise)
    assert isinstance(sensor, InformationCeiling)
    y = _targets(rng, 50, spread=5.0)
    x = _states(rng, 400, spread=12.0)
    x[:50, :2] = y[:50, :2] + rng.normal(scale=0.3, size=(50, 2))  # at and below min_range
    x[50, :2] = y[0, :2]  # on the target
    C = sensor.observation_matrix(x[:, None], y[None])
    R = sensor.noise_covariance(x[:, None], y[None])
    J = np.swapaxes(C, -1, -2) @ np.linalg.solve(R, C)
    H = sensor.information_ceiling(y)
    gap = np.linalg.eigvalsh(H[None] - J)
    assert gap.min() >= -1e-9 * np.abs(H).max()
    # The ceiling is attained: at d = min_range the largest information equals it.
    assert np.linalg.eigvalsh(J).max() == pytest.approx(H.max(), rel=0.2)


@pytest.mark.parametrize("cls", [RangeOnlySensor, BearingSensor])
def test_one_component_sensors_have_exact_scalar_noise(cls: type) -> None:
    rng = np.random.default_rng(6)
    sensor = cls(robot_heading=HEADING, field_of_view=180.0)
    assert isinstance(sensor, ScalarNoise)
    x, y = _states(rng, 30)[:, None], _targets(rng, 40)[None]
    R = sensor.noise_covariance(x, y)
    np.testing.assert_array_equal(R, sensor.variance(x, y)[..., None, None] * sensor.noise_shape)
    sigma = sensor._sigmas(np.linalg.norm(y[..., :2] - x[..., :2], axis=-1))[..., 0]
    hit = sensor.detects(x, y)
    np.testing.assert_allclose(sensor.variance(x, y)[hit], (sigma**2)[hit], rtol=1e-15)
    assert not isinstance(RangeBearingSensor(), ScalarNoise)


def test_noise_grows_with_distance_per_component_in_model_units() -> None:
    sensor = RangeBearingSensor(
        range_sigma0=0.2, range_sigma1=0.1, bearing_sigma0=2.0, bearing_sigma1=0.5
    )
    R = sensor.noise_covariance(np.zeros(3), np.array([4.0, 0.0, 0.0, 0.0]))
    assert R[0, 0] == pytest.approx((0.2 + 0.4) ** 2)
    assert R[1, 1] == pytest.approx(math.radians(2.0 + 2.0) ** 2)
    assert R[0, 1] == R[1, 0] == 0.0


def test_sensors_are_registered_and_implement_the_protocol() -> None:
    assert SENSORS["range_only"] is RangeOnlySensor
    assert SENSORS["bearing"] is BearingSensor
    assert SENSORS["range_bearing"] is RangeBearingSensor
    for cls in PLANAR:
        assert isinstance(cls(), SensorModel) and issubclass(cls, PlanarSensor)


# --------------------------------------------------------------------------- filters (NEES)


def _nees_run(
    sensor: Any,
    filt: Any,
    d_scale: float,
    runs: int,
    steps: int,
    radius: float = 15.0,
    block: slice = slice(None),
) -> np.ndarray:
    """Per-step NEES sums over ``runs`` Monte-Carlo runs of a linearised filter; the robot
    circles the target area (radius 15, so the target stays well beyond min_range), the truth
    moves with input ``d_scale · (sin, cos)``."""
    rng = np.random.default_rng(7)
    target = filt.target
    A, G, Q = target.matrices(0)
    Sigma0 = np.diag([0.5, 0.5, 0.02, 0.02])
    y_hat = np.tile([1.0, 0.5, 0.1, -0.1], (runs, 1))
    y = y_hat + rng.multivariate_normal(np.zeros(4), Sigma0, runs)
    S = np.tile(Sigma0, (runs, 1, 1))
    nees = np.zeros(steps)
    for k in range(steps):
        d = d_scale * np.array([math.sin(0.3 * k), math.cos(0.2 * k)])
        y = y @ A.T + d @ G.T + rng.multivariate_normal(np.zeros(4), Q, runs)
        x = np.tile([radius * math.cos(0.4 * k), radius * math.sin(0.4 * k), 0.4 * k], (runs, 1))
        R_true = sensor.noise_covariance(x, y)
        noise = np.einsum(
            "rij,rj->ri", np.linalg.cholesky(R_true), rng.standard_normal((runs, sensor.n_z))
        )
        z = sensor.measurement(x, y) + noise
        y_pred = y_hat @ A.T
        C = sensor.observation_matrix(x, y_pred)
        R = sensor.noise_covariance(x, y_pred)
        step = filt.update(y_hat, S, sensor.linearized_measurement(x, y_pred, z), C, R, k)
        y_hat, S = step.state, step.covariance
        e = (y - y_hat)[:, block]
        P = S[:, block, block]
        nees[k] = float(np.einsum("ri,rij,rj->", e, np.linalg.inv(P), e))
    return nees


FAR_RANGE_BEARING = RangeBearingSensor(
    max_range=1000.0, range_sigma0=0.3, range_sigma1=0.0, bearing_sigma0=0.2, bearing_sigma1=0.0
)


@pytest.mark.parametrize(
    ("name", "sensor", "filter_cls", "d_scale", "radius", "checkpoints"),
    [
        (
            "range_bearing/kalman",
            RangeBearingSensor(max_range=50.0),
            KalmanFilter,
            0.0,
            15.0,
            (4, 9, 14, 19),
        ),
        ("bearing/kalman", BearingSensor(max_range=50.0), KalmanFilter, 0.0, 15.0, (3, 7, 10, 14)),
        ("range_bearing/uif", FAR_RANGE_BEARING, UnknownInputFilter, 0.2, 200.0, (1, 2, 4)),
    ],
)
def test_linearised_filters_are_consistent_by_nees(
    name: str,
    sensor: Any,
    filter_cls: type,
    d_scale: float,
    radius: float,
    checkpoints: tuple[int, ...],
) -> None:
    """NEES summed over 300 runs at each checkpoint lies in its two-sided 99% χ²(4·300)
    interval, at moderate noise (σ_ρ ≈ 0.1–0.3 m, σ_β ≈ 0.2–2.5°).

    The unknown-input filter is checked over its first steps only: with a position-like
    sensor and an arbitrary input its velocity error is a random walk (next test), so its
    linearisation point drifts and the linearised filter loses consistency later.
    """
    filt = filter_cls(constant_velocity_target(1.0, 0.01))
    runs = 300
    nees = _nees_run(sensor, filt, d_scale, runs, max(checkpoints) + 1, radius=radius)
    lo, hi = chi2.ppf([0.005, 0.995], 4 * runs)
    for k in checkpoints:
        assert lo <= nees[k] <= hi, (name, k, nees[k] / runs)


def test_uif_velocity_variance_grows_without_bound_with_position_only_sensing() -> None:
    """The limit behind the previous test: with ``C = [I 0]`` (what range-bearing sees, up to
    an invertible 2×2 factor that cancels in ``(C G)⁻¹ C``) the unknown-input filter's error
    dynamics ``(I − G (C G)⁻¹ C) A`` have the eigenvalue −1 twice, so its velocity variance
    grows linearly at every step while the position variance stays bounded."""
    target = constant_velocity_target(1.0, 0.01)
    A, G, _ = target.matrices(0)
    C = np.hstack([np.eye(2), np.zeros((2, 2))])
    dynamics = (np.eye(4) - G @ np.linalg.solve(C @ G, C)) @ A
    assert sorted(np.round(np.linalg.eigvals(dynamics).real, 9)) == [-1.0, -1.0, 0.0, 0.0]
    filt = UnknownInputFilter(target)
    S, y = np.diag([0.5, 0.5, 0.02, 0.02]), np.zeros(4)
    velocity = []
    for k in range(30):
        S = filt.update(y, S, np.zeros(2), C, 0.01 * np.eye(2), k).covariance
        velocity.append(S[2, 2])
    steps = np.diff(velocity[5:])
    assert np.all(steps > 0) and steps.min() > 0.5 * steps.max()
    assert S[0, 0] < 0.011


# --------------------------------------------------------------------------- unknown input


def _small_with_sensor(sensor: dict[str, Any], **policy_filter: str) -> Any:
    d = builtin_scenario("small").to_dict()
    d["sensor"] = sensor
    if policy_filter:
        for p in d["policies"]:
            p["filter"] = policy_filter["filter"]
    return scenario_from_dict(d)


def test_a_range_bearing_scenario_loads_round_trips_and_runs_with_the_uif_if_allowed() -> None:
    """The unknown-input filter cannot converge with it (the next test): refused, unless the
    policy allows it (tests/sim/test_unstable_filter.py)."""
    s = _small_with_sensor({"type": "range_bearing", "max_range": 25.0, "bearing_sigma0": 2.0})
    model = sensor_model(s)
    assert isinstance(model, RangeBearingSensor)
    assert model.max_range == 25.0 and model.bearing_sigma0 == 2.0
    assert scenario_from_dict(s.to_dict()) == s
    assert "field_of_view" not in s.to_dict()["sensor"]  # the default is not written
    with pytest.raises(ModelError, match="cannot converge"):
        check_runnable(s)
    d = s.to_dict()
    for p in d["policies"]:
        p["allow_unstable"] = True
    allowed = scenario_from_dict(d)
    with pytest.warns(UserWarning, match="cannot converge"):
        world = build_world(allowed)
    assert {setup.filter.name for setup in world.setups.values()} >= {"uif"}


def test_the_uif_refuses_a_bearing_only_sensor_naming_it_and_the_filters_that_work() -> None:
    s = _small_with_sensor({"type": "bearing"})
    for check in (lambda: check_runnable(s), lambda: build_world(s)):
        with pytest.raises(ModelError) as info:
            check()
        msg = str(info.value)
        assert "\n" not in msg
        assert "sensor type 'bearing' (BearingSensor)" in msg and "n_d = 2" in msg
        assert 'filter = "kalman" or "imm"' in msg
    # With the Kalman filter everywhere it is accepted.
    k = _small_with_sensor({"type": "bearing"}, filter="kalman")
    check_runnable(k)
    build_world(k)


def test_the_uif_as_predictor_is_refused_with_a_bearing_only_sensor_too() -> None:
    d = builtin_scenario("small").to_dict()
    d["sensor"] = {"type": "bearing"}
    d["policies"] = [{**d["policies"][0], "filter": "kalman", "predictor": "uif"}]
    s = scenario_from_dict(d)
    assert s.policy(s.policy_names[0]).predictor_filter == "uif"
    with pytest.raises(ModelError, match=r"sensor type 'bearing' \(BearingSensor\)"):
        check_runnable(s)


def test_planning_problem_refuses_the_uif_with_a_bearing_only_sensor() -> None:
    with pytest.raises(ModelError, match=r"not observable.*kalman"):
        _problem(BearingSensor(), "uif", 2)


# --------------------------------------------------------------------------- planning


def _problem(sensor: Any, filt: str, N: int, seed: int = 0) -> PlanningProblem:
    rng = np.random.default_rng(seed)
    robot = SpeedHeadingRobot(speeds=(1.0, 2.0), headings=(0.0, math.pi / 2, math.pi))
    x0 = np.concatenate([rng.uniform(-2, 2, 2), np.zeros(2)])
    y0 = np.array([4.0, 3.0, 0.5, -0.3])
    B = rng.standard_normal((4, 4))
    Sigma0 = B @ B.T / 4.0 + 0.3 * np.eye(4)
    target = constant_velocity_target(1.0, 0.1)
    return PlanningProblem(
        robot=robot,
        x0=x0,
        sensor=sensor,
        targets=[TrackedTarget(target, y0, Sigma0)],
        horizon=N,
        filter=filt,
    )


def _brute_force(problem: PlanningProblem) -> float:
    """The least final log det Σ over all control sequences, from the formulas (own robot
    kinematics and Kalman covariance step; the UIF's covariance-form map)."""
    robot = problem.robot
    assert isinstance(robot, SpeedHeadingRobot)
    U = np.array([(s, h) for s in robot.speeds for h in robot.headings])
    seqs = np.array(list(itertools.product(range(len(U)), repeat=problem.horizon)))
    x = np.tile(problem.x0, (len(seqs), 1))
    Sigma = np.tile(problem.targets[0].Sigma0, (len(seqs), 1, 1))
    A, G, Q = problem.targets[0].model.matrices(0)
    y = problem.targets[0].y0.copy()
    for k in range(problem.horizon):
        v = np.stack(
            [
                U[seqs[:, k], 0] * np.cos(U[seqs[:, k], 1]),
                U[seqs[:, k], 0] * np.sin(U[seqs[:, k], 1]),
            ],
            1,
        )
        v = np.where(np.abs(v) < 1e-12, 0.0, v)
        x = np.concatenate([x[:, :2] + robot.tau * v, v], axis=1)
        y = A @ y
        C = problem.sensor.observation_matrix(x, y)
        R = problem.sensor.noise_covariance(x, y)
        if problem.filter == "uif":
            Sigma, _ = uif_covariance_covariance_form(Sigma, A, G, C, Q, R)
        else:
            P = A @ Sigma @ A.T + Q
            Ct = np.swapaxes(C, -1, -2)
            K = P @ Ct @ np.linalg.inv(C @ P @ Ct + R)
            Sigma = P - K @ C @ P
    return float(np.min(np.linalg.slogdet(Sigma)[1]))


@pytest.mark.parametrize(
    ("sensor", "filt"),
    [
        (RangeOnlySensor(max_range=6.0), "kalman"),
        (BearingSensor(max_range=6.0), "kalman"),
        (RangeBearingSensor(max_range=6.0), "kalman"),
        (RangeBearingSensor(max_range=6.0), "uif"),
    ],
    ids=["range_only", "bearing", "range_bearing", "range_bearing-uif"],
)
def test_exhaustive_equals_brute_force_and_rvi_0_0_equals_exhaustive(
    sensor: Any, filt: str
) -> None:
    for seed in range(3):
        problem = _problem(sensor, filt, 3, seed)
        best = plan(problem, "exhaustive")
        ref = _brute_force(problem)
        assert best.cost == pytest.approx(ref, rel=1e-9, abs=1e-9)
        reduced = plan(problem, "rvi", epsilon=0.0, delta=0.0)
        assert reduced.cost == pytest.approx(best.cost, rel=1e-9, abs=1e-9)
