"""The reference curve of a path: one quintic p(t) in the world, its jets, and how it is built from waypoints.

The math (flat outputs, jets, the constant-speed re-timing): docs/paths.md ("The curve").
"""

from __future__ import annotations

import functools
import math
from bisect import bisect_right

import numpy as np
from scipy.interpolate import make_interp_spline

from ..errors import TrajectoryError
from ..model.frames import Frame
from .references import U1_MIN

__all__ = ["PathCurve", "DEGREE", "RESAMPLE", "NATURAL_ENDS", "chained_from_jets", "chained_scalar", "check_cusp",
           "check_spacing", "check_speed", "chord_spline", "place_points", "resample_at_speed", "u1_floor",
           "waypoint_array", "waypoint_labels"]

#: Spline degree: C^4, enough for n <= 4.
DEGREE = 5
#: Samples per waypoint interval in the constant-speed re-timing.
RESAMPLE = 8
#: Samples per polynomial piece in the feasibility checks and the anchor search.
SCAN = 16
#: Chord-length spline parametric speed |p'(sigma)| (1 on a straight chord) below which the path is a cusp.
CUSP_SPEED = 0.25
NATURAL_ENDS = ([(3, 0.0), (4, 0.0)], [(3, 0.0), (4, 0.0)])
_GL_X, _GL_W = np.polynomial.legendre.leggauss(16)
#: Factor on the slowest speed Assumption 1 allows (the re-timed speed is V to 1e-6; the heading reaches the cone).
U1_MARGIN = 1.01


# ------------------------------------------------------------------------------------- jet algebra
def _taylor_shift(c: list, tau) -> list:
    """Taylor coefficients at tau of sum_m c[m] x^m (c[m] floats or arrays; the shift in place, O(K^2))."""
    c = list(c)
    K = len(c) - 1
    for j in range(K):
        for m in range(K - 1, j - 1, -1):
            c[m] = c[m] + tau * c[m + 1]
    return c


def _jet_div(f: list, g: list) -> list:
    """Taylor coefficients of f / g (same length)."""
    q = []
    inv = 1.0 / g[0]
    for k in range(len(f)):
        acc = f[k]
        for j in range(1, k + 1):
            acc = acc - g[j] * q[k - j]
        q.append(acc * inv)
    return q


def _jet_dot(f: list) -> list:
    """Taylor coefficients of f' (one shorter)."""
    return [(k + 1) * f[k + 1] for k in range(len(f) - 1)]


def chained_from_jets(X: list, Y: list, n: int):
    """(x (n,), u (2,), u' (2,)) as lists from the Taylor coefficients X, Y (>= n + 1 each) of the curve
    in the frame's coordinates; entries are floats or arrays alike."""
    a = [(k + 1) * X[k + 1] for k in range(n)]  # X' jet, order n - 1
    b = [(k + 1) * Y[k + 1] for k in range(n)]
    m = [None, _jet_div(b, a)]  # m[j] = d^j Y / dX^j, jet of order n - j
    for _ in range(n - 1):
        mj = _jet_dot(m[-1])
        m.append(_jet_div(mj, a[: len(mj)]))
    x = [X[0]] + [m[n - i][0] for i in range(2, n)] + [Y[0]]
    a0, a1 = a[0], a[1]
    return x, [a0, m[n - 1][0] * a0], [a1, m[n][0] * a0 * a0 + m[n - 1][0] * a1]


def chained_scalar(X: list, Y: list, n: int):
    """The same as :func:`chained_from_jets` in closed form for one instant (the control loop's path): X, Y are
    the time derivatives 0..4 of the curve in the frame. With a = X' and W = X' Y'' - Y' X'':
    m1 = Y' / a, m2 = W / a^3, m3 = N / a^5 (N = W' a - 3 W a'), m4 = (N' a - 5 N a') / a^7."""
    a, a1 = X[1], X[2]
    W = X[1] * Y[2] - Y[1] * X[2]
    W1 = X[1] * Y[3] - Y[1] * X[3]
    N = W1 * a - 3.0 * W * a1
    ia = 1.0 / a
    ia2 = ia * ia
    m1, m2, m3 = Y[1] * ia, W * ia2 * ia, N * ia2 * ia2 * ia
    if n == 3:
        return [X[0], m1, Y[0]], [a, m2 * a], [a1, m3 * a * a + m2 * a1]
    W2 = X[2] * Y[3] + X[1] * Y[4] - Y[2] * X[3] - Y[1] * X[4]
    m4 = ((W2 * a - 2.0 * W1 * a1 - 3.0 * W * X[3]) * a - 5.0 * N * a1) * ia2 * ia2 * ia2 * ia
    return [X[0], m2, m1, Y[0]], [a, m3 * a], [a1, m4 * a * a + m3 * a1]


# ---------------------------------------------------------------------------------- piecewise curve
class PathCurve:
    """p(t) = (X, Y): degree-5 pieces in Taylor form about each piece's midpoint, from a BSpline."""

    def __init__(self, spline, t0: float, t1: float, periodic: bool):
        knots = spline.t
        breaks = np.unique(knots[(knots >= t0) & (knots <= t1)])
        self.breaks = breaks
        self.t0, self.t1, self.period = float(t0), float(t1), float(t1 - t0)
        self.periodic = periodic
        self.mids = 0.5 * (breaks[:-1] + breaks[1:])
        # the 5th derivative is constant on a piece: evaluated at the midpoint, the Taylor form is exact
        der = np.array([spline(self.mids, nu=k) for k in range(DEGREE + 1)])  # (6, M, 2)
        fact = np.array([math.factorial(k) for k in range(DEGREE + 1)], dtype=float)
        self.coef = der / fact[:, None, None]  # (6, M, 2), ascending powers about the midpoint
        self._cx = self.coef[:, :, 0].T.tolist()  # per piece, plain floats for the control loop
        self._cy = self.coef[:, :, 1].T.tolist()
        self._breaks = breaks.tolist()
        self._mids = self.mids.tolist()

    def _local_time(self, t):
        if self.periodic:
            return self.t0 + np.mod(np.asarray(t, dtype=float) - self.t0, self.period)
        return np.asarray(t, dtype=float)

    def derivatives_at(self, t: float) -> tuple[list, list]:
        """Time derivatives 0..4 of X and Y at one instant t (s), plain floats (Horner on the piece)."""
        if self.periodic:
            t = self.t0 + (t - self.t0) % self.period
        i = min(max(bisect_right(self._breaks, t) - 1, 0), len(self._mids) - 1)
        tau = t - self._mids[i]
        out = []
        for c0, c1, c2, c3, c4, c5 in (self._cx[i], self._cy[i]):
            out.append([
                c0 + tau * (c1 + tau * (c2 + tau * (c3 + tau * (c4 + tau * c5)))),
                c1 + tau * (2.0 * c2 + tau * (3.0 * c3 + tau * (4.0 * c4 + tau * 5.0 * c5))),
                2.0 * c2 + tau * (6.0 * c3 + tau * (12.0 * c4 + tau * 20.0 * c5)),
                6.0 * c3 + tau * (24.0 * c4 + tau * 60.0 * c5),
                24.0 * c4 + tau * 120.0 * c5,
            ])
        return out[0], out[1]

    def jets(self, t) -> tuple[list, list]:
        """Taylor coefficients (6 each, arrays (N,)) of X and Y at the times t (N,)."""
        tl = self._local_time(t)
        i = np.clip(np.searchsorted(self.breaks, tl, side="right") - 1, 0, len(self.mids) - 1)
        tau = tl - self.mids[i]
        cx = [self.coef[k, i, 0] for k in range(DEGREE + 1)]
        cy = [self.coef[k, i, 1] for k in range(DEGREE + 1)]
        return _taylor_shift(cx, tau), _taylor_shift(cy, tau)

    def derivatives(self, t, order: int) -> np.ndarray:
        """d^j p / dt^j for j = 0..order at times t (N,): shape (order + 1, N, 2), world frame."""
        X, Y = self.jets(np.atleast_1d(np.asarray(t, dtype=float)))
        D = [[math.factorial(j) * X[j], math.factorial(j) * Y[j]] for j in range(order + 1)]
        return np.array(D).transpose(0, 2, 1)

    def scan_times(self, per_piece: int = SCAN) -> np.ndarray:
        """Times of a dense grid over one period (or the whole curve), including every break."""
        b = self.breaks
        frac = np.arange(per_piece) / per_piece
        return np.append((b[:-1, None] + frac[None, :] * np.diff(b)[:, None]).ravel(), b[-1])

    def arc_length(self, t) -> np.ndarray:
        """Arc length from t0 to t (N,) in m, by Gauss-Legendre quadrature on each piece (one period)."""
        b = self.breaks
        piece = self._piece_lengths
        cum = np.concatenate(([0.0], np.cumsum(piece)))
        t = np.asarray(t, dtype=float)
        laps = np.floor((t - self.t0) / self.period) if self.periodic else np.zeros_like(t)
        tl = t - laps * self.period
        i = np.clip(np.searchsorted(b, tl, side="right") - 1, 0, len(b) - 2)
        lo = b[i]
        nodes = lo[:, None] + 0.5 * (tl - lo)[:, None] * (_GL_X[None, :] + 1.0)
        sp = np.hypot(*self.derivatives(nodes.ravel(), 1)[1].T).reshape(nodes.shape)
        return laps * cum[-1] + cum[i] + 0.5 * (tl - lo) * (sp @ _GL_W)

    @functools.cached_property
    def _piece_lengths(self) -> np.ndarray:
        b = self.breaks
        nodes = b[:-1, None] + 0.5 * np.diff(b)[:, None] * (_GL_X[None, :] + 1.0)
        sp = np.hypot(*self.derivatives(nodes.ravel(), 1)[1].T).reshape(nodes.shape)
        return 0.5 * np.diff(b) * (sp @ _GL_W)


# -------------------------------------------------------------------------------- building the curve
def waypoint_labels(labels, N: int) -> list[str]:
    if labels is None:
        return [f"waypoint {i}" for i in range(N)]
    labels = [str(s) for s in labels]
    if len(labels) != N:
        raise TrajectoryError(f"{len(labels)} labels for {N} waypoints", value=len(labels), limit=N)
    return labels


def waypoint_array(points, labels: list[str] | None, what: str, columns: int) -> np.ndarray:
    P = np.asarray(points, dtype=float)
    if P.ndim != 2 or P.shape[1] != columns:
        raise TrajectoryError(f"{what} must be an array of shape (N, {columns}), got shape {P.shape}", value=P.shape)
    if P.shape[0] < 2:
        raise TrajectoryError(
            f"a path of {P.shape[0]} point{'s' if P.shape[0] != 1 else ''} cannot be tracked: give at least 3 "
            "waypoints (a quintic spline with natural ends needs 3)", value=int(P.shape[0]), limit=3)
    bad = ~np.isfinite(P).all(axis=1)
    if bad.any():
        i = int(np.argmax(bad))
        where = labels[i] if labels else f"row {i}"
        raise TrajectoryError(f"{what}: {where} is not finite ({P[i].tolist()}); every coordinate must be a number",
                              index=i)
    return P


def place_points(P: np.ndarray, placement) -> np.ndarray:
    """Points (N, 2) given in the frame at ``placement`` -> world."""
    frame = Frame(placement)
    if frame.identity:
        return P
    return frame.to_world(np.column_stack((P, np.zeros(len(P)))))[:, :2]


def u1_floor(cone_deg: float) -> float:
    """Slowest speed (m/s) whose u1d = v cos(theta - theta_k) >= v cos(cone) stays above U1_MIN, the
    controller's Assumption 1 bound (a slower reference is refused by the controller during the run), with
    U1_MARGIN for the re-timing's speed error."""
    return U1_MARGIN * U1_MIN / math.cos(math.radians(cone_deg))


def check_speed(speed, cone_deg: float) -> float:
    """V (m/s): a finite number, positive, and fast enough for Assumption 1 (:func:`u1_floor`)."""
    try:
        V = float(speed)
    except (TypeError, ValueError):
        raise TrajectoryError(f"speed must be a positive number of m/s, got {speed!r}", value=speed) from None
    if not (math.isfinite(V) and V > 0):
        raise TrajectoryError(
            f"speed must be a positive number of m/s, got {speed!r} (the path is driven forwards at V; "
            "Assumption 1 needs u1d away from zero)", value=V, limit=0.0)
    floor = u1_floor(cone_deg)
    if V < floor:
        raise TrajectoryError(
            f"speed {V:g} m/s is too slow: between re-anchorings the path's heading is up to {cone_deg:g} degrees "
            f"from the frame's x axis, so u1d = V cos(heading) falls to {V * math.cos(math.radians(cone_deg)):.3g} "
            f"m/s, under the {U1_MIN:g} m/s the controller needs (Assumption 1: u1d away from zero); give a speed "
            f"of at least {floor:.3g} m/s", value=V, limit=floor)
    return V


def check_spacing(P: np.ndarray, labels: list[str], ratio: float) -> np.ndarray:
    """Chord lengths (N-1,) m; refuses duplicates and near-duplicates."""
    d = np.hypot(*np.diff(P, axis=0).T)
    limit = max(1e-9, ratio * float(np.median(d)))
    bad = d < limit
    if bad.any():
        i = int(np.argmax(bad))
        raise TrajectoryError(
            f"waypoints {labels[i]} and {labels[i + 1]} are {d[i]:.3g} m apart, under {ratio:g} times the median "
            f"spacing {np.median(d):.3g} m: remove one (near-duplicate waypoints kink the spline)",
            index=i, value=float(d[i]), limit=limit)
    return d


def _arc_on(spline, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Arc length of a BSpline from lo to hi (arrays), Gauss-Legendre."""
    nodes = lo[:, None] + 0.5 * (hi - lo)[:, None] * (_GL_X[None, :] + 1.0)
    sp = np.hypot(*spline(nodes.ravel(), nu=1).T).reshape(nodes.shape)
    return 0.5 * (hi - lo) * (sp @ _GL_W)


def chord_spline(P, d, closed: bool):
    sigma = np.concatenate(([0.0], np.cumsum(d)))
    return sigma, make_interp_spline(sigma, P, k=DEGREE, bc_type="periodic" if closed else NATURAL_ENDS)


def check_cusp(p, sigma: np.ndarray, labels: list[str]) -> None:
    """Refuse a chord spline that nearly stops (|p'(sigma)| < CUSP_SPEED): the path doubles back."""
    grid = np.concatenate([np.linspace(a, b, SCAN, endpoint=False) for a, b in zip(sigma[:-1], sigma[1:])])
    sp = np.hypot(*p(grid, nu=1).T)
    if sp.min() < CUSP_SPEED:
        j = int(np.argmin(sp))
        i = min(int(np.searchsorted(sigma, grid[j], side="right")) - 1, len(labels) - 2)
        s = float(_arc_on(p, np.array([0.0]), np.array([grid[j]]))[0]) if grid[j] > 0 else 0.0
        raise TrajectoryError(
            f"the path doubles back (a cusp) at arc length {s:.4g} m, between {labels[i]} and {labels[i + 1]}: "
            "a drive along it would stop and reverse there, which breaks Assumption 1 (u1d away from zero, "
            "one sign); split the path at the cusp into two references, or add waypoints that round the turn",
            index=i, value=s)


def resample_at_speed(p, sigma: np.ndarray, closed: bool, V: float):
    """(times (K,) s, points (K, 2) m, bc) of p(sigma(V t)) sampled RESAMPLE times per waypoint interval
    (Newton on the Gauss-Legendre arc length; the waypoints among the samples, exactly), with the ends'
    exact velocity and acceleration as the boundary conditions of an open path (periodic: closed)."""
    lengths = _arc_on(p, sigma[:-1], sigma[1:])
    S = np.concatenate(([0.0], np.cumsum(lengths)))
    frac = np.arange(RESAMPLE) / RESAMPLE
    lo = np.repeat(sigma[:-1], RESAMPLE)
    target = (S[:-1, None] + frac[None, :] * lengths[:, None]).ravel()
    base = np.repeat(S[:-1], RESAMPLE)
    sg = (sigma[:-1, None] + frac[None, :] * np.diff(sigma)[:, None]).ravel()
    for _ in range(30):  # Newton: S(sigma) = s, dS/dsigma = |p'|
        res = base + _arc_on(p, lo, sg) - target
        sg = sg - res / np.hypot(*p(sg, nu=1).T)
        if np.abs(res).max() <= 1e-13 * max(1.0, S[-1]):
            break
    sg[::RESAMPLE] = sigma[:-1]  # the waypoints themselves, exactly
    sg = np.append(sg, sigma[-1])
    target = np.append(target, S[-1])
    target[::RESAMPLE] = S  # the waypoints' arc lengths
    times = target / V
    pts = p(sg)
    if closed:
        pts[-1] = pts[0]
        return times, pts, "periodic"
    ends = []
    for sgm in (sigma[0], sigma[-1]):
        d1, d2 = p(sgm, nu=1), p(sgm, nu=2)
        w = float(np.hypot(*d1))
        ss = 1.0 / w
        sss = -float(d1 @ d2) / w**4
        ends.append([(1, d1 * ss * V), (2, (d2 * ss * ss + d1 * sss) * V * V)])
    return times, pts, (ends[0], ends[1])


