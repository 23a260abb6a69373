"""``nonholo-pin tune``: search the gain scale for the fastest run that fits the robot's limits."""

from __future__ import annotations

import json
import shlex
import sys
from pathlib import Path

from ..control.feasibility import DEFAULT_FRICTION_MARGIN, DEFAULT_NORMAL_FLOOR
from .track import _floats, add_scenario_options, build_scenario, feasibility_options, format_summary

__all__ = ["add_tune_parser", "cmd_tune"]


def add_tune_parser(sub, add_robot_options) -> None:
    p = sub.add_parser(
        "tune",
        help="find gains (one scale on poles, k1 and Kz) for the fastest run that never saturates, slips or tips",
        description="Scale the poles, k1 and Kz together and keep the fastest run from this start that never "
        "saturates an actuator and predicts neither slip nor tip-over; write DIR/tuned.json and the tuned run. "
        "Values starting with '-' go after '=' (e.g. --offset=-0.2,0.5,0.3).",
    )
    add_scenario_options(p, add_robot_options, duration_s=30.0)
    p.add_argument("--kz-ratios", type=_floats(), default=[1.0, 0.5, 0.25], metavar="R,...",
                   help="ratios of Kz to the scaled base Kz tried (default 1,0.5,0.25)")
    p.add_argument("--settle-tol", type=float, default=1e-3, metavar="M",
                   help="settling tolerance on the position error, m (default 0.001)")
    p.add_argument("--out", default="runs/tune", metavar="DIR", help="output directory (default runs/tune)")
    p.set_defaults(func=cmd_tune)


def _command(args, row) -> str:
    parts = ["nonholo-pin", "track", "--robot", str(args.robot)]
    if args.reference:
        parts += ["--reference", args.reference]
    for flag, value in (("--speed", args.speed), ("--radius", args.radius), ("--amplitude", args.amplitude),
                        ("--wavenumber", args.wavenumber), ("--path", args.path), ("--wheels", args.wheels),
                        ("--steering", args.steering),
                        ("--vehicle", args.vehicle), ("--wheel-radius", args.wheel_radius)):
        if value is not None:
            parts += [flag, ",".join(value) if isinstance(value, list) else str(value)]
    if args.root != "planar":
        parts += ["--root", args.root]
    if args.hold_joints:
        parts.append("--hold-joints")
    parts += [f"--origin={','.join(repr(o) for o in args.origin)}",
              f"--offset={','.join(repr(o) for o in args.offset)}",
              "--duration", repr(args.duration), "--dt", repr(args.dt), "--poles", *[repr(p) for p in row["poles"]],
              "--k1", repr(row["k1"]), "--kz", repr(row["kz"]), "--torque-limit", str(args.torque_limit),
              "--friction", repr(args.friction)]
    if args.feasibility != "on":
        parts += ["--feasibility", args.feasibility]
    elif (args.friction_margin, args.normal_floor) != (DEFAULT_FRICTION_MARGIN, DEFAULT_NORMAL_FLOOR):
        parts += ["--friction-margin", repr(args.friction_margin), "--normal-floor", repr(args.normal_floor)]
    parts += ["--out", str(Path(args.out) / "track")]
    return shlex.join(parts)


def format_candidates(candidates: list[dict], best: int) -> str:
    head = ("| scale | Kz ratio | k1 [1/s] | Kz [1/s] | saturated [%] | slip | tip-over | fits | settling [s] | "
            "final error [m] |")
    lines = [head, "|" + "---|" * 10]
    for i, r in enumerate(candidates):
        mark = " <- chosen" if i == best else ""
        if r.get("error"):
            lines.append(f"| {r['scale']:.4g} | {r['kz_ratio']:.3g} | {r['k1']:.4g} | {r['kz']:.4g} | run stopped: "
                         f"{r['error'][:60]} | | | no | | |")
            continue
        settle = "never" if r["settling_time_s"] is None else f"{r['settling_time_s']:.2f}"
        lines.append(f"| {r['scale']:.4g} | {r['kz_ratio']:.3g} | {r['k1']:.4g} | {r['kz']:.4g} | "
                     f"{100 * r['saturated_fraction']:.1f} | "
                     f"{'yes' if r['slip_predicted'] else 'no'} | {'yes' if r['tip_over_predicted'] else 'no'} | "
                     f"{'yes' if r['fits'] else 'no'} | {settle} | {r['final_position_error_m']:.2e} |{mark}")
    return "\n".join(lines)


def cmd_tune(args) -> int:
    from ..outputs.results import atomic_write, save_run
    from ..sim.tuning import tune_gains

    robot, reference, q_joints, joint_target, poles = build_scenario(args)
    bar = None
    if not args.quiet:
        from tqdm import tqdm

        bar = tqdm(unit="run", desc="tuning", file=sys.stderr, leave=False, delay=args.progress_delay)

    def progress(done, expected):
        if bar is not None:
            bar.total = expected
            bar.update(done - bar.n)

    try:
        result = tune_gains(robot, reference, offset=tuple(args.offset), duration=args.duration, dt=args.dt,
                            poles=poles, k1=args.k1, kz=args.kz, torque_limits=args.torque_limit,
                            friction=args.friction, settle_tol_m=args.settle_tol, kz_ratios=args.kz_ratios,
                            progress=progress, joint_target=joint_target, q_joints=q_joints,
                            **feasibility_options(args))
    finally:
        if bar is not None:
            bar.close()
    out = Path(args.out)
    row = result.chosen
    tuned = {"poles": row["poles"], "k1": row["k1"], "kz": row["kz"], "scale": row["scale"],
             "kz_ratio": row["kz_ratio"],
             "settling_time_s": row["settling_time_s"], "settle_tol_m": args.settle_tol,
             "final_position_error_m": row["final_position_error_m"], "command": _command(args, row),
             "candidates": result.candidates}
    written = list(save_run(result.run, out))
    text = json.dumps(tuned, indent=2).encode("utf-8")
    written.append(atomic_write(out / "tuned.json", lambda fh: fh.write(text)))
    if not args.quiet:
        print(format_candidates(result.candidates, result.best))
        print(format_summary(result.run.summary))
        print(f"reproduce: {tuned['command']}")
        print("wrote " + ", ".join(str(p) for p in written))
    return 0
