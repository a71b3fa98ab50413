"""The world a study's figures draw: one typed description, written into the results'
attributes and read back, also from what earlier versions wrote."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle, Wedge
from matplotlib.quiver import Quiver

from infoacq.errors import ConfigError, ModelError
from infoacq.models.obstacle_map import ObstacleMap
from infoacq.plots import plot_trajectory
from infoacq.sim.dataset import (
    RobotDescription,
    SensorView,
    WorldDescription,
    assemble_dataset,
)
from infoacq.sim.scenario import builtin_scenario, builtin_scenario_names
from infoacq.sim.store import load_results, write_dataset
from infoacq.sim.world import regions

#: The attributes (but the scenario text) of two results files written by earlier
#: versions: a 0.1.0 study of scenarios/small.toml (clouds only), and a team study written
#: before team_json held each robot's view (two SE(2) robots, a cloud, an obstacle).
OLD = json.loads((Path(__file__).parents[1] / "data" / "old-results-attrs.json").read_text())

TEAM = WorldDescription(
    regions=(
        {"shape": "rectangle", "lower": [0.0, -1.0], "upper": [2.0, 1.0]},
        {"shape": "disc", "center": [5.0, 5.0], "radius": 1.5},
    ),
    obstacles=ObstacleMap(
        polygons=([[0.0, 0.0], [1.0, 0.0], [0.5, 1.0]],),
        grid=np.eye(3, dtype=bool),
        resolution=0.5,
        origin=(-2.0, -2.0),
    ),
    robots=(
        RobotDescription("alpha", 0, 2, SensorView(90.0, 6.0, 0.5)),
        RobotDescription("beta", 3, 2, None),
        RobotDescription("gamma", 6, None, SensorView(120.0, 10.0)),
    ),
    team=True,
)
ONE = WorldDescription(robots=(RobotDescription(heading=2, view=SensorView(90.0, 15.0, 0.5)),))


def _study(world: WorldDescription | None = None, attrs: dict | None = None, n_x: int = 3):
    """A one-run study of two policies whose robot has ``n_x`` state components."""
    T = 3
    arrays = {}
    for i, p in enumerate(("greedy", "rvi")):
        robot = np.zeros((T + 1, n_x))
        robot[:, 0] = np.arange(T + 1) + i
        arrays[f"{p}/robot"] = robot
        arrays[f"{p}/target"] = np.tile([3.0, 3.0, 0.0, 0.0], (T + 1, 1, 1))  # one target
    given = dict(attrs or {}) | ({} if world is None else world.to_attrs())
    return assemble_dataset([arrays], ("greedy", "rvi"), given)


# --------------------------------------------------------------------------- round trips


@pytest.mark.parametrize("world", [TEAM, ONE, WorldDescription()], ids=["team", "one", "empty"])
def test_a_description_survives_its_attributes_and_a_results_file(
    world: WorldDescription, tmp_path: Path
) -> None:
    attrs = world.to_attrs()
    assert WorldDescription.from_attrs(attrs) == world
    assert WorldDescription.from_attrs(attrs).to_attrs() == attrs
    write_dataset(_study(world, n_x=9), tmp_path / "results.nc")
    loaded = load_results(tmp_path)  # numbers come back as numpy scalars and arrays
    back = WorldDescription.from_attrs(loaded.attrs)
    assert back == world
    assert back.robots == world.robots
    assert back.regions == world.regions
    assert back.obstacles.to_dict() == world.obstacles.to_dict()


def test_every_shipped_scenario_describes_its_world_and_reads_it_back() -> None:
    for name in builtin_scenario_names():
        scenario = builtin_scenario(name)
        world = WorldDescription.of_scenario(scenario)
        assert WorldDescription.from_attrs(world.to_attrs()) == world, name
        assert world.team == (len(scenario.robots) > 1), name
        assert world.regions == tuple(regions(scenario).to_list()), name
    office = WorldDescription.of_scenario(builtin_scenario("office-se2"))
    assert office.robots == (RobotDescription(heading=2, view=SensorView(90.0, 15.0, 0.5)),)
    assert not office.obstacles.is_empty


def test_the_attributes_are_those_the_figures_and_users_read() -> None:
    attrs = TEAM.to_attrs()
    assert set(attrs) == {"regions_json", "map_json", "team_json"}
    assert json.loads(attrs["team_json"])[0] == {
        "name": "alpha",
        "offset": 0,
        "heading": 2,
        "view": [90.0, 6.0, 0.5],
    }
    assert ONE.to_attrs() == {
        "regions_json": "[]",
        "robot_heading_index": 2,
        "sensor_field_of_view": 90.0,
        "sensor_max_range": 15.0,
        "sensor_min_range": 0.5,
    }
    assert WorldDescription().to_attrs() == {"regions_json": "[]"}  # no map, heading, view


def test_a_description_is_validated_at_construction() -> None:
    with pytest.raises(ModelError, match="field of view"):
        SensorView(360.0, 5.0)
    with pytest.raises(ModelError, match="field of view"):
        SensorView(0.0, 5.0)
    with pytest.raises(ModelError, match="team=True"):
        WorldDescription(robots=(RobotDescription("a"), RobotDescription("b", 3)))
    with pytest.raises(ModelError, match="at least one robot"):
        WorldDescription(robots=(), team=True)


# --------------------------------------------------------------------------- earlier versions


def test_a_0_1_0_results_file_reads_as_one_robot_among_its_clouds() -> None:
    world = WorldDescription.from_attrs(OLD["0.1.0"])
    assert world == WorldDescription(
        regions=({"shape": "rectangle", "lower": [8.0, -20.0], "upper": [40.0, 5.0]},)
    )
    assert world.robots == (RobotDescription("robot", 0, None, None),)
    assert world.obstacles.is_empty and not world.team


def test_a_team_written_before_team_json_held_views_reads_without_views() -> None:
    world = WorldDescription.from_attrs(OLD["team-without-views"])
    assert world.team
    assert world.robots == (RobotDescription("alpha", 0, 2), RobotDescription("beta", 3, 2))
    assert world.obstacles.polygons[0].shape == (3, 2)
    assert world.regions[0]["shape"] == "rectangle"


def test_what_cannot_be_read_is_left_out() -> None:
    assert WorldDescription.from_attrs({}) == WorldDescription()
    bad = {"regions_json": "not json", "map_json": "{", "sensor_field_of_view": "wide"}
    assert WorldDescription.from_attrs(bad) == WorldDescription()
    assert WorldDescription.from_attrs({"regions_json": '{"shape": "disc"}'}).regions == ()
    # An all-round view is no view; a missing min range is 0.
    all_round = {"sensor_field_of_view": 360.0, "sensor_max_range": 5.0}
    assert WorldDescription.from_attrs(all_round).robots[0].view is None
    narrow = {"sensor_field_of_view": 90.0, "sensor_max_range": 5.0}
    assert WorldDescription.from_attrs(narrow).robots[0].view == SensorView(90.0, 5.0, 0.0)
    with pytest.raises(ConfigError, match="team_json"):
        WorldDescription.from_attrs({"team_json": '[{"name": "a"}]'})
    with pytest.raises(ConfigError, match="team_json"):
        WorldDescription.from_attrs({"team_json": "[]"})


# --------------------------------------------------------------------------- the figures


def _trajectory(ds) -> Figure:
    fig = Figure()
    plot_trajectory(fig.add_subplot(), ds, run=0)
    return fig


def test_the_trajectory_panel_draws_a_0_1_0_study_and_an_old_team() -> None:
    ax = _trajectory(_study(attrs=OLD["0.1.0"], n_x=4)).axes[0]
    clouds = [p for p in ax.patches if isinstance(p, Rectangle) and p.get_label() == "cloud"]
    assert len(clouds) == 1 and clouds[0].get_xy() == (8.0, -20.0)
    assert not [c for c in ax.collections if isinstance(c, Quiver)]
    ax = _trajectory(_study(attrs=OLD["team-without-views"], n_x=6)).axes[0]
    arrows = [c for c in ax.collections if isinstance(c, Quiver)]
    assert len(arrows) == 2 * 2  # two robots of each of the two policies have a heading
    assert not [p for p in ax.patches if isinstance(p, Wedge)]  # no view was recorded
    assert [t.get_text() for t in ax.texts] == ["alpha", "beta"]
    assert any(type(p).__name__ == "Polygon" for p in ax.patches)  # the obstacle


def test_the_trajectory_panel_draws_each_view_of_a_robot_with_a_heading() -> None:
    ax = _trajectory(_study(TEAM, n_x=9)).axes[0]
    wedges = [p for p in ax.patches if isinstance(p, Wedge)]
    # alpha only (beta has no view, gamma no heading): the shared start and each path's end
    assert len(wedges) == 1 + 2
    assert {(w.r, w.width) for w in wedges} == {(6.0, 5.5)}
    assert len(ax.get_images()) == 1  # the grid
