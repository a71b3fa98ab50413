"""The evidence of ``infoacq verify``'s checks: outcomes, reports, and how much sampling decides.

A :class:`Check` has one of four outcomes: ``"pass"``, ``"fail"``, ``"info"`` and, for a
check built from random samples, ``"inconclusive"`` when it found no violation but saw fewer
samples than it needs to decide (:func:`sampled_status`; the minimum sample sizes are
:func:`lipschitz_pairs_needed` and :func:`lemma_samples_needed`). A
:class:`VerifyReport` collects the checks of one scenario and gives the exit status.
The checks themselves are run by :func:`infoacq.theory.checks.verify`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal, cast

import numpy as np

from .._validate import FloatArray
from ..errors import ModelError
from ..models.obstacle_map import ObstacleMap
from ..models.robot import MotionModel
from ..models.sensor_protocol import SensorModel
from ..models.target import LinearTarget
from ..planning import PlanningProblem, TrackedTarget
from .lipschitz import _sample_pairs as _estimator_pairs
from .lipschitz import region_box

__all__ = [
    "DEFAULT_PAIRS",
    "EXIT_FAIL",
    "EXIT_HOLD",
    "EXIT_INCONCLUSIVE",
    "GAP_ATOL",
    "LEMMA_RTOL",
    "L_M_TARGETS",
    "MISS_PROBABILITY",
    "RANK_RTOL",
    "Check",
    "Status",
    "VerifyReport",
    "VerifySetup",
    "lemma_samples_needed",
    "lipschitz_pairs_needed",
    "sampled_status",
]


Status = Literal["pass", "fail", "inconclusive", "info"]

#: Relative tolerance of the monotonicity / concavity checks (round-off of the maps).
LEMMA_RTOL = 1e-8
#: Relative tolerance of the rank test of ``Gᵀ H G``.
RANK_RTOL = 1e-10
#: Absolute slack of "0 <= measured gap" and "measured gap <= bound".
GAP_ATOL = 1e-9
#: The largest probability that a sampled check at its minimum evidence misses what it looks
#: for (a jump around one robot step; a covariance of the pool); see docs/research/certificate.md.
MISS_PROBABILITY = 0.05
#: The least number of sampled pairs :func:`verify` uses for ``L_f`` and ``L_m`` by default.
DEFAULT_PAIRS = 1000
#: Target states at which ``L_m`` is estimated (each with all of ``verify``'s pairs).
L_M_TARGETS = 8
#: Segments drawn to measure the mean metric length of the Lipschitz estimators' pairs.
_LENGTH_DRAWS = 4096

#: ``infoacq verify`` exit statuses (2 is a usage or configuration error).
EXIT_HOLD = 0
EXIT_FAIL = 1
EXIT_INCONCLUSIVE = 3


@dataclass(frozen=True)
class Check:
    """One line of a verification report.

    Attributes:
        name: what is checked (with the paper's label).
        status: ``"pass"``, ``"fail"`` (an assumption or property does not hold),
            ``"inconclusive"`` (a sampled check that found no violation in fewer samples
            than it needs to decide) or ``"info"`` (a reported quantity).
        value: the number found (``nan`` if none).
        evidence: one line: how it was checked and what was found.
        used: for a sampled check, the samples it used (``None`` otherwise).
        needed: for a sampled check, the minimum it needs to decide.
        setting: the :func:`verify` argument (and ``infoacq verify`` option) that sets
            ``used``.
    """

    name: str
    status: Status
    value: float
    evidence: str
    used: int | None = None
    needed: int | None = None
    setting: str = ""

    @property
    def remedy(self) -> str:
        """For an inconclusive check, how to make it conclusive (``""`` otherwise)."""
        if self.status != "inconclusive" or self.needed is None:
            return ""
        flag = "--" + self.setting.replace("_", "-")
        return f"raise {flag} to at least {self.needed}"


@dataclass(frozen=True)
class VerifyReport:
    """The checks of one scenario.

    Attributes:
        scenario: the scenario's name.
        checks: the checks in order.
        seconds: wall time.
    """

    scenario: str
    checks: tuple[Check, ...]
    seconds: float

    @property
    def exit_code(self) -> int:
        """The ``infoacq verify`` exit status: :data:`EXIT_FAIL` (1) when a check failed,
        else :data:`EXIT_INCONCLUSIVE` (3) when a check is inconclusive, else
        :data:`EXIT_HOLD` (0)."""
        if self.failures:
            return EXIT_FAIL
        return EXIT_INCONCLUSIVE if self.inconclusive else EXIT_HOLD

    @property
    def failures(self) -> tuple[Check, ...]:
        """The failed checks."""
        return tuple(c for c in self.checks if c.status == "fail")

    @property
    def inconclusive(self) -> tuple[Check, ...]:
        """The sampled checks that saw too little to decide."""
        return tuple(c for c in self.checks if c.status == "inconclusive")

    def __getitem__(self, name: str) -> Check:
        for c in self.checks:
            if c.name == name:
                return c
        raise KeyError(name)

    def names(self) -> tuple[str, ...]:
        """The check names in order."""
        return tuple(c.name for c in self.checks)

    @property
    def verdict(self) -> str:
        """One line: the scenario, which checks failed or are inconclusive (with the setting
        that makes each conclusive), the wall time and the exit status."""
        failed, unsure = self.failures, self.inconclusive
        parts = []
        if failed:
            parts.append(f"{len(failed)} check(s) failed: " + "; ".join(c.name for c in failed))
        if unsure:
            parts.append(
                f"{len(unsure)} check(s) inconclusive at these settings: "
                + "; ".join(f"{c.name} ({c.remedy})" for c in unsure)
            )
        what = "; ".join(parts) if parts else "all checks hold"
        return f"{self.scenario}: {what} ({self.seconds:.1f} s); exit status {self.exit_code}"


@dataclass(frozen=True, eq=False)
class VerifySetup:
    """The models and planning problems :func:`verify` checks.

    Attributes:
        name: a label for the report.
        robot, target, sensor: the models.
        starts: ``(S, n_x)`` robot start states.
        estimates: ``(S, n_y)`` target means at planning time (one per start).
        Sigma0: ``(n_y, n_y)`` the prior covariance.
        horizon: ``N``.
        epsilon, delta: RVI's pruning parameters (Definitions 1-2).
        cost: ``"state"`` or ``"state+input"``.
        obstacles: the scenario's map (the empty map: none). The checks are written for the
            paper's world, where every control is admissible everywhere: :func:`verify`
            refuses a setup with obstacles.
    """

    name: str
    robot: MotionModel
    target: LinearTarget
    sensor: SensorModel
    starts: FloatArray
    estimates: FloatArray
    Sigma0: FloatArray
    horizon: int
    epsilon: float
    delta: float
    cost: str = "state"
    obstacles: ObstacleMap = field(default_factory=ObstacleMap)

    def problem(self, i: int, cost: str | None = None) -> PlanningProblem:
        """The planning problem at start ``i`` (unknown-input filter; ``cost`` default the
        setup's)."""
        return PlanningProblem(
            robot=self.robot,
            x0=self.starts[i],
            sensor=self.sensor,
            targets=(TrackedTarget(self.target, self.estimates[i], self.Sigma0),),
            horizon=self.horizon,
            cost=cast(Any, self.cost if cost is None else cost),
            filter="uif",
        )


# --------------------------------------------------------------------------------------------
# Pure checks
# --------------------------------------------------------------------------------------------


def sampled_status(violated: bool, used: int, needed: int) -> Status:
    """The outcome of a sampled check: a violation found is ``"fail"`` whatever the sample
    size (a counterexample is conclusive); no violation in fewer than ``needed`` samples is
    ``"inconclusive"``; no violation in ``needed`` or more is ``"pass"``."""
    if violated:
        return "fail"
    return "inconclusive" if used < needed else "pass"


def _samples_for_miss(hit: float, alpha: float = MISS_PROBABILITY) -> int:
    """The least ``n`` with ``(1 − hit)^n <= alpha``: independent draws that each succeed with
    probability ``hit`` succeed at least once with probability ``>= 1 − alpha``."""
    if hit >= 1.0:
        return 1
    if hit <= 0.0:
        raise ModelError(f"a sampled check needs a positive hit probability; got {hit!r}")
    return max(1, math.ceil(math.log(alpha) / math.log1p(-hit)))


def lipschitz_pairs_needed(
    robot: MotionModel, states: FloatArray, alpha: float = MISS_PROBABILITY
) -> int:
    """The sampled pairs :func:`~infoacq.theory.lipschitz.estimate_L_f` (and ``L_m``) need
    over the bounding box of ``states`` to find a jump around one robot step.

    The estimators find a discontinuity only by bisecting a sampled segment that crosses it.
    The smallest one the planner can tell apart surrounds a single step: the sphere of
    diameter ``h`` (the shortest non-zero ``d_X(x, f(x, u))`` over ``states``) in the
    ``q`` metric coordinates that vary over the box (volume ``V``). Crofton's formula gives
    the probability that a random segment of mean metric length ``ℓ̄`` (measured on the
    estimators' own sampling rule) crosses it, ``μ = c_q S_h ℓ̄ / V`` with
    ``c_q S_h = 2 π^{(q−1)/2} (h/2)^{q−1} / Γ((q+1)/2)`` is the mean number of times a segment
    meets the sphere; a segment meets it at most twice, so it crosses it with probability at
    least ``μ / 2``; the result is the least ``n`` with ``(1 − μ/2)^n <= alpha``.

    Returns:
        The minimum number of sampled pairs (1 when the robot cannot move or the region is a
        point).
    """
    X = np.asarray(states, dtype=np.float64)
    M = np.asarray(robot.metric_coordinates(X), dtype=np.float64)
    width = M.max(axis=0) - M.min(axis=0)
    varying = width > 0.0
    q = int(np.count_nonzero(varying))
    sub = X[:: max(1, X.shape[0] // 2000)]
    steps = np.asarray(robot.distance(sub[:, None, :], robot.step(sub)), dtype=np.float64)
    moving = steps[steps > 0.0]
    if q == 0 or moving.size == 0:
        return 1
    h = float(np.min(moving))
    volume = float(np.prod(width[varying]))
    lo, hi = region_box(X)
    a, b = _estimator_pairs(lo, hi, _LENGTH_DRAWS, np.random.default_rng(0))
    mean_length = float(np.mean(np.asarray(robot.distance(a, b), dtype=np.float64)))
    surface = 2.0 * math.pi ** ((q - 1) / 2) * (h / 2.0) ** (q - 1) / math.gamma((q + 1) / 2)
    return _samples_for_miss(0.5 * surface * mean_length / volume, alpha)


def lemma_samples_needed(pool_size: int, alpha: float = MISS_PROBABILITY) -> int:
    """The draws :func:`map_property_violations` needs to use each of ``pool_size``
    covariances at least once: the least ``n`` with ``P (1 − 1/P)^n <= alpha`` (union bound
    over the pool)."""
    if pool_size <= 1:
        return 1
    return _samples_for_miss(1.0 / pool_size, alpha / pool_size)
