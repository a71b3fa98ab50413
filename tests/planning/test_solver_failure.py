"""A redundancy LMI the conic solver cannot solve (Clarabel's ``InsufficientProgress``) is
not a planning error: the node is not proved redundant and is kept, which is sound (pruning
removes only nodes proved redundant; keeping one costs work, never the plan's optimality or
its certificate)."""

from __future__ import annotations

import math
from types import SimpleNamespace
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import infoacq.planning._lmi as lmi
from infoacq.planning.redundancy import is_algebraically_redundant


def _hard_case() -> tuple[np.ndarray, np.ndarray]:
    """Σ and three others that only the conic solver decides (no single dominance, no cheap
    certificate): Σ is the mean of the three, so it is redundant with ε = 0."""
    rng = np.random.default_rng(0)
    others = []
    for _ in range(3):
        F = rng.normal(size=(4, 4))
        others.append(F @ F.T + 0.5 * np.eye(4))
    Sk = np.array(others)
    return Sk.mean(axis=0), Sk


class _FailingSolver:
    def __init__(self, *args: Any) -> None:
        pass

    def solve(self) -> Any:
        return SimpleNamespace(status="InsufficientProgress", x=[], z=[])


def test_the_solver_decides_the_case_when_it_works() -> None:
    Sigma, Sk = _hard_case()
    decision = is_algebraically_redundant(Sigma, Sk, 0.0)
    assert decision.redundant and decision.method == "solver"


def test_a_failed_solve_keeps_the_node(monkeypatch: pytest.MonkeyPatch) -> None:
    Sigma, Sk = _hard_case()
    monkeypatch.setattr(lmi.clarabel, "DefaultSolver", _FailingSolver)
    decision = is_algebraically_redundant(Sigma, Sk, 0.0)
    assert not decision.redundant and decision.method == "unsolved"
    assert math.isnan(decision.margin) and decision.alpha is None


@pytest.mark.slow
def test_rvi_on_ttenv_v1_run_18_plans_through_the_solvers_failures() -> None:
    """The case that stopped ``rvi`` on ``ttenv-v1`` (run 18, step 17: ``Clarabel failed on
    the redundancy LMI (n=4, K=13, blocks=1) with status InsufficientProgress``)."""
    import infoacq.envs  # noqa: F401 - registers the environments
    from infoacq.envs import PlannerAgent, evaluate

    env = gym.make(
        "infoacq/Tracking-v0", scenario="ttenv-v1", policy="rvi", overrides={"steps": 20}
    )
    failures = []
    solve = lmi._solve

    def counted(*args: Any, **kwargs: Any) -> Any:
        try:
            return solve(*args, **kwargs)
        except lmi.SolverFailedError:
            failures.append(args[1].shape[0])
            raise

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr("infoacq.planning.redundancy._solve", counted)
        result = evaluate(PlannerAgent("rvi"), env, [18])
    assert failures  # the solver did fail on this run, and the plan went on
    assert result.runs_lost in (0, 1)
