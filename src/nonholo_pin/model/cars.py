"""The steered cars: a driven rear axle with one steered wheel (the tricycle, :class:`CarLike`) or two steered front
wheels held by a linkage (:class:`Ackermann`), on the shared mechanism of :class:`~.vehicles.Vehicle`. See
docs/model.md ("Vehicles", "Ackermann steering").
"""

from __future__ import annotations

import math
from abc import abstractmethod

import numpy as np

from ..errors import VehicleError
from .axles import axle_geometry, coaxial_reason, left_right, offset_map
from .chained import CarXAligned
from .linkage import AckermannLinkage
from .vehicles import Vehicle

__all__ = ["SteeredCar", "CarLike", "Ackermann"]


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
        M = offset_map(offset)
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
        return coaxial_reason(*layout.fixed) or cls._front_mismatch(layout)

    @classmethod
    @abstractmethod
    def _front_mismatch(cls, layout) -> str | None:
        """Why the steered wheels of a layout with a coaxial rear axle do not make this car, or None."""

    @staticmethod
    def _rear_axle(layout):
        """(left, right, forward unit (2,), midpoint (2,), track) of the rear axle, forward towards the steered
        wheels."""
        mid, _, track = axle_geometry(*layout.fixed)
        ahead = np.mean([w.centre[:2] for w in layout.steered], axis=0) - mid
        left, right, fwd = left_right(*layout.fixed, ahead)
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
        mid, lat, _ = axle_geometry(*layout.fixed)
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
        reason = coaxial_reason(a, b)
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
        if not driven:
            names = ", ".join(w.joint for w in rolling)
            raise VehicleError(f"ackermann: no wheel has a motor: {names} give no effort > 0 in the URDF (a wheel "
                               "joint without <limit effort> counts as unpowered where another wheel states one); add "
                               "<limit effort=...> to the driven wheels' joints",
                               vehicle="ackermann", found=[w.joint for w in rolling])
        limit = linkage.limit(cls._joint_range(constraints.model, linkage.left),
                              cls._joint_range(constraints.model, linkage.right))
        if limit <= 0.0:
            ranges = ", ".join(f"{st.name} {np.round(cls._joint_range(constraints.model, st), 4).tolist()}"
                               for st in (linkage.left, linkage.right))
            raise VehicleError(f"ackermann: a steering joint cannot turn both ways (physical ranges, rad: {ranges}): "
                               "the car could not steer to one side; check the steering joints' <limit lower upper>",
                               vehicle="ackermann", joint=linkage.left.name)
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


