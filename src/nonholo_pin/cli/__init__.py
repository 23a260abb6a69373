"""Command-line tool ``nonholo-pin``: ``info ROBOT``, ``track``, ``tune``, ``compare``, ``sweep``."""

from __future__ import annotations

import argparse
import sys
import warnings

from ..errors import NonholoError
from .compare import add_compare_parser
from .info import cmd_info
from .options import add_robot_options
from .sweep import add_sweep_parser
from .track import add_track_parser
from .tune import add_tune_parser

__all__ = ["main"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="nonholo-pin", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    p_info = sub.add_parser("info", help="print a robot's model summary")
    p_info.add_argument("robot", help="robot name (diffdrive, tiago, tiago_no_hand, ...) or URDF path")
    add_robot_options(p_info)
    p_info.set_defaults(func=cmd_info)
    add_track_parser(sub, add_robot_options)
    add_tune_parser(sub, add_robot_options)
    add_compare_parser(sub, add_robot_options)
    add_sweep_parser(sub, add_robot_options)
    return parser


def _warning_printer():
    """A ``warnings.showwarning`` that prints each message once: what to do, not the library's source line."""
    shown: set[str] = set()

    def show(message, category, filename, lineno, file=None, line=None) -> None:
        text = str(message)
        if text not in shown:
            shown.add(text)
            print(f"nonholo-pin: warning: {text}", file=sys.stderr)

    return show


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    with warnings.catch_warnings():
        warnings.showwarning = _warning_printer()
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
