"""Running a sweep: its cases on Dask workers (or in this process), one atomic results.csv row per finished case,
its manifest, resume.

Determinism, the atomic rows and resume: docs/sweeps.md.
"""

from __future__ import annotations

import contextlib
import csv
import hashlib
import io
import json
import os
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from ..errors import SweepError
from ..outputs.results import atomic_write, save_run
from ..outputs.sweep_figure import write_summary_png
from ..sim.cluster import dask_client
from .sweep_cases import Case, CaseOutcome, check_cases, run_case, run_case_on_one_thread

__all__ = ["SweepResult", "case_row", "csv_columns", "write_results", "read_results", "sweep_manifest",
           "check_directory", "run_sweep", "RESULTS_FILE", "MANIFEST_FILE", "SUMMARY_FILE", "WALL_TIME_FIELDS"]

RESULTS_FILE = "results.csv"
MANIFEST_FILE = "sweep.json"
SUMMARY_FILE = "summary.png"
#: Summary fields that measure the machine, not the run: they differ between two runs of one case.
WALL_TIME_FIELDS = ("wall_time_s", "realtime_factor")
_STATUS_COLUMNS = ("settling_time_s", "status", "error")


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
        raise SweepError(f"{path} cannot be read ({exc}); delete it to run every case again",
                         out=str(path.parent)) from None
    for rec in records:
        rec = {k: v for k, v in rec.items() if k is not None}
        if rec.get("status") not in ("ok", "error") or any(v is None for v in rec.values()):
            continue  # an incomplete line: that case runs again
        case = rec.get("case", "")
        if not case.isdigit() or int(case) >= len(expected):
            raise SweepError(f"{path}: row of case {case!r}, which this sweep does not have", case=case,
                             out=str(path.parent))
        want = expected[int(case)]
        if any(rec.get(k) != v for k, v in want.items()):
            raise SweepError(f"{path}: case {case}'s values {[rec.get(k) for k in want]} differ from the "
                             f"sweep's {list(want.values())}; delete the file to run every case again",
                             case=int(case), out=str(path.parent))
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
                         "pass --resume to run the missing ones, or choose another --out", out=str(out))
    return done


def _prepare_fork() -> bool:
    """Import what a case needs, so that forked workers have it; False if threadpoolctl (which pins a forked
    worker's BLAS to one thread) is missing, and the workers must be spawned instead."""
    try:
        import threadpoolctl  # noqa: F401
    except ImportError:
        return False
    import scipy.linalg  # noqa: F401  (its own BLAS, loaded before the fork so that the limit reaches it)
    import yourdfpy  # noqa: F401

    from .track import run_from_args  # noqa: F401
    return True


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
    MissingExtraError
        Workers asked for, but Dask is not installed.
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
                                                   start_method=start_method, prepare_fork=_prepare_fork))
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


