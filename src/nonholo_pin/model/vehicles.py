"""Vehicle classes: how a wheeled base moves, which chained forms fit it, and how it is recognised.

A class gives the data (frame, inputs nu, base map, chained transforms, recognition rule); the mechanism that
completes R(q), nu from v and the accelerations is shared (:class:`Vehicle`). See docs/model.md ("Vehicles").
"""

from __future__ import annotations

import functools
import math
from abc import ABC, abstractmethod
from typing import ClassVar

import numpy as np
import pinocchio as pin

from ..errors import OptionError, VehicleError
from ..linalg import solve_spd
from .chained import CarXAligned, ChainedTransform, Heading, XAligned
from .constraints import RollingConstraints
from .detection import GROUND_TOL, WheelLayout
from .joints import JointLayout
from .linkage import AckermannLinkage
from .roots import RootCoordinates
from .steering import SteeringExpansion
from .wheels import SteeringJoint, Wheel

__all__ = ["Vehicle", "DifferentialDrive", "CarLike", "Ackermann", "select_vehicle", "explain_vehicle",
           "unsupported_base", "VEHICLE_CLASSES"]


def _axle_geometry(a, b):
    """(midpoint (2,), unit lateral (2,) from b to a, track) of two wheels given by centre/axis arrays."""
    lat = a.centre[:2] - b.centre[:2]
    track = float(np.linalg.norm(lat))
    return 0.5 * (a.centre[:2] + b.centre[:2]), (lat / track if track > 0 else lat), track


def _coaxial_reason(a, b) -> str | None:
    """Why two wheels (anything with ``centre``, ``axis``, ``joint``) are not one axle, or None."""
    _, lat, track = _axle_geometry(a, b)
    if track < 1e-6:
        return f"needs its two wheels on one axle, but {a.joint!r} and {b.joint!r} are at the same place"
    for w in (a, b):
        if abs(abs(w.axis[:2] @ lat) - 1.0) > 1e-6:
            return (f"needs its two wheels on one axle, but {a.joint!r} and {b.joint!r} are not coaxial (axis of "
                    f"{w.joint!r}: {np.round(w.axis, 4).tolist()}, line between centres: {np.round(lat, 4).tolist()})")
    return None


def _left_right(a, b, forward_hint):
    """(left, right, forward unit (2,)) of an axle: forward is the perpendicular on the side of ``forward_hint``."""
    _, lat, _ = _axle_geometry(a, b)
    fwd = np.array([lat[1], -lat[0]])  # lat points to a's side; fwd x lat = +z means a is on the left
    if fwd @ forward_hint < 0:
        return b, a, -fwd
    return a, b, fwd


def _offset_map(offset) -> np.ndarray:
    """Base body velocity (vx, vy, omega) per unit (v, omega) of the vehicle frame; shape (3, 2).

    The base origin sits at -m from the vehicle origin (m = offset[:2], base frame), so its velocity
    is v f + omega e_z x (-m), f the vehicle's forward direction.
    """
    mx, my, phi0 = offset
    return np.array([[math.cos(phi0), my], [math.sin(phi0), -mx], [0.0, 1.0]])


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
        self._map = _offset_map(self.offset)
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
        return _offset_map(self.offset)[:, 1]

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
        return _coaxial_reason(*layout.fixed)

    #: Which way is forward for an axle: the side of base +x (base +y when the axle lies along x).
    _FORWARD_HINT = np.array([1.0, 1e-9])

    @classmethod
    def ordered(cls, layout):
        left, right, _ = _left_right(*layout.fixed, cls._FORWARD_HINT)
        return [left.joint, right.joint]

    @classmethod
    def from_layout(cls, layout, root, joints, constraints, steering):
        left, right, fwd = _left_right(*layout.fixed, cls._FORWARD_HINT)
        mid, _, track = _axle_geometry(left, right)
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


class SteeredCar(Vehicle):
    """What the two cars share: a driven rear axle on the base, steered front wheels, the bicycle's kinematics.

    The vehicle frame is the rear-axle midpoint; nu = (v, phi'), phi the steering angle of the equivalent bicycle
    of wheelbase L; th' = v tan(phi) / L. The classes vary the steering joints: how phi is read from q, how the
    joints move with phi (:meth:`steering_columns`), and how the layout is recognised.

    Attributes
    ----------
    wheelbase : float
        L, rear-axle midpoint to the front wheels' contacts (their steering axes) along the heading, m.
    max_steering : float
        |phi| (rad) beyond which a state is refused: the steering joints' limits, at most 60 degrees (the
        chained form is singular at pi/2).
    """

    chained_dim = 4
    inputs = ("v_m_per_s", "steering_rate_rad_per_s")
    transforms = ("car-x-aligned",)
    default_reference = "sine"

    def __init__(self, root, joints, constraints, driven, steering, offset, track, *, wheelbase: float,
                 max_steering: float):
        self.wheelbase = float(wheelbase)
        self.max_steering = float(max_steering)
        M = _offset_map(offset)
        self._m0, self._m1 = M[:, 0].copy(), M[:, 1].copy()
        super().__init__(root, joints, constraints, driven, steering, offset, track)

    @abstractmethod
    def steering_angle(self, q) -> float:
        """phi at q (an array or a list of floats), rad."""

    def state(self, q):
        x, y, th = self.pose(q)
        return np.array([x, y, th, self.steering_angle(q)])

    def state_floats(self, q):
        return self.pose_floats(q) + (self.steering_angle(q),)

    def base_map(self, s):
        """omega = v tan(phi) / L: the forward column carries the yaw rate; shape (3, 2)."""
        out = np.zeros((3, 2))
        out[:, 0] = self._m0 + self._m1 * (math.tan(s[3]) / self.wheelbase)
        return out

    def base_map_dot(self, s, nu):
        """(d/dt base_map) nu = v phi' / (L cos^2 phi) along the yaw-rate map."""
        c = math.cos(s[3])
        return self._m1 * (nu[0] * nu[1] / (self.wheelbase * c * c))

    def map_terms(self):
        """("one",): the forward column's m0, the free joints' identity and any constant steering factor;
        ("tan",): the yaw rate m1 / L per unit v tan(phi); then :meth:`_steering_terms`."""
        nv = self.constraints.model.nv
        M = np.zeros((2, nv, self.k))
        M[0, :3, 0] = self._m0
        M[1, :3, 0] = self._m1 / self.wheelbase
        for col, i in enumerate(self.joints.free):
            M[0, i, 2 + col] = 1.0
        extra, names = self._steering_terms(M[0])
        return np.concatenate((M, extra)), [("one",), ("tan",)] + names

    @abstractmethod
    def _steering_terms(self, M_one: np.ndarray) -> tuple[np.ndarray, list[tuple]]:
        """Write the steering joints' constant factors into M_one (nv, k); return the varying ones as terms
        (p, nv, k) and their names (:meth:`map_terms`)."""

    def map_functions(self, phi):
        return [1.0, math.tan(phi)]

    def map_functions_many(self, phi):
        return np.column_stack((np.ones(len(phi)), np.tan(phi)))

    def map_dot_many(self, S, NU):
        """:meth:`map_dot` on rows: v phi' / (L cos^2 phi) along the yaw-rate map."""
        c = np.cos(S[:, 3])
        return (NU[:, 0] * NU[:, 1] / (self.wheelbase * c * c))[:, None] * self._m1
    def transform(self, name=None):
        """The car's chained form; ``"x-aligned"`` (the kind a shipped x-aligned reference asks for) gives
        the car's own n = 4 x-aligned form."""
        name = name or self.transforms[0]
        if name in ("car-x-aligned", "x-aligned"):
            return CarXAligned(wheelbase=self.wheelbase, max_steering=self.max_steering)
        raise VehicleError(f"a {self.name} has no {name!r} chained form; it fits {', '.join(self.transforms)} "
                           "(the heading form exists for the differential drive only)", transform=name)

    #: How many steered wheels the class drives, and how a mismatch names them.
    steered_count, steered_words = 1, "one steered wheel"

    @classmethod
    def mismatch(cls, layout):
        if len(layout.fixed) != 2:
            return f"needs a rear axle of two wheels on the base, found {len(layout.fixed)} wheels on the base"
        if len(layout.steered) != cls.steered_count:
            return f"needs exactly {cls.steered_words}, found {len(layout.steered)}"
        return _coaxial_reason(*layout.fixed) or cls._front_mismatch(layout)

    @classmethod
    @abstractmethod
    def _front_mismatch(cls, layout) -> str | None:
        """Why the steered wheels of a layout with a coaxial rear axle do not make this car, or None."""

    @staticmethod
    def _rear_axle(layout):
        """(left, right, forward unit (2,), midpoint (2,), track) of the rear axle, forward towards the steered
        wheels."""
        mid, _, track = _axle_geometry(*layout.fixed)
        ahead = np.mean([w.centre[:2] for w in layout.steered], axis=0) - mid
        left, right, fwd = _left_right(*layout.fixed, ahead)
        return left, right, fwd, mid, track

    @staticmethod
    def _joint_range(model, st) -> tuple[float, float]:
        """The physical angle's range (rad) of steering joint ``st``: its joint limits, mirrored for a -z axis
        (+-inf where the joint has none)."""
        lo, hi = model.lowerPositionLimit[st.idx_q], model.upperPositionLimit[st.idx_q]
        lo, hi = (lo if abs(lo) < 1e6 else -math.inf), (hi if abs(hi) < 1e6 else math.inf)
        return tuple(sorted((st.sign * lo, st.sign * hi)))


class CarLike(SteeredCar):
    """Rear axle of two driven wheels, one steered front wheel on the centre line (tricycle).

    Attributes
    ----------
    wheelbase : float
        L, rear-axle midpoint to the front contact along the heading, m.
    steering_joint : SteeringJoint
    max_steering : float
        |phi| (rad) beyond which a state is refused: the joint's limit, at most 60 degrees (the
        chained form is singular at pi/2).
    """

    name = "carlike"

    def __init__(self, root, joints, constraints, driven, steering, offset, track, *, wheelbase: float,
                 max_steering: float):
        st = steering[0]
        self.steering_joint = st
        self.steering_idx_q, self.steering_idx_v, self._sign = st.idx_q, st.idx_v, st.sign
        super().__init__(root, joints, constraints, driven, steering, offset, track, wheelbase=wheelbase,
                         max_steering=max_steering)

    @classmethod
    def _front_mismatch(cls, layout):
        mid, lat, _ = _axle_geometry(*layout.fixed)
        d = layout.steered[0].centre[:2] - mid
        aside = abs(float(d @ lat))
        if aside > 1e-6:
            return (f"needs its steered wheel on the rear axle's centre line, but {layout.steered[0].joint!r} is "
                    f"{aside:.4f} m aside")
        return None

    @classmethod
    def ordered(cls, layout):
        left, right, _, _, _ = cls._rear_axle(layout)
        return [left.joint, right.joint, layout.steered[0].joint]

    @classmethod
    def from_layout(cls, layout, root, joints, constraints, steering):
        left, right, fwd, mid, track = cls._rear_axle(layout)
        front = layout.steered[0]
        L = float((front.centre[:2] - mid) @ fwd)
        if L <= 0:
            raise VehicleError(f"car-like: the steered wheel {front.joint!r} must be ahead of the rear axle")
        st = steering[front.mount]
        lo, hi = cls._joint_range(constraints.model, st)
        limit = min(abs(lo), abs(hi))
        return cls(root, joints, constraints, [left.joint, right.joint], [st],
                   (mid[0], mid[1], math.atan2(fwd[1], fwd[0])), track,
                   wheelbase=L, max_steering=min(math.radians(60.0), limit))

    def describe(self):
        return super().describe() + [
            f"wheelbase {self.wheelbase:.4f} m, steering {self.steering_joint.name} "
            f"(axis {'+z' if self._sign > 0 else '-z'}: phi = {'+' if self._sign > 0 else '-'}joint angle), "
            f"|phi| <= {self.max_steering:.4f} rad"]

    def steering_angle(self, q):
        return self._sign * float(q[self.steering_idx_q])

    def set_shape(self, q, s):
        if len(s) > 3:
            q[self.steering_idx_q] = self._sign * s[3]

    def steering_columns(self, s):
        return ((self.steering_idx_v, 1, self._sign),)

    def _steering_terms(self, M_one):
        M_one[self.steering_idx_v, 1] = self._sign
        return np.zeros((0,) + M_one.shape), []


class Ackermann(SteeredCar):
    """A driven rear axle and two steered front wheels held by an Ackermann linkage (model/linkage.py).

    The front wheels hang below vertical steering joints whose axes pass through their centres, at (L, +-W/2) of
    the rear-axle frame; the linkage h(dL, dR) = 0 is a holonomic row of J (the constraints'), and phi, the
    equivalent bicycle's angle, is the state's steering coordinate: the joints follow it along the linkage,
    dL = dL(phi), dR = dR(phi), so R maps (v, phi') to q'. Driven wheels are those with a motor (URDF effort > 0;
    the rear axle when no wheel gives an effort); the others spin free.

    Attributes
    ----------
    linkage : AckermannLinkage
    steering_joints : tuple of SteeringJoint
        (left, right).
    front_track : float
        W, the distance between the steering axes, m.
    max_steering : float
        |phi| (rad) at which the inner wheel reaches its joint's limit (either side; at most 60 degrees).
    """

    name = "ackermann"

    def __init__(self, root, joints, constraints, driven, steering, offset, track, *, wheelbase: float,
                 max_steering: float):
        self.linkage: AckermannLinkage = constraints.linkage
        self.steering_joints = tuple(steering)
        self.front_track = self.linkage.width
        (self._iqL, self._ivL, self._sL), (self._iqR, self._ivR, self._sR) = (
            (st.idx_q, st.idx_v, st.sign) for st in steering)
        super().__init__(root, joints, constraints, driven, steering, offset, track, wheelbase=wheelbase,
                         max_steering=max_steering)

    # -------------------------------------------------------------- recognition
    steered_count, steered_words = 2, "two steered front wheels"

    @classmethod
    def _front_mismatch(cls, layout):
        front = cls._front(layout)
        return front if isinstance(front, str) else None

    @classmethod
    def _front(cls, layout):
        """(left, right, L, W) of the front pair, or why it is no Ackermann front axle."""
        _, _, fwd, mid, _ = cls._rear_axle(layout)
        lat = np.array([-fwd[1], fwd[0]])
        a, b = layout.steered
        reason = _coaxial_reason(a, b)
        if reason:
            return f"needs its two steered wheels on one axle at zero steering: {reason.split('but ', 1)[-1]}"
        pa, pb = a.centre[:2] - mid, b.centre[:2] - mid
        left, right = (a, b) if pa @ lat > pb @ lat else (b, a)
        pl, pr = (pa, pb) if left is a else (pb, pa)
        L = 0.5 * float((pl + pr) @ fwd)
        if L <= 0:
            return "needs its steered wheels ahead of the rear axle"
        aside = abs(float((pl + pr) @ lat))
        if aside > 2e-6 or abs(float((pl - pr) @ fwd)) > 2e-6:
            return (f"needs its steered wheels symmetric about the rear axle's centre line, but "
                    f"{left.joint!r} and {right.joint!r} are at {np.round(pl, 4).tolist()} and "
                    f"{np.round(pr, 4).tolist()} m (rear-axle frame)")
        return left, right, L, float((pl - pr) @ lat)

    @classmethod
    def ordered(cls, layout):
        left, right, _, _, _ = cls._rear_axle(layout)
        fl, fr, _, _ = cls._front(layout)
        return [left.joint, right.joint, fl.joint, fr.joint]

    @classmethod
    def linkage_for(cls, layout, steering: dict) -> AckermannLinkage:
        """The linkage of a layout :meth:`mismatch` accepted, on its steering joints (name -> SteeringJoint);
        W is the distance between the steering axes (the joints' origins)."""
        _, _, fwd, mid, _ = cls._rear_axle(layout)
        fl, fr, _, _ = cls._front(layout)
        stl, str_ = steering[fl.mount], steering[fr.mount]
        lat = np.array([-fwd[1], fwd[0]])
        pl, pr = stl.centre[:2] - mid, str_.centre[:2] - mid
        return AckermannLinkage(stl, str_, 0.5 * float((pl + pr) @ fwd), float((pl - pr) @ lat))

    @classmethod
    def from_layout(cls, layout, root, joints, constraints, steering):
        left, right, fwd, mid, track = cls._rear_axle(layout)
        fl, fr, _, _ = cls._front(layout)
        linkage = constraints.linkage
        rolling = (left, right, fl, fr)
        if any(w.effort is not None for w in rolling):
            driven = [w.joint for w in rolling if w.driven]
        else:  # no wheel says whether it has a motor: the rear axle's, as the tricycle's
            driven = [left.joint, right.joint]
        limit = linkage.limit(cls._joint_range(constraints.model, linkage.left),
                              cls._joint_range(constraints.model, linkage.right))
        return cls(root, joints, constraints, driven, [steering[fl.mount], steering[fr.mount]],
                   (mid[0], mid[1], math.atan2(fwd[1], fwd[0])), track,
                   wheelbase=linkage.wheelbase, max_steering=min(math.radians(60.0), limit))

    def describe(self):
        def joint(st):
            return f"{st.name} (axis {'+z' if st.sign > 0 else '-z'}: {'+' if st.sign > 0 else '-'}joint angle)"

        free = [w.joint_name for w in self.wheels if w.joint_name not in self.driven]
        return super().describe() + [
            f"wheelbase {self.wheelbase:.4f} m, front track {self.front_track:.4f} m (steering axes), "
            f"steering left {joint(self.linkage.left)}, right {joint(self.linkage.right)}",
            "Ackermann linkage held as a constraint: L sin(dL - dR) - W sin dL sin dR = 0 (cot dR - cot dL = W / L), "
            f"phi the bicycle angle (cot phi = (cot dL + cot dR) / 2), |phi| <= {self.max_steering:.4f} rad (the "
            "inner wheel's limit)",
            f"driven wheels {', '.join(self.driven) or 'none'}; spinning free {', '.join(free) or 'none'}"]

    # -------------------------------------------------------------- kinematics
    def steering_angle(self, q):
        return self.linkage.bicycle_angle_floats(self._sL * float(q[self._iqL]), self._sR * float(q[self._iqR]))

    def set_shape(self, q, s):
        if len(s) > 3:
            dL, dR = self.linkage.wheel_angles(s[3])
            q[self._iqL], q[self._iqR] = self._sL * dL, self._sR * dR

    def kinematic_configuration(self, q, phi=None):
        """q with the steering joints on the linkage at phi (default phi(q)); a copy, or q itself where they are on
        it to the bit."""
        dL, dR = self.linkage.wheel_angles(self.steering_angle(q) if phi is None else phi)
        qL, qR = self._sL * float(dL), self._sR * float(dR)
        if q[self._iqL] == qL and q[self._iqR] == qR:
            return q
        q = np.array(q, dtype=float)
        q[self._iqL], q[self._iqR] = qL, qR
        return q

    def kinematic_configurations(self, Q, phi):
        dL, dR = self.linkage.wheel_angles(np.asarray(phi, dtype=float))
        Q = np.array(Q, dtype=float)
        Q[:, self._iqL], Q[:, self._iqR] = self._sL * dL, self._sR * dR
        return Q

    def steering_columns(self, s):
        gL, gR = self.linkage.rates(float(s[3]))
        return (self._ivL, 1, self._sL * gL), (self._ivR, 1, self._sR * gR)

    def steering_drift(self, s, nu):
        dgL, dgR = self.linkage.rate_slopes(float(s[3]))
        w2 = float(nu[1]) ** 2
        return (self._ivL, self._sL * dgL * w2), (self._ivR, self._sR * dgR * w2)

    def _steering_terms(self, M_one):
        M = np.zeros((2,) + M_one.shape)
        M[0, self._ivL, 1], M[1, self._ivR, 1] = self._sL, self._sR
        return M, [("rate", 0), ("rate", 1)]

    def map_functions(self, phi):
        return [1.0, math.tan(phi), *self.linkage.rates(phi)]

    def map_functions_many(self, phi):
        phi = np.asarray(phi, dtype=float)
        return np.column_stack((np.ones(len(phi)), np.tan(phi), *self.linkage.rates(phi)))

    def map_dot_many(self, S, NU):
        dgL, dgR = self.linkage.rate_slopes(np.asarray(S[:, 3], dtype=float))
        w2 = NU[:, 1] ** 2
        return np.column_stack((super().map_dot_many(S, NU), self._sL * dgL * w2, self._sR * dgR * w2))

    def map_dot_rows(self):
        return [0, 1, 2, self._ivL, self._ivR]

    def map_dot(self, s, nu):
        dgL, dgR = self.linkage.rate_slopes(float(s[3]))
        w2 = float(nu[1]) ** 2
        return np.concatenate((self.base_map_dot(s, nu), (self._sL * dgL * w2, self._sR * dgR * w2)))

    def _steering_samples(self, q0):
        """On the linkage across the steering range: phi at +-0.45 and +-0.9 of max_steering."""
        out = []
        for frac in (-0.9, -0.45, 0.45, 0.9):
            q = q0.copy()
            self.set_shape(q, np.array([0.0, 0.0, 0.0, frac * self.max_steering]))
            out.append(q)
        return out

    def random_shape(self, rng: np.random.Generator) -> float:
        """A phi uniform in +-max_steering (rad): the joints then sit on the linkage."""
        return float(rng.uniform(-self.max_steering, self.max_steering))


VEHICLE_CLASSES = tuple(Vehicle.registry)


def _axles(wheels) -> list[list]:
    """The wheels grouped by the line their axis lies on (coaxial groups, in the order met)."""
    groups: list[list] = []
    for w in wheels:
        for g in groups:
            if _coaxial_reason(g[0], w) is None:
                g.append(w)
                break
        else:
            groups.append([w])
    return groups


def unsupported_base(layout: WheelLayout) -> tuple[str, str] | None:
    """(what the base is, why the rolling model cannot drive it) where the wheels make a base no vehicle class
    is for, or None. Every wheel on the ground counts: a class that fitted a subset would be the wrong robot."""
    def names(ws):
        return ", ".join(w.joint for w in ws)

    if layout.modules:
        powered = any("powered" in w.why for w in layout.modules)
        what = (f"{len(layout.modules)} wheels ({names(layout.modules)}) each below a vertical joint it is offset from "
                f"along its own axis ({', '.join(sorted({w.mount for w in layout.modules}))}): a "
                f"{'powered-caster' if powered else 'swerve-module'} base")
        return what, ("turning such a joint moves its wheels' contact points sideways, so they are not steered wheels "
                      "on their steering axes, and the rolling model here drives none of them")
    if len(layout.steered) >= 3:
        axles = _axles(list(layout.steered))
        what = (f"{'four' if len(layout.steered) == 4 else len(layout.steered)}-wheel steering: "
                f"{len(layout.steered)} steered wheels ({names(layout.steered)}) on {len(axles)} axle"
                f"{'s' if len(axles) > 1 else ''}, {len(layout.fixed)} wheels on the base"
                + (f" ({names(layout.fixed)})" if layout.fixed else ""))
        return what, ("the library's cars steer one front axle: their chained form is taken at the midpoint of a rear "
                      "axle fixed to the base, and no linkage between steered axles is modelled")
    ground = layout.fixed + layout.rockers
    if not layout.steered and len(ground) >= 3:
        axles = _axles(ground)
        parallel = all(abs(abs(g[0].axis[:2] @ axles[0][0].axis[:2]) - 1.0) <= 1e-6 for g in axles)
        if len(axles) >= 2 and parallel:
            what = (f"skid-steer: {len(ground)} wheels on {len(axles)} parallel axles, none steered ({names(ground)}; "
                    "or mecanum or omni wheels modelled as plain cylinders)")
            if layout.rockers:
                what += (f", {names(layout.rockers)} on the passive joint "
                         f"{', '.join(sorted({w.mount for w in layout.rockers}))} (a rocker or bogie)")
            return what, ("it cannot turn without its wheels sliding sideways, so the rolling model (wheels that "
                          "roll without slipping) does not apply")
    if layout.rockers:
        how = "; ".join(f"{w.joint} {w.why.split('; ', 1)[-1]}" for w in layout.rockers)
        if layout.welded and not layout.rolling:
            how += (f"; no wheel on the base, but cylinders on fixed joints ({', '.join(layout.welded)}): if they are "
                    "wheels, make their joints continuous")
        return f"wheels on a joint that is not a vertical swivel on the base ({how})", (
            "such a joint lets the wheels move with respect to the base, so the base's motion does not fix their "
            "contact points, and the rolling model here has no such vehicle")
    return None


def select_vehicle(layout: WheelLayout, name: str | None = None) -> type[Vehicle]:
    """The vehicle class of a wheel layout: ``name`` if given (checked), else the one class that fits.

    Raises
    ------
    VehicleError
        Unknown name, wheels off one ground plane, a base no class is for (:func:`unsupported_base`), or a layout
        no class (or ``name``) fits: the message says what was found, why, and which arguments to pass.
    """
    hint = ("pass wheels=[...] (--wheels) to name the wheel joints, steering=[...] (--steering) for a steered "
            "wheel's joint, or vehicle=... (--vehicle)")
    if layout.welded and not layout.rolling:
        hint += (f"; cylinders on fixed joints ({', '.join(layout.welded)}): if they are wheels, make their joints "
                 "continuous")
    if layout.ignored:
        hint += "; not taken as wheels: " + "; ".join(f"{j} ({why})" for j, why in layout.ignored)
    spread = layout.ground_spread()
    if spread > GROUND_TOL:
        heights = ", ".join(f"{w.joint} {w.contact_height:.4f} m" for w in layout.rolling + layout.casters)
        raise VehicleError(f"the wheels do not share one ground plane (contact heights {heights}; spread "
                           f"{spread:.3g} m > {GROUND_TOL:g} m); {hint}", found=layout.found())
    if name is not None and name not in Vehicle.registry:
        raise OptionError(f"unknown vehicle class {name!r}; known: {', '.join(Vehicle.registry)}", option="vehicle",
                          value=name, known=list(Vehicle.registry))
    base = None if layout.named else unsupported_base(layout)
    if base is not None:
        what, why = base
        raise VehicleError(f"{what}: {why}. The library drives two coaxial driven wheels (diffdrive), a driven "
                           "rear axle and one steered wheel (carlike), or a driven rear axle and two steered front "
                           "wheels held by an Ackermann linkage (ackermann); to drive a subset of these wheels, name "
                           "them (wheels=[...], --wheels)", found=layout.found())
    if name is not None:
        reason = Vehicle.registry[name].mismatch(layout)
        if reason:
            raise VehicleError(f"these wheels cannot form a {name}: a {name} {reason}. Found {layout.found()}; {hint}",
                               found=layout.found())
        return Vehicle.registry[name]
    fits = [cls for cls in Vehicle.registry.values() if cls.mismatch(layout) is None]
    if len(fits) == 1:
        return fits[0]
    why = "; ".join(f"a {cls.name} {cls.mismatch(layout)}" for cls in Vehicle.registry.values())
    raise VehicleError(f"no vehicle class fits the wheels found ({layout.found()}): {why}. Supported: two coaxial "
                       f"driven wheels (diffdrive), a driven rear axle and one steered wheel (carlike), or a driven "
                       f"rear axle and two steered front wheels (ackermann); {hint}", found=layout.found())


def explain_vehicle(layout: WheelLayout) -> str:
    """Which vehicle classes the wheel layout fits, and why each other one does not (or what the base is, where no
    class is for it)."""
    base = None if layout.named else unsupported_base(layout)
    if base is not None:
        return f"none: {base[0]}: {base[1]}"
    parts = []
    for cls in Vehicle.registry.values():
        reason = cls.mismatch(layout)
        parts.append(f"{cls.name} fits" if reason is None else f"not {cls.name}: a {cls.name} {reason}")
    return "; ".join(parts)
