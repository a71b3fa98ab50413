"""One closed-loop episode of the paper's experiment (Section VI, "Illustrative Simulations").

At every step ``k = 0 … T-1``:

1. the policy's planner plans ``N`` controls from the robot state ``x_k`` against the
   filter's *current belief* ``(ŷ_k, Σ_k)`` (never the true target) and the first control
   ``u_k`` is applied (receding horizon): ``x_{k+1} = f(x_k, u_k)`` (eq. ``sensor_motion``);
2. the true target moves, ``y_{k+1} = A y_k + G d_k + w_k`` (eq. ``target_model``), driven by
   the scenario's unknown inputs ``d_k`` and process noise ``w_k``;
3. the sensor measures at the *true* positions: ``z_{k+1} = C y_{k+1} + chol(R) e_k`` with
   ``R = R(x_{k+1}, y_{k+1})`` and ``e_k`` standard normal (eq. ``sensor_mea``);
4. the policy's filter (the unknown-input filter ``uif_step``, eqs. ``pre_without`` –
   ``unbias_x_est``, or the Kalman baseline ``kalman_step``) updates its belief with ``R``
   evaluated at its *own* prediction ``A ŷ_k``, never at the truth.

   A real range-limited sensor knows whether it detected anything. With
   ``sensor.report_out_of_range = true`` (default) the filter uses that report: on a miss
   (the true target beyond ``max_range``) it uses ``out_of_range_variance``; on a detection
   it evaluates ``R`` at its prediction pulled onto the range disc if the prediction lies
   beyond ``max_range`` (the target was seen, so it is in range). With ``false`` the filter
   uses ``R`` at its raw prediction and may trust a measurement that is pure noise, or
   discard a good one. On a reported miss, ``sensor.miss = "predict"`` (default) gives the
   filter no reading: it processes its own predicted measurement ``C A ŷ_k`` (so ``d̂ = 0``
   and ``ŷ⁺ = A ŷ_k``) with ``R = out_of_range_variance``; ``"measure"`` gives it the noisy
   reading.

Randomness: ``numpy.random.SeedSequence([study.seed, run_index])`` is spawned into
independent streams for the start state, the target's process noise, a random input
schedule, the measurement noise (standard normals) and the initial estimate
(:func:`run_streams`). None of them depends on the policy, so every policy of a study sees the
same start, the same true target and the same standard-normal draws, and results never
depend on how runs are spread over workers.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from .._validate import FloatArray
from ..errors import ConfigError
from ..estimation.kalman import kalman_step
from ..estimation.uif import uif_step
from ..models.target import simulate_target
from .scenario import Scenario

__all__ = [
    "ARRAY_FIELDS",
    "EpisodeResult",
    "EpisodeWorld",
    "RunStreams",
    "episode_world",
    "run_episode",
    "run_streams",
]

#: ``planner(problem, method, **options) -> Plan`` (default :func:`infoacq.planning.plan`).
PlannerFn = Callable[..., Any]


class RunStreams(NamedTuple):
    """The independent random streams of one run (children of ``SeedSequence([seed, run])``,
    spawned in this order)."""

    start: np.random.Generator
    process: np.random.Generator
    inputs: np.random.Generator
    measurement: np.random.Generator
    estimate: np.random.Generator


def run_streams(seed: int, run_index: int) -> RunStreams:
    """The streams of run ``run_index`` of a study with master ``seed``.

    Each is ``default_rng`` of one child of ``numpy.random.SeedSequence([seed, run_index])``,
    so runs are independent and reproducible in any order, on any worker.
    """
    if run_index < 0:
        raise ConfigError(f"run_index must be >= 0; got {run_index}")
    children = np.random.SeedSequence([seed, run_index]).spawn(len(RunStreams._fields))
    return RunStreams(*(np.random.default_rng(c) for c in children))


class EpisodeWorld(NamedTuple):
    """Everything of a run that does not depend on the policy.

    Attributes:
        start: ``(n_x,)`` robot start state ``x_0``.
        target: ``(T+1, n_y)`` true target states ``y_0 … y_T``.
        inputs: ``(T, n_d)`` true unknown inputs ``d_0 … d_{T-1}``.
        noise: ``(T, n_z)`` standard normals ``e_k`` of the measurements ``z_{k+1}``.
        estimate0: ``(n_y,)`` the filter's initial estimate ``ŷ_0``.
        Sigma0: ``(n_y, n_y)`` the prior covariance ``Σ_0``.
    """

    start: FloatArray
    target: FloatArray
    inputs: FloatArray
    noise: FloatArray
    estimate0: FloatArray
    Sigma0: FloatArray


def episode_world(scenario: Scenario, run_index: int) -> EpisodeWorld:
    """Draw the policy-independent part of run ``run_index`` (see :class:`EpisodeWorld`)."""
    streams = run_streams(scenario.study.seed, run_index)
    T = scenario.study.steps
    target = scenario.target_model()
    n_z = scenario.sensor_model().n_z
    start = scenario.start_state(run_index, streams.start)
    inputs = scenario.inputs.schedule(T, streams.inputs)
    seed = scenario.target.noise_seed
    process = streams.process if seed is None else np.random.default_rng(seed)
    truth = simulate_target(target, np.array(scenario.target.y0), inputs, process)
    noise = streams.measurement.standard_normal((T, n_z))
    estimate0 = scenario.initial_estimate(streams.estimate)
    return EpisodeWorld(start, truth, inputs, noise, estimate0, scenario.sigma0())


@dataclass(frozen=True, eq=False)
class EpisodeResult:
    """The record of one closed-loop episode (``T`` steps).

    Arrays of length ``T + 1`` are indexed by time ``k = 0 … T``; arrays of length ``T`` by
    the step ``j = 0 … T-1`` from ``k = j`` to ``k = j + 1`` (the plan made at ``j``, the
    input ``d_j``, its estimate ``d̂_j`` available at ``j + 1``, the measurement
    ``z_{j+1}``).

    Attributes:
        policy: the policy's name.
        run_index: the Monte-Carlo run.
        robot: ``(T+1, n_x)`` robot states ``x_k``.
        target: ``(T+1, n_y)`` true target states ``y_k``.
        estimate: ``(T+1, n_y)`` the filter's estimates ``ŷ_k``.
        input_true: ``(T, n_d)`` the true unknown inputs ``d_j``.
        input_estimate: ``(T, n_d)`` the estimates ``d̂_j`` (NaN for the Kalman baseline).
        Sigma: ``(T+1, n_y, n_y)`` the filter's covariances ``Σ_k``.
        Sigma_input: ``(T, n_d, n_d)`` input covariances ``Σᵈ_j`` (NaN for Kalman).
        logdet: ``(T+1,)`` ``log det Σ_k`` (the paper's cost, eq. ``problem_reduce``).
        planned_cost: ``(T,)`` the cost of the plan made at step ``j`` (``Plan.cost``).
        lower_bound: ``(T,)`` the plan's optimality certificate ``Plan.lower_bound`` (a lower
            bound on the optimal planned cost; NaN if the planner did not certify).
        plan_seconds: ``(T,)`` wall time of planning at step ``j``.
        nodes_expanded: ``(T,)`` search-tree nodes expanded at step ``j``.
        in_range: ``(T,)`` whether the true target was within ``max_range`` at ``z_{j+1}``.
        controls: ``(T,)`` index of the applied control ``u_j`` in the control set.
        control_values: ``(T, n_u)`` the applied controls (speed, heading in radians).
        measurements: ``(T, n_z)`` the measurements ``z_{j+1}``.
    """

    policy: str
    run_index: int
    robot: FloatArray
    target: FloatArray
    estimate: FloatArray
    input_true: FloatArray
    input_estimate: FloatArray
    Sigma: FloatArray
    Sigma_input: FloatArray
    logdet: FloatArray
    planned_cost: FloatArray
    lower_bound: FloatArray
    plan_seconds: FloatArray
    nodes_expanded: NDArray[np.int64]
    in_range: NDArray[np.bool_]
    controls: NDArray[np.int64]
    control_values: FloatArray
    measurements: FloatArray

    @property
    def steps(self) -> int:
        """``T``."""
        return int(self.logdet.shape[0]) - 1

    def to_arrays(self) -> dict[str, NDArray[Any]]:
        """The per-step arrays by field name (no ``policy`` / ``run_index``)."""
        return {name: getattr(self, name) for name in ARRAY_FIELDS}

    @classmethod
    def from_arrays(
        cls,
        arrays: Mapping[str, Any],
        policy: str | None = None,
        run_index: int | None = None,
    ) -> EpisodeResult:
        """Rebuild a result from :meth:`to_arrays` output.

        ``policy`` and ``run_index`` are taken from the arguments, else from 0-d entries of
        the same names in ``arrays``.
        """
        missing = [name for name in ARRAY_FIELDS if name not in arrays]
        if missing:
            raise ConfigError(f"episode arrays lack {missing}; pass the output of to_arrays()")
        if policy is None:
            if "policy" not in arrays:
                raise ConfigError("from_arrays needs the policy name (policy=...)")
            policy = str(np.asarray(arrays["policy"]).item())
        if run_index is None:
            if "run_index" not in arrays:
                raise ConfigError("from_arrays needs the run index (run_index=...)")
            run_index = int(np.asarray(arrays["run_index"]).item())
        values = {name: np.asarray(arrays[name]) for name in ARRAY_FIELDS}
        return cls(policy=policy, run_index=int(run_index), **values)


#: Names of the array fields of :class:`EpisodeResult`, in order.
ARRAY_FIELDS: tuple[str, ...] = tuple(
    f.name for f in fields(EpisodeResult) if f.name not in ("policy", "run_index")
)


def _default_planner() -> PlannerFn:
    from ..planning import plan

    return plan


def _within_range(y_pred: FloatArray, x: FloatArray, max_range: float) -> FloatArray:
    """``y_pred`` with its position pulled onto the sensor's range disc around ``x``.

    Used when the sensor reports a detection: the target is then known to be within
    ``max_range``, so a prediction beyond it is projected radially onto the disc (shrunk by
    one part in 10⁹ so that it counts as in range) before ``R`` is evaluated there.
    """
    offset = y_pred[:2] - x[:2]
    dist = float(np.hypot(offset[0], offset[1]))
    if dist <= max_range:
        return y_pred
    out = y_pred.copy()
    out[:2] = x[:2] + offset * (max_range * (1.0 - 1e-9) / dist)
    return out


def _logdet(S: FloatArray) -> float:
    sign, value = np.linalg.slogdet(S)
    return float(value) if sign > 0 else float("inf")


def run_episode(
    scenario: Scenario,
    policy: str,
    run_index: int,
    *,
    planner: PlannerFn | None = None,
) -> EpisodeResult:
    """Run policy ``policy`` in closed loop on run ``run_index`` of ``scenario``.

    Args:
        scenario: the resolved scenario (``study.steps`` steps, ``study.seed``).
        policy: a policy name of the scenario (e.g. ``"greedy"``, ``"rvi"``,
            ``"rvi-kalman"``).
        run_index: the Monte-Carlo run (with ``study.seed``, fixes all randomness).
        planner: ``planner(problem, method, **options) -> Plan``; default
            :func:`infoacq.planning.plan`.

    Returns:
        The episode's record; deterministic given ``(study.seed, run_index)`` except for
        ``plan_seconds``.

    Raises:
        ConfigError: for an unknown policy.
        PlanningError: if a planner exceeds its budget.
    """
    pol = scenario.policy(policy)
    plan_fn = planner if planner is not None else _default_planner()
    options = pol.plan_options()
    world = episode_world(scenario, run_index)

    target = scenario.target_model()
    robot = scenario.robot_model()
    sensor = scenario.sensor_model()
    C = sensor.C
    T = scenario.study.steps
    n_x, n_y, n_d = robot.state_dim, target.n_y, target.n_d
    n_u = robot.controls.shape[1]
    report_miss = scenario.sensor.report_out_of_range
    predict_on_miss = scenario.sensor.miss == "predict"
    miss_R = scenario.sensor.out_of_range_variance * np.eye(sensor.n_z)
    max_range = scenario.sensor.max_range

    x = np.empty((T + 1, n_x))
    y_hat = np.empty((T + 1, n_y))
    Sigma = np.empty((T + 1, n_y, n_y))
    d_hat = np.full((T, n_d), np.nan)
    Sigma_d = np.full((T, n_d, n_d), np.nan)
    logdet = np.empty(T + 1)
    planned = np.empty(T)
    lower = np.full(T, np.nan)
    seconds = np.empty(T)
    nodes = np.empty(T, dtype=np.int64)
    in_range = np.empty(T, dtype=bool)
    controls = np.empty(T, dtype=np.int64)
    control_values = np.empty((T, n_u))
    z_all = np.empty((T, sensor.n_z))

    x[0] = world.start
    y_hat[0] = world.estimate0
    Sigma[0] = world.Sigma0
    logdet[0] = _logdet(Sigma[0])
    truth = world.target
    template = scenario.problem_at(x[0], y_hat[0], Sigma[0], k=0, policy=pol)

    for k in range(T):
        # 1. Plan against the filter's belief; apply the first control.
        problem = template if k == 0 else template.with_start(x[k], Sigma[k], y_hat[k], k)
        t0 = time.perf_counter()
        result = plan_fn(problem, pol.method, **options)
        seconds[k] = time.perf_counter() - t0
        u = int(result.controls[0])
        controls[k] = u
        control_values[k] = robot.controls[u]
        planned[k] = float(result.cost)
        lower[k] = float(result.lower_bound)
        nodes[k] = int(result.stats.nodes_expanded)
        x[k + 1] = robot.step(x[k])[u]

        # 2-3. The true target has moved (precomputed); measure at the true positions.
        R_true = sensor.noise_covariance(x[k + 1], truth[k + 1])
        z = C @ truth[k + 1] + np.linalg.cholesky(R_true) @ world.noise[k]
        z_all[k] = z
        in_range[k] = bool(sensor.in_range(x[k + 1], truth[k + 1]))

        # 4. The filter updates with R at its own prediction (or a reported miss).
        A, G, Q = target.matrices(k)
        y_pred = A @ y_hat[k]
        z_filter = z
        if report_miss:
            if not in_range[k]:
                R_filter = miss_R
                if predict_on_miss:
                    z_filter = C @ y_pred
            else:
                y_seen = _within_range(y_pred, x[k + 1], max_range)
                R_filter = sensor.noise_covariance(x[k + 1], y_seen)
        else:
            R_filter = sensor.noise_covariance(x[k + 1], y_pred)
        if pol.filter == "uif":
            step = uif_step(y_hat[k], Sigma[k], z_filter, A, G, C, Q, R_filter)
            d_hat[k] = step.input_estimate
            Sigma_d[k] = step.input_covariance
        else:
            step = kalman_step(y_hat[k], Sigma[k], z_filter, A, C, Q, R_filter)
        y_hat[k + 1] = step.state
        Sigma[k + 1] = step.covariance
        logdet[k + 1] = _logdet(Sigma[k + 1])

    return EpisodeResult(
        policy=pol.name,
        run_index=int(run_index),
        robot=x,
        target=truth,
        estimate=y_hat,
        input_true=world.inputs,
        input_estimate=d_hat,
        Sigma=Sigma,
        Sigma_input=Sigma_d,
        logdet=logdet,
        planned_cost=planned,
        lower_bound=lower,
        plan_seconds=seconds,
        nodes_expanded=nodes,
        in_range=in_range,
        controls=controls,
        control_values=control_values,
        measurements=z_all,
    )
