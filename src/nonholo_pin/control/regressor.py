"""Inertial parameters and Pinocchio's joint torque regressor: the pure functions the adaptive law is built on.

rnea(q, v, a) = Y(q, v, a) pi, the Slotine-Li regressor with the planar root's bracket, the payload map, the
physical sets and their projections, identifiability. The derivation: docs/adaptive.md ("The regressor").
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

__all__ = ["PARAMETER_NAMES", "PARAMETER_UNITS", "joint_columns", "model_parameters", "regressor", "payload_map",
           "point_mass_parameters", "root_bracket", "slotine_li_regressor", "slotine_li_regressor_reference",
           "pseudo_inertia", "planar_gain", "project_planar_cone", "project_pseudo_inertia", "column_rank"]

#: The 10 dynamic parameters of one body, Pinocchio's order (inertia about the joint frame's origin).
PARAMETER_NAMES = ("m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
#: Their units.
PARAMETER_UNITS = ("kg", "kg m", "kg m", "kg m", "kg m^2", "kg m^2", "kg m^2", "kg m^2", "kg m^2", "kg m^2")

_INV_SQRT8 = 1.0 / math.sqrt(8.0)


def joint_columns(joint_id: int) -> slice:
    """The 10 columns of joint ``joint_id``'s body in the regressor (joint 0, the universe, has none)."""
    return slice(10 * (joint_id - 1), 10 * joint_id)


def model_parameters(model) -> np.ndarray:
    """pi, shape (10 (njoints - 1),): every joint body's dynamic parameters, in the regressor's column order."""
    return np.concatenate([model.inertias[j].toDynamicParameters() for j in range(1, model.njoints)])


def regressor(model, data, q, v, a) -> np.ndarray:
    """Y (nv, 10 (njoints - 1)) with rnea(q, v, a) = Y pi; a copy (Pinocchio returns ``data``'s buffer)."""
    return np.array(pin.computeJointTorqueRegressor(model, data, q, v, a))


def _skew(p) -> np.ndarray:
    return np.array([[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]])


def _unpack(pi):
    m, h = pi[0], np.asarray(pi[1:4])
    inertia = np.array([[pi[4], pi[5], pi[7]], [pi[5], pi[6], pi[8]], [pi[7], pi[8], pi[9]]])
    return m, h, inertia


def _pack(m, h, inertia) -> np.ndarray:
    return np.array([m, h[0], h[1], h[2], inertia[0, 0], inertia[0, 1], inertia[1, 1], inertia[0, 2],
                     inertia[1, 2], inertia[2, 2]])


def payload_map(placement: pin.SE3) -> np.ndarray:
    """T (10, 10): a body's parameters pi_F in frame F -> what it adds to its joint's parameters (linear).

    ``placement``: F in the joint frame (``model.frames[f].placement``). m' = m, h' = R h + m p,
    I'_O = R I_F R^T - S(p) S(R h) - S(R h) S(p) - m S(p)^2; equal to
    ``placement.act(Inertia.FromDynamicParameters(pi_F)).toDynamicParameters()``.
    """
    R, p = placement.rotation, placement.translation
    Sp = _skew(p)
    T = np.empty((10, 10))
    for k in range(10):
        e = np.zeros(10)
        e[k] = 1.0
        m, h, inertia = _unpack(e)
        Rh = R @ h
        Srh = _skew(Rh)
        T[:, k] = _pack(m, Rh + m * p, R @ inertia @ R.T - Sp @ Srh - Srh @ Sp - m * Sp @ Sp)
    return T


def point_mass_parameters(mass: float, r) -> np.ndarray:
    """pi (10,) of a point mass (kg) at r (3,) m: [m, m r, m (|r|^2 1 - r r^T)] about the frame's origin."""
    r = np.asarray(r, dtype=float)
    return _pack(mass, mass * r, mass * (r.dot(r) * np.eye(3) - np.outer(r, r)))


def root_bracket(v_root, w_root) -> np.ndarray:
    """a_br (3,): the bracket V(v) x V(w) of two planar-root velocities (vx, vy, wz), body frame.

    (-wz_v wy + vy wz_w, wz_v wx - vx wz_w, 0). Pinocchio's planar joint takes its velocity in the body frame; the
    Slotine-Li regressor needs a_r + a_br / 2 in its rows so that its C has D' - 2 C skew.
    """
    vx, vy, wv = v_root[0], v_root[1], v_root[2]
    wx, wy, ww = w_root[0], w_root[1], w_root[2]
    return np.array([-wv * wy + vy * ww, wv * wx - vx * ww, 0.0])


def slotine_li_regressor(model, data1, data2, q, v, v_r, a_star):
    """The two regressor calls of Y_SL(q, v, v_r, a_r) = 2 Y1 - Y2 (nv, 10 (njoints - 1)).

    Y1 = Y(q, (v + v_r) / sqrt 8, a*), Y2 = Y(q, (v - v_r) / 2, a*), a* = a_r + a_br / 2 (a_br:
    :func:`root_bracket` in the planar root's rows, zero elsewhere). Y_SL theta = D a_r + C(q, v) v_r + G with
    Pinocchio's C (D' - 2 C skew). Returns Pinocchio's buffers of ``data1`` and ``data2``: (Y1, Y2).
    """
    Y1 = pin.computeJointTorqueRegressor(model, data1, q, (v + v_r) * _INV_SQRT8, a_star)
    Y2 = pin.computeJointTorqueRegressor(model, data2, q, (v - v_r) * 0.5, a_star)
    return Y1, Y2


def slotine_li_regressor_reference(model, data, q, v, v_r, a_r, a_br) -> np.ndarray:
    """Y_SL by four regressor calls (polarisation of rnea(q, x, 0)) plus the root bracket: the oracle."""
    z = np.zeros(model.nv)
    Y = regressor(model, data, q, z, a_r + 0.5 * a_br)
    Y += 0.5 * (regressor(model, data, q, v + v_r, z) - regressor(model, data, q, v, z)
                - regressor(model, data, q, v_r, z) + regressor(model, data, q, z, z))
    return Y


# ------------------------------------------------------------------------------------------ physical sets
def pseudo_inertia(pi) -> np.ndarray:
    """J (4, 4) = [[Sigma, h], [h^T, m]], Sigma = tr(I)/2 1 - I: the body is physical iff J is positive definite."""
    m, h, inertia = _unpack(pi)
    J = np.empty((4, 4))
    J[:3, :3] = 0.5 * np.trace(inertia) * np.eye(3) - inertia
    J[:3, 3] = h
    J[3, :3] = h
    J[3, 3] = m
    return J


def _from_pseudo_inertia(J) -> np.ndarray:
    S = J[:3, :3]
    return _pack(J[3, 3], J[:3, 3], np.trace(S) * np.eye(3) - S)


def planar_gain(gamma: float, length: float) -> np.ndarray:
    """Gamma (4,) for (m kg, h_x, h_y kg m, I_zz kg m^2): gamma (1, L^2 / 2, L^2 / 2, L^4), L in m.

    In this metric the planar body's physical set is a circular cone (:func:`project_planar_cone`).
    """
    return gamma * np.array([1.0, 0.5 * length**2, 0.5 * length**2, length**4])


def project_planar_cone(theta4, length: float, m_min: float, i_min: float) -> tuple[np.ndarray, bool]:
    """(m, h_x, h_y, I_zz) projected onto {(m - m_min)(I_zz - i_min) >= h_x^2 + h_y^2, m >= m_min}.

    The exact projection in the metric of :func:`planar_gain` (closed form). A planar body with m > 0 and
    m I_zz > |h|^2 (positive inertia about its centre of mass) has a physical completion of the six parameters a
    planar joint does not transmit. Returns (projected, whether it moved).
    """
    m, hx, hy, izz = (float(c) for c in theta4)
    a, b, c = m - m_min, (izz - i_min) / length**2, math.sqrt(2.0) / length
    t = (a + b) / math.sqrt(2.0)
    r = np.array([(a - b) / math.sqrt(2.0), c * hx, c * hy])
    nr = float(np.linalg.norm(r))
    if nr <= t:
        return np.asarray(theta4, dtype=float), False
    if nr <= -t:
        t, r = 0.0, np.zeros(3)
    else:
        s = 0.5 * (t + nr)
        t, r = s, r * (s / nr)
    a, b = (t + r[0]) / math.sqrt(2.0), (t - r[0]) / math.sqrt(2.0)
    return np.array([a + m_min, r[1] / c, r[2] / c, b * length**2 + i_min]), True


def project_pseudo_inertia(pi, length: float, eps: float) -> tuple[np.ndarray, bool]:
    """pi (10,) with the scaled pseudo-inertia diag(1/L, 1/L, 1/L, 1) J diag(...)'s eigenvalues clipped to >= eps."""
    s = np.array([1.0 / length] * 3 + [1.0])
    Js = s[:, None] * pseudo_inertia(pi) * s[None, :]
    w, U = np.linalg.eigh(Js)
    if w[0] >= eps:
        return np.asarray(pi, dtype=float), False
    Js = (U * np.maximum(w, eps)) @ U.T
    return _from_pseudo_inertia(Js / (s[:, None] * s[None, :])), True


def column_rank(Ys: np.ndarray, rtol: float = 1e-8) -> tuple[list[int], list[int]]:
    """(kept, fixed): a largest set of independent columns of Ys (rows over many states), in column order.

    A column that is zero, or a combination of earlier kept ones (relative tolerance ``rtol`` on the pivots of a
    Gram-Schmidt pass over the column-normalised Ys), is fixed: the motion cannot tell it apart.
    """
    norms = np.linalg.norm(Ys, axis=0)
    scale = max(float(norms.max(initial=0.0)), 1e-300)
    kept, fixed, basis = [], [], []
    for j in range(Ys.shape[1]):
        if norms[j] <= rtol * scale:
            fixed.append(j)
            continue
        col = Ys[:, j] / norms[j]
        for b in basis:
            col = col - b.dot(col) * b
        res = float(np.linalg.norm(col))
        if res <= 1e-6:
            fixed.append(j)
            continue
        basis.append(col / res)
        kept.append(j)
    return kept, fixed
