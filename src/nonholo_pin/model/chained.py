"""Chained-form transforms (the paper's eq. (8)): x = Psi(s), nu = Omega1(s) u, x1' = u1, x2' = u2, x_i' = x_(i-1) u1.

Each transform's math lives here in three forms: its array methods, its plain-float hot-path methods and the
batched :func:`inputs_many`; docs/method.md ("Chained forms") and docs/changing-the-law.md ("The chained
transforms") say which test binds them.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from ..errors import OptionError

__all__ = ["ChainedTransform", "XAligned", "Heading", "CarXAligned", "TRANSFORMS", "make_transform", "wrap_angle",
           "inputs_many"]


def wrap_angle(a):
    """Angle(s) wrapped to [-pi, pi)."""
    if isinstance(a, float):
        return (a + math.pi) % (2 * math.pi) - math.pi
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


class ChainedTransform(ABC):
    """x = Psi(s), nu = Omega1(s) u: the map of a vehicle state to chained form (eq. 8).

    Attributes (class-level)
    ------------------------
    name : str
    n : int
        Chained dimension.
    angle_coordinate : int or None
        Index of the chained coordinate that is an angle (its errors are wrapped), if any.
    """

    name: str
    n: int
    angle_coordinate: int | None
    #: What Assumption 1 (u1d away from zero, one sign) asks of a path in this form, in words.
    u1_hint: str = "keep u1d away from zero"
    #: Unit of each chained coordinate x_1..x_n.
    units: tuple[str, ...] = ()

    @abstractmethod
    def psi(self, s: np.ndarray) -> np.ndarray:
        """x = Psi(s), shape (n,)."""

    @abstractmethod
    def state_from_x(self, x: np.ndarray) -> np.ndarray:
        """s = Psi^-1(x); x of shape (n,) or (n, N)."""

    @abstractmethod
    def omega1(self, s: np.ndarray) -> np.ndarray:
        """Omega1(s), shape (2, 2): nu = Omega1 u."""

    @abstractmethod
    def u_from_nu(self, s: np.ndarray, nu: np.ndarray) -> np.ndarray:
        """u = Omega1^-1 nu, shape (2,)."""

    @abstractmethod
    def nu_from_u(self, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        """nu = Omega1 u, shape (2,)."""

    @abstractmethod
    def omega1_dot_u(self, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        """(d/dt Omega1) u along the motion with input u, shape (2,)."""

    def nu_dot(self, s: np.ndarray, u: np.ndarray, u_dot: np.ndarray) -> np.ndarray:
        """nu' = Omega1 u' + (d/dt Omega1) u."""
        return self.omega1(s) @ u_dot + self.omega1_dot_u(s, u)

    def chained_floats(self, s, nu1: float, nu2: float) -> tuple[list[float], float, float]:
        """(x = Psi(s) as a list of n floats, u1, u2) with (u1, u2) = Omega1(s)^-1 (nu1, nu2).

        The control step's hot path: s is a sequence of floats (a tuple), nothing is an array.
        """
        s = np.asarray(s, dtype=float)
        u = self.u_from_nu(s, np.array([nu1, nu2]))
        return self.psi(s).tolist(), float(u[0]), float(u[1])

    def nu_dot_floats(self, s, u1: float, u2: float, du1: float, du2: float) -> tuple[float, float]:
        """nu' = Omega1(s) u' + (d/dt Omega1) u for u = (u1, u2), u' = (du1, du2), as two floats."""
        out = self.nu_dot(np.asarray(s, dtype=float), np.array([u1, u2]), np.array([du1, du2]))
        return float(out[0]), float(out[1])

    @abstractmethod
    def singular_mask(self, S: np.ndarray) -> np.ndarray:
        """For states S (N, k): which are too near a singularity, shape (N,) bool."""

    @abstractmethod
    def singularity(self, s: np.ndarray) -> str | None:
        """Why s is too near a singularity of the transform, or None."""

    def vehicle_parameters(self) -> dict[str, float]:
        """The vehicle geometry the transform is built on (a vehicle checks it fits its own)."""
        return {}


@dataclass(frozen=True)
class XAligned(ChainedTransform):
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
    u1_hint: str = "keep moving along the reference frame's x axis (a nonzero speed)"
    units: tuple[str, ...] = ("m", "1", "m")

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

    def chained_floats(self, s, nu1, nu2):
        """(x, u1, u2) in plain floats (see :meth:`ChainedTransform.chained_floats`)."""
        c = math.cos(s[2])
        return [s[0], math.tan(s[2]), s[1]], nu1 * c, nu2 / (c * c)

    def nu_dot_floats(self, s, u1, u2, du1, du2):
        """:meth:`nu_dot` in plain floats."""
        c, sn = math.cos(s[2]), math.sin(s[2])
        c2 = c * c
        omega = u2 * c2
        return du1 / c + sn / c2 * omega * u1, du2 * c2 - 2.0 * c * sn * omega * u2

    def singular_mask(self, S: np.ndarray) -> np.ndarray:
        """For states S (N, 3): which are too near the singularity (vectorised :meth:`singularity`)."""
        return np.abs(wrap_angle(S[:, 2])) > self.max_heading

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
class Heading(ChainedTransform):
    """Heading chained form of the unicycle: x1 = th, x2 = x cos th + y sin th, x3 = x sin th - y cos th."""

    name: str = "heading"
    n: int = 3
    angle_coordinate: int | None = 0  # x1 is an angle: errors in it are wrapped
    u1_hint: str = "keep turning (a nonzero yaw rate)"
    units: tuple[str, ...] = ("rad", "m", "m")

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

    def chained_floats(self, s, nu1, nu2):
        """(x, u1, u2) in plain floats (see :meth:`ChainedTransform.chained_floats`)."""
        c, sn = math.cos(s[2]), math.sin(s[2])
        x3 = s[0] * sn - s[1] * c
        return [s[2], s[0] * c + s[1] * sn, x3], nu2, nu1 - x3 * nu2

    def nu_dot_floats(self, s, u1, u2, du1, du2):
        """:meth:`nu_dot` in plain floats."""
        c, sn = math.cos(s[2]), math.sin(s[2])
        x2, x3 = s[0] * c + s[1] * sn, s[0] * sn - s[1] * c
        return x3 * du1 + du2 + x2 * u1 * u1, du1

    def singular_mask(self, S: np.ndarray) -> np.ndarray:
        """The heading transform is global: never singular."""
        return np.zeros(len(S), dtype=bool)

    def singularity(self, s: np.ndarray) -> str | None:
        """The heading transform is global: never singular."""
        return None


@dataclass(frozen=True)
class CarXAligned(ChainedTransform):
    """Chained form of the car-like (rear-axle midpoint, wheelbase L, steering angle phi), n = 4.

    x = (x, tan(phi) / (L cos^3 th), tan th, y),  u1 = v cos th,  u2 = x2'.
    s = (x, y, th, phi), nu = (v, phi'). Then th' = v tan(phi) / L and

        u2 = phi' / (L cos^2 phi cos^3 th) + 3 v tan^2(phi) sin th / (L^2 cos^4 th),

    so nu = Omega1 u with Omega1 = [[1 / cos th, 0], [-3 sin^2 phi sin th / (L cos^2 th), L cos^2 phi cos^3 th]].
    Singular at |th| = pi/2 and |phi| = pi/2: states beyond ``max_heading`` / ``max_steering`` are refused.
    """

    wheelbase: float = 0.5
    max_heading: float = np.deg2rad(80.0)
    max_steering: float = np.deg2rad(60.0)
    name: str = "car-x-aligned"
    n: int = 4
    angle_coordinate: int | None = None
    u1_hint: str = "keep moving along the reference frame's x axis (a nonzero speed)"
    units: tuple[str, ...] = ("m", "1/m", "1", "m")

    def psi(self, s: np.ndarray) -> np.ndarray:
        """x = Psi(s), shape (4,): (m, 1/m, 1, m)."""
        c = math.cos(s[2])
        return np.array([s[0], math.tan(s[3]) / (self.wheelbase * c**3), math.tan(s[2]), s[1]])

    def state_from_x(self, x: np.ndarray) -> np.ndarray:
        """s = Psi^-1(x) = (x1, x4, atan x3, atan(L x2 cos^3 th)); works on (4,) or (4, N)."""
        th = np.arctan(x[2])
        return np.array([x[0], x[3], th, np.arctan(self.wheelbase * x[1] * np.cos(th) ** 3)])

    def omega1(self, s: np.ndarray) -> np.ndarray:
        """Omega1(s), shape (2, 2): nu = Omega1 u."""
        L, c, sn = self.wheelbase, math.cos(s[2]), math.sin(s[2])
        sp, cp = math.sin(s[3]), math.cos(s[3])
        return np.array([[1.0 / c, 0.0], [-3.0 * sp * sp * sn / (L * c * c), L * cp * cp * c**3]])

    def u_from_nu(self, s: np.ndarray, nu: np.ndarray) -> np.ndarray:
        """u = Omega1^-1 nu."""
        L, c, sn = self.wheelbase, math.cos(s[2]), math.sin(s[2])
        tp, cp = math.tan(s[3]), math.cos(s[3])
        return np.array([nu[0] * c, nu[1] / (L * cp * cp * c**3) + 3.0 * nu[0] * tp * tp * sn / (L * L * c**4)])

    def nu_from_u(self, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        return self.omega1(s) @ u

    def vehicle_parameters(self) -> dict[str, float]:
        return {"wheelbase": self.wheelbase}

    def omega1_dot_u(self, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        """(d/dt Omega1) u along the motion nu = Omega1 u (th' = v tan phi / L, phi' = nu2)."""
        L, c, sn = self.wheelbase, math.cos(s[2]), math.sin(s[2])
        sp, cp = math.sin(s[3]), math.cos(s[3])
        v = u[0] / c
        phi_dot = -3.0 * sp * sp * sn / (L * c * c) * u[0] + L * cp * cp * c**3 * u[1]
        th_dot = v * sp / (cp * L)
        d11 = sn / (c * c) * th_dot
        d21 = (-3.0 * sp * sp / L * (c * c + 2.0 * sn * sn) / c**3 * th_dot
               - 6.0 * sp * cp * sn / (L * c * c) * phi_dot)
        d22 = -3.0 * L * cp * cp * c * c * sn * th_dot - 2.0 * L * c**3 * cp * sp * phi_dot
        return np.array([d11 * u[0], d21 * u[0] + d22 * u[1]])

    def chained_floats(self, s, nu1, nu2):
        """(x, u1, u2) in plain floats (see :meth:`ChainedTransform.chained_floats`)."""
        L, c, sn = self.wheelbase, math.cos(s[2]), math.sin(s[2])
        tp, cp = math.tan(s[3]), math.cos(s[3])
        c3 = c**3
        return ([s[0], tp / (L * c3), math.tan(s[2]), s[1]], nu1 * c,
                nu2 / (L * cp * cp * c3) + 3.0 * nu1 * tp * tp * sn / (L * L * c**4))

    def nu_dot_floats(self, s, u1, u2, du1, du2):
        """nu' = Omega1 u' + (d/dt Omega1) u in plain floats (the formulas of :meth:`omega1` and
        :meth:`omega1_dot_u`, with their common factors computed once)."""
        L, c, sn = self.wheelbase, math.cos(s[2]), math.sin(s[2])
        sp, cp = math.sin(s[3]), math.cos(s[3])
        c2, c3 = c * c, c**3
        o21, o22 = -3.0 * sp * sp * sn / (L * c2), L * cp * cp * c3
        phi_dot = o21 * u1 + o22 * u2
        th_dot = u1 / c * sp / (cp * L)
        d21 = (-3.0 * sp * sp / L * (c2 + 2.0 * sn * sn) / c3 * th_dot - 6.0 * sp * cp * sn / (L * c2) * phi_dot)
        d22 = -3.0 * L * cp * cp * c2 * sn * th_dot - 2.0 * L * c3 * cp * sp * phi_dot
        return du1 / c + sn / c2 * th_dot * u1, o21 * du1 + o22 * du2 + d21 * u1 + d22 * u2

    def singular_mask(self, S: np.ndarray) -> np.ndarray:
        """For states S (N, 4): which are too near a singularity (vectorised :meth:`singularity`)."""
        return (np.abs(wrap_angle(S[:, 2])) > self.max_heading) | (np.abs(S[:, 3]) > self.max_steering)

    def singularity(self, s: np.ndarray) -> str | None:
        """Why s is too near a singularity (|th| or |phi| near pi/2), or None."""
        th, phi = float(wrap_angle(float(s[2]))), float(s[3])
        if abs(th) > self.max_heading:
            return (f"heading {th:.4f} rad is beyond {self.max_heading:.4f} rad, near the car chained form's "
                    "singularity |th| = pi/2; use a path whose slope stays small or a smaller heading offset")
        if abs(phi) > self.max_steering:
            return (f"steering angle {phi:.4f} rad is beyond {self.max_steering:.4f} rad, near the car chained "
                    "form's singularity |phi| = pi/2; use a path of smaller curvature or softer gains")
        return None


TRANSFORMS = {"x-aligned": XAligned, "heading": Heading, "car-x-aligned": CarXAligned}


def make_transform(name: str, **params):
    """A transform by name (``params`` such as ``wheelbase`` go to its constructor)."""
    try:
        return TRANSFORMS[name](**params)
    except KeyError:
        raise OptionError(f"unknown chained transform {name!r}; choose one of {list(TRANSFORMS)}",
                          option="transform", value=name, known=list(TRANSFORMS)) from None


# ---------------------------------------------------------------- batched forms (a run's post-processing)
def _heading_inputs_many(tr, S, U, UD):
    """:meth:`Heading.nu_from_u` and :meth:`Heading.nu_dot` on rows:
    nu = (x3 u1 + u2, u1), nu' = (x3 u1' + u2' + x2 u1^2, u1')."""
    c, sn = np.cos(S[:, 2]), np.sin(S[:, 2])
    x2, x3 = S[:, 0] * c + S[:, 1] * sn, S[:, 0] * sn - S[:, 1] * c
    u0, u1, ud0, ud1 = U[:, 0], U[:, 1], UD[:, 0], UD[:, 1]
    return np.column_stack((x3 * u0 + u1, u0)), np.column_stack((x3 * ud0 + ud1 + x2 * u0 * u0, ud0))


def _x_aligned_inputs_many(tr, S, U, UD):
    """:meth:`XAligned.nu_from_u` and :meth:`XAligned.nu_dot` on rows (th' = omega = u2 cos^2 th)."""
    c, sn = np.cos(S[:, 2]), np.sin(S[:, 2])
    c2 = c * c
    u0, u1, ud0, ud1 = U[:, 0], U[:, 1], UD[:, 0], UD[:, 1]
    omega = u1 * c2
    return (np.column_stack((u0 / c, u1 * c * c)),
            np.column_stack((ud0 / c + sn / c2 * omega * u0, ud1 * c2 - 2.0 * c * sn * omega * u1)))


def _car_inputs_many(tr, S, U, UD):
    """:meth:`CarXAligned.nu_from_u` (Omega1 u) and its nu' = Omega1 u' + Omega1' u (the formulas of
    :meth:`CarXAligned.nu_dot_floats`) on rows."""
    L, c, sn = tr.wheelbase, np.cos(S[:, 2]), np.sin(S[:, 2])
    sp, cp = np.sin(S[:, 3]), np.cos(S[:, 3])
    c2, c3 = c * c, c**3
    o11, o21, o22 = 1.0 / c, -3.0 * sp * sp * sn / (L * c2), L * cp * cp * c3
    u0, u1, ud0, ud1 = U[:, 0], U[:, 1], UD[:, 0], UD[:, 1]
    phi_dot = o21 * u0 + o22 * u1
    th_dot = u0 / c * sp / (cp * L)
    d21 = (-3.0 * sp * sp / L * (c2 + 2.0 * sn * sn) / c3 * th_dot - 6.0 * sp * cp * sn / (L * c2) * phi_dot)
    d22 = -3.0 * L * cp * cp * c2 * sn * th_dot - 2.0 * L * c3 * cp * sp * phi_dot
    return (np.column_stack((o11 * u0, phi_dot)),
            np.column_stack((ud0 / c + sn / c2 * th_dot * u0, o21 * ud0 + o22 * ud1 + d21 * u0 + d22 * u1)))


#: Shipped transform class -> its (nu, nu') on rows of (S, u, u'); any other transform goes state by state.
_INPUTS_MANY = {Heading: _heading_inputs_many, XAligned: _x_aligned_inputs_many, CarXAligned: _car_inputs_many}


def inputs_many(transform, S: np.ndarray, U: np.ndarray, UD: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """nu = Omega1(s) u and nu' = Omega1(s) u' + (d/dt Omega1) u at N states; each (N, 2).

    Parameters
    ----------
    transform : ChainedTransform
    S : ndarray, shape (N, k)
        Vehicle states in the transform's frame.
    U, UD : ndarray, shape (N, 2)
        u and u' at those states.

    The shipped transforms on whole columns (their scalar formulas, numpy's cos and sin); another
    transform (or a subclass) through its own ``nu_from_u`` and ``nu_dot``, row by row.
    """
    batched = _INPUTS_MANY.get(type(transform))
    if batched is not None:
        return batched(transform, S, U, UD)
    nu = np.array([transform.nu_from_u(s, u) for s, u in zip(S, U)], dtype=float).reshape(len(S), 2)
    nu_dot = np.array([transform.nu_dot(s, u, ud) for s, u, ud in zip(S, U, UD)], dtype=float).reshape(len(S), 2)
    return nu, nu_dot
