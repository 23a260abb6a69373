"""A user's own path as a chained-form reference: waypoints or timed poses -> x_d, u_d, u_d' (DESIGN.md 14).

Flat outputs. Both vehicles are differentially flat with flat output (x, y) (the unicycle's axle
midpoint, the car's rear-axle midpoint). The reference curve is ONE piecewise polynomial of degree 5
in time, p(t) = (X(t), Y(t)) in the world, and everything else follows from it analytically:

    theta = atan2(Y', X'),   v = |p'|,   kappa = (X' Y'' - Y' X'') / v^3,   car: phi = atan(L kappa).

Chained coordinates (x-aligned forms). In a frame F_k = (o_k, theta_k) (:class:`Frame`), with
(X, Y) the curve in F_k's coordinates, the path is a graph Y(X) while X' > 0, and (8) makes the
chained coordinates the derivatives of that graph: with D = (1 / X') d/dt,

    m_1 = Y' / X' = dY/dX = tan(theta - theta_k),  m_(j+1) = D m_j = d^(j+1) Y / dX^(j+1),
    x = (X, m_(n-2), ..., m_1, Y)    (n = 3: (X, tan th, Y); n = 4: (X, tan(phi) / (L cos^3 th), tan th, Y)),
    u1 = X',  u2 = x2' = m_(n-1) X',  u1' = X'',  u2' = m_n X'^2 + m_(n-1) X''.

For many instants (``evaluate_many``) they are computed with truncated Taylor series ("jets") of X'
and Y': the quotient recursion q_k = (f_k - sum_(j=1..k) g_j q_(k-j)) / g_0 and the jet derivative
(f')_k = (k + 1) f_(k+1); for one instant (``evaluate(t)``, the control loop: about 5 us) with their
closed forms, W = X' Y'' - Y' X'', m_2 = W / X'^3, m_3 = (W' X' - 3 W X'') / X'^5, m_4 = ... (tests
compare the two). No finite differences anywhere; x_d' = f(x_d, u_d) holds to round-off (tests check
it against (8) and u_d' against finite differences of u_d). This needs derivatives of p up to order n.

Choices (the source is silent on these; DESIGN.md 14 sketches them):

- Spline: interpolating, not smoothing, because every waypoint must be on the curve (to 1e-9 m).
  Degree 5 (``scipy.interpolate.make_interp_spline(k=5)``): C^4, so the car's u_d' (which uses the
  4th derivative) is continuous; the 5th derivative is piecewise constant, bounded (Assumption 2).
  Ends of an open path: p''' = p'''' = 0 (the "natural" quintic, the interpolant that
  minimises the integral of |p'''|^2: no end conditions invented beyond the waypoints); a
  closed path (first waypoint = last, or ``closed=True``) is periodic (C^4 across the seam; laps
  repeat). Degree 5 carries n <= 4; other n are refused.
- Constant speed V from waypoints: a chord-length quintic p(sigma) through the waypoints, its arc
  length S(sigma) by Gauss-Legendre quadrature, sigma(s) by Newton on S(sigma) = s, then the curve
  p(sigma(V t)) sampled at ``RESAMPLE`` instants per waypoint interval (each waypoint among them)
  and re-interpolated by a quintic in t with the composite's exact velocity and acceleration at the
  ends. That quintic IS the reference: it passes through every waypoint, its derivatives are exact,
  and its speed is V to the re-interpolation error (|v - V| / V below 1e-6 on the paths of the tests;
  ``summary()["path_speed_deviation"]`` reports it). Exact arc-length speed would need the inverse of the
  arc-length integral inside the loop; this costs nothing per step.
- CSV files: UTF-8 (the byte-order mark spreadsheets write is dropped; other encodings are refused
  with the byte offset); columns separated by commas, semicolons, or spaces and tabs, the first row
  deciding for the whole file (semicolon first: a semicolon file may carry decimal commas, which are
  refused, not guessed).
- Timed poses (t, x, y[, theta]): the natural quintic through (t_i, x_i, y_i) in time (times shifted
  to start at 0); the speed is what was recorded. theta is not needed (it follows from the flat
  outputs); it is checked against the direction of motion: a recorded heading more than 90 degrees
  from it means the vehicle drove backwards, which is refused (u1d would change sign), and the
  largest disagreement is reported. Given ``speed``, the times are dropped and the path re-timed at V.
- Re-anchoring (any turn). The x-aligned forms need |theta - theta_frame| < 90 degrees (refused
  beyond ``transform.max_heading``, 80 degrees). Frame F_0 sits at p(0) with theta_0 = theta(0)
  (so where the path lies in the world does not change how it is tracked); whenever the path heading
  reaches |theta(t) - theta_k| = cone, a new frame F_(k+1) = (p(t_(k+1)), theta(t_(k+1))) takes over
  at that instant (``anchor_times``; :meth:`frame_at` returns the frame in effect, switching at
  t >= t_(k+1)). So the heading relative to the frame stays within +-cone, u1d = V cos(theta -
  theta_k) >= V cos(cone) > 0 keeps one sign (Assumption 1), and consecutive switches are a full
  cone of turning apart: at most one switch per sector of ``cone`` degrees of heading, no chattering,
  however the path wiggles inside a sector. Default cone 60 degrees: it leaves 20 degrees between
  the reference's relative heading and the 80 degree refusal for the robot's own heading error
  (the default start is 0.3 rad = 17 degrees off), keeps 1 / cos^2 (u2 = omega / cos^2 th) within 4x
  and the car's 1 / cos^3 within 8x, and needs only 6 switches per full turn.
- What a switch does to a robot that tracks (stated here because DESIGN.md is read-only). The
  physical state, the reference's physical pose and velocities are the same on both sides of
  t_k; only the coordinates change. x_d and x jump (in the old frame the relative heading is +-cone,
  in the new one 0), but they jump together: with e the pose error and e_v the velocity error at the
  switch, y = x - x_d is O(e) in either frame, u and u_c are the same physical motion read through two
  Omega1 maps, so z = u - u_c is O(e + e_v) on both sides. The jump of y, u_c and z is therefore of the
  order of the tracking error (continuous to first order: zero for exact tracking), and so is the jump
  in tau: with y = z = 0, tau is the reference's own feedforward torque, which does not depend on the
  frame. The tests check this at the controller (one state read in both frames: the torque jump is 0 on
  the reference and linear in the error off it) and at every switch of tracking runs: |Delta tau| <=
  40 N m x (position error m + heading error rad) + twice the nearby per-step change of tau (measured
  |Delta tau| / error: 1.5 to 29 N m while the error spans 2e-5 to 9e-2).
- A robot that does not keep up: the path's own heading is up to the cone from the frame's axis, so a
  robot heading more than (``max_heading`` - cone) = 20 degrees off the path's can pass the form's
  limit, and the run stops (StateError). The reference's transform (a copy, same class, equal to the
  one given) words that refusal for a path: a lower speed, a nearer start, more torque. The
  transform's own advice (the heading transform, a path of small slope) does not apply to a path
  that re-anchors, and a wider cone would only leave less room.
- Feasibility, checked when the reference is built (:class:`TrajectoryError` with the data as fields):
  fewer than 3 waypoints (3 distinct for a closed path), non-finite values, waypoints closer than
  ``min_spacing_ratio`` times the median spacing (a kink-making near-duplicate), times that do not
  increase, a non-positive speed or one under U1_MIN / cos(cone) (the controller's Assumption 1 bound on
  u1d = V cos(theta - theta_k): 2e-3 m/s at 60 degrees; far slower speeds also make the spline in time
  numerically meaningless, at 1e-9 m/s a path of 1e10 s), a recording slower than that (times not in
  seconds); a cusp (the chord-length spline's parametric speed |p'(sigma)|
  falling below ``CUSP_SPEED``: the path doubles back, where a drive would stop and reverse); a stop
  in timed poses (speed below ``min_speed``, default 10 % of the mean speed); curvature over the car's
  steering limit, max |kappa| L <= tan(phi_max) (L and phi_max from the car transform, or given), and
  optionally over ``max_curvature_per_m``. Each refusal says where (arc length, time, the waypoints
  or the file lines around it) and what to do. The curve is sampled at ``SCAN`` points per
  polynomial piece for these checks.
- Not built: the time-optimal speed profile under wheel speed/acceleration limits (``toppra``); the
  speed is constant or recorded.
"""

from __future__ import annotations

import codecs
import copy
import csv
import functools
import math
from bisect import bisect_right
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.interpolate import make_interp_spline
from scipy.optimize import brentq

from ..errors import TrajectoryError
from ..model.chained import ChainedTransform, XAligned, wrap_angle
from ..model.frames import Frame
from .references import U1_MIN, Reference

__all__ = [
    "PathReference",
    "PathFile",
    "read_path_csv",
    "path_curve",
    "DEFAULT_SPEED",
    "DEFAULT_CONE_DEG",
]

#: Speed along the path when none is given, m/s.
DEFAULT_SPEED = 0.5
#: Re-anchoring cone, degrees (see the module docstring for why 60).
DEFAULT_CONE_DEG = 60.0
#: Spline degree: C^4, enough for n <= 4.
DEGREE = 5
#: Samples per waypoint interval in the constant-speed re-timing.
RESAMPLE = 8
#: Samples per polynomial piece in the feasibility checks and the anchor search.
SCAN = 16
#: Chord-length spline parametric speed |p'(sigma)| (1 on a straight chord) below which the path is a cusp.
CUSP_SPEED = 0.25
#: rad: a heading within this of the cone counts as reaching it (so a path that just touches the cone, as a
#: closed path can at its seam, switches the same way on every lap).
SWITCH_TOL = 1e-9
_NATURAL = ([(3, 0.0), (4, 0.0)], [(3, 0.0), (4, 0.0)])
_GL_X, _GL_W = np.polynomial.legendre.leggauss(16)
#: s: an open path's end pieces are extended by this much (a simulator's last step may round past the end).
END_SLACK_S = 0.01
#: Factor on the slowest speed Assumption 1 allows (the re-timed speed is V to 1e-6; the heading reaches the cone).
U1_MARGIN = 1.01
_TIME_TOL = 1e-9  # s: evaluation just before t = 0 is round-off
_COLUMN_SETS = {2: ("x", "y"), 3: ("t", "x", "y"), 4: ("t", "x", "y", "theta")}
_SEP_NAMES = {",": "comma", ";": "semicolon", None: "space- or tab"}
_ALIASES = {"x": "x", "y": "y", "t": "t", "time": "t", "theta": "theta", "yaw": "theta", "heading": "theta"}


# ---------------------------------------------------------------------------------------------- CSV
@dataclass(frozen=True)
class PathFile:
    """The numeric rows of a path CSV.

    Attributes
    ----------
    columns : tuple of str
        ``("x", "y")``, ``("t", "x", "y")`` or ``("t", "x", "y", "theta")``: the order of ``data``'s columns.
    data : ndarray, shape (N, len(columns))
        m, s, rad.
    lines : tuple of int
        1-based line number of each row in the file.
    path : str
    """

    columns: tuple[str, ...]
    data: np.ndarray
    lines: tuple[int, ...]
    path: str

    @property
    def timed(self) -> bool:
        return "t" in self.columns

    def column(self, name: str) -> np.ndarray:
        return self.data[:, self.columns.index(name)]

    def labels(self) -> list[str]:
        """``file:line`` of every row (for messages)."""
        return [f"{self.path}:{line}" for line in self.lines]


def _header_columns(cells: list[str], where: str) -> tuple[str, ...] | None:
    """The canonical column names of a header row, None if the row is numeric."""
    numeric = []
    for c in cells:
        try:
            float(c)
            numeric.append(True)
        except ValueError:
            numeric.append(False)
    if all(numeric):
        return None
    names = tuple(_ALIASES.get(c.strip().lower()) for c in cells)
    if any(n is None for n in names) or sorted(names) not in [sorted(v) for v in _COLUMN_SETS.values()]:
        if any(numeric):  # a data row with a bad cell, not a header
            return None
        raise TrajectoryError(
            f"{where}: header {cells} is not a path header; use x,y (waypoints, m), t,x,y or t,x,y,theta "
            "(timed poses: s, m, m, rad), or leave the header out", line=where)
    return names


def _decode(raw: bytes, where: str) -> str:
    """The text of a path file: UTF-8, a leading byte-order mark (spreadsheet exports write one) dropped."""
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        utf16 = raw[:2] in (codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE)
        kind = " (the file is UTF-16, as a spreadsheet's 'Unicode text' export is)" if utf16 else ""
        raise TrajectoryError(
            f"{where}:{line}: byte {exc.start} (0x{raw[exc.start]:02x}) is not UTF-8 text{kind}: save the file as "
            "UTF-8 CSV (in a spreadsheet: 'CSV UTF-8'), columns x, y or t, x, y[, theta]",
            line=f"{where}:{line}", offset=exc.start) from None


def _separator(row: str) -> str | None:
    """The column separator of a file, read off its first row: ';' (a spreadsheet's export where the
    decimal mark is a comma), else ',', else None (runs of spaces or tabs)."""
    return ";" if ";" in row else "," if "," in row else None


def _cells(row: str, sep: str | None) -> list[str]:
    if sep is None:
        return row.split()
    return [c.strip() for c in next(csv.reader([row], delimiter=sep))]


def _not_a_number(where: str, name: str, cell: str, sep: str | None) -> TrajectoryError:
    hint = "; write numbers with a decimal point" if sep == ";" and "," in cell else ""
    return TrajectoryError(f"{where}: {name} = {cell!r} is not a number{hint}", line=where)


def _one_value(where: str, cell: str, sep: str | None, columns: tuple[str, ...] | None) -> TrajectoryError:
    """A row of one cell: columns the reader could not split (``columns``: those of the rows above)."""
    if columns is None:
        expected = ("comma-separated columns x, y (or t, x, y[, theta]); semicolons, spaces or tabs between "
                    "the columns are read too")
    else:
        expected = f"{_SEP_NAMES[sep]}-separated columns {', '.join(columns)} like the rows above"
    return TrajectoryError(f"{where}: one value {cell!r}, expected {expected}", line=where)


def read_path_csv(path) -> PathFile:
    """Read a path CSV: columns x, y (m), or t, x, y[, theta] (s, m, m, rad).

    Text in UTF-8 (a byte-order mark is dropped). Columns are separated by commas, by semicolons or
    by spaces and tabs: the first row that is not blank or a comment decides which, for the whole file
    (a row with a ``;`` means semicolons, else a ``,`` commas, else whitespace), so a file's rows cannot
    be read two ways. A header row is optional (names x, y, t or time, theta or yaw or heading, any
    order); without one the column count decides (2: x, y; 3: t, x, y; 4: t, x, y, theta). Blank lines
    and lines starting with ``#`` are skipped.

    Raises
    ------
    TrajectoryError
        Missing file, text that is not UTF-8 (``.offset``: the byte), no rows, a cell that is not a
        number, NaN or inf, or a row whose column count differs from the first one or is not 2, 3 or
        4; the message starts with ``file:line`` (``.line`` holds it).
    """
    p = Path(path)
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise TrajectoryError(f"cannot read the path file {str(p)!r}: {exc.strerror or exc}", line=str(p)) from None
    text = _decode(raw, str(p))
    columns: tuple[str, ...] | None = None
    sep: str | None = ""  # "" until the first row decides
    rows, lines = [], []
    for lineno, row in enumerate(text.splitlines(), start=1):
        row = row.strip()
        if not row or row.startswith("#"):
            continue
        if sep == "":
            sep = _separator(row)
        cells = _cells(row, sep)
        where = f"{p}:{lineno}"
        if len(cells) == 1:
            raise _one_value(where, cells[0], sep, columns if rows else None)
        if columns is None and not rows:
            named = _header_columns(cells, where)
            if named is not None:
                columns = named
                continue
            if len(cells) not in _COLUMN_SETS:
                raise TrajectoryError(
                    f"{where}: {len(cells)} columns; a path file has 2 (x, y), 3 (t, x, y) or 4 (t, x, y, theta) "
                    "numeric columns", line=where)
            columns = _COLUMN_SETS[len(cells)]
        if len(cells) != len(columns):
            raise TrajectoryError(
                f"{where}: {len(cells)} values, expected {len(columns)} ({', '.join(columns)}) like the rows above",
                line=where)
        values = []
        for name, cell in zip(columns, cells):
            try:
                value = float(cell)
            except ValueError:
                raise _not_a_number(where, name, cell, sep) from None
            if not math.isfinite(value):
                raise TrajectoryError(f"{where}: {name} = {cell!r}; every value must be a finite number", line=where)
            values.append(value)
        rows.append(values)
        lines.append(lineno)
    if not rows:
        raise TrajectoryError(f"{p}: no numeric rows; a path file has rows x,y (m) or t,x,y[,theta]", line=str(p))
    return PathFile(columns=columns, data=np.array(rows, dtype=float), lines=tuple(lines), path=str(p))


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


def _chained_from_jets(X: list, Y: list, n: int):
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


def _chained_scalar(X: list, Y: list, n: int):
    """The same as :func:`_chained_from_jets` in closed form for one instant (the control loop's path): X, Y are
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
class _Curve:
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
def _labels(labels, N: int) -> list[str]:
    if labels is None:
        return [f"waypoint {i}" for i in range(N)]
    labels = [str(s) for s in labels]
    if len(labels) != N:
        raise TrajectoryError(f"{len(labels)} labels for {N} waypoints")
    return labels


def _points(points, labels: list[str] | None, what: str, columns: int) -> np.ndarray:
    P = np.asarray(points, dtype=float)
    if P.ndim != 2 or P.shape[1] != columns:
        raise TrajectoryError(f"{what} must be an array of shape (N, {columns}), got shape {P.shape}")
    if P.shape[0] < 2:
        raise TrajectoryError(
            f"a path of {P.shape[0]} point{'s' if P.shape[0] != 1 else ''} cannot be tracked: give at least 3 "
            "waypoints (a quintic spline with natural ends needs 3)", count=int(P.shape[0]))
    bad = ~np.isfinite(P).all(axis=1)
    if bad.any():
        i = int(np.argmax(bad))
        where = labels[i] if labels else f"row {i}"
        raise TrajectoryError(f"{what}: {where} is not finite ({P[i].tolist()}); every coordinate must be a number",
                              index=i)
    return P


def _place(P: np.ndarray, placement) -> np.ndarray:
    """Points (N, 2) given in the frame at ``placement`` -> world."""
    frame = Frame(placement)
    if frame.identity:
        return P
    return frame.to_world(np.column_stack((P, np.zeros(len(P)))))[:, :2]


def _u1_floor(cone_deg: float) -> float:
    """Slowest speed (m/s) whose u1d = v cos(theta - theta_k) >= v cos(cone) stays above U1_MIN, the
    controller's Assumption 1 bound (a slower reference is refused by the controller during the run), with
    U1_MARGIN for the re-timing's speed error."""
    return U1_MARGIN * U1_MIN / math.cos(math.radians(cone_deg))


def _check_speed(speed, cone_deg: float) -> float:
    """V (m/s): a finite number, positive, and fast enough for Assumption 1 (:func:`_u1_floor`)."""
    try:
        V = float(speed)
    except (TypeError, ValueError):
        raise TrajectoryError(f"speed must be a positive number of m/s, got {speed!r}", speed=speed) from None
    if not (math.isfinite(V) and V > 0):
        raise TrajectoryError(
            f"speed must be a positive number of m/s, got {speed!r} (the path is driven forwards at V; "
            "Assumption 1 needs u1d away from zero)", speed=V)
    floor = _u1_floor(cone_deg)
    if V < floor:
        raise TrajectoryError(
            f"speed {V:g} m/s is too slow: between re-anchorings the path's heading is up to {cone_deg:g} degrees "
            f"from the frame's x axis, so u1d = V cos(heading) falls to {V * math.cos(math.radians(cone_deg)):.3g} "
            f"m/s, under the {U1_MIN:g} m/s the controller needs (Assumption 1: u1d away from zero); give a speed "
            f"of at least {floor:.3g} m/s", speed=V, min_speed=floor)
    return V


def _check_spacing(P: np.ndarray, labels: list[str], ratio: float) -> np.ndarray:
    """Chord lengths (N-1,) m; refuses duplicates and near-duplicates."""
    d = np.hypot(*np.diff(P, axis=0).T)
    limit = max(1e-9, ratio * float(np.median(d)))
    bad = d < limit
    if bad.any():
        i = int(np.argmax(bad))
        raise TrajectoryError(
            f"waypoints {labels[i]} and {labels[i + 1]} are {d[i]:.3g} m apart, under {ratio:g} times the median "
            f"spacing {np.median(d):.3g} m: remove one (near-duplicate waypoints kink the spline)",
            index=i, spacing=float(d[i]))
    return d


def _arc_on(spline, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Arc length of a BSpline from lo to hi (arrays), Gauss-Legendre."""
    nodes = lo[:, None] + 0.5 * (hi - lo)[:, None] * (_GL_X[None, :] + 1.0)
    sp = np.hypot(*spline(nodes.ravel(), nu=1).T).reshape(nodes.shape)
    return 0.5 * (hi - lo) * (sp @ _GL_W)


def _chord_spline(P, d, closed: bool):
    sigma = np.concatenate(([0.0], np.cumsum(d)))
    return sigma, make_interp_spline(sigma, P, k=DEGREE, bc_type="periodic" if closed else _NATURAL)


def _check_cusp(p, sigma: np.ndarray, labels: list[str]) -> None:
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
            s=s, index=i)


def _resample(p, sigma: np.ndarray, closed: bool, V: float):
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


# ------------------------------------------------------------------------------------ the reference
def _check_stops(curve: _Curve, min_speed, labels: list[str], tt: np.ndarray, cone_deg: float) -> None:
    """Refuse timed poses whose spline speed falls under min_speed (default 10 % of the mean): a stop; or
    under :func:`_u1_floor`: a recording too slow for Assumption 1 (times not in seconds, most likely)."""
    times = curve.scan_times()
    speed = np.hypot(*curve.derivatives(times, 1)[1].T)
    mean = float(curve.arc_length(np.array([curve.t1]))[0]) / curve.period
    limit = 0.1 * mean if min_speed is None else float(min_speed)
    floor = _u1_floor(cone_deg)
    if speed.min() >= max(limit, floor):
        return
    j = int(np.argmax(speed < max(limit, floor)))
    t = float(times[j])
    s = float(curve.arc_length(np.array([t]))[0])
    i = int(np.clip(np.searchsorted(tt, t, side="right") - 1, 0, len(labels) - 2))
    where = f"at arc length {s:.4g} m (t = {t:.4g} s, between {labels[i]} and {labels[i + 1]})"
    if speed[j] < limit:
        raise TrajectoryError(
            f"the recorded speed falls to {speed[j]:.3g} m/s (under {limit:.3g} m/s) {where}: a stop or reversal "
            "breaks Assumption 1 (u1d away from zero); cut it out of the recording, or re-time the path at a "
            "constant speed", t=t, s=s, speed=float(speed[j]))
    raise TrajectoryError(
        f"the recorded speed is {speed[j]:.3g} m/s {where}, under the {floor:.3g} m/s that keeps u1d = v cos(heading "
        f"in the frame) at or above the controller's {U1_MIN:g} m/s (Assumption 1; the heading is up to {cone_deg:g} "
        "degrees from the frame's x axis): give the times in seconds, or re-time the path at a constant speed "
        "(speed=, --speed)", t=t, s=s, speed=float(speed[j]), min_speed=floor)


def _recorded_heading_mismatch(curve: _Curve, tt: np.ndarray, theta: np.ndarray, labels: list[str]) -> float:
    """Largest |theta_i - atan2(y', x')| at the poses, rad; refuses a heading more than 90 degrees off (reversing)."""
    d1 = curve.derivatives(tt, 1)[1]
    mismatch = np.abs(wrap_angle(theta - np.arctan2(d1[:, 1], d1[:, 0])))
    bad = mismatch > math.pi / 2
    if bad.any():
        i = int(np.argmax(bad))
        raise TrajectoryError(
            f"at {labels[i]} the recorded heading {theta[i]:.4g} rad is {mismatch[i]:.3g} rad from the direction "
            "of motion: the vehicle drove backwards there; only forward driving is tracked (u1d keeps one sign), "
            "so split the recording where it reverses", index=i, t=float(tt[i]))
    return float(mismatch.max())


def _switches(grid: np.ndarray, th: np.ndarray, cone: float, rel) -> list[tuple[float, float]]:
    """Re-anchoring instants and frame headings [(t_k s, theta_k rad)] of a path with unwrapped heading
    th (K,) on the time grid (K,): the first time |theta - theta_k| reaches the cone (to SWITCH_TOL),
    refined by Brent's method on ``rel(t, target) = wrap(theta(t) - target)``; theta_(k+1) = theta_k +- cone."""
    out = []
    k_th, i = float(th[0]), 1
    while i < len(grid):
        d = th[i:] - k_th
        hit = np.flatnonzero(np.abs(d) >= cone - SWITCH_TOL)
        if not hit.size:
            break
        j = i + int(hit[0])
        target = k_th + math.copysign(cone, float(d[hit[0]]))
        lo, hi = float(grid[j - 1]), float(grid[j])
        f_lo, f_hi = rel(lo, target), rel(hi, target)
        if f_lo * f_hi < 0:
            t_k = brentq(lambda t: rel(t, target), lo, hi, xtol=1e-14, rtol=1e-15)
        else:  # the heading touches the cone (a tangency, within SWITCH_TOL) or hits it at a grid point
            t_k = hi if abs(f_hi) <= abs(f_lo) else lo
        out.append((float(t_k), target))
        k_th, i = target, j
    return out


class _PathAdvice:
    """``singularity`` of a PathReference's transform: the transform's own test, with advice for a path.

    The transform's advice (use the heading transform, a path whose slope stays small) does not apply
    to a reference that re-anchors: the path's heading stays within the cone of the current frame, so a
    robot heading beyond ``max_heading`` in it is that far off the path (it is not keeping up: too fast
    for its torques, or too far off at the start). Other singularities (the car's steering) keep the
    transform's message. Set on the reference's copy of the transform as an instance attribute, so the
    controller's ``transform.singularity(s)`` finds it and the transform keeps its class.
    """

    def __init__(self, transform: ChainedTransform, cone: float):
        self.transform, self.cone = transform, cone

    def __call__(self, s) -> str | None:
        why = self.transform.singularity(s)
        if why is None:  # every step of a run that tracks: nothing more to do
            return None
        limit = getattr(self.transform, "max_heading", math.pi / 2)
        th = float(wrap_angle(float(s[2])))  # x_(n-1) = tan th: the heading is s[2] (checked by _check_transform)
        if abs(th) <= limit:
            return why
        cone, lim = math.degrees(self.cone), math.degrees(limit)
        return (f"the robot's heading is {math.degrees(th):.1f} degrees from the x axis of the path's current frame, "
                f"beyond the x-aligned form's limit of {lim:.0f} degrees (it is singular at 90); the path itself "
                f"stays within {cone:.0f} degrees of that axis, so the robot is more than {lim - cone:.0f} degrees "
                "off the path's heading: it is not keeping up. Lower the speed (--speed, speed=), start nearer the "
                "path (--offset), or give the motors more torque (--torque-limit); the re-anchoring cone cannot "
                "widen that limit")


def _with_path_advice(transform: ChainedTransform, cone: float) -> ChainedTransform:
    """A copy of ``transform`` (same class, equal to it) whose ``singularity`` is :class:`_PathAdvice`; the
    transform itself if its class has no instance dictionary (``__slots__``: its own message stays)."""
    own = getattr(transform, "__dict__", {}).get("singularity")
    base = own.transform if isinstance(own, _PathAdvice) else transform  # a PathReference's transform again
    out = copy.copy(base)
    try:
        object.__setattr__(out, "singularity", _PathAdvice(base, cone))  # frozen dataclasses refuse setattr
    except AttributeError:
        return base
    return out


def _check_transform(transform: ChainedTransform) -> None:
    n = transform.n
    if n not in (3, 4):
        raise TrajectoryError(f"PathReference builds chained forms of dimension 3 or 4 (a quintic spline carries "
                              f"derivatives to 4th order), the {transform.name} transform has n = {n}")
    probe = np.zeros(n)
    probe[0], probe[-2], probe[-1] = 0.3, 0.2, -0.7
    s = np.asarray(transform.state_from_x(probe), dtype=float)
    if not (abs(s[0] - 0.3) < 1e-12 and abs(s[1] + 0.7) < 1e-12 and abs(s[2] - math.atan(0.2)) < 1e-12):
        raise TrajectoryError(
            f"PathReference needs an x-aligned chained form (x1 = x, x_(n-1) = tan th, x_n = y); the "
            f"{transform.name!r} transform is not one: use robot.vehicle.transform('x-aligned')",
            transform=transform.name)


def _transform_for(transform: ChainedTransform | None, vehicle) -> ChainedTransform:
    """The transform given, else the vehicle's x-aligned one, else the differential drive's (n = 3)."""
    if transform is None:
        return vehicle.transform("x-aligned") if vehicle is not None else XAligned()
    if vehicle is not None:
        vehicle.check_transform(transform)
    return transform


def _check_options(transform: ChainedTransform, laps, cone_deg) -> None:
    _check_transform(transform)
    if not (isinstance(laps, int) and laps >= 1):
        raise TrajectoryError(f"laps must be a positive integer, got {laps!r}", laps=laps)
    max_heading = math.degrees(getattr(transform, "max_heading", math.pi / 2))
    if not (math.isfinite(cone_deg) and 0 < cone_deg < max_heading):
        raise TrajectoryError(
            f"the re-anchoring cone must be between 0 and the {transform.name} transform's max heading "
            f"{max_heading:.4g} degrees, got {cone_deg}", cone_deg=cone_deg)


class PathReference(Reference):
    """A user's path (waypoints or timed poses) as a re-anchoring x-aligned chained-form reference.

    See the module docstring for the math and the choices. The constructor takes waypoints; use
    :meth:`from_poses` for timed poses and :meth:`from_csv` for a file.

    Parameters
    ----------
    waypoints : array_like, shape (N, 2)
        (x, y) in m, world frame, in driving order; the first equal to the last closes the path.
    transform : ChainedTransform, optional
        The vehicle's x-aligned transform (``robot.vehicle.transform("x-aligned")``: n = 3 for a
        differential drive, n = 4 for a car).
    vehicle : Vehicle, optional
        Instead of ``transform``: its x-aligned transform is used (``robot.vehicle``). Neither: the
        differential drive's :class:`XAligned`.
    speed : float, optional
        V, m/s (> 0), default ``DEFAULT_SPEED``.
    closed : bool, optional
        Periodic path; default: first waypoint == last.
    laps : int
        Closed path: how many laps the reference lasts (``duration`` = laps x one lap).
    cone_deg : float
        Re-anchoring cone, degrees, in (0, the transform's max_heading).
    max_steering_rad, wheelbase_m : float, optional
        Steering limit and wheelbase for the curvature check max |kappa| L <= tan(phi_max); default
        the transform's own (the car's), none for a differential drive.
    max_curvature_per_m : float, optional
        An extra bound on |kappa| (any vehicle).
    min_spacing_ratio : float
        Waypoints closer than this times the median spacing are refused.
    labels : sequence of str, optional
        A name per waypoint for messages (``from_csv`` gives ``file:line``).
    placement : (float, float, float)
        Pose (x m, y m, theta rad) in the world of the frame the waypoints are given in (the CLI's
        ``--origin``); default: they are world coordinates.
    name : str

    Attributes
    ----------
    transform : ChainedTransform
        A copy of the transform given (same class, equal to it) whose ``singularity`` message gives the
        remedies for a path (a lower speed, a nearer start, more torque).
    waypoints : ndarray, shape (N, 2)
        World frame, m.
    anchor_times : tuple of float
        Re-anchoring instants, s.
    duration : float
        s; the reference is defined on [0, duration].
    path_length : float
        m (one lap of a closed path).
    waypoint_times : ndarray, shape (N,)
        When the reference passes each waypoint, s.

    Raises
    ------
    TrajectoryError
        Bad input or an infeasible path (see the module docstring); fields hold the data
        (``index``, ``s`` arc length m, ``t`` s, ``kappa`` 1/m, ...).
    """

    def __init__(self, waypoints, transform: ChainedTransform | None = None, *, vehicle=None,
                 speed: float | None = None, closed: bool | None = None,
                 laps: int = 1, cone_deg: float = DEFAULT_CONE_DEG, max_steering_rad: float | None = None,
                 wheelbase_m: float | None = None, max_curvature_per_m: float | None = None,
                 min_spacing_ratio: float = 0.01, labels=None, placement=(0.0, 0.0, 0.0), name: str = "path"):
        transform = _transform_for(transform, vehicle)
        _check_options(transform, laps, cone_deg)
        V = _check_speed(DEFAULT_SPEED if speed is None else speed, cone_deg)
        P0 = np.asarray(waypoints, dtype=float)
        lab = _labels(labels, len(P0)) if P0.ndim == 2 else None
        P = _place(_points(waypoints, lab, "waypoints", 2), placement)
        lab = _labels(labels, len(P))
        closed = bool(np.hypot(*(P[-1] - P[0])) <= 1e-9) if closed is None else bool(closed)
        if closed and np.hypot(*(P[-1] - P[0])) > 1e-9:
            P, lab = np.vstack((P, P[:1])), lab + [lab[0]]
        distinct = len(P) - 1 if closed else len(P)
        if distinct < 3:
            raise TrajectoryError(
                f"a {'closed ' if closed else ''}path of {distinct} distinct waypoint{'s' if distinct != 1 else ''} is "
                "too short for the quintic spline: give at least 3 (add points along the path)", count=distinct)
        d = _check_spacing(P, lab, min_spacing_ratio)
        sigma, p = _chord_spline(P, d, closed)
        _check_cusp(p, sigma, lab)
        times, pts, bc = _resample(p, sigma, closed, V)
        spline = make_interp_spline(times, pts, k=DEGREE, bc_type=bc)
        self._setup(transform, P, lab, _Curve(spline, times[0], times[-1], closed), times[::RESAMPLE], laps, cone_deg,
                    max_steering_rad, wheelbase_m, max_curvature_per_m, name, speed=V)

    # -------------------------------------------------------------------------------- constructors
    @classmethod
    def from_poses(cls, poses, transform: ChainedTransform | None = None, *, vehicle=None, speed: float | None = None,
                   min_speed: float | None = None,
                   laps: int = 1, cone_deg: float = DEFAULT_CONE_DEG, max_steering_rad: float | None = None,
                   wheelbase_m: float | None = None, max_curvature_per_m: float | None = None,
                   min_spacing_ratio: float = 0.01, labels=None, placement=(0.0, 0.0, 0.0),
                   name: str = "path") -> "PathReference":
        """A reference from timed poses (t s, x m, y m[, theta rad]), shape (N, 3) or (N, 4).

        The curve is the natural quintic through (t_i - t_0, x_i, y_i); its speed is the recorded one.
        With ``speed`` the times are dropped and the path is re-timed at that constant speed (the
        waypoint constructor). ``min_speed`` (m/s; default 10 % of the mean speed): slower is a stop.
        A closed recording (first pose = last) is still an open path in time: only the waypoint form
        is periodic.
        """
        transform = _transform_for(transform, vehicle)
        _check_options(transform, laps, cone_deg)
        arr = np.asarray(poses, dtype=float)
        if arr.ndim != 2 or arr.shape[1] not in (3, 4):
            raise TrajectoryError(f"timed poses must be an array of shape (N, 3) (t, x, y) or (N, 4) (t, x, y, theta), "
                                  f"got shape {arr.shape}")
        cols = arr.shape[1]
        lab = _labels(labels, len(arr))
        A = _points(arr, lab, f"timed poses (t, x, y{', theta' if cols == 4 else ''})", cols).copy()
        A[:, 1:3] = _place(A[:, 1:3], placement)
        if cols == 4:
            A[:, 3] += Frame(placement).origin[2]
        t, P = A[:, 0], A[:, 1:3]
        dt = np.diff(t)
        if (dt <= 0).any():
            i = int(np.argmax(dt <= 0))
            raise TrajectoryError(
                f"times do not increase at {lab[i + 1]}: t = {t[i + 1]:.6g} s after t = {t[i]:.6g} s at {lab[i]}; "
                "timed poses must have strictly increasing times", index=i + 1, t=float(t[i + 1]))
        kw = dict(laps=laps, cone_deg=cone_deg, max_steering_rad=max_steering_rad, wheelbase_m=wheelbase_m,
                  max_curvature_per_m=max_curvature_per_m, min_spacing_ratio=min_spacing_ratio, name=name)
        if speed is not None:  # P is already placed in the world
            return cls(P, transform, speed=speed, closed=False, labels=lab, **kw)
        if len(A) < 3:
            raise TrajectoryError(f"a path of {len(A)} poses is too short for the quintic spline: give at least 3",
                                  count=len(A))
        d = np.hypot(*np.diff(P, axis=0).T)
        still = d <= 1e-12
        if still.any():
            i = int(np.argmax(still))
            raise TrajectoryError(
                f"the vehicle stands still between {lab[i]} and {lab[i + 1]} (t = {t[i]:.6g} to {t[i + 1]:.6g} s, "
                f"arc length {d[:i].sum():.4g} m): a stop breaks Assumption 1 (u1d away from zero); cut the stop "
                "out of the recording or re-time the path at a constant speed",
                index=i, t=float(t[i]), s=float(d[:i].sum()))
        tt = t - t[0]
        spline = make_interp_spline(tt, P, k=DEGREE, bc_type=_NATURAL)
        curve = _Curve(spline, 0.0, float(tt[-1]), False)
        _check_stops(curve, min_speed, lab, tt, cone_deg)
        mismatch = _recorded_heading_mismatch(curve, tt, A[:, 3], lab) if cols == 4 else None
        self = cls.__new__(cls)
        self._setup(transform, P, lab, curve, tt, laps, cone_deg, max_steering_rad, wheelbase_m,
                    max_curvature_per_m, name, speed=None, heading_mismatch=mismatch)
        return self

    @classmethod
    def from_csv(cls, path, transform: ChainedTransform | None = None, speed: float | None = None, *, vehicle=None,
                 **kw) -> "PathReference":
        """A reference from a path CSV (:func:`read_path_csv`): waypoints (x, y) at ``speed``, or timed
        poses (t, x, y[, theta]) at their times (re-timed at ``speed`` if it is given). Messages name the
        file and line. ``kw`` go to the constructor or :meth:`from_poses`."""
        transform = _transform_for(transform, vehicle)
        f = read_path_csv(path)
        if f.timed:
            cols = [f.column(c) for c in ("t", "x", "y", "theta") if c in f.columns]
            return cls.from_poses(np.column_stack(cols), transform, speed=speed, labels=f.labels(), **kw)
        return cls(np.column_stack((f.column("x"), f.column("y"))), transform, speed=speed, labels=f.labels(), **kw)

    # ---------------------------------------------------------------------------------- set-up
    def _setup(self, transform, P, labels, curve: _Curve, waypoint_times, laps, cone_deg, max_steering_rad,
               wheelbase_m, max_curvature_per_m, name, speed, heading_mismatch=None):
        if laps > 1 and not curve.periodic:
            raise TrajectoryError(f"laps = {laps} needs a closed path (first waypoint = last, or closed=True); "
                                  "this one is open", laps=laps)
        self.transform = _with_path_advice(transform, math.radians(cone_deg))
        self.name = name
        self.waypoints = P
        self.labels = list(labels)
        self.closed = curve.periodic
        self.laps = laps
        self.speed = speed
        self.cone = math.radians(cone_deg)
        self._curve = curve
        self.waypoint_times = np.asarray(waypoint_times, dtype=float)
        self.duration = curve.period * self.laps
        self.path_length = float(curve.arc_length(np.array([curve.t1]))[0])
        #: Largest |recorded theta - atan2(y', x')| over timed poses with headings, rad (else None).
        self.max_heading_mismatch = heading_mismatch
        self._check_curvature(transform, max_steering_rad, wheelbase_m, max_curvature_per_m)
        self._anchor()

    def _where(self, t: float) -> str:
        """'arc length s m (t = ... s, between waypoints a and b)' for messages."""
        s = float(self._curve.arc_length(np.array([t]))[0])
        tl = self._curve.t0 + (t - self._curve.t0) % self._curve.period if self.closed else t
        i = int(np.clip(np.searchsorted(self.waypoint_times, tl, side="right") - 1, 0, len(self.labels) - 2))
        return f"arc length {s:.4g} m (t = {t:.4g} s, between {self.labels[i]} and {self.labels[i + 1]})"

    def _check_curvature(self, transform, max_steering_rad, wheelbase_m, max_curvature_per_m):
        curve = self._curve
        times = curve.scan_times()
        D = curve.derivatives(times, 2)
        v, a = D[1], D[2]
        sp = np.hypot(v[:, 0], v[:, 1])
        kappa = (v[:, 0] * a[:, 1] - v[:, 1] * a[:, 0]) / sp**3
        j = int(np.argmax(np.abs(kappa)))
        self.max_curvature = float(abs(kappa[j]))
        self._max_curvature_time = float(times[j])
        self.speed_deviation = None if self.speed is None else float(np.abs(sp - self.speed).max() / self.speed)
        L = transform.vehicle_parameters().get("wheelbase") if wheelbase_m is None else float(wheelbase_m)
        phi_max = getattr(transform, "max_steering", None) if max_steering_rad is None else float(max_steering_rad)
        self.wheelbase, self.max_steering = L, phi_max
        if L is not None and phi_max is not None:
            limit = math.tan(phi_max) / L
            if self.max_curvature > limit:
                bad = int(np.argmax(np.abs(kappa) > limit))
                t = float(times[bad])
                raise TrajectoryError(
                    f"the path curvature {self.max_curvature:.4g} 1/m at {self._where(self._max_curvature_time)} needs "
                    f"a steering angle atan(kappa L) = {math.degrees(math.atan(self.max_curvature * L)):.4g} degrees; "
                    f"the car's limit is {math.degrees(phi_max):.4g} degrees (|kappa| <= tan(phi_max) / L = "
                    f"{limit:.4g} 1/m, a turn radius of at least {1.0 / limit:.4g} m); it first exceeds the limit at "
                    f"{self._where(t)}: space the waypoints of that turn wider or round it more",
                    kappa=self.max_curvature, kappa_max=limit, t=t, s=float(curve.arc_length(np.array([t]))[0]))
        if max_curvature_per_m is not None and self.max_curvature > max_curvature_per_m:
            t = self._max_curvature_time
            raise TrajectoryError(
                f"the path curvature {self.max_curvature:.4g} 1/m at {self._where(t)} is over the bound "
                f"{max_curvature_per_m:g} 1/m: space the waypoints of that turn wider or round it more",
                kappa=self.max_curvature, kappa_max=float(max_curvature_per_m), t=t)

    @property
    def breaks(self) -> np.ndarray:
        """Times (s) where the quintic pieces meet, over one lap (the 5th derivative jumps there)."""
        return self._curve.breaks.copy()

    def heading(self, times) -> np.ndarray:
        """World heading atan2(Y', X') of the path (N,) in rad, wrapped."""
        d1 = self._curve.derivatives(times, 1)[1]
        return np.arctan2(d1[:, 1], d1[:, 0])

    def curvature(self, times) -> np.ndarray:
        """Signed curvature (N,) in 1/m."""
        D = self._curve.derivatives(times, 2)
        v, a = D[1], D[2]
        return (v[:, 0] * a[:, 1] - v[:, 1] * a[:, 0]) / np.hypot(v[:, 0], v[:, 1]) ** 3

    def _heading_scalar(self, t: float) -> float:
        X, Y = self._curve.derivatives_at(float(t))
        return math.atan2(Y[1], X[1])

    def _anchor(self):
        """Frames F_k and switch instants t_k (module docstring): switch when |theta - theta_k| = cone."""
        c = self._curve
        grid = c.scan_times()
        if self.closed:
            grid = np.concatenate([grid[:-1] + k * c.period for k in range(self.laps)] + [[self.duration]])
        th = np.unwrap(self.heading(grid))
        step = np.abs(np.diff(th))
        if step.max() > self.cone / 4:  # the scan could step over a sector
            t = float(grid[int(np.argmax(step))])
            raise TrajectoryError(f"the path turns by {step.max():.3g} rad within one scan step at {self._where(t)}: "
                                  "round that turn over more waypoints", t=t)
        p0 = c.derivatives(np.array([0.0]), 0)[0, 0]
        frames = [(float(p0[0]), float(p0[1]), float(wrap_angle(float(th[0]))))]
        anchors = []
        for t_k, th_k in _switches(grid, th, self.cone, self._heading_rel):
            p = c.derivatives(np.array([t_k]), 0)[0, 0]
            anchors.append(t_k)
            frames.append((float(p[0]), float(p[1]), float(wrap_angle(th_k))))
        self.anchor_times = tuple(anchors)
        self._frames = [Frame(o) for o in frames]
        self._rot = [(math.cos(o[2]), math.sin(o[2]), o[0], o[1]) for o in frames]
        self.origin = self._frames[0].origin
        self._anchor_array = np.array(anchors, dtype=float)

    def _heading_rel(self, t: float, target: float) -> float:
        return float(wrap_angle(self._heading_scalar(t) - target))

    # --------------------------------------------------------------------------------- Reference API
    @functools.cached_property
    def frame(self) -> Frame:
        return self._frames[0]

    def frame_at(self, t: float) -> Frame:
        """The frame of ``evaluate(t)``'s chained values: F_k for t_k <= t < t_(k+1)."""
        return self._frames[bisect_right(self.anchor_times, t)]

    def _check_time(self, t_min: float, t_max: float) -> None:
        if t_min < -_TIME_TOL or t_max > self.duration + END_SLACK_S:
            bad = t_min if t_min < -_TIME_TOL else t_max
            more = " (a closed path can run several laps: laps=...)" if self.closed else ""
            raise TrajectoryError(
                f"reference {self.name!r} is defined on [0, {self.duration:.6g}] s (the path's {self.path_length:.4g} m"
                f"{' x ' + str(self.laps) + ' laps' if self.laps > 1 else ''}), asked at t = {bad:.6g} s: run for at "
                f"most {self.duration:.6g} s (--duration){more}", t=float(bad), duration=self.duration)

    def evaluate(self, t):
        """(x_d, u_d, u_d') at time t (s); shapes (n,), (2,), (2,), or (n, N), (2, N), (2, N) for N times.

        Chained values in the frame :meth:`frame_at` gives for each t.
        """
        n = self.transform.n
        if isinstance(t, float | int):  # the control loop's case: plain floats
            x, u, ud = self._evaluate_scalar(float(t))
            return np.array(x), np.array(u), np.array(ud)
        t = np.asarray(t, dtype=float)
        if t.size:
            self._check_time(float(t.min()), float(t.max()))
        k = np.searchsorted(self._anchor_array, t, side="right")
        rot = np.array(self._rot)[k]  # (N, 4)
        c, s, ox, oy = rot.T
        X, Y = self._curve.jets(t)
        Xl = [c * (X[0] - ox) + s * (Y[0] - oy)] + [c * X[j] + s * Y[j] for j in range(1, n + 1)]
        Yl = [c * (Y[0] - oy) - s * (X[0] - ox)] + [c * Y[j] - s * X[j] for j in range(1, n + 1)]
        x, u, ud = _chained_from_jets(Xl, Yl, n)
        return np.array(x), np.array(u), np.array(ud)

    def evaluate_floats(self, t):
        return self._evaluate_scalar(t)

    def _evaluate_scalar(self, t):
        if not -_TIME_TOL <= t <= self.duration + END_SLACK_S:
            self._check_time(t, t)
        c, s, ox, oy = self._rot[bisect_right(self.anchor_times, t)]
        X, Y = self._curve.derivatives_at(t)
        dx, dy = X[0] - ox, Y[0] - oy
        Xl = [c * dx + s * dy, c * X[1] + s * Y[1], c * X[2] + s * Y[2], c * X[3] + s * Y[3], c * X[4] + s * Y[4]]
        Yl = [c * dy - s * dx, c * Y[1] - s * X[1], c * Y[2] - s * X[2], c * Y[3] - s * X[3], c * Y[4] - s * X[4]]
        return _chained_scalar(Xl, Yl, self.transform.n)

    def evaluate_many(self, times):
        X, U, UD = self.evaluate(np.asarray(times, dtype=float))
        return X.T, U.T, UD.T

    def poses_at(self, times: np.ndarray, x_d: np.ndarray) -> np.ndarray:
        """World vehicle states (N, k) of chained values x_d (N, n), each row in the frame in effect at its time."""
        times = np.asarray(times, dtype=float)
        S = np.asarray(self.transform.state_from_x(np.asarray(x_d, dtype=float).T), dtype=float).T
        k = np.searchsorted(self._anchor_array, times, side="right")
        out = np.empty_like(S)
        for j in np.unique(k):
            rows = k == j
            out[rows] = self._frames[j].to_world(S[rows])
        return out

    def summary(self) -> dict:
        """Path facts for summary.json (units in the names)."""
        return {
            "path_length_m": self.path_length,
            "anchors": len(self.anchor_times),
            "anchor_times_s": list(self.anchor_times),
            "max_curvature_per_m": self.max_curvature,
            "path_waypoints": int(len(self.waypoints)),
            "path_closed": self.closed,
            "path_laps": self.laps,
            "path_duration_s": self.duration,
            "path_speed_m_per_s": self.speed,
            "path_speed_deviation": self.speed_deviation,
            "reanchor_cone_deg": math.degrees(self.cone),
            "max_heading_mismatch_rad": self.max_heading_mismatch,
        }

    def __repr__(self) -> str:
        return (f"PathReference({len(self.waypoints)} waypoints, {self.path_length:.4g} m, {self.duration:.4g} s, "
                f"{len(self.anchor_times)} anchors, {self.transform.name})")


def path_curve(reference: PathReference, times) -> np.ndarray:
    """World points (N, 2) of the reference curve at the given times (s), for plotting."""
    return reference._curve.derivatives(np.asarray(times, dtype=float), 0)[0]
