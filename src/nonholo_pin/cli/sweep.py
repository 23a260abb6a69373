"""``nonholo-pin sweep``: run the cross product of track cases on Dask, one row per case in DIR/results.csv.

The scenario and plant options are track's own (:func:`nonholo_pin.cli.track.add_scenario_options`,
:func:`~nonholo_pin.cli.track.add_plant_options`), taken as the text given and passed on unchanged to
every case's track argv (an option not given is not passed, so the case gets track's default); the
swept options come from the table
:data:`nonholo_pin.cli.sweep_cases.PARAMETERS`. See docs/sweeps.md for the cases, the
determinism, the atomic rows and resume.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..sim.cluster import WORKER_START_METHODS
from .sweep_cases import PARAMETERS, cross_product, parse_grid
from .sweep_runner import RESULTS_FILE, run_sweep
from .track import add_adaptive_options, add_plant_options, add_run_options, add_scenario_options

__all__ = ["add_sweep_parser", "cmd_sweep", "base_argv"]

#: Scenario options the sweep does not pass on: the swept ones (the table's), and track's own display.
_NOT_PASSED = {p.track_flag for p in PARAMETERS.values()} | {"--quiet", "--progress-delay"}
#: Options that may name a file: passed on as an absolute path when the file exists here, since a
#: worker process (or a worker machine sharing the file system) need not run in this directory.
_FILE_OPTIONS = {"robot", "path", "package_dirs"}


#: The track options that may be given more than once (``--package-dir``, ``--support``, ...), by their dest.
REPEATABLE: set[str] = set()


class _RawOptions:
    """Adds track's scenario options to the sweep's parser as raw text, to hand on to each case's argv.

    An option keeps its flags, choices, nargs and help; it loses its type (each case's track parser
    converts and checks the text) and its default (not given: not passed on). The added actions are
    kept in ``actions`` so the base argv is rebuilt from them (:func:`base_argv`).
    """

    def __init__(self, parser, skip: set[str], actions: list | None = None):
        self.parser, self.skip, self.actions = parser, skip, [] if actions is None else actions

    def add_argument(self, *flags, **kwargs):
        if self.skip.intersection(flags):
            return None
        kwargs.pop("type", None)
        kwargs["default"] = argparse.SUPPRESS
        action = self.parser.add_argument(*flags, **kwargs)
        self.actions.append(action)
        if kwargs.get("action") == "append":  # repeatable: base_argv passes each value as its own option
            REPEATABLE.add(action.dest)
        return action

    def add_argument_group(self, *args, **kwargs) -> _RawOptions:
        return _RawOptions(self.parser.add_argument_group(*args, **kwargs), self.skip, self.actions)

    def add_mutually_exclusive_group(self, *args, **kwargs) -> _RawOptions:
        return _RawOptions(self.parser.add_mutually_exclusive_group(*args, **kwargs), self.skip, self.actions)

    def __getattr__(self, name):  # set_defaults and the rest: the parser's own
        return getattr(self.parser, name)


def base_argv(args: argparse.Namespace, actions) -> list[str]:
    """The track arguments given to the sweep (in the order track defines them), as track's argv."""
    out: list[str] = []
    for action in actions:
        if not hasattr(args, action.dest):
            continue
        flag = max(action.option_strings, key=len)
        value = getattr(args, action.dest)
        if action.nargs == 0:
            out.append(flag)
        elif action.dest in REPEATABLE:  # once per value given
            for item in value:
                if action.dest in _FILE_OPTIONS and Path(item).exists():
                    item = str(Path(item).resolve())
                out.append(f"{flag}={item}")
        elif isinstance(value, list):
            out += [flag, *value]
        else:
            if action.dest in _FILE_OPTIONS and Path(value).is_file():
                value = str(Path(value).resolve())
            out.append(f"{flag}={value}")
    return out


def add_sweep_parser(sub, add_robot_options) -> None:
    """Register ``sweep`` on the subcommands ``sub`` (``add_robot_options``: the CLI's robot options)."""
    p = sub.add_parser(
        "sweep",
        help="run the cross product of track cases (offsets x Kz x ...) on Dask; one CSV row per case",
        description="Run every combination of the swept values as a `nonholo-pin track` case, on a local Dask "
        "cluster or an existing one, writing DIR/results.csv as cases finish and DIR/summary.png at the end. "
        "Values starting with '-' go after '=' (e.g. --poles=-2,-2;-3,-3).",
    )
    raw = _RawOptions(p, _NOT_PASSED)
    add_scenario_options(raw, add_robot_options)
    add_plant_options(raw)
    add_run_options(raw)
    add_adaptive_options(raw)
    for param in PARAMETERS.values():
        p.add_argument(param.option, dest=f"sweep_{param.name}", required=param.required, metavar="LIST",
                       help=f"{param.meaning}, separated by {param.separator!r} (e.g. \"{param.example}\"); "
                       f"each goes to track's {param.track_flag}")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=None, metavar="N",
                       help="local cluster of N worker processes (default: the machine's cores, at most one per "
                       "case); 0: no cluster, the cases run one after another in this process")
    where.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                       help="run on an existing Dask cluster (started with `dask scheduler` and `dask worker`)")
    p.add_argument("--worker-start", choices=WORKER_START_METHODS, default=None,
                   help="how the local cluster's workers start (default: fork on Linux, where they inherit this "
                   "process's imports and start in about 0.1 s; spawn elsewhere: fresh interpreters)")
    p.add_argument("--connect-timeout", type=float, default=5.0, metavar="S",
                   help="how long to try reaching --scheduler, s (default 5)")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument("--resume", action="store_true",
                   help="continue the same sweep in DIR: run only the cases without a row in DIR/results.csv")
    p.add_argument("--settle-tol", type=float, default=1e-3, metavar="M",
                   help="settling tolerance on the position error, m (default 0.001)")
    p.add_argument("--save-runs", action="store_true",
                   help="also write each case's run.npz and summary.json under DIR/cases/<case>/")
    p.add_argument("--quiet", action="store_true", help="no progress bar, no report")
    p.set_defaults(func=cmd_sweep, sweep_track_actions=raw.actions)


def _seed(args: argparse.Namespace) -> int:
    """The seed of ``--offsets random:N:RADIUS``: --seed (also passed on to each case: the sensor noise's), else 0."""
    text = getattr(args, "seed", "0")
    try:
        seed = int(text)
    except ValueError:
        seed = -1
    if seed < 0:
        from ..errors import SweepError

        raise SweepError(f"--seed must be a whole number >= 0, got {text!r}", option="--seed", value=text)
    return seed


def cmd_sweep(args: argparse.Namespace) -> int:
    """Run ``nonholo-pin sweep`` (exit status 0 once every case has a row, failed cases included)."""
    texts = {name: getattr(args, f"sweep_{name}") for name in PARAMETERS
             if getattr(args, f"sweep_{name}", None) is not None}
    cases = cross_product(base_argv(args, args.sweep_track_actions), parse_grid(texts, _seed(args)))
    bar = None
    if not args.quiet and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=len(cases), unit="case", desc="sweep", file=sys.stderr, leave=False)

    def progress(done, total):
        if bar is not None:
            bar.update(done - bar.n)

    try:
        result = run_sweep(cases, args.out, workers=args.workers, scheduler=args.scheduler, resume=args.resume,
                           settle_tol_m=args.settle_tol, save_runs=args.save_runs,
                           connect_timeout_s=args.connect_timeout, progress=progress,
                           start_method=args.worker_start)
    finally:
        if bar is not None:
            bar.close()
    if not args.quiet:
        failed = result.failed
        print(f"{len(cases)} cases: {len(cases) - len(failed)} ok, {len(failed)} failed; "
              f"{len(result.ran)} run now, {len(result.resumed)} already in {args.out}")
        print("wrote " + ", ".join(str(result.paths[k]) for k in ("results", "manifest", "summary")))
        for i in failed:
            print(f"nonholo-pin: warning: case {i} failed: {result.rows[i]['error']} (see {RESULTS_FILE})",
                  file=sys.stderr)
    return 0
