"""The ideal plant: KKT forward dynamics of (1)-(2) with Baumgarte, RK4 on the Lie group (docs/simulation.md)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from ..errors import OptionError, SimulationError
from ..linalg import solve_general
from ..model.dynamics import (
    HAS_CPP_KKT,
    constrained_acceleration_cpp,
    constrained_forward_dynamics,
    constrained_forward_dynamics_cpp,
)
from .compiled_step import constant_jacobian_rk4, steered_rk4
from .plant import Plant

__all__ = ["ConstrainedPlant"]


class ConstrainedPlant(Plant):
    """The robot as the simulator sees it: (q, v, tau) -> (a, lambda).

    Parameters
    ----------
    robot : Robot
    B : ndarray, shape (nv, r)
        Actuation matrix.
    baumgarte : float
        k_b in 1/s: J v decays as exp(-k_b t) if it ever leaves zero; a holonomic row (an Ackermann linkage
        h(q) = 0) also gets the position term k_b^2 / 4 h, so that h'' + k_b h' + k_b^2 h / 4 = 0 (critically
        damped at k_b / 2).
    kkt : {"auto", "cpp", "python"}
        The KKT solver: Pinocchio's C++ ``forwardDynamics`` (about 4x faster on the diffdrive, 1.5x on
        tiago), or our own checked Schur-complement solve. ``"auto"``: C++ where the robot's rolling
        rows are proven independent once (every wheel on the base: J = J_body T^T with J_body constant,
        its rank checked here; one steering joint: over the whole steering range), the checked Python
        solve otherwise and where the installed Pinocchio lacks the overload. ``"cpp"`` on steered wheels (one steering
        joint) first proves the rows independent over the whole steering range (:meth:`steering_rank_bound`).
    rk4 : {"auto", "compiled", "python"}
        The held-torque RK4 step of a constant J with the C++ solve: the compiled one
        (:mod:`~nonholo_pin.sim.compiled_step`, about 4x faster a step on the diffdrive, the same step to
        rounding) or :meth:`_rk4_constant`. ``"auto"``: compiled where it is installed and rebuilds the model's
        joints; ``"compiled"`` raises where it cannot be used (the message says why). :attr:`rk4` tells which
        is used. The compiled step copies the model when the plant is made: make a new plant after changing
        ``robot.model``.

    Notes
    -----
    Hot path (:meth:`step` with the torque held). B tau is formed once per step; the KKT solve takes J and
    gamma from the structure (constant J: gamma = (k_b J) v; one steering joint: J and its drift as sums
    over the steering basis, :class:`~nonholo_pin.model.vehicles.SteeringExpansion`); the C++ solve reads
    D and h from ``crba`` and ``nonLinearEffects`` instead of ``computeAllTerms``
    (:func:`~nonholo_pin.model.dynamics.constrained_acceleration_cpp`); the planar root's Jr(delta)^-1 is
    its closed form (:meth:`~nonholo_pin.model.roots.RootCoordinates.base_tangent_rate`); and the RK4
    combination uses v_2 + v_3 = 2 v + dt (a_1 + a_2) / 2, v_4 = v + dt a_3, i.e.

        delta = dt v + dt^2 / 6 (a_1 + a_2 + a_3)   (the root block: dt / 6 (k_1 + 2 k_2 + 2 k_3 + k_4)),
        v+ = v + dt / 6 (a_1 + 2 a_2 + 2 a_3 + a_4),

    the same RK4 step, rounded differently; with a constant J and the C++ solve the stages call Pinocchio
    inline (:meth:`_rk4_constant`, the same operations in the same order), or, where it is installed, all of
    :meth:`_rk4_constant` is one compiled call (``rk4``; the same step to rounding, about 1e-14).
    :meth:`rk4_step_reference` is the textbook form (:meth:`acceleration` and ``pin.dIntegrate`` at every stage),
    the oracle the tests compare with.
    """

    def __init__(self, robot, B: np.ndarray, baumgarte: float = 10.0, kkt: str = "auto", rk4: str = "auto"):
        if not np.isfinite(baumgarte) or baumgarte < 0:
            raise SimulationError(f"baumgarte gain must be >= 0 (1/s), got {baumgarte}", option="baumgarte",
                                  value=baumgarte)
        if kkt not in ("auto", "cpp", "python"):
            raise OptionError(f"kkt must be 'auto', 'cpp' or 'python', got {kkt!r}", option="kkt", value=kkt,
                              known=("auto", "cpp", "python"))
        if rk4 not in ("auto", "compiled", "python"):
            raise OptionError(f"rk4 must be 'auto', 'compiled' or 'python', got {rk4!r}", option="rk4", value=rk4,
                              known=("auto", "compiled", "python"))
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        self.B = np.asarray(B, dtype=float)
        self.kb = float(baumgarte)
        #: Baumgarte's position gain on a holonomic row, 1/s^2.
        self.kp = 0.25 * self.kb * self.kb
        cons = robot.constraints
        self._link_row = cons.linkage_row
        # A Lie-group correction is needed only for non-vector-space joints with nv > 1 (the planar
        # root); unbounded revolute joints commute, so their Jr is the identity.
        self._lie = robot.root_coordinates.lie_group
        rc = robot.root_coordinates
        self._body = rc.body_frame_velocity
        self._J_const = robot.constraint_jacobian(robot.neutral()) if robot.constant and self._body else None
        self._J_body, self._drift_body = robot.constraints.jacobian_body, robot.constraints.drift_body
        auto = kkt == "auto"
        ex = robot.vehicle.steering_expansion
        if auto:  # C++ where the rows' independence is proven once (constant J, or over one steering joint's range)
            kkt = ("cpp" if HAS_CPP_KKT and (robot.constant or (ex is not None and len(ex.steering) == 1))
                   else "python")
        if kkt == "cpp":
            try:
                self._check_cpp(robot)
            except OptionError:
                if not auto:
                    raise
                kkt = "python"
        self.kkt = kkt
        self._solve = constrained_forward_dynamics_cpp if kkt == "cpp" else constrained_forward_dynamics
        self._q, self._v = robot.neutral(), np.zeros(robot.nv)
        # the hot path's structure (module docstring)
        self._rc = rc
        self._kbJ = None if self._J_const is None else self.kb * self._J_const
        self._steer = robot.vehicle.steering_expansion if (self._body and not robot.constant) else None
        self._weights_dt = (None, None)
        # constant J and the C++ solve (every shipped robot but the car): _rk4_constant
        self._constant_cpp = self._kbJ is not None and self.kkt == "cpp"
        self._kernel = None
        if rk4 != "python" and (self._constant_cpp or self._steer is not None):
            try:
                self._kernel = self._make_kernel()
            except OptionError:
                if rk4 == "compiled":
                    raise
        elif rk4 == "compiled":
            raise OptionError(f"{robot.source.path}: the compiled RK4 step needs a constant constraint Jacobian "
                              f"and the C++ KKT solve, or steered wheels on the planar root (this plant: constant J "
                              f"{self._kbJ is not None}, kkt {self.kkt!r}, steering sums "
                              f"{self._steer is not None}); use rk4='auto' or 'python'", option="rk4",
                              value="compiled")

    def _make_kernel(self):
        """The compiled RK4 step (:mod:`~nonholo_pin.sim.compiled_step`): constant J, or the steering sums."""
        if self._steer is not None:
            return steered_rk4(self.model, self.B, self._steer, self.kb, self.kp)
        return constant_jacobian_rk4(self.model, self.B, self._J_const, self.kb, self._lie)

    @property
    def rk4(self) -> str:
        """The held-torque RK4 step in use: ``"compiled"`` or ``"python"``."""
        return "python" if self._kernel is None else "compiled"

    def _check_cpp(self, robot) -> None:
        """Refuse the C++ KKT solve (which reports no failure) unless the rows are independent everywhere."""
        if not HAS_CPP_KKT:
            raise OptionError("this Pinocchio has no forwardDynamics(model, data, q, v, tau, J, gamma) "
                              "overload; use kkt='python'", option="kkt", value="cpp")
        J0 = robot.constraint_jacobian(robot.neutral())
        sv = np.linalg.svd(J0, compute_uv=False)
        if sv[-1] < 1e-9 * sv[0]:
            raise OptionError(f"the constraint rows are dependent (singular values {sv}); the C++ KKT "
                              "solve cannot be used", option="kkt", value="cpp")
        ex = robot.vehicle.steering_expansion
        if ex is not None and len(ex.steering) > 1:
            raise OptionError(f"the constraint rows' independence is proven over one steering joint's range only, and "
                              f"this {robot.vehicle.name} has {len(ex.steering)}: the C++ KKT solve (which reports "
                              "no failure) cannot be used, use kkt='python' (the compiled RK4 step checks its own "
                              "solves)", option="kkt", value="cpp")
        if ex is not None:  # the C++ solve reports no failure: the rows must be independent at EVERY angle
            lo, hi = robot.model.lowerPositionLimit[ex.idx_q], robot.model.upperPositionLimit[ex.idx_q]
            lo, hi = sorted((ex.sign * max(lo, -math.pi), ex.sign * min(hi, math.pi)))
            bound = self.steering_rank_bound(ex, lo, hi)
            if not bound > 1e-9 * sv[0]:
                raise OptionError(f"the constraint rows may become dependent within the steering range "
                                  f"[{lo:.4g}, {hi:.4g}] rad (lower bound of their smallest singular value "
                                  f"{bound:.3g}); the C++ KKT solve cannot be used, use kkt='python'", option="kkt",
                                  value="cpp")

    name = "kkt"

    def reset(self, q: np.ndarray, v: np.ndarray) -> None:
        self._q, self._v = np.array(q, dtype=float), np.array(v, dtype=float)

    def _compiled_step(self, q, v, tau, dt):
        try:
            return self._kernel.step(q, v, tau, dt)
        except RuntimeError as exc:  # the kernel's own check of the Schur complement
            raise SimulationError(str(exc)) from None

    def __getstate__(self) -> dict:
        # the compiled kernel does not pickle: it is rebuilt from the (pickled) model
        state = self.__dict__.copy()
        state["_kernel"] = self._kernel is not None
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._kernel = self._make_kernel() if self._kernel else None

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        return self._q, self._v

    def step(self, tau, dt, torque_at=None, t: float = 0.0):
        if torque_at is None:
            if self._kernel is not None:
                self._q, self._v, a, lam = self._compiled_step(self._q, self._v, tau, dt)
            elif self._constant_cpp:
                self._q, self._v, a, lam = self._rk4_constant(self._q, self._v, tau, dt)
            else:
                self._q, self._v, a, lam = self._rk4_held(self._q, self._v, tau, dt)
            return a, lam
        a, lam = self.acceleration(self._q, self._v, tau)
        self._q, self._v = self.rk4_step(self._q, self._v, tau, dt, a1=a, torque_at=torque_at, t=t)
        return a, lam

    def constraint_velocity(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """J(q) v (m,), m/s."""
        if self._J_const is not None:
            return self._J_const.dot(v)
        return self.robot.constraint_jacobian(q) @ v

    def constraint_velocity_many(self, Q: np.ndarray, V: np.ndarray) -> np.ndarray:
        """J(q) v at N states (N, m), m/s: for a constant J one product for the whole run, for steered wheels on the
        planar root J_body on all rows at once (equal to the per-state J.dot(v) to rounding, not always bit for
        bit)."""
        if self._J_const is not None:
            return V @ self._J_const.T
        if self._body:  # body-frame velocity: J = J_body at each row's steering joints
            return np.einsum("nij,nj->ni", self.robot.constraints.jacobian_body_many(Q), V)
        return super().constraint_velocity_many(Q, V)

    def acceleration(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(a, lambda) at (q, v) under torque tau (r,)."""
        if self._J_const is not None:  # wheels on the base, body-frame velocity: J constant, drift zero
            J = self._J_const
            gamma = self.kb * (J @ v)
        elif self._body:  # body-frame velocity (planar root): J and its drift are the body-frame ones
            J = self._J_body(q)
            gamma = self._drift_body(q, v) + self.kb * (J @ v)
        else:
            J = self.robot.constraint_jacobian(q)
            gamma = self.robot.constraint_drift(q, v) + self.kb * (J @ v)
        if self._link_row is not None:  # Baumgarte's position term on the holonomic row
            gamma[self._link_row] += self.kp * self.robot.constraints.linkage_value(q)
        return self._solve(self.model, self.data, q, v, self.B @ tau, J, gamma)

    @staticmethod
    def steering_rank_bound(expansion, lo: float, hi: float, step: float = 1e-3) -> float:
        """A proven lower bound of min over phi in [lo, hi] (rad) of sigma_min(J_b(phi)).

        J_b(phi) = J_0 + cos phi J_1 + sin phi J_2, so |dJ_b/dphi|_2 <= L = sqrt(|J_1|_2^2 + |J_2|_2^2), and
        singular values move by at most the spectral norm of a perturbation (Weyl): with samples phi_i at
        spacing h, sigma_min(J_b(phi)) >= min_i sigma_min(J_b(phi_i)) - L h / 2 everywhere in the range.
        """
        n = max(2, int(math.ceil((hi - lo) / step)) + 1)
        phis = np.linspace(lo, hi, n)
        m, nv = expansion.m, expansion.nv
        J0, J1, J2 = (expansion.J_stack[i].reshape(m, nv) for i in range(3))
        Js = J0 + np.cos(phis)[:, None, None] * J1 + np.sin(phis)[:, None, None] * J2
        smin = float(np.sqrt(max(np.linalg.eigvalsh(Js @ Js.transpose(0, 2, 1))[:, 0].min(), 0.0)))
        L = math.hypot(np.linalg.norm(J1, 2), np.linalg.norm(J2, 2))
        return smin - L * 0.5 * (phis[1] - phis[0])

    def _kkt(self, q: np.ndarray, v: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(a, lambda) at (q, v) under the generalized force f (nv,): :meth:`acceleration`'s solve, with J
        and gamma from the structure. lambda may be a view of ``data.lambda_c`` (C++): copy it to keep it."""
        if self._kbJ is not None:
            J, gamma = self._J_const, self._kbJ.dot(v)
        elif self._steer is not None:
            st = self._steer
            J = st.jacobian(st.constraints.jacobian_functions(q))
            gamma = st.drift(q, v) + self.kb * J.dot(v)
        elif self._body:
            J = self._J_body(q)
            gamma = self._drift_body(q, v) + self.kb * (J @ v)
        else:
            J = self.robot.constraint_jacobian(q)
            gamma = self.robot.constraint_drift(q, v) + self.kb * (J @ v)
        if self._link_row is not None:  # Baumgarte's position term on the holonomic row
            gamma[self._link_row] += self.kp * self.robot.constraints.linkage_value(q)
        if self.kkt == "cpp":
            return constrained_acceleration_cpp(self.model, self.data, q, v, f, J, gamma), self.data.lambda_c
        return constrained_forward_dynamics(self.model, self.data, q, v, f, J, gamma)

    def _rk4_held(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, dt: float, a1: np.ndarray | None = None):
        """One RK4 step under a held tau (module docstring): (q+, v+, a_1, lambda_1). :meth:`step` and
        :meth:`rk4_step` without a given a_1 take :meth:`_rk4_constant` instead for a constant J with the C++
        solve (the same arithmetic)."""
        model = self.model
        f = self.B.dot(tau)
        lam = None
        if a1 is None:
            a1, lam = self._kkt(q, v, f)
            lam = np.array(lam)
        lie = self._lie
        h = 0.5 * dt
        rate = self._rc.base_tangent_rate
        k = v[:3].tolist()  # the root block of k_1 = v
        k_sum = list(k)
        acc = [v, a1]
        a, v_prev = a1, v
        for c, weight in ((h, 2.0), (h, 2.0), (dt, 1.0)):
            d = c * v_prev
            if lie:
                d[0], d[1], d[2] = c * k[0], c * k[1], c * k[2]
            v_i = v + c * a
            a = self._kkt(pin.integrate(model, q, d), v_i, f)[0]
            acc.append(a)
            if lie:
                k = rate((c * k[0], c * k[1], c * k[2]), v_i[:3].tolist())
                k_sum[0] += weight * k[0]
                k_sum[1] += weight * k[1]
                k_sum[2] += weight * k[2]
            v_prev = v_i
        W = self._weights_dt[1] if self._weights_dt[0] == dt else self._rk4_weights(dt)
        delta, v_new = W.dot(np.array(acc))
        if lie:
            w6 = dt / 6.0
            delta[0], delta[1], delta[2] = w6 * k_sum[0], w6 * k_sum[1], w6 * k_sum[2]
        return pin.integrate(model, q, delta), v_new, a1, lam

    def _rk4_constant(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, dt: float):
        """:meth:`_rk4_held` for a constant J and the C++ solve: the same operations in the same order, with the
        stage solves' ``crba``, ``nonLinearEffects`` and ``forwardDynamics(f, J, gamma)`` called inline
        (:func:`~nonholo_pin.model.dynamics.constrained_acceleration_cpp`'s body) and stage 2's root offset
        h k_1 = h v taken as it is."""
        model, data, J, kbJ, lie = self.model, self.data, self._J_const, self._kbJ, self._lie
        crba, nle, fd, integrate = pin.crba, pin.nonLinearEffects, pin.forwardDynamics, pin.integrate
        f = self.B.dot(tau)
        crba(model, data, q)
        nle(model, data, q, v)
        a = fd(model, data, f, J, kbJ.dot(v), 0.0)
        lam = data.lambda_c.copy()
        acc = [v, a]
        h = 0.5 * dt
        rate = self._rc.base_tangent_rate
        k0, k1, k2 = v[:3].tolist()  # the root block of k_1 = v
        s0, s1, s2 = k0, k1, k2
        v_prev = v
        for c, weight in ((h, 2.0), (h, 2.0), (dt, 1.0)):
            d = c * v_prev
            if lie and v_prev is not v:  # the root block moves at k = Jr(delta)^-1 v (class notes)
                d[0], d[1], d[2] = c * k0, c * k1, c * k2
            v_i = v + c * a
            q_i = integrate(model, q, d)
            crba(model, data, q_i)
            nle(model, data, q_i, v_i)
            a = fd(model, data, f, J, kbJ.dot(v_i), 0.0)
            acc.append(a)
            if lie:
                k0, k1, k2 = rate((c * k0, c * k1, c * k2), v_i[:3].tolist())
                s0 += weight * k0
                s1 += weight * k1
                s2 += weight * k2
            v_prev = v_i
        W = self._weights_dt[1] if self._weights_dt[0] == dt else self._rk4_weights(dt)
        delta, v_new = W.dot(np.array(acc))
        if lie:
            w6 = dt / 6.0
            delta[0], delta[1], delta[2] = w6 * s0, w6 * s1, w6 * s2
        return integrate(model, q, delta), v_new, acc[1], lam

    def _rk4_weights(self, dt: float) -> np.ndarray:
        """Rows: delta and v+ as combinations of (v, a_1, a_2, a_3, a_4) (class notes); cached per dt."""
        W = np.array([[dt] + [dt * dt / 6.0] * 3 + [0.0], [1.0, dt / 6.0, dt / 3.0, dt / 3.0, dt / 6.0]])
        self._weights_dt = (dt, W)
        return W

    def _tangent_rate(self, q0: np.ndarray, delta: np.ndarray, v: np.ndarray) -> np.ndarray:
        if not self._lie:
            return v
        Jr = pin.dIntegrate(self.model, q0, delta, pin.ArgumentPosition.ARG1)
        out = v.copy()
        # near the identity for any step the integrator can take: LAPACK's status is the check needed
        out[:3] = solve_general(Jr[:3, :3], v[:3], "the Lie-group Jacobian of an RK4 stage (reduce dt)",
                                check_pivots=False)
        return out

    def rk4_step(self, q, v, tau, dt, a1=None, torque_at=None, t: float = 0.0):
        """One RK4 step of length dt (s).

        With ``torque_at`` None, tau is held over the step (zero-order hold; the hot path of the module
        docstring); otherwise the stages use ``torque_at(t + c dt, q_c, v_c)`` (the controller sampled at
        every stage, c = 1/2, 1/2, 1). a1 = acceleration at (q, v) under tau, if known.
        """
        if torque_at is None:
            if self._kernel is not None and a1 is None:
                return self._compiled_step(q, v, tau, dt)[:2]
            if self._constant_cpp and a1 is None:
                return self._rk4_constant(q, v, tau, dt)[:2]
            return self._rk4_held(q, v, tau, dt, a1)[:2]
        return self.rk4_step_reference(q, v, tau, dt, a1, torque_at, t)

    def rk4_step_reference(self, q, v, tau, dt, a1=None, torque_at=None, t: float = 0.0):
        """:meth:`rk4_step` in its textbook form: :meth:`acceleration` and ``pin.dIntegrate`` at every stage (the
        oracle of the tests, and the path of stage-sampled torques)."""
        model = self.model
        tau_at = (lambda c, qq, vv: tau) if torque_at is None else (lambda c, qq, vv: torque_at(t + c * dt, qq, vv))
        if a1 is None:
            a1 = self.acceleration(q, v, tau)[0]
        k1 = v
        d2 = 0.5 * dt * k1
        v2 = v + 0.5 * dt * a1
        q2 = pin.integrate(model, q, d2)
        a2 = self.acceleration(q2, v2, tau_at(0.5, q2, v2))[0]
        k2 = self._tangent_rate(q, d2, v2)
        d3 = 0.5 * dt * k2
        v3 = v + 0.5 * dt * a2
        q3 = pin.integrate(model, q, d3)
        a3 = self.acceleration(q3, v3, tau_at(0.5, q3, v3))[0]
        k3 = self._tangent_rate(q, d3, v3)
        d4 = dt * k3
        v4 = v + dt * a3
        q4 = pin.integrate(model, q, d4)
        a4 = self.acceleration(q4, v4, tau_at(1.0, q4, v4))[0]
        k4 = self._tangent_rate(q, d4, v4)
        q_new = pin.integrate(model, q, dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4))
        v_new = v + dt / 6.0 * (a1 + 2 * a2 + 2 * a3 + a4)
        return q_new, v_new


