"""The shared abstractions of every filter: its step, belief, covariance map and spec.

* :class:`FilterStep` (one step) and :class:`FilterRun` (a whole sequence): what a filter
  returns; :class:`Belief`: what it carries from one step to the next;
* :class:`CovarianceMap`: ``(Σ, C, R, k) -> (ρ(Σ), ρᵈ(Σ))``, what planners propagate;
* :class:`SequentialFilter` and :class:`FilterBase`: the filter objects' interface, and the
  validation and run loop every filter shares; :class:`FilterSpec`: a registry entry.

Each filter has one module (:mod:`~.uif`, :mod:`~.kalman`, :mod:`~.imm`) with its
numerics, map, filter class and ``SPEC``. Time indexing follows the paper: ``step(..., k)``
takes ``(ŷ_{k|k}, Σ_k)`` and ``z_{k+1}`` to ``(ŷ_{k+1|k+1}, Σ_{k+1}, d̂_k, Σᵈ_k)``. How a
filter is used, the validated and fast paths: ``docs/guide/how-it-works.md``, "The
filters' shared interface".
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, fields, is_dataclass
from typing import Any, ClassVar, NamedTuple, Protocol

import numpy as np

from .._validate import FloatArray, as_float_array, as_matrix, check_covariance
from ..errors import ModelError
from ..models.target import LinearTarget, TimeVaryingTarget
from ._checks import check_operands, linalg_errors

__all__ = [
    "Belief",
    "CovarianceMap",
    "FilterBase",
    "FilterRun",
    "FilterSpec",
    "FilterStep",
    "GaussianBelief",
    "SequentialFilter",
    "gaussian_draws",
    "psd_factor",
]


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


class FilterRun(NamedTuple):
    """Result of :meth:`UnknownInputFilter.run` / :meth:`KalmanFilter.run` over ``T`` steps.

    Row ``t`` holds the result of the step that processed measurement ``t`` (``z_{t+1}``).

    Attributes:
        states: ``(T, n)`` filtered estimates ``ŷ_{t+1|t+1}``.
        covariances: ``(T, n, n)`` error covariances ``Σ_{t+1}``.
        input_estimates: ``(T, n_d)`` unknown-input estimates ``d̂_t`` (zeros for the Kalman
            filter, which does not estimate ``d``; NaN for the IMM filter).
        input_covariances: ``(T, n_d, n_d)`` input error covariances ``Σᵈ_t`` (NaN for the
            Kalman and IMM filters).
    """

    states: FloatArray
    covariances: FloatArray
    input_estimates: FloatArray
    input_covariances: FloatArray


class Belief(Protocol):
    """What every filter's belief offers: the (moment-matched) estimate and covariance."""

    @property
    def state(self) -> FloatArray:
        """``(n,)`` the estimate ``ŷ`` (the mean of the belief)."""
        ...

    @property
    def covariance(self) -> FloatArray:
        """``(n, n)`` its error covariance ``Σ`` (the belief's covariance)."""
        ...


class GaussianBelief(NamedTuple):
    """The belief of a Gaussian filter (unknown-input, Kalman): ``N(state, covariance)``."""

    state: FloatArray
    covariance: FloatArray


class CovarianceMap(ABC):
    """``(Σ, C, R, k) -> (ρ(Σ), ρᵈ(Σ))`` batched over leading axes: the base of every
    covariance map (a filter's ``map_type``).

    Class attributes declare what planners and the certificate may assume:
    ``estimates_input`` (``ρᵈ`` is meaningful), ``certifiable`` (the map is monotone and
    concave in ``Σ`` and monotone in the sensor information, which the certificate's proof
    needs, ``docs/research/certificate.md``), ``needs_observable_input`` (``rank(C G) = n_d``
    is required at every step) and ``fused_successors`` (the map overrides
    :meth:`successors_with_log_det` with one pass over the parents that takes the sensors'
    :class:`~.kalman.ScaledNoise` and a ``compiled`` kernel choice). A subclass implements
    :meth:`__call__`; the defaults of the other members are correct for any map.
    """

    #: The target model the map is bound to (a field of every map).
    target: LinearTarget

    estimates_input: ClassVar[bool] = False
    certifiable: ClassVar[bool] = False
    needs_observable_input: ClassVar[bool] = False
    fused_successors: ClassVar[bool] = False

    @property
    def n_d(self) -> int:
        """Dimension of the unknown input."""
        return self.target.n_d

    @abstractmethod
    def __call__(self, Sigma: Any, C: Any, R: Any, k: int = 0) -> tuple[FloatArray, FloatArray]:
        """``(ρ(Σ), ρᵈ(Σ))`` for validated data (the planners' fast path)."""

    def successors_with_log_det(
        self, Sigma: Any, m: int, C: Any, R: Any, k: int = 0, *, compiled: bool = False
    ) -> tuple[FloatArray, FloatArray, FloatArray | None]:
        """``(ρ, ρᵈ, log det ρ or None)`` of the ``m`` successors of every node ``Sigma[l]``
        (row ``l m + j``; ``C``, ``R`` one per row): by default the map of ``Sigma`` with
        each parent repeated ``m`` times, and no ``log det``. ``compiled`` is a kernel
        choice of the fused maps (``fused_successors``) and is ignored here."""
        rho, rho_input = self(np.repeat(Sigma, m, axis=0), C, R, k)
        return rho, rho_input, None

    def checked(self, Sigma: Any, C: Any, R: Any, k: int = 0) -> tuple[FloatArray, FloatArray]:
        """``(ρ(Σ), ρᵈ(Σ))`` for data that has not been validated: by default the operands
        as float arrays and a factorisation failure as a one-line :class:`ModelError`."""
        where = type(self).__name__
        k_ = _check_k(k, where)
        S, C_, R_ = (np.asarray(a, dtype=np.float64) for a in (Sigma, C, R))
        with linalg_errors(where):
            return self(S, C_, R_, k_)


def _check_target(target: Any) -> None:
    if not isinstance(target, LinearTarget):
        raise ModelError(
            "target must be a LinearTarget (e.g. constant_velocity_target());"
            f" got {type(target).__name__}"
        )


class SequentialFilter(Protocol):
    """What a filter object offers: one validated step, the unchecked fast step and a
    validated run. ``map_type`` is the covariance map whose ``ρ`` the steps' covariances
    follow (what planners predict)."""

    map_type: ClassVar[type[CovarianceMap]]

    @property
    def estimates_input(self) -> bool:
        """Whether the filter estimates the unknown input ``d``."""
        ...

    def step(self, y_hat: Any, Sigma: Any, z: Any, C: Any, R: Any, k: int = 0) -> FilterStep: ...

    def update(
        self, y: FloatArray, S: FloatArray, z: FloatArray, C: FloatArray, R: FloatArray, k: int
    ) -> FilterStep: ...

    def run(self, y0: Any, Sigma0: Any, measurements: Any, C: Any, R_seq: Any) -> FilterRun: ...

    def run_beliefs(
        self, y0: Any, Sigma0: Any, measurements: Any, C: Any, R_seq: Any
    ) -> tuple[FilterRun, tuple[Any, ...]]: ...

    def initial_belief(self, y0: Any, Sigma0: Any) -> Any: ...

    def update_belief(
        self, belief: Any, z: FloatArray, C: FloatArray, R: FloatArray, k: int
    ) -> tuple[Any, FilterStep]: ...

    def sample_trajectories(
        self, belief: Any, k0: int, N: int, K: int, rng: np.random.Generator
    ) -> FloatArray: ...


def _check_k(k: Any, where: str = "") -> int:
    """``k`` as a time step, an integer ``>= 0`` (``where`` starts the message)."""
    if isinstance(k, bool) or not isinstance(k, int | np.integer) or k < 0:
        prefix = f"{where}: " if where else ""
        raise ModelError(f"{prefix}k (time step) must be an integer >= 0; got {k!r}")
    return int(k)


def _check_state(name: str, value: Any, n: int) -> FloatArray:
    y = as_float_array(name, value, ndim=1)
    if y.shape != (n,):
        raise ModelError(f"{name} must have shape ({n},) (the target state); got {y.shape}")
    return y


def _check_count(name: str, value: Any, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
        raise ModelError(f"{name} must be an integer >= {low}; got {value!r}")
    return int(value)


def psd_factor(S: FloatArray) -> FloatArray:
    """A factor ``L`` with ``L Lᵀ = S`` for a symmetric PSD ``S`` (batched), from its
    eigendecomposition, so that a singular ``S`` (e.g. a rank-deficient ``Q``) is allowed."""
    w, V = np.linalg.eigh(S)
    return V * np.sqrt(np.clip(w, 0.0, None))[..., None, :]


def gaussian_draws(mean: FloatArray, factor: FloatArray, rng: np.random.Generator) -> FloatArray:
    """One draw of ``N(mean[i], L[i] L[i]ᵀ)`` per row ``i`` of ``mean`` ``(K, n)``, with
    ``factor`` ``L`` of shape ``(n, n)`` (shared) or ``(K, n, n)`` (:func:`psd_factor`)."""
    e = rng.standard_normal(mean.shape)
    if factor.ndim == 2:
        return mean + e @ factor.T
    return mean + (factor @ e[..., None])[..., 0]


@dataclass(frozen=True)
class FilterBase:
    """Validation and the run loop shared by every filter; a subclass sets ``map_type`` and
    supplies ``update`` (``docs/guide/extending.md`` adds a filter this way)."""

    target: LinearTarget
    map_type: ClassVar[type[CovarianceMap]]

    def __post_init__(self) -> None:
        _check_target(self.target)

    @property
    def estimates_input(self) -> bool:
        """Whether the filter estimates the unknown input (declared by its map)."""
        return self.map_type.estimates_input

    def parameters(self) -> dict[str, Any]:
        """The filter's parameters (its constructor fields other than ``target``), by name;
        the covariance map takes the same ones."""
        return {
            f.name: getattr(self, f.name) for f in fields(self) if f.init and f.name != "target"
        }

    def covariance_map(self) -> CovarianceMap:
        """The covariance map of this filter for its target (what planners propagate)."""
        return self.map_type(self.target, **self.parameters())  # type: ignore[call-arg]

    def initial_belief(self, y0: Any, Sigma0: Any) -> Any:
        """The belief ``N(ŷ_0, Σ_0)`` to start filtering from (validated).

        Raises:
            ModelError: for a ``y0`` that is not an ``(n,)`` finite vector or a ``Sigma0``
                that is not symmetric positive definite.
        """
        n = self.target.n_y
        y = _check_state("y0", y0, n).copy()
        S = check_covariance("Sigma0", Sigma0, n=n, strict=True).copy()
        return self._belief_from(y, S)

    def _belief_from(self, y: FloatArray, S: FloatArray) -> Any:
        """The filter's belief made from one Gaussian ``N(y, S)`` (unchecked)."""
        return GaussianBelief(y, S)

    def update_belief(
        self, belief: Any, z: FloatArray, C: FloatArray, R: FloatArray, k: int
    ) -> tuple[Any, FilterStep]:
        """One unchecked step of the belief with the measurement ``z_{k+1}`` (``C``, ``R``).

        Returns:
            ``(new belief, FilterStep)``; the step is the combined estimate, for a Gaussian
            filter exactly what :meth:`update` gives from ``(belief.state,
            belief.covariance)``.
        """
        res = self.update(belief.state, belief.covariance, z, C, R, k)
        return GaussianBelief(res.state, res.covariance), res

    def process_noise(self, k: int) -> FloatArray:
        """The covariance of ``w_k`` in the filter's motion model (``Q_k``; the unknown input
        taken as zero)."""
        return np.asarray(self.target.matrices(k)[2], dtype=np.float64)

    def sample_trajectories(
        self, belief: Any, k0: int, N: int, K: int, rng: np.random.Generator
    ) -> FloatArray:
        """``K`` target paths over ``N`` steps from time ``k0`` under the filter's own model.

        Row ``[i, 0]`` is drawn from the belief ``N(ŷ, Σ)``, then ``y_{t+1} = A_t y_t + w_t``
        with ``w_t ~ N(0, Q_t)`` (:meth:`process_noise`, the unknown input taken as zero),
        ``t = k0 … k0 + N − 1``. The draws use only ``rng`` (reproducible from its seed).

        Returns:
            ``(K, N + 1, n_y)`` sampled target states.

        Raises:
            ModelError: for a negative ``k0`` or ``N``, or ``K < 1``.
        """
        k0, N, K = _check_k(k0), _check_count("N", N, 0), _check_count("K", K, 1)
        n = self.target.n_y
        out = np.empty((K, N + 1, n))
        mean = np.broadcast_to(np.asarray(belief.state, dtype=np.float64), (K, n))
        factor = psd_factor(np.asarray(belief.covariance, dtype=np.float64))
        out[:, 0] = gaussian_draws(mean, factor, rng)
        for t in range(N):
            A = np.asarray(self.target.matrices(k0 + t)[0], dtype=np.float64)
            noise = psd_factor(self.process_noise(k0 + t))
            out[:, t + 1] = gaussian_draws(out[:, t] @ A.T, noise, rng)
        return out

    def update(
        self, y: FloatArray, S: FloatArray, z: FloatArray, C: FloatArray, R: FloatArray, k: int
    ) -> FilterStep:
        """One step without validation (the fast path for validated closed loops).

        Same arguments and result as :meth:`step`, which validates them first.
        """
        raise NotImplementedError

    def step(self, y_hat: Any, Sigma: Any, z: Any, C: Any, R: Any, k: int = 0) -> FilterStep:
        """One filter step from ``(ŷ_{k|k}, Σ_k)`` with the measurement ``z_{k+1}``.

        Args:
            y_hat: ``(n,)`` current estimate.
            Sigma: ``(n, n)`` its error covariance, symmetric positive definite.
            z: ``(p,)`` the next measurement.
            C: ``(p, n)`` its observation matrix.
            R: ``(p, p)`` its noise covariance, symmetric positive definite.
            k: time step of the transition ``k → k+1`` (selects ``A_k, G_k, Q_k``).

        Returns:
            The :class:`FilterStep` ``(ŷ_{k+1|k+1}, Σ_{k+1}, d̂_k,
            Σᵈ_k)``.

        Raises:
            ModelError: on a wrong shape, a non-finite value, a ``Sigma`` or ``R`` that is not
                symmetric positive definite (validated as :func:`~.uif.uif_step`, and
                definite as in :meth:`run`), a
                ``k`` beyond a time-varying target's horizon,
                or (unknown-input filter) ``rank(C G) < n_d``.
        """
        k_ = _check_k(k)
        A, G, Q = self.target.matrices(k_)
        where = f"{type(self).__name__}.step"
        singular: set[str] = set()
        ops = check_operands(
            where,
            {"A": A, "G": G, "Q": Q, "C": C, "y_hat": y_hat, "Sigma": Sigma, "z": z, "R": R},
            None,
            singular,
        )
        for name in ("y_hat", "Sigma", "z", "C", "R"):
            if ops[name].ndim != (1 if name in ("y_hat", "z") else 2):
                raise ModelError(
                    f"{where}: {name} must not have batch axes (one filter step); got shape"
                    f" {ops[name].shape}"
                )
        for name in ("Sigma", "R"):  # as run(): a filter's covariances are definite
            if name in singular:
                raise ModelError(
                    f"{where}: {name} must be positive definite (it is only semi-definite); add"
                    " a small multiple of the identity"
                )
        return self.update(ops["y_hat"], ops["Sigma"], ops["z"], ops["C"], ops["R"], k_)

    def run(self, y0: Any, Sigma0: Any, measurements: Any, C: Any, R_seq: Any) -> FilterRun:
        """Filter a whole measurement sequence; :meth:`run_beliefs` without the beliefs."""
        return self.run_beliefs(y0, Sigma0, measurements, C, R_seq)[0]

    def run_beliefs(
        self, y0: Any, Sigma0: Any, measurements: Any, C: Any, R_seq: Any
    ) -> tuple[FilterRun, tuple[Any, ...]]:
        """Filter a whole measurement sequence ``z_1..z_T``, validating everything once.

        Args:
            y0: ``(n,)`` initial estimate ``ŷ_{0|0}`` (unbiased for an unbiased filter).
            Sigma0: ``(n, n)`` its error covariance, symmetric positive definite.
            measurements: ``(T, p)`` measurements ``z_1..z_T``.
            C: ``(p, n)`` observation matrix shared by all steps, or ``(T, p, n)``.
            R_seq: ``(T, p, p)`` measurement noise covariances, each symmetric PD.

        Returns:
            :class:`FilterRun` with ``T`` rows (step ``t`` uses the target matrices of
            ``k = t``), and the ``T`` beliefs after each step (:meth:`update_belief`; for the
            IMM its mode probabilities, per-mode means and covariances).

        Raises:
            ModelError: as :meth:`step`, naming the offending argument, and the step for
                errors found while filtering (``rank(C G) < n_d``).
        """
        n = self.target.n_y
        y = _check_state("y0", y0, n)
        S = check_covariance("Sigma0", Sigma0, n=n, strict=True)
        Z = as_matrix("measurements", measurements)
        T, p = Z.shape
        C_ = as_float_array("C", C)
        if C_.ndim == 2:
            C_ = np.broadcast_to(C_, (T, *C_.shape))
        if C_.shape != (T, p, n):
            raise ModelError(
                f"C must have shape ({p}, {n}) or ({T}, {p}, {n}) for {T} measurements of size"
                f" {p} of a {n}-dimensional target; got {np.shape(C)}"
            )
        R_ = as_float_array("R_seq", R_seq)
        if R_.shape != (T, p, p):
            raise ModelError(
                f"R_seq must have shape ({T}, {p}, {p}) (one noise covariance per measurement);"
                f" got {R_.shape}"
            )
        if T:
            check_covariance("R_seq", R_, n=p, batch=True, strict=True)
        if isinstance(self.target, TimeVaryingTarget) and self.target.steps < T:
            raise ModelError(
                f"{T} measurements need target matrices for steps 0..{T - 1}, but the"
                f" time-varying target is defined for steps 0..{self.target.steps - 1}"
            )
        n_d = self.target.n_d
        beliefs = []
        belief = self._belief_from(y, S)
        out = FilterRun(
            np.empty((T, n)), np.empty((T, n, n)), np.empty((T, n_d)), np.empty((T, n_d, n_d))
        )
        for t in range(T):
            try:
                belief, res = self.update_belief(belief, Z[t], C_[t], R_[t], t)
            except ModelError as exc:
                raise ModelError(f"at step {t} (measurement {t}): {exc}") from exc
            beliefs.append(belief)
            out.states[t] = res.state
            out.covariances[t] = res.covariance
            out.input_estimates[t] = res.input_estimate
            out.input_covariances[t] = res.input_covariance
        return out, tuple(beliefs)


@dataclass(frozen=True)
class FilterSpec:
    """A registered filter.

    Attributes:
        name: the name used by planning problems and scenario files (``filter = "uif"``).
        filter_type: the filter class (constructed with the target model).
        summary: one line saying what the filter is.
    """

    name: str
    filter_type: type[Any]
    summary: str

    @property
    def map_type(self) -> type[CovarianceMap]:
        """The covariance-map class planners propagate."""
        return self.filter_type.map_type

    @property
    def estimates_input(self) -> bool:
        """Whether the filter estimates the unknown input ``d`` (``ρᵈ`` is meaningful)."""
        return bool(self.map_type.estimates_input)

    @property
    def certifiable(self) -> bool:
        """Whether the certificate's proof applies to the filter's covariance map."""
        return bool(self.map_type.certifiable)

    @property
    def needs_observable_input(self) -> bool:
        """Whether the filter needs ``rank(C G) = n_d``."""
        return bool(self.map_type.needs_observable_input)

    @property
    def parameters(self) -> dict[str, Any]:
        """The filter's parameters and their defaults: the fields of its (dataclass) class
        other than ``target``, declared there once (e.g. the IMM's ``transition``). Its
        covariance map takes the same keyword arguments."""
        if not is_dataclass(self.filter_type):
            return {}
        return {
            f.name: f.default for f in fields(self.filter_type) if f.name != "target" and f.init
        }

    def _check_parameters(self, parameters: dict[str, Any]) -> None:
        unknown = sorted(set(parameters) - set(self.parameters))
        if unknown:
            taken = ", ".join(self.parameters) or "none"
            raise ModelError(
                f"filter {self.name!r} takes no parameter {unknown[0]!r}; its parameters are"
                f" {taken}"
            )

    def make_filter(self, target: LinearTarget, **parameters: Any) -> SequentialFilter:
        """The filter object for ``target`` (``parameters``: see :attr:`parameters`; the
        defaults otherwise).

        Raises:
            ModelError: for a parameter the filter does not take, or a value it refuses.
        """
        self._check_parameters(parameters)
        return self.filter_type(target, **parameters)

    def make_map(self, target: LinearTarget, **parameters: Any) -> CovarianceMap:
        """The covariance map for ``target`` (with the filter's ``parameters``).

        Raises:
            ModelError: for a parameter the filter does not take, or a value it refuses.
        """
        self._check_parameters(parameters)
        return self.map_type(target, **parameters)  # type: ignore[call-arg]
