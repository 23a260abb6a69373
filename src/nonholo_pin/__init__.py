"""nonholo_pin: motion/force tracking control of nonholonomic wheeled robots on Pinocchio."""

from .errors import (
    GainError,
    NonholoError,
    RobotLoadError,
    SimulationError,
    StateError,
    TrajectoryError,
    VehicleError,
    WheelError,
)
from .robot import DEFAULT_WHEELS, Robot, load_robot
from .sources import known_robot_names

__version__ = "0.1.0"

__all__ = [
    "load_robot",
    "Robot",
    "DEFAULT_WHEELS",
    "known_robot_names",
    "NonholoError",
    "RobotLoadError",
    "WheelError",
    "VehicleError",
    "TrajectoryError",
    "GainError",
    "StateError",
    "SimulationError",
]
