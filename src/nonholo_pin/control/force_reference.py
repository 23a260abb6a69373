"""lambda_d(t): the constraint force along the reference, by the constrained inverse dynamics (docs/controller.md)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..linalg import cholesky_many, cholesky_solve_many
from ..model.chained import inputs_many
from ..model.dynamics import rnea_many
from .actuation import allocate

__all__ = ["ConstraintForceAlongReference", "joint_targets_many", "motion_only_lambda_many"]


class ConstraintForceAlongReference:
    """lambda_d(t): the constraint force of the constrained inverse dynamics along the reference.

    For a robot that actuates only its n - m motion directions (wheel torques), lambda cannot be
    assigned; it follows from the motion, and tracking the motion makes lambda -> lambda_d.
    Costs one RNEA per call (a reference signal, not part of the torque law).

    :meth:`many` gives lambda_d along a whole run at once (a run's log): the same quantities as the
    calls (the controller's :meth:`~MotionForceController.reference_state` and force split), built
    column-wise, with one batched RNEA (:func:`nonholo_pin.model.robot.rnea_many`); a call per
    instant is kept as its oracle.
    """

    def __init__(self, controller, q_template: np.ndarray):
        self.c = controller
        self.q_template = np.array(q_template, dtype=float)
        self._data = controller.robot.model.createData()
        robot = controller.robot
        # what many() can build column-wise: a body-frame root with constant R, or R(phi) as a steering sum
        self._steer = None if robot.constant else robot.vehicle.steering_expansion
        #: many() builds the whole run column-wise (a body-frame root with constant R, or a steering sum).
        self.batched = controller.plan.body and (controller.plan.R is not None or self._steer is not None)

    def __call__(self, t: float) -> np.ndarray:
        c = self.c
        robot = c.robot
        q_d, v_d, a_d = c.reference_state(t, self.q_template)
        w = robot.body_force(q_d, pin.rnea(robot.model, self._data, q_d, v_d, a_d))
        plan = c.plan
        if plan.K is not None:  # the constant split: lambda = rows r: of K w
            return plan.K[plan.r:].dot(w)
        return c.allocate(q_d, w, None, t)[1]

    def many(self, times: np.ndarray, joint_targets=None) -> np.ndarray:
        """lambda_d at every instant of ``times`` (N,) s; shape (N, m), N. Row i is ``self(times[i])`` to round-off.

        ``joint_targets``: the free joints' (q_d, q_d', q_d'') at ``times``, (N, nf) each, when the caller has
        them already (:func:`joint_targets_many` of the same controller); default: evaluated here.

        Column-wise: the reference's ``evaluate_many``, the states (``state_from_x`` on columns, the frames
        by ``poses_at``), nu and nu' (:func:`~nonholo_pin.model.chained.inputs_many`), q_d
        (:meth:`Robot.configurations_from_states`,
        the free joints' targets instant by instant), v_b = R nu and v_b' = R nu' (constant R; a steered
        vehicle's R(phi) and acceleration as sums over the steering basis, as in the control step), one
        batched RNEA, and the split (the constant K on all rows at once; a steered vehicle's minimum-norm split
        on all rows at once, :func:`motion_only_lambda_many`, else instant by instant with ``allocate``).
        An x-y-yaw root, or a steered vehicle without the steering expansion, is evaluated call by call.

        Raises
        ------
        TrajectoryError, SimulationError
            As the calls (a reference outside its horizon, a singular force split).
        """
        times = np.asarray(times, dtype=float).reshape(-1)
        c = self.c
        robot = c.robot
        if not self.batched or not len(times):
            return np.array([self(t) for t in times], dtype=float).reshape(len(times), robot.m)
        Q, V, A, maps = self._reference_states(times, joint_targets)
        W = rnea_many(robot.model, Q, V, A)  # body-frame root: w_b = w
        plan = c.plan
        if plan.K is not None:
            return W @ plan.K[plan.r:].T
        R, J = maps[:2]
        lam = motion_only_lambda_many(R, J, c.B, W)
        if lam is not None:
            return lam
        return np.array([allocate(R[i], J[i], c.B, W[i], None, t)[1] for i, t in enumerate(times.tolist())])

    def _reference_states(self, times: np.ndarray, joint_targets=None):
        """(q_d (N, nq), v_d (N, nv), a_d (N, nv), maps): :meth:`MotionForceController.reference_state` at every
        instant, for a body-frame root (v_d and a_d are then the body-frame v_b and v_b'); ``maps``: a steered
        vehicle's :meth:`_steered_maps` at q_d, else None."""
        c = self.c
        robot, ref = c.robot, c.reference
        X, U, UD = ref.evaluate_many(times)
        S = np.asarray(c.transform.state_from_x(X.T), dtype=float).T
        world = ref.poses_at(times, X) if ref.anchor_times else ref.frame.to_world(S)
        nu, nu_dot = inputs_many(c.transform, S, U, UD)
        Q = robot.configurations_from_states(world, self.q_template)
        if c.nf:
            if joint_targets is None:
                joint_targets = joint_targets_many(c, times, self.q_template)
            qf, qfd, qfdd = joint_targets
            Q = robot.set_free_positions_many(Q, qf)
            nu, nu_dot = np.hstack((nu, qfd)), np.hstack((nu_dot, qfdd))
        R = c.plan.R
        if R is not None:
            return Q, nu @ R.T, nu_dot @ R.T, None
        maps = self._steered_maps(Q, world[:, 3])
        R, _, E, ex = maps
        V = np.einsum("nik,nk->ni", R, nu)
        # v_b' = R nu' + E (map_dot, d_j' v_b) (SteeringExpansion.body_acceleration, row by row in one product)
        A = np.einsum("nik,nk->ni", R, nu_dot) + np.einsum("nij,nj->ni", E, ex.acceleration_inputs_many(world, V, nu))
        return Q, V, A, maps

    def _steered_maps(self, Q: np.ndarray, phi: np.ndarray):
        """(R_b (N, nv, k), J_b (N, m, nv), E (N, nv, e), expansion) at Q's rows (N, nq) and steering angles phi."""
        ex = self._steer
        b = ex.basis_many(Q, phi)
        N, pJ = len(Q), ex.p_J
        return ((b @ ex.R_stack).reshape(N, ex.nv, ex.k), (b[:, :pJ] @ ex.J_stack).reshape(N, ex.m, ex.nv),
                (b[:, :pJ] @ ex.E_stack).reshape(N, ex.nv, ex.e_width), ex)


def joint_targets_many(controller, times: np.ndarray, q_template: np.ndarray | None = None):
    """:meth:`MotionForceController.joint_reference` at every instant of ``times`` (N,) s, stacked:
    (q_d, q_d', q_d'') of the free joints, each (N, nf) (rad or m, per s, per s^2).

    The target is the user's callable of t, so it is evaluated instant by instant.
    """
    times = np.asarray(times, dtype=float).reshape(-1)
    rows = [controller.joint_reference(t, q_template) for t in times.tolist()]
    shape = (len(times), controller.nf)
    return tuple(np.array([r[i] for r in rows], dtype=float).reshape(shape) for i in range(3))


def motion_only_lambda_many(R: np.ndarray, J: np.ndarray, B: np.ndarray, W: np.ndarray) -> np.ndarray | None:
    """lambda of :func:`nonholo_pin.control.actuation.allocate` without lambda_d at N states at once, or None.

    R (N, nv, k), J (N, m, nv), B (nv, r), W (N, nv): the minimum-norm tau = M^T (M M^T)^-1 R^T w meeting the
    motion rows (M = R^T B), then lambda = L w - L B tau with L = (J J^T)^-1 J; shape (N, m). Both Gram
    matrices by Cholesky, as ``allocate``'s ``solve_spd``. None when ``allocate`` would take another branch
    (R^T B square) or refuse a state (a Gram matrix fails ``solve_spd``'s checks): the caller then goes state
    by state, and gets ``allocate``'s own error.
    """
    Rt = R.transpose(0, 2, 1)
    M = Rt @ B
    if M.shape[1] == M.shape[2]:
        return None
    CJ, CM = cholesky_many(J @ J.transpose(0, 2, 1)), cholesky_many(M @ M.transpose(0, 2, 1))
    if CJ is None or CM is None:
        return None
    L = cholesky_solve_many(CJ, J)
    tau = M.transpose(0, 2, 1) @ cholesky_solve_many(CM, Rt @ W[:, :, None])
    return (L @ W[:, :, None] - L @ (B @ tau))[:, :, 0]
