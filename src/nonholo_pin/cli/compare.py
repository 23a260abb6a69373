"""``nonholo-pin compare``: the paper's law and the baselines on the same plant and start, one table.

Writes DIR/comparison.csv, comparison.md (the scenario in its header), comparison.json (the scenario
and the rows) and comparison.png (:func:`nonholo_pin.outputs.comparison.write_comparison`). Bad input (an
unknown law, a bad fault, ``--peak-torque`` without ``--equal peak-torque`` or above the tightest
torque limit) is refused by :func:`~nonholo_pin.sim.compare.run_comparison` before anything runs:
``nonholo-pin`` then exits with status 2 and the message.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .track import (
    add_adaptive_options,
    add_plant_options,
    add_scenario_options,
    faults,
    feasibility_options,
    plant_options,
)

__all__ = ["add_compare_parser", "cmd_compare"]


def _names(text: str) -> list[str]:
    names = [t.strip() for t in text.split(",") if t.strip()]
    if not names:
        raise argparse.ArgumentTypeError("give controller names separated by commas, e.g. paper,fierro-lewis")
    return names


def add_compare_parser(sub, add_robot_options) -> None:
    """Register ``compare`` on the CLI's subparsers (``add_robot_options`` adds --wheels, --root, ...)."""
    from ..control.baselines import CONTROLLERS

    p = sub.add_parser(
        "compare",
        help="run the paper's law and the baselines on the same plant and start; write a comparison table",
        description="Run several tracking laws (paper, fierro-lewis, kinematic-pid) on the same robot, reference, "
        "start, limits and faults; write DIR/comparison.csv, comparison.md, comparison.json (both with the scenario: "
        "robot, reference, timing, plant, faults, equal mode) and comparison.png. Values starting with "
        "'-' go after '=' (e.g. --offset=-0.2,0.5,0.3).",
    )
    add_scenario_options(p, add_robot_options)
    add_plant_options(p)  # the plant and the faults, as for track
    p.add_argument("--controllers", type=_names, default=list(CONTROLLERS), metavar="A,B,...",
                   help=f"laws to compare (default: {','.join(CONTROLLERS)}; also paper-adaptive, the adaptive "
                   "law, and paper-integral, the paper's law with --integral KI, default 0.75)")
    add_adaptive_options(p)
    p.add_argument("--equal", choices=("bandwidth", "peak-torque"), default="bandwidth",
                   help="bandwidth: every law at the paper's linearised bandwidth (default); peak-torque: each law's "
                   "velocity-level gain scaled to the same peak torque")
    p.add_argument("--peak-torque", type=float, default=None, metavar="NM",
                   help="target peak torque for --equal peak-torque (refused without it), N m, at most the tightest "
                   "torque limit in use (default: the smallest peak among the laws at equal bandwidth, capped at "
                   "that limit); a law that cannot reach it within 1 %% is reported as 'target not met'")
    p.add_argument("--sampling", choices=("zoh", "stage"), default="zoh",
                   help="zoh: torque held over each step (default); stage: laws evaluated at every RK4 stage")
    p.add_argument("--out", default="runs/compare", metavar="DIR", help="output directory (default runs/compare)")
    p.set_defaults(func=cmd_compare)


def _controller_options(args) -> dict:
    """{name: keywords} of the adaptive and integral columns; their options without such a column are refused."""
    from ..errors import OptionError
    from .track import ADAPT_FLAGS, controller_options

    names = args.controllers
    options = {}
    if "paper-adaptive" in names:
        options["paper-adaptive"] = controller_options(args, "paper-adaptive")[1]
    else:
        given = [flag for key, flag in ADAPT_FLAGS if getattr(args, key, None) is not None]
        if given:
            raise OptionError(f"{', '.join(given)} set the adaptive law, which --controllers does not compare: add "
                              "paper-adaptive to --controllers, or drop them", option=given[0], value=names)
    if "paper-integral" in names and args.integral is not None:
        options["paper-integral"] = {"integral": args.integral}
    if args.integral is not None and not {"paper-adaptive", "paper-integral"} & set(names):
        raise OptionError("--integral sets the integral action of paper-integral and paper-adaptive, which "
                          "--controllers does not compare", option="--integral", value=args.integral)
    return options


def cmd_compare(args) -> int:
    from ..control.cascade import gains_from_poles
    from ..outputs.comparison import markdown_table, write_comparison
    from ..sim.compare import run_comparison
    from .track import build_scenario, check_writable

    check_writable(args.out)  # before the runs, not after them
    options = _controller_options(args)
    robot, reference, q_joints, joint_target, poles = build_scenario(args)
    plant = plant_options(args)
    say = None if args.quiet else (lambda message: print(f"nonholo-pin compare: {message}", file=sys.stderr))
    comparison = run_comparison(
        robot, reference, args.controllers, duration=args.duration, dt=args.dt, offset=tuple(args.offset),
        equal=args.equal, peak_torque=args.peak_torque, Kz=args.kz, gains=gains_from_poles(poles, args.k1),
        q_joints=q_joints, joint_target=joint_target, torque_limits=args.torque_limit, friction=args.friction,
        sampling=args.sampling, progress=say, plant=plant, faults=faults(args), controller_options=options,
        **feasibility_options(args))
    title = f"{Path(str(robot.source.path)).stem}, {reference.name}, {args.duration:g} s"
    written = write_comparison(comparison, args.out, title)
    if not args.quiet:
        print(markdown_table(comparison.rows))
        print("wrote " + ", ".join(str(p) for p in written))
    return 0
