"""The options every command that loads a robot takes: wheels, radius, root, vehicle class, steering."""

from __future__ import annotations

import argparse

__all__ = ["add_robot_options", "robot_kwargs"]


def _wheel_list(text: str) -> list[str]:
    names = [t.strip() for t in text.split(",") if t.strip()]
    if not names:
        raise argparse.ArgumentTypeError("give wheel joint names separated by commas, e.g. LEFT,RIGHT")
    return names


def add_robot_options(p: argparse.ArgumentParser) -> None:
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
            "steering": args.steering}
