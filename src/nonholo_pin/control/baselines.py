"""Baseline tracking laws to compare the paper's with, behind the controller's interface:
Kanayama's kinematic law lifted
by Fierro-Lewis computed torque, and the kinematic law with a wheel-speed PI. Each is built on the paper's
:class:`~nonholo_pin.control.controller.MotionForceController` (robot, reference, actuators, limits). See
docs/baselines.md.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import GainError, OptionError, StateError, VehicleError
from ..model.chained import wrap_angle
from ..model.dynamics import HAS_CPP_KKT, constrained_forward_dynamics, constrained_forward_dynamics_cpp, mass_matrix
from .controller import ControlOutput, MotionForceController

__all__ = ["CONTROLLERS", "ALL_CONTROLLERS", "make_controller", "FierroLewisController", "KinematicPIDController",
           "MatchedGains", "matched_gains", "kanayama", "kanayama_rate", "kanayama_linearisation", "robot_frame_error",
           "error_rate", "reference_speeds"]

#: Controller names, in the order comparisons list them (a comparison's default).
CONTROLLERS = ("paper", "fierro-lewis", "kinematic-pid")
#: Every law by name: the above, the adaptive law and the paper's law with integral action (control/adaptive.py).
ALL_CONTROLLERS = CONTROLLERS + ("paper-adaptive", "paper-integral")

#: Smallest mean forward speed (m/s) of a reference the kinematic law's gains are designed for.
MIN_SPEED = 1e-3


# ---------------------------------------------------------------------------------- the kinematic law
def robot_frame_error(s: np.ndarray, s_r: np.ndarray) -> np.ndarray:
    """(e1 m, e2 m, e3 rad): the reference pose s_r seen from the robot pose s (both (x, y, th, ...))."""
    c, sn = math.cos(s[2]), math.sin(s[2])
    dx, dy = s_r[0] - s[0], s_r[1] - s[1]
    return np.array([c * dx + sn * dy, -sn * dx + c * dy, s_r[2] - s[2]])


def error_rate(e: np.ndarray, v: float, omega: float, v_r: float, omega_r: float) -> np.ndarray:
    """e' (m/s, m/s, rad/s) of the robot-frame error under robot velocities (v, omega), reference (v_r, omega_r)."""
    return np.array([omega * e[1] - v + v_r * math.cos(e[2]), -omega * e[0] + v_r * math.sin(e[2]), omega_r - omega])


def kanayama(e: np.ndarray, v_r: float, omega_r: float, kx: float, ky: float, kth: float) -> tuple[float, float]:
    """Kanayama's tracking law: (v_c m/s, omega_c rad/s).

    Parameters
    ----------
    e : ndarray, shape (3,)
        Robot-frame error (m, m, rad), :func:`robot_frame_error`.
    v_r, omega_r : float
        Reference forward speed (m/s) and yaw rate (rad/s).
    kx : float
        1/s.
    ky : float
        1/m^2 (omega gets v_r k_y e2).
    kth : float
        1/m (omega gets v_r k_th sin e3).
    """
    return v_r * math.cos(e[2]) + kx * e[0], omega_r + v_r * (ky * e[1] + kth * math.sin(e[2]))


def kanayama_rate(e: np.ndarray, e_dot: np.ndarray, v_r: float, omega_r: float, v_r_dot: float,
                  omega_r_dot: float, kx: float, ky: float, kth: float) -> tuple[float, float]:
    """(v_c', omega_c') of :func:`kanayama`, analytic, given e' (:func:`error_rate`), v_r' and omega_r'."""
    c3, s3 = math.cos(e[2]), math.sin(e[2])
    return (v_r_dot * c3 - v_r * s3 * e_dot[2] + kx * e_dot[0],
            omega_r_dot + v_r_dot * (ky * e[1] + kth * s3) + v_r * (ky * e_dot[1] + kth * c3 * e_dot[2]))


def kanayama_linearisation(v_r: float, omega_r: float, kx: float, ky: float, kth: float) -> np.ndarray:
    """A (3, 3), 1/s: e' = A e, the closed-loop error dynamics linearised at e = 0 (constant v_r, omega_r)."""
    return np.array([[-kx, omega_r, 0.0], [-omega_r, 0.0, v_r], [0.0, -v_r * ky, -v_r * kth]])


# ---------------------------------------------------------------------------------- fair gains
@dataclass(frozen=True)
class MatchedGains:
    """Baseline gains at the paper's linearised bandwidth (module docstring).

    Attributes
    ----------
    bandwidth : float
        b, 1/s: the slowest designed decay rate of the paper's kinematic level.
    kx, ky, kth : float
        Kanayama's gains (1/s, 1/m^2, 1/m).
    K4 : ndarray, shape (k,)
        Fierro-Lewis velocity-error gains, 1/s (vehicle's two velocities, then free joints).
    pi_rate : ndarray, shape (k,)
        Double pole (1/s) of each PI speed loop, per motion direction (wheels take the vehicle's).
    v_ref, omega_ref : float
        The reference's mean forward speed (m/s) and yaw rate (rad/s) the law is linearised at.
    """

    bandwidth: float
    kx: float
    ky: float
    kth: float
    K4: np.ndarray
    pi_rate: np.ndarray
    v_ref: float
    omega_ref: float

    def pi_gains(self, inertia: np.ndarray, rates: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(Kp (r,) N m s/rad, Ki (r,) N m/rad): double pole at -rate on each actuator's inertia (r,) kg m^2."""
        rates = self.pi_rate if rates is None else rates
        inertia = np.asarray(inertia, dtype=float)
        return 2.0 * rates * inertia, rates**2 * inertia


def reference_speeds(reference, horizon: float = 25.0, samples: int = 500) -> tuple[float, float, float]:
    """(mean v_r m/s, mean omega_r rad/s, mean |u1d|) of a chained reference over [0, horizon] s.

    A reference defined on a finite interval (a path's ``duration``) is averaged over at most that.
    """
    tr = reference.transform
    end = getattr(reference, "duration", None)
    times = np.linspace(0.0, horizon if end is None else min(horizon, float(end)), samples)
    X, U, _ = reference.evaluate_many(times)
    nu = np.array([tr.nu_from_u(tr.state_from_x(x), u) for x, u in zip(X, U)])
    return float(nu[:, 0].mean()), float(nu[:, 1].mean()), float(np.abs(U[:, 0]).mean())


def matched_gains(paper_gains, Kz, reference, *, horizon: float = 25.0, nf: int = 0) -> MatchedGains:
    """Baseline gains with the paper's linearised closed-loop bandwidth (rule in the module docstring).

    Parameters
    ----------
    paper_gains : CascadeGains
        The paper's k1 and poles (s-time).
    Kz : float or sequence of float
        The paper's backstepping gain(s), 1/s: one, or 2 + nf.
    reference : Reference
    horizon : float
        s; the reference's mean speeds are taken over [0, horizon].
    nf : int
        Number of free joints (the size of K4 and pi_rate is 2 + nf).

    Raises
    ------
    GainError
        The reference does not move forward (mean speed below MIN_SPEED), or the paper's bandwidth is
        not above the reference's yaw rate (k_y would not be positive).

    Examples
    --------
    >>> from nonholo_pin import Circle, gains_from_poles
    >>> g = matched_gains(gains_from_poles([-1.5, -1.5]), 10.0, Circle(radius=1.0, speed=0.5))
    >>> round(g.bandwidth, 6), round(g.kx, 6), round(g.kth, 6), round(g.ky, 6)
    (0.75, 1.5, 3.0, 1.25)
    """
    v_r, omega_r, u1d = reference_speeds(reference, horizon)
    if not v_r >= MIN_SPEED:
        raise GainError(f"reference {reference.name!r}: mean forward speed {v_r:.4g} m/s; Kanayama's law is designed "
                        "for a reference that moves forward (speed > 0)", gain="v_ref", value=v_r)
    b = paper_gains.slowest_rate(u1d)
    if not b > abs(omega_r):
        raise GainError(
            f"the paper's slowest designed rate b = {b:.4g} 1/s is not above the reference's yaw rate "
            f"|omega_r| = {abs(omega_r):.4g} rad/s: Kanayama's linearisation cannot be that slow with k_y > 0; give "
            "faster poles or k1, or a slower turn", gain="bandwidth", value=b)
    k = 2 + nf
    Kz = np.broadcast_to(np.asarray(Kz, dtype=float), (k,)).copy()
    if not np.all(np.isfinite(Kz)) or np.any(Kz <= 0):
        raise GainError(f"Kz must be positive (1/s), got {Kz.tolist()}", gain="Kz", value=Kz.tolist())
    return MatchedGains(bandwidth=b, kx=2.0 * b, ky=(b * b - omega_r * omega_r) / (v_r * v_r), kth=2.0 * b / v_r,
                        K4=Kz, pi_rate=Kz.copy(), v_ref=v_r, omega_ref=omega_r)


# ---------------------------------------------------------------------------------- the laws
class KinematicBaseline(ABC):
    """What both baselines share: the paper controller's robot, reference, actuators and limits; Kanayama's law.

    Parameters
    ----------
    paper : MotionForceController
        Gives the robot, reference (and frame), B, limits, torque bounds, free-joint target and Kq.
    gains : MatchedGains, optional
        Default: :func:`matched_gains` of the paper's gains and Kz.
    horizon : float
        s, for the default gains' reference means.

    Raises
    ------
    VehicleError
        The vehicle's inputs are not (forward speed, yaw rate): a car-like has no Kanayama law.
    """

    name: str

    def __init__(self, paper: MotionForceController, gains: MatchedGains | None = None, horizon: float = 25.0):
        robot = paper.robot
        if tuple(robot.vehicle.inputs[:2]) != ("v_m_per_s", "omega_rad_per_s"):
            raise VehicleError(
                f"the {self.name} baseline needs a vehicle driven by forward speed and yaw rate (a differential "
                f"drive); a {robot.vehicle.name}'s inputs are {', '.join(robot.vehicle.inputs)} (its yaw rate is a "
                "state): Kanayama's law does not exist for it; compare with controller 'paper' only",
                vehicle=robot.vehicle.name, controller=self.name)
        self.paper = paper
        self.robot, self.reference, self.transform = robot, paper.reference, paper.transform
        self.B, self.actuator_names, self.limits = paper.B, paper.actuator_names, paper.limits
        self.torque_bound = paper.torque_bound
        self.nf = paper.nf
        self.gains = gains if gains is not None else matched_gains(paper.gains, paper.Kz, paper.reference,
                                                                   horizon=horizon, nf=self.nf)
        g = self.gains
        self._k = (g.kx, g.ky, g.kth)
        self._frame = paper.reference.frame
        self._anchored = bool(paper.reference.anchor_times)
        self._P, self._R = robot.vehicle.constant_projection, robot.vehicle.constant_null_space
        self._model, self._data = robot.model, robot.model.createData()
        self._no_lam_d = np.full(robot.m, np.nan)
        self._no_lam_d.flags.writeable = False
        self.hold_position = None if paper.hold_position is None else paper.hold_position.copy()
        self._J_const = None
        if HAS_CPP_KKT and robot.constant and robot.root_coordinates.body_frame_velocity:
            J = robot.constraint_jacobian(robot.neutral())
            sv = np.linalg.svd(J, compute_uv=False)
            if sv[-1] > 1e-9 * sv[0]:  # Pinocchio's C++ solve reports no failure: only for a J of known rank
                self._J_const = J
        self._no_drift = np.zeros(robot.m)

    def joint_reference(self, t: float, q_template: np.ndarray | None = None):
        """(q_d, q_d', q_d'') of the free joints at t (the paper's target and this law's hold position)."""
        hold = self.hold_position
        if hold is None and q_template is not None and self.nf:
            hold = self.robot.free_positions(np.asarray(q_template, dtype=float))
        return self.paper.joint_target(t, self.nf, hold)

    def summary_fields(self, plant_robot=None) -> dict:
        """``baseline_gains``: the gains the run used (bandwidth 1/s, kx 1/s, ky 1/m^2, kth 1/m, K4 1/s)."""
        g = self.gains
        return {"baseline_gains": {"bandwidth_per_s": g.bandwidth, "kx_per_s": g.kx, "ky_per_m2": g.ky,
                                   "kth_per_m": g.kth, "K4_per_s": [float(k) for k in np.atleast_1d(g.K4)]}}

    def _kinematics(self, t: float, q: np.ndarray, v: np.ndarray, need_rate: bool):
        """The per-step snapshot: (x, x_d, y, v_b, nu, nu_c, nu_c' or None)."""
        if not math.isfinite(q.dot(q) + v.dot(v)):
            raise StateError(f"t = {t:.6g} s: the state is not finite; check the initial state, the time step and "
                             "the gains", t=float(t))
        robot, tr = self.robot, self.transform
        x_d, u_d, u_d_dot = self.reference.evaluate(t)
        s = robot.vehicle_state(q)
        s = (self.reference.frame_at(t) if self._anchored else self._frame).to_local(s)
        s_r = tr.state_from_x(x_d)
        nu_r = tr.nu_from_u(s_r, u_d)
        v_r, w_r = float(nu_r[0]), float(nu_r[1])
        v_b = robot.body_velocity(q, v)
        nu = self._P @ v_b if self._P is not None else robot.inputs_from_velocity(q, v_b)
        e = robot_frame_error(s, s_r)
        kx, ky, kth = self._k
        k = 2 + self.nf
        nu_c = np.empty(k)
        nu_c[0], nu_c[1] = kanayama(e, v_r, w_r, kx, ky, kth)
        nu_c_dot = None
        if need_rate:
            nu_r_dot = tr.nu_dot(s_r, u_d, u_d_dot)
            e_dot = error_rate(e, float(nu[0]), float(nu[1]), v_r, w_r)
            nu_c_dot = np.empty(k)
            nu_c_dot[0], nu_c_dot[1] = kanayama_rate(e, e_dot, v_r, w_r, float(nu_r_dot[0]), float(nu_r_dot[1]),
                                                     kx, ky, kth)
        if self.nf:
            qf, qfd = robot.free_positions(q), nu[2:]
            if self.hold_position is None:
                self.hold_position = qf.copy()
            q_d, qd_d, qdd_d = self.paper.joint_target(t, self.nf, self.hold_position)
            Kq = self.paper.Kq
            nu_c[2:] = qd_d - Kq * (qf - q_d)
            if need_rate:
                nu_c_dot[2:] = qdd_d - Kq * (qfd - qd_d)
        x = tr.psi(s)
        y = x - x_d
        if tr.angle_coordinate is not None:
            y[tr.angle_coordinate] = wrap_angle(float(y[tr.angle_coordinate]))
        return x, x_d, y, v_b, nu, nu_c, nu_c_dot

    def _clip(self, tau: np.ndarray) -> tuple[np.ndarray, bool]:
        if self.torque_bound is not None and np.any(np.abs(tau) > self.torque_bound):
            return np.clip(tau, -self.torque_bound, self.torque_bound), True
        return tau, False

    def _predicted_lambda(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """lambda (m,) N that the constrained dynamics produce under tau (one KKT solve, no Baumgarte term)."""
        if self._J_const is not None:  # wheels on a planar root: J constant (full rank, checked), no drift
            return constrained_forward_dynamics_cpp(self._model, self._data, q, v, self.B @ tau, self._J_const,
                                                    self._no_drift)[1]
        robot = self.robot
        return constrained_forward_dynamics(self._model, self._data, q, v, self.B @ tau,
                                            robot.constraint_jacobian(q), robot.constraint_drift(q, v))[1]

    def _output(self, t, tau, lam, x, x_d, y, nu, nu_c, saturated) -> ControlOutput:
        fr = self.paper.force_reference  # logged only: the baselines have no force objective
        return ControlOutput(tau=tau, lam=lam, lam_d=self._no_lam_d if fr is None else np.asarray(fr(t), dtype=float),
                             x=x, x_d=x_d, y=y, u=nu, u_c=nu_c, z=nu - nu_c, saturated=saturated)

    @abstractmethod
    def step(self, t: float, q: np.ndarray, v: np.ndarray) -> ControlOutput:
        """One control step at time t (s), state (q, v) in the model's coordinates."""

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        return self.step(t, q, v).tau


class FierroLewisController(KinematicBaseline):
    """Kanayama's law lifted to torques by computed torque on the reduced dynamics (module docstring).

    ``step`` raises StateError for a non-finite state; SimulationError if a force-split solve fails.
    """

    name = "fierro-lewis"

    def __init__(self, paper: MotionForceController, gains: MatchedGains | None = None, horizon: float = 25.0):
        super().__init__(paper, gains, horizon)
        self.K4 = np.asarray(self.gains.K4, dtype=float)
        if self.K4.shape != (2 + self.nf,) or np.any(self.K4 <= 0):
            raise GainError(f"K4 must be {2 + self.nf} positive values (1/s), got {self.K4.tolist()}", gain="K4",
                            value=self.K4.tolist())

    def desired_acceleration(self, q, v_b, nu, nu_c, nu_c_dot) -> tuple[np.ndarray, np.ndarray]:
        """(nu'_des = nu_c' + K4 (nu_c - nu) (k,), the model's acceleration q''_des (nv,)) at the state."""
        robot = self.robot
        nu_dot = nu_c_dot + self.K4 * (nu_c - nu)
        a_b = self._R @ nu_dot if self._R is not None else robot.body_acceleration(q, v_b, nu, nu_dot)
        return nu_dot, robot.model_acceleration(q, v_b, a_b)

    def step(self, t, q, v):
        x, x_d, y, v_b, nu, nu_c, nu_c_dot = self._kinematics(t, q, v, need_rate=True)
        _, a = self.desired_acceleration(q, v_b, nu, nu_c, nu_c_dot)
        w = pin.rnea(self._model, self._data, q, v, a)
        tau, lam = self.paper.allocate(q, self.robot.body_force(q, w), None, t)
        tau, saturated = self._clip(tau)
        if saturated:
            lam = self._predicted_lambda(q, v, tau)
        return self._output(t, tau, lam, x, x_d, y, nu, nu_c, saturated)


class KinematicPIDController(KinematicBaseline):
    """Kanayama's law as actuator-speed set points, one PI loop per actuator, no model (module docstring).

    Raises
    ------
    VehicleError
        The actuators are not one per motion direction on the joints (e.g. ``actuated="all"``).
    """

    name = "kinematic-pid"

    def __init__(self, paper: MotionForceController, gains: MatchedGains | None = None, horizon: float = 25.0):
        super().__init__(paper, gains, horizon)
        robot, B = self.robot, self.B
        k, r = 2 + self.nf, B.shape[1]
        if r != k or np.any(B[:3]):
            raise VehicleError(
                f"the {self.name} baseline runs one speed loop per actuator and needs one actuator per motion "
                f"direction on the joints ({k}: driven wheels and free joints); got {r} actuators "
                f"({', '.join(self.actuator_names)})",
                controller=self.name)
        if not robot.constant:
            raise VehicleError(f"the {self.name} baseline needs the wheels on the base (constant R)",
                               vehicle=robot.vehicle.name, controller=self.name)
        #: A = B^T R_b (r, k): actuator speeds phi' = A nu on the constraint manifold.
        self.A = B.T @ self._R
        # per motion direction -> per actuator: a wheel serves both vehicle velocities
        served = np.abs(self.A) > 1e-12
        rate = self.gains.pi_rate
        self.rates = np.array([rate[served[i]].min() for i in range(r)])
        self.Kp = self.Ki = None
        self._I = np.zeros(r)
        self._t_last = None

    def actuator_inertia(self, q: np.ndarray) -> np.ndarray:
        """Diagonal (r,) of the reduced mass matrix in actuator coordinates, A^-T R^T D R A^-1, at q (kg m^2)."""
        R = self.robot.null_space(q)
        Ainv = np.linalg.inv(self.A)
        Ma = Ainv.T @ (R.T @ mass_matrix(self._model, self._data, q) @ R) @ Ainv
        return np.diag(Ma).copy()

    def _tau(self, t, q, v, commit: bool) -> ControlOutput:
        x, x_d, y, v_b, nu, nu_c, _ = self._kinematics(t, q, v, need_rate=False)
        if self.Kp is None:  # tuned once, on the model at the first state (the loop itself has none)
            self.Kp, self.Ki = self.gains.pi_gains(self.actuator_inertia(q), self.rates)
        e = self.A @ nu_c - v_b @ self.B
        h = 0.0 if self._t_last is None else t - self._t_last
        I_new = self._I + h * e
        tau = self.Kp * e + self.Ki * I_new
        if self.torque_bound is not None:
            out = (np.abs(tau) > self.torque_bound) & (np.sign(e) == np.sign(tau))
            if out.any():
                I_new = np.where(out, self._I, I_new)
                tau = self.Kp * e + self.Ki * I_new
        if commit:
            self._I, self._t_last = I_new, float(t)
        tau, saturated = self._clip(tau)
        return self._output(t, tau, self._predicted_lambda(q, v, tau), x, x_d, y, nu, nu_c, saturated)

    def step(self, t, q, v):
        return self._tau(t, q, v, commit=True)

    def __call__(self, t, q, v):
        """tau at t without advancing the integrator (RK4 stages)."""
        return self._tau(t, q, v, commit=False).tau


_BASELINES = {cls.name: cls for cls in (FierroLewisController, KinematicPIDController)}


def make_controller(name: str, paper: MotionForceController, **options):
    """The tracking law called ``name`` on the paper controller's robot, reference, actuators and limits.

    Parameters
    ----------
    name : str
        One of :data:`ALL_CONTROLLERS`; ``"paper"`` returns ``paper`` itself.
    paper : MotionForceController
    **options
        ``gains=MatchedGains`` or ``horizon=s`` for a baseline (default gains: :func:`matched_gains`); the keywords
        of :class:`~nonholo_pin.control.adaptive.AdaptiveController` for ``"paper-adaptive"`` (default: the
        chassis adapted) and ``"paper-integral"`` (``integral=KI``, default
        :data:`~nonholo_pin.control.adaptive.DEFAULT_INTEGRAL_GAIN`; no body adapted).

    Raises
    ------
    OptionError
        An unknown name (the message lists the known ones: ``.known``), or options given for ``"paper"``.
    VehicleError
        A baseline on a vehicle it does not exist for (car-like).
    """
    if name == "paper":
        if options:
            raise OptionError(f"the paper's controller takes its gains when built, not {sorted(options)}",
                              option=", ".join(sorted(options)))
        return paper
    if name in ("paper-adaptive", "paper-integral"):
        from .adaptive import DEFAULT_INTEGRAL_GAIN, AdaptiveController

        if name == "paper-integral":
            if options.get("adapt"):
                raise OptionError("paper-integral adapts no body; use paper-adaptive with integral=KI",
                                  option="adapt", value=options["adapt"])
            options = {**options, "adapt": None}
            if options.get("integral") is None:
                options["integral"] = DEFAULT_INTEGRAL_GAIN
        return AdaptiveController(paper, **options)
    if name not in _BASELINES:
        raise OptionError(f"unknown controller {name!r}; known controllers: {', '.join(ALL_CONTROLLERS)}",
                          option="controller", value=name, known=ALL_CONTROLLERS)
    return _BASELINES[name](paper, **options)
