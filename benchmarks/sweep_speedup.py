"""Speed-up of a sweep on 2 local Dask workers over the same cases run one after another, in one process run.

    python benchmarks/sweep_speedup.py [--duration 25] [--workers 2] [--repeat 3]

The 8 cases: diffdrive, circle, 4 start offsets x 2 Kz, ``--duration`` s of simulated time each.
Timed, in this order, each into its own directory:

1. serial: ``run_sweep(workers=0)``, the cases one after another in this process (its imports done
   by a warm-up case);
2. sweep: ``run_sweep(workers=N)`` as ``nonholo-pin sweep --workers N`` runs it: starting the local
   cluster (worker processes, their imports) included; its workers forked on Linux (the default), and
   beside it the same with spawned workers (``--worker-start spawn``, fresh interpreters: the previous
   default);
3. sweep on a running cluster: the same with the cluster already started and its workers' imports done;
4. plain processes: the cases split over N processes without Dask (with the workers' THREAD_ENV),
   started together after their imports: what the machine's cores give N independent CPU-bound
   processes, the bound for any sweep;
5. serial again. This VM's speed drifts by tens of percent within a minute, so the serial time the
   ratios use is the mean of 1 and 5, taken on both sides of the parallel runs.

Target (issue 11): the sweep within 1.3x of half the serial time. The rows of 2, 3 and 5 are checked
equal to the serial rows of 1, and so are those of 4 (wall-time fields excluded).
The machine may be shared: the five runs are
measured ``--repeat`` times, one line each with the load average before it.
"""

from __future__ import annotations

import argparse
import csv
import multiprocessing
import os
import platform
import queue
import statistics
import tempfile
import time
from pathlib import Path

from nonholo_pin.cli.sweep_cases import cross_product, parse_grid
from nonholo_pin.cli.sweep_runner import RESULTS_FILE, WALL_TIME_FIELDS, run_sweep
from nonholo_pin.sim.cluster import THREAD_ENV, dask_client, default_start_method

OFFSETS = "0,0.5,0.3;0,-0.5,-0.3;0.3,0.3,0;-0.3,0,0.5"
KZ = "10,5"


def _rows(result) -> dict:
    return {i: {k: v for k, v in r.items() if k not in WALL_TIME_FIELDS} for i, r in result.rows.items()}


def _plain_worker(cases, out: Path, ready, go, done) -> None:
    """One plain process of :func:`_plain_processes`: warm up, wait for the start, run its cases serially."""
    run_sweep(cross_product(["--duration", "0.1"], parse_grid({"offset": "0,0.5,0.3", "kz": "10"})), out / "warm-up",
              workers=0)  # imports and first-run costs, outside the timing
    ready.put(None)
    go.wait()
    t0 = time.perf_counter()
    run_sweep(cases, out / "cases", workers=0)
    done.put(time.perf_counter() - t0)


def _plain_processes(cases, tmp: Path, n: int) -> float:
    """Wall time (s) of the cases split over n plain processes (no Dask), started together once their imports
    are done: what this machine's cores give n independent CPU-bound processes."""
    ctx = multiprocessing.get_context("spawn")
    ready, done, go = ctx.Queue(), ctx.Queue(), ctx.Event()
    procs = [ctx.Process(target=_plain_worker, args=(cases[i::n], tmp / f"plain-{i}", ready, go, done))
             for i in range(n)]
    saved = {name: os.environ.get(name) for name in THREAD_ENV}
    os.environ.update(THREAD_ENV)  # what the Dask workers get (a spawned process copies this environment)
    try:
        for proc in procs:
            proc.start()
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value
    try:
        for _ in procs:
            ready.get(timeout=600)
        t0 = time.perf_counter()
        go.set()
        for _ in procs:
            done.get(timeout=3600)
        wall = time.perf_counter() - t0
    except queue.Empty:
        raise SystemExit(f"a plain process did not report (exit codes {[p.exitcode for p in procs]})") from None
    finally:
        for proc in procs:
            proc.join(timeout=60)
            if proc.is_alive():
                proc.terminate()
    if any(p.exitcode != 0 for p in procs):
        raise SystemExit(f"a plain process failed (exit codes {[p.exitcode for p in procs]})")
    return wall


def _measure(cases, tmp: Path, workers: int) -> dict[str, float]:
    """Wall times (s) of the three runs into ``tmp``; raises if a sweep's rows differ from the serial ones."""
    t0 = time.perf_counter()
    serial = run_sweep(cases, tmp / "serial", workers=0)
    times = {"serial before": time.perf_counter() - t0}
    t0 = time.perf_counter()
    sweep = run_sweep(cases, tmp / "sweep", workers=workers)
    times["sweep"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    spawned = run_sweep(cases, tmp / "spawned", workers=workers, start_method="spawn")
    times["spawned"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    with dask_client(workers=workers) as client:
        client.run(lambda: __import__("nonholo_pin.cli.track"))  # the workers' imports, outside the timing
        times["start"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        running = run_sweep(cases, tmp / "running", client=client)
        times["running"] = time.perf_counter() - t0
    times["plain"] = _plain_processes(cases, tmp, workers)
    t0 = time.perf_counter()
    again = run_sweep(cases, tmp / "serial-after", workers=0)
    times["serial after"] = time.perf_counter() - t0
    # the machine's speed drifts within a minute: the serial time is the mean of the runs on both sides
    times["serial"] = 0.5 * (times["serial before"] + times["serial after"])
    for name, result in (("sweep", sweep), ("spawned", spawned), ("running", running), ("serial-after", again)):
        if _rows(result) != _rows(serial):
            raise SystemExit(f"the {name} rows differ from the serial rows ({tmp})")
    expected = _rows(serial)
    plain = {}
    for i in range(workers):
        with open(tmp / f"plain-{i}" / "cases" / RESULTS_FILE, newline="") as fh:
            plain.update({int(r["case"]): {k: v for k, v in r.items() if k not in WALL_TIME_FIELDS}
                          for r in csv.DictReader(fh)})
    if plain != expected:
        raise SystemExit(f"the plain processes' rows differ from the serial rows ({tmp})")
    return times


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=25.0, help="simulated time of each case, s (default 25: track's)")
    p.add_argument("--workers", type=int, default=2, help="local worker processes (default 2)")
    p.add_argument("--repeat", type=int, default=3, help="measurements, one table line each (default 3)")
    args = p.parse_args()
    cases = cross_product(["--robot", "diffdrive", "--reference", "circle", "--feasibility", "off",
                           "--duration", repr(args.duration)],
                          parse_grid({"offset": OFFSETS, "kz": KZ}))
    tmp = Path(tempfile.mkdtemp(prefix="sweep_speedup_"))
    # this process's first run and figure pay imports (pinocchio's, matplotlib's): not the serial time
    run_sweep(cross_product(["--duration", "0.1"], parse_grid({"offset": "0,0.5,0.3", "kz": "10"})),
              tmp / "warm-up", workers=0)
    print(f"{len(cases)} cases (diffdrive circle, 4 offsets x 2 Kz, {args.duration:g} s each, dt 1 ms), "
          f"{args.workers} workers, {os.cpu_count()} cores, Python {platform.python_version()}")
    print(f"| repeat | load average before | serial: before, after, mean [s] | sweep, cluster start included "
          f"({default_start_method()}) [s] | ratio | the same, spawned workers [s] | ratio | "
          "sweep on a running cluster "
          "[s] | ratio | cluster start + workers' imports [s] | plain processes, no Dask [s] | ratio |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    ratios = []
    for k in range(args.repeat):
        load = os.getloadavg()[0]
        t = _measure(cases, tmp / str(k), args.workers)
        half = t["serial"] / args.workers
        ratios.append((t["sweep"] / half, t["running"] / half, t["plain"] / half, t["spawned"] / half))
        print(f"| {k + 1} | {load:.2f} | {t['serial before']:.2f}, {t['serial after']:.2f}, {t['serial']:.2f} | "
              f"{t['sweep']:.2f} | {ratios[-1][0]:.2f} | {t['spawned']:.2f} | {ratios[-1][3]:.2f} | "
              f"{t['running']:.2f} | {ratios[-1][1]:.2f} | {t['start']:.2f} | {t['plain']:.2f} | {ratios[-1][2]:.2f} |",
              flush=True)
    median = [statistics.median(r[i] for r in ratios) for i in (0, 1, 2, 3)]
    print(f"ratio = wall time / (serial / workers), target <= 1.3; median ratios {median[0]:.2f} (cluster start "
          f"included, {default_start_method()}), {median[3]:.2f} (spawned workers), {median[1]:.2f} (running cluster), "
          f"{median[2]:.2f} (plain processes: the machine's own); every "
          f"sweep's rows equal the serial rows (wall-time fields excluded); outputs in {tmp}")


if __name__ == "__main__":
    main()
