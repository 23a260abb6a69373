"""The paper's motion/force tracking law: chained form, cascaded virtual law, backstepping with one RNEA.

The step, its force split and what saturation does to its guarantees: docs/controller.md. The Python step
(:meth:`MotionForceController.python_step`) and the compiled one (:mod:`.compiled_control`) read the same
:class:`~nonholo_pin.control.control_plan.ControlPlan`.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from dataclasses import dataclass
from operator import sub as _sub

import numpy as np
import pinocchio as pin

from ..errors import GainError, OptionError, SimulationError, StateError, TrajectoryError
from ..model.chained import wrap_angle
from ..model.dynamics import constrained_forward_dynamics
from ..model.limits import actuator_limits
from ..model.limits import torque_limits as _torque_limits
from . import compiled_control
from .actuation import ForceAllocation, actuation_matrix, allocate
from .cascade import CascadeGains, gains_from_poles, virtual_control_floats
from .control_plan import control_plan, frame_floats
from .joint_target import JointTarget
from .references import U1_MIN

__all__ = ["MotionForceController", "ControlOutput", "DEFAULT_POLES", "DEFAULT_KZ", "DEFAULT_KQ", "refuse_state",
           "refuse_u1d", "to_local"]

#: Double pole at -1.5 in s-time (c = (3, 2.25)) for n = 3.
DEFAULT_POLES = (-1.5, -1.5)
#: Backstepping gain, 1/s.
DEFAULT_KZ = 10.0
#: Joint-space gain of free joints, 1/s.
DEFAULT_KQ = 5.0


def to_local(f, s: tuple) -> tuple:
    """:meth:`Frame.to_local` of a state tuple (x, y, th, ...) with the frame's floats f; same arithmetic."""
    x0, y0, th0, c, sn = f
    dx, dy = s[0] - x0, s[1] - y0
    return (c * dx + sn * dy, -sn * dx + c * dy, s[2] - th0) + tuple(s[3:])


def refuse_state(t: float, q: np.ndarray, v: np.ndarray) -> None:
    """Raise StateError if q or v has a NaN or inf entry (finite entries whose sum overflowed pass)."""
    if np.isfinite(q).all() and np.isfinite(v).all():
        return  # finite entries whose sum overflowed: nothing to refuse
    raise StateError(
        f"t = {t:.6g} s: the state is not finite (q has {np.count_nonzero(~np.isfinite(q))}, "
        f"v has {np.count_nonzero(~np.isfinite(v))} NaN/inf entries); check the initial state, "
        "the time step and the gains", t=float(t))


def kernel_frame(kernel, frame, last):
    """Hand a compiled step the reference's frame ``frame`` where it differs from ``last`` (the one it has); returns
    ``frame``, the one it has now."""
    if frame is not last:
        if frame.identity:
            kernel.clear_frame()
        else:
            kernel.set_frame(*frame_floats(frame))
    return frame


def refuse_u1d(t: float, u1d: float, sigma: float, transform) -> None:
    """Raise TrajectoryError: u1d breaks Assumption 1 for a law built with sign(u1d) = sigma."""
    raise TrajectoryError(
        f"t = {t:.6g} s: u1d = {u1d:.6g} breaks Assumption 1 (the law was built with sign(u1d) = "
        f"{sigma:+.0f} and needs |u1d| >= {U1_MIN:g}); {transform.u1_hint}, or split the reference "
        "where it reverses", t=float(t), u1d=u1d)


@dataclass
class ControlOutput:
    """Everything one control step computed (SI units).

    tau (r,) N m; lam, lam_d (m,) N; x, x_d, y (n,) chained state, reference, error;
    u, u_c, z (k,) actual input, virtual input, backstepping error (k = 2 + free joints);
    saturated: some actuator was clipped to its limit on this step (tau is the applied torque).
    """

    tau: np.ndarray
    lam: np.ndarray
    lam_d: np.ndarray
    x: np.ndarray
    x_d: np.ndarray
    y: np.ndarray
    u: np.ndarray
    u_c: np.ndarray
    z: np.ndarray
    saturated: bool = False


def step_log(x, y, u1, u2, uc1, uc2, z1, z2, x_d, qfd=None, uc_f=None, z_f=None) -> np.ndarray:
    """A step's logged vector, the order :class:`ControlOutput`'s views read: x, y, (u1, u2) and the free joints'
    rates, (u_c1, u_c2) and u_c,f, (z1, z2) and z_f, x_d (the free joints' parts where they are given)."""
    if qfd is None:
        return np.array([*x, *y, u1, u2, uc1, uc2, z1, z2, *x_d])
    return np.concatenate((np.array(x + y + [u1, u2]), qfd, np.array((uc1, uc2)), uc_f, np.array((z1, z2)), z_f,
                           np.array(x_d)))


class MotionForceController:
    """tau = f(t, q, v): the cascaded-backstepping motion/force tracking law.

    Parameters
    ----------
    robot : Robot
    reference : Reference
        Chained-form reference (Circle, SinePath, UserReference, ...; it carries its transform and frame).
    gains : CascadeGains, optional
        Virtual-law gains; default poles ``DEFAULT_POLES`` (extended with -1.5 for larger n), k1 = 1.
    Kz : float or sequence of float
        Backstepping gain(s), 1/s (> 0).
    actuated : sequence of str, "all" or None
        Actuated joints (see :func:`nonholo_pin.control.actuation.actuation_matrix`); "all" is B = I.
    force_reference : callable, optional
        ``t -> lambda_d`` (m,) in newtons, used when B can assign constraint forces.
    joint_target : JointTarget, optional
        Free joints' reference; default: hold them still.
    Kq : float
        Free joints' position gain, 1/s.
    q_hold : ndarray, shape (nq,), optional
        Configuration whose free-joint positions are held when ``joint_target`` gives none; default:
        those of the first state :meth:`step` sees (kept in ``hold_position``, never in the target).
    torque_limits : "urdf", "none", None, float or sequence of float
        Bounds |tau_i| <= bound_i (N m, or N for a prismatic joint) kept at every step; ``"urdf"``:
        the URDF's effort limits; None (default) or ``"none"``: the ideal law, unbounded. See the
        module docstring for what saturation does to the guarantees.
    kernel : {"auto", "compiled", "python"}
        Which implementation :meth:`step` takes: the compiled step (:mod:`~nonholo_pin.control.compiled_control`,
        the same step to rounding, about 1e-15) or :meth:`python_step`. ``"auto"``: compiled where it is installed
        and fits the controller (a planar root, no force reference, the model's joints ones it rebuilds, and
        constant maps with the heading or x-aligned chained form, or the car's steering expansion and chained
        form); ``"compiled"`` raises where it cannot be used (the message says why). :attr:`kernel` tells which
        one is used.

    Raises
    ------
    VehicleError
        The reference's chained transform does not fit the robot's vehicle (the message lists those
        that do).
    GainError
        Bad gains (``.gain``, ``.value``).
    OptionError
        An unknown ``kernel``, or ``kernel="compiled"`` where the compiled step cannot be used.
    TrajectoryError
        u1d(0) is within U1_MIN of zero.
    """

    #: The law's name in summaries and comparisons.
    name = "paper"

    def __init__(
        self,
        robot,
        reference,
        gains: CascadeGains | None = None,
        Kz=DEFAULT_KZ,
        actuated=None,
        force_reference=None,
        joint_target: JointTarget | None = None,
        Kq: float = DEFAULT_KQ,
        q_hold: np.ndarray | None = None,
        torque_limits=None,
        kernel: str = "auto",
    ):
        if kernel not in ("auto", "compiled", "python"):
            raise OptionError(f"kernel must be 'auto', 'compiled' or 'python', got {kernel!r}", option="kernel",
                              value=kernel, known=("auto", "compiled", "python"))
        robot.vehicle.check_transform(reference.transform)
        self.robot = robot
        self.reference = reference
        self.transform = reference.transform
        self.frame = reference.frame
        # a re-anchoring reference: the chained coordinates are taken in the frame in effect at t
        self._anchored = bool(reference.anchor_times)
        n = self.transform.n
        if gains is None:
            gains = gains_from_poles(list(DEFAULT_POLES) + [-1.5] * (n - 3), 1.0)
        if gains.n != n:
            raise GainError(f"gains are for a chained system of dimension {gains.n}, the reference has n = {n}",
                            gain="gains", value=gains.n)
        self.gains = gains
        self.nf = len(robot.free_indices)
        k = 2 + self.nf
        Kz = np.broadcast_to(np.asarray(Kz, dtype=float), (k,)).copy()
        if not np.all(np.isfinite(Kz)) or np.any(Kz <= 0):
            raise GainError(f"Kz must be positive (1/s), got {Kz.tolist()}", gain="Kz", value=Kz.tolist())
        if not np.isfinite(Kq) or Kq <= 0:
            raise GainError(f"Kq must be positive (1/s), got {Kq}", gain="Kq", value=Kq)
        self.Kz, self.Kq = Kz, float(Kq)
        u1d0 = float(reference.evaluate(0.0)[1][0])
        if not abs(u1d0) >= U1_MIN:
            raise TrajectoryError(
                f"reference {reference.name!r}: u1d(0) = {u1d0:.6g} is within {U1_MIN:g} of zero (Assumption 1; "
                f"{self.transform.u1_hint})", t=0.0, u1d=u1d0)
        self.sigma = 1.0 if u1d0 > 0 else -1.0
        self.B, self.actuator_names = actuation_matrix(robot, actuated)
        self.limits = actuator_limits(robot, self.actuator_names)
        #: |tau_i| <= torque_bound[i] (inf: unlimited), or None for the ideal law.
        self.torque_bound = _torque_limits(torque_limits, self.limits)
        q0 = robot.neutral()
        # checked once at the neutral configuration (actuators must move every motion direction)
        self.allocation = ForceAllocation(robot.null_space_body(q0), robot.constraint_jacobian_body(q0), self.B)
        #: The step's fixed data, read by the Python step and the compiled one.
        self.plan = control_plan(robot, reference, gains, self.sigma, self.Kz, self.Kq, self.B, self.allocation,
                                 self.torque_bound)
        self.force_reference = force_reference
        self.joint_target = joint_target or JointTarget()
        self.hold_position = None if q_hold is None else robot.free_positions(np.asarray(q_hold, dtype=float)).copy()
        self._model, self._data = robot.model, robot.model.createData()
        self._no_lam_d = np.full(robot.m, np.nan)
        self._no_lam_d.flags.writeable = False
        self._init_fast_path()
        self._kernel_choice = kernel
        self._init_kernel()

    def _init_kernel(self) -> None:
        """The compiled step where ``kernel`` asks for it and it fits (:mod:`compiled_control`), else None."""
        self._kernel = self._kernel_frame = self._kernel_hold = self._kernel_target = None
        choice = self._kernel_choice
        if choice == "python":
            return
        try:
            self._kernel = compiled_control.control_kernel(self)
        except OptionError:  # not installed, does not fit, ...: "compiled" says why, "auto" takes the Python step
            if choice == "compiled":
                raise
            return
        plan = self.plan
        if plan.frame is not None:
            self._kernel.set_frame(*plan.frame)
        # the kernel's output [tau, lambda, x, y, u, u_c, z, x_d] as slices, in ControlOutput's order
        r, m = plan.r, plan.m
        self._kernel_views = (slice(0, r), slice(r, r + m)) + tuple(
            slice(r + m + v.start, r + m + v.stop) for v in plan.views)

    @property
    def paper(self) -> MotionForceController:
        """The paper's law this controller is: itself (a baseline's ``paper`` is the law it was built on)."""
        return self

    @property
    def kernel(self) -> str:
        """"compiled" where :meth:`step` takes the compiled step, else "python"."""
        return "python" if self._kernel is None else "compiled"

    def unbounded(self) -> MotionForceController:
        """This law without its torque bound (a copy; self unchanged): for a filter downstream that keeps the
        actuator box itself (:class:`~nonholo_pin.control.feasibility.FeasibilityFilter`)."""
        if self.torque_bound is None:
            return self
        twin = copy.copy(self)
        twin.torque_bound = None
        twin.plan = dataclasses.replace(self.plan, bounds=None)
        twin._init_fast_path()
        twin._init_kernel()
        return twin

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_kernel"] = None  # a C++ object: rebuilt from the rest
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self.__dict__.setdefault("_kernel", None)  # a controller pickled before the compiled step existed
        if state.get("_kernel_choice", "python") != "python":
            self._init_kernel()

    def _init_fast_path(self) -> None:
        """The Python step's own scratch and its plain-float view of the plan (:meth:`python_step`)."""
        plan, robot = self.plan, self.robot
        self._kz1, self._kz2 = (float(k) for k in plan.Kz[:2])
        self._state_floats = robot.vehicle.state_floats
        self._last_frame, self._last_frame_cs = None, None
        self._nu_dot = np.zeros(plan.k)
        # a steered vehicle's R_b, E and split, refilled by one product per step
        self._steer = None
        if plan.steering is not None:
            self._steer = plan.steering.expansion.snapshot(plan.steering.extra)
            self._nu_dot = self._steer.nu_dot
        self._hot = (plan.P, plan.R, self._steer, plan.body, plan.nf, self.transform.angle_coordinate)

    # ------------------------------------------------------------------
    def allocate(self, q: np.ndarray, w_b: np.ndarray, lam_d, t: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(tau, lambda) for the body-frame generalized force w_b at q (see the actuation module)."""
        if not self.plan.varying_allocation:
            return self.allocation.solve(w_b, lam_d)
        r = self.robot
        return allocate(r.null_space_body(q), r.vehicle.kinematic_jacobian_body(q), r.body_force(q, self.B), w_b, lam_d,
                        t)

    def step(self, t: float, q: np.ndarray, v: np.ndarray) -> ControlOutput:
        """One control step at time t (s) and state (q, v) in the model's coordinates.

        The compiled step where :attr:`kernel` is "compiled" (it hands the states it does not decide, a refusal
        or a saturated torque, to :meth:`python_step`), else :meth:`python_step`.

        Raises
        ------
        StateError
            Non-finite state, or a state near the chained transform's singularity.
        TrajectoryError
            u1d breaks Assumption 1 at t (sign change, or |u1d| < U1_MIN); ``.t`` and ``.u1d`` hold the data.
        SimulationError
            A solve of the force split fails at this state (steered vehicles).
        """
        k, jt = self._kernel, self.joint_target
        # what the kernel was not built for (read here: the attributes may be reassigned) is the Python step's
        if k is None or self.force_reference is not None or type(jt) is not JointTarget:
            return self.python_step(t, q, v)
        # the kernel checks the state's finiteness; the Python step checks it before the reference is evaluated,
        # so a reference that raises hands the step over (which refuses a bad state first, as the Python step)
        try:
            evaluated = x_d, (u1d, u2d), ud_dot = self.reference.evaluate_floats(t)
        except Exception:
            return self.python_step(t, q, v)
        if self._anchored:
            self._kernel_frame = kernel_frame(k, self.reference.frame_at(t), self._kernel_frame)
        target = None
        if self.nf:
            # the free joints are held where the first state that steps has them: set once the step succeeds
            hold = self.hold_position
            if hold is None:
                hold = self.robot.free_positions(q).copy()
            if jt.fn is not None:
                try:
                    target = jt.fn(t)
                except Exception:  # the Python step raises it, after its own checks of the state
                    return self.python_step(t, q, v, evaluated)
                out = k.step_target(q, v, u1d, u2d, *ud_dot, *target, *x_d)
            else:
                if self._kernel_hold is not hold or self._kernel_target is not jt:
                    k.set_hold(hold if jt.hold is None else jt.hold)
                    self._kernel_hold, self._kernel_target = hold, jt
                out = k.step(q, v, u1d, u2d, *ud_dot, *x_d)
        else:
            out = k.step(q, v, u1d, u2d, *ud_dot, *x_d)
        if out is None:  # a state the Python step decides: it raises, or saturates
            return self.python_step(t, q, v, evaluated, target)
        if not self.sigma * u1d >= U1_MIN:  # after the state's checks, as in the Python step
            self._refuse_u1d(t, u1d)
        if self.nf and self.hold_position is None:
            self.hold_position = hold
        st, sl, sx, sy, su, suc, sz, sxd = self._kernel_views
        return ControlOutput(out[st], out[sl], self._no_lam_d, out[sx], out[sxd], out[sy], out[su], out[suc], out[sz])

    def chained_state(self, t: float, q: np.ndarray, v: np.ndarray, evaluated=None) -> tuple[list, tuple, tuple]:
        """(q as floats, the vehicle's state in the reference's frame, the reference's ``evaluate_floats(t)``) after
        the checks every Python step makes first: a finite state, Assumption 1 on u1d, no chained-form singularity.
        ``evaluated``: the reference's values at t, when the caller has them already. Raises StateError or
        TrajectoryError as :meth:`step` does."""
        qv = q.tolist()
        if not math.isfinite(sum(qv) + sum(v.tolist())):  # one NaN/inf anywhere makes the sum non-finite
            self._refuse_state(t, q, v)
        evaluated = evaluated or self.reference.evaluate_floats(t)
        u1d = evaluated[1][0]
        if not self.sigma * u1d >= U1_MIN:
            self._refuse_u1d(t, u1d)
        s = self._state_floats(qv)
        if self._anchored:
            fr = self.reference.frame_at(t)
            if fr is not self._last_frame:
                self._last_frame, self._last_frame_cs = fr, (None if fr.identity else frame_floats(fr))
            if self._last_frame_cs is not None:
                s = to_local(self._last_frame_cs, s)
        elif self.plan.frame is not None:
            s = to_local(self.plan.frame, s)
        why = self.transform.singularity(s)
        if why is not None:
            raise StateError(f"t = {t:.6g} s: {why}", t=float(t))
        return qv, s, evaluated

    def python_step(self, t: float, q: np.ndarray, v: np.ndarray, evaluated=None, target=None) -> ControlOutput:
        """:meth:`step` in Python, on plain floats and the plan's constant maps; raises as :meth:`step` does.
        ``evaluated``: the reference's ``evaluate_floats(t)`` and ``target``: the joint target's
        (q_d, q_d', q_d'') at t, when the compiled step has them already (each is called once a step)."""
        plan, tr = self.plan, self.transform
        qv, s, (x_d, (u1d, u2d), ud_dot) = self.chained_state(t, q, v, evaluated)
        robot = self.robot
        P, R_const, steer, body, nf, ac = self._hot
        v_b = v if body else robot.body_velocity(q, v)
        if P is not None:
            nu = P.dot(v_b)
        elif steer is not None:
            steer.update(s[3], qv)
            nu = steer.inputs(v_b)
        else:
            nu = robot.inputs_from_velocity(q, v_b)
        nul = nu[:2].tolist() if nf else nu.tolist()
        x, u1, u2 = tr.chained_floats(s, nul[0], nul[1])
        y = list(map(_sub, x, x_d))
        if ac is not None:
            y[ac] = wrap_angle(y[ac])
        uc1, uc2, ucd1, ucd2 = virtual_control_floats(plan.k1, plan.sigma, plan.weights, x, y, u1, u2, u1d, u2d,
                                                      ud_dot[0], ud_dot[1])
        z1, z2 = u1 - uc1, u2 - uc2
        nu_dot = self._nu_dot
        nu_dot[0], nu_dot[1] = tr.nu_dot_floats(s, u1, u2, ucd1 - self._kz1 * z1, ucd2 - self._kz2 * z2)
        if nf:
            qf, qfd = robot.free_positions(q), nu[2:]
            if self.hold_position is None:
                self.hold_position = qf.copy()
            q_d, qd_d, qdd_d = target or self.joint_target(t, nf, self.hold_position)
            uc_f, z_f = plan.free_joint_law(qf, qfd, q_d, qd_d, qdd_d, nu_dot)
            flat = step_log(x, y, u1, u2, uc1, uc2, z1, z2, x_d, qfd, uc_f, z_f)
        else:
            flat = step_log(x, y, u1, u2, uc1, uc2, z1, z2, x_d)
        if R_const is not None:
            a = R_const.dot(nu_dot)
        elif steer is not None:
            a = steer.body_acceleration(s, v_b, nu)
        else:
            a = robot.body_acceleration(q, v_b, nu, nu_dot)
        if not body:
            a = robot.model_acceleration(q, v_b, a)
        w = pin.rnea(self._model, self._data, q, v, a)
        if not body:
            w = robot.body_force(q, w)
        lam_d = None
        if self.force_reference is not None:
            lam_d = self.force_reference(t)
        if plan.K is not None and lam_d is None:  # constant structure, lambda follows the motion
            tl = plan.K.dot(w)
            r = plan.r
            tau, lam = tl[:r], tl[r:]
        elif not plan.varying_allocation:
            tau, lam = self.allocation.solve(w, lam_d)
        elif lam_d is None and steer is not None and plan.steering.allocation is not None:
            try:
                tau, lam = plan.steering.allocation.solve_with(*steer.extra, w, t)
            except SimulationError:  # the generic split says what failed, or copes
                tau, lam = self.allocate(q, w, None, t)
        else:
            tau, lam = self.allocate(q, w, lam_d, t)
        saturated = False
        bounds = plan.bounds
        if bounds is not None:
            for ti, bi in zip(tau.tolist(), bounds):
                if abs(ti) > bi:
                    tau, lam = self._saturate(q, v, tau)
                    saturated = True
                    break
        sx, sy, su, suc, sz, sxd = plan.views
        return ControlOutput(tau, lam, self._no_lam_d if lam_d is None else np.asarray(lam_d, dtype=float),
                             flat[sx], flat[sxd], flat[sy], flat[su], flat[suc], flat[sz], saturated)

    def _saturate(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """tau clipped to the bounds, and the lambda the constrained dynamics make of it (module docstring)."""
        robot = self.robot
        tau = np.clip(tau, -self.torque_bound, self.torque_bound)
        lam = constrained_forward_dynamics(self._model, self._data, q, v, self.B @ tau,
                                           robot.constraint_jacobian(q), robot.constraint_drift(q, v))[1]
        return tau, lam

    def _refuse_state(self, t: float, q: np.ndarray, v: np.ndarray):
        refuse_state(t, q, v)

    def _refuse_u1d(self, t: float, u1d: float):
        refuse_u1d(t, u1d, self.sigma, self.transform)

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        return self.step(t, q, v).tau

    # ------------------------------------------------------------------
    def joint_reference(self, t: float, q_template: np.ndarray | None = None):
        """(q_d, q_d', q_d'') of the free joints at t; before the first step, holds use ``q_template``."""
        hold = self.hold_position
        if hold is None and q_template is not None and self.nf:
            hold = self.robot.free_positions(np.asarray(q_template, dtype=float))
        return self.joint_target(t, self.nf, hold)

    def reference_state(self, t: float, q_template: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q_d, v_d, a_d) of the reference at t in the model's coordinates.

        Joints the reference does not fix (wheel angles) are taken from ``q_template``; free joints
        follow the joint target.
        """
        robot, tr = self.robot, self.transform
        x_d, u_d, u_d_dot = self.reference.evaluate(t)
        s = tr.state_from_x(x_d)
        q_d = robot.configuration_from_state(self.reference.frame_at(t).to_world(s), q_joints=q_template)
        nu, nu_dot = tr.nu_from_u(s, u_d), tr.nu_dot(s, u_d, u_d_dot)
        if self.nf:
            qf_d, qfd_d, qfdd_d = self.joint_reference(t, q_template)
            q_d = robot.set_free_positions(q_d, qf_d)
            nu, nu_dot = np.concatenate((nu, qfd_d)), np.concatenate((nu_dot, qfdd_d))
        R = self.plan.R
        if R is not None:  # constant structure: v_b = R nu, v_b' = R nu'
            v_b, a_b = R.dot(nu), R.dot(nu_dot)
        else:
            v_b = robot.null_space_body(q_d) @ nu
            a_b = robot.body_acceleration(q_d, v_b, nu, nu_dot)
        if self.plan.body:
            return q_d, v_b, a_b
        return q_d, robot.model_velocity(q_d, v_b), robot.model_acceleration(q_d, v_b, a_b)


