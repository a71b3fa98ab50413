"""The unknown-input filter of Gillijns & De Moor (2007) and its covariance maps.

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
"""

from __future__ import annotations

from typing import Any, Literal, NamedTuple

import numpy as np

from .._validate import FloatArray
from ..errors import ModelError

Form = Literal["covariance", "information"]

_RANK_TOL = 1e-10


def _t(X: FloatArray) -> FloatArray:
    return np.swapaxes(X, -1, -2)


def _sym(X: FloatArray) -> FloatArray:
    return 0.5 * (X + _t(X))


def predicted_covariance(Sigma: Any, A: Any, Q: Any) -> FloatArray:
    """``P = A Σ Aᵀ + Q`` (time update of the covariance, eq. ``pre_without``)."""
    A = np.asarray(A, dtype=np.float64)
    return _sym(A @ np.asarray(Sigma, dtype=np.float64) @ _t(A) + np.asarray(Q))


def unobservable_input_error(p: int, n_d: int) -> ModelError:
    """The error raised when ``rank(C G) < n_d`` (no unbiased filter exists)."""
    return ModelError(
        f"the unknown input is not observable: rank(C G) < n_d = {n_d} for a sensor with"
        f" {p} measurement(s), so no unbiased unknown-input filter exists (Gillijns & De Moor"
        " 2007); measure more of the state (C G must have full column rank) or reduce G"
    )


def _check_input_information(S: FloatArray, p: int) -> None:
    """Refuse a singular ``Fᵀ R̃⁻¹ F`` (i.e. ``rank(C G) < n_d``)."""
    n_d = S.shape[-1]
    if n_d > p:
        raise unobservable_input_error(p, n_d)
    diag = np.diagonal(S, axis1=-2, axis2=-1)
    scale = np.max(diag, axis=-1)
    # Smallest eigenvalue relative to the largest diagonal entry: scale-invariant rank test.
    lam = np.linalg.eigvalsh(S)[..., 0] if n_d > 1 else diag[..., 0]
    if np.any(~np.isfinite(lam)) or np.any(lam <= _RANK_TOL * scale):
        raise unobservable_input_error(p, n_d)


def uif_gains(
    Sigma: Any, A: Any, G: Any, C: Any, Q: Any, R: Any
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The optimal gains ``M*`` (eq. ``M_k``), ``K*`` (eq. ``state_gain``) and ``Σᵈ``.

    Args:
        Sigma: ``(..., n, n)`` filtered covariance ``Σ_{k-1}``.
        A, G, Q: target matrices for step ``k-1``: ``(..., n, n)``, ``(..., n, n_d)``,
            ``(..., n, n)``.
        C, R: sensor at step ``k``: ``(..., p, n)``, ``(..., p, p)``.

    Returns:
        ``(M, K, Sigma_input)`` of shapes ``(..., n_d, p)``, ``(..., n, p)``,
        ``(..., n_d, n_d)``.

    Raises:
        ModelError: if ``rank(C G) < n_d``.
    """
    C = np.asarray(C, dtype=np.float64)
    G = np.asarray(G, dtype=np.float64)
    P = predicted_covariance(Sigma, A, Q)
    Rt = _sym(C @ P @ _t(C) + np.asarray(R, dtype=np.float64))
    F = C @ G
    Rt_inv_F = np.linalg.solve(Rt, F)  # R̃⁻¹ F
    S = _sym(_t(F) @ Rt_inv_F)  # Fᵀ R̃⁻¹ F
    _check_input_information(S, C.shape[-2])
    Sigma_input = _sym(np.linalg.inv(S))
    M = Sigma_input @ _t(Rt_inv_F)
    K = _t(np.linalg.solve(Rt, C @ P))  # P Cᵀ R̃⁻¹ (R̃ and P symmetric)
    return M, K, Sigma_input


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
    return _sym(Sigma_next)


def uif_covariance_covariance_form(
    Sigma: Any, A: Any, G: Any, C: Any, Q: Any, R: Any
) -> tuple[FloatArray, FloatArray]:
    """``(ρ(Σ), ρᵈ(Σ))`` in the covariance form of eq. ``neat_update``.

    ``Ã = (I − K C)(I − G M C) A``, ``F̃ = −(I − K C)(I − G M C)``,
    ``W̃ = G M − K C G M + K``; ``Σ⁺ = Ã Σ Ãᵀ + F̃ Q F̃ᵀ + W̃ R W̃ᵀ``.
    """
    Sigma = np.asarray(Sigma, dtype=np.float64)
    A = np.asarray(A, dtype=np.float64)
    G = np.asarray(G, dtype=np.float64)
    C = np.asarray(C, dtype=np.float64)
    M, K, Sigma_input = uif_gains(Sigma, A, G, C, Q, R)
    return _covariance_form_update(Sigma, A, G, C, Q, R, M, K), Sigma_input


def uif_covariance_information_form(
    Sigma: Any, A: Any, G: Any, C: Any, Q: Any, R: Any
) -> tuple[FloatArray, FloatArray]:
    """``(ρ(Σ), ρᵈ(Σ))`` in information form (paper appendix, Gillijns & De Moor 2007b).

    With ``Π = P⁻¹``, ``H = Cᵀ R⁻¹ C`` and ``Y = Π + H``:
    ``ρ(Σ)⁻¹ = Y − Π G (Gᵀ Π G)⁻¹ Gᵀ Π`` and, since ``Cᵀ R̃⁻¹ C = Π − Π Y⁻¹ Π``
    (Woodbury), ``ρᵈ(Σ)⁻¹ = Gᵀ (Π − Π Y⁻¹ Π) G``.
    """
    C = np.asarray(C, dtype=np.float64)
    G = np.asarray(G, dtype=np.float64)
    P = predicted_covariance(Sigma, A, Q)
    Pi = _sym(np.linalg.inv(P))
    H = _sym(_t(C) @ np.linalg.solve(np.asarray(R, dtype=np.float64), C))
    Y = Pi + H
    PiG = Pi @ G
    GPiG = _sym(_t(G) @ PiG)
    S = _sym(GPiG - _t(PiG) @ np.linalg.solve(Y, PiG))
    _check_input_information(S, C.shape[-2])
    info_next = _sym(Y - PiG @ np.linalg.solve(GPiG, _t(PiG)))
    return _sym(np.linalg.inv(info_next)), _sym(np.linalg.inv(S))


def uif_covariance(
    Sigma: Any, A: Any, G: Any, C: Any, Q: Any, R: Any, *, form: Form = "information"
) -> tuple[FloatArray, FloatArray]:
    """The covariance maps ``(ρ(Σ), ρᵈ(Σ))`` of eq. ``neat_update``, batched.

    Args:
        Sigma: ``(..., n, n)`` filtered covariance at step ``k-1``.
        A, G, Q: target matrices for the transition ``k-1 → k``.
        C, R: sensor observation matrix ``(..., p, n)`` and noise ``(..., p, p)`` at ``k``.
        form: ``"information"`` (default: fewer inversions, agrees with the covariance form
            to ~1e-12) or ``"covariance"``.

    Returns:
        ``(Sigma_next, Sigma_input)``: ``ρ(Σ)`` of shape ``(..., n, n)`` and
        ``ρᵈ(Σ) = Σᵈ_{k-1}`` of shape ``(..., n_d, n_d)``.

    Raises:
        ModelError: if ``rank(C G) < n_d`` (the unknown input is unobservable).
    """
    if form == "information":
        return uif_covariance_information_form(Sigma, A, G, C, Q, R)
    if form == "covariance":
        return uif_covariance_covariance_form(Sigma, A, G, C, Q, R)
    raise ModelError(f"form must be 'information' or 'covariance'; got {form!r}")


class FilterStep(NamedTuple):
    """Result of one filter step.

    Attributes:
        state: ``ŷ_{k|k}`` ``(n,)``.
        covariance: ``Σ_k`` ``(n, n)``.
        input_estimate: ``d̂_{k-1}`` ``(n_d,)`` (zeros for filters that ignore ``d``).
        input_covariance: ``Σᵈ_{k-1}`` ``(n_d, n_d)`` (NaN for filters that ignore ``d``).
    """

    state: FloatArray
    covariance: FloatArray
    input_estimate: FloatArray
    input_covariance: FloatArray


def uif_step(
    y_hat: Any, Sigma: Any, z: Any, A: Any, G: Any, C: Any, Q: Any, R: Any
) -> FilterStep:
    """One step of the unknown-input filter, eqs. ``pre_without``–``unbias_x_est``.

    ``ŷ⁻ = A ŷ``; ``d̂ = M* (z − C ŷ⁻)``; ``ŷ* = ŷ⁻ + G d̂``; ``ŷ⁺ = ŷ* + K* (z − C ŷ*)``.
    Batched over leading axes like :func:`uif_covariance`.
    """
    A = np.asarray(A, dtype=np.float64)
    G = np.asarray(G, dtype=np.float64)
    C = np.asarray(C, dtype=np.float64)
    y_hat = np.asarray(y_hat, dtype=np.float64)
    z = np.asarray(z, dtype=np.float64)
    M, K, Sigma_input = uif_gains(Sigma, A, G, C, Q, R)
    y_pred = (A @ y_hat[..., None])[..., 0]
    d_hat = (M @ (z - (C @ y_pred[..., None])[..., 0])[..., None])[..., 0]
    y_star = y_pred + (G @ d_hat[..., None])[..., 0]
    y_new = y_star + (K @ (z - (C @ y_star[..., None])[..., 0])[..., None])[..., 0]
    Sigma = np.asarray(Sigma, dtype=np.float64)
    Sigma_next = _covariance_form_update(Sigma, A, G, C, Q, R, M, K)
    return FilterStep(y_new, Sigma_next, d_hat, Sigma_input)
