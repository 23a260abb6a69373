"""Dynamics terms of (1), from Pinocchio only (never hand-coded here).

All functions take the model's own (q, v) coordinates (Lie-group q and body-frame base velocity for a
planar root; textbook q and v = q' for the x-y-yaw root) and return fresh arrays, SI units (kg, m,
rad, N, N m).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..linalg import solve_spd

__all__ = [
    "rnea_many",
    "mass_matrix",
    "coriolis_matrix",
    "coriolis_times_velocity",
    "nonlinear_effects",
    "gravity",
    "inverse_dynamics",
    "constrained_forward_dynamics",
    "constrained_forward_dynamics_cpp",
    "constrained_acceleration_cpp",
    "HAS_CPP_KKT",
]


def mass_matrix(model: pin.Model, data: pin.Data, q: np.ndarray) -> np.ndarray:
    """D(q) from CRBA, symmetrised (CRBA fills the upper triangle only); shape (nv, nv)."""
    M = pin.crba(model, data, q)
    return np.triu(M) + np.triu(M, 1).T


def coriolis_matrix(model: pin.Model, data: pin.Data, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """C(q, v) with D' - 2C skew-symmetric; shape (nv, nv)."""
    return pin.computeCoriolisMatrix(model, data, q, v).copy()


def nonlinear_effects(model: pin.Model, data: pin.Data, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """C(q, v) v + G(q); shape (nv,)."""
    return pin.nonLinearEffects(model, data, q, v).copy()


def gravity(model: pin.Model, data: pin.Data, q: np.ndarray) -> np.ndarray:
    """G(q); shape (nv,)."""
    return pin.computeGeneralizedGravity(model, data, q).copy()


def coriolis_times_velocity(model: pin.Model, data: pin.Data, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """C(q, v) v, computed as rnea(q, v, 0) - G(q); shape (nv,)."""
    return pin.rnea(model, data, q, v, np.zeros(model.nv)) - gravity(model, data, q)


def inverse_dynamics(
    model: pin.Model, data: pin.Data, q: np.ndarray, v: np.ndarray, a: np.ndarray
) -> np.ndarray:
    """D(q) a + C(q, v) v + G(q) by RNEA; shape (nv,)."""
    return pin.rnea(model, data, q, v, a).copy()


def constrained_forward_dynamics(
    model: pin.Model,
    data: pin.Data,
    q: np.ndarray,
    v: np.ndarray,
    f: np.ndarray,
    J: np.ndarray,
    gamma: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Solve the KKT system of (1)-(2) by its Schur complement.

    a_free = D^-1 (f - h) by ABA, D^-1 from ``computeMinverse``; then
    (J D^-1 J^T) lambda = -gamma - J a_free (Cholesky, LAPACK dposv) and a = a_free + D^-1 J^T lambda.

    Parameters
    ----------
    f : ndarray, shape (nv,)
        Generalized force B tau.
    J : ndarray, shape (m, nv)
        Constraint Jacobian (full row rank).
    gamma : ndarray, shape (m,)
        Drift so that J a + gamma = 0.

    Returns
    -------
    a : ndarray, shape (nv,)
        Acceleration (model's velocity coordinates).
    lam : ndarray, shape (m,)
        Multipliers with D a + h = f + J^T lam (newtons for contact-velocity rows).
    """
    a_free = pin.aba(model, data, q, v, f)
    DinvJt = pin.computeMinverse(model, data, q) @ J.T
    lam = solve_spd(J @ DinvJt, -gamma - J @ a_free, "the constraint matrix J D^-1 J^T (dependent constraint rows)")
    return a_free + DinvJt @ lam, lam


#: Pinocchio still ships the J/gamma overload of forwardDynamics (labelled unsupported since 4.0).
HAS_CPP_KKT = True
try:  # probe once: a release that drops the overload makes the plant fall back to the Python solve
    _m = pin.Model()
    _m.addJoint(0, pin.JointModelPX(), pin.SE3.Identity(), "probe")
    _m.appendBodyToJoint(1, pin.Inertia.FromSphere(1.0, 0.1), pin.SE3.Identity())
    _d = _m.createData()
    pin.forwardDynamics(_m, _d, np.zeros(1), np.zeros(1), np.zeros(1), np.ones((1, 1)), np.zeros(1), 0.0)
    pin.crba(_m, _d, np.zeros(1))
    pin.nonLinearEffects(_m, _d, np.zeros(1), np.zeros(1))
    pin.forwardDynamics(_m, _d, np.zeros(1), np.ones((1, 1)), np.zeros(1), 0.0)
except Exception:  # pragma: no cover - depends on the installed Pinocchio
    HAS_CPP_KKT = False


def constrained_forward_dynamics_cpp(
    model: pin.Model,
    data: pin.Data,
    q: np.ndarray,
    v: np.ndarray,
    f: np.ndarray,
    J: np.ndarray,
    gamma: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """The same KKT solve as :func:`constrained_forward_dynamics`, in Pinocchio's C++.

    ``pin.forwardDynamics(model, data, q, v, f, J, gamma, 0.0)`` solves J a + gamma = 0,
    D a + h = f + J^T lambda (docs/simulation.md, "The ideal plant"; multipliers in ``data.lambda_c``, same sign). It
    reports no failure: with dependent rows it returns one of the many multipliers silently, so use
    it only where J's full row rank is known (a constant J checked once: :class:`ConstrainedPlant`);
    the Python solve, which checks its Cholesky factor, is the reference the tests compare it with.
    """
    a = pin.forwardDynamics(model, data, q, v, f, J, gamma, 0.0)
    return a.copy(), data.lambda_c.copy()


def constrained_acceleration_cpp(
    model: pin.Model,
    data: pin.Data,
    q: np.ndarray,
    v: np.ndarray,
    f: np.ndarray,
    J: np.ndarray,
    gamma: np.ndarray,
) -> np.ndarray:
    """a of :func:`constrained_forward_dynamics_cpp` (the multipliers stay in ``data.lambda_c``), cheaper.

    ``crba`` + ``nonLinearEffects`` + the overload ``forwardDynamics(model, data, f, J, gamma)`` that
    reads D and h from ``data``: the same solve without the rest of ``computeAllTerms`` (Jacobians,
    centre of mass, energies), about 10 % faster on the shipped robots. Same conditions of use: J of
    known full row rank. Returns a fresh array; ``data.lambda_c`` is overwritten by the next call.
    """
    pin.crba(model, data, q)
    pin.nonLinearEffects(model, data, q, v)
    return pin.forwardDynamics(model, data, f, J, gamma, 0.0)


_HAS_BATCHED_RNEA = hasattr(pin, "rneaInParallel") and hasattr(pin, "ModelPool")


def rnea_many(model: pin.Model, Q: np.ndarray, V: np.ndarray, A: np.ndarray) -> np.ndarray:
    """RNEA at N states: row i is ``pin.rnea(model, data, Q[i], V[i], A[i])``; shape (N, nv), N / N m.

    One call of Pinocchio's batched RNEA (``rneaInParallel`` on one thread: the same C++ RNEA column by
    column, bit for bit equal to the single calls, without N Python round trips); a Pinocchio built
    without it gets the loop. Q (N, nq), V and A (N, nv), model coordinates.
    """
    Q, V, A = (np.ascontiguousarray(X, dtype=float) for X in (Q, V, A))
    out = np.empty((len(Q), model.nv))
    if not len(Q):
        return out
    if _HAS_BATCHED_RNEA:
        # C-ordered (N, n) arrays are Eigen's column-major (n, N) matrices as they are: no copy either way
        pin.rneaInParallel(1, pin.ModelPool(model, 1), Q.T, V.T, A.T, out.T)
        return out
    data = model.createData()
    for k, (q, v, a) in enumerate(zip(Q, V, A)):
        out[k] = pin.rnea(model, data, q, v, a)
    return out
