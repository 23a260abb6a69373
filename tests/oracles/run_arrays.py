"""A run's post-processing instant by instant: what the column-wise forms of nonholo_pin.sim.run_arrays must equal.

The contact oracles share no code with the library's: the normal forces come from the momentum balance of the
whole robot (:func:`normal_forces_per_sample`: the rate of the summed momenta of every link, by central finite
differences along the motion, less gravity and the actuators' push, balanced by the supports' vertical forces as
the least-norm solution, which is what equal springs under a rigid base give), and the friction use from each
wheel's own ground force (:func:`wheel_ground_forces`: the horizontal forces at the wheels' contact points whose
generalized force is J^T lambda, the share of a shared row following the normal forces as the least
N-weighted norm). Neither reads ``GroundLoads``, ``wheel_forces`` nor ``friction_use``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from nonholo_pin.model.chained import wrap_angle

__all__ = ["arrays_per_sample", "contact_arrays_per_sample", "normal_forces_per_sample", "momentum_rate",
           "actuator_push_world", "wheel_ground_forces"]

#: Step (s) of the central differences of the momentum: truncation ~ eps^2 |h'''|, round-off ~ 1e-16 |h| / eps.
FD_STEP = 1e-5


def total_momentum(model: pin.Model, data: pin.Data, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(p, L_O) (6,): linear momentum and angular momentum about the world origin, world axes, summed link by link
    (each link's inertia times its spatial velocity, moved to the world frame)."""
    pin.forwardKinematics(model, data, q, v)
    h = np.zeros(6)
    for j in range(1, model.njoints):
        f = data.oMi[j].act(model.inertias[j] * data.v[j])
        h[:3] += f.linear
        h[3:] += f.angular
    return h


def momentum_rate(model: pin.Model, q: np.ndarray, v: np.ndarray, a: np.ndarray, eps: float = FD_STEP) -> np.ndarray:
    """d/dt (p, L_O) (6,) along the motion through (q, v) with v' = a: central differences of
    :func:`total_momentum` at q (+) (+-eps v), v +- eps a."""
    data = model.createData()
    hp = total_momentum(model, data, pin.integrate(model, q, eps * v), v + eps * a)
    hm = total_momentum(model, data, pin.integrate(model, q, -eps * v), v - eps * a)
    return (hp - hm) / (2.0 * eps)


def actuator_push_world(robot, q: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(f_x, f_y, m_z) (3,) in world axes at the base origin of the generalized force F (nv,) on the root
    coordinates: the wrench w whose power w . (base velocity, world-aligned) is F_root . v_root, from the base
    frame's Jacobian (F_root = J_root^T w)."""
    model = robot.model
    data = model.createData()
    pin.computeJointJacobians(model, data, q)
    J = pin.getJointJacobian(model, data, robot.root_joint_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    return np.linalg.solve(J[[0, 1, 5], :3].T, np.asarray(F, dtype=float)[:3])


def _normal_forces(robot, q, v, a, F=None) -> np.ndarray:
    model = robot.model
    dh = momentum_rate(model, q, v, a)
    data = model.createData()
    mass = sum(model.inertias[j].mass for j in range(1, model.njoints))
    c = pin.centerOfMass(model, data, q)
    g = model.gravity.linear
    X, Y, th = robot.base_pose(q)[:3]
    P = np.array([X, Y, robot.ground_height])  # on the ground plane, below the base origin (at z = 0)
    ext_f = dh[:3] - mass * g  # what the ground and the actuators supply
    ext_m = dh[3:] + np.cross(-P, dh[:3]) - np.cross(c - P, mass * g)  # about P
    if F is not None and np.any(F[:3]):
        w = actuator_push_world(robot, q, F)
        ext_m = ext_m - np.cross(np.array([0.0, 0.0, -robot.ground_height]), np.array([w[0], w[1], 0.0]))
    # the ground's horizontal forces act on the ground plane: about P they only turn about z; so
    # sum N_i = F_z, sum (p_i - P) x N_i e_z = (sum y_i N_i, -sum x_i N_i) in the base's axes
    cth, sth = np.cos(th), np.sin(th)
    mx, my = cth * ext_m[0] + sth * ext_m[1], -sth * ext_m[0] + cth * ext_m[1]
    xy = np.array([s.position[:2] for s in robot.supports])
    A = np.vstack([np.ones(len(xy)), xy[:, 1], -xy[:, 0]])
    return np.linalg.lstsq(A, np.array([ext_f[2], mx, my]), rcond=None)[0]


def normal_forces_per_sample(robot, Q: np.ndarray, V: np.ndarray, A: np.ndarray, F=None) -> np.ndarray:
    """Normal forces (N, ns) in N, the robot's supports in order, from the momentum balance at every instant.

    ``F`` (N, nv), optional: the actuators' generalized force B tau (its root coordinates push the base).
    """
    Q, V, A = np.asarray(Q, dtype=float), np.asarray(V, dtype=float), np.asarray(A, dtype=float)
    if not (len(Q) == len(V) == len(A)):
        raise ValueError(f"Q, V, A must have the same number of rows, got {len(Q)}, {len(V)}, {len(A)}")
    return np.array([_normal_forces(robot, Q[k], V[k], A[k], None if F is None else F[k])
                     for k in range(len(Q))]).reshape(len(Q), len(robot.supports))


def wheel_ground_forces(robot, q: np.ndarray, lam: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """Horizontal ground force on each wheel (k, 2), N, world axes, at one instant.

    Each wheel's contact point (its centre less its radius, straight down) moves with the wheel: Jc_i (2, nv),
    its world-horizontal velocity rows. The forces f_i satisfy sum_i Jc_i^T f_i = J^T lambda (the rolling rows'
    generalized force); where rows are shared (two coaxial wheels' lateral rows are one), the least
    sum |f_i|^2 / N_i splits them in proportion to the normal forces ``normal`` (k,).
    """
    model = robot.model
    data = model.createData()
    pin.computeJointJacobians(model, data, q)
    blocks = []
    for w in robot.wheels:
        J6 = pin.getJointJacobian(model, data, w.joint_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        d = np.array([0.0, 0.0, -w.radius])  # joint origin (the centre) to the contact point
        blocks.append((J6[:3] - pin.skew(d) @ J6[3:])[:2])
    G = np.hstack([b.T for b in blocks])  # (nv, 2k)
    g = robot.constraint_jacobian(q).T @ np.asarray(lam, dtype=float)
    s = np.sqrt(np.repeat(np.maximum(np.asarray(normal, dtype=float), 1e-12), 2))
    f = s * (np.linalg.pinv(G * s) @ g)
    return f.reshape(len(robot.wheels), 2)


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


def contact_arrays_per_sample(robot, log, friction, B, rows) -> dict[str, np.ndarray]:
    """:func:`~nonholo_pin.sim.run_arrays.contact_arrays` at the instants ``rows`` (indices into the log), from
    the momentum balance and the wheels' own forces."""
    F = log.tau[rows] @ B.T
    normal = normal_forces_per_sample(robot, log.q[rows], log.v[rows], log.a[rows], F if np.any(B[:3]) else None)
    k = len(robot.wheels)  # the wheels come first among the supports
    use = np.empty((len(rows), k))
    for i, r in enumerate(rows):
        f = wheel_ground_forces(robot, log.q[r], log.lam[r], normal[i, :k])
        with np.errstate(divide="ignore", invalid="ignore"):
            use[i] = np.where(normal[i, :k] > 0, np.hypot(f[:, 0], f[:, 1]) / (friction * normal[i, :k]), np.inf)
    return {"normal_force": normal, "friction_use": use}
