"""Normal forces at the supports from the spatial Newton-Euler balance of the robot on a free-flyer model, split by
equal springs over more than three supports. See docs/model.md ("Normal forces").
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from ..errors import OptionError, VehicleError
from .dynamics import rnea_many

__all__ = ["GroundLoads", "ground_loads", "stance_problem", "stance_text", "COLLINEAR_TOL"]

#: Smallest spread (m) of the supports across their best-fit line for a stance that can carry a moment.
COLLINEAR_TOL = 1e-6


def _stance_matrix(xy: np.ndarray) -> np.ndarray:
    """K (ns, 3) mapping (F_z, M_Gx, M_Gy) to the equal-springs normal forces."""
    A = np.column_stack([np.ones(len(xy)), xy[:, 0], xy[:, 1]])
    # A^T N = (sum N, sum x N, sum y N) = (F_z, -M_Gy, M_Gx) = P (F_z, M_Gx, M_Gy)
    P = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
    return A @ np.linalg.solve(A.T @ A, P)


def stance_problem(supports) -> str | None:
    """Why these supports cannot carry a robot (fewer than three, or all on one line), or None."""
    pts = "; ".join(f"{s.name} ({s.kind}) at ({s.position[0]:.4g}, {s.position[1]:.4g}) m" for s in supports)
    advice = ("add the contacts the description leaves out (--support X,Y, supports=[(x, y)] in the base frame), or "
              "a caster to the URDF (a fixed joint to a link with a sphere touching the wheels' ground plane), so "
              "that at least three supports span a triangle around the centre of mass")
    if len(supports) < 3:
        return (f"no stable stance: {len(supports)} support(s) found ({pts or 'none'}); a robot needs at least "
                f"three supports not on one line to stand: {advice}")
    xy = np.array([s.position[:2] for s in supports], dtype=float)
    spread = np.linalg.svd(xy - xy.mean(axis=0), compute_uv=False)
    if spread[-1] < COLLINEAR_TOL:
        return (f"no stable stance: the {len(supports)} supports lie on one line ({pts}); they cannot carry a roll "
                f"or pitch moment: {advice}")
    return None


def ground_loads(robot) -> tuple[GroundLoads | None, str]:
    """(GroundLoads, "N supports: ...") of the robot, or (None, why it has no stance) where its supports cannot
    carry it: the description leaves out its casters (the controller and the plant need no normal forces)."""
    supports = robot.supports
    why = stance_problem(supports)
    if why is not None:
        return None, why
    loads = GroundLoads(robot, supports)
    return loads, stance_text(robot, loads)


def stance_text(robot, loads: GroundLoads | None) -> str:
    """The summary's ``stance``: the supports that carry the robot, or why it has none."""
    if loads is not None:
        return f"{len(loads.supports)} supports: {', '.join(loads.names)}"
    return stance_problem(robot.supports) or "no stance"


class GroundLoads:
    """Normal forces of the ground on the robot's supports along a planar motion.

    Parameters
    ----------
    robot : Robot
        A loaded robot (either root).
    supports : sequence of Support, optional
        Default :func:`nonholo_pin.model.supports.find_supports` (wheels first).

    Attributes
    ----------
    supports : list of Support
    names : list of str
        Support names, in the column order of :meth:`normal_forces`.
    mass : float
        Total mass, kg.
    gravity : float
        |g|, m/s^2 (Pinocchio's model gravity).
    model : pinocchio.Model
        The free-flyer model (root joint first, then the URDF's joints by name).

    Raises
    ------
    VehicleError
        Fewer than three supports or all of them on one line: no stable stance (``.supports`` holds
        their names).

    Notes
    -----
    Not thread-safe: the methods reuse one set of work arrays.
    """

    def __init__(self, robot, supports=None):
        self.robot = robot
        self.supports = list(robot.supports if supports is None else supports)
        self.names = [s.name for s in self.supports]
        self._check_stance()
        self.ground_height = float(robot.ground_height)
        self.model = pin.buildModelFromXML(robot.locked_xml, pin.JointModelFreeFlyer())
        self.data = self.model.createData()
        self.mass = float(pin.computeTotalMass(self.model))
        self.gravity = float(np.linalg.norm(self.model.gravity.linear))
        xy = np.array([s.position[:2] for s in self.supports], dtype=float)
        self._xy = xy
        self._K = _stance_matrix(xy)
        self._K.flags.writeable = False
        self._map_joints(robot.model)
        self._q = pin.neutral(self.model)
        self._v = np.zeros(self.model.nv)
        self._a = np.zeros(self.model.nv)
        self._w = np.zeros(3)
        self._body_velocity = robot.root_coordinates.body_velocity
        self._body_acceleration = robot.root_coordinates.body_acceleration
        self._accel_map = None  # (K W, E, lower-triangle indices) of acceleration_map, built on first use

    # ------------------------------------------------------------------ construction
    def _check_stance(self):
        why = stance_problem(self.supports)
        if why is not None:
            raise VehicleError(why, supports=list(self.names))

    def _map_joints(self, rmodel: pin.Model):
        """Index maps from the robot's (q, v) to the free-flyer model's, joint by joint (by name)."""
        same_q_src, same_q_dst, v_src, v_dst = [], [], [], []
        self._angle_to_cs = []  # (src idx_q, dst idx_q): plain angle -> (cos, sin)
        self._cs_to_angle = []  # (src idx_q, dst idx_q): (cos, sin) -> plain angle
        for j in range(2, self.model.njoints):
            name = self.model.names[j]
            if not rmodel.existJointName(name):
                raise VehicleError(f"joint {name!r} of the free-flyer model is missing from the robot's model",
                                   joint=name)
            jr = rmodel.joints[rmodel.getJointId(name)]
            jf = self.model.joints[j]
            if jr.nv != jf.nv:
                raise VehicleError(f"joint {name!r}: nv {jr.nv} in the robot's model, {jf.nv} in the free-flyer one",
                                   joint=name)
            v_src.extend(range(jr.idx_v, jr.idx_v + jr.nv))
            v_dst.extend(range(jf.idx_v, jf.idx_v + jf.nv))
            if jr.nq == jf.nq:
                same_q_src.extend(range(jr.idx_q, jr.idx_q + jr.nq))
                same_q_dst.extend(range(jf.idx_q, jf.idx_q + jf.nq))
            elif jr.nq == 1 and jf.nq == 2:
                self._angle_to_cs.append((jr.idx_q, jf.idx_q))
            elif jr.nq == 2 and jf.nq == 1:
                self._cs_to_angle.append((jr.idx_q, jf.idx_q))
            else:
                raise VehicleError(f"joint {name!r}: nq {jr.nq} in the robot's model, {jf.nq} in the free-flyer one",
                                   joint=name)
        self._qs, self._qd = np.array(same_q_src, dtype=int), np.array(same_q_dst, dtype=int)
        self._vs, self._vd = np.array(v_src, dtype=int), np.array(v_dst, dtype=int)

    # ------------------------------------------------------------------ hot path
    def _rnea(self, q, v, a) -> np.ndarray:
        """tau_ff[:6] = (f, m_O) for the robot's (q, v, a); v_b and a_b from the root strategy."""
        qf, vf, af = self._q, self._v, self._a
        qf[self._qd] = q[self._qs]
        for s, d in self._angle_to_cs:
            qf[d] = math.cos(q[s])
            qf[d + 1] = math.sin(q[s])
        for s, d in self._cs_to_angle:
            qf[d] = math.atan2(q[s + 1], q[s])
        vb = self._body_velocity(q, v)
        ab = self._body_acceleration(q, v, a)
        vf[0], vf[1], vf[5] = vb[0], vb[1], vb[2]
        af[0], af[1], af[5] = ab[0], ab[1], ab[2]
        vf[self._vd] = v[self._vs]
        af[self._vd] = a[self._vs]
        return pin.rnea(self.model, self.data, qf, vf, af)[:6]

    def _ground_wrench(self, q, v, a, base=None) -> np.ndarray:
        """(F_z, M_Gx, M_Gy) into the work array; ``base`` (3,): (fx, fy, mz) that actuators apply at the
        base origin (body axes), which the ground then does not supply."""
        t = self._rnea(q, v, a)
        w = self._w
        fx, fy = (t[0], t[1]) if base is None else (t[0] - base[0], t[1] - base[1])
        w[0] = t[2]
        w[1], w[2] = self._moment_about_ground(t, fx, fy)
        return w

    def _moment_about_ground(self, t, fx: float, fy: float) -> tuple[float, float]:
        """(M_Gx, M_Gy): m_O + (O - G) x f with O - G = (0, 0, -ground_height), for the horizontal force (fx, fy)."""
        h = self.ground_height
        return t[3] + h * fy, t[4] - h * fx

    # ------------------------------------------------------------------ public
    def wrench(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """The ground's total wrench on the robot about G = (0, 0, ground height), base axes.

        Parameters
        ----------
        q : ndarray, shape (nq,)
        v, a : ndarray, shape (nv,)
            The robot's own coordinates (``robot.model``), a = v'.

        Returns
        -------
        ndarray, shape (6,)
            (F N, M_G N m): force first, then moment about G.
        """
        t = self._rnea(q, v, a)
        return np.array([t[0], t[1], t[2], *self._moment_about_ground(t, t[0], t[1]), t[5]])

    def normal_forces(self, q: np.ndarray, v: np.ndarray, a: np.ndarray, base_force=None) -> np.ndarray:
        """Normal forces N (ns,) in N, in :attr:`names` order (negative: that support lifts).

        Parameters
        ----------
        q : ndarray, shape (nq,)
        v, a : ndarray, shape (nv,)
            The robot's own coordinates, a = v'.
        base_force : ndarray, shape (3,), optional
            (fx N, fy N, mz N m) applied by actuators on the base coordinates at the base origin, body axes
            (see :meth:`normal_forces_many`).
        """
        return self._K @ self._ground_wrench(q, v, a, base_force)

    def normal_forces_many(self, Q: np.ndarray, V: np.ndarray, A: np.ndarray, base_force=None) -> np.ndarray:
        """Normal forces along a logged motion.

        The free-flyer states are built column-wise (the same index maps and root conversions as
        :meth:`wrench`) and the RNEA runs once over all instants (:func:`~nonholo_pin.model.dynamics.rnea_many`):
        :meth:`normal_forces` at every instant.

        Parameters
        ----------
        Q : ndarray, shape (N, nq)
        V, A : ndarray, shape (N, nv)
        base_force : ndarray, shape (N, 3), optional
            (fx N, fy N, mz N m) applied by actuators on the base coordinates (``actuated="all"``) at
            the base origin, body axes: the ground supplies the rest of the wrench, and a horizontal
            force applied above the ground shifts load between the supports.

        Returns
        -------
        ndarray, shape (N, ns)
            N.
        """
        Q, V, A = (np.asarray(X, dtype=float) for X in (Q, V, A))
        if not (len(Q) == len(V) == len(A)):
            raise ValueError(f"Q, V, A must have the same number of rows, got {len(Q)}, {len(V)}, {len(A)}")
        n = len(Q)
        Qf = np.tile(pin.neutral(self.model), (n, 1))
        Vf, Af = np.zeros((n, self.model.nv)), np.zeros((n, self.model.nv))
        Qf[:, self._qd] = Q[:, self._qs]
        for src, dst in self._angle_to_cs:
            Qf[:, dst], Qf[:, dst + 1] = np.cos(Q[:, src]), np.sin(Q[:, src])
        for src, dst in self._cs_to_angle:
            Qf[:, dst] = np.arctan2(Q[:, src + 1], Q[:, src])
        rc = self.robot.root_coordinates
        if rc.body_frame_velocity:
            Vb, Ab = V, A
        else:
            Vb = np.array([rc.body_velocity(q, v) for q, v in zip(Q, V)]).reshape(n, -1)
            Ab = np.array([rc.body_acceleration(q, v, a) for q, v, a in zip(Q, V, A)]).reshape(n, -1)
        Vf[:, [0, 1, 5]], Af[:, [0, 1, 5]] = Vb[:, :3], Ab[:, :3]
        Vf[:, self._vd], Af[:, self._vd] = V[:, self._vs], A[:, self._vs]
        t = rnea_many(self.model, Qf, Vf, Af)
        fx, fy = (t[:, 0], t[:, 1]) if base_force is None else (t[:, 0] - base_force[:, 0], t[:, 1] - base_force[:, 1])
        h = self.ground_height
        W = np.column_stack((t[:, 2], t[:, 3] + h * fy, t[:, 4] - h * fx))
        return W @ self._K.T

    def acceleration_map(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N_b (ns,), T (ns, nv)): the normal forces N(a) = N_b + T a at (q, v), affine in the acceleration.

        The balance is one RNEA on the free-flyer model, affine in a: N_b is :meth:`normal_forces` at a = 0 and
        T = K W M_ff[:6] E, with M_ff the free-flyer mass matrix at the planar pose, E the map of the robot's
        acceleration into the free-flyer's and W taking the base wrench to (F_z, M_Gx, M_Gy) about the ground
        point. Planar root with body-frame velocity only (``a`` is then the body-frame acceleration).

        Raises
        ------
        OptionError
            A root whose velocity is not in the body frame (the map would need the root's own Jacobian).
        """
        if not self.robot.root_coordinates.body_frame_velocity:
            raise OptionError(f"the normal forces' acceleration map needs the planar root; this robot's root is "
                              f"{self.robot.root!r}", option="root", value=self.robot.root)
        nb = self.normal_forces(q, v, np.zeros(self.robot.nv))  # fills self._q, the free-flyer configuration
        if self._accel_map is None:
            h = self.ground_height
            W = np.array([[0, 0, 1, 0, 0, 0], [0, h, 0, 1, 0, 0], [-h, 0, 0, 0, 1, 0]], dtype=float)
            E = np.zeros((self.model.nv, self.robot.nv))
            E[0, 0] = E[1, 1] = E[5, 2] = 1.0
            E[self._vd, self._vs] = 1.0
            self._accel_map = (self._K @ W, E, np.tril_indices(6, -1))
        KW, E, low = self._accel_map
        M6 = pin.crba(self.model, self.data, self._q)[:6].copy()  # upper triangle: complete the 6 x 6 block
        M6[:, :6][low] = M6[:, :6].T[low]
        return nb, KW @ (M6 @ E)

    def at_rest(self, q: np.ndarray | None = None) -> np.ndarray:
        """Normal forces (ns,) in N with v = a = 0 at q (default ``robot.neutral()``)."""
        q = self.robot.neutral() if q is None else np.asarray(q, dtype=float)
        z = np.zeros(self.robot.nv)
        return self.normal_forces(q, z, z)

    def stance_margin(self, q: np.ndarray | None = None) -> float:
        """min_i N_i at rest divided by m g (dimensionless; negative when the robot cannot stand at q).

        Parameters
        ----------
        q : ndarray, shape (nq,), optional
            Default ``robot.neutral()``.
        """
        return float(self.at_rest(q).min() / (self.mass * self.gravity))

    def describe(self) -> list[str]:
        """One line per support: name, kind, position (m) and normal force at rest (N)."""
        n = self.at_rest()
        return [f"{s.name:<28} {s.kind:<8} x = {s.position[0]: .4f}  y = {s.position[1]: .4f} m   N = {f:.3f} N at rest"
                for s, f in zip(self.supports, n)]
