"""The optional capabilities of robots, sensors and targets are declared (protocols checked
with ``implements``), and the code that reads them asks the declaration, not the class or a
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
    LinearTarget,
    ObstacleMap,
    PointingMoves,
    RangeBearingSensor,
    RangeOnlySensor,
    RangeSensor,
    SE2Robot,
    SpeedHeadingRobot,
    TeamRobot,
    TeamSensor,
    admissible_controls,
    config_key,
    constant_velocity_matrices,
    constant_velocity_target,
)
from infoacq.models.linear_sensor import LinearSensor
from infoacq.models.registry import ROBOTS, SENSORS, register_sensor
from infoacq.models.robot import (
    AdmissibleControls,
    ControlLabels,
    DescribeControl,
    HeadingIndex,
    StateLabels,
    SweptPath,
    heading_index,
)
from infoacq.models.sensor_protocol import (
    MeasurementLabels,
    NoiseVariances,
    RobotHeading,
    VarianceFloor,
)
from infoacq.models.sensor_view import HasView
from infoacq.models.target import InputLabels
from infoacq.models.team import control_text
from infoacq.sim.dataset import AxisLabels, model_axes
from infoacq.sim.scenario import builtin_scenario, with_overrides
from infoacq.sim.world import sensor_model
from infoacq.theory.lipschitz import _control_names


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
    assert issubclass(RangeOnlySensor, NoiseVariances)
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


def test_the_planar_sensors_declare_their_noise_variances() -> None:
    """Range, bearing and range-bearing: ``σ₀²`` (the smallest) and ``(σ₀ + σ₁ r_max)²`` (the
    largest) per measured component, bearings in rad², and the miss."""
    keys = SimpleNamespace(
        range_sigma0=0.2, range_sigma1=0.02, bearing_sigma0=1.0, bearing_sigma1=0.1,
        min_range=0.5, max_range=20.0, out_of_range_variance=1e6,
    )  # fmt: skip
    rad = math.pi / 180.0
    variances, miss = RangeBearingSensor.noise_variances(keys)
    assert variances == pytest.approx(
        {
            "range_sigma0": 0.2**2,
            "range_sigma1": (0.2 + 0.02 * 20.0) ** 2,
            "bearing_sigma0": (1.0 * rad) ** 2,
            "bearing_sigma1": ((1.0 + 0.1 * 20.0) * rad) ** 2,
            "out_of_range_variance": 1e6,
        },
        rel=1e-15,
    )
    assert miss == 1e6
    bearing, _ = BearingSensor.noise_variances(keys)
    assert sorted(bearing) == ["bearing_sigma0", "bearing_sigma1", "out_of_range_variance"]
    keys.bearing_sigma0 = 1e-300
    tiny, _ = BearingSensor.noise_variances(keys)
    assert tiny["bearing_sigma0"] == 0.0  # an underflow is a value to refuse, not an error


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


@dataclass(frozen=True, eq=False)
class LabelledMoves(GridMoves):
    """Grid moves that name and give a unit to every component of a state, a control and
    (as a sensor) a measurement, and describe their controls."""

    n_z: ClassVar[int] = 1

    @property
    def state_names(self) -> tuple[str, ...]:
        return ("east", "north")

    @property
    def state_units(self) -> tuple[str, ...]:
        return ("km", "km")

    @property
    def control_names(self) -> tuple[str, ...]:
        return ("de", "dn")

    @property
    def control_units(self) -> tuple[str, ...]:
        return ()  # none known: "" each

    @property
    def measurement_names(self) -> tuple[str, ...]:
        return ("ping",)

    @property
    def measurement_units(self) -> tuple[str, ...]:
        return ("dB",)

    def describe_control(self, index: int) -> str:
        return f"move {index}"


def _moves(cls: type[GridMoves] = GridMoves) -> Any:
    return cls(moves=np.array([[0.0, 0.0], [1.0, 0.0], [0.0, -1.0]]))


def test_the_models_declare_their_labels_and_control_names() -> None:
    for name in sorted(ROBOTS):
        robot = ROBOTS[name]()
        assert implements(robot, StateLabels) and implements(robot, ControlLabels)
        assert implements(robot, DescribeControl)
    for name in sorted(SENSORS):
        assert implements(SENSORS[name](), MeasurementLabels)
    target = LinearTarget(*constant_velocity_matrices(1.0, 0.1))
    assert implements(target, StateLabels) and implements(target, InputLabels)
    team = TeamRobot((SpeedHeadingRobot(), _moves()))
    assert implements(team, StateLabels) and implements(team, DescribeControl)
    assert implements(TeamSensor(team, (RangeSensor(), RangeSensor())), MeasurementLabels)
    bare = _moves()
    assert not any(
        implements(bare, p) for p in (StateLabels, ControlLabels, DescribeControl, InputLabels)
    )
    assert not implements(bare, MeasurementLabels)


def test_declared_labels_name_the_results_axes_and_a_bare_model_gets_generic_ones() -> None:
    labelled, bare = _moves(LabelledMoves), _moves()
    target = constant_velocity_target()
    axes = model_axes(labelled, labelled, target)
    assert axes["robot_state"] == AxisLabels(("east", "north"), ("km", "km"))
    assert axes["control_component"] == AxisLabels(("de", "dn"), ("", ""))
    assert axes["measurement"] == AxisLabels(("ping",), ("dB",))
    assert axes["input"] == AxisLabels(("ax", "ay"), ("m/s^2", "m/s^2"))
    bare_sensor = SimpleNamespace(n_z=1)  # no measurement labels
    assert set(model_axes(bare, bare_sensor, target)) == {"target_state", "input"}


def test_a_team_labels_each_robot_by_its_declaration_or_generically() -> None:
    team = TeamRobot((_moves(LabelledMoves), _moves()), names=("a", "b"))
    assert team.state_names == ("a.east", "a.north", "b.x0", "b.x1")
    assert team.state_units == ("km", "km", "", "")
    assert team.control_names == ("a.de", "a.dn", "b.x0", "b.x1")
    assert team.control_units == ("", "", "", "")
    sensor = TeamSensor(team, (RangeSensor(), RangeOnlySensor()))
    assert sensor.measurement_names == ("a.px", "a.py", "a.vx", "a.vy", "b.range")
    assert sensor.measurement_units == ("m", "m", "m/s", "m/s", "m")


def test_a_robot_without_describe_control_is_described_by_its_control_values() -> None:
    labelled, bare = _moves(LabelledMoves), _moves()
    assert control_text(labelled, 2) == "move 2"
    assert control_text(bare, 2) == "[0.0, -1.0]"
    assert control_text(SpeedHeadingRobot(), 11) == "speed 2 heading -90°"
    team = TeamRobot((labelled, bare), names=("a", "b"))
    assert team.describe_control(int(team.joint_index([1, 2]))) == "a: move 1; b: [0.0, -1.0]"
    assert _control_names(labelled, [0, 2]) == ["move 0", "move 2"]
    assert _control_names(bare, [0, 2]) == ["u#0", "u#2"]
