"""Stone Soup's actions ↔ the controls of infoacq's motion models.

A moving platform's grid moves (:class:`MovementActions`) are the controls of a
:class:`~infoacq.models.GridMoves`; a pointed sensor's dwell-centre turns
(:class:`PointingActions`) with its platform's moves are those of a
:class:`~infoacq.models.PointingMoves`. A :class:`Mover` is one robot of a decision and maps
its controls back to Stone Soup actions.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from stonesoup.movable.action.move_position_action import (
    MovePositionAction,
    NStepDirectionalGridActionGenerator,
)
from stonesoup.sensor.action.dwell_action import DwellActionsGenerator
from stonesoup.types.array import StateVector

from ..._validate import FloatArray
from ...errors import ModelError
from ...models.angles import wrap_angle
from ...models.grid_moves import GridMoves, PointingMoves
from ._memo import remember

__all__ = [
    "TURN_DIGITS",
    "TURN_TOLERANCE",
    "MovementActions",
    "Mover",
    "PointingActions",
    "grid_moves",
    "pointing_moves",
]


#: The motion models of recent move sets, by their kind, shape and bytes (kept alive: the
#: planners remember reachable sets per motion model only while it lives). Bounded; the
#: oldest goes first.
_GRID_MOVES: dict[tuple[Any, ...], Any] = {}
_GRID_MOVES_SIZE = 16


def grid_moves(moves: FloatArray) -> GridMoves:
    """The :class:`~infoacq.models.GridMoves` of ``(m, 2)`` displacements, one object per
    move set."""
    moves = np.ascontiguousarray(moves, dtype=np.float64) + 0.0  # -0.0 -> 0.0
    key = ("grid", moves.shape, moves.tobytes())
    return remember(_GRID_MOVES, _GRID_MOVES_SIZE, key, lambda: GridMoves(moves))


def pointing_moves(moves: FloatArray, turns: FloatArray) -> PointingMoves:
    """The :class:`~infoacq.models.PointingMoves` of ``(m, 2)`` displacements and ``(t,)``
    turns, one object per move and turn set (as :func:`grid_moves`)."""
    moves = np.ascontiguousarray(moves, dtype=np.float64) + 0.0
    turns = np.ascontiguousarray(turns, dtype=np.float64) + 0.0
    key = ("pointing", moves.shape, moves.tobytes(), turns.shape, turns.tobytes())
    return remember(_GRID_MOVES, _GRID_MOVES_SIZE, key, lambda: PointingMoves(moves, turns))


class MovementActions(Sequence[Any]):
    """A moving actionable's movement actions at one timestamp, in its generator's order.

    ``targets`` holds every action's target value (``(m, d)``, the generator's state
    coordinates) and ``actions[i]`` is the ``i``-th Stone Soup action. For Stone Soup's
    ``NStepDirectionalGridActionGenerator`` the targets are computed from the generator's
    properties, with Stone Soup's arithmetic, and an action is made only when asked for (a
    decision needs one of the nine; making all of them costs more than planning a step);
    for any other generator every action is made by iterating it.
    """

    def __init__(
        self, targets: FloatArray, make: Callable[[int], Any], made: Sequence[Any] = ()
    ) -> None:
        self.targets = targets
        self._make = make
        self._made: dict[int, Any] = dict(enumerate(made))

    @classmethod
    def of(cls, generator: Any) -> MovementActions:
        """The actions of ``generator`` (see the class)."""
        if type(generator) is NStepDirectionalGridActionGenerator:
            return cls._grid(generator)
        actions = list(generator)
        targets = np.array(
            [np.asarray(a.target_value, dtype=np.float64).ravel() for a in actions],
            dtype=np.float64,
        )
        return cls(targets, actions.__getitem__, actions)

    @classmethod
    def _grid(cls, generator: Any) -> MovementActions:
        """``NStepDirectionalGridActionGenerator.__iter__`` without making the actions: stay,
        then every non-zero step ``±j · step_size · resolution`` (``j ≤ n_steps``) along each
        mapped dimension whose target lies within ``action_space``."""
        current = generator.current_value
        here = np.asarray(current, dtype=np.float64).ravel()
        reach = generator.n_steps * generator.step_size * generator.resolution
        deltas = np.linspace(-1 * reach, reach, 2 * generator.n_steps + 1)
        mapping = list(generator.action_mapping)
        space = generator.action_space
        steps: list[tuple[int, float] | None] = [None]
        targets = [here]
        for dim in generator.action_mapping:
            for n in deltas:
                if n == 0:
                    continue
                value = np.zeros(len(here))
                value[dim] += n
                target = here + value
                inside = space is None or (
                    np.all(target[mapping] >= space[:, 0])
                    and np.all(target[mapping] <= space[:, 1])
                )
                if inside:
                    steps.append((dim, n))
                    targets.append(target)

        def make(i: int) -> Any:  # from the position the targets were computed at
            step = steps[i]
            if step is None:
                target_value = current
            else:
                value = StateVector(np.zeros(len(current)))
                value[step[0]] += step[1]
                target_value = current + value
            return MovePositionAction(
                generator=generator, end_time=generator.end_time, target_value=target_value
            )

        return cls(np.array(targets, dtype=np.float64), make)

    def __len__(self) -> int:
        return int(self.targets.shape[0])

    def __getitem__(self, index: Any) -> Any:
        if isinstance(index, slice):
            return [self[i] for i in range(len(self))[index]]
        i = range(len(self))[int(index)]
        action = self._made.get(i)
        if action is None:
            action = self._made.setdefault(i, self._make(i))
        return action

    def __iter__(self) -> Iterator[Any]:
        return (self[i] for i in range(len(self)))


#: Two dwell-centre targets whose turns differ by at most this (radians, modulo 2π) reach
#: the same dwell centre.
TURN_TOLERANCE = 1e-9
#: Turns are rounded to this many decimals (radians).
TURN_DIGITS = 12


class PointingActions(Sequence[Any]):
    """A pointing sensor's dwell-centre actions at one timestamp, one per distinct turn.

    ``turns[j]`` is the turn of the ``j``-th action (its target minus the current dwell
    centre, in ``(−π, π]``) and ``actions[j]`` the first of the generator's actions that
    turns so: a ``DwellActionsGenerator`` that can turn a whole revolution offers the same
    final dwell centre as several targets (``θ``, ``θ ± 2π``); they are one control.
    """

    def __init__(self, turns: FloatArray, actions: Sequence[Any]) -> None:
        self.turns = turns
        self._actions = list(actions)

    @classmethod
    def of(cls, generator: Any) -> PointingActions:
        """The distinct turns of ``generator``'s actions, in its order; of the actions with
        the same turn, the one that rotates least (``|target − current|``) on the way."""
        current = float(generator.initial_value)
        turns: list[float] = []
        actions: list[Any] = []
        for action in generator:
            target = float(action.target_value)
            # rounded, so that the same turns (up to round-off in the generator's sums) from
            # another dwell centre are the same controls: the next decision re-poses its plan
            turn = float(wrap_angle(round(float(wrap_angle(target - current)), TURN_DIGITS)))
            same = [
                i for i, t in enumerate(turns) if abs(float(wrap_angle(turn - t))) <= TURN_TOLERANCE
            ]
            if not same:
                turns.append(turn)
                actions.append(action)
            elif abs(target - current) < abs(float(actions[same[0]].target_value) - current):
                actions[same[0]] = action
        return cls(np.array(turns, dtype=np.float64), actions)

    def __len__(self) -> int:
        return len(self._actions)

    def __getitem__(self, index: Any) -> Any:
        return self._actions[index]

    def __iter__(self) -> Iterator[Any]:
        return iter(self._actions)


@dataclass(frozen=True, eq=False)
class Mover:
    """One robot of a decision: a moving platform, a pointing sensor, or a moving platform
    with the pointing sensor it carries.

    Attributes:
        actionable: the platform, or the sensor when no platform moves it: it names the robot
            in a team (its ``id``) and keys ``sensor_models``.
        moves: the platform's :class:`MovementActions` (None: it stays).
        pointer: the sensor whose dwell centre turns (None: no sensor is pointed).
        turns: the pointer's :class:`PointingActions`.
    """

    actionable: Any
    moves: MovementActions | None = None
    pointer: Any = None
    turns: PointingActions | None = None

    def acting(self, robot: Any, control: int) -> dict[Any, Any]:
        """``{actionable: action}`` of the robot's control ``control`` (of ``robot``, its
        :class:`~infoacq.models.GridMoves` or :class:`~infoacq.models.PointingMoves`)."""
        if self.turns is None:
            assert self.moves is not None
            return {self.actionable: self.moves[int(control)]}
        i, j = robot.move_and_turn(control)
        out = {} if self.moves is None else {self.actionable: self.moves[i]}
        out[self.pointer] = self.turns[j]
        return out


def _generators_by_kind(actionable: Any, generators: Any) -> dict[str, Any]:
    """The actionable's one position generator and/or one dwell-centre generator, by kind
    (``"position"``, ``"dwell_centre"``); refuses other kinds and several of a kind."""
    found: dict[str, Any] = {}
    for g in generators:
        kind = str(getattr(g, "attribute", None))
        pointing = kind == "dwell_centre" and isinstance(g, DwellActionsGenerator)
        if (kind != "position" and not pointing) or kind in found:
            raise ModelError(
                "InfoacqSensorManager moves platforms (one position action generator, e.g."
                " NStepDirectionalGridMovable) and points sensors (one dwell-centre generator,"
                " e.g. RadarRotatingBearingRange); got a"
                f" {type(g).__name__} of {kind!r} on {type(actionable).__name__}"
            )
        found[kind] = g
    return found


def _name(actionable: Any) -> str:
    """The team name of a moving actionable: its ``id`` (Stone Soup platforms have one)."""
    name = getattr(actionable, "id", None)
    if not isinstance(name, str) or not name:
        raise ModelError(
            f"InfoacqSensorManager names each of several robots by its id (Stone Soup platforms"
            f" have one, sensors do not), and this {type(actionable).__name__} has none; move"
            " or carry it by a platform with an id (Platform(id=...))"
        )
    return name


def _team_order(movers: list[Mover]) -> list[Mover]:
    """Several movers sorted by name (the team's robot order), refusing a name used twice."""
    named = sorted(((_name(m.actionable), m) for m in movers), key=lambda item: item[0])
    for (first, _), (second, _) in itertools.pairwise(named):
        if first == second:
            raise ModelError(
                f"two moving platforms have the id {first!r}; give each its own (Platform(id=...))"
            )
    return [mover for _, mover in named]
