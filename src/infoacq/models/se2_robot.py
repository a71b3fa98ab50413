"""A robot in SE(2) driving motion primitives: state ``[p1, p2, θ]``, control (speed, turn rate).

Each control is a motion primitive ``(v, ω)`` held over one time step ``τ`` and integrated
exactly (the unicycle ``ṗ = κ v (cos θ, sin θ)``, ``θ̇ = ω``):

``θ' = wrap(θ + ωτ)``, ``p' = p + κ v τ sinc(ωτ/2) (cos(θ + ωτ/2), sin(θ + ωτ/2))``,

with ``wrap`` the library's one convention, exactly to ``(−π, π]`` (:mod:`infoacq.models.angles`;
the step kernel calls its compiled twin, so a change there must recompile this module's cache) and
``sinc(a) = sin(a)/a`` (``sinc(0) = 1``). This is the textbook form
``p' = p + (κv/ω)(sin(θ + ωτ) - sin θ, -cos(θ + ωτ) + cos θ)`` rewritten with
``sin b - sin a = 2 cos((a+b)/2) sin((b-a)/2)`` and ``cos a - cos b = 2 sin((a+b)/2)
sin((b-a)/2)``; it has no ``1/ω`` and is numerically stable as ``ω → 0``, where it becomes
the straight line ``p + κ v τ (cos θ, sin θ)``. ``κ`` is ``slowdown`` when the position at the
start of the step lies in a cloud (1 elsewhere); it scales the speed, not the turn rate.

The primitives are the product ``speeds × turn_rates``. Speeds may be negative (driving
backwards); zero speeds with non-zero turn rates turn on the spot.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numba import njit

from .._validate import FloatArray, as_float_array, check_positive
from ..errors import ModelError
from ._config import FROM_SCENARIO, UNITS, check_declared, config_key
from .angles import wrap_angle, wrap_angle_scalar
from .robot import SLOWDOWN_KEY, IntArray, check_slowing, padded_start, slowdown_factor
from .world import Regions

__all__ = ["MAX_PATH_SAMPLES", "SE2Robot"]

#: Below this ``|a|`` the series ``1 - a²/6`` gives ``sin(a)/a`` to the last bit.
_SINC_SERIES = 1e-4

#: The most points of a swept path per step.
MAX_PATH_SAMPLES = 1000

#: The largest turn of a primitive in one step, ``|ω| τ`` (two full circles).
_MAX_TURN = 4.0 * math.pi

#: Tolerance of "the same primitive" (speeds in m/s, turns in rad).
_SAME = 1e-12


@njit(cache=True, nogil=True)
def _sinc(a: float) -> float:  # pragma: no cover
    """``sin(a)/a``, with ``1 - a²/6`` for ``|a| < 1e-4`` (exact to double precision)."""
    if abs(a) < _SINC_SERIES:
        return 1.0 - a * a / 6.0
    return math.sin(a) / a


@njit(cache=True, nogil=True)
def _se2_points(
    x: FloatArray, kappa: FloatArray, speed: FloatArray, turn: FloatArray, times: FloatArray
) -> FloatArray:  # pragma: no cover
    """``(L, m, K, 3)`` poses of states ``x: (L, 3)`` after driving each primitive ``(speed,
    turn): (m,)`` (``v τ``, ``ω τ``) for the fractions ``times: (K,)`` of the step (compiled;
    the exact unicycle solution, ``cos(θ + ωt/2)`` expanded so that the inner loop has no
    trigonometric call)."""
    L, m, K = x.shape[0], speed.shape[0], times.shape[0]
    chord = np.empty((m, K))  # |p' - p| / κ, signed with v
    cos_half = np.empty((m, K))
    sin_half = np.empty((m, K))
    for j in range(m):
        for k in range(K):
            half = turn[j] * times[k] / 2.0
            chord[j, k] = speed[j] * times[k] * _sinc(half)
            cos_half[j, k] = math.cos(half)
            sin_half[j, k] = math.sin(half)
    out = np.empty((L, m, K, 3))
    for i in range(L):
        theta = x[i, 2]
        c, s = math.cos(theta), math.sin(theta)
        for j in range(m):
            for k in range(K):
                r = kappa[i] * chord[j, k]
                out[i, j, k, 0] = x[i, 0] + r * (c * cos_half[j, k] - s * sin_half[j, k])
                out[i, j, k, 1] = x[i, 1] + r * (s * cos_half[j, k] + c * sin_half[j, k])
                out[i, j, k, 2] = wrap_angle_scalar(theta + turn[j] * times[k])
    return out


def _sagitta(speed: FloatArray, turn: FloatArray, tau: float, segments: int) -> float:
    """The largest distance between an arc of one step and the chords through ``segments +
    1`` equally spaced points on it, over the primitives ``(speed, turn)`` at ``κ = 1``.

    An arc of radius ``r = |v/ω|`` split into ``n`` pieces of angle ``a = |ω|τ/n ≤ π/2``:
    the points of a piece are at angle ``t ∈ [-a/2, a/2]`` from its middle, at distance
    ``r cos t - r cos(a/2) ∈ [0, r(1 - cos(a/2))]`` from the chord's line, and their foot
    ``r sin t`` lies on the chord (``|t| ≤ a/2 ≤ π/2``); so every point of the arc lies within
    the sagitta ``r(1 - cos(a/2)) = 2 r sin²(a/4)`` of the polyline. Written as
    ``|v| τ · 2 sin²(φ/(4n))/φ`` with ``φ = |ω|τ`` (its limit ``φ/(8n²)`` for tiny ``φ``); a
    slower step (``κ < 1``) has a smaller radius and sagitta.
    """
    phi = np.abs(turn) * tau
    with np.errstate(divide="ignore", invalid="ignore"):
        g = np.where(
            phi < 1e-8, phi / (8.0 * segments**2), 2.0 * np.sin(phi / (4 * segments)) ** 2 / phi
        )
    return float(np.max(np.abs(speed) * tau * g))


def pose_metric_coordinates(x: Any, heading_weight: float) -> FloatArray:
    """``[p1, p2, w cos θ, w sin θ]`` of poses ``(..., 3)`` ``[p1, p2, θ]``: their Euclidean
    distance is a pose distance that wraps the heading (``w`` metres per radian for small
    turns)."""
    x = np.asarray(x, dtype=np.float64)
    w, theta = heading_weight, x[..., 2]
    return np.stack([x[..., 0], x[..., 1], w * np.cos(theta), w * np.sin(theta)], axis=-1)


@dataclass(frozen=True)
class SE2Robot:
    """A unicycle in SE(2) with motion primitives: state ``[p1, p2, θ]`` (θ in radians).

    Controls are the primitives ``(v, ω)``, the product ``speeds × turn_rates`` (speed-major:
    control ``i·len(turn_rates) + j`` is ``(speeds[i], turn_rates[j])``). The pose metric for
    δ-crossing (Definition 1) is

    ``d_X(x, x') = sqrt(|p - p'|² + (2 w sin((θ - θ')/2))²)``,

    ``w = heading_weight`` (metres per radian: turning by a small angle ``Δθ`` counts as
    moving ``w |Δθ|``, a half turn as ``2w``). It is the Euclidean distance of the
    :meth:`metric_coordinates` ``[p1, p2, w cos θ, w sin θ]``, because
    ``|w(cos θ - cos θ', sin θ - sin θ')|² = w²(2 - 2 cos(θ - θ')) = (2 w sin((θ - θ')/2))²``;
    so it is a metric on poses (θ modulo 2π).

    Attributes:
        speeds: the primitives' speeds ``v`` in m/s (negative: backwards).
        turn_rates: the primitives' turn rates ``ω`` in rad/s (degrees per second in
            scenario files).
        heading_weight: ``w`` of the pose metric, in m per rad, ``> 0``.
        tau: time step ``τ``.
        slowdown: ``κ`` inside a slow region, in ``(0, 1]`` (scales the speed).
        slow_regions: where the robot slows down.
        path_samples: points ``P`` of :meth:`swept_path` per step (raised so that no piece
            of an arc turns by more than 90°).
    """

    speeds: tuple[float, ...] = config_key(
        (0.0, 1.0, 2.0),
        kind="floats",
        min_len=1,
        doc="speeds v of the motion primitives (m/s; negative: backwards)",
    )
    turn_rates: tuple[float, ...] = config_key(
        tuple(math.radians(w) for w in (-60.0, -30.0, 0.0, 30.0, 60.0)),
        unit="degrees",
        kind="floats",
        min_len=1,
        doc="turn rates ω of the motion primitives in degrees per second (controls:"
        " speeds × turn_rates)",
    )
    heading_weight: float = config_key(
        1.0,
        kind="float",
        low=0.0,
        low_open=True,
        hint="metres per radian of heading",
        doc="weight w (m/rad) of the heading in the pose metric d_X for δ-crossing",
    )
    tau: float = field(default=1.0, metadata={FROM_SCENARIO: "tau"})
    slowdown: float = config_key(0.5, **SLOWDOWN_KEY)
    slow_regions: Regions = field(default_factory=Regions, metadata={FROM_SCENARIO: "clouds"})
    path_samples: int = config_key(
        5,
        kind="int",
        low=2,
        high=MAX_PATH_SAMPLES,
        doc="points per step of the swept path that obstacle checks follow",
    )

    def __post_init__(self) -> None:
        speeds = as_float_array("robot.speeds", self.speeds, ndim=1)
        turns = as_float_array("robot.turn_rates", self.turn_rates, ndim=1)
        if speeds.size == 0 or turns.size == 0:
            raise ModelError("robot.speeds and robot.turn_rates must each have at least one value")
        if not np.any(speeds != 0) and not np.any(turns != 0):
            raise ModelError(
                "robot.speeds must hold a non-zero speed or robot.turn_rates a non-zero turn"
                " rate: primitives that are all (0, 0) cannot move"
            )
        object.__setattr__(self, "tau", check_positive("robot.tau", self.tau))
        turn_per_step = float(np.max(np.abs(turns))) * self.tau
        if turn_per_step > _MAX_TURN:
            raise ModelError(
                "robot.turn_rates must turn by at most 720° in a step (|ω| τ <= 4π); got"
                f" {math.degrees(turn_per_step):.4g}°; use smaller turn rates"
            )
        object.__setattr__(self, "speeds", tuple(float(v) for v in speeds))
        object.__setattr__(self, "turn_rates", tuple(float(w) for w in turns))
        # heading_weight and path_samples, as declared (slowdown: with its clouds, below)
        check_declared(self, "robot", skip=("slowdown",))
        object.__setattr__(self, "slowdown", check_slowing(self.slowdown, self.slow_regions))
        v, w = np.meshgrid(speeds, turns, indexing="ij")
        controls = np.stack([v.ravel(), w.ravel()], axis=-1)
        controls.setflags(write=False)
        object.__setattr__(self, "_controls", controls)
        speed = np.ascontiguousarray(controls[:, 0]) * self.tau  # v τ: the times are in steps
        turn = np.ascontiguousarray(controls[:, 1]) * self.tau
        object.__setattr__(self, "_speed_tau", speed)
        object.__setattr__(self, "_turn_tau", turn)
        object.__setattr__(self, "_reps", self._representatives(controls))
        segments = max(self.path_samples - 1, math.ceil(2.0 * float(np.max(np.abs(turn))) / np.pi))
        object.__setattr__(self, "_path_times", np.linspace(0.0, 1.0, segments + 1))
        object.__setattr__(
            self, "_margin", _sagitta(controls[:, 0], controls[:, 1], self.tau, segments)
        )

    def _representatives(self, controls: FloatArray) -> IntArray:
        """For each primitive, the first with the same successor from every state.

        From a pose ``(p, θ)`` a primitive moves the position by ``κ e^{iθ} D`` with the
        displacement ``D = v τ sinc(ωτ/2) e^{iωτ/2}`` (complex numbers; the one of the state
        ``θ = 0``, ``κ = 1``) and turns by ``ωτ``; two primitives have the same successors
        from every state (every ``θ`` and ``κ``) exactly when their ``D`` are equal and their
        turns are equal modulo 2π (a zero speed turning by 0 or 2π, or a full circle, which
        returns to its start)."""
        start = np.zeros((1, 3))
        moved = _se2_points(start, np.ones(1), self._speed_tau, self._turn_tau, np.ones(1))  # type: ignore[attr-defined]
        D = moved[0, :, 0, :2]
        turn = controls[:, 1] * self.tau
        reps = np.empty(len(controls), dtype=np.intp)
        for i in range(len(controls)):
            same = np.all(np.abs(D[: i + 1] - D[i]) < _SAME, axis=-1)
            same &= np.abs(wrap_angle(turn[: i + 1] - turn[i])) < _SAME
            reps[i] = int(np.argmax(same))
        reps.setflags(write=False)
        return reps

    # ---- MotionModel ------------------------------------------------------------------------

    @property
    def controls(self) -> FloatArray:
        """``(m, 2)`` the primitives ``[v, ω]`` (m/s, rad/s)."""
        return self._controls  # type: ignore[attr-defined]

    @property
    def state_dim(self) -> int:
        return 3

    @property
    def heading_index(self) -> int:
        """The index of ``θ`` in the state (a sensor's field of view turns with it)."""
        return 2

    @property
    def state_names(self) -> tuple[str, ...]:
        """Names of the state components (the results' ``robot_state`` coordinate)."""
        return ("px", "py", "theta")

    @property
    def state_units(self) -> tuple[str, ...]:
        """Units of the state components."""
        return ("m", "m", "rad")

    @property
    def control_names(self) -> tuple[str, ...]:
        """Names of a primitive's components (the columns of :attr:`controls`)."""
        return ("speed", "turn_rate")

    @property
    def control_units(self) -> tuple[str, ...]:
        """Units of a primitive's components (the model's: turn rates in rad/s)."""
        return ("m/s", "rad/s")

    @property
    def control_representatives(self) -> IntArray:
        return self._reps  # type: ignore[attr-defined]

    def slowdown_factor(self, x: Any) -> FloatArray:
        """``κ(x)``: ``slowdown`` inside a slow region, 1 elsewhere; ``(..., n_x) -> (...)``."""
        return slowdown_factor(self.slowdown, self.slow_regions, self.position(x))

    def _poses(self, x: Any, times: FloatArray) -> FloatArray:
        """``(..., m, K, 3)`` poses after each primitive for ``times`` (fractions of τ)."""
        x = np.asarray(x, dtype=np.float64)
        if x.ndim < 1 or x.shape[-1] != 3:
            raise ModelError(f"robot states must have shape (..., 3) [p1, p2, θ]; got {x.shape}")
        flat = np.ascontiguousarray(x.reshape(-1, 3))
        if len(self.slow_regions):
            kappa = np.ascontiguousarray(self.slowdown_factor(flat), dtype=np.float64)
        else:
            kappa = np.ones(flat.shape[0])
        out = _se2_points(flat, kappa, self._speed_tau, self._turn_tau, times)  # type: ignore[attr-defined]
        return out.reshape(*x.shape[:-1], *out.shape[1:])

    def step(self, x: Any) -> FloatArray:
        """Successors under every primitive: ``(..., 3) -> (..., m, 3)``."""
        return self._poses(x, np.ones(1))[..., 0, :]

    def swept_path(self, x: Any) -> tuple[FloatArray, float]:
        """The planar path under each primitive over one step: ``(..., m, P, 2)`` points on the
        arc at equal times (first: the start, last: the successor's position) and the margin,
        the largest sagitta of a piece (:func:`_sagitta`): every point of the true arc lies
        within ``margin`` of the polyline through the points."""
        points = self._poses(x, self._path_times)[..., :2]  # type: ignore[attr-defined]
        return points, float(self._margin)  # type: ignore[attr-defined]

    def distance(self, x1: Any, x2: Any) -> FloatArray:
        """``d_X = sqrt(|Δp|² + (2 w sin(Δθ/2))²)`` over broadcast leading axes."""
        a = np.asarray(x1, dtype=np.float64)
        b = np.asarray(x2, dtype=np.float64)
        dp = a[..., :2] - b[..., :2]
        chord = 2.0 * self.heading_weight * np.sin((a[..., 2] - b[..., 2]) / 2.0)
        d: FloatArray = np.sqrt(np.sum(dp**2, axis=-1) + chord**2)
        return d

    def position(self, x: Any) -> FloatArray:
        return np.asarray(x, dtype=np.float64)[..., :2]

    def metric_coordinates(self, x: Any) -> FloatArray:
        """``[p1, p2, w cos θ, w sin θ]``, whose Euclidean distance is :meth:`distance`."""
        return pose_metric_coordinates(x, self.heading_weight)

    def describe_control(self, index: int) -> str:
        """A readable name of primitive ``index``: ``"speed 2 turn 30°/s"``."""
        v, w = self.controls[index]
        return f"speed {v:g} turn {math.degrees(w):.0f}°/s"

    # ---- start states -----------------------------------------------------------------------

    @classmethod
    def start_state(cls, entry: Sequence[float], where: str = "robot.start") -> FloatArray:
        """The state of an explicit start ``[p1, p2]`` (heading 0) or ``[p1, p2, θ]`` with ``θ``
        in degrees, as scenario files write it.

        Raises:
            ModelError: naming ``where`` if ``entry`` has another length.
        """
        state = padded_start(entry, where, 3, (2, 3), "[p1, p2] or [p1, p2, θ in degrees]")
        state[2] = wrap_angle(UNITS["degrees"][1](float(state[2])))
        return state

    @classmethod
    def start_at(cls, position: Any, target: Any) -> FloatArray:
        """The state of a random start at ``position``: facing ``target`` (the target's
        initial position)."""
        p = np.asarray(position, dtype=np.float64)
        t = np.asarray(target, dtype=np.float64)
        return np.array([p[0], p[1], float(wrap_angle(math.atan2(t[1] - p[1], t[0] - p[0])))])
