"""A run's logged arrays and its summary, from the simulation log and the control outputs, on whole columns.

Their per-sample forms are the tests' oracles (tests/oracles); docs/simulation.md ("Post-processing").
"""

from __future__ import annotations

from itertools import repeat
from operator import attrgetter, is_

import numpy as np

from ..control.force_reference import ConstraintForceAlongReference, joint_targets_many
from ..model.chained import wrap_angle
from ..model.friction import friction_use, wheel_forces

__all__ = ["tracking_arrays", "contact_arrays", "contact_summary", "limits_summary", "run_summary"]


def contact_summary(arrays) -> dict:
    """A friction plant's slip and the predicted vs measured contact forces."""
    from .mujoco_plant import contact_report

    normal = arrays.get("normal_force")
    report = contact_report(arrays["t"], arrays["lam_controller"], arrays["contact_force"], arrays["wheel_slip"],
                            normal_predicted=None if normal is None or not normal.shape[1] else normal,
                            normal_measured=arrays.get("measured_normal_force"))
    # any other body on the ground (a chassis that sank on a soft contact, a tipped robot) is not the
    # robot the controller models
    report["max_stray_contact_force_N"] = float(np.max(arrays["stray_contact_force"], initial=0.0))
    return report


#: The ControlOutput fields logged per instant, and those the paper law makes views of one array.
_OUTPUT_FIELDS = ("lam", "x", "x_d", "y", "z", "u", "u_c")
_VIEW_FIELDS = ("x", "y", "u", "u_c", "z", "x_d")


def _view_layout(out, names) -> dict[str, slice] | None:
    """Where each named field of one ControlOutput sits in the 1-D array they are all views of, or None."""
    base = out.x.base
    if not (isinstance(base, np.ndarray) and base.ndim == 1 and base.dtype == float and base.flags.c_contiguous):
        return None
    start = base.__array_interface__["data"][0]
    layout = {}
    for name in names:
        f = getattr(out, name)
        if f.base is not base or f.ndim != 1 or f.strides != (base.itemsize,):
            return None
        i = (f.__array_interface__["data"][0] - start) // base.itemsize
        layout[name] = slice(i, i + f.size)
    return layout


def _join_rows(rows: list) -> np.ndarray | None:
    """``np.array(rows)`` for float64 1-D C-contiguous arrays of one length, by one buffer join (about half the
    cost of np.array's conversion row by row), or None if the rows are not that (a strided row cannot be
    joined; rows of another length or item size do not add up)."""
    try:
        buf = bytearray().join(rows)
    except (TypeError, ValueError, BufferError):
        return None
    width = rows[0].size
    if len(buf) != 8 * width * len(rows):
        return None
    return np.frombuffer(buf, dtype=float).reshape(len(rows), width)


def _stack_outputs(outputs, shared_views: bool) -> dict[str, np.ndarray]:
    """The ControlOutput fields of :data:`_OUTPUT_FIELDS` stacked over the steps, each (N + 1, .).

    ``shared_views``: the outputs come from :meth:`MotionForceController.step`, whose x, y, u, u_c, z and x_d
    are views of one float64 array per step at fixed places and whose lambda is float64: that array is then
    stacked once (checked: the first output's layout, and every output's x and x_d on one array) and sliced,
    and both are stacked by :func:`_join_rows`.
    """
    cols = {}
    layout = _view_layout(outputs[0], _VIEW_FIELDS) if shared_views and outputs else None
    if layout is not None:
        bases = list(map(attrgetter("x.base"), outputs))
        ends = map(attrgetter("x_d.base"), outputs)
        if all(map(is_, bases, ends)) and all(map(isinstance, bases, repeat(np.ndarray))):
            flat = _join_rows(bases)
            if flat is not None:
                cols = {name: flat[:, sl] for name, sl in layout.items()}  # views: disjoint columns of one array
        lam = _join_rows(list(map(attrgetter("lam"), outputs)))
        if lam is not None:
            cols["lam"] = lam
    for name in _OUTPUT_FIELDS:
        if name not in cols:
            cols[name] = np.array([getattr(o, name) for o in outputs])
    return cols


def tracking_arrays(robot, reference, controller, log, outputs, lam_d_of_t,
            shared_views: bool = False) -> dict[str, np.ndarray]:
    """The logged arrays of :func:`run_tracking` from the simulation log and the control outputs."""
    cols = _stack_outputs(outputs, shared_views)
    pose = robot.vehicle_poses(log.q)
    # the reference at the plant's instants (a law sampled below 1/dt holds its own x_d between samples)
    pose_d = reference.poses_at(log.t, reference.evaluate_many(log.t)[0])[:, :3]
    targets = joint_targets_many(controller, log.t) if controller.nf else None
    if isinstance(lam_d_of_t, ConstraintForceAlongReference):
        # the same controller's targets are lambda_d's too (its q_template only stands in for an unset hold)
        lam_d = lam_d_of_t.many(log.t, targets if lam_d_of_t.c is controller else None)
    else:  # a user's force reference: a callable of t
        lam_d = np.array([lam_d_of_t(t) for t in log.t])
    joint_error = np.zeros((len(log.t), 0))
    if controller.nf:
        joint_error = robot.free_positions_many(log.q) - targets[0]
    extra = {}
    if robot.constraints.linkage is not None:  # the holonomic residual h(q) of a steering linkage, m
        extra["linkage_residual"] = robot.constraints.linkage_values_many(log.q)
    return extra | {
        "t": log.t,
        "q": log.q,
        "v": log.v,
        "tau": log.tau,
        "generalized_force": log.tau @ controller.B.T,
        "lam": log.lam,
        "lam_controller": cols["lam"],
        "lam_d": lam_d,
        "x": cols["x"],
        "x_d": cols["x_d"],
        "y": cols["y"],
        "z": cols["z"],
        "u": cols["u"],
        "u_c": cols["u_c"],
        "pose": pose,
        "pose_d": pose_d,
        "position_error": np.hypot(pose[:, 0] - pose_d[:, 0], pose[:, 1] - pose_d[:, 1]),
        "heading_error": wrap_angle(pose[:, 2] - pose_d[:, 2]),
        "constraint_violation": np.linalg.norm(log.jv, axis=1),
        "constraint_velocity_rows": log.jv,
        "joint_error": joint_error,
    }


def contact_arrays(robot, loads, log, friction, B) -> dict[str, np.ndarray]:
    """Normal forces at every support (spatial balance) and each wheel's friction use."""
    base = None
    if np.any(B[:3]):  # actuators on the base coordinates push at the base origin, not the ground
        F = log.tau @ B.T
        if robot.root_coordinates.body_frame_velocity:  # f_b = T^T f with T = I
            base = F[:, :3]
        else:
            base = np.array([robot.body_force(q, f)[:3] for q, f in zip(log.q, F)])
    k = len(robot.wheels)  # the wheels come first among the supports
    if loads is None:  # no stance: nothing to balance the motion against
        return {"normal_force": np.full((len(log.t), 0), np.nan), "friction_use": np.full((len(log.t), k), np.nan)}
    normal = loads.normal_forces_many(log.q, log.v, log.a, base)
    forces = wheel_forces(robot.constraints, log.lam, normal[:, :k], log.q)
    return {"normal_force": normal, "friction_use": friction_use(forces, normal[:, :k], friction)}


def limits_summary(controller, loads, a, friction) -> dict:
    lim = controller.limits
    tau = a["tau"]
    bound = controller.torque_bound
    finite = ~np.isnan(lim.effort)
    ratio = float(np.max(np.abs(tau[:, finite]) / lim.effort[finite])) if finite.any() and tau.size else None
    speed = np.abs(a["v"] @ controller.B)  # each actuated coordinate's rate (B has unit columns)
    vfinite = ~np.isnan(lim.velocity)
    vratio = float(np.max(speed[:, vfinite] / lim.velocity[vfinite])) if vfinite.any() and speed.size else None
    use = a["friction_use"]
    held = np.isfinite(use)
    stance = loads is not None
    tip = bool((a["normal_force"] < 0).any()) if stance else None
    return {
        "supports": loads.names if stance else [x.name for x in controller.robot.supports],
        "actuators": lim.names,
        "torque_limits": lim.as_json(),
        "torque_limit_units": lim.units,
        "torque_limits_applied": None if bound is None else [None if not np.isfinite(b) else float(b) for b in bound],
        "peak_torque_Nm": float(np.abs(tau[:, lim.revolute]).max()) if lim.revolute.any() else 0.0,
        "peak_torque_ratio": ratio,
        "saturated_fraction": float(np.mean(a["saturated"])),
        "velocity_limits": [None if np.isnan(x) else float(x) for x in lim.velocity],
        "peak_velocity_ratio": vratio,
        "min_normal_force_N": float(a["normal_force"].min()) if stance else None,
        "peak_friction_use": float(use[held].max()) if held.any() else None,
        "friction_coefficient": float(friction),
        "slip_predicted": bool((use > 1.0).any()) if stance else None,
        "tip_over_predicted": tip,
    }


def run_summary(robot, reference, controller, a, ref_check, duration, dt, offset, wall, sampling) -> dict:
    N = a["t"].size
    last_quarter = slice(int(0.75 * (N - 1)), N)
    g = controller.gains
    return {
        "robot": str(robot.source.path),
        "root": robot.root,
        "vehicle": robot.vehicle.name,
        "reference": reference.name,
        "transform": reference.transform.name,
        "reference_origin": list(reference.frame.origin),
        "chained_dim": reference.transform.n,
        "chained_units": list(reference.transform.units),
        "duration_s": duration,
        "dt_s": dt,
        "steps": N - 1,
        "sampling": sampling,
        "offset": list(map(float, offset)),
        "k1_per_s": g.k1,
        "poles_s_time": [float(p) for p in np.real(g.poles)],
        "c": [float(c) for c in g.c],
        "Kz_per_s": [float(k) for k in controller.Kz],
        "force_case": controller.allocation.case,
        "assumption1_D": ref_check.D,
        "assumption1_T": ref_check.T,
        "designed_slowest_rate_per_s": g.slowest_rate(abs(ref_check.D) - ref_check.T),
        "final_position_error_m": float(a["position_error"][-1]),
        "final_heading_error_rad": float(abs(a["heading_error"][-1])),
        "rms_position_error_m": float(np.sqrt(np.mean(a["position_error"] ** 2))),
        "final_chained_error_norm": float(np.linalg.norm(a["y"][-1])),
        "final_z_norm": float(np.linalg.norm(a["z"][-1])),
        "max_force_error_N": float(np.abs(a["lam"][last_quarter] - a["lam_d"][last_quarter]).max()),
        "max_lambda_mismatch_N": float(np.abs(a["lam"] - a["lam_controller"]).max()),
        "max_lambda_mismatch_last_quarter_N": float(np.abs(a["lam"][last_quarter]
                                                           - a["lam_controller"][last_quarter]).max()),
        "max_constraint_violation": float(a["constraint_violation"].max()),
        "max_linkage_residual_m": float(np.abs(a["linkage_residual"]).max()) if "linkage_residual" in a else None,
        "final_joint_error_max": float(np.abs(a["joint_error"][-1]).max()) if a["joint_error"].size else 0.0,
        "constraint_labels": robot.constraint_labels,
        "wall_time_s": wall,
        "realtime_factor": duration / wall,
    }
