"""``[robot]`` of a registered robot type: its keys are the class's declared fields (with the
file's unit declared on the key), its start states the class's forms."""

from __future__ import annotations

import copy
import math
import pickle
import tomllib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import xarray as xr

from infoacq.cli import main
from infoacq.errors import ConfigError
from infoacq.models import SE2Robot, SpeedHeadingRobot
from infoacq.models._config import FROM_SCENARIO, config_key
from infoacq.models.registry import ROBOTS
from infoacq.sim.config.schema import iter_keys
from infoacq.sim.scenario import RobotConfig, Scenario, scenario_from_dict
from infoacq.sim.world import regions, robot_model, start_state

MINIMAL: dict[str, Any] = {"target": {"y0": [0.0, 0.0, 1.0, 0.0]}}


def _with_robot(robot: dict[str, Any], **extra: Any) -> dict[str, Any]:
    d = copy.deepcopy(MINIMAL)
    d["robot"] = robot
    d.update(extra)
    return d


def test_the_default_section_is_the_speed_heading_robot() -> None:
    config = RobotConfig()
    assert config.type == "speed_heading" and type(config).model_class is SpeedHeadingRobot
    assert config.headings == (0.0, 90.0, 180.0, -90.0)  # degrees in the file
    robot = robot_model(scenario_from_dict(MINIMAL))
    assert robot.headings == SpeedHeadingRobot().headings  # radians in the model
    assert RobotConfig(type="se2").type == "se2"
    with pytest.raises(ConfigError, match=r"^robot\.type: this section configures"):
        type(config)(type="se2")


def test_an_se2_scenario_has_its_keys_in_degrees_and_the_model_in_radians() -> None:
    s = scenario_from_dict(
        _with_robot({"type": "se2", "turn_rates": [-90.0, 0.0, 45.0], "heading_weight": 2.0})
    )
    assert s.to_dict()["robot"] == {
        "speeds": [0.0, 1.0, 2.0],
        "turn_rates": [-90.0, 0.0, 45.0],
        "heading_weight": 2.0,
        "slowdown": 0.5,
        "path_samples": 5,
        "start": {
            "around_target": True,
            "min_distance": 5.0,
            "max_distance": 15.0,
            "outside_clouds": True,
        },
        "type": "se2",
    }
    robot = robot_model(s)
    assert isinstance(robot, SE2Robot)
    assert robot.turn_rates == (math.radians(-90.0), 0.0, math.radians(45.0))
    assert robot.heading_weight == 2.0 and robot.tau == s.targets[0].tau
    # The defaults are written in degrees (not 59.99999999999999).
    default = scenario_from_dict(_with_robot({"type": "se2"}))
    assert default.robots[0].turn_rates == (-60.0, -30.0, 0.0, 30.0, 60.0)
    assert robot_model(default).turn_rates == SE2Robot().turn_rates


def test_an_se2_scenario_round_trips(tmp_path: Path) -> None:
    s = scenario_from_dict(
        _with_robot(
            {"type": "se2", "speeds": [-1.0, 1.5], "start": [[1.0, 2.0, 30.0], [3.0, 4.0]]},
            clouds=[{"center": [3.0, 4.0], "radius": 1.0}],
        )
    )
    assert scenario_from_dict(s.to_dict()) == s
    assert scenario_from_dict(tomllib.loads(s.to_toml())) == s
    assert pickle.loads(pickle.dumps(s)) == s
    assert pickle.loads(pickle.dumps(s.robot)) == s.robot
    np.testing.assert_allclose(
        start_state(s, 0, np.random.default_rng(0)), [1.0, 2.0, math.radians(30.0)]
    )
    np.testing.assert_array_equal(start_state(s, 1, np.random.default_rng(0)), [3.0, 4.0, 0.0])
    assert robot_model(s).slow_regions == regions(s)


def test_a_random_se2_start_faces_the_target() -> None:
    s = scenario_from_dict(_with_robot({"type": "se2"}))
    for run in range(5):
        x0 = start_state(s, run, np.random.default_rng(run))
        assert x0.shape == (3,)
        to_target = np.array(s.targets[0].y0[:2]) - x0[:2]
        assert 5.0 <= np.linalg.norm(to_target) <= 15.0
        assert math.atan2(to_target[1], to_target[0]) == pytest.approx(x0[2])
    # The speed-heading robot starts at rest at the same draw.
    p = start_state(scenario_from_dict(MINIMAL), 0, np.random.default_rng(0))
    np.testing.assert_array_equal(p[:2], start_state(s, 0, np.random.default_rng(0))[:2])
    np.testing.assert_array_equal(p[2:], [0.0, 0.0])


def test_every_robot_types_keys_are_listed() -> None:
    paths = {i.path: i.doc for i in iter_keys(Scenario)}
    assert {"robot.turn_rates", "robot.heading_weight", "robot.path_samples"} <= set(paths)
    assert paths["robot.turn_rates"].startswith("type 'se2': ")
    assert paths["robot.headings"].startswith("type 'speed_heading': ")
    assert not paths["robot.start"].startswith("type")  # every type has it


@pytest.mark.parametrize(
    ("robot", "message"),
    [
        ({"type": "se2", "headings": [0.0]}, r"^robot\.headings: unknown key"),
        ({"type": "se2", "turn_rate": [0.0]}, r"^robot\.turn_rate: unknown key \(did you mean"),
        ({"turn_rates": [0.0]}, r"^robot\.turn_rates: unknown key"),
        ({"type": "unicycle"}, r"^robot\.type: must be one of 'speed_heading', 'se2'"),
        (
            {"type": "se2", "start": [[1.0, 2.0, 3.0, 4.0]]},
            r"^robot\.start\[0\]: must be \[p1, p2\] or \[p1, p2, θ in degrees\]; got 4 entries$",
        ),
        (
            {"start": [[1.0, 2.0, 3.0]]},
            r"^robot\.start\[0\]: must be \[p1, p2\] or \[p1, p2, v1, v2\]; got 3 entries$",
        ),
        (
            {"type": "se2", "speeds": [0.0], "turn_rates": [0.0]},
            r"^robot\.speeds: must hold a non-zero speed or robot\.turn_rates a non-zero",
        ),
        ({"type": "se2", "heading_weight": 0.0}, r"^robot\.heading_weight: must be finite and > 0"),
        ({"type": "se2", "path_samples": 1}, r"^robot\.path_samples: must be >= 2"),
        ({"type": "se2", "turn_rates": [800.0]}, r"^robot\.turn_rates: must turn by at most 720°"),
        ({"type": "se2", "speeds": [1e308]}, r"^robot\.speeds: "),
    ],
)
def test_bad_robot_keys_are_one_line_errors(robot: dict[str, Any], message: str) -> None:
    with pytest.raises(ConfigError, match=message) as info:
        scenario_from_dict(_with_robot(robot))
    assert "\n" not in str(info.value)


@dataclass(frozen=True)
class CompassRobot(SpeedHeadingRobot):
    """A test double: the paper's robot with a key in degrees declared on a new field."""

    drift: float = config_key(math.pi / 4, unit="degrees", kind="float", doc="a drift angle")


@pytest.fixture
def compass() -> Iterator[type[CompassRobot]]:
    saved = dict(ROBOTS)
    ROBOTS["compass"] = CompassRobot
    yield CompassRobot
    ROBOTS.clear()
    ROBOTS.update(saved)


def test_a_registered_robot_gets_its_declared_keys_and_units(compass: Any) -> None:
    s = scenario_from_dict(_with_robot({"type": "compass", "drift": 90.0}))
    assert s.robots[0].drift == 90.0 and s.to_dict()["robot"]["drift"] == 90.0
    robot = robot_model(s)
    assert type(robot) is CompassRobot and robot.drift == math.pi / 2
    assert scenario_from_dict(_with_robot({"type": "compass"})).robots[0].drift == 45.0
    assert scenario_from_dict(s.to_dict()) == s


TINY_SE2 = """
name = "tiny-se2"
[target]
y0 = [0.0, 0.0, 1.0, 0.0]
[robot]
type = "se2"
speeds = [0.0, 1.0, 2.0]
turn_rates = [-45.0, 0.0, 45.0]
start = [[5.0, -5.0, 90.0], [-4.0, 3.0]]
[[clouds]]
lower = [8.0, -20.0]
upper = [40.0, 5.0]
[planner]
horizon = 2
[[policies]]
name = "greedy"
method = "greedy"
filter = "uif"
[[policies]]
name = "rvi"
method = "rvi"
filter = "uif"
[study]
runs = 2
steps = 4
"""


@pytest.mark.slow
def test_infoacq_run_drives_an_se2_robot(tmp_path: Path) -> None:
    path = tmp_path / "tiny-se2.toml"
    path.write_text(TINY_SE2, encoding="utf-8")
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--quiet"]) == 0
    ds = xr.open_dataset(out / "results.nc", engine="h5netcdf")
    robot = robot_model(scenario_from_dict(tomllib.loads(TINY_SE2)))
    x = ds["robot"].values  # (run, policy, step, 3)
    u = ds["controls"].values
    assert x.shape[-1] == 3 and ds.attrs["robot_heading_index"] == 2
    np.testing.assert_allclose(x[0, :, 0], [[5.0, -5.0, math.pi / 2]] * 2)
    np.testing.assert_array_equal(x[1, :, 0], [[-4.0, 3.0, 0.0]] * 2)
    for r in range(2):
        for p in range(2):
            for k in range(4):
                np.testing.assert_array_equal(x[r, p, k + 1], robot.step(x[r, p, k])[u[r, p, k]])
    assert (out / "figures" / "trajectory.png").exists()


@dataclass(frozen=True)
class WeatherRobot(SpeedHeadingRobot):
    """A test double asking for a scenario section that does not exist."""

    weather: Any = field(default=None, metadata={FROM_SCENARIO: "weather"})


def test_a_robot_field_from_an_unknown_section_is_refused() -> None:
    saved = dict(ROBOTS)
    ROBOTS["weather"] = WeatherRobot
    try:
        with pytest.raises(ConfigError, match=r"^robot: WeatherRobot\.weather asks for scenario"):
            scenario_from_dict(_with_robot({"type": "weather"}))
    finally:
        ROBOTS.clear()
        ROBOTS.update(saved)
