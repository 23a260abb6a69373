"""compare: every law converges on the shipped diffdrive circle, the row's numbers against the run's own series
computed another way, equal peak torque met (and reported when it is not), the files written by the CLI with the
scenario they ran, the force error only where a force reference exists, and bad input refused up front."""

from __future__ import annotations

import argparse
import csv
import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

import nonholo_pin as nh
from nonholo_pin.cli.compare import add_compare_parser
from nonholo_pin.cli.options import add_robot_options as _add_robot_options
from nonholo_pin.control.baselines import CONTROLLERS, make_controller
from nonholo_pin.sim.compare import (
    COLUMNS,
    EXTRA_COLUMNS,
    PEAK_SEARCH_RUNS,
    SETTLE_TOL_M,
    _scale_for_peak,
    run_comparison,
    smallest_torque_limit,
)


@pytest.fixture(scope="module")
def robot():
    return nh.load_robot("diffdrive")


@pytest.fixture(scope="module")
def circle(robot):
    """All three laws, the shipped circle from 0.5 m / 0.3 rad off at rest, 14 s, URDF torque limits."""
    return run_comparison(robot, nh.Circle(), duration=14.0, timing_samples=20)


def test_every_law_converges_on_the_shipped_circle(circle):
    rows = {r["controller"]: r for r in circle.rows}
    assert list(rows) == list(CONTROLLERS)
    for name, row in rows.items():
        assert row["status"] == "ok"
        assert row["final_position_error_m"] <= 2e-3, name  # 0.58 m at the start
        assert row["settling_time_s"] is not None and row["settling_time_s"] <= 12.0
        assert row["peak_torque_Nm"] <= 3.0 + 1e-12  # the URDF's 3 N m, clipped
        assert math.isfinite(row["step_cost_us"])


def test_step_cost_is_the_median_step_time_on_states_of_the_run(monkeypatch):
    """A clock the test owns (each read 1 us later than the one before, every fifth step 9 us): the cost is the
    median of (t_after - t_before) over the repeats, 1 us, and the law is stepped on the run's own recorded
    states (evenly spread indices, the first one first as a warm-up)."""
    from nonholo_pin.sim import compare

    reads = iter(np.cumsum([1e-6 if (k // 2) % 5 else 9e-6 for k in range(1000)]))
    monkeypatch.setattr(compare.time, "perf_counter", lambda: float(next(reads)))
    seen = []

    class Law:
        def step(self, t, q, v):
            seen.append(t)

    a = {"t": np.arange(101) * 0.01, "q": np.zeros((101, 3)), "v": np.zeros((101, 3))}
    cost = compare._step_cost_us(SimpleNamespace(controller=Law(), arrays=a), samples=5, repeat=3)
    assert seen == pytest.approx([0.0] + [0.0, 0.25, 0.5, 0.75, 1.0] * 3, abs=1e-15)
    assert cost == pytest.approx(1.0, rel=1e-9)


def test_row_numbers_against_the_series(circle):
    """Settling time: first instant after the last one above 1 cm, found by a reverse scan. Control effort: the
    torque is held over each step, so the integral is the left Riemann sum, which is numpy's trapezoid rule
    plus dt/2 (|tau_0|^2 - |tau_N|^2) (a 0.3 % correction here: the start's 3 N m torques)."""
    for row in circle.rows:
        s = circle.series[row["controller"]]
        t, err = s["t"], s["position_error"]
        k = len(err) - 1
        while err[k] <= SETTLE_TOL_M:
            k -= 1
        assert row["settling_time_s"] == pytest.approx(t[k + 1], abs=1e-12)
        f = np.sum(s["wheel_torque"] ** 2, axis=1)  # the diffdrive's only actuators
        dt = t[1] - t[0]
        assert row["control_effort_N2m2s"] == pytest.approx(float(np.trapezoid(f, t)) + 0.5 * dt * (f[0] - f[-1]),
                                                            rel=1e-12)
        assert row["final_position_error_m"] == pytest.approx(err[-1], abs=0)
        assert row["rms_position_error_m"] == pytest.approx(np.sqrt(np.mean(err**2)), rel=1e-12)


def test_equal_peak_torque_is_met(robot):
    """4 s (the peak is in the first second): every law's peak |tau| within 1 % of the target, the smallest of
    their unclipped peaks at equal bandwidth, and under the 3 N m limits none saturates."""
    c = run_comparison(robot, nh.Circle(), duration=4.0, equal="peak-torque", timing_samples=5)
    assert 1.0 < c.target_peak_torque_Nm < 3.0
    for row in c.rows:
        assert row["peak_torque_Nm"] == pytest.approx(c.target_peak_torque_Nm, rel=0.01)
        assert row["saturated_fraction"] == 0.0
    assert min(row["velocity_gain_scale"] for row in c.rows) < 1.0
    assert any(row["velocity_gain_scale"] == 1.0 for row in c.rows)  # the one that set the target


def _cli(argv):
    parser = argparse.ArgumentParser(prog="nonholo-pin")
    sub = parser.add_subparsers(dest="command", required=True)
    add_compare_parser(sub, _add_robot_options)
    args = parser.parse_args(argv)
    return args.func(args)


def test_cli_writes_the_table_the_markdown_the_json_and_the_figure(tmp_path):
    """The scenario in comparison.json and the .md header is the one given on the command line (the arguments are
    the oracle); the CSV keeps its public columns, the JSON rows hold the CSV's numbers; with no force reference the
    force error is an empty cell, "-" in the table, null in the JSON."""
    out = tmp_path / "cmp"
    assert _cli(["compare", "--robot", "diffdrive", "--reference", "sine", "--duration", "0.6", "--dt", "0.002",
                 "--offset=0,0.4,-0.2", "--quiet", "--controllers", "paper,kinematic-pid", "--control-rate", "100",
                 "--sensor-noise", "0.001,0,0.01", "--seed", "3", "--plant-mass-scale", "1.2", "--plant-com-shift",
                 "0.03,-0.01", "--friction", "0.6", "--out", str(out)]) == 0
    with (out / "comparison.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert tuple(rows[0]) == COLUMNS + EXTRA_COLUMNS
    assert [r["controller"] for r in rows] == ["paper", "kinematic-pid"]
    assert [r["max_force_error_N"] for r in rows] == ["", ""]
    doc = json.loads((out / "comparison.json").read_text())
    sc = doc["scenario"]
    assert sc["robot"].endswith("diffdrive.urdf") and sc["reference"] == "sine"
    assert sc["controllers"] == ["paper", "kinematic-pid"]
    assert (sc["duration_s"], sc["dt_s"], sc["offset"]) == (0.6, 0.002, [0.0, 0.4, -0.2])
    assert (sc["plant"], sc["friction"], sc["torque_limits"]) == ("kkt", 0.6, "urdf")
    assert (sc["plant_mass_scale"], sc["plant_com_shift_m"]) == (1.2, [0.03, -0.01])
    assert (sc["control_rate_hz"], sc["control_period_steps"]) == (100.0, 5)  # 500 Hz plant / 100 Hz law
    assert (sc["sensor_noise"], sc["seed"]) == ([0.001, 0.0, 0.01], 3)
    assert (sc["equal"], sc["target_peak_torque_Nm"], sc["force_reference"]) == ("bandwidth", None, False)
    assert doc["columns"] == list(COLUMNS + EXTRA_COLUMNS)
    for row, cells in zip(doc["rows"], rows):
        assert row["max_force_error_N"] is None
        assert row["controller"] == cells["controller"] and row["status"] == cells["status"] == "ok"
        for key in ("final_position_error_m", "rms_position_error_m", "peak_torque_Nm", "control_effort_N2m2s"):
            assert row[key] == pytest.approx(float(cells[key]), rel=1e-15)
    md = (out / "comparison.md").read_text()
    for line in ("- reference: sine", "- duration_s: 0.6", "- dt_s: 0.002", "- offset: 0, 0.4, -0.2",
                 "- plant: kkt", "- friction: 0.6", "- plant_mass_scale: 1.2", "- plant_com_shift_m: 0.03, -0.01",
                 "- control_rate_hz: 100", "- sensor_noise: 0.001, 0, 0.01", "- seed: 3", "- equal: bandwidth",
                 "- target_peak_torque_Nm: -"):
        assert line + "\n" in md, line
    table = [ln for ln in md.splitlines() if ln.startswith("| paper |") or ln.startswith("| kinematic-pid |")]
    assert len(table) == 2
    force_col = 1 + list(COLUMNS).index("max_force_error_N")
    assert [ln.split("|")[force_col].strip() for ln in table] == ["-", "-"]
    import matplotlib.image

    assert matplotlib.image.imread(out / "comparison.png").shape[2] in (3, 4)


def test_force_error_only_with_a_force_reference(robot):
    """With a force reference lambda_d the column is max |lambda - lambda_d| over the last quarter, recomputed here
    from a separate run_tracking run of the same law (deterministic: same numbers); without one it is None."""
    lam_d = np.array([0.5, -1.0, 0.5])  # N, one per constraint row of the diffdrive (m = 3)
    ref = nh.Circle()
    rows = run_comparison(robot, ref, ["paper", "kinematic-pid"], duration=0.4, timing_samples=3,
                          force_reference=lambda t: lam_d).rows
    for row in rows:
        a = nh.run_tracking(robot, ref,
                            make_controller(row["controller"],
                                            nh.MotionForceController(robot, ref, force_reference=lambda t: lam_d,
                                                                     torque_limits="urdf")),
                            duration=0.4).arrays
        n = len(a["t"])
        last = slice(int(0.75 * (n - 1)), n)
        expect = np.abs(a["lam"][last] - lam_d).max()
        assert expect > 0.1  # a number that could be told from an empty cell
        assert row["max_force_error_N"] == pytest.approx(expect, rel=1e-12)
    plain = run_comparison(robot, ref, ["kinematic-pid"], duration=0.4, timing_samples=3).rows[0]
    assert plain["max_force_error_N"] is None and plain["status"] == "ok"


def test_equal_peak_torque_not_met_is_reported(robot):
    """0.01 N m on the circle: the paper's law cannot go that low at any gain (its peak keeps the reference's own
    torque), kinematic-pid can. The row that misses says so with its peak, and still holds its numbers."""
    c = run_comparison(robot, nh.Circle(), ["paper", "kinematic-pid"], duration=0.5, equal="peak-torque",
                       peak_torque=0.01, timing_samples=3)
    assert c.target_peak_torque_Nm == 0.01
    paper, pid = c.rows
    assert abs(paper["peak_torque_Nm"] / 0.01 - 1.0) > 0.01
    assert paper["status"] == f"target not met (peak {paper['peak_torque_Nm']:.3g} N m)"
    assert math.isfinite(paper["final_position_error_m"]) and paper["control_effort_N2m2s"] > 0
    assert pid["peak_torque_Nm"] == pytest.approx(0.01, rel=0.01) and pid["status"] == "ok"
    assert c.scenario["target_peak_torque_Nm"] == 0.01 and c.scenario["equal"] == "peak-torque"


def test_default_peak_target_is_capped_at_the_limit(robot):
    """A 1 N m limit below every law's unclipped peak at equal bandwidth (three runs without limits here): the
    default target is the limit, and every law, slowed to it, meets it under the clip."""
    ref = nh.Circle()
    peaks = [nh.run_tracking(robot, ref, make_controller(n, nh.MotionForceController(robot, ref, torque_limits=None)),
                             duration=0.5).summary["peak_torque_Nm"]
             for n in CONTROLLERS]
    assert min(peaks) > 1.0
    c = run_comparison(robot, ref, duration=0.5, equal="peak-torque", torque_limits=1.0, timing_samples=2)
    assert c.target_peak_torque_Nm == 1.0
    for row in c.rows:
        assert row["status"] == "ok" and 0.99 <= row["peak_torque_Nm"] <= 1.0 + 1e-12


def test_peak_search_on_closed_form_peaks():
    """The secant on peak(s) = 2 s^1.5 (+ a floor): reaches 1 % of a reachable target; for an unreachable one
    (below the floor) stops within PEAK_SEARCH_RUNS runs and returns its iterate nearest the target."""
    calls = []

    def power(s):
        calls.append(s)
        return 2.0 * s**1.5

    s, p = _scale_for_peak(power, 0.7)
    assert p == pytest.approx(0.7, rel=0.01) and s == pytest.approx((0.35) ** (1 / 1.5), rel=0.01)
    calls.clear()

    def floored(s):
        calls.append(s)
        return 0.24 + 2.0 * s**1.5

    s, p = _scale_for_peak(floored, 0.01, (1.0, floored(1.0)))
    tried = list(calls)
    assert len(tried) <= PEAK_SEARCH_RUNS
    assert p == min(0.24 + 2.0 * x**1.5 for x in tried) and s > 0  # the nearest of the tried (all above the target)
    assert p >= 0.24 and p / 0.01 - 1.0 > 0.01  # the caller reports it as not met


@pytest.mark.parametrize("kwargs,error,what", [
    (dict(equal="peak-torque", peak_torque=100.0), nh.SimulationError, "above the torque limit 3 N m"),
    (dict(equal="peak-torque", peak_torque=2.0, torque_limits=1.5), nh.SimulationError, "give at most 1.5 N m"),
    (dict(equal="peak-torque", peak_torque=0.0), nh.NonholoError, "positive"),
    (dict(equal="peak-torque", peak_torque=-1.0), nh.NonholoError, "positive"),
    (dict(equal="peak-torque", peak_torque=math.nan), nh.NonholoError, "positive"),
    (dict(peak_torque=1.0), nh.NonholoError, "only used with equal='peak-torque'"),
])
def test_bad_peak_targets_are_refused_before_running(robot, kwargs, error, what):
    ran = []
    with pytest.raises(error, match=what):
        run_comparison(robot, nh.Circle(), duration=0.2, progress=ran.append, **kwargs)
    assert ran == []


def test_smallest_torque_limit_against_the_urdf(robot):
    """The URDF's effort limits read here with yourdfpy's joint map (the wheels' 3 N m), a number, and none."""
    efforts = {n: j.limit.effort for n, j in robot.urdf.joint_map.items() if j.type in ("revolute", "continuous")}
    bound, joint = smallest_torque_limit(robot)
    assert bound == min(efforts.values()) and efforts[joint] == bound
    assert smallest_torque_limit(robot, 1.5)[0] == 1.5
    assert smallest_torque_limit(robot, "none") == (math.inf, None)
    run_comparison(robot, nh.Circle(), ["kinematic-pid"], duration=0.2, equal="peak-torque", peak_torque=100.0,
                   torque_limits="none", timing_samples=2)  # no limit: any positive target is allowed


@pytest.mark.parametrize("argv,what", [
    (["--peak-torque", "1"], "only used with equal='peak-torque'"),
    (["--equal", "peak-torque", "--peak-torque", "100"], "above the torque limit"),
    (["--equal", "peak-torque", "--peak-torque", "0"], "positive"),
])
def test_cli_refuses_bad_peak_targets_with_status_2(tmp_path, capsys, argv, what):
    from nonholo_pin.cli import main

    assert main(["compare", "--duration", "0.2", "--quiet", "--out", str(tmp_path / "cmp")] + argv) == 2
    assert what in capsys.readouterr().err
    assert not (tmp_path / "cmp").exists()


@pytest.mark.parametrize("argv,what", [
    (["--controllers", "paper,lqr"], "known controllers: paper, fierro-lewis, kinematic-pid"),
    (["--control-rate", "300"], "does not divide"),
    (["--control-rate", "5000"], "above"),
    (["--plant-mass-scale", "0"], "positive"),
    (["--sensor-noise=-0.01,0,0"], "negative"),
])
def test_cli_refuses_bad_input_before_running(tmp_path, argv, what):
    with pytest.raises(nh.NonholoError, match=what):
        _cli(["compare", "--duration", "1", "--quiet", "--out", str(tmp_path)] + argv)
    assert not (tmp_path / "comparison.csv").exists()


def test_car_like_baselines_are_refused(robot):
    car = nh.load_robot("carlike")
    ref = nh.SinePath(transform=car.vehicle.transform("car-x-aligned"))
    with pytest.raises(nh.VehicleError):
        run_comparison(car, ref, ["paper", "fierro-lewis"], duration=0.5)
    rows = run_comparison(car, ref, ["paper"], duration=0.5, timing_samples=3).rows
    assert rows[0]["status"] == "ok"


def test_tracking_errors_against_the_runs_own_and_a_held_law(robot):
    """Nominal: the reference evaluated at every t gives the run's own position and heading errors (1e-12). A law
    at 50 Hz holds its logged x_d for 20 steps, but the run's errors are taken against the reference at the plant's
    instants too: both agree at every step, and the held x_d lags the reference in between."""
    from nonholo_pin.sim.compare import tracking_errors
    from nonholo_pin.sim.scenario import run_tracking

    ref = nh.Circle()
    a = run_tracking(robot, ref, duration=1.0).arrays
    pos, head = tracking_errors(ref, a["t"], a["pose"])
    assert pos == pytest.approx(a["position_error"], abs=1e-12)
    assert head == pytest.approx(a["heading_error"], abs=1e-12)
    held = run_tracking(robot, ref, duration=1.0, faults=nh.Faults(control_rate_hz=50.0)).arrays
    pos, _ = tracking_errors(ref, held["t"], held["pose"])
    assert pos == pytest.approx(held["position_error"], abs=1e-12)
    lag = np.hypot(*(ref.pose(held["x_d"].T)[:, :2] - held["pose_d"][:, :2]).T)
    assert lag[::20].max() < 1e-12 and lag.max() > 9e-3  # 19 ms of a 0.5 m/s reference


def test_an_output_directory_that_cannot_be_written_is_refused_before_the_runs(tmp_path, capsys):
    from nonholo_pin.cli import main

    blocker = tmp_path / "a_file"
    blocker.write_text("")
    assert main(["compare", "--duration", "0.2", "--out", str(blocker / "sub")]) == 2  # not quiet: runs would say so
    err = capsys.readouterr().err
    assert f"{blocker} is a file" in err and "nonholo-pin compare: paper" not in err
