"""compare: every law converges on the shipped diffdrive circle, the row's numbers against the run's own series
computed another way, equal peak torque met, the files written by the CLI, and bad input refused up front."""

from __future__ import annotations

import argparse
import csv

import numpy as np
import pytest

import nonholo_pin as nh
from nonholo_pin.cli import _add_robot_options
from nonholo_pin.cli.compare import add_compare_parser
from nonholo_pin.control.baselines import CONTROLLERS
from nonholo_pin.sim.compare import COLUMNS, EXTRA_COLUMNS, SETTLE_TOL_M, run_comparison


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
        assert row["step_cost_us"] > 0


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


def test_cli_writes_the_table_the_markdown_and_the_figure(tmp_path):
    out = tmp_path / "cmp"
    assert _cli(["compare", "--robot", "diffdrive", "--reference", "sine", "--duration", "1", "--quiet",
                 "--controllers", "paper,kinematic-pid", "--control-rate", "200", "--sensor-noise", "0.001,0,0",
                 "--plant-mass-scale", "1.2", "--out", str(out)]) == 0
    with (out / "comparison.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert tuple(rows[0]) == COLUMNS + EXTRA_COLUMNS
    assert [r["controller"] for r in rows] == ["paper", "kinematic-pid"]
    md = (out / "comparison.md").read_text()
    assert "| paper |" in md and "| kinematic-pid |" in md
    import matplotlib.image

    assert matplotlib.image.imread(out / "comparison.png").shape[2] in (3, 4)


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
    from nonholo_pin.scenario import run_tracking
    from nonholo_pin.sim.compare import tracking_errors

    ref = nh.Circle()
    a = run_tracking(robot, ref, duration=1.0).arrays
    pos, head = tracking_errors(ref, a["t"], a["pose"])
    assert pos == pytest.approx(a["position_error"], abs=1e-12)
    assert head == pytest.approx(a["heading_error"], abs=1e-12)
    held = run_tracking(robot, ref, duration=1.0, control_rate_hz=50.0).arrays
    pos, _ = tracking_errors(ref, held["t"], held["pose"])
    assert pos == pytest.approx(held["position_error"], abs=1e-12)
    lag = np.hypot(*(ref.pose(held["x_d"].T)[:, :2] - held["pose_d"][:, :2]).T)
    assert lag[::20].max() < 1e-12 and lag.max() > 9e-3  # 19 ms of a 0.5 m/s reference
