"""``nonholo-pin track``: run a tracking scenario end to end and save it."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..control.feasibility import DEFAULT_FRICTION_MARGIN, DEFAULT_NORMAL_FLOOR, FEASIBILITY_MODES
from ..sim.scenario import DEFAULT_FRICTION
from .options import robot_kwargs

__all__ = [
    "add_track_parser", "add_scenario_options", "check_writable", "write_outputs", "add_plant_options",
    "add_run_options", "plant_options", "faults", "law_options", "build_scenario", "cmd_track", "run_from_args",
    "format_summary", "limit_warnings", "PLANTS", "add_adaptive_options", "controller_options", "feasibility_options",
]


def _floats(count: int | None = None):
    def parse(text: str) -> list[float]:
        try:
            vals = [float(t) for t in text.replace(" ", "").split(",") if t]
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected numbers separated by commas, got {text!r}") from None
        if count is not None and len(vals) != count:
            raise argparse.ArgumentTypeError(f"expected {count} numbers separated by commas, got {text!r}")
        return vals

    return parse


def add_scenario_options(p: argparse.ArgumentParser, add_robot_options, duration_s: float = 25.0) -> None:
    """Options that define a scenario (robot, reference, start, gains, limits): shared by track and tune."""
    p.add_argument("--robot", default="diffdrive",
                   help="diffdrive, carlike, tiago, tiago_no_hand, or a URDF path whose wheels, steering and vehicle "
                   "class are found from its geometry (default: diffdrive)")
    add_robot_options(p)
    p.add_argument("--reference", choices=("circle", "sine", "path"), default=None,
                   help="reference (default: the vehicle's: circle for a differential drive, sine for a car); "
                   "path: the waypoints or timed poses of --path")
    p.add_argument("--path", default=None, metavar="FILE",
                   help="CSV of waypoints (x, y in m) or timed poses (t, x, y[, theta]) for --reference path")
    p.add_argument("--speed", type=float, default=None,
                   help="reference speed, m/s (circle: along the path; sine: along x)")
    p.add_argument("--radius", type=float, default=None, help="circle radius, m (default 1)")
    p.add_argument("--amplitude", type=float, default=None, help="sine amplitude, m (default 0.5)")
    p.add_argument("--wavenumber", type=float, default=None, help="sine wavenumber, rad/m (default 0.5)")
    p.add_argument("--origin", type=_floats(3), default=[0.0, 0.0, 0.0], metavar="X,Y,THETA",
                   help="pose of the reference's frame in the world (m, m, rad; default 0,0,0)")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help=f"simulated time (of each run), s (default {duration_s:g}, or a shorter path's own duration)")
    p.set_defaults(default_duration_s=duration_s)
    p.add_argument("--dt", type=float, default=1e-3, metavar="S", help="time step, s (default 0.001)")
    p.add_argument("--offset", type=_floats(3), default=[0.0, 0.5, 0.3], metavar="DX,DY,DTHETA",
                   help="start = reference pose at t=0 plus this (m, m, rad; world frame), at rest (default 0,0.5,0.3)")
    p.add_argument("--poles", type=_floats(), nargs="+", default=None, metavar="P",
                   help="Sigma2 poles in s-time, n-1 values with negative real part (default -1.5 -1.5)")
    p.add_argument("--k1", type=float, default=1.0, help="Sigma1 gain, 1/s (default 1)")
    p.add_argument("--kz", type=float, default=10.0, help="backstepping gain, 1/s (default 10)")
    p.add_argument("--hold-joints", action="store_true",
                   help="hold every free joint (an arm) still instead of the robot's preset joint motion")
    p.add_argument("--torque-limit", default="urdf", metavar="urdf|none|VALUE",
                   help="actuator bounds kept by the controller: the URDF's effort limits (default), none, "
                   "or one value in N m for every revolute actuator (prismatic ones keep the URDF's)")
    p.add_argument("--friction", type=float, default=DEFAULT_FRICTION, metavar="MU",
                   help="tyre-ground friction coefficient for friction use and slip prediction "
                   f"(default {DEFAULT_FRICTION:g})")
    p.add_argument("--feasibility", choices=FEASIBILITY_MODES, default="on",
                   help="on (default): each step's torque is the closest to the law's that keeps the actuator "
                   "limits, every wheel within its friction cone and every support above its normal-force floor "
                   "(where normal forces can be computed; the summary says why not); off: the law as it is")
    p.add_argument("--friction-margin", type=float, default=DEFAULT_FRICTION_MARGIN, metavar="F",
                   help="the filter's cones keep (1 - F) mu, 0 <= F < 1 "
                   f"(default {DEFAULT_FRICTION_MARGIN:g})")
    p.add_argument("--normal-floor", type=float, default=DEFAULT_NORMAL_FLOOR, metavar="F",
                   help="the filter keeps every support's normal force above F times its static share, 0 <= F < 1 "
                   f"(default {DEFAULT_NORMAL_FLOOR:g})")
    p.add_argument("--quiet", action="store_true", help="no progress bar, no table, no warnings")
    p.add_argument("--progress-delay", type=float, default=2.0, metavar="S",
                   help="show the progress bar (on a terminal) once a run has taken S s of wall time (default 2)")


#: The plants by their command-line names.
PLANTS = ("kkt", "mujoco")


def add_plant_options(p: argparse.ArgumentParser) -> None:
    """The simulated plant and the faults between it and the controller (track and compare)."""
    p.add_argument("--plant", choices=PLANTS, default="kkt",
                   help="kkt: ideal rolling constraints (default); mujoco: MuJoCo's friction contacts "
                   "(extra 'mujoco'), "
                   "with --friction as the contacts' friction")
    p.add_argument("--contact-timeconst", type=float, default=None, metavar="S",
                   help="MuJoCo's contact time constant, s (default 0.005; smaller: stiffer contact, less creep)")
    p.add_argument("--plant-mass-scale", type=float, default=1.0, metavar="S",
                   help="model mismatch: the plant's masses and inertias times S (the controller keeps the URDF's)")
    p.add_argument("--plant-com-shift", type=_floats(2), default=[0.0, 0.0], metavar="DX,DY",
                   help="model mismatch: the plant's chassis centre of mass moved by DX,DY m")
    p.add_argument("--control-rate", type=float, default=None, metavar="HZ",
                   help="controller sampled at HZ with zero-order hold, the plant stepping at 1/dt (default 1/dt)")
    p.add_argument("--sensor-noise", type=_floats(3), default=[0.0, 0.0, 0.0], metavar="SP,SH,SV",
                   help="Gaussian noise on the measured position (m), heading (rad), velocities (default 0,0,0)")
    p.add_argument("--seed", type=int, default=0, help="seed of the sensor noise (default 0)")
    p.add_argument("--plant-payload", default=None, metavar="LINK,KG[,X,Y,Z]",
                   help="model mismatch: a point mass of KG kg added to the plant's URDF at X,Y,Z m in LINK's frame "
                   "(default its origin)")


def add_run_options(p: argparse.ArgumentParser) -> None:
    """The law and its actuation for one run (track, and every case of a sweep)."""
    p.add_argument("--controller", default="paper", metavar="NAME",
                   help="paper (default), fierro-lewis or kinematic-pid (baselines of the literature), paper-adaptive "
                   "(the paper's law estimating inertial parameters online: --adapt), paper-integral (the paper's law "
                   "with integral action: --integral)")
    p.add_argument("--actuated", default=None, metavar="all|J1,J2,...",
                   help="actuated joints; 'all' = B = I (fully actuated, lambda assignable); default: wheels + "
                   "free joints")
    p.add_argument("--lambda-d", type=_floats(), default=None, metavar="N,...",
                   help="constant desired constraint force per constraint row, N (with --actuated all)")
    p.add_argument("--sampling", choices=("zoh", "stage"), default="zoh",
                   help="zoh: torque held over each step (default); stage: controller evaluated at every RK4 stage")


def add_adaptive_options(p: argparse.ArgumentParser) -> None:
    """The adaptive law's and integral action's options (track, sweep, compare); docs/adaptive.md."""
    p.add_argument("--adapt", default=None, metavar="BODIES",
                   help="with --controller paper-adaptive: bodies whose inertial parameters are estimated, comma "
                   "separated: chassis (the root joint's body), a link's name, payload@LINK (a point mass at "
                   "--payload-point in LINK's frame) (default: chassis)")
    p.add_argument("--adapt-gain", default=None, metavar="G|BODY=G,...",
                   help="adaptation gain gamma, one for every body or per body (default 3e5 for bodies, metric "
                   "diag(1, L^2/2, L^4) with L = 0.3 m; 10 for a payload's mass)")
    p.add_argument("--adapt-law", choices=("nominal-gain", "ce"), default=None,
                   help="nominal-gain: the paper's law plus Y (theta_hat - theta_0) (default); ce: the paper's law on "
                   "the estimated model")
    p.add_argument("--adapt-schedule", type=float, default=None, metavar="Y0",
                   help="gain schedule: the update's gain times max over the past of 1/(1 + (max|y|/Y0)^2), m "
                   "(default 0.02)")
    p.add_argument("--adapt-leak", type=float, default=None, metavar="SIGMA",
                   help="sigma-modification, 1/s: bounds the estimates' drift under sensor noise (default 0.01; 0: "
                   "off)")
    p.add_argument("--adapt-composite", type=float, default=None, metavar="RATE",
                   help="energy prediction-error term, 1/s: learns what the motion excites, such as the mass on the "
                   "sine path (default 10; 0: off)")
    p.add_argument("--adapt-dissipation", type=float, default=None, metavar="G",
                   help="weight of the dissipated power the composite term estimates beside the parameters (the "
                   "plant's unmodelled losses, such as soft contacts; default 0.3; 0: none, the energy balance then "
                   "assumes a plant without losses)")
    p.add_argument("--payload-point", type=_floats(3), default=None, metavar="X,Y,Z",
                   help="where a payload@LINK mass sits in LINK's frame, m (default 0,0,0)")
    p.add_argument("--integral", type=float, default=None, metavar="KI",
                   help="integral action on the chained error, 1/s (paper, paper-adaptive, paper-integral; "
                   "paper-integral's default 0.75); anti-windup: starts once the error is within 5 cm, frozen "
                   "on saturated steps")


#: The adaptive options and the keyword each becomes.
ADAPT_FLAGS = (("adapt", "--adapt"), ("adapt_gain", "--adapt-gain"), ("adapt_law", "--adapt-law"),
                ("adapt_schedule", "--adapt-schedule"), ("adapt_leak", "--adapt-leak"),
                ("adapt_composite", "--adapt-composite"), ("adapt_dissipation", "--adapt-dissipation"),
                ("payload_point", "--payload-point"))


def _adapt_gain(text: str):
    from ..errors import OptionError

    parts = [t.strip() for t in text.split(",") if t.strip()]
    try:
        if len(parts) == 1 and "=" not in parts[0]:
            return float(parts[0])
        return {k.strip(): float(g) for k, g in (p.split("=", 1) for p in parts)}
    except ValueError:
        raise OptionError(f"--adapt-gain takes a number or BODY=NUMBER,..., got {text!r}", option="--adapt-gain",
                          value=text) from None


def controller_options(args, name: str | None = None) -> tuple[str, dict]:
    """(the law's name, its keywords for :func:`~nonholo_pin.control.baselines.make_controller`) from the options.

    ``--integral`` with ``paper`` makes it ``paper-integral``; adaptive options with another law than
    ``paper-adaptive`` are refused (they would be ignored).
    """
    from ..errors import OptionError

    name = name or getattr(args, "controller", "paper")
    given = [flag for key, flag in ADAPT_FLAGS if getattr(args, key, None) is not None]
    integral = getattr(args, "integral", None)
    if name == "paper" and integral is not None:
        name = "paper-integral"
    if given and name != "paper-adaptive":
        raise OptionError(f"{', '.join(given)} set the adaptive law; the controller is {name}: add --controller "
                          "paper-adaptive, or drop them", option=given[0], value=name)
    if integral is not None and name not in ("paper-adaptive", "paper-integral"):
        raise OptionError(f"--integral is integral action in the paper's law (paper, paper-adaptive, "
                          f"paper-integral); {name} has none", option="--integral", value=integral)
    if name not in ("paper-adaptive", "paper-integral"):
        return name, {}
    kw: dict = {"integral": integral}
    if name == "paper-adaptive":
        if args.adapt is not None:
            kw["adapt"] = [a.strip() for a in args.adapt.split(",")]
        if args.adapt_gain is not None:
            kw["adapt_gain"] = _adapt_gain(args.adapt_gain)
        for key, opt in (("adapt_law", "law"), ("adapt_schedule", "schedule"), ("adapt_leak", "leak"),
                         ("adapt_composite", "composite"), ("adapt_dissipation", "dissipation_gain"),
                         ("payload_point", "payload_point")):
            if getattr(args, key, None) is not None:
                kw[opt] = getattr(args, key)
    return name, kw


def build_scenario(args):
    """(robot, reference, q_joints, joint_target, poles) from the scenario options."""
    from ..control.presets import joint_preset, make_reference
    from ..model.robot import load_robot

    robot = load_robot(args.robot, **robot_kwargs(args))
    ref_name = args.reference or robot.vehicle.default_reference
    if getattr(args, "path", None) and ref_name != "path":
        from ..errors import OptionError

        raise OptionError(f"--path is read only with --reference path (the reference is {ref_name}); add "
                          "--reference path, or drop --path", option="--path", value=args.path)
    reference = make_reference(ref_name, speed=args.speed, radius=args.radius, amplitude=args.amplitude,
                               wavenumber=args.wavenumber, vehicle=robot.vehicle, origin=args.origin,
                               path=getattr(args, "path", None))
    q_joints, joint_target = (None, None) if args.hold_joints else joint_preset(robot)
    poles = [p for group in args.poles for p in group] if args.poles else [-1.5] * (reference.transform.n - 1)
    if args.duration is None:  # a path (not a loop) ends: run to its end unless told otherwise
        args.duration = min(args.default_duration_s, getattr(reference, "duration", None) or args.default_duration_s)
    return robot, reference, q_joints, joint_target, poles


def add_track_parser(sub, add_robot_options) -> None:
    p = sub.add_parser(
        "track",
        help="run the motion/force tracking controller on the constrained simulation",
        description="Track a reference with the cascaded-backstepping controller and save the run. "
        "Values starting with '-' go after '=' (e.g. --offset=-0.2,0.5,0.3).",
    )
    add_scenario_options(p, add_robot_options)
    add_plant_options(p)
    add_run_options(p)
    add_adaptive_options(p)
    p.add_argument("--out", default="runs/track", metavar="DIR", help="output directory (default runs/track)")
    p.add_argument("--html", default=None, metavar="FILE",
                   help="also write a standalone HTML replay (meshcat, opens offline in a browser)")
    p.add_argument("--plots", default=None, metavar="DIR", help="also write PNG figures into DIR")
    p.set_defaults(func=cmd_track)


def format_summary(summary: dict) -> str:
    """Summary table (quantity, value, unit)."""
    rows = [
        ("robot", summary["robot"], ""),
        ("plant / controller", f"{summary.get('plant', 'kkt')} / {summary.get('controller', 'paper')}", ""),
        ("reference / transform", f"{summary['reference']} / {summary['transform']} (n = {summary['chained_dim']})",
         ""),
        ("duration / dt", f"{summary['duration_s']:g} / {summary['dt_s']:g}", "s"),
        ("final position error", f"{summary['final_position_error_m']:.3e}", "m"),
        ("final heading error", f"{summary['final_heading_error_rad']:.3e}", "rad"),
        ("rms position error", f"{summary['rms_position_error_m']:.3e}", "m"),
        ("max |lambda - lambda_d| (last quarter)", f"{summary['max_force_error_N']:.3e}", "N"),
        ("max |lambda ctrl - lambda sim|", f"{summary['max_lambda_mismatch_N']:.3e}", "N"),
        ("max |J v|", f"{summary['max_constraint_violation']:.3e}", "m/s"),
        ("peak torque (revolute joints)", f"{summary['peak_torque_Nm']:.3f}", "N m"),
        ("peak |tau| / limit", "-" if summary.get("peak_torque_ratio") is None
         else f"{summary['peak_torque_ratio']:.3f}", ""),
        ("saturated steps", f"{100 * summary.get('saturated_fraction', 0.0):.1f}", "%"),
        ("min normal force", "-" if summary.get("min_normal_force_N") is None
         else f"{summary['min_normal_force_N']:.2f}", "N"),
        ("peak friction use (mu = {:g})".format(summary["friction_coefficient"]),
         "-" if summary.get("peak_friction_use") is None else f"{summary['peak_friction_use']:.3f}", ""),
        *_feasibility_rows(summary),
        ("force case", summary["force_case"], ""),
        *_contact_rows(summary),
        ("wall time", f"{summary['wall_time_s']:.2f}", "s"),
        ("realtime factor", f"{summary['realtime_factor']:.2f}", "x"),
    ]
    w = max(len(r[0]) for r in rows)
    return "\n".join(f"{name:<{w}}  {value} {unit}".rstrip() for name, value, unit in rows)


def _feasibility_rows(summary: dict) -> list[tuple[str, str, str]]:
    """The filter's rows where it ran; where it could not be built, why (none where it was turned off: the table is
    the law's as it was)."""
    if summary.get("feasibility") != "on":
        reason = summary.get("feasibility_reason")
        return [] if reason in (None, "feasibility='off'") else [("feasibility filter", f"off: {reason}", "")]
    return [("feasibility filter: tau changed / QP", f"{100 * summary['feasibility_changed_fraction']:.1f} / "
             f"{100 * summary['feasibility_qp_fraction']:.1f}", "%"),
            ("feasibility filter: infeasible steps", f"{summary['feasibility_infeasible_steps']}", "")]


def _contact_rows(summary: dict) -> list[tuple[str, str, str]]:
    """A friction plant's slip and contact-force agreement rows (none for the ideal plant)."""
    if "max_slip_m_per_s" not in summary:
        return []
    rows = [("max slip speed (contact points)", f"{summary['max_slip_m_per_s']:.3e}", "m/s")]
    if summary.get("contact_force_rms_error_N") is not None:
        rows.append(("rms |lambda predicted - measured| (2nd half)", f"{summary['contact_force_rms_error_N']:.3e}",
                     "N"))
    return rows


def _progress_bar(enabled: bool, delay_s: float = 2.0):
    if not enabled:
        return None, None
    from tqdm import tqdm

    bar = None

    def progress(k, N):
        nonlocal bar
        if bar is None:
            # delay: the bar appears only on runs longer than delay_s of wall time (2 s by default)
            bar = tqdm(total=N, unit="step", delay=delay_s, file=sys.stderr, leave=False)
        bar.update(k - bar.n)  # simulate reports every ceil(N / 1000) steps

    def close():
        if bar is not None:
            bar.close()

    return progress, close


def run_from_args(args, progress=None):
    """The :class:`~nonholo_pin.sim.scenario.TrackingRun` that ``nonholo-pin track`` with ``args`` runs.

    ``args``: the namespace of the track options (:func:`add_scenario_options` and track's own); a
    sweep runs its cases through this same function, so a case equals its serial ``track`` run.
    """
    from ..control.baselines import make_controller
    from ..control.controller import MotionForceController
    from ..sim.scenario import check_run, run_tracking

    robot, reference, q_joints, joint_target, poles = build_scenario(args)
    law_kw, plant = law_options(args, robot, poles, joint_target), plant_options(args)
    check_run(robot, reference, args.duration, args.dt, args.friction)  # the run's input, then the law's
    name, options = controller_options(args)
    law = make_controller(name, MotionForceController(robot, reference, **law_kw), **options)
    return run_tracking(robot, reference, law, plant, duration=args.duration, dt=args.dt, offset=tuple(args.offset),
                        q_joints=q_joints, faults=faults(args), friction=args.friction, sampling=args.sampling,
                        progress=progress, **feasibility_options(args))


def feasibility_options(args) -> dict:
    """run_tracking's feasibility keywords from the scenario options."""
    return {"feasibility": args.feasibility, "friction_margin": args.friction_margin,
            "normal_floor": args.normal_floor}


def law_options(args, robot, poles, joint_target) -> dict:
    """The paper law's keywords (:class:`~nonholo_pin.control.controller.MotionForceController`) from the options."""
    from ..control.cascade import gains_from_poles

    actuated = None
    if getattr(args, "actuated", None):
        actuated = "all" if args.actuated == "all" else [s.strip() for s in args.actuated.split(",") if s.strip()]
    force_reference = None
    if getattr(args, "lambda_d", None) is not None:
        import numpy as np

        from ..errors import OptionError

        if len(args.lambda_d) != robot.m:
            raise OptionError(
                f"--lambda-d needs {robot.m} values, one per constraint row ({', '.join(robot.constraint_labels)})",
                option="--lambda-d", value=list(args.lambda_d))
        lam_d = np.array(args.lambda_d)
        force_reference = lambda t: lam_d  # noqa: E731
    return {"gains": gains_from_poles(poles, args.k1), "Kz": args.kz, "actuated": actuated,
            "force_reference": force_reference, "joint_target": joint_target, "torque_limits": args.torque_limit}


def plant_options(args):
    """The plant options of :func:`add_plant_options` (``--plant`` by name)."""
    from ..sim.plant_options import KKTPlantOptions, MujocoPlantOptions

    if args.contact_timeconst is not None and args.plant != "mujoco":
        from ..errors import OptionError

        raise OptionError(f"--contact-timeconst sets MuJoCo's contacts; the {args.plant} plant has none: add "
                          "--plant mujoco, or drop --contact-timeconst", option="--contact-timeconst",
                          value=args.contact_timeconst)
    if args.plant == "mujoco":
        return MujocoPlantOptions(contact_timeconst=args.contact_timeconst)
    return KKTPlantOptions()


def faults(args):
    """The :class:`~nonholo_pin.sim.faults.Faults` of :func:`add_plant_options`."""
    from ..sim.faults import Faults

    payload = getattr(args, "plant_payload", None)
    if payload is not None:
        payload = tuple(t.strip() for t in payload.split(","))
    return Faults(plant_mass_scale=args.plant_mass_scale, plant_com_shift=tuple(args.plant_com_shift),
                  control_rate_hz=args.control_rate, sensor_noise=tuple(args.sensor_noise), seed=args.seed,
                  plant_payload=payload)


def check_writable(*paths) -> None:
    """Refuse, before a run, an output location that cannot be created (nothing is created here).

    Each path's nearest existing ancestor must be a writable directory (a file there, or a read-only
    directory, would fail only after the simulation).
    """
    import os

    from ..errors import OptionError

    for path in paths:
        if path is None:
            continue
        target = Path(path)
        if target.exists() and not os.access(target, os.W_OK):
            raise OptionError(f"cannot write {target}: permission denied; choose another output location",
                              value=str(target))
        probe = target if target.exists() and target.is_dir() else target.parent
        while not probe.exists():
            probe = probe.parent
        if not probe.is_dir() or not os.access(probe, os.W_OK | os.X_OK):
            why = "is a file" if not probe.is_dir() else "is not writable"
            raise OptionError(f"cannot write {target}: {probe} {why}; choose another output location",
                              value=str(target))


def write_outputs(run, out, html=None, plots=None) -> list[Path]:
    """run.npz and summary.json in ``out``, the replay and the figures if asked: all of them, or none.

    A write that fails part way (a disk full, a location that refuses files) removes what this call
    had written, so a failed command leaves no partial result behind.
    """
    from ..outputs.results import save_run

    written: list[Path] = []
    fresh = [Path(d) for d in (out, plots) if d is not None and not Path(d).exists()]
    try:
        written.extend(save_run(run, Path(out)))
        if html:
            from ..outputs.replay import write_replay_html

            written.append(write_replay_html(run, html))
        if plots:
            from ..outputs.plots import write_plots

            written.extend(write_plots(run, plots))
    except BaseException:
        for path in written:
            Path(path).unlink(missing_ok=True)
        for d in fresh:
            if d.is_dir() and not any(d.iterdir()):
                d.rmdir()
        raise
    return written


def cmd_track(args) -> int:
    check_writable(args.out, args.html, args.plots)

    progress, close = _progress_bar(not args.quiet and sys.stdout.isatty(), args.progress_delay)
    try:
        run = run_from_args(args, progress)
    finally:
        if close:
            close()
    written = write_outputs(run, args.out, args.html, args.plots)
    if not args.quiet:
        print(format_summary(run.summary))
        print("wrote " + ", ".join(str(p) for p in written))
        for line in limit_warnings(run.summary):
            print(f"nonholo-pin: warning: {line}", file=sys.stderr)
        if run.summary.get("fixed_parameters"):
            print(f"nonholo-pin: note: {', '.join(run.summary['fixed_parameters'])} cannot be identified from this "
                  "robot's motion (their regressor columns are zero or combinations of the adapted ones): kept at "
                  "nominal", file=sys.stderr)
    return 0


def limit_warnings(summary: dict) -> list[str]:
    """One line per physical limit the run reached: saturation, predicted slip, predicted tip-over."""
    out = []
    if summary.get("feasibility") == "on" and summary.get("feasibility_changed_fraction", 0.0) > 0:
        changed = 100 * summary["feasibility_changed_fraction"]
        out.append(f"the feasibility filter changed the law's torque on {changed:.1f} % of the steps (to keep the "
                   "actuator limits, the friction cones and the normal-force floors; "
                   "tracking slower than designed; `nonholo-pin tune` finds gains that need no change)")
        if summary.get("feasibility_infeasible_steps"):
            out.append(f"on {summary['feasibility_infeasible_steps']} steps no torque met every limit (the "
                       f"least-violating one was applied, up to {summary['feasibility_max_violation_N']:.3g} N over)")
    elif summary.get("saturated_fraction", 0.0) > 0:
        out.append(f"actuators saturated on {100 * summary['saturated_fraction']:.1f} % of the steps (torques kept "
                   "within the limits; tracking slower than designed; `nonholo-pin tune` finds gains that fit)")
    if (summary.get("peak_velocity_ratio") or 0.0) > 1.0:
        out.append(f"an actuator exceeds its URDF velocity limit ({summary['peak_velocity_ratio']:.2f} times it): "
                   "a slower reference or a smaller offset")
    if summary.get("slip_predicted"):
        out.append(f"slip predicted: peak friction use {summary['peak_friction_use']:.2f} > 1 at mu = "
                   f"{summary['friction_coefficient']:g} (softer gains, a slower reference or more grip)")
    if summary.get("slip_detected"):
        out.append(f"the wheels slipped on the {summary.get('plant')} plant: contact points up to "
                   f"{summary['max_slip_m_per_s']:.3g} m/s "
                   f"(threshold {summary.get('slip_threshold_m_per_s', 0):.3g} m/s) "
                   f"at mu = {summary['friction_coefficient']:g}: the rolling the controller assumes did not hold")
    if (summary.get("max_stray_contact_force_N") or 0.0) > 0.0:
        out.append(f"parts other than the wheels and supports touched the ground on the {summary.get('plant')} plant "
                   f"(up to {summary['max_stray_contact_force_N']:.3g} N): the robot is not the one the controller "
                   "models (a softer contact than --contact-timeconst allows, or a tipped robot)")
    if summary.get("tip_over_predicted"):
        out.append(f"tip-over predicted: a support's normal force reaches {summary['min_normal_force_N']:.2f} N < 0 "
                   f"(supports: {', '.join(summary['supports'])})")
    return out
