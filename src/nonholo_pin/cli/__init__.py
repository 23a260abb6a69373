"""Command-line tool ``nonholo-pin``: ``info ROBOT``, ``track``, ``tune``, ``compare``, ``sweep``."""

from __future__ import annotations

import argparse
import sys
import warnings

from ..errors import NonholoError

__all__ = ["main"]


def _wheel_list(text: str) -> list[str]:
    names = [t.strip() for t in text.split(",") if t.strip()]
    if not names:
        raise argparse.ArgumentTypeError("give wheel joint names separated by commas, e.g. LEFT,RIGHT")
    return names


def _add_robot_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--wheels", type=_wheel_list, default=None, metavar="J1,J2,...",
                   help="wheel joint names (default: found from the geometry)")
    p.add_argument("--wheel-radius", type=float, default=None, metavar="M", help="wheel radius in metres")
    p.add_argument("--root", choices=("planar", "xyyaw"), default="planar", help="root joint model")
    from ..model.vehicles import Vehicle

    p.add_argument("--vehicle", choices=tuple(Vehicle.registry), default=None,
                   help="vehicle class (default: the one the wheels' geometry fits)")
    p.add_argument("--steering", type=_wheel_list, default=None, metavar="JOINT",
                   help="steering joint of a car-like vehicle (default: found from the geometry)")


def cmd_info(args) -> int:
    from ..model.robot import load_robot

    robot = load_robot(args.robot, root=args.root, wheels=args.wheels, wheel_radius=args.wheel_radius,
                       vehicle=args.vehicle, steering=args.steering)
    print(robot_summary(robot))
    return 0


def robot_summary(robot) -> str:
    """Human-readable model summary: joints, sizes, mass, what the geometry showed, the vehicle, constraints."""
    from ..model.vehicles import explain_vehicle
    from ..sim.scenario import references_for

    m = robot.model
    v = robot.vehicle
    lines = [
        f"robot      {robot.source.path}",
        f"root       {robot.root} (root link {robot.root_link!r})",
        f"nq / nv    {robot.nq} / {robot.nv}",
        f"mass       {robot.total_mass:.4f} kg",
        f"vehicle    {v.name}, chained dimension n = {v.chained_dim}, " + ", ".join(v.describe()),
        f"inputs     {', '.join(v.inputs)}; chained transforms: {', '.join(v.transforms)}; "
        f"references: {', '.join(references_for(v))}",
        f"detected   {robot.layout.found()}" + (" (wheels named by the caller)" if robot.layout.named else ""),
    ]
    lines.extend("  " + line for line in robot.layout.describe().splitlines())
    lines.append(f"class      {explain_vehicle(robot.layout)}")
    lines.append("joints:")
    for j in range(1, m.njoints):
        jm = m.joints[j]
        lines.append(f"  {m.names[j]:<32} {jm.shortname():<28} nq={jm.nq} nv={jm.nv} idx_v={jm.idx_v}")
    lines.append("wheels:")
    for w in robot.wheels:
        lines.append(
            f"  {w.joint_name:<32} radius {w.radius:.4f} m  centre {w.centre_base.round(4).tolist()} m  "
            f"axis {w.axis_base.round(4).tolist()}" + ("  driven" if w.joint_name in v.driven else "")
        )
    from ..control.actuation import actuation_matrix
    from ..model.limits import actuator_limits

    lim = actuator_limits(robot, actuation_matrix(robot)[1])
    lines.append("actuators (default: driven wheels, steering, free joints), limits from the URDF:")
    for name, e, vel, unit in zip(lim.names, lim.effort, lim.velocity, lim.units):
        vunit = "m/s" if unit == "N" else "rad/s"
        lines.append(f"  {name:<32} effort {'none' if e != e else f'{e:g} {unit}':<12} "
                     f"velocity {'none' if vel != vel else f'{vel:g} {vunit}'}")
    from ..errors import VehicleError as _VehicleError
    from ..model.loads import GroundLoads

    try:
        loads = GroundLoads(robot)
    except _VehicleError as exc:
        lines.append(f"supports   cannot stand: {exc}")
    else:
        margin = loads.stance_margin()
        lines.append(f"supports   {len(loads.supports)}, mass {loads.mass:.3f} kg; normal forces at rest "
                     f"(equal-springs distribution){'' if margin > 0 else ': TIPS OVER at rest (a force < 0)'}:")
        lines.extend("  " + line for line in loads.describe())
    lines.append(f"constraint rank m = {robot.m} ({', '.join(robot.constraint_labels)})")
    if robot.dropped_rows:
        lines.append(f"  dropped as dependent: {', '.join(robot.dropped_rows)}")
    lines.append(f"n - m = {robot.nv - robot.m} independent velocities")
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="nonholo-pin", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    p_info = sub.add_parser("info", help="print a robot's model summary")
    p_info.add_argument("robot", help="robot name (diffdrive, tiago, tiago_no_hand, ...) or URDF path")
    _add_robot_options(p_info)
    p_info.set_defaults(func=cmd_info)
    try:
        from .track import add_track_parser
    except ImportError:  # pragma: no cover - track arrives with the controller
        add_track_parser = None
    if add_track_parser is not None:
        add_track_parser(sub, _add_robot_options)
    from .compare import add_compare_parser
    from .tune import add_tune_parser

    add_tune_parser(sub, _add_robot_options)
    add_compare_parser(sub, _add_robot_options)
    from .sweep import add_sweep_parser

    add_sweep_parser(sub, _add_robot_options)
    return parser


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    # a user reads what to do, not the library's source line
    print(f"nonholo-pin: warning: {message}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    with warnings.catch_warnings():
        warnings.showwarning = _show_warning
        if getattr(args, "quiet", False):
            warnings.simplefilter("ignore")
        try:
            return args.func(args)
        except NonholoError as exc:
            print(f"nonholo-pin: error: {exc}", file=sys.stderr)
            return 2
        except OSError as exc:  # an output location that cannot be written, found late
            print(f"nonholo-pin: error: cannot write {exc.filename or ''}: {exc.strerror or exc}; choose another "
                  "output location", file=sys.stderr)
            return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
