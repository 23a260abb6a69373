"""The torques a robot can carry at one state: affine maps of the constrained dynamics in tau, and the rows that
bound them (friction cones, normal-force floors, the lateral-acceleration barrier). See docs/feasibility.md.

At a fixed state (q, v) the constrained dynamics D a + h = B tau + J^T lambda, J a + gamma = 0 are linear in tau,
so the accelerations a, the constraint forces lambda and the normal forces N are affine in tau. Every row here is
written G tau <= g in newtons, so that a violation reads in N whatever the row.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["constrained_maps", "WheelRows", "wheel_rows", "cone_rows", "split_cone_rows", "split_ratios",
           "friction_use_exact", "scale_into_box", "barrier_row"]


def constrained_maps(D: np.ndarray, h: np.ndarray, B: np.ndarray, J: np.ndarray, gamma: np.ndarray):
    """The constrained dynamics at one state as affine maps of tau (Schur complement; the generic form).

    Parameters
    ----------
    D : ndarray, shape (nv, nv)
        Mass matrix.
    h : ndarray, shape (nv,)
        C(q, v) v + G(q).
    B : ndarray, shape (nv, r)
        Actuation.
    J : ndarray, shape (m, nv)
        Constraint Jacobian, full row rank.
    gamma : ndarray, shape (m,)
        J' v (the rows' drift).

    Returns
    -------
    a0 : (nv,), A : (nv, r), lam0 : (m,) N, L : (m, r), Pc : (nv, nv)
        a = a0 + A tau, lambda = lam0 + L tau; Pc = D^-1 - Y S^-1 Y^T the constrained inverse inertia
        (Y = D^-1 J^T, S = J Y).
    """
    c = np.linalg.cholesky(D)
    ci = np.linalg.inv(c)
    Dinv = ci.T @ ci
    Y = Dinv @ J.T
    Sinv = np.linalg.inv(J @ Y)
    lam0 = Sinv @ (J @ (Dinv @ h) - gamma)
    L = -Sinv @ (Y.T @ B)
    Pc = Dinv - Y @ Sinv @ Y.T
    return Dinv @ (J.T @ lam0 - h), Pc @ B, lam0, L, Pc


@dataclass(frozen=True)
class WheelRows:
    """Where each wheel's tangential force sits in lambda.

    ``long[i]``: row of wheel i's longitudinal force; ``lat[i]``: the row carrying its lateral force, with sign
    ``lat_sign[i]``; ``partner[i]``: the other wheel sharing that lateral row (a dependent row was dropped: the
    row carries the sum over the axle), or -1 where the row is the wheel's own.
    """

    long: tuple
    lat: tuple
    lat_sign: tuple
    partner: tuple


def wheel_rows(constraints) -> WheelRows:
    """:class:`WheelRows` of a robot's rolling constraints (their labels and dropped duplicates)."""
    names = [w.joint_name for w in constraints.wheels]
    row = {tuple(lab.rsplit(":", 1)): k for k, lab in enumerate(constraints.labels)}
    dropped = {tuple(lab.rsplit(":", 1)): ks for lab, ks in constraints.duplicates.items()}
    long, lat, sign, partner = [], [], [], []
    for n in names:
        long.append(row[(n, "longitudinal")])
        if (n, "lateral") in row:
            k = row[(n, "lateral")]
            lat.append(k)
            sign.append(1.0)
            owners = [names.index(m) for (m, _), (kk, _) in dropped.items() if kk == k]
            partner.append(owners[0] if owners else -1)
        else:
            k, s = dropped[(n, "lateral")]
            lat.append(k)
            sign.append(float(s))
            partner.append(next(names.index(m) for (m, _), kk in row.items() if kk == k))
    return WheelRows(tuple(long), tuple(lat), tuple(sign), tuple(partner))


def cone_rows(rows: WheelRows, lam0, L, N0, SN, tau0, mu: float, facets: int = 16):
    """Every wheel's friction cone |f_i| <= mu N_i as facets of an inscribed polygon, G tau <= g (N).

    The reported friction use of wheel i is |(x_i, y_i)| / mu with x_i = f_long,i / N_i and y_i =
    lambda_lat / (N_i + N_j) where the axle's lateral row is shared (each wheel's share in proportion to its
    normal force, equal use across the axle), y_i = f_lat,i / N_i where the row is its own. The facets
    cos(phi_k) x_i + sin(phi_k) y_i <= mu cos(pi / K) are ratios of affine functions of tau: linearised at tau0
    and multiplied by N_i(tau0) so that each row reads in newtons. For a wheel with its own row they are exact;
    for a shared row a sequential QP (re-linearised at its answer) converges to the exact cone.

    Parameters
    ----------
    rows : WheelRows
    lam0 : (m,), L : (m, r)
        lambda = lam0 + L tau, N.
    N0 : (ns,), SN : (ns, r)
        N = N0 + SN tau, the wheels first.
    tau0 : (r,)
        Linearisation point.
    mu : float
        Friction coefficient the cone keeps (a margin already applied).
    facets : int
        K; the polygon is conservative by at most 1 - cos(pi / K) (1.9 % for 16).

    Returns
    -------
    G : (k K, r), g : (k K,)
    """
    phi = 2 * np.pi * np.arange(facets) / facets
    c, s = np.cos(phi)[None, :, None], np.sin(phi)[None, :, None]
    mu_k = mu * math.cos(math.pi / facets)
    il, it = np.asarray(rows.long), np.asarray(rows.lat)
    k = len(il)
    sg = np.asarray(rows.lat_sign)[:, None]
    pt = np.asarray(rows.partner)
    N = N0 + SN @ tau0
    lam = lam0 + L @ tau0
    own = pt < 0
    j = np.where(own, np.arange(k), pt)
    Ni = np.maximum(N[:k], 1e-9)
    Sg = np.where(own, Ni, np.maximum(N[:k] + N[j], 1e-9))
    dNi = SN[:k]
    dS = np.where(own[:, None], dNi, dNi + SN[j])
    x0, y0 = lam[il] / Ni, sg[:, 0] * lam[it] / Sg
    gx = (L[il] - x0[:, None] * dNi) / Ni[:, None]
    gy = (sg * L[it] - y0[:, None] * dS) / Sg[:, None]
    G = Ni[:, None, None] * (c * gx[:, None, :] + s * gy[:, None, :])  # (k, K, r)
    g = Ni[:, None] * (mu_k - c[..., 0] * x0[:, None] - s[..., 0] * y0[:, None]) + G @ tau0
    return G.reshape(-1, L.shape[1]), g.reshape(-1)


def split_ratios(rows: WheelRows, N_wheels) -> np.ndarray:
    """rho_i: wheel i's share of its lateral row, N_i / (N_i + N_j) for a shared row (1 for its own, 0.5 where both
    lift), the normal forces clamped at 0 as in the run's friction use."""
    Np = np.maximum(np.asarray(N_wheels, dtype=float), 0.0)
    rho = np.ones(len(rows.long))
    for i, j in enumerate(rows.partner):
        if j >= 0:
            tot = Np[i] + Np[j]
            rho[i] = Np[i] / tot if tot > 0 else 0.5
    return rho


def split_cone_rows(rows: WheelRows, lam0, L, N0, SN, rho, mu: float, facets: int = 16):
    """The cone facets in newtons with the lateral split held at ``rho``: cos(phi_k) f_long,i + sin(phi_k) rho_i
    f_lat - mu cos(pi / K) N_i <= 0, affine in tau (no division by N_i: well conditioned where a wheel unloads;
    the least-violation problem uses them). Arguments as :func:`cone_rows`; returns G (k K, r), g (k K,)."""
    phi = 2 * np.pi * np.arange(facets) / facets
    cs = np.column_stack((np.cos(phi), np.sin(phi)))  # (K, 2)
    il, it = np.asarray(rows.long), np.asarray(rows.lat)
    k = len(il)
    c = (np.asarray(rows.lat_sign) * rho)[:, None]
    FT = np.stack((L[il], c * L[it]), axis=1)  # (k, 2, r)
    F0 = np.column_stack((lam0[il], c[:, 0] * lam0[it]))  # (k, 2)
    mu_k = mu * math.cos(math.pi / facets)
    G = (np.einsum("kc,icr->ikr", cs, FT) - mu_k * SN[:k, None, :]).reshape(-1, L.shape[1])
    g = -(np.einsum("kc,ic->ik", cs, F0) - mu_k * N0[:k, None]).reshape(-1)
    return G, g


def friction_use_exact(rows: WheelRows, lam, N_wheels, mu: float) -> np.ndarray:
    """Friction use |f_i| / (mu N_i) per wheel with the proportional split of a shared row (inf where N_i <= 0).

    The same quantity as the run's ``friction_use`` (:func:`nonholo_pin.model.friction.wheel_forces`).
    """
    Nw = np.asarray(N_wheels, dtype=float)
    Np = np.maximum(Nw, 0.0)
    use = np.empty(len(rows.long))
    for i, (kl, kt, s, j) in enumerate(zip(rows.long, rows.lat, rows.lat_sign, rows.partner)):
        rho = 1.0
        if j >= 0:
            tot = Np[i] + Np[j]
            rho = Np[i] / tot if tot > 0 else 0.5
        use[i] = math.hypot(lam[kl], s * rho * lam[kt]) / (mu * Nw[i]) if Nw[i] > 0 else math.inf
    return use


def scale_into_box(tau_b: np.ndarray, tau_p: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[float, np.ndarray]:
    """(alpha, tau): the largest alpha in [0, 1] with lo <= tau_b + alpha (tau_p - tau_b) <= hi, and that torque.

    Along that segment the commanded reduced acceleration is scaled uniformly when ``tau_b`` is the torque of
    zero acceleration (docs/feasibility.md, "Direction"). Closed form: alpha = min over the actuators of the
    distance to the bound on d_i's side over d_i, d = tau_p - tau_b. Where ``tau_b`` itself is outside the box,
    alpha = 0 and tau = tau_b clipped (no direction-keeping torque exists; the QP decides).

    Parameters
    ----------
    tau_b, tau_p, lo, hi : ndarray, shape (r,)
        N m (N for a prismatic actuator).
    """
    if np.all((tau_p >= lo) & (tau_p <= hi)):
        return 1.0, tau_p.copy()
    if np.any(tau_b < lo) or np.any(tau_b > hi):
        return 0.0, np.clip(tau_b, lo, hi)
    d = tau_p - tau_b
    alpha = 1.0
    for di, b, l, u in zip(d.tolist(), tau_b.tolist(), lo.tolist(), hi.tolist()):
        if di > 0:
            alpha = min(alpha, (u - b) / di)
        elif di < 0:
            alpha = min(alpha, (l - b) / di)
    alpha = max(0.0, alpha)
    return alpha, np.clip(tau_b + alpha * d, lo, hi)  # the clip removes rounding only


def barrier_row(V: float, W: float, nu_dot: np.ndarray, a_lat_max: float, rate: float, mass: float):
    """(G (r,), g): the lateral-acceleration barrier as one row G tau <= g, in N.

    h = a_lat,max - |V W| >= 0 is kept forward invariant by h' + rate h >= 0 (an exponential control barrier),
    h' = -sign(V W) (V' W + V W') with (V', W') = ``nu_dot[:2]`` [tau; 1]; the row is scaled by mass / rate so
    that it reads in newtons.

    Parameters
    ----------
    V, W : float
        Forward speed m/s, yaw rate rad/s.
    nu_dot : ndarray, shape (k, r + 1)
        [P A, P a0]: the reduced accelerations affine in tau.
    a_lat_max : float
        m/s^2.
    rate : float
        1/s.
    mass : float
        kg.
    """
    sgn = 1.0 if V * W >= 0 else -1.0
    row = (sgn * mass / rate) * (W * nu_dot[0] + V * nu_dot[1])
    return row[:-1], mass * (a_lat_max - abs(V * W)) - row[-1]
