"""Rolling-without-slipping constraints J(q) q' = 0 and their drift (d/dt J) q'  (DESIGN.md section 2).

A wheel's material point at the contact has zero velocity. With c the wheel centre, w its angular
velocity and p = -r e_z (world) the offset from c to the contact,

    v_contact = v_c + w x p.

Each wheel gives two rows, its contact velocity along e_long = s (a x e_z) and along e_lat = s a, with
a the spin axis in the world and s the wheel's ``row_sign``. Rows are unit vectors, so the matching
multipliers lambda are the ground's friction forces on the wheel, in newtons.

Drift. The contact point slides along the rim, so (d/dt J) q' is not the classical acceleration of a
material point: with a_c, alpha the centre's classical linear and angular accelerations at q'' = 0,

    (J' q')_i = e_i . (a_c + alpha x p) + e_i' . v_contact,   a' = w x a,

and no w x (w x p) term. The last term vanishes on the constraint manifold, not off it. (DESIGN.md
writes it (w x e_i) . v_contact; with a' = w x a the derivative of e_long = a x e_z is (w x a) x e_z,
which differs from w x e_long by spin * e_z, whose product with v_contact is zero for motion in the
ground plane. The form here is the exact derivative and is what the finite-difference tests check.)
These generic builders are the reference; :mod:`nonholo_pin.robot` uses the constant-J structure when
the wheels sit on the base.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .wheels import Wheel

__all__ = ["rolling_jacobian", "rolling_drift", "independent_rows", "row_labels", "ROW_TOL"]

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
