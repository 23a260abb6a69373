"""The paper's motion/force tracking controller: chained form + cascaded virtual law + backstepping.

One control step (DESIGN.md section 5), in body-frame base coordinates where J and R are constant:

    s = vehicle state in the reference's frame,  nu = P v_b (the vehicle's projection),
    u = Omega1(s)^-1 nu,  x = Psi(s),  y = x - x_d,  Assumption 1 checked on u1d
    (u_c, u_c') = cascaded virtual law (analytic),  z = u - u_c
    nu'_des = Omega1 (u_c' - Kz z) + Omega1' u,   q''_des = R nu'_des (+ T' v_b for the x-y-yaw root)
    w = rnea(q, q', q''_des)                       <- the one inverse-dynamics call
    B tau = w - J^T lambda_d  (motion rows exactly, force rows as far as B allows; actuation module)
    lambda = (J J^T)^-1 J (w - B tau)              (what the constrained dynamics produce)

With this law z' = -Kz z exactly (the plant's projected dynamics M u' + N u + Gbar = Bbar tau are
inverted, not approximated), and z -> 0 drives the cascade as a vanishing perturbation. Free joints
(an arm on the base) have the joint-space virtual law u_c = q_d' - K (q - q_d) in the same RNEA.

The controller refuses, when it is built, a reference whose chained transform the robot's vehicle
cannot use, and at every step a u1d that breaks Assumption 1 (sign(u1d) must stay the sigma the
law was built with, and |u1d| >= U1_MIN).

Actuator limits (``torque_limits``): tau is clipped to |tau_i| <= bound_i. The law is then no longer
the one above while it saturates: z' = -Kz z (and so the exponential guarantee) holds only on the
steps where nothing saturates; the cascade has no integrator, so there is no windup, and tracking
resumes at Kz once the demand falls back inside the limits. Nothing guarantees that it does: limits
too small for the reference itself keep the law saturated and the robot off the path (the summary's
``saturated_fraction`` says so; ``nonholo-pin tune`` finds gains that never saturate). Each actuator
is clipped on its own, which can change the direction of the commanded motion (a turn's two wheel
torques both clipped to the limit drive straight). lambda stays exact: on a saturated step it is
recomputed from the constrained dynamics under the applied tau,
    lambda = (J D^-1 J^T)^-1 (J D^-1 (h - B tau) - J' v),
which is what the plant produces (the same KKT system, without Baumgarte's term, zero on the manifold).

Hot path. The Python step does the 2..4-dimensional chained math in plain floats
(the state read once as ``q.tolist()``, the reference's ``evaluate_floats``, the transforms'
``chained_floats`` / ``nu_dot_floats``, :func:`virtual_control_floats`), the linear maps as one matrix
product each (constant P, R and the force split's K; for a steered vehicle their sums over the steering
basis, :class:`SteeringExpansion` and :class:`SteeredAllocation`), and builds the logged x, y, u, u_c, z
and x_d as views of one fresh array (so no two steps share memory). That is
:meth:`MotionForceController._step_python`; where it is installed and fits, :meth:`~MotionForceController.step`
is the same arithmetic in one C++ call (:mod:`nonholo_pin.control.compiled_control`), which hands every state
it does not decide (a refusal, a saturated torque) to the Python step. The implementation both replaced is
kept as :meth:`MotionForceController._step_reference`, the array-by-array path through the generic builders;
tests compare the three on recorded closed-loop states and at random states.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from operator import sub as _sub

import numpy as np
import pinocchio as pin

from .actuation import ForceAllocation, SteeredAllocation, actuation_matrix, allocate
from . import compiled_control
from .cascade import CascadeGains, gains_from_poles, virtual_control, virtual_control_floats
from ..errors import GainError, SimulationError, StateError, TrajectoryError, VehicleError
from ..linalg import PIVOT_RATIO
from ..model.chained import CarXAligned, Heading, XAligned, wrap_angle
from ..model.dynamics import constrained_forward_dynamics
from ..model.limits import actuator_limits, torque_limits as _torque_limits
from ..model.dynamics import rnea_many
from .references import U1_MIN

__all__ = ["MotionForceController", "ControlOutput", "JointTarget", "ConstraintForceAlongReference",
           "joint_targets_many", "DEFAULT_POLES", "DEFAULT_KZ"]

#: Double pole at -1.5 in s-time (c = (3, 2.25)) for n = 3.
DEFAULT_POLES = (-1.5, -1.5)
#: Backstepping gain, 1/s.
DEFAULT_KZ = 10.0
#: Joint-space gain of free joints, 1/s.
DEFAULT_KQ = 5.0


def _frame_floats(frame) -> tuple[float, float, float, float, float]:
    """(x0, y0, theta0, cos theta0, sin theta0) of a Frame, for :func:`_to_local` on plain floats."""
    x0, y0, th0 = frame.origin
    return x0, y0, th0, math.cos(th0), math.sin(th0)


def _to_local(f, s: tuple) -> tuple:
    """:meth:`Frame.to_local` of a state tuple (x, y, th, ...) with the frame's floats f; same arithmetic."""
    x0, y0, th0, c, sn = f
    dx, dy = s[0] - x0, s[1] - y0
    return (c * dx + sn * dy, -sn * dx + c * dy, s[2] - th0) + tuple(s[3:])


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


class JointTarget:
    """Joint-space reference of the free joints: q_d(t), q_d'(t), q_d''(t), each shape (nf,). Immutable.

    Parameters
    ----------
    fn : callable or None
        ``t -> (q_d, qd_d, qdd_d)``; None holds the joints still, at ``hold``.
    hold : ndarray, shape (nf,), optional
        Positions (rad or m) to hold; None: the controller holds them where its first state has them.
    """

    __slots__ = ("_fn", "_hold")

    def __init__(self, fn=None, hold: np.ndarray | None = None):
        self._fn = fn
        if hold is not None:
            hold = np.array(hold, dtype=float)
            hold.flags.writeable = False
        self._hold = hold

    @property
    def fn(self):
        return self._fn

    @property
    def hold(self) -> np.ndarray | None:
        return self._hold

    def __call__(self, t: float, nf: int, hold: np.ndarray | None = None):
        """(q_d, q_d', q_d'') at t; ``hold`` is used when the target has neither ``fn`` nor ``hold``."""
        if self._fn is not None:
            return self._fn(t)
        q_d = self._hold if self._hold is not None else hold
        if q_d is None:
            raise GainError("the free joints' hold position is not known yet: give JointTarget(hold=...) or "
                            "build the controller with q_hold=...")
        z = np.zeros(nf)
        return q_d, z, z

    @classmethod
    def sinusoids(cls, robot, q_center: np.ndarray, moves: dict[str, tuple[float, float]]) -> "JointTarget":
        """q_d,j(t) = c_j + A_j sin(w_j t) for the named free joints, c_j for the others.

        Parameters
        ----------
        robot : Robot
        q_center : ndarray, shape (nq,)
            Configuration whose free-joint positions are the centres c (rad or m).
        moves : dict
            ``joint name -> (amplitude A in rad or m, angular frequency w in rad/s)``.
        """
        names = robot.free_joint_names
        unknown = sorted(set(moves) - set(names))
        if unknown:
            raise GainError(f"joint target names {unknown} are not free joints; free joints: {', '.join(names)}")
        c = robot.free_positions(q_center)
        A = np.array([moves.get(n, (0.0, 0.0))[0] for n in names], dtype=float)
        w = np.array([moves.get(n, (0.0, 0.0))[1] for n in names], dtype=float)
        Aw, mAww = A * w, -A * w * w  # the products of the derivatives, formed once

        def fn(t):
            wt = w * t
            sw = np.sin(wt)
            return c + A * sw, Aw * np.cos(wt), mAww * sw

        return cls(fn)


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
        Actuated joints (see :func:`nonholo_pin.actuation.actuation_matrix`); "all" is B = I.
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
        the same step to rounding, about 1e-15) or :meth:`_step_python`. ``"auto"``: compiled where it is installed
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
        Bad gains, or ``kernel="compiled"`` where the compiled step cannot be used.
    TrajectoryError
        u1d(0) is within U1_MIN of zero.
    """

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
            raise GainError(f"kernel must be 'auto', 'compiled' or 'python', got {kernel!r}")
        robot.vehicle.check_transform(reference.transform)
        self.robot = robot
        self.reference = reference
        self.transform = reference.transform
        self.frame = reference.frame
        self._to_local = None if self.frame.identity else self.frame.to_local
        # a re-anchoring reference: the chained coordinates are taken in the frame in effect at t
        self._anchored = bool(reference.anchor_times)
        # constant structure (wheels on the base): nu = P v_b and v_b' = R nu' with constant P, R
        self._P, self._R = robot.vehicle.constant_projection, robot.vehicle.constant_null_space
        n = self.transform.n
        if gains is None:
            gains = gains_from_poles(list(DEFAULT_POLES) + [-1.5] * (n - 3), 1.0)
        if gains.n != n:
            raise GainError(f"gains are for a chained system of dimension {gains.n}, the reference has n = {n}")
        self.gains = gains
        self.nf = len(robot.free_indices)
        k = 2 + self.nf
        Kz = np.broadcast_to(np.asarray(Kz, dtype=float), (k,)).copy()
        if not np.all(np.isfinite(Kz)) or np.any(Kz <= 0):
            raise GainError(f"Kz must be positive (1/s), got {Kz.tolist()}")
        if not np.isfinite(Kq) or Kq <= 0:
            raise GainError(f"Kq must be positive (1/s), got {Kq}")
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
        self._B_moves_base = bool(np.any(self.B[:3]))
        q0 = robot.neutral()
        # checked once at the neutral configuration (actuators must move every motion direction)
        self.allocation = ForceAllocation(robot.null_space_body(q0), robot.constraint_jacobian_body(q0), self.B)
        # B in body coordinates depends on the heading only where the base is actuated and the model's
        # velocity is not the body's (x-y-yaw root)
        self._varying_allocation = not robot.constant or (
            self._B_moves_base and not robot.root_coordinates.body_frame_velocity)
        self.force_reference = force_reference
        self.joint_target = joint_target or JointTarget()
        self.hold_position = None if q_hold is None else robot.free_positions(np.asarray(q_hold, dtype=float)).copy()
        self._model, self._data = robot.model, robot.model.createData()
        self._nu_dot = np.zeros(k)
        self._m = robot.m
        self._weights = gains.weights(self.sigma)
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
        except GainError:  # not installed, does not fit, ...: "compiled" says why, "auto" takes the Python step
            if choice == "compiled":
                raise
            return
        if self._frame_cs is not None:
            self._kernel.set_frame(*self._frame_cs)
        # the kernel's output [tau, lambda, x, y, u, u_c, z, x_d] as slices, in ControlOutput's order
        r, m = self._r, self._m
        self._kernel_views = (slice(0, r), slice(r, r + m)) + tuple(
            slice(r + m + v.start, r + m + v.stop) for v in self._views)

    @property
    def kernel(self) -> str:
        """"compiled" where :meth:`step` takes the compiled step, else "python"."""
        return "python" if self._kernel is None else "compiled"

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
        """What :meth:`step` precomputes: plain-float gains, the frame, the structure of R, P and the split."""
        robot = self.robot
        self._k1, self._cw = float(self.gains.k1), self._weights.tolist()
        self._kz1, self._kz2 = (float(k) for k in self.Kz[:2])
        self._body = robot.root_coordinates.body_frame_velocity
        self._state_floats = robot.vehicle.state_floats
        self._frame_cs = None if self.frame.identity else _frame_floats(self.frame)
        self._last_frame, self._last_frame_cs = None, None
        self._bounds = None if self.torque_bound is None else [float(b) for b in self.torque_bound]
        self._r = self.B.shape[1]
        # the constant split without a force objective is one product: [tau; lambda] = K w
        self._K = None if self._varying_allocation else self.allocation._K
        n = self.transform.n
        # layout of the one array the logged chained quantities are views of
        k = 2 + self.nf
        self._views = (slice(0, n), slice(n, 2 * n), slice(2 * n, 2 * n + k), slice(2 * n + k, 2 * n + 2 * k),
                       slice(2 * n + 2 * k, 2 * n + 3 * k), slice(2 * n + 3 * k, 3 * n + 3 * k))
        # steered vehicle: R_b, the acceleration's E and the split as sums over the steering basis, all
        # refilled by one product per step (SteeringSnapshot)
        self._steer = self._steer_alloc = None
        if not robot.constant:
            ex = robot.vehicle.steering_expansion
            if ex is not None and not (self._B_moves_base and not self._body):
                try:
                    self._steer_alloc = SteeredAllocation(ex, self.B)
                except VehicleError:
                    self._steer_alloc = None
            if ex is not None:
                sa = self._steer_alloc
                extra = () if sa is None else ((sa.F_stack, (robot.nv, robot.nv)), (sa.T_stack, (self._r, ex.k)))
                self._steer = ex.snapshot(extra)
                self._nu_dot = self._steer.nu_dot
        self._hot = (self._P, self._R, self._steer, self._body, self.nf, self.transform.angle_coordinate)
        # the free joints' law, with one Kz for all of them, is one 3 x 5 map of the rows (q_f, q_f', q_d, q_d', q_d''):
        # u_c,f = q_d' - Kq (q_f - q_d),  z_f = q_f' - u_c,f,  nu'_f = q_d'' - Kq (q_f' - q_d') - Kz z_f
        self._free_law = None
        kz = self.Kz[2:]
        if self.nf and np.all(kz == kz[0]):
            Kq, Kz = self.Kq, float(kz[0])
            self._free_law = np.array([[-Kq, 0.0, Kq, 1.0, 0.0],
                                       [Kq, 1.0, -Kq, -1.0, 0.0],
                                       [-Kq * Kz, -(Kq + Kz), Kq * Kz, Kq + Kz, 1.0]])

    # ------------------------------------------------------------------
    def allocate(self, q: np.ndarray, w_b: np.ndarray, lam_d, t: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(tau, lambda) for the body-frame generalized force w_b at q (see the actuation module)."""
        if not self._varying_allocation:
            return self.allocation.solve(w_b, lam_d)
        r = self.robot
        return allocate(r.null_space_body(q), r.constraint_jacobian_body(q), r.body_force(q, self.B), w_b, lam_d, t)

    def step(self, t: float, q: np.ndarray, v: np.ndarray) -> ControlOutput:
        """One control step at time t (s) and state (q, v) in the model's coordinates.

        The compiled step where :attr:`kernel` is "compiled" (it hands the states it does not decide, a refusal
        or a saturated torque, to :meth:`_step_python`), else :meth:`_step_python`.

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
            return self._step_python(t, q, v)
        # the kernel checks the state's finiteness; the Python step checks it before the reference is evaluated,
        # so a reference that raises hands the step over (which refuses a bad state first, as the Python step)
        try:
            evaluated = x_d, (u1d, u2d), ud_dot = self.reference.evaluate_floats(t)
        except Exception:
            return self._step_python(t, q, v)
        if self._anchored:
            fr = self.reference.frame_at(t)
            if fr is not self._kernel_frame:
                self._kernel_frame = fr
                if fr.identity:
                    k.clear_frame()
                else:
                    k.set_frame(*_frame_floats(fr))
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
                    return self._step_python(t, q, v, evaluated)
                out = k.step_target(q, v, u1d, u2d, *ud_dot, *target, *x_d)
            else:
                if self._kernel_hold is not hold or self._kernel_target is not jt:
                    k.set_hold(hold if jt.hold is None else jt.hold)
                    self._kernel_hold, self._kernel_target = hold, jt
                out = k.step(q, v, u1d, u2d, *ud_dot, *x_d)
        else:
            out = k.step(q, v, u1d, u2d, *ud_dot, *x_d)
        if out is None:  # a state the Python step decides: it raises, or saturates
            return self._step_python(t, q, v, evaluated, target)
        if not self.sigma * u1d >= U1_MIN:  # after the state's checks, as in the Python step
            self._refuse_u1d(t, u1d)
        if self.nf and self.hold_position is None:
            self.hold_position = hold
        st, sl, sx, sy, su, suc, sz, sxd = self._kernel_views
        return ControlOutput(out[st], out[sl], self._no_lam_d, out[sx], out[sxd], out[sy], out[su], out[suc], out[sz])

    def _step_python(self, t: float, q: np.ndarray, v: np.ndarray, evaluated=None, target=None) -> ControlOutput:
        """:meth:`step` in Python: its fast path on plain floats and constant maps (module docstring); raises as
        :meth:`step` does. ``evaluated``: the reference's ``evaluate_floats(t)`` and ``target``: the joint target's
        (q_d, q_d', q_d'') at t, when the compiled step has them already (each is called once a step)."""
        qv = q.tolist()
        if not math.isfinite(sum(qv) + sum(v.tolist())):  # one NaN/inf anywhere makes the sum non-finite
            self._refuse_state(t, q, v)
        tr = self.transform
        x_d, (u1d, u2d), ud_dot = evaluated or self.reference.evaluate_floats(t)
        if not self.sigma * u1d >= U1_MIN:
            self._refuse_u1d(t, u1d)
        s = self._state_floats(qv)
        if self._anchored:
            fr = self.reference.frame_at(t)
            if fr is not self._last_frame:
                self._last_frame, self._last_frame_cs = fr, (None if fr.identity else _frame_floats(fr))
            if self._last_frame_cs is not None:
                s = _to_local(self._last_frame_cs, s)
        elif self._frame_cs is not None:
            s = _to_local(self._frame_cs, s)
        why = tr.singularity(s)
        if why is not None:
            raise StateError(f"t = {t:.6g} s: {why}", t=float(t))
        robot = self.robot
        P, R_const, steer, body, nf, ac = self._hot
        v_b = v if body else robot.body_velocity(q, v)
        if P is not None:
            nu = P.dot(v_b)
        elif steer is not None:
            steer.update(s[3] if len(s) > 3 else steer.expansion.phi(q))
            nu = steer.inputs(v_b)
        else:
            nu = robot.inputs_from_velocity(q, v_b)
        nul = nu[:2].tolist() if nf else nu.tolist()
        x, u1, u2 = tr.chained_floats(s, nul[0], nul[1])
        y = list(map(_sub, x, x_d))
        if ac is not None:
            y[ac] = wrap_angle(y[ac])
        uc1, uc2, ucd1, ucd2 = virtual_control_floats(self._k1, self.sigma, self._cw, x, y, u1, u2, u1d, u2d,
                                                      ud_dot[0], ud_dot[1])
        z1, z2 = u1 - uc1, u2 - uc2
        nu_dot = self._nu_dot
        nu_dot[0], nu_dot[1] = tr.nu_dot_floats(s, u1, u2, ucd1 - self._kz1 * z1, ucd2 - self._kz2 * z2)
        if nf:
            qf, qfd = robot.free_positions(q), nu[2:]
            if self.hold_position is None:
                self.hold_position = qf.copy()
            q_d, qd_d, qdd_d = target or self.joint_target(t, nf, self.hold_position)
            if self._free_law is not None:  # one Kz for every free joint: (u_c,f; z_f; nu'_f) = C (q_f; ...; q_d'')
                uc_f, z_f, nu_dot[2:] = self._free_law.dot(np.array((qf, qfd, q_d, qd_d, qdd_d)))
            else:
                Kq = self.Kq
                uc_f = qd_d - Kq * (qf - q_d)
                z_f = qfd - uc_f
                nu_dot[2:] = (qdd_d - Kq * (qfd - qd_d)) - self.Kz[2:] * z_f
            flat = np.concatenate((np.array(x + y + [u1, u2]), qfd, np.array((uc1, uc2)), uc_f, np.array((z1, z2)), z_f,
                                   np.array(x_d)))
        else:
            flat = np.array([*x, *y, u1, u2, uc1, uc2, z1, z2, *x_d])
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
        if self._K is not None and lam_d is None:  # constant structure, lambda follows the motion
            tl = self._K.dot(w)
            r = self._r
            tau, lam = tl[:r], tl[r:]
        elif not self._varying_allocation:
            tau, lam = self.allocation.solve(w, lam_d)
        elif lam_d is None and self._steer_alloc is not None:
            try:
                tau, lam = self._steer_alloc.solve_with(*steer.extra, w, t)
            except SimulationError:  # the generic split says what failed, or copes
                tau, lam = self.allocate(q, w, None, t)
        else:
            tau, lam = self.allocate(q, w, lam_d, t)
        saturated = False
        bounds = self._bounds
        if bounds is not None:
            for ti, bi in zip(tau.tolist(), bounds):
                if abs(ti) > bi:
                    tau, lam = self._saturate(q, v, tau)
                    saturated = True
                    break
        sx, sy, su, suc, sz, sxd = self._views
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
        if np.isfinite(q).all() and np.isfinite(v).all():
            return  # finite entries whose sum overflowed: nothing to refuse
        raise StateError(
            f"t = {t:.6g} s: the state is not finite (q has {np.count_nonzero(~np.isfinite(q))}, "
            f"v has {np.count_nonzero(~np.isfinite(v))} NaN/inf entries); check the initial state, "
            "the time step and the gains"
        )

    def _refuse_u1d(self, t: float, u1d: float):
        raise TrajectoryError(
            f"t = {t:.6g} s: u1d = {u1d:.6g} breaks Assumption 1 (the law was built with sign(u1d) = "
            f"{self.sigma:+.0f} and needs |u1d| >= {U1_MIN:g}); {self.transform.u1_hint}, or split the reference "
            "where it reverses", t=float(t), u1d=u1d)

    def _step_reference(self, t: float, q: np.ndarray, v: np.ndarray) -> ControlOutput:
        """:meth:`step` as it was before its fast path: arrays throughout, the generic builders (the oracle).

        Raises
        ------
        StateError
            Non-finite state, or a state near the chained transform's singularity.
        TrajectoryError
            u1d breaks Assumption 1 at t (sign change, or |u1d| < U1_MIN); ``.t`` and ``.u1d`` hold the data.
        SimulationError
            A solve of the force split fails at this state (steered vehicles).
        """
        if not math.isfinite(q.dot(q) + v.dot(v)):  # one NaN/inf anywhere makes it non-finite
            self._refuse_state(t, q, v)  # (the same rule as step's: finite entries pass)
        robot, tr = self.robot, self.transform
        x_d, u_d, u_d_dot = self.reference.evaluate(t)
        if not self.sigma * float(u_d[0]) >= U1_MIN:
            raise TrajectoryError(
                f"t = {t:.6g} s: u1d = {float(u_d[0]):.6g} breaks Assumption 1 (the law was built with sign(u1d) = "
                f"{self.sigma:+.0f} and needs |u1d| >= {U1_MIN:g}); {tr.u1_hint}, or split the reference where it "
                "reverses", t=float(t), u1d=float(u_d[0]))
        s = robot.vehicle_state(q)
        if self._anchored:
            s = self.reference.frame_at(t).to_local(s)
        elif self._to_local is not None:
            s = self._to_local(s)
        why = tr.singularity(s)
        if why is not None:
            raise StateError(f"t = {t:.6g} s: {why}", t=float(t))
        v_b = robot.body_velocity(q, v)
        nu = self._P @ v_b if self._P is not None else robot.inputs_from_velocity(q, v_b)
        u = tr.u_from_nu(s, nu)
        x = tr.psi(s)
        y = x - x_d
        if tr.angle_coordinate is not None:
            y[tr.angle_coordinate] = wrap_angle(float(y[tr.angle_coordinate]))
        u_c, u_c_dot = virtual_control(self.gains, self.sigma, x, y, u, u_d, u_d_dot, self._weights)
        z2 = u - u_c
        nu_dot = self._nu_dot
        nu_dot[:2] = tr.nu_dot(s, u, u_c_dot - self.Kz[:2] * z2)
        if self.nf:
            qf, qfd = robot.free_positions(q), nu[2:]
            if self.hold_position is None:
                self.hold_position = qf.copy()
            q_d, qd_d, qdd_d = self.joint_target(t, self.nf, self.hold_position)
            uc_f = qd_d - self.Kq * (qf - q_d)
            uc_f_dot = qdd_d - self.Kq * (qfd - qd_d)
            z_f = qfd - uc_f
            nu_dot[2:] = uc_f_dot - self.Kz[2:] * z_f
            u_full = np.concatenate((u, qfd))
            uc_full = np.concatenate((u_c, uc_f))
            z = np.concatenate((z2, z_f))
        else:
            u_full, uc_full, z = u, u_c, z2
        a_b = self._R @ nu_dot if self._R is not None else robot.body_acceleration(q, v_b, nu, nu_dot)
        a = robot.model_acceleration(q, v_b, a_b)
        w = pin.rnea(self._model, self._data, q, v, a)
        lam_d = self.force_reference(t) if self.force_reference is not None else None
        tau, lam = self.allocate(q, robot.body_force(q, w), lam_d, t)
        saturated = False
        if self.torque_bound is not None and np.any(np.abs(tau) > self.torque_bound):
            tau = np.clip(tau, -self.torque_bound, self.torque_bound)
            saturated = True
            lam = constrained_forward_dynamics(self._model, self._data, q, v, self.B @ tau,
                                               robot.constraint_jacobian(q), robot.constraint_drift(q, v))[1]
        return ControlOutput(
            tau=tau,
            lam=lam,
            lam_d=self._no_lam_d if lam_d is None else np.asarray(lam_d, dtype=float),
            x=x,
            x_d=x_d,
            y=y,
            u=u_full,
            u_c=uc_full,
            z=z,
            saturated=saturated,
        )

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
        if self._R is not None:  # constant structure: v_b = R nu, v_b' = R nu'
            v_b, a_b = self._R.dot(nu), self._R.dot(nu_dot)
        else:
            v_b = robot.null_space_body(q_d) @ nu
            a_b = robot.body_acceleration(q_d, v_b, nu, nu_dot)
        if self._body:
            return q_d, v_b, a_b
        return q_d, robot.model_velocity(q_d, v_b), robot.model_acceleration(q_d, v_b, a_b)


def _heading_inputs_many(tr, S, U, UD):
    """:meth:`Heading.nu_from_u` and :meth:`Heading.nu_dot` on rows:
    nu = (x3 u1 + u2, u1), nu' = (x3 u1' + u2' + x2 u1^2, u1')."""
    c, sn = np.cos(S[:, 2]), np.sin(S[:, 2])
    x2, x3 = S[:, 0] * c + S[:, 1] * sn, S[:, 0] * sn - S[:, 1] * c
    u0, u1, ud0, ud1 = U[:, 0], U[:, 1], UD[:, 0], UD[:, 1]
    return np.column_stack((x3 * u0 + u1, u0)), np.column_stack((x3 * ud0 + ud1 + x2 * u0 * u0, ud0))


def _x_aligned_inputs_many(tr, S, U, UD):
    """:meth:`XAligned.nu_from_u` and :meth:`XAligned.nu_dot` on rows (th' = omega = u2 cos^2 th)."""
    c, sn = np.cos(S[:, 2]), np.sin(S[:, 2])
    c2 = c * c
    u0, u1, ud0, ud1 = U[:, 0], U[:, 1], UD[:, 0], UD[:, 1]
    omega = u1 * c2
    return (np.column_stack((u0 / c, u1 * c * c)),
            np.column_stack((ud0 / c + sn / c2 * omega * u0, ud1 * c2 - 2.0 * c * sn * omega * u1)))


def _car_inputs_many(tr, S, U, UD):
    """:meth:`CarXAligned.nu_from_u` (Omega1 u) and its nu' = Omega1 u' + Omega1' u (the formulas of
    :meth:`CarXAligned.nu_dot_floats`) on rows."""
    L, c, sn = tr.wheelbase, np.cos(S[:, 2]), np.sin(S[:, 2])
    sp, cp = np.sin(S[:, 3]), np.cos(S[:, 3])
    c2, c3 = c * c, c**3
    o11, o21, o22 = 1.0 / c, -3.0 * sp * sp * sn / (L * c2), L * cp * cp * c3
    u0, u1, ud0, ud1 = U[:, 0], U[:, 1], UD[:, 0], UD[:, 1]
    phi_dot = o21 * u0 + o22 * u1
    th_dot = u0 / c * sp / (cp * L)
    d21 = (-3.0 * sp * sp / L * (c2 + 2.0 * sn * sn) / c3 * th_dot - 6.0 * sp * cp * sn / (L * c2) * phi_dot)
    d22 = -3.0 * L * cp * cp * c2 * sn * th_dot - 2.0 * L * c3 * cp * sp * phi_dot
    return (np.column_stack((o11 * u0, phi_dot)),
            np.column_stack((ud0 / c + sn / c2 * th_dot * u0, o21 * ud0 + o22 * ud1 + d21 * u0 + d22 * u1)))


#: Shipped transform class -> its (nu, nu') on rows of (S, u, u'); any other transform goes state by state.
_INPUTS_MANY = {Heading: _heading_inputs_many, XAligned: _x_aligned_inputs_many, CarXAligned: _car_inputs_many}


def _reference_inputs_many(transform, S: np.ndarray, U: np.ndarray, UD: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """nu = Omega1(s) u and nu' = Omega1(s) u' + (d/dt Omega1) u at N states; each (N, 2).

    Parameters
    ----------
    transform : ChainedTransform
    S : ndarray, shape (N, k)
        Vehicle states in the transform's frame.
    U, UD : ndarray, shape (N, 2)
        u and u' at those states.

    The shipped transforms on whole columns (their scalar formulas, numpy's cos and sin); another
    transform (or a subclass) through its own ``nu_from_u`` and ``nu_dot``, row by row.
    """
    batched = _INPUTS_MANY.get(type(transform))
    if batched is not None:
        return batched(transform, S, U, UD)
    nu = np.array([transform.nu_from_u(s, u) for s, u in zip(S, U)], dtype=float).reshape(len(S), 2)
    nu_dot = np.array([transform.nu_dot(s, u, ud) for s, u, ud in zip(S, U, UD)], dtype=float).reshape(len(S), 2)
    return nu, nu_dot


def joint_targets_many(controller: MotionForceController, times: np.ndarray, q_template: np.ndarray | None = None):
    """:meth:`MotionForceController.joint_reference` at every instant of ``times`` (N,) s, stacked:
    (q_d, q_d', q_d'') of the free joints, each (N, nf) (rad or m, per s, per s^2).

    The target is the user's callable of t, so it is evaluated instant by instant.
    """
    times = np.asarray(times, dtype=float).reshape(-1)
    rows = [controller.joint_reference(t, q_template) for t in times.tolist()]
    shape = (len(times), controller.nf)
    return tuple(np.array([r[i] for r in rows], dtype=float).reshape(shape) for i in range(3))


def _cholesky_many(G: np.ndarray) -> np.ndarray | None:
    """Cholesky factors (N, p, p) of G (N, p, p), or None where :func:`nonholo_pin.linalg.solve_spd` would refuse
    one (not positive definite, or a pivot ratio below PIVOT_RATIO)."""
    try:
        C = np.linalg.cholesky(G)
    except np.linalg.LinAlgError:
        return None
    d = np.diagonal(C, axis1=1, axis2=2)
    return C if np.all(d.min(axis=1) >= PIVOT_RATIO * d.max(axis=1)) else None


def _cholesky_solve_many(C: np.ndarray, B: np.ndarray) -> np.ndarray:
    """X with (C C^T) X = B for N lower factors C (N, p, p) and B (N, p, q): substitution along the p rows,
    every state at once (p is 2 or 3 here: a Python loop over rows, numpy over states)."""
    p = C.shape[1]
    Y = np.empty_like(B)
    for i in range(p):
        Y[:, i] = (B[:, i] - np.einsum("nj,njq->nq", C[:, i, :i], Y[:, :i])) / C[:, i, i, None]
    X = np.empty_like(B)
    for i in reversed(range(p)):
        X[:, i] = (Y[:, i] - np.einsum("nj,njq->nq", C[:, i + 1:, i], X[:, i + 1:])) / C[:, i, i, None]
    return X


def _motion_only_lambda_many(R: np.ndarray, J: np.ndarray, B: np.ndarray, W: np.ndarray) -> np.ndarray | None:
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
    CJ, CM = _cholesky_many(J @ J.transpose(0, 2, 1)), _cholesky_many(M @ M.transpose(0, 2, 1))
    if CJ is None or CM is None:
        return None
    L = _cholesky_solve_many(CJ, J)
    tau = M.transpose(0, 2, 1) @ _cholesky_solve_many(CM, Rt @ W[:, :, None])
    return (L @ W[:, :, None] - L @ (B @ tau))[:, :, 0]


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

    def __init__(self, controller: MotionForceController, q_template: np.ndarray):
        self.c = controller
        self.q_template = np.array(q_template, dtype=float)
        self._data = controller.robot.model.createData()
        robot = controller.robot
        # what many() can build column-wise: a body-frame root with constant R, or R(phi) as a steering sum
        self._steer = None if robot.constant else robot.vehicle.steering_expansion
        self._batched = controller._body and (controller._R is not None or self._steer is not None)

    def __call__(self, t: float) -> np.ndarray:
        c = self.c
        robot = c.robot
        q_d, v_d, a_d = c.reference_state(t, self.q_template)
        w = robot.body_force(q_d, pin.rnea(robot.model, self._data, q_d, v_d, a_d))
        if c._K is not None:  # the constant split: lambda = rows r: of K w
            return c._K[c._r:].dot(w)
        return c.allocate(q_d, w, None, t)[1]

    def many(self, times: np.ndarray, joint_targets=None) -> np.ndarray:
        """lambda_d at every instant of ``times`` (N,) s; shape (N, m), N. Row i is ``self(times[i])`` to round-off.

        ``joint_targets``: the free joints' (q_d, q_d', q_d'') at ``times``, (N, nf) each, when the caller has
        them already (:func:`joint_targets_many` of the same controller); default: evaluated here.

        Column-wise: the reference's ``evaluate_many``, the states (``state_from_x`` on columns, the frames
        by ``poses_at``), nu and nu' (:func:`_reference_inputs_many`), q_d (:meth:`Robot.configurations_from_states`,
        the free joints' targets instant by instant), v_b = R nu and v_b' = R nu' (constant R; a steered
        vehicle's R(phi) and acceleration as sums over the steering basis, as in the control step), one
        batched RNEA, and the split (the constant K on all rows at once; a steered vehicle's minimum-norm split
        on all rows at once, :func:`_motion_only_lambda_many`, else instant by instant with ``allocate``).
        An x-y-yaw root, or a steered vehicle without the steering expansion, is evaluated call by call.

        Raises
        ------
        TrajectoryError, SimulationError
            As the calls (a reference outside its horizon, a singular force split).
        """
        times = np.asarray(times, dtype=float).reshape(-1)
        c = self.c
        robot = c.robot
        if not self._batched or not len(times):
            return np.array([self(t) for t in times], dtype=float).reshape(len(times), robot.m)
        Q, V, A, maps = self._reference_states(times, joint_targets)
        W = rnea_many(robot.model, Q, V, A)  # body-frame root: w_b = w
        if c._K is not None:
            return W @ c._K[c._r:].T
        R, J = maps[:2]
        lam = _motion_only_lambda_many(R, J, c.B, W)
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
        nu, nu_dot = _reference_inputs_many(c.transform, S, U, UD)
        Q = robot.configurations_from_states(world, self.q_template)
        if c.nf:
            if joint_targets is None:
                joint_targets = joint_targets_many(c, times, self.q_template)
            qf, qfd, qfdd = joint_targets
            Q = robot.set_free_positions_many(Q, qf)
            nu, nu_dot = np.hstack((nu, qfd)), np.hstack((nu_dot, qfdd))
        if c._R is not None:
            return Q, nu @ c._R.T, nu_dot @ c._R.T, None
        maps = self._steered_maps(Q)
        R, _, E, ex = maps
        V = np.einsum("nik,nk->ni", R, nu)
        # v_b' = R nu' + E (base_map_dot, phi' v_b) (SteeringExpansion.body_acceleration, row by row in one product)
        bmd = np.array([robot.vehicle.base_map_dot(s, n) for s, n in zip(world, nu)], dtype=float).reshape(len(Q), 3)
        rate = ex.sign * V[:, ex.idx_v]
        A = np.einsum("nik,nk->ni", R, nu_dot) + np.einsum("nij,nj->ni", E, np.hstack((bmd, rate[:, None] * V)))
        return Q, V, A, maps

    def _steered_maps(self, Q: np.ndarray):
        """(R_b (N, nv, k), J_b (N, m, nv), E (N, nv, 3 + nv), expansion) at the steering angles of Q's rows."""
        ex = self._steer
        phi = ex.sign * Q[:, ex.idx_q]
        cs, sn = np.cos(phi), np.sin(phi)
        b = np.column_stack((np.ones_like(phi), cs, sn, sn / cs, 1.0 / cs))  # steering_basis on a column
        N = len(Q)
        return ((b @ ex.R_stack).reshape(N, ex.nv, ex.k), (b[:, :3] @ ex.J_stack).reshape(N, ex.m, ex.nv),
                (b[:, :3] @ ex.E_stack).reshape(N, ex.nv, 3 + ex.nv), ex)
