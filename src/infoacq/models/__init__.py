"""Target, robot, sensor and world models."""

from .robot import MotionModel, SpeedHeadingRobot
from .se2_robot import SE2Robot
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
    "SE2Robot",
    "SensorModel",
    "SpeedHeadingRobot",
    "TimeVaryingTarget",
    "constant_velocity_matrices",
    "constant_velocity_target",
    "simulate_target",
]
