"""One steering joint's kinematics in closed form: J_b, R_b and the body acceleration as sums over b(phi).

With one steering joint at physical angle phi, J_b's steered rows are affine in (cos phi, sin phi) and the base
map affine in tan phi, so J_b(phi) = sum_i b_i(phi) J_i (i < 3) and R_b(phi) = sum_i b_i(phi) R_i with
b(phi) = (1, cos phi, sin phi, tan phi, 1 / cos phi). See docs/model.md ("Steered wheels") for the derivation.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from ..errors import VehicleError
from ..linalg import solve_spd

__all__ = ["SteeringExpansion", "SteeringSnapshot", "steering_basis"]


def steering_basis(phi: float) -> list[float]:
    """b(phi) = (1, cos phi, sin phi, tan phi, 1 / cos phi): the functions R_b and J_b are sums over."""
    c, s = math.cos(phi), math.sin(phi)
    return [1.0, c, s, s / c, 1.0 / c]


class SteeringExpansion:
    """R_b(phi), J_b(phi) and the body acceleration of a one-steering-joint vehicle in closed form.

    See the module docstring for the math. Built from the vehicle's own generic builders
    (``constraints.jacobian_body``, the null-space construction, ``constraints.drift_body``,
    :meth:`Vehicle.body_acceleration`) and checked against them. The acceleration is

        v_b' = R_b nu' + E(phi) (base_map_dot, phi' v_b),
        E(phi) = [[I_3 on the base rows; -J_spin^+ J_b[:, base](phi) on the spin rows],
                  [0; -J_spin^+ (cos phi J_2 - sin phi J_1) on the spin rows]]   (nv, 3 + nv),

    the base rows' base_map_dot and, on the spin rows, what the rolling rows leave of it and of the
    drift; E is a sum over b(phi)[:3] too.

    Attributes
    ----------
    idx_q, idx_v : int
        The steering joint's indices; sign : float, physical angle = sign * q[idx_q].
    R_stack : ndarray, shape (5, nv * k)
        R_b(phi) = (b(phi) @ R_stack).reshape(nv, k).
    J_stack : ndarray, shape (3, m * nv)
        J_b(phi) = (b(phi)[:3] @ J_stack).reshape(m, nv).
    E_stack : ndarray, shape (3, nv * (3 + nv))
        E(phi) = (b(phi)[:3] @ E_stack).reshape(nv, 3 + nv).
    J_rot : ndarray, shape (2 m, nv)
        (J_1; J_2): the drift is phi' (cos phi J_2 - sin phi J_1) v_b.

    Raises
    ------
    VehicleError
        The sums do not reproduce the generic builders (the vehicle keeps the generic path).
    """

    #: Angles (rad) the sums are fitted at and checked at; none near |phi| = pi/2, where 1/cos blows up.
    FIT_ANGLES = np.linspace(-3.0, 3.0, 13) + 0.05
    CHECK_ANGLES = (-1.3, -0.83, -0.31, 0.0, 0.27, 0.71, 1.19)
    TOL = 1e-13

    def __init__(self, vehicle):
        st = vehicle.steering[0]
        self.idx_q, self.idx_v, self.sign = st.idx_q, st.idx_v, float(st.sign)
        self.vehicle = vehicle
        cons = vehicle.constraints
        nv, k, m = self.nv, self.k, self.m = cons.model.nv, vehicle.k, cons.m
        q0 = pin.neutral(cons.model)

        def generic(phi):
            q = q0.copy()
            q[self.idx_q] = phi / self.sign
            J = np.array(cons.jacobian_body(q))
            return q, J, vehicle.null_space_from(J, vehicle.state(q))

        samples = [generic(p) for p in self.FIT_ANGLES]
        basis = np.array([steering_basis(p) for p in self.FIT_ANGLES])
        self.J_stack = np.linalg.lstsq(basis[:, :3], np.array([J.ravel() for _, J, _ in samples]), rcond=None)[0]
        self.R_stack = np.linalg.lstsq(basis, np.array([R.ravel() for _, _, R in samples]), rcond=None)[0]
        Js = [self.J_stack[i].reshape(m, nv) for i in range(3)]
        self.J_rot = np.vstack((Js[1], Js[2]))
        pinv, spin = vehicle.spin_pinv, list(vehicle.joints.spin)
        E = np.zeros((3, nv, 3 + nv))
        E[0, :3, :3] = np.eye(3)
        for i in range(3):
            E[i, spin, :3] = -pinv @ Js[i][:, :3]
        E[1, spin, 3:] = -pinv @ Js[2]
        E[2, spin, 3:] = pinv @ Js[1]
        self.E_stack = E.reshape(3, -1)
        #: W: the projection's diagonal weights (nv,).
        self.weights = vehicle.weights
        self._what = f"the {vehicle.name}'s R^T W R (its inputs are not independent at this state)"
        rng = np.random.default_rng(0)
        for phi in self.CHECK_ANGLES:
            q, J, R = generic(phi)
            b = np.array(steering_basis(phi))
            v_b, nu, nu_dot = rng.normal(size=nv), rng.normal(size=k), rng.normal(size=k)
            a = vehicle.body_acceleration(q, v_b, nu, nu_dot)
            mine = self.body_acceleration(self.null_space(b), self.acceleration_matrix(b), vehicle.state(q), v_b, nu,
                                          nu_dot)
            errs = (np.abs(self.jacobian(b) - J).max() / max(1.0, np.abs(J).max()),
                    np.abs(self.null_space(b) - R).max() / max(1.0, np.abs(R).max()),
                    np.abs(self.drift(phi, v_b) - cons.drift_body(q, v_b)).max() / max(1.0, np.abs(v_b).max() ** 2),
                    np.abs(mine - a).max() / max(1.0, np.abs(a).max()))
            if max(errs) > self.TOL:
                raise VehicleError(f"the {vehicle.name}'s kinematics are not sums over the steering basis "
                                   f"(misfit {max(errs):.2g} at phi = {phi} rad)", vehicle=vehicle.name)

    def phi(self, q: np.ndarray) -> float:
        """Physical steering angle at q, rad."""
        return self.sign * float(q[self.idx_q])

    def jacobian(self, b) -> np.ndarray:
        """J_b at the angle whose basis values are b (at least the first 3; sequence or array), shape (m, nv)."""
        return np.dot(b[:3], self.J_stack).reshape(self.m, self.nv)

    def null_space(self, b: np.ndarray) -> np.ndarray:
        """R_b at the angle whose basis values are b (array (5,)), shape (nv, k)."""
        return b.dot(self.R_stack).reshape(self.nv, self.k)

    def acceleration_matrix(self, b: np.ndarray) -> np.ndarray:
        """E(phi) (class docstring) at the angle whose basis values are b, shape (nv, 3 + nv)."""
        return b[:3].dot(self.E_stack).reshape(self.nv, 3 + self.nv)

    def drift(self, phi: float, v_b: np.ndarray) -> np.ndarray:
        """(d/dt J_b) v_b = phi' (cos phi J_2 - sin phi J_1) v_b with phi' = sign v_b[idx_v], shape (m,)."""
        rate = self.sign * float(v_b[self.idx_v])
        h = self.J_rot.dot(v_b)
        return (rate * math.cos(phi)) * h[self.m:] - (rate * math.sin(phi)) * h[: self.m]

    def inputs(self, R: np.ndarray, v_b: np.ndarray) -> np.ndarray:
        """nu = (R^T W R)^-1 R^T W v_b (the vehicle's projection) for R = R_b at this state, shape (k,).

        Raises
        ------
        SimulationError
            R^T W R is singular to round-off (:func:`nonholo_pin.linalg.solve_spd`).
        """
        RtW = R.T * self.weights
        return self.solve_projection(RtW.dot(np.column_stack((R, v_b))))

    def solve_projection(self, GR: np.ndarray) -> np.ndarray:
        """(R^T W R)^-1 (R^T W v_b) from GR = R^T W [R | v_b] (k, k + 1)."""
        k = self.k
        if k == 2:  # Cramer's rule, when far from singular (else the checked solve says why)
            (g00, g01, r0), (_, g11, r1) = GR.tolist()
            det = g00 * g11 - g01 * g01
            if det > 1e-10 * g00 * g11:
                return np.array([(g11 * r0 - g01 * r1) / det, (g00 * r1 - g01 * r0) / det])
        return solve_spd(GR[:, :k], GR[:, k], self._what)

    def stack(self, extra=()) -> np.ndarray:
        """The sums a :class:`SteeringSnapshot` refills per angle, side by side: shape (5, p).

        Layout: A = [R_b | v_b | E] (nv, k + 1 + 3 + nv), R_b^T W (k, nv), then each ``extra`` stack (5, p_i).
        """
        nv, k = self.nv, self.k
        n_b = self.R_stack.shape[0]
        A = np.zeros((n_b, nv, k + 4 + nv))
        A[:, :, :k] = self.R_stack.reshape(n_b, nv, k)
        A[:3, :, k + 1:] = self.E_stack.reshape(3, nv, 3 + nv)
        RtW = self.R_stack.reshape(n_b, nv, k).transpose(0, 2, 1) * self.weights  # (n_b, k, nv)
        stacks = [A.reshape(n_b, -1), RtW.reshape(n_b, -1)] + [np.asarray(st).reshape(n_b, -1) for st, _ in extra]
        return np.hstack(stacks)

    def snapshot(self, extra=()) -> SteeringSnapshot:
        """Buffers for R_b, R_b^T W, E and ``extra`` sums over the basis, refilled per angle (hot paths)."""
        return SteeringSnapshot(self, extra)

    def body_acceleration(self, R: np.ndarray, E: np.ndarray, s, v_b: np.ndarray, nu: np.ndarray,
                          nu_dot: np.ndarray) -> np.ndarray:
        """v_b' = R_b nu' + E (base_map_dot, phi' v_b) (class docstring), with R_b = R and E at this state."""
        rate = self.sign * float(v_b[self.idx_v])
        return R.dot(nu_dot) + E.dot(np.concatenate((self.vehicle.base_map_dot(s, nu), rate * v_b)))


class SteeringSnapshot:
    """R_b, R_b^T W and E of a :class:`SteeringExpansion` (and any other sums over the steering basis, ``extra``)
    at one steering angle, in buffers that :meth:`update` refills with ONE product b(phi) @ stack.

    The views (``R``, ``E``, ``nu_dot``, ``extra``) are made once and stay valid; their contents change at
    every update, so nothing computed from them may keep them (the control step copies what it returns).
    Layout: A = [R_b | v_b | E] (nv, k + 1 + 3 + nv), so that R^T W [R_b | v_b] (the projection's normal
    equations) and A (nu', 0, base_map_dot, phi' v_b) = v_b' are one product each.

    Parameters
    ----------
    expansion : SteeringExpansion
    extra : sequence of (stack (5, p), shape)
        Further sums over the basis, e.g. the force split's matrices; reshaped views in ``extra``.
    """

    def __init__(self, expansion: SteeringExpansion, extra=()):
        ex = self.expansion = expansion
        nv, k = ex.nv, ex.k
        w = k + 4 + nv
        self._stack = ex.stack(extra)
        self._buf = np.empty(self._stack.shape[1])
        ends = np.cumsum([0, nv * w, k * nv] + [int(np.prod(shape)) for _, shape in extra]).tolist()
        self.A = self._buf[ends[0]:ends[1]].reshape(nv, w)
        self.R, self._Rv, self.E = self.A[:, :k], self.A[:, :k + 1], self.A[:, k + 1:]
        self.RtW = self._buf[ends[1]:ends[2]].reshape(k, nv)
        self.extra = [self._buf[ends[2 + i]:ends[3 + i]].reshape(shape) for i, (_, shape) in enumerate(extra)]
        self._y = np.zeros(w)  # (nu', 0, base_map_dot, phi' v_b)
        #: nu' (k,): the caller writes it, :meth:`body_acceleration` reads it.
        self.nu_dot = self._y[:k]
        self._k = k
        self.phi = math.nan

    def update(self, phi: float) -> None:
        """Refill every view for the physical steering angle phi (rad)."""
        np.dot(steering_basis(phi), self._stack, out=self._buf)
        self.phi = phi

    def inputs(self, v_b: np.ndarray) -> np.ndarray:
        """nu = (R^T W R)^-1 R^T W v_b at the current angle, shape (k,) (a fresh array)."""
        self._Rv[:, self._k] = v_b
        return self.expansion.solve_projection(self.RtW.dot(self._Rv))

    def body_acceleration(self, s, v_b: np.ndarray, nu: np.ndarray) -> np.ndarray:
        """v_b' = R_b nu' + E (base_map_dot, phi' v_b) with nu' from ``nu_dot``, shape (nv,) (a fresh array)."""
        ex, y, k = self.expansion, self._y, self._k
        y[k + 1:k + 4] = ex.vehicle.base_map_dot(s, nu)
        np.multiply(v_b, ex.sign * float(v_b[ex.idx_v]), out=y[k + 4:])
        return self.A.dot(y)


