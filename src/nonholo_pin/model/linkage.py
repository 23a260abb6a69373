"""The Ackermann steering linkage: the holonomic relation h(dL, dR) = 0 between a car's two steering joints, its
derivatives, and the closed forms of the wheel angles along the equivalent bicycle's angle phi. See
docs/model.md ("Ackermann steering").
"""

from __future__ import annotations

import math

import numpy as np

from .wheels import SteeringJoint

__all__ = ["AckermannLinkage"]


class AckermannLinkage:
    """h(dL, dR) = L sin(dL - dR) - W sin dL sin dR = 0: all four wheels roll about one point of the rear axle line.

    dL, dR are the physical steering angles (about +z, positive steers left) of the left and right front wheels,
    ``sign * q[idx_q]`` of their joints; L is the wheelbase (rear axle to the steering axes) and W the distance
    between the steering axes. h = 0 is cot dR - cot dL = W / L, bounded through straight driving. On it both angles
    are functions of the equivalent bicycle's angle phi (cot phi = (cot dL + cot dR) / 2), with a = W / 2:

        dL(phi) = atan2(L sin phi, L cos phi - a sin phi),   dR(phi) = atan2(L sin phi, L cos phi + a sin phi),
        dL'/phi' = g_L(phi) = L^2 / rho_L^2,   rho_L^2 = (L cos phi - a sin phi)^2 + L^2 sin^2 phi   (R: a -> -a).

    h is in metres, so its multiplier (J_h^T lambda_h on the steering joints, J_h the gradient) is a force in N, as
    the rolling rows' are.

    Parameters
    ----------
    left, right : SteeringJoint
        The steering joints of the left (+y of the vehicle frame) and right front wheels.
    wheelbase : float
        L, m.
    width : float
        W, m: the distance between the two steering axes.
    """

    def __init__(self, left: SteeringJoint, right: SteeringJoint, wheelbase: float, width: float):
        self.left, self.right = left, right
        self.wheelbase, self.width = float(wheelbase), float(width)
        self._a = 0.5 * self.width
        self.joints = (left, right)

    # -------------------------------------------------------------- the relation
    def angles(self, q) -> tuple[float, float]:
        """(dL, dR), rad, at q (nq,) (array or list)."""
        return self.left.sign * float(q[self.left.idx_q]), self.right.sign * float(q[self.right.idx_q])

    def angles_many(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(dL, dR), rad, each of shape (N,), at every row of Q (N, nq)."""
        return self.left.sign * Q[:, self.left.idx_q], self.right.sign * Q[:, self.right.idx_q]

    def value(self, dL: float | np.ndarray, dR: float | np.ndarray) -> float | np.ndarray:
        """h(dL, dR), m (floats, or arrays of angles)."""
        if isinstance(dL, np.ndarray):
            return self.wheelbase * np.sin(dL - dR) - self.width * np.sin(dL) * np.sin(dR)
        return self.wheelbase * math.sin(dL - dR) - self.width * math.sin(dL) * math.sin(dR)

    def gradient(self, dL, dR):
        """(dh/d dL, dh/d dR), m/rad (floats, or arrays of angles)."""
        L, W = self.wheelbase, self.width
        if isinstance(dL, np.ndarray):
            cd = np.cos(dL - dR)
            return L * cd - W * np.cos(dL) * np.sin(dR), -L * cd - W * np.sin(dL) * np.cos(dR)
        cd = math.cos(dL - dR)
        return (L * cd - W * math.cos(dL) * math.sin(dR), -L * cd - W * math.sin(dL) * math.cos(dR))

    def hessian(self, dL: float, dR: float) -> tuple[float, float, float]:
        """(h_LL, h_LR, h_RR), m/rad^2: the drift of the row J_h is h_LL dL'^2 + 2 h_LR dL' dR' + h_RR dR'^2."""
        L, W = self.wheelbase, self.width
        sd = math.sin(dL - dR)
        ss = W * math.sin(dL) * math.sin(dR)
        return -L * sd + ss, L * sd - W * math.cos(dL) * math.cos(dR), -L * sd + ss

    def drift(self, dL: float, dR: float, rate_L: float, rate_R: float) -> float:
        """(d/dt J_h) v = h_LL dL'^2 + 2 h_LR dL' dR' + h_RR dR'^2, m/s^2 (rates in rad/s)."""
        hll, hlr, hrr = self.hessian(dL, dR)
        return hll * rate_L * rate_L + 2.0 * hlr * rate_L * rate_R + hrr * rate_R * rate_R

    # -------------------------------------------------------------- the closed forms along phi
    def wheel_angles(self, phi):
        """(dL, dR) on h = 0 at the bicycle angle phi (rad; floats or arrays)."""
        L, a = self.wheelbase, self._a
        sp, cp = np.sin(phi), np.cos(phi)
        return np.arctan2(L * sp, L * cp - a * sp), np.arctan2(L * sp, L * cp + a * sp)

    def rates(self, phi):
        """(g_L, g_R) = (dL'/phi', dR'/phi') on h = 0 at phi (dimensionless; a float, or an array of angles)."""
        L, a = self.wheelbase, self._a
        m = np if isinstance(phi, np.ndarray) else math
        sp, cp = m.sin(phi), m.cos(phi)
        L2 = L * L
        ls = L2 * sp * sp
        return L2 / ((L * cp - a * sp) ** 2 + ls), L2 / ((L * cp + a * sp) ** 2 + ls)

    def rate_slopes(self, phi):
        """(dg_L/dphi, dg_R/dphi): the steering joints' accelerations are g phi'' + g' phi'^2 (rad^-1; a float, or
        an array of angles)."""
        L, a = self.wheelbase, self._a
        m = np if isinstance(phi, np.ndarray) else math
        sp, cp = m.sin(phi), m.cos(phi)
        L2 = L * L
        ls = L2 * sp * sp
        rl, rr = (L * cp - a * sp) ** 2 + ls, (L * cp + a * sp) ** 2 + ls
        c2, s2 = m.cos(2.0 * phi), m.sin(2.0 * phi)
        drl, drr = -2.0 * a * L * c2 + a * a * s2, 2.0 * a * L * c2 + a * a * s2
        return -L2 * drl / (rl * rl), -L2 * drr / (rr * rr)

    def bicycle_angle(self, dL, dR):
        """phi of the joint angles (floats or arrays): atan((t_L + t_R) / 2), t_L = L sin dL / (L cos dL + a sin dL)
        and t_R = L sin dR / (L cos dR - a sin dR) the tan phi each wheel alone gives. On h = 0 both equal tan phi
        (cot phi = (cot dL + cot dR) / 2); off it (a friction plant, a linkage fitted by a polynomial) their mean is
        smooth through straight driving, where the cot form is 0 / 0."""
        L, a = self.wheelbase, self._a
        sL, cL, sR, cR = np.sin(dL), np.cos(dL), np.sin(dR), np.cos(dR)
        return np.arctan(0.5 * (L * sL / (L * cL + a * sL) + L * sR / (L * cR - a * sR)))

    def bicycle_angle_floats(self, dL: float, dR: float) -> float:
        """:meth:`bicycle_angle` of two floats with ``math`` (the control step's hot path)."""
        L, a = self.wheelbase, self._a
        sL, cL, sR, cR = math.sin(dL), math.cos(dL), math.sin(dR), math.cos(dR)
        return math.atan(0.5 * (L * sL / (L * cL + a * sL) + L * sR / (L * cR - a * sR)))

    def limit(self, left_range: tuple[float, float], right_range: tuple[float, float]) -> float:
        """The largest |phi| (rad) at which both wheels stay within their physical ranges (lo, hi) (rad; +-inf
        where a joint has none): the inner wheel's limit binds (it turns more), on either side."""
        L, a = self.wheelbase, self._a
        bounds = [math.pi / 2]

        def phi_of(delta, side):  # the bicycle angle at which the wheel on ``side`` (+1 left, -1 right) is at delta
            return math.atan2(L * math.sin(delta), L * math.cos(delta) + side * a * math.sin(delta))

        for (lo, hi), side in ((left_range, 1.0), (right_range, -1.0)):
            for lim, sgn in ((hi, 1.0), (lo, -1.0)):
                if math.isfinite(lim) and sgn * lim < math.pi / 2 and sgn * lim > 0:
                    bounds.append(abs(phi_of(lim, side)))
                elif math.isfinite(lim) and sgn * lim <= 0:
                    bounds.append(0.0)  # the wheel cannot turn that way at all
        return min(bounds)

    # -------------------------------------------------------------- a polynomial stand-in (MuJoCo's joint equality)
    def polynomial(self, phi_max: float, degree: int = 4, samples: int = 401) -> tuple[np.ndarray, float]:
        """(coefficients a_0..a_degree, largest error rad) of q_R = sum_i a_i q_L^i in the joints' own coordinates
        (q = sign * angle): the linkage as MuJoCo's joint equality holds it.

        a_0 = 0 and a_1 = sign_L sign_R are the linkage's own (straight driving, where dR'/dL' = 1: no toe, the right
        rate), the others least squares over phi uniform in |phi| <= phi_max. No polynomial of degree 4 holds the
        linkage over a whole car's range (dR(dL) = atan(tan dL / (1 + (W / L) tan dL)) has a pole just beyond the
        outer wheel's limit): the error grows from the middle of the range towards its ends (the MIT racecar:
        3.4e-4 rad within |phi| <= 0.1 rad, 1.9e-2 at 0.81)."""
        phi = np.linspace(-phi_max, phi_max, samples)
        dL, dR = self.wheel_angles(phi)
        qL, qR = self.left.sign * dL, self.right.sign * dR
        a1 = self.left.sign * self.right.sign
        A = np.column_stack([qL**i for i in range(2, degree + 1)])
        coef = np.concatenate(([0.0, a1], np.linalg.lstsq(A, qR - a1 * qL, rcond=None)[0]))
        err = float(np.abs(np.polynomial.polynomial.polyval(qL, coef) - qR).max())
        return coef, err
