"""Where ``infoacq verify`` looks, and which setups it refuses: the reachable region of a setup,
and the refusal of a setup outside the paper's world (a linearised sensor, a map, a team).

See ``docs/research/certificate.md`` (section ``infoacq verify``, "Which worlds").
"""

from __future__ import annotations

import numpy as np

from .._validate import FloatArray
from ..errors import ModelError
from ..models.sensor_protocol import common_observation_matrix
from ..models.team import members
from ..planning.certification import reachable_states
from ..planning.problem import predicted_target_means
from .evidence import VerifySetup

__all__ = ["check_verifiable", "reachable_region", "refuse_map_and_team"]


def reachable_region(
    setup: VerifySetup,
) -> tuple[FloatArray, FloatArray, np.ndarray, FloatArray]:
    """Every robot state reachable within the horizon from the setup's starts.

    Returns:
        ``(states, targets, steps, means)``: ``(M, n_x)`` reachable robot states (per start
        and step, de-duplicated per step), ``(M, n_y)`` the predicted target mean at the
        state's step, ``(M,)`` the step ``k >= 1``, and ``(S, N + 1, n_y)`` the predicted
        target means of every start.
    """
    reach: list[FloatArray] = []
    ys: list[FloatArray] = []
    ks: list[np.ndarray] = []
    means = []
    for i in range(setup.starts.shape[0]):
        layers = reachable_states(setup.robot, setup.starts[i], setup.horizon)
        mu = predicted_target_means(setup.target, setup.estimates[i], 0, setup.horizon)
        means.append(mu)
        for k, X in enumerate(layers, start=1):
            reach.append(X)
            ys.append(np.broadcast_to(mu[k], (X.shape[0], mu.shape[1])))
            ks.append(np.full(X.shape[0], k))
    return np.concatenate(reach), np.concatenate(ys), np.concatenate(ks), np.stack(means)


#: What a refusal of :func:`verify` suggests instead.
_INSTEAD = "or rely on the optimality certificate each plan of infoacq run carries"


def check_verifiable(setup: VerifySetup, states: FloatArray, targets: FloatArray) -> None:
    """Refuse a setup outside the paper's world, for which the checks were written.

    The checks (the filter's existence, Lemmas 1 and 4, the bounds) use one observation
    matrix ``C`` for every state (the paper's linear sensor ``z = C y + v``), and the robot's
    reachable states and Lipschitz constants without obstacles (every control admissible
    everywhere, as in Definitions 1-2 and Theorem 1). A robot in SE(2), or any other
    :class:`~infoacq.models.robot.MotionModel`, is checked as it is: the checks use only
    its steps and its metric ``d_X``.

    Args:
        setup: what :func:`verify` checks.
        states, targets: the reachable robot states and the predicted target means at them
            (:func:`reachable_region`), where ``C`` is compared.

    Raises:
        ModelError: one line naming the reason (a linearised sensor, a map, a team) and
            the fix.
    """
    refuse_map_and_team(setup)
    try:
        common_observation_matrix(setup.sensor, states, targets)
    except ModelError:
        raise ModelError(
            "infoacq verify checks the paper's assumptions and bounds for a linear sensor"
            f" with one observation matrix C, but the {type(setup.sensor).__name__} is"
            " linearised and its C(x, ŷ) varies with the state; verify a scenario with the"
            ' paper\'s sensor (sensor.type = "range"), ' + _INSTEAD
        ) from None


def refuse_map_and_team(setup: VerifySetup) -> None:
    """The map and team part of :func:`check_verifiable` (run before the reachable states are
    found).

    Raises:
        ModelError: for a team of robots or a map, with the fix.
    """
    robots = len(members(setup.robot))
    if robots > 1:
        raise ModelError(
            "infoacq verify checks the paper's assumptions and bounds for one robot, but the"
            f" scenario has a team of {robots} ([[robots]]), whose joint controls"
            " verify's exhaustive checks would enumerate; verify the scenario without"
            " [[robots]], " + _INSTEAD
        )
    if not setup.obstacles.is_empty:
        raise ModelError(
            "infoacq verify checks the paper's assumptions, in which every control is"
            " admissible everywhere, but the scenario's map ([map] or [[obstacles]]) makes the"
            " robot's controls depend on where it is (and verify's reachable sets ignore"
            " obstacles); verify the scenario without its map, " + _INSTEAD
        )
