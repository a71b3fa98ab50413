"""Target, robot, sensor and world models."""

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
    "Disc",
    "LinearTarget",
    "MotionModel",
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
