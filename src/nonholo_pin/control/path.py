"""A user's own path as a chained-form reference: waypoints or timed poses -> x_d, u_d, u_d'.

Re-anchoring, feasibility checks and the choices behind them: docs/paths.md.
"""

from __future__ import annotations

import copy
import functools
import math
from bisect import bisect_right

import numpy as np
from scipy.interpolate import make_interp_spline
from scipy.optimize import brentq

from ..errors import OptionError, TrajectoryError
from ..model.chained import ChainedTransform, XAligned, wrap_angle
from ..model.frames import Frame
from .path_curve import (
    DEGREE,
    NATURAL_ENDS,
    RESAMPLE,
    PathCurve,
    chained_from_jets,
    chained_scalar,
    check_cusp,
    check_spacing,
    check_speed,
    chord_spline,
    place_points,
    resample_at_speed,
    u1_floor,
    waypoint_array,
    waypoint_labels,
)
from .path_file import read_path_csv
from .references import U1_MIN, Reference

__all__ = ["PathReference", "path_curve", "DEFAULT_SPEED", "DEFAULT_CONE_DEG"]

#: Speed along the path when none is given, m/s.
DEFAULT_SPEED = 0.5
#: Re-anchoring cone, degrees (see the module docstring for why 60).
DEFAULT_CONE_DEG = 60.0
#: rad: a heading within this of the cone counts as reaching it (so a path that just touches the cone, as a
#: closed path can at its seam, switches the same way on every lap).
SWITCH_TOL = 1e-9
#: s: an open path's end pieces are extended by this much (a simulator's last step may round past the end).
END_SLACK_S = 0.01
_TIME_TOL = 1e-9  # s: evaluation just before t = 0 is round-off


# ------------------------------------------------------------------------------------ the reference
def _check_stops(curve: PathCurve, min_speed, labels: list[str], tt: np.ndarray, cone_deg: float) -> None:
    """Refuse timed poses whose spline speed falls under min_speed (default 10 % of the mean): a stop; or
    under :func:`u1_floor`: a recording too slow for Assumption 1 (times not in seconds, most likely)."""
    times = curve.scan_times()
    speed = np.hypot(*curve.derivatives(times, 1)[1].T)
    mean = float(curve.arc_length(np.array([curve.t1]))[0]) / curve.period
    limit = 0.1 * mean if min_speed is None else float(min_speed)
    floor = u1_floor(cone_deg)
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
            "constant speed", t=t, value=float(speed[j]), limit=limit)
    raise TrajectoryError(
        f"the recorded speed is {speed[j]:.3g} m/s {where}, under the {floor:.3g} m/s that keeps u1d = v cos(heading "
        f"in the frame) at or above the controller's {U1_MIN:g} m/s (Assumption 1; the heading is up to {cone_deg:g} "
        "degrees from the frame's x axis): give the times in seconds, or re-time the path at a constant speed "
        "(speed=, --speed)", t=t, value=float(speed[j]), limit=floor)


def _recorded_heading_mismatch(curve: PathCurve, tt: np.ndarray, theta: np.ndarray, labels: list[str]) -> float:
    """Largest |theta_i - atan2(y', x')| at the poses, rad; refuses a heading more than 90 degrees off (reversing)."""
    d1 = curve.derivatives(tt, 1)[1]
    mismatch = np.abs(wrap_angle(theta - np.arctan2(d1[:, 1], d1[:, 0])))
    bad = mismatch > math.pi / 2
    if bad.any():
        i = int(np.argmax(bad))
        raise TrajectoryError(
            f"at {labels[i]} the recorded heading {theta[i]:.4g} rad is {mismatch[i]:.3g} rad from the direction "
            "of motion: the vehicle drove backwards there; only forward driving is tracked (u1d keeps one sign), "
            "so split the recording where it reverses", index=i, t=float(tt[i]), value=float(mismatch[i]),
            limit=math.pi / 2)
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
        raise OptionError(f"PathReference builds chained forms of dimension 3 or 4 (a quintic spline carries "
                          f"derivatives to 4th order), the {transform.name} transform has n = {n}", option="transform",
                          value=transform.name)
    probe = np.zeros(n)
    probe[0], probe[-2], probe[-1] = 0.3, 0.2, -0.7
    s = np.asarray(transform.state_from_x(probe), dtype=float)
    if not (abs(s[0] - 0.3) < 1e-12 and abs(s[1] + 0.7) < 1e-12 and abs(s[2] - math.atan(0.2)) < 1e-12):
        raise OptionError(
            f"PathReference needs an x-aligned chained form (x1 = x, x_(n-1) = tan th, x_n = y); the "
            f"{transform.name!r} transform is not one: use robot.vehicle.transform('x-aligned')",
            option="transform", value=transform.name)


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
        raise TrajectoryError(f"laps must be a positive integer, got {laps!r}", value=laps, limit=1)
    max_heading = math.degrees(getattr(transform, "max_heading", math.pi / 2))
    if not (math.isfinite(cone_deg) and 0 < cone_deg < max_heading):
        raise TrajectoryError(
            f"the re-anchoring cone must be between 0 and the {transform.name} transform's max heading "
            f"{max_heading:.4g} degrees, got {cone_deg}", value=cone_deg, limit=max_heading)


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
        Bad input or an infeasible path (see the module docstring); fields hold the data (``t`` s, ``index``
        of a waypoint, ``value`` and ``limit``: the quantity that breaks a bound and the bound, e.g. a curvature
        in 1/m, a speed in m/s; for a cusp, ``value`` is its arc length, m).
    OptionError
        A chained transform that is not an x-aligned form of dimension 3 or 4 (``.option`` "transform").
    """

    def __init__(self, waypoints, transform: ChainedTransform | None = None, *, vehicle=None,
                 speed: float | None = None, closed: bool | None = None,
                 laps: int = 1, cone_deg: float = DEFAULT_CONE_DEG, max_steering_rad: float | None = None,
                 wheelbase_m: float | None = None, max_curvature_per_m: float | None = None,
                 min_spacing_ratio: float = 0.01, labels=None, placement=(0.0, 0.0, 0.0), name: str = "path"):
        transform = _transform_for(transform, vehicle)
        _check_options(transform, laps, cone_deg)
        V = check_speed(DEFAULT_SPEED if speed is None else speed, cone_deg)
        P0 = np.asarray(waypoints, dtype=float)
        lab = waypoint_labels(labels, len(P0)) if P0.ndim == 2 else None
        P = place_points(waypoint_array(waypoints, lab, "waypoints", 2), placement)
        lab = waypoint_labels(labels, len(P))
        closed = bool(np.hypot(*(P[-1] - P[0])) <= 1e-9) if closed is None else bool(closed)
        if closed and np.hypot(*(P[-1] - P[0])) > 1e-9:
            P, lab = np.vstack((P, P[:1])), lab + [lab[0]]
        distinct = len(P) - 1 if closed else len(P)
        if distinct < 3:
            raise TrajectoryError(
                f"a {'closed ' if closed else ''}path of {distinct} distinct waypoint{'s' if distinct != 1 else ''} is "
                "too short for the quintic spline: give at least 3 (add points along the path)", value=distinct,
                limit=3)
        d = check_spacing(P, lab, min_spacing_ratio)
        sigma, p = chord_spline(P, d, closed)
        check_cusp(p, sigma, lab)
        times, pts, bc = resample_at_speed(p, sigma, closed, V)
        spline = make_interp_spline(times, pts, k=DEGREE, bc_type=bc)
        self._setup(transform, P, lab, PathCurve(spline, times[0], times[-1], closed), times[::RESAMPLE],
                    laps, cone_deg,
                    max_steering_rad, wheelbase_m, max_curvature_per_m, name, speed=V)

    # -------------------------------------------------------------------------------- constructors
    @classmethod
    def from_poses(cls, poses, transform: ChainedTransform | None = None, *, vehicle=None, speed: float | None = None,
                   min_speed: float | None = None,
                   laps: int = 1, cone_deg: float = DEFAULT_CONE_DEG, max_steering_rad: float | None = None,
                   wheelbase_m: float | None = None, max_curvature_per_m: float | None = None,
                   min_spacing_ratio: float = 0.01, labels=None, placement=(0.0, 0.0, 0.0),
                   name: str = "path") -> PathReference:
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
                                  f"got shape {arr.shape}", value=arr.shape)
        cols = arr.shape[1]
        lab = waypoint_labels(labels, len(arr))
        A = waypoint_array(arr, lab, f"timed poses (t, x, y{', theta' if cols == 4 else ''})", cols).copy()
        A[:, 1:3] = place_points(A[:, 1:3], placement)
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
                                  value=len(A), limit=3)
        d = np.hypot(*np.diff(P, axis=0).T)
        still = d <= 1e-12
        if still.any():
            i = int(np.argmax(still))
            raise TrajectoryError(
                f"the vehicle stands still between {lab[i]} and {lab[i + 1]} (t = {t[i]:.6g} to {t[i + 1]:.6g} s, "
                f"arc length {d[:i].sum():.4g} m): a stop breaks Assumption 1 (u1d away from zero); cut the stop "
                "out of the recording or re-time the path at a constant speed",
                index=i, t=float(t[i]))
        tt = t - t[0]
        spline = make_interp_spline(tt, P, k=DEGREE, bc_type=NATURAL_ENDS)
        curve = PathCurve(spline, 0.0, float(tt[-1]), False)
        _check_stops(curve, min_speed, lab, tt, cone_deg)
        mismatch = _recorded_heading_mismatch(curve, tt, A[:, 3], lab) if cols == 4 else None
        self = cls.__new__(cls)
        self._setup(transform, P, lab, curve, tt, laps, cone_deg, max_steering_rad, wheelbase_m,
                    max_curvature_per_m, name, speed=None, heading_mismatch=mismatch)
        return self

    @classmethod
    def from_csv(cls, path, transform: ChainedTransform | None = None, speed: float | None = None, *, vehicle=None,
                 **kw) -> PathReference:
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
    def _setup(self, transform, P, labels, curve: PathCurve, waypoint_times, laps, cone_deg, max_steering_rad,
               wheelbase_m, max_curvature_per_m, name, speed, heading_mismatch=None):
        if laps > 1 and not curve.periodic:
            raise TrajectoryError(f"laps = {laps} needs a closed path (first waypoint = last, or closed=True); "
                                  "this one is open", value=laps)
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
                    value=self.max_curvature, limit=limit, t=t)
        if max_curvature_per_m is not None and self.max_curvature > max_curvature_per_m:
            t = self._max_curvature_time
            raise TrajectoryError(
                f"the path curvature {self.max_curvature:.4g} 1/m at {self._where(t)} is over the bound "
                f"{max_curvature_per_m:g} 1/m: space the waypoints of that turn wider or round it more",
                value=self.max_curvature, limit=float(max_curvature_per_m), t=t)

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
                                  "round that turn over more waypoints", t=t, value=float(step.max()),
                                  limit=self.cone / 4)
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
                f"most {self.duration:.6g} s (--duration){more}", t=float(bad),
                limit=0.0 if t_min < -_TIME_TOL else self.duration)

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
        x, u, ud = chained_from_jets(Xl, Yl, n)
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
        return chained_scalar(Xl, Yl, self.transform.n)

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

    @property
    def curve(self) -> PathCurve:
        """The reference curve p(t) in the world (its derivatives, arc length, pieces)."""
        return self._curve

    def __repr__(self) -> str:
        return (f"PathReference({len(self.waypoints)} waypoints, {self.path_length:.4g} m, {self.duration:.4g} s, "
                f"{len(self.anchor_times)} anchors, {self.transform.name})")


def path_curve(reference: PathReference, times) -> np.ndarray:
    """World points (N, 2) of the reference curve at the given times (s), for plotting."""
    return reference.curve.derivatives(np.asarray(times, dtype=float), 0)[0]
