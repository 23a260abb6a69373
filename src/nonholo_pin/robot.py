"""A loaded wheeled robot: Pinocchio model, wheels, vehicle class, dynamics terms and constraints.

All methods take and return the model's own coordinates: for ``root="planar"``, q is a Lie-group
element (x, y, cos th, sin th, ...) and v = (vx_body, vy_body, omega, joint rates); for
``root="xyyaw"``, q = (x, y, th, joint angles) and v = q'. See :mod:`nonholo_pin.roots`.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from . import dynamics
from .constraints import independent_rows, rolling_drift, rolling_jacobian, row_labels
from .errors import NonholoError, VehicleError
from .roots import ROOTS, build_model, planar_to_xyyaw, root_link_name
from .sources import UrdfSource, read_urdf
from .urdf_params import parse_urdf, wheel_radius
from .vehicles import make_vehicle
from .wheels import Wheel, find_wheels, joint_frames_at_neutral

__all__ = ["Robot", "load_robot", "DEFAULT_WHEELS"]

#: Wheel joints looked for when none are named (the shipped diffdrive and tiago use these).
DEFAULT_WHEELS = ("wheel_left_joint", "wheel_right_joint")
#: What a named robot needs besides its URDF (data only; the mechanism is the same for all).
ROBOT_DEFAULTS = {
    "carlike": {"wheels": ("wheel_left_joint", "wheel_right_joint", "front_wheel_joint"),
                "steering": ("steering_joint",), "vehicle": "carlike"},
}



class SteeringJoint(NamedTuple):
    """A steering joint at the neutral configuration (base frame)."""

    name: str
    idx_q: int
    idx_v: int
    axis: np.ndarray  # (3,), unit
    centre: np.ndarray  # (3,), m


class _SteeredRows(NamedTuple):
    """The rows of one wheel on a steering joint, as functions of the steering angle (see _steered_rows)."""

    pos_long: int | None  # index among the kept rows, or None when dropped
    pos_lat: int | None
    L0: np.ndarray  # longitudinal row at phi = 0 without the spin column
    T0: np.ndarray  # lateral row at phi = 0
    S: np.ndarray  # the spin column of the longitudinal row
    idx_q: int
    idx_v: int
    sign: float  # +1 for a +z steering axis, -1 for -z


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
    vehicle : DifferentialDrive or CarLike
        The vehicle class (frame offset, geometry, input names).
    constraint_labels : list of str
        Physical meaning of each kept constraint row (``"<wheel joint>:longitudinal|lateral"``).
    dropped_rows : list of str
        Rolling rows removed as dependent on the kept ones.
    constant : bool
        J and R are constant in body-frame base coordinates (every wheel on the base).
    """

    def __init__(self, source: UrdfSource, root: str, wheel_names, radii, vehicle: str, steering_names=()):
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
        steering = self._steering_info(list(steering_names))
        self.steering_joints = [st.name for st in steering]
        self.vehicle = make_vehicle(vehicle, self.wheels, steering)
        self._offset = tuple(float(o) for o in self.vehicle.offset)
        self.constant = bool(self.vehicle.constant and all(w.on_base for w in self.wheels))

        q0 = self.neutral()
        J_all = rolling_jacobian(self.model, self.data, self.wheels, q0)
        kept = independent_rows(J_all)
        labels = row_labels(self.wheels)
        self.constraint_labels = [labels[i] for i in kept]
        self.dropped_rows = [labels[i] for i in range(len(labels)) if i not in kept]
        self._rows = kept
        taken = set(self.spin_indices) | {st.idx_v for st in steering}
        self._free_joint_ids = [
            j for j in range(1, self.model.njoints)
            if self.model.joints[j].idx_v >= 3 and self.model.joints[j].idx_v not in taken
        ]
        one_coord = all(self.model.joints[j].nq == 1 for j in self._free_joint_ids)
        self._free_idx_q = np.array([self.model.joints[j].idx_q for j in self._free_joint_ids], dtype=int) if one_coord else None
        self._spin = self.spin_indices
        self._others = [i for i in range(self.nv) if i not in set(self._spin)]
        # At th = 0 the model's J is the body-frame J, for both roots.
        self._J_body = J_all[kept].copy()
        self._J_body.flags.writeable = False
        k = 2 + len(self.free_indices)
        if self.nv - self.m != k:
            raise VehicleError(
                f"the wheels {[w.joint_name for w in self.wheels]} give {self.m} independent rolling "
                f"constraints on nv = {self.nv}, leaving {self.nv - self.m} motion directions, but a "
                f"{self.vehicle.name} has {k} (2 + {len(self.free_indices)} free joints): these wheels cannot form it"
            )
        self._steered = self._steered_rows(J_all, kept, steering)
        self._cache_J = self._cache_R = (None, None)
        self._Jspin_pinv = np.linalg.pinv(self._J_body[:, self._spin])  # spin columns do not depend on q
        self._R_body = self._null_space_from(self._J_body, self.vehicle_state(q0))
        residual = np.abs(self._J_body @ self._R_body).max()
        if residual > 1e-9:
            raise VehicleError(
                f"the wheels {[w.joint_name for w in self.wheels]} cannot roll as a {self.vehicle.name}: "
                f"|J R| = {residual:.3g} (the wheels' lateral constraints disagree with its motion)"
            )
        self._R_body.flags.writeable = False
        self._R_pinv = np.linalg.pinv(self._R_body)

    def _steered_rows(self, J_all, kept, steering):
        """Rows of wheels on a steering joint, as functions of the steering angle phi.

        A wheel whose steering axis is vertical and passes through its centre has its contact point
        on that axis: steering turns its rolling directions, e(phi) = Rot(phi) e(0), and moves no
        contact point. So its rows are  long(phi) = cos phi L0 + sin phi T0 + S,
        lat(phi) = -sin phi L0 + cos phi T0  (L0, T0: rows at phi = 0 without the spin column S),
        and d/dt of them is phi' times their rotation by 90 degrees. Exact; the generic frame-Jacobian
        rows are the reference tests compare against.
        """
        by_name = {st.name: st for st in steering}
        out = []
        for k, w in enumerate(self.wheels):
            if w.on_base:
                continue
            parent = self.model.names[self.model.parents[w.joint_id]]
            st = by_name.get(parent)
            if st is None:
                raise VehicleError(
                    f"wheel {w.joint_name!r} hangs on joint {parent!r}, which is not a steering joint; name it "
                    "with steering=[...] (--steering) or mount the wheel on the base"
                )
            if abs(abs(st.axis[2]) - 1.0) > 1e-6 or np.linalg.norm(st.centre[:2] - w.centre_base[:2]) > 1e-6:
                raise VehicleError(
                    f"wheel {w.joint_name!r}: its steering joint {parent!r} must have a vertical axis through the "
                    "wheel's centre (then steering moves no contact point)"
                )
            long0, lat0 = J_all[2 * k].copy(), J_all[2 * k + 1].copy()
            S = np.zeros(self.nv)
            S[w.idx_v] = long0[w.idx_v]
            L0 = long0 - S
            pos = [kept.index(i) if i in kept else None for i in (2 * k, 2 * k + 1)]
            out.append(_SteeredRows(pos[0], pos[1], L0, lat0, S, st.idx_q, st.idx_v, float(np.sign(st.axis[2]))))
        return out

    def _steering_info(self, names) -> list[SteeringJoint]:
        """The named steering joints, checked to be one-coordinate revolute joints."""
        out = []
        if not names:
            return out
        frame_of = joint_frames_at_neutral(self.model)
        for name in names:
            if not self.model.existJointName(name):
                raise VehicleError(
                    f"steering joint {name!r} not found; the model's joints are: {', '.join(self.joint_names())}"
                )
            jid = self.model.getJointId(name)
            jm = self.model.joints[jid]
            if jm.nq != 1 or jm.nv != 1:
                raise VehicleError(f"steering joint {name!r} ({jm.shortname()}) must be a revolute joint with limits")
            col, placement = frame_of(jid)
            out.append(SteeringJoint(name, jm.idx_q, jm.idx_v, col[3:], placement.translation.copy()))
        return out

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
    def steering_indices(self) -> list[int]:
        """Velocity indices of the steering joints."""
        return [iv for iv, _ in self.vehicle.steering_columns]

    @property
    def free_indices(self) -> list[int]:
        """Velocity indices of joints that are neither base, wheel spin nor steering (an arm, a head...)."""
        return [self.model.joints[j].idx_v for j in self._free_joint_ids]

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

    def vehicle_state(self, q: np.ndarray) -> np.ndarray:
        """The chained transform's input s: (x, y, th) (+ steering angle phi for a car-like vehicle)."""
        return self.vehicle.state(self.vehicle_pose(q), q)

    def configuration_from_state(self, s: np.ndarray, q_joints: np.ndarray | None = None) -> np.ndarray:
        """q with the vehicle state s (pose, and steering angle for a car-like vehicle)."""
        q = self.configuration(s[0], s[1], s[2], q_joints)
        if len(s) > 3:
            q[self.vehicle.steering_idx_q] = s[3]
        return q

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
        if self._free_idx_q is not None:  # all one-coordinate joints: one fancy index
            return q[self._free_idx_q]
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
        """Constant J in body-frame base coordinates, shape (m, nv) (read-only); only when ``constant``."""
        self._require_constant("J_body")
        return self._J_body

    @property
    def R_body(self) -> np.ndarray:
        """Constant R in body-frame base coordinates, shape (nv, nv - m) (read-only); only when ``constant``."""
        self._require_constant("R_body")
        return self._R_body

    def _require_constant(self, what):
        if not self.constant:
            raise VehicleError(f"{what}: J and R of a {self.vehicle.name} depend on q; call the (q)-methods")

    def _steering_key(self, q):
        return tuple(float(q[st.idx_q]) for st in self._steered)

    def constraint_jacobian_body(self, q: np.ndarray) -> np.ndarray:
        """J in body-frame base coordinates at q, shape (m, nv); depends on the steering angles only."""
        if self.constant:
            return self._J_body
        key = self._steering_key(q)
        if self._cache_J[0] == key:  # the control step asks several times at one q
            return self._cache_J[1]
        J = self._J_body.copy()
        for pos_long, pos_lat, L0, T0, S, iq, _, sign in self._steered:
            c, s = math.cos(sign * q[iq]), math.sin(sign * q[iq])
            if pos_long is not None:
                J[pos_long] = c * L0 + s * T0 + S
            if pos_lat is not None:
                J[pos_lat] = c * T0 - s * L0
        J.flags.writeable = False
        self._cache_J = (key, J)
        return J

    def constraint_drift_body(self, q: np.ndarray, v_b: np.ndarray) -> np.ndarray:
        """(d/dt J_body) v_b, shape (m,), m/s^2 (zero when ``constant``)."""
        out = np.zeros(self.m)
        for pos_long, pos_lat, L0, T0, _, iq, iv, sign in self._steered:
            c, s = math.cos(sign * q[iq]), math.sin(sign * q[iq])
            rate = sign * v_b[iv]
            l0, t0 = float(L0 @ v_b), float(T0 @ v_b)
            if pos_long is not None:
                out[pos_long] = rate * (c * t0 - s * l0)
            if pos_lat is not None:
                out[pos_lat] = -rate * (c * l0 + s * t0)
        return out

    def null_space_body(self, q: np.ndarray) -> np.ndarray:
        """R in body-frame base coordinates at q, shape (nv, nv - m): v_b = R_b nu."""
        if self.constant:
            return self._R_body
        key = self._steering_key(q)
        if self._cache_R[0] != key:  # R_b depends on the steering angles only
            R = self._null_space_from(self.constraint_jacobian_body(q), self.vehicle_state(q))
            R.flags.writeable = False
            self._cache_R = (key, R)
        return self._cache_R[1]

    def _null_space_from(self, J: np.ndarray, s: np.ndarray) -> np.ndarray:
        nv, spin, others = self.nv, self._spin, self._others
        R = np.zeros((nv, 2 + len(self._free_joint_ids)))
        R[:3, :2] = self.vehicle.base_map(s)
        for iv, col in self.vehicle.steering_columns:
            R[iv, col] = 1.0
        for col, i in enumerate(self.free_indices):
            R[i, 2 + col] = 1.0
        R[spin] = -self._Jspin_pinv @ (J[:, others] @ R[others])
        return R

    def inputs_from_velocity(self, q: np.ndarray, v_b: np.ndarray) -> np.ndarray:
        """nu = R_b^+ v_b: the vehicle's physical velocities and the free joints' rates."""
        if self.constant:
            return self._R_pinv @ v_b
        nu = np.empty(2 + len(self._free_joint_ids))
        nu[:2] = self.vehicle.inputs_from_body_velocity(self.vehicle_state(q), v_b)
        nu[2:] = v_b[self.free_indices]
        return nu

    def body_acceleration(self, q: np.ndarray, v_b: np.ndarray, nu: np.ndarray, nu_dot: np.ndarray) -> np.ndarray:
        """v_b' = R_b nu' + R_b' nu for v_b = R_b nu, analytic.

        Base and steering rows come from the vehicle class (``base_map``, ``base_map_dot``); the wheel
        spin rows are what the rolling constraints leave: J_spin a_spin = -(J' v_b + J_rest a_rest).
        """
        if self.constant:
            return self._R_body @ nu_dot
        s = self.vehicle_state(q)
        a = np.zeros(self.nv)
        a[:3] = self.vehicle.base_map(s) @ nu_dot[:2] + self.vehicle.base_map_dot(s, nu)
        for iv, col in self.vehicle.steering_columns:
            a[iv] = nu_dot[col]
        for col, i in enumerate(self.free_indices):
            a[i] = nu_dot[2 + col]
        J = self.constraint_jacobian_body(q)
        rhs = self.constraint_drift_body(q, v_b) + J[:, self._others] @ a[self._others]
        a[self._spin] = -self._Jspin_pinv @ rhs
        return a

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

        Planar root: J_body (constant when the wheels sit on the base; read-only then).
        x-y-yaw root: J_body Rot(th)^T on the base columns.
        """
        Jb = self.constraint_jacobian_body(q)
        if self.root == "planar":
            return Jb
        J = Jb.copy()
        J[:, :2] = Jb[:, :2] @ _rot(q[2]).T
        return J

    def constraint_drift(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """(d/dt J) v, shape (m,), m/s^2: the gamma of DESIGN.md section 6 without Baumgarte.

        Planar root: (d/dt J_body) v (zero when constant). x-y-yaw root: plus the rotation of the
        base columns, J_body d/dt(Rot(th)^T) v.
        """
        if self.root == "planar":
            return self.constraint_drift_body(q, v)
        th, w = q[2], v[2]
        c, s = math.cos(th), math.sin(th)
        d = w * np.array([-s * v[0] + c * v[1], -c * v[0] - s * v[1]])
        out = self.constraint_jacobian_body(q)[:, :2] @ d
        if not self.constant:
            out = out + self.constraint_drift_body(q, self.body_velocity(q, v))
        return out

    def constraint_jacobian_generic(self, q: np.ndarray) -> np.ndarray:
        """J(q) from the wheels' frame Jacobians at q (the reference the fast path is tested against)."""
        return rolling_jacobian(self.model, self.data, self.wheels, q)[self._rows]

    def constraint_drift_generic(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """(d/dt J) v from frame velocities and classical accelerations at q'' = 0 (reference)."""
        return rolling_drift(self.model, self.data, self.wheels, q, v)[self._rows]

    def null_space(self, q: np.ndarray) -> np.ndarray:
        """R(q), shape (nv, nv - m), with J R = 0: v = R (inputs, free joint rates)."""
        Rb = self.null_space_body(q)
        if self.root == "planar":
            return Rb
        R = Rb.copy()
        R[:2] = _rot(q[2]) @ Rb[:2]
        return R


def load_robot(
    source: str | os.PathLike,
    *,
    root: str = "planar",
    wheels: Sequence[str] | None = None,
    wheel_radius: float | Sequence[float] | None = None,
    vehicle: str | None = None,
    steering: Sequence[str] | None = None,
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
    vehicle : {"diffdrive", "carlike"}, optional
        Vehicle class; default ``"diffdrive"`` (``"carlike"`` for the shipped ``carlike`` robot).
    steering : sequence of str, optional
        Steering joint names (car-like: the front wheel's steering joint).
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
    preset = ROBOT_DEFAULTS.get(os.fspath(source), {})
    names = tuple(wheels) if wheels is not None else preset.get("wheels", DEFAULT_WHEELS)
    vehicle = vehicle or preset.get("vehicle", "diffdrive")
    if steering is None:
        steering = preset.get("steering", ()) if vehicle == preset.get("vehicle") else ()
    if wheel_radius is None or np.isscalar(wheel_radius):
        radii = [wheel_radius] * len(names)
    else:
        radii = list(wheel_radius)
        if len(radii) != len(names):
            raise NonholoError(f"{len(radii)} wheel radii given for {len(names)} wheels {list(names)}")
    return Robot(src, root, names, radii, vehicle, tuple(steering))
