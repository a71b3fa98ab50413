"""Load-time checks that a scenario can run at all: numbers the models can compute with and
a start rule that can be satisfied.

Both are decided before anything is simulated or written, so that a study never stops
half-way (or never starts) over something its file already says:

* :func:`check_numbers`: every model matrix and the quantities the filter propagates over
  the study stay finite with headroom. The filter multiplies covariances by covariances
  (``Σ Cᵀ S⁻¹ C Σ``, paper eq. ``uif_cov``), so an entry above ``√(float max) ≈ 1e154``
  can overflow; entries must stay within :data:`SCALE_LIMIT` = ``1e150``.
* :func:`check_start`: a random start ``robot.start = {around_target = true,
  outside_clouds = true}`` must leave enough of the annulus outside the clouds for the
  sampler of :func:`~infoacq.sim.world.start_state` to succeed in every run.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from ..._validate import FloatArray
from ...errors import ConfigError
from ...models.sensor_protocol import NoiseVariances
from ...planning.objective import block_cost_bound, check_weights
from ..world.models import nominal_state, obstacle_map, regions, target_position
from ..world.starts import START_TRIES
from .robots import StartAround
from .schema import model_errors
from .targets import InputsConfig, TargetConfig

if TYPE_CHECKING:
    from .scenario import Scenario

__all__ = [
    "MIN_FREE_FRACTION",
    "SCALE_LIMIT",
    "START_TRIES",
    "check_geometry",
    "check_numbers",
    "check_start",
    "free_start_fraction",
]

SCALE_LIMIT = 1e150
"""The largest magnitude a model entry (or a propagated mean or covariance entry) may take:
products of two such numbers stay finite in float64 (max ≈ 1.8e308). Variances must also be
at least ``1 / SCALE_LIMIT``, so that their inverses stay finite."""

MIN_FREE_FRACTION = 20.0 / START_TRIES
"""The least fraction of the start annulus (by area) that must lie outside the clouds: the
sampler then fails in a run with probability ``(1 - f)^START_TRIES <= e^-20``."""

_GRID = (256, 512)  # equal-area radii x angles of the start-annulus grid


# --------------------------------------------------------------------------------------------
# Numbers
# --------------------------------------------------------------------------------------------


def _too_big(values: FloatArray) -> bool:
    return not bool(np.all(np.isfinite(values))) or float(np.max(np.abs(values))) > SCALE_LIMIT


def _variance_out_of_scale(variances: FloatArray) -> bool:
    """Variances (a covariance's diagonal) beyond :data:`SCALE_LIMIT` or below its inverse
    (whose inverses, which the filter forms, would overflow)."""
    v = np.abs(variances)
    return _too_big(v) or float(np.min(v)) < 1.0 / SCALE_LIMIT


def _refuse_scale(where: str, what: str, fix: str) -> ConfigError:
    return ConfigError(
        f"{where}: {what} is outside the computable range (magnitudes up to"
        f" {SCALE_LIMIT:.0e}, variances at least {1 / SCALE_LIMIT:.0e}); {fix}"
    )


def _target_matrices(
    target: TargetConfig, tau: float
) -> tuple[FloatArray, FloatArray, FloatArray] | None:
    """``A, G, Q`` of a target section's model with time step ``tau``, by its class's formulas
    (:meth:`~infoacq.models.target.TargetModel.system`) before the model checks them
    (overflow gives inf); None where a number overflows a Python float."""
    with np.errstate(over="ignore", invalid="ignore"):
        try:
            A, G, Q = target.model_class.system_of(target.parameters(tau))
        except OverflowError:
            return None
    return tuple(np.asarray(m, dtype=np.float64) for m in (A, G, Q))  # type: ignore[return-value]


def _and(names: list[str]) -> str:
    """``"a"``, ``"a and b"``, ``"a, b and c"``."""
    return names[0] if len(names) == 1 else f"{', '.join(names[:-1])} and {names[-1]}"


def _cholesky_ok(matrix: FloatArray) -> bool:
    try:
        np.linalg.cholesky(matrix)
    except np.linalg.LinAlgError:
        return False
    return bool(np.all(np.isfinite(matrix)))


def _power_apply(M: FloatArray, v: FloatArray, times: int) -> FloatArray:
    """``M^times v`` by repeated squaring (``O(log times)`` products; overflow gives inf)."""
    with np.errstate(over="ignore", invalid="ignore"):
        out = v.copy()
        base = M.copy()
        while times:
            if times & 1:
                out = base @ out
            times >>= 1
            if times:
                base = base @ base
    return out


def _max_input(inputs: InputsConfig) -> float:
    """The largest magnitude of an unknown input ``d_k`` the schedule can produce."""
    if inputs.accelerations:
        return float(np.max(np.abs(np.array(inputs.accelerations))))
    if inputs.random is not None and inputs.steps:
        return float(inputs.random.magnitude[1])
    return 0.0


def _state_bound(A: FloatArray, G: FloatArray, y0: FloatArray, d: float, T: int) -> FloatArray:
    """An entrywise bound on the noise-free target state over ``T`` steps:
    ``b_{k+1} = |A| b_k + |G| d 1`` (every step pushed by the largest input), ``b_0 = |y0|``."""
    n = len(y0)
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = np.abs(A)
    M[:n, n] = np.abs(G) @ np.full(G.shape[1], d)
    M[n, n] = 1.0
    return _power_apply(M, np.append(np.abs(y0), 1.0), T)[:n]


def _covariance_bound(A: FloatArray, P0: FloatArray, M: FloatArray, T: int) -> FloatArray:
    """The open-loop covariance ``P_T = A^T P0 A^Tᵀ + Σ_{k<T} A^k M A^kᵀ`` (no
    measurement reduces it), through ``vec(P_{k+1}) = (A ⊗ A) vec(P_k) + vec(M)``."""
    n = A.shape[0]
    K = np.zeros((n * n + 1, n * n + 1))
    K[: n * n, : n * n] = np.kron(A, A)
    K[: n * n, n * n] = M.ravel()
    K[n * n, n * n] = 1.0
    return _power_apply(K, np.append(P0.ravel(), 1.0), T)[: n * n].reshape(n, n)


def check_numbers(scenario: Scenario) -> None:
    """Refuse numbers the models or the filter would overflow on.

    Checks, in this order, each naming the key to change: the geometry (speeds, start
    distances, explicit start states, cloud coordinates and radii: :func:`check_geometry`);
    each target's ``A, G, Q`` from ``tau`` and its model's numbers (the constant-velocity
    target's ``q``: finite, within :data:`SCALE_LIMIT`, ``Q`` with a Cholesky factor);
    ``y0``, ``Σ₀`` and the inputs; the targets' weights (the weighted planning cost
    finite: :func:`~infoacq.planning.objective.check_weights`); the variances of each sensor
    whose class declares them (:class:`~infoacq.models.sensor_protocol.NoiseVariances`; the
    range sensor's ``R = r I``: ``r0``, ``r_slope`` at ``max_range``, ``cloud_factor``,
    ``out_of_range_variance``); the target's noise-free state over ``study.steps`` steps and
    the open-loop covariance ``P_T`` (prior, process noise and an out-of-range reading's
    variance every step), a rough envelope of the covariances the filter computes (the headroom of
    :data:`SCALE_LIMIT` covers the roughness).

    Raises:
        ConfigError: naming the key and how to fix it.
    """
    check_geometry(scenario)
    targets = [_target_numbers(scenario, i) for i in range(scenario.target_count)]
    check_weights(  # the planning cost stays finite (the check of PlanningProblem)
        [float(t.weight) for t in scenario.targets],
        [block_cost_bound(A.shape[0], G.shape[1]) for A, G, *_ in targets],
        [f"{scenario.target_key(i)}.weight" for i in range(scenario.target_count)],
        error=ConfigError,
    )

    # The noise numbers of the sensors that declare them (NoiseVariances); another sensor
    # type's are checked by its model.
    miss = np.float64(0.0)
    for where_s, s in _sensor_sections(scenario):
        if not issubclass(s.model_class, NoiseVariances):
            continue
        variances, miss_s = s.model_class.noise_variances(s)
        for name, value in variances.items():
            if _variance_out_of_scale(np.array([value])):
                raise _refuse_scale(
                    f"{where_s}.{name}",
                    "the measurement-noise variance R",
                    "give a variance closer to 1",
                )
        miss = max(miss, miss_s)

    T = scenario.study.steps
    for where, (A, G, Q, y0, Sigma0, d) in zip(
        map(scenario.target_key, range(scenario.target_count)), targets, strict=True
    ):
        if _too_big(_state_bound(A, G, y0, d, T)):
            raise _refuse_scale(
                f"{where}.y0",
                f"the target's state over study.steps = {T} steps",
                "use fewer steps, smaller y0 / accelerations or a smaller time step",
            )
        with np.errstate(over="ignore", invalid="ignore"):
            M = Q + miss * (G @ G.T)
        if _too_big(_covariance_bound(A, Sigma0, M, T)):
            raise _refuse_scale(
                f"{where}.Sigma0",
                f"the filter's covariance over study.steps = {T} steps (prior, process noise"
                " and out-of-range variance)",
                "use fewer steps or smaller Sigma0, q, tau or sensor.out_of_range_variance",
            )


def _target_numbers(
    scenario: Scenario, index: int
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, float]:
    """Target ``index``'s ``A, G, Q``, ``y0``, ``Σ₀`` and largest input, each checked to be
    within scale (the messages name its key path)."""
    t, where = scenario.targets[index], scenario.target_key(index)
    tau = scenario.tau
    # the model's numbers (e.g. the constant-velocity target's q), with the time step
    keys = [
        name
        for name, kind, unit in t.model_keys
        if kind == "float" and unit is None and getattr(t, name) is not None
    ]
    numbers = [("tau", tau), *((name, float(getattr(t, name))) for name in keys)]
    for name, value in numbers:
        if not SCALE_LIMIT**-1 <= value <= SCALE_LIMIT:
            raise ConfigError(
                f"{where}.{name}: {value:g} is too {'large' if value > 1 else 'small'} to"
                f" compute with; keep it within [{SCALE_LIMIT**-1:.0e}, {SCALE_LIMIT:.0e}]"
                " (change the units)"
            )
    fix = f"bring {_and([name for name, _ in numbers])} closer to 1 (change the units)"
    matrices = _target_matrices(t, tau)
    if (
        matrices is None
        or _too_big(matrices[0])
        or _too_big(matrices[1])
        or _variance_out_of_scale(np.diag(matrices[2]))
    ):
        raise _refuse_scale(f"{where}.tau", "an entry of the target's A, G or Q", fix)
    A, G, Q = matrices
    if not _cholesky_ok(Q):
        at_one = _target_matrices(t, 1.0)  # still none with tau = 1: the model's number
        fine_at_one = at_one is not None and _cholesky_ok(at_one[2])
        culprit = "tau" if fine_at_one or not keys else keys[0]
        given = ", ".join(f"{name} = {value:g}" for name, value in numbers)
        raise ConfigError(
            f"{where}.{culprit}: the process-noise covariance Q ({given}) has no Cholesky"
            f" factor in float64; {fix}"
        )
    y0 = model_errors(where, lambda: nominal_state(scenario, index))
    if _too_big(y0):
        raise _refuse_scale(f"{where}.y0", "an entry", "change the units or the origin")
    Sigma0 = t.sigma0_matrix()
    if _too_big(Sigma0) or _variance_out_of_scale(np.diag(Sigma0)):
        raise _refuse_scale(
            f"{where}.Sigma0",
            "a variance",
            "give a prior covariance closer to 1 (change the units)",
        )
    if not _cholesky_ok(Sigma0):
        raise ConfigError(
            f"{where}.Sigma0: has no Cholesky factor in float64 (too small or"
            " ill-conditioned); give a larger, better-conditioned prior covariance"
        )
    d = _max_input(t.inputs)
    inputs = scenario.target_inputs_key(index)
    field = "accelerations" if t.inputs.accelerations else "random.magnitude"
    if _too_big(np.array([d])):
        raise _refuse_scale(f"{inputs}.{field}", "an acceleration", "give smaller accelerations")
    return A, G, Q, y0, Sigma0, d


def _sensor_sections(scenario: Scenario) -> list[tuple[str, Any]]:
    """``(key path, section)`` of ``[sensor]`` and of each robot's own sensor table."""
    own = [
        (f"{scenario.robot_key(i)}.sensor", r.sensor)
        for i, r in enumerate(scenario.robots)
        if r.sensor is not None
    ]
    return [("sensor", scenario.sensor), *own]


def _geometry(scenario: Scenario) -> list[tuple[str, Any]]:
    """``(key path, value)`` of every robot's numbers that are not angles (speeds, lengths,
    factors) and every length or coordinate of the start rules, clouds and obstacles."""
    items: list[tuple[str, Any]] = []
    for r, robot in enumerate(scenario.robots):
        path, start = scenario.robot_key(r), robot.start
        items += [
            (f"{path}.{name}", getattr(robot, name))
            for name, kind, unit in robot.model_keys
            if kind in ("float", "floats") and unit is None  # speeds, lengths, factors
        ]
        if isinstance(start, StartAround):
            items += [
                (f"{path}.start.min_distance", start.min_distance),
                (f"{path}.start.max_distance", start.max_distance),
            ]
        else:
            items += [(f"{path}.start[{i}]", state) for i, state in enumerate(start)]
    for i, cloud in enumerate(scenario.clouds):
        for name in ("lower", "upper", "center", "radius"):
            value = getattr(cloud, name)
            if value is not None:
                items.append((f"clouds[{i}].{name}", value))
    items += [(f"obstacles[{i}].vertices", o.vertices) for i, o in enumerate(scenario.obstacles)]
    if scenario.map.file:
        items += [("map.origin", scenario.map.origin), ("map.resolution", scenario.map.resolution)]
    return items


def check_geometry(scenario: Scenario) -> None:
    """Refuse speeds, start distances, start states, cloud and obstacle coordinates beyond
    :data:`SCALE_LIMIT` (squared distances of such numbers overflow).

    Raises:
        ConfigError: naming the key and how to fix it.
    """
    for where, value in _geometry(scenario):
        if _too_big(np.array(value, dtype=np.float64)):
            raise _refuse_scale(where, "a speed, length or coordinate", "change the units")


# --------------------------------------------------------------------------------------------
# The start rule
# --------------------------------------------------------------------------------------------


def _annulus_grid(centre: FloatArray, lo: float, hi: float) -> FloatArray:
    """Points at the centres of equal-area cells of the annulus ``lo <= r <= hi``."""
    n_r, n_a = _GRID
    r = np.sqrt(lo**2 + (np.arange(n_r) + 0.5) / n_r * (hi**2 - lo**2))
    a = (np.arange(n_a) + 0.5) / n_a * 2.0 * math.pi
    rr, aa = np.meshgrid(r, a, indexing="ij")
    points: FloatArray = np.stack(
        [centre[0] + rr * np.cos(aa), centre[1] + rr * np.sin(aa)], axis=-1
    )
    return points


def free_start_fraction(scenario: Scenario, robot: int = 0) -> float:
    """The fraction (by area) of robot ``robot``'s start annulus outside every cloud, on a
    fixed equal-area grid of 256 × 512 points, and outside every obstacle (1.0 when the start
    is not a random start that avoids clouds or obstacles)."""
    start = scenario.robots[robot].start
    if not isinstance(start, StartAround):
        return 1.0
    clouds = start.outside_clouds and bool(scenario.clouds)
    obstacles = obstacle_map(scenario)
    if not clouds and obstacles.is_empty:
        return 1.0
    centre = target_position(scenario)
    grid = _annulus_grid(centre, start.min_distance, start.max_distance)
    inside = regions(scenario).contains(grid) if clouds else np.zeros(grid.shape[:-1], bool)
    if not obstacles.is_empty:
        inside |= obstacles.contains(grid)
    return float(1.0 - np.mean(inside))


def check_start(scenario: Scenario) -> None:
    """Refuse a random start whose annulus is (almost) covered by clouds.

    The decision uses :func:`free_start_fraction`: below :data:`MIN_FREE_FRACTION` the
    sampler could fail in some run, so the scenario is refused before anything runs.

    Raises:
        ConfigError: naming ``robot.start`` and how to fix it.
    """
    for r in range(scenario.robot_count):
        free = free_start_fraction(scenario, r)
        if free >= MIN_FREE_FRACTION:
            continue
        start = scenario.robots[r].start
        assert isinstance(start, StartAround)
        raise ConfigError(
            f"{scenario.robot_key(r)}.start: only {free:.2%} of the annulus"
            f" {start.min_distance:g}..."
            f"{start.max_distance:g} m around the target is outside the clouds and obstacles"
            f" (at least {MIN_FREE_FRACTION:.1%} is needed); widen the annulus, move the clouds"
            " or obstacles, or set outside_clouds = false"
        )
