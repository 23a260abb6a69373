"""Reference trajectories in chained form: x_d(t), u_d(t), u_d'(t), exactly consistent with (8).

A reference belongs to one chained transform (it is generated in that transform's coordinates) and
to one frame: ``origin = (x0 m, y0 m, theta0 rad)`` is the pose in the world of the frame it is
defined in, and the chained coordinates (the reference's and the robot's) are taken in that frame
(:class:`nonholo_pin.model.frames.Frame`), so where a task sits in the world does not change how it
is tracked. Shipped: :class:`Circle` (heading transform) and :class:`SinePath` (x-aligned transforms);
a user's own is a :class:`UserReference` of three callables, checked against (8) before use.
:func:`check_reference` checks Assumptions 1 and 2 over the whole horizon before a run; the
controller checks Assumption 1 again at every step.
"""

from __future__ import annotations

import functools
import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from ..errors import TrajectoryError
from ..model.chained import ChainedTransform, Heading, XAligned
from ..model.frames import Frame

__all__ = ["Reference", "Circle", "SinePath", "UserReference", "ReferenceCheck", "check_reference", "U1_MIN"]

#: Smallest |u1d| accepted by the Assumption 1 check (units of u1: rad/s or m/s).
U1_MIN = 1e-3


class Reference(ABC):
    """x_d(t), u_d(t), u_d'(t) in one chained transform, defined in the frame at ``origin``.

    Subclasses are dataclasses with the fields ``transform``, ``name`` and ``origin``.
    """

    transform: ChainedTransform
    name: str
    origin: tuple[float, float, float]
    #: The values are not consistent with (8) by construction: check them by finite differences.
    needs_consistency_check: ClassVar[bool] = False
    #: Times (s, increasing) at which the reference re-anchors on a new frame (a path with turns beyond
    #: the x-aligned form's cone); empty: one frame for the whole run.
    anchor_times: tuple[float, ...] = ()

    @functools.cached_property
    def frame(self) -> Frame:
        """The frame the reference (and the chained coordinates) are defined in (at t = 0)."""
        return Frame(self.origin)

    def frame_at(self, t: float) -> Frame:
        """The frame the chained values of ``evaluate(t)`` are taken in (re-anchoring references vary it)."""
        return self.frame

    def poses_at(self, times: np.ndarray, x_d: np.ndarray) -> np.ndarray:
        """World vehicle states (N, k) of the chained values x_d (N, n) at the given times (N,)."""
        return self.pose(np.asarray(x_d, dtype=float).T)

    @abstractmethod
    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x_d (n,), u_d (2,), u_d' (2,)) at time t in s."""

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        # a subclass that redefines evaluate but not evaluate_floats (a user's offset on a shipped
        # reference, say) must be evaluated through its own evaluate, also by the control step
        if "evaluate" in cls.__dict__ and "evaluate_floats" not in cls.__dict__:
            cls.evaluate_floats = Reference.evaluate_floats

    def evaluate_floats(self, t: float) -> tuple[list, list, list]:
        """:meth:`evaluate` at one time t (s) as lists of plain floats (the control step's hot path; scalar math in
        the shipped references)."""
        return tuple(np.asarray(part, dtype=float).tolist() for part in self.evaluate(t))

    def evaluate_many(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """x_d (N, n), u_d (N, 2), u_d' (N, 2) at the given times (one by one here; vectorised in subclasses)."""
        rows = [self.evaluate(float(t)) for t in times]
        n = self.transform.n
        for t, (x, u, ud) in zip(times, rows):
            if np.shape(x) != (n,) or np.shape(u) != (2,) or np.shape(ud) != (2,):
                raise TrajectoryError(
                    f"reference {self.name!r} at t = {t:.6g} s returned shapes {np.shape(x)}, {np.shape(u)}, "
                    f"{np.shape(ud)}; expected ({n},), (2,), (2,) for the {self.transform.name} transform",
                    t=float(t))
        return tuple(np.array([r[i] for r in rows], dtype=float) for i in range(3))

    def pose(self, x_d: np.ndarray) -> np.ndarray:
        """World vehicle state (x, y, th[, phi]) of chained reference values x_d (n,) or (n, N) -> (k,) or (N, k)."""
        s = np.asarray(self.transform.state_from_x(x_d), dtype=float)
        return self.frame.to_world(s.T if s.ndim == 2 else s)


@dataclass(frozen=True)
class Circle(Reference):
    """Constant-speed circle, in the heading chained form.

    Attributes
    ----------
    radius : float
        m.
    speed : float
        Forward speed, m/s (> 0).
    center : tuple of float
        m, in the frame at ``origin``; the heading chained form is taken about it.
    ccw : bool
        Counter-clockwise (yaw rate > 0).
    heading0 : float
        Heading at t = 0, rad.
    origin : tuple of float
        Pose (x m, y m, theta rad) of the frame ``center`` and ``heading0`` are given in.
    """

    radius: float = 1.0
    speed: float = 0.5
    center: tuple[float, float] = (0.0, 0.0)

    ccw: bool = True
    heading0: float = 0.0
    transform: Heading = field(default_factory=Heading)
    name: str = "circle"
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self):
        for what, value in (("radius", self.radius), ("speed", self.speed)):
            if not (math.isfinite(value) and value > 0):
                why = " (u1d = speed / radius must stay away from zero: Assumption 1)" if what == "speed" else ""
                raise TrajectoryError(f"circle {what} must be a positive number, got {value}{why}", value=value,
                                      limit=0.0)
        # the control loop's constants, once (frozen dataclass: set through object.__setattr__)
        object.__setattr__(self, "_w", (1.0 if self.ccw else -1.0) * self.speed / self.radius)
        object.__setattr__(self, "_kappa", self.radius if self.ccw else -self.radius)

    @property
    def yaw_rate(self) -> float:
        """rad/s."""
        return self._w

    @functools.cached_property
    def frame(self) -> Frame:
        """The chained frame: ``origin`` moved to the circle's centre (the heading form is taken about it,
        so where the circle sits does not change how it is tracked)."""
        x0, y0, th0 = (float(o) for o in self.origin)
        cx, cy = (float(c) for c in self.center)
        c, s = math.cos(th0), math.sin(th0)
        return Frame((x0 + c * cx - s * cy, y0 + s * cx + c * cy, th0))

    def evaluate(self, t):
        """(x_d, u_d, u_d') at time t (s); shapes (3,), (2,), (2,), or (3, N), (2, N), (2, N) for N times.

        About the centre: x = (th, 0, +-radius), u = (omega, 0), u' = 0 (th = heading0 + omega t).
        """
        w, kappa = self._w, self._kappa  # kappa = speed / yaw rate
        if isinstance(t, float | int):  # the control loop's case: scalar math, no array machinery
            return np.array([self.heading0 + w * t, 0.0, kappa]), np.array([w, 0.0]), np.zeros(2)
        th = self.heading0 + w * np.asarray(t, dtype=float)
        one = np.ones_like(th)
        zero = 0.0 * one
        return np.stack([th, zero, kappa * one]), np.stack([w * one, zero]), np.stack([zero, zero])

    def evaluate_floats(self, t):
        w = self._w
        return [self.heading0 + w * t, 0.0, self._kappa], [w, 0.0], [0.0, 0.0]

    def evaluate_many(self, times):
        X, U, UD = self.evaluate(np.asarray(times, dtype=float))
        return X.T, U.T, UD.T


@dataclass(frozen=True)
class SinePath(Reference):
    """Path y = y0 + A sin(k (x - x0)) at constant forward progress x' = speed, in an x-aligned form.

    For a chained form of dimension n with x1 = x and x_n = y, (8) makes x_i the (n - i)-th
    derivative of the path y(x): x_(n-1) = y' (= tan th), x_(n-2) = y'' (car: tan(phi) / (L cos^3 th)),
    and u2 = y^(n-1) x', u2' = y^(n) x'^2. Works with :class:`XAligned` (n = 3) and
    :class:`CarXAligned` (n = 4).

    Attributes
    ----------
    amplitude : float
        A, m.
    wavenumber : float
        k, rad/m.
    speed : float
        Progress along x, m/s (u1d; nonzero).
    x0, y0 : float
        m; the path starts at (x0, y0) at t = 0 (in the frame at ``origin``).
    origin : tuple of float
        Pose (x m, y m, theta rad) of the frame the path is defined in.
    """

    amplitude: float = 0.5
    wavenumber: float = 0.5
    speed: float = 0.5
    x0: float = 0.0
    y0: float = 0.0
    transform: ChainedTransform = field(default_factory=XAligned)
    name: str = "sine"
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def _derivative(self, order: int, ph):
        """d^order/dx^order of A sin(ph), ph = k (x - x0)."""
        A, k = self.amplitude, self.wavenumber
        trig = (np.sin, np.cos, lambda z: -np.sin(z), lambda z: -np.cos(z))[order % 4]
        return A * k**order * trig(ph)

    def evaluate(self, t):
        """(x_d, u_d, u_d') at time t (s); shapes (n,), (2,), (2,), or (n, N), (2, N), (2, N) for N times."""
        V, n = self.speed, self.transform.n
        if isinstance(t, float | int):  # the control loop's case: scalar math, no array machinery
            return tuple(np.array(part) for part in self._evaluate_scalar(t))
        t = np.asarray(t, dtype=float)
        ph = self.wavenumber * V * t
        one = np.ones_like(t)
        x = [self.x0 + V * t] + [self._derivative(n - i, ph) for i in range(2, n + 1)]
        x[-1] = x[-1] + self.y0
        return (
            np.stack(x),
            np.stack([V * one, self._derivative(n - 1, ph) * V]),
            np.stack([0.0 * one, self._derivative(n, ph) * V * V]),
        )

    def evaluate_floats(self, t):
        return self._evaluate_scalar(t)

    def _evaluate_scalar(self, t):
        V, n = self.speed, self.transform.n
        A, k = self.amplitude, self.wavenumber
        ph = k * V * t
        d = (A * math.sin(ph), A * k * math.cos(ph))  # y - y0, y'
        der = [d[0], d[1], -k * k * d[0], -k * k * d[1]]  # derivatives cycle with period 4
        dk = [der[j % 4] * (k ** (j - j % 4)) for j in range(n + 1)]
        x = [self.x0 + V * t] + [dk[n - i] for i in range(2, n + 1)]
        x[-1] += self.y0
        return x, [V, dk[n - 1] * V], [0.0, dk[n] * V * V]

    def evaluate_many(self, times):
        X, U, UD = self.evaluate(np.asarray(times, dtype=float))
        return X.T, U.T, UD.T


@dataclass(frozen=True)
class UserReference(Reference):
    """A user's reference: three callables of t returning x_d (n,), u_d (2,), u_d' (2,).

    Its consistency with (8) is checked by :func:`check_reference` (finite differences).
    ``origin`` is the pose of the frame its chained coordinates are given in.
    """

    transform: ChainedTransform
    x_d: object
    u_d: object
    u_d_dot: object
    name: str = "user"
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    needs_consistency_check: ClassVar[bool] = True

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


def check_reference(reference, duration: float, dt: float, *, u1_min: float = U1_MIN,
                    fd_tol: float = 1e-6) -> ReferenceCheck:
    """Check Assumptions 1 and 2 (and consistency with (8)) at every instant k dt of [0, duration].

    Raises
    ------
    TrajectoryError
        With the first failing time and value: a non-finite value (Assumption 2), u1d changing sign
        or coming within ``u1_min`` of zero (Assumption 1), a pose near the transform's singularity,
        or (user references) x_d' from finite differences disagreeing with (8).
    """
    tr = reference.transform
    name = reference.name
    times = np.arange(int(round(duration / dt)) + 1) * dt
    X, U, UD = reference.evaluate_many(times)
    bad = ~(np.isfinite(X).all(axis=1) & np.isfinite(U).all(axis=1) & np.isfinite(UD).all(axis=1))
    if bad.any():
        i = int(np.argmax(bad))
        raise TrajectoryError(
            f"reference {name!r} is not finite at t = {times[i]:.6g} s (x_d = {X[i]}, u_d = {U[i]}, "
            f"u_d' = {UD[i]}): Assumption 2 needs bounded x_d and derivatives", t=float(times[i]))
    u1 = U[:, 0]
    sign0 = np.sign(u1[0])
    bad = (np.abs(u1) < u1_min) | (np.sign(u1) != sign0)
    if bad.any():
        i = int(np.argmax(bad))
        raise TrajectoryError(
            f"reference {name!r} violates Assumption 1 at t = {times[i]:.6g} s: u1d = {u1[i]:.6g} "
            f"(u1d(0) = {u1[0]:.6g}); u1d must keep one sign and stay at least {u1_min:g} away from zero "
            f"({tr.u1_hint})", t=float(times[i]), u1d=float(u1[i]))
    S = tr.state_from_x(X.T).T
    for i in np.flatnonzero(tr.singular_mask(S))[:1]:
        raise TrajectoryError(f"reference {name!r} at t = {times[i]:.6g} s: {tr.singularity(S[i])}", t=float(times[i]))
    if reference.needs_consistency_check:
        h = 1e-5
        for i in range(0, len(times), max(1, len(times) // 200)):
            t = times[i]
            xp, up, _ = reference.evaluate(t + h)
            xm, um, _ = reference.evaluate(t - h)
            err_x = np.abs((xp - xm) / (2 * h) - _chain_rhs(X[i], U[i])).max()
            err_u = np.abs((up - um) / (2 * h) - UD[i]).max()
            tol = fd_tol * max(1.0, np.abs(U[i]).max(), np.abs(UD[i]).max())
            if not max(err_x, err_u) <= tol:
                raise TrajectoryError(
                    f"reference {name!r} is not consistent with the chained form (8) at t = {t:.6g} s: "
                    f"|x_d' - f(x_d, u_d)| = {err_x:.3g}, |d/dt u_d - u_d'| = {err_u:.3g} (finite differences)",
                    t=float(t), value=float(max(err_x, err_u)), limit=float(tol))
    lo, hi = float(u1.min()), float(u1.max())
    D = 0.5 * (lo + hi)
    T = 0.5 * (hi - lo) + 0.5 * (abs(D) - 0.5 * (hi - lo))  # strictly between the spread and |D|
    return ReferenceCheck(D=D, T=T, u1_range=(lo, hi))
