"""An interacting-multiple-model (IMM) filter over Kalman modes (Blom & Bar-Shalom 1988).

The target ``y' = A y + G d + w`` is modelled as switching between ``M`` Kalman modes that
differ only in their process noise, the unknown input ``d`` being treated as noise:

* mode ``"cv"``: constant velocity with the target's own ``Q`` (``d = 0``);
* mode ``"manoeuvre"``: ``Q + s G Gᵀ``, white noise of variance ``s`` (``manoeuvre_variance``,
  in (m/s²)²) in the directions of ``G``, where the unknown input acts.

The mode follows a Markov chain with transition matrix ``Π``,
``Π[i, j] = P(mode j at k+1 | mode i at k)`` (rows sum to 1). One IMM step from the belief
``(μ_i, ŷ_i, Σ_i)`` (mode probabilities, per-mode means and covariances) with ``z_{k+1}``
(Bar-Shalom, Li & Kirubarajan 2001, Sec. 11.6.6):

1. *mixing*: ``c_j = Σ_i Π[i, j] μ_i``, ``μ_{i|j} = Π[i, j] μ_i / c_j``,
   ``ŷ⁰_j = Σ_i μ_{i|j} ŷ_i``, ``Σ⁰_j = Σ_i μ_{i|j} (Σ_i + (ŷ_i − ŷ⁰_j)(ŷ_i − ŷ⁰_j)ᵀ)``;
2. *mode-matched Kalman updates*: from ``(ŷ⁰_j, Σ⁰_j)`` with ``(A, Q_j)``
   (:func:`~.kalman.kalman_step`), innovation ``ν_j = z − C A ŷ⁰_j`` with covariance
   ``S_j = C (A Σ⁰_j Aᵀ + Q_j) Cᵀ + R`` and Gaussian likelihood
   ``Λ_j = N(ν_j; 0, S_j)``;
3. *mode-probability update*: ``μ'_j = c_j Λ_j / Σ_l c_l Λ_l``;
4. *combination* (moment matching): ``ŷ = Σ_j μ'_j ŷ_j``,
   ``Σ = Σ_j μ'_j (Σ_j + (ŷ_j − ŷ)(ŷ_j − ŷ)ᵀ)``.

The combined ``(ŷ, Σ)`` is the filter's estimate. The IMM does not estimate ``d``: its
steps report NaN input estimates. Planners propagate :class:`ImmMap`, a deterministic
Riccati map with the mode-averaged process noise; :data:`SPEC` is the registry entry.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar, NamedTuple

import numpy as np

from .._keys import Key
from .._validate import FloatArray, as_float_array
from ..errors import ModelError
from ..models._config import config_key
from ..models.target import LinearTarget
from ._linalg import _sym, _t
from .base import (
    CovarianceMap,
    FilterBase,
    FilterSpec,
    FilterStep,
    _check_count,
    _check_k,
    _check_target,
    gaussian_draws,
    psd_factor,
)
from .kalman import _checked_operands as _checked_kalman_operands
from .kalman import _kalman_step, riccati_map_outputs, riccati_successor_outputs

__all__ = [
    "DEFAULT_MANOEUVRE_VARIANCE",
    "DEFAULT_TRANSITION",
    "MODE_NAMES",
    "SPEC",
    "ImmFilter",
    "ImmMap",
    "MixtureBelief",
    "check_transition_matrix",
    "mean_mode_noise",
    "mode_noise",
    "stationary_distribution",
]

#: The modes, in the order of the rows of the transition matrix.
MODE_NAMES: tuple[str, ...] = ("cv", "manoeuvre")
#: Default ``Π``: a manoeuvre starts with probability 0.05 a step and lasts 1/0.1 = 10 steps
#: on average (stationary distribution (2/3, 1/3)).
DEFAULT_TRANSITION: tuple[tuple[float, ...], ...] = ((0.95, 0.05), (0.10, 0.90))
#: Default ``s``: the manoeuvre mode's input variance in the directions of ``G``, (m/s²)².
DEFAULT_MANOEUVRE_VARIANCE = 1.0

#: How far a row of ``Π`` may be from summing to 1.
_ROW_SUM_TOL = 1e-9


def check_transition_matrix(
    value: Any, n_modes: int = len(MODE_NAMES), name: str = "transition"
) -> FloatArray:
    """``value`` as an ``(M, M)`` mode-transition matrix whose rows sum to 1.

    Args:
        value: the matrix, ``Π[i, j] = P(mode j next | mode i now)``.
        n_modes: ``M``.
        name: what the messages call it.

    Raises:
        ModelError: one line starting with ``name`` for a wrong shape, a negative or
            non-finite entry, or a row that does not sum to 1.
    """
    Pi = as_float_array(name, value, ndim=2)
    if Pi.shape != (n_modes, n_modes):
        raise ModelError(
            f"{name} must be a {n_modes} x {n_modes} matrix (one row and one column per"
            f" mode: {', '.join(MODE_NAMES[:n_modes])}); got shape {Pi.shape}"
        )
    if np.any(Pi < 0):
        raise ModelError(f"{name} must have entries >= 0 (probabilities); got {Pi.tolist()}")
    sums = Pi.sum(axis=1)
    bad = np.flatnonzero(np.abs(sums - 1.0) > _ROW_SUM_TOL)
    if bad.size:
        i = int(bad[0])
        raise ModelError(
            f"{name} row {i} sums to {sums[i]:.6g}; each row (the probabilities of the next"
            " mode) must sum to 1"
        )
    return Pi


def stationary_distribution(Pi: FloatArray) -> FloatArray:
    """The stationary distribution ``π = π Π`` of the mode chain (``π ≥ 0``, ``Σ π = 1``).

    The least-squares solution of ``(Πᵀ − I) π = 0`` with ``1ᵀ π = 1``; for a chain with
    several stationary distributions this is the one of least norm.
    """
    M = Pi.shape[0]
    lhs = np.vstack([Pi.T - np.eye(M), np.ones((1, M))])
    rhs = np.concatenate([np.zeros(M), [1.0]])
    pi = np.linalg.lstsq(lhs, rhs, rcond=None)[0]
    pi = np.clip(pi, 0.0, None)
    return pi / pi.sum()


def mode_noise(target: LinearTarget, manoeuvre_variance: float, k: int) -> FloatArray:
    """``(M, n, n)`` process noise of each mode at step ``k``: ``Q`` and ``Q + s G Gᵀ``."""
    _, G, Q = target.matrices(k)
    Q = np.asarray(Q, dtype=np.float64)
    G = np.asarray(G, dtype=np.float64)
    return np.stack([Q, Q + manoeuvre_variance * (G @ G.T)])


def mean_mode_noise(
    target: LinearTarget, transition: FloatArray, manoeuvre_variance: float, k: int
) -> FloatArray:
    """``Q̄_k = Σ_j π_j Q_j``: the modes' noise averaged under the stationary distribution
    ``π`` of the chain, ``= Q + π_m s G Gᵀ``."""
    pi = stationary_distribution(transition)
    return np.asarray(np.einsum("j,jnm->nm", pi, mode_noise(target, manoeuvre_variance, k)))


#: The manoeuvre variance ``s``: declared once, the IMM filter's scenario key
#: (``[filters.imm] manoeuvre_variance``) and the range its filter and map check.
MANOEUVRE_VARIANCE_KEY = Key(
    "float",
    "variance (m/s^2)^2 of the manoeuvre mode's noise in the directions of G",
    low=0.0,
    hint="the manoeuvre mode's input variance, (m/s^2)^2",
)


def _check_manoeuvre_variance(value: Any) -> float:
    """``s`` as a float, checked against :data:`MANOEUVRE_VARIANCE_KEY`."""
    return float(MANOEUVRE_VARIANCE_KEY.check_field("manoeuvre_variance", value))


def _as_transition_tuple(Pi: FloatArray) -> tuple[tuple[float, ...], ...]:
    return tuple(tuple(float(v) for v in row) for row in Pi)


class MixtureBelief(NamedTuple):
    """The IMM's belief: a Gaussian mixture over the modes.

    Attributes:
        mode_probabilities: ``(M,)`` ``μ_j``, summing to 1 (order of :data:`MODE_NAMES`).
        means: ``(M, n)`` per-mode estimates ``ŷ_j``.
        covariances: ``(M, n, n)`` per-mode covariances ``Σ_j``.
        state: ``(n,)`` the moment-matched estimate ``Σ_j μ_j ŷ_j``.
        covariance: ``(n, n)`` the moment-matched covariance (step 4 of the module).
    """

    mode_probabilities: FloatArray
    means: FloatArray
    covariances: FloatArray
    state: FloatArray
    covariance: FloatArray


def moment_match(
    weights: FloatArray, means: FloatArray, covariances: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Mean and covariance of the mixture ``Σ_j w_j N(means_j, covariances_j)``, batched over
    leading axes of ``weights`` ``(..., M)`` (step 4; step 1 with ``w = μ_{·|j}``)."""
    mean = np.einsum("...j,...jn->...n", weights, means)
    spread = means - mean[..., None, :]
    outer = spread[..., :, None] * spread[..., None, :]
    cov = np.einsum("...j,...jnm->...nm", weights, covariances + outer)
    return mean, _sym(cov)


def _mixture_belief(mu: FloatArray, means: FloatArray, covs: FloatArray) -> MixtureBelief:
    state, cov = moment_match(mu, means, covs)
    return MixtureBelief(mu, means, covs, state, cov)


def _gaussian_log_likelihood(innovation: FloatArray, S: FloatArray) -> FloatArray:
    """``log N(ν; 0, S)`` batched over the leading axis (the modes)."""
    L = np.linalg.cholesky(S)
    white = np.linalg.solve(L, innovation[..., None])[..., 0]
    log_det = 2.0 * np.sum(np.log(np.diagonal(L, axis1=-2, axis2=-1)), axis=-1)
    p = innovation.shape[-1]
    return np.asarray(-0.5 * (np.sum(white**2, axis=-1) + log_det + p * np.log(2.0 * np.pi)))


@dataclass(frozen=True)
class ImmMap(CovarianceMap):
    """The IMM's deterministic covariance map for planning: a Riccati map with the
    mode-averaged process noise.

    ``ρ(Σ) = (P⁻¹ + Cᵀ R⁻¹ C)⁻¹`` with ``P = A Σ Aᵀ + Q̄``, where
    ``Q̄ = Σ_j π_j Q_j = Q + π_m s G Gᵀ`` averages the modes' noise under the stationary
    distribution ``π`` of the chain (:func:`stationary_distribution`; ``π_m`` is the
    manoeuvre mode's share). It is the covariance of the Kalman filter for a target whose
    noise is the IMM's noise on average over a long run; it ignores the mixture's spread
    term, so it is a planning surrogate of the IMM's covariance, not the covariance itself.
    ``ρᵈ`` is NaN (the IMM does not estimate ``d``).

    Certifiable, because it is a Riccati map with a fixed PSD ``Q̄``. Proof (with
    ``H = Cᵀ R⁻¹ C`` the sensor information):

    * *monotone in Σ*: ``Σ₁ ⪯ Σ₂`` gives ``P₁ ⪯ P₂``, so ``P₁⁻¹ ⪰ P₂⁻¹``,
      ``P₁⁻¹ + H ⪰ P₂⁻¹ + H`` and ``ρ(Σ₁) ⪯ ρ(Σ₂)`` (inversion reverses ``⪯`` on positive
      definite matrices);
    * *decreasing in H*: ``H₁ ⪯ H₂`` gives ``P⁻¹ + H₁ ⪯ P⁻¹ + H₂``, so
      ``ρ_{H₂}(Σ) ⪯ ρ_{H₁}(Σ)``;
    * *concave in Σ*: ``ρ(Σ) = min_K (I − K C) P (I − K C)ᵀ + K R Kᵀ`` (the minimum in the
      Loewner order, attained at the Kalman gain) is a pointwise minimum of functions affine
      in ``P``, hence concave in ``P``, and ``P`` is affine in ``Σ``.

    ``tests/estimation/test_imm.py`` checks all three on random PSD orderings.
    """

    target: LinearTarget
    transition: tuple[tuple[float, ...], ...] = DEFAULT_TRANSITION
    manoeuvre_variance: float = DEFAULT_MANOEUVRE_VARIANCE

    #: The IMM does not estimate ``d``: ``ρᵈ`` is NaN.
    estimates_input: ClassVar[bool] = False
    #: A Riccati map with a fixed noise: monotone and concave (proof in the docstring).
    certifiable: ClassVar[bool] = True
    #: The IMM runs whatever ``C G`` is.
    needs_observable_input: ClassVar[bool] = False
    #: One compiled pass per parent (:func:`~.kalman.riccati_successors`).
    fused_successors: ClassVar[bool] = True

    def __post_init__(self) -> None:
        _check_target(self.target)
        Pi = check_transition_matrix(self.transition)
        object.__setattr__(self, "transition", _as_transition_tuple(Pi))
        s = _check_manoeuvre_variance(self.manoeuvre_variance)
        object.__setattr__(self, "manoeuvre_variance", s)

    def mean_noise(self, k: int) -> FloatArray:
        """``Q̄_k = Σ_j π_j Q_j`` (the process noise of the map, :func:`mean_mode_noise`)."""
        return mean_mode_noise(self.target, np.asarray(self.transition), self.manoeuvre_variance, k)

    def __call__(self, Sigma: Any, C: Any, R: Any, k: int = 0) -> tuple[FloatArray, FloatArray]:
        """``(ρ(Σ), NaN)`` for validated data (the planners' fast path)."""
        A = self.target.matrices(k)[0]
        return riccati_map_outputs(Sigma, A, C, self.mean_noise(k), R, self.target.n_d)

    def successors_with_log_det(
        self, Sigma: Any, m: int, C: Any, R: Any, k: int = 0, *, compiled: bool = False
    ) -> tuple[FloatArray, FloatArray, FloatArray | None]:
        """``(ρ, NaN, log det ρ or None)`` of every node's ``m`` successors (see
        :meth:`~.kalman.KalmanMap.successors_with_log_det`)."""
        A = self.target.matrices(k)[0]
        return riccati_successor_outputs(
            Sigma, m, A, C, self.mean_noise(k), R, self.target.n_d, compiled=compiled
        )

    def checked(self, Sigma: Any, C: Any, R: Any, k: int = 0) -> tuple[FloatArray, FloatArray]:
        """``(ρ(Σ), NaN)`` after validating the arguments as
        :func:`~.kalman.kalman_covariance` does.

        Raises:
            ModelError: one line naming the argument (``Sigma``, ``C``, ``R`` or ``k``).
        """
        k_ = _check_k(k, "ImmMap")
        A = self.target.matrices(k_)[0]
        S, _, C_, _, R_ = _checked_kalman_operands("ImmMap", (Sigma, A, C, self.mean_noise(k_), R))
        return self(S, C_, R_, k_)


@dataclass(frozen=True)
class ImmFilter(FilterBase):
    """The IMM filter (Blom & Bar-Shalom 1988) with a constant-velocity and a manoeuvre mode.

    See the module for the modes and the equations. The belief is a :class:`MixtureBelief`;
    :meth:`initial_belief` starts every mode at ``N(ŷ_0, Σ_0)`` with the chain's stationary
    distribution as mode probabilities. :meth:`update` / :meth:`step` take only ``(ŷ, Σ)``,
    so they start from that belief at every call; a closed loop keeps the modes with
    :meth:`update_belief` (as :meth:`run` does).

    Attributes:
        target: the target model (its ``A``, ``G``, ``Q``).
        transition: ``Π`` (rows: the current mode, columns: the next; rows sum to 1),
            default :data:`DEFAULT_TRANSITION`.
        manoeuvre_variance: ``s`` of the manoeuvre mode, default
            :data:`DEFAULT_MANOEUVRE_VARIANCE`.

    Both parameters are scenario keys (``[filters.imm]``), declared here with
    :func:`~infoacq.models._config.config_key`.

    Raises:
        ModelError: for a transition matrix that is not ``2 x 2`` with rows summing to 1, or
            a negative manoeuvre variance.
    """

    transition: tuple[tuple[float, ...], ...] = config_key(
        DEFAULT_TRANSITION,
        kind="matrix",
        rows=len(MODE_NAMES),
        length=len(MODE_NAMES),
        doc="mode-transition matrix: row i gives the probabilities of the next mode after"
        f" mode i (modes {', '.join(MODE_NAMES)}); rows sum to 1",
    )
    manoeuvre_variance: float = config_key(
        DEFAULT_MANOEUVRE_VARIANCE, declared=MANOEUVRE_VARIANCE_KEY
    )
    map_type: ClassVar[type[CovarianceMap]] = ImmMap
    #: :func:`~.base.psd_factor` of :meth:`mode_noise` by step (computed once per step).
    _noise_factors: dict[int, FloatArray] = field(
        init=False, repr=False, compare=False, default_factory=dict
    )

    def __post_init__(self) -> None:
        super().__post_init__()
        Pi = check_transition_matrix(self.transition)
        object.__setattr__(self, "transition", _as_transition_tuple(Pi))
        s = _check_manoeuvre_variance(self.manoeuvre_variance)
        object.__setattr__(self, "manoeuvre_variance", s)

    @classmethod
    def check_parameters(cls, parameters: Mapping[str, Any], where: str) -> None:
        """What the declared keys cannot say: the rows of ``transition`` sum to 1
        (:func:`check_transition_matrix`; a scenario calls this once, on load).

        Raises:
            ModelError: naming ``where.transition``.
        """
        check_transition_matrix(parameters["transition"], name=f"{where}.transition")

    @property
    def transition_matrix(self) -> FloatArray:
        """``Π`` as an ``(M, M)`` array."""
        return np.array(self.transition, dtype=np.float64)

    def mode_noise(self, k: int) -> FloatArray:
        """``(M, n, n)`` the modes' process noise ``Q_j`` at step ``k``."""
        return mode_noise(self.target, self.manoeuvre_variance, k)

    def _mode_noise_factor(self, k: int) -> FloatArray:
        """``psd_factor(mode_noise(k))``, remembered (the sampler draws with it at every
        plan)."""
        factor = self._noise_factors.get(k)
        if factor is None:
            factor = self._noise_factors[k] = psd_factor(self.mode_noise(k))
            factor.setflags(write=False)
        return factor

    def _belief_from(self, y: FloatArray, S: FloatArray) -> MixtureBelief:
        mu = stationary_distribution(self.transition_matrix)
        M = mu.shape[0]
        means = np.broadcast_to(y, (M, *y.shape)).copy()
        covs = np.broadcast_to(S, (M, *S.shape)).copy()
        return _mixture_belief(mu, means, covs)

    def update_belief(
        self, belief: Any, z: FloatArray, C: FloatArray, R: FloatArray, k: int
    ) -> tuple[MixtureBelief, FilterStep]:
        """One IMM step (mixing, mode-matched Kalman updates, mode probabilities,
        combination; see the module), unchecked.

        Returns:
            The new :class:`MixtureBelief` and the :class:`~.base.FilterStep` of its combined
            estimate (input estimate and covariance NaN).
        """
        Pi = self.transition_matrix
        mu = np.asarray(belief.mode_probabilities, dtype=np.float64)
        predicted = mu @ Pi  # c_j
        mixing = Pi * mu[:, None] / np.where(predicted > 0, predicted, 1.0)[None, :]  # μ_{i|j}
        x0, P0 = moment_match(mixing.T, belief.means[None], belief.covariances[None])
        A = np.asarray(self.target.matrices(k)[0], dtype=np.float64)
        Qs = self.mode_noise(k)
        res = _kalman_step(x0, P0, z, A, C, Qs, R)
        C = np.asarray(C, dtype=np.float64)
        innovation = z - x0 @ (C @ A).T
        S = _sym(C @ (A @ P0 @ A.T + Qs) @ _t(C) + R)
        log_w = np.log(np.where(predicted > 0, predicted, 1.0)) + _gaussian_log_likelihood(
            innovation, S
        )
        log_w = np.where(predicted > 0, log_w, -np.inf)
        w = np.exp(log_w - np.max(log_w))
        new = _mixture_belief(w / w.sum(), res.state, res.covariance)
        n_d = self.target.n_d
        step = FilterStep(
            new.state, new.covariance, np.full(n_d, np.nan), np.full((n_d, n_d), np.nan)
        )
        return new, step

    def update(
        self, y: FloatArray, S: FloatArray, z: FloatArray, C: FloatArray, R: FloatArray, k: int
    ) -> FilterStep:
        """One IMM step from the belief :meth:`initial_belief` ``(y, S)`` (unchecked)."""
        return self.update_belief(self._belief_from(y, S), z, C, R, k)[1]

    def process_noise(self, k: int) -> FloatArray:
        """The mode-averaged ``Q̄_k`` of :class:`ImmMap` (:func:`mean_mode_noise`)."""
        return mean_mode_noise(self.target, self.transition_matrix, self.manoeuvre_variance, k)

    def sample_trajectories(
        self, belief: Any, k0: int, N: int, K: int, rng: np.random.Generator
    ) -> FloatArray:
        """``K`` target paths over ``N`` steps from time ``k0`` under the IMM's model.

        Row ``[i, 0]``: a mode drawn from ``belief.mode_probabilities``, then the state from
        that mode's Gaussian ``N(ŷ_j, Σ_j)``. Each step ``t = k0 … k0 + N − 1``: the next
        mode is drawn from row ``Π[mode]`` of the chain, then ``y_{t+1} = A_t y_t + w_t``
        with ``w_t ~ N(0, Q_{mode})`` of that (new) mode, as in the filter's prediction.

        Returns:
            ``(K, N + 1, n_y)`` sampled target states.

        Raises:
            ModelError: for a negative ``k0`` or ``N``, or ``K < 1``.
        """
        k0, N, K = _check_k(k0), _check_count("N", N, 0), _check_count("K", K, 1)
        Pi = self.transition_matrix
        mu = np.asarray(belief.mode_probabilities, dtype=np.float64)
        n = self.target.n_y
        out = np.empty((K, N + 1, n))
        mode = _draw_modes(np.broadcast_to(mu, (K, mu.shape[0])), rng)
        factors = psd_factor(np.asarray(belief.covariances, dtype=np.float64))
        means = np.asarray(belief.means, dtype=np.float64)
        out[:, 0] = gaussian_draws(means[mode], factors[mode], rng)
        for t in range(N):
            mode = _draw_modes(Pi[mode], rng)
            A = np.asarray(self.target.matrices(k0 + t)[0], dtype=np.float64)
            noise = self._mode_noise_factor(k0 + t)
            out[:, t + 1] = gaussian_draws(out[:, t] @ A.T, noise[mode], rng)
        return out


def _draw_modes(probabilities: FloatArray, rng: np.random.Generator) -> Any:
    """One mode index per row of ``probabilities`` ``(K, M)`` (inverse-CDF draws)."""
    u = np.asarray(rng.random(probabilities.shape[0]), dtype=np.float64)
    cdf = np.cumsum(probabilities, axis=1)
    return np.minimum(np.sum(cdf <= u[:, None], axis=1), probabilities.shape[1] - 1)


#: The IMM filter's entry in :data:`~.registry.FILTERS`.
SPEC = FilterSpec(
    "imm",
    ImmFilter,
    "interacting multiple models (Blom & Bar-Shalom 1988): a constant-velocity and a"
    " manoeuvre Kalman mode",
)
