"""The control layer: references, the cascaded virtual law, the force split and the torque law."""

from .cascade import CascadeGains, gains_from_bandwidth, gains_from_poles
from .controller import ConstraintForceAlongReference, ControlOutput, JointTarget, MotionForceController
from .path import PathReference, path_curve, read_path_csv
from .references import Circle, Reference, SinePath, UserReference, check_reference

__all__ = ["MotionForceController", "ControlOutput", "JointTarget", "ConstraintForceAlongReference", "Reference",
           "Circle", "SinePath", "UserReference", "PathReference", "path_curve", "read_path_csv", "check_reference", "CascadeGains", "gains_from_poles",
           "gains_from_bandwidth"]
