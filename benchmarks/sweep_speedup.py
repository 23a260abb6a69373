"""Speed-up of a sweep on 2 local Dask workers over the same cases run one after another, in one process run.

    python benchmarks/sweep_speedup.py [--duration 25] [--workers 2]

The 8 cases: diffdrive, circle, 4 start offsets x 2 Kz, ``--duration`` s of simulated time each.
Timed, in this order, each into its own directory:

1. serial: ``run_sweep(workers=0)``, the cases one after another in this process (its imports done
   by a warm-up case);
2. sweep: ``run_sweep(workers=N)`` as ``nonholo-pin sweep --workers N`` runs it: starting the local
   cluster (worker processes, their imports) included;
3. sweep on a running cluster: the same with the cluster already started and its workers' imports done.

Target (issue 11): the sweep within 1.3x of half the serial time. The rows of 2 and 3 are checked
equal to the serial rows (wall-time fields excluded). The machine may be shared: the three runs are measured
``--repeat`` times, one line each with the load average before it.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import tempfile
import time
from pathlib import Path

from nonholo_pin.sim.sweep import WALL_TIME_FIELDS, cross_product, dask_client, parse_grid, run_sweep

OFFSETS = "0,0.5,0.3;0,-0.5,-0.3;0.3,0.3,0;-0.3,0,0.5"
KZ = "10,5"


def _rows(result) -> dict:
    return {i: {k: v for k, v in r.items() if k not in WALL_TIME_FIELDS} for i, r in result.rows.items()}


def _measure(cases, tmp: Path, workers: int) -> dict[str, float]:
    """Wall times (s) of the three runs into ``tmp``; raises if a sweep's rows differ from the serial ones."""
    t0 = time.perf_counter()
    serial = run_sweep(cases, tmp / "serial", workers=0)
    times = {"serial": time.perf_counter() - t0}
    t0 = time.perf_counter()
    sweep = run_sweep(cases, tmp / "sweep", workers=workers)
    times["sweep"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    with dask_client(workers=workers) as client:
        client.run(lambda: __import__("nonholo_pin.cli.track"))  # the workers' imports, outside the timing
        times["start"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        running = run_sweep(cases, tmp / "running", client=client)
        times["running"] = time.perf_counter() - t0
    for name, result in (("sweep", sweep), ("running", running)):
        if _rows(result) != _rows(serial):
            raise SystemExit(f"the {name} rows differ from the serial rows ({tmp})")
    return times


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=25.0, help="simulated time of each case, s (default 25: track's)")
    p.add_argument("--workers", type=int, default=2, help="local worker processes (default 2)")
    p.add_argument("--repeat", type=int, default=3, help="measurements, one table line each (default 3)")
    args = p.parse_args()
    cases = cross_product(["--robot", "diffdrive", "--reference", "circle", "--duration", repr(args.duration)],
                          parse_grid({"offset": OFFSETS, "kz": KZ}))
    tmp = Path(tempfile.mkdtemp(prefix="sweep_speedup_"))
    # this process's first run and figure pay imports (pinocchio's, matplotlib's): not the serial time
    run_sweep(cross_product(["--duration", "0.1"], parse_grid({"offset": "0,0.5,0.3", "kz": "10"})),
              tmp / "warm-up", workers=0)
    print(f"{len(cases)} cases (diffdrive circle, 4 offsets x 2 Kz, {args.duration:g} s each, dt 1 ms), "
          f"{args.workers} workers, {os.cpu_count()} cores, Python {platform.python_version()}")
    print("| repeat | load average before | serial [s] | sweep, cluster start included [s] | ratio | "
          "sweep on a running cluster [s] | ratio | cluster start + workers' imports [s] |")
    print("|---|---|---|---|---|---|---|---|")
    ratios = []
    for k in range(args.repeat):
        load = os.getloadavg()[0]
        t = _measure(cases, tmp / str(k), args.workers)
        half = t["serial"] / args.workers
        ratios.append((t["sweep"] / half, t["running"] / half))
        print(f"| {k + 1} | {load:.2f} | {t['serial']:.2f} | {t['sweep']:.2f} | {ratios[-1][0]:.2f} | "
              f"{t['running']:.2f} | {ratios[-1][1]:.2f} | {t['start']:.2f} |", flush=True)
    median = [statistics.median(r[i] for r in ratios) for i in (0, 1)]
    print(f"ratio = wall time / (serial / workers), target <= 1.3; median ratios {median[0]:.2f} (cluster start "
          f"included), {median[1]:.2f} (running cluster); every sweep's rows equal the serial rows (wall-time fields "
          f"excluded); outputs in {tmp}")


if __name__ == "__main__":
    main()
