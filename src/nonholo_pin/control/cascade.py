"""Cascaded kinematic design: the virtual controller u_c of Sigma1 and Sigma2 and its time derivative, analytic. See
docs/method.md ("The cascaded virtual law").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import GainError

__all__ = ["CascadeGains", "gains_from_poles", "gains_from_bandwidth", "virtual_control", "virtual_control_floats"]


@dataclass(frozen=True)
class CascadeGains:
    """Gains of the virtual law.

    Attributes
    ----------
    k1 : float
        Sigma1 gain, 1/s.
    c : ndarray, shape (n - 1,)
        (c_2, ..., c_n), coefficients of the Hurwitz polynomial in s-time.
    poles : ndarray, shape (n - 1,)
        Its roots (s-time; in t they are scaled by |u1d|).
    """

    k1: float
    c: np.ndarray
    poles: np.ndarray

    @property
    def n(self) -> int:
        return len(self.c) + 1

    def weights(self, sigma: float) -> np.ndarray:
        """(c_j sigma^j)_{j=2..n}: the weights of y_2..y_n in u_c2."""
        return self.c * sigma ** np.arange(2, self.n + 1)

    def slowest_rate(self, u1d_abs: float) -> float:
        """Slowest designed decay rate in 1/s for a reference with |u1d| = u1d_abs."""
        return min(self.k1, float(np.min(-self.poles.real)) * u1d_abs)


def gains_from_poles(poles, k1: float = 1.0) -> CascadeGains:
    """Gains placing Sigma2's poles (s-time) at ``poles`` (n - 1 values; complex ones in pairs).

    Raises
    ------
    GainError
        k1 <= 0, fewer than 2 poles, a pole with real part >= 0, or a complex pole without its
        conjugate.

    Examples
    --------
    >>> g = gains_from_poles([-1.5, -1.5])
    >>> g.c.tolist()
    [3.0, 2.25]
    """
    p = np.atleast_1d(np.asarray(poles, dtype=complex))
    if not np.isfinite(k1) or k1 <= 0:
        raise GainError(f"k1 must be a positive number (1/s), got {k1}", gain="k1", value=k1)
    if p.size < 2:
        raise GainError(f"give n - 1 >= 2 poles for a chained system of dimension n >= 3, got {p.size}",
                        gain="poles", value=p.tolist())
    if not np.all(np.isfinite(p)):
        raise GainError(f"poles must be finite, got {p.tolist()}", gain="poles", value=p.tolist())
    if np.any(p.real >= 0):
        bad = [complex(z) for z in p if z.real >= 0]
        raise GainError(
            f"poles {bad} are not in the open left half-plane: the polynomial is not Hurwitz; "
            "give poles with negative real parts, e.g. poles (-1.5, -1.5) (CLI: --poles -1.5 -1.5)",
            gain="poles", value=bad)
    coeffs = np.poly(p)
    if np.abs(coeffs.imag).max() > 1e-9 * np.abs(coeffs).max():
        raise GainError(f"complex poles must come in conjugate pairs, got {p.tolist()}", gain="poles",
                        value=p.tolist())
    c = coeffs.real[1:]
    return CascadeGains(k1=float(k1), c=c, poles=p if np.any(p.imag) else p.real)


def gains_from_bandwidth(n: int, bandwidth: float, k1: float | None = None) -> CascadeGains:
    """All n - 1 poles at -bandwidth (s-time); k1 defaults to the bandwidth."""
    if not np.isfinite(bandwidth) or bandwidth <= 0:
        raise GainError(f"bandwidth must be a positive number, got {bandwidth}", gain="bandwidth", value=bandwidth)
    return gains_from_poles([-bandwidth] * (n - 1), bandwidth if k1 is None else k1)


def virtual_control(
    g: CascadeGains,
    sigma: float,
    x: np.ndarray,
    y: np.ndarray,
    u: np.ndarray,
    u_d: np.ndarray,
    u_d_dot: np.ndarray,
    weights: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Virtual law u_c and its time derivative u_c'.

    Parameters
    ----------
    g : CascadeGains
    sigma : float
        sign(u1d), +1 or -1.
    x, y : ndarray, shape (n,)
        Chained state and its error x - x_d.
    u, u_d, u_d_dot : ndarray, shape (2,)
        Actual input, reference input and its derivative.
    weights : ndarray, shape (n - 1,), optional
        ``g.weights(sigma)``, precomputed by callers in a loop.

    Returns
    -------
    u_c, u_c_dot : ndarray, shape (2,)
    """
    cw = (g.weights(sigma) if weights is None else weights).tolist()
    uc1, uc2, ucd1, ucd2 = virtual_control_floats(
        g.k1, sigma, cw, x.tolist(), y.tolist(), float(u[0]), float(u[1]), float(u_d[0]), float(u_d[1]),
        float(u_d_dot[0]), float(u_d_dot[1]))
    return np.array([uc1, uc2]), np.array([ucd1, ucd2])


def virtual_control_floats(k1: float, sigma: float, cw: list[float], x: list[float], y: list[float],
                           u1: float, u2: float, u1d: float, u2d: float, u1d_dot: float, u2d_dot: float,
                           ) -> tuple[float, float, float, float]:
    """:func:`virtual_control` on plain floats (the control step's hot path): (u_c1, u_c2, u_c1', u_c2').

    ``cw`` = ``g.weights(sigma)`` as a list; x, y lists of n floats.
    """
    du1 = u1 - u1d
    # y' from (10) with the actual u: y2' = u2 - u2d, y_i' = u1d y_(i-1) + x_(i-1) (u1 - u1d)
    S = 0.0
    S_dot = cw[0] * (u2 - u2d)
    for j in range(len(cw)):
        S += cw[j] * y[j + 1]
        if j:
            S_dot += cw[j] * (u1d * y[j] + du1 * x[j])
    a = abs(u1d)
    return u1d - k1 * y[0], u2d - a * S, u1d_dot - k1 * du1, u2d_dot - sigma * u1d_dot * S - a * S_dot
