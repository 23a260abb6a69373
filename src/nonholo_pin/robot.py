"""A loaded wheeled robot: Pinocchio model, wheels, vehicle class, dynamics terms and constraints.

All methods take and return the model's own coordinates: for ``root="planar"``, q is a Lie-group
element (x, y, cos th, sin th, ...) and v = (vx_body, vy_body, omega, joint rates); for
``root="xyyaw"``, q = (x, y, th, joint angles) and v = q'. See :mod:`nonholo_pin.roots`.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from . import dynamics
from .constraints import independent_rows, rolling_drift, rolling_jacobian, row_labels
from .errors import NonholoError, VehicleError
from .roots import ROOTS, build_model, planar_to_xyyaw, root_link_name
from .sources import UrdfSource, read_urdf
from .urdf_params import parse_urdf, wheel_radius
from .vehicles import make_vehicle
from .wheels import Wheel, find_wheels

__all__ = ["Robot", "load_robot", "DEFAULT_WHEELS"]

#: Wheel joints looked for when none are named (the shipped robots and tiago use these).
DEFAULT_WHEELS = ("wheel_left_joint", "wheel_right_joint")

_NULL_TOL = 1e-12


def _rot(th: float) -> np.ndarray:
    c, s = np.cos(th), np.sin(th)
    return np.array([[c, -s], [s, c]])


class Robot:
    """A wheeled robot loaded from a URDF (use :func:`load_robot`).

    Attributes
    ----------
    model : pinocchio.Model
    data : pinocchio.Data
        Scratch data for this robot's own calls (not thread-safe).
    root : str
        ``"planar"`` or ``"xyyaw"``.
    wheels : list of Wheel
    vehicle : DifferentialDrive
        The vehicle class (frame offset, track, input names).
    constraint_labels : list of str
        Physical meaning of each kept constraint row (``"<wheel joint>:longitudinal|lateral"``).
    dropped_rows : list of str
        Rolling rows removed as dependent on the kept ones.
    """

    def __init__(self, source: UrdfSource, root: str, wheel_names, radii, vehicle: str):
        import xml.etree.ElementTree as ET

        self.source = source
        self.root = root
        self.model, self.xml = build_model(source.xml, root)
        self.data = self.model.createData()
        self.urdf = parse_urdf(source.xml, str(source.path))
        top = root_link_name(ET.fromstring(source.xml.encode("utf-8")))
        self.root_link = top
        self.root_joint_id = self.model.frames[self.model.getFrameId(top)].parentJoint

        def radius_from_urdf(name, axis):
            return wheel_radius(self.urdf, name, self.urdf.joint_map[name].axis)

        self.wheels: list[Wheel] = find_wheels(self.model, wheel_names, radii, self.root_joint_id, radius_from_urdf)
        self.vehicle = make_vehicle(vehicle, self.wheels)
        self._offset = tuple(float(o) for o in self.vehicle.offset)
        if not all(w.on_base for w in self.wheels):
            raise VehicleError(
                f"vehicle class {vehicle!r} needs wheels mounted on the base (no joint between), but "
                f"{[w.joint_name for w in self.wheels if not w.on_base]} hang on other joints"
            )

        q0 = self.neutral()
        J_all = rolling_jacobian(self.model, self.data, self.wheels, q0)
        kept = independent_rows(J_all)
        labels = row_labels(self.wheels)
        self.constraint_labels = [labels[i] for i in kept]
        self.dropped_rows = [labels[i] for i in range(len(labels)) if i not in kept]
        self._rows = kept
        spin = set(self.spin_indices)
        self._free_joint_ids = [
            j for j in range(1, self.model.njoints)
            if self.model.joints[j].idx_v >= 3 and self.model.joints[j].idx_v not in spin
        ]
        # Wheels on the base: J is constant in body-frame base coordinates (it equals J at th = 0).
        self._J_body = J_all[kept].copy()
        self._J_body.flags.writeable = False
        self._R_body = self._build_null_space()
        self._R_body.flags.writeable = False

    # ------------------------------------------------------------------ sizes and layout
    @property
    def nq(self) -> int:
        return self.model.nq

    @property
    def nv(self) -> int:
        return self.model.nv

    @property
    def m(self) -> int:
        """Number of independent constraint rows."""
        return self._J_body.shape[0]

    @property
    def spin_indices(self) -> list[int]:
        """Velocity indices of the wheel spin joints."""
        return [w.idx_v for w in self.wheels]

    @property
    def free_indices(self) -> list[int]:
        """Velocity indices of joints that are neither base nor wheel spin (an arm, a head...)."""
        taken = {0, 1, 2, *self.spin_indices}
        return [i for i in range(self.nv) if i not in taken]

    @property
    def total_mass(self) -> float:
        """kg."""
        return float(sum(self.model.inertias[j].mass for j in range(self.model.njoints)))

    def joint_names(self) -> list[str]:
        return [self.model.names[j] for j in range(1, self.model.njoints)]

    # ------------------------------------------------------------------ configurations
    def neutral(self) -> np.ndarray:
        """Base at the origin heading along x, every joint at zero."""
        return pin.neutral(self.model)

    def base_pose(self, q: np.ndarray) -> np.ndarray:
        """(x m, y m, th rad) of the root link frame in the world."""
        if self.root == "planar":
            return np.array([q[0], q[1], math.atan2(q[3], q[2])])
        return np.array([q[0], q[1], q[2]])

    def vehicle_pose(self, q: np.ndarray) -> np.ndarray:
        """(x m, y m, th rad) of the vehicle frame (axle midpoint, heading) in the world."""
        if self.root == "planar":
            c, s, th = q[2], q[3], math.atan2(q[3], q[2])
        else:
            th = q[2]
            c, s = math.cos(th), math.sin(th)
        ox, oy, oth = self._offset
        return np.array([q[0] + c * ox - s * oy, q[1] + s * ox + c * oy, th + oth])

    def configuration(self, x: float, y: float, th: float, q_joints: np.ndarray | None = None) -> np.ndarray:
        """q with the vehicle frame at (x, y, th) and the other joints at ``q_joints`` (default neutral)."""
        q = self.neutral() if q_joints is None else np.array(q_joints, dtype=float)
        ox, oy, oth = self.vehicle.offset
        tb = th - oth
        c, s = np.cos(tb), np.sin(tb)
        bx, by = x - (c * ox - s * oy), y - (s * ox + c * oy)
        q[0], q[1] = bx, by
        if self.root == "planar":
            q[2], q[3] = c, s
        else:
            q[2] = tb
        return q

    def random_configuration(self, rng: np.random.Generator, xy_range: float = 2.0) -> np.ndarray:
        """A random q: base uniform in [-xy_range, xy_range]^2 and any heading; joints within limits
        (angles of unbounded joints uniform in [-pi, pi]). pin.randomConfiguration cannot be used for
        a planar root: its limits are +-DBL_MAX."""
        lo = np.where(np.isfinite(self.model.lowerPositionLimit), self.model.lowerPositionLimit, -np.pi)
        hi = np.where(np.isfinite(self.model.upperPositionLimit), self.model.upperPositionLimit, np.pi)
        lo, hi = np.maximum(lo, -np.pi), np.minimum(hi, np.pi)
        q = self.neutral()
        for j in range(1, self.model.njoints):
            jm = self.model.joints[j]
            iq = jm.idx_q
            if j == self.root_joint_id or iq < 3:
                continue
            if jm.nq == 2:
                a = rng.uniform(-np.pi, np.pi)
                q[iq : iq + 2] = np.cos(a), np.sin(a)
            else:
                q[iq : iq + jm.nq] = rng.uniform(lo[iq : iq + jm.nq], hi[iq : iq + jm.nq])
        return self.configuration(*rng.uniform(-xy_range, xy_range, 2), rng.uniform(-np.pi, np.pi), q)

    def textbook_state(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) in textbook coordinates (x, y, th, joint angles), v = q' (see roots module)."""
        if self.root == "xyyaw":
            return np.array(q, dtype=float), np.array(v, dtype=float)
        return planar_to_xyyaw(self.model, q, v)

    def free_positions(self, q: np.ndarray) -> np.ndarray:
        """Positions (rad or m) of the free joints (``free_indices`` order); angles of unbounded joints by atan2."""
        return np.array([self._free_position(q, j) for j in self._free_joint_ids])

    def _free_position(self, q, j):
        jm = self.model.joints[j]
        return np.arctan2(q[jm.idx_q + 1], q[jm.idx_q]) if jm.nq == 2 else q[jm.idx_q]

    def set_free_positions(self, q: np.ndarray, positions: np.ndarray) -> np.ndarray:
        """Copy of q with the free joints at ``positions``."""
        q = np.array(q, dtype=float)
        for j, p in zip(self._free_joint_ids, positions):
            jm = self.model.joints[j]
            if jm.nq == 2:
                q[jm.idx_q : jm.idx_q + 2] = np.cos(p), np.sin(p)
            else:
                q[jm.idx_q] = p
        return q

    # ------------------------------------------------------------------ body-frame base coordinates
    # The controller works in body-frame base coordinates, where J and R are constant: v_b = T^T v
    # with T = blockdiag(Rot(th), 1, I) for the x-y-yaw root and T = I for the planar root.
    def body_velocity(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """v_b = T(q)^T v."""
        if self.root == "planar":
            return v
        vb = np.array(v, dtype=float)
        c, s = np.cos(q[2]), np.sin(q[2])
        vb[0], vb[1] = c * v[0] + s * v[1], -s * v[0] + c * v[1]
        return vb

    def body_force(self, q: np.ndarray, f: np.ndarray) -> np.ndarray:
        """f_b = T(q)^T f (a generalized force in body-frame base coordinates)."""
        return self.body_velocity(q, f)

    def model_velocity(self, q: np.ndarray, v_b: np.ndarray) -> np.ndarray:
        """v = T(q) v_b."""
        if self.root == "planar":
            return v_b
        v = np.array(v_b, dtype=float)
        c, s = np.cos(q[2]), np.sin(q[2])
        v[0], v[1] = c * v_b[0] - s * v_b[1], s * v_b[0] + c * v_b[1]
        return v

    def model_acceleration(self, q: np.ndarray, v_b: np.ndarray, a_b: np.ndarray) -> np.ndarray:
        """v' = T a_b + T' v_b for the body-frame acceleration a_b at body-frame velocity v_b."""
        if self.root == "planar":
            return a_b
        a = self.model_velocity(q, a_b)
        c, s, w = np.cos(q[2]), np.sin(q[2]), v_b[2]
        a[0] += w * (-s * v_b[0] - c * v_b[1])
        a[1] += w * (c * v_b[0] - s * v_b[1])
        return a

    @property
    def J_body(self) -> np.ndarray:
        """Constant J in body-frame base coordinates, shape (m, nv) (read-only)."""
        return self._J_body

    @property
    def R_body(self) -> np.ndarray:
        """Constant R in body-frame base coordinates, shape (nv, nv - m) (read-only)."""
        return self._R_body

    # ------------------------------------------------------------------ dynamics terms
    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """D(q), shape (nv, nv), symmetric, kg / kg m / kg m^2."""
        return dynamics.mass_matrix(self.model, self.data, q)

    def coriolis_matrix(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """C(q, v), shape (nv, nv), with D' - 2C skew-symmetric."""
        return dynamics.coriolis_matrix(self.model, self.data, q, v)

    def coriolis_times_velocity(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """C(q, v) v, shape (nv,), N / N m."""
        return dynamics.coriolis_times_velocity(self.model, self.data, q, v)

    def nonlinear_effects(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """C(q, v) v + G(q), shape (nv,)."""
        return dynamics.nonlinear_effects(self.model, self.data, q, v)

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """G(q), shape (nv,)."""
        return dynamics.gravity(self.model, self.data, q)

    def inverse_dynamics(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """D(q) a + C(q, v) v + G(q), shape (nv,) (one RNEA pass)."""
        return dynamics.inverse_dynamics(self.model, self.data, q, v, a)

    # ------------------------------------------------------------------ constraints
    def constraint_jacobian(self, q: np.ndarray) -> np.ndarray:
        """J(q), shape (m, nv), full row rank; J v is the kept contact velocities in m/s.

        Planar root: constant (read-only array). x-y-yaw root: J_body Rot(th)^T on the base columns.
        """
        if self.root == "planar":
            return self._J_body
        J = self._J_body.copy()
        J[:, :2] = self._J_body[:, :2] @ _rot(q[2]).T
        return J

    def constraint_drift(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """(d/dt J) v, shape (m,), m/s^2: the gamma of DESIGN.md section 6 without Baumgarte.

        Zero for the planar root (J constant); for the x-y-yaw root the rotation of the base columns.
        """
        if self.root == "planar":
            return np.zeros(self.m)
        th, w = q[2], v[2]
        c, s = np.cos(th), np.sin(th)
        # d/dt (Rot(th)^T) v_xy = w * (-s vx + c vy, -c vx - s vy)
        d = w * np.array([-s * v[0] + c * v[1], -c * v[0] - s * v[1]])
        return self._J_body[:, :2] @ d

    def constraint_jacobian_generic(self, q: np.ndarray) -> np.ndarray:
        """J(q) from the wheels' frame Jacobians at q (the reference the fast path is tested against)."""
        return rolling_jacobian(self.model, self.data, self.wheels, q)[self._rows]

    def constraint_drift_generic(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """(d/dt J) v from frame velocities and classical accelerations at q'' = 0 (reference)."""
        return rolling_drift(self.model, self.data, self.wheels, q, v)[self._rows]

    def _build_null_space(self) -> np.ndarray:
        nv, J = self.nv, self._J_body
        spin, free = self.spin_indices, self.free_indices
        k = 2 + len(free)
        if nv - self.m != k:
            raise VehicleError(
                f"the wheels {[w.joint_name for w in self.wheels]} give {self.m} independent rolling "
                f"constraints on nv = {nv}, leaving {nv - self.m} motion directions, but a "
                f"{self.vehicle.name} has {k} (2 + {len(free)} free joints): these wheels cannot form it"
            )
        R = np.zeros((nv, k))
        R[:3, :2] = self.vehicle.base_map()
        for col, i in enumerate(free):
            R[i, 2 + col] = 1.0
        others = [i for i in range(nv) if i not in spin]
        R[spin] = -np.linalg.lstsq(J[:, spin], J[:, others] @ R[others], rcond=None)[0]
        residual = np.abs(J @ R).max()
        if residual > 1e-9:
            raise VehicleError(
                f"the wheels {[w.joint_name for w in self.wheels]} cannot roll as a {self.vehicle.name}: "
                f"|J R| = {residual:.3g} (the wheels' lateral constraints disagree with its motion)"
            )
        return R

    def null_space(self, q: np.ndarray) -> np.ndarray:
        """R(q), shape (nv, nv - m), with J R = 0: q' (or v) = R (v_fwd, omega, free joint rates)."""
        if self.root == "planar":
            return self._R_body
        R = self._R_body.copy()
        R[:2] = _rot(q[2]) @ self._R_body[:2]
        return R


def load_robot(
    source: str | os.PathLike,
    *,
    root: str = "planar",
    wheels: Sequence[str] | None = None,
    wheel_radius: float | Sequence[float] | None = None,
    vehicle: str = "diffdrive",
    package_dirs: Sequence[str | os.PathLike] | None = None,
) -> Robot:
    """Load a wheeled robot.

    Parameters
    ----------
    source : str or path-like
        A URDF path, or a known name (``"diffdrive"``, ``"tiago"``, ``"tiago_no_hand"``, ...; see
        :func:`nonholo_pin.sources.known_robot_names`).
    root : {"planar", "xyyaw"}
        Root joint: Pinocchio's planar Lie group (body-frame velocity), or x-y-yaw textbook
        coordinates (v = q').
    wheels : sequence of str, optional
        Wheel joint names; differential drive: (left, right). Default ``DEFAULT_WHEELS``.
    wheel_radius : float or sequence of float, optional
        Radius in metres (one for all, or one per wheel); default read from each wheel link's
        cylinder geometry.
    vehicle : str
        Vehicle class, ``"diffdrive"``.
    package_dirs : sequence of path-like, optional
        Extra directories for ``package://`` URIs.

    Returns
    -------
    Robot

    Examples
    --------
    >>> robot = load_robot("diffdrive")
    >>> robot.nq, robot.nv, robot.m
    (8, 5, 3)
    """
    if root not in ROOTS:
        raise NonholoError(f"root must be one of {ROOTS}, got {root!r}")
    src = read_urdf(source, package_dirs)
    names = tuple(wheels) if wheels is not None else DEFAULT_WHEELS
    if wheel_radius is None or np.isscalar(wheel_radius):
        radii = [wheel_radius] * len(names)
    else:
        radii = list(wheel_radius)
        if len(radii) != len(names):
            raise NonholoError(f"{len(radii)} wheel radii given for {len(names)} wheels {list(names)}")
    return Robot(src, root, names, radii, vehicle)
