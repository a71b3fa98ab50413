"""infoacq's planners against Stone Soup's sensor managers on the same problems.

The problem (both sides): a constant-velocity target (``q = 0.1``, ``τ = 1 s``) tracked by a
Kalman filter; a platform on a 1 m grid with nine moves (Stone Soup's
``NStepDirectionalGridMovable(n_steps=2)``: stay, ±1 m, ±2 m along either axis); a sensor of
the target's position with noise variance ``r0 + r_slope · distance`` (infoacq's
``RangeSensor``), ten times larger in fog; the reward ``−log det Σ_N`` (infoacq's cost
``log det Σ_N``), the noise evaluated at the predicted target mean on both sides.

* N = 1: infoacq greedy vs Stone Soup's ``BruteForceSensorManager``;
* N = 2, 3: infoacq exhaustive vs an exact search written on Stone Soup objects (deep-copied
  platforms, ``KalmanPredictor``, ``KalmanUpdater``);
* N = 5: infoacq RVI (ε = 0.1, δ = 1) with its certificate vs Stone Soup's
  ``MonteCarloTreeSearchSensorManager`` with 100 (and 1,000) iterations (its defaults
  otherwise; ``search_depth = N − 1``, since it plans ``search_depth + 1`` steps), judged
  against the exact optimum (infoacq exhaustive): first-move agreement and regret (the
  optimal cost after the chosen first move minus the optimal cost);
* a closed loop in fog: the platform follows each manager for a number of steps while the
  target manoeuvres; position RMSE and target losses (steps beyond the sensor's range).

Problem sets: "open" and "fog", seeded, and held-back sets drawn with another seed. Every
comparison runs interleaved in one process (each problem: infoacq, then Stone Soup). Time
ratios are infoacq's time over Stone Soup's per problem (median, min, max), each the time of
the manager's ``choose_actions`` (of the search, for the exact search on Stone Soup
objects): the managers, platforms and tracks are built before the clock starts.

    python benchmarks/bench_vs_stonesoup.py            # the default run (< 10 min, 2 cores)
    python benchmarks/bench_vs_stonesoup.py --quick    # a smoke run (seconds)
    python benchmarks/bench_vs_stonesoup.py --profile  # where an N = 5 decision's time goes
    python benchmarks/bench_vs_stonesoup.py --floor    # search and certificate stripped down
"""

from __future__ import annotations

import argparse
import copy
import cProfile
import datetime
import io
import math
import pstats
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

try:
    import stonesoup
    from stonesoup.base import Property
    from stonesoup.models.measurement.linear import LinearGaussian
    from stonesoup.models.transition.linear import (
        CombinedLinearGaussianTransitionModel,
        ConstantVelocity,
    )
    from stonesoup.movable.grid import NStepDirectionalGridMovable
    from stonesoup.platform.base import FixedPlatform
    from stonesoup.predictor.kalman import KalmanPredictor
    from stonesoup.sensormanager.base import BruteForceSensorManager
    from stonesoup.sensormanager.reward import RewardFunction
    from stonesoup.sensormanager.tree_search import MonteCarloTreeSearchSensorManager
    from stonesoup.types.detection import Detection
    from stonesoup.types.groundtruth import GroundTruthState
    from stonesoup.types.hypothesis import SingleHypothesis
    from stonesoup.types.state import State
    from stonesoup.types.track import Track
    from stonesoup.updater.kalman import KalmanUpdater
except ImportError:  # pragma: no cover
    sys.exit('this benchmark needs Stone Soup: pip install "infoacq[stonesoup]"')

from infoacq.estimation.kalman import ScaledNoise, riccati_successors
from infoacq.interop.stonesoup import (
    STATE_PERMUTATION,
    InfoacqSensor,
    InfoacqSensorManager,
    from_gaussian_state,
    from_transition_model,
    to_gaussian_state,
)
from infoacq.models import Disc, GridMoves, RangeSensor, Regions
from infoacq.planning import PlanningProblem, TrackedTarget
from infoacq.planning._scan import crossing_neighbours, scan_layer
from infoacq.planning.certification import _allowance, certificate
from infoacq.planning.layer import _cheapest_of_groups, first_occurrences
from infoacq.planning.reachable_sets import reachable_prefix
from infoacq.planning.registry import plan

START = datetime.datetime(2026, 1, 1)
STEP = datetime.timedelta(seconds=1)
Q = 0.1
TRANSITION = CombinedLinearGaussianTransitionModel([ConstantVelocity(Q), ConstantVelocity(Q)])
#: The closed loop's true process noise (the trackers and planners assume ``Q``).
Q_TRUTH = 0.01
TRUTH_NOISE = CombinedLinearGaussianTransitionModel(
    [ConstantVelocity(Q_TRUTH), ConstantVelocity(Q_TRUTH)]
)
RVI_OPTIONS = {"epsilon": 0.1, "delta": 1.0}
SEED, HELD_BACK_SEED = 13, 2021


# --------------------------------------------------------------------------- problems


@dataclass(frozen=True)
class Problem:
    """One planning problem: the platform at the origin, the target's belief, the sensor."""

    mean: np.ndarray  # infoacq order [p1, p2, v1, v2]
    covariance: np.ndarray
    sensor: RangeSensor
    name: str = ""


def sensor_model(fog: Regions | None = None) -> RangeSensor:
    """The position sensor of both sides (fog: ten times the variance inside)."""
    return RangeSensor(
        observation=np.eye(2, 4),
        r0=0.1,
        r_slope=0.05,
        cloud_factor=10.0,
        max_range=20.0,
        clouds=fog if fog is not None else Regions(),
    )


def problem_set(seed: int, count: int, fog: bool) -> list[Problem]:
    """``count`` seeded problems: the target 4–12 m away, velocity ~N(0, 0.5²) per axis,
    covariance diag in [0.5, 3]; in fog a disc of radius 4 m around a point between the
    platform and the target."""
    rng = np.random.default_rng([seed, int(fog)])
    out = []
    for i in range(count):
        r, a = rng.uniform(4.0, 12.0), rng.uniform(-math.pi, math.pi)
        position = r * np.array([math.cos(a), math.sin(a)])
        mean = np.concatenate([position, rng.normal(0.0, 0.5, 2)])
        cov = np.diag(rng.uniform(0.5, 3.0, 4))
        clouds = Regions((Disc(position * rng.uniform(0.2, 0.6), 4.0),)) if fog else None
        out.append(Problem(mean, cov, sensor_model(clouds), f"{'fog' if fog else 'open'}-{i}"))
    return out


def platform_at(position: Sequence[float]) -> Any:
    """A Stone Soup platform on the 1 m grid with the nine moves."""
    return FixedPlatform(
        movement_controller=NStepDirectionalGridMovable(
            states=[State([[float(position[0])], [float(position[1])]], timestamp=START)],
            position_mapping=(0, 1),
            n_steps=2,
            step_size=1,
            resolution=1.0,
        )
    )


def track_of(problem: Problem) -> Any:
    return Track([to_gaussian_state(problem.mean, problem.covariance, START)])


# --------------------------------------------------------------------------- Stone Soup side


def measurement_model_for(sensor: RangeSensor, position: np.ndarray, state: Any) -> Any:
    """The ``LinearGaussian`` of a measurement from ``position`` of a target at ``state``'s
    mean (the predicted mean, as infoacq's planner evaluates the noise)."""
    y = STATE_PERMUTATION @ np.asarray(state.state_vector, dtype=float).ravel()
    R = sensor.noise_covariance(position, y)
    return LinearGaussian(ndim_state=4, mapping=(0, 2), noise_covar=R)


def kalman_step(
    predictor: Any, updater: Any, sensor: RangeSensor, track: Any, position: Any, when: Any
) -> Any:
    """The update a noise-free measurement from ``position`` at ``when`` would give."""
    prediction = predictor.predict(track[-1], timestamp=when)
    mm = measurement_model_for(sensor, position, prediction)
    detection = Detection(mm.function(prediction, noise=False), when, measurement_model=mm)
    return updater.update(SingleHypothesis(prediction, detection))


class LogDetReward(RewardFunction):
    """``−log det Σ`` after the configuration's move and a measurement (a Stone Soup reward
    function in the style of ``UncertaintyRewardFunction``)."""

    predictor: Any = Property(doc="KalmanPredictor")
    updater: Any = Property(doc="KalmanUpdater")
    sensor: Any = Property(doc="the infoacq RangeSensor giving R(position, target)")
    return_tracks: bool = Property(default=False, doc="also return the predicted tracks")

    def __call__(self, config: Any, tracks: Any, metric_time: Any, *args: Any, **kwargs: Any):
        memo: dict[int, Any] = {}
        position = None
        for actionable, actions in config.items():
            moved = copy.deepcopy(actionable, memo)
            moved.add_actions(actions)
            moved.act(metric_time)
            position = np.asarray(moved.position, dtype=float).ravel()[:2]
        reward = 0.0
        predicted = set()
        for track in tracks:
            update = kalman_step(
                self.predictor, self.updater, self.sensor, track, position, metric_time
            )
            reward -= float(np.linalg.slogdet(np.asarray(update.covar, dtype=float))[1])
            new = copy.copy(track)
            new.append(update)
            predicted.add(new)
        return (reward, predicted) if self.return_tracks else reward


def stonesoup_parts(problem: Problem) -> tuple[Any, Any]:
    return KalmanPredictor(TRANSITION), KalmanUpdater(measurement_model=None)


def stonesoup_exact(problem: Problem, horizon: int) -> tuple[np.ndarray, float, float]:
    """The optimal first move (its target position), cost ``log det Σ_N`` and the seconds of
    the search, by enumerating every move sequence on Stone Soup objects."""
    predictor, updater = stonesoup_parts(problem)

    def best(platform: Any, track: Any, when: Any, depth: int) -> tuple[float, Any]:
        (generator,) = platform.actions(when)
        results = []
        for action in generator:
            moved = copy.deepcopy(platform)
            moved.add_actions((action,))
            moved.act(when)
            position = np.asarray(moved.position, dtype=float).ravel()[:2]
            update = kalman_step(predictor, updater, problem.sensor, track, position, when)
            if depth == 1:
                cost = float(np.linalg.slogdet(np.asarray(update.covar, dtype=float))[1])
            else:
                branch = copy.copy(track)
                branch.append(update)
                cost = best(moved, branch, when + STEP, depth - 1)[0]
            results.append((cost, action))
        return min(results, key=lambda r: r[0])

    platform, track = platform_at((0.0, 0.0)), track_of(problem)
    (cost, action), seconds = timed(lambda: best(platform, track, START + STEP, horizon))
    return np.asarray(action.target_value, dtype=float).ravel()[:2], cost, seconds


def stonesoup_brute_force(problem: Problem) -> tuple[np.ndarray, float]:
    """Stone Soup's brute-force choice and the seconds of its ``choose_actions``."""
    predictor, updater = stonesoup_parts(problem)
    platform = platform_at((0.0, 0.0))
    manager = BruteForceSensorManager(
        platforms={platform},
        reward_function=LogDetReward(predictor, updater, problem.sensor),
    )
    config, seconds = decide(manager, {track_of(problem)}, START + STEP)
    return chosen_position(config), seconds


def stonesoup_mcts(
    problem: Problem,
    horizon: int,
    iterations: int,
    tracks: Any = None,
    platform: Any = None,
    when: Any = None,
) -> tuple[np.ndarray, float]:
    """Stone Soup's MCTS choice and the seconds of its ``choose_actions``."""
    predictor, updater = stonesoup_parts(problem)
    platform = platform if platform is not None else platform_at((0.0, 0.0))
    manager = MonteCarloTreeSearchSensorManager(
        platforms={platform},
        reward_function=LogDetReward(predictor, updater, problem.sensor, return_tracks=True),
        niterations=iterations,
        time_step=STEP,
        search_depth=horizon - 1,
    )
    tracks = tracks if tracks is not None else {track_of(problem)}
    config, seconds = decide(manager, tracks, when if when is not None else START + STEP)
    return chosen_position(config), seconds


def decide(manager: Any, tracks: Any, when: Any) -> tuple[Any, float]:
    """A manager's configuration and the seconds of its ``choose_actions`` (the clock runs
    around the decision only: the manager, its platform and the track are built before)."""
    t0 = time.perf_counter()
    (config,) = manager.choose_actions(tracks, when)
    return config, time.perf_counter() - t0


def chosen_position(config: dict[Any, Any]) -> np.ndarray:
    ((_, actions),) = config.items()
    return np.asarray(actions[0].target_value, dtype=float).ravel()[:2]


# --------------------------------------------------------------------------- infoacq side


def infoacq_choice(
    problem: Problem,
    method: str,
    horizon: int,
    options: dict[str, Any] | None = None,
    certify: bool = False,
) -> tuple[np.ndarray, Any, float]:
    """infoacq's choice through :class:`InfoacqSensorManager`: first move, PlanReport and
    the seconds of ``choose_actions``."""
    manager = infoacq_manager(problem, method, horizon, options, certify)
    config, seconds = decide(manager, {track_of(problem)}, START + STEP)
    return chosen_position(config), manager.last_plan, seconds


def infoacq_manager(
    problem: Problem,
    method: str,
    horizon: int,
    options: dict[str, Any] | None = None,
    certify: bool = False,
) -> Any:
    """The :class:`InfoacqSensorManager` of a problem (the platform at the origin)."""
    return InfoacqSensorManager(
        platforms={platform_at((0.0, 0.0))},
        transition_model=TRANSITION,
        sensor_model=problem.sensor,
        method=method,
        horizon=horizon,
        filter="kalman",
        options=options or {},
        certify=certify,
    )


def first_move_costs(problem: Problem, horizon: int) -> tuple[np.ndarray, np.ndarray]:
    """The nine moves and, for each, the optimal cost of the plans that start with it
    (infoacq exhaustive over the remaining ``horizon − 1`` steps)."""
    target = from_transition_model(TRANSITION, STEP)
    moves = GridMoves(
        np.array([[0, 0], [-2, 0], [-1, 0], [1, 0], [2, 0], [0, -2], [0, -1], [0, 1], [0, 2]])
    )
    costs = []
    for move in moves.moves:
        first = PlanningProblem(
            robot=GridMoves(move[None]),
            x0=np.zeros(2),
            sensor=problem.sensor,
            targets=[TrackedTarget(target, problem.mean, problem.covariance)],
            horizon=1,
            filter="kalman",
        )
        after = plan(first, "exhaustive", certify=False)
        if horizon == 1:
            costs.append(after.cost)
            continue
        rest = PlanningProblem(
            robot=moves,
            x0=move,
            sensor=problem.sensor,
            targets=[TrackedTarget(target, target.A @ problem.mean, after.covariances[1, 0])],
            horizon=horizon - 1,
            filter="kalman",
        )
        costs.append(plan(rest, "exhaustive", certify=False).cost)
    return moves.moves, np.array(costs)


# --------------------------------------------------------------------------- measuring


def timed(fn: Callable[[], Any]) -> tuple[Any, float]:
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def ratio_summary(ratios: Sequence[float]) -> tuple[float, float, float]:
    """``(median, min, max)`` of per-problem time ratios."""
    r = np.asarray(ratios, dtype=float)
    return float(np.median(r)), float(r.min()), float(r.max())


def regret(moves: np.ndarray, costs: np.ndarray, chosen: np.ndarray) -> float:
    """The optimal cost after ``chosen`` first minus the optimal cost."""
    (index,) = np.flatnonzero(np.all(np.isclose(moves, chosen), axis=1))
    return float(costs[index] - costs.min())


@dataclass
class Row:
    """One comparison over one problem set."""

    label: str
    ratios: list[float] = field(default_factory=list)
    agree: list[bool] = field(default_factory=list)  # infoacq vs the exact optimum
    agree_other: list[bool] = field(default_factory=list)  # Stone Soup vs the exact optimum
    regret: list[float] = field(default_factory=list)
    regret_other: list[float] = field(default_factory=list)
    gaps: list[float] = field(default_factory=list)

    def line(self) -> str:
        med, lo, hi = ratio_summary(self.ratios)
        n = len(self.ratios)
        text = f"{self.label:<44} time {med:.3f}× (min {lo:.3f}, max {hi:.3f})"
        text += f"  optimal first move {sum(self.agree)}/{n}"
        if self.agree_other:
            text += f" vs {sum(self.agree_other)}/{n}"
        if self.regret:
            text += f"  regret {np.mean(self.regret):.3f}"
            if self.regret_other:
                text += f" vs {np.mean(self.regret_other):.3f}"
        if self.gaps:
            text += f"  certified gap ≤ {max(self.gaps):.2e}"
        return text


def compare_n1(problems: list[Problem], label: str) -> Row:
    row = Row(f"N=1 greedy vs BruteForce [{label}]")
    for p in problems:
        ours, _, t_ours = infoacq_choice(p, "greedy", 1)
        theirs, t_theirs = stonesoup_brute_force(p)
        moves, costs = first_move_costs(p, 1)
        row.ratios.append(t_ours / t_theirs)
        row.agree.append(regret(moves, costs, ours) <= 1e-9)
        row.agree_other.append(regret(moves, costs, theirs) <= 1e-9)
    return row


def compare_exact(problems: list[Problem], horizon: int, label: str) -> Row:
    row = Row(f"N={horizon} exhaustive vs exact on Stone Soup [{label}]")
    for p in problems:
        ours, report, t_ours = infoacq_choice(p, "exhaustive", horizon)
        theirs, cost, t_theirs = stonesoup_exact(p, horizon)
        row.ratios.append(t_ours / t_theirs)
        row.agree.append(bool(np.allclose(ours, theirs)) or abs(report.plan.cost - cost) < 1e-9)
    return row


def compare_n5(problems: list[Problem], iterations: int, label: str, horizon: int = 5) -> Row:
    row = Row(f"N={horizon} RVI(0.1, 1)+certificate vs MCTS-{iterations} [{label}]")
    for i, p in enumerate(problems):
        np.random.seed(i)  # MCTS draws with NumPy's global generator
        ours, report, t_ours = infoacq_choice(p, "rvi", horizon, RVI_OPTIONS, certify=True)
        theirs, t_theirs = stonesoup_mcts(p, horizon, iterations)
        moves, costs = first_move_costs(p, horizon)
        row.ratios.append(t_ours / t_theirs)
        row.regret.append(regret(moves, costs, ours))
        row.regret_other.append(regret(moves, costs, theirs))
        row.agree.append(row.regret[-1] <= 1e-9)
        row.agree_other.append(row.regret_other[-1] <= 1e-9)
        row.gaps.append(report.gap)
    return row


# --------------------------------------------------------------------------- profile


def decision_split(problems: list[Problem], horizon: int = 5) -> dict[str, list[float]]:
    """Seconds per N = 5 decision (RVI (0.1, 1) + certificate through the manager), and
    of its parts on the same problem: building the planning problem from the Stone Soup
    objects (``InfoacqSensorManager.problem``), the plan without and with the certificate
    (each on a freshly built problem, as a decision plans)."""
    split: dict[str, list[float]] = {
        "decision": [],
        "problem": [],
        "plan": [],
        "plan+certificate": [],
    }
    when = START + STEP
    for p in problems:
        manager, track = infoacq_manager(p, "rvi", horizon, RVI_OPTIONS, True), track_of(p)

        def build(manager: Any = manager, track: Any = track) -> PlanningProblem:
            return manager.problem({track}, when)[0]

        def planned(certify: bool, execution: Any = manager.execution) -> float:
            problem = build()
            return timed(
                lambda: plan(problem, "rvi", certify=certify, execution=execution, **RVI_OPTIONS)
            )[1]

        split["decision"].append(infoacq_choice(p, "rvi", horizon, RVI_OPTIONS, certify=True)[2])
        split["problem"].append(timed(build)[1])
        split["plan"].append(planned(False))
        split["plan+certificate"].append(planned(True))
    return split


def interleaved_split(problems: list[Problem], horizon: int = 5) -> dict[str, list[float]]:
    """Seconds per N = 5 decision as the comparison times it (right after a Stone Soup
    MCTS-100 decision, so with the caches of the processor holding Stone Soup's work), the
    same decision repeated at once (warm caches; its planning problem is then re-posed from
    the first one's, as in a tracking loop), and, after another MCTS-100 decision, the
    least decision the manager makes (greedy, N = 1, no certificate): the cost of everything
    but the search."""
    plans = {
        "after MCTS-100": ("rvi", horizon, RVI_OPTIONS, True),
        "repeated": ("rvi", horizon, RVI_OPTIONS, True),
        "greedy N=1 after": ("greedy", 1, {}, False),
    }
    split: dict[str, list[float]] = {key: [] for key in plans}
    for i, p in enumerate(problems):
        for key, (method, n, options, certify) in plans.items():
            if key != "repeated":
                np.random.seed(i)
                stonesoup_mcts(p, horizon, 100)
            split[key].append(infoacq_choice(p, method, n, options, certify)[2])
    return split


def profile_decisions(problems: list[Problem], horizon: int = 5, top: int = 25) -> str:
    """:func:`decision_split`'s and :func:`interleaved_split`'s medians and a cProfile of
    the decisions (infoacq's functions by cumulative time)."""
    split = decision_split(problems, horizon) | interleaved_split(problems, horizon)
    lines = [f"N={horizon} decision, median over {len(problems)} problems:"]
    lines += [f"  {key:<18} {1e3 * np.median(v):.3f} ms" for key, v in split.items()]
    profiler = cProfile.Profile()
    profiler.enable()
    for p in problems:
        infoacq_choice(p, "rvi", horizon, RVI_OPTIONS, certify=True)
    profiler.disable()
    text = io.StringIO()
    pstats.Stats(profiler, stream=text).sort_stats("cumulative").print_stats("infoacq", top)
    return "\n".join(lines) + "\n" + text.getvalue()


# --------------------------------------------------------------------------- floor


def stripped_down_rvi(
    problem: PlanningProblem, epsilon: float = 0.1, delta: float = 1.0
) -> tuple[float, int] | None:
    """``(cost, first control)`` of RVI on a benchmark problem with nothing but the
    engine's compiled steps called in a row (a measurement of how fast the search could be,
    not a planner): the robot's moves, the sensor's variance, the compiled Riccati kernel,
    the merge hash, the crossing sweep and the dominance scan, for one target, one block,
    the Kalman filter, ``GridMoves`` and a ``RangeSensor`` only. None when a layer needs
    the exact convex-combination test, which it leaves out."""
    # What it assumes (the benchmark's problems), checked rather than trusted:
    assert isinstance(problem.robot, GridMoves) and isinstance(problem.sensor, RangeSensor)
    assert problem.target_count == 1 and problem.blocks == 1 and problem.obstacles.is_empty
    assert problem.filter == "kalman"
    assert problem.targets[0].model.n_y == 4 and np.array_equal(  # a target model constant in time
        problem.targets[0].model.matrices(0)[0],
        problem.targets[0].model.matrices(problem.horizon)[0],
    )
    moves = problem.robot.controls
    m = moves.shape[0]
    A, _, Q = problem.targets[0].model.matrices(0)
    C = np.asarray(problem.sensor.observation, dtype=np.float64)
    shape = np.asarray(problem.sensor.noise_shape, dtype=np.float64)
    states, Sigma = problem.x0[None], problem.targets[0].Sigma0[None, None]
    steps: list[tuple[np.ndarray, np.ndarray]] = []  # per layer: parents, controls
    for k in range(1, problem.horizon + 1):
        L = states.shape[0]
        succ = (states[:, None, :] + moves).reshape(L * m, -1)
        noise = ScaledNoise(
            problem.sensor.variance(succ, problem.target_means[0][k])[:, None], shape
        )
        out, logdet = riccati_successors(Sigma, m, A, C, Q, noise, compiled=True)
        assert logdet is not None
        cost = logdet[:, 0] + 0.0  # as the engine's node cost (-0.0 becomes 0.0)
        parent, control = np.arange(L).repeat(m), np.tile(np.arange(m), L)
        if k == problem.horizon:
            leaf = int(np.argmin(cost))
            node, first = int(parent[leaf]), int(control[leaf])
            for parents, controls in reversed(steps):
                node, first = int(parents[node]), int(controls[node])
            return float(cost[leaf]), first
        flat = out.reshape(L * m, -1)
        groups, inverse = first_occurrences(succ, succ.shape[1] + 16, flat, zero_sign=True)
        if groups.shape[0] < L * m:
            keep = np.sort(_cheapest_of_groups(inverse, cost, groups.shape[0]))
            succ, out, cost = succ[keep], out[keep], cost[keep]
            parent, control = parent[keep], control[keep]
        order = np.argsort(cost, kind="stable")
        rank = np.empty(order.shape[0], dtype=np.intp)
        rank[order] = np.arange(order.shape[0])
        bounds, earlier = crossing_neighbours(succ, rank, delta)
        kept = np.zeros(order.shape[0], dtype=np.uint8)
        kept[0] = 1
        partner = np.full(order.shape[0], -1, dtype=np.intp)
        if scan_layer(out, bounds, earlier, kept, partner, 1, epsilon, 1e-9, order=order) < len(
            order
        ):
            return None
        chosen = order[kept == 1]
        states, Sigma = succ[chosen], out[chosen]
        steps.append((parent[chosen], control[chosen]))
    raise AssertionError("unreachable")  # pragma: no cover


def stripped_down_certificate(problem: PlanningProblem) -> float:
    """The root certificate's lower bound (:func:`~infoacq.planning.certification.certificate`
    at depth 0) for a benchmark problem with nothing but its steps: the least variance over
    each step's reachable robot states (the cached exact sets), ``Σ0`` propagated through the
    compiled Riccati kernel with ``C`` and that variance times ``R₀``, its ``log det`` less
    the round-off allowance (a measurement, not a certificate: no provenance, no budget)."""
    assert isinstance(problem.robot, GridMoves) and isinstance(problem.sensor, RangeSensor)
    assert problem.target_count == 1 and problem.blocks == 1 and problem.obstacles.is_empty
    A, _, Q = problem.targets[0].model.matrices(0)
    C = np.asarray(problem.sensor.observation, dtype=np.float64)
    shape = np.asarray(problem.sensor.noise_shape, dtype=np.float64)
    Sigma = problem.targets[0].Sigma0[None, None]
    logdet: Any = None
    layers = reachable_prefix(problem.robot, problem.x0, problem.horizon)
    for k, states in enumerate(layers, start=1):
        least = float(np.min(problem.sensor.variance(states, problem.target_means[0][k])))
        Sigma, logdet = riccati_successors(
            Sigma, 1, A, C, Q, (least * shape)[None, None], compiled=True
        )
    return float(_allowance(float(logdet[0, 0]) + 0.0))


def floor_split(problems: list[Problem], horizon: int = 5) -> dict[str, Any]:
    """The stripped-down search (:func:`stripped_down_rvi`) against the engine's RVI on the
    same planning problems: how often it gives the engine's cost bit for bit, the medians
    of both searches run alone (no certificate, warm, in turn), and a whole decision around
    it (the manager's problem, the search, the certificate, the chosen action), with the
    certificate or :func:`stripped_down_certificate` (and how often that gives the
    certificate's bound bit for bit), against the manager's ``choose_actions``, and the
    manager's posing of the problem alone, each right after an MCTS-100 decision, as the
    comparison times them."""
    same, exact, certified, alone, engine = 0, 0, 0, [], []
    stripped, both, posing, manager, mcts = [], [], [], [], []
    when = START + STEP
    for i, p in enumerate(problems):
        man, tracks = infoacq_manager(p, "rvi", horizon, RVI_OPTIONS, True), {track_of(p)}
        problem, execution = man.problem(tracks, when)[0], man.execution
        got = stripped_down_rvi(problem)
        if got is None:
            exact += 1
            continue
        reference = plan(problem, "rvi", certify=False, execution=execution, **RVI_OPTIONS)
        same += got[0] == reference.cost and got[1] == int(reference.controls[0])

        def search(problem: PlanningProblem = problem) -> None:
            stripped_down_rvi(problem)

        def engine_search(problem: PlanningProblem = problem, execution: Any = execution) -> None:
            plan(problem, "rvi", certify=False, execution=execution, **RVI_OPTIONS)

        alone.append(min(timed(search)[1] for _ in range(5)))
        engine.append(min(timed(engine_search)[1] for _ in range(5)))

        bound = certificate(problem, execution=execution).lower_bound
        certified += stripped_down_certificate(problem) == bound

        def decision(man: Any = man, tracks: Any = tracks, lean: bool = False) -> None:
            posed, mover = man.problem(tracks, when)
            found = stripped_down_rvi(posed)
            assert found is not None  # the same problem as above: it finishes again
            if lean:
                stripped_down_certificate(posed)
            else:
                certificate(posed, execution=man.execution)
            mover.acting(posed.robot, found[1])

        np.random.seed(i)
        mcts.append(stonesoup_mcts(p, horizon, 100)[1])
        stripped.append(timed(decision)[1])
        np.random.seed(i)
        stonesoup_mcts(p, horizon, 100)
        both.append(timed(lambda: decision(lean=True))[1])
        np.random.seed(i)
        stonesoup_mcts(p, horizon, 100)
        posing.append(timed(lambda man=man, tracks=tracks: man.problem(tracks, when))[1])
        np.random.seed(i)
        stonesoup_mcts(p, horizon, 100)
        manager.append(infoacq_choice(p, "rvi", horizon, RVI_OPTIONS, certify=True)[2])
    return {
        "problems": len(problems),
        "same": same,
        "exact": exact,
        "alone": alone,
        "engine": engine,
        "certified": certified,
        "stripped": stripped,
        "both": both,
        "posing": posing,
        "manager": manager,
        "mcts": mcts,
    }


def floor_lines(problems: list[Problem], horizon: int = 5) -> str:
    """:func:`floor_split` as text."""
    f = floor_split(problems, horizon)
    head = f"N={horizon} stripped-down search vs the engine, {f['problems']} problems:"
    if not f["alone"]:
        return f"{head} every one needs the exact test, left out; nothing to time"
    ms = lambda v: f"{1e3 * np.median(v):.3f} ms"  # noqa: E731
    ratio = lambda v: f"{np.median(np.asarray(v) / np.asarray(f['mcts'])):.3f}×"  # noqa: E731
    return "\n".join(
        [
            head,
            f"  same cost and first move bit for bit   {f['same']}"
            f" (needs the exact test, left out: {f['exact']})",
            f"  search alone, warm                    {ms(f['alone'])} vs {ms(f['engine'])}",
            f"  whole decision after MCTS-100         {ms(f['stripped'])} ({ratio(f['stripped'])})"
            f" vs the manager's {ms(f['manager'])} ({ratio(f['manager'])});"
            f" MCTS-100 {ms(f['mcts'])}",
            f"  with the certificate stripped down too {ms(f['both'])} ({ratio(f['both'])});"
            f" its bound bit for bit on {f['certified']}",
            f"  of which posing the problem           {ms(f['posing'])} ({ratio(f['posing'])}),"
            " timed alone after MCTS-100",
        ]
    )


# --------------------------------------------------------------------------- closed loop


@dataclass(frozen=True)
class LoopResult:
    rmse: float
    lost_steps: int
    seconds_per_step: float


def closed_loop(policy: str, run: int, steps: int, iterations: int) -> LoopResult:
    """One run in fog: the platform moves as ``policy`` ("infoacq": RVI N=5; "mcts"), a
    Stone Soup Kalman tracker follows the target, which manoeuvres: its acceleration is
    ``−0.1 v`` plus a draw uniform in ±0.3 m/s² per axis (unknown to both; the drag keeps its
    speed mostly below the platform's 2 m/s, so that a loss is the policy's, not a target that
    outruns every policy), with process noise of intensity ``Q_TRUTH``."""
    rng = np.random.default_rng([SEED, run])
    fog = Regions((Disc(np.array([4.0, 2.0]), 4.0),))
    sensor = sensor_model(fog)
    platform = platform_at((0.0, 0.0))
    probe = InfoacqSensor(model=sensor, seed=run)
    platform.add_sensor(probe)
    predictor, updater = KalmanPredictor(TRANSITION), KalmanUpdater(measurement_model=None)
    x = np.array([6.0, 0.5, 3.0, 0.0])  # [x, vx, y, vy]
    truth = GroundTruthState(x[:, None], timestamp=START)
    track = Track([to_gaussian_state(STATE_PERMUTATION @ x, np.eye(4), START)])
    G = STATE_PERMUTATION.T @ from_transition_model(TRANSITION, STEP).G
    manager = InfoacqSensorManager(
        platforms={platform},
        transition_model=TRANSITION,
        sensor_model=sensor,
        method="rvi",
        horizon=5,
        filter="kalman",
        options=RVI_OPTIONS,
        certify=True,
    )
    errors, lost, seconds = [], 0, 0.0
    for k in range(1, steps + 1):
        when = START + k * STEP
        accel = -0.1 * np.ravel(truth.state_vector)[[1, 3]] + rng.uniform(-0.3, 0.3, 2)
        noise = rng.multivariate_normal(np.zeros(4), TRUTH_NOISE.covar(time_interval=STEP))
        sv = TRANSITION.function(truth, time_interval=STEP) + G @ accel[:, None] + noise[:, None]
        truth = GroundTruthState(sv, timestamp=when)
        if policy == "infoacq":
            config, took = decide(manager, {track}, when)
        else:
            np.random.seed(1000 * run + k)
            config, took = stonesoup_mcts_config(sensor, platform, track, when, iterations)
        seconds += took
        for actionable, actions in config.items():
            actionable.add_actions(actions)
            actionable.act(when)
        (detection,) = probe.measure({truth})
        position = np.asarray(platform.position, dtype=float).ravel()[:2]
        if np.hypot(*(np.ravel(sv)[[0, 2]] - position)) > sensor.max_range:
            lost += 1
        prediction = predictor.predict(track[-1], timestamp=when)
        track.append(updater.update(SingleHypothesis(prediction, detection)))
        est = from_gaussian_state(track[-1])[0]
        errors.append(float(np.sum((est[:2] - np.ravel(sv)[[0, 2]]) ** 2)))
    return LoopResult(math.sqrt(float(np.mean(errors))), lost, seconds / steps)


def stonesoup_mcts_config(
    sensor: RangeSensor, platform: Any, track: Any, when: Any, n: int
) -> tuple[Any, float]:
    """Stone Soup's MCTS-``n`` configuration in the closed loop, and the seconds of its
    ``choose_actions``."""
    predictor, updater = KalmanPredictor(TRANSITION), KalmanUpdater(measurement_model=None)
    manager = MonteCarloTreeSearchSensorManager(
        platforms={platform},
        reward_function=LogDetReward(predictor, updater, sensor, return_tracks=True),
        niterations=n,
        time_step=STEP,
        search_depth=4,
        take_sensors_from_platforms=False,
    )
    return decide(manager, {track}, when)


# --------------------------------------------------------------------------- main


def parse(argv: Sequence[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problems", type=int, default=20, help="problems per set (default 20)")
    ap.add_argument(
        "--large", type=int, default=5, help="problems per set for MCTS-1000 (default 5; 0: skip)"
    )
    ap.add_argument("--runs", type=int, default=4, help="closed-loop runs per policy (default 4)")
    ap.add_argument("--steps", type=int, default=50, help="closed-loop steps (default 50)")
    ap.add_argument(
        "--quick",
        action="store_true",
        help="smoke run: 2 problems per set, N=5 with MCTS-100 only, 1 closed-loop run of 4 steps",
    )
    ap.add_argument(
        "--profile",
        action="store_true",
        help="only profile the N=5 decisions on the seeded sets: the time of building the"
        " problem, the plan and the certificate, and a cProfile table",
    )
    ap.add_argument(
        "--floor",
        action="store_true",
        help="only time the N=5 search and its certificate stripped down to the engine's"
        " compiled steps (a measurement, not a planner) against the engine's, alone and in"
        " whole decisions",
    )
    args = ap.parse_args(argv)
    if args.quick:
        args.problems, args.large, args.runs, args.steps = 2, 0, 1, 4
    return args


def main(argv: Sequence[str] | None = None) -> int:
    args = parse(argv)
    print(f"Stone Soup {stonesoup.__version__}; numpy {np.__version__}")
    sets = {}
    for seed, tag in ((SEED, ""), (HELD_BACK_SEED, " held back")):
        for fog in (False, True):
            sets[f"{'fog' if fog else 'open'}{tag}"] = problem_set(seed, args.problems, fog)
    # Warm up the compiled kernels and Stone Soup's caches before timing.
    warm = problem_set(0, 1, True)[0]
    infoacq_choice(warm, "rvi", 2, RVI_OPTIONS, certify=True)
    stonesoup_exact(warm, 1)
    if args.profile:
        print(profile_decisions(sets["open"] + sets["fog"]))
        return 0
    if args.floor:
        for label in sets:
            print(f"[{label}] " + floor_lines(sets[label]), flush=True)
        return 0
    rows: list[Row] = []
    for label, problems in sets.items():
        rows.append(compare_n1(problems, label))
        print(rows[-1].line(), flush=True)
        for horizon in (2, 3):
            rows.append(compare_exact(problems, horizon, label))
            print(rows[-1].line(), flush=True)
        rows.append(compare_n5(problems, 100, label))
        print(rows[-1].line(), flush=True)
        if args.large:
            rows.append(compare_n5(problems[: args.large], 1000, label))
            print(rows[-1].line(), flush=True)
    print(f"\nclosed loop in fog ({args.runs} runs × {args.steps} steps; N = 5):")
    for policy in ("infoacq", "mcts"):
        results = [closed_loop(policy, run, args.steps, 100) for run in range(args.runs)]
        lost = sum(r.lost_steps > 0 for r in results)
        rmse = math.sqrt(float(np.mean([r.rmse**2 for r in results])))
        per_step = float(np.mean([r.seconds_per_step for r in results]))
        name = "infoacq RVI(0.1, 1)" if policy == "infoacq" else "Stone Soup MCTS-100"
        print(
            f"{name:<22} position RMSE {rmse:.2f} m  target lost in {lost}/{args.runs} runs"
            f"  {per_step * 1e3:.1f} ms per decision"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
