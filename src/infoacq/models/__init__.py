"""Target, robot, sensor and world models."""

from ._config import config_key
from .angles import wrap_angle
from .bearing_sensor import BearingSensor
from .coordinated_turn import CoordinatedTurnTarget
from .evasive import EvasiveTarget
from .grid_moves import GridMoves, PointingMoves
from .obstacle_map import ObstacleMap, admissible_controls
from .range_bearing_sensor import RangeBearingSensor
from .range_only_sensor import RangeOnlySensor
from .range_sensor import RangeSensor
from .recorded import RecordedTarget, Track
from .robot import MotionModel, SpeedHeadingRobot, SweptPath, padded_start
from .se2_robot import SE2Robot
from .sensor_protocol import SensorModel
from .target import (
    ConstantVelocityTarget,
    LinearTarget,
    TargetModel,
    TimeVaryingTarget,
    constant_velocity_matrices,
    constant_velocity_target,
    simulate_target,
)
from .team import TeamRobot, TeamSensor, joint_tree_size
from .waypoints import WaypointsTarget
from .world import Disc, Rectangle, Region, Regions

__all__ = [
    "BearingSensor",
    "ConstantVelocityTarget",
    "CoordinatedTurnTarget",
    "Disc",
    "EvasiveTarget",
    "GridMoves",
    "LinearTarget",
    "MotionModel",
    "ObstacleMap",
    "PointingMoves",
    "RangeBearingSensor",
    "RangeOnlySensor",
    "RangeSensor",
    "RecordedTarget",
    "Rectangle",
    "Region",
    "Regions",
    "SE2Robot",
    "SensorModel",
    "SpeedHeadingRobot",
    "SweptPath",
    "TargetModel",
    "TeamRobot",
    "TeamSensor",
    "TimeVaryingTarget",
    "Track",
    "WaypointsTarget",
    "admissible_controls",
    "config_key",
    "constant_velocity_matrices",
    "constant_velocity_target",
    "joint_tree_size",
    "padded_start",
    "simulate_target",
    "wrap_angle",
]
