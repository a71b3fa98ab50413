"""The optional capabilities of robots and sensors are declared (protocols checked with
``implements``), and the code that reads them asks the declaration, not the class or a
``getattr`` default: a model without a capability is treated as not having it."""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any, ClassVar

import numpy as np
import pytest

from infoacq._validate import implements
from infoacq.errors import ConfigError, ModelError
from infoacq.models import (
    BearingSensor,
    GridMoves,
    ObstacleMap,
    PointingMoves,
    RangeOnlySensor,
    RangeSensor,
    SE2Robot,
    SpeedHeadingRobot,
    admissible_controls,
    config_key,
)
from infoacq.models.linear_sensor import LinearSensor
from infoacq.models.registry import SENSORS, register_sensor
from infoacq.models.robot import AdmissibleControls, HeadingIndex, SweptPath, heading_index
from infoacq.models.sensor_protocol import NoiseVariances, RobotHeading, VarianceFloor
from infoacq.models.sensor_view import HasView
from infoacq.sim.scenario import builtin_scenario, with_overrides
from infoacq.sim.world import sensor_model


@dataclass(frozen=True)
class PlainSensor(LinearSensor):
    """Position readings of variance ``sigma2``; declares no noise-variance capability."""

    sigma2: float = config_key(2.0, kind="float", low=0.0, low_open=True, doc="variance")
    observation: ClassVar[Any] = np.eye(2, 4)

    def noise_covariance(self, x: Any, y: Any) -> Any:
        return self.sigma2 * np.eye(2)


@dataclass(frozen=True)
class CheckedSensor(PlainSensor):
    """The same, declaring its variance to the scenario checks."""

    @classmethod
    def noise_variances(cls, keys: Any) -> tuple[dict[str, np.float64], np.float64]:
        return {"sigma2": np.float64(keys.sigma2)}, np.float64(keys.sigma2)


@pytest.fixture
def sensor_types() -> Iterator[None]:
    saved = dict(SENSORS)
    register_sensor("plain", PlainSensor)
    register_sensor("checked", CheckedSensor)
    yield
    SENSORS.clear()
    SENSORS.update(saved)


def test_the_range_sensor_declares_its_noise_variances() -> None:
    assert issubclass(RangeSensor, NoiseVariances)
    assert not issubclass(RangeOnlySensor, NoiseVariances)
    assert not issubclass(PlainSensor, NoiseVariances) and issubclass(CheckedSensor, NoiseVariances)
    s = RangeSensor(r0=0.5, r_slope=0.1, max_range=20.0, cloud_factor=3.0)
    variances, miss = RangeSensor.noise_variances(s)
    assert variances == {
        "r0": 0.5,
        "r_slope": 0.5 + 0.1 * 20.0,
        "cloud_factor": (0.5 + 0.1 * 20.0) * 3.0,
        "out_of_range_variance": s.out_of_range_variance,
    }
    assert miss == s.out_of_range_variance
    keys = SimpleNamespace(
        r0=1.0, r_slope=1e306, max_range=1e306, cloud_factor=1.0, out_of_range_variance=1.0
    )  # the section's values, before any model is built
    huge, _ = RangeSensor.noise_variances(keys)
    assert huge["r_slope"] == math.inf  # an overflow is a value to refuse, not an error


def test_a_sensor_is_checked_by_its_declared_variances_only(sensor_types: None) -> None:
    small = builtin_scenario("small")
    with pytest.raises(ConfigError, match=r"^sensor\.sigma2: .*measurement-noise variance R"):
        with_overrides(small, **{"sensor": {"type": "checked", "sigma2": 1e308}})
    with_overrides(small, **{"sensor": {"type": "checked", "sigma2": 4.0}})
    # Without the capability the scenario does not check the sensor's numbers.
    loaded = with_overrides(small, **{"sensor": {"type": "plain", "sigma2": 1e308}})
    assert type(sensor_model(loaded)) is PlainSensor


def test_heading_index_is_a_declared_capability() -> None:
    assert implements(SE2Robot(), HeadingIndex) and heading_index(SE2Robot()) == 2
    assert heading_index(SpeedHeadingRobot()) is None
    grid = GridMoves(moves=np.array([[0.0, 0.0], [1.0, 0.0]]))
    assert heading_index(grid) is None
    pointing = PointingMoves(moves=np.zeros((1, 2)), turns=np.array([0.0, 0.5]))
    assert heading_index(pointing) == 2 and type(heading_index(pointing)) is int

    class Headless:  # a robot that does not declare heading_index at all
        controls = np.zeros((1, 2))

    assert not implements(Headless(), HeadingIndex) and heading_index(Headless()) is None


def test_sensor_view_and_heading_are_declared() -> None:
    for cls in (RangeSensor, RangeOnlySensor, BearingSensor):
        assert implements(cls(), HasView) and implements(cls(), RobotHeading)
    assert RangeSensor(robot_heading=2, field_of_view=90.0).robot_heading == 2
    assert not implements(PlainSensor(), HasView)
    assert not implements(PlainSensor(), RobotHeading)
    assert implements(RangeSensor(), VarianceFloor) and RangeSensor(r0=0.25).variance_floor == 0.25
    assert not implements(RangeOnlySensor(), VarianceFloor)


def test_a_robot_that_decides_its_admissible_controls_needs_no_swept_path() -> None:
    wall = ObstacleMap(polygons=(np.array([[1.0, -1.0], [2.0, -1.0], [2.0, 1.0], [1.0, 1.0]]),))
    robot = SpeedHeadingRobot()
    assert implements(robot, SweptPath) and not implements(robot, AdmissibleControls)

    class Decides:
        controls = np.zeros((3, 2))

        def admissible_controls(self, obstacles: Any, x: Any) -> Any:
            return np.array([True, False, True])

    assert implements(Decides(), AdmissibleControls) and not implements(Decides(), SweptPath)
    np.testing.assert_array_equal(
        admissible_controls(Decides(), wall, np.zeros(4)), [True, False, True]
    )

    class Neither:
        controls = np.zeros((2, 2))

    with pytest.raises(ModelError, match=r"robot Neither has no swept_path\(x\)"):
        admissible_controls(Neither(), wall, np.zeros(4))
