"""A run's post-processing instant by instant: what the column-wise forms of nonholo_pin.sim.run_arrays must equal."""

from __future__ import annotations

import numpy as np

from nonholo_pin.model.chained import wrap_angle
from nonholo_pin.model.friction import friction_use, wheel_forces

__all__ = ["arrays_per_sample", "contact_arrays_per_sample", "normal_forces_per_sample"]


def normal_forces_per_sample(loads, Q: np.ndarray, V: np.ndarray, A: np.ndarray, base_force=None) -> np.ndarray:
    """:meth:`GroundLoads.normal_forces` at every instant; shape (N, ns), N."""
    Q, V, A = np.asarray(Q, dtype=float), np.asarray(V, dtype=float), np.asarray(A, dtype=float)
    if not (len(Q) == len(V) == len(A)):
        raise ValueError(f"Q, V, A must have the same number of rows, got {len(Q)}, {len(V)}, {len(A)}")
    return np.array([loads.normal_forces(Q[k], V[k], A[k], None if base_force is None else base_force[k])
                     for k in range(len(Q))]).reshape(len(Q), len(loads.supports))


def arrays_per_sample(robot, reference, controller, log, outputs, lam_d_of_t) -> dict[str, np.ndarray]:
    """:func:`~nonholo_pin.sim.run_arrays.tracking_arrays` instant by instant."""
    stack = lambda name: np.array([getattr(o, name) for o in outputs])  # noqa: E731
    x_d = stack("x_d")
    pose = np.array([robot.vehicle_pose(q) for q in log.q])
    # the reference at the plant's instants (a law sampled below 1/dt holds its own x_d between samples)
    pose_d = reference.poses_at(log.t, reference.evaluate_many(log.t)[0])[:, :3]
    lam_d = np.array([lam_d_of_t(t) for t in log.t])
    joint_error = np.zeros((len(log.t), 0))
    if controller.nf:
        qf = np.array([robot.free_positions(q) for q in log.q])
        qf_d = np.array([controller.joint_reference(t)[0] for t in log.t])
        joint_error = qf - qf_d
    extra = {}
    if robot.constraints.linkage is not None:
        extra["linkage_residual"] = np.array([robot.constraints.linkage_value(q) for q in log.q])
    return extra | {
        "t": log.t,
        "q": log.q,
        "v": log.v,
        "tau": log.tau,
        "generalized_force": log.tau @ controller.B.T,
        "lam": log.lam,
        "lam_controller": stack("lam"),
        "lam_d": lam_d,
        "x": stack("x"),
        "x_d": x_d,
        "y": stack("y"),
        "z": stack("z"),
        "u": stack("u"),
        "u_c": stack("u_c"),
        "pose": pose,
        "pose_d": pose_d,
        "position_error": np.hypot(pose[:, 0] - pose_d[:, 0], pose[:, 1] - pose_d[:, 1]),
        "heading_error": wrap_angle(pose[:, 2] - pose_d[:, 2]),
        "constraint_violation": np.linalg.norm(log.jv, axis=1),
        "constraint_velocity_rows": log.jv,
        "joint_error": joint_error,
    }


def contact_arrays_per_sample(robot, loads, log, friction, B) -> dict[str, np.ndarray]:
    """:func:`~nonholo_pin.sim.run_arrays.contact_arrays` instant by instant."""
    base = None
    if np.any(B[:3]):  # actuators on the base coordinates push at the base origin, not the ground
        F = log.tau @ B.T
        base = np.array([robot.body_force(q, f)[:3] for q, f in zip(log.q, F)])
    normal = normal_forces_per_sample(loads, log.q, log.v, log.a, base)
    k = len(robot.wheels)  # the wheels come first among the supports
    forces = wheel_forces(robot.constraints, log.lam, normal[:, :k], log.q)
    return {"normal_force": normal, "friction_use": friction_use(forces, normal[:, :k], friction)}


