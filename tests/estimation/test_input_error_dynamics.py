"""The unknown-input filter's error dynamics with as many measurements as inputs
(:func:`~infoacq.estimation.observability.input_error_dynamics`) and the refusal of sensors
with which its covariance cannot converge.

References: the invariant zeros of ``(A, G, C)`` from the Rosenbrock pencil (a generalised
eigenvalue problem, SciPy), and the covariance map itself (:func:`uif_covariance`) iterated
for many steps.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from infoacq.errors import ModelError
from infoacq.estimation import uif_covariance
from infoacq.estimation.observability import (
    check_input_error_converges,
    input_error_dynamics,
)

TAU = 1.0
#: A constant-velocity target whose acceleration is the unknown input (the paper's model).
A_CV = np.block([[np.eye(2), TAU * np.eye(2)], [np.zeros((2, 2)), np.eye(2)]])
G_CV = np.vstack([TAU**2 / 2 * np.eye(2), TAU * np.eye(2)])
C_POSITION = np.hstack([np.eye(2), np.zeros((2, 2))])


def invariant_zeros(A: np.ndarray, G: np.ndarray, C: np.ndarray) -> np.ndarray:
    """The finite generalised eigenvalues (below 1e8: rounding turns infinite ones into
    huge finite ones) of the Rosenbrock pencil ``[[A, G], [C, 0]] −
    z [[I, 0], [0, 0]]`` (square when ``p = n_d``)."""
    n, m = A.shape[0], G.shape[1]
    left = np.block([[A, G], [C, np.zeros((C.shape[0], m))]])
    right = np.block([[np.eye(n), np.zeros((n, m))], [np.zeros((C.shape[0], n + m))]])
    values = scipy.linalg.eigvals(left, right)
    return np.sort_complex(values[np.isfinite(values) & (np.abs(values) < 1e8)])


def test_constant_velocity_seen_in_position_has_the_zero_minus_one() -> None:
    eig = np.linalg.eigvals(input_error_dynamics(A_CV, G_CV, C_POSITION))
    np.testing.assert_allclose(np.sort(eig.real), [-1.0, -1.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(invariant_zeros(A_CV, G_CV, C_POSITION), [-1.0, -1.0], atol=1e-9)


@pytest.mark.parametrize("seed", range(20))
def test_the_eigenvalues_are_the_invariant_zeros_and_zeros(seed: int) -> None:
    """``eig(Ã)`` = the ``n − n_d`` invariant zeros and ``n_d`` zeros (``I − G M C`` is a
    projection of rank ``n − n_d``), compared as characteristic polynomials."""
    rng = np.random.default_rng(seed)
    n, m = int(rng.integers(2, 6)), int(rng.integers(1, 3))
    A, G, C = rng.normal(size=(n, n)), rng.normal(size=(n, m)), rng.normal(size=(m, n))
    zeros = invariant_zeros(A, G, C)
    assert zeros.shape == (n - m,)
    expected = np.poly(np.concatenate([zeros, np.zeros(m)])).real
    np.testing.assert_allclose(
        np.poly(input_error_dynamics(A, G, C)), expected, rtol=1e-6, atol=1e-8
    )


def test_more_measurements_than_inputs_are_not_judged() -> None:
    assert input_error_dynamics(A_CV, G_CV, np.eye(4)) is None
    check_input_error_converges(A_CV, G_CV, np.eye(4))  # the paper's sensor: nothing refused


def _trace_after(A: np.ndarray, G: np.ndarray, C: np.ndarray, steps: int) -> list[float]:
    Sigma, Q, R = np.eye(A.shape[0]), 0.1 * np.eye(A.shape[0]), 0.04 * np.eye(C.shape[0])
    traces = []
    for _ in range(steps):
        Sigma, _ = uif_covariance(Sigma, A, G, C, Q, R)
        traces.append(float(np.trace(Sigma)))
    return traces


def test_the_refused_case_diverges_when_iterated_and_the_refusal_says_so() -> None:
    traces = _trace_after(A_CV, G_CV, C_POSITION, 2000)
    assert traces[-1] > 5 * traces[199]  # grows without bound (linearly)
    with pytest.raises(ModelError, match=r"cannot converge.*eigenvalue -1.*kalman"):
        check_input_error_converges(A_CV, G_CV, C_POSITION)


def test_a_stable_case_converges_when_iterated_and_is_accepted() -> None:
    A = 0.5 * A_CV  # every eigenvalue of Ã at most 0.5 in modulus
    traces = _trace_after(A, G_CV, C_POSITION, 200)
    assert abs(traces[-1] - traces[-2]) < 1e-12 * traces[-1]
    check_input_error_converges(A, G_CV, C_POSITION)


def test_a_rotated_and_scaled_sensor_has_the_same_dynamics() -> None:
    """A range-bearing sensor's ``C = T [I 0]`` (any invertible ``T``) changes nothing."""
    T = np.array([[0.6, 0.8], [-0.08, 0.06]])
    np.testing.assert_allclose(
        input_error_dynamics(A_CV, G_CV, T @ C_POSITION),
        input_error_dynamics(A_CV, G_CV, C_POSITION),
        atol=1e-12,
    )
