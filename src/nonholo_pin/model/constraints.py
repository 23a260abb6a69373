"""Rolling-without-slipping constraints J(q) q' = 0 and their drift (d/dt J) q': the generic builder from frame
Jacobians and the constant-structure fast path side by side. See docs/model.md ("Rolling constraints").
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from ..errors import VehicleError
from .detection import CENTRE_TOL
from .wheels import SteeringJoint, Wheel

__all__ = ["RollingConstraints", "rolling_jacobian", "rolling_drift", "independent_rows", "row_labels", "ROW_TOL"]

#: A row is dependent on the rows kept before it when its residual norm is below ROW_TOL times its norm.
ROW_TOL = 1e-9


def row_labels(wheels: list[Wheel]) -> list[str]:
    """Label of each of the 2 * len(wheels) rows: ``"<joint>:longitudinal"``, ``"<joint>:lateral"``."""
    return [f"{w.joint_name}:{kind}" for w in wheels for kind in ("longitudinal", "lateral")]


def _directions(w: Wheel, R: np.ndarray):
    a = R @ w.axis_local
    s = w.row_sign
    return a, s * np.array([a[1], -a[0], 0.0]), s * a


def rolling_jacobian(model: pin.Model, data: pin.Data, wheels: list[Wheel], q: np.ndarray) -> np.ndarray:
    """All rolling rows at q, from the wheels' joint Jacobians (LOCAL_WORLD_ALIGNED).

    Returns
    -------
    ndarray, shape (2 * len(wheels), nv)
        Rows [long_1, lat_1, long_2, lat_2, ...] in the model's own velocity coordinates; a row times
        v is a contact velocity in m/s.
    """
    pin.computeJointJacobians(model, data, q)
    rows = np.empty((2 * len(wheels), model.nv))
    for k, w in enumerate(wheels):
        J6 = pin.getJointJacobian(model, data, w.joint_id, pin.LOCAL_WORLD_ALIGNED)
        Jv, Jw = J6[:3], J6[3:]
        r = w.radius
        # v_contact = v_c + w x (-r e_z) = v_c + r (-w_y, w_x, 0)
        Jc_x = Jv[0] - r * Jw[1]
        Jc_y = Jv[1] + r * Jw[0]
        _, e_long, e_lat = _directions(w, data.oMi[w.joint_id].rotation)
        rows[2 * k] = e_long[0] * Jc_x + e_long[1] * Jc_y
        rows[2 * k + 1] = e_lat[0] * Jc_x + e_lat[1] * Jc_y + e_lat[2] * Jv[2]
    return rows


def rolling_drift(
    model: pin.Model, data: pin.Data, wheels: list[Wheel], q: np.ndarray, v: np.ndarray
) -> np.ndarray:
    """(d/dt J(q)) v for all rolling rows, in the model's own coordinates.

    Returns
    -------
    ndarray, shape (2 * len(wheels),)
        m/s^2.
    """
    pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
    out = np.empty(2 * len(wheels))
    ez = np.array([0.0, 0.0, 1.0])
    for k, w in enumerate(wheels):
        jid = w.joint_id
        vel = pin.getVelocity(model, data, jid, pin.LOCAL_WORLD_ALIGNED)
        acc = pin.getClassicalAcceleration(model, data, jid, pin.LOCAL_WORLD_ALIGNED)
        p = -w.radius * ez
        v_contact = vel.linear + np.cross(vel.angular, p)
        a_contact = acc.linear + np.cross(acc.angular, p)
        a, e_long, e_lat = _directions(w, data.oMi[jid].rotation)
        a_dot = np.cross(vel.angular, a)
        e_long_dot = w.row_sign * np.array([a_dot[1], -a_dot[0], 0.0])
        e_lat_dot = w.row_sign * a_dot
        out[2 * k] = e_long @ a_contact + e_long_dot @ v_contact
        out[2 * k + 1] = e_lat @ a_contact + e_lat_dot @ v_contact
    return out


def independent_rows(J: np.ndarray, tol: float = ROW_TOL) -> list[int]:
    """Indices of a full-row-rank subset of J's rows, kept in order (Gram-Schmidt).

    Order is kept so that each kept row stays one physical contact direction (its multiplier a
    force in newtons); a row is dropped when it lies in the span of the rows kept before it, to
    within ``tol`` relative.
    """
    basis: list[np.ndarray] = []
    kept = []
    for i, row in enumerate(J):
        n0 = np.linalg.norm(row)
        if n0 == 0.0:
            continue
        r = row.copy()
        for b in basis:
            r -= (b @ r) * b
        # second pass for numerical orthogonality
        for b in basis:
            r -= (b @ r) * b
        n = np.linalg.norm(r)
        if n > tol * n0:
            basis.append(r / n)
            kept.append(i)
    return kept


class _SteeredRows(NamedTuple):
    """The rows of one wheel on a steering joint, as functions of the steering angle."""

    pos_long: int | None  # index among the kept rows, or None when dropped
    pos_lat: int | None
    L0: np.ndarray  # longitudinal row at phi = 0 without the spin column
    T0: np.ndarray  # lateral row at phi = 0
    S: np.ndarray  # the spin column of the longitudinal row
    idx_q: int
    idx_v: int
    sign: float  # physical angle = sign * q[idx_q]


class RollingConstraints:
    """The rolling rows of a robot's wheels: J, its drift, generic builder and fast path side by side.

    Parameters
    ----------
    model : pinocchio.Model
    wheels : list of Wheel
        Every wheel that rolls without slipping (fixed and steered).
    steering : list of SteeringJoint
        The steering joints the non-base wheels hang on.

    Attributes
    ----------
    labels : list of str
        ``"<wheel joint>:longitudinal|lateral"`` of each kept row.
    dropped : list of str
        Rows removed as dependent on the kept ones (two coaxial wheels share a lateral row).
    constant : bool
        Every wheel sits on the base: J_body is constant and its drift zero.
    """

    def __init__(self, model: pin.Model, wheels: list[Wheel], steering: list[SteeringJoint], linkage=None):
        self.model, self.data = model, model.createData()
        self.wheels = list(wheels)
        J_all = rolling_jacobian(model, self.data, self.wheels, pin.neutral(model))
        kept = independent_rows(J_all)
        labels = row_labels(self.wheels)
        #: Indices of the kept rolling rows among all 2 * len(wheels) of them.
        self.rows = kept
        self.labels = [labels[i] for i in kept]
        self.dropped = [labels[i] for i in range(len(labels)) if i not in kept]
        #: The holonomic steering linkage (:class:`~nonholo_pin.model.linkage.AckermannLinkage`) whose gradient is
        #: the last row of J, or None. It has only steering columns, which no rolling row has (a steering axis
        #: passes through its wheel's centre and contact), so it is independent of them.
        self.linkage = linkage
        #: Index of the linkage row among the kept rows (the last one), or None.
        self.linkage_row = len(kept) if linkage is not None else None
        #: dropped label -> (index of the kept row it repeats, sign): two coaxial wheels share a lateral
        #: row, whose multiplier then carries the sum of both wheels' forces along it.
        self.duplicates = {}
        for i in range(len(labels)):
            if i in kept:
                continue
            for k, j in enumerate(kept):
                for sign in (1.0, -1.0):
                    if np.abs(J_all[i] - sign * J_all[j]).max() <= ROW_TOL * max(1.0, np.abs(J_all[j]).max()):
                        self.duplicates[labels[i]] = (k, sign)
        # At the neutral configuration (heading 0) the model's J is the body-frame J, for both roots.
        self._J0 = J_all[kept].copy()
        if linkage is not None:
            self._J0 = np.vstack((self._J0, self.linkage_gradient(pin.neutral(model))))
            self.labels.append(self.linkage_label)
        self._J0.flags.writeable = False
        self._steered = self._steered_rows(J_all, kept, steering)
        self.constant = not self._steered
        #: Dropped rows of steered wheels: at the neutral configuration they repeat a kept row, at other
        #: steering angles they are combinations of several (the two front wheels' lateral rows and the rear
        #: axle's, concurrent in one point on the linkage's manifold), so the friction split is solved per state.
        self.steered_dropped = [labels[i] for k in self._steered_wheels for i in (2 * k, 2 * k + 1)
                                if labels[i] in self.dropped]
        self._cache = (None, None)

    @property
    def m(self) -> int:
        """Number of independent rows."""
        return self._J0.shape[0]

    @property
    def linkage_label(self) -> str:
        """The linkage row's label, ``"<left joint>+<right joint>:linkage"``."""
        lk = self.linkage
        return f"{lk.left.name}+{lk.right.name}:linkage"

    @property
    def steering_joints(self) -> list[SteeringJoint]:
        """The distinct steering joints the steered wheels hang on, in the order first met."""
        return list(self._steering_in_order)

    def linkage_gradient(self, q) -> np.ndarray:
        """J_h (nv,): the gradient of h in velocity coordinates, (dh/d dL) sign_L and (dh/d dR) sign_R."""
        lk = self.linkage
        row = np.zeros(self.model.nv)
        gL, gR = lk.gradient(*lk.angles(q))
        row[lk.left.idx_v], row[lk.right.idx_v] = lk.left.sign * gL, lk.right.sign * gR
        return row

    def linkage_drift(self, q, v) -> float:
        """(d/dt J_h) v, m/s^2: the linkage row's drift (a robot with a linkage only)."""
        lk = self.linkage
        return lk.drift(*lk.angles(q), lk.left.sign * float(v[lk.left.idx_v]), lk.right.sign * float(v[lk.right.idx_v]))

    def linkage_value(self, q) -> float:
        """h(q), m (0.0 without a linkage): the holonomic residual Baumgarte's position term acts on."""
        return 0.0 if self.linkage is None else self.linkage.value(*self.linkage.angles(q))

    def jacobian_terms(self) -> tuple[np.ndarray, list[tuple]]:
        """J_body as a sum of fixed matrices times functions of the joint angles: J(q) = sum_a f_a(q) J_a.

        Returns
        -------
        terms : ndarray, shape (p, m, nv)
        functions : list of tuple
            What f_a is: ``("one",)``; ``("cos", j)``, ``("sin", j)`` of steering joint j's physical angle
            (:attr:`steering_joints` order); ``("linkage", 0)``, ``("linkage", 1)``: dh/d dL and dh/d dR (the
            linkage row's entries, with the joints' signs in J_a).
        """
        joints = self.steering_joints
        J0 = self._J0.copy()
        terms = {("one",): J0}
        for j in range(len(joints)):
            terms[("cos", j)] = np.zeros_like(J0)
            terms[("sin", j)] = np.zeros_like(J0)
        index = {st.idx_v: j for j, st in enumerate(joints)}
        for pos_long, pos_lat, L0, T0, S, _, iv, _ in self._steered:
            j = index[iv]
            # long(phi) = cos L0 + sin T0 + S, lat(phi) = cos T0 - sin L0 (module docstring)
            if pos_long is not None:
                J0[pos_long] = S
                terms[("cos", j)][pos_long] = L0
                terms[("sin", j)][pos_long] = T0
            if pos_lat is not None:
                J0[pos_lat] = 0.0
                terms[("cos", j)][pos_lat] = T0
                terms[("sin", j)][pos_lat] = -L0
        if self.linkage is not None:
            lk, k = self.linkage, self.linkage_row
            J0[k] = 0.0
            for side, st in enumerate((lk.left, lk.right)):
                T = np.zeros_like(J0)
                T[k, st.idx_v] = st.sign
                terms[("linkage", side)] = T
        return np.array(list(terms.values())), list(terms)

    def jacobian_functions(self, q) -> list[float]:
        """The f_a(q) of :meth:`jacobian_terms`, in its order (q: array or list)."""
        out = [1.0]
        for st in self.steering_joints:
            d = st.sign * float(q[st.idx_q])
            out += [math.cos(d), math.sin(d)]
        if self.linkage is not None:
            out += list(self.linkage.gradient(*self.linkage.angles(q)))
        return out

    def _steered_rows(self, J_all, kept, steering) -> list[_SteeredRows]:
        by_name = {st.name: st for st in steering}
        out = []
        self._steered_wheels = []  # each steered row set's wheel index
        self._steering_in_order: list[SteeringJoint] = []
        self._J_all0 = J_all.copy()
        for k, w in enumerate(self.wheels):
            if w.on_base:
                continue
            parent = self.model.names[self.model.parents[w.joint_id]]
            st = by_name.get(parent)
            if st is None:
                raise VehicleError(
                    f"wheel {w.joint_name!r} hangs on joint {parent!r}, which is not a steering joint; name it "
                    "with steering=[...] (--steering) or mount the wheel on the base", joint=w.joint_name)
            if np.linalg.norm(st.centre[:2] - w.centre_base[:2]) > CENTRE_TOL:
                raise VehicleError(
                    f"wheel {w.joint_name!r}: its steering joint {parent!r} must have a vertical axis through the "
                    "wheel's centre (then steering moves no contact point)", joint=w.joint_name)
            long0, lat0 = J_all[2 * k].copy(), J_all[2 * k + 1].copy()
            S = np.zeros(self.model.nv)
            S[w.idx_v] = long0[w.idx_v]
            pos = [kept.index(i) if i in kept else None for i in (2 * k, 2 * k + 1)]
            out.append(_SteeredRows(pos[0], pos[1], long0 - S, lat0, S, st.idx_q, st.idx_v, st.sign))
            self._steered_wheels.append(k)
            if all(other.idx_v != st.idx_v for other in self._steering_in_order):
                self._steering_in_order.append(st)
        return out

    # ------------------------------------------------------------------ fast path (body frame)
    def jacobian_body(self, q: np.ndarray) -> np.ndarray:
        """J in body-frame base coordinates, shape (m, nv), read-only; depends on the steering angles only."""
        if self.constant:
            return self._J0
        key = tuple(q[st.idx_q] for st in self._steered)
        if self._cache[0] == key:  # a control step asks several times at one q
            return self._cache[1]
        J = self._J0.copy()
        for pos_long, pos_lat, L0, T0, S, iq, _, sign in self._steered:
            c, s = math.cos(sign * q[iq]), math.sin(sign * q[iq])
            if pos_long is not None:
                J[pos_long] = c * L0 + s * T0 + S
            if pos_lat is not None:
                J[pos_lat] = c * T0 - s * L0
        if self.linkage is not None:
            J[self.linkage_row] = self.linkage_gradient(q)
        J.flags.writeable = False
        self._cache = (key, J)
        return J

    def drift_body(self, q: np.ndarray, v_b: np.ndarray) -> np.ndarray:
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
        if self.linkage is not None:
            out[self.linkage_row] = self.linkage_drift(q, v_b)
        return out

    def all_rows_body(self, q: np.ndarray) -> np.ndarray:
        """Every rolling row (the dropped ones too), body-frame base coordinates, shape (2 * len(wheels), nv):
        :meth:`jacobian_body`'s structure on all rows (the friction split and a friction plant's contact forces)."""
        return self.all_rows_body_many(np.asarray(q, dtype=float)[None, :])[0]

    def all_rows_body_many(self, Q: np.ndarray) -> np.ndarray:
        """:meth:`all_rows_body` of every row of Q (N, nq), shape (N, 2 * len(wheels), nv)."""
        Q = np.asarray(Q, dtype=float)
        J = np.tile(self._J_all0, (len(Q), 1, 1))
        for k, (_, _, L0, T0, S, iq, _, sign) in zip(self._steered_wheels, self._steered):
            c, s = np.cos(sign * Q[:, iq])[:, None], np.sin(sign * Q[:, iq])[:, None]
            J[:, 2 * k] = c * L0 + s * T0 + S
            J[:, 2 * k + 1] = c * T0 - s * L0
        return J

    def jacobian_functions_many(self, Q: np.ndarray) -> np.ndarray:
        """:meth:`jacobian_functions` of every row of Q (N, nq), shape (N, p)."""
        Q = np.asarray(Q, dtype=float)
        cols = [np.ones(len(Q))]
        for st in self.steering_joints:
            d = st.sign * Q[:, st.idx_q]
            cols += [np.cos(d), np.sin(d)]
        if self.linkage is not None:
            lk = self.linkage
            cols += list(lk.gradient(*lk.angles_many(Q)))
        return np.column_stack(cols)

    def jacobian_body_many(self, Q: np.ndarray) -> np.ndarray:
        """:meth:`jacobian_body` of every row of Q (N, nq), shape (N, m, nv): the kept rolling rows of
        :meth:`all_rows_body_many` and the linkage's gradient."""
        Q = np.asarray(Q, dtype=float)
        J = self.all_rows_body_many(Q)[:, self.rows]
        if self.linkage is None:
            return J
        lk = self.linkage
        gL, gR = lk.gradient(*lk.angles_many(Q))
        row = np.zeros((len(Q), 1, self.model.nv))
        row[:, 0, lk.left.idx_v], row[:, 0, lk.right.idx_v] = lk.left.sign * gL, lk.right.sign * gR
        return np.concatenate((J, row), axis=1)

    def linkage_values_many(self, Q: np.ndarray) -> np.ndarray:
        """h at every row of Q (N, nq), m (zeros without a linkage), shape (N,)."""
        Q = np.asarray(Q, dtype=float)
        if self.linkage is None:
            return np.zeros(len(Q))
        return self.linkage.value(*self.linkage.angles_many(Q))

    # ------------------------------------------------------------------ generic builder (reference)
    def jacobian_generic(self, q: np.ndarray) -> np.ndarray:
        """J(q) in the model's coordinates, from the wheels' joint Jacobians at q (and the linkage's gradient)."""
        J = rolling_jacobian(self.model, self.data, self.wheels, q)[self.rows]
        if self.linkage is not None:
            J = np.vstack((J, self.linkage_gradient(q)))
        return J

    def drift_generic(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """(d/dt J) v in the model's coordinates, from frame velocities and accelerations at q'' = 0 (and the
        linkage's Hessian)."""
        d = rolling_drift(self.model, self.data, self.wheels, q, v)[self.rows]
        if self.linkage is not None:
            d = np.append(d, self.linkage_drift(q, v))
        return d
