"""The planning problem, the node-expansion engine, the Plan type, errors and the receding-
horizon controller. Checks replay plans independently through the robot and the maps.

Run time: about 2 s on 2 cores (plus numba compilation on a cold cache).
"""

from __future__ import annotations

import dataclasses
import json
import math
from typing import Any, Literal

import numpy as np
import pytest

from infoacq.errors import ModelError, PlanningError
from infoacq.estimation import CovarianceMap, KalmanMap, UnknownInputMap
from infoacq.models import (
    Disc,
    LinearTarget,
    RangeSensor,
    Regions,
    SpeedHeadingRobot,
    TimeVaryingTarget,
    constant_velocity_matrices,
    constant_velocity_target,
)
from infoacq.planning import (
    PLANNERS,
    Plan,
    PlanningProblem,
    RecedingHorizonController,
    anytime,
    exhaustive,
    expand,
    greedy,
    plan,
    plan_to_dict,
    root_layer,
    rvi,
    tree_size,
)
from infoacq.planning.layer import merge_identical
from infoacq.planning.reduced_value_iteration import crossing_pairs
from infoacq.planning.tree import best_successor
from tests.helpers import one_target_problem

CLOUDS = Regions((Disc(np.array([3.0, 2.0]), 2.0), Disc(np.array([-2.0, -4.0]), 1.5)))


def paper_problem(N: int = 3, **kw: Any) -> PlanningProblem:
    args: dict[str, Any] = dict(
        robot=SpeedHeadingRobot(slow_regions=CLOUDS),
        x0=np.array([-3.0, 1.0, 0.0, 0.0]),
        target=constant_velocity_target(1.0, 0.1),
        sensor=RangeSensor(clouds=CLOUDS),
        Sigma0=np.eye(4),
        y0=np.array([0.0, 0.0, 1.0, 0.0]),
        horizon=N,
    )
    args.update(kw)
    return one_target_problem(**args)


def replay(problem: PlanningProblem, controls: np.ndarray) -> dict[str, Any]:
    """States, covariances and cost along ``controls``, one step at a time."""
    cmap = (
        UnknownInputMap(problem.targets[0].model)
        if problem.filter == "uif"
        else KalmanMap(problem.targets[0].model)
    )
    x, S, y = problem.x0.copy(), problem.targets[0].Sigma0.copy(), problem.targets[0].y0.copy()
    xs, Ss, Ds = [x], [S], []
    for k, u in enumerate(controls):
        A, _, _ = problem.targets[0].model.matrices(problem.k0 + k)
        x = problem.robot.step(x)[u]
        y = A @ y
        R = problem.sensor.noise_covariance(x, y)
        S, D = cmap(S, problem.sensor.observation_matrix(x, y), R, problem.k0 + k)
        xs.append(x)
        Ss.append(S)
        Ds.append(D)
    cost = np.linalg.slogdet(Ss[-1])[1]
    if problem.cost == "state+input":
        cost += np.linalg.slogdet(Ds[-1])[1]
    return {"states": np.array(xs), "Sigma": np.array(Ss), "Sigma_d": np.array(Ds), "cost": cost}


# --------------------------------------------------------------------------- problem


def test_problem_validates_and_freezes() -> None:
    p = paper_problem()
    assert p.horizon == 3 and p.cost == "state" and p.filter == "uif" and p.k0 == 0
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.horizon = 4  # type: ignore[misc]
    assert not p.x0.flags.writeable
    np.testing.assert_array_equal(
        p.representative_controls, np.unique(p.robot.control_representatives)
    )
    assert len(p.representative_controls) == 9  # 12 controls; the 4 zero-speed ones coincide


@pytest.mark.parametrize("N", [0, -1, 1.5, True, "3"])
def test_bad_horizon(N: Any) -> None:
    with pytest.raises(ModelError, match="horizon"):
        paper_problem(N=N)


@pytest.mark.parametrize(
    "kw,match",
    [
        ({"cost": "input"}, "cost"),
        ({"filter": "ekf"}, "filter"),
        ({"cost": "state+input", "filter": "kalman"}, "(?i)kalman"),
        ({"x0": np.zeros(3)}, "x0"),
        ({"y0": np.zeros(2)}, "y0"),
        ({"Sigma0": -np.eye(4)}, "Sigma0"),
        ({"Sigma0": np.eye(3)}, "Sigma0"),
        ({"k0": -1}, "k0"),
        ({"sensor": RangeSensor(observation=np.eye(4)[:1])}, "not observable"),
        ({"robot": object()}, "MotionModel"),
    ],
)
def test_bad_problem(kw: dict[str, Any], match: str) -> None:
    with pytest.raises(ModelError, match=match):
        paper_problem(**kw)


def test_target_means_follow_A_with_zero_input_and_time_varying_targets() -> None:
    A, G, Q = constant_velocity_matrices(1.0, 0.1)
    T = 6
    As = np.stack([A] * T)
    As[:, 0, 2] = np.arange(T) * 0.5 + 0.5  # a different A at every step
    tv = TimeVaryingTarget(As, np.stack([G] * T), np.stack([Q] * T))
    p = paper_problem(N=3, target=tv, k0=2)
    y = p.targets[0].y0.copy()
    for k in range(1, 4):
        y = As[2 + k - 1] @ y
        np.testing.assert_allclose(p.target_means[0][k], y, rtol=0, atol=1e-15)
    pl = rvi(p)
    rep = replay(p, pl.controls)
    assert pl.cost == pytest.approx(rep["cost"], abs=1e-10)
    with pytest.raises(ModelError, match="time-varying"):
        paper_problem(N=5, target=tv, k0=2)


# --------------------------------------------------------------------------- plans


@pytest.mark.parametrize("method", sorted(PLANNERS))
@pytest.mark.parametrize(
    "cost,filt", [("state", "uif"), ("state+input", "uif"), ("state", "kalman")]
)
def test_plan_fields_replay(method: str, cost: str, filt: str) -> None:
    p = paper_problem(N=4, cost=cost, filter=filt)
    pl = plan(p, method=method)
    assert isinstance(pl, Plan) and pl.method == method and pl.horizon == 4
    assert pl.controls.shape == (4,) and pl.controls.dtype == np.intp
    np.testing.assert_array_equal(pl.control_values, p.robot.controls[pl.controls])
    assert pl.states.shape == (5, 4) and pl.covariances.shape == (5, 1, 4, 4)
    assert pl.input_covariances.shape == (4, 1, 2, 2)
    rep = replay(p, pl.controls)
    np.testing.assert_allclose(pl.states, rep["states"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(pl.covariances[:, 0], rep["Sigma"], rtol=1e-10, atol=1e-12)
    if filt == "uif":
        np.testing.assert_allclose(
            pl.input_covariances[:, 0], rep["Sigma_d"], rtol=1e-10, atol=1e-12
        )
    else:
        assert np.all(np.isnan(pl.input_covariances))
    assert pl.cost == pytest.approx(rep["cost"], abs=1e-10)
    s = pl.stats
    assert s.nodes_expanded == s.nodes_kept + sum(s.pruned.values())
    assert s.seconds > 0
    # plan() attaches the optimality certificate by default; the planners alone do not.
    assert pl.lower_bound <= pl.cost and pl.gap_certificate == pl.cost - pl.lower_bound
    bare = plan(p, method=method, certify=False)
    assert math.isnan(bare.lower_bound) and math.isnan(bare.gap_certificate)


def test_state_plus_input_cost_is_log_det_sum() -> None:
    """The 'state+input' cost is log det Σ_N + log det Σᵈ_{N-1} (eq. problem1), recomputed
    here from the plan's own matrices and by replaying its controls; and its optimum differs
    from the reduced problem's only through that extra term."""
    p_full = paper_problem(N=3, cost="state+input")
    p_red = paper_problem(N=3)
    full = exhaustive(p_full)
    rep = replay(p_full, full.controls)
    expected = np.linalg.slogdet(rep["Sigma"][-1])[1] + np.linalg.slogdet(rep["Sigma_d"][-1])[1]
    assert full.cost == pytest.approx(expected, abs=1e-10)
    assert full.cost == pytest.approx(
        np.linalg.slogdet(full.covariances[-1])[1]
        + np.linalg.slogdet(full.input_covariances[-1])[1],
        abs=1e-12,
    )
    red = exhaustive(p_red)
    # The reduced plan, scored with the full cost, cannot beat the full optimum.
    assert replay(p_full, red.controls)["cost"] >= full.cost - 1e-10
    assert red.cost == pytest.approx(np.linalg.slogdet(red.covariances[-1])[1], abs=1e-12)


def test_plan_to_dict_is_strict_json() -> None:
    pl = rvi(paper_problem(N=3, filter="kalman"))
    d = plan_to_dict(pl)
    text = json.dumps(d, allow_nan=False)
    back = json.loads(text)
    for key in (
        "controls",
        "cost",
        "nodes_expanded",
        "nodes_kept",
        "seconds",
        "method",
        "lower_bound",
        "gap_certificate",
    ):
        assert key in back
    assert back["controls"] == pl.controls.tolist()
    assert back["lower_bound"] is None and back["gap_certificate"] is None
    assert back["nodes_expanded"] == pl.stats.nodes_expanded
    bounded = dataclasses.replace(pl, lower_bound=pl.cost - 0.25)
    assert bounded.gap_certificate == pytest.approx(0.25)
    assert plan_to_dict(bounded)["gap_certificate"] == pytest.approx(0.25)


# --------------------------------------------------------------------------- engine


class CountingMap(CovarianceMap):
    """Wraps a covariance map without a fused pass and records the batch size of every
    call."""

    def __init__(self, inner: Any) -> None:
        self.inner = inner
        self.target = inner.target
        self.calls: list[int] = []

    @property
    def estimates_input(self) -> bool:  # type: ignore[override]
        return bool(self.inner.estimates_input)

    def __call__(self, Sigma: Any, C: Any, R: Any, k: int = 0) -> Any:
        self.calls.append(int(np.asarray(Sigma).shape[0]))
        return self.inner(Sigma, C, R, k)


def spy(problem: PlanningProblem) -> CountingMap:
    (part,) = problem.target_blocks
    m = CountingMap(part.covariance_map)
    problem._derived["parts"] = (dataclasses.replace(part, covariance_map=m),)
    return m


def test_expand_is_one_batched_call_over_representative_controls() -> None:
    p = paper_problem(N=3)
    m = spy(p)
    layer = expand(p, root_layer(p), 1)
    layer2 = expand(p, layer, 2, merge=False)
    assert m.calls == [9, 81]
    assert len(layer2) == 81
    np.testing.assert_array_equal(layer2.parent, np.repeat(np.arange(9), 9))
    # Every successor matches the robot step and the map applied one node at a time.
    cmap = UnknownInputMap(p.targets[0].model)
    for i in (0, 17, 80):
        par = layer.take([layer2.parent[i]])
        x = p.robot.step(par.states[0])[layer2.control[i]]
        np.testing.assert_array_equal(layer2.states[i], x)
        R = p.sensor.noise_covariance(x, p.target_means[0][2])
        S, D = cmap(par.Sigma[0], p.sensor.observation_matrix(x, p.target_means[0][2]), R, 1)
        np.testing.assert_allclose(layer2.Sigma[i], S, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(layer2.Sigma_input[i], D, rtol=1e-12, atol=1e-14)
    best = best_successor(p, layer, 2)
    i = int(np.argmin(layer2.cost))
    assert best.cost[0] == layer2.cost[i] and best.parent[0] == layer2.parent[i]


def test_merge_drops_exact_duplicates_and_keeps_the_cheapest() -> None:
    p = paper_problem(N=2)
    root = root_layer(p)
    twin = root.take([0, 0])  # two identical roots: all successors come in identical pairs
    succ = expand(p, twin, 1, merge=False)
    merged = merge_identical(succ)
    assert len(succ) == 18 and len(merged) == 9
    assert set(merged.parent.tolist()) == {0}  # the first (equal-cost) copy is kept
    # A duplicate with a higher cost is dropped, a near-duplicate is not.
    costly = dataclasses.replace(succ, cost=succ.cost + np.where(succ.parent == 0, 1.0, 0.0))
    assert set(merge_identical(costly).parent.tolist()) == {1}
    Sigma = succ.Sigma.copy()
    Sigma[9:, 0, 0] = np.nextafter(Sigma[9:, 0, 0], np.inf)
    assert len(merge_identical(dataclasses.replace(succ, Sigma=Sigma))) == 18
    # -0.0 and 0.0 are the same entry; a difference in an unhashed later block still counts.
    two = np.repeat(succ.Sigma, 2, axis=1)  # B = 2 identical blocks
    two[:9, 0, 0, 1] = two[:9, 0, 1, 0] = 0.0
    two[9:, 0, 0, 1] = two[9:, 0, 1, 0] = -0.0
    zero = dataclasses.replace(succ, Sigma=two, Sigma_input=np.repeat(succ.Sigma_input, 2, axis=1))
    assert len(merge_identical(zero)) == 9
    two[9:, 1, 2, 2] += 1e-9
    assert len(merge_identical(dataclasses.replace(zero, Sigma=two))) == 18


def test_crossing_pairs_match_all_pairs_distances() -> None:
    rng = np.random.default_rng(0)
    pts = np.round(rng.uniform(-3, 3, (60, 2)) * 2) / 2  # many exact coincidences
    D = np.linalg.norm(pts[:, None] - pts[None], axis=-1)
    for delta in (0.0, 0.5, 1.0, 2.3, math.inf):
        got = {tuple(pr) for pr in crossing_pairs(pts, delta).tolist()}
        i, j = np.nonzero(np.triu(delta >= D, 1))
        assert got == set(zip(i.tolist(), j.tolist(), strict=True)), delta


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_crossing_neighbours_are_the_k_d_trees_neighbour_sets(dim: int) -> None:
    """The sweep finds, for every cost rank, the same set of earlier-ranked δ-crossing nodes
    as the k-d tree (grids with exact ties at distance δ, and scattered points)."""
    from infoacq.planning._scan import crossing_neighbours, earlier_neighbours

    rng = np.random.default_rng(dim)
    for trial in range(60):
        L = int(rng.integers(1, 250))
        if trial % 3 == 0:
            pts = rng.integers(-6, 7, (L, dim)).astype(float)
        elif trial % 3 == 1:
            pts = rng.integers(-9, 10, (L, dim)) * 0.5
        else:
            pts = rng.normal(scale=3.0, size=(L, dim))
        rank = rng.permutation(L).astype(np.intp)
        for delta in (0.0, 0.5, 1.0, math.sqrt(2.0), 2.7):
            want_bounds, want = earlier_neighbours(crossing_pairs(pts, delta), rank)
            bounds, got = crossing_neighbours(pts, rank, delta)
            np.testing.assert_array_equal(bounds, want_bounds)
            for r in range(L):
                lo, hi = bounds[r], bounds[r + 1]
                assert sorted(got[lo:hi].tolist()) == sorted(want[lo:hi].tolist())


@pytest.mark.parametrize("filter_name", ["uif", "kalman"])
def test_rvi_decides_the_same_with_the_sweep_and_the_k_d_tree(filter_name: str) -> None:
    """RVI's scan takes the sweep's neighbour sets; with ``on_prune`` (or without the
    prescreen) it takes the k-d tree's lists throughout: the same plans and statistics."""
    p = paper_problem(N=5, filter=filter_name)
    for eps, delta in ((0.1, 1.0), (0.0, 2.0), (1.0, 0.5)):
        swept = rvi(p, eps, delta)
        events: list[Any] = []
        tree = rvi(p, eps, delta, on_prune=events.append)
        unscreened = rvi(p, eps, delta, prescreen=False)
        for other in (tree, unscreened):
            assert other.controls.tolist() == swept.controls.tolist()
            assert other.cost == swept.cost
            assert other.stats.nodes_expanded == swept.stats.nodes_expanded
            assert other.stats.pruned == swept.stats.pruned
        assert tree.stats.redundancy_checks == swept.stats.redundancy_checks
        assert len(events) == swept.stats.pruned.get("redundant", 0)


def test_metric_coordinates_give_the_robot_distance() -> None:
    rng = np.random.default_rng(1)
    a, b = rng.standard_normal((2, 10, 4))
    metric: Literal["position", "full"]
    for metric in ("position", "full"):
        robot = SpeedHeadingRobot(metric=metric)
        d = np.linalg.norm(robot.metric_coordinates(a) - robot.metric_coordinates(b), axis=-1)
        np.testing.assert_allclose(d, robot.distance(a, b), rtol=1e-14)


# --------------------------------------------------------------------------- errors


def test_exhaustive_refuses_beyond_its_budget_before_expanding() -> None:
    p = paper_problem(N=7)
    m = spy(p)
    needed = sum(9**k for k in range(1, 8))
    with pytest.raises(PlanningError, match=rf"{needed:,} nodes.*node_budget is 2,000,000"):
        exhaustive(p)
    assert m.calls == []
    full = 9 + 81 + 729
    assert tree_size(9, 3) == full
    with pytest.raises(PlanningError, match=f"node_budget={full}"):
        exhaustive(paper_problem(N=3), node_budget=full - 1)
    assert exhaustive(paper_problem(N=3), node_budget=full).stats.nodes_expanded <= full
    with pytest.raises(ModelError, match="node_budget"):
        exhaustive(paper_problem(N=2), node_budget=0)


def spatial_pruning_reference(problem: PlanningProblem, delta: float) -> tuple[float, list[int]]:
    """RVI with ε = ∞ written out: in each layer, in cost order (stable), a node is kept iff
    no kept node lies within δ of it (the robot's own distance); the last layer's cheapest
    successor wins. Returns its cost and controls."""
    layer = root_layer(problem)
    layers = [layer]
    for k in range(1, problem.horizon):
        succ = expand(problem, layers[-1], k)
        kept: list[int] = []
        for r in np.argsort(succ.cost, kind="stable"):
            d = problem.robot.distance(succ.states[r], succ.states[kept]) if kept else []
            if not np.any(np.asarray(d) <= delta):
                kept.append(int(r))
        layers.append(succ.take(np.sort(np.array(kept, dtype=np.intp))))
    last = expand(problem, layers[-1], problem.horizon, merge=False)
    i = int(np.argmin(last.cost))
    controls = [int(last.control[i])]
    parent = int(last.parent[i])
    for k in range(problem.horizon - 1, 0, -1):
        controls.append(int(layers[k].control[parent]))
        parent = int(layers[k].parent[parent])
    return float(last.cost[i]), controls[::-1]


@pytest.mark.parametrize("delta", [0.5, 1.0, 3.0, math.inf])
@pytest.mark.parametrize("samples", [False, True])
def test_rvi_with_infinite_epsilon_keeps_the_cheapest_node_of_each_neighbourhood(
    delta: float, samples: bool
) -> None:
    p = paper_problem(N=4, filter="kalman")
    if samples:
        rng = np.random.default_rng(3)
        paths = p.target_means[0][None] + rng.normal(scale=0.5, size=(5, *p.target_means[0].shape))
        p = p.with_start(p.x0, p.targets[0].Sigma0[None], p.targets[0].y0[None], 0, [paths])
    cost, controls = spatial_pruning_reference(p, delta)
    for convex in (True, False):
        events: list[Any] = []
        r = rvi(p, math.inf, delta, convex=convex, on_prune=events.append)
        assert r.cost == cost
        assert r.controls.tolist() == controls
        assert set(r.stats.redundancy_checks) <= {"dominance"}
        assert all(e.decision.margin == math.inf for e in events)
        assert len(events) == r.stats.pruned.get("redundant", 0) > 0
    assert rvi(p, math.inf, delta).cost >= exhaustive(p).cost


def test_anytime_with_infinite_epsilon_ends_with_the_exact_round() -> None:
    p = paper_problem(N=3, filter="kalman")
    a = anytime(p, initial_epsilon=math.inf, initial_delta=3.0, node_budget=None)
    assert a.stats.epsilon == 0.0 and a.stats.delta == 0.0
    assert abs(a.cost - exhaustive(p).cost) <= 1e-12 * (1 + abs(a.cost))
    assert plan(p, "rvi", epsilon=math.inf, delta=3.0).cost >= a.cost


@pytest.mark.parametrize(
    "eps,delta",
    [(-0.1, 1.0), (math.nan, 1.0), (0.1, -1.0), (0.1, math.nan), ("a", 1.0)],
)
def test_bad_epsilon_delta(eps: Any, delta: Any) -> None:
    with pytest.raises(ModelError, match=r"epsilon|delta"):
        rvi(paper_problem(N=2), eps, delta)
    with pytest.raises(ModelError, match=r"epsilon|delta"):
        anytime(paper_problem(N=2), initial_epsilon=eps, initial_delta=delta)


@pytest.mark.parametrize(
    "kw",
    [
        {"shrink": 1.0},
        {"shrink": 0.0},
        {"levels": -1},
        {"node_budget": 0},
        {"time_budget": 0.0},
        {"initial_delta": math.inf},
    ],
)
def test_bad_anytime_options(kw: dict[str, Any]) -> None:
    with pytest.raises(ModelError):
        anytime(paper_problem(N=2), **kw)


def test_dispatcher_errors() -> None:
    with pytest.raises(ModelError, match="unknown planning method"):
        plan(paper_problem(), method="astar")
    with pytest.raises(ModelError, match="does not take option"):
        plan(paper_problem(), method="greedy", epsilon=0.1)
    pl = plan(paper_problem(N=2), method="rvi", epsilon=0.2, delta=0.5)
    assert pl.stats.epsilon == 0.2 and pl.stats.delta == 0.5


def test_rvi_delta_infinity_compares_with_every_kept_node() -> None:
    p = paper_problem(N=4)
    wide = rvi(p, 0.1, math.inf)
    near = rvi(p, 0.1, 1.0)
    assert wide.stats.nodes_kept <= near.stats.nodes_kept
    assert wide.cost >= exhaustive(p).cost - 1e-12


# --------------------------------------------------------------------------- receding horizon


def test_receding_horizon_controller_replans_from_each_state() -> None:
    template = paper_problem(N=3)
    ctl = RecedingHorizonController(template, "rvi", epsilon=0.1, delta=1.0)
    x, S, y = template.x0, template.targets[0].Sigma0, template.targets[0].y0
    cmap = UnknownInputMap(template.targets[0].model)
    A, _, _ = template.targets[0].model.matrices(0)
    for k in range(4):
        u, pl = ctl.next_control(x, S[None], y[None], k)
        direct = rvi(template.with_start(x, S[None], y[None], k), 0.1, 1.0)
        assert u == int(direct.controls[0]) and ctl.last_plan is pl
        np.testing.assert_array_equal(pl.controls, direct.controls)
        x = template.robot.step(x)[u]
        y = A @ y
        C = template.sensor.observation_matrix(x, y)
        S, _ = cmap(S, C, template.sensor.noise_covariance(x, y), k)
        np.testing.assert_allclose(pl.covariances[1, 0], S, rtol=1e-12, atol=1e-14)

    built: list[int] = []

    def builder(x: Any, S: Any, y: Any, k: int) -> PlanningProblem:
        built.append(k)
        return paper_problem(N=2, x0=x, Sigma0=S[0], y0=y[0], k0=k)

    u, pl = RecedingHorizonController(builder, "greedy").next_control(x, S[None], y[None], 7)
    assert built == [7] and pl.horizon == 2 and u == int(pl.controls[0])
    with pytest.raises(ModelError, match="unknown planning method"):
        RecedingHorizonController(template, "dijkstra")
    with pytest.raises(ModelError, match="does not take"):
        RecedingHorizonController(template, "exhaustive", delta=1.0)


def test_linear_target_problem_uses_given_matrices() -> None:
    A, G, Q = constant_velocity_matrices(0.5, 0.3)
    p = paper_problem(N=2, target=LinearTarget(A, G, Q))
    pl = greedy(p)
    assert pl.cost == pytest.approx(replay(p, pl.controls)["cost"], abs=1e-10)


def test_anytime_schedule_shrinks_to_exact() -> None:
    from infoacq.planning.anytime_rvi import pruning_schedule

    sched = pruning_schedule(1.0, 4.0, 0.5, 3)
    assert sched == [(1.0, 4.0), (0.5, 2.0), (0.25, 1.0), (0.0, 0.0)]
    assert pruning_schedule(0.0, 0.0, 0.5, 4) == [(0.0, 0.0)]
    pl = anytime(paper_problem(N=3), initial_epsilon=0.0, initial_delta=0.0, node_budget=None)
    assert pl.stats.rounds == 1 and pl.cost == pytest.approx(exhaustive(paper_problem(N=3)).cost)


def test_log_det_matches_slogdet_and_refuses_indefinite() -> None:
    from infoacq.planning.tree import log_det

    rng = np.random.default_rng(3)
    B = rng.standard_normal((200, 4, 4))
    S = B @ np.swapaxes(B, 1, 2) + 1e-3 * np.eye(4)
    np.testing.assert_allclose(log_det(S), np.linalg.slogdet(S)[1], rtol=1e-12, atol=1e-12)
    bad = np.stack([np.eye(4), np.diag([1.0, 1.0, -1.0, 1.0]), np.zeros((4, 4))])
    assert log_det(bad).tolist() == [0.0, math.inf, math.inf]
