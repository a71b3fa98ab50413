"""The one angle convention, ``(−π, π]`` (``infoacq.models.angles``): exact boundary cases by
hand, independent references away from the boundary (``math.remainder``, ``np.angle``), the
NumPy and the compiled function bit for bit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from infoacq.models.angles import wrap_angle, wrap_angle_scalar

PI = math.pi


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


def test_signed_zero_nan_and_infinity() -> None:
    for f in (wrap_angle, wrap_angle_scalar):
        assert math.copysign(1.0, float(f(-0.0))) == -1.0
        assert math.copysign(1.0, float(f(0.0))) == 1.0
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
