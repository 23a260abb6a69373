"""Several tracking laws on the same plant from the same start, at equal linearised bandwidth or equal peak torque:
one row of measured numbers each. See docs/baselines.md ("Equal bandwidth", "Equal peak torque", "Comparison
rows").
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..control.actuation import actuation_matrix
from ..control.baselines import ALL_CONTROLLERS, CONTROLLERS, make_controller
from ..control.controller import MotionForceController
from ..control.references import check_reference
from ..errors import OptionError, SimulationError, StateError, TrajectoryError
from ..model.chained import wrap_angle
from ..model.limits import actuator_limits
from ..model.limits import torque_limits as _torque_limits
from .faults import Faults, check_faults
from .plant_options import check_plant_options
from .scenario import DEFAULT_FRICTION, DEFAULT_FRICTION_MARGIN, DEFAULT_NORMAL_FLOOR, run_tracking
from .simulator import check_timing
from .tuning import settling_time

__all__ = ["COLUMNS", "EXTRA_COLUMNS", "SETTLE_TOL_M", "EQUALS", "PEAK_TOL", "Comparison", "compare",
           "run_comparison", "check_controllers", "check_peak_target", "smallest_torque_limit", "scenario_record",
           "tracking_errors", "control_effort", "jsonable"]

COLUMNS = ("controller", "final_position_error_m", "final_heading_error_rad", "settling_time_s",
           "rms_position_error_m", "peak_torque_Nm", "control_effort_N2m2s", "max_force_error_N", "step_cost_us")
EXTRA_COLUMNS = ("equal", "velocity_gain_scale", "saturated_fraction", "status")
#: Settling threshold of ``settling_time_s``, m.
SETTLE_TOL_M = 0.01
EQUALS = ("bandwidth", "peak-torque")
#: Most runs the peak-torque search spends on one controller.
PEAK_SEARCH_RUNS = 8
#: Relative tolerance of "the peak torque meets the target".
PEAK_TOL = 0.01
#: States the step cost is timed on.
TIMING_SAMPLES = 200
#: Errors that stop a run of a law that does not cope (reported in the row's status).
_RUN_FAILURES = (SimulationError, StateError, TrajectoryError)


@dataclass
class Comparison:
    """What :func:`run_comparison` measured.

    Attributes
    ----------
    rows : list of dict
        One per controller, keys :data:`COLUMNS` + :data:`EXTRA_COLUMNS`.
    series : dict
        controller -> {"t" (N+1,) s, "position_error" (N+1,) m, "heading_error" (N+1,) rad,
        "wheel_torque" (N+1, 2) N m} for the plot (absent for a run that stopped).
    equal : str
    target_peak_torque_Nm : float or None
        The peak-torque target (``equal="peak-torque"``).
    wheel_names : list of str
        The driven wheels whose torques ``series`` holds.
    scenario : dict
        What every law ran on (:func:`scenario_record`); JSON-ready.
    """

    rows: list[dict]
    series: dict = field(default_factory=dict)
    equal: str = "bandwidth"
    target_peak_torque_Nm: float | None = None
    wheel_names: list = field(default_factory=list)
    scenario: dict = field(default_factory=dict)


def check_controllers(controllers) -> list[str]:
    """The names in order without repeats; refuses an empty list or an unknown name (listing the known)."""
    names = [controllers] if isinstance(controllers, str) else list(controllers)
    unknown = [n for n in names if n not in ALL_CONTROLLERS]
    if unknown:
        raise OptionError(f"unknown controller{'s' if len(unknown) > 1 else ''} {', '.join(map(repr, unknown))}; "
                          f"known controllers: {', '.join(ALL_CONTROLLERS)}", option="controllers", value=unknown,
                          known=ALL_CONTROLLERS)
    if not names:
        raise OptionError(f"no controller to compare; known controllers: {', '.join(ALL_CONTROLLERS)}",
                          option="controllers", value=names, known=ALL_CONTROLLERS)
    return list(dict.fromkeys(names))


def smallest_torque_limit(robot, torque_limits="urdf", actuated=None) -> tuple[float, str | None]:
    """(bound N m, actuator) of the tightest torque limit in use on a revolute actuator; (inf, None) if none.

    ``torque_limits`` and ``actuated`` as for :func:`~nonholo_pin.sim.scenario.run_tracking`. Only
    revolute (and continuous) actuators count: the peak torque of a row is taken over them (a
    prismatic torso's bound is a force, N).
    """
    names = actuation_matrix(robot, actuated)[1]
    limits = actuator_limits(robot, names)
    bound = _torque_limits(torque_limits, limits)
    if bound is None or not limits.revolute.any():
        return math.inf, None
    revolute = np.flatnonzero(limits.revolute)
    k = int(revolute[np.argmin(bound[revolute])])
    return (float(bound[k]), names[k]) if np.isfinite(bound[k]) else (math.inf, None)


def check_peak_target(peak_torque, equal: str, limit: tuple[float, str | None] = (math.inf, None)) -> float | None:
    """The peak-torque target as a float (None: the default target), checked against ``equal`` and ``limit``.

    Parameters
    ----------
    peak_torque : float or None
        N m.
    equal : str
    limit : (float, str or None)
        :func:`smallest_torque_limit`: the tightest revolute bound in use, N m, and its actuator.

    Raises
    ------
    OptionError
        A target with ``equal="bandwidth"`` (it would be ignored), or one that is not a positive number.
    SimulationError
        A target above the tightest torque limit in use: the limits would clip every law below it.
    """
    if peak_torque is None:
        return None
    if equal != "peak-torque":
        raise OptionError(f"a peak-torque target ({peak_torque} N m) is only used with equal='peak-torque' "
                          f"(--equal peak-torque); with equal={equal!r} it would be ignored: drop it or add "
                          "--equal peak-torque", option="peak_torque", value=peak_torque)
    try:
        target = float(peak_torque)
    except (TypeError, ValueError):
        raise OptionError(f"the peak-torque target must be a number of N m, got {peak_torque!r}",
                          option="peak_torque", value=peak_torque) from None
    if not (math.isfinite(target) and target > 0):
        raise OptionError(f"the peak-torque target must be a positive number of N m, got {target:g}",
                          option="peak_torque", value=target)
    bound, actuator = limit
    if target > bound:
        raise SimulationError(f"the peak-torque target {target:g} N m is above the torque limit {bound:g} N m of "
                              f"{actuator}: every law would be clipped below it; give at most {bound:g} N m, or "
                              "raise the limit (--torque-limit VALUE or none; torque_limits=)",
                              option="peak_torque", value=target)
    return target


def jsonable(value):
    """Numbers, strings, None and (nested) lists/dicts of them; numpy scalars and arrays as Python ones."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple | np.ndarray):
        return [jsonable(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value if value is None or isinstance(value, bool | int | float | str) else str(value)


def _reference_parameters(reference) -> dict:
    """The reference's scalar and tuple fields (radius, speed, amplitude, origin, ...): what sets its shape."""
    if not dataclasses.is_dataclass(reference):
        return {}
    out = {}
    for f in dataclasses.fields(reference):
        value = getattr(reference, f.name)
        if f.name != "name" and isinstance(value, bool | int | float | str | tuple):
            out[f.name] = jsonable(value)
    return out


def scenario_record(robot, reference, controllers, *, duration: float, dt: float, offset, equal: str,
                    target_peak_torque_Nm: float | None, faults: dict, Kz=10.0, run_kwargs: dict | None = None) -> dict:
    """What every law of a comparison ran on, JSON-ready (``comparison.json``'s ``scenario``, the .md header).

    Parameters
    ----------
    robot, reference, controllers
        As for :func:`run_comparison`.
    duration, dt : float
        s.
    offset : (float, float, float)
        m, m, rad.
    equal : str
    target_peak_torque_Nm : float or None
    faults : dict
        :func:`~nonholo_pin.sim.faults.check_faults`'s record (plant_mass_scale, plant_com_shift_m,
        control_rate_hz, control_period_steps, sensor_noise, seed).
    Kz : float or sequence of float
        1/s.
    run_kwargs : dict
        The run's settings: plant (its name), contact_timeconst, friction, torque_limits, sampling, gains,
        force_reference.

    Returns
    -------
    dict
        robot (URDF path), vehicle, reference, transform, reference_parameters, controllers, duration_s,
        dt_s, offset, plant, contact_timeconst_s, friction, torque_limits, sampling, Kz_per_s, k1_per_s and
        poles_s_time (when gains are given), force_reference (bool), the fault fields, equal,
        target_peak_torque_Nm, peak_tolerance.
    """
    kw = dict(run_kwargs or {})
    gains = kw.get("gains")
    record = {
        "robot": str(robot.source.path),
        "vehicle": robot.vehicle.name,
        "reference": reference.name,
        "transform": reference.transform.name,
        "reference_parameters": _reference_parameters(reference),
        "controllers": list(controllers),
        "duration_s": float(duration),
        "dt_s": float(dt),
        "offset": [float(o) for o in offset],
        "plant": kw.get("plant", "kkt"),
        "contact_timeconst_s": kw.get("contact_timeconst"),
        "friction": float(kw.get("friction", DEFAULT_FRICTION)),
        "torque_limits": kw.get("torque_limits", "urdf"),
        "sampling": kw.get("sampling", "zoh"),
        "Kz_per_s": np.atleast_1d(np.asarray(Kz, dtype=float)).tolist(),
    }
    if gains is not None:
        record["k1_per_s"] = float(gains.k1)
        record["poles_s_time"] = [float(p) for p in np.real(gains.poles)]
    record["force_reference"] = kw.get("force_reference") is not None
    record.update(faults)
    record.update(equal=equal, target_peak_torque_Nm=target_peak_torque_Nm,
                  peak_tolerance=PEAK_TOL if equal == "peak-torque" else None)
    return jsonable(record)


def tracking_errors(reference, t: np.ndarray, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(position error (N,) m, heading error (N,) rad wrapped) of vehicle poses (N, 3) against the reference
    evaluated at the times t (N,) s.

    The reference is evaluated here at every t rather than read from the law's logged x_d, which a law
    sampled at a lower rate holds between its samples (the error would then include the hold's lag).
    """
    X_d = reference.evaluate_many(np.asarray(t, dtype=float))[0]
    pose_d = reference.poses_at(t, X_d)[:, :3]
    return np.hypot(pose[:, 0] - pose_d[:, 0], pose[:, 1] - pose_d[:, 1]), wrap_angle(pose[:, 2] - pose_d[:, 2])


def control_effort(t: np.ndarray, tau: np.ndarray) -> float:
    """Integral of |tau|^2 dt (N^2 m^2 s) of a torque held over each step [t_k, t_k+1)."""
    return float(np.sum(np.sum(tau[:-1] ** 2, axis=1) * np.diff(t)))


def _step_cost_us(run, samples: int = TIMING_SAMPLES, repeat: int = 3) -> float:
    """Median wall time (us) of one ``step`` of the run's law on states recorded in the run."""
    law, a = run.controller, run.arrays
    idx = np.linspace(0, len(a["t"]) - 1, min(samples, len(a["t"]))).astype(int)
    states = [(float(a["t"][k]), a["q"][k], a["v"][k]) for k in idx]
    law.step(*states[0])  # warm up
    per = []
    for _ in range(repeat):
        for t, q, v in states:
            t0 = time.perf_counter()
            law.step(t, q, v)
            per.append(time.perf_counter() - t0)
    return float(np.median(per) * 1e6)


def _row(name: str, run, errors, equal: str, scale: float, timing_samples: int, force_reference: bool,
         target: float | None) -> dict:
    s, a = run.summary, run.arrays
    position, heading = errors
    peak = s["peak_torque_Nm"]
    met = target is None or abs(peak / target - 1.0) <= PEAK_TOL
    return {
        "controller": name,
        "final_position_error_m": float(position[-1]),
        "final_heading_error_rad": float(abs(heading[-1])),
        "settling_time_s": settling_time(a["t"], position, SETTLE_TOL_M),
        "rms_position_error_m": float(np.sqrt(np.mean(position**2))),
        "peak_torque_Nm": s["peak_torque_Nm"],
        "control_effort_N2m2s": control_effort(a["t"], a["tau"]),
        "max_force_error_N": s["max_force_error_N"] if force_reference else None,
        "step_cost_us": _step_cost_us(run, timing_samples),
        "equal": equal,
        "velocity_gain_scale": scale,
        "saturated_fraction": s["saturated_fraction"],
        "status": "ok" if met else f"target not met (peak {peak:.3g} N m)",
    }


def _failed_row(name: str, equal: str, scale: float, exc: Exception) -> dict:
    row = {c: None for c in COLUMNS + EXTRA_COLUMNS}
    row.update(controller=name, equal=equal, velocity_gain_scale=scale, status=f"stopped: {exc}")
    return row


def _series(run, errors, wheel_cols) -> dict:
    a = run.arrays
    return {"t": a["t"], "position_error": errors[0], "heading_error": errors[1],
            "wheel_torque": a["tau"][:, wheel_cols]}


def _scale_for_peak(run_at, target: float, first: tuple[float, float] | None = None) -> tuple[float, float]:
    """(scale, peak): secant on log peak vs log scale towards peak(scale) within ``PEAK_TOL`` of target.

    ``run_at(scale) -> peak`` runs the law unclipped; ``first`` = (1, peak at 1) if already known.
    Returns the iterate closest to the target in log(peak) when none meets it within
    ``PEAK_SEARCH_RUNS`` runs, or once two iterates' peaks agree within PEAK_TOL / 10 (a floor the
    gain does not move); the caller checks the reported run against the target.
    """
    s0, p0 = first if first is not None else (1.0, run_at(1.0))
    tried = [(s0, p0)]
    if abs(p0 / target - 1.0) <= PEAK_TOL:
        return s0, p0
    s1 = s0 * target / p0  # the first torques are about M Kz |u_c(0)|: linear in the velocity gain
    p1 = run_at(s1)
    tried.append((s1, p1))
    for _ in range(PEAK_SEARCH_RUNS - 2):
        if abs(p1 / target - 1.0) <= PEAK_TOL:
            return s1, p1
        if s1 != s0 and abs(p1 / p0 - 1.0) <= 0.1 * PEAK_TOL:
            break  # the peak no longer moves with the gain (the reference's own torque): no scale meets the target
        slope = math.log(p1 / p0) / math.log(s1 / s0) if s1 != s0 and p1 != p0 else 1.0
        slope = min(max(slope, 0.2), 3.0)  # keep the step sane where the peak moves to another instant
        s0, p0, s1 = s1, p1, s1 * (target / p1) ** (1.0 / slope)
        p1 = run_at(s1)
        tried.append((s1, p1))
    return min(tried, key=lambda sp: abs(math.log(sp[1] / target)))


def run_comparison(robot, reference, controllers=CONTROLLERS, *, duration: float = 25.0, dt: float = 1e-3,
                   offset=(0.0, 0.5, 0.3), equal: str = "bandwidth", peak_torque: float | None = None,
                   Kz=10.0, timing_samples: int = TIMING_SAMPLES, progress=None, plant=None, faults=None,
                   friction: float = DEFAULT_FRICTION, q_joints=None, sampling: str = "zoh", feasibility: str = "on",
                   friction_margin: float = DEFAULT_FRICTION_MARGIN, normal_floor: float = DEFAULT_NORMAL_FLOOR,
                   controller_options: dict | None = None, **law) -> Comparison:
    """Run each controller on the same scenario and measure it (module docstring).

    Parameters
    ----------
    robot, reference
        As for :func:`~nonholo_pin.sim.scenario.run_tracking`.
    controllers : sequence of str
        Names from :data:`~nonholo_pin.control.baselines.ALL_CONTROLLERS` (default: the paper's law and the two
        baselines).
    duration, dt : float
        s.
    offset : (float, float, float)
        Start = reference pose at t = 0 plus (dx m, dy m, dth rad), at rest.
    controller_options : dict, optional
        {name: keywords} for :func:`~nonholo_pin.control.baselines.make_controller` (the adaptive law's bodies and
        gains, the integral gain).
    equal : {"bandwidth", "peak-torque"}
    peak_torque : float, optional
        Target peak |tau| over the revolute actuators, N m, for ``equal="peak-torque"`` only; at most the
        tightest revolute torque limit in use (:func:`smallest_torque_limit`).
    Kz : float or sequence of float
        The paper's backstepping gain (the baselines' velocity gains follow it).
    timing_samples : int
        Recorded states the step cost is timed on.
    progress : callable, optional
        ``progress(message)`` before each run.
    plant, faults, friction, q_joints, sampling
        As for :func:`~nonholo_pin.sim.scenario.run_tracking`, the same for every law.
    feasibility, friction_margin, normal_floor
        As for :func:`~nonholo_pin.sim.scenario.run_tracking`: the filter wraps the paper's law (a baseline keeps
        its own clipping); the unclipped runs that measure each law's peak torque run without it.
    **law
        The paper law's keywords (:class:`~nonholo_pin.control.controller.MotionForceController`: gains,
        torque_limits (default "urdf"), actuated, force_reference, joint_target, kernel); the baselines are
        built on it.

    Returns
    -------
    Comparison
        Its ``scenario`` records what every law ran on (:func:`scenario_record`).

    Raises
    ------
    OptionError
        An unknown controller name (listing the known ones), an unknown ``equal``, a target that is not
        a positive number or given with ``equal="bandwidth"``, or ``controller=`` (for ``controllers=``).
    SimulationError
        A target above the tightest torque limit in use; bad timing or faults (before anything runs).
    VehicleError
        A baseline asked for on a vehicle it does not exist for (car-like).
    """
    names = check_controllers(controllers)
    if equal not in EQUALS:
        raise OptionError(f"equal must be one of {', '.join(EQUALS)}, got {equal!r}", option="equal", value=equal,
                          known=EQUALS)
    if "controller" in law:
        raise OptionError("give the laws as controllers=[...], not controller=", option="controller",
                          value=law["controller"])
    # bad input is refused here, once: what fails inside a run is then the law's doing (reported in its row)
    check_timing(duration, dt)
    check_reference(reference, duration, dt)
    plant = check_plant_options(plant)
    faults = faults or Faults()
    fault_record = check_faults(faults.plant_mass_scale, faults.plant_com_shift, faults.control_rate_hz,
                                faults.sensor_noise, dt, sampling, faults.seed, faults.plant_payload)
    options = dict(controller_options or {})
    law = {"torque_limits": "urdf", **law}
    limit = (smallest_torque_limit(robot, law["torque_limits"], law.get("actuated"))
             if equal == "peak-torque" else (math.inf, None))
    peak_torque = check_peak_target(peak_torque, equal, limit)
    has_force_reference = law.get("force_reference") is not None
    Kz0 = np.asarray(Kz, dtype=float)
    unknown = sorted(set(options) - set(names))
    if unknown:
        raise OptionError(f"controller_options for {', '.join(unknown)}, which are not compared", option="controllers",
                          value=unknown, known=tuple(names))
    for name in names:  # the laws' own options, refused before anything runs
        if options.get(name) or name in ("paper-adaptive", "paper-integral"):
            make_controller(name, MotionForceController(robot, reference, Kz=Kz0, **law), **options.get(name, {}))
    say = progress or (lambda message: None)

    def run(name, scale, **over):
        say(name if equal == "bandwidth" else f"{name}: velocity gain x {scale:.4g}" + (" (unclipped)" if over else ""))
        paper = MotionForceController(robot, reference, Kz=Kz0 * scale, **dict(law, **over))
        return run_tracking(robot, reference, make_controller(name, paper, **options.get(name, {})), plant,
                            duration=duration, dt=dt, offset=offset, q_joints=q_joints, faults=faults,
                            friction=friction, sampling=sampling, feasibility="off" if over else feasibility,
                            friction_margin=friction_margin, normal_floor=normal_floor)

    scales = {n: 1.0 for n in names}
    target = None
    if equal == "peak-torque":
        peaks = {}
        for n in names:  # every law at equal bandwidth, unclipped, first: the default target is their smallest
            try:
                peaks[n] = run(n, 1.0, torque_limits=None).summary["peak_torque_Nm"]
            except _RUN_FAILURES:
                peaks[n] = None
        known = [p for p in peaks.values() if p is not None]
        if not known and peak_torque is None:
            raise SimulationError("no law completed its run at equal bandwidth: there is no peak torque to match; "
                                  "give peak_torque=")
        # the default: the smallest peak, capped at the tightest limit (a target above it cannot be met clipped)
        target = float(peak_torque if peak_torque is not None else min(min(known), limit[0]))
        for n in names:
            if peaks[n] is None:
                continue
            try:
                scales[n] = _scale_for_peak(lambda s, n=n: run(n, s, torque_limits=None).summary["peak_torque_Nm"],
                                            target, (1.0, peaks[n]))[0]
            except _RUN_FAILURES:
                pass  # reported by the final run below
    rows, series = [], {}
    wheel_names = list(robot.vehicle.driven)
    for n in names:
        try:
            r = run(n, scales[n])
        except _RUN_FAILURES as exc:
            rows.append(_failed_row(n, equal, scales[n], exc))
            continue
        cols = [r.controller.actuator_names.index(w) for w in wheel_names]
        errors = tracking_errors(reference, r.arrays["t"], r.arrays["pose"])
        rows.append(_row(n, r, errors, equal, scales[n], timing_samples, has_force_reference, target))
        series[n] = _series(r, errors, cols)
    settings = {"plant": plant.name, "contact_timeconst": getattr(plant, "contact_timeconst", None),
                "friction": friction, "torque_limits": law["torque_limits"], "sampling": sampling,
                "gains": law.get("gains"), "force_reference": law.get("force_reference")}
    scenario = scenario_record(robot, reference, names, duration=duration, dt=dt, offset=offset, equal=equal,
                               target_peak_torque_Nm=target, faults=fault_record, Kz=Kz, run_kwargs=settings)
    return Comparison(rows=rows, series=series, equal=equal, target_peak_torque_Nm=target, wheel_names=wheel_names,
                      scenario=scenario)


def compare(robot, reference, controllers=CONTROLLERS, *, duration: float = 25.0, dt: float = 1e-3,
            offset=(0.0, 0.5, 0.3), equal: str = "bandwidth", **kwargs) -> list[dict]:
    """The rows of :func:`run_comparison` (same arguments): one dict per controller."""
    return run_comparison(robot, reference, controllers, duration=duration, dt=dt, offset=offset, equal=equal,
                          **kwargs).rows
