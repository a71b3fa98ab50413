"""The unknown-input filter of Gillijns & De Moor (2007): maps, gains, step, filter object.

Notation follows the paper (Section II-A). One step from ``(ŷ, Σ)`` with measurement ``z``:

* ``P = A Σ Aᵀ + Q`` (predicted covariance),
* ``R̃ = C P Cᵀ + R``, ``F = C G`` (must have full column rank ``n_d``),
* ``Σᵈ = ρᵈ(Σ) = (Fᵀ R̃⁻¹ F)⁻¹`` (eq. ``neat_update``),
* ``M* = Σᵈ Fᵀ R̃⁻¹`` (eq. ``M_k``), ``K* = P Cᵀ R̃⁻¹`` (eq. ``state_gain``),
* ``Σ⁺ = ρ(Σ) = Ã Σ Ãᵀ + F̃ Q F̃ᵀ + W̃ R W̃ᵀ`` (eq. ``neat_update``).

All functions are pure and batched: ``Sigma: (..., n, n)``, ``C: (..., p, n)``,
``R: (..., p, p)`` broadcast against each other (and against ``A, G, Q`` if those are
batched too). Two equivalent forms of ``ρ`` are provided: the covariance form above and the
information form of the paper's appendix,
``Σ⁺⁻¹ = P⁻¹ + CᵀR⁻¹C − P⁻¹G (GᵀP⁻¹G)⁻¹ GᵀP⁻¹``.
Both are NumPy references; :func:`uif_covariance` (the planners' entry point) evaluates the
same maps with a compiled numba kernel by default (:func:`uif_covariance_compiled`, see
:mod:`infoacq.estimation._kernels`), about ten times faster.

Every public function validates its arguments first, with the same code for every backend
(:mod:`infoacq.estimation._checks`: types, shapes, finiteness, broadcastable batch axes,
symmetric PSD ``Σ``, ``Q``, ``R`` and, for a singular ``R`` such as ``R = 0``, a positive
definite ``R̃``), then calls an unchecked private twin (``_uif_gains``, ``_covariance_form``,
``_compiled``, ...); the covariance maps used by the planners call those directly.

:class:`UnknownInputMap` (what planners propagate), :class:`UnknownInputFilter` and the
registry entry :data:`SPEC` build on :mod:`~.base`; the rank condition ``rank(C G) = n_d``
is :mod:`~.observability`'s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar, Literal, cast

import numpy as np

from .._parallel import halves
from .._validate import FloatArray
from ..errors import ModelError
from ..models.target import LinearTarget
from . import _kernels
from ._checks import (
    check_backend,
    check_batch,
    check_form,
    check_innovation,
    check_operands,
    is_positive_definite,
    linalg_errors,
)
from ._linalg import _predicted_covariance, _sym, _t
from .base import CovarianceMap, FilterBase, FilterSpec, FilterStep, _check_k, _check_target
from .observability import (
    _check_input_information,
    _diagnose_input_information,
    unobservable_input_error,
)

__all__ = [
    "SPEC",
    "Backend",
    "Form",
    "UnknownInputFilter",
    "UnknownInputMap",
    "predicted_covariance",
    "uif_covariance",
    "uif_covariance_compiled",
    "uif_covariance_covariance_form",
    "uif_covariance_information_form",
    "uif_gains",
    "uif_step",
]


Form = Literal["covariance", "information"]
Backend = Literal["auto", "numpy", "compiled"]


def predicted_covariance(Sigma: Any, A: Any, Q: Any) -> FloatArray:
    """``P = A Σ Aᵀ + Q`` (time update of the covariance, eq. ``pre_without``), batched.

    Raises:
        ModelError: if an argument is not a real finite array of shape ``(..., n, n)``
            (``n`` from ``A``), the leading axes do not broadcast, or ``Sigma`` or ``Q`` is
            not symmetric positive semi-definite.
    """
    ops = check_operands(
        "predicted_covariance", {"Sigma": Sigma, "A": A, "Q": Q}, ("A", "Sigma", "Q")
    )
    return _predicted_covariance(ops["Sigma"], ops["A"], ops["Q"])


def _uif_gains(
    Sigma: Any, A: Any, G: Any, C: Any, Q: Any, R: Any
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Unchecked :func:`uif_gains` (the fast path for validated data)."""
    C = np.asarray(C, dtype=np.float64)
    G = np.asarray(G, dtype=np.float64)
    P = _predicted_covariance(Sigma, A, Q)
    Rt = _sym(C @ P @ _t(C) + np.asarray(R, dtype=np.float64))
    F = C @ G
    Rt_inv_F = np.linalg.solve(Rt, F)  # R̃⁻¹ F
    S = _sym(_t(F) @ Rt_inv_F)  # Fᵀ R̃⁻¹ F
    _check_input_information(
        S, C.shape[-2], {"Sigma": Sigma, "A": A, "G": G, "C": C, "Q": Q, "R": R}
    )
    Sigma_input = _sym(np.linalg.inv(S))
    M = Sigma_input @ _t(Rt_inv_F)
    K = _t(np.linalg.solve(Rt, C @ P))  # P Cᵀ R̃⁻¹ (R̃ and P symmetric)
    return M, K, Sigma_input


def _checked_map_operands(where: str, values: tuple[Any, ...]) -> list[FloatArray]:
    """Validate ``(Sigma, A, G, C, Q, R)`` (see :mod:`._checks`) as float64 arrays, then
    ``n_d <= p`` and, for a singular ``R``, ``R̃ = C P Cᵀ + R ≻ 0`` (one ``p × p`` Cholesky
    factorisation; a positive definite ``R`` makes ``R̃ ⪰ R`` positive definite)."""
    singular: set[str] = set()
    checked = check_operands(where, dict(zip(_OPERANDS, values, strict=True)), None, singular)
    Sigma, A, G, C, Q, R = ops = [checked[name] for name in _OPERANDS]
    if G.shape[-1] > C.shape[-2]:
        raise unobservable_input_error(C.shape[-2], G.shape[-1])
    if "R" in singular:
        check_innovation(where, C, A @ Sigma @ _t(A) + Q, R)
    return ops


def uif_gains(
    Sigma: Any, A: Any, G: Any, C: Any, Q: Any, R: Any
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The optimal gains ``M*`` (eq. ``M_k``), ``K*`` (eq. ``state_gain``) and ``Σᵈ``.

    Args:
        Sigma: ``(..., n, n)`` filtered covariance ``Σ_{k-1}``, symmetric PSD.
        A, G, Q: target matrices for step ``k-1``: ``(..., n, n)``, ``(..., n, n_d)``,
            ``(..., n, n)`` (``Q`` symmetric PSD).
        C, R: sensor at step ``k``: ``(..., p, n)``, ``(..., p, p)`` (``R`` symmetric PSD,
            with ``R̃ = C P Cᵀ + R`` positive definite).

    Returns:
        ``(M, K, Sigma_input)`` of shapes ``(..., n_d, p)``, ``(..., n, p)``,
        ``(..., n_d, n_d)``.

    Raises:
        ModelError: on invalid arguments (as :func:`uif_covariance`), or if
            ``rank(C G) < n_d``.
    """
    ops = _checked_map_operands("uif_gains", (Sigma, A, G, C, Q, R))
    with linalg_errors("uif_gains"):
        return _uif_gains(*ops)


def _covariance_form_update(
    Sigma: FloatArray,
    A: FloatArray,
    G: FloatArray,
    C: FloatArray,
    Q: Any,
    R: Any,
    M: FloatArray,
    K: FloatArray,
) -> FloatArray:
    """``Σ⁺ = Ã Σ Ãᵀ + F̃ Q F̃ᵀ + W̃ R W̃ᵀ`` for given gains (eq. ``neat_update``)."""
    eye = np.eye(A.shape[-1])
    I_KC = eye - K @ C
    I_GMC = eye - G @ M @ C
    A_t = I_KC @ I_GMC @ A
    F_t = -I_KC @ I_GMC
    W_t = G @ M - K @ C @ G @ M + K
    Sigma_next = (
        A_t @ Sigma @ _t(A_t) + F_t @ np.asarray(Q) @ _t(F_t) + W_t @ np.asarray(R) @ _t(W_t)
    )
    if not np.all(np.isfinite(Sigma_next)):  # e.g. an infinite R: never return NaN silently
        inputs = {"Sigma": Sigma, "A": A, "G": G, "C": C, "Q": Q, "R": R}
        for name, value in inputs.items():
            if not np.all(np.isfinite(np.asarray(value, dtype=np.float64))):
                raise ModelError(
                    f"{name} contains NaN or infinite entries; the covariance maps need finite"
                    " Sigma, A, G, C, Q and R (use a large finite R for 'no measurement')"
                )
        raise ModelError(
            "the covariance map overflowed to non-finite values; rescale Sigma, Q and R"
            " (e.g. change units)"
        )
    return _sym(Sigma_next)


def _covariance_form(
    Sigma: Any, A: Any, G: Any, C: Any, Q: Any, R: Any
) -> tuple[FloatArray, FloatArray]:
    """Unchecked :func:`uif_covariance_covariance_form`."""
    Sigma = np.asarray(Sigma, dtype=np.float64)
    A = np.asarray(A, dtype=np.float64)
    G = np.asarray(G, dtype=np.float64)
    C = np.asarray(C, dtype=np.float64)
    M, K, Sigma_input = _uif_gains(Sigma, A, G, C, Q, R)
    return _covariance_form_update(Sigma, A, G, C, Q, R, M, K), Sigma_input


def uif_covariance_covariance_form(
    Sigma: Any, A: Any, G: Any, C: Any, Q: Any, R: Any
) -> tuple[FloatArray, FloatArray]:
    """``(ρ(Σ), ρᵈ(Σ))`` in the covariance form of eq. ``neat_update``.

    ``Ã = (I − K C)(I − G M C) A``, ``F̃ = −(I − K C)(I − G M C)``,
    ``W̃ = G M − K C G M + K``; ``Σ⁺ = Ã Σ Ãᵀ + F̃ Q F̃ᵀ + W̃ R W̃ᵀ``. Arguments, validation
    and errors as :func:`uif_covariance`.
    """
    where = "uif_covariance_covariance_form"
    ops = _checked_map_operands(where, (Sigma, A, G, C, Q, R))
    with linalg_errors(where):
        return _covariance_form(*ops)


def _information_form(
    Sigma: Any, A: Any, G: Any, C: Any, Q: Any, R: Any
) -> tuple[FloatArray, FloatArray]:
    """Unchecked :func:`uif_covariance_information_form` (needs ``P`` and ``R`` invertible)."""
    C = np.asarray(C, dtype=np.float64)
    G = np.asarray(G, dtype=np.float64)
    P = _predicted_covariance(Sigma, A, Q)
    Pi = _sym(np.linalg.inv(P))
    H = _sym(_t(C) @ np.linalg.solve(np.asarray(R, dtype=np.float64), C))
    Y = Pi + H
    PiG = Pi @ G
    GPiG = _sym(_t(G) @ PiG)
    S = _sym(GPiG - _t(PiG) @ np.linalg.solve(Y, PiG))
    _check_input_information(
        S, C.shape[-2], {"Sigma": Sigma, "A": A, "G": G, "C": C, "Q": Q, "R": R}, prior=GPiG
    )
    info_next = _sym(Y - PiG @ np.linalg.solve(GPiG, _t(PiG)))
    return _sym(np.linalg.inv(info_next)), _sym(np.linalg.inv(S))


def _information_form_or_fallback(
    Sigma: FloatArray, A: FloatArray, G: FloatArray, C: FloatArray, Q: FloatArray, R: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """The information form where ``P`` and ``R`` are positive definite and it succeeds, else
    the covariance form (same maps; the information form is undefined for a singular ``P``
    or ``R`` and loses its rank test to rounding when they are ill-conditioned)."""
    if is_positive_definite(R) and is_positive_definite(_predicted_covariance(Sigma, A, Q)):
        try:
            return _information_form(Sigma, A, G, C, Q, R)
        except (ModelError, np.linalg.LinAlgError):
            # An ill-conditioned P or R (e.g. P ≫ R) can make the information form's rank
            # test fail where the input is observable: the covariance form decides.
            pass
    return _covariance_form(Sigma, A, G, C, Q, R)


def uif_covariance_information_form(
    Sigma: Any, A: Any, G: Any, C: Any, Q: Any, R: Any
) -> tuple[FloatArray, FloatArray]:
    """``(ρ(Σ), ρᵈ(Σ))`` in information form (paper appendix, Gillijns & De Moor 2007b).

    With ``Π = P⁻¹``, ``H = Cᵀ R⁻¹ C`` and ``Y = Π + H``:
    ``ρ(Σ)⁻¹ = Y − Π G (Gᵀ Π G)⁻¹ Gᵀ Π`` and, since ``Cᵀ R̃⁻¹ C = Π − Π Y⁻¹ Π``
    (Woodbury), ``ρᵈ(Σ)⁻¹ = Gᵀ (Π − Π Y⁻¹ Π) G``.

    The information form needs ``P = A Σ Aᵀ + Q`` and ``R`` positive definite; for valid
    inputs where one of them is singular (e.g. ``R = 0``, noise-free measurements, which the
    filter allows while ``R̃ = C P Cᵀ + R`` is positive definite) the same maps are evaluated
    in the covariance form (:func:`uif_covariance_covariance_form`), so that every backend
    gives the same answer. Arguments, validation and errors as :func:`uif_covariance`.
    """
    where = "uif_covariance_information_form"
    ops = _checked_map_operands(where, (Sigma, A, G, C, Q, R))
    with linalg_errors(where):
        return _information_form_or_fallback(*ops)


_OPERANDS = ("Sigma", "A", "G", "C", "Q", "R")
_F64 = np.dtype(np.float64)


def _operands(
    Sigma: Any, A: Any, G: Any, C: Any, Q: Any, R: Any
) -> tuple[list[FloatArray], tuple[int, int, int]] | str:
    """Float64 operands and sizes ``(n, p, n_d)`` for the compiled kernel, or why not."""
    arrs = []
    for name, value in zip(_OPERANDS, (Sigma, A, G, C, Q, R), strict=True):
        try:
            x = np.asarray(value)
        except (TypeError, ValueError):
            return f"{name} must be a real array; got {type(value).__name__}"
        if x.dtype is not _F64:
            if x.dtype.kind not in "biuf" or x.dtype.itemsize > 8:
                return f"{name} must be a real array of at most 64-bit precision; got {x.dtype}"
            x = x.astype(np.float64)
        if x.ndim < 2:
            return f"{name} must be a matrix (..., rows, cols); got shape {x.shape}"
        arrs.append(x)
    n = arrs[0].shape[-1]
    p = arrs[3].shape[-2]
    n_d = arrs[2].shape[-1]
    cores = ((n, n), (n, n), (n, n_d), (p, n), (n, n), (p, p))
    for name, x, core in zip(_OPERANDS, arrs, cores, strict=True):
        if x.shape[-2:] != core:
            return f"{name} must have core shape {core} (n={n}, p={p}, n_d={n_d}); got {x.shape}"
    if min(n, p, n_d) < 1:
        return f"n, p and n_d must be >= 1; got n={n}, p={p}, n_d={n_d}"
    return arrs, (n, p, n_d)


def _batch_shape(arrs: list[FloatArray]) -> tuple[int, ...]:
    """The broadcast leading (batch) shape of ``arrs`` (fast path: all equal or absent)."""
    shapes = {x.shape[:-2] for x in arrs}
    shapes.discard(())
    if len(shapes) <= 1:
        return shapes.pop() if shapes else ()
    try:
        return np.broadcast_shapes(*shapes)
    except ValueError:
        got = ", ".join(f"{name} {x.shape}" for name, x in zip(_OPERANDS, arrs, strict=True))
        raise ModelError(
            f"the leading (batch) axes of Sigma, A, G, C, Q, R do not broadcast: {got}"
        ) from None


def _flatten(x: FloatArray, batch: tuple[int, ...], size: int) -> FloatArray:
    """``x`` as a C-contiguous ``(1 or size, rows, cols)`` array (copying only if needed)."""
    if x.ndim == 2:
        x = x[None]
    else:
        own = math.prod(x.shape[:-2])
        if own == 1:
            x = x.reshape(1, *x.shape[-2:])
        elif own != size:  # partially broadcast operand: materialise the broadcast
            x = np.broadcast_to(x, batch + x.shape[-2:]).reshape(size, *x.shape[-2:])
        elif x.ndim != 3:
            x = x.reshape(size, *x.shape[-2:])
    return x if x.flags.c_contiguous else np.ascontiguousarray(x)


def uif_covariance_compiled(
    Sigma: Any, A: Any, G: Any, C: Any, Q: Any, R: Any
) -> tuple[FloatArray, FloatArray]:
    """``(ρ(Σ), ρᵈ(Σ))`` of eq. ``neat_update`` with the compiled (numba) kernel.

    Same maps, shapes, broadcasting, validation and rank test as
    :func:`uif_covariance_information_form`, computed per batch element with Cholesky
    factorisations of ``R̃ = C P Cᵀ + R`` and ``Fᵀ R̃⁻¹ F`` (see
    :mod:`infoacq.estimation._kernels` for the formulas). Needs only ``R̃`` to be positive
    definite (neither ``P`` nor ``R`` is inverted). The kernel for each size triple
    ``(n, p, n_d)`` is compiled on first use and cached on disk by numba.

    Raises:
        ModelError: on invalid arguments (as :func:`uif_covariance`), if ``rank(C G) < n_d``
            (a Cholesky pivot of ``Fᵀ R̃⁻¹ F`` is at most ``1e-10`` times its largest
            diagonal entry), if ``R̃`` is not positive definite or if a result is not finite.
    """
    return _compiled(*_checked_map_operands("uif_covariance_compiled", (Sigma, A, G, C, Q, R)))


def _compiled(Sigma: Any, A: Any, G: Any, C: Any, Q: Any, R: Any) -> tuple[FloatArray, FloatArray]:
    """The compiled kernel with only its cheap type and shape checks (the planners' path)."""
    ops = _operands(Sigma, A, G, C, Q, R)
    if isinstance(ops, str):
        raise ModelError(f"uif_covariance (compiled backend): {ops}")
    return _run_compiled(*ops)


def _run_kernel(
    kernel: Any, flat: list[FloatArray], size: int
) -> tuple[FloatArray, FloatArray, int, int]:
    """``kernel(*flat, size)``; a large batch runs as two halves on two threads
    (:func:`infoacq._parallel.halves`; the kernel releases the GIL, results are unchanged)."""

    def run(lo: int, hi: int) -> tuple[FloatArray, FloatArray, int, int]:
        if lo == 0 and hi == size:
            return cast(tuple[FloatArray, FloatArray, int, int], kernel(*flat, size))
        part = [x[lo:hi] if x.shape[0] > 1 else x for x in flat]
        rho, rho_d, status, index = kernel(*part, hi - lo)
        return rho, rho_d, status, (lo + index if status != _kernels.STATUS_OK else -1)

    parts = halves(run, size)
    if len(parts) == 1:
        return parts[0]
    bad = [p for p in parts if p[2] != _kernels.STATUS_OK]
    status, index = (bad[0][2], bad[0][3]) if bad else (_kernels.STATUS_OK, -1)
    rho = np.concatenate([p[0] for p in parts])
    return rho, np.concatenate([p[1] for p in parts]), status, index


def _run_compiled(
    arrs: list[FloatArray], dims: tuple[int, int, int]
) -> tuple[FloatArray, FloatArray]:
    """Broadcast, flatten, run the kernel and translate its status into errors."""
    n, p, n_d = dims
    if n_d > p:
        raise unobservable_input_error(p, n_d)
    batch = _batch_shape(arrs)
    size = math.prod(batch)
    flat = [_flatten(x, batch, size) for x in arrs]
    kernel = _kernels.uif_kernel(n, p, n_d, size)
    rho, rho_d, status, index = _run_kernel(kernel, flat, size)
    if status != _kernels.STATUS_OK:
        # Failure path only: name the cause as the NumPy references do.
        finite = all(bool(np.all(np.isfinite(x))) for x in arrs)
        if finite and status == _kernels.STATUS_UNOBSERVABLE_INPUT:
            raise unobservable_input_error(p, n_d)  # R̃ was factorised: the rank test failed
        if finite and status == _kernels.STATUS_NOT_FINITE:
            raise ModelError(
                f"the covariance map overflowed to non-finite values (batch element {index});"
                " rescale Sigma, Q and R (e.g. change units)"
            )
        # A non-finite input, or R̃ not positive definite (or rank(C G) < n_d) at `index`.
        raise _diagnose_input_information(p, n_d, dict(zip(_OPERANDS, arrs, strict=True)))
    return rho.reshape(*batch, n, n), rho_d.reshape(*batch, n_d, n_d)


def _uif_covariance(
    Sigma: Any, A: Any, G: Any, C: Any, Q: Any, R: Any, form: Form = "information"
) -> tuple[FloatArray, FloatArray]:
    """Unchecked :func:`uif_covariance` with ``backend="auto"``, the planners' fast path.

    Only the cheap type and shape checks of the compiled path run (and the kernel's status);
    the information form runs compiled, the covariance form as the NumPy reference.
    """
    if form == "information":
        return _compiled(Sigma, A, G, C, Q, R)
    return _covariance_form(Sigma, A, G, C, Q, R)


def uif_covariance(
    Sigma: Any,
    A: Any,
    G: Any,
    C: Any,
    Q: Any,
    R: Any,
    *,
    form: Form = "information",
    backend: Backend = "auto",
) -> tuple[FloatArray, FloatArray]:
    """The covariance maps ``(ρ(Σ), ρᵈ(Σ))`` of eq. ``neat_update``, batched.

    Args:
        Sigma: ``(..., n, n)`` filtered covariance at step ``k-1``, symmetric positive
            semi-definite (``n`` is the size of ``A``).
        A, G, Q: target matrices for the transition ``k-1 → k``: ``(..., n, n)``,
            ``(..., n, n_d)`` and ``(..., n, n)`` (``Q`` symmetric PSD).
        C, R: sensor observation matrix ``(..., p, n)`` and noise ``(..., p, p)`` at ``k``.
            ``R`` is symmetric PSD; ``R = 0`` (noise-free) is allowed where the innovation
            covariance ``R̃ = C P Cᵀ + R`` is positive definite, all the filter needs.
        form: ``"information"`` (default) or ``"covariance"``; selects the NumPy reference
            formula. The two agree to ~1e-12 relative for moderate noise and to ~1e-8 with
            ``R`` near 1e6 ("out of range"), where the information form loses accuracy.
        backend: ``"numpy"`` evaluates the NumPy reference of ``form``; ``"compiled"`` the
            numba kernel (:func:`uif_covariance_compiled`, whatever ``form``); ``"auto"``
            (default) the kernel for ``form="information"``, else the NumPy covariance form.

    Returns:
        ``(Sigma_next, Sigma_input)``: ``ρ(Σ)`` of shape ``(..., n, n)`` and
        ``ρᵈ(Σ) = Σᵈ_{k-1}`` of shape ``(..., n_d, n_d)``.

    Raises:
        ModelError: the same on every backend: for an argument that is not a real finite
            array of its shape, leading axes that do not broadcast, a ``Sigma``, ``Q`` or
            ``R`` that is not symmetric PSD, an ``R̃`` that is not positive definite, if
            ``rank(C G) < n_d`` (the unknown input is unobservable), or for an unknown
            ``form`` or ``backend``. Each message is one line naming the argument.
    """
    check_form("uif_covariance", form)
    check_backend("uif_covariance", backend)
    checked = _checked_map_operands("uif_covariance", (Sigma, A, G, C, Q, R))
    if backend == "compiled" or (backend == "auto" and form == "information"):
        return _compiled(*checked)
    with linalg_errors("uif_covariance"):
        if form == "information":
            return _information_form_or_fallback(*checked)
        return _covariance_form(*checked)


def _uif_step(y_hat: Any, Sigma: Any, z: Any, A: Any, G: Any, C: Any, Q: Any, R: Any) -> FilterStep:
    """Unchecked :func:`uif_step` (the fast path for validated closed loops)."""
    A = np.asarray(A, dtype=np.float64)
    G = np.asarray(G, dtype=np.float64)
    C = np.asarray(C, dtype=np.float64)
    y_hat = np.asarray(y_hat, dtype=np.float64)
    z = np.asarray(z, dtype=np.float64)
    M, K, Sigma_input = _uif_gains(Sigma, A, G, C, Q, R)
    y_pred = (A @ y_hat[..., None])[..., 0]
    d_hat = (M @ (z - (C @ y_pred[..., None])[..., 0])[..., None])[..., 0]
    y_star = y_pred + (G @ d_hat[..., None])[..., 0]
    y_new = y_star + (K @ (z - (C @ y_star[..., None])[..., 0])[..., None])[..., 0]
    Sigma = np.asarray(Sigma, dtype=np.float64)
    Sigma_next = _covariance_form_update(Sigma, A, G, C, Q, R, M, K)
    return FilterStep(y_new, Sigma_next, d_hat, Sigma_input)


def uif_step(y_hat: Any, Sigma: Any, z: Any, A: Any, G: Any, C: Any, Q: Any, R: Any) -> FilterStep:
    """One step of the unknown-input filter, eqs. ``pre_without``–``unbias_x_est``.

    ``ŷ⁻ = A ŷ``; ``d̂ = M* (z − C ŷ⁻)``; ``ŷ* = ŷ⁻ + G d̂``; ``ŷ⁺ = ŷ* + K* (z − C ŷ*)``.
    Batched over leading axes like :func:`uif_covariance`; ``y_hat`` is ``(..., n)`` and
    ``z`` is ``(..., p)``.

    Raises:
        ModelError: on invalid arguments (as :func:`uif_covariance`; also ``y_hat`` and
            ``z``), or if ``rank(C G) < n_d``.
    """
    where = "uif_step"
    Sigma_, A_, G_, C_, Q_, R_ = _checked_map_operands(where, (Sigma, A, G, C, Q, R))
    vec = check_operands(
        where, {"y_hat": y_hat, "z": z, "A": A_, "C": C_}, ("A", "C", "y_hat", "z")
    )
    check_batch(where, {"y_hat": vec["y_hat"], "z": vec["z"], "Sigma": Sigma_, "R": R_})
    with linalg_errors(where):
        return _uif_step(vec["y_hat"], Sigma_, vec["z"], A_, G_, C_, Q_, R_)


@dataclass(frozen=True)
class UnknownInputMap(CovarianceMap):
    """``ρ`` and ``ρᵈ`` of the unknown-input filter (eq. ``neat_update``) for ``target``."""

    target: LinearTarget
    form: Form = "information"

    #: ``ρᵈ`` is the input error covariance (eq. ``neat_update``).
    estimates_input: ClassVar[bool] = True
    #: Monotone and concave (Lemmas 1 and 3; tests/estimation): the certificate applies.
    certifiable: ClassVar[bool] = True
    #: No unknown-input filter exists unless ``rank(C G) = n_d``.
    needs_observable_input: ClassVar[bool] = True

    def __post_init__(self) -> None:
        _check_target(self.target)
        check_form("UnknownInputMap", self.form)

    def __call__(self, Sigma: Any, C: Any, R: Any, k: int = 0) -> tuple[FloatArray, FloatArray]:
        """``(ρ(Σ), ρᵈ(Σ))`` for validated data (the planners' fast path, :mod:`~.base`)."""
        A, G, Q = self.target.matrices(k)
        return _uif_covariance(Sigma, A, G, C, Q, R, self.form)

    def checked(self, Sigma: Any, C: Any, R: Any, k: int = 0) -> tuple[FloatArray, FloatArray]:
        """``(ρ(Σ), ρᵈ(Σ))`` after validating the arguments as :func:`uif_covariance` does.

        Raises:
            ModelError: one line naming the argument (``Sigma``, ``C``, ``R`` or ``k``).
        """
        where = "UnknownInputMap"
        A, G, Q = self.target.matrices(_check_k(k, where))
        S, _, _, C_, _, R_ = _checked_map_operands(where, (Sigma, A, G, C, Q, R))
        with linalg_errors(where):
            return self(S, C_, R_, k)


@dataclass(frozen=True)
class UnknownInputFilter(FilterBase):
    """The unknown-input filter of Gillijns & De Moor (2007) for ``target`` (paper II-A).

    Unbiased for arbitrary inputs ``d`` (given an unbiased initial estimate), with the
    optimal gains ``M*`` (eq. ``M_k``) and ``K*`` (eq. ``state_gain``); its covariances are
    the maps ``ρ``, ``ρᵈ`` of eq. ``neat_update``. Needs ``rank(C G) = n_d`` at every step.
    """

    map_type: ClassVar[type[CovarianceMap]] = UnknownInputMap

    def update(
        self, y: FloatArray, S: FloatArray, z: FloatArray, C: FloatArray, R: FloatArray, k: int
    ) -> FilterStep:
        A, G, Q = self.target.matrices(k)
        return _uif_step(y, S, z, A, G, C, Q, R)


#: The unknown-input filter's entry in :data:`~.registry.FILTERS`.
SPEC = FilterSpec(
    "uif",
    UnknownInputFilter,
    "the unknown-input filter of Gillijns & De Moor (2007), unbiased for any d",
)
