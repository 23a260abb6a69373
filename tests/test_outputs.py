"""What users look at: the standalone HTML replay (in a real headless Chromium), plots, progress bar."""

from __future__ import annotations

import fcntl
import os
import pty
import struct
import subprocess
import sys
import termios
from pathlib import Path

import numpy as np
import pytest

import nonholo_pin as nh
from nonholo_pin.control.presets import make_reference
from nonholo_pin.outputs.plots import PLOT_FILES, write_plots
from nonholo_pin.outputs.replay import REPLAY_FPS, write_replay_html
from nonholo_pin.sim.scenario import run_tracking

CHROMIUM = Path("/usr/bin/chromium")
KNOWN_NOISE = ("_meshfile is deprecated", "GPU stall due to ReadPixels")


@pytest.fixture(scope="module")
def diffdrive_run():
    return run_tracking(nh.load_robot("diffdrive"), make_reference("circle"), duration=6.0)


@pytest.fixture(scope="module")
def diffdrive_html(diffdrive_run, tmp_path_factory):
    return write_replay_html(diffdrive_run, tmp_path_factory.mktemp("html") / "replay.html")


def _children() -> list[int]:
    me = str(os.getpid())
    kids = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if fields[1] == me:
            kids.append(int(stat.parent.name))
    return kids


def test_replay_is_one_standalone_file_and_starts_no_process(diffdrive_run, tmp_path):
    before = set(_children())
    path = write_replay_html(diffdrive_run, tmp_path / "r.html")
    assert set(_children()) <= before
    text = path.read_text(encoding="utf-8")
    assert text.count("<script") == 2 and "MeshCat.Viewer" in text
    assert "<script src" not in text and "<link" not in text  # the viewer JS is inlined
    assert text.count("data:application/octet-binary;base64,") >= 5  # robot parts, paths, animation
    assert list(tmp_path.iterdir()) == [path]


def test_animation_is_downsampled_to_30_fps(diffdrive_run):
    import umsgpack

    from nonholo_pin.outputs.replay import build_replay

    anim = umsgpack.unpackb(build_replay(diffdrive_run).tree.animation)
    clips = anim["animations"]
    assert clips and all(c["clip"]["fps"] == REPLAY_FPS for c in clips)
    times = [k["time"] for k in clips[0]["clip"]["tracks"][0]["keys"]]
    assert times == list(range(len(times)))  # one key per frame
    assert len(times) == int(6.0 * REPLAY_FPS) + 1  # 30 frames per second of simulated time: real time
    assert anim["options"]["play"] is True and anim["options"]["repetitions"] >= 1000


def _browser_shots(html: Path, waits_ms=(1500, 4000)):
    # CI installs Chromium and playwright: there a missing browser is a failure, not a skip
    in_ci = os.environ.get("CI", "").lower() == "true"
    if in_ci:
        import playwright.sync_api as playwright

        assert CHROMIUM.exists(), "CI=true but Debian chromium is not at /usr/bin/chromium (.ci/run installs it)"
    else:
        playwright = pytest.importorskip("playwright.sync_api")
        if not CHROMIUM.exists():
            pytest.skip("Debian chromium not installed (.ci/run installs it)")
    errors, console, requests = [], [], []
    shots = []
    with playwright.sync_playwright() as p:
        browser = p.chromium.launch(
            executable_path=str(CHROMIUM), args=["--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader"]
        )
        try:
            page = browser.new_page(viewport={"width": 900, "height": 650})
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.on("console", lambda m: console.append((m.type, m.text)))
            page.on("request", lambda r: requests.append(r.url))
            page.goto(html.as_uri())
            elapsed = 0
            for w in waits_ms:
                page.wait_for_timeout(w - elapsed)
                elapsed = w
                shots.append(page.screenshot())
        finally:
            browser.close()
    return errors, console, requests, shots


def _pixels(png: bytes) -> np.ndarray:
    import io

    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=float)


def _scene_fraction(img: np.ndarray) -> float:
    """Share of pixels that differ from their row's background (meshcat's background is a vertical gradient)."""
    background = np.median(img, axis=1, keepdims=True)
    return float((np.abs(img - background).max(axis=2) > 40).mean())


def test_replay_renders_and_animates_in_headless_chromium(diffdrive_html):
    errors, console, requests, (a, b) = _browser_shots(diffdrive_html)
    assert errors == []
    bad_console = [t for kind, t in console if kind == "error" and not any(n in t for n in KNOWN_NOISE)]
    assert bad_console == []
    assert all(u.startswith(("file://", "data:")) for u in requests), [u for u in requests if not u.startswith("data:")]
    A, B = _pixels(a), _pixels(b)
    assert A.std() > 10.0
    assert _scene_fraction(A) > 0.01  # grid, paths and robot cover well over 1 % of the canvas
    assert (np.abs(A - B).max(axis=2) > 30).mean() > 1e-3  # the robot moved between the two times


def test_tiago_replay_loads_its_meshes(tmp_path):
    robot = nh.load_robot("tiago")
    run = run_tracking(robot, make_reference("circle"), duration=1.0)
    html = write_replay_html(run, tmp_path / "tiago.html")
    assert html.stat().st_size > 5e6  # STL/DAE meshes from example-robot-data are embedded
    errors, console, requests, (a,) = _browser_shots(html, waits_ms=(6000,))
    assert errors == []
    assert all(u.startswith(("file://", "data:")) for u in requests)
    assert _scene_fraction(_pixels(a)) > 0.01


def test_plots_are_written_with_data(diffdrive_run, tmp_path):
    from PIL import Image

    paths = write_plots(diffdrive_run, tmp_path)
    assert [p.name for p in paths] == list(PLOT_FILES)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(PLOT_FILES)
    for p in paths:
        img = np.asarray(Image.open(p).convert("L"), dtype=float)
        assert img.shape[0] > 300 and img.shape[1] > 500
        assert (img < 200).mean() > 0.01, p.name  # lines, labels and ticks, not a blank canvas
        assert img.std() > 10.0, p.name


def _line(ax, label):
    lines = [ln for ln in ax.get_lines() if ln.get_label() == label]
    assert len(lines) == 1, (label, [ln.get_label() for ln in ax.get_lines()])
    return lines[0]


def _shows(ax, label, x, y):
    """The line called ``label`` draws exactly (x, y), and the axes' view holds its whole extent."""
    ln = _line(ax, label)
    np.testing.assert_array_equal(ln.get_xdata(), x, err_msg=label)
    np.testing.assert_array_equal(ln.get_ydata(), y, err_msg=label)
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    assert x0 <= np.min(x) and np.max(x) <= x1 and y0 <= np.min(y) and np.max(y) <= y1, (label, ax.viewLim)


def _fits_time_axis(ax, t, fill=True):
    """x spans the run's [t_0, t_end] with at most 10 % margin each side (not a value axis); with ``fill`` the
    series together fill at least half of the (linear) y view (not drawn on another scale)."""
    (x0, x1), T = ax.get_xlim(), t[-1] - t[0]
    assert t[0] - 0.1 * T <= x0 <= t[0] and t[-1] <= x1 <= t[-1] + 0.1 * T, (x0, x1)
    if fill:
        ys = np.concatenate([ln.get_ydata() for ln in ax.get_lines() if len(ln.get_ydata()) == len(t)])
        y0, y1 = ax.get_ylim()
        assert ys.max() - ys.min() >= 0.5 * (y1 - y0), (ys.min(), ys.max(), y0, y1)


def test_plots_draw_the_runs_series_against_labelled_axes(diffdrive_run, tmp_path, monkeypatch):
    """Each figure's lines are the run's own arrays (pose against pose_d on x-y, |y_i| and |z_i| against t,
    each actuator's tau with its URDF limit as the dotted lines at +-3 N m, each row's lambda with its
    lambda_d, |J v|, each support's normal force, each wheel's friction use with the slip line at 1), on axes
    labelled with their quantity and unit, whose view holds every series' extent."""
    from nonholo_pin.outputs import plots

    figs = {}
    save = plots._save

    def keep(fig, path):  # the figures as drawn (still readable once saved and closed)
        figs[Path(path).name] = fig
        return save(fig, path)

    monkeypatch.setattr(plots, "_save", keep)
    write_plots(diffdrive_run, tmp_path)
    a, s = diffdrive_run.arrays, diffdrive_run.summary
    t, floor = a["t"], plots._FLOOR
    assert list(figs) == list(PLOT_FILES)

    ax = figs["path_xy.png"].axes[0]
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("x [m]", "y [m]")
    _shows(ax, "actual", a["pose"][:, 0], a["pose"][:, 1])
    _shows(ax, "desired", a["pose_d"][:, 0], a["pose_d"][:, 1])

    assert s["transform"] == "heading"  # x = (th, x, y) of the heading transform: units rad, m, m
    for name, key, labels in (("chained_errors.png", "y", ["|y1| [rad]", "|y2| [m]", "|y3| [m]"]),
                              ("backstepping_error.png", "z", ["|z1|", "|z2|"])):
        ax = figs[name].axes[0]
        assert ax.get_xlabel() == "t [s]" and ax.get_yscale() == "log"
        assert ("chained error" if key == "y" else "backstepping error") in ax.get_ylabel()
        for i, label in enumerate(labels):
            _shows(ax, label, t, np.maximum(np.abs(a[key][:, i]), floor))
        _fits_time_axis(ax, t, fill=False)

    ax = figs["torques.png"].axes[0]
    assert ax.get_ylabel() == "torque [N m]" and figs["torques.png"].axes[-1].get_xlabel() == "t [s]"
    assert s["actuators"] == ["wheel_left_joint", "wheel_right_joint"] and s["torque_limits"] == [3.0, 3.0]
    for i, name in enumerate(s["actuators"]):
        _shows(ax, name, t, a["tau"][:, i])
    bounds = sorted(ln.get_ydata()[0] for ln in ax.get_lines() if ln.get_linestyle() == ":")
    assert bounds == [-3.0, -3.0, 3.0, 3.0]
    _fits_time_axis(ax, t)

    axes = figs["constraint_forces.png"].axes
    assert len(axes) == len(s["constraint_labels"]) == a["lam"].shape[1]
    for i, ax in enumerate(axes):
        assert ax.get_ylabel() == s["constraint_labels"][i].replace(":", "\n") + " [N]"
        _shows(ax, "lambda", t, a["lam"][:, i])
        np.testing.assert_array_equal(_line(ax, "lambda_d").get_ydata(), a["lam_d"][:, i])
        _fits_time_axis(ax, t)

    ax = figs["constraint_violation.png"].axes[0]
    assert ax.get_ylabel() == "|J(q) v| [m/s]"
    np.testing.assert_array_equal(ax.get_lines()[0].get_ydata(), np.maximum(a["constraint_violation"], floor))
    _fits_time_axis(ax, t, fill=False)

    ax = figs["normal_forces.png"].axes[0]
    assert ax.get_ylabel() == "normal force N [N]" and ax.get_xlabel() == "t [s]"
    for i, name in enumerate(s["supports"]):
        _shows(ax, name, t, a["normal_force"][:, i])
    _fits_time_axis(ax, t, fill=False)  # the line at 0 is part of the view

    ax = figs["friction_use.png"].axes[0]
    assert ax.get_ylabel() == "friction use |f_t| / (mu N) [1]"
    for i, name in enumerate(s["supports"][:2]):
        _shows(ax, name, t, np.minimum(a["friction_use"][:, i], 10.0))
    assert list(_line(ax, "slip (use = 1)").get_ydata()) == [1.0, 1.0]
    _fits_time_axis(ax, t, fill=False)


def _run_tty(args, timeout=300):
    """Run the CLI with stdout on a pseudo-terminal; returns (returncode, stdout+stderr text)."""
    master, slave = pty.openpty()
    # a terminal 100 columns wide (a fresh pty reports 0 x 0, where tqdm draws nothing)
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 30, 100, 0, 0))
    proc = subprocess.Popen([sys.executable, "-m", "nonholo_pin", *args], stdout=slave, stderr=slave,
                            stdin=subprocess.DEVNULL)
    os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 4096)
        except OSError:
            break
        if not data:
            break
        chunks.append(data)
    proc.wait(timeout=timeout)
    os.close(master)
    return proc.returncode, b"".join(chunks).decode("utf-8", "replace")


def test_progress_bar_on_a_terminal_only_and_not_with_quiet(tmp_path):
    """--progress-delay 0 draws the bar from the first step, so this holds on a machine of any speed."""
    fast = ["--duration", "1", "--progress-delay", "0"]
    rc, text = _run_tty(["track", *fast, "--out", str(tmp_path / "a")])
    assert rc == 0 and "step/s" in text and "%|" in text, text
    rc, text = _run_tty(["track", *fast, "--quiet", "--out", str(tmp_path / "b")])
    assert rc == 0 and "step/s" not in text and text.strip() == ""
    res = subprocess.run([sys.executable, "-m", "nonholo_pin", "track", *fast, "--out", str(tmp_path / "c")],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0 and "step/s" not in res.stderr and "%|" not in res.stderr


def test_cli_writes_html_and_plots(tmp_path):
    res = subprocess.run(
        [sys.executable, "-m", "nonholo_pin", "track", "--duration", "2", "--out", str(tmp_path / "run"),
         "--html", str(tmp_path / "replay.html"), "--plots", str(tmp_path / "plots")],
        capture_output=True, text=True, timeout=300,
    )
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "replay.html").stat().st_size > 8e5
    assert sorted(p.name for p in (tmp_path / "plots").iterdir()) == sorted(PLOT_FILES)
