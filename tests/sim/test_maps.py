"""Scenario maps: ``[map]`` grids and ``[[obstacles]]`` polygons from files, their checks,
the starts, and closed-loop episodes whose robot never crosses a wall."""

from __future__ import annotations

import itertools
import tomllib
from pathlib import Path

import numpy as np
import pytest

from infoacq.errors import ConfigError
from infoacq.models.obstacle_map import ObstacleMap
from infoacq.sim.episode import run_episode, run_streams
from infoacq.sim.scenario import builtin_scenario, load_scenario, scenario_from_dict
from infoacq.sim.world import build_world, initial_problem, obstacle_map, start_state

WALL = """
[[obstacles]]
vertices = [[3.0, -30.0], [3.5, -30.0], [3.5, 30.0], [3.0, 30.0]]
"""

SCENARIO = """
name = "wall"
[target]
y0 = [8.0, 0.0, 0.5, 0.0]
Sigma0 = 1.0
[robot]
start = [[0.0, 0.0]]
[sensor]
max_range = 30.0
[planner]
horizon = 2
[[policies]]
name = "greedy"
method = "greedy"
[[policies]]
name = "rvi"
method = "rvi"
[[policies]]
name = "search"
method = "rvi"
reacquire = true
search_horizon = 2
search_particles = 16
[study]
runs = 2
steps = 6
seed = 3
"""


def _write(tmp_path: Path, extra: str, name: str = "s.toml") -> Path:
    path = tmp_path / name
    path.write_text(SCENARIO + extra, encoding="utf-8")
    return path


def _assert_never_crosses(obstacles: ObstacleMap, robot_states: np.ndarray) -> None:
    for a, b in itertools.pairwise(robot_states[:, :2]):
        samples = a + np.linspace(0.0, 1.0, 201)[:, None] * (b - a)
        assert not obstacles.contains(samples).any(), (a, b)


def test_polygon_wall_blocks_the_robot_in_closed_loop(tmp_path: Path) -> None:
    """The target is behind a wall at x = 3; unconstrained the robot drives through it."""
    walled = load_scenario(_write(tmp_path, WALL))
    open_ = load_scenario(_write(tmp_path, "", "open.toml"))
    m = obstacle_map(walled)
    assert len(m) == 1
    crossed = False
    for policy in ("greedy", "rvi", "search"):
        for run in range(2):
            result = run_episode(walled, policy, run)
            _assert_never_crosses(m, result.robot)
            free = run_episode(open_, policy, run).robot
            crossed |= bool(np.any(free[:, 0] > 3.5))
    assert crossed, "the robot never wanted to cross: the wall would be untested"


def test_grid_map_file_relative_to_the_scenario(tmp_path: Path) -> None:
    import matplotlib.pyplot as plt

    grid = np.zeros((40, 40), dtype=bool)
    grid[:, 26:28] = True  # a wall at x in [3, 4] (resolution 0.5, origin -10)
    (tmp_path / "maps").mkdir()
    plt.imsave(tmp_path / "maps" / "wall.png", np.where(grid[::-1], 0.0, 1.0), cmap="gray")
    np.save(tmp_path / "maps" / "wall.npy", grid)
    for file in ("maps/wall.png", "maps/wall.npy"):
        text = f'[map]\nfile = "{file}"\nresolution = 0.5\norigin = [-10.0, -10.0]\n'
        scenario = load_scenario(_write(tmp_path, text))
        m = obstacle_map(scenario)
        assert np.array_equal(m.grid, grid) and m.resolution == 0.5
        assert m.contains([3.5, 0.0]) and not m.contains([2.9, 0.0])
        assert obstacle_map(scenario) is m  # read once, shared by the problems
        problem = initial_problem(scenario, "rvi", 0)
        assert problem.obstacles is m
        world = build_world(scenario)
        assert all(s.template.obstacles is m for s in world.setups.values())
        _assert_never_crosses(m, run_episode(scenario, "rvi", 0, world=world).robot)
    # the written configuration keeps the map; the default map is not written at all
    assert "map" in scenario.to_dict()
    plain = builtin_scenario("small").to_dict()
    assert "map" not in plain and "obstacles" not in plain


def test_random_start_is_resampled_outside_obstacles(tmp_path: Path) -> None:
    # a disc-like octagon covering most of the annulus's left half
    ring = [[float(np.cos(a) * 14 + 8), float(np.sin(a) * 14)] for a in np.linspace(0.6, 5.7, 8)]
    ring.append([8.0, 0.0])  # the centre vertex: a pie slice, non-convex
    text = (
        SCENARIO.replace("start = [[0.0, 0.0]]", "start = { around_target = true }")
        + f"[[obstacles]]\nvertices = {ring}\n"
    )
    scenario = scenario_from_dict(tomllib.loads(text))
    m = obstacle_map(scenario)
    starts = [start_state(scenario, i, run_streams(3, i).start) for i in range(40)]
    assert not m.contains(np.array(starts)[:, :2]).any()
    plain = scenario_from_dict(tomllib.loads(text.split("[[obstacles]]")[0]))
    first = [start_state(plain, i, run_streams(3, i).start) for i in range(40)]
    assert m.contains(np.array(first)[:, :2]).any()  # without resampling some would be inside


def test_scenario_without_map_is_unchanged() -> None:
    s = builtin_scenario("small")
    assert obstacle_map(s).is_empty
    assert initial_problem(s, "rvi", 0).obstacles.is_empty


@pytest.mark.parametrize(
    ("extra", "match"),
    [
        ('[map]\nfile = "missing.png"\n', r"map\.file: .*missing\.png.* does not exist"),
        ('[map]\nfile = "cube.npy"\n', r"map\.file: .*cube\.npy.*2-D"),
        ('[map]\nfile = "notes.txt"\n', r"map\.file: .*\.npy array or a \.png"),
        ('[map]\nfile = "g.npy"\nresolution = 0.0\n', r"map\.resolution: must be .*> 0"),
        ('[map]\nfile = "g.npy"\norigin = [0.0]\n', r"map\.origin"),
        ('[map]\nfile = "g.npy"\norigin = [nan, 0.0]\n', r"map\.origin\[0\]: must be a finite"),
        ('[map]\nfile = "nan.npy"\n', r"map\.file: .*NaN"),
        (
            "[[obstacles]]\nvertices = [[nan, 5], [1, 5], [1, 6]]\n",
            r"obstacles\[0\]\.vertices\[0\]\[0\]: must be a finite",
        ),
        ('[map]\nfile = "g.npy"\noccupied_threshold = 1.5\n', r"map\.occupied_threshold"),
        ('[map]\nfiel = "g.npy"\n', r"map\.fiel: unknown key"),
        ("[[obstacles]]\nvertices = [[0.0, 5.0], [1.0, 5.0]]\n", r"obstacles\[0\]\.vertices.*3"),
        (
            "[[obstacles]]\nvertices = [[0, 5], [1, 6], [1, 5], [0, 6]]\n",
            r"obstacles\[0\]\.vertices.*self-intersecting",
        ),
        ("[[obstacles]]\nvertices = [[0, 5], [1, 5, 2], [1, 6]]\n", r"obstacles\[0\]\.vertices"),
        ("[[obstacles]]\n", r"obstacles\[0\]\.vertices: required"),
        (
            "[[obstacles]]\nvertices = [[-1, -1], [1, -1], [1, 1], [-1, 1]]\n",
            r"robot\.start\[0\]: .*lies in an obstacle",
        ),
    ],
)
def test_bad_maps_are_one_line_config_errors(tmp_path: Path, extra: str, match: str) -> None:
    np.save(tmp_path / "cube.npy", np.zeros((2, 2, 2)))
    np.save(tmp_path / "g.npy", np.zeros((4, 4), dtype=bool))
    np.save(tmp_path / "nan.npy", np.full((4, 4), np.nan))
    with pytest.raises(ConfigError, match=match) as info:
        scenario = load_scenario(_write(tmp_path, extra))
        start_state(scenario, 0, run_streams(3, 0).start)
    assert "\n" not in str(info.value)


def test_huge_obstacle_coordinates_are_refused() -> None:
    text = SCENARIO + "[[obstacles]]\nvertices = [[1e200, 0.0], [2e200, 0.0], [1e200, 1e200]]\n"
    with pytest.raises(ConfigError, match=r"obstacles\[0\]\.vertices"):
        scenario_from_dict(tomllib.loads(text))
