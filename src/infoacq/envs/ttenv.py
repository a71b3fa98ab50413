"""ttenv's ``TargetTracking-v1`` and ``-v0`` (``coco66/ttenv`` master) as Gymnasium
environments: :class:`TTEnv` (``infoacq/TTEnv-v1``, scenario ``ttenv-v1``) and
:class:`TTEnvV0` (``infoacq/TTEnv-v0``, scenario ``ttenv-v0``).

The models are the scenario's: its robot (the SE(2) arc of each of the 12 actions, in
ttenv's order, ``base.py:29-33``), its sensor (``h``, ``R``, ``C = ∂h/∂y`` and detection),
its target (types ``ttenv`` / ``ttenv_static``, with its map, :mod:`infoacq.models.ttenv_map`)
and its filter's model ``A``, ``W``, ``Σ₀``. The semantics are ttenv's, not a study's
(``ttenv/base.py:62-93``):

* **Reset.** ttenv's random start (``get_init_pose_random``, ``base.py:118-194``, from
  ``reset(seed=)``): the robot at the map's centre on an empty map (else uniform in the free
  space), a uniform heading; the belief mean 5-20 m from it at a uniform angle, the target
  0-20 m beyond the belief within ±π/2 of the robot→belief direction, both at rest. Then a
  measurement ``z₀`` and update at the initial poses, then a predict.
* **Step.** (1) The robot's arc end point; if it fails ttenv's wall test (:func:`is_collision`,
  the margin window and the shrunk box) the position is kept, the new heading taken and a
  collision counted; else if it comes within 1 m of a true target the position is kept; the
  pose is clipped to the box (``agent_models.py:156-188``). (2) Each target's step. (3) Each
  target measured if in range, in the field of view and in line of sight, and its belief
  updated; no update on a miss. (4) The reward ``0.1·(−mean_i log det Σ_i)`` of the updated
  covariances, ``min(0, r) − 1`` on a collision (``base.py:253-261``). (5) Each belief
  predicted. (6) The observation from the predicted belief.
* **Filter.** ttenv's ``KFbelief`` (``belief_tracker.py:12-78``): predict ``ŷ ← clip(A ŷ)``,
  ``P ← A P Aᵀ + W``; update linearised at the predicted mean with ``P ← (I − K H) P`` (not
  infoacq's Joseph form; equal up to rounding), the bearing innovation wrapped, the mean
  clipped to the target's box (position in the map box; v1 each velocity component within
  ±``max_speed``). The filter is implemented here because infoacq's Kalman step predicts
  and updates in one call and never clips.
* **Observation** (``state_func``, ``target_tracking.py:189-213``; v0 ``86-118``): per
  target ``[r, α, ṙ, α̇, log det Σ, seen]`` (v0: ``[r, α, log det Σ, seen]``) of the
  predicted belief relative to the robot, with ttenv's ``vw_to_xydot`` (``util.py:118-135``:
  the straight branch for ``w < 0.001``, signed, and ``w`` where ``w τ`` is meant), then the
  closest obstacle ``(o_d, o_α)`` in the sensor's wedge, ``(max_range, π)`` if none. ttenv
  returns float64 values that can leave its ``Box``; here they are clipped to that box and
  cast to float32 (Gymnasium's checker requires observations in the space).
* **Episode.** Never terminated; truncated after the scenario's ``study.steps`` (100); a
  step after that raises (ttenv's ``TimeLimit`` leaves it undefined).

``info``: ``truth`` (the targets' true states, one row each), ``estimate`` and
``covariance`` (the predicted belief the observation is built from), ``detected`` (this
step's detections) and ``collisions`` (the episode's count so far); at the step that ends
the episode also ``metrics``, ttenv's evaluation metrics of the episode
(:meth:`TTEnv.metrics`, :mod:`infoacq.sim.ttenv_metrics`).

Differences from ttenv that remain: the random numbers (ttenv's global ``np.random``; here
one ``numpy`` generator seeded by ``reset(seed=)``: equal in law, not in draws), the
heading wrap (infoacq's ``(−π, π]``, ttenv's ``[−π, π)``) and infoacq's sensor's
``min_range`` (ttenv has none) and line of sight (on infoacq's map; the same on the empty
maps of the shipped scenarios).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..errors import ConfigError
from ..models.ttenv_map import TTEnvMap, closest_obstacle, is_blocked, is_collision, seen_cells
from ..models.ttenv_target import TTEnvStaticTarget, TTEnvTarget
from ..sim.scenario import Scenario
from ..sim.ttenv_metrics import (
    episode_nlogdetcov,
    nlogdetcov_bounds,
    normalised_nlogdetcov,
    recovery_rate,
    visit_ratio,
)
from ..sim.world.world import World, build_world, obstacle_map
from .tracking import load_env_scenario

__all__ = [
    "START_SETS",
    "StartSet",
    "TTEnv",
    "TTEnvV0",
    "relative_velocity_polar",
    "sample_start",
    "start_set_of",
    "vw_to_xydot",
]

FloatArray = np.ndarray[Any, np.dtype[np.float64]]

#: The robot's clearance from a true target, m (``margin``, ``metadata.py:37``; the check
#: ``agent_models.py:33-34``).
TARGET_MARGIN = 1.0
#: The reward's weight of ``−mean log det Σ`` and the collision penalty
#: (``reward_fun(c_mean=0.1, c_penalty=1.0)``, ``base.py:253``).
C_MEAN = 0.1
C_PENALTY = 1.0
#: The start sampler's ranges (``metadata.py:33-36``, METADATA_v1): robot→belief distance
#: (m) and angle (rad), belief→target distance and angle.
LIN_A2B = (5.0, 20.0)
ANG_A2B = (-math.pi, math.pi)
LIN_B2T = (0.0, 20.0)
ANG_B2T = (-math.pi / 2, math.pi / 2)
#: Tries per pose before the sampler restarts (``base.py:160-190``: ``count > 100``).
START_TRIES = 101


@dataclass(frozen=True)
class StartSet:
    """One of ttenv's initial-configuration sets: the start sampler's ranges
    (``get_init_pose_random``'s keyword arguments, ``base.py:142-194``), whether the belief
    and the target must be hidden from the robot (``blocked``: True, False or None for
    either; ignored on a map without a grid, as ttenv does) and the target speed limit
    and noise constant the set gives ``reset`` (``target_speed_limit``, ``const_q``:
    ``target_tracking.py:161-167``; None: the scenario's)."""

    lin_a2b: tuple[float, float]
    ang_a2b: tuple[float, float]
    lin_b2t: tuple[float, float]
    ang_b2t: tuple[float, float]
    blocked: bool | None = None
    target_speed_limit: float | None = None
    const_q: float | None = None


#: ttenv's initial-configuration sets by name: ``"random"`` the default start (METADATA_v1,
#: ``metadata.py:33-36``); ``"tracking"``, ``"discovery"``, ``"navigation"`` its
#: ``TTENV_EVAL_SET`` (``metadata.py:69-97``) and ``"multi"`` its ``TTENV_EVAL_MULTI_SET``
#: (``metadata.py:99-109``).
START_SETS: dict[str, StartSet] = {
    "random": StartSet(LIN_A2B, ANG_A2B, LIN_B2T, ANG_B2T),
    "tracking": StartSet((3.0, 10.0), ANG_A2B, (0.0, 3.0), ANG_B2T, False, 3.2, 0.5),
    "discovery": StartSet((3.0, 10.0), ANG_A2B, (10.0, 15.0), ANG_B2T, None, 2.0, 0.2),
    "navigation": StartSet((10.0, 20.0), ANG_A2B, (0.0, 3.0), ANG_B2T, True, 2.0, 0.2),
    "multi": StartSet((3.0, 10.0), ANG_A2B, (0.0, 3.0), ANG_B2T, None, 1.0, 0.02),
}


def start_set_of(name: str) -> StartSet:
    """The start set ``name`` of :data:`START_SETS`.

    Raises:
        ConfigError: for an unknown name, listing the names.
    """
    if name not in START_SETS:
        raise ConfigError(f"start_set: unknown set {name!r}; choose one of {', '.join(START_SETS)}")
    return START_SETS[name]


#: The observation's bounds (``set_limits``, ``target_tracking.py:215-232``; v0 l. 99-106):
#: range, relative-velocity offset (``v_max + 3``), bearing rate, log det Σ, seen.
R_MAX_OBS = 600.0
RDOT_OFFSET = 3.0
ALPHADOT_MAX = 10 * math.pi
LOGDET_MAX = 50.0
SEEN_MAX = 2.0
#: ``vw_to_xydot``'s threshold on the signed turn rate (``util.py:118-135``).
STRAIGHT_W = 0.001


def wrap_around(a: float) -> float:
    """ttenv's one-shift wrap into ``[−π, π)`` (``util.py:7-14``)."""
    if a >= math.pi:
        return a - 2 * math.pi
    if a < -math.pi:
        return a + 2 * math.pi
    return a


def vw_to_xydot(v: float, w: float, theta: float) -> tuple[float, float]:
    """ttenv's ``vw_to_xydot`` (``util.py:118-135``), its quirks kept: the straight branch
    for ``w < 0.001`` (signed) and ``w`` in place of ``w τ``."""
    if w < STRAIGHT_W:
        return v * math.cos(theta + w / 2), v * math.sin(theta + w / 2)
    return v / w * (math.sin(theta + w) - math.sin(theta)), v / w * (
        math.cos(theta) - math.cos(theta + w)
    )


def _rot_dot(p: FloatArray, p_dot: Any, theta: float, w: float) -> FloatArray:
    """``d/dt [Rᵀ(θ) p]`` (``util.py:55-73``)."""
    c, s = math.cos(theta), math.sin(theta)
    return np.array(
        [
            (-s * p[0] + c * p[1]) * w + c * p_dot[0] + s * p_dot[1],
            -(c * p[0] + s * p[1]) * w - s * p_dot[0] + c * p_dot[1],
        ]
    )


def relative_velocity_polar(
    p_target: FloatArray, v_target: FloatArray, pose: FloatArray, v: float, w: float
) -> tuple[float, float]:
    """``(ṙ, α̇)`` of a point relative to the robot (``relative_velocity_polar``,
    ``util.py:79-98``, and ``cartesian2polar_dot``, l. 21-27)."""
    theta = float(pose[2])
    c, s = math.cos(theta), math.sin(theta)
    d = p_target - pose[:2]
    q = np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]])
    q_dot = _rot_dot(p_target, v_target, theta, w) - _rot_dot(
        pose[:2], vw_to_xydot(v, w, theta), theta, w
    )
    r2 = q[0] * q[0] + q[1] * q[1]
    if r2 == 0:
        return 0.0, 0.0
    return (q[0] * q_dot[0] + q[1] * q_dot[1]) / math.sqrt(r2), (
        q[0] * q_dot[1] - q_dot[0] * q[1]
    ) / r2


def _rand_pose(
    rng: np.random.Generator, frame: FloatArray, lin: tuple[float, float], ang: tuple[float, float]
) -> FloatArray:
    """``gen_rand_pose`` (``base.py:118-140``): ``(x, y, yaw)`` at a uniform angle (drawn
    first) and radius in ``frame``'s coordinates."""
    lo, hi = ang
    if hi < lo:
        hi += 2 * math.pi
    a = wrap_around(rng.random() * (hi - lo) + lo)
    r = rng.random() * (lin[1] - lin[0]) + lin[0]
    c, s = math.cos(frame[2]), math.sin(frame[2])
    x, y = r * math.cos(a), r * math.sin(a)
    return np.array([c * x - s * y + frame[0], s * x + c * y + frame[1], a + frame[2]])


def _set_overrides(scenario: Scenario, ranges: StartSet) -> dict[str, Any]:
    """The scenario settings a start set replaces: each target's ``max_speed`` (type
    ``ttenv``) and ``q``."""
    out: dict[str, Any] = {}
    for i, t in enumerate(scenario.targets):
        key = scenario.target_key(i)
        if ranges.target_speed_limit is not None and hasattr(t, "max_speed"):
            out[f"{key}.max_speed"] = ranges.target_speed_limit
        if ranges.const_q is not None:
            out[f"{key}.q"] = ranges.const_q
    return out


def sample_start(
    rng: np.random.Generator,
    world: TTEnvMap,
    n_targets: int,
    ranges: StartSet = START_SETS["random"],
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """ttenv's random start (``get_init_pose_random``, ``base.py:142-194``) with the ranges
    and the ``blocked`` rule of ``ranges`` (default: ttenv's default start): the robot's pose
    ``(3,)``, the belief means' and the targets' positions ``(N, 2)``."""
    lower, upper = np.asarray(world.lower), np.asarray(world.upper)
    blocked = None if world.grid is None else ranges.blocked  # base.py:148-150
    while True:
        if world.grid is None:
            robot_xy = (lower + upper) / 2
        else:
            robot_xy = rng.random(2) * (upper - lower) + lower
            while is_collision(world, robot_xy):
                robot_xy = rng.random(2) * (upper - lower) + lower
        robot = np.array([robot_xy[0], robot_xy[1], rng.random() * 2 * math.pi - math.pi])
        beliefs: list[FloatArray] = []
        targets: list[FloatArray] = []
        for _ in range(n_targets):
            belief = _draw_valid(rng, world, robot, ranges.lin_a2b, ranges.ang_a2b, blocked)
            if belief is None:
                break
            target = _draw_valid(rng, world, belief, ranges.lin_b2t, ranges.ang_b2t, blocked, robot)
            if target is None:
                break
            beliefs.append(belief[:2])
            targets.append(target[:2])
        if len(targets) == n_targets:
            return robot, np.array(beliefs), np.array(targets)


def _draw_valid(
    rng: np.random.Generator,
    world: TTEnvMap,
    frame: FloatArray,
    lin: tuple[float, float],
    ang: tuple[float, float],
    blocked: bool | None = None,
    robot: FloatArray | None = None,
) -> FloatArray | None:
    """A pose drawn in ``frame`` off the walls and, unless ``blocked`` is None, hidden from
    (True) or seen by (False) the robot (``robot``, default ``frame``; ``base.py:160-190``)."""
    seer = frame if robot is None else robot
    for _ in range(START_TRIES):
        pose = _rand_pose(rng, frame, lin, ang)
        if is_collision(world, pose[:2]):
            continue
        if blocked is None or is_blocked(world, seer[:2], pose[:2]) == blocked:
            return pose
    return None


class TTEnv(gym.Env[np.ndarray, np.int64]):
    """ttenv's ``TargetTracking-v1`` on a scenario's models (module docstring).

    Args:
        scenario: a built-in name, a path to a TOML file or a Scenario whose target is of
            type ``ttenv`` or ``ttenv_static`` and whose robot is ``se2``.
        overrides: scenario settings replaced first (``{"steps": 20}``).
        start_set: one of ttenv's initial-configuration sets (:data:`START_SETS`):
            ``"random"`` (default), ``"tracking"``, ``"discovery"``, ``"navigation"`` or
            ``"multi"``. A set's target speed limit and noise constant replace the
            targets' ``max_speed`` (type ``ttenv``) and ``q`` (truth and filter, as ttenv's
            ``known_noise``) before ``overrides``.
    """

    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012 - Gymnasium's convention

    def __init__(
        self,
        scenario: str | os.PathLike[str] | Scenario = "ttenv-v1",
        overrides: dict[str, Any] | None = None,
        start_set: str = "random",
    ) -> None:
        self.start_set = start_set
        self._ranges = start_set_of(start_set)
        base = load_env_scenario(scenario)
        self.scenario = load_env_scenario(
            base, {**_set_overrides(base, self._ranges), **dict(overrides or {})}
        )
        world: World = build_world(self.scenario, [self.scenario.policies[0].name])
        self._world = world
        self._obstacles = obstacle_map(self.scenario)
        self.targets = world.targets
        first = self.targets[0]
        if not isinstance(first, TTEnvTarget | TTEnvStaticTarget) or any(
            type(t) is not type(first) for t in self.targets
        ):
            raise ConfigError(
                "TTEnv needs targets of type ttenv or ttenv_static (one type); got"
                f" {sorted({type(t).__name__ for t in self.targets})}"
            )
        self.map: TTEnvMap = first.world(self._obstacles)
        self.robot = world.robot
        self.sensor = world.sensor
        estimators = world.setup(self.scenario.policies[0].name).estimators
        self._A = [np.asarray(e.target.A, dtype=np.float64) for e in estimators]  # type: ignore[attr-defined]
        self._W = [np.asarray(e.target.Q, dtype=np.float64) for e in estimators]  # type: ignore[attr-defined]
        self._P0 = [np.asarray(p, dtype=np.float64) for p in world.priors]
        self._n_y = int(self._A[0].shape[0])
        self._velocity = self._n_y == 4
        lo, hi = list(self.map.lower), list(self.map.upper)
        if self._velocity:
            v_max = float(first.max_speed) if isinstance(first, TTEnvTarget) else 0.0
            lo, hi = [*lo, -v_max, -v_max], [*hi, v_max, v_max]
        else:
            v_max = 0.0
        self._lo, self._hi = np.array(lo), np.array(hi)
        self._fov = math.radians(float(self.sensor.field_of_view))  # type: ignore[attr-defined]
        self._r_max = float(self.sensor.max_range)  # type: ignore[attr-defined]
        self.max_steps = int(self.scenario.study.steps)
        self.action_space = spaces.Discrete(len(self.robot.controls))
        per = (
            (
                [0, -math.pi, -(v_max + RDOT_OFFSET), -ALPHADOT_MAX, -LOGDET_MAX, 0],
                [R_MAX_OBS, math.pi, v_max + RDOT_OFFSET, ALPHADOT_MAX, LOGDET_MAX, SEEN_MAX],
            )
            if self._velocity
            else ([0, -math.pi, -LOGDET_MAX, 0], [R_MAX_OBS, math.pi, LOGDET_MAX, SEEN_MAX])
        )
        n = len(self.targets)
        low = np.array(per[0] * n + [0.0, -math.pi], dtype=np.float32)
        high = np.array(per[1] * n + [self._r_max, math.pi], dtype=np.float32)
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self._low, self._high = low, high
        self._n_actions = len(self.robot.controls)
        self._x: FloatArray | None = None
        self._visited: np.ndarray | None = None
        self._logdets: list[list[float]] = []
        self._seen: list[np.ndarray] = []
        self._updated = 0.0
        # ttenv's bounds of the normalised -log det (eval_anytime_planner.py:130-132), the
        # mean over the targets of each one's (one target: ttenv's).
        per_target = [
            nlogdetcov_bounds(P0, A, W, self.max_steps)
            for P0, A, W in zip(self._P0, self._A, self._W, strict=True)
        ]
        self.nlogdetcov_bounds: tuple[float, float] = (
            float(np.mean([b[0] for b in per_target])),
            float(np.mean([b[1] for b in per_target])),
        )

    # -- the pieces of a step ------------------------------------------------------------

    def _move_robot(self, action: int) -> bool:
        """Step 1: the arc's end point, ttenv's wall and target-margin checks, the box clip;
        True on a collision (``agent_models.py:156-188``)."""
        assert self._x is not None
        new = np.array(self.robot.step(self._x)[action], dtype=np.float64)
        collided = is_collision(self.map, new[:2])
        if collided or any(math.dist(new[:2], y[:2]) < TARGET_MARGIN for y in self._truth):
            new[:2] = self._x[:2]
        lower = [*self.map.lower, -math.pi]
        upper = [*self.map.upper, math.pi]
        self._x = np.clip(new, lower, upper)
        return collided

    def _observe_and_update(self) -> np.ndarray:
        """Step 3: measure each target; update its belief when detected
        (``observe_and_update_belief``, ``base.py:239-248``)."""
        x = self._x
        seen = np.zeros(len(self.targets), dtype=bool)
        for i, y in enumerate(self._truth):
            if not bool(self.sensor.detects(x, y)):
                continue
            seen[i] = True
            R = np.asarray(self.sensor.noise_covariance(x, y), dtype=np.float64)
            z = np.asarray(self.sensor.measurement(x, y)) + np.sqrt(np.diag(R)) * (
                self.np_random.standard_normal(R.shape[0])
            )
            self._update(i, z, R)
        return seen

    def _update(self, i: int, z: FloatArray, R: FloatArray) -> None:
        """ttenv's EKF update (``KFbelief.update``, ``belief_tracker.py:50-78``)."""
        mean, P = self._mean[i], self._cov[i]
        H = np.asarray(self.sensor.observation_matrix(self._x, mean), dtype=np.float64)
        nu = z - np.asarray(self.sensor.measurement(self._x, mean))
        nu[1] = wrap_around(float(nu[1]))
        S = H @ P @ H.T + R
        K = P @ H.T @ np.linalg.inv(S)
        self._cov[i] = (np.eye(self._n_y) - K @ H) @ P
        self._mean[i] = np.clip(mean + K @ nu, self._lo, self._hi)

    def _predict(self) -> None:
        """``KFbelief.predict`` (``belief_tracker.py:44-48``) for every target."""
        for i in range(len(self.targets)):
            self._mean[i] = np.clip(self._A[i] @ self._mean[i], self._lo, self._hi)
            self._cov[i] = self._A[i] @ self._cov[i] @ self._A[i].T + self._W[i]

    def _reward(self, collided: bool) -> tuple[float, float]:
        """``reward_fun`` (``base.py:253-261``) of the updated covariances, and its
        ``r_mean = −mean_i log det Σ_i`` (ttenv's ``info['mean_nlogdetcov']``)."""
        logdet = [math.log(np.linalg.det(P)) for P in self._cov]
        r_mean = -float(np.mean(logdet))
        reward = C_MEAN * r_mean
        return (min(0.0, reward) - C_PENALTY if collided else reward), r_mean

    def _record(self, seen: np.ndarray) -> None:
        """What ttenv's evaluation records after a step (``eval_anytime_planner.py``): the
        predicted ``log det Σ_i`` (l. 159), the detections (l. 144) and, at a step that
        observes no target, the cells the sensor's rays sweep (``target_tracking.py:211-213``)."""
        self._logdets.append([math.log(np.linalg.det(P)) for P in self._cov])
        self._seen.append(seen.copy())
        if self._visited is not None and not seen.any():
            self._visited |= seen_cells(self.map, self._x, self._fov, self._r_max)

    def metrics(self) -> dict[str, float]:
        """ttenv's evaluation metrics of the episode so far (``origin/dev``'s
        ``pub/eval_anytime_planner.py``; :mod:`infoacq.sim.ttenv_metrics`), complete once it
        has ended (the bounds are those of the whole episode):

        * ``nlogdetcov``: ``Σ_t −mean_i log det Σ_i`` of the predicted covariances (l. 159);
        * ``nlogdetcov_normalised``: ``(nlogdetcov − lb) / (ub − lb)`` with ttenv's bounds
          (:attr:`nlogdetcov_bounds`, ``util.py:168-192``; l. 163): 0 for an episode that
          never detects a target;
        * ``nlogdetcov_updated``: ``Σ_t`` of ttenv's ``info['mean_nlogdetcov']``, the
          updated covariances' (``run_example.py:38-40``);
        * ``collisions``: the steps whose end point failed the wall test (l. 165);
        * ``recovery_rate``: infoacq's rate of re-detection after a loss
          (:func:`~infoacq.sim.ttenv_metrics.recovery_rate`; ttenv's ``resilience_rate`` was
          never published) of the flags ttenv's evaluation records, the reset's and the
          steps' before the last (l. 144); NaN without a loss;
        * ``detected_fraction``: the fraction of the reset and steps that detected a target,
          averaged over the targets (infoacq's);
        * ``visit_ratio`` (grid maps only): the free cells swept at steps that observed no
          target, over the free cells (l. 167-169; :meth:`visit_ratio`).

        Raises:
            ConfigError: before :meth:`reset`.
        """
        if self._x is None:
            raise ConfigError("call reset() before metrics()")
        seen = np.array(self._seen, dtype=bool)
        steps = self._logdets
        total = episode_nlogdetcov(steps) if steps else 0.0
        out = {
            "nlogdetcov": total,
            "nlogdetcov_normalised": normalised_nlogdetcov(total, self.nlogdetcov_bounds),
            "nlogdetcov_updated": self._updated,
            "collisions": float(self.collisions),
            "recovery_rate": recovery_rate(seen[: max(1, self._k)]),
            "detected_fraction": float(seen.mean()),
        }
        if self._visited is not None:
            out["visit_ratio"] = self.visit_ratio()
        return out

    def visit_ratio(self) -> float:
        """The episode's visit ratio so far (:func:`~infoacq.sim.ttenv_metrics.visit_ratio`).

        Raises:
            ConfigError: on a map without a grid (ttenv's "empty" maps), or before
                :meth:`reset`.
        """
        if self._x is None:
            raise ConfigError("call reset() before visit_ratio()")
        return visit_ratio(self._visited, self.map.grid)

    def _observation(self, vw: tuple[float, float], seen: np.ndarray) -> np.ndarray:
        """``state_func`` (``target_tracking.py:189-213``) of the predicted beliefs."""
        x = self._x
        assert x is not None
        out: list[float] = []
        c, s = math.cos(x[2]), math.sin(x[2])
        for i, mean in enumerate(self._mean):
            d = mean[:2] - x[:2]
            q = (c * d[0] + s * d[1], -s * d[0] + c * d[1])
            out += [math.hypot(*q), math.atan2(q[1], q[0])]
            if self._velocity:
                out += list(relative_velocity_polar(mean[:2], mean[2:4], x, *vw))
            out += [math.log(np.linalg.det(self._cov[i])), float(seen[i])]
        obstacle = closest_obstacle(self.map, x, self._fov, self._r_max)
        out += list(obstacle) if obstacle is not None else [self._r_max, math.pi]
        obs = np.array(out, dtype=np.float64)
        return np.clip(obs, self._low, self._high).astype(np.float32)

    def _info(self, seen: np.ndarray) -> dict[str, Any]:
        return {
            "truth": np.array(self._truth),
            "estimate": np.array(self._mean),
            "covariance": np.array(self._cov),
            "detected": seen.copy(),
            "collisions": self.collisions,
        }

    # -- Gymnasium -----------------------------------------------------------------------

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """ttenv's reset (``target_tracking.py:161-187``): a random start, ``z₀`` and an
        update, a predict."""
        super().reset(seed=seed)
        robot, beliefs, targets = sample_start(
            self.np_random, self.map, len(self.targets), self._ranges
        )
        pad = np.zeros(self._n_y - 2)
        self._x = robot
        self._truth = [np.concatenate([t, pad]) for t in targets]
        self._mean = [np.concatenate([b, pad]) for b in beliefs]
        self._cov = [P.copy() for P in self._P0]
        self.collisions = 0
        self._k = 0
        seen = self._observe_and_update()
        self._predict()
        # ttenv's evaluation resets its visit map after the reset (l. 129) and records the
        # reset's detections, not its log det (l. 144, 159).
        grid = self.map.grid
        self._visited = None if grid is None else np.zeros(grid.shape, dtype=bool)
        self._logdets = []
        self._seen = [seen.copy()]
        self._updated = 0.0
        return self._observation((0.0, 0.0), seen), self._info(seen)

    def step(
        self, action: np.int64 | int
    ) -> tuple[np.ndarray, SupportsFloat, bool, bool, dict[str, Any]]:
        """ttenv's step (``base.py:69-93``; module docstring)."""
        if self._x is None:
            raise ConfigError("call reset() before step()")
        if self._k >= self.max_steps:
            raise ConfigError("the episode has ended; call reset() to start a new one")
        if not self.action_space.contains(action):
            raise ConfigError(
                f"the action must be an integer in [0, {self._n_actions}); got {action!r}"
            )
        a = int(action)
        collided = self._move_robot(a)
        self.collisions += int(collided)
        self._truth = [
            np.asarray(
                t.react(  # type: ignore[attr-defined]
                    y,
                    self._k,
                    self._x,
                    self._obstacles,
                    self.np_random.standard_normal(t.motion_noise_dim),  # type: ignore[attr-defined]
                ),
                dtype=np.float64,
            )
            for t, y in zip(self.targets, self._truth, strict=True)
        ]
        seen = self._observe_and_update()
        reward, r_mean = self._reward(collided)
        self._updated += r_mean
        self._predict()
        self._k += 1
        self._record(seen)
        v, w = (float(u) for u in self.robot.controls[a])
        truncated = self._k >= self.max_steps
        info = self._info(seen)
        if truncated:
            info["metrics"] = self.metrics()
        return self._observation((v, w), seen), reward, False, truncated, info


class TTEnvV0(TTEnv):
    """ttenv's ``TargetTracking-v0`` (scenario ``ttenv-v0``: the random-walk target)."""

    def __init__(
        self,
        scenario: str | os.PathLike[str] | Scenario = "ttenv-v0",
        overrides: dict[str, Any] | None = None,
        start_set: str = "random",
    ) -> None:
        super().__init__(scenario, overrides, start_set)
