"""``ExecutionOptions.riccati_kernel``: the one-block Riccati maps (Kalman, IMM) evaluated by
the NumPy reference (default) or the compiled kernel, which must plan the same to round-off;
the choice is the search's, passed to ``plan()``, not the problem's.

Run time: about 2 s (plus numba compilation on a cold cache).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

import infoacq.estimation.kalman as kalman
from infoacq.errors import ModelError
from infoacq.models import Disc, RangeSensor, Regions, SpeedHeadingRobot, constant_velocity_target
from infoacq.planning import ExecutionOptions, PlanningProblem, RecedingHorizonController, plan
from infoacq.planning.options import PlannerSpec
from infoacq.planning.ranking import rank_first_controls
from tests.helpers import one_target_problem

COMPILED = ExecutionOptions(riccati_kernel="compiled")

CLOUDS = Regions((Disc(np.array([3.0, 2.0]), 2.0),))


def _problem(seed: int, filter_name: str, **kw: Any) -> PlanningProblem:
    rng = np.random.default_rng(seed)
    y0 = np.concatenate([rng.uniform(-6.0, 6.0, 2), rng.normal(0.0, 0.5, 2)])
    args: dict[str, Any] = dict(
        robot=SpeedHeadingRobot(slow_regions=CLOUDS),
        x0=np.array([*rng.uniform(-3.0, 3.0, 2), rng.uniform(-np.pi, np.pi), 0.0]),
        target=constant_velocity_target(1.0, 0.1),
        sensor=RangeSensor(clouds=CLOUDS, r_slope=0.2),
        Sigma0=np.diag(rng.uniform(0.5, 3.0, 4)),
        y0=y0,
        horizon=3,
        filter=filter_name,
    )
    args.update(kw)
    return one_target_problem(**args)


def _count_kernel_calls(monkeypatch: pytest.MonkeyPatch) -> dict[str, int]:
    """``{"n": calls}`` of the compiled Riccati kernel from now on."""
    calls = {"n": 0}
    run = kalman._run_successor_kernel

    def counted(*args: Any) -> Any:
        calls["n"] += 1
        return run(*args)

    monkeypatch.setattr(kalman, "_run_successor_kernel", counted)
    return calls


def test_the_reference_is_the_default_and_a_bad_kernel_is_refused() -> None:
    assert ExecutionOptions().riccati_kernel == "reference"
    with pytest.raises(ModelError, match=r"riccati_kernel must be one of .*'compiled'.*'fast'"):
        ExecutionOptions(riccati_kernel="fast")
    with pytest.raises(ModelError, match="execution must be an ExecutionOptions"):
        plan(_problem(0, "kalman"), "greedy", execution="compiled")
    with pytest.raises(TypeError):  # not a field of the problem any more
        _problem(0, "kalman", riccati_kernel="compiled")


@pytest.mark.parametrize("filter_name", ["kalman", "imm"])
@pytest.mark.parametrize("method", ["greedy", "exhaustive", "rvi"])
def test_the_compiled_kernel_plans_as_the_reference(
    filter_name: str, method: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Over seeded problems (none with a near tie between plans): the same controls, the
    cost and the certificate's bound to round-off (1e-12), the covariances along the plan to
    1e-10; only the compiled problem runs the kernel."""
    calls = _count_kernel_calls(monkeypatch)
    options = {"epsilon": 0.1, "delta": 1.0} if method == "rvi" else {}
    for seed in range(4):
        problem = _problem(seed, filter_name)
        before = calls["n"]
        want = plan(problem, method, **options)
        assert calls["n"] == before  # the reference never runs the kernel
        got = plan(problem, method, execution=COMPILED, **options)
        assert calls["n"] > before
        assert got.cost == pytest.approx(want.cost, rel=1e-12, abs=1e-12)
        assert got.lower_bound == pytest.approx(want.lower_bound, rel=1e-12, abs=1e-12)
        assert got.controls.tolist() == want.controls.tolist()  # no near ties here
        np.testing.assert_allclose(got.covariances, want.covariances, rtol=1e-10, atol=1e-12)


def test_the_controller_and_the_ranking_run_the_kernel_they_are_given(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Receding-horizon control and the ranking of first controls pass their execution
    options to every search (and certificate): the same plans as ``plan()`` with them."""
    calls = _count_kernel_calls(monkeypatch)
    problem = _problem(1, "kalman")
    x, Sigma, y = problem.x0, problem.targets[0].Sigma0[None], problem.targets[0].y0[None]
    for execution in (ExecutionOptions(), COMPILED):
        before = calls["n"]
        controller = RecedingHorizonController(problem, "exhaustive", execution=execution)
        _, got = controller.next_control(x, Sigma, y, 0)
        want = plan(problem, "exhaustive", certify=False, execution=execution)
        assert (calls["n"] > before) == execution.compiled_riccati
        assert got.cost == want.cost and got.controls.tolist() == want.controls.tolist()
        best, ranking = rank_first_controls(problem, "exhaustive", execution=execution)
        assert best.cost == plan(problem, "exhaustive", execution=execution).cost
        assert ranking[0].value == best.cost


def test_a_planner_without_the_execution_keyword_takes_only_the_defaults() -> None:
    def plain(problem: PlanningProblem) -> Any:
        return "planned"

    spec = PlannerSpec(name="plain", function=plain, summary="no execution keyword")
    problem = _problem(0, "kalman")
    assert spec.run(problem, {}, spec.check_execution(ExecutionOptions())) == "planned"
    with pytest.raises(ModelError, match="planner 'plain' does not take execution options"):
        spec.check_execution(COMPILED)


@pytest.mark.parametrize("per_block", [False, True])
def test_the_certificates_relaxed_cost_runs_the_kernel_it_is_given(
    per_block: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``relaxed_cost`` with the compiled kernel (sensors shared by the blocks, or per block)
    runs it and equals the reference's to round-off."""
    from infoacq.planning.relaxation import relaxed_cost

    calls = _count_kernel_calls(monkeypatch)
    rng = np.random.default_rng(3)
    problem = _problem(2, "kalman", horizon=4)
    K = problem.horizon
    C = rng.normal(size=(K, 2, 4))
    R = np.stack([np.diag(rng.uniform(0.1, 2.0, 2)) for _ in range(K)])
    if per_block:
        C, R = C[None], R[None]
    Sigma = problem.targets[0].Sigma0[None]
    want = relaxed_cost(problem, Sigma, C, R)
    assert calls["n"] == 0
    got = relaxed_cost(problem, Sigma, C, R, execution=COMPILED)
    assert calls["n"] == K
    assert got.shape == want.shape == (1,)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
