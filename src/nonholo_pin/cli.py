"""Command-line tool ``nonholo-pin``: ``info ROBOT`` and ``track``."""

from __future__ import annotations

import argparse
import sys

from .errors import NonholoError

__all__ = ["main"]


def _wheel_list(text: str) -> list[str]:
    names = [t.strip() for t in text.split(",") if t.strip()]
    if not names:
        raise argparse.ArgumentTypeError("give wheel joint names separated by commas, e.g. LEFT,RIGHT")
    return names


def _add_robot_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--wheels", type=_wheel_list, default=None, metavar="LEFT,RIGHT", help="wheel joint names")
    p.add_argument("--wheel-radius", type=float, default=None, metavar="M", help="wheel radius in metres")
    p.add_argument("--root", choices=("planar", "xyyaw"), default="planar", help="root joint model")
    p.add_argument("--vehicle", choices=("diffdrive", "carlike"), default=None,
                   help="vehicle class (default: diffdrive; carlike for the shipped carlike robot)")
    p.add_argument("--steering", type=_wheel_list, default=None, metavar="JOINT",
                   help="steering joint of a car-like vehicle (default for the shipped carlike: steering_joint)")


def cmd_info(args) -> int:
    from .robot import load_robot

    robot = load_robot(args.robot, root=args.root, wheels=args.wheels, wheel_radius=args.wheel_radius,
                       vehicle=args.vehicle, steering=args.steering)
    print(robot_summary(robot))
    return 0


def robot_summary(robot) -> str:
    """Human-readable model summary (joints, sizes, mass, wheels, constraint rank)."""
    m = robot.model
    lines = [
        f"robot      {robot.source.path}",
        f"root       {robot.root} (root link {robot.root_link!r})",
        f"nq / nv    {robot.nq} / {robot.nv}",
        f"mass       {robot.total_mass:.4f} kg",
        f"vehicle    {robot.vehicle.name}, chained dimension n = {robot.vehicle.chained_dim}, "
        f"track {robot.vehicle.track:.4f} m"
        + (f", wheelbase {robot.vehicle.wheelbase:.4f} m, steering {', '.join(robot.steering_joints)}"
           if robot.vehicle.name == "carlike" else ""),
        f"inputs     {', '.join(robot.vehicle.inputs)}; chained transforms: {', '.join(robot.vehicle.transforms)}",
        "joints:",
    ]
    for j in range(1, m.njoints):
        jm = m.joints[j]
        lines.append(f"  {m.names[j]:<32} {jm.shortname():<28} nq={jm.nq} nv={jm.nv} idx_v={jm.idx_v}")
    lines.append("wheels:")
    for w in robot.wheels:
        lines.append(
            f"  {w.joint_name:<32} radius {w.radius:.4f} m  centre {w.centre_base.round(4).tolist()} m  "
            f"axis {w.axis_base.round(4).tolist()}"
        )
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
        from .track_cli import add_track_parser
    except ImportError:  # pragma: no cover - track arrives with the controller
        add_track_parser = None
    if add_track_parser is not None:
        add_track_parser(sub, _add_robot_options)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except NonholoError as exc:
        print(f"nonholo-pin: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
