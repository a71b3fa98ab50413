"""Robots that move on a grid, for Stone Soup's movable platforms and pointed sensors.

:class:`GridMoves` translates by one of a set of displacements (a platform's grid moves);
:class:`PointingMoves` also turns a sensor's heading (a rotating radar's dwell centre). The
Stone Soup sensor manager (:mod:`infoacq.interop.stonesoup`) plans with them; they import
nothing of Stone Soup.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar, cast

import numpy as np

from .._validate import ArrayValueEquality, FloatArray, as_float_array
from ..errors import ModelError
from .angles import wrap_angle
from .robot import IntArray
from .se2_robot import pose_metric_coordinates

__all__ = ["GridMoves", "PointingMoves"]


@dataclass(frozen=True, eq=False)
class GridMoves(ArrayValueEquality):
    """A robot whose state is its planar position and whose controls are translations.

    ``x' = x + u`` for each of the ``m`` displacements ``u`` (e.g. a Stone Soup
    ``NStepDirectionalGridMovable``'s moves); the :class:`~infoacq.models.MotionModel` the
    sensor manager plans with. Equal (and hashing equal) when the moves are, so that the
    planners' memory of reachable sets (keyed by the motion model) serves every decision
    with the same moves.

    Attributes:
        moves: ``(m, 2)`` distinct displacements.
    """

    moves: FloatArray

    def __post_init__(self) -> None:
        moves = as_float_array("moves", self.moves, ndim=2).copy()
        if moves.shape[1] != 2 or moves.shape[0] == 0:
            raise ModelError(f"moves must be (m, 2) with m >= 1; got {moves.shape}")
        if len(np.unique(moves, axis=0)) != len(moves):
            raise ModelError("moves must be distinct (each move is one control)")
        moves.setflags(write=False)
        object.__setattr__(self, "moves", moves)

    @property
    def controls(self) -> FloatArray:
        return self.moves

    @property
    def state_dim(self) -> int:
        return 2

    @property
    def heading_index(self) -> int | None:
        """No heading in the state."""
        return None

    @property
    def control_representatives(self) -> IntArray:
        return np.arange(len(self.moves), dtype=np.intp)

    def step(self, x: Any) -> FloatArray:
        x = np.asarray(x, dtype=np.float64)
        return x[..., None, :] + self.moves

    def distance(self, x1: Any, x2: Any) -> FloatArray:
        d = np.asarray(x1, dtype=np.float64) - np.asarray(x2, dtype=np.float64)
        return np.sqrt(np.sum(d * d, axis=-1))

    def position(self, x: Any) -> FloatArray:
        return np.asarray(x, dtype=np.float64)[..., :2]

    def metric_coordinates(self, x: Any) -> FloatArray:
        return np.asarray(x, dtype=np.float64)[..., :2]


@dataclass(frozen=True, eq=False)
class PointingMoves(ArrayValueEquality):
    """A robot that moves on a grid and points a sensor: state ``[p1, p2, θ]``.

    ``θ`` is the sensor's heading in the world frame (a Stone Soup rotating radar's
    ``yaw + dwell centre``), around which the sensor's field of view is centred (its
    ``robot_heading = 2``). Control ``c = i t + j`` moves by ``moves[i]`` and turns by
    ``turns[j]``: ``x' = (p + moves[i], wrap(θ + turns[j]))``. The distance ``d_X`` of RVI's
    δ-crossing test (Definition 1) is the Euclidean distance of ``[p1, p2, w cos θ,
    w sin θ]`` (``w = heading_weight`` metres per radian, for small turns), as for
    :class:`~infoacq.models.SE2Robot`.

    Attributes:
        moves: ``(m, 2)`` distinct displacements (``[[0, 0]]`` for a sensor that stays).
        turns: ``(t,)`` distinct turns in ``(−π, π]`` (radians; the library's convention,
            :func:`~infoacq.models.angles.wrap_angle`).
        heading_weight: ``w`` of ``d_X``, metres per radian (default 1).
    """

    moves: FloatArray
    turns: FloatArray
    heading_weight: float = 1.0

    def __post_init__(self) -> None:
        moves = GridMoves(self.moves).moves
        turns = as_float_array("turns", self.turns, ndim=1).copy()
        if turns.shape[0] == 0 or np.any((turns <= -math.pi) | (turns > math.pi)):
            raise ModelError(
                f"turns must be a non-empty (t,) array in (-pi, pi] (wrap them); got {turns}"
            )
        if len(np.unique(turns)) != len(turns):
            raise ModelError("turns must be distinct (each turn is one control)")
        weight = float(self.heading_weight)
        if not (math.isfinite(weight) and weight > 0):
            raise ModelError(f"heading_weight must be finite and > 0; got {self.heading_weight!r}")
        turns.setflags(write=False)
        steps = np.concatenate(
            [np.repeat(moves, len(turns), axis=0), np.tile(turns, len(moves))[:, None]], axis=1
        )
        steps.setflags(write=False)
        object.__setattr__(self, "moves", moves)
        object.__setattr__(self, "turns", turns)
        object.__setattr__(self, "heading_weight", weight)
        object.__setattr__(self, "_steps", steps)

    @property
    def controls(self) -> FloatArray:
        """``(m t, 3)`` rows ``[Δp1, Δp2, Δθ]``: control ``i t + j`` is move ``i``, turn ``j``."""
        return cast(FloatArray, self._steps)  # type: ignore[attr-defined]

    #: The state is ``[p1, p2, θ]``; a sensor's field of view turns with ``θ``.
    state_dim: ClassVar[int] = 3
    heading_index: ClassVar[int] = 2

    @property
    def control_representatives(self) -> IntArray:
        return np.arange(len(self.moves) * len(self.turns), dtype=np.intp)

    def move_and_turn(self, control: int) -> tuple[int, int]:
        """``(i, j)``: the move and the turn of control ``c = i t + j``."""
        i, j = divmod(int(control), len(self.turns))
        return i, j

    def step(self, x: Any) -> FloatArray:
        x = np.asarray(x, dtype=np.float64)
        out = x[..., None, :] + self.controls
        out[..., 2] = wrap_angle(out[..., 2])
        return out

    def distance(self, x1: Any, x2: Any) -> FloatArray:
        d = self.metric_coordinates(x1) - self.metric_coordinates(x2)
        return np.sqrt(np.sum(d * d, axis=-1))

    def position(self, x: Any) -> FloatArray:
        return np.asarray(x, dtype=np.float64)[..., :2]

    def metric_coordinates(self, x: Any) -> FloatArray:
        return pose_metric_coordinates(x, self.heading_weight)
