"""Closed-form differential-drive model, for checking Pinocchio's terms (an oracle: no library code uses it).

Textbook coordinates q = (x, y, th, phi_1, ..., phi_k) (base frame pose, wheel angles in the order the
wheels are given), q' = v. The base frame must be the vehicle frame (origin at the axle midpoint,
x forward), as in the shipped ``urdf/diffdrive.urdf``. Every parameter is read from the URDF with
yourdfpy (forward kinematics over the URDF tree, link inertials), not from Pinocchio.

Kinetic energy, with S the first moment of all mass about the base origin (base axes) and I_O the
yaw inertia about it:

    T = 1/2 M (x'^2 + y'^2) + th' (x' s1(th) + y' s2(th)) + 1/2 I_O th'^2 + 1/2 sum_i I_a,i phi_i'^2
    s1 = -cos th S_y - sin th S_x,   s2 = cos th S_x - sin th S_y,

which needs wheels that are axisymmetric about their spin axis with their centre of mass on it
(checked). Motion stays in the plane, so G = 0. Lagrange's equations give
    C q' = (th'^2 s1', th'^2 s2', 0, 0, ...)   and the Christoffel C with C[0,2] = th' s1', C[1,2] = th' s2'.
Rolling rows of wheel i (centre p_i, spin axis a_i in the base frame, radius r_i), contact velocity
along the heading and across it:
    long_i = x' c + y' s - p_iy th' - r_i a_iy phi_i'
    lat_i  = -x' s + y' c + p_ix th' + r_i a_ix phi_i'.

The same terms in Pinocchio's planar-root coordinates follow from q'_tb = T(th) v_planar with
T = blockdiag(Rot(th), 1, I):  D_p = T^T D T,  C_p = T^T (D T' + C T),  J_p = J T  (:func:`to_planar`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nonholo_pin.errors import VehicleError
from nonholo_pin.model.urdf_params import link_inertias, link_poses, parse_urdf, rigid_links_in_root, wheel_radius

__all__ = ["DiffDriveParams", "diffdrive_params", "ClosedFormDiffDrive", "to_planar"]


@dataclass(frozen=True)
class DiffDriveParams:
    """Parameters of the closed-form model (SI units, base frame).

    Attributes
    ----------
    mass : float
        Total mass M, kg.
    first_moment : ndarray, shape (2,)
        S = sum m_k (x_k, y_k) over every link's centre of mass, kg m.
    yaw_inertia : float
        I_O, yaw inertia of the whole robot about the base origin, kg m^2.
    wheel_joints : tuple of str
    wheel_centres : ndarray, shape (k, 2)
        p_i, m.
    wheel_axes : ndarray, shape (k, 2)
        Horizontal spin axes a_i (unit).
    wheel_radii : ndarray, shape (k,)
        r_i, m.
    wheel_spin_inertia : ndarray, shape (k,)
        I_a,i, kg m^2.
    """

    mass: float
    first_moment: np.ndarray
    yaw_inertia: float
    wheel_joints: tuple[str, ...]
    wheel_centres: np.ndarray
    wheel_axes: np.ndarray
    wheel_radii: np.ndarray
    wheel_spin_inertia: np.ndarray


def diffdrive_params(xml: str, wheel_joints: tuple[str, ...], name: str = "<urdf>") -> DiffDriveParams:
    """Read the closed-form parameters from URDF text with yourdfpy."""
    urdf = parse_urdf(xml, name)
    poses = link_poses(urdf)
    inertias = {li.name: li for li in link_inertias(urdf)}
    rigid = rigid_links_in_root(urdf)
    wheel_links = {urdf.joint_map[j].child for j in wheel_joints}
    unknown = set(urdf.link_map) - rigid - wheel_links
    if any(n in inertias for n in unknown):
        raise VehicleError(f"closed-form diffdrive: links {sorted(unknown)} are neither base nor wheel",
                           vehicle="diffdrive")
    M, S, I_O = 0.0, np.zeros(2), 0.0
    for li in inertias.values():
        M += li.mass
        S += li.mass * li.com[:2]
        I_O += li.inertia[2, 2] + li.mass * (li.com[:2] @ li.com[:2])
    centres, axes, radii, spin = [], [], [], []
    for j in wheel_joints:
        joint = urdf.joint_map[j]
        T = poses[joint.child]
        a = T[:3, :3] @ (np.asarray(joint.axis, dtype=float) / np.linalg.norm(joint.axis))
        li = inertias[joint.child]
        off = li.com - T[:3, 3]
        if np.linalg.norm(off - (off @ a) * a) > 1e-12:
            raise VehicleError(f"closed-form diffdrive: wheel {j!r} has its centre of mass off its axis",
                               vehicle="diffdrive", joint=j)
        Ia = a @ li.inertia @ a
        P = np.eye(3) - np.outer(a, a)
        if np.abs(P @ li.inertia @ P - (np.trace(li.inertia) - Ia) / 2 * P).max() > 1e-12:
            raise VehicleError(f"closed-form diffdrive: wheel {j!r} is not axisymmetric about its spin axis",
                               vehicle="diffdrive", joint=j)
        centres.append(T[:2, 3])
        axes.append(a[:2])
        radii.append(wheel_radius(urdf, j, joint.axis))
        spin.append(Ia)
    return DiffDriveParams(
        mass=M,
        first_moment=S,
        yaw_inertia=I_O,
        wheel_joints=tuple(wheel_joints),
        wheel_centres=np.array(centres),
        wheel_axes=np.array(axes),
        wheel_radii=np.array(radii),
        wheel_spin_inertia=np.array(spin),
    )


class ClosedFormDiffDrive:
    """D, C, C q', G, J, R of a differential drive in closed form (textbook coordinates)."""

    def __init__(self, params: DiffDriveParams):
        self.p = params
        self.n = 3 + len(params.wheel_joints)

    def _s(self, th):
        Sx, Sy = self.p.first_moment
        c, s = np.cos(th), np.sin(th)
        return -c * Sy - s * Sx, c * Sx - s * Sy, s * Sy - c * Sx, -c * Sy - s * Sx  # s1, s2, s1', s2'

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        s1, s2, _, _ = self._s(q[2])
        D = np.zeros((self.n, self.n))
        D[0, 0] = D[1, 1] = self.p.mass
        D[0, 2] = D[2, 0] = s1
        D[1, 2] = D[2, 1] = s2
        D[2, 2] = self.p.yaw_inertia
        D[3:, 3:] = np.diag(self.p.wheel_spin_inertia)
        return D

    def coriolis_matrix(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        _, _, ds1, ds2 = self._s(q[2])
        C = np.zeros((self.n, self.n))
        C[0, 2] = qd[2] * ds1
        C[1, 2] = qd[2] * ds2
        return C

    def coriolis_times_velocity(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        _, _, ds1, ds2 = self._s(q[2])
        out = np.zeros(self.n)
        out[0], out[1] = qd[2] ** 2 * ds1, qd[2] ** 2 * ds2
        return out

    def gravity(self, q: np.ndarray) -> np.ndarray:
        return np.zeros(self.n)

    def constraint_jacobian(self, q: np.ndarray) -> np.ndarray:
        """All 2k rolling rows [long_1, lat_1, ...], shape (2k, n)."""
        c, s = np.cos(q[2]), np.sin(q[2])
        k = len(self.p.wheel_joints)
        J = np.zeros((2 * k, self.n))
        for i in range(k):
            (px, py), (ax, ay), r = self.p.wheel_centres[i], self.p.wheel_axes[i], self.p.wheel_radii[i]
            J[2 * i, :3] = c, s, -py
            J[2 * i, 3 + i] = -r * ay
            J[2 * i + 1, :3] = -s, c, px
            J[2 * i + 1, 3 + i] = r * ax
        return J

    def null_space(self, q: np.ndarray) -> np.ndarray:
        """R(q) for (v, omega), shape (n, 2); needs wheels on the axle line (p_ix = 0, a_ix = 0)."""
        c, s = np.cos(q[2]), np.sin(q[2])
        R = np.zeros((self.n, 2))
        R[0, 0], R[1, 0], R[2, 1] = c, s, 1.0
        for i in range(len(self.p.wheel_joints)):
            py, ay, r = self.p.wheel_centres[i, 1], self.p.wheel_axes[i, 1], self.p.wheel_radii[i]
            R[3 + i] = 1.0 / (r * ay), -py / (r * ay)
        return R


def to_planar(D, C, J, th: float, omega: float):
    """Textbook-coordinate terms -> Pinocchio planar-root coordinates (v_tb = T v_p).

    Returns D_p = T^T D T, C_p = T^T (D T' + C T), J_p = J T, with T = blockdiag(Rot(th), 1, I) and
    T' = omega dT/dth.
    """
    n = D.shape[0]
    c, s = np.cos(th), np.sin(th)
    T = np.eye(n)
    T[:2, :2] = [[c, -s], [s, c]]
    Td = np.zeros((n, n))
    Td[:2, :2] = omega * np.array([[-s, -c], [c, -s]])
    return T.T @ D @ T, T.T @ (D @ Td + C @ T), J @ T
