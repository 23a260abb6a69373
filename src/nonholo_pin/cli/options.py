"""The options every command that loads a robot takes: where its packages are, xacro arguments, wheels, radius,
root, vehicle class, steering, supports."""

from __future__ import annotations

import argparse

__all__ = ["add_robot_options", "robot_kwargs"]


def _wheel_list(text: str) -> list[str]:
    names = [t.strip() for t in text.split(",") if t.strip()]
    if not names:
        raise argparse.ArgumentTypeError("give wheel joint names separated by commas, e.g. LEFT,RIGHT")
    return names


def _point(text: str) -> tuple[float, float]:
    try:
        x, y = (float(t) for t in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"a support is X,Y in metres (base frame), got {text!r}") from None
    return x, y


def add_robot_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--package-dir", action="append", default=None, metavar="DIR", dest="package_dirs",
                   help="where package:// URIs and $(find PKG) look first: a folder holding ROS packages, or a package "
                   "folder (repeatable; then ROS_PACKAGE_PATH, AMENT_PREFIX_PATH and the folders above the file)")
    p.add_argument("--xacro-arg", action="append", default=None, metavar="NAME:=VALUE", dest="xacro_args",
                   help="an argument of a xacro description (repeatable)")
    p.add_argument("--support", action="append", type=_point, default=None, metavar="X,Y", dest="supports",
                   help="a ground contact the description lacks (a caster it leaves out), at X,Y m in the base frame, "
                   "on the ground, frictionless (repeatable)")
    p.add_argument("--wheels", type=_wheel_list, default=None, metavar="J1,J2,...",
                   help="wheel joint names (default: found from the geometry)")
    p.add_argument("--wheel-radius", type=float, default=None, metavar="M", help="wheel radius in metres")
    p.add_argument("--root", choices=("planar", "xyyaw"), default="planar", help="root joint model")
    from ..model.vehicles import Vehicle

    p.add_argument("--vehicle", choices=tuple(Vehicle.registry), default=None,
                   help="vehicle class (default: the one the wheels' geometry fits)")
    p.add_argument("--steering", type=_wheel_list, default=None, metavar="JOINT",
                   help="steering joint of a car-like vehicle (default: found from the geometry)")


def robot_kwargs(args) -> dict:
    """:func:`~nonholo_pin.model.robot.load_robot`'s keywords from the options of :func:`add_robot_options`."""
    return {"root": args.root, "wheels": args.wheels, "wheel_radius": args.wheel_radius, "vehicle": args.vehicle,
            "steering": args.steering, "package_dirs": args.package_dirs, "xacro_args": args.xacro_args,
            "supports": tuple(args.supports or ())}
