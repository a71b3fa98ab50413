"""Entry validation of the estimation functions: types, shapes, finiteness, definiteness.

Every public function of :mod:`infoacq.estimation` (and the validated calls of the filter
objects and covariance maps) runs :func:`check_operands` once, then calls the unchecked
private function that the planners' inner loop uses directly. A failure is a one-line
:class:`~infoacq.errors.ModelError` naming the function, the argument, the shape or property
expected and what was given; every backend (NumPy covariance form, NumPy information form,
compiled kernel) is validated by the same code, so they refuse the same inputs the same way.

Sizes come from the model, not from ``Sigma``: ``n`` is the size of the square ``A``, ``p``
the number of rows of ``C`` and ``n_d`` the number of columns of ``G``.

Definiteness: ``Sigma``, ``Q`` and ``R`` must be symmetric positive semi-definite. ``R = 0``
(noise-free measurements) is legal: the unknown-input filter of Gillijns & De Moor needs only
the innovation covariance ``R̃ = C P Cᵀ + R`` to be positive definite, which holds when
``C P Cᵀ`` is. A positive definite ``R`` makes ``R̃`` positive definite; for a singular ``R``
:func:`check_innovation` factorises ``R̃`` once (with a relative pivot tolerance, so that every
backend refuses the same numerically singular ``R̃``). The PSD test itself is one batched
Cholesky factorisation (success: positive definite, which the innovation test then reuses as
its answer); only when it fails are the eigenvalues computed, to accept a singular PSD matrix
or to report the smallest eigenvalue.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from typing import Any

import numpy as np

from .._validate import FloatArray
from ..errors import ModelError

#: Relative tolerance of the symmetry test and of a negative eigenvalue of a PSD matrix.
SYMMETRY_RTOL = 1e-9
PSD_RTOL = 1e-10
#: Relative tolerance of a Cholesky pivot of ``R̃ = C P Cᵀ + R`` for a singular ``R`` (its
#: condition number must stay below about ``1 / INNOVATION_RTOL``; beyond, rounding would
#: decide the rank tests of the different backends differently).
INNOVATION_RTOL = 1e-10

_F64 = np.dtype(np.float64)

#: Matrix operands: name -> (row size, column size) in terms of ``n``, ``p``, ``n_d``.
MATRIX_SHAPES: dict[str, tuple[str, str]] = {
    "A": ("n", "n"),
    "G": ("n", "n_d"),
    "C": ("p", "n"),
    "Sigma": ("n", "n"),
    "Q": ("n", "n"),
    "R": ("p", "p"),
}
#: Vector operands: name -> size.
VECTOR_SHAPES: dict[str, str] = {"y_hat": "n", "z": "p"}
#: Operands that must be symmetric positive semi-definite.
COVARIANCES = ("Sigma", "Q", "R")


def _describe(value: Any) -> str:
    """A short description of a refused value for an error message."""
    if value is None:
        return "None"
    if isinstance(value, str | bytes):
        return f"{type(value).__name__} {value[:20]!r}"
    shape = getattr(value, "shape", None)
    dtype = getattr(value, "dtype", None)
    if shape is not None and dtype is not None:
        return f"{type(value).__name__} of dtype {dtype} and shape {tuple(shape)}"
    return type(value).__name__


def as_real_array(where: str, name: str, value: Any, want: str) -> FloatArray:
    """``value`` as a float64 array, or a ModelError if it is not real and numeric."""
    if isinstance(value, np.ndarray) and value.dtype is _F64:
        return value
    bad = value is None or isinstance(value, str | bytes)
    arr: Any = None
    if not bad:
        try:
            arr = np.asarray(value)
        except (TypeError, ValueError):  # ragged nested sequences
            bad = True
    if bad or arr.dtype.kind not in "biuf" or arr.dtype.itemsize > 8:
        got = _describe(value) if bad else _describe(arr)
        raise ModelError(f"{where}: {name} must be a real array of shape {want}; got {got}")
    return np.asarray(arr, dtype=np.float64)


def _want(name: str, dims: dict[str, int | None]) -> str:
    """The expected shape of operand ``name``, e.g. ``(..., n=4, n_d=2)``."""
    sizes = MATRIX_SHAPES.get(name) or (VECTOR_SHAPES[name],)
    parts = [f"{s}={dims[s]}" if dims.get(s) is not None else s for s in sizes]
    return f"(..., {', '.join(parts)})"


def _check_core(
    where: str, name: str, x: FloatArray, dims: dict[str, int | None], sources: dict[str, str]
) -> None:
    """Check the trailing (core) axes of ``x`` and record sizes not yet known (and whence)."""
    sizes = MATRIX_SHAPES.get(name) or (VECTOR_SHAPES[name],)
    if x.ndim < len(sizes):
        kind = "a matrix" if len(sizes) == 2 else "a vector"
        raise ModelError(
            f"{where}: {name} must be {kind} of shape {_want(name, dims)}; got shape {x.shape}"
        )
    core = x.shape[x.ndim - len(sizes) :]
    for axis, (size_name, got) in enumerate(zip(sizes, core, strict=True)):
        known = dims.get(size_name)
        if known is None:
            if got < 1:
                raise _empty_error(where, name, size_name, x.shape)
            dims[size_name] = got
            sources[size_name] = f"{name} of shape {x.shape}"
        elif got != known:
            if len(sizes) == 1:
                what = f"shape ({known},) (or (..., {known}) for a batch)"
            else:
                what = f"{known} {('rows', 'columns')[axis]}"
            raise ModelError(
                f"{where}: {name} must have {what} ({size_name} = {known} from"
                f" {sources[size_name]}); got shape {x.shape}"
            )


def _empty_error(where: str, name: str, size_name: str, shape: tuple[int, ...]) -> ModelError:
    if size_name == "n_d":
        return ModelError(
            f"{where}: G has no columns (n_d = 0): there is no unknown input to estimate; use"
            " the Kalman filter (kalman_covariance, KalmanMap, KalmanFilter) for such a target"
        )
    return ModelError(f"{where}: {name} must have {size_name} >= 1; got shape {shape}")


def _check_finite(where: str, name: str, x: FloatArray) -> None:
    # One reduction on success: a sum is finite if every entry is (or overflows: then look).
    if math.isfinite(float(np.add.reduce(x, axis=None))) or np.isfinite(x).all():
        return
    raise ModelError(
        f"{where}: {name} contains NaN or infinite entries; pass finite values (use a"
        " large finite R for 'no measurement')"
    )


def check_psd(where: str, name: str, x: FloatArray) -> bool:
    """Refuse a non-symmetric or indefinite (batch of) square matrix ``x``.

    Returns whether every matrix of ``x`` is positive definite (not merely semi-definite).

    Symmetric: ``max |x − xᵀ| ≤ 1e-9 max |x|``; positive semi-definite: a Cholesky
    factorisation exists (positive definite, the common case) or, only if it does not, the
    smallest eigenvalue is ``≥ −1e-10 max |x|``.
    """
    if x.size == 0:
        return True
    scale = float(np.abs(x).max())
    if float(np.abs(x - np.swapaxes(x, -1, -2)).max()) > SYMMETRY_RTOL * scale:
        raise ModelError(
            f"{where}: {name} must be symmetric; symmetrise it, e.g. ({name} + {name}ᵀ) / 2"
        )
    if is_positive_definite(x):
        return True
    lam = float(np.min(np.linalg.eigvalsh(x)))
    if lam < -PSD_RTOL * max(scale, np.finfo(np.float64).tiny):
        raise ModelError(
            f"{where}: {name} must be positive semi-definite; its smallest eigenvalue is {lam:.3g}"
        )
    return False


def check_batch(where: str, arrays: dict[str, FloatArray]) -> tuple[int, ...]:
    """The broadcast batch shape of ``arrays`` (leading axes), or a ModelError naming them."""
    leading = {}
    for name, x in arrays.items():
        core = 2 if name in MATRIX_SHAPES else 1
        leading[name] = x.shape[: x.ndim - core]
    try:
        return np.broadcast_shapes(*leading.values())
    except ValueError:
        got = ", ".join(f"{name} {x.shape}" for name, x in arrays.items())
        raise ModelError(
            f"{where}: the leading (batch) axes of {', '.join(arrays)} do not broadcast; got {got}"
        ) from None


def check_operands(
    where: str,
    operands: dict[str, Any],
    order: Sequence[str] | None = None,
    singular: set[str] | None = None,
) -> dict[str, FloatArray]:
    """Validate the named operands of an estimation function and return them as float64.

    Args:
        where: the function's name, the prefix of every message.
        operands: name -> value; names are keys of :data:`MATRIX_SHAPES` or
            :data:`VECTOR_SHAPES`.
        order: the order in which sizes are inferred and shapes checked (default: the model
            matrices ``A, G, C`` first, so that ``n, n_d, p`` come from the model).
        singular: if given, receives the names of the covariances that are positive
            semi-definite but not positive definite.

    Returns:
        The operands as float64 arrays, in the order of ``operands``.

    Raises:
        ModelError: on a non-numeric value, a wrong shape, a size of zero, a non-finite entry,
            leading axes that do not broadcast, or a covariance (``Sigma``, ``Q``, ``R``) that
            is not symmetric positive semi-definite.
    """
    names = list(order) if order is not None else _default_order(operands)
    dims: dict[str, int | None] = {"n": None, "p": None, "n_d": None}
    sources: dict[str, str] = {}
    arrays: dict[str, FloatArray] = {}
    for name in names:
        x = operands[name]
        if not (isinstance(x, np.ndarray) and x.dtype is _F64):
            x = as_real_array(where, name, x, _want(name, dims))
        _check_core(where, name, x, dims, sources)
        arrays[name] = x
    for name in names:
        _check_finite(where, name, arrays[name])
    check_batch(where, arrays)
    for name in COVARIANCES:
        if name in arrays and not check_psd(where, name, arrays[name]) and singular is not None:
            singular.add(name)
    return {name: arrays[name] for name in operands}


def _default_order(operands: dict[str, Any]) -> list[str]:
    first = [name for name in ("A", "G", "C") if name in operands]
    return first + [name for name in operands if name not in first]


def innovation_error(where: str) -> ModelError:
    """The error for an innovation covariance ``R̃ = C P Cᵀ + R`` that is not positive definite."""
    return ModelError(
        f"{where}: the innovation covariance R̃ = C P Cᵀ + R (P = A Sigma Aᵀ + Q) is not"
        " positive definite although rank(C G) = n_d: R may be singular (e.g. 0) only where"
        " C P Cᵀ is positive definite; pass a positive definite R"
    )


def check_innovation(where: str, C: FloatArray, P: FloatArray, R: FloatArray) -> None:
    """Refuse an innovation covariance ``R̃ = C P Cᵀ + R`` that is not positive definite.

    One Cholesky factorisation ``R̃ = L Lᵀ`` of the (small, ``p × p``) ``R̃`` per batch
    element; numerically singular (refused) when a pivot ``L_ii²`` is at most
    :data:`INNOVATION_RTOL` times the largest diagonal entry of ``R̃``, so that rounding
    never decides whether a singular ``R̃`` (e.g. ``R = 0`` with more measurements than
    states) passes.
    """
    Rt = C @ P @ np.swapaxes(C, -1, -2) + R
    try:
        L = np.linalg.cholesky(Rt)
    except np.linalg.LinAlgError:
        raise innovation_error(where) from None
    pivots = np.diagonal(L, axis1=-2, axis2=-1) ** 2
    scale = np.max(np.diagonal(Rt, axis1=-2, axis2=-1), axis=-1)
    if np.any(np.min(pivots, axis=-1) <= INNOVATION_RTOL * scale):
        raise innovation_error(where)


@contextmanager
def linalg_errors(where: str) -> Iterator[None]:
    """Turn a ``LinAlgError`` of a validated call into the innovation error (a ModelError).

    After validation the only matrices a NumPy path factorises or inverts are ``R̃`` and
    matrices built from it (and ``P``, ``R`` in the information form, which is used only when
    they are positive definite), so a singular one means ``R̃`` is numerically singular.
    """
    try:
        yield
    except np.linalg.LinAlgError:
        raise innovation_error(where) from None


def is_positive_definite(X: FloatArray) -> bool:
    """Whether every matrix of the batch ``X`` has a Cholesky factorisation."""
    try:
        np.linalg.cholesky(X)
    except np.linalg.LinAlgError:
        return False
    return True


def check_form(where: str, form: Any) -> None:
    if not isinstance(form, str) or form not in ("information", "covariance"):
        raise ModelError(f"{where}: form must be 'information' or 'covariance'; got {form!r}")


def check_backend(where: str, backend: Any) -> None:
    if not isinstance(backend, str) or backend not in ("auto", "numpy", "compiled"):
        raise ModelError(f"{where}: backend must be 'auto', 'numpy' or 'compiled'; got {backend!r}")
