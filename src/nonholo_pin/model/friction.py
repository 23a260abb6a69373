"""Friction use of each wheel, |tangential contact force| / (mu N), from lambda and the normal forces. See
docs/model.md ("Friction use").
"""

from __future__ import annotations

import numpy as np

__all__ = ["wheel_forces", "split_by_null_space", "friction_use"]


def wheel_forces(constraints, lam: np.ndarray, normal: np.ndarray, Q: np.ndarray | None = None) -> np.ndarray:
    """Tangential ground force on each wheel, (longitudinal, lateral), in N.

    Parameters
    ----------
    constraints : RollingConstraints
    lam : ndarray, shape (N, m)
        Multipliers, N (a linkage row's, the last, is no wheel's: left out).
    normal : ndarray, shape (N, k)
        Normal force on each wheel of ``constraints.wheels``, N.
    Q : ndarray, shape (N, nq), optional
        The configurations: needed where a steered wheel's row was dropped (``constraints.steered_dropped``), whose
        dependence on the kept rows changes with the steering (:func:`split_by_null_space`).

    Returns
    -------
    ndarray, shape (N, k, 2)
    """
    if constraints.steered_dropped:
        if Q is None:
            raise ValueError("wheel_forces: a steered wheel's row was dropped; the split needs the configurations Q")
        return split_by_null_space(constraints, lam, normal, Q)
    wheels = [w.joint_name for w in constraints.wheels]
    lam = np.atleast_2d(lam)
    out = np.zeros((lam.shape[0], len(wheels), 2))
    slot = {(name, kind): (i, c) for i, name in enumerate(wheels) for c, kind in enumerate(("longitudinal", "lateral"))}
    shared = {}  # kept row -> (its wheel, dropped wheel, sign)
    for label, (k, sign) in constraints.duplicates.items():
        shared[k] = (slot[tuple(constraints.labels[k].rsplit(":", 1))], slot[tuple(label.rsplit(":", 1))], sign)
    for k, label in enumerate(constraints.labels):
        if k == constraints.linkage_row:
            continue
        i, c = slot[tuple(label.rsplit(":", 1))]
        if k not in shared:
            out[:, i, c] = lam[:, k]
            continue
        (i, c), (j, d), sign = shared[k]
        Ni, Nj = np.maximum(normal[:, i], 0.0), np.maximum(normal[:, j], 0.0)
        total = Ni + Nj
        share = np.divide(Ni, total, out=np.full_like(total, 0.5), where=total > 0)
        out[:, i, c] = share * lam[:, k]
        out[:, j, d] = sign * (1.0 - share) * lam[:, k]
    return out


def split_by_null_space(constraints, lam: np.ndarray, normal: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """:func:`wheel_forces` where the dropped rows' dependence varies with the state: the forces f on all 2k rolling
    rows that the kept multipliers stand for (J_all^T f = J_kept^T lambda) and that minimise
    sum_i |f_t,i|^2 / N_i: f = f_0 - Z (Z^T W Z)^-1 Z^T W f_0, f_0 the kept rows' lambda (zero on the dropped ones),
    Z a basis of null(J_all^T) at the state, W = diag(1 / N_i) per wheel (N_i at least 1e-9 of the largest: a lifted
    wheel takes almost none). Z is found among the rows that own no column (a longitudinal row owns its wheel's spin
    column: it is in no null vector), from their left singular vectors of singular value below 1e-9 of the largest
    (taken from the rows themselves: the Gram matrix's eigenvalues carry rounding of 1e-16 of the largest, above
    the square of that threshold, and would find the null directions by luck).

    Two coaxial wheels' shared lateral row gives Z = (lateral_1 - sign lateral_2) and the split in proportion to
    their normal forces (the rule for a constant duplicate); an Ackermann car's front lateral rows, concurrent with
    the rear axle's in one point on its linkage, give a second direction, whose split this rule decides alike.
    """
    lam = np.atleast_2d(lam)
    J = constraints.all_rows_body_many(Q)  # (N, 2k, nv)
    N, rows2 = J.shape[:2]
    f0 = np.zeros((N, rows2))
    f0[:, constraints.rows] = lam[:, :len(constraints.rows)]
    # a row alone in a column (a wheel's longitudinal row and its spin) takes part in no null vector: the null
    # space is the other rows' left singular vectors of singular value below 1e-9 of the largest
    J0 = J[0] if N else np.zeros((rows2, 0))
    owner = [i for i in range(rows2) if any(J0[i, c] != 0.0 and not np.any(np.delete(J0[:, c], i))
                                            for c in range(J0.shape[1]))]
    rest = [i for i in range(rows2) if i not in owner]
    f = f0.copy()
    if rest and N:
        Js = J[:, rest]
        U, sv, _ = np.linalg.svd(Js)  # U (N, r, r); sv descending, min(r, nv) of them
        sv = np.concatenate((sv, np.zeros((N, max(0, len(rest) - sv.shape[1])))), axis=1)
        null = sv <= 1e-9 * sv[:, :1]
        vec = U[:, :, ::-1]  # the null vectors first, as below
        null = null[:, ::-1]
        nrm = np.maximum(np.asarray(normal, dtype=float), 1e-9 * np.maximum(np.abs(normal).max(axis=1, keepdims=True),
                                                                              1.0))
        w = np.repeat(1.0 / nrm, 2, axis=1)[:, rest]  # (N, r): both rows of a wheel weigh 1 / N_i
        for d in np.unique(null.sum(axis=1)):
            if d == 0:
                continue
            idx = np.nonzero(null.sum(axis=1) == d)[0]
            Z = vec[idx][:, :, :d]  # the smallest singular values first: the null vectors
            WZ = w[idx, :, None] * Z
            G = Z.transpose(0, 2, 1) @ WZ  # Z^T W Z
            rhs = WZ.transpose(0, 2, 1) @ f0[idx][:, rest, None]
            f[np.ix_(idx, rest)] -= (Z @ np.linalg.solve(G, rhs))[:, :, 0]
    return f.reshape(N, rows2 // 2, 2)


def friction_use(forces: np.ndarray, normal: np.ndarray, mu: float) -> np.ndarray:
    """|f_t| / (mu N) per wheel, shape (N, k); inf where N <= 0 (the wheel lifts)."""
    ft = np.hypot(forces[..., 0], forces[..., 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        use = ft / (mu * normal)
    return np.where(normal > 0, use, np.inf)
