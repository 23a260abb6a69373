"""Vehicle classes: how the physical velocities of a wheeled base map to its base velocity.

A vehicle class fixes the vehicle frame (for a differential drive: origin at the axle midpoint,
x along the direction of travel, y towards the left wheel) and maps the vehicle's physical inputs
(forward speed v in m/s, yaw rate omega in rad/s) to the base's body-frame velocity. The robot
completes R(q) from it: wheel spin rates follow from the rolling rows of J, extra joints get an
identity block. Only data differs between vehicles; the mechanism is shared.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import VehicleError
from .wheels import Wheel

__all__ = ["DifferentialDrive", "make_vehicle", "VEHICLE_CLASSES"]

VEHICLE_CLASSES = ("diffdrive",)


@dataclass(frozen=True)
class DifferentialDrive:
    """Two coaxial driven wheels (left, right); any further support adds no constraint.

    Attributes
    ----------
    offset : ndarray, shape (3,)
        Vehicle frame in the base frame: (x m, y m, heading rad).
    track : float
        Distance between the wheel contact points, m.
    inputs : tuple of str
        Names of the physical velocities, with units.
    """

    offset: np.ndarray
    track: float
    inputs: tuple[str, ...] = ("v_m_per_s", "omega_rad_per_s")
    name: str = "diffdrive"
    chained_dim: int = 3

    @classmethod
    def from_wheels(cls, wheels: list[Wheel]) -> "DifferentialDrive":
        """Vehicle frame from the left and right wheel centres (base frame, neutral configuration)."""
        if len(wheels) != 2:
            raise VehicleError(
                f"a differential drive needs exactly two wheel joints (left, right), got {len(wheels)}: "
                f"{[w.joint_name for w in wheels]}"
            )
        left, right = wheels
        lat = left.centre_base[:2] - right.centre_base[:2]
        track = float(np.linalg.norm(lat))
        if track < 1e-6:
            raise VehicleError(f"wheels {left.joint_name!r} and {right.joint_name!r} are at the same place")
        lat /= track
        for w in wheels:
            if abs(abs(w.axis_base[:2] @ lat) - 1.0) > 1e-6:
                raise VehicleError(
                    f"wheels {left.joint_name!r} and {right.joint_name!r} are not coaxial (axis of "
                    f"{w.joint_name!r}: {np.round(w.axis_base, 4).tolist()}, line between centres: "
                    f"{np.round(lat, 4).tolist()}): they cannot form a differential drive."
                )
        fwd = np.array([lat[1], -lat[0]])
        mid = 0.5 * (left.centre_base[:2] + right.centre_base[:2])
        return cls(offset=np.array([mid[0], mid[1], np.arctan2(fwd[1], fwd[0])]), track=track)

    def base_map(self) -> np.ndarray:
        """Base body-frame velocity (vx, vy, omega) per unit (v, omega); shape (3, 2).

        The base origin sits at -m from the vehicle origin (m = offset[:2] in the base frame), so
        its velocity is v f + omega e_z x (-m).
        """
        mx, my, phi0 = self.offset
        return np.array([[np.cos(phi0), my], [np.sin(phi0), -mx], [0.0, 1.0]])


def make_vehicle(name: str, wheels: list[Wheel]):
    """Vehicle class ``name`` built from the wheels found."""
    if name == "diffdrive":
        return DifferentialDrive.from_wheels(wheels)
    raise VehicleError(f"unknown vehicle class {name!r}; known: {', '.join(VEHICLE_CLASSES)}")
