"""Chained-form transforms (eq. 8): x = Psi(s), nu = Omega1(s) u   (DESIGN.md section 3).

``s`` is the vehicle state the transform reads: (x m, y m, th rad) of the vehicle frame for a
unicycle-like base. ``nu`` are the vehicle's physical velocities (forward speed v m/s, yaw rate
omega rad/s). Under the transform the kinematics become

    x1' = u1,  x2' = u2,  x_i' = x_(i-1) u1  (i = 3..n).

With R(q) the robot's null-space map (q' = R nu, nu = (v, omega, free joint rates)), the paper's
R2 = R Omega1 maps u to q', and d/dt(R2) u = R' Omega1 u + R Omega1' u; the Omega1' u part is
:meth:`omega1_dot_u` here (analytic), R' nu is the robot's.

Transforms for the differential drive (n = 3):

``XAligned``   x = (x, tan th, y),  u = (v cos th, omega / cos^2 th); singular at |th| = pi/2.
``Heading``    x = (th, x cos th + y sin th, x sin th - y cos th),  u = (omega, v - x3 omega); global,
               needs a reference that keeps turning (u1d = omega_d away from zero).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import NonholoError

__all__ = ["XAligned", "Heading", "TRANSFORMS", "make_transform", "wrap_angle"]


def wrap_angle(a):
    """Angle(s) wrapped to [-pi, pi)."""
    if isinstance(a, float):
        return (a + math.pi) % (2 * math.pi) - math.pi
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


@dataclass(frozen=True)
class XAligned:
    """x-aligned chained form of the unicycle: x1 = x, x2 = tan th, x3 = y.

    Attributes
    ----------
    max_heading : float
        |th| (rad) beyond which a state or reference is refused (the transform is singular at pi/2).
    """

    max_heading: float = np.deg2rad(80.0)
    name: str = "x-aligned"
    n: int = 3
    angle_coordinate: int | None = None  # no chained coordinate is an angle

    def psi(self, s: np.ndarray) -> np.ndarray:
        """x = Psi(s), shape (3,): (m, 1, m)."""
        return np.array([s[0], math.tan(s[2]), s[1]])

    def state_from_x(self, x: np.ndarray) -> np.ndarray:
        """s = Psi^-1(x) (th in (-pi/2, pi/2))."""
        return np.array([x[0], x[2], np.arctan(x[1])])

    def omega1(self, s: np.ndarray) -> np.ndarray:
        """Omega1(s), shape (2, 2): nu = Omega1 u."""
        c = math.cos(s[2])
        return np.array([[1.0 / c, 0.0], [0.0, c * c]])

    def u_from_nu(self, s: np.ndarray, nu: np.ndarray) -> np.ndarray:
        """u = Omega1^-1 nu = (v cos th, omega / cos^2 th)."""
        c = math.cos(s[2])
        return np.array([nu[0] * c, nu[1] / (c * c)])

    def nu_from_u(self, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        """nu = Omega1 u."""
        c = math.cos(s[2])
        return np.array([u[0] / c, u[1] * c * c])

    def omega1_dot_u(self, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        """(d/dt Omega1) u along the motion with input u (th' = omega = u2 cos^2 th)."""
        c, sn = math.cos(s[2]), math.sin(s[2])
        omega = u[1] * c * c
        return np.array([sn / (c * c) * omega * u[0], -2.0 * c * sn * omega * u[1]])

    def nu_dot(self, s: np.ndarray, u: np.ndarray, u_dot: np.ndarray) -> np.ndarray:
        """nu' = Omega1 u' + (d/dt Omega1) u, in one pass (the control loop's hot path)."""
        c, sn = math.cos(s[2]), math.sin(s[2])
        c2 = c * c
        omega = u[1] * c2
        return np.array([u_dot[0] / c + sn / c2 * omega * u[0], u_dot[1] * c2 - 2.0 * c * sn * omega * u[1]])

    def singularity(self, s: np.ndarray) -> str | None:
        """Why s is too near the singularity |th| = pi/2, or None."""
        th = float(wrap_angle(s[2]))
        if abs(th) > self.max_heading:
            return (
                f"heading {th:.4f} rad is beyond {self.max_heading:.4f} rad, near the x-aligned "
                "transform's singularity |th| = pi/2; use the heading transform (a turning reference), "
                "a smaller heading offset, or a path whose slope stays small"
            )
        return None


@dataclass(frozen=True)
class Heading:
    """Heading chained form of the unicycle: x1 = th, x2 = x cos th + y sin th, x3 = x sin th - y cos th."""

    name: str = "heading"
    n: int = 3
    angle_coordinate: int | None = 0  # x1 is an angle: errors in it are wrapped

    def psi(self, s: np.ndarray) -> np.ndarray:
        """x = Psi(s), shape (3,): (rad, m, m)."""
        c, sn = math.cos(s[2]), math.sin(s[2])
        return np.array([s[2], s[0] * c + s[1] * sn, s[0] * sn - s[1] * c])

    def state_from_x(self, x: np.ndarray) -> np.ndarray:
        c, sn = np.cos(x[0]), np.sin(x[0])
        return np.array([x[1] * c + x[2] * sn, x[1] * sn - x[2] * c, x[0]])

    def omega1(self, s: np.ndarray) -> np.ndarray:
        """Omega1(s), shape (2, 2): nu = Omega1 u."""
        x3 = s[0] * math.sin(s[2]) - s[1] * math.cos(s[2])
        return np.array([[x3, 1.0], [1.0, 0.0]])

    def u_from_nu(self, s: np.ndarray, nu: np.ndarray) -> np.ndarray:
        """u = Omega1^-1 nu = (omega, v - x3 omega)."""
        x3 = s[0] * math.sin(s[2]) - s[1] * math.cos(s[2])
        return np.array([nu[1], nu[0] - x3 * nu[1]])

    def nu_from_u(self, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        """nu = Omega1 u."""
        x3 = s[0] * math.sin(s[2]) - s[1] * math.cos(s[2])
        return np.array([x3 * u[0] + u[1], u[0]])

    def omega1_dot_u(self, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        """(d/dt Omega1) u = (x3' u1, 0) with x3' = x2 u1 on the rolling manifold."""
        x2 = s[0] * math.cos(s[2]) + s[1] * math.sin(s[2])
        return np.array([x2 * u[0] * u[0], 0.0])

    def nu_dot(self, s: np.ndarray, u: np.ndarray, u_dot: np.ndarray) -> np.ndarray:
        """nu' = Omega1 u' + (d/dt Omega1) u, in one pass (the control loop's hot path)."""
        c, sn = math.cos(s[2]), math.sin(s[2])
        x2, x3 = s[0] * c + s[1] * sn, s[0] * sn - s[1] * c
        return np.array([x3 * u_dot[0] + u_dot[1] + x2 * u[0] * u[0], u_dot[0]])

    def singularity(self, s: np.ndarray) -> str | None:
        """The heading transform is global: never singular."""
        return None


TRANSFORMS = {"x-aligned": XAligned, "heading": Heading}


def make_transform(name: str):
    try:
        return TRANSFORMS[name]()
    except KeyError:
        raise NonholoError(f"unknown chained transform {name!r}; choose one of {list(TRANSFORMS)}") from None
