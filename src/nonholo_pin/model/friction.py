"""Friction use of each wheel, |tangential contact force| / (mu N), from lambda and the normal forces. See
docs/model.md ("Friction use").
"""

from __future__ import annotations

import numpy as np

__all__ = ["wheel_forces", "friction_use"]


def wheel_forces(constraints, lam: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """Tangential ground force on each wheel, (longitudinal, lateral), in N.

    Parameters
    ----------
    constraints : RollingConstraints
    lam : ndarray, shape (N, m)
        Multipliers, N.
    normal : ndarray, shape (N, k)
        Normal force on each wheel of ``constraints.wheels``, N.

    Returns
    -------
    ndarray, shape (N, k, 2)
    """
    wheels = [w.joint_name for w in constraints.wheels]
    lam = np.atleast_2d(lam)
    out = np.zeros((lam.shape[0], len(wheels), 2))
    slot = {(name, kind): (i, c) for i, name in enumerate(wheels) for c, kind in enumerate(("longitudinal", "lateral"))}
    shared = {}  # kept row -> (its wheel, dropped wheel, sign)
    for label, (k, sign) in constraints.duplicates.items():
        shared[k] = (slot[tuple(constraints.labels[k].rsplit(":", 1))], slot[tuple(label.rsplit(":", 1))], sign)
    for k, label in enumerate(constraints.labels):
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


def friction_use(forces: np.ndarray, normal: np.ndarray, mu: float) -> np.ndarray:
    """|f_t| / (mu N) per wheel, shape (N, k); inf where N <= 0 (the wheel lifts)."""
    ft = np.hypot(forces[..., 0], forces[..., 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        use = ft / (mu * normal)
    return np.where(normal > 0, use, np.inf)
