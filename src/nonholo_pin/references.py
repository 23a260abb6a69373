"""Reference trajectories in chained form: x_d(t), u_d(t), u_d'(t), exactly consistent with (8).

A reference belongs to one chained transform (it is generated in that transform's coordinates).
Shipped: :class:`Circle` (heading transform) and :class:`SinePath` (x-aligned transform); a user's
own is a :class:`UserReference` of three callables, checked against (8) before use.
:func:`check_reference` checks Assumptions 1 and 2 over the whole horizon before a run.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .chained import Heading, XAligned
from .errors import TrajectoryError

__all__ = ["Circle", "SinePath", "UserReference", "ReferenceCheck", "check_reference", "U1_MIN"]

#: Smallest |u1d| accepted by the Assumption 1 check (units of u1: rad/s or m/s).
U1_MIN = 1e-3


@dataclass(frozen=True)
class Circle:
    """Constant-speed circle, in the heading chained form.

    Attributes
    ----------
    radius : float
        m.
    speed : float
        Forward speed, m/s (> 0).
    center : tuple of float
        m.
    ccw : bool
        Counter-clockwise (yaw rate > 0).
    heading0 : float
        Heading at t = 0, rad.
    """

    radius: float = 1.0
    speed: float = 0.5
    center: tuple[float, float] = (0.0, 0.0)
    ccw: bool = True
    heading0: float = 0.0
    transform: Heading = field(default_factory=Heading)
    name: str = "circle"

    @property
    def yaw_rate(self) -> float:
        """rad/s."""
        return (1.0 if self.ccw else -1.0) * self.speed / self.radius

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x_d, u_d, u_d') at time t (s); shapes (3,), (2,), (2,)."""
        w = self.yaw_rate
        kappa = self.speed / w if w != 0 else np.inf
        cx, cy = self.center
        th = self.heading0 + w * t
        c, s = np.cos(th), np.sin(th)
        x2 = cx * c + cy * s
        x3 = cx * s - cy * c + kappa
        return (
            np.array([th, x2, x3]),
            np.array([w, -w * (cx * s - cy * c)]),
            np.array([0.0, -w * w * x2]),
        )


@dataclass(frozen=True)
class SinePath:
    """Path y = y0 + A sin(k (x - x0)) at constant forward progress x' = speed, in x-aligned form.

    Attributes
    ----------
    amplitude : float
        A, m.
    wavenumber : float
        k, rad/m.
    speed : float
        Progress along x, m/s (u1d; nonzero).
    x0, y0 : float
        m; the path starts at (x0, y0) at t = 0.
    """

    amplitude: float = 0.5
    wavenumber: float = 0.5
    speed: float = 0.5
    x0: float = 0.0
    y0: float = 0.0
    transform: XAligned = field(default_factory=XAligned)
    name: str = "sine"

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x_d, u_d, u_d') at time t (s); shapes (3,), (2,), (2,)."""
        A, k, V = self.amplitude, self.wavenumber, self.speed
        ph = k * V * t
        c, s = np.cos(ph), np.sin(ph)
        return (
            np.array([self.x0 + V * t, A * k * c, self.y0 + A * s]),
            np.array([V, -A * k * k * s * V]),
            np.array([0.0, -A * k**3 * c * V * V]),
        )


@dataclass(frozen=True)
class UserReference:
    """A user's reference: three callables of t returning x_d (n,), u_d (2,), u_d' (2,).

    Its consistency with (8) is checked by :func:`check_reference` (finite differences).
    """

    transform: object
    x_d: object
    u_d: object
    u_d_dot: object
    name: str = "user"

    def evaluate(self, t: float):
        return (
            np.asarray(self.x_d(t), dtype=float),
            np.asarray(self.u_d(t), dtype=float),
            np.asarray(self.u_d_dot(t), dtype=float),
        )


@dataclass(frozen=True)
class ReferenceCheck:
    """What :func:`check_reference` found.

    Attributes
    ----------
    D, T : float
        Assumption 1's constants: |u1d(t) - D| < T < |D| on the horizon.
    u1_range : tuple of float
        (min, max) of u1d.
    """

    D: float
    T: float
    u1_range: tuple[float, float]


def _chain_rhs(x, u):
    rhs = np.empty_like(x)
    rhs[0], rhs[1] = u[0], u[1]
    rhs[2:] = x[1:-1] * u[0]
    return rhs


def check_reference(reference, duration: float, dt: float, *, u1_min: float = U1_MIN, fd_tol: float = 1e-6) -> ReferenceCheck:
    """Check Assumptions 1 and 2 (and consistency with (8)) at every instant k dt of [0, duration].

    Raises
    ------
    TrajectoryError
        With the first failing time and value: u1d changes sign or comes within ``u1_min`` of zero
        (Assumption 1), a non-finite value (Assumption 2), a pose near the transform's singularity,
        or (user references) x_d' from finite differences disagreeing with (8).
    """
    tr = reference.transform
    n = tr.n
    times = np.arange(int(round(duration / dt)) + 1) * dt
    u1 = np.empty(times.size)
    sign0 = None
    check_fd = isinstance(reference, UserReference)
    h = 1e-5
    for i, t in enumerate(times):
        x_d, u_d, u_dd = reference.evaluate(t)
        if x_d.shape != (n,) or u_d.shape != (2,) or u_dd.shape != (2,):
            raise TrajectoryError(
                f"reference {reference.name!r} at t = {t:.6g} s returned shapes {x_d.shape}, {u_d.shape}, "
                f"{u_dd.shape}; expected ({n},), (2,), (2,) for the {tr.name} transform"
            )
        if not (np.all(np.isfinite(x_d)) and np.all(np.isfinite(u_d)) and np.all(np.isfinite(u_dd))):
            raise TrajectoryError(
                f"reference {reference.name!r} is not finite at t = {t:.6g} s (x_d = {x_d}, u_d = {u_d}, "
                f"u_d' = {u_dd}): Assumption 2 needs bounded x_d and derivatives"
            )
        if sign0 is None:
            sign0 = np.sign(u_d[0])
        if abs(u_d[0]) < u1_min or np.sign(u_d[0]) != sign0:
            raise TrajectoryError(
                f"reference {reference.name!r} violates Assumption 1 at t = {t:.6g} s: u1d = {u_d[0]:.6g} "
                f"(u1d(0) = {u1[0] if i else u_d[0]:.6g}); u1d must keep one sign and stay at least {u1_min:g} "
                f"away from zero ({'keep turning' if tr.name == 'heading' else 'keep moving along x'}, "
                "e.g. a nonzero speed)"
            )
        u1[i] = u_d[0]
        why = tr.singularity(tr.state_from_x(x_d))
        if why is not None:
            raise TrajectoryError(f"reference {reference.name!r} at t = {t:.6g} s: {why}")
        if check_fd and (i % max(1, len(times) // 200) == 0):
            xp, up, _ = reference.evaluate(t + h)
            xm, um, _ = reference.evaluate(t - h)
            err_x = np.abs((xp - xm) / (2 * h) - _chain_rhs(x_d, u_d)).max()
            err_u = np.abs((up - um) / (2 * h) - u_dd).max()
            if max(err_x, err_u) > fd_tol * max(1.0, np.abs(u_d).max(), np.abs(u_dd).max()):
                raise TrajectoryError(
                    f"reference {reference.name!r} is not consistent with the chained form (8) at t = {t:.6g} s: "
                    f"|x_d' - f(x_d, u_d)| = {err_x:.3g}, |d/dt u_d - u_d'| = {err_u:.3g} (finite differences)"
                )
    lo, hi = float(u1.min()), float(u1.max())
    D = 0.5 * (lo + hi)
    T = 0.5 * (hi - lo) + 0.5 * (abs(D) - 0.5 * (hi - lo))  # strictly between the spread and |D|
    return ReferenceCheck(D=D, T=T, u1_range=(lo, hi))
