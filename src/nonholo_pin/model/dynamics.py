"""Dynamics terms of (1), from Pinocchio only (never hand-coded here).

All functions take the model's own (q, v) coordinates (Lie-group q and body-frame base velocity for a
planar root; textbook q and v = q' for the x-y-yaw root) and return fresh arrays, SI units (kg, m,
rad, N, N m).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

__all__ = [
    "mass_matrix",
    "coriolis_matrix",
    "coriolis_times_velocity",
    "nonlinear_effects",
    "gravity",
    "inverse_dynamics",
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
