"""Actuation B and the split of B tau = w - J^T lambda_d into motion rows (exact) and force rows (as far as B
allows). See docs/controller.md ("Force split") and docs/method.md ("The force objective").
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..errors import OptionError, VehicleError
from ..linalg import solve_general, solve_spd

__all__ = ["actuation_matrix", "ForceAllocation", "SteeredAllocation", "allocate"]


def actuation_matrix(robot, joints: Sequence[str] | str | None = None) -> tuple[np.ndarray, list[str]]:
    """B (nv x r): one unit column per actuated velocity coordinate.

    Parameters
    ----------
    robot : Robot
    joints : sequence of str, "all", or None
        Actuated joint names; ``"all"`` actuates every coordinate, the base included (B = I);
        None: the vehicle's driven wheels, its steering joints and every free joint (an arm, a
        head), not the base.

    Returns
    -------
    B : ndarray, shape (nv, r)
    names : list of str
        One label per column (joint name, or ``root_vx`` / ``root_vy`` / ``root_omega``).
    """
    model = robot.model
    if isinstance(joints, str) and joints == "all":
        idx = list(range(robot.nv))
    else:
        if joints is None:
            names = list(robot.vehicle.driven) + list(robot.steering_joints) + robot.free_joint_names
        else:
            names = list(joints)
        idx = []
        for n in names:
            if not model.existJointName(n):
                raise OptionError(f"actuated joint {n!r} not found; joints: {', '.join(robot.joint_names())}",
                                  option="actuated", value=n, known=robot.joint_names())
            jm = model.joints[model.getJointId(n)]
            idx.extend(range(jm.idx_v, jm.idx_v + jm.nv))
    every = robot.joints.velocity_labels()
    labels = [every[i] for i in idx]
    B = np.zeros((robot.nv, len(idx)))
    B[idx, range(len(idx))] = 1.0
    return B, labels


class ForceAllocation:
    """Solve B tau = w - J^T lambda_d: motion rows exactly, force rows by least squares.

    Parameters
    ----------
    R : ndarray, shape (nv, k)
        Null-space basis (body coordinates).
    J : ndarray, shape (m, nv)
        Constraint Jacobian (body coordinates).
    B : ndarray, shape (nv, r)
        Actuation (body coordinates).

    Attributes
    ----------
    case : str
        ``"motion-only"`` (r = n - m), ``"exact"`` (lambda fully assignable) or ``"least-squares"``.
    """

    def __init__(self, R: np.ndarray, J: np.ndarray, B: np.ndarray):
        M = R.T @ B
        k = R.shape[1]
        U, s, Vt = np.linalg.svd(M)
        rank = int((s > 1e-10 * max(s[0], 1.0)).sum())
        if rank < k:
            raise VehicleError(
                f"the actuators move only {rank} of the robot's {k} motion directions (rank R^T B = {rank}): "
                "actuate the wheels (and every free joint the scenario moves)"
            )
        self.B = B
        self.P0 = np.linalg.pinv(M) @ R.T  # (r, nv): tau_0 = P0 w
        self.N = Vt[rank:].T  # (r, r - k)
        sj = np.linalg.svd(J, compute_uv=False)
        if sj[-1] < 1e-10 * sj[0]:
            raise VehicleError(f"the constraint rows are dependent (singular values of J: {sj}); check the wheels")
        self.L = np.linalg.solve(J @ J.T, J)  # (m, nv): lambda = L (w - B tau)
        self.LB = self.L @ B
        #: [tau_0; lambda_0] = K w in one product, shape (r + m, nv), read-only.
        self.K = np.vstack((self.P0, self.L - self.LB @ self.P0))
        self.K.flags.writeable = False
        self._r = B.shape[1]
        if self.N.shape[1]:
            G = self.LB @ self.N
            self.G = G
            self.G_pinv = np.linalg.pinv(G)
            sg = np.linalg.svd(G, compute_uv=False)
            assignable = int((sg > 1e-10 * max(sg[0], 1.0)).sum())
            self.case = "exact" if assignable == J.shape[0] else "least-squares"
        else:
            self.G = self.G_pinv = None
            self.case = "motion-only"

    def solve(self, w: np.ndarray, lam_d: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """(tau, lambda) for generalized force w (nv,) and desired force lam_d (m,) in newtons.

        lambda is what the constrained dynamics make of tau (exact once the motion rows hold).
        """
        tl = self.K.dot(w)
        tau, lam = tl[: self._r], tl[self._r :]
        if self.G is not None and lam_d is not None:
            xi = self.G_pinv @ (lam - lam_d)
            tau = tau + self.N @ xi
            lam = lam - self.G @ xi
        return tau, lam


class SteeredAllocation:
    """The split of :func:`allocate` without lambda_d for a steered vehicle: one square solve (module doc).

    Parameters
    ----------
    expansion : SteeringExpansion
        R_b(phi) and J_b(phi) as sums over the steering basis b(phi).
    B : ndarray, shape (nv, r)
        Actuation in body coordinates, unit columns on distinct coordinates (:func:`actuation_matrix`).

    Raises
    ------
    VehicleError
        B^T B is not the identity (the square form needs unit columns).
    """

    def __init__(self, expansion, B: np.ndarray):
        nv, k, m = expansion.nv, expansion.k, expansion.m
        r = B.shape[1]
        if not np.array_equal(B.T @ B, np.eye(r)) or k + m != nv:
            raise VehicleError("SteeredAllocation needs unit actuator columns on distinct coordinates and k + m = nv")
        self.nv, self.k, self.r = nv, k, r
        sel = B @ B.T
        Ft, T = [], []
        for i in range(expansion.R_stack.shape[0]):
            R_i = expansion.R_stack[i].reshape(nv, k)
            J_i = expansion.J_stack[i].reshape(m, nv) if i < expansion.J_stack.shape[0] else np.zeros((m, nv))
            Ft.append(np.vstack(((sel @ R_i).T, J_i)).ravel())  # F^T: F then reshapes Fortran-ordered
            T.append((B.T @ R_i).ravel())
        #: F(phi)^T = (b(phi) @ F_stack).reshape(nv, nv);  B^T R_b(phi) = (b(phi) @ T_stack).reshape(r, k).
        self.F_stack, self.T_stack = np.array(Ft), np.array(T)

    def solve(self, b: np.ndarray, w: np.ndarray, t: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(tau, lambda) for the body-frame generalized force w (nv,) at the angle with basis values b (5,).

        Raises
        ------
        SimulationError
            The square system is singular to round-off (:func:`nonholo_pin.linalg.solve_general`).
        """
        nv = self.nv
        return self.solve_with(b.dot(self.F_stack).reshape(nv, nv), b.dot(self.T_stack).reshape(self.r, self.k), w, t)

    def solve_with(self, Ft: np.ndarray, T: np.ndarray, w: np.ndarray, t: float | None = None):
        """:meth:`solve` from F^T (nv, nv) and B^T R_b (r, k) already evaluated at the state."""
        x = solve_general(Ft.T, w, "the force split's [B B^T R, J^T]", t)
        k = self.k
        return T.dot(x[:k]), x[k:]


def allocate(R: np.ndarray, J: np.ndarray, B: np.ndarray, w: np.ndarray, lam_d: np.ndarray | None,
             t: float | None = None):
    """The same split as :class:`ForceAllocation` for matrices that change every step (steered wheels).

    Solved directly instead of precomputing pseudo-inverses: with M = R^T B and A = L B,
    L = (J J^T)^-1 J,

        min |A tau - (L w - lambda_d)|^2  subject to  M tau = R^T w

    through its KKT system [[A^T A, M^T], [M, 0]]; without lambda_d the minimum-norm tau meeting
    the motion rows. Returns (tau, lambda).

    Raises
    ------
    SimulationError
        A solve fails or is singular to round-off (:mod:`nonholo_pin.linalg`; ``t`` in s, when given,
        is named in the message).
    """
    M = R.T @ B
    L = solve_spd(J @ J.T, J, "the force split's J J^T (dependent constraint rows)", t)  # (J J^T)^-1 J
    Lw = L @ w
    rhs_m = R.T @ w
    if M.shape[0] == M.shape[1]:
        tau = solve_general(M, rhs_m, "the force split's R^T B (actuators miss a motion direction)", t)
    elif lam_d is None:
        tau = M.T @ solve_spd(M @ M.T, rhs_m, "the force split's motion rows M M^T", t)
    else:
        A = L @ B
        r, k = M.shape[1], M.shape[0]
        K = np.zeros((r + k, r + k))
        K[:r, :r] = A.T @ A
        K[:r, r:] = M.T
        K[r:, :r] = M
        tau = solve_general(K, np.concatenate((A.T @ (Lw - lam_d), rhs_m)), "the force split's KKT system", t)[:r]
    return tau, Lw - L @ (B @ tau)
