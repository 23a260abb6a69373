"""`nonholo-pin sweep`: cases as data, a failing case as a row, rows equal to serial `track` runs bit for bit,
atomic rows and resume, a local and a loopback Dask cluster, bad input, summary.png.

Every comparison of a row with a run excludes only the wall-time fields (``wall_time_s``,
``realtime_factor``): they measure the machine, not the run.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import io
import json
import math
import os
import shutil
import signal
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from nonholo_pin import errors
from nonholo_pin.cli import sweep_cases, sweep_runner
from nonholo_pin.cli.options import add_robot_options as _add_robot_options
from nonholo_pin.cli.sweep import add_sweep_parser, base_argv
from nonholo_pin.errors import NonholoError
from nonholo_pin.outputs import sweep_figure
from nonholo_pin.sim import cluster

BIN = Path(sys.executable).parent
CIRCLE = ["--robot", "diffdrive", "--reference", "circle", "--duration", "1"]
CIRCLE_GRID = {"offset": "0,0.5,0.3;0.2,-0.3,0", "kz": "10,5"}
SETTLE = 0.35  # m: case (0.2,-0.3,0) gets under it early, case (0,0.5,0.3) never does (1 s runs)
WALL = set(sweep_runner.WALL_TIME_FIELDS)

# the CLI as `nonholo-pin sweep` runs it (cli.main's error handling), for tests and subprocesses
CLI = """
import argparse, sys
from nonholo_pin.cli.options import add_robot_options
from nonholo_pin.cli.sweep import add_sweep_parser, base_argv
from nonholo_pin.errors import NonholoError
p = argparse.ArgumentParser(prog="nonholo-pin")
add_sweep_parser(p.add_subparsers(dest="command", required=True), add_robot_options)
args = p.parse_args(sys.argv[1:])
try:
    sys.exit(args.func(args))
except NonholoError as exc:
    print(f"nonholo-pin: error: {exc}", file=sys.stderr)
    sys.exit(2)
"""


def sweep_cli(*argv: str) -> tuple[int, str, str]:
    """Run `sweep` in this process; (exit status, stdout, stderr)."""
    p = argparse.ArgumentParser(prog="nonholo-pin")
    add_sweep_parser(p.add_subparsers(dest="command", required=True), _add_robot_options)
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            args = p.parse_args(["sweep", *argv])
            code = args.func(args)
        except NonholoError as exc:
            print(f"nonholo-pin: error: {exc}", file=sys.stderr)
            code = 2
        except SystemExit as exc:  # argparse's own refusals
            code = exc.code
    return code, out.getvalue(), err.getvalue()


def csv_rows(path: Path) -> dict[int, dict[str, str]]:
    with open(path, newline="") as fh:
        return {int(r["case"]): r for r in csv.DictReader(fh)}


def without_wall(rows: dict[int, dict[str, str]]) -> dict[int, dict[str, str]]:
    return {i: {k: v for k, v in r.items() if k not in WALL} for i, r in rows.items()}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def circle_cases():
    return sweep_cases.cross_product(CIRCLE, sweep_cases.parse_grid(CIRCLE_GRID))


@pytest.fixture(scope="module")
def serial(tmp_path_factory, circle_cases):
    out = tmp_path_factory.mktemp("serial") / "sweep"
    return sweep_runner.run_sweep(circle_cases, out, workers=0, settle_tol_m=SETTLE), out


# ------------------------------------------------------------------------------------------ cases as data


def test_cross_product_order_and_argv_read_back_by_the_track_parser():
    grid = sweep_cases.parse_grid({"kz": "10,5,2.5", "offset": "0,0.5,0.3;0.2,-0.3,0"})
    cases = sweep_cases.cross_product(["--robot", "diffdrive"], grid)
    assert len(cases) == 6 and [c.index for c in cases] == list(range(6))
    combos = [(off, kz) for off in [(0.0, 0.5, 0.3), (0.2, -0.3, 0.0)] for kz in [10.0, 5.0, 2.5]]
    assert [(c.values["offset"], c.values["kz"][0]) for c in cases] == combos  # table order, kz fastest
    assert list(cases[4].argv) == ["--robot", "diffdrive", "--offset=0.2,-0.3,0.0", "--kz=5.0"]
    for case, (off, kz) in zip(cases, combos):
        args = sweep_cases.parse_case(case.argv)
        assert args.offset == list(off) and args.kz == kz and args.robot == "diffdrive"


def test_vector_values_and_repr_round_trip():
    grid = sweep_cases.parse_grid({"offset": "0.1,0,0", "kz": "0.1", "poles": "-1.5,-1.5;-2,-3", "friction": "0.3,0.8"})
    cases = sweep_cases.cross_product([], grid)
    assert len(cases) == 4
    args = sweep_cases.parse_case(cases[2].argv)  # poles (-2, -3), friction 0.3
    assert args.poles == [[-2.0, -3.0]] and args.friction == 0.3 and args.kz == 0.1
    assert cases[0].texts() == {"offset": "0.1,0.0,0.0", "kz": "0.1", "poles": "-1.5,-1.5", "friction": "0.3"}
    x = 0.1 + 0.2  # not 0.3: the text keeps every bit
    assert float(sweep_cases.PARAMETERS["kz"].text((x,))) == x


@pytest.mark.parametrize("name,text,message", [
    ("offset", "", "empty list"),
    ("offset", "  ", "empty list"),
    ("offset", "1,2", "'1,2' has 2 numbers, a value needs 3"),
    ("offset", "a,b,c", "'a,b,c' is not numbers"),
    ("offset", "0,0,0;", "empty item"),
    ("offset", "0,0.5,0.3;0,0.5,0.30", "0.0,0.5,0.3 given twice"),
    ("kz", "10,10.0", "10.0 given twice"),
    ("kz", "1;2", "not numbers"),
    ("poles", "-1,,-2", "empty item"),
])
def test_malformed_lists_are_refused(name, text, message):
    with pytest.raises(errors.SweepError, match=message) as info:
        sweep_cases.parse_values(name, text)
    assert info.value.parameter == name


def test_unknown_parameter_missing_required_and_swept_option_in_the_base():
    with pytest.raises(errors.SweepError, match="unknown sweep parameter 'speed'.*offset.*kz") as info:
        sweep_cases.parse_grid({"offset": "0,0,0", "speed": "1,2"})
    assert info.value.parameter == "speed"
    with pytest.raises(errors.SweepError, match="unknown sweep parameter 'mass'"):
        sweep_cases.cross_product([], {"offset": [(0.0, 0.0, 0.0)], "kz": [(1.0,)], "mass": [(1.0,)]})
    with pytest.raises(errors.SweepError, match="--offsets") as info:
        sweep_cases.cross_product([], sweep_cases.parse_grid({"kz": "1,2"}))
    assert info.value.parameter == "offset"
    with pytest.raises(errors.SweepError, match="--kz is swept") as info:
        sweep_cases.cross_product(["--kz=3"], sweep_cases.parse_grid({"offset": "0,0,0", "kz": "1,2"}))
    assert info.value.option == "--kz"
    with pytest.raises(errors.SweepError, match="no cases"):
        sweep_cases.check_cases([])


def test_unknown_option_on_the_command_line_is_refused(tmp_path):
    code, _, err = sweep_cli("--offsets", "0,0,0", "--kz", "1", "--speeds", "1,2", "--out", str(tmp_path / "o"))
    assert code == 2 and "unrecognized arguments: --speeds" in err
    code, _, err = sweep_cli("--offsets", "0,0,0;1,2", "--kz", "1", "--out", str(tmp_path / "o"))
    assert code == 2 and "'1,2' has 2 numbers" in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()


def test_swept_parameter_needs_its_track_option(monkeypatch):
    """A table row whose track option the (real) track parser lacks is refused, naming the option."""
    assert "--plant-inertia-scale" not in sweep_cases.track_parser().format_help()
    row = sweep_cases.SweepParameter("plant_inertia_scale", "--plant-inertia-scale", "--plant-inertia-scale", 1,
                            "plant inertia scales", "1,2")
    monkeypatch.setitem(sweep_cases.PARAMETERS, row.name, row)
    cases = sweep_cases.cross_product(CIRCLE, sweep_cases.parse_grid({**CIRCLE_GRID, row.name: "1,1.2"}))
    assert cases[1].argv[-1] == "--plant-inertia-scale=1.2"
    with pytest.raises(errors.SweepError, match="no option --plant-inertia-scale") as info:
        sweep_cases.check_cases(cases)
    assert info.value.option == "--plant-inertia-scale" and info.value.parameter == row.name
    assert info.value.case == 0 and str(info.value).startswith("case 0: ")


def test_plant_mass_scale_is_swept_through_track(tmp_path):
    if "--plant-mass-scale" not in sweep_cases.track_parser().format_help():
        cases = sweep_cases.cross_product(CIRCLE, sweep_cases.parse_grid({**CIRCLE_GRID, "plant_mass_scale": "1,1.2"}))
        with pytest.raises(errors.SweepError, match="no option --plant-mass-scale"):
            sweep_cases.check_cases(cases)
        return
    code, _, err = sweep_cli("--duration", "0.5", "--offsets", "0,0.5,0.3", "--kz", "10", "--plant-mass-scale", "1,1.5",
                             "--workers", "0", "--out", str(tmp_path))
    assert code == 0, err
    rows = csv_rows(tmp_path / "results.csv")
    assert list(rows[0])[:4] == ["case", "offset", "kz", "plant_mass_scale"]
    assert [rows[i]["plant_mass_scale"] for i in (0, 1)] == ["1.0", "1.5"]
    # the mismatch reaches the plant: the runs differ
    assert rows[0]["final_position_error_m"] != rows[1]["final_position_error_m"]


def test_base_options_are_passed_on_as_given(tmp_path, monkeypatch):
    """The scenario options given to the sweep reach each case's track argv; the bad one is refused up front."""
    monkeypatch.chdir(Path(__file__).resolve().parents[1])
    p = argparse.ArgumentParser(prog="nonholo-pin")
    add_sweep_parser(p.add_subparsers(dest="command", required=True), _add_robot_options)
    args = p.parse_args(["sweep", "--plant", "kkt", "--hold-joints", "--robot", "urdf/diffdrive.urdf", "--speed", "0.5",
                         "--offsets", "0,0,0", "--kz", "1", "--out", "x"])
    urdf = str(Path("urdf/diffdrive.urdf").resolve())  # a worker need not run in this directory
    base = base_argv(args, args.sweep_track_actions)
    assert base == [f"--robot={urdf}", "--speed=0.5", "--hold-joints", "--plant=kkt"]  # track's order; no defaults
    track = sweep_cases.parse_case(
        sweep_cases.cross_product(base, sweep_cases.parse_grid({"offset": "0,0,0", "kz": "1"}))[0].argv)
    assert (track.robot, track.speed, track.hold_joints, track.plant, track.kz) == (urdf, 0.5, True, "kkt", 1.0)
    code, _, err = sweep_cli(*CIRCLE, "--origin=1,2", "--offsets", "0,0,0", "--kz", "1", "--out", str(tmp_path / "o"))
    assert code == 2 and "case 0" in err and "--origin" in err and "expected 3 numbers" in err
    assert not (tmp_path / "o").exists()


# ------------------------------------------------------------------------------------------ running


def test_failing_case_is_a_row_and_the_sweep_goes_on(tmp_path):
    """The sine reference's x-aligned transform is singular at |th| = pi/2: offset dth = 1.5 fails at t = 0."""
    cases = sweep_cases.cross_product(["--reference", "sine", "--duration", "1"],
                             sweep_cases.parse_grid({"offset": "0,0,1.5;0,0.5,0.3", "kz": "10"}))
    res = sweep_runner.run_sweep(cases, tmp_path, workers=0)
    rows = csv_rows(tmp_path / "results.csv")
    assert sorted(rows) == [0, 1] and res.failed == [0] and res.ran == [0, 1]
    assert rows[0]["status"] == "error" and "singularity" in rows[0]["error"] and rows[0]["offset"] == "0.0,0.0,1.5"
    assert rows[0]["final_position_error_m"] == ""
    assert rows[1]["status"] == "ok" and rows[1]["error"] == ""
    assert math.isfinite(float(rows[1]["final_position_error_m"]))
    # a failed case has its row: a resume runs only the cases without one (run_sweep's docstring), here none
    before = (tmp_path / "results.csv").read_bytes()
    again = sweep_runner.run_sweep(cases, tmp_path, workers=0, resume=True)
    assert again.ran == [] and again.resumed == [0, 1] and again.failed == [0]
    assert (tmp_path / "results.csv").read_bytes() == before
    # the same error as the serial track run of that case gives (exit status 2 and its message)
    run = subprocess.run([sys.executable, "-m", "nonholo_pin", "track", "--reference", "sine", "--duration", "1",
                          "--offset=0,0,1.5", "--out", str(tmp_path / "t")],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 2 and rows[0]["error"] in run.stderr


def test_rows_equal_serial_track_runs_bit_for_bit(serial, tmp_path):
    """Cases 0 and 3, each run by `nonholo-pin track` in a fresh process with an argv written by hand."""
    _, out = serial
    rows = csv_rows(out / "results.csv")
    summary_columns = set(rows[0]) - {"case", "offset", "kz", "settling_time_s", "status", "error"}
    for case, argv in ((0, ["--offset=0,0.5,0.3", "--kz", "10"]), (3, ["--offset=0.2,-0.3,0", "--kz", "5"])):
        d = tmp_path / f"track{case}"
        res = subprocess.run([sys.executable, "-m", "nonholo_pin", "track", *CIRCLE, *argv, "--quiet", "--out", str(d)],
                             capture_output=True, text=True, timeout=120)
        assert res.returncode == 0, res.stderr
        summary = json.loads((d / "summary.json").read_text())
        scalars = {k: v for k, v in summary.items() if not isinstance(v, (list, dict))}
        assert set(scalars) == summary_columns  # every scalar is a column, and nothing else is
        row = rows[case]
        assert row["status"] == "ok"
        for key, value in scalars.items():
            if key in WALL:
                continue
            cell = row[key]
            if value is None:
                assert cell == "", key
            elif isinstance(value, bool):
                assert cell == str(value), key
            elif isinstance(value, float):
                assert float(cell) == value or (math.isnan(value) and cell == "nan"), (key, cell, value)
            else:
                assert type(value)(cell) == value, key
        # settling time from the run's own arrays: the first instant after the last one above the tolerance
        data = np.load(d / "run.npz")
        above = np.nonzero(data["position_error"] > SETTLE)[0]
        expected = "" if above.size and above[-1] == data["t"].size - 1 else \
            repr(float(data["t"][above[-1] + 1])) if above.size else "0.0"
        assert row["settling_time_s"] == expected
    assert rows[0]["settling_time_s"] == "" and float(rows[3]["settling_time_s"]) > 0  # both branches seen


def test_offsets_written_as_dx_dy_dth(serial):
    _, out = serial
    text = (out / "results.csv").read_text()
    assert text.splitlines()[0].startswith("case,offset,kz,")
    rows = csv_rows(out / "results.csv")
    assert [rows[i]["offset"] for i in range(4)] == ["0.0,0.5,0.3", "0.0,0.5,0.3", "0.2,-0.3,0.0", "0.2,-0.3,0.0"]
    assert [float(rows[i]["kz"]) for i in range(4)] == [10.0, 5.0, 10.0, 5.0]
    # the summary's own offset (a list, not a column) is the row's
    assert json.loads((out / "sweep.json").read_text())["cases"][2]["argv"][-2] == "--offset=0.2,-0.3,0.0"


def test_local_cluster_of_two_workers_gives_the_serial_rows(serial, tmp_path):
    _, out = serial
    code, stdout, err = sweep_cli(*CIRCLE, "--offsets", CIRCLE_GRID["offset"], "--kz", CIRCLE_GRID["kz"],
                                  "--settle-tol", repr(SETTLE), "--workers", "2", "--save-runs", "--out", str(tmp_path))
    assert code == 0, err
    assert "4 cases: 4 ok, 0 failed; 4 run now" in stdout
    assert without_wall(csv_rows(tmp_path / "results.csv")) == without_wall(csv_rows(out / "results.csv"))
    # the saved run of case 2 is the one its row summarises
    saved = json.loads((tmp_path / "cases" / "2" / "summary.json").read_text())
    assert repr(saved["final_position_error_m"]) == csv_rows(out / "results.csv")[2]["final_position_error_m"]
    data = np.load(tmp_path / "cases" / "2" / "run.npz")
    assert data["position_error"][-1] == saved["final_position_error_m"]


#: The process that imported this module: a forked worker inherits it from the test process, a spawned one (a
#: fresh interpreter, which imports the module to unpickle a task) imports it itself. (Not the command line: a
#: worker may rename its process, e.g. with setproctitle installed.)
_IMPORTED_IN = os.getpid()


def _worker_facts():
    """In the thread that runs a case (a submitted task, under run_case_on_one_thread's limits): the sizes of the
    BLAS/OpenMP pools and whether this process was spawned (it imported this module itself)."""
    from threadpoolctl import threadpool_info, threadpool_limits

    with threadpool_limits(limits=1):  # what run_case_on_one_thread does around a case
        pools = sorted({(i["internal_api"], i["num_threads"]) for i in threadpool_info()})
    spawned = _IMPORTED_IN == os.getpid()
    return pools, spawned, {k: os.environ.get(k) for k in cluster.THREAD_ENV}


@pytest.mark.parametrize("method", ["fork", "spawn"])
def test_local_cluster_workers_start_as_asked_with_one_thread_per_pool(method):
    """Spawned workers get THREAD_ENV; forked ones (their parent's BLAS and OpenMP already loaded) are limited
    by threadpoolctl in the thread that runs the case: every pool loaded there (scipy's BLAS too) runs one thread."""
    with cluster.dask_client(workers=1, start_method=method) as client:
        client.submit(__import__, "scipy.linalg", pure=False).result()
        pools, spawned, env = client.submit(_worker_facts, pure=False).result()
    assert spawned == (method == "spawn")
    assert env == cluster.THREAD_ENV
    assert pools and all(n == 1 for _, n in pools), pools


def test_run_case_on_one_thread_is_run_case(tmp_path):
    """The function the workers execute: run_case's outcome (wall-time fields aside), under the limits."""
    argv = ["--duration", "0.2", "--offset", "0,0.3,0.1"]
    a, b = sweep_cases.run_case(argv), sweep_cases.run_case_on_one_thread(argv)
    assert a.error is None and b.error is None
    assert {k: v for k, v in a.summary.items() if k not in sweep_runner.WALL_TIME_FIELDS} == \
        {k: v for k, v in b.summary.items() if k not in sweep_runner.WALL_TIME_FIELDS}


def test_forked_and_spawned_workers_give_the_same_rows(serial, circle_cases, tmp_path):
    """The default local cluster forks its workers on Linux; spawned ones (fresh interpreters) give the same rows."""
    cases, (_, out) = circle_cases, serial
    for method in ("fork", "spawn"):
        res = sweep_runner.run_sweep(cases, tmp_path / method, workers=2, settle_tol_m=SETTLE, start_method=method)
        assert without_wall(csv_rows(res.paths["results"])) == without_wall(csv_rows(out / "results.csv"))
    with pytest.raises(errors.SweepError, match="unknown worker start method 'thread'") as info:
        sweep_runner.run_sweep(cases, tmp_path / "bad", workers=2, start_method="thread")
    assert (info.value.option, info.value.value) == ("start_method", "thread")


@pytest.fixture
def loopback_cluster(tmp_path):
    """`dask scheduler` and one `dask worker` (1 process, 1 thread) on 127.0.0.1, torn down after the test."""
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs = []
    logs = [open(tmp_path / name, "w") for name in ("scheduler.log", "worker.log")]
    commands = [[str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
                [str(BIN / "dask"), "worker", address, "--nworkers", "1", "--nthreads", "1", "--no-dashboard",
                 "--local-directory", str(tmp_path / "worker")]]
    try:
        for cmd, log in zip(commands, logs):
            procs.append(subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, cwd=tmp_path,
                                          start_new_session=True))
        yield address
    finally:
        for proc in reversed(procs):
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGTERM)
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
        for log in logs:
            log.close()


def test_loopback_cluster_gives_the_serial_rows(serial, loopback_cluster, tmp_path):
    _, out = serial
    code, stdout, err = sweep_cli(*CIRCLE, "--offsets", CIRCLE_GRID["offset"], "--kz", CIRCLE_GRID["kz"],
                                  "--settle-tol", repr(SETTLE), "--scheduler", loopback_cluster,
                                  "--connect-timeout", "30", "--out", str(tmp_path / "o"))
    assert code == 0, err
    assert without_wall(csv_rows(tmp_path / "o" / "results.csv")) == without_wall(csv_rows(out / "results.csv"))
    from distributed import Client

    with Client(loopback_cluster, timeout=30) as client:
        envs = list(client.run(lambda: {k: os.environ.get(k) for k in cluster.THREAD_ENV}).values())
    assert envs == [cluster.THREAD_ENV]  # `dask worker`'s nanny pins the threads too


def test_unreachable_scheduler_is_named(tmp_path):
    address = f"tcp://127.0.0.1:{free_port()}"  # closed: nothing listens there
    code, _, err = sweep_cli(*CIRCLE, "--offsets", "0,0,0", "--kz", "1", "--scheduler", address,
                             "--connect-timeout", "2", "--out", str(tmp_path / "o"))
    assert code == 2
    assert f"cannot reach the Dask scheduler at {address} within 2 s" in err and "Traceback" not in err
    assert not (tmp_path / "o" / "sweep.json").exists()


# ------------------------------------------------------------------------------------------ atomic rows, resume


def test_resume_runs_only_the_missing_cases(serial, circle_cases, tmp_path):
    _, out = serial
    d = tmp_path / "sweep"
    shutil.copytree(out, d)
    lines = (d / "results.csv").read_text().splitlines(keepends=True)
    # keep cases 0 and 2, and half of case 3's line: what an interrupted writer could have left
    (d / "results.csv").write_text(lines[0] + lines[1] + lines[3] + lines[4][: len(lines[4]) // 2])
    res = sweep_runner.run_sweep(circle_cases, d, workers=0, resume=True, settle_tol_m=SETTLE)
    assert sorted(res.ran) == [1, 3] and res.resumed == [0, 2]
    assert without_wall(csv_rows(d / "results.csv")) == without_wall(csv_rows(out / "results.csv"))
    with open(d / "results.csv", newline="") as fh:  # the file itself in case order, not completion order
        assert [r["case"] for r in csv.DictReader(fh)] == ["0", "1", "2", "3"]
    # and a resume of a complete sweep runs nothing
    again = sweep_runner.run_sweep(circle_cases, d, workers=0, resume=True, settle_tol_m=SETTLE)
    assert again.ran == [] and again.resumed == [0, 1, 2, 3]


def test_directory_of_a_sweep_is_refused_unless_resume_with_the_same_cases(serial, tmp_path):
    _, out = serial
    d = tmp_path / "sweep"
    shutil.copytree(out, d)
    before = (d / "results.csv").read_bytes()
    same = ["--offsets", CIRCLE_GRID["offset"], "--kz", CIRCLE_GRID["kz"], "--settle-tol", repr(SETTLE)]
    other = ["--offsets", CIRCLE_GRID["offset"], "--kz", "10,6", "--settle-tol", repr(SETTLE)]
    code, _, err = sweep_cli(*CIRCLE, *same, "--workers", "0", "--out", str(d))
    assert code == 2 and "already holds this sweep (4 of 4 cases done)" in err and "--resume" in err
    for extra in ([], ["--resume"]):
        code, _, err = sweep_cli(*CIRCLE, *other, *extra, "--workers", "0", "--out", str(d))
        assert code == 2 and "holds the results of a different sweep" in err
    code, _, err = sweep_cli(*CIRCLE, *same[:4], "--resume", "--workers", "0", "--out", str(d))  # other tolerance
    assert code == 2 and "different sweep" in err
    assert (d / "results.csv").read_bytes() == before
    (d / "sweep.json").unlink()
    code, _, err = sweep_cli(*CIRCLE, *same, "--resume", "--workers", "0", "--out", str(d))
    assert code == 2 and "no sweep.json" in err


def test_killed_sweep_keeps_finished_rows_and_resume_completes_it(tmp_path):
    """SIGKILL a sweep (serial, in its own process) once a row is written; the rows kept are complete."""
    out = tmp_path / "o"
    argv = ["sweep", "--robot", "diffdrive", "--duration", "2", "--offsets", "0,0.5,0.3;0,-0.5,0;0.3,0,0",
            "--kz", "10,5", "--workers", "0", "--quiet", "--out", str(out)]
    proc = subprocess.Popen([sys.executable, "-c", CLI, *argv], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 120  # a bound on the wait, not an assertion
        while time.monotonic() < deadline and proc.poll() is None:
            if (out / "results.csv").exists() and len(csv_rows(out / "results.csv")) >= 1:
                break
            time.sleep(0.005)
    finally:
        proc.kill()
        proc.communicate()
    kept = csv_rows(out / "results.csv")
    assert 1 <= len(kept) < 6 and all(r["status"] == "ok" for r in kept.values())
    cases = sweep_cases.cross_product(["--robot", "diffdrive", "--duration", "2"],
                             sweep_cases.parse_grid({"offset": "0,0.5,0.3;0,-0.5,0;0.3,0,0", "kz": "10,5"}))
    res = sweep_runner.run_sweep(cases, out, workers=0, resume=True)
    assert sorted(res.ran) == sorted(set(range(6)) - set(kept)) and res.resumed == sorted(kept)
    final = csv_rows(out / "results.csv")
    assert sorted(final) == list(range(6))
    assert without_wall({i: final[i] for i in kept}) == without_wall(kept)


# ------------------------------------------------------------------------------------------ summary.png


def _rows(cases, value, drop=(), errors=(), never=()):
    rows = {}
    for c in cases:
        if c.index in drop:
            continue
        status = "error" if c.index in errors else "ok"
        v = "" if c.index in never or status == "error" else repr(value(c))
        rows[c.index] = {"status": status, "final_position_error_m": v, "settling_time_s": v}
    return rows


def test_grid_of_two_parameters():
    cases = sweep_cases.cross_product([], sweep_cases.parse_grid({"offset": "0,0,0;1,0,0", "kz": "1,2,4"}))
    rows = _rows(cases, lambda c: 100 * c.values["offset"][0] + c.values["kz"][0], drop={5}, errors={1}, never={3})
    g = sweep_figure.sweep_grid(cases, rows, "final_position_error_m")
    assert (g.row_name, g.col_name) == ("offset", "kz")
    assert g.row_labels == ["0.0,0.0,0.0", "1.0,0.0,0.0"] and g.col_labels == ["1.0", "2.0", "4.0"]
    expected = np.array([[1.0, np.nan, 4.0], [np.nan, 102.0, np.nan]])
    np.testing.assert_array_equal(g.values, expected)
    assert g.notes.tolist() == [["", "error", ""], ["never", "", "missing"]]
    assert g.row_values is None  # offsets are vectors: categorical rows


def test_grid_of_one_and_of_three_parameters():
    cases = sweep_cases.cross_product([], sweep_cases.parse_grid({"offset": "0,0,0", "kz": "1,2,4"}))
    g = sweep_figure.sweep_grid(cases, _rows(cases, lambda c: c.values["kz"][0] ** 2), "settling_time_s")
    assert g.row_name == "kz" and g.values.shape == (3, 1)
    np.testing.assert_array_equal(g.row_values, [1.0, 2.0, 4.0])
    np.testing.assert_array_equal(g.values[:, 0], [1.0, 4.0, 16.0])
    cases = sweep_cases.cross_product([], sweep_cases.parse_grid({"offset": "0,0,0;1,0,0", "kz": "1,2",
                                                                  "friction": "0.5,0.8,1"}))
    g = sweep_figure.sweep_grid(cases, _rows(cases, lambda c: c.index), "settling_time_s")
    assert g.values.shape == (2, 6) and g.col_name == "kz, friction" and g.col_labels[1] == "kz=1.0, friction=0.8"
    np.testing.assert_array_equal(g.values.ravel(), np.arange(12.0))  # cross product order = row-major grid


def _png_size(path: Path) -> tuple[int, int]:
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n" and head[12:16] == b"IHDR"
    return struct.unpack(">II", head[16:24])


def test_summary_png_heat_map_for_two_parameters(serial):
    res, out = serial
    w, h = _png_size(out / "summary.png")
    assert w >= 600 and h >= 300 and (out / "summary.png").stat().st_size > 10_000
    fig = sweep_figure.summary_figure(res.cases, res.rows)
    image = fig.axes[0].images[0].get_array()  # the heat map shows the grid's values
    rows = csv_rows(out / "results.csv")
    expected = [[float(rows[0]["final_position_error_m"]), float(rows[1]["final_position_error_m"])],
                [float(rows[2]["final_position_error_m"]), float(rows[3]["final_position_error_m"])]]
    np.testing.assert_array_equal(image, expected)
    settle = [ax for ax in fig.axes if ax.images][1].images[0].get_array()
    assert settle.mask.tolist() == [[True, True], [False, False]]  # (0, 0.5, 0.3) never settles
    import matplotlib.pyplot as plt

    plt.close(fig)


def test_summary_png_lines_for_one_parameter(tmp_path):
    cases = sweep_cases.cross_product([], sweep_cases.parse_grid({"offset": "0,0,0", "kz": "1,2,4"}))
    rows = _rows(cases, lambda c: 1.0 / c.values["kz"][0], errors={1})
    path = sweep_figure.write_summary_png(cases, rows, tmp_path / "s.png")
    w, h = _png_size(path)
    assert w >= 600 and h >= 300
    fig = sweep_figure.summary_figure(cases, rows)
    line = fig.axes[0].lines[0]
    np.testing.assert_array_equal(line.get_xdata(), [1.0, 2.0, 4.0])
    np.testing.assert_array_equal(line.get_ydata(), [1.0, np.nan, 0.25])
    assert not fig.axes[0].images
    import matplotlib.pyplot as plt

    plt.close(fig)


def test_a_sweep_without_dask_names_the_pip_install(tmp_path, monkeypatch):
    """Dask missing (its import fails): a clear error with the extra to install, before anything runs."""
    import builtins

    from nonholo_pin.errors import MissingExtraError
    from nonholo_pin.sim.cluster import dask_client

    real_import = builtins.__import__

    def no_dask(name, *args, **kw):
        if name.split(".")[0] in ("dask", "distributed"):
            raise ImportError(f"No module named {name!r}")
        return real_import(name, *args, **kw)

    monkeypatch.setattr(builtins, "__import__", no_dask)
    with pytest.raises(MissingExtraError, match=r'pip install "nonholo_pin\[sweep\]"') as info:
        with dask_client(1):
            pass
    assert info.value.extra == "sweep" and info.value.fix == 'pip install "nonholo_pin[sweep]"'


def test_resume_reads_only_rows_that_were_written_whole(tmp_path):
    """results.csv as a stopped sweep can leave it: a whole row (status ok, an empty error cell), a row cut before
    its error cell, and a row whose status is neither ok nor error; only the whole one counts as done, the two
    others run again."""
    path = tmp_path / "results.csv"
    path.write_text("case,kz,settling_time_s,status,error\n"
                    "0,10.0,1.5,ok,\n"
                    "1,5.0,2.0,ok\n"
                    "2,2.5,,running,\n", encoding="utf-8")
    done = sweep_runner.read_results(path, [{"kz": "10.0"}, {"kz": "5.0"}, {"kz": "2.5"}])
    assert list(done) == [0]
    assert done[0] == {"case": "0", "kz": "10.0", "settling_time_s": "1.5", "status": "ok", "error": ""}


def test_refusals_of_the_case_table_name_the_parameter_and_options():
    """A grid given to cross_product directly with a value twice names that parameter; every swept option that is
    also fixed in the base command is named (sorted, comma-separated); an argv track does not accept names its
    first unknown flag (without its "=value") and carries the rest as given."""
    with pytest.raises(errors.SweepError, match="--kz: a value given twice") as info:
        sweep_cases.cross_product([], {"offset": [(0.0, 0.0, 0.0)], "kz": [(1.0,), (1.0,)]})
    assert info.value.parameter == "kz"
    grid = sweep_cases.parse_grid({"offset": "0,0,0", "kz": "1,2", "friction": "0.3,0.8"})
    with pytest.raises(errors.SweepError, match="--friction, --kz is swept") as info:
        sweep_cases.cross_product(["--kz", "3", "--friction=0.5"], grid)
    assert info.value.option == "--friction, --kz"
    with pytest.raises(errors.SweepError, match="track does not accept --bogus=1 x") as info:
        sweep_cases.parse_case(["--robot", "diffdrive", "--bogus=1", "x"])
    assert (info.value.option, info.value.value) == ("--bogus", ["--bogus=1", "x"])


def test_worker_processes_fork_on_linux_and_spawn_elsewhere():
    """The local cluster's default start method (docs/sweeps.md): fork where the platform has it cheaply (Linux:
    the workers inherit the imports), spawn elsewhere."""
    from nonholo_pin.sim import cluster

    assert cluster.default_start_method() == ("fork" if sys.platform.startswith("linux") else "spawn")
    assert cluster.default_start_method() in cluster.WORKER_START_METHODS
