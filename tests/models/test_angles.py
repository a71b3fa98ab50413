"""The one angle convention, ``(−π, π]`` (``infoacq.models.angles``): exact boundary cases by
hand, an exact reference in rational arithmetic (``fractions.Fraction``) for edge values and
for every finite float (hypothesis), independent references away from the boundary
(``math.remainder``, ``np.angle``), the NumPy and the compiled function bit for bit, and the
robots, sensors and projections that produce angles."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from infoacq.errors import ModelError
from infoacq.models import PointingMoves, SE2Robot, wrap_angle
from infoacq.models.angles import wrap_angle_scalar
from infoacq.models.bearing_sensor import BearingSensor
from infoacq.models.range_bearing_sensor import RangeBearingSensor
from infoacq.models.recorded import project_wgs84

PI = math.pi
HEADING = 2  # robot states (p1, p2, θ) in these tests


def _in_interval(a: np.ndarray) -> bool:
    return bool(np.all((a > -PI) & (a <= PI)))


def _bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


def _scalar(a: np.ndarray) -> np.ndarray:
    """:func:`wrap_angle_scalar` applied one float at a time."""
    return np.array([wrap_angle_scalar(float(v)) for v in np.ravel(a)]).reshape(np.shape(a))


def _many(rng: np.random.Generator) -> np.ndarray:
    """Ordinary, huge, tiny and boundary values: multiples of π/2 and their neighbours."""
    k = np.arange(-1000, 1001, dtype=np.float64)
    multiples = np.concatenate([k * PI, k * (PI / 2), k * (2 * PI)])
    return np.concatenate(
        [
            rng.uniform(-50.0, 50.0, 20000),
            rng.choice([-1.0, 1.0], 20000) * 10.0 ** rng.uniform(-320.0, 308.0, 20000),
            multiples,
            np.nextafter(multiples, np.inf),
            np.nextafter(multiples, -np.inf),
            [0.0, -0.0, 5e-324, -5e-324, 2.0**50, -(2.0**50), np.nextafter(2.0**50, 0.0)],
            [1.7976931348623157e308, -1.7976931348623157e308],
        ]
    )


def _exact_wrap(a: float) -> Fraction:
    """``a − 2πk`` in ``(−π, π]`` computed in rational arithmetic (``π`` the double ``math.pi``,
    ``2π`` twice it): the value the convention defines, with no rounding anywhere."""
    x, pi = Fraction(a), Fraction(PI)
    k = math.floor((x + pi) / (2 * pi))  # x − 2πk in [−π, π)
    w = x - 2 * pi * k
    return pi if w == -pi else w


# --------------------------------------------------------------------------- the convention


@pytest.mark.parametrize(
    ("angle", "expected"),
    [
        (PI, PI),
        (-PI, PI),
        (3 * PI, PI),
        (-3 * PI, PI),
        (5 * PI, PI),
        (2 * PI, 0.0),
        (-2 * PI, 0.0),
        (4 * PI, 0.0),
        (0.0, 0.0),
        (PI / 2, PI / 2),
        (-PI / 2, -PI / 2),
        (3 * PI / 2, -PI / 2),
        (-3 * PI / 2, PI / 2),
        (np.nextafter(-PI, 0.0), np.nextafter(-PI, 0.0)),  # just inside: unchanged
        (np.nextafter(PI, 0.0), np.nextafter(PI, 0.0)),
    ],
)
def test_exact_values_by_hand(angle: float, expected: float) -> None:
    assert wrap_angle(angle) == expected
    assert wrap_angle_scalar(angle) == expected


def test_just_outside_the_interval_wraps_to_the_other_end() -> None:
    above, below = np.nextafter(PI, 4.0), np.nextafter(-PI, -4.0)
    assert -PI < wrap_angle(above) < -PI + 1e-15
    assert PI - 1e-15 < wrap_angle(below) < PI


def test_exact_for_edge_values_near_multiples_of_pi_and_huge() -> None:
    """Every result is exactly ``a − 2πk`` (no rounding), in the interval, for ordinary, huge
    (up to the largest double) and tiny values and the neighbours of multiples of π/2."""
    a = _many(np.random.default_rng(13))
    w = wrap_angle(a)
    assert _in_interval(w)
    wrong = [
        (v, r) for v, r in zip(a.tolist(), w.tolist(), strict=True) if Fraction(r) != _exact_wrap(v)
    ]
    assert wrong == []
    # Rounding a − 2π⌊(a + π)/2π⌋ in floating point is not exact: these are examples.
    assert wrap_angle(-100 * PI) == float(_exact_wrap(-100 * PI)) != 0.0
    assert wrap_angle(2.0**50 - 1) == float(_exact_wrap(2.0**50 - 1))


@given(st.floats(allow_nan=False, allow_infinity=False))
def test_every_finite_float_is_wrapped_exactly_into_the_interval(a: float) -> None:
    w, s = float(wrap_angle(a)), wrap_angle_scalar(a)
    assert -PI < w <= PI
    assert Fraction(w) == _exact_wrap(a)
    assert np.array(s).view(np.uint64) == np.array(w).view(np.uint64)  # signed zeros too
    if -PI < a <= PI:
        assert np.array(w).view(np.uint64) == np.array(a).view(np.uint64)


def test_signed_zero_nan_and_infinity() -> None:
    for f in (wrap_angle, wrap_angle_scalar):
        assert math.copysign(1.0, float(f(-0.0))) == -1.0
        assert math.copysign(1.0, float(f(0.0))) == 1.0
        assert math.copysign(1.0, float(f(-2 * PI))) == -1.0  # fmod keeps the sign of a
        assert math.copysign(1.0, float(f(2 * PI))) == 1.0
        assert math.isnan(float(f(math.nan)))
        assert math.isnan(float(f(math.inf))) and math.isnan(float(f(-math.inf)))


def test_array_and_compiled_scalar_agree_bit_for_bit() -> None:
    a = _many(np.random.default_rng(7))
    w = wrap_angle(a)
    s = _scalar(a)
    np.testing.assert_array_equal(_bits(w), _bits(s))
    assert _in_interval(w)
    nan = np.array([math.nan, math.inf, -math.inf])
    assert np.all(np.isnan(wrap_angle(nan))) and np.all(np.isnan(_scalar(nan)))


def test_remainder_and_complex_references_away_from_the_boundary() -> None:
    rng = np.random.default_rng(11)
    a = rng.uniform(-200.0, 200.0, 50000)
    w = wrap_angle(a)
    remainder = np.array([math.remainder(v, 2 * PI) for v in a])  # exact, in [−π, π]
    away = np.abs(np.abs(remainder) - PI) > 1e-9
    assert np.count_nonzero(away) > 49000
    np.testing.assert_allclose(w[away], remainder[away], rtol=0, atol=1e-13)
    np.testing.assert_allclose(w[away], np.angle(np.exp(1j * a[away])), rtol=0, atol=1e-12)
    # Near the boundary the same angle: either end of the interval.
    np.testing.assert_allclose(np.cos(w), np.cos(a), atol=1e-12)
    np.testing.assert_allclose(np.sin(w), np.sin(a), atol=1e-12)


def test_identity_inside_idempotent_shape_kept_input_untouched() -> None:
    rng = np.random.default_rng(3)
    inside = np.concatenate([rng.uniform(-PI, PI, 10000), [PI, np.nextafter(-PI, 0.0)]])
    inside = inside[inside > -PI]
    np.testing.assert_array_equal(_bits(wrap_angle(inside)), _bits(inside))
    a = rng.uniform(-1e6, 1e6, (4, 5, 6))
    before = a.copy()
    w = wrap_angle(a)
    assert w.shape == a.shape and w.dtype == np.float64
    np.testing.assert_array_equal(a, before)
    np.testing.assert_array_equal(_bits(wrap_angle(w)), _bits(w))
    assert wrap_angle(1.0).shape == () and wrap_angle([[PI, -PI]]).tolist() == [[PI, PI]]


# --------------------------------------------------------------------------- where angles arise


def test_se2_headings_lie_in_the_interval_and_use_the_one_wrap() -> None:
    turns = (-PI, -PI / 2, -0.3, 0.0, 0.3, PI / 2, PI, 2 * PI, 3.5)
    robot = SE2Robot(speeds=(0.0, 1.0), turn_rates=turns, tau=1.0)
    rng = np.random.default_rng(5)
    theta = np.concatenate([[PI, -PI, PI / 2, -PI / 2, 0.0], rng.uniform(-PI, PI, 40)])
    x = np.column_stack([rng.uniform(-5, 5, (len(theta), 2)), theta])
    succ = robot.step(x)
    assert _in_interval(succ[..., 2])
    expected = wrap_angle(theta[:, None] + robot.controls[None, :, 1] * robot.tau)
    np.testing.assert_array_equal(_bits(succ[..., 2]), _bits(expected))
    # π/2 + π/2 and −π/2 − π/2 are exactly ±π: both are +π.
    assert succ[2, list(robot.controls[:, 1]).index(PI / 2), 2] == PI
    assert succ[3, list(robot.controls[:, 1]).index(-PI / 2), 2] == PI
    assert SE2Robot.start_state([0.0, 0.0, 180.0])[2] == PI
    assert SE2Robot.start_state([0.0, 0.0, -180.0])[2] == PI
    assert SE2Robot.start_at([0.0, -0.0], [-1.0, -0.0])[2] == PI  # atan2(−0, −1) = −π


def test_pointing_moves_take_turns_in_the_interval() -> None:
    robot = PointingMoves(np.zeros((1, 2)), np.array([-PI / 2, 0.0, PI]))
    succ = robot.step(np.array([[0.0, 0.0, -PI / 2], [0.0, 0.0, 0.0]]))
    assert _in_interval(succ[..., 2])
    assert succ[0, 0, 2] == PI and succ[1, 2, 2] == PI  # −π/2 − π/2 = −π and 0 + π
    with pytest.raises(ModelError, match=r"\(-pi, pi\]"):
        PointingMoves(np.zeros((1, 2)), np.array([-PI]))


@pytest.mark.parametrize("cls", [BearingSensor, RangeBearingSensor])
@pytest.mark.parametrize("heading", [None, HEADING])
def test_bearings_and_their_innovations_lie_in_the_interval(cls: type, heading: int | None) -> None:
    sensor = cls(robot_heading=heading, min_range=0.1)
    bearing = sensor.components.index("bearing")
    rng = np.random.default_rng(9)
    theta = np.concatenate([[0.0, PI, -PI, PI / 2], rng.uniform(-PI, PI, 60)])
    x = np.column_stack([rng.uniform(-5, 5, (len(theta), 2)), theta])
    # Targets straight behind the robot (bearing ±π) and elsewhere.
    back = (theta if heading is not None else np.zeros(len(theta))) + PI
    dist = rng.uniform(1.0, 8.0, len(theta))
    direction = np.concatenate([back[:4], rng.uniform(-PI, PI, len(theta) - 4)])
    y = np.zeros((len(theta), 4))  # [p1, p2, v1, v2]
    y[:, 0] = x[:, 0] + dist * np.cos(direction)
    y[:, 1] = x[:, 1] + dist * np.sin(direction)
    y[:, 2:] = rng.normal(size=(len(theta), 2))
    z = sensor.measurement(x, y)[..., bearing]
    assert _in_interval(z)
    # A target exactly behind a robot facing 0: atan2(−0.0, −1) − 0 = −π, reported as +π.
    exact = sensor.measurement(np.array([0.0, 0.0, 0.0]), np.array([-2.0, -0.0, 0.0, 0.0]))
    assert exact[bearing] == PI
    # Readings just across ±π: the linearised reading's innovation is small, in the interval.
    C = sensor.observation_matrix(x, y)
    crossed = 0
    for shift in (1e-9, -1e-9):
        reading = np.array(sensor.measurement(x, y))
        reading[..., bearing] = wrap_angle(reading[..., bearing] + shift)
        crossed += np.count_nonzero(np.abs(reading[..., bearing] - z) > PI)
        innovation = sensor.linearized_measurement(x, y, reading) - np.einsum("...ij,...j", C, y)
        assert _in_interval(innovation[..., bearing])
        np.testing.assert_allclose(innovation[..., bearing], shift, rtol=0, atol=1e-12)
    assert crossed >= 4


def test_wgs84_longitudes_across_the_antimeridian_are_wrapped() -> None:
    """A point 2° east of the origin across ±180° projects as one 2° east at longitude 0."""
    across = project_wgs84([10.0, 10.5], [-179.0, -179.5], 10.0, 179.0)
    plain = project_wgs84([10.0, 10.5], [2.0, 1.5], 10.0, 0.0)
    np.testing.assert_allclose(across, plain, rtol=0, atol=1e-6)
    assert across[0, 0] > 2e5 and abs(across[0, 1]) < 2e3  # about 219 km east
