"""A scenario as the input of the theory checks (``infoacq verify``).

:func:`setup_from_scenario` turns a :class:`~infoacq.sim.scenario.Scenario` into the
:class:`~infoacq.theory.evidence.VerifySetup` that :func:`~infoacq.theory.checks.verify` checks:
its models, the start states and initial estimates of runs ``0..samples−1`` (drawn as the
Monte-Carlo study draws them) and the planner settings of one of its policies.
:func:`verify_scenario` does both.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..errors import ModelError
from ..planning.registry import planner_spec
from ..theory.checks import verify
from ..theory.evidence import VerifyReport, VerifySetup
from .episode import run_streams
from .world import (
    draw_start,
    initial_estimate,
    obstacle_map,
    robot_model,
    sensor_model,
    target_model,
    true_start,
)

if TYPE_CHECKING:
    from .scenario import Scenario

__all__ = ["setup_from_scenario", "verify_scenario"]


def setup_from_scenario(
    scenario: Scenario, *, samples: int = 8, seed: int | None = None, policy: str | None = None
) -> VerifySetup:
    """The :class:`VerifySetup` of a scenario: its models and ``samples`` start states.

    Start states and initial estimates are those of runs ``0..samples−1`` of the scenario's
    study (the same random streams, with master seed ``seed``, default the study's). The
    planner settings are those of ``policy`` (default: the first policy whose planner
    :attr:`~infoacq.planning.PlannerSpec.prunes`, as ``rvi`` and ``anytime`` do, else the
    first policy).
    """
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
        raise ModelError(f"samples must be an integer >= 1; got {samples!r}")
    names = list(scenario.policy_names)
    if policy is None:
        pruning = [n for n in names if planner_spec(scenario.policy(n).method).prunes]
        policy = (pruning or names)[0]
    pol = scenario.policy(policy)
    master = scenario.study.seed if seed is None else int(seed)
    starts, estimates = [], []
    for i in range(samples):
        streams = run_streams(master, i)
        starts.append(draw_start(scenario, master, i, streams.start))
        estimates.append(initial_estimate(scenario, streams.estimate, 0, true_start(scenario, i)))
    robot = robot_model(scenario)
    return VerifySetup(
        name=str(scenario.name),
        robot=robot,
        target=target_model(scenario),
        sensor=sensor_model(scenario, robot),
        starts=np.array(starts, dtype=np.float64),
        estimates=np.array(estimates, dtype=np.float64),
        Sigma0=np.asarray(scenario.sigma0(), dtype=np.float64),
        horizon=int(pol.horizon),
        epsilon=float(pol.epsilon),
        delta=float(pol.delta),
        cost=str(pol.cost),
        obstacles=obstacle_map(scenario),
    )


def verify_scenario(
    scenario: Scenario,
    *,
    samples: int = 8,
    seed: int | None = None,
    pairs: int | None = None,
    lemma_samples: int = 400,
    depth: int = 1,
    policy: str | None = None,
) -> VerifyReport:
    """Verify a scenario: :func:`~infoacq.theory.checks.verify` on its :func:`setup_from_scenario`.

    Args:
        scenario: a :class:`~infoacq.sim.scenario.Scenario`.
        samples: number of sampled start states (runs ``0..samples−1``).
        seed: master seed of the start states (default: the study's) and of the sampling.
        pairs: sampled pairs for ``L_f`` and ``L_m`` (below the minimum the report states,
            a check that found no jump is inconclusive; default: that minimum, at least
            :data:`~infoacq.theory.evidence.DEFAULT_PAIRS`).
        lemma_samples: sampled covariance pairs for the lemma checks (likewise).
        depth: exact layers of the certificate.
        policy: the policy whose planner settings are used (default: the first pruning one).

    Returns:
        A :class:`VerifyReport`; ``report.exit_code`` is 0 when every check holds, 1 when
        one fails, 3 when none fails but some saw too few samples to decide.
    """
    setup = setup_from_scenario(scenario, samples=samples, seed=seed, policy=policy)
    return verify(
        setup,
        seed=int(scenario.study.seed if seed is None else seed),
        pairs=pairs,
        lemma_samples=lemma_samples,
        depth=depth,
    )
