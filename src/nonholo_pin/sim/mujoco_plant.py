"""MuJoCo as an independent contact plant: the robot rolls on friction, not on ideal constraints; its contact forces
projected on the rolling rows and its slip logged. See docs/simulation.md ("MuJoCo plant").
"""

from __future__ import annotations

import math
import os

import numpy as np

from ..control.actuation import actuation_matrix
from ..errors import OptionError, SimulationError
from ..model.constraints import rolling_jacobian
from .mujoco_model import (
    HAS_MUJOCO,
    INSTALL_HINT,
    RestPose,
    StateMap,
    build_mujoco_model,
    mujoco,
)
from .mujoco_model import require_mujoco as _require_mujoco
from .simulator import Plant

__all__ = ["HAS_MUJOCO", "INSTALL_HINT", "require_mujoco", "MujocoPlant", "contact_report",
           "SLIP_THRESHOLD_M_PER_S", "WARNING_MEANINGS"]

#: Contact-point speed in the ground plane (m/s) above which a wheel is said to slip. MuJoCo's soft
#: contacts creep by omega V tc / 2 on a turn (6e-4 m/s on the shipped circle at tc = 5 ms) and by
#: about tc times the wheel's acceleration while the torque changes: 1 cm/s is well above both,
#: well below a wheel that has lost its grip.
SLIP_THRESHOLD_M_PER_S = 1e-2

#: What MuJoCo's warnings mean, for the error message.
WARNING_MEANINGS = {
    "mjWARN_INERTIA": "the mass matrix is not positive definite",
    "mjWARN_CONTACTFULL": "the contact buffer is full",
    "mjWARN_CNSTRFULL": "the constraint buffer is full",
    "mjWARN_BADQPOS": "NaN, inf or huge value in qpos",
    "mjWARN_BADQVEL": "NaN, inf or huge value in qvel",
    "mjWARN_BADQACC": "NaN, inf or huge value in qacc",
    "mjWARN_BADCTRL": "NaN, inf or huge value in the controls",
}


def require_mujoco() -> None:
    """Raise :class:`~nonholo_pin.errors.MissingExtraError` (naming the ``pip install`` that fixes it)
    when the mujoco package cannot be imported (this module's :data:`HAS_MUJOCO`)."""
    _require_mujoco(HAS_MUJOCO)


class _CapturedWarnings:
    """While active, MuJoCo's warning texts go to ``texts`` instead of stderr and a MUJOCO_LOG.TXT in the
    working directory (MuJoCo's default): the plant reports them in its SimulationError, and a run
    writes no file of its own. The previous handler is restored on exit (the hook is process-wide)."""

    __slots__ = ("texts", "_previous")

    def __init__(self):
        self.texts: list[str] = []
        self._previous = None

    def __enter__(self):
        self._previous = mujoco.get_mju_user_warning()
        mujoco.set_mju_user_warning(self.texts.append)
        return self

    def __exit__(self, *exc) -> bool:
        mujoco.set_mju_user_warning(self._previous)
        return False


def _positive(name: str, value, hint: str) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0):
        raise SimulationError(f"{name} must be a positive number, got {value}; {hint}", option=name, value=value)
    return value


class MujocoPlant(Plant):
    """The robot simulated by MuJoCo on friction contacts (see the module docstring).

    Parameters
    ----------
    robot : Robot
        Either root; the state is read in its model's coordinates.
    B : ndarray, shape (nv, r), optional
        Actuation, unit columns (default: ``actuation_matrix(robot)``, the wheels and free joints).
    friction : float
        Wheel-ground friction coefficient mu (casters are frictionless).
    timestep : float, optional
        MuJoCo's step, s. None: the dt of the first :meth:`step`. A step's dt must be a whole
        multiple of it.
    contact_timeconst : float
        tc, s: solref (tc, 1) of the contacts with the ground; >= 2 timestep.
    impratio : float
        MuJoCo's frictional-to-normal impedance ratio (large: stiff friction, little creep).
    noslip_iterations : int
        Iterations of MuJoCo's no-slip friction post-processing (0: off).
    settle_time : float
        s of settling at rest before a run (see :meth:`reset`); 0: start level at the URDF height.
    cache_dir : path-like, optional
        Converted meshes (:func:`nonholo_pin.sim.mujoco_model.mesh_cache_dir`).

    Attributes
    ----------
    mj : MujocoModel
        The compiled model and its geom / body maps.
    model, data : mujoco.MjModel, mujoco.MjData
    map : StateMap
    rest : RestPose or None
        The settled height and tilt of the last reset.
    timestep : float or None

    Raises
    ------
    MissingExtraError
        mujoco is not installed (the message names the ``pip install``, ``.fix`` holds it).
    RobotLoadError
        MuJoCo cannot compile the robot's URDF (the element is named).
    SimulationError
        Non-positive parameters, B without unit columns, tc < 2 timestep.
    """

    name = "mujoco"
    extra_fields = ("contact_force", "measured_normal_force", "wheel_slip", "stray_contact_force")

    def __init__(self, robot, B: np.ndarray | None = None, *, friction: float = 1.0, timestep: float | None = None,
                 contact_timeconst: float = 5e-3, impratio: float = 20.0, noslip_iterations: int = 20,
                 settle_time: float = 0.25, cache_dir: str | os.PathLike | None = None):
        require_mujoco()
        self.robot = robot
        self.B = np.asarray(actuation_matrix(robot)[0] if B is None else B, dtype=float)
        if self.B.ndim != 2 or self.B.shape[0] != robot.nv:
            raise SimulationError(f"B must have shape (nv = {robot.nv}, r), got {self.B.shape}", option="B",
                                  value=self.B.shape)
        self.friction = _positive("friction", friction, "e.g. 1.0 (rubber on concrete), 0.02 (ice)")
        self.contact_timeconst = _positive("contact_timeconst", contact_timeconst, "e.g. 0.005 (s)")
        self.impratio = _positive("impratio", impratio, "e.g. 20")
        if not (float(noslip_iterations) >= 0 and float(noslip_iterations) == int(noslip_iterations)):
            raise SimulationError(f"noslip_iterations must be a whole number >= 0, got {noslip_iterations}",
                                  option="noslip_iterations", value=noslip_iterations)
        if not (math.isfinite(settle_time) and settle_time >= 0):
            raise SimulationError(f"settle_time must be >= 0 s, got {settle_time}", option="settle_time",
                                  value=settle_time)
        self.settle_time = float(settle_time)
        self.mj = build_mujoco_model(robot, self.B, friction=self.friction, contact_timeconst=self.contact_timeconst,
                                     impratio=self.impratio, noslip_iterations=int(noslip_iterations),
                                     cache_dir=cache_dir)
        self.model = self.mj.model
        self.data = mujoco.MjData(self.model)
        self.map = StateMap(robot, self.model)
        self.timestep = None
        if timestep is not None:
            self._set_timestep(_positive("timestep", timestep, "e.g. 0.001 (s)"))
        self.rest = None
        self._pending = (robot.neutral(), np.zeros(robot.nv))
        self._applied = False
        # constraint rows: all 2w of them (slip, force projection) and the kept ones (lambda)
        self._wheels = robot.wheels
        self._rows = list(robot.constraints.rows)
        self._constant = robot.constant
        self._jdata = robot.model.createData()
        if self._constant:
            J_all = rolling_jacobian(robot.model, self._jdata, robot.wheels, robot.neutral())  # body frame
            self._J_all_body = J_all
            self._P = self._projection(J_all)
        self._nw = len(robot.wheels)
        # a steering linkage: MuJoCo's joint equality q_R = poly(q_L) holds it; its force is projected on the
        # linkage row (J_h) of lambda, the rolling rows' on the others
        cons = robot.constraints
        self._link_row = cons.linkage_row
        #: The linkage polynomial's largest error over the steering range, rad (None without a linkage).
        self.linkage_fit_error_rad = self.mj.linkage_fit_error_rad
        if self._link_row is not None:
            self._link_poly = np.polynomial.polynomial.polyder(self.mj.linkage_polynomial)
        self._n_supports = len(self.mj.support_names)
        self._c = np.zeros(2 * self._nw)
        self._role = self.mj.geom_support.tolist()
        self._axis_local_list = [tuple(map(float, w.axis_local)) for w in robot.wheels]
        self._row_sign_list = [float(w.row_sign) for w in robot.wheels]
        self._warnings = self.data.warning.number.copy()
        self._captured = _CapturedWarnings()
        self._extra = None
        self._state = None
        self._n, self._dt = None, None

    # ------------------------------------------------------------------ configuration
    def _set_timestep(self, ts: float) -> None:
        if self.contact_timeconst < 2.0 * ts * (1.0 - 1e-12):
            raise SimulationError(
                f"contact_timeconst = {self.contact_timeconst:g} s is below 2 timesteps ({2 * ts:g} s), which MuJoCo "
                "would silently raise to 2 timesteps; lower the timestep or raise contact_timeconst",
                option="contact_timeconst", value=self.contact_timeconst)
        self.timestep = ts
        self.model.opt.timestep = ts

    def substeps(self, dt: float) -> int:
        """MuJoCo steps per plant step of dt (s); sets the timestep to dt if it was not given."""
        dt = float(dt)
        if self.timestep is None:
            self._set_timestep(_positive("dt", dt, "e.g. 0.001 (s)"))
        n = round(dt / self.timestep)
        if n < 1 or abs(n * self.timestep - dt) > 1e-9 * dt:
            raise SimulationError(
                f"dt = {dt:g} s is not a whole multiple of the MuJoCo timestep {self.timestep:g} s; use dt = k * "
                "timestep or build the plant with timestep=None", option="dt", value=dt)
        return int(n)

    def _projection(self, J_all: np.ndarray) -> np.ndarray:
        """P (m_r, 2w) with lambda = P c = (J J^T)^-1 J J_all^T c (J = the kept rolling rows of J_all): the exact
        solution of J^T lambda = J_all^T c, the dropped rows being combinations of the kept ones (a linkage row has
        no column in common with them: its multiplier is projected apart, :meth:`_linkage_force`)."""
        J = J_all[self._rows]
        return np.linalg.solve(J @ J.T, J @ J_all.T)

    # ------------------------------------------------------------------ Plant interface
    def reset(self, q: np.ndarray, v: np.ndarray) -> None:
        """Settle at rest at q, then set the state (q (nq,), v (nv,)), model coordinates.

        Before the timestep is known (``timestep=None`` and no step yet) the state is kept and
        written at the first step.
        """
        self._pending = (np.array(q, dtype=float), np.array(v, dtype=float))
        self._applied = False
        self._state = None
        if self.timestep is not None:
            self._apply()

    def _apply(self) -> None:
        q, v = self._pending
        with self._captured:
            self.rest = self._settle(q) if self.settle_time > 0 else RestPose.level(self.robot)
            qpos, qvel = self.map.to_mujoco(q, v, self.rest)
            d = self.data
            d.qpos[:], d.qvel[:] = qpos, qvel
            d.ctrl[:] = 0.0
            d.qfrc_applied[:] = 0.0
            d.time = 0.0
            mujoco.mj_forward(self.model, d)
        self._warnings = d.warning.number.copy()
        self._applied = True

    def _settle(self, q: np.ndarray) -> RestPose:
        """Height and tilt of the robot at rest at q on its soft contacts: joints held at q by the torque
        that cancels their bias force, base free (its horizontal pose does not matter here)."""
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        self._warnings = d.warning.number.copy()
        qpos, _ = self.map.to_mujoco(q, np.zeros(self.robot.nv), RestPose.level(self.robot))
        d.qpos[:] = qpos
        joints = slice(6, m.nv)
        jq = d.qpos[7:].copy()
        n = max(1, int(math.ceil(self.settle_time / self.timestep)))
        for i in range(n):
            mujoco.mj_step(m, d)
            d.qpos[7:] = jq
            d.qvel[joints] = 0.0
            d.qfrc_applied[joints] = d.qfrc_bias[joints]  # the bias force of the held joints, cancelled
            self._check(i + 1, n, "settling step")
        rest = self.map.rest_of(d.qpos)
        mujoco.mj_resetData(m, d)
        return rest

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        if not self._applied:
            q, v = self._pending
            return q.copy(), v.copy()
        if self._state is None:
            self._state = self.map.from_mujoco(self.data.qpos, self.data.qvel)
        return self._state

    def step(self, tau, dt, torque_at=None, t: float = 0.0):
        n = self._n if dt == self._dt else self._cache_substeps(dt)
        if not self._applied:
            self._apply()
        m, d = self.model, self.data
        q0, v0 = self.state()
        qpos0, qvel0 = d.qpos.copy(), d.qvel.copy()
        d.ctrl[:] = tau
        self._state = None
        with self._captured:
            mujoco.mj_step(m, d)
            self._check(1, n)
            # everything read below was computed by mj_step at the start state, before it integrated
            a = self.map.acceleration(qpos0, qvel0, d.qacc)
            lam, normal, stray = self._contact_forces(q0)
            self._extra = (lam, normal, self._wheel_slip(q0, v0), stray)
            for i in range(1, n):
                if torque_at is not None:
                    qi, vi = self.map.from_mujoco(d.qpos, d.qvel)
                    d.ctrl[:] = torque_at(t + i * self.timestep, qi, vi)
                mujoco.mj_step(m, d)
                self._check(i + 1, n)
        return a, lam

    def _cache_substeps(self, dt: float) -> int:
        self._n, self._dt = self.substeps(dt), dt
        return self._n

    def extra(self) -> tuple[np.ndarray, ...]:
        return self._extra if self._extra is not None else ()

    # ------------------------------------------------------------------ measurements
    def _check(self, i: int, n: int, what: str = "step") -> None:
        """Raise SimulationError if MuJoCo warned or the state stopped being finite (MuJoCo step i of n)."""
        d = self.data
        counts = d.warning.number
        if (counts != self._warnings).any():
            k = int(np.argmax(counts != self._warnings))
            name = mujoco.mjtWarning(k).name
            info = int(d.warning[k].lastinfo)
            self._warnings = counts.copy()
            texts = self._captured.texts
            text = f" (MuJoCo: {texts[-1].strip()})" if texts else ""
            texts.clear()
            raise SimulationError(
                f"MuJoCo warning {name}, {WARNING_MEANINGS.get(name, 'see the MuJoCo documentation')}{text}, in MuJoCo "
                f"{what} {i} of {n}: the run diverged; lower the timestep, the gains or the torques",
                info={"warning": name, "mujoco_info": info})
        if not math.isfinite(d.qacc.sum() + d.qvel.sum()):
            raise SimulationError(f"MuJoCo's velocity or acceleration became NaN/inf in MuJoCo {what} {i} of {n}: the "
                                  "run diverged; lower the timestep, the gains or the torques",
                                  info={"warning": None})

    def _contact_forces(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """(lambda (m,), normal forces (supports,), largest stray normal force) at the step's start.

        Per contact, the contact-frame force of an elliptic cone is ``efc_force[efc_address :
        efc_address + dim]`` (normal first, then the tangents: what ``mj_contactForce`` returns); the
        frame's rows are the normal (from geom1 to geom2) and the tangents, and the force acts on geom2.
        Plain floats: a robot has a handful of contacts, and small numpy calls would cost more.
        """
        d = self.data
        ncon = d.ncon
        nw = self._nw
        Fx, Fy = [0.0] * nw, [0.0] * nw
        normal = [0.0] * self._n_supports
        stray = 0.0
        if ncon:
            con = d.contact
            f = d.efc_force
            role, ground = self._role, self.mj.ground_geom
            for (g1, g2), fr, adr, dim in zip(con.geom[:ncon].tolist(), con.frame[:ncon].tolist(),
                                              con.efc_address[:ncon].tolist(), con.dim[:ncon].tolist()):
                fn = float(f[adr])
                t1, t2 = (float(f[adr + 1]), float(f[adr + 2])) if dim >= 3 else (0.0, 0.0)
                if g1 == ground:
                    k, sign = role[g2], 1.0
                elif g2 == ground:
                    k, sign = role[g1], -1.0
                else:
                    continue  # robot geoms never meet each other (contype bits)
                fz = sign * (fn * fr[2] + t1 * fr[5] + t2 * fr[8])
                if k < 0:
                    stray = max(stray, fz)
                    continue
                normal[k] += fz
                if k < nw:
                    Fx[k] += sign * (fn * fr[0] + t1 * fr[3] + t2 * fr[6])
                    Fy[k] += sign * (fn * fr[1] + t1 * fr[4] + t2 * fr[7])
        # each wheel's axis in the world from MuJoCo's orientation (xmat rows), and the horizontal
        # directions of its rows: e_long = s (a_y, -a_x, 0) / |a_h|, e_lat = s (a_x, a_y, 0) / |a_h|
        c = self._c
        for k, (X, (l0, l1, l2), s) in enumerate(zip(d.xmat[self.mj.wheel_bodies].tolist(), self._axis_local_list,
                                                     self._row_sign_list)):
            a0 = X[0] * l0 + X[1] * l1 + X[2] * l2
            a1 = X[3] * l0 + X[4] * l1 + X[5] * l2
            s = s / math.hypot(a0, a1)
            c[2 * k] = s * (a1 * Fx[k] - a0 * Fy[k])
            c[2 * k + 1] = s * (a0 * Fx[k] + a1 * Fy[k])
        P = self._P if self._constant else self._projection(
            rolling_jacobian(self.robot.model, self._jdata, self._wheels, q))
        lam = P @ c
        if self._link_row is not None:
            lam = np.append(lam, self._linkage_force(q))
        return lam, np.array(normal), stray

    def _linkage_force(self, q: np.ndarray) -> float:
        """The joint equality's force projected on the linkage row: its generalized force F on the two steering
        joints (efc_J^T f: (-poly'(q_L), 1) f for q_R - poly(q_L) = 0) read as J_h^T lambda_h, lambda_h = J_h . F /
        |J_h|^2 (N; J_h the linkage row at q)."""
        d = self.data
        rows = np.nonzero((d.efc_type == int(mujoco.mjtConstraint.mjCNSTR_EQUALITY))
                          & (d.efc_id == self.mj.linkage_equality))[0]
        if not rows.size:
            return 0.0
        f = float(d.efc_force[rows[0]])
        lk = self.robot.constraints.linkage
        # efc_J is MuJoCo's at the step's start: the left joint's angle there (a revolute joint: its q entry)
        slope = float(np.polynomial.polynomial.polyval(float(q[lk.left.idx_q]), self._link_poly))
        J_h = self.robot.constraints.linkage_gradient(q)
        F_L, F_R = -slope * f, f  # on the joints' own coordinates, as the model's v for one-coordinate joints
        num = J_h[lk.left.idx_v] * F_L + J_h[lk.right.idx_v] * F_R
        return num / float(J_h @ J_h)

    def _wheel_slip(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        if self._constant:
            J_v = self._J_all_body @ self.robot.body_velocity(q, v)
        else:
            J_v = rolling_jacobian(self.robot.model, self._jdata, self._wheels, q) @ v
        return J_v.reshape(-1, 2)


def _second_half(t: np.ndarray) -> np.ndarray:
    t = np.asarray(t, dtype=float)
    return t >= t[0] + 0.5 * (t[-1] - t[0])


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if np.size(x) else float("nan")


def contact_report(t, lam_predicted, contact_force, jv, normal_predicted=None, normal_measured=None,
                   slip_threshold: float = SLIP_THRESHOLD_M_PER_S) -> dict:
    """Summary fields comparing the controller's contact forces with a friction plant's, and its slip.

    Parameters
    ----------
    t : ndarray, shape (N,)
        s.
    lam_predicted : ndarray, shape (N, m)
        The controller's lambda (N), what an ideal rolling constraint would carry.
    contact_force : ndarray, shape (N, m)
        The plant's contact forces on the same rows (N).
    jv : ndarray, shape (N, p) or (N, w, 2)
        Contact-point velocities, m/s. (N, w, 2): each wheel's (longitudinal, lateral) velocity
        (``MujocoPlant``'s ``wheel_slip``): a wheel's slip is the norm of its pair. (N, p): any
        rows (J(q) v): a row's slip is its absolute value.
    normal_predicted, normal_measured : ndarray, shape (N, s), optional
        Normal forces at the supports (N): the spatial balance's and the plant's.
    slip_threshold : float
        m/s; ``slip_detected`` when the largest slip exceeds it.

    Returns
    -------
    dict
        ``max_slip_m_per_s`` (max over time and wheels), ``max_lateral_slip_m_per_s`` (for (N, w, 2)
        input, else None), ``slip_detected``, ``slip_threshold_m_per_s``, and over the second half of
        the run (t >= (t_0 + t_end) / 2): ``contact_force_rms_error_N`` = rms over samples and rows of
        the difference, ``contact_force_rms_relative`` = that / rms of the predicted force; with the
        normal forces, ``normal_force_rms_error_N`` and ``normal_force_rms_relative`` likewise (None
        without them).
    """
    t = np.asarray(t, dtype=float)
    lam_p, lam_m = np.asarray(lam_predicted, dtype=float), np.asarray(contact_force, dtype=float)
    jv = np.asarray(jv, dtype=float)
    if lam_p.shape != lam_m.shape or lam_p.shape[0] != t.shape[0] or jv.shape[0] != t.shape[0]:
        raise ValueError(f"t {t.shape}, lam_predicted {lam_p.shape}, contact_force {lam_m.shape} and jv {jv.shape} "
                         "must have the same number of samples (and the forces the same rows)")
    if not (math.isfinite(slip_threshold) and slip_threshold > 0):
        raise OptionError(f"slip_threshold must be a positive speed in m/s, got {slip_threshold}",
                          option="slip_threshold", value=slip_threshold)
    lateral = None
    if jv.ndim == 3:
        slip = np.linalg.norm(jv, axis=2)
        lateral = float(np.abs(jv[:, :, 1]).max()) if jv.size else 0.0
    else:
        slip = np.abs(jv)
    max_slip = float(slip.max()) if slip.size else 0.0
    half = _second_half(t)
    err = _rms(lam_p[half] - lam_m[half])
    scale = _rms(lam_p[half])
    out = {
        "max_slip_m_per_s": max_slip,
        "max_lateral_slip_m_per_s": lateral,
        "slip_detected": bool(max_slip > slip_threshold),
        "slip_threshold_m_per_s": float(slip_threshold),
        "contact_force_rms_error_N": err,
        "contact_force_rms_relative": err / scale if scale > 0 else None,
        "normal_force_rms_error_N": None,
        "normal_force_rms_relative": None,
    }
    if normal_predicted is not None and normal_measured is not None:
        n_p, n_m = np.asarray(normal_predicted, dtype=float), np.asarray(normal_measured, dtype=float)
        if n_p.shape != n_m.shape or n_p.shape[0] != t.shape[0]:
            raise ValueError(f"normal_predicted {n_p.shape} and normal_measured {n_m.shape} must match, "
                             f"N = {t.shape[0]}")
        n_err, n_scale = _rms(n_p[half] - n_m[half]), _rms(n_p[half])
        out["normal_force_rms_error_N"] = n_err
        out["normal_force_rms_relative"] = n_err / n_scale if n_scale > 0 else None
    return out
