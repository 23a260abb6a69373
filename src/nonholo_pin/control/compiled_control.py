"""The compiled control step: ``_control_kernel``, built at install time by hatch_build.py.

:meth:`MotionForceController._step_python <nonholo_pin.control.controller.MotionForceController._step_python>`
from the state to (tau, lambda) and the logged chained quantities in one C++ call (DESIGN.md section 8: its cost is
Python's small calls around one RNEA, not Pinocchio). It takes a planar root without a force objective, and either
constant maps (P, R and the force split K; the heading or x-aligned chained form; any free joints) or one steering
joint (the car: the steering snapshot's sums over the steering basis, its square force split and the car's chained
form); the reference and the free joints' target stay Python and come in as their values at t. The kernel owns a copy of the
model (:mod:`nonholo_pin.model.kernels`): a model changed after the controller was made is not seen by it.

It exists only where the wheel was built with a C++ compiler; :func:`unavailable_reason` says why not otherwise,
and the controller then takes its Python step (the same step, rounded differently).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import GainError
from ..model import kernels
from ..model.chained import CarXAligned, Heading, XAligned
from ..model.roots import PlanarRoot
from ..model.vehicles import CarLike, Vehicle

_control_kernel, _IMPORT_ERROR = kernels.import_kernel(f"{__package__}._control_kernel")
_SOURCE = Path(__file__).with_name("_control_kernel.cpp")

# the chained transforms the kernel has, by its codes for them (exact types: a subclass may change the maps)
_TRANSFORMS = {Heading: 0, XAligned: 1, CarXAligned: 2}


def unavailable_reason() -> str | None:
    """None if the compiled control step can be used, else why not (and what to do)."""
    return kernels.unavailable_reason(_control_kernel, _IMPORT_ERROR, _SOURCE, "the compiled control step")


def unfit_reason(controller) -> str | None:
    """None if the kernel computes ``controller``'s step, else what of it the kernel does not have."""
    robot = controller.robot
    if type(robot.root_coordinates) is not PlanarRoot:  # exact types: a subclass may change what they compute
        return f"its root is {type(robot.root_coordinates).__name__}, not the planar root"
    tr, vehicle = controller.transform, robot.vehicle
    if type(tr) not in _TRANSFORMS:
        return (f"its chained form is {type(tr).__name__}; the kernel has {', '.join(t.__name__ for t in _TRANSFORMS)}")
    if type(tr) is CarXAligned:
        if type(vehicle) is not CarLike or controller._steer is None or controller._steer_alloc is None:
            return "its steered vehicle has no steering expansion or square force split (the generic path)"
        if tr.wheelbase != vehicle.wheelbase or controller.nf:
            return "its chained form's wheelbase is not its vehicle's, or it has free joints"
    else:
        if controller._P is None or controller._R is None or controller._K is None:
            return "its vehicle's maps P, R or its force split are not constant (a base actuated in world coordinates)"
        if type(vehicle).state_floats is not Vehicle.state_floats or type(vehicle).pose_floats is not Vehicle.pose_floats:
            return f"its vehicle {type(vehicle).__name__} has its own state or pose"
    if controller.force_reference is not None:
        return "it has a force reference lambda_d (the force split then solves per step)"
    from .controller import JointTarget  # here: the controller module imports this one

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
        state, a chained form's bounds, a torque beyond its bound, a solve near its refusal threshold). ``kernel.set_frame(x0, y0, th0, cos th0, sin th0)`` sets the
        reference's frame.

    Raises
    ------
    GainError
        The kernel is not installed, or does not fit this controller (the message says why).
    """
    reason = unavailable_reason() or unfit_reason(controller)
    if reason is None:
        description, reason = kernels.model_arguments(controller.robot.model)
    if reason is not None:
        raise GainError(f"the compiled control step cannot be used: {reason}; use kernel='python' or 'auto'")
    robot, tr = controller.robot, controller.transform
    model = robot.model
    free_idx, free_angle = [], []
    for j in robot.joints.free_joint_ids:
        jm = model.joints[j]
        free_idx.append(int(jm.idx_q))
        free_angle.append(jm.nq == 2)
    vehicle = robot.vehicle
    bounds = np.empty(0) if controller.torque_bound is None else np.asarray(controller.torque_bound, dtype=float)
    steered = type(tr) is CarXAligned
    none = np.zeros((0, 0))
    P, R, K = (none, none, none) if steered else (controller._P, controller._R, controller._K)

    def make():
        kernel = _control_kernel.ControlKernel(
            description, np.asarray(P, dtype=float), np.asarray(R, dtype=float), np.asarray(K, dtype=float),
            int(controller._r), _TRANSFORMS[type(tr)], float(getattr(tr, "max_heading", np.inf)), float(vehicle._ox),
            float(vehicle._oy), float(vehicle._oth), float(controller.gains.k1), float(controller.sigma),
            [float(c) for c in controller._weights], np.asarray(controller.Kz, dtype=float), float(controller.Kq),
            free_idx, free_angle, bounds)
        if steered:
            snap, ex = controller._steer, controller._steer.expansion
            kernel.set_steered(np.asarray(snap._stack, dtype=float), int(robot.m), int(ex.idx_q), int(ex.idx_v),
                               float(ex.sign), float(tr.wheelbase), float(tr.max_steering),
                               np.asarray(vehicle._m1, dtype=float))
        return kernel

    kernel, why = kernels.build(make, model)
    if kernel is None:
        raise GainError(f"the compiled control step refuses this controller: {why}; use kernel='python'")
    return kernel
