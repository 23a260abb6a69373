"""The model layer: URDF sources, root coordinates, wheels found from geometry, rolling constraints,
vehicle classes and their chained transforms, and the robot that composes them."""

from .cars import CarLike
from .chained import CarXAligned, ChainedTransform, Heading, XAligned
from .frames import Frame
from .robot import Robot, load_robot
from .vehicles import DifferentialDrive, Vehicle

__all__ = ["Robot", "load_robot", "Vehicle", "DifferentialDrive", "CarLike", "ChainedTransform", "XAligned",
           "Heading", "CarXAligned", "Frame"]
