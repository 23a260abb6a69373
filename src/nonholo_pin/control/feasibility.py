"""A filter on the commanded torque: the torque closest to the law's that the actuators, the tyres and the stance
can carry. See docs/feasibility.md.

Each control step: the affine maps of :mod:`.feasible_set` at the state; the law's torque scaled into the actuator
box along the segment that keeps the commanded base acceleration's direction (closed form); if that torque breaks a
friction cone, a normal-force floor or the lateral-acceleration barrier, a small QP (proxsuite's dense ProxQP) in
the mass-matrix metric; if no torque meets every row, the least-violating one, counted.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..errors import MissingExtraError, OptionError
from .feasible_set import barrier_row, cone_rows, scale_into_box, split_cone_rows, split_ratios, wheel_rows

__all__ = ["FeasibilityFilter", "feasibility_problem", "check_feasibility_options", "DEFAULT_FRICTION_MARGIN",
           "DEFAULT_NORMAL_FLOOR", "FEASIBILITY_MODES"]

#: The cones keep mu' = (1 - margin) mu.
DEFAULT_FRICTION_MARGIN = 0.05
#: Every support keeps N_i >= this fraction of its static share.
DEFAULT_NORMAL_FLOOR = 0.05
#: ``feasibility=`` values.
FEASIBILITY_MODES = ("on", "off")
#: Fraction of the wheels' friction that the lateral-acceleration barrier leaves to the turn.
LATERAL_FRACTION = 0.7
#: The barrier's rate, 1/s.
BARRIER_RATE = 5.0
#: Largest exact-row violation (N) that still counts as feasible.
VIOLATION_TOL = 1e-5
#: Solves of the sequential QP (the shared lateral rows re-linearised at each answer).
MAX_SOLVES = 6


def check_feasibility_options(mode: str, margin: float, floor: float) -> None:
    """Refuse a mode not in :data:`FEASIBILITY_MODES`, a margin outside [0, 1) or a floor outside [0, 1).

    Raises
    ------
    OptionError
        Names the option and the accepted range.
    """
    if mode not in FEASIBILITY_MODES:
        raise OptionError(f"feasibility must be 'on' or 'off', got {mode!r}", option="feasibility", value=mode,
                          known=FEASIBILITY_MODES)
    for name, x, what in (("friction_margin", margin, "the cones keep (1 - margin) mu"),
                          ("normal_floor", floor, "a fraction of each support's static share")):
        if isinstance(x, bool) or not isinstance(x, int | float | np.floating) or not (0.0 <= x < 1.0):
            raise OptionError(f"{name} must be a number in [0, 1) ({what}), got {x!r}", option=name, value=x)


def feasibility_problem(robot, loads, B: np.ndarray) -> str | None:
    """Why the filter cannot be built for this robot and actuation (the summary says it), or None.

    It needs normal forces (a stance), the planar root, wheels fixed on the base (constant constraint rows) and
    actuators on the wheels and free joints only (square R^T B: one actuator per reduced velocity).
    """
    if loads is None:
        return "no stance: the normal forces are not computed"
    if not robot.root_coordinates.body_frame_velocity:
        return f"the filter needs the planar root (body-frame velocity); this run's root is {robot.root!r}"
    if not robot.constant:
        return "steered wheels: the filter needs wheels fixed on the base (constant constraint rows)"
    R = robot.vehicle.constant_null_space
    if np.any(np.asarray(B)[:3] != 0.0):
        return "actuators on the base coordinates: the filter needs actuators on the wheels and free joints only"
    Bbar = R.T @ B
    if Bbar.shape[0] != Bbar.shape[1] or np.linalg.matrix_rank(Bbar) < Bbar.shape[0]:
        return (f"{B.shape[1]} actuators for {R.shape[1]} reduced velocities: the filter needs one actuator per "
                "reduced velocity")
    return None


class _ProxQP:
    """proxsuite's dense ProxQP for min 1/2 (x - x_t)^T H (x - x_t) s.t. G x <= g, lo <= x <= hi (box native), and
    the least-violation problem with one slack. Each object is built once for the filter's fixed dimensions and
    updated per solve, cold started (proxsuite 0.8's warm start from the previous result crashes after update)."""

    def __init__(self, n: int, nin: int, eps_abs: float = 1e-8, max_iter: int = 200, max_iter_in: int = 200):
        try:
            import proxsuite
        except ImportError as exc:  # a dependency: only a broken install lacks it
            raise MissingExtraError("the feasibility filter needs proxsuite (pip install proxsuite), or run with "
                                    "feasibility='off'", extra="proxsuite") from exc
        self.px = proxsuite.proxqp
        self.n, self.nin, self.eps_abs, self.max_iter, self.max_iter_in = n, nin, eps_abs, max_iter, max_iter_in
        self._hard = self._soft = None
        self._neg = np.full(nin, -1e20)

    def _new(self, n: int):
        qp = self.px.dense.QP(n, 0, self.nin, True)
        s = qp.settings
        s.eps_abs, s.eps_rel, s.max_iter, s.verbose = self.eps_abs, 0.0, self.max_iter, False
        # the inner loop too: a problem ProxQP cannot solve would otherwise take max_iter x 1500 inner steps
        # (tens of seconds); a step it does not solve takes the least-violating torque instead
        s.max_iter_in = self.max_iter_in
        return qp

    def _run(self, attr: str, n: int, H, c, G, g, lo, hi):
        qp = getattr(self, attr)
        if qp is None:
            qp = self._new(n)
            setattr(self, attr, qp)
            qp.init(H, c, None, None, G, self._neg, g, lo, hi)
        else:
            qp.update(H, c, None, None, G, self._neg, g, lo, hi)
        qp.solve()
        return qp.results

    def solve(self, H, x_t, G, g, lo, hi) -> tuple[np.ndarray, bool]:
        """(x, solved)."""
        res = self._run("_hard", self.n, H, -H @ x_t, G, g, lo, hi)
        return res.x.copy(), res.info.status == self.px.PROXQP_SOLVED

    def least_violation(self, H, x_t, G, g, lo, hi, eps: float = 1e-6) -> np.ndarray:
        """min s + eps/2 ||x - x_t||_H^2 s.t. G x - s <= g, s >= 0, the box hard: s is the largest violation."""
        n = self.n
        H2 = np.zeros((n + 1, n + 1))
        H2[:n, :n] = eps * H
        H2[n, n] = 1e-9
        c = np.zeros(n + 1)
        c[:n] = -eps * (H @ x_t)
        c[n] = 1.0
        G2 = np.hstack((G, -np.ones((G.shape[0], 1))))
        res = self._run("_soft", n + 1, H2, c, G2, g, np.append(lo, 0.0), np.append(hi, 1e20))
        return res.x[:n].copy()


class FeasibilityFilter:
    """tau = filter(q, v, tau_p): the torque closest to the law's tau_p that the actuators, the tyres and the
    stance can carry (module docstring; docs/feasibility.md).

    Parameters
    ----------
    robot : Robot
        Planar root, wheels fixed on the base (:func:`feasibility_problem` is None).
    loads : GroundLoads
        The robot's normal-force balance.
    B : ndarray, shape (nv, r)
        Actuation (wheels and free joints).
    bound : ndarray, shape (r,), or None
        |tau_i| <= bound_i (N m; inf or None: no bound).
    mu : float
        Friction coefficient.
    margin : float
        The cones keep mu' = (1 - margin) mu.
    floor_fraction : float
        Every support keeps N_i >= floor_fraction N_i(rest).
    lateral_fraction : float or None
        The barrier keeps |V W| <= lateral_fraction mu' (wheels' static load) / m (None: no barrier).
    barrier_rate : float
        1/s.
    facets : int
        Facets of each cone's inscribed polygon.

    Attributes
    ----------
    steps, changed, scaled, qp, infeasible : int
        Counts over the filtered steps: all, tau differs from tau_p, the closed-form scaling was the answer, the
        QP ran, no torque met every row (the least-violating one was taken).
    max_violation_N : float
        Largest row violation of an infeasible step, N.
    """

    def __init__(self, robot, loads, B, bound=None, mu: float = 0.8, margin: float = DEFAULT_FRICTION_MARGIN,
                 floor_fraction: float = DEFAULT_NORMAL_FLOOR, lateral_fraction: float | None = LATERAL_FRACTION,
                 barrier_rate: float = BARRIER_RATE, facets: int = 16):
        why = feasibility_problem(robot, loads, np.asarray(B, dtype=float))
        if why is not None:
            raise OptionError(f"the feasibility filter cannot be built: {why}; run with feasibility='off'",
                              option="feasibility", value="on")
        self.robot, self.loads = robot, loads
        self.B = np.asarray(B, dtype=float)
        r = self.B.shape[1]
        bound = np.full(r, np.inf) if bound is None else np.asarray(bound, dtype=float)
        self.hi = np.where(np.isfinite(bound), bound, 1e20)
        self.lo = -self.hi
        self.mu, self.margin, self.floor_fraction = float(mu), float(margin), float(floor_fraction)
        self.mu_eff = (1.0 - self.margin) * self.mu
        self.facets = int(facets)
        self.model, self.data = robot.model, robot.model.createData()
        self.rows = wheel_rows(robot.constraints)
        self.kw = len(self.rows.long)  # the wheels come first among the supports
        self.P = robot.vehicle.constant_projection
        rest = loads.at_rest()
        self.floor = self.floor_fraction * rest
        self.mass = loads.mass
        self.lateral_fraction, self.kappa = lateral_fraction, float(barrier_rate)
        self.a_lat_max = None
        if lateral_fraction is not None:
            self.a_lat_max = lateral_fraction * self.mu_eff * float(rest[: self.kw].sum()) / self.mass
        nin = self.kw * self.facets + len(self.floor) + (lateral_fraction is not None)
        self.qp = _ProxQP(r, nin)
        self.R = robot.vehicle.constant_null_space
        J = robot.constraint_jacobian(robot.neutral())
        self.Jp = np.linalg.solve(J @ J.T, J)  # lambda = Jp (D a + h - B tau): J has full row rank
        self.Bbar = self.R.T @ self.B  # square and invertible (feasibility_problem)
        self.Bbar_inv = np.linalg.inv(self.Bbar)
        self.JpB = self.Jp @ self.B
        self._rhs = np.zeros((self.Bbar.shape[0], r + 1))
        self._rhs[:, :-1] = self.Bbar
        self._t1 = np.ones(r + 1)
        self._m = robot.m
        self._zero = np.zeros(robot.nv)
        self._low = np.tril_indices(robot.nv, -1)
        self._free = bool(robot.free_indices)
        self._const = None if self._free else self._constant_inertia()
        il, pt = np.array(self.rows.long), np.array(self.rows.partner)
        self._il, self._it, self._sg = il, np.array(self.rows.lat), np.array(self.rows.lat_sign)
        self._own = pt < 0
        self._ptx = np.where(self._own, np.arange(self.kw), pt)
        self.steps = self.changed = self.scaled = self.qp_steps = self.infeasible = 0
        self.max_violation_N = 0.0

    # -- the maps ---------------------------------------------------------------------------------------------
    def maps(self, q: np.ndarray, v: np.ndarray) -> dict:
        """The affine maps at (q, v): a0, A, lam0, L, N0, SN, the metric H, the reduced-acceleration map
        ``nu_dot`` = [P A, P a0], the zero-acceleration torque tau_b and K ([lambda; N; barrier] = K [tau; 1]).

        With M = R^T D R, Bbar = R^T B, h_b = R^T h: [P A, P a0] = M^-1 [Bbar, -h_b] (one k x k solve),
        [A, a0] = R [P A, P a0], [L, lam0] = Jp D [A, a0] + [-Jp B, Jp h] and H = Bbar^T M^-1 Bbar.
        """
        if self._const is not None:
            return self._maps_constant(q, v)
        D = pin.crba(self.model, self.data, q)  # upper triangle
        D[self._low] = D.T[self._low]
        h = pin.nonLinearEffects(self.model, self.data, q, v)
        R = self.R
        DR = D @ R
        hb = R.T @ h
        self._rhs[:, -1] = -hb
        X = np.linalg.solve(R.T @ DR, self._rhs)
        Z = R @ X  # [A, a0]
        LZ = self.Jp @ (DR @ X)
        LZ[:, :-1] -= self.JpB
        LZ[:, -1] += self.Jp @ h  # [L, lam0]
        Nb, T = self.loads.acceleration_map(q, v)
        NZ = T @ Z
        NZ[:, -1] += Nb  # [SN, N0]
        H = self.Bbar.T @ X[:, :-1]
        return self._finish(dict(A=Z[:, :-1], a0=Z[:, -1], H=0.5 * (H + H.T), tau_b=self.Bbar_inv @ hb,
                                 nu_dot=X), v, LZ, NZ)

    def _constant_inertia(self, trials: int = 8) -> dict | None:
        """The maps' matrices where they do not depend on q (no free joints, symmetric wheels: D in body
        coordinates and M_ff[:6] the same at every q; checked at random configurations to 1e-12), else None."""
        rng = np.random.default_rng(12345)
        Ds, Ts = [], []
        for _ in range(trials):
            q = self.robot.random_configuration(rng)
            D = pin.crba(self.model, self.data, q).copy()
            D[self._low] = D.T[self._low]
            Ds.append(D)
            Ts.append(self.loads.acceleration_map(q, self._zero)[1].copy())
        for X in (Ds, Ts):
            if max(np.abs(x - X[0]).max() for x in X) > 1e-12 * (1 + np.abs(X[0]).max()):
                return None
        D, T, R = Ds[0], Ts[0], self.R
        DR = D @ R
        M = R.T @ DR
        PA = np.linalg.solve(M, self.Bbar)
        A = R @ PA
        H = self.Bbar.T @ PA
        return dict(T=T, DR=DR, Minv=np.linalg.inv(M), PA=PA, A=A, H=0.5 * (H + H.T), SN=T @ A,
                    L=self.Jp @ (DR @ PA) - self.JpB)

    def _maps_constant(self, q, v) -> dict:
        """:meth:`maps` when the matrices are constant: only h = nle(q, v) and the balance at a = 0 per step."""
        c = self._const
        h = pin.nonLinearEffects(self.model, self.data, q, v)
        hb = self.R.T @ h
        x0 = -(c["Minv"] @ hb)  # P a0
        a0 = self.R @ x0
        lam0 = self.Jp @ (c["DR"] @ x0 + h)
        N0 = self.loads.normal_forces(q, v, self._zero) + c["T"] @ a0
        m = dict(a0=a0, A=c["A"], H=c["H"], tau_b=self.Bbar_inv @ hb, nu_dot=np.column_stack((c["PA"], x0)))
        return self._finish(m, v, np.column_stack((c["L"], lam0)), np.column_stack((c["SN"], N0)))

    def _finish(self, m: dict, v, LZ, NZ) -> dict:
        m.update(L=LZ[:, :-1], lam0=LZ[:, -1], SN=NZ[:, :-1], N0=NZ[:, -1])
        blocks = [LZ, NZ]
        if self.a_lat_max is not None:
            V, W = (self.P[:2] @ v).tolist()
            Gb, gb = barrier_row(V, W, m["nu_dot"], self.a_lat_max, self.kappa, self.mass)
            m["barrier"] = (Gb[None, :], np.array([gb]))
            blocks.append(np.append(Gb, -gb)[None, :])
        m["K"] = np.vstack(blocks)
        return m

    def rows_at(self, m: dict, tau0: np.ndarray, split: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """G tau <= g (N): the cone facets linearised at tau0 (``split``: in newtons with the lateral split held at
        its value at tau0), the normal-force floors, the barrier."""
        if split:
            rho = split_ratios(self.rows, (m["N0"] + m["SN"] @ tau0)[: self.kw])
            Gc, gc = split_cone_rows(self.rows, m["lam0"], m["L"], m["N0"], m["SN"], rho, self.mu_eff, self.facets)
        else:
            Gc, gc = cone_rows(self.rows, m["lam0"], m["L"], m["N0"], m["SN"], tau0, self.mu_eff, self.facets)
        parts = [(Gc, gc), (-m["SN"], m["N0"] - self.floor)]
        if "barrier" in m:
            parts.append(m["barrier"])
        return np.vstack([p[0] for p in parts]), np.concatenate([p[1] for p in parts])

    def row_values(self, m: dict, tau: np.ndarray) -> np.ndarray:
        """Every exact row at tau (N; <= 0 where met): circular cones with the proportional split of a shared
        lateral row (the run's friction use), floors, barrier."""
        self._t1[:-1] = tau
        y = m["K"] @ self._t1
        nl, ns = self._m, len(self.floor)
        lam, N = y[:nl], y[nl: nl + ns]
        Nw = N[: self.kw]
        Np = np.maximum(Nw, 0.0)
        tot = Np + Np[self._ptx]
        rho = np.where(self._own, 1.0, np.divide(Np, tot, out=np.full(self.kw, 0.5), where=tot > 0))
        cone = np.hypot(lam[self._il], self._sg * rho * lam[self._it]) - self.mu_eff * Nw
        return np.concatenate((cone, self.floor - N, y[nl + ns:]))

    def violation(self, m: dict, tau: np.ndarray) -> float:
        """The largest violation at tau (N) of the exact rows (:meth:`row_values`); <= 0 where tau is feasible."""
        return float(self.row_values(m, tau).max())

    def _least_violating(self, m: dict, tau0: np.ndarray) -> np.ndarray:
        """min s s.t. every exact row <= s, lo <= tau <= hi (SLSQP from tau0, the linearised QPs' best): the rows
        are not affine where a shared lateral row's split moves, so the linearised slack QP alone can stop short
        of the least violation. Rare (no step of the README's studies needs it), so its cost does not matter."""
        from scipy.optimize import minimize

        r = len(tau0)
        x0 = np.append(tau0, self.violation(m, tau0))
        res = minimize(lambda x: x[-1], x0, jac=lambda x: np.eye(r + 1)[-1], method="SLSQP",
                       bounds=[*zip(self.lo, self.hi), (None, None)],
                       constraints=[{"type": "ineq", "fun": lambda x: x[-1] - self.row_values(m, x[:-1])}],
                       options={"maxiter": 200, "ftol": 1e-10})
        tau = np.clip(res.x[:-1], self.lo, self.hi)
        return tau if np.isfinite(tau).all() and self.violation(m, tau) < self.violation(m, tau0) else tau0

    # -- the step ---------------------------------------------------------------------------------------------
    def __call__(self, q: np.ndarray, v: np.ndarray, tau_p: np.ndarray, count: bool = True):
        """(tau, lam, changed): the filtered torque, the constraint forces lam(tau) it makes (N) and whether it
        differs from ``tau_p``. ``count``: add this call to the counts (the RK4 stages of a continuous law do not).
        """
        m = self.maps(q, v)
        tau_b = m["tau_b"]
        if self._free:
            # the box scaling shrinks the base's commanded (V', W') only, the free joints keep the law's:
            # tau_b = tau_p - (P A)^-1 [nu'_p,base; 0] gives nu' = (0, 0, nu'_p,free)
            PA = m["nu_dot"][:, :-1]
            d = PA @ tau_p + m["nu_dot"][:, -1]
            d[2:] = 0.0
            tau_b = tau_p - np.linalg.solve(PA, d)
        alpha, tau_s = scale_into_box(tau_b, tau_p, self.lo, self.hi)
        if alpha == 0.0 and (np.any(tau_b < self.lo) or np.any(tau_b > self.hi)):
            # a free joint's commanded torque beyond its bound: no torque keeps the base's direction with the free
            # joints' accelerations as commanded; the clipped tau_b would drop the base's command, so the filter
            # starts from the law's torque clipped per actuator (the law's own saturation) instead
            tau_s = np.clip(tau_p, self.lo, self.hi)
        qp = infeasible = False
        tau = tau_s
        viol = self.violation(m, tau_s)
        if viol > VIOLATION_TOL:
            qp = True
            tau, viol = self._solve(m, tau_s)
            infeasible = viol > VIOLATION_TOL
        changed = qp or alpha < 1.0
        if count:
            self.steps += 1
            self.changed += changed
            self.scaled += changed and not qp
            self.qp_steps += qp
            if infeasible:
                self.infeasible += 1
                self.max_violation_N = max(self.max_violation_N, viol)
        return tau, m["lam0"] + m["L"] @ tau, changed

    def _solve(self, m: dict, tau_s: np.ndarray) -> tuple[np.ndarray, float]:
        """The sequential QP from the scaled torque (target and first linearisation point): (tau, violation)."""
        H, lo, hi = m["H"], self.lo, self.hi
        best, tau_lin = (self.violation(m, tau_s), tau_s), tau_s
        for _ in range(MAX_SOLVES):
            G, g = self.rows_at(m, tau_lin)
            tau, ok = self.qp.solve(H, tau_s, G, g, lo, hi)
            tau = np.clip(tau, lo, hi)
            if not ok or not np.isfinite(tau).all() or np.max(G @ tau - g) > 1e-6 * (1 + np.abs(g).max()):
                # no torque meets the rows linearised here: the least-violating one, on these rows (their
                # fixed point is a stationary point of the exact violation) and on the rows in newtons with the
                # split held (well conditioned where a wheel unloads), the better of the two
                Gs, gs = self.rows_at(m, tau_lin, split=True)
                tries = [np.clip(self.qp.least_violation(H, tau_s, Gx, gx, lo, hi), lo, hi)
                         for Gx, gx in ((G, g), (Gs, gs))]
                tries = [(self.violation(m, x), x) for x in tries if np.isfinite(x).all()]
                if not tries:
                    break  # the solver failed: keep the best torque so far
                tau = min(tries, key=lambda vx: vx[0])[1]
            viol = self.violation(m, tau)
            if viol < best[0]:
                best = (viol, tau)
            if viol <= VIOLATION_TOL:
                break
            tau_lin = tau
        if best[0] > VIOLATION_TOL:
            tau = self._least_violating(m, best[1])
            best = (self.violation(m, tau), tau)
        return best[1], best[0]

    def summary(self) -> dict:
        """The run summary's ``feasibility_*`` fields (fractions of the filtered steps)."""
        n = max(self.steps, 1)
        return {"feasibility": "on", "feasibility_reason": None,
                "feasibility_changed_fraction": self.changed / n, "feasibility_scaled_fraction": self.scaled / n,
                "feasibility_qp_fraction": self.qp_steps / n, "feasibility_infeasible_fraction": self.infeasible / n,
                "feasibility_infeasible_steps": self.infeasible, "feasibility_max_violation_N": self.max_violation_N,
                "feasibility_friction_margin": self.margin, "feasibility_normal_floor": self.floor_fraction}
