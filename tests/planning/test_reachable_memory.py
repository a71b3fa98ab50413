"""The remembered reachable sets do not make a certificate depend on the process's history.

:func:`~infoacq.planning.reachable_sets.reachable_prefix` remembers the sets of recent
starts. A budgeted call must give exactly the layers a fresh search under the same budget
gives (its docstring's rule), whatever was expanded before, under whatever budget. The
references here are computed without the module: numpy's exact row de-duplication and the
budget rule written out. The budgets are chosen where the rule is decided by the predicted
size ``m |X_k|`` rather than by the actual ``|X_{k+1}|`` (where a cut by the actual sizes of
remembered layers would keep one layer too many).
"""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np

from infoacq.models import RangeSensor, SpeedHeadingRobot, constant_velocity_target
from infoacq.planning import PlanningProblem, TrackedTarget
from infoacq.planning.certification import certificate
from infoacq.planning.reachable_sets import forget_reachable_sets, reachable_prefix
from infoacq.sim.episode import run_episode
from infoacq.sim.scenario import load_scenario, with_overrides
from tests.helpers import REPO_ROOT

SEED = 20261225


def _exact_layers(robot: Any, x0: np.ndarray, steps: int) -> list[np.ndarray]:
    """Breadth-first search with numpy's exact row de-duplication (lexicographic order)."""
    reps = np.unique(robot.control_representatives)
    x, out = np.asarray(x0, dtype=np.float64)[None], []
    for _ in range(steps):
        x = np.unique(robot.step(x)[:, reps].reshape(-1, x.shape[-1]) + 0.0, axis=0)
        out.append(x)
    return out


def _rule_prefix(sizes: list[int], m: int, budget: int, max_states: int) -> int:
    """The documented rule: ``X_{k+1}`` is expanded iff ``|X_1| + … + |X_k| + m |X_k| <=
    budget`` and ``m |X_k| <= max_states`` (``|X_0| = 1``)."""
    work, last = 0, 1
    for k, size in enumerate(sizes):
        if work + m * last > budget or m * last > max_states:
            return k
        work, last = work + size, size
    return len(sizes)


def _predicted_budgets(sizes: list[int], m: int) -> list[int]:
    """Budgets at which the actual sizes would allow one more layer than the rule does:
    ``|X_1| + … + |X_{k+1}| <= budget < |X_1| + … + |X_k| + m |X_k|``."""
    out, work, last = [], 0, 1
    for size in sizes:
        if work + size < work + m * last:
            out.append(work + size + (m * last - size) // 2)
        work, last = work + size, size
    return out


def _robot() -> SpeedHeadingRobot:
    return SpeedHeadingRobot(speeds=(0.0, 1.0, 2.0), headings=(0.0, 1.0, 2.5, -1.7), tau=0.7)


def test_remembered_layers_equal_a_fresh_search_under_every_budget() -> None:
    """Calls from a start and its successors under large and then small budgets, in random
    orders: every call returns the rule's prefix of the exact sets, bit for bit."""
    rng = np.random.default_rng(SEED)
    robot = _robot()
    m = len(set(robot.control_representatives.tolist()))
    x0 = np.array([-1.0, 0.5, 0.0, 0.0])
    starts = [x0, *robot.step(x0)[:3]]
    exact = {i: _exact_layers(robot, x, 4) for i, x in enumerate(starts)}
    calls = []
    for i in exact:
        sizes = [len(X) for X in exact[i]]
        budgets = _predicted_budgets(sizes, m)
        assert budgets, "the sets must leave room between the actual and the predicted size"
        calls += [(i, b) for b in (*budgets, 10**9, 0, 1)]
    narrow = 0
    for trial in range(6):
        forget_reachable_sets()
        order = rng.permutation(len(calls)) if trial else np.arange(len(calls))[::-1]
        for j in order:
            i, budget = calls[j]
            got = reachable_prefix(robot, starts[i], 4, max_work=budget)
            sizes = [len(X) for X in exact[i]]
            keep = _rule_prefix(sizes, m, budget, 2_000_000)
            assert len(got) == keep, (i, budget, [len(X) for X in got], sizes)
            for a, b in zip(got, exact[i], strict=False):
                assert a.dtype == b.dtype and np.array_equal(a, b)
            narrow += sum(sizes[: keep + 1]) <= budget < 10**9
    assert narrow > 0  # some calls were of a budget the actual sizes would have exceeded


def test_remembered_layers_obey_max_states_under_a_budget() -> None:
    """A start expanded without a state limit, then asked under a budget with a limit that
    its predicted next layer exceeds: the layers stop where a fresh search stops."""
    robot = _robot()
    m = len(set(robot.control_representatives.tolist()))
    x0 = np.array([2.0, -1.0, 0.0, 0.0])
    exact = _exact_layers(robot, x0, 4)
    sizes = [len(X) for X in exact]
    limit = m * sizes[1] - 1  # X_3 (predicted m |X_2|) may not be expanded
    assert sizes[2] <= limit  # yet it fits: only the rule stops it
    forget_reachable_sets()
    assert len(reachable_prefix(robot, x0, 4)) == 4
    got = reachable_prefix(robot, x0, 4, max_work=10**9, max_states=limit)
    assert len(got) == _rule_prefix(sizes, m, 10**9, limit) == 2
    assert all(np.array_equal(a, b) for a, b in zip(got, exact, strict=False))


def _problem(robot: SpeedHeadingRobot, x0: np.ndarray, horizon: int) -> PlanningProblem:
    return PlanningProblem(
        robot=robot,
        x0=x0,
        sensor=RangeSensor(r0=0.1, r_slope=0.05, max_range=12.0, out_of_range_variance=1e4),
        targets=[
            TrackedTarget(
                constant_velocity_target(0.7, 0.1), np.array([0.0, 0.0, 0.5, 0.0]), np.eye(4)
            )
        ],
        horizon=horizon,
    )


def test_certificates_in_two_orders_are_bitwise_equal() -> None:
    """A sequence of certificates (starts that are successors of each other, budgets that
    bind at different layers) in one order and in the reverse order, from a fresh process
    state each time: every bound is the same, bit for bit."""
    robot = _robot()
    m = len(set(robot.control_representatives.tolist()))
    x0 = np.array([-3.0, 1.0, 0.0, 0.0])
    starts = [x0, robot.step(x0)[1], robot.step(robot.step(x0)[1])[2]]
    sequence = []
    for x in starts:
        sizes = [len(X) for X in _exact_layers(robot, x, 4)]
        for budget in (10**9, *_predicted_budgets(sizes, m)):
            sequence.append((x, budget))
    bounds: dict[str, list[float]] = {}
    for name, order in (("forward", sequence), ("reverse", sequence[::-1])):
        forget_reachable_sets()
        got = [certificate(_problem(robot, x, 4), work_budget=b).lower_bound for x, b in order]
        bounds[name] = got if name == "forward" else got[::-1]
    assert all(np.isfinite(bounds["forward"]))
    assert np.array_equal(
        np.array(bounds["forward"]).view(np.uint64), np.array(bounds["reverse"]).view(np.uint64)
    )
    assert len(set(bounds["forward"])) > 1  # the budgets made a difference to the bounds


def test_the_office_plans_certify_the_same_in_any_order() -> None:
    """The office scenario's first plan of every policy and of two runs (different budgets
    from the same start), planned in two orders from a fresh process state: the bounds are
    bitwise equal (a cache cut by the remembered layers' sizes gave -27.08 for run 1's
    greedy plan after the other policies and -27.18 on its own)."""
    scenario = with_overrides(load_scenario(REPO_ROOT / "scenarios" / "office-se2.toml"), steps=1)
    tasks = list(itertools.product((0, 1), scenario.policy_names))
    bounds: dict[tuple[int, str], list[np.ndarray]] = {t: [] for t in tasks}
    for order in (tasks, tasks[::-1]):
        forget_reachable_sets()
        for run, policy in order:
            bounds[run, policy].append(run_episode(scenario, policy, run).lower_bound)
    for task, (a, b) in bounds.items():
        assert a.tobytes() == b.tobytes(), (task, a, b)
