"""R2 = R Omega1 and d/dt(R2) u in the model's own coordinates (the paper's eq. (9)).

q' = R2(q) u with u = (u1, u2, free joint rates). The controller evaluates the same quantities in
body-frame base coordinates (where R is constant); these model-coordinate versions state the math
plainly and are what the tests check against finite differences.
"""

from __future__ import annotations

import numpy as np

__all__ = ["chained_null_space", "chained_null_space_dot_u"]


def _omega_full(transform, s, nf):
    W = np.eye(2 + nf)
    W[:2, :2] = transform.omega1(s)
    return W


def chained_null_space(robot, transform, q: np.ndarray) -> np.ndarray:
    """R2(q) = R(q) blockdiag(Omega1(s), I), shape (nv, 2 + nf): v = R2 u."""
    s = robot.vehicle_state(q)
    return robot.null_space(q) @ _omega_full(transform, s, len(robot.free_indices))


def chained_null_space_dot_u(robot, transform, q: np.ndarray, u: np.ndarray) -> np.ndarray:
    """(d/dt R2) u along the motion v = R2(q) u, shape (nv,).

    = R' nu + R Omega1' u with nu = Omega1 u; R' nu holds the rotation of the base block for the
    x-y-yaw root (T' R_b nu) and, for a steered vehicle, the change of R_b with the steering angle.
    """
    s = robot.vehicle_state(q)
    nf = len(robot.free_indices)
    nu = _omega_full(transform, s, nf) @ u
    d_omega_u = np.zeros(2 + nf)
    d_omega_u[:2] = transform.omega1_dot_u(s, u[:2])
    v_b = robot.null_space_body(q) @ nu
    # v' = R nu' + R' nu; with u' = 0, nu' = Omega1' u, so v' = R Omega1' u + R' Omega1 u = R2' u.
    return robot.model_acceleration(q, v_b, robot.body_acceleration(q, v_b, nu, d_omega_u))
