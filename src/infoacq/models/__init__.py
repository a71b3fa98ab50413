"""Target, robot, sensor and world models."""

from .bearing_sensor import BearingSensor
from .range_bearing_sensor import RangeBearingSensor
from .range_only_sensor import RangeOnlySensor
from .robot import MotionModel, SpeedHeadingRobot
from .sensor import RangeSensor, SensorModel
from .target import (
    LinearTarget,
    TimeVaryingTarget,
    constant_velocity_matrices,
    constant_velocity_target,
    simulate_target,
)
from .world import Disc, Rectangle, Region, Regions

__all__ = [
    "BearingSensor",
    "Disc",
    "LinearTarget",
    "MotionModel",
    "RangeBearingSensor",
    "RangeOnlySensor",
    "RangeSensor",
    "Rectangle",
    "Region",
    "Regions",
    "SensorModel",
    "SpeedHeadingRobot",
    "TimeVaryingTarget",
    "constant_velocity_matrices",
    "constant_velocity_target",
    "simulate_target",
]
