"""The per-run draws of a scenario before the episode: the robots' starts and the estimate.

:func:`start_state` places every robot of run ``run_index`` (explicit starts cycled, random
starts resampled until free), :func:`draw_start` does so from the run's own streams, and
:func:`initial_estimate` gives a filter's ``ŷ₀``. :func:`check_apart` is the one test that two
robots' starts do not overlap, shared with the load-time check of explicit starts.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..._validate import FloatArray
from ...errors import ConfigError
from ...models.team import member_states, members
from ...planning.reachable_sets import longest_admissible_path
from ..config.robots import StartAround
from ..config.scenario import Scenario
from .models import nominal_state, obstacle_map, regions, robot_model, target_model, true_start
from .streams import robot_streams, run_streams

__all__ = [
    "START_TRIES",
    "check_apart",
    "check_starts_unblocked",
    "draw_start",
    "initial_estimate",
    "overlapped",
    "start_state",
]

START_TRIES = 10_000
"""How many points the start sampler draws before it gives up (per run)."""


def initial_estimate(
    scenario: Scenario, rng: np.random.Generator, index: int = 0, start: FloatArray | None = None
) -> FloatArray:
    """The filter's ``ŷ₀`` of target ``index`` (see :attr:`TargetConfig.estimate`) about its
    true start ``start`` (:func:`true_start`; default the target's ``y0``, which is the true
    start of a target without its own motion); ``rng`` is the run's estimate stream of that
    target (``n_y`` standard normals are drawn whatever the mode)."""
    cfg = scenario.targets[index]
    e = rng.standard_normal(cfg.state_size)
    y0 = nominal_state(scenario, index) if start is None else np.asarray(start, dtype=np.float64)
    est = cfg.estimate
    if est == "sampled":
        return y0 + np.linalg.cholesky(cfg.sigma0_matrix()) @ e
    if est == "truth":
        return y0
    return np.array(est, dtype=np.float64)


def start_state(
    scenario: Scenario,
    run_index: int,
    rng: np.random.Generator,
    robot_rngs: Sequence[np.random.Generator] = (),
    centre: FloatArray | None = None,
) -> FloatArray:
    """The robot's start state ``x_0`` for run ``run_index`` (a team's: every robot's
    start side by side).

    A random start around the target is resampled until it lies outside every
    obstacle (and, with ``outside_clouds``, outside the clouds) and, in a team, apart
    from the robots placed before it (``radius``; the robots with explicit starts are
    placed first, in order, then the random ones); an explicit start inside an obstacle
    or another robot's explicit start is refused.

    Args:
        scenario: the scenario.
        run_index: the run (selects an explicit start state ``i mod len``).
        rng: the run's start stream (used for :class:`~..config.sections.StartAround`).
        robot_rngs: the start streams of the ``[[robots]]``, one each (their own
            streams: adding a robot leaves the others' starts unchanged).
        centre: the first target's true initial position, where a random start is
            centred (default: from :func:`true_start`, which builds the target's
            model).

    Raises:
        ConfigError: naming ``robot.start[i]`` (or ``robots[j].start[i]``, and the run)
            if an explicit start lies in an obstacle or another robot, ``robot.start``
            if no free random start was found, or too few streams for the team.
    """
    if len(robot_rngs) != scenario.robot_count - 1:
        raise ConfigError(
            f"start_state: the team has {scenario.robot_count - 1} robots in [[robots]]; pass"
            f" one start stream each as robot_rngs (got {len(robot_rngs)})"
        )
    streams = (rng, *robot_rngs)
    states: dict[int, FloatArray] = {}
    placed: list[tuple[int, FloatArray]] = []
    # explicit starts first (fixed; checked against each other), then the random ones,
    # each drawn apart from every robot placed before it
    explicit = [r for r, c in enumerate(scenario.robots) if not isinstance(c.start, StartAround)]
    drawn = [r for r in range(scenario.robot_count) if r not in explicit]
    for r in (*explicit, *drawn):
        state = _robot_start(scenario, r, run_index, streams[r], placed, centre)
        states[r] = state
        placed.append((r, np.asarray(state[:2], dtype=np.float64)))
    if len(states) == 1:
        return states[0]
    return np.concatenate([states[r] for r in range(scenario.robot_count)])


def draw_start(
    scenario: Scenario,
    seed: int,
    run_index: int,
    start: np.random.Generator | None = None,
    centre: FloatArray | None = None,
) -> FloatArray:
    """The start state of run ``run_index`` with master ``seed``: robot 0's from the run's
    start stream (``start``, default that of :func:`~.streams.run_streams`), each further
    robot's from its own (:func:`~.streams.robot_streams`); ``centre`` as in
    :func:`start_state`."""
    if start is None:
        start = run_streams(seed, run_index).start
    others = [robot_streams(seed, run_index, r).start for r in range(1, scenario.robot_count)]
    return start_state(scenario, run_index, start, others, centre)


def check_starts_unblocked(scenario: Scenario) -> None:
    """Refuse a study in which the obstacles trap a robot at some run's start.

    From every run's start (:func:`draw_start`) each robot needs a path of admissible
    controls as long as every policy's horizon
    (:func:`~infoacq.planning.reachable_sets.longest_admissible_path`: the condition on which
    the planners' expansion refuses). A team's joint control is admissible when every
    robot's is, so each robot is checked on its own.

    Raises:
        ConfigError: naming the start key, the run, the policy and how to fix it.
    """
    obstacles = obstacle_map(scenario)
    if obstacles.is_empty:
        return
    policies = [scenario.policy(name) for name in scenario.policy_names]
    steps = max(p.horizon for p in policies)
    team = robot_model(scenario)
    seen: dict[tuple[int, bytes], int] = {}
    for run in range(scenario.study.runs):
        x0 = draw_start(scenario, scenario.study.seed, run)
        each = zip(members(team), member_states(team, x0), strict=True)
        for r, (robot, x) in enumerate(each):
            key = (r, x.tobytes())
            if key not in seen:
                seen[key] = longest_admissible_path(robot, x, steps, obstacles)
            longest = seen[key]
            if longest < steps:
                raise _trapped(scenario, r, run, x, longest, policies)


def _trapped(
    scenario: Scenario, r: int, run: int, x: FloatArray, longest: int, policies: Sequence[Any]
) -> ConfigError:
    """The refusal of robot ``r`` trapped at run ``run``'s start ``x`` after ``longest``
    steps, naming the first policy that plans further."""
    start = scenario.robots[r].start
    where = f"{scenario.robot_key(r)}.start"
    if not isinstance(start, StartAround):
        where += f"[{run % len(start)}]"
    i, policy = next((i, p) for i, p in enumerate(policies) if p.horizon > longest)
    given = scenario.policies[i].horizon is not None
    horizon = f"policies[{i}].horizon" if given else "planner.horizon"
    shorter = f", or set a horizon of at most {longest}" if longest else ""
    return ConfigError(
        f"{where}: the obstacles trap the robot at the start {[round(float(v), 6) for v in x]}"
        f" of run {run}: every path of {longest + 1} steps from it is blocked, but policy"
        f" {policy.name!r} plans {policy.horizon} steps ({horizon}); move the start or the"
        f" obstacles, give the robot a control that stays (speed 0){shorter}"
    )


def _robot_start(
    scenario: Scenario,
    r: int,
    run_index: int,
    rng: np.random.Generator,
    placed: Sequence[tuple[int, FloatArray]],
    centre: FloatArray | None = None,
) -> FloatArray:
    """Robot ``r``'s start state of run ``run_index`` (:func:`start_state`), apart from
    the robots ``placed`` before it."""
    cfg = scenario.robots[r]
    path = scenario.robot_key(r)
    start = cfg.start
    obstacles = obstacle_map(scenario)
    if centre is None:
        model = target_model(scenario)
        centre = true_start(scenario, run_index, 0, model)[list(model.position_index)]
    if not isinstance(start, StartAround):
        state = cfg.start_state(run_index, centre)
        i = run_index % len(start)
        if not obstacles.is_empty and bool(obstacles.contains(state[:2])):
            raise ConfigError(
                f"{path}.start[{i}]: the start {list(start[i])[:2]} of run {run_index} lies"
                " in an obstacle ([map] or [[obstacles]]); move the start into free space"
            )
        check_apart(scenario, r, np.asarray(state[:2]), placed, run_index, f"start[{i}]")
        return state
    clouds = regions(scenario)
    lo, hi = start.min_distance, start.max_distance
    for _ in range(START_TRIES):
        radius = math.sqrt(rng.uniform(lo**2, hi**2))
        a = rng.uniform(0.0, 2.0 * math.pi)
        p = centre + radius * np.array([math.cos(a), math.sin(a)])
        if start.outside_clouds and len(clouds) and bool(clouds.contains(p)):
            continue
        if not obstacles.is_empty and bool(obstacles.contains(p)):
            continue
        if overlapped(scenario, r, p, placed) is not None:
            continue
        return cfg.start_state(run_index, centre, p)
    others = " and the robots placed before it" if placed else ""
    raise ConfigError(
        f"{path}.start: no start position outside the clouds and obstacles{others} was"
        f" found in the annulus {lo:g}..{hi:g} m around the target; widen it, move the"
        " obstacles or set outside_clouds = false"
    )


def check_apart(
    scenario: Scenario,
    r: int,
    p: FloatArray,
    placed: Sequence[tuple[int, FloatArray]],
    run: int,
    key: str,
) -> None:
    """Robot ``r`` starting at ``p`` overlaps no robot ``placed`` before it (their
    distance is at least the sum of their ``radius``).

    Raises:
        ConfigError: naming robot ``r``'s start key and the robot it starts inside.
    """
    hit = overlapped(scenario, r, p, placed)
    if hit is not None:
        other, q = hit
        configs = scenario.robots
        need = configs[r].radius + configs[other].radius
        raise ConfigError(
            f"{scenario.robot_key(r)}.{key}: the start {p.tolist()} of run {run} lies"
            f" inside {scenario.robot_label(other)} ({scenario.robot_names[other]!r}, starting"
            f" at {q.tolist()}); the robots' radii need them {need:g} m apart, move one"
            " start"
        )


def overlapped(
    scenario: Scenario, r: int, p: FloatArray, placed: Sequence[tuple[int, FloatArray]]
) -> tuple[int, FloatArray] | None:
    """The first robot ``placed`` that robot ``r`` starting at ``p`` overlaps (closer
    than the sum of their ``radius``), or None."""
    configs = scenario.robots
    for other, q in placed:
        if float(np.hypot(*(p - q))) < configs[r].radius + configs[other].radius:
            return other, q
    return None
