"""Sweeps: the cross product of ``track`` cases, each run whole in a Dask worker process, one CSV row each.

Cases as data
-------------
A sweep is a base ``track`` argv (the scenario options given once: robot, reference, duration, ...)
and, for each swept parameter, a list of values. The cases are the cross product of the lists, the
parameters taken in the order of :data:`PARAMETERS` and the last one varying fastest; case ``i`` is
the ``i``-th element (0-based). A case *is* the argv of ``nonholo-pin track``: the base argv plus
``FLAG=VALUE`` per swept parameter, the one table :data:`PARAMETERS` mapping a parameter to its track
option. Values are written with ``repr`` (the shortest text that parses back to the same float), so a
case's argv, its CSV cells and its floats are one and the same. A case runs as ``track`` runs it: the
real track parser (:func:`track_parser`), then :func:`nonholo_pin.cli.track.run_from_args`. This is
why this module (sim layer) imports the CLI's track parser, lazily.

Determinism: a row does not depend on the worker count
-----------------------------------------------------
A row equals the serial ``nonholo-pin track`` of the same argv to the last bit, on 1 or N workers:

* no state is shared between cases: each case loads its robot and builds its reference, controller
  and plant from its argv (the only process-wide caches are read-only: mesh vertices, data paths);
* a run is then a fixed sequence of floating-point operations on one thread: Pinocchio's Eigen
  kernels are single-threaded, and numpy's BLAS sees nv x nv matrices (nv <= ~30), below the
  sizes where OpenBLAS splits work among threads (a split could reorder a reduction and change the
  last bits). The workers are pinned to one BLAS/OpenMP thread anyway (``OMP_NUM_THREADS``,
  ``OPENBLAS_NUM_THREADS``, ``MKL_NUM_THREADS`` = 1 set before a worker process starts, Dask's
  ``distributed.nanny.pre-spawn-environ``; and, since a forked worker's libraries were loaded by its
  parent, threadpoolctl limits the pools in the thread that runs each case, :func:`run_case_on_one_thread`:
  OpenMP's count is per thread), and each worker runs one case at a time
  (``threads_per_worker=1``), so cases never compete for a BLAS pool;
* randomness is the case's own: sensor noise is drawn from the case's ``--seed``;
* Dask moves only the argv and the results (pickled floats are exact).

The tests check it against ``nonholo-pin track`` in a fresh process with the default thread counts.
Where it breaks: machines with other CPUs (other SIMD kernels) or library versions may differ in
the last bits, so a cluster of mixed machines is deterministic per machine only; and a worker runs
the code it imported, so editing the code during a sweep (or between a sweep and its resume) mixes
rows of two versions.

Rows written as cases finish, resume
------------------------------------
``DIR/results.csv`` is rewritten whole after each finished case (a temporary file in DIR, fsync,
rename: :func:`nonholo_pin.outputs.results.atomic_write`), rows in case order, so a reader or a killed
sweep always sees a complete file of the cases finished so far. The rewrite costs O(rows) per case:
milliseconds for thousands of rows, next to seconds per run. ``DIR/sweep.json`` (the manifest) holds
every case's argv and the settling tolerance; its ``identity`` is the SHA-256 of the cases' parsed
track options (so ``--duration 1`` and ``--duration=1.0`` are one case) and the tolerance. A
directory holding a sweep is refused unless ``resume`` is asked and the identity is the same (same
cases in the same order); then only the cases without a complete row run. A failed case is a finished case (its row
says why), so resume does not rerun it: the same argv fails the same way.

Columns: ``case``, one per swept parameter (``offset`` written dx,dy,dth), every scalar of the run's
summary (numbers, booleans, strings; None as an empty cell), ``settling_time_s`` (the last time the
position error exceeds the tolerance, :func:`nonholo_pin.sim.tuning.settling_time`; empty if it ends
above it), ``status`` (``ok`` or ``error``) and ``error`` (the message).

Local cluster: forked workers
-----------------------------
On Linux the local cluster's workers are forked from the sweeping process (Dask's
``distributed.worker.multiprocessing-method``) once it has imported what a case needs: a worker then
starts in about 0.1 s instead of about 1.3 s for a fresh interpreter that imports pinocchio, yourdfpy,
scipy and Dask again, and the cluster closes in a few hundredths of a second instead of half of one. On a
sweep of a few seconds per worker that is most of the difference to two plain processes. Elsewhere (fork
is unsafe on macOS), and with ``start_method="spawn"`` (``--worker-start spawn``), workers are fresh
interpreters. Forked or not, a case runs the same operations: the rows are the same.

The risk is the one Python 3.12+ warns about when a process with threads forks: a lock another thread
holds at that instant stays held in the child. The sweeping process has Dask's threads (its event loop,
the nannies' process watchers) and forks from one of them, before any case runs; Dask supports it
(``multiprocessing-method: fork``) and the tests start forked clusters many times, but a worker that
hangs at its start is the sign, and ``--worker-start spawn`` the way around it. A forked worker also holds
copies of the sweeping process's open files and sockets, unused.

Summary figure
--------------
``DIR/summary.png``: final position error and settling time over the grid of the parameters that take
more than one value: lines over one, a heat map over two (rows: the first, columns: the second); with
more, the columns are the combinations of all but the first. The data are :func:`sweep_grid`'s.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import hashlib
import io
import itertools
import json
import logging
import multiprocessing
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace
from typing import Callable, Iterator, Mapping, Sequence

import numpy as np

from ..errors import NonholoError
from ..outputs.results import atomic_write, save_run
from .tuning import settling_time

__all__ = [
    "SweepError", "SweepParameter", "PARAMETERS", "Case", "CaseOutcome", "SweepResult", "Grid",
    "parse_values", "parse_grid", "cross_product", "case_argv", "track_parser", "parse_case", "check_cases",
    "run_case", "run_case_on_one_thread", "case_row", "csv_columns", "write_results", "read_results", "sweep_manifest",
    "check_directory", "dask_client", "run_sweep", "sweep_grid", "summary_figure", "write_summary_png",
    "THREAD_ENV", "WORKER_START_METHODS", "default_start_method", "RESULTS_FILE", "MANIFEST_FILE", "SUMMARY_FILE", "WALL_TIME_FIELDS",
]

RESULTS_FILE = "results.csv"
MANIFEST_FILE = "sweep.json"
SUMMARY_FILE = "summary.png"
#: Summary fields that measure the machine, not the run: they differ between two runs of one case.
WALL_TIME_FIELDS = ("wall_time_s", "realtime_factor")
#: Environment of the worker processes, set before they start (see the module docstring).
THREAD_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
# Dask settings of the local cluster (dask_client): the periodic work a sweep's cases do not need, less often
_QUIET_CLUSTER = {"admin.tick.interval": "1s", "admin.system-monitor.interval": "5s",
                  "worker.memory.monitor-interval": "1s", "scheduler.work-stealing": False,
                  "scheduler.active-memory-manager.start": False}
#: How a local cluster's worker processes start (multiprocessing's start methods; see the module docstring).
WORKER_START_METHODS = ("fork", "spawn", "forkserver")
_STATUS_COLUMNS = ("settling_time_s", "status", "error")


class SweepError(NonholoError):
    """A sweep cannot start: malformed case list, unknown parameter or option, unreachable scheduler,
    or an output directory holding another sweep."""


@dataclass(frozen=True)
class SweepParameter:
    """One swept parameter: its CSV column, the sweep's option, the track option it is passed to.

    ``size``: numbers per value (1: a scalar; 3: an offset; None: one or more, e.g. poles). Values of
    scalars are separated by ``,``, values of vectors by ``;`` (their numbers by ``,``).
    """

    name: str
    option: str
    track_flag: str
    size: int | None
    meaning: str
    example: str
    required: bool = False

    @property
    def separator(self) -> str:
        return "," if self.size == 1 else ";"

    def text(self, value: tuple[float, ...]) -> str:
        """CSV cell and track argument text of one value: its numbers by ``repr``, comma-separated."""
        return ",".join(repr(float(x)) for x in value)

    def argv(self, value: tuple[float, ...]) -> str:
        """The track argument: ``FLAG=VALUE`` (one token, so values starting with '-' need no care)."""
        return f"{self.track_flag}={self.text(value)}"


#: THE table of swept parameters: CSV column -> sweep option -> track option. A row here is all a
#: new swept parameter needs (the CLI builds its options from it).
PARAMETERS: dict[str, SweepParameter] = {p.name: p for p in (
    SweepParameter("offset", "--offsets", "--offset", 3, "start offsets dx,dy,dth (m, m, rad)",
                   "0,0.5,0.3;0,-0.5,0", required=True),
    SweepParameter("kz", "--kz", "--kz", 1, "backstepping gains Kz (1/s)", "5,10", required=True),
    SweepParameter("poles", "--poles", "--poles", None, "Sigma2 pole sets (s-time)", "-1.5,-1.5;-2,-2"),
    SweepParameter("friction", "--friction", "--friction", 1, "friction coefficients mu", "0.4,0.8"),
    SweepParameter("plant_mass_scale", "--plant-mass-scale", "--plant-mass-scale", 1,
                   "plant mass scales (plant's masses / model's)", "0.9,1.1"),
)}


def _unknown(name: str) -> SweepError:
    return SweepError(f"unknown sweep parameter {name!r}; the sweep varies "
                      + ", ".join(f"{p.name} ({p.option})" for p in PARAMETERS.values()), parameter=name)


def parse_values(name: str, text: str) -> list[tuple[float, ...]]:
    """The values of one swept parameter from its list text (e.g. ``"0,0.5,0.3;0,-0.5,0"`` for offsets).

    Returns
    -------
    list of tuple of float
        One tuple per value, in the order given (scalars are 1-tuples).

    Raises
    ------
    SweepError
        Unknown parameter, empty list or item, not numbers, wrong count of numbers, a value given twice.
    """
    if name not in PARAMETERS:
        raise _unknown(name)
    p = PARAMETERS[name]
    hint = f"give {p.meaning} separated by {p.separator!r}, e.g. {p.option} \"{p.example}\""
    if not text or not text.strip():
        raise SweepError(f"{p.option}: empty list; {hint}", parameter=name)
    values: list[tuple[float, ...]] = []
    for item in text.split(p.separator):
        parts = [s.strip() for s in item.split(",")] if p.size != 1 else [item.strip()]
        if not all(parts):
            raise SweepError(f"{p.option}: empty item in {text!r}; {hint}", parameter=name)
        try:
            value = tuple(float(s) for s in parts)
        except ValueError:
            raise SweepError(f"{p.option}: {item.strip()!r} is not numbers; {hint}", parameter=name) from None
        if p.size is not None and len(value) != p.size:
            raise SweepError(f"{p.option}: {item.strip()!r} has {len(value)} numbers, a value needs {p.size}; "
                             f"{hint}", parameter=name)
        if value in values:
            raise SweepError(f"{p.option}: {p.text(value)} given twice; each case must be unique",
                             parameter=name, value=value)
        values.append(value)
    return values


def parse_grid(texts: Mapping[str, str]) -> dict[str, list[tuple[float, ...]]]:
    """``{name: list text}`` -> ``{name: values}`` (:func:`parse_values`), in the table's order."""
    for name in texts:
        if name not in PARAMETERS:
            raise _unknown(name)
    return {name: parse_values(name, texts[name]) for name in PARAMETERS if name in texts}


@dataclass(frozen=True)
class Case:
    """One case of a sweep: its index, its swept values (table order) and its ``track`` argv."""

    index: int
    values: dict[str, tuple[float, ...]]
    argv: tuple[str, ...]

    def texts(self) -> dict[str, str]:
        """The swept values as their CSV cells."""
        return {name: PARAMETERS[name].text(v) for name, v in self.values.items()}


def case_argv(base_argv: Sequence[str], values: Mapping[str, tuple[float, ...]]) -> list[str]:
    """The ``track`` argv of a case: ``base_argv`` then ``FLAG=VALUE`` per swept parameter."""
    return [*base_argv, *(PARAMETERS[name].argv(v) for name, v in values.items())]


def _flag_of(token: str) -> str:
    return token.split("=", 1)[0]


def cross_product(base_argv: Sequence[str], grid: Mapping[str, Sequence[tuple[float, ...]]]) -> list[Case]:
    """The cases of a sweep: every combination of the grid's values (last parameter fastest).

    Parameters
    ----------
    base_argv : sequence of str
        ``track`` arguments shared by every case (none of them a swept parameter's option).
    grid : mapping
        Parameter name (a key of :data:`PARAMETERS`) -> its values (:func:`parse_values`).

    Raises
    ------
    SweepError
        Unknown parameter, a required one missing (offset, kz), an empty list, a duplicate value, or a
        swept option also in ``base_argv``.
    """
    for name in grid:
        if name not in PARAMETERS:
            raise _unknown(name)
    for p in PARAMETERS.values():
        if p.required and p.name not in grid:
            raise SweepError(f"the sweep needs {p.option} ({p.meaning}), e.g. {p.option} \"{p.example}\"",
                             parameter=p.name)
    names = [n for n in PARAMETERS if n in grid]
    for name in names:
        vals = list(grid[name])
        p = PARAMETERS[name]
        if not vals:
            raise SweepError(f"{p.option}: empty list, e.g. {p.option} \"{p.example}\"", parameter=name)
        if len(set(vals)) != len(vals):
            raise SweepError(f"{p.option}: a value given twice; each case must be unique", parameter=name)
    swept = {PARAMETERS[n].track_flag for n in names}
    clash = sorted({_flag_of(t) for t in base_argv} & swept)
    if clash:
        raise SweepError(f"{', '.join(clash)} is swept: give it as a list of the sweep, not as a fixed option")
    combos = itertools.product(*(tuple(tuple(map(float, v)) for v in grid[n]) for n in names))
    return [Case(i, dict(zip(names, combo)), tuple(case_argv(base_argv, dict(zip(names, combo)))))
            for i, combo in enumerate(combos)]


class _StrictParser(argparse.ArgumentParser):
    """An ArgumentParser that raises instead of exiting, and takes no abbreviations (a case's argv is exact)."""

    def __init__(self, *args, **kwargs):
        kwargs["allow_abbrev"] = False
        super().__init__(*args, **kwargs)

    def error(self, message):
        raise SweepError(f"track: {message}")


def track_parser() -> argparse.ArgumentParser:
    """The real ``nonholo-pin track`` parser (built fresh: nothing shared between cases), raising
    :class:`SweepError` instead of exiting."""
    from ..cli import _add_robot_options
    from ..cli.track import add_track_parser

    sub = _StrictParser(prog="nonholo-pin").add_subparsers()
    add_track_parser(sub, _add_robot_options)
    return sub.choices["track"]


def parse_case(argv: Sequence[str]) -> argparse.Namespace:
    """The track namespace of a case's argv.

    Raises
    ------
    SweepError
        The track parser rejects the argv, or lacks an option (a swept parameter's option that this
        version of ``track`` does not have is named as such).
    """
    args, extra = track_parser().parse_known_args(list(argv))
    if extra:
        by_flag = {p.track_flag: p for p in PARAMETERS.values()}
        for flag in map(_flag_of, extra):
            if flag in by_flag:
                p = by_flag[flag]
                raise SweepError(f"{p.option}: the track command of this nonholo_pin has no option {flag}, so "
                                 f"the sweep cannot vary {p.name}; drop {p.option} or update nonholo_pin",
                                 option=flag, parameter=p.name)
        raise SweepError(f"track does not accept {' '.join(extra)}", extra=extra)
    return args


def _track_options(argv: Sequence[str]) -> dict:
    """What a case's argv means to track: its parsed options (``--duration 1`` and ``--duration=1.0`` alike)."""
    return {k: v for k, v in sorted(vars(parse_case(argv)).items()) if not callable(v)}


def check_cases(cases: Sequence[Case]) -> list[dict]:
    """Parse every case with the track parser before anything runs; returns each case's track options.

    Raises
    ------
    SweepError
        No cases, or a case the track parser refuses (the message names the case).
    """
    if not cases:
        raise SweepError("the sweep has no cases")
    options = []
    for case in cases:
        try:
            options.append(_track_options(case.argv))
        except SweepError as exc:
            raise SweepError(f"case {case.index}: {exc}", **vars(exc)) from None
    return options


@dataclass
class CaseOutcome:
    """What a case's run gave: its summary and settling time, or the error that stopped it."""

    summary: dict | None
    settling_time_s: float | None
    error: str | None = None
    arrays: dict | None = field(default=None, repr=False)


def run_case(argv: Sequence[str], settle_tol_m: float = 1e-3, keep_arrays: bool = False) -> CaseOutcome:
    """Run one case as ``nonholo-pin track`` runs ``argv`` (this is what a worker executes).

    Any exception of the run becomes the outcome's ``error`` (the library's own message, or the
    exception's type and message for anything else): a sweep goes on past a failing case.
    ``settle_tol_m``: position-error tolerance (m) of the settling time. ``keep_arrays``: also return
    the run's arrays (to save ``run.npz``).
    """
    from ..cli.track import run_from_args

    try:
        run = run_from_args(parse_case(argv))
    except NonholoError as exc:
        return CaseOutcome(None, None, str(exc))
    except Exception as exc:  # noqa: BLE001 - a case's failure is its row, whatever raised it
        return CaseOutcome(None, None, f"{type(exc).__name__}: {exc}")
    settle = settling_time(run.arrays["t"], run.arrays["position_error"], settle_tol_m)
    return CaseOutcome(run.summary, settle, None, run.arrays if keep_arrays else None)


def run_case_on_one_thread(argv: Sequence[str], settle_tol_m: float = 1e-3, keep_arrays: bool = False) -> CaseOutcome:
    """:func:`run_case` with the BLAS and OpenMP pools limited to one thread in the thread that runs it (what a
    Dask worker executes; threadpoolctl where installed, else :func:`run_case` as it is)."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # a worker of another installation: its environment sets the thread counts
        return run_case(argv, settle_tol_m, keep_arrays)
    with threadpool_limits(limits=1):
        return run_case(argv, settle_tol_m, keep_arrays)


def _cell(value) -> str:
    """CSV text of a scalar: floats by repr (round trip), None empty."""
    if isinstance(value, np.generic):
        value = value.item()
    if value is None:
        return ""
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _is_scalar(value) -> bool:
    return value is None or isinstance(value, (str, int, float, bool, np.generic))


def case_row(case: Case, outcome: CaseOutcome) -> dict[str, str]:
    """A case's CSV row (all cells as text): case, swept values, summary scalars, settling, status, error."""
    row = {"case": str(case.index), **case.texts()}
    if outcome.error is not None:
        return {**row, "settling_time_s": "", "status": "error", "error": outcome.error}
    row.update({k: _cell(v) for k, v in outcome.summary.items() if _is_scalar(v) and k not in row})
    return {**row, "settling_time_s": _cell(outcome.settling_time_s), "status": "ok", "error": ""}


def csv_columns(rows: Sequence[Mapping[str, str]], params: Sequence[str]) -> list[str]:
    """Column order: case, the swept parameters, the summary's (first seen), settling, status, error."""
    lead = ["case", *params]
    middle: list[str] = []
    seen = set(lead) | set(_STATUS_COLUMNS)
    for row in rows:
        for key in row:
            if key not in seen:
                seen.add(key)
                middle.append(key)
    return lead + middle + list(_STATUS_COLUMNS)


def write_results(path: Path, rows: Mapping[int, Mapping[str, str]], params: Sequence[str]) -> Path:
    """Write ``rows`` (case index -> row) to ``path`` atomically, in case order."""
    ordered = [rows[i] for i in sorted(rows)]
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=csv_columns(ordered, params), restval="", lineterminator="\n")
    writer.writeheader()
    writer.writerows(ordered)
    data = buf.getvalue().encode("utf-8")
    return atomic_write(Path(path), lambda fh: fh.write(data))


def read_results(path: Path, expected: Sequence[Mapping[str, str]]) -> dict[int, dict[str, str]]:
    """The complete rows of ``path`` (case index -> row); rows cut short (no status) are dropped.

    ``expected[i]``: case ``i``'s swept values as CSV cells (:meth:`Case.texts`).

    Raises
    ------
    SweepError
        A row whose case or swept values do not match ``expected`` (the file is not this sweep's).
    """
    path = Path(path)
    if not path.exists():
        return {}
    done: dict[int, dict[str, str]] = {}
    try:
        with path.open(newline="", encoding="utf-8") as fh:
            records = list(csv.DictReader(fh))
    except (csv.Error, UnicodeDecodeError) as exc:
        raise SweepError(f"{path} cannot be read ({exc}); delete it to run every case again") from None
    for rec in records:
        rec = {k: v for k, v in rec.items() if k is not None}
        if rec.get("status") not in ("ok", "error") or any(v is None for v in rec.values()):
            continue  # an incomplete line: that case runs again
        case = rec.get("case", "")
        if not case.isdigit() or int(case) >= len(expected):
            raise SweepError(f"{path}: row of case {case!r}, which this sweep does not have", case=case)
        want = expected[int(case)]
        if any(rec.get(k) != v for k, v in want.items()):
            raise SweepError(f"{path}: case {case}'s values {[rec.get(k) for k in want]} differ from the "
                             f"sweep's {list(want.values())}; delete the file to run every case again", case=case)
        done[int(case)] = rec
    return done


def sweep_manifest(cases: Sequence[Case], settle_tol_m: float, options: Sequence[dict] | None = None) -> dict:
    """The sweep's manifest (``sweep.json``): its cases and, as ``identity``, the SHA-256 of what defines
    it: each case's parsed track options (``options``, default: :func:`check_cases`'s), in case order,
    and the settling tolerance."""
    options = check_cases(cases) if options is None else options
    defining = {"cases": list(options), "settle_tol_m": repr(float(settle_tol_m))}
    identity = hashlib.sha256(json.dumps(defining, sort_keys=True, default=repr).encode("utf-8")).hexdigest()
    return {"identity": identity, "settle_tol_m": float(settle_tol_m),
            "parameters": list(cases[0].values) if cases else [],
            "cases": [{"case": c.index, "values": c.texts(), "argv": list(c.argv)} for c in cases]}


def _describe(manifest: dict) -> str:
    cases = manifest.get("cases") or [{}]
    return f"{len(manifest.get('cases', []))} cases, the first `track {' '.join(cases[0].get('argv', []))}`"


def check_directory(out: Path, manifest: dict, resume: bool) -> dict[int, dict[str, str]]:
    """The rows already done in ``out`` (empty for a new directory); reads only, writes nothing.

    Raises
    ------
    SweepError
        ``out`` holds a sweep and ``resume`` is not asked; or it holds another sweep (other cases or
        tolerance), or a results file without a manifest.
    """
    out = Path(out)
    man_path, csv_path = out / MANIFEST_FILE, out / RESULTS_FILE
    if not man_path.exists():
        if csv_path.exists():
            raise SweepError(f"{out} holds a {RESULTS_FILE} but no {MANIFEST_FILE}: not a sweep's directory; choose "
                             "another --out", out=str(out))
        return {}
    try:
        old = json.loads(man_path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise SweepError(f"{man_path} cannot be read ({exc}); choose another --out", out=str(out)) from None
    if old.get("identity") != manifest["identity"]:
        what = "--resume continues only the same sweep (same cases in the same order, same --settle-tol)" \
            if resume else "choose another --out"
        raise SweepError(f"{out} holds the results of a different sweep ({_describe(old)}) than this one "
                         f"({_describe(manifest)}); {what}", out=str(out))
    done = read_results(csv_path, [c["values"] for c in manifest["cases"]])
    if not resume:
        raise SweepError(f"{out} already holds this sweep ({len(done)} of {len(manifest['cases'])} cases done); "
                         "pass --resume to run the missing ones, or choose another --out", out=str(out), done=len(done))
    return done


def default_start_method() -> str:
    """"fork" on Linux (workers inherit the imports: module docstring), else "spawn"."""
    return "fork" if sys.platform.startswith("linux") else "spawn"


def _prepare_fork() -> bool:
    """Import what a case needs, so that forked workers have it; False if threadpoolctl (which pins a forked
    worker's BLAS to one thread) is missing, and the workers must be spawned instead."""
    try:
        import threadpoolctl  # noqa: F401
    except ImportError:
        return False
    import scipy.linalg  # noqa: F401  (its own BLAS, loaded before the fork so that the limit reaches it)
    import yourdfpy  # noqa: F401

    from ..cli.track import run_from_args  # noqa: F401
    return True


@contextlib.contextmanager
def dask_client(workers: int | None = None, scheduler: str | None = None, *, connect_timeout_s: float = 5.0,
                worker_timeout_s: float = 60.0, start_method: str | None = None) -> Iterator:
    """A ``distributed.Client``: on an existing cluster (``scheduler`` address), or on a local cluster.

    The local cluster: ``workers`` processes (default: the machine's cores), one thread each, started
    with :data:`THREAD_ENV`, without dashboard or worker profiler, with Dask's periodic housekeeping less
    often, started by ``start_method`` (one of :data:`WORKER_START_METHODS`; default
    :func:`default_start_method`; "fork" falls back to "spawn" without threadpoolctl, which limits the thread
    pools a forked worker inherited, :func:`run_case_on_one_thread`). On an existing
    cluster the workers' environment is theirs (``dask worker``'s nanny sets the same thread counts by
    default).

    Raises
    ------
    SweepError
        The scheduler cannot be reached within ``connect_timeout_s`` (the message names it), or has no
        worker after ``worker_timeout_s``; an unknown ``start_method`` or one this platform does not have; or
        Dask is not installed (the message names the ``pip install``).
    """
    try:
        import dask
        from distributed import Client, LocalCluster
    except ImportError:
        raise SweepError('a sweep on workers needs Dask, which is not installed: pip install "nonholo_pin[sweep]" '
                         "(or --workers 0 to run the cases one after another in this process)") from None

    if scheduler:
        try:
            client = Client(scheduler, timeout=connect_timeout_s)
        except (OSError, TimeoutError, ValueError) as exc:
            raise SweepError(f"cannot reach the Dask scheduler at {scheduler} within {connect_timeout_s:g} s ({exc}); "
                             f"start one (`dask scheduler`, then `dask worker {scheduler}`) or leave out --scheduler "
                             "to run on this machine", address=scheduler) from None
        with client:
            try:
                client.wait_for_workers(1, timeout=worker_timeout_s)
            except (OSError, TimeoutError) as exc:
                raise SweepError(f"the Dask scheduler at {scheduler} has no worker after {worker_timeout_s:g} s "
                                 f"({exc}); start some with `dask worker {scheduler}`", address=scheduler) from None
            yield client
        return
    n = (os.cpu_count() or 1) if workers is None else int(workers)
    if n < 1:
        raise SweepError(f"a local cluster needs at least one worker, got {n}")
    method = default_start_method() if start_method is None else start_method
    if method not in WORKER_START_METHODS:
        raise SweepError(f"unknown worker start method {method!r}; use one of {', '.join(WORKER_START_METHODS)}")
    available = multiprocessing.get_all_start_methods()
    if method not in available:
        raise SweepError(f"the worker start method {method!r} is not available on {sys.platform} (it has "
                         f"{', '.join(available)}); pass --worker-start spawn")
    if method == "fork" and not _prepare_fork():
        method = "spawn"
    env = {**dask.config.get("distributed.nanny.pre-spawn-environ", {}), **THREAD_ENV}
    # no dashboard, so no use for the workers' statistical profiler, which samples the running case's stack
    # every 10 ms (its thread takes the GIL from the case); and the periodic callbacks a dashboard and a
    # memory-bound workload need, at their defaults every 20 ms (event-loop tick), 100 ms (memory monitor,
    # psutil) and 500 ms (system monitor), cost a worker's other threads 6-8 % of the case's CPU time (0.3-0.4 s
    # over 8 cases of 0.6 s, against 0.02 s at these intervals): a case is small and CPU-bound. Work stealing
    # and the active memory manager have nothing to do here (queued tasks, results of a few kB).
    config = {"distributed.nanny.pre-spawn-environ": env, "distributed.worker.profile.enabled": False,
              "distributed.worker.multiprocessing-method": method,
              **{f"distributed.{k}": v for k, v in _QUIET_CLUSTER.items()}}
    with dask.config.set(config):
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                               silence_logs=logging.ERROR)
    with cluster, Client(cluster) as client:
        yield client


def _run_dask(client, todo: Sequence[Case], settle_tol_m: float, keep: bool) -> Iterator[tuple[Case, CaseOutcome]]:
    from distributed import as_completed

    futures = {client.submit(run_case_on_one_thread, c.argv, settle_tol_m, keep, pure=False): c for c in todo}
    for fut in as_completed(futures):
        case = futures.pop(fut)
        try:
            outcome = fut.result()
        except Exception as exc:  # noqa: BLE001 - a lost worker fails its case, not the sweep
            outcome = CaseOutcome(None, None, f"the case's worker failed: {type(exc).__name__}: {exc}")
        fut.release()
        yield case, outcome


@dataclass
class SweepResult:
    """A finished sweep: its cases, every row (case index -> CSV row) and which cases this call ran."""

    cases: list[Case]
    rows: dict[int, dict[str, str]]
    ran: list[int]
    resumed: list[int]
    paths: dict[str, Path]

    @property
    def failed(self) -> list[int]:
        return [i for i, r in sorted(self.rows.items()) if r["status"] != "ok"]


def run_sweep(cases: Sequence[Case], out: str | os.PathLike, *, workers: int | None = None,
              scheduler: str | None = None, client=None, resume: bool = False, settle_tol_m: float = 1e-3,
              save_runs: bool = False, connect_timeout_s: float = 5.0,
              progress: Callable[[int, int], None] | None = None, start_method: str | None = None) -> SweepResult:
    """Run the cases and write ``out/results.csv`` (a row per finished case, atomically), ``out/sweep.json``
    and ``out/summary.png``.

    Parameters
    ----------
    cases : sequence of Case
        From :func:`cross_product`; each is checked with the track parser before anything runs.
    out : path
        Output directory (see :func:`check_directory` for one that already holds a sweep).
    workers : int, optional
        Local cluster of this many worker processes (default: the machine's cores, at most one per case
        to run); 0: no cluster, the cases run one after another in this process.
    scheduler : str, optional
        Address of an existing Dask scheduler (``tcp://HOST:PORT``) instead of a local cluster.
    client : distributed.Client, optional
        An open client to use instead (``workers`` and ``scheduler`` are then ignored).
    resume : bool
        Continue the same sweep in ``out``: run only the cases without a row.
    settle_tol_m : float
        Position-error tolerance of the settling time, m.
    save_runs : bool
        Also write each case's ``run.npz`` and ``summary.json`` under ``out/cases/<case>/`` (the arrays
        travel back from the worker; compressing them costs about a tenth of a run).
    connect_timeout_s : float
        How long to try reaching ``scheduler``, s.
    progress : callable, optional
        ``progress(done, total)`` after each finished case (done counts the resumed ones).
    start_method : {"fork", "spawn", "forkserver"}, optional
        How the local cluster's workers start (:func:`dask_client`); default :func:`default_start_method`.

    Raises
    ------
    SweepError
        Bad cases, an ``out`` of another sweep, an unreachable scheduler: before any file is written.
    """
    cases = list(cases)
    out = Path(out)
    manifest = sweep_manifest(cases, settle_tol_m, check_cases(cases))
    done = check_directory(out, manifest, resume)
    todo = [c for c in cases if c.index not in done]
    rows = dict(done)
    params = list(cases[0].values)
    ran: list[int] = []
    width = len(str(len(cases) - 1))
    with contextlib.ExitStack() as stack:
        if not todo:
            completed: Iterator[tuple[Case, CaseOutcome]] = iter(())
        elif client is not None:
            completed = _run_dask(client, todo, settle_tol_m, save_runs)
        elif scheduler is None and workers == 0:
            completed = ((c, run_case(c.argv, settle_tol_m, save_runs)) for c in todo)
        else:
            n = None if scheduler else min(workers or os.cpu_count() or 1, len(todo))
            dask = stack.enter_context(dask_client(n, scheduler, connect_timeout_s=connect_timeout_s,
                                                   start_method=start_method))
            completed = _run_dask(dask, todo, settle_tol_m, save_runs)
        text = json.dumps(manifest, indent=2).encode("utf-8")
        atomic_write(out / MANIFEST_FILE, lambda fh: fh.write(text))
        for stale in out.glob(f".{RESULTS_FILE}.*.tmp"):  # left by a sweep killed while writing
            stale.unlink(missing_ok=True)
        if progress is not None:
            progress(len(rows), len(cases))
        for case, outcome in completed:
            rows[case.index] = case_row(case, outcome)
            write_results(out / RESULTS_FILE, rows, params)
            if outcome.arrays is not None:
                save_run(SimpleNamespace(arrays=outcome.arrays, summary=outcome.summary),
                         out / "cases" / f"{case.index:0{width}d}")
            ran.append(case.index)
            if progress is not None:
                progress(len(rows), len(cases))
    paths = {"manifest": out / MANIFEST_FILE, "results": out / RESULTS_FILE}
    if not (out / RESULTS_FILE).exists():
        write_results(out / RESULTS_FILE, rows, params)
    paths["summary"] = write_summary_png(cases, rows, out / SUMMARY_FILE)
    return SweepResult(cases, rows, ran, sorted(done), paths)


# ----------------------------------------------------------------------------------------------- figure


@dataclass
class Grid:
    """One quantity over the swept grid.

    Attributes
    ----------
    row_name, col_name : str
        What the rows / columns vary ("" when nothing does).
    row_labels, col_labels : list of str
        Cell texts of the row / column values (a column label joins several parameters).
    row_values : ndarray (nr,) or None
        Numeric values of the rows when their parameter is a scalar (for line plots), else None.
    values : ndarray (nr, nc)
        The quantity; NaN where the case failed, never settled, or has no row yet.
    notes : ndarray (nr, nc) of str
        "" for a value, else "error", "never" (ended above the tolerance) or "missing".
    """

    row_name: str
    col_name: str
    row_labels: list[str]
    col_labels: list[str]
    row_values: np.ndarray | None
    values: np.ndarray
    notes: np.ndarray


def _distinct(cases: Sequence[Case], name: str) -> list[tuple[float, ...]]:
    seen: list[tuple[float, ...]] = []
    for c in cases:
        if c.values[name] not in seen:
            seen.append(c.values[name])
    return seen


def sweep_grid(cases: Sequence[Case], rows: Mapping[int, Mapping[str, str]], key: str) -> Grid:
    """The column ``key`` of ``rows`` laid out over the grid of the parameters that vary.

    Rows of the grid: the values of the first varying parameter; columns: the combinations of the
    others (one column when only one varies; one cell when none does).
    """
    varying = [n for n in (cases[0].values if cases else {}) if len(_distinct(cases, n)) > 1]
    row_name = varying[0] if varying else ""
    rest = varying[1:]
    row_vals = _distinct(cases, row_name) if row_name else [()]
    col_vals: list[tuple] = []
    for c in cases:
        combo = tuple(c.values[n] for n in rest)
        if combo not in col_vals:
            col_vals.append(combo)
    values = np.full((len(row_vals), len(col_vals)), np.nan)
    notes = np.full(values.shape, "missing", dtype=object)
    for c in cases:
        i = row_vals.index(c.values[row_name]) if row_name else 0
        j = col_vals.index(tuple(c.values[n] for n in rest))
        row = rows.get(c.index)
        if row is None:
            continue
        cell = row.get(key, "")
        if row.get("status") != "ok":
            notes[i, j] = "error"
        elif cell == "":
            notes[i, j] = "never"
        else:
            values[i, j], notes[i, j] = float(cell), ""
    scalar = row_name and PARAMETERS[row_name].size == 1
    text = lambda name, v: PARAMETERS[name].text(v)  # noqa: E731
    return Grid(
        row_name=row_name,
        col_name=", ".join(rest),
        row_labels=[text(row_name, v) if row_name else "" for v in row_vals],
        col_labels=[text(rest[0], combo[0]) if len(rest) == 1
                    else ", ".join(f"{n}={text(n, v)}" for n, v in zip(rest, combo)) for combo in col_vals],
        row_values=np.array([v[0] for v in row_vals]) if scalar else None,
        values=values,
        notes=notes,
    )


#: The figure's panels: CSV column, title with unit.
_PANELS = (("final_position_error_m", "final position error [m]"), ("settling_time_s", "settling time [s]"))


def _fmt(v: float) -> str:
    return f"{v:.2e}" if v != 0 and (abs(v) < 1e-2 or abs(v) >= 1e3) else f"{v:.3g}"


def summary_figure(cases: Sequence[Case], rows: Mapping[int, Mapping[str, str]]):
    """The sweep's figure: per quantity of ``_PANELS``, lines over one varying parameter, or a heat map
    over two or more (:func:`sweep_grid`). Returns the matplotlib Figure."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    grids = [(sweep_grid(cases, rows, key), title) for key, title in _PANELS]
    heat = grids[0][0].values.shape[1] > 1
    fig, axes = plt.subplots(1, len(grids), figsize=(12.0 if heat else 11.0, 4.8), squeeze=False)
    for ax, (g, title) in zip(axes[0], grids):
        if heat:
            _heat_map(fig, ax, g)
        else:
            _lines(ax, g)
        ax.set_title(title)
    failed = sum(1 for r in rows.values() if r.get("status") != "ok")
    fig.suptitle(f"sweep of {len(cases)} cases ({len(rows)} done, {failed} failed)")
    fig.tight_layout()
    return fig


def _heat_map(fig, ax, g: Grid) -> None:
    import matplotlib.pyplot as plt

    cmap = plt.get_cmap("viridis").with_extremes(bad="0.8")  # grey: failed, never settled, not run yet
    im = ax.imshow(np.ma.masked_invalid(g.values), cmap=cmap, aspect="auto", origin="lower")
    fig.colorbar(im, ax=ax)
    ax.set_xticks(range(len(g.col_labels)), g.col_labels, rotation=30, ha="right", fontsize=8)
    ax.set_yticks(range(len(g.row_labels)), g.row_labels, fontsize=8)
    ax.set_xlabel(g.col_name)
    ax.set_ylabel(g.row_name)
    for (i, j), v in np.ndenumerate(g.values):
        ax.text(j, i, g.notes[i, j] or _fmt(v), ha="center", va="center", fontsize=7, color="w" if g.notes[i, j] == ""
                else "k")


def _lines(ax, g: Grid) -> None:
    x = g.row_values if g.row_values is not None else np.arange(len(g.row_labels), dtype=float)
    y = g.values[:, 0]
    ax.plot(x, y, "o-", color="tab:blue")
    if g.row_values is None:
        ax.set_xticks(x, g.row_labels, rotation=30, ha="right", fontsize=8)
    ax.set_xlabel(g.row_name or "(one case)")
    low = np.nanmin(y) if np.isfinite(y).any() else 0.0
    for xi, note in zip(x, g.notes[:, 0]):
        if note:
            ax.annotate(note, (xi, low), ha="center", va="bottom", color="tab:red", fontsize=8)


def write_summary_png(cases: Sequence[Case], rows: Mapping[int, Mapping[str, str]], path: Path) -> Path:
    """Write :func:`summary_figure` to ``path`` (PNG, atomically)."""
    import matplotlib.pyplot as plt

    fig = summary_figure(cases, rows)
    try:
        return atomic_write(Path(path), lambda fh: fig.savefig(fh, format="png", dpi=100))
    finally:
        plt.close(fig)
