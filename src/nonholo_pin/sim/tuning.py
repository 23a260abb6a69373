"""Gains that fit the robot: one scale on every gain of the law, searched for the fastest run that never saturates,
slips or tips over. See docs/simulation.md ("Tuning").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..control.cascade import gains_from_poles
from ..control.controller import DEFAULT_KZ, DEFAULT_POLES, MotionForceController
from ..errors import GainError, OptionError, SimulationError, StateError, TrajectoryError
from .scenario import DEFAULT_FRICTION, DEFAULT_FRICTION_MARGIN, DEFAULT_NORMAL_FLOOR, TrackingRun, run_tracking

__all__ = ["TuneResult", "tune_gains", "settling_time"]


def _search(fits, max_steps: int) -> tuple[float | None, float | None]:
    """(largest scale found to fit, smallest found not to) by doubling up from 1 or halving down from it."""
    s = 1.0
    if fits(s):
        lo = s
        for _ in range(max_steps):
            if s * 2 > 8.0:
                return lo, None
            if not fits(s * 2):
                return lo, s * 2
            s *= 2
            lo = s
        return lo, None
    hi = s
    for _ in range(max_steps):
        s /= 2
        if s < 1 / 64:
            return None, hi
        if fits(s):
            return s, hi
        hi = s
    return None, hi


def _speed(row: dict) -> tuple[float, float]:
    """Sort key of a fitting candidate: settling time (never settled last), then final position error."""
    settle = row["settling_time_s"]
    return (math.inf if settle is None else settle, row["final_position_error_m"])


def settling_time(t: np.ndarray, position_error: np.ndarray, tol_m: float) -> float | None:
    """Last time (s) the position error exceeds ``tol_m``; 0 if it never does, None if it ends above it."""
    above = np.flatnonzero(position_error > tol_m)
    if above.size == 0:
        return 0.0
    if above[-1] == len(t) - 1:
        return None
    return float(t[above[-1] + 1])


@dataclass
class TuneResult:
    """What :func:`tune_gains` tried and chose.

    Attributes
    ----------
    candidates : list of dict
        One row per run, in the order tried: scale, poles, k1, kz, saturated_fraction,
        slip_predicted, tip_over_predicted, fits, settling_time_s, final_position_error_m,
        peak_torque_ratio.
    best : int
        Index of the chosen candidate.
    run : TrackingRun
        The chosen run.
    """

    candidates: list[dict]
    best: int
    run: TrackingRun = field(repr=False)

    @property
    def chosen(self) -> dict:
        return self.candidates[self.best]


def tune_gains(robot, reference, *, offset=(0.0, 0.5, 0.3), duration: float = 30.0, dt: float = 1e-3,
               poles=None, k1: float = 1.0, kz: float = DEFAULT_KZ, torque_limits="urdf",
               friction: float = DEFAULT_FRICTION,
               settle_tol_m: float = 1e-3, max_steps: int = 6, bisections: int = 3, kz_ratios=(1.0, 0.5, 0.25),
               progress=None, plant=None, faults=None, q_joints=None, sampling: str = "zoh", feasibility: str = "on",
               friction_margin: float = DEFAULT_FRICTION_MARGIN, normal_floor: float = DEFAULT_NORMAL_FLOOR,
               **law) -> TuneResult:
    """Search one gain scale for the fastest run that fits the limits (module docstring).

    Parameters
    ----------
    robot, reference
        As for :func:`nonholo_pin.run_tracking`.
    poles : sequence of float, optional
        Base poles (s-time); default -1.5 repeated n - 1 times.
    k1, kz : float
        Base Sigma1 and backstepping gains, 1/s.
    kz_ratios : sequence of float
        Ratios r tried for Kz = r s kz (module docstring).
    progress : callable, optional
        ``progress(done, expected)`` after each run (expected is an upper bound).
    plant, faults, q_joints, sampling, feasibility, friction_margin, normal_floor
        As for :func:`~nonholo_pin.sim.scenario.run_tracking` (with the filter on, "saturated" counts the steps
        where the filter changed the law's torque: a fitting run is one the filter never had to touch).
    **law
        The law's other keywords (:class:`~nonholo_pin.control.controller.MotionForceController`: joint_target,
        actuated, ...).

    Raises
    ------
    GainError
        No scale in [1/64, 8] fits (the message gives the least saturated candidate, ``.value`` its scale), or
        a bad ``kz`` or ``kz_ratios``.
    OptionError
        A settling tolerance that is not a positive number.
    """
    n = reference.transform.n
    base = np.asarray(list(DEFAULT_POLES) + [-1.5] * (n - 3) if poles is None else poles, dtype=float)
    if not (math.isfinite(settle_tol_m) and settle_tol_m > 0):
        raise OptionError(f"the settling tolerance must be a positive number of metres, got {settle_tol_m}",
                          option="settle_tol_m", value=settle_tol_m)
    gains_from_poles(base, k1)  # refuse bad base gains before any run
    if not (math.isfinite(kz) and kz > 0):
        raise GainError(f"kz must be positive (1/s), got {kz}", gain="kz", value=kz)
    ratios = [float(r) for r in kz_ratios]
    if not ratios or not all(math.isfinite(r) and r > 0 for r in ratios):
        raise GainError(f"kz_ratios must be positive numbers, got {list(kz_ratios)}", gain="kz_ratios",
                        value=list(kz_ratios))
    tried: dict[tuple[float, float], dict] = {}
    best: dict = {"key": None, "row": None, "run": None}
    expected = len(ratios) * (max_steps + bisections + 1)

    def attempt(s: float, r: float) -> bool:
        if (s, r) not in tried:
            row = {"scale": s, "kz_ratio": r, "poles": (s * base).tolist(), "k1": s * k1, "kz": r * s * kz}
            try:
                law_s = MotionForceController(robot, reference, gains=gains_from_poles(s * base, s * k1),
                                              Kz=r * s * kz, torque_limits=torque_limits, **law)
                run = run_tracking(robot, reference, law_s, plant, duration=duration, dt=dt, offset=offset,
                                   q_joints=q_joints, faults=faults, friction=friction, sampling=sampling,
                                   feasibility=feasibility, friction_margin=friction_margin,
                                   normal_floor=normal_floor)
            except (StateError, TrajectoryError, SimulationError) as exc:
                row.update(saturated_fraction=None, slip_predicted=None, tip_over_predicted=None, fits=False,
                           settling_time_s=None, final_position_error_m=None, peak_torque_ratio=None,
                           error=str(exc))
                run = None
            else:
                sm = run.summary
                fits = sm["saturated_fraction"] == 0.0 and not sm["slip_predicted"] and not sm["tip_over_predicted"]
                row.update(saturated_fraction=sm["saturated_fraction"], slip_predicted=sm["slip_predicted"],
                           tip_over_predicted=sm["tip_over_predicted"], fits=fits,
                           settling_time_s=settling_time(run.arrays["t"], run.arrays["position_error"], settle_tol_m),
                           final_position_error_m=sm["final_position_error_m"],
                           peak_torque_ratio=sm["peak_torque_ratio"], error=None)
                if fits:
                    key = _speed(row)
                    if best["key"] is None or key < best["key"]:
                        best.update(key=key, row=row, run=run)
            tried[(s, r)] = row
            if progress is not None:
                progress(len(tried), expected)
        return tried[(s, r)]["fits"]

    for r in ratios:
        lo, hi = _search(lambda s: attempt(s, r), max_steps)
        if lo is not None and hi is not None:
            for _ in range(bisections):
                mid = math.sqrt(lo * hi)
                if attempt(mid, r):
                    lo = mid
                else:
                    hi = mid
    rows = list(tried.values())
    if best["run"] is None:
        ran = [row for row in rows if row["saturated_fraction"] is not None]
        least = min(ran, key=lambda row: row["saturated_fraction"]) if ran else rows[0]
        what = (f"{100 * least['saturated_fraction']:.1f} % of steps saturated"
                if least["saturated_fraction"] is not None
                else least["error"])
        raise GainError(
            f"no gain scale in [1/64, 8] keeps the run within the limits from this start (closest: scale "
            f"{least['scale']:g}, Kz {least['kz']:g}: {what}); start nearer the reference, use a slower reference, "
            "or raise the limits (--torque-limit)", gain="scale", value=least["scale"])
    return TuneResult(candidates=rows, best=rows.index(best["row"]), run=best["run"])
