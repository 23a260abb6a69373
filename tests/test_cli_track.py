"""`nonholo-pin track`: outputs, summary, bad input (message, non-zero exit, no traceback, no files)."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


def run_cli(*args, timeout=300):
    return subprocess.run([sys.executable, "-m", "nonholo_pin", *args], capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("track") / "out"
    res = run_cli("track", "--duration", "3", "--out", str(out))
    return res, out


def test_track_writes_arrays_and_summary(short_run):
    res, out = short_run
    assert res.returncode == 0, res.stderr
    assert "final position error" in res.stdout and "realtime factor" in res.stdout
    data = np.load(out / "run.npz")
    N = 3001
    shapes = {"t": (N,), "q": (N, 8), "v": (N, 5), "tau": (N, 2), "generalized_force": (N, 5), "lam": (N, 3),
              "lam_d": (N, 3), "x": (N, 3), "x_d": (N, 3), "y": (N, 3), "z": (N, 2), "constraint_violation": (N,)}
    for key, shape in shapes.items():
        assert data[key].shape == shape, key
    assert data["t"][-1] == pytest.approx(3.0)
    # generalized force = B tau: the two wheel torques sit at the wheels' velocity indices (3, 4)
    gf = np.zeros((N, 5))
    gf[:, 3:5] = data["tau"]
    assert np.array_equal(data["generalized_force"], gf)
    summary = json.loads((out / "summary.json").read_text())
    for key in ("final_position_error_m", "final_heading_error_rad", "rms_position_error_m", "max_force_error_N",
                "max_constraint_violation", "peak_torque_Nm", "wall_time_s", "realtime_factor"):
        assert isinstance(summary[key], float), key
    assert summary["final_position_error_m"] == pytest.approx(
        np.hypot(*(data["pose"][-1, :2] - data["pose_d"][-1, :2])), rel=1e-12)
    assert summary["peak_torque_Nm"] == pytest.approx(np.abs(data["tau"]).max())
    assert not list(out.glob(".*.tmp"))


def test_console_script_behaves_like_python_m(tmp_path):
    exe = Path(sys.executable).with_name("nonholo-pin")
    exe = str(exe) if exe.exists() else shutil.which("nonholo-pin")
    if exe is None:
        pytest.skip("console script not installed (source checkout without pip install)")
    res = subprocess.run([exe, "info", "diffdrive"], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0 and res.stdout == run_cli("info", "diffdrive").stdout


@pytest.mark.parametrize(
    "args,message",
    [
        (["--poles", "1.0", "-1.0"], "not Hurwitz"),
        (["--speed", "0"], "circle speed must be a positive number, got 0.0 (u1d = speed / radius must stay away"),
        (["--reference", "sine", "--speed", "0"], "violates Assumption 1 at t = 0 s"),
        (["--reference", "sine", "--offset", "0,0,1.5"], "singularity"),
        (["--offset", "nan,0,0"], "not finite"),
        (["--dt", "0"], "time step dt must be a positive"),
        (["--duration=-1"], "duration must be a positive"),
    ],
    ids=["non-hurwitz", "circle-speed", "assumption-1", "x-aligned-singularity", "nan-state", "dt", "duration"],
)
def test_bad_input_exits_nonzero_with_message_and_no_files(tmp_path, args, message):
    out = tmp_path / "out"
    res = run_cli("track", "--duration", "2", "--out", str(out), *args)
    assert res.returncode == 2, res.stdout + res.stderr
    assert message in res.stderr
    assert "Traceback" not in res.stderr
    assert not out.exists()


def test_example_script_runs():
    res = subprocess.run([sys.executable, str(ROOT / "examples" / "track_circle.py"), "10"],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    err = float(res.stdout.split("position error")[1].split()[0])
    assert err < 0.02  # from 0.58 m at t = 0 (about 5e-3 m at 10 s)


@pytest.mark.parametrize("script,duration,expect", [
    ("car_from_geometry.py", "5", "vehicle: carlike"),
    ("limits_and_tuning.py", "8", "tuned    scale"),
])
def test_the_other_examples_run(script, duration, expect):
    res = subprocess.run([sys.executable, str(ROOT / "examples" / script), duration], capture_output=True, text=True,
                         timeout=600)
    assert res.returncode == 0, res.stderr
    assert expect in res.stdout and "Traceback" not in res.stderr


def test_info_shows_vehicle_class_and_chained_dimension():
    out = run_cli("info", "carlike")
    assert out.returncode == 0, out.stderr
    assert "vehicle    carlike, chained dimension n = 4" in out.stdout and "wheelbase 0.5000 m" in out.stdout
    assert "constraint rank m = 5" in out.stdout and "n - m = 2" in out.stdout
    out = run_cli("info", "diffdrive")
    assert "vehicle    diffdrive, chained dimension n = 3" in out.stdout


def test_track_carlike_runs(tmp_path):
    res = run_cli("track", "--robot", "carlike", "--duration", "2", "--out", str(tmp_path / "car"))
    assert res.returncode == 0, res.stderr
    summary = json.loads((tmp_path / "car" / "summary.json").read_text())
    assert summary["vehicle"] == "carlike" and summary["chained_dim"] == 4
    assert summary["force_case"] == "least-squares"
    assert summary["actuators"] == ["wheel_left_joint", "wheel_right_joint", "steering_joint"]


def test_track_a_custom_car_urdf_with_explicit_options(tmp_path):
    res = run_cli("track", "--robot", str(ROOT / "urdf" / "carlike.urdf"), "--vehicle", "carlike",
                  "--wheels", "wheel_left_joint,wheel_right_joint,front_wheel_joint", "--steering", "steering_joint",
                  "--reference", "sine", "--duration", "1", "--out", str(tmp_path / "car"))
    assert res.returncode == 0, res.stderr
    assert json.loads((tmp_path / "car" / "summary.json").read_text())["chained_dim"] == 4


@pytest.mark.parametrize(
    "args,message",
    [
        (["--robot", "tiago", "--vehicle", "carlike"],
         "cannot form a carlike: a carlike needs exactly one steered wheel, found 0"),
        (["--robot", "carlike", "--steering", "no_such_joint"], "steering joint 'no_such_joint' not found"),
        (["--robot", "carlike", "--reference", "circle"], "References that fit a carlike: sine"),
        (["--robot", "carlike", "--vehicle", "diffdrive", "--wheels", "wheel_left_joint,front_wheel_joint"],
         "cannot form a diffdrive: a diffdrive needs exactly two wheels on the base (a coaxial pair),"
         " found 1"),
        (["--robot", "diffdrive", "--vehicle", "carlike", "--wheels",
          "wheel_left_joint,wheel_right_joint,caster_joint"],
         "wheel joint 'caster_joint'"),
    ],
    ids=["tiago-as-car", "missing-steering", "car-circle", "diffdrive-from-car-wheels", "fixed-joint-wheel"],
)
def test_bad_vehicle_combinations_are_refused(tmp_path, args, message):
    out = tmp_path / "out"
    res = run_cli("track", "--duration", "1", "--out", str(out), *args)
    assert res.returncode == 2, res.stdout + res.stderr
    assert message in res.stderr and "Traceback" not in res.stderr
    assert not out.exists()


RENAMES = {"wheel_left": "rl_spin", "wheel_right": "rr_spin", "front_wheel": "fork_spin", "steering": "fork_yaw",
           "base_link": "chassis"}


@pytest.mark.parametrize("name,vehicle,n", [("carlike", "carlike", 4), ("diffdrive", "diffdrive", 3)])
def test_track_a_users_urdf_with_nothing_named(tmp_path, name, vehicle, n):
    """A URDF the library has never seen (every joint and link renamed): wheels, steering and the vehicle
    class come from the geometry, with no --wheels/--steering/--vehicle."""
    text = (ROOT / "urdf" / f"{name}.urdf").read_text()
    for old, new in RENAMES.items():
        text = text.replace(old, new)
    assert "wheel_left" not in text and "steering_joint" not in text
    path = tmp_path / f"my_{name}.urdf"
    path.write_text(text)
    res = run_cli("track", "--robot", str(path), "--duration", "1", "--out", str(tmp_path / "run"), "--quiet")
    assert res.returncode == 0, res.stderr
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["vehicle"] == vehicle and summary["chained_dim"] == n
    assert set(summary["actuators"]) >= {"rl_spin_joint", "rr_spin_joint"}
    info = run_cli("info", str(path))
    assert info.returncode == 0, info.stderr
    assert f"vehicle    {vehicle}" in info.stdout and "class      " in info.stdout
    assert "fixed    rl_spin_joint" in info.stdout
    if vehicle == "carlike":
        assert "steered  fork_spin_joint" in info.stdout and "fork_yaw_joint" in info.stdout
        assert "not diffdrive: a diffdrive has no steered wheel, but 1 was found (fork_spin_joint)" in info.stdout
