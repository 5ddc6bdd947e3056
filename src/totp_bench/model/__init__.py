"""Model layer: robot (pinocchio + drives), torque-speed curves, Cartesian and joint-space paths."""

from .curves import TorqueSpeedCurve
from .robot import Robot
from .robot_file import list_robots, load_robot

__all__ = ["Robot", "TorqueSpeedCurve", "load_robot", "list_robots"]
