"""Shared Stone Soup objects of the interop tests: the start time and a grid platform."""

from __future__ import annotations

import datetime
from typing import Any

from stonesoup.movable.grid import NStepDirectionalGridMovable
from stonesoup.platform.base import FixedPlatform
from stonesoup.types.state import State

#: The timestamp every test's tracks and platforms start at.
START = datetime.datetime(2026, 1, 1)


def grid_platform(position: tuple[float, float], name: str | None = None) -> Any:
    """A platform at ``position`` moving on Stone Soup's grid (up to 2 steps of 1 m in the
    four directions: nine moves), with Stone Soup ``id`` ``name`` if given."""
    kwargs = {} if name is None else {"id": name}
    return FixedPlatform(
        movement_controller=NStepDirectionalGridMovable(
            states=[State([[position[0]], [position[1]]], timestamp=START)],
            position_mapping=(0, 1),
            n_steps=2,
            step_size=1,
            resolution=1.0,
        ),
        **kwargs,
    )
