"""The control layer: references, the cascaded virtual law, the force split and the torque law."""

from .adaptive import AdaptiveController
from .cascade import CascadeGains, gains_from_bandwidth, gains_from_poles
from .controller import ControlOutput, MotionForceController
from .force_reference import ConstraintForceAlongReference
from .joint_target import JointTarget
from .path import PathReference, path_curve
from .path_file import read_path_csv
from .presets import make_reference
from .references import Circle, Reference, SinePath, UserReference, check_reference

__all__ = ["MotionForceController", "AdaptiveController", "ControlOutput", "JointTarget",
           "ConstraintForceAlongReference", "Reference", "Circle", "SinePath", "UserReference", "PathReference",
           "path_curve", "read_path_csv", "check_reference", "CascadeGains", "gains_from_poles", "gains_from_bandwidth",
           "make_reference"]
