"""Steered vehicles' kinematics in closed form: J_b, R_b and the body acceleration as sums over a basis b(q, phi).

J_b is a sum of fixed matrices times functions of the steering joints (1, cos and sin of each joint's angle, the
linkage row's entries), R_b's non-spin rows a sum of fixed matrices times functions of the steering angle phi (1,
tan phi, the linked joints' rates dL'/phi', dR'/phi'); the spin rows the rolling rows leave are their products.
One steering joint (the tricycle) or two held by a linkage (the Ackermann car) are the same mechanism with other
data. See docs/model.md ("Steered wheels").
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from ..errors import VehicleError
from ..linalg import solve_spd

__all__ = ["SteeringExpansion", "SteeringSnapshot"]


class SteeringExpansion:
    """R_b, J_b, the drift and the body acceleration of a steered vehicle as sums over its basis b(q, phi).

    With J(q) = sum_a f_a(q) J_a (:meth:`RollingConstraints.jacobian_terms`: f = 1, cos d_j, sin d_j of each
    steering joint j, the linkage row's dh/d dL, dh/d dR) and R_others(phi) = sum_c g_c(phi) M_c
    (:meth:`Vehicle.map_terms`: g = 1, tan phi, the linked joints' rates), the spin rows are
    R_spin = -J_spin^+ J_others R_others = sum_(a, c) f_a g_c (-J_spin^+ J_a[:, others] M_c[others]), so

        b = (f_a g_c over the products (a, c) whose matrix is not zero, the f_a first),
        J_b = sum_(i < p_J) b_i J_i,   R_b = sum_i b_i R_i,
        (d/dt J_b) v_b = sum_j d_j' (cos d_j J_(sin j) - sin d_j J_(cos j)) v_b  (+ the linkage row's own drift),
        v_b' = R_b nu' + E (map_dot, d_1' v_b, ..., d_ns' v_b),   E = sum_(i < p_J) b_i E_i,

    with map_dot = (d/dt R_others) nu on the rows :meth:`Vehicle.map_dot_rows` (the base's three: v phi' / (L
    cos^2 phi) along the yaw-rate map; linked steering joints: g'(phi) phi'^2). E puts map_dot on its rows and, on
    the spin rows, what the rolling rows leave of it and of the drift (the linkage row has no spin column, so
    J_spin^+ has a zero column for it and its drift does not reach the spins). Every matrix is built from the
    structure, exactly; the sums are checked against the vehicle's generic builders at steering angles across
    the range and states off the linkage.

    Attributes
    ----------
    steering : list of SteeringJoint
        The steering joints, the order of the drift's rates.
    idx_q, idx_v, sign : int, int, float
        The first steering joint's indices and sign (the only one for the tricycle).
    R_stack : ndarray, shape (p, nv * k)
    J_stack : ndarray, shape (p_J, m * nv)
    E_stack : ndarray, shape (p_J, nv * e), e = len(map_dot_rows) + ns nv
    products : list of (int, int)
        (a, c): b_i = f_a g_c.
    J_rot : ndarray, shape (2 ns m, nv)
        (J_(cos 1); J_(sin 1); ...): the rolling drift from one product with v_b.

    Raises
    ------
    VehicleError
        The sums do not reproduce the generic builders (the vehicle keeps the generic path).
    """

    #: Steering angles (fractions of the vehicle's limit, or rad where it has none) the sums are checked at.
    CHECK_FRACTIONS = (-0.97, -0.6, -0.2, 0.0, 0.25, 0.7, 0.95)
    TOL = 1e-13

    def __init__(self, vehicle):
        self.vehicle = vehicle
        cons = self.constraints = vehicle.constraints
        nv, k, m = self.nv, self.k, self.m = cons.model.nv, vehicle.k, cons.m
        self.steering = cons.steering_joints
        st = self.steering[0]
        self.idx_q, self.idx_v, self.sign = st.idx_q, st.idx_v, float(st.sign)
        self.linkage = cons.linkage
        self.linkage_row = cons.linkage_row
        ivs = [j.idx_v for j in self.steering]
        #: (left, right): the linkage's joints' positions in ``steering``, or None.
        self.linkage_joints = (None if self.linkage is None else
                               (ivs.index(self.linkage.left.idx_v), ivs.index(self.linkage.right.idx_v)))
        Jt, self.jacobian_names = cons.jacobian_terms()
        Mt, self.map_names = vehicle.map_terms()
        spin, others = list(vehicle.joints.spin), list(vehicle.joints.others)
        pinv = vehicle.spin_pinv
        p_J = len(Jt)
        products, R = [], []
        scale = max(1.0, float(np.abs(Mt).max()))
        for c in range(len(Mt)):
            for a in range(p_J):
                Ri = np.zeros((nv, k))
                if a == 0:
                    Ri[others] = Mt[c][others]
                Ri[spin] = -pinv @ (Jt[a][:, others] @ Mt[c][others])
                # a product whose matrix is rounding (a steering column of a rolling row: cos(pi/2) of an exact
                # rotation, 6e-17) is left out; the check below bounds what that leaves
                if c == 0 or np.abs(Ri).max() > 1e-14 * scale:
                    products.append((a, c))
                    R.append(Ri.ravel())
        self.products = products
        self.R_stack = np.array(R)
        self.J_stack = Jt.reshape(p_J, m * nv)
        self.p_J = p_J
        # E: map_dot on its rows; the spins' share of map_dot and of each joint's drift d_j' (cos J_sin - sin J_cos)
        rows = vehicle.map_dot_rows()
        self.n_map, ns = len(rows), len(self.steering)
        width = self.n_map + ns * nv
        E = np.zeros((p_J, nv, width))
        for i, r in enumerate(rows):
            E[0, r, i] = 1.0
        for a in range(p_J):
            E[a][np.ix_(spin, range(self.n_map))] = -pinv @ Jt[a][:, rows]
        pos = {name: i for i, name in enumerate(self.jacobian_names)}
        rot = []
        for j in range(ns):
            ic, is_ = pos[("cos", j)], pos[("sin", j)]
            cols = slice(self.n_map + j * nv, self.n_map + (j + 1) * nv)
            E[ic][spin, cols] = -pinv @ Jt[is_]
            E[is_][spin, cols] = pinv @ Jt[ic]
            rot += [Jt[ic], Jt[is_]]
        self.E_stack = E.reshape(p_J, -1)
        self.e_width = width
        self.J_rot = np.vstack(rot)
        self._jac_index = [(pos[("cos", j)], pos[("sin", j)]) for j in range(ns)]
        #: W: the projection's diagonal weights (nv,).
        self.weights = vehicle.weights
        self._what = f"the {vehicle.name}'s R^T W R (its inputs are not independent at this state)"
        self._check()

    # -------------------------------------------------------------- the basis
    def phi(self, q) -> float:
        """The vehicle's steering angle at q (its state's phi), rad."""
        return self.vehicle.steering_angle(q)

    def basis(self, q, phi: float | None = None) -> list[float]:
        """b of the state at the configuration q with steering angle phi (default the state's, :meth:`phi`): one
        float per product (class docstring). The joints' functions f are taken at the vehicle's kinematic
        configuration (:meth:`Vehicle.kinematic_configuration`: q, or joints held by a linkage on it at phi)."""
        phi = self.phi(q) if phi is None else phi
        f = self.constraints.jacobian_functions(self.vehicle.kinematic_configuration(q, phi))
        g = self.vehicle.map_functions(phi)
        return [f[a] * g[c] for a, c in self.products]

    def basis_many(self, Q: np.ndarray, phi: np.ndarray) -> np.ndarray:
        """:meth:`basis` of every row of Q (N, nq) at the angles phi (N,), shape (N, p)."""
        f = self.constraints.jacobian_functions_many(self.vehicle.kinematic_configurations(Q, phi))
        g = self.vehicle.map_functions_many(np.asarray(phi, dtype=float))
        a, c = (np.array(x, dtype=int) for x in zip(*self.products))
        return f[:, a] * g[:, c]

    def _check(self) -> None:
        """The sums against the generic builders: on the linkage across the steering range (as the state moves),
        and off it (the joints perturbed: a friction plant's states, whose kinematics the vehicle takes on the
        linkage at their phi); the drift is the plant's, at the joints' own angles."""
        vehicle, cons = self.vehicle, self.constraints
        q0 = pin.neutral(cons.model)
        limit = vehicle.max_steering if math.isfinite(getattr(vehicle, "max_steering", math.inf)) else 1.0
        rng = np.random.default_rng(0)
        nv, k = self.nv, self.k
        for frac in self.CHECK_FRACTIONS:
            for off in (0.0, 1e-3):
                q = vehicle.configuration(q0, np.array([0.0, 0.0, 0.0, frac * limit]))
                for st in self.steering:
                    q[st.idx_q] += off * rng.normal()
                J = np.array(vehicle.kinematic_jacobian_body(q))
                s = vehicle.state(q)
                R = vehicle.null_space_from(J, s)
                b = np.array(self.basis(q))
                v_b, nu, nu_dot = rng.normal(size=nv), rng.normal(size=k), rng.normal(size=k)
                a = vehicle.body_acceleration(q, v_b, nu, nu_dot)
                mine = self.body_acceleration(self.null_space(b), self.acceleration_matrix(b), s, v_b, nu, nu_dot)
                errs = (np.abs(self.jacobian(b) - J).max() / max(1.0, np.abs(J).max()),
                        np.abs(self.null_space(b) - R).max() / max(1.0, np.abs(R).max()),
                        np.abs(self.drift(q, v_b) - cons.drift_body(q, v_b)).max() / max(1.0, np.abs(v_b).max() ** 2),
                        np.abs(mine - a).max() / max(1.0, np.abs(a).max()))
                if max(errs) > self.TOL:
                    raise VehicleError(f"the {vehicle.name}'s kinematics are not sums over its steering basis "
                                       f"(misfit {max(errs):.2g} at phi = {s[3]:.4g} rad)", vehicle=vehicle.name)

    # -------------------------------------------------------------- the sums
    def jacobian(self, b) -> np.ndarray:
        """J_b at the state whose basis values are b (at least the first p_J; sequence or array), shape (m, nv)."""
        return np.dot(b[: self.p_J], self.J_stack).reshape(self.m, self.nv)

    def null_space(self, b: np.ndarray) -> np.ndarray:
        """R_b at the state whose basis values are b (array (p,)), shape (nv, k)."""
        return b.dot(self.R_stack).reshape(self.nv, self.k)

    def acceleration_matrix(self, b: np.ndarray) -> np.ndarray:
        """E (class docstring) at the state whose basis values are b, shape (nv, e)."""
        return b[: self.p_J].dot(self.E_stack).reshape(self.nv, self.e_width)

    def rates(self, v_b) -> list[float]:
        """The steering joints' physical rates d_j' = sign_j v_b[idx_v_j], rad/s."""
        return [st.sign * float(v_b[st.idx_v]) for st in self.steering]

    def drift(self, q, v_b: np.ndarray) -> np.ndarray:
        """(d/dt J_b) v_b (class docstring), shape (m,), m/s^2."""
        m = self.m
        h = self.J_rot.dot(v_b)
        out = None
        for j, st in enumerate(self.steering):
            d = st.sign * float(q[st.idx_q])
            rate = st.sign * float(v_b[st.idx_v])
            term = (rate * math.cos(d)) * h[(2 * j + 1) * m:(2 * j + 2) * m] - (rate * math.sin(d)) * h[2 * j * m:
                                                                                                   (2 * j + 1) * m]
            out = term if out is None else out + term
        if self.linkage is not None:
            out[self.linkage_row] = self.constraints.linkage_drift(q, v_b)
        return out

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

    def acceleration_inputs(self, s, v_b: np.ndarray, nu: np.ndarray) -> np.ndarray:
        """(map_dot, d_1' v_b, ..., d_ns' v_b): what E multiplies, shape (e,)."""
        return np.concatenate([self.vehicle.map_dot(s, nu)] + [r * v_b for r in self.rates(v_b)])

    def acceleration_inputs_many(self, S: np.ndarray, V: np.ndarray, NU: np.ndarray) -> np.ndarray:
        """:meth:`acceleration_inputs` of every row (states S (N, 4), v_b V (N, nv), nu NU (N, k)), shape (N, e)."""
        md = self.vehicle.map_dot_many(np.asarray(S, dtype=float), np.asarray(NU, dtype=float))
        return np.hstack([md] + [(st.sign * V[:, st.idx_v])[:, None] * V for st in self.steering])

    def stack(self, extra=()) -> np.ndarray:
        """The sums a :class:`SteeringSnapshot` refills per state, side by side: shape (p, total).

        Layout: A = [R_b | v_b | E] (nv, k + 1 + e), R_b^T W (k, nv), then each ``extra`` stack (p, p_i).
        """
        nv, k = self.nv, self.k
        n_b = self.R_stack.shape[0]
        A = np.zeros((n_b, nv, k + 1 + self.e_width))
        A[:, :, :k] = self.R_stack.reshape(n_b, nv, k)
        A[: self.p_J, :, k + 1:] = self.E_stack.reshape(self.p_J, nv, self.e_width)
        RtW = self.R_stack.reshape(n_b, nv, k).transpose(0, 2, 1) * self.weights  # (n_b, k, nv)
        stacks = [A.reshape(n_b, -1), RtW.reshape(n_b, -1)] + [np.asarray(st).reshape(n_b, -1) for st, _ in extra]
        return np.hstack(stacks)

    def snapshot(self, extra=()) -> SteeringSnapshot:
        """Buffers for R_b, R_b^T W, E and ``extra`` sums over the basis, refilled per state (hot paths)."""
        return SteeringSnapshot(self, extra)

    def body_acceleration(self, R: np.ndarray, E: np.ndarray, s, v_b: np.ndarray, nu: np.ndarray,
                          nu_dot: np.ndarray) -> np.ndarray:
        """v_b' = R_b nu' + E (map_dot, d_j' v_b) (class docstring), with R_b = R and E at this state."""
        return R.dot(nu_dot) + E.dot(self.acceleration_inputs(s, v_b, nu))


class SteeringSnapshot:
    """R_b, R_b^T W and E of a :class:`SteeringExpansion` (and any other sums over its basis, ``extra``) at one
    state, in buffers that :meth:`update` refills with ONE product b @ stack.

    The views (``R``, ``E``, ``nu_dot``, ``extra``) are made once and stay valid; their contents change at
    every update, so nothing computed from them may keep them (the control step copies what it returns).
    Layout: A = [R_b | v_b | E] (nv, k + 1 + e), so that R^T W [R_b | v_b] (the projection's normal
    equations) and A (nu', 0, map_dot, d_j' v_b) = v_b' are one product each.

    Parameters
    ----------
    expansion : SteeringExpansion
    extra : sequence of (stack (p, p_i), shape)
        Further sums over the basis, e.g. the force split's matrices; reshaped views in ``extra``.
    """

    def __init__(self, expansion: SteeringExpansion, extra=()):
        ex = self.expansion = expansion
        nv, k = ex.nv, ex.k
        w = k + 1 + ex.e_width
        self._stack = ex.stack(extra)
        self._buf = np.empty(self._stack.shape[1])
        ends = np.cumsum([0, nv * w, k * nv] + [int(np.prod(shape)) for _, shape in extra]).tolist()
        self.A = self._buf[ends[0]:ends[1]].reshape(nv, w)
        self.R, self._Rv, self.E = self.A[:, :k], self.A[:, :k + 1], self.A[:, k + 1:]
        self.RtW = self._buf[ends[1]:ends[2]].reshape(k, nv)
        self.extra = [self._buf[ends[2 + i]:ends[3 + i]].reshape(shape) for i, (_, shape) in enumerate(extra)]
        self._y = np.zeros(w)  # (nu', 0, map_dot, d_j' v_b)
        #: nu' (k,): the caller writes it, :meth:`body_acceleration` reads it.
        self.nu_dot = self._y[:k]
        self._k = k
        self._map = slice(k + 1, k + 1 + ex.n_map)
        self._rot = [(slice(k + 1 + ex.n_map + j * nv, k + 1 + ex.n_map + (j + 1) * nv), st.idx_v, float(st.sign))
                     for j, st in enumerate(ex.steering)]
        self.phi = math.nan

    def update(self, phi: float, q) -> None:
        """Refill every view for the state with steering angle phi (rad) at the configuration q (array or list)."""
        np.dot(self.expansion.basis(q, phi), self._stack, out=self._buf)
        self.phi = phi

    def inputs(self, v_b: np.ndarray) -> np.ndarray:
        """nu = (R^T W R)^-1 R^T W v_b at the current state, shape (k,) (a fresh array)."""
        self._Rv[:, self._k] = v_b
        return self.expansion.solve_projection(self.RtW.dot(self._Rv))

    def body_acceleration(self, s, v_b: np.ndarray, nu: np.ndarray) -> np.ndarray:
        """v_b' = R_b nu' + E (map_dot, d_j' v_b) with nu' from ``nu_dot``, shape (nv,) (a fresh array)."""
        y = self._y
        y[self._map] = self.expansion.vehicle.map_dot(s, nu)
        for sl, iv, sign in self._rot:
            np.multiply(v_b, sign * float(v_b[iv]), out=y[sl])
        return self.A.dot(y)
