"""The control step array by array, through the generic builders: what the fast and compiled steps must equal."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from nonholo_pin.control.cascade import virtual_control
from nonholo_pin.control.controller import ControlOutput
from nonholo_pin.control.references import U1_MIN
from nonholo_pin.errors import StateError, TrajectoryError
from nonholo_pin.model.chained import wrap_angle
from nonholo_pin.model.dynamics import constrained_forward_dynamics

__all__ = ["step_reference"]


def step_reference(controller, t: float, q: np.ndarray, v: np.ndarray) -> ControlOutput:
    """The controller's step array by array through the generic builders: the oracle of its fast and compiled steps.

    Raises
    ------
    StateError
        Non-finite state, or a state near the chained transform's singularity.
    TrajectoryError
        u1d breaks Assumption 1 at t (sign change, or |u1d| < U1_MIN); ``.t`` and ``.u1d`` hold the data.
    SimulationError
        A solve of the force split fails at this state (steered vehicles).
    """
    if not (np.isfinite(q).all() and np.isfinite(v).all()):
        raise StateError(
            f"t = {t:.6g} s: the state is not finite (q has {np.count_nonzero(~np.isfinite(q))}, "
            f"v has {np.count_nonzero(~np.isfinite(v))} NaN/inf entries); check the initial state, "
            "the time step and the gains", t=float(t))
    robot, tr = controller.robot, controller.transform
    x_d, u_d, u_d_dot = controller.reference.evaluate(t)
    if not controller.sigma * float(u_d[0]) >= U1_MIN:
        raise TrajectoryError(
            f"t = {t:.6g} s: u1d = {float(u_d[0]):.6g} breaks Assumption 1 (the law was built with sign(u1d) = "
            f"{controller.sigma:+.0f} and needs |u1d| >= {U1_MIN:g}); {tr.u1_hint}, or split the reference where it "
            "reverses", t=float(t), u1d=float(u_d[0]))
    s = robot.vehicle_state(q)
    if controller.reference.anchor_times:
        s = controller.reference.frame_at(t).to_local(s)
    elif not controller.frame.identity:
        s = controller.frame.to_local(s)
    why = tr.singularity(s)
    if why is not None:
        raise StateError(f"t = {t:.6g} s: {why}", t=float(t))
    v_b = robot.body_velocity(q, v)
    plan = controller.plan
    nu = plan.P @ v_b if plan.P is not None else robot.inputs_from_velocity(q, v_b)
    u = tr.u_from_nu(s, nu)
    x = tr.psi(s)
    y = x - x_d
    if tr.angle_coordinate is not None:
        y[tr.angle_coordinate] = wrap_angle(float(y[tr.angle_coordinate]))
    u_c, u_c_dot = virtual_control(controller.gains, controller.sigma, x, y, u, u_d, u_d_dot, np.array(plan.weights))
    z2 = u - u_c
    nu_dot = np.zeros(plan.k)
    nu_dot[:2] = tr.nu_dot(s, u, u_c_dot - controller.Kz[:2] * z2)
    if controller.nf:
        qf, qfd = robot.free_positions(q), nu[2:]
        if controller.hold_position is None:
            controller.hold_position = qf.copy()
        q_d, qd_d, qdd_d = controller.joint_target(t, controller.nf, controller.hold_position)
        uc_f = qd_d - controller.Kq * (qf - q_d)
        uc_f_dot = qdd_d - controller.Kq * (qfd - qd_d)
        z_f = qfd - uc_f
        nu_dot[2:] = uc_f_dot - controller.Kz[2:] * z_f
        u_full = np.concatenate((u, qfd))
        uc_full = np.concatenate((u_c, uc_f))
        z = np.concatenate((z2, z_f))
    else:
        u_full, uc_full, z = u, u_c, z2
    a_b = plan.R @ nu_dot if plan.R is not None else robot.body_acceleration(q, v_b, nu, nu_dot)
    a = robot.model_acceleration(q, v_b, a_b)
    model = robot.model
    data = model.createData()
    w = pin.rnea(model, data, q, v, a)
    lam_d = controller.force_reference(t) if controller.force_reference is not None else None
    tau, lam = controller.allocate(q, robot.body_force(q, w), lam_d, t)
    saturated = False
    if controller.torque_bound is not None and np.any(np.abs(tau) > controller.torque_bound):
        tau = np.clip(tau, -controller.torque_bound, controller.torque_bound)
        saturated = True
        lam = constrained_forward_dynamics(model, data, q, v, controller.B @ tau,
                                           robot.constraint_jacobian(q), robot.constraint_drift(q, v))[1]
    return ControlOutput(
        tau=tau,
        lam=lam,
        lam_d=np.full(robot.m, np.nan) if lam_d is None else np.asarray(lam_d, dtype=float),
        x=x,
        x_d=x_d,
        y=y,
        u=u_full,
        u_c=uc_full,
        z=z,
        saturated=saturated,
    )

