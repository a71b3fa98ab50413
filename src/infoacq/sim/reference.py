"""A filter-independent information metric: every policy's path re-scored by one filter.

``log det Σ_k`` (eq. ``problem_reduce``) is each policy's *own* filter's bookkeeping: at the
same measurements the Kalman filter, which trusts its motion model in the directions of
``G``, reports a smaller covariance than the unknown-input filter, so the logged costs of
policies with different filters are not comparable (:mod:`infoacq.sim.metrics`). Here the
robot path each policy realised is re-scored by one *reference* filter for all of them (each
of :data:`REFERENCE_FILTERS` in turn): its covariance recursion ``Σ_{k+1} = ρ(Σ_k, C, R)``
(eq. ``neat_update`` for the unknown-input filter, the Riccati map for the Kalman filter)
runs from the run's common prior ``Σ_0`` with ``C`` and ``R`` of the *true* measurements:

* ``R_k = R(x_k, y_k)`` at the robot's and the true target's positions where the sensor
  detected the target, and the sensor's miss covariance where it did not, as the closed loop
  feeds a filter when misses are reported (:mod:`infoacq.sim.episode`);
* the covariance does not depend on the readings, so none is needed.

The comparison window of a run is the steps ``k = 1..w`` before ANY policy's first miss
(``w = min over policies of k* − 1``, :func:`~infoacq.sim.tracking.first_miss_step`): every
policy is scored on the same steps, all of them detections. Per policy the study reports the
mean over runs of the window's mean ``log det`` and of its final value (at ``k = w``), each
with a Student-t interval of the mean over runs, and the window's length; a run whose first
miss comes at ``k = 1`` has an empty window and does not count.

Everything here is a pure function of stored results (robot and true target states,
``in_range``, ``Σ_0``) and the scenario's sensor and target models; the covariance maps run
batched over runs and policies.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike, NDArray
from scipy import stats

from .._validate import FloatArray
from ..errors import ConfigError, ModelError
from ..estimation.base import CovarianceMap
from ..estimation.registry import filter_spec
from ..models.sensor_protocol import SensorModel
from ..models.target import LinearTarget
from ..models.team import block_diagonal, detects_each, member_sensors, sensor_states
from .metrics import fold_targets
from .stats import masked_mean
from .tracking import first_miss_step

__all__ = [
    "REFERENCE_FILTERS",
    "ReferenceInformation",
    "common_window",
    "covariance_recursion",
    "log_det",
    "mean_interval",
    "reference_information",
    "reference_maps",
    "sensor_noise_along_path",
    "window_log_det",
]

#: The filters that re-score every policy's path (registry names, in report order).
REFERENCE_FILTERS: tuple[str, ...] = ("uif", "kalman")


# --------------------------------------------------------------------------------------------
# Pure array functions
# --------------------------------------------------------------------------------------------


def sensor_noise_along_path(
    sensor: SensorModel,
    robot: ArrayLike,
    states: ArrayLike,
    detected: ArrayLike,
    *,
    report_misses: bool = True,
    miss_rules: Sequence[tuple[bool, bool]] | None = None,
) -> tuple[FloatArray, FloatArray]:
    """``C_k`` and ``R_k`` a filter processes with the measurements ``z_1..z_T`` of a path.

    As the closed loop feeds its filter (:func:`~infoacq.sim.episode.run_episode`): with
    ``report_misses``, ``R`` at
    :meth:`~infoacq.models.sensor_protocol.SensorModel.detected_state` of ``states`` where the
    target was detected and the sensor's miss covariance where it was not; without, ``R`` at
    ``states`` everywhere. ``C`` is evaluated at ``states``.

    Args:
        sensor: the sensor model.
        robot: ``(..., T, n_x)`` robot states ``x_1..x_T`` where the measurements are taken.
        states: ``(..., T, n_y)`` the target states where ``C`` and ``R`` are evaluated: the
            true ``y_1..y_T`` for the reference metric (a filter's predictions
            ``A ŷ_{k-1}`` give what that filter itself used).
        detected: ``(..., T, R)`` whether each robot's measurement detected the target
            (:func:`~infoacq.models.team.detects_each`; one robot's may be ``(..., T)``, its
            ``in_range``).
        report_misses: whether misses are reported (``sensor.report_out_of_range``).
        miss_rules: a team's ``(report_misses, predict_on_miss)`` per robot
            (:attr:`~infoacq.sim.world.World.miss_rules`; default ``report_misses`` for
            every robot): each robot's block of ``R`` follows its own sensor's rules.

    Returns:
        ``(C, R)``: ``(..., T, n_z, n_y)`` and ``(..., T, n_z, n_z)`` (a team's ``C``
        stacked and ``R`` block-diagonal, as its one filter fuses them).
    """
    x = np.asarray(robot, dtype=np.float64)
    y = np.asarray(states, dtype=np.float64)
    seen = np.asarray(detected, dtype=bool)
    batch = np.broadcast_shapes(x.shape[:-1], y.shape[:-1])
    sensors = member_sensors(sensor)
    R = len(sensors)
    if R == 1 and seen.shape == batch:  # one robot's detections need no robot axis
        seen = seen[..., None]
    if x.ndim < 2 or y.ndim < 2 or seen.shape != (*batch, R):
        each = "(..., T)" if R == 1 else f"(..., T, {R}) (each robot's detections)"
        raise ConfigError(
            f"sensor_noise_along_path needs robot (..., T, n_x), states (..., T, n_y) and"
            f" detected {each} of one batch; got {x.shape}, {y.shape} and {seen.shape}"
        )
    rules = [(report_misses, True)] * R if miss_rules is None else list(miss_rules)
    parts = [
        _one_sensor_noise(s, xs, y, seen[..., r], batch, rules[r][0])
        for r, (s, xs) in enumerate(zip(sensors, sensor_states(sensor, x), strict=True))
    ]
    return np.concatenate([c for c, _ in parts], axis=-2), block_diagonal([r for _, r in parts])


def _one_sensor_noise(
    sensor: SensorModel,
    x: FloatArray,
    y: FloatArray,
    seen: NDArray[np.bool_],
    batch: tuple[int, ...],
    report_misses: bool,
) -> tuple[FloatArray, FloatArray]:
    """:func:`sensor_noise_along_path` of one robot's sensor, at its own states ``x``."""
    n_z, n_y = sensor.n_z, y.shape[-1]
    C = np.broadcast_to(sensor.observation_matrix(x, y), (*batch, n_z, n_y))
    if not report_misses:
        return C, np.broadcast_to(sensor.noise_covariance(x, y), (*batch, n_z, n_z))
    R = np.broadcast_to(sensor.noise_covariance(x, sensor.detected_state(x, y)), (*batch, n_z, n_z))
    if not seen.all():  # a sensor that never misses may have no miss covariance
        R = np.where(seen[..., None, None], R, sensor.miss_covariance(x))
    return C, R


def covariance_recursion(
    cov_map: CovarianceMap, Sigma0: ArrayLike, C: ArrayLike, R: ArrayLike
) -> FloatArray:
    """``Σ_0, Σ_1 … Σ_T`` with ``Σ_{k+1} = ρ(Σ_k, C_{k+1}, R_{k+1})``, batched.

    Args:
        cov_map: the filter's covariance map (``ρ`` of the transition ``k → k+1`` uses the
            target matrices of step ``k``); its validated :meth:`~CovarianceMap.checked` runs.
        Sigma0: ``(..., n, n)`` the prior covariances.
        C: ``(..., T, n_z, n)`` observation matrices of ``z_1..z_T``.
        R: ``(..., T, n_z, n_z)`` their noise covariances.

    Returns:
        ``(..., T+1, n, n)``.

    Raises:
        ModelError: when the map refuses its arguments (one line naming the argument).
    """
    S0 = np.asarray(Sigma0, dtype=np.float64)
    C_, R_ = np.asarray(C, dtype=np.float64), np.asarray(R, dtype=np.float64)
    if C_.ndim < 3 or R_.ndim != C_.ndim or C_.shape[-3] != R_.shape[-3]:
        raise ConfigError(
            f"covariance_recursion needs C (..., T, n_z, n) and R (..., T, n_z, n_z) with one T;"
            f" got {C_.shape} and {R_.shape}"
        )
    T = C_.shape[-3]
    batch = np.broadcast_shapes(S0.shape[:-2], C_.shape[:-3], R_.shape[:-3])
    out = np.empty((*batch, T + 1, *S0.shape[-2:]))
    out[..., 0, :, :] = S0
    for k in range(T):
        out[..., k + 1, :, :] = cov_map.checked(
            out[..., k, :, :], C_[..., k, :, :], R_[..., k, :, :], k
        )[0]
    return out


def log_det(Sigma: ArrayLike) -> FloatArray:
    """``log det Σ`` over the leading axes; ``+inf`` where ``Σ`` is not positive definite
    (as the episode records it)."""
    sign, value = np.linalg.slogdet(np.asarray(Sigma, dtype=np.float64))
    return np.asarray(np.where(sign > 0, value, np.inf), dtype=np.float64)


def common_window(first_miss: ArrayLike) -> NDArray[np.int64]:
    """The last step every policy of a run still tracks: ``min over policies of k* − 1``.

    Args:
        first_miss: ``(..., P)`` steps of the first miss per policy
            (:func:`~infoacq.sim.tracking.first_miss_step`; ``T + 1`` when there is none).

    Returns:
        ``(...)`` the window's length ``w`` (steps ``1..w``; 0 when a policy misses at once).
    """
    first = np.asarray(first_miss)
    if first.ndim < 1 or first.shape[-1] < 1:
        raise ConfigError(f"first_miss must have shape (..., policies); got {first.shape}")
    return np.asarray(first.min(axis=-1) - 1, dtype=np.int64)


def window_log_det(logdet: ArrayLike, window: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Mean of ``log det Σ_k`` over the steps ``k = 1..w`` and its value at ``k = w``.

    Args:
        logdet: ``(..., T+1)`` values at ``k = 0..T``.
        window: ``(...)`` window lengths ``w`` in ``0..T`` (broadcast against ``logdet``'s
            leading axes).

    Returns:
        ``(mean, final)``, each ``(...)``; NaN where ``w = 0``.
    """
    values = np.asarray(logdet, dtype=np.float64)
    w = np.asarray(window)
    batch = np.broadcast_shapes(values.shape[:-1], w.shape)
    values = np.broadcast_to(values, (*batch, values.shape[-1]))
    w = np.broadcast_to(w, batch)
    if np.any(w < 0) or np.any(w >= values.shape[-1]):
        raise ConfigError(f"window lengths must lie in 0..{values.shape[-1] - 1}")
    steps = np.arange(values.shape[-1])
    inside = (steps >= 1) & (steps <= w[..., None])
    final = np.take_along_axis(values, w[..., None], axis=-1)[..., 0]
    return masked_mean(values, inside, axis=-1), np.where(w >= 1, final, np.nan)


def mean_interval(
    values: ArrayLike, confidence: float = 0.95
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Mean over axis 0 of the finite entries and its Student-t confidence interval.

    ``mean ± t_{(1+c)/2, n−1} s / sqrt(n)`` with ``s`` the sample standard deviation of the
    ``n`` finite entries (NaN entries, e.g. runs with an empty window, are left out).

    Args:
        values: ``(runs, ...)``.
        confidence: the coverage, in (0, 1).

    Returns:
        ``(mean, lower, upper)``, each ``(...)``; the mean is NaN without entries, the
        bounds NaN with fewer than two.
    """
    if not 0.0 < confidence < 1.0:
        raise ConfigError(f"confidence must lie in (0, 1); got {confidence}")
    x = np.asarray(values, dtype=np.float64)
    if x.ndim < 1:
        raise ConfigError(f"mean_interval needs values of shape (runs, ...); got {x.shape}")
    finite = np.isfinite(x)
    n = finite.sum(axis=0)
    mean = masked_mean(x, finite, axis=0)
    dev = np.where(finite, x - mean, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        sem = np.sqrt((dev**2).sum(axis=0) / (n - 1) / n)
        half = stats.t.ppf(0.5 + confidence / 2, np.maximum(n - 1, 1)) * sem
    half = np.where(n >= 2, half, np.nan)
    return mean, mean - half, mean + half


# --------------------------------------------------------------------------------------------
# Dataset level
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ReferenceInformation:
    """Every policy's path re-scored by each reference filter (``F`` filters, ``R`` runs
    (the ``R · M`` tracks of ``M`` targets), ``P`` policies, steps ``k = 0..T``); see the
    module docstring.

    Attributes:
        references: the reference filters' names.
        policies: the policy names.
        window: ``(R,)`` each run's common window length ``w`` (steps ``1..w``).
        logdet: ``(F, R, P, T+1)`` the reference filter's ``log det Σ_k`` along each path
            (over the whole run; NaN for a reference filter that cannot run on the study).
        window_mean: ``(F, R, P)`` mean of ``logdet`` over the window (NaN for ``w = 0``).
        window_final: ``(F, R, P)`` ``logdet`` at ``k = w``.
        mean, mean_low, mean_high: ``(F, P)`` mean over runs of ``window_mean`` and its
            Student-t interval.
        final, final_low, final_high: ``(F, P)`` the same for ``window_final``.
        confidence: the intervals' coverage.
        unavailable: reference filters that could not run, with the reason.
    """

    references: tuple[str, ...]
    policies: tuple[str, ...]
    window: NDArray[np.int64]
    logdet: FloatArray
    window_mean: FloatArray
    window_final: FloatArray
    mean: FloatArray
    mean_low: FloatArray
    mean_high: FloatArray
    final: FloatArray
    final_low: FloatArray
    final_high: FloatArray
    confidence: float
    unavailable: Mapping[str, str]

    @property
    def window_runs(self) -> int:
        """Runs with a non-empty window (the runs the means are over)."""
        return int(np.count_nonzero(self.window >= 1))


def reference_maps(
    target: LinearTarget, names: tuple[str, ...] = REFERENCE_FILTERS
) -> dict[str, CovarianceMap]:
    """The covariance maps of the reference filters for ``target``, by filter name."""
    return {name: filter_spec(name).make_map(target) for name in names}


def _by_run_policy(ds: xr.Dataset, name: str) -> NDArray[Any]:
    if name not in ds:
        raise ConfigError(f"the study results lack the variable {name!r}; re-run the study")
    return np.asarray(ds[name].transpose("run", "policy", ...).values)


def reference_information(
    ds: xr.Dataset,
    sensor: SensorModel,
    maps: Mapping[str, CovarianceMap],
    *,
    report_misses: bool = True,
    miss_rules: Sequence[tuple[bool, bool]] | None = None,
    confidence: float = 0.95,
) -> ReferenceInformation:
    """Re-score every policy's realised path of a study with each map of ``maps``.

    Args:
        ds: the study dataset (:func:`infoacq.sim.dataset.assemble_dataset`) with ``robot``,
            ``target``, ``in_range`` and ``Sigma`` (its ``k = 0`` entry is the prior); its
            tracks (:func:`~infoacq.sim.metrics.fold_targets`: the runs, with one target)
            are re-scored.
        sensor: the study's sensor model.
        maps: the reference filters' covariance maps by name (:func:`reference_maps`).
        report_misses: ``sensor.report_out_of_range`` of the study.
        miss_rules: a team's miss rules per robot (:attr:`~infoacq.sim.world.World.miss_rules`).
            Each robot's detections are recomputed from the recorded states (as the closed
            loop evaluates them, at the true positions; ``in_range`` records only whether any
            robot detected the target).
        confidence: coverage of the intervals over runs.

    Returns:
        The re-scored costs and their statistics; a map that refuses the study's data (e.g.
        the unknown-input filter when ``rank(C G) < n_d``) gives NaN, with its reason in
        ``unavailable``.
    """
    tracks = fold_targets(ds)
    robot = _by_run_policy(tracks, "robot")
    target = _by_run_policy(tracks, "target")
    in_range = _by_run_policy(tracks, "in_range")
    Sigma0 = _by_run_policy(tracks, "Sigma")[:, :, 0]
    window = common_window(first_miss_step(in_range))
    detected = detects_each(sensor, robot[:, :, 1:], target[:, :, 1:])
    C, R = sensor_noise_along_path(
        sensor,
        robot[:, :, 1:],
        target[:, :, 1:],
        detected,
        report_misses=report_misses,
        miss_rules=miss_rules,
    )
    curves, unavailable = [], {}
    for name, cov_map in maps.items():
        try:
            curves.append(log_det(covariance_recursion(cov_map, Sigma0, C, R)))
        except ModelError as exc:
            unavailable[name] = str(exc)
            curves.append(np.full(target.shape[:3], np.nan))
    logdet = np.stack(curves) if curves else np.empty((0, *target.shape[:3]))
    window_mean, window_final = window_log_det(logdet, window[:, None])
    mean, mean_low, mean_high = mean_interval(np.moveaxis(window_mean, 1, 0), confidence)
    final, final_low, final_high = mean_interval(np.moveaxis(window_final, 1, 0), confidence)
    return ReferenceInformation(
        references=tuple(maps),
        policies=tuple(str(p) for p in ds["policy"].values),
        window=window,
        logdet=logdet,
        window_mean=window_mean,
        window_final=window_final,
        mean=mean,
        mean_low=mean_low,
        mean_high=mean_high,
        final=final,
        final_low=final_low,
        final_high=final_high,
        confidence=confidence,
        unavailable=unavailable,
    )
