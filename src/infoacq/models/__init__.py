"""Target, robot, sensor and world models."""

from .maps import ObstacleMap, admissible_controls
from .robot import MotionModel, SpeedHeadingRobot, SweptPath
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
    "ObstacleMap",
    "RangeSensor",
    "Rectangle",
    "Region",
    "Regions",
    "SensorModel",
    "SpeedHeadingRobot",
    "SweptPath",
    "TimeVaryingTarget",
    "admissible_controls",
    "constant_velocity_matrices",
    "constant_velocity_target",
    "simulate_target",
]
