"""The compiled control step: ``_control_kernel``, built at install time by hatch_build.py.

:meth:`MotionForceController.python_step <nonholo_pin.control.controller.MotionForceController.python_step>` in
one C++ call, from the same :class:`~nonholo_pin.control.control_plan.ControlPlan`. Where the wheel was built
without a compiler, :func:`unavailable_reason` says why and the controller takes its Python step. See
docs/performance.md.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import OptionError
from ..model import kernels
from ..model.cars import Ackermann, CarLike
from ..model.chained import CarXAligned, Heading, XAligned
from ..model.roots import PlanarRoot
from ..model.vehicles import Vehicle
from .joint_target import JointTarget

_control_kernel, _IMPORT_ERROR = kernels.import_kernel(f"{__package__}._control_kernel")
_SOURCE = Path(__file__).with_name("_control_kernel.cpp")

# the chained transforms the kernel has, by its codes for them (exact types: a subclass may change the maps)
_TRANSFORMS = {Heading: 0, XAligned: 1, CarXAligned: 2}
# the steered vehicles whose steering angle, map functions and map_dot the kernel has (exact types, as above)
_STEERED = (CarLike, Ackermann)
# the steering basis' map functions by the kernel's codes (SteeringExpansion.map_names)
_MAP_FUNCTIONS = {("one",): 0, ("tan",): 1, ("rate", 0): 2, ("rate", 1): 3}


def unavailable_reason() -> str | None:
    """None if the compiled control step can be used, else why not (and what to do)."""
    return kernels.unavailable_reason(_control_kernel, _IMPORT_ERROR, _SOURCE, "the compiled control step")


def unfit_reason(controller) -> str | None:
    """None if the kernel computes ``controller``'s step, else what of it the kernel does not have."""
    robot = controller.robot
    if type(robot.root_coordinates) is not PlanarRoot:  # exact types: a subclass may change what they compute
        return f"its root is {type(robot.root_coordinates).__name__}, not the planar root"
    tr, vehicle, plan = controller.transform, robot.vehicle, controller.plan
    if type(tr) not in _TRANSFORMS:
        return (f"its chained form is {type(tr).__name__}; the kernel has {', '.join(t.__name__ for t in _TRANSFORMS)}")
    if type(tr) is CarXAligned:
        if type(vehicle) not in _STEERED or plan.steering is None or plan.steering.allocation is None:
            return "its steered vehicle has no steering expansion or square force split (the generic path)"
        if tr.wheelbase != vehicle.wheelbase or plan.nf:
            return "its chained form's wheelbase is not its vehicle's, or it has free joints"
    else:
        if plan.P is None or plan.R is None or plan.K is None:
            return "its vehicle's maps P, R or its force split are not constant (a base actuated in world coordinates)"
        if (type(vehicle).state_floats is not Vehicle.state_floats
                or type(vehicle).pose_floats is not Vehicle.pose_floats):
            return f"its vehicle {type(vehicle).__name__} has its own state or pose"
    if controller.force_reference is not None:
        return "it has a force reference lambda_d (the force split then solves per step)"
    if type(controller.joint_target) is not JointTarget:
        return f"its joint target is a {type(controller.joint_target).__name__}, not a JointTarget"
    return None


def control_kernel(controller):
    """The compiled step of ``controller`` (a :class:`~nonholo_pin.control.controller.MotionForceController`).

    Returns
    -------
    kernel
        ``kernel.step(q, v, u1d, u2d, u1d', u2d', *x_d)`` (free joints held at ``kernel.set_hold(q_d)``) or
        ``kernel.step_target(q, v, u1d, u2d, u1d', u2d', q_d, q_d', q_d'', *x_d)``: a fresh array [tau (r),
        lambda (m), x, y (n), u, u_c, z (k), x_d (n)], or None where the Python step must decide (a non-finite
        state, a chained form's bounds, a torque beyond its bound, a solve near its refusal threshold).
        ``kernel.set_frame(x0, y0, th0, cos th0, sin th0)`` sets the
        reference's frame.

    Raises
    ------
    OptionError
        ``kernel="compiled"`` cannot be had (``.option`` "kernel", ``.value`` "compiled"): the kernel is not
        installed, or does not fit this controller (the message says why).
    """
    reason = unavailable_reason() or unfit_reason(controller)
    if reason is None:
        description, reason = kernels.model_arguments(controller.robot.model)
    if reason is not None:
        raise OptionError(f"the compiled control step cannot be used: {reason}; use kernel='python' or 'auto'",
                          option="kernel", value="compiled")
    robot, tr = controller.robot, controller.transform
    model = robot.model
    free_idx, free_angle = [], []
    for j in robot.joints.free_joint_ids:
        jm = model.joints[j]
        free_idx.append(int(jm.idx_q))
        free_angle.append(jm.nq == 2)
    plan = controller.plan
    bounds = np.empty(0) if plan.bounds is None else np.asarray(plan.bounds, dtype=float)
    steered = type(tr) is CarXAligned
    none = np.zeros((0, 0))
    P, R, K = (none, none, none) if steered else (plan.P, plan.R, plan.K)
    ox, oy, oth = plan.vehicle_offset

    def make():
        kernel = _control_kernel.ControlKernel(
            description, np.asarray(P, dtype=float), np.asarray(R, dtype=float), np.asarray(K, dtype=float),
            int(plan.r), _TRANSFORMS[type(tr)], float(getattr(tr, "max_heading", np.inf)), ox, oy, oth,
            plan.k1, plan.sigma, list(plan.weights), np.asarray(plan.Kz, dtype=float), plan.Kq,
            free_idx, free_angle, bounds)
        if steered:
            st = plan.steering
            ex = st.expansion
            fkind, fidx = kernels.jacobian_function_codes(ex.jacobian_names)
            gkind = [_MAP_FUNCTIONS[n] for n in ex.map_names]
            joints, lk = ex.steering, ex.linkage
            link = (False, 0.0, 0.0, 0, 0) if lk is None else (True, lk.wheelbase, lk.width, *ex.linkage_joints)
            kernel.set_steered(np.asarray(st.stack, dtype=float), int(plan.m), fkind, fidx, gkind,
                               [a for a, _ in ex.products], [c for _, c in ex.products],
                               [int(j.idx_q) for j in joints], [int(j.idx_v) for j in joints],
                               [float(j.sign) for j in joints], int(ex.n_map), *link, float(tr.wheelbase),
                               float(tr.max_steering), np.asarray(st.yaw_rate_map, dtype=float))
        return kernel

    kernel, why = kernels.build(make, model)
    if kernel is None:
        raise OptionError(f"the compiled control step refuses this controller: {why}; use kernel='python'",
                          option="kernel", value="compiled")
    return kernel
