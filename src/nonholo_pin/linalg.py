"""Small dense solves with their failure checked: every LAPACK status is read, and a numerically
singular matrix is refused even when LAPACK reports success (a rounding-level pivot)."""

from __future__ import annotations

import numpy as np
from scipy.linalg.lapack import dgesv as _dgesv
from scipy.linalg.lapack import dposv as _dposv

from .errors import SimulationError

__all__ = ["solve_spd", "solve_general", "cholesky_many", "cholesky_solve_many", "PIVOT_RATIO"]

#: A Cholesky factor whose smallest diagonal entry is below PIVOT_RATIO times its largest means a
#: condition number above about 1 / PIVOT_RATIO^2 (1e12): singular for this purpose (rows of J are unit
#: contact directions and their Gram matrices are well conditioned, about 1 to 10 on the shipped robots).
PIVOT_RATIO = 1e-6


def _fail(what: str, info: int, t: float | None, kind: str):
    when = "" if t is None else f"t = {t:.6g} s: "
    raise SimulationError(f"{when}{what} is {kind} (LAPACK info {info})", t=t, info=int(info))


def solve_spd(A: np.ndarray, B: np.ndarray, what: str, t: float | None = None) -> np.ndarray:
    """X with A X = B for A symmetric positive definite (Cholesky, LAPACK dposv).

    Raises
    ------
    SimulationError
        ``info != 0`` (not positive definite, or a bad argument), or a pivot ratio below
        PIVOT_RATIO (singular to round-off); ``.info`` holds LAPACK's status (-1 for the ratio),
        ``.t`` the time when given.
    """
    c, x, info = _dposv(A, B)
    if info != 0:
        _fail(what, info, t, "singular or not positive definite" if info > 0 else "malformed")
    d = c.diagonal().tolist()  # positive after a successful Cholesky; plain floats: this is a hot path
    lo, hi = min(d), max(d)
    if lo < PIVOT_RATIO * hi:
        _fail(what, -1, t, f"singular to round-off (Cholesky pivot ratio {lo / hi:.2g})")
    return x


def solve_general(A: np.ndarray, B: np.ndarray, what: str, t: float | None = None,
                  check_pivots: bool = True) -> np.ndarray:
    """X with A X = B (LU with partial pivoting, LAPACK dgesv); same checks as :func:`solve_spd`
    (``check_pivots=False``: LAPACK's status only, for matrices known to be well conditioned)."""
    lu, _, x, info = _dgesv(A, B)
    if info != 0:
        _fail(what, info, t, "singular" if info > 0 else "malformed")
    if not check_pivots:
        return x
    d = [abs(p) for p in lu.diagonal().tolist()]
    lo, hi = min(d), max(d)
    if lo < PIVOT_RATIO**2 * hi:
        _fail(what, -1, t, f"singular to round-off (LU pivot ratio {lo / hi:.2g})")
    return x


def cholesky_many(G: np.ndarray) -> np.ndarray | None:
    """Cholesky factors (N, p, p) of G (N, p, p), or None where :func:`solve_spd` would refuse
    one (not positive definite, or a pivot ratio below PIVOT_RATIO)."""
    try:
        C = np.linalg.cholesky(G)
    except np.linalg.LinAlgError:
        return None
    d = np.diagonal(C, axis1=1, axis2=2)
    return C if np.all(d.min(axis=1) >= PIVOT_RATIO * d.max(axis=1)) else None


def cholesky_solve_many(C: np.ndarray, B: np.ndarray) -> np.ndarray:
    """X with (C C^T) X = B for N lower factors C (N, p, p) and B (N, p, q): substitution along the p rows,
    every state at once (p is 2 or 3 here: a Python loop over rows, numpy over states)."""
    p = C.shape[1]
    Y = np.empty_like(B)
    for i in range(p):
        Y[:, i] = (B[:, i] - np.einsum("nj,njq->nq", C[:, i, :i], Y[:, :i])) / C[:, i, i, None]
    X = np.empty_like(B)
    for i in reversed(range(p)):
        X[:, i] = (Y[:, i] - np.einsum("nj,njq->nq", C[:, i + 1:, i], X[:, i + 1:])) / C[:, i, i, None]
    return X
