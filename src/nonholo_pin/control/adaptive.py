"""The paper's law that learns the robot: adaptive backstepping on Pinocchio's regressor, and integral action.

:class:`AdaptiveController` is the paper's step (:class:`~.controller.MotionForceController`, constant structure)
plus, each optional, an online estimate of chosen bodies' inertial parameters (Slotine-Li regressor in the reduced
dynamics, projected onto the physical set) and integral action on the chained error. The Lyapunov function, why
the cascade still converges, the choices and the measured numbers: docs/adaptive.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from operator import sub as _sub

import numpy as np
import pinocchio as pin

from ..errors import GainError, OptionError
from ..model.chained import Heading, XAligned, wrap_angle
from ..model.dynamics import constrained_forward_dynamics
from . import compiled_control
from . import regressor as rg
from .adapted_bodies import (
    DEFAULT_ADAPT_GAIN,
    DEFAULT_PAYLOAD_GAIN,
    METRIC_LENGTH,
    AdaptedBody,
    adapted_bodies,
    reduced_samples,
)
from .cascade import virtual_control_floats
from .controller import ControlOutput, MotionForceController, kernel_frame, refuse_u1d, step_log
from .references import U1_MIN

__all__ = ["AdaptiveController", "AdaptiveOutput", "AdaptedBody", "adapted_bodies", "equivalent_parameters",
           "DEFAULT_ADAPT_GAIN", "DEFAULT_PAYLOAD_GAIN", "DEFAULT_SCHEDULE_M", "DEFAULT_INTEGRAL_BAND",
           "DEFAULT_INTEGRAL_GAIN", "DEFAULT_LEAK", "DEFAULT_COMPOSITE", "DEFAULT_DISSIPATION_GAIN",
           "DEFAULT_DISSIPATION_RATE", "ADAPT_LAWS", "GAIN_PERIOD_S"]

#: The gain schedule's y0 (m): rho = max over the past of 1 / (1 + (max |y_i| / y0)^2).
DEFAULT_SCHEDULE_M = 0.02
#: sigma-modification (1/s): theta_hat' gains -leak (theta_hat - theta_0); bounds the drift of the directions the
#: motion does not excite (sensor noise).
DEFAULT_LEAK = 0.01
#: Rate (1/s) of the composite energy term: learns what the motion excites without the feedback's attenuation.
DEFAULT_COMPOSITE = 10.0
#: Weight G of the dissipated power in the composite term's normaliser n^2 = nu + F Gamma F^T + G T^2: an energy
#: error while the motion excites the parameters (F Gamma F^T >> G T^2) goes to them, a persistent one while it
#: excites nothing (F -> 0: a steady turn on dissipating contacts) to the dissipated power, instead of a parameter
#: pushed along a vanishing F. 0: no dissipation estimate (a lossless plant assumed).
DEFAULT_DISSIPATION_GAIN = 0.3
#: Rate (1/s) at which the dissipated power's estimate follows a persistent energy error while the motion excites
#: nothing: slower than the parameters' (the composite rate), so that the oscillating errors of an exciting motion
#: are not rectified into it (it is projected onto d >= 0).
DEFAULT_DISSIPATION_RATE = 1.0
#: The integral states start once max |y_i| is first below this (m or rad), and stay frozen on saturated steps.
DEFAULT_INTEGRAL_BAND = 0.05
#: KI (1/s) of the ``paper-integral`` law when none is given.
DEFAULT_INTEGRAL_GAIN = 0.75
#: The adaptive laws: "nominal-gain" (the paper's law plus Y_r (theta_hat - theta_0)) and "ce" (the paper's law on
#: the estimated model, one more regressor call).
ADAPT_LAWS = ("nominal-gain", "ce")
#: The control period (s) the adaptation gains are given for: over a longer period h the update is scaled by
#: (GAIN_PERIOD_S / h)^2, which keeps the adaptation loop's bandwidth (~ sqrt(gamma)) a fixed fraction of the rate.
GAIN_PERIOD_S = 1e-3
_INV_SQRT8 = 1.0 / math.sqrt(8.0)
#: The composite term's normaliser's floor (J^2 Gamma units): keeps the gradient finite before any motion.
COMPOSITE_NU = 1e-9
# the pinocchio Data buffers the step writes into (one per concurrent algorithm call)
_DATA = ("_data", "_d1", "_d2", "_d3", "_dke", "_dpe")


@dataclass
class AdaptiveOutput(ControlOutput):
    """:class:`ControlOutput` plus the estimate this step used (p,), the integral states (2,) and rho."""

    theta_hat: np.ndarray | None = None
    integral: np.ndarray | None = None
    rho: float = 1.0


def _root_is_planar(robot) -> bool:
    return robot.model.joints[robot.root_joint_id].shortname() == "JointModelPlanar"


class AdaptiveController:
    """The paper's law with adaptation and/or integral action; ``step(t, q, v)`` like the paper's.

    Parameters
    ----------
    paper : MotionForceController
        The paper's law (robot, reference, gains, actuators, torque limits, free-joint target). Needs the constant
        structure on a planar root without a force reference (the shipped differential drives, tiago).
    adapt : sequence of str or None
        Bodies to adapt (:func:`adapted_bodies`); None or empty: no adaptation.
    adapt_gain : float, dict or None
        gamma (see :func:`adapted_bodies`).
    payload_point : (float, float, float)
        m, where a ``payload@LINK`` mass sits in LINK's frame.
    law : {"nominal-gain", "ce"}
        nominal-gain: Bbar tau = P(theta_0) + Y_r (theta_hat - theta_0) (zero gains: the paper's law exactly);
        ce: the paper's law on the estimated model (one more regressor call; stiffer on light distal links).
    schedule : float or None
        y0 (m) of the gain schedule rho(t); None: rho = 1.
    leak : float
        sigma-modification, 1/s: theta_hat' gains -leak (theta_hat - theta_0) (bounds drift under noise; 0: off).
    composite : float
        Rate (1/s) of the energy prediction-error term (learns what the motion excites, without the feedback's
        attenuation; 0: off).
    composite_window : float
        s, the energy balance's leaky window.
    dissipation_gain : float
        Weight of the power the plant dissipates beyond the model, estimated (>= 0) by the composite term beside the
        parameters (:data:`DEFAULT_DISSIPATION_GAIN`); 0: none (a lossless plant assumed).
    dissipation_rate : float
        1/s, how fast that estimate follows a persistent energy error (:data:`DEFAULT_DISSIPATION_RATE`).
    integral : float or None
        KI (1/s) of integral action on the chained error; None: off.
    integral_band : float
        The integral states start once max |y_i| is first below this.

    Raises
    ------
    OptionError
        A law the adaptive step cannot take (another structure, root or chained form), an unknown ``law``,
        nothing to do (no body and no integral), or as :func:`adapted_bodies`.
    GainError
        A gain, rate or band that is not a finite number (>= 0; the band and y0 > 0).
    """

    def __init__(self, paper: MotionForceController, adapt=("chassis",), *, adapt_gain=None,
                 payload_point=(0.0, 0.0, 0.0), law: str = "nominal-gain", schedule: float | None = DEFAULT_SCHEDULE_M,
                 leak: float = DEFAULT_LEAK, composite: float = DEFAULT_COMPOSITE, composite_window: float = 1.0,
                 dissipation_gain: float = DEFAULT_DISSIPATION_GAIN,
                 dissipation_rate: float = DEFAULT_DISSIPATION_RATE, integral: float | None = None,
                 integral_band: float = DEFAULT_INTEGRAL_BAND):
        plan = paper.plan
        robot = paper.robot
        why = None
        if plan.P is None or plan.R is None or plan.K is None or not plan.body or not _root_is_planar(robot):
            why = "its structure is not constant on a planar root (a steered vehicle, an x-y-yaw root, world axes)"
        elif type(paper.transform) not in (Heading, XAligned):
            why = f"its chained form is {paper.transform.name}; the adaptive step has heading and x-aligned"
        elif paper.force_reference is not None:
            why = "it has a force reference lambda_d"
        if why is not None:
            raise OptionError(f"the adaptive law cannot be built on this paper controller: {why}",
                              option="controller", value="paper-adaptive")
        if law not in ADAPT_LAWS:
            raise OptionError(f"unknown adaptive law {law!r}; known: {', '.join(ADAPT_LAWS)}", option="adapt_law",
                              value=law, known=ADAPT_LAWS)
        for name, value, unit in (("adapt_leak", leak, "1/s"), ("adapt_composite", composite, "1/s"),
                                  ("adapt_dissipation", dissipation_gain, "its weight"),
                                  ("dissipation_rate", dissipation_rate, "1/s")):
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0.0):
                raise GainError(f"{name} must be a finite number >= 0 ({unit}), got {value!r}", gain=name, value=value)
        for name, value in (("adapt_schedule", schedule), ("integral_band", integral_band)):
            if value is not None and not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise GainError(f"{name} must be a positive finite number (m), got {value!r}", gain=name, value=value)
        if not (isinstance(composite_window, int | float) and math.isfinite(composite_window) and composite_window > 0):
            raise GainError(f"composite_window must be a positive number of seconds, got {composite_window!r}",
                            gain="composite_window", value=composite_window)
        if integral is not None and not (isinstance(integral, int | float) and not isinstance(integral, bool)
                                         and math.isfinite(integral) and integral >= 0):
            raise GainError(f"the integral gain KI must be a finite number >= 0 (1/s), got {integral!r}",
                            gain="integral", value=integral)
        self.bodies = [] if not adapt else adapted_bodies(robot, adapt, adapt_gain, payload_point)
        if not self.bodies and integral is None:
            raise OptionError("the adaptive controller has nothing to do: give bodies to adapt or an integral gain",
                              option="adapt", value=adapt)
        self.paper = paper
        self.robot, self.reference, self.transform = robot, paper.reference, paper.transform
        self.B, self.actuator_names, self.limits = paper.B, paper.actuator_names, paper.limits
        self.torque_bound = paper.torque_bound
        self.nf, self.gains, self.Kz, self.Kq = paper.nf, paper.gains, paper.Kz, paper.Kq
        self.hold_position = None if paper.hold_position is None else paper.hold_position.copy()
        self.law, self.schedule, self.leak = law, schedule, float(leak)
        self.composite, self.composite_window = float(composite), float(composite_window)
        self.dissipation_gain, self.dissipation_rate = float(dissipation_gain), float(dissipation_rate)
        self.integral = None if integral is None else float(integral)
        self.integral_band = float(integral_band)
        self.payload_point = tuple(float(c) for c in payload_point)
        self.plan = plan
        model = robot.model
        self._model = model
        self._make_data()
        self._anchored = bool(self.reference.anchor_times)
        self._state_floats = robot.vehicle.state_floats
        self._kz1, self._kz2 = (float(k) for k in plan.Kz[:2])
        self._heading = type(self.transform) is Heading
        self._RT = np.ascontiguousarray(plan.R.T)
        self._bounds = None if plan.bounds is None else np.asarray(plan.bounds, dtype=float)
        self._no_lam_d = np.full(robot.m, np.nan)
        self._no_lam_d.flags.writeable = False
        rj = model.joints[robot.root_joint_id]
        self._root_row = int(rj.idx_v)
        # the adapted parameters: theta (p,), E (10 (njoints - 1), p) embeds their change in every body's columns
        p = sum(b.map.shape[1] for b in self.bodies)
        self.parameter_names = tuple(n for b in self.bodies for n in b.names)
        self.parameter_units = tuple(u for b in self.bodies for u in b.units)
        self.fixed_parameters = tuple(n for b in self.bodies for n in b.fixed)
        self.theta0 = np.concatenate([b.theta0 for b in self.bodies]) if self.bodies else np.zeros(0)
        self.theta_hat = self.theta0.copy()
        self._gamma = np.concatenate([b.gamma for b in self.bodies]) if self.bodies else np.zeros(0)
        E = np.zeros((10 * (model.njoints - 1), p))
        o = 0
        for b in self.bodies:
            E[rg.joint_columns(b.joint), o:o + b.map.shape[1]] += b.map
            o += b.map.shape[1]
        #: (10 (njoints - 1), p): the adapted parameters' change in every joint body's regressor columns.
        self.embedding = E
        self._ET = np.ascontiguousarray(E.T)
        self._delta = np.zeros(E.shape[0])
        self._proj = []
        o = 0
        for b in self.bodies:
            r = b.map.shape[1]
            lim = None
            if b.projection == "planar-cone":
                m0, hx0, hy0, i0 = b.theta0
                lim = (float(0.1 * m0), float(0.1 * (i0 - (hx0 * hx0 + hy0 * hy0) / m0)))  # floats: the fast path
            elif b.projection == "pseudo-inertia":
                S = np.diag([1.0 / METRIC_LENGTH] * 3 + [1.0])
                lim = 1e-3 * float(np.linalg.eigvalsh(S @ rg.pseudo_inertia(b.base) @ S)[0])
            self._proj.append((b, slice(o, o + r), lim))
            o += r
        #: How many updates the projection moved.
        self.projections = 0
        self._float_path = all(b.projection in ("planar-cone", "nonnegative") for b in self.bodies)
        # the float path's checks: (first index, m_min, I_min) of each planar cone, the index of each payload mass
        self._cones = [(sl.start, *lim) for b, sl, lim in self._proj if b.projection == "planar-cone"]
        self._masses = [sl.start for b, sl, _ in self._proj if b.projection == "nonnegative"]
        self.rho = 1.0 if schedule is None else 0.0
        self._pi0 = rg.model_parameters(model)
        # the energy balance's state: the leaky sums F (energy regressors' changes), W (actuators' work), T (time),
        # the dissipated power's estimate d_hat (W) and its rate, the previous step's (t, q, regressor, tau)
        self._F = np.zeros(E.shape[0])
        self._W = self._T = self._d_hat = self._d_rate = 0.0
        self._prev = None
        # integral action: Sigma2's polynomial p(s) (s + kappa), Sigma1 (s + k1)(s + KI); the ADDED weights only
        self._xi = (0.0, 0.0)
        self._ki_on = False
        self.integral_started = None
        if self.integral is not None:
            n = self.transform.n
            kappa = self.integral / abs(float(self.reference.evaluate(0.0)[1][0]))
            c = [1.0] + [float(ci) for ci in self.gains.c]
            sg = plan.sigma
            self._dcw = [kappa * c[j - 2] * sg**j for j in range(2, n + 1)]
            self._cI = kappa * c[n - 1] * sg ** (n + 1)
        self._t_last = None
        self._pending_theta = None
        self._pending_xi = None
        self._dtheta = np.zeros(p)
        self._init_kernel()

    def _init_kernel(self) -> None:
        """The compiled step (the paper's kernel with the adaptive terms) where the paper's step is compiled and the
        law is nominal-gain; else None (the Python step)."""
        self._kernel = None
        if self.paper.kernel != "compiled" or self.law != "nominal-gain":
            return
        try:
            k = compiled_control.control_kernel(self.paper)
        except OptionError:
            return
        if not hasattr(k, "step_adaptive"):  # a kernel built before the adaptive step
            return
        if self.bodies:
            k.set_adaptive(np.asarray(self.embedding, dtype=float))
            k.set_update(np.asarray(self._gamma, dtype=float), self.leak,
                         0.0 if self.schedule is None else float(self.schedule))
            if self.composite:
                k.set_composite(np.asarray(self._pi0, dtype=float), np.ascontiguousarray(self.B.T, dtype=float),
                                self.composite, self.composite_window, COMPOSITE_NU, self.dissipation_gain,
                                self.dissipation_rate)
                if self._prev is not None:  # a copy made mid-run: the energy balance's state goes on
                    pt, pq, pk, ptau = self._prev
                    k.set_composite_state(self._F, self._W, self._T, self._d_hat, self._d_rate, pt, pq, pk, ptau)
        if self.integral is not None:
            k.set_integral(self.integral, self._dcw[0], self._dcw[1], self._cI)
        if self.plan.frame is not None:
            k.set_frame(*self.plan.frame)
        r, m = self.plan.r, self.plan.m
        g0, p = r + m + 3 * self.transform.n + 3 * self.plan.k, len(self.theta0)
        self._g_slice, self._pend_slice = slice(g0, g0 + p), slice(g0 + p, g0 + 2 * p)
        self._kernel_views = (slice(0, r), slice(r, r + m)) + tuple(
            slice(r + m + v.start, r + m + v.stop) for v in self.plan.views)
        self._kernel_frame = self._kernel_hold = self._kernel_target = None
        self._kernel = k

    def _make_data(self) -> None:
        m = self._model
        self._data, self._d1, self._d2, self._d3 = m.createData(), m.createData(), m.createData(), m.createData()
        self._dke, self._dpe = m.createData(), m.createData()

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_kernel"] = None  # a C++ object: rebuilt from the rest
        for name in _DATA:  # pinocchio's Data loses its regressor buffers through pickle: made anew on load
            del state[name]
        if self._kernel is not None and self.composite and self.bodies:  # the energy balance's state it holds
            F, W, T, d_hat, d_rate, pt, pq, pk, ptau = self._kernel.composite_state()
            state.update(_F=np.array(F), _W=W, _T=T, _d_hat=d_hat, _d_rate=d_rate,
                         _prev=None if not math.isfinite(pt) else (pt, np.array(pq), np.array(pk), np.array(ptau)))
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._make_data()
        self._init_kernel()

    @property
    def name(self) -> str:
        """"paper-adaptive" where bodies are adapted, "paper-integral" for integral action alone."""
        return "paper-adaptive" if self.bodies else "paper-integral"

    @property
    def kernel(self) -> str:
        """"compiled" where the step takes the compiled kernel (as the paper's: its kernel plus the adaptive terms,
        nominal-gain law), else "python"."""
        return "python" if self._kernel is None else "compiled"

    def joint_reference(self, t: float, q_template: np.ndarray | None = None):
        """(q_d, q_d', q_d'') of the free joints at t (the paper's target and this law's hold position)."""
        hold = self.hold_position
        if hold is None and q_template is not None and self.nf:
            hold = self.robot.free_positions(np.asarray(q_template, dtype=float))
        return self.paper.joint_target(t, self.nf, hold)

    # ------------------------------------------------------------------ state updates
    def _advance(self, t: float) -> None:
        """Euler step of theta_hat and the integral states from the last committed step to t (once per new t)."""
        if self._t_last is not None and t > self._t_last:
            h = t - self._t_last
            pend = self._pending_theta
            if pend is not None:
                if h > GAIN_PERIOD_S * (1.0 + 1e-9):  # a slower controller: the same bandwidth relative to its rate
                    h = h * (GAIN_PERIOD_S / h) ** 2
                th = self.theta_hat + h * pend
                if not (self._float_path and self._inside(th.tolist())):
                    th = self._project(th)
                self.theta_hat = th
                self._dtheta = th - self.theta0
                self._delta = None  # the full-column change, made when the Python step or the energy term needs it
            if self._pending_xi is not None:
                p0, p1 = self._pending_xi
                h = t - self._t_last
                self._xi = (self._xi[0] + h * p0, self._xi[1] + h * p1)
        if self._t_last is None or t > self._t_last:
            self._t_last = t
            self._pending_theta = self._pending_xi = None

    def _delta_full(self) -> np.ndarray:
        if self._delta is None:
            self._delta = self.embedding.dot(self._dtheta)
        return self._delta

    def _inside(self, th: list) -> bool:
        """Whether every body's estimate (floats) is inside its set, for the planar cones and payload masses (the
        common case: no projection to make)."""
        for i, m_min, i_min in self._cones:
            m, hx, hy, izz = th[i:i + 4]
            if not (m >= m_min and izz >= i_min and (m - m_min) * (izz - i_min) >= hx * hx + hy * hy):
                return False
        for i in self._masses:
            if th[i] < 0.0:
                return False
        return True

    def _project(self, th: np.ndarray) -> np.ndarray:
        """Each body's estimate onto its physical set (exact in the Gamma^-1 metric for the cone and the mass)."""
        for b, sl, lim in self._proj:
            seg = th[sl]
            if b.projection == "planar-cone":
                m, hx, hy, izz = seg.tolist()
                m_min, i_min = lim
                if m >= m_min and izz >= i_min and (m - m_min) * (izz - i_min) >= hx * hx + hy * hy:
                    continue
                new, _ = rg.project_planar_cone(seg, METRIC_LENGTH, m_min, i_min)
            elif b.projection == "nonnegative":
                if seg[0] >= 0.0:
                    continue
                new = np.zeros(1)
            else:
                pi = b.base + b.map @ (seg - b.theta0)
                pi2, moved = rg.project_pseudo_inertia(pi, METRIC_LENGTH, lim)
                if not moved:
                    continue
                new = b.theta0 + np.linalg.lstsq(b.map, pi2 - b.base, rcond=None)[0]
            th = th.copy()
            th[sl] = new
            self.projections += 1
        return th

    # ------------------------------------------------------------------ the step
    def step(self, t: float, q: np.ndarray, v: np.ndarray) -> AdaptiveOutput:
        """One control step at t (s); advances the estimate and the integral states (raises as the paper's)."""
        return self._step(t, q, v, True)

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """tau at (t, q, v) without advancing any state (RK4 stages)."""
        return self._step(t, q, v, False).tau

    def _step(self, t, q, v, commit: bool) -> AdaptiveOutput:
        if commit:
            self._advance(t)
        if self._kernel is not None:
            out = self._compiled_step(t, q, v, commit)
            if out is not None:
                return out
        plan, tr = self.plan, self.transform
        qv, s, (x_d, (u1d, u2d), ud_dot) = self.paper.chained_state(t, q, v)  # the paper's checks and frame
        robot, nf = self.robot, plan.nf
        nu = plan.P.dot(v)
        nul = nu[:2].tolist() if nf else nu.tolist()
        x, u1, u2 = tr.chained_floats(s, nul[0], nul[1])
        y = list(map(_sub, x, x_d))
        ac = tr.angle_coordinate
        if ac is not None:
            y[ac] = wrap_angle(y[ac])
        uc1, uc2, ucd1, ucd2 = virtual_control_floats(plan.k1, plan.sigma, plan.weights, x, y, u1, u2, u1d, u2d,
                                                      ud_dot[0], ud_dot[1])
        ki = self.integral
        xi_dot = None
        if ki is not None:
            # Sigma1 a PI on zeta1 (poles -k1, -KI), Sigma2 one more chained integrator eta' = u1d y_n
            xi1, eta = self._xi
            x3d = x_d[2]
            zeta1 = y[0] + y[1] / x3d if self._heading and abs(x3d) > 1e-2 else y[0]
            du1 = u1 - u1d
            k1 = plan.k1
            uc1 += -ki * y[0] - k1 * ki * xi1
            ucd1 += -ki * du1 - k1 * ki * zeta1
            dcw, cI = self._dcw, self._cI
            S = dcw[0] * y[1] + dcw[1] * y[2] + cI * eta
            S_dot = dcw[0] * (u2 - u2d) + dcw[1] * (u1d * y[1] + x[1] * du1) + cI * (u1d * y[2])
            a_ = abs(u1d)
            uc2 += -a_ * S
            ucd2 += -plan.sigma * ud_dot[0] * S - a_ * S_dot
            if not self._ki_on and max(map(abs, y)) < self.integral_band:
                self._ki_on = True
                if commit:
                    self.integral_started = float(t)
            xi_dot = (zeta1, u1d * y[2]) if self._ki_on else (0.0, 0.0)
        z1, z2 = u1 - uc1, u2 - uc2
        nu_dot = np.zeros(plan.k)
        nu_dot[0], nu_dot[1] = tr.nu_dot_floats(s, u1, u2, ucd1 - self._kz1 * z1, ucd2 - self._kz2 * z2)
        if nf:
            qf, qfd = robot.free_positions(q), nu[2:]
            if self.hold_position is None:
                self.hold_position = qf.copy()
            q_d, qd_d, qdd_d = self.paper.joint_target(t, nf, self.hold_position)
            uc_f, z_f = plan.free_joint_law(qf, qfd, q_d, qd_d, qdd_d, nu_dot)
            flat = step_log(x, y, u1, u2, uc1, uc2, z1, z2, x_d, qfd, uc_f, z_f)
        else:
            flat = step_log(x, y, u1, u2, uc1, uc2, z1, z2, x_d)
        a_des = plan.R.dot(nu_dot)
        model = self._model
        w = pin.rnea(model, self._data, q, v, a_des)
        pend = None
        if self.bodies:
            # Slotine-Li reference: nu_r = Omega1 u_c, nu_r' = Omega1 u_c' + Omega1'(u) u_c; then with R (one
            # product): v_r, a_r, s = R (nu - nu_r) and the two regressor velocities, v on the rolling manifold
            if self._heading:
                c, sn = math.cos(s[2]), math.sin(s[2])
                x2, x3 = s[0] * c + s[1] * sn, s[0] * sn - s[1] * c
                r0, r1 = x3 * uc1 + uc2, uc1
                rd0, rd1 = x3 * ucd1 + ucd2 + x2 * u1 * uc1, ucd1
            else:
                c, sn = math.cos(s[2]), math.sin(s[2])
                c2 = c * c
                om = u2 * c2
                r0, r1 = uc1 / c, uc2 * c2
                rd0, rd1 = ucd1 / c + sn / c2 * om * uc1, ucd2 * c2 - 2.0 * c * sn * om * uc2
            M5 = np.empty((5, plan.k))
            M5[0, 0], M5[0, 1], M5[1, 0], M5[1, 1] = r0, r1, rd0, rd1
            if nf:
                M5[0, 2:] = uc_f
                M5[1, 2:] = qdd_d - plan.Kq * (qfd - qd_d)
            M5[2] = nu - M5[0]
            M5[3] = (nu + M5[0]) * _INV_SQRT8
            M5[4] = M5[2] * 0.5
            v_r, a_star, sv, vp, vm = M5.dot(self._RT)
            i0 = self._root_row
            vx, vy, om_ = (sv[i0:i0 + 3] + v_r[i0:i0 + 3]).tolist()
            wx, wy, ww = v_r[i0:i0 + 3].tolist()
            a_star[i0] += 0.5 * (vy * ww - om_ * wy)
            a_star[i0 + 1] += 0.5 * (om_ * wx - vx * ww)
            Y1 = pin.computeJointTorqueRegressor(model, self._d1, q, vp, a_star)
            Y2 = pin.computeJointTorqueRegressor(model, self._d2, q, vm, a_star)
            Ysl = 2.0 * Y1 - Y2
            if self.law == "nominal-gain":
                w = w + Ysl.dot(self._delta_full())
            else:
                w = w + pin.computeJointTorqueRegressor(model, self._d3, q, v, a_des).dot(self._delta_full())
            g = self._ET.dot(sv.dot(Ysl))
            if commit and self.schedule is not None:
                ey = max(map(abs, y)) / self.schedule
                r_new = 1.0 / (1.0 + ey * ey)
                if r_new > self.rho:
                    self.rho = r_new
            pend = (-self.rho) * (self._gamma * g)
            if self.leak:
                pend = pend - self.leak * (self.theta_hat - self.theta0)
        tl = plan.K.dot(w)
        r = plan.r
        tau, lam = tl[:r], tl[r:]
        saturated = False
        if self._bounds is not None:
            for ti, bi in zip(tau.tolist(), plan.bounds):
                if abs(ti) > bi:
                    tau = np.clip(tau, -self._bounds, self._bounds)
                    lam = constrained_forward_dynamics(model, self._data, q, v, self.B @ tau,
                                                       robot.constraint_jacobian(q), robot.constraint_drift(q, v))[1]
                    saturated = True
                    break
        theta_used = self.theta_hat
        if commit and self._t_last == t:
            gc = self._composite_term(t, q, v, tau) if self.bodies and self.composite else None
            if pend is not None and not saturated:  # saturated: the applied tau is not the law's
                self._pending_theta = pend if gc is None else pend - gc
            elif gc is not None:
                self._pending_theta = -gc
            if xi_dot is not None and not saturated:
                self._pending_xi = xi_dot
        sx, sy, su, suc, sz, sxd = plan.views
        return AdaptiveOutput(tau, lam, self._no_lam_d, flat[sx], flat[sxd], flat[sy], flat[su], flat[suc], flat[sz],
                              saturated, theta_used, None if ki is None else np.array(self._xi), self.rho)

    def _compiled_step(self, t, q, v, commit: bool) -> AdaptiveOutput | None:
        """The step by the kernel, or None where the Python step decides (a refusal, a saturated torque)."""
        k, plan = self._kernel, self.plan
        try:
            x_d, (u1d, u2d), ud_dot = self.reference.evaluate_floats(t)
        except Exception:
            return None
        if self._anchored:
            self._kernel_frame = kernel_frame(k, self.reference.frame_at(t), self._kernel_frame)
        xi1, eta = self._xi
        dth = self._dtheta
        committing = commit and self._t_last == t
        ct = t if committing else math.nan  # the kernel advances the energy balance and rho on committed steps
        rho = self.rho
        hold = None
        if self.nf:
            jt = self.paper.joint_target
            hold = self.hold_position
            if hold is None:
                hold = self.robot.free_positions(q).copy()
            if jt.fn is not None:
                try:
                    target = jt.fn(t)
                except Exception:
                    return None
                out = k.step_adaptive_target(q, v, u1d, u2d, ud_dot[0], ud_dot[1], dth, xi1, eta, rho, ct, *target,
                                              *x_d)
            else:
                if self._kernel_hold is not hold or self._kernel_target is not jt:
                    k.set_hold(hold if jt.hold is None else jt.hold)
                    self._kernel_hold, self._kernel_target = hold, jt
                out = k.step_adaptive(q, v, u1d, u2d, ud_dot[0], ud_dot[1], dth, xi1, eta, rho, ct, *x_d)
        else:
            out = k.step_adaptive(q, v, u1d, u2d, ud_dot[0], ud_dot[1], dth, xi1, eta, rho, ct, *x_d)
        if out is None:
            return None
        if not plan.sigma * u1d >= U1_MIN:
            refuse_u1d(t, u1d, plan.sigma, self.transform)
        if self.nf and self.hold_position is None:
            self.hold_position = hold
        st, sl, sx, sy, su, suc, sz, sxd = self._kernel_views
        tau = out[st]
        if committing:
            if self.integral is not None:
                y = out[sy].tolist()
                if not self._ki_on and max(abs(y[0]), abs(y[1]), abs(y[2])) < self.integral_band:
                    self._ki_on = True
                    self.integral_started = float(t)
                if self._ki_on:
                    x3d = x_d[2]
                    zeta1 = y[0] + y[1] / x3d if self._heading and abs(x3d) > 1e-2 else y[0]
                    self._pending_xi = (zeta1, u1d * y[2])
                else:
                    self._pending_xi = (0.0, 0.0)
            if self.bodies:  # the kernel's update: rho, then -rho Gamma g - leak (theta_hat - theta_0) - composite
                self.rho = float(out[-1])
                self._pending_theta = out[self._pend_slice]
        return AdaptiveOutput(tau, out[sl], self._no_lam_d, out[sx], out[sxd], out[sy], out[su], out[suc], out[sz],
                              False, self.theta_hat, None if self.integral is None else np.array(self._xi), self.rho)

    def _composite_term(self, t, q, v, tau) -> np.ndarray:
        """Gamma F^T e c / (nu + F Gamma F^T + gamma_d T^2): the energy balance's prediction error
        e = F theta_hat + T d_hat - W over a leaky window, d_hat (>= 0) the dissipated power, estimated with it
        (docs/adaptive.md, "The composite energy term"). Advances that state (t: a committed step's)."""
        if self._kernel is not None:  # the kernel holds the state (its fused step or this, on a Python step)
            return self._kernel.composite(t, q, v, tau, self._dtheta)
        model = self._model
        K = pin.computeKineticEnergyRegressor(model, self._dke, q, v) + pin.computePotentialEnergyRegressor(
            model, self._dpe, q)
        prev = self._prev
        if prev is not None and t > prev[0]:
            h = t - prev[0]
            a = math.exp(-h / self.composite_window)
            self._F = a * self._F + (K - prev[2])
            self._W = a * self._W + prev[3].dot(self.B.T @ pin.difference(model, prev[1], q))
            self._T = a * self._T + h
            self._d_hat = max(0.0, self._d_hat + h * self._d_rate)
        self._prev = (t, q.copy(), np.array(K), tau.copy())
        Fa = self._ET.dot(self._F)
        T, gd = self._T, self.dissipation_gain
        e = self._F.dot(self._pi0) + Fa.dot(self._dtheta) + T * self._d_hat - self._W
        GF = self._gamma * Fa
        n2 = COMPOSITE_NU + Fa.dot(GF) + gd * T * T
        k = self.composite * e / n2
        self._d_rate = -self.dissipation_rate * gd * T * e / n2
        return GF * k

    @property
    def dissipation(self) -> float:
        """The composite term's estimate of the power the plant dissipates beyond the model (W; 0 without it)."""
        if self._kernel is not None and self.composite and self.bodies:
            return float(self._kernel.composite_state()[3])
        return float(self._d_hat)

    # ------------------------------------------------------------------ logs and summary
    def log_arrays(self, outputs) -> dict:
        """theta_hat (steps, p), adapt_rho (steps,) and integral_state (steps, 2) from the steps' outputs."""
        out = {}
        if self.bodies:
            out["theta_hat"] = np.array([o.theta_hat for o in outputs]).reshape(len(outputs), -1)
            out["adapt_rho"] = np.array([o.rho for o in outputs])
        if self.integral is not None:
            out["integral_state"] = np.array([o.integral for o in outputs]).reshape(len(outputs), 2)
        return out

    def summary_fields(self, plant_robot=None) -> dict:
        """The law's options and, adapted, the estimates against the identifiable and the plant's values."""
        out = {"integral_gain_per_s": self.integral}
        if self.integral is not None:
            out["integral_band"] = self.integral_band
            out["integral_started_s"] = self.integral_started
        if not self.bodies:
            return out
        out.update({
            "adapt_law": self.law, "adapted_bodies": [b.name for b in self.bodies],
            "theta_hat_names": list(self.parameter_names), "theta_hat_units": list(self.parameter_units),
            "fixed_parameters": list(self.fixed_parameters),
            "adapt_gain": {b.name: b.gain for b in self.bodies},
            "adapt_schedule_m": self.schedule, "adapt_leak_per_s": self.leak, "adapt_composite_per_s": self.composite,
            "adapt_dissipation_gain": self.dissipation_gain if self.composite else None,
            "dissipation_estimate_W": self.dissipation if self.composite else None,
            "theta_hat_initial": self.theta0.tolist(), "theta_hat_final": self.theta_hat.tolist(),
            "projections": int(self.projections)})
        if plant_robot is not None:
            plant, ident = equivalent_parameters(self, plant_robot)
            out["theta_plant"] = plant.tolist()
            out["theta_identifiable"] = ident.tolist()
            out["theta_error_vs_plant"] = (self.theta_hat - plant).tolist()
            out["theta_error_vs_identifiable"] = (self.theta_hat - ident).tolist()
        return out


def equivalent_parameters(law: AdaptiveController, plant_robot, samples: int = 60) -> tuple[np.ndarray, np.ndarray]:
    """(the plant's own values, the identifiable values) of the law's adapted parameters, each (p,).

    The plant's own: its joint bodies' parameters read in the adapted directions (a payload: the added mass by least
    squares). The identifiable: the theta for which the nominal model with these parameters reproduces the plant's
    reduced dynamics R^T rnea best, by least squares over random states; where the plant differs from the model
    only in the adapted bodies' identifiable directions, the two agree. They differ where the plant also changed
    bodies that are not adapted (a mass scale changes the wheels too): docs/adaptive.md ("What the estimate
    converges to").
    """
    robot, model = law.robot, law.robot.model
    pm = plant_robot.model
    own = []
    for b in law.bodies:
        d = pm.inertias[b.joint].toDynamicParameters() - b.base
        own.append(b.theta0 + np.linalg.lstsq(b.map, d, rcond=None)[0])
    own = np.concatenate(own)
    states = reduced_samples(robot, samples, seed=1)
    R = robot.vehicle.constant_null_space
    dn, dp, dY = model.createData(), pm.createData(), model.createData()
    A, rhs = [], []
    for q, v, a in states:
        Y = np.asarray(pin.computeJointTorqueRegressor(model, dY, q, v, a))
        A.append(R.T @ Y @ law.embedding)
        rhs.append(R.T @ (pin.rnea(pm, dp, q, v, a) - pin.rnea(model, dn, q, v, a)))
    delta = np.linalg.lstsq(np.vstack(A), np.concatenate(rhs), rcond=None)[0]
    return own, law.theta0 + delta
