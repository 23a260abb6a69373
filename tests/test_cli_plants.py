"""``nonholo-pin track --plant``: the same controller and outputs on the ideal and on the MuJoCo plant.

What is checked here is the glue (options, summary fields, files, terminal); the MuJoCo plant's own
physics is checked in test_mujoco_plant.py.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from nonholo_pin.cli import main
from nonholo_pin.errors import NonholoError

mujoco = pytest.importorskip("mujoco")


def _track(tmp_path, *extra, plots=False):
    out = tmp_path / "run"
    argv = ["track", "--duration", "3", "--quiet", "--out", str(out), *extra]
    if plots:
        argv += ["--plots", str(tmp_path / "plots")]
    return main(argv), out


def test_mujoco_run_writes_the_same_files_and_its_contact_fields(tmp_path):
    rc, out = _track(tmp_path, "--plant", "mujoco", "--friction", "1.0", plots=True)
    assert rc == 0
    s = json.loads((out / "summary.json").read_text())
    a = np.load(out / "run.npz")
    assert s["plant"] == "mujoco" and s["controller"] == "paper"
    # the summary's contact fields recomputed from the saved arrays (second half, rms over rows and time)
    half = a["t"] >= 0.5 * a["t"][-1]
    err = a["lam_controller"][half] - a["contact_force"][half]
    assert s["contact_force_rms_error_N"] == pytest.approx(np.sqrt(np.mean(err**2)), rel=1e-9)
    slip = np.linalg.norm(a["wheel_slip"], axis=-1).max()
    assert s["max_slip_m_per_s"] == pytest.approx(slip, rel=1e-9)
    assert s["slip_detected"] is False and s["max_slip_m_per_s"] < 1e-3
    assert s["max_stray_contact_force_N"] == 0.0  # only the wheels and the caster touch the ground
    assert a["measured_normal_force"].shape == a["normal_force"].shape
    assert (tmp_path / "plots" / "contact_forces.png").stat().st_size > 10_000
    # mid-transient, the friction plant follows the ideal one (the soft contact's creep is sub-millimetre)
    rc, out_kkt = _track(tmp_path / "kkt")
    pose_kkt = np.load(out_kkt / "run.npz")["pose"]
    assert np.abs(a["pose"][:, :2] - pose_kkt[:, :2]).max() < 5e-3


def test_mujoco_run_replays_like_any_run(tmp_path):
    """--html on a MuJoCo run: the same standalone replay (the robot's state is in the model's q)."""
    html = tmp_path / "replay.html"
    rc, out = _track(tmp_path, "--plant", "mujoco", "--duration", "0.5", "--html", str(html))
    text = html.read_text()
    assert rc == 0 and html.stat().st_size > 100_000
    assert "<html" in text.lower() and "meshcat" in text.lower()


def test_kkt_run_says_kkt_and_has_no_contact_fields(tmp_path):
    rc, out = _track(tmp_path, "--duration", "0.5")
    s = json.loads((out / "summary.json").read_text())
    assert rc == 0 and s["plant"] == "kkt" and "max_slip_m_per_s" not in s


def test_ice_completes_writes_and_says_it_slipped(tmp_path, capsys):
    out = tmp_path / "run"
    # the law as it is: the feasibility filter would keep the wheels within their cones
    rc = main(["track", "--plant", "mujoco", "--friction", "0.02", "--duration", "2", "--feasibility", "off",
               "--out", str(out)])
    err = capsys.readouterr().err
    s = json.loads((out / "summary.json").read_text())
    assert rc == 0 and s["slip_detected"] is True and s["max_slip_m_per_s"] > 0.1
    assert "wheels slipped on the mujoco plant" in err


def test_missing_extra_names_the_pip_install_and_writes_nothing(tmp_path, monkeypatch, capsys):
    import nonholo_pin.sim.mujoco_plant as mp

    monkeypatch.setattr(mp, "HAS_MUJOCO", False)
    rc, out = _track(tmp_path, "--plant", "mujoco")
    assert rc == 2
    assert 'pip install "nonholo_pin[mujoco]"' in capsys.readouterr().err
    assert not out.exists()


def test_bad_contact_time_constant_is_refused_with_what_to_do(tmp_path, capsys):
    rc, out = _track(tmp_path, "--plant", "mujoco", "--dt", "0.01")  # tc 5 ms < 2 steps of 10 ms
    assert rc == 2 and "contact_timeconst" in capsys.readouterr().err and not out.exists()


def test_a_plant_given_by_name_or_an_old_keyword_is_refused_with_where_it_goes():
    import nonholo_pin as nh

    robot = nh.load_robot("diffdrive")
    with pytest.raises(NonholoError, match="plant must be plant options") as info:
        nh.run_tracking(robot, nh.Circle(), plant="mujoco", duration=0.01)
    assert isinstance(info.value, nh.OptionError) and (info.value.option, info.value.value) == ("plant", "mujoco")
    with pytest.raises(NonholoError, match=r"Kz goes to the controller: .*MotionForceController.*; seed goes to "
                                           r"the faults: faults=Faults\(seed=...\)") as info:
        nh.run_tracking(robot, nh.Circle(), Kz=5.0, seed=1, duration=0.01)
    assert isinstance(info.value, nh.OptionError) and info.value.option == "Kz, seed"
    circle = nh.Circle()
    with pytest.raises(NonholoError, match="built for another robot or reference") as info:
        nh.run_tracking(robot, nh.Circle(), nh.MotionForceController(robot, circle), duration=0.01)
    assert isinstance(info.value, nh.OptionError) and info.value.option == "controller"


@pytest.mark.parametrize("extra,message", [
    (["--path", "examples/waypoints.csv"], "--path is read only with --reference path"),
    (["--contact-timeconst", "0.002"], "--contact-timeconst sets MuJoCo's contacts"),
], ids=["path-without-reference", "timeconst-on-kkt"])
def test_options_that_would_be_ignored_are_refused(tmp_path, capsys, extra, message):
    rc, out = _track(tmp_path, *extra)
    assert rc == 2 and message in capsys.readouterr().err and not out.exists()


def test_an_output_location_that_cannot_be_written_is_refused_before_the_run(tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    rc, out = _track(tmp_path, "--plots", str(blocker / "plots"))
    assert rc == 2 and f"{blocker} is a file" in capsys.readouterr().err and not out.exists()


def test_a_write_that_fails_late_leaves_nothing_behind(tmp_path, monkeypatch):
    """The replay fails after run.npz and summary.json were written: they are removed again."""
    import nonholo_pin as nh
    import nonholo_pin.outputs.replay as replay
    from nonholo_pin.cli.track import write_outputs
    from nonholo_pin.control.presets import make_reference
    from nonholo_pin.sim.scenario import run_tracking

    def refuse(run, path, **kw):
        raise OSError(28, "No space left on device", str(path))

    monkeypatch.setattr(replay, "write_replay_html", refuse)
    robot = nh.load_robot("diffdrive")
    run = run_tracking(robot, make_reference("circle", vehicle=robot.vehicle), duration=0.05)
    out = tmp_path / "run"
    with pytest.raises(OSError):
        write_outputs(run, out, html=tmp_path / "r.html")
    assert not out.exists()


def test_a_chassis_on_the_ground_is_reported(tmp_path, capsys):
    """A contact far too soft (time constant 1e9 s) lets the chassis sink onto the ground: said, exit 0."""
    out = tmp_path / "run"
    rc = main(["track", "--plant", "mujoco", "--contact-timeconst", "1e9", "--duration", "0.5", "--out", str(out)])
    s = json.loads((out / "summary.json").read_text())
    assert rc == 0 and s["max_stray_contact_force_N"] > 1.0
    assert "parts other than the wheels and supports touched the ground" in capsys.readouterr().err
