"""Vehicle classes: how a wheeled base moves, which chained forms fit it, and how it is recognised.

A class gives the data (frame, inputs nu, base map, chained transforms, recognition rule); the mechanism that
completes R(q), nu from v and the accelerations is shared (:class:`Vehicle`). This module holds that mechanism and
the differential drive; the steered cars are in :mod:`.cars`, the choice of a class for a wheel layout in
:mod:`.recognition`. See docs/model.md ("Vehicles").
"""

from __future__ import annotations

import functools
import math
from abc import ABC, abstractmethod
from typing import ClassVar

import numpy as np
import pinocchio as pin

from ..errors import VehicleError
from ..linalg import solve_spd
from .axles import axle_geometry, coaxial_reason, left_right, offset_map
from .chained import ChainedTransform, Heading, XAligned
from .constraints import RollingConstraints
from .detection import WheelLayout
from .joints import JointLayout
from .linkage import AckermannLinkage
from .roots import RootCoordinates
from .steering import SteeringExpansion
from .wheels import SteeringJoint, Wheel

__all__ = ["Vehicle", "DifferentialDrive"]


class Vehicle(ABC):
    """A vehicle class: the kinematics R(q), R' nu and nu from v, its chained transforms, its rule.

    Subclasses give the data (``base_map``, the state, the transforms, the recognition rule); the
    null space, the projection and the accelerations are built here for all of them.

    Parameters
    ----------
    root : RootCoordinates
    joints : JointLayout
    constraints : RollingConstraints
    driven : list of str
        Wheel joints with a motor.
    steering : list of SteeringJoint
    offset : ndarray, shape (3,)
        Vehicle frame in the base frame: (x m, y m, heading rad).
    track : float
        Distance between the driven wheels' contact points, m.
    """

    name: ClassVar[str]
    chained_dim: ClassVar[int]
    inputs: ClassVar[tuple[str, ...]]
    #: Names of the chained transforms that fit (see :meth:`transform`).
    transforms: ClassVar[tuple[str, ...]]
    #: The shipped reference the CLI tracks by default.
    default_reference: ClassVar[str]
    registry: ClassVar[dict[str, type[Vehicle]]] = {}

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if "name" in cls.__dict__:  # a shared base of several classes (no name of its own) is no class
            Vehicle.registry[cls.name] = cls

    def __init__(self, root: RootCoordinates, joints: JointLayout, constraints: RollingConstraints,
                 driven: list[str], steering: list[SteeringJoint], offset, track: float):
        self.root, self.joints, self.constraints = root, joints, constraints
        self.wheels: list[Wheel] = constraints.wheels
        self.driven = list(driven)
        self.steering = list(steering)
        self.offset = np.asarray(offset, dtype=float)
        self.track = float(track)
        self._ox, self._oy, self._oth = (float(o) for o in self.offset)
        self._map = offset_map(self.offset)
        nv = constraints.model.nv
        self.k = 2 + joints.nf
        self.constant = constraints.constant
        w = np.ones(nv)
        w[2] = (0.5 * self.track) ** 2
        for wh in self.wheels:
            w[wh.idx_v] = wh.radius**2
        #: W (nv,): the projection's diagonal weights (module docstring).
        self.weights = w
        q0 = pin.neutral(constraints.model)
        J = constraints.jacobian_body(q0)
        # the spin columns of J do not depend on q (steering turns the rows, not the spin entries)
        #: J_spin^+: the wheel spin rates the rolling rows leave, per unit of the other rates (the linkage row has
        #: no spin column: its column is exactly zero).
        self.spin_pinv = np.linalg.pinv(J[:, joints.spin])
        if constraints.linkage_row is not None:
            self.spin_pinv[:, constraints.linkage_row] = 0.0
        self._others = joints.others
        self._cache = (None, None, None)
        R0 = self.null_space_from(J, self.state(q0))
        self._check_rolls(q0, J, R0)
        #: R_b and the projection P (nu = P v_b) when they are constant (wheels on the base), else None.
        self.constant_null_space = self.constant_projection = None
        if self.constant:
            R0.flags.writeable = False
            P = self._projection(R0)
            P.flags.writeable = False
            self._R_const = self.constant_null_space = R0
            self._P_const = self.constant_projection = P

    def _steering_samples(self, q0: np.ndarray) -> list[np.ndarray]:
        """Configurations across the steering range that :meth:`_check_rolls` checks: every steering joint at
        -0.9, -0.45, 0.45 and 0.9 of its limits' half range (at most +-1.2 rad) about their middle."""
        model = self.constraints.model
        out = []
        for frac in (-0.9, -0.45, 0.45, 0.9):
            q = q0.copy()
            for st in self.steering:
                lo, hi = max(model.lowerPositionLimit[st.idx_q], -1.2), min(model.upperPositionLimit[st.idx_q], 1.2)
                q[st.idx_q] = 0.5 * (lo + hi) + frac * 0.5 * (hi - lo)
            if self.steering:
                out.append(q)
        return out

    def _check_rolls(self, q0: np.ndarray, J0: np.ndarray, R0: np.ndarray) -> None:
        """|J R| <= 1e-9 at the neutral configuration and, for steered wheels, across the steering range
        (:meth:`_steering_samples`): the class's kinematics must fit the wheels' constraints."""
        checks = [(q0, J0, R0)]
        for q in self._steering_samples(q0):
            J = self.constraints.jacobian_body(q)
            checks.append((q, J, self.null_space_from(J, self.state(q))))
        for q, J, R in checks:
            residual = float(np.abs(J @ R).max()) if R.size else 0.0
            if residual > 1e-9:
                angles = [round(float(q[st.idx_q]), 4) for st in self.steering]
                raise VehicleError(
                    f"the wheels {[w.joint_name for w in self.wheels]} cannot roll as a {self.name}: |J R| = "
                    f"{residual:.3g} at steering joint angles {angles} rad (the wheels' constraints disagree "
                    "with its motion)")

    # ------------------------------------------------------------------ recognition
    @classmethod
    @abstractmethod
    def mismatch(cls, layout: WheelLayout) -> str | None:
        """Why the wheel layout is not this vehicle class, or None when it is."""

    @classmethod
    @abstractmethod
    def ordered(cls, layout: WheelLayout) -> list[str]:
        """The rolling wheels' joints in the class's order (a layout :meth:`mismatch` accepted)."""

    @classmethod
    def linkage_for(cls, layout: WheelLayout, steering: dict) -> AckermannLinkage | None:
        """The holonomic linkage between the layout's steering joints (name -> SteeringJoint) that the class
        holds as a constraint row, or None (the default: no linkage)."""
        return None

    def kinematic_configuration(self, q, phi: float | None = None):
        """The configuration the vehicle's kinematics (J_b, R_b, the accelerations) are evaluated at for the state
        at q: q itself (the default), or, for joints held by a linkage, q with them on it at the state's steering
        angle (``phi``, default the state's), so that J R = 0 holds at every state (the law's model; the plant keeps
        the joints' own angles)."""
        return q

    def kinematic_configurations(self, Q: np.ndarray, phi: np.ndarray) -> np.ndarray:
        """:meth:`kinematic_configuration` of every row of Q (N, nq), at the states' steering angles phi (N,)."""
        return Q

    def kinematic_jacobian_body(self, q) -> np.ndarray:
        """J_body at :meth:`kinematic_configuration` (q): the rows R_b is the null space of, shape (m, nv)."""
        return self.constraints.jacobian_body(self.kinematic_configuration(q))

    def random_shape(self, rng: np.random.Generator) -> float | None:
        """A random steering coordinate for :meth:`Robot.random_configuration`, or None where the joints' own
        uniform samples are the state (the default; no number is drawn)."""
        return None

    @classmethod
    @abstractmethod
    def from_layout(cls, layout: WheelLayout, root: RootCoordinates, joints: JointLayout,
                    constraints: RollingConstraints, steering: dict[str, SteeringJoint]) -> Vehicle:
        """Build the vehicle from a layout :meth:`mismatch` accepted (constraints in :meth:`ordered` order)."""

    # ------------------------------------------------------------------ data of the class
    @abstractmethod
    def state(self, q: np.ndarray) -> np.ndarray:
        """Vehicle state s in the world: (x, y, th) of the vehicle frame (+ shape coordinates)."""

    @abstractmethod
    def set_shape(self, q: np.ndarray, s: np.ndarray) -> None:
        """Write the shape coordinates of s (a steering angle) into q, in place."""

    @abstractmethod
    def base_map(self, s: np.ndarray) -> np.ndarray:
        """Base body velocity (vx, vy, omega) per unit (nu_1, nu_2); shape (3, 2)."""

    @abstractmethod
    def base_map_dot(self, s: np.ndarray, nu: np.ndarray) -> np.ndarray:
        """(d/dt base_map) nu along the motion, shape (3,)."""

    @abstractmethod
    def steering_columns(self, s: np.ndarray) -> tuple[tuple[int, int, float], ...]:
        """(velocity index, input column, factor): v[index] = factor * nu[column] for each steering joint at the
        state s (a joint's sign for a steering joint that is the steering angle itself)."""

    def steering_drift(self, s: np.ndarray, nu: np.ndarray) -> tuple[tuple[int, float], ...]:
        """(velocity index, (d/dt factor) nu[column]) of each steering joint whose :meth:`steering_columns` factor
        changes with the state (none by default): its acceleration is factor nu' + this, rad/s^2."""
        return ()

    # the steering expansion's data (model/steering.py): R_b's non-spin rows as sums of fixed matrices
    def map_terms(self) -> tuple[np.ndarray, list[tuple]]:
        """R_b's rows other than the wheel spins as sum_b g_b(s) M_b: (M (p, nv, k), the functions' names
        ``("one",)`` first); see :meth:`map_functions`. Default: a constant map (``base_map`` at the neutral
        state, no steering)."""
        nv = self.constraints.model.nv
        M = np.zeros((1, nv, self.k))
        M[0, :3, :2] = self.base_map(None)
        for col, i in enumerate(self.joints.free):
            M[0, i, 2 + col] = 1.0
        return M, [("one",)]

    def map_functions(self, phi: float) -> list[float]:
        """The g_b of :meth:`map_terms` at the steering angle phi (rad), in its order."""
        return [1.0]

    def map_functions_many(self, phi: np.ndarray) -> np.ndarray:
        """:meth:`map_functions` at every angle of phi (N,), shape (N, p)."""
        return np.ones((len(phi), 1))

    def map_dot_many(self, S: np.ndarray, NU: np.ndarray) -> np.ndarray:
        """:meth:`map_dot` at every row of the states S (N, 3 or 4) and inputs NU (N, k), shape (N, n)."""
        return np.array([self.map_dot(s, n) for s, n in zip(S, NU)], dtype=float).reshape(len(S), -1)

    def map_dot_rows(self) -> list[int]:
        """Velocity indices of the rows whose map changes along the motion (the base's three, then steering joints
        with a varying factor): :meth:`map_dot` gives (d/dt map) nu on them."""
        return [0, 1, 2]

    def map_dot(self, s, nu) -> np.ndarray:
        """(d/dt R_others) nu on :meth:`map_dot_rows`, shape (len(map_dot_rows()),)."""
        return self.base_map_dot(s, nu)

    @abstractmethod
    def transform(self, name: str | None = None) -> ChainedTransform:
        """The chained transform ``name`` built for this vehicle (default: the first that fits).

        Raises
        ------
        VehicleError
            ``name`` does not fit this vehicle class (the message lists those that do).
        """

    @property
    def yaw_rate_map(self) -> np.ndarray:
        """Base body velocity (vx m/s, vy m/s, omega rad/s) per unit yaw rate of the vehicle frame, shape (3,)."""
        return offset_map(self.offset)[:, 1]

    def describe(self) -> list[str]:
        """Geometry lines for a summary."""
        return [f"track {self.track:.4f} m", f"frame offset {(np.round(self.offset, 4) + 0.0).tolist()} (m, m, rad)"]

    # ------------------------------------------------------------------ shared mechanism
    def pose(self, q: np.ndarray) -> np.ndarray:
        """(x m, y m, th rad) of the vehicle frame in the world."""
        return np.array(self.pose_floats(q))

    def pose_floats(self, q) -> tuple[float, float, float]:
        """:meth:`pose` as a tuple of plain floats (the control step's hot path); q (nq,) an array or a list of
        floats (``q.tolist()``)."""
        x, y, th, c, s = self.root.pose_floats(q)
        ox, oy = self._ox, self._oy
        return x + c * ox - s * oy, y + s * ox + c * oy, th + self._oth

    def state_floats(self, q) -> tuple[float, ...]:
        """:meth:`state` as a tuple of plain floats (the control step's hot path); q as :meth:`pose_floats`'s."""
        return self.pose_floats(q)

    @functools.cached_property
    def steering_expansion(self) -> SteeringExpansion | None:
        """J_b, R_b and the drift as sums over the steering basis (model/steering.py), built on first use;
        None when the vehicle is constant, or the sums do not reproduce its generic builders."""
        if self.constant:
            return None
        try:
            return SteeringExpansion(self)
        except VehicleError:
            return None

    def configuration(self, q: np.ndarray, s: np.ndarray) -> np.ndarray:
        """q (a copy) with the vehicle state s; joints other than base and shape as in q."""
        q = np.array(q, dtype=float)
        tb = s[2] - self._oth
        c, sn = math.cos(tb), math.sin(tb)
        self.root.set_pose(q, s[0] - (c * self._ox - sn * self._oy), s[1] - (sn * self._ox + c * self._oy), tb)
        self.set_shape(q, s)
        return q

    def check_transform(self, transform: ChainedTransform) -> None:
        """Refuse a transform this vehicle cannot use (wrong form, or built on another geometry)."""
        if transform.name not in self.transforms:
            raise VehicleError(
                f"a {self.name} cannot track a reference in the {transform.name!r} chained form; it fits "
                f"{', '.join(repr(t) for t in self.transforms)} (e.g. nonholo_pin.SinePath(transform="
                f"robot.vehicle.transform({self.transforms[0]!r})))", transform=transform.name)
        mine = self.transform(transform.name).vehicle_parameters()
        for key, value in transform.vehicle_parameters().items():
            if abs(value - mine[key]) > 1e-9 * max(1.0, abs(mine[key])):
                raise VehicleError(
                    f"the {transform.name!r} transform is built with {key} = {value:g}, but this {self.name} has "
                    f"{key} = {mine[key]:g}; use robot.vehicle.transform({transform.name!r})", transform=transform.name)

    def null_space_from(self, J: np.ndarray, s: np.ndarray) -> np.ndarray:
        nv = J.shape[1]
        R = np.zeros((nv, self.k))
        R[:3, :2] = self.base_map(s)
        for iv, col, factor in self.steering_columns(s):
            R[iv, col] = factor
        for col, i in enumerate(self.joints.free):
            R[i, 2 + col] = 1.0
        R[self.joints.spin] = -self.spin_pinv @ (J[:, self._others] @ R[self._others])
        return R

    def _projection(self, R: np.ndarray) -> np.ndarray:
        """(R^T W R)^-1 R^T W, shape (k, nv)."""
        RtW = R.T * self.weights
        return solve_spd(RtW @ R, RtW, f"the {self.name}'s R^T W R (its inputs are not independent at this state)")

    def _at(self, q: np.ndarray):
        """(R_b, projection) at q, cached per steering configuration."""
        key = tuple(q[st.idx_q] for st in self.steering)
        if self._cache[0] != key:
            R = self.null_space_from(self.kinematic_jacobian_body(q), self.state(q))
            R.flags.writeable = False
            self._cache = (key, R, self._projection(R))
        return self._cache[1], self._cache[2]

    def null_space_body(self, q: np.ndarray) -> np.ndarray:
        """R in body-frame base coordinates, shape (nv, k): v_b = R_b nu (read-only)."""
        return self._R_const if self.constant else self._at(q)[0]

    def inputs_from_velocity(self, q: np.ndarray, v_b: np.ndarray) -> np.ndarray:
        """nu, shape (k,): the W-weighted projection of v_b onto the admissible velocities (module doc)."""
        return (self._P_const if self.constant else self._at(q)[1]) @ v_b

    def body_acceleration(self, q: np.ndarray, v_b: np.ndarray, nu: np.ndarray, nu_dot: np.ndarray) -> np.ndarray:
        """v_b' = R_b nu' + R_b' nu for v_b = R_b nu, analytic.

        Base and steering rows come from the class's ``base_map`` and ``base_map_dot``; the wheel spin
        rows are what the rolling constraints leave: J_spin a_spin = -(J' v_b + J_rest a_rest).
        """
        if self.constant:
            return self._R_const @ nu_dot
        s = self.state(q)
        a = np.zeros(v_b.shape[0])
        a[:3] = self.base_map(s) @ nu_dot[:2] + self.base_map_dot(s, nu)
        for iv, col, factor in self.steering_columns(s):
            a[iv] = factor * nu_dot[col]
        for iv, extra in self.steering_drift(s, nu):
            a[iv] += extra
        for col, i in enumerate(self.joints.free):
            a[i] = nu_dot[2 + col]
        qk = self.kinematic_configuration(q)
        J = self.constraints.jacobian_body(qk)
        rhs = self.constraints.drift_body(qk, v_b) + J[:, self._others] @ a[self._others]
        a[self.joints.spin] = -self.spin_pinv @ rhs
        return a




class DifferentialDrive(Vehicle):
    """Two coaxial driven wheels on the base; any further support adds no constraint."""

    name = "diffdrive"
    chained_dim = 3
    inputs = ("v_m_per_s", "omega_rad_per_s")
    transforms = ("heading", "x-aligned")
    default_reference = "circle"

    @classmethod
    def mismatch(cls, layout):
        if len(layout.fixed) != 2:
            return f"needs exactly two wheels on the base (a coaxial pair), found {len(layout.fixed)}"
        if layout.steered:
            n = len(layout.steered)
            return (f"has no steered wheel, but {n} {'was' if n == 1 else 'were'} found "
                    f"({', '.join(w.joint for w in layout.steered)})")
        return coaxial_reason(*layout.fixed)

    #: Which way is forward for an axle: the side of base +x (base +y when the axle lies along x).
    _FORWARD_HINT = np.array([1.0, 1e-9])

    @classmethod
    def ordered(cls, layout):
        left, right, _ = left_right(*layout.fixed, cls._FORWARD_HINT)
        return [left.joint, right.joint]

    @classmethod
    def from_layout(cls, layout, root, joints, constraints, steering):
        left, right, fwd = left_right(*layout.fixed, cls._FORWARD_HINT)
        mid, _, track = axle_geometry(left, right)
        return cls(root, joints, constraints, [left.joint, right.joint], [],
                   (mid[0], mid[1], math.atan2(fwd[1], fwd[0])), track)

    def state(self, q):
        return self.pose(q)

    def set_shape(self, q, s):
        pass

    def base_map(self, s):
        return self._map

    def base_map_dot(self, s, nu):
        return np.zeros(3)

    def steering_columns(self, s):
        return ()

    def transform(self, name=None):
        name = name or self.transforms[0]
        if name == "heading":
            return Heading()
        if name == "x-aligned":
            return XAligned()
        raise VehicleError(f"a {self.name} has no {name!r} chained form; it fits {', '.join(self.transforms)}",
                           transform=name)


