"""nonholo_pin: motion/force tracking control of nonholonomic wheeled robots on Pinocchio.

The public API is flat (``import nonholo_pin as nh``; ``nh.load_robot``, ``nh.MotionForceController``,
``nh.Circle``, ``nh.run_tracking``, ...); the subpackages show the layers: ``model`` (robot,
wheels, constraints, vehicles, chained transforms), ``control`` (references, virtual law, torque
law), ``sim`` (constrained plant, scenario), ``outputs`` (results, plots, replay), ``cli``.
"""

from .control import (
    AdaptiveController,
    CascadeGains,
    Circle,
    ConstraintForceAlongReference,
    JointTarget,
    MotionForceController,
    PathReference,
    Reference,
    SinePath,
    UserReference,
    check_reference,
    gains_from_bandwidth,
    gains_from_poles,
    make_reference,
)
from .errors import (
    GainError,
    MissingExtraError,
    NonholoError,
    OptionError,
    RobotLoadError,
    SimulationError,
    StateError,
    SweepError,
    TrajectoryError,
    VehicleError,
    WheelError,
)
from .model import (
    CarLike,
    CarXAligned,
    ChainedTransform,
    DifferentialDrive,
    Frame,
    Heading,
    Robot,
    Vehicle,
    XAligned,
    load_robot,
)
from .model.robot import DEFAULT_WHEELS
from .model.sources import known_robot_names
from .sim import (
    ConstrainedPlant,
    Faults,
    KKTPlantOptions,
    MujocoPlantOptions,
    Plant,
    TrackingRun,
    initial_state,
    run_tracking,
    simulate,
)
from .sim.tuning import tune_gains

__version__ = "0.1.0"


def __getattr__(name: str):
    if name == "MujocoPlant":  # resolved on first use: importing mujoco costs about 0.2 s (nonholo_pin.sim)
        from .sim import MujocoPlant

        return MujocoPlant
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

__all__ = [
    "load_robot",
    "Robot",
    "Vehicle",
    "DifferentialDrive",
    "CarLike",
    "ChainedTransform",
    "XAligned",
    "Heading",
    "CarXAligned",
    "Frame",
    "MotionForceController",
    "AdaptiveController",
    "JointTarget",
    "ConstraintForceAlongReference",
    "Reference",
    "Circle",
    "SinePath",
    "UserReference",
    "PathReference",
    "check_reference",
    "CascadeGains",
    "gains_from_poles",
    "gains_from_bandwidth",
    "Plant",
    "ConstrainedPlant",
    "MujocoPlant",
    "simulate",
    "TrackingRun",
    "run_tracking",
    "Faults",
    "KKTPlantOptions",
    "MujocoPlantOptions",
    "initial_state",
    "make_reference",
    "tune_gains",
    "DEFAULT_WHEELS",
    "known_robot_names",
    "NonholoError",
    "OptionError",
    "RobotLoadError",
    "WheelError",
    "VehicleError",
    "TrajectoryError",
    "GainError",
    "StateError",
    "SimulationError",
    "SweepError",
    "MissingExtraError",
]
