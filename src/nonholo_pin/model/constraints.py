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

    def __init__(self, model: pin.Model, wheels: list[Wheel], steering: list[SteeringJoint]):
        self.model, self.data = model, model.createData()
        self.wheels = list(wheels)
        J_all = rolling_jacobian(model, self.data, self.wheels, pin.neutral(model))
        kept = independent_rows(J_all)
        labels = row_labels(self.wheels)
        self.rows = kept
        self.labels = [labels[i] for i in kept]
        self.dropped = [labels[i] for i in range(len(labels)) if i not in kept]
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
        self._J0.flags.writeable = False
        self._steered = self._steered_rows(J_all, kept, steering)
        self.constant = not self._steered
        self._cache = (None, None)

    @property
    def m(self) -> int:
        """Number of independent rows."""
        return self._J0.shape[0]

    def _steered_rows(self, J_all, kept, steering) -> list[_SteeredRows]:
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
        return out

    # ------------------------------------------------------------------ generic builder (reference)
    def jacobian_generic(self, q: np.ndarray) -> np.ndarray:
        """J(q) in the model's coordinates, from the wheels' joint Jacobians at q."""
        return rolling_jacobian(self.model, self.data, self.wheels, q)[self.rows]

    def drift_generic(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """(d/dt J) v in the model's coordinates, from frame velocities and accelerations at q'' = 0."""
        return rolling_drift(self.model, self.data, self.wheels, q, v)[self.rows]
