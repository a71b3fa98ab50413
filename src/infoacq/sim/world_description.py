"""The world the figures draw besides the paths: clouds, obstacles and robots.

A study writes a scenario's :class:`WorldDescription` (:meth:`WorldDescription.of_scenario`,
from the models :mod:`infoacq.sim.world` builds) into its results' attributes with
:meth:`~WorldDescription.to_attrs`; the figures read it back with
:meth:`~WorldDescription.from_attrs`, which also reads what earlier versions wrote.
"""

from __future__ import annotations

import contextlib
import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._validate import implements
from ..errors import ConfigError, ModelError
from ..models.obstacle_map import ObstacleMap
from ..models.robot import heading_index
from ..models.sensor_view import HasView
from ..models.team import members
from .config.scenario import Scenario
from .world.models import obstacle_map, regions, robot_model, sensor_model

__all__ = ["RobotDescription", "SensorView", "WorldDescription"]


@dataclass(frozen=True)
class SensorView:
    """A field of view narrower than all round: a wedge of the range annulus
    ``min_range..max_range``, ``field_of_view`` degrees wide, centred on the heading."""

    field_of_view: float
    max_range: float
    min_range: float = 0.0

    def __post_init__(self) -> None:
        values = tuple(float(v) for v in (self.field_of_view, self.max_range, self.min_range))
        if not 0.0 < values[0] < 360.0:
            raise ModelError(
                f"a sensor view's field of view must lie in (0, 360) degrees (an all-round"
                f" sensor has none); got {self.field_of_view!r}"
            )
        for name, value in zip(("field_of_view", "max_range", "min_range"), values, strict=True):
            object.__setattr__(self, name, value)

    def to_list(self) -> list[float]:
        """``[field of view, max range, min range]``."""
        return [self.field_of_view, self.max_range, self.min_range]


@dataclass(frozen=True)
class RobotDescription:
    """One robot as the figures draw it.

    Attributes:
        name: its name (a team's robots are labelled with it).
        offset: the index of its first state component in the (team's) robot state.
        heading: the index of its heading within its own state, or None without one.
        view: its sensor's field of view, or None when the sensor sees all round.
    """

    name: str = "robot"
    offset: int = 0
    heading: int | None = None
    view: SensorView | None = None


@dataclass(frozen=True, eq=False)
class WorldDescription:
    """What the figures draw besides the paths: clouds, obstacles and robots.

    A study writes it into the results' attributes with :meth:`to_attrs`; the figures read
    it back with :meth:`from_attrs`, which also reads what earlier versions wrote. Two
    descriptions are equal when their attributes are.

    Attributes:
        regions: the clouds, each as its region's ``to_dict()`` (``{"shape": "rectangle",
            "lower", "upper"}`` or ``{"shape": "disc", "center", "radius"}``).
        obstacles: the obstacle map (the empty map without obstacles).
        robots: the robots, one unless ``team``.
        team: whether the robot is a team (:class:`~infoacq.models.team.TeamRobot`), even
            of one robot; a single robot (``team`` false) has offset 0, and its name is not
            recorded.
    """

    regions: tuple[dict[str, Any], ...] = ()
    obstacles: ObstacleMap = field(default_factory=ObstacleMap)
    robots: tuple[RobotDescription, ...] = (RobotDescription(),)
    team: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "regions", tuple(dict(r) for r in self.regions))
        object.__setattr__(self, "robots", tuple(self.robots))
        if not self.robots:
            raise ModelError("a world description needs at least one robot")
        if not self.team and (len(self.robots) != 1 or self.robots[0].offset != 0):
            raise ModelError(
                "a world description of a single robot (team=False) has one robot, at offset 0;"
                f" got {len(self.robots)} robots; pass team=True for a team"
            )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, WorldDescription):
            return NotImplemented
        return self.to_attrs() == other.to_attrs()

    __hash__ = None  # type: ignore[assignment]

    @classmethod
    def of_scenario(cls, scenario: Any) -> WorldDescription:
        """The world of ``scenario``, a :class:`~infoacq.sim.config.scenario.Scenario`: its
        clouds, obstacles, robots and their sensors' views (of another object, the empty
        world of one robot)."""
        if not isinstance(scenario, Scenario):
            return cls()
        found = tuple(regions(scenario).to_list())
        obstacles = obstacle_map(scenario)
        robot: Any = robot_model(scenario)
        if len(members(robot)) > 1:  # one robot is described without a name or offset
            sensor: Any = sensor_model(scenario, robot)
            robots = tuple(
                RobotDescription(name, int(sl.start), heading_index(member), _view_of(own))
                for name, member, sl, own in zip(
                    robot.names, robot.robots, robot.state_slices, sensor.sensors, strict=True
                )
            )
            return cls(found, obstacles, robots, team=True)
        view = _view_of(sensor_model(scenario))
        return cls(found, obstacles, (RobotDescription(heading=heading_index(robot), view=view),))

    def to_attrs(self) -> dict[str, Any]:
        """The description as dataset attributes (netCDF-safe: strings and numbers).

        ``regions_json`` (the clouds, a JSON list), ``map_json`` (the obstacles'
        :meth:`~infoacq.models.obstacle_map.ObstacleMap.to_dict`, only with obstacles); for a team
        ``team_json``, a JSON list of each robot's ``name``, ``offset``, ``heading`` and
        ``view`` (``[field of view, max range, min range]``, or null); for a single robot
        ``robot_heading_index`` (only with a heading) and ``sensor_field_of_view``,
        ``sensor_max_range``, ``sensor_min_range`` (only with a view).
        """
        attrs: dict[str, Any] = {"regions_json": json.dumps(list(self.regions))}
        if not self.obstacles.is_empty:
            attrs["map_json"] = json.dumps(self.obstacles.to_dict())
        if self.team:
            robots = [
                {
                    "name": r.name,
                    "offset": r.offset,
                    "heading": r.heading,
                    "view": None if r.view is None else r.view.to_list(),
                }
                for r in self.robots
            ]
            attrs["team_json"] = json.dumps(robots)
            return attrs
        (robot,) = self.robots
        if robot.heading is not None:
            attrs["robot_heading_index"] = int(robot.heading)
        if robot.view is not None:
            attrs.update(zip(_VIEW_ATTRS, robot.view.to_list(), strict=True))
        return attrs

    @classmethod
    def from_attrs(cls, attrs: Mapping[str, Any]) -> WorldDescription:
        """The description in dataset attributes: those of :meth:`to_attrs`, or of an
        earlier version (since 0.1.0: without a map, a heading, a view or a team; a
        ``team_json`` whose robots have no ``view``). What cannot be read is left out.

        Raises:
            ConfigError: ``team_json`` is not a list of robots.
        """
        regions = _json(attrs.get("regions_json"))
        if not isinstance(regions, list):
            regions = []
        found = tuple(r for r in regions if isinstance(r, dict))
        obstacles = ObstacleMap()
        text = attrs.get("map_json")
        if text:
            with contextlib.suppress(TypeError, json.JSONDecodeError, ModelError):
                obstacles = ObstacleMap.from_dict(json.loads(text))
        team = attrs.get("team_json")
        if team is not None:
            return cls(found, obstacles, _team_robots(team), team=True)
        heading = attrs.get("robot_heading_index")
        index = None if heading is None else int(np.asarray(heading).ravel()[0])
        view = _view(attrs.get(k) for k in _VIEW_ATTRS)
        return cls(found, obstacles, (RobotDescription(heading=index, view=view),))


#: The attributes of a single robot's view, in :meth:`SensorView.to_list`'s order.
_VIEW_ATTRS = ("sensor_field_of_view", "sensor_max_range", "sensor_min_range")


def _view_of(sensor: Any) -> SensorView | None:
    """The field of view of a sensor that sees less than all round, else None."""
    view = sensor.view if implements(sensor, HasView) else None
    if view is None or view.all_round:
        return None
    return SensorView(view.field_of_view, view.max_range, view.min_range)


def _json(text: Any) -> Any:
    """``text`` parsed as JSON (None if it is not JSON)."""
    try:
        return json.loads(text)
    except (TypeError, json.JSONDecodeError):
        return None


def _view(values: Any) -> SensorView | None:
    """The view ``(field of view, max range, min range)`` (a missing min range is 0) as
    written; None when there is none, it sees all round or it cannot be read."""
    try:
        fov, far, near = [None if v is None else np.asarray(v).ravel() for v in values]
        if fov is None or far is None:
            return None
        return SensorView(float(fov[0]), float(far[0]), 0.0 if near is None else float(near[0]))
    except (TypeError, ValueError, IndexError, ModelError):
        return None


def _team_robots(text: Any) -> tuple[RobotDescription, ...]:
    """The robots of a ``team_json`` attribute."""
    robots = _json(text)
    try:
        if not isinstance(robots, list) or not robots:
            raise TypeError
        return tuple(
            RobotDescription(
                str(r["name"]),
                int(r["offset"]),
                None if r["heading"] is None else int(r["heading"]),
                None if r.get("view") is None else _view(r["view"]),
            )
            for r in robots
        )
    except (TypeError, KeyError, ValueError, AttributeError):
        raise ConfigError(
            f"the results' team_json attribute is not a list of robots (name, offset,"
            f" heading, view): {str(text)[:80]!r}"
        ) from None
