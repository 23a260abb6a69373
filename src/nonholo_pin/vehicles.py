"""Vehicle classes: how the physical velocities of a wheeled base map to its base velocity.

A vehicle class fixes the vehicle frame and the vehicle's physical inputs nu, and maps nu to the
base's body-frame velocity (``base_map``) and to the steering joints' rates (``steering_columns``).
The robot completes R(q) from it: wheel spin rates follow from the rolling rows of J, extra joints
get an identity block. Only data differs between vehicles; the mechanism is shared.

``DifferentialDrive``  two coaxial driven wheels; frame at the axle midpoint, x along the travel
                       direction, y towards the left wheel; nu = (v m/s, omega rad/s); state
                       s = (x, y, th).
``CarLike``            rear axle of two driven wheels, one steered front wheel on the centre line
                       (tricycle: the rolling constraints are consistent); frame at the rear-axle
                       midpoint; nu = (v m/s, steering rate rad/s); state s = (x, y, th, phi) with
                       phi the steering angle; yaw rate omega = v tan(phi) / L.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import VehicleError
from .wheels import Wheel

__all__ = ["DifferentialDrive", "CarLike", "make_vehicle", "VEHICLE_CLASSES"]

VEHICLE_CLASSES = ("diffdrive", "carlike")


def _axle(left: Wheel, right: Wheel, what: str):
    """Midpoint (2,), forward unit (2,) and track of two coaxial wheels (base frame, neutral)."""
    lat = left.centre_base[:2] - right.centre_base[:2]
    track = float(np.linalg.norm(lat))
    if track < 1e-6:
        raise VehicleError(f"{what}: wheels {left.joint_name!r} and {right.joint_name!r} are at the same place")
    lat = lat / track
    for w in (left, right):
        if abs(abs(w.axis_base[:2] @ lat) - 1.0) > 1e-6:
            raise VehicleError(
                f"{what}: wheels {left.joint_name!r} and {right.joint_name!r} are not coaxial (axis of "
                f"{w.joint_name!r}: {np.round(w.axis_base, 4).tolist()}, line between centres: "
                f"{np.round(lat, 4).tolist()}): they cannot form a {what}."
            )
    return 0.5 * (left.centre_base[:2] + right.centre_base[:2]), np.array([lat[1], -lat[0]]), track


def _offset_map(offset) -> np.ndarray:
    """Base body velocity (vx, vy, omega) per unit (v, omega) of the vehicle frame; shape (3, 2).

    The base origin sits at -m from the vehicle origin (m = offset[:2], base frame), so its velocity
    is v f + omega e_z x (-m), f the vehicle's forward direction.
    """
    mx, my, phi0 = offset
    return np.array([[math.cos(phi0), my], [math.sin(phi0), -mx], [0.0, 1.0]])


@dataclass(frozen=True)
class DifferentialDrive:
    """Two coaxial driven wheels (left, right); any further support adds no constraint.

    Attributes
    ----------
    offset : ndarray, shape (3,)
        Vehicle frame in the base frame: (x m, y m, heading rad).
    track : float
        Distance between the wheel contact points, m.
    """

    offset: np.ndarray
    track: float
    inputs: tuple[str, ...] = ("v_m_per_s", "omega_rad_per_s")
    name: str = "diffdrive"
    chained_dim: int = 3
    transforms: tuple[str, ...] = ("heading", "x-aligned")
    steering_columns: tuple[tuple[int, int], ...] = ()
    constant: bool = True

    @classmethod
    def from_wheels(cls, wheels: list[Wheel], steering: list = ()) -> "DifferentialDrive":
        if len(wheels) != 2:
            raise VehicleError(
                f"a differential drive needs exactly two wheel joints (left, right), got {len(wheels)}: "
                f"{[w.joint_name for w in wheels]}"
            )
        if steering:
            raise VehicleError("a differential drive has no steering joint; use --vehicle carlike for a steered wheel")
        not_on_base = [w.joint_name for w in wheels if not w.on_base]
        if not_on_base:
            raise VehicleError(
                f"a differential drive needs its wheels mounted on the base (no joint between), but "
                f"{not_on_base} hang on other joints; a steered wheel needs --vehicle carlike"
            )
        mid, fwd, track = _axle(wheels[0], wheels[1], "differential drive")
        return cls(offset=np.array([mid[0], mid[1], math.atan2(fwd[1], fwd[0])]), track=track)

    @property
    def driven_wheels(self) -> tuple[int, ...]:
        """Indices (into the wheel list) of the wheels with a motor."""
        return (0, 1)

    def state(self, pose: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Vehicle state s = (x, y, th) from the vehicle-frame pose."""
        return pose

    def __post_init__(self):
        object.__setattr__(self, "_map", _offset_map(self.offset))

    def base_map(self, s: np.ndarray) -> np.ndarray:
        """Base body velocity per unit nu; shape (3, 2), constant."""
        return self._map

    def base_map_dot(self, s: np.ndarray, nu: np.ndarray) -> np.ndarray:
        """(d/dt base_map) nu; zero (constant map)."""
        return np.zeros(3)

    def inputs_from_body_velocity(self, s: np.ndarray, v_b: np.ndarray) -> np.ndarray:
        """nu = (v, omega) from the body velocity (least squares over the base rows)."""
        return np.linalg.lstsq(self.base_map(s), v_b[:3], rcond=None)[0]


@dataclass(frozen=True)
class CarLike:
    """Rear axle with two driven wheels, one steered front wheel on the centre line (tricycle).

    Attributes
    ----------
    offset : ndarray, shape (3,)
        Vehicle frame (rear-axle midpoint, heading) in the base frame: (x m, y m, heading rad).
    track : float
        Rear track, m.
    wheelbase : float
        L, rear-axle midpoint to the front contact along the heading, m.
    steering_idx_q, steering_idx_v : int
        The steering joint's configuration and velocity indices.
    max_steering : float
        |phi| (rad) beyond which a state is refused (the chained form is singular at pi/2).
    """

    offset: np.ndarray
    track: float
    wheelbase: float
    steering_idx_q: int
    steering_idx_v: int
    max_steering: float = math.radians(60.0)
    inputs: tuple[str, ...] = ("v_m_per_s", "steering_rate_rad_per_s")
    name: str = "carlike"
    chained_dim: int = 4
    transforms: tuple[str, ...] = ("car-x-aligned",)
    constant: bool = False

    @classmethod
    def from_wheels(cls, wheels: list[Wheel], steering: list) -> "CarLike":
        """From (rear left, rear right, front) wheels and the steering joint (a robot.SteeringJoint)."""
        if len(wheels) != 3:
            raise VehicleError(
                f"a car-like vehicle needs three wheel joints (rear left, rear right, front), got {len(wheels)}: "
                f"{[w.joint_name for w in wheels]}; pass --wheels REAR_LEFT,REAR_RIGHT,FRONT"
            )
        if len(steering) != 1:
            raise VehicleError(
                f"a car-like vehicle needs exactly one steering joint (the front wheel's), got {len(steering)}; "
                "pass --steering JOINT"
            )
        left, right, front = wheels
        if not (left.on_base and right.on_base):
            raise VehicleError(f"car-like: the rear wheels {left.joint_name!r}, {right.joint_name!r} must sit on the base")
        if front.on_base:
            raise VehicleError(
                f"car-like: the front wheel {front.joint_name!r} sits on the base; it must hang on the steering joint"
            )
        # the steering axis (vertical, through the front wheel's centre, the wheel's parent joint) is
        # checked by the robot for every steered wheel
        st = steering[0]
        mid, fwd, track = _axle(left, right, "car-like rear axle")
        d = front.centre_base[:2] - mid
        lateral = float(d @ np.array([-fwd[1], fwd[0]]))
        L = float(d @ fwd)
        if abs(lateral) > 1e-6 or L <= 0:
            raise VehicleError(
                f"car-like: the front wheel {front.joint_name!r} must be ahead of the rear-axle midpoint on the centre "
                f"line (found {L:.4f} m ahead, {lateral:.4f} m aside)"
            )
        return cls(offset=np.array([mid[0], mid[1], math.atan2(fwd[1], fwd[0])]), track=track, wheelbase=L,
                   steering_idx_q=st.idx_q, steering_idx_v=st.idx_v)

    def __post_init__(self):
        M = _offset_map(self.offset)
        object.__setattr__(self, "_m0", M[:, 0].copy())
        object.__setattr__(self, "_m1", M[:, 1].copy())

    @property
    def driven_wheels(self) -> tuple[int, ...]:
        return (0, 1)

    @property
    def steering_columns(self) -> tuple[tuple[int, int], ...]:
        """(velocity index, input column) pairs: the steering joint's rate is input 2."""
        return ((self.steering_idx_v, 1),)

    def state(self, pose: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Vehicle state s = (x, y, th, phi)."""
        return np.array([pose[0], pose[1], pose[2], q[self.steering_idx_q]])

    def base_map(self, s: np.ndarray) -> np.ndarray:
        """Base body velocity per unit nu = (v, phi'); shape (3, 2): omega = v tan(phi) / L."""
        out = np.zeros((3, 2))
        out[:, 0] = self._m0 + self._m1 * (math.tan(s[3]) / self.wheelbase)
        return out

    def inputs_from_body_velocity(self, s: np.ndarray, v_b: np.ndarray) -> np.ndarray:
        """nu = (v, phi') from the body velocity: v by least squares over the base rows, phi' read off."""
        col = self.base_map(s)[:, 0]
        return np.array([float(col @ v_b[:3]) / float(col @ col), v_b[self.steering_idx_v]])

    def base_map_dot(self, s: np.ndarray, nu: np.ndarray) -> np.ndarray:
        """(d/dt base_map) nu = omega' column: v phi' / (L cos^2 phi) along the yaw-rate map."""
        c = math.cos(s[3])
        return self._m1 * (nu[0] * nu[1] / (self.wheelbase * c * c))


def make_vehicle(name: str, wheels: list[Wheel], steering: list):
    """Vehicle class ``name`` built from the wheels (and steering joints) found."""
    if name == "diffdrive":
        return DifferentialDrive.from_wheels(wheels, steering)
    if name == "carlike":
        return CarLike.from_wheels(wheels, steering)
    raise VehicleError(f"unknown vehicle class {name!r}; known: {', '.join(VEHICLE_CLASSES)}")
