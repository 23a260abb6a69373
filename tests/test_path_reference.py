"""PathReference: a user's waypoints or timed poses as a re-anchoring x-aligned reference (issue 13).

Independent sources: the waypoints themselves, finite differences of the reference's own values and of
its world curve, the chained form (8), the closed-form flat-output relations (theta = atan2(y', x'),
kappa = tan(phi) / L), polyline lengths, and the simulated robot.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import nonholo_pin as nh
from nonholo_pin.control.controller import MotionForceController
from nonholo_pin.control.path import SWITCH_TOL, PathReference, path_curve
from nonholo_pin.control.path_file import read_path_csv
from nonholo_pin.control.references import check_reference
from nonholo_pin.model.chained import CarXAligned, Heading, XAligned, wrap_angle
from nonholo_pin.sim.scenario import run_tracking

from .test_chained import chain_rhs

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
CAR = CarXAligned(wheelbase=0.5, max_steering=1.0)  # the shipped car: L = 0.5 m, |phi| <= 1 rad


# ------------------------------------------------------------------------------------------ paths
def u_turn(step=0.5, straight=4.0, R=1.0) -> np.ndarray:
    """Straight, half circle of radius R, straight back (open)."""
    a = np.arange(0.0, straight, step)
    th = np.linspace(-np.pi / 2, np.pi / 2, 7)
    return np.array([(x, 0.0) for x in a] + [(straight + R * np.cos(t), R + R * np.sin(t)) for t in th]
                    + [(x, 2 * R) for x in a[::-1]])


def figure_eight(N=24, a=2.0, b=1.2) -> np.ndarray:
    """Lemniscate of Gerono, closed (first point = last)."""
    s = np.linspace(0.0, 2 * np.pi, N + 1)
    P = np.c_[a * np.sin(s), b * np.sin(2 * s)]
    P[-1] = P[0]
    return P


def rounded_square(side=3.0, r=0.6, step=0.5) -> np.ndarray:
    """A square with corners rounded to radius r, counter-clockwise, closed."""
    h, straight = side / 2, side - 2 * r
    pts = []
    corners = ((h - r, -h + r, -np.pi / 2), (h - r, h - r, 0.0), (-h + r, h - r, np.pi / 2), (-h + r, -h + r, np.pi))
    for cx, cy, a0 in corners:
        d = np.array([np.cos(a0 + np.pi / 2), np.sin(a0 + np.pi / 2)])
        start = np.array([cx + r * np.cos(a0), cy + r * np.sin(a0)]) - straight * d
        n_s = max(int(round(straight / step)), 1)
        pts += [start + k / n_s * straight * d for k in range(n_s)]
        pts += [(cx + r * np.cos(t), cy + r * np.sin(t)) for t in np.linspace(a0, a0 + np.pi / 2, 4)[:-1]]
    pts.append(pts[0])
    return np.array(pts, dtype=float)


PATHS = {"u_turn": (u_turn, 1), "figure_eight": (figure_eight, 1), "rounded_square": (rounded_square, 2)}
TRANSFORMS = {"n3": XAligned(), "n4": CAR}


def polyline_length(P: np.ndarray) -> float:
    return float(np.hypot(*np.diff(P, axis=0).T).sum())


@pytest.fixture(scope="module", params=list(PATHS))
def path_name(request):
    return request.param


@pytest.fixture(scope="module", params=list(TRANSFORMS))
def ref(request, path_name):
    make, laps = PATHS[path_name]
    return PathReference(make(), TRANSFORMS[request.param], speed=0.5, laps=laps)


# ---------------------------------------------------------------------------- the curve and (8)
def test_curve_passes_through_every_waypoint(ref):
    P = ref.waypoints
    assert np.abs(path_curve(ref, ref.waypoint_times) - P).max() <= 1e-9


def test_timed_poses_pass_through_every_pose_at_its_time():
    f = read_path_csv(EXAMPLES / "recorded_drive.csv")
    ref = PathReference.from_csv(EXAMPLES / "recorded_drive.csv", CAR)
    t = f.column("t") - f.column("t")[0]
    assert np.abs(path_curve(ref, t) - np.c_[f.column("x"), f.column("y")]).max() <= 1e-9
    assert ref.duration == pytest.approx(t[-1], abs=1e-12)
    # the recorded headings (written to 1e-6 rad) agree with the flat-output heading atan2(y', x')
    assert ref.max_heading_mismatch <= 1e-4


def test_speed_is_constant_and_length_is_the_curves(ref):
    T = np.linspace(0.0, ref.duration, 40001)
    X, U, _ = ref.evaluate_many(T)
    # forward speed from the chained values (u1 = v cos th in the frame): v = u1 / cos(atan(x_(n-1)))
    v = U[:, 0] / np.cos(np.arctan(X[:, -2]))
    assert np.abs(v - 0.5).max() <= 1e-5 * 0.5
    pts = path_curve(ref, np.linspace(0.0, ref.duration / ref.laps, 200001))
    assert ref.path_length == pytest.approx(polyline_length(pts), rel=1e-8)
    assert ref.duration == pytest.approx(ref.laps * ref.path_length / 0.5, rel=1e-7)  # the re-timing error


@pytest.mark.parametrize("tr", list(TRANSFORMS.values()), ids=list(TRANSFORMS))
def test_an_open_path_ending_on_a_curve_keeps_its_speed_to_the_end(tr):
    """The U-turn cut in its half circle (it ends turning at 1/R, heading 60 degrees): the world curve's speed,
    by central differences of path_curve, is the asked 0.5 m/s to 1e-7 relative everywhere, the last metre
    included (the re-timing's end conditions are the curve's own velocity and acceleration there)."""
    P = u_turn()[:11]
    ref = PathReference(P, tr, speed=0.5)
    h = 1e-5
    T = np.concatenate([np.linspace(2 * h, ref.duration - 2 * h, 4001),
                        np.linspace(ref.duration - 2.0, ref.duration - 2 * h, 2001)])
    speed = np.hypot(*((path_curve(ref, T + h) - path_curve(ref, T - h)) / (2 * h)).T)
    assert np.abs(speed - 0.5).max() <= 1e-7 * 0.5


def test_whole_number_times_evaluate_as_the_same_floats():
    ref = PathReference(u_turn(), XAligned(), speed=0.5)
    for a, b in zip(ref.evaluate(np.arange(0, 20)), ref.evaluate(np.arange(0, 20, dtype=float))):
        np.testing.assert_array_equal(a, b)


def _fd_times(ref, h):
    """Sample times for central differences, plus both sides of each anchor; no stencil straddles an anchor (the
    chained values jump there) or a break of the quintic pieces (u_d' has a kink there: the 5th derivative jumps,
    which costs a central difference O(h))."""
    T = np.linspace(2 * h, ref.duration - 2 * h, 601)
    T = np.concatenate([T] + [[ta - 1e-3, ta - 3 * h, ta + 3 * h, ta + 1e-3] for ta in ref.anchor_times])
    lap = ref.duration / ref.laps
    cuts = np.sort(np.concatenate((ref.anchor_times, *(ref.breaks + k * lap for k in range(ref.laps)))))
    ok = np.searchsorted(cuts, T - 1.5 * h, side="right") == np.searchsorted(cuts, T + 1.5 * h, side="right")
    return T[ok & (T > 2 * h) & (T < ref.duration - 2 * h)]


def test_chained_values_satisfy_8_and_u_dot_is_the_derivative_of_u(ref):
    """x_d' = f(x_d, u_d) (8) and u_d' = d/dt u_d, both by central differences, on both sides of every anchor."""
    h = 1e-6
    T = _fd_times(ref, h)
    assert len(ref.anchor_times) >= 1
    for t in T:
        x, u, ud = ref.evaluate(float(t))
        xp, up, _ = ref.evaluate(float(t + h))
        xm, um, _ = ref.evaluate(float(t - h))
        scale = max(1.0, np.abs(u).max(), np.abs(ud).max(), np.abs(x).max())
        assert np.abs((xp - xm) / (2 * h) - chain_rhs(x, u)).max() <= 1e-6 * scale, t
        assert np.abs((up - um) / (2 * h) - ud).max() <= 1e-6 * scale, t


def test_chained_values_are_the_flat_outputs_closed_forms(ref):
    """x1, x_n = the curve in the frame; x_(n-1) = tan(theta - theta_k) with theta = atan2(y', x') of the world curve
    (finite differences); car: x2 = tan(phi) / (L cos^3(theta - theta_k)) with tan(phi) = L kappa."""
    h = 1e-4
    T = _fd_times(ref, h)
    X, U, _ = ref.evaluate_many(T)
    p, pp, pm = path_curve(ref, T), path_curve(ref, T + h), path_curve(ref, T - h)
    d1, d2 = (pp - pm) / (2 * h), (pp - 2 * p + pm) / h**2
    theta = np.arctan2(d1[:, 1], d1[:, 0])
    kappa = (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / np.hypot(*d1.T) ** 3
    for i, t in enumerate(T):
        f = ref.frame_at(float(t))
        x0, y0, th0 = f.origin
        c, s = math.cos(th0), math.sin(th0)
        dx, dy = p[i] - (x0, y0)
        assert X[i, 0] == pytest.approx(c * dx + s * dy, abs=1e-9)
        assert X[i, -1] == pytest.approx(-s * dx + c * dy, abs=1e-9)
        rel = float(wrap_angle(theta[i] - th0))
        assert abs(rel) <= ref.cone + 1e-6
        assert X[i, -2] == pytest.approx(math.tan(rel), abs=1e-6)
        assert U[i, 0] == pytest.approx(0.5 * math.cos(rel), abs=1e-6)
        if ref.transform.n == 4:
            assert X[i, 1] == pytest.approx(kappa[i] / math.cos(rel) ** 3, abs=1e-4 * max(1.0, abs(X[i, 1])))


def test_scalar_and_vector_evaluation_agree(ref):
    T = np.linspace(0.0, ref.duration, 97)
    X, U, UD = ref.evaluate_many(T)
    for i, t in enumerate(T):
        x, u, ud = ref.evaluate(float(t))
        assert np.abs(x - X[i]).max() <= 1e-12 * max(1, np.abs(X[i]).max())
        assert np.abs(u - U[i]).max() + np.abs(ud - UD[i]).max() <= 1e-12 * max(1, np.abs(UD[i]).max())


def test_reference_passes_the_pre_run_check(ref):
    chk = check_reference(ref, ref.duration, 1e-3)
    lo, hi = chk.u1_range
    # u1d = V cos(relative heading), V to the re-timing accuracy (1e-5, see the speed test)
    assert lo >= 0.5 * math.cos(ref.cone) * (1 - 1e-5) and hi <= 0.5 * (1 + 1e-5)


# ------------------------------------------------------------------------------------ anchoring
def test_anchor_rule_one_switch_per_sector(ref):
    """Between switches the path heading stays within the cone of the frame; each switch comes after exactly
    one cone of turning; each frame sits on the curve, aligned with it."""
    A = (0.0,) + ref.anchor_times + (ref.duration,)
    for k in range(len(A) - 1):
        f = ref.frame_at(A[k])
        x0, y0, th0 = f.origin
        assert np.abs(path_curve(ref, [A[k]])[0] - (x0, y0)).max() <= 1e-12
        assert abs(wrap_angle(ref.heading([A[k]])[0] - th0)) <= 1e-9
        inside = np.linspace(A[k], A[k + 1], 2001)[1:-1]
        rel = np.abs(wrap_angle(ref.heading(inside) - th0))
        assert rel.max() <= ref.cone + 1e-9
        if k + 1 < len(A) - 1:  # the next switch: exactly at the cone
            assert abs(wrap_angle(ref.heading([A[k + 1]])[0] - th0)) == pytest.approx(ref.cone, abs=1e-9)


@pytest.mark.parametrize("path_fn", [u_turn, figure_eight])
@pytest.mark.parametrize("cone_deg", [30.0, 45.0, 60.0, 75.0])
def test_switches_agree_with_a_plain_scan_of_the_heading(cone_deg, path_fn):
    """A second implementation of the rule: walk a dense heading grid, switch where |theta - theta_k| >= cone."""
    _assert_switches_match_a_scan(PathReference(path_fn(), CAR, cone_deg=cone_deg))


def _assert_switches_match_a_scan(ref, samples=200001):
    T = np.linspace(0.0, ref.duration, samples)
    th = np.unwrap(ref.heading(T))
    k_th, found = th[0], []
    for t, h in zip(T, th):
        if abs(h - k_th) >= ref.cone - SWITCH_TOL:
            found.append(t)
            k_th += math.copysign(ref.cone, h - k_th)
    assert len(ref.anchor_times) == len(found)
    assert np.abs(np.array(ref.anchor_times) - found).max() <= 1.5 * (T[1] - T[0])


def test_world_pose_is_continuous_across_each_switch(ref):
    """The same physical point on both sides: poses_at in the old frame just before and in the new frame at
    the switch; and the world pose everywhere equals the curve and its heading."""
    eps = 1e-9
    for ta in ref.anchor_times:
        T = np.array([ta - eps, ta])
        X, _, _ = ref.evaluate_many(T)
        assert ref.frame_at(ta - eps) is not ref.frame_at(ta)
        assert abs(X[0, -2] - X[1, -2]) > 0.5  # the chained values jump (tan(cone) -> 0) ...
        W = ref.poses_at(T, X)
        assert np.abs(W[0, :2] - W[1, :2]).max() <= 1e-8  # ... the world pose does not
        assert abs(wrap_angle(W[0, 2] - W[1, 2])) <= 1e-8
        if W.shape[1] == 4:
            assert abs(W[0, 3] - W[1, 3]) <= 1e-7  # steering angle
    T = np.linspace(0.0, ref.duration, 3001)
    W = ref.poses_at(T, ref.evaluate_many(T)[0])
    assert np.abs(W[:, :2] - path_curve(ref, T)).max() <= 1e-9
    assert np.abs(wrap_angle(W[:, 2] - ref.heading(T))).max() <= 1e-9
    if W.shape[1] == 4:
        assert np.abs(np.tan(W[:, 3]) - 0.5 * ref.curvature(T)).max() <= 1e-9  # tan(phi) = L kappa


def test_frame_at_is_the_frame_of_the_chained_values(ref):
    """A vehicle exactly on the reference, read in frame_at(t) through the transform, gives x = x_d."""
    for t in np.linspace(0.0, ref.duration, 53):
        x_d, _, _ = ref.evaluate(float(t))
        world = ref.poses_at(np.array([t]), x_d[None, :])[0]
        local = ref.frame_at(float(t)).to_local(world)
        assert np.abs(ref.transform.psi(local) - x_d).max() <= 1e-9 * max(1.0, np.abs(x_d).max())


def test_same_path_elsewhere_gives_the_same_chained_values():
    """Frame invariance: the path moved and turned in the world (placement) gives identical x_d, u_d, u_d'."""
    a = PathReference(u_turn(), CAR)
    b = PathReference(u_turn(), CAR, placement=(3.0, -2.0, 2.5))
    assert a.anchor_times == pytest.approx(b.anchor_times, abs=1e-9)
    T = np.linspace(0.0, a.duration, 301)
    for A, B in zip(a.evaluate_many(T), b.evaluate_many(T)):
        assert np.abs(A - B).max() <= 1e-8


# ------------------------------------------------------------------------------------- tracking
TRACK = {  # path -> duration (s; default: the whole reference)
    "u_turn": None, "figure_eight": None, "rounded_square": 30.0,
}


@pytest.fixture(scope="module", params=["diffdrive", "carlike"])
def robot(request):
    return nh.load_robot(request.param)


@pytest.fixture(scope="module")
def tracked(robot, path_name):
    """0.1 m and 0.1 rad off, at rest; dt = 2 ms. The URDF's 3 N m motor limits would clip the start from
    rest (peak |tau| about 4-5 N m), so the ideal law runs (torque_limits=None)."""
    make, laps = PATHS[path_name]
    ref = PathReference(make(), robot.vehicle.transform("x-aligned"), speed=0.5, laps=laps)
    duration = TRACK[path_name] or ref.duration
    run = run_tracking(robot, ref, nh.MotionForceController(robot, ref, torque_limits=None), duration=duration,
                       dt=2e-3, offset=(0.0, 0.1, 0.1))
    return ref, run


def tau_jumps(ref, run):
    """Per switch inside the run: (t_k, |Delta tau| over the step that crosses t_k, max per-step |Delta tau| within
    0.5 s of it (that step left out), position error m and |heading error| rad at t_k)."""
    a = run.arrays
    t, tau = a["t"], a["tau"]
    d = np.abs(np.diff(tau, axis=0)).max(axis=1)
    out = []
    for ta in ref.anchor_times:
        k = int(np.searchsorted(t, ta))  # t[k-1] < ta <= t[k]: the first step in the new frame
        if k >= len(t):
            continue
        near = np.abs(t[1:] - ta) < 0.5
        near[k - 1] = False
        out.append((ta, float(d[k - 1]), float(d[near].max()), float(a["position_error"][k]),
                    float(abs(a["heading_error"][k]))))
    return out


#: N m per (m + rad). Measured over every switch of the tracking runs below (the three paths, both robots, from
#: 0.1 m / 0.1 rad and from the CLI's 0.5 m / 0.3 rad): |Delta tau| / (e_pos + e_head) is 1.5 to 29 while the error
#: at the switch spans 2e-5 to 9e-2 (the jump follows the error over three decades), and the part of the jump
#: beyond twice the nearby per-step change, (|Delta tau| - 2 typical) / (e_pos + e_head), is at most 19 (the car on
#: the figure-eight at 9.8 s, where its velocity error z is 15 times the pose error). C = 40 leaves a factor 2.
JUMP_PER_ERROR = 40.0


def assert_tau_jumps_scale_with_the_error(ref, run):
    """At EVERY switch in the run: |Delta tau| <= JUMP_PER_ERROR (e_pos + e_head) + 2 x the largest per-step change
    within 0.5 s. Near convergence (errors 1e-5 m) the bound is a few 1e-4 N m: a frame switch that moved the
    torque by a fixed amount, whatever the error, fails it. Returns the switches checked."""
    jumps = tau_jumps(ref, run)
    assert len(jumps) >= 1  # the run went through at least one switch: something was checked
    for ta, jump, typical, e_pos, e_head in jumps:
        print(f"  switch t = {ta:7.3f} s: |dtau| {jump:.2e} N m, nearby per-step <= {typical:.2e}, error "
              f"{e_pos:.2e} m + {e_head:.2e} rad, |dtau| / error {jump / (e_pos + e_head):.3g} N m")
        assert jump <= JUMP_PER_ERROR * (e_pos + e_head) + 2.0 * typical, ta
    return jumps


def test_tracks_the_path_to_a_millimetre(tracked):
    ref, run = tracked
    a, s = run.arrays, run.summary
    last = a["position_error"][int(0.75 * (len(a["t"]) - 1)):]
    rms = float(np.sqrt(np.mean(last**2)))
    print(f"{s['vehicle']} {ref!r}: final {a['position_error'][-1]:.2e} m, rms last quarter {rms:.2e} m, "
          f"peak |tau| {np.abs(a['tau']).max():.2f} N m")
    for ta, jump, typical, err, _ in tau_jumps(ref, run):
        print(f"  switch t = {ta:7.3f} s: |dtau| {jump:.2e} N m (max per-step nearby {typical:.2e}), error {err:.1e} m")
    assert a["position_error"][-1] <= 1e-3
    assert rms <= 1e-3
    assert abs(a["heading_error"][-1]) <= 1e-2
    assert sum(ta < a["t"][-1] for ta in ref.anchor_times) >= 3  # it ran through switches
    assert a["constraint_violation"].max() <= 1e-8


def test_tau_jump_at_switches_vanishes_with_the_tracking_error(tracked):
    """The torque step over each switch is of the order of the tracking error there (module docstring of path.py:
    y, u_c and z change by O(e) when the frame changes), at every switch of the run."""
    assert_tau_jumps_scale_with_the_error(*tracked)


@pytest.mark.parametrize("robot_name", ["diffdrive", "carlike"])
def test_tau_jump_from_the_cli_default_start(robot_name):
    """examples/waypoints.csv from the CLI's defaults (0.5 m / 0.3 rad off at rest, dt = 1 ms, URDF torque limits):
    larger errors at the switches than the fixture's runs, the same bound."""
    robot = nh.load_robot(robot_name)
    ref = PathReference.from_csv(EXAMPLES / "waypoints.csv", robot.vehicle.transform("x-aligned"))
    run = run_tracking(robot, ref, duration=ref.duration, dt=1e-3, offset=(0.0, 0.5, 0.3))
    assert len(assert_tau_jumps_scale_with_the_error(ref, run)) == 3


@pytest.mark.parametrize("robot_name", ["diffdrive", "carlike"])
def test_a_switch_changes_y_uc_z_and_tau_only_to_first_order_in_the_error(robot_name):
    """The controller at one state (q, v), read in the old frame (just before t_k) and in the new one (at t_k).

    On the reference (error 0) both frames give the same torque: it is the reference's feedforward, which does
    not depend on the frame. Off it by delta (pose, steering and velocities in a random direction), y and z are
    O(delta) in both frames, the physical virtual velocity Omega1 u_c differs by O(delta), and so does tau: the
    jump over delta converges as delta -> 0 (first order)."""
    import pinocchio as pin

    robot = nh.load_robot(robot_name)
    ref = PathReference(u_turn(), robot.vehicle.transform("x-aligned"), speed=0.5)
    ctl = MotionForceController(robot, ref)
    tr = ref.transform
    rng = np.random.default_rng(13)
    for ta in ref.anchor_times:
        before = float(np.nextafter(ta, -np.inf))  # the last instant in the old frame
        assert ref.frame_at(before) is not ref.frame_at(ta)
        q_d, v_d, _ = ctl.reference_state(ta, robot.neutral())
        exact = [ctl.step(t, q_d, v_d) for t in (before, ta)]
        scale = np.abs(exact[1].tau).max()
        assert np.abs(exact[1].tau - exact[0].tau).max() <= 1e-9 * max(1.0, scale)
        assert max(np.abs(o.y).max() + np.abs(o.z).max() for o in exact) <= 1e-9
        dq = rng.normal(size=robot.nv)
        nu_d = np.linalg.lstsq(robot.null_space(q_d), v_d, rcond=None)[0]
        dnu = rng.normal(size=nu_d.size)
        ratios = []  # per delta: (|y|, |z|, |delta Omega1 u_c|, |delta tau|) / delta
        for delta in (1e-3, 1e-4):
            q = pin.integrate(robot.model, q_d, delta * dq)
            v = robot.null_space(q) @ (nu_d + delta * dnu)
            out = [ctl.step(t, q, v) for t in (before, ta)]
            nu_c = [tr.nu_from_u(ref.frame_at(t).to_local(robot.vehicle_state(q)), o.u_c[:2])
                    for t, o in zip((before, ta), out)]
            ratios.append(np.array([max(np.abs(o.y).max() for o in out), max(np.abs(o.z).max() for o in out),
                                    np.abs(nu_c[1] - nu_c[0]).max(), np.abs(out[1].tau - out[0].tau).max()]) / delta)
        print(f"{robot_name} switch {ta:.3f} s: (|y|, |z|, |d nu_c|, |d tau|) / delta = "
              f"{np.round(ratios[1], 3).tolist()}")
        assert np.all(ratios[1] > 0)
        assert ratios[0] == pytest.approx(ratios[1], rel=0.05)  # each is O(delta), linear in delta: first order


@pytest.mark.slow
@pytest.mark.parametrize("path_name", list(PATHS))
@pytest.mark.parametrize("robot_name", ["diffdrive", "carlike"])
def test_tracking_from_the_default_offset(robot_name, path_name):
    """The CLI's default start (0.5 m, 0.3 rad off, at rest), dt = 1 ms, two laps of the closed paths."""
    robot = nh.load_robot(robot_name)
    laps = 1 if path_name == "u_turn" else 2  # the U-turn is open
    ref = PathReference(PATHS[path_name][0](), robot.vehicle.transform("x-aligned"), speed=0.5, laps=laps)
    run = run_tracking(robot, ref, nh.MotionForceController(robot, ref, torque_limits=None), duration=ref.duration,
                       dt=1e-3, offset=(0.0, 0.5, 0.3))
    a = run.arrays
    last = a["position_error"][int(0.75 * (len(a["t"]) - 1)):]
    print(f"{robot_name} {path_name}: final {a['position_error'][-1]:.2e} m, rms last quarter "
          f"{np.sqrt(np.mean(last**2)):.2e} m")
    assert a["position_error"][-1] <= 1e-3 and np.sqrt(np.mean(last**2)) <= 1e-3


# --------------------------------------------------------------------------------- feasibility
def test_cusp_is_refused_with_its_arc_length():
    out_and_back = np.array([(0, 0), (1, 0), (2, 0), (3, 0), (2, 0.05), (1, 0.05), (0, 0.05)], dtype=float)
    with pytest.raises(nh.TrajectoryError, match="doubles back") as info:
        PathReference(out_and_back, XAligned())
    assert info.value.value == pytest.approx(3.0, abs=0.1)  # the turning point, 3 m along
    assert info.value.index in (2, 3)  # between waypoints 2 and 3, or 3 and 4
    assert "arc length 3" in str(info.value)


def test_stop_in_timed_poses_is_refused_with_where():
    t = np.arange(0.0, 4.01, 0.2)
    x = (t - 2.0) ** 3 + 8.0  # speed 3 (t - 2)^2: the vehicle stops at t = 2 s, at x = 8 m
    poses = np.c_[t, x, 0.1 * x]
    with pytest.raises(nh.TrajectoryError, match="speed falls to") as info:
        PathReference.from_poses(poses, XAligned())
    t_stop = info.value.t
    assert 1.5 <= t_stop <= 2.0  # speed under 10 % of the mean (4 m/s) from |t - 2| < 0.37 s
    assert info.value.value < info.value.limit == pytest.approx(0.4, rel=0.05)  # 10 % of the mean speed
    still = np.c_[[0, 1, 2, 3.0], [0, 1, 1, 2.0], [0, 0, 0, 0.0]]
    with pytest.raises(nh.TrajectoryError, match="stands still") as info:
        PathReference.from_poses(still, XAligned())
    assert info.value.index == 1


def test_reversing_recorded_heading_is_refused():
    t = np.arange(0.0, 3.01, 0.25)
    poses = np.c_[t, 0.5 * t, 0 * t, np.full_like(t, np.pi)]  # moving along +x while facing -x: backwards
    with pytest.raises(nh.TrajectoryError, match="drove backwards"):
        PathReference.from_poses(poses, XAligned())


def test_curvature_over_the_steering_limit_is_refused_with_where_and_how_much():
    robot = nh.load_robot("carlike")
    L, phi_max = robot.vehicle.wheelbase, robot.vehicle.max_steering
    kappa_max = math.tan(phi_max) / L  # 3.11 1/m: turn radius 0.32 m
    tight = rounded_square(side=2.0, r=0.2, step=0.25)  # 0.2 m corners
    with pytest.raises(nh.TrajectoryError, match="steering angle") as info:
        PathReference(tight, robot.vehicle.transform("x-aligned"))
    e = info.value
    assert e.limit == pytest.approx(kappa_max, rel=1e-12)
    assert e.value > kappa_max and e.value == pytest.approx(1 / 0.2, rel=0.3) and e.t > 0.0
    assert "degrees" in str(e) and "arc length" in str(e)
    # the same path for a differential drive (no steering limit) is fine; explicit limits apply to it too
    PathReference(tight, XAligned())
    with pytest.raises(nh.TrajectoryError, match="steering angle"):
        PathReference(tight, XAligned(), wheelbase_m=L, max_steering_rad=phi_max)
    with pytest.raises(nh.TrajectoryError, match="over the bound"):
        PathReference(tight, XAligned(), max_curvature_per_m=3.0)
    PathReference(rounded_square(side=2.0, r=0.5, step=0.25), robot.vehicle.transform("x-aligned"))


def test_beyond_the_end_is_refused_and_closed_paths_run_laps():
    ref = PathReference(u_turn(), XAligned())
    with pytest.raises(nh.TrajectoryError, match=r"run for at most") as info:
        check_reference(ref, ref.duration + 1.0, 1e-3)
    assert (info.value.limit == pytest.approx(ref.duration)
            and info.value.t == pytest.approx(ref.duration + 1.0, abs=1e-3))
    one = PathReference(figure_eight(), XAligned())
    three = PathReference(figure_eight(), XAligned(), laps=3)
    assert three.duration == pytest.approx(3 * one.duration)
    T = np.linspace(0.0, one.duration, 50)
    assert np.abs(path_curve(three, T + 2 * one.duration) - path_curve(one, T)).max() <= 1e-9
    assert one.anchor_times == pytest.approx(three.anchor_times[:len(one.anchor_times)], abs=1e-12)
    # later laps start from wherever the frames stand after a lap (a figure-eight turns by 0 net): same rule
    _assert_switches_match_a_scan(three, 240001)


def test_wrong_transform_or_cone_is_refused():
    with pytest.raises(nh.OptionError, match="x-aligned") as info:
        PathReference(u_turn(), Heading())
    assert (info.value.option, info.value.value) == ("transform", "heading")
    with pytest.raises(nh.TrajectoryError, match="cone") as info:
        PathReference(u_turn(), XAligned(), cone_deg=85.0)
    assert info.value.value == 85.0 and info.value.limit == pytest.approx(math.degrees(XAligned().max_heading))


# ----------------------------------------------------------------------------------- bad input
def write(tmp_path, text, name="path.csv"):
    f = tmp_path / name
    f.write_text(text)
    return f


@pytest.mark.parametrize("text,line,match", [
    ("x,y\n0,0\n1,0\n2,abc\n3,1\n", 4, "y = 'abc' is not a number"),
    ("0,0,0,0,0\n1,1,1,1,1\n", 1, "5 columns"),
    ("x,y\n0,0\n1,0,7\n2,1\n", 3, "3 values, expected 2"),
    ("x,y\n0,0\n1,nan\n2,1\n", 3, "finite"),
    ("x,z\n0,0\n1,0\n", 1, "not a path header"),
])
def test_bad_csv_names_file_and_line(tmp_path, text, line, match):
    f = write(tmp_path, text)
    with pytest.raises(nh.TrajectoryError, match=match) as info:
        PathReference.from_csv(f, XAligned())
    assert str(info.value).startswith(f"{f}:{line}: ")
    assert info.value.path == str(f) and info.value.line == line


def test_csv_header_comments_order_and_columns(tmp_path):
    P = u_turn()
    rows = "\n".join(f"{y},{x}" for x, y in P)
    a = PathReference.from_csv(write(tmp_path, f"# comment\n\ny,x\n{rows}\n", "a.csv"), XAligned())
    rows = "\n".join(f"{x},{y}" for x, y in P)
    b = PathReference.from_csv(write(tmp_path, f"{rows}\n", "b.csv"), XAligned())
    assert np.array_equal(a.waypoints, P) and np.array_equal(b.waypoints, P)
    assert a.labels[0].endswith("a.csv:4")
    timed = read_path_csv(write(tmp_path, "0,0,0\n1,1,0\n2,2,0.5\n", "c.csv"))
    assert timed.columns == ("t", "x", "y") and timed.timed


@pytest.mark.parametrize("sep", [",", ";", "\t", " ", "  \t "])
def test_csv_columns_may_be_separated_by_commas_semicolons_tabs_or_spaces(tmp_path, sep):
    """The same waypoints (written with repr: exact) and lines, whatever the separator; with and without a header."""
    P = u_turn()
    rows = "\n".join(f"{float(x)!r}{sep}{float(y)!r}" for x, y in P)
    for head in ("", f"x{sep}y\n"):
        f = read_path_csv(write(tmp_path, f"# U-turn, in metres; see x{sep}y\n{head}{rows}\n"))
        assert f.columns == ("x", "y") and np.array_equal(f.data, P)
        assert f.lines == tuple(range(2 + bool(head), 2 + bool(head) + len(P)))
    timed = read_path_csv(write(tmp_path, f"t{sep}x{sep}y{sep}theta\n0{sep}0{sep}0{sep}0\n1{sep}1{sep}0{sep}0.5\n"))
    assert timed.columns == ("t", "x", "y", "theta") and timed.data.tolist() == [[0, 0, 0, 0], [1, 1, 0, 0.5]]


def test_csv_with_a_byte_order_mark_reads_like_without(tmp_path):
    """Spreadsheets' 'CSV UTF-8' starts with the UTF-8 byte-order mark EF BB BF (and uses CRLF line ends)."""
    P = u_turn()
    body = "x,y\r\n" + "".join(f"{float(x)!r},{float(y)!r}\r\n" for x, y in P)
    f = tmp_path / "excel.csv"
    f.write_bytes(b"\xef\xbb\xbf" + body.encode())
    ref = PathReference.from_csv(f, XAligned())
    assert np.array_equal(ref.waypoints, P) and ref.labels[0] == f"{f}:2"
    g = tmp_path / "excel_noheader.csv"
    g.write_bytes(b"\xef\xbb\xbf" + body.split("\r\n", 1)[1].encode())
    assert np.array_equal(read_path_csv(g).data, P)


@pytest.mark.parametrize("raw,offset,match", [
    # Latin-1: e-acute is the single byte 0xe9 (UTF-8 writes it as two), 3 lines down
    ("x,y\n0,0\n# caf\u00e9 survey\n1,0\n2,1\n".encode("latin-1"), 13, "is not UTF-8 text: save the file as UTF-8 CSV"),
    ("x,y\n0,0\n1,0\n2,1\n".encode("utf-16"), 0, "is UTF-16"),  # its byte-order mark FF FE is not UTF-8
])
def test_csv_that_is_not_utf8_is_refused_with_file_line_and_byte(tmp_path, raw, offset, match, capsys):
    """Refused with file:line and the byte offset of the first byte that is not UTF-8; the CLI exits 2 without a
    traceback and writes nothing."""
    from nonholo_pin.cli import main

    f = tmp_path / "survey.csv"
    f.write_bytes(raw)
    assert raw[:offset].decode("utf-8") is not None  # the offset is the first bad byte: all before it decodes
    with pytest.raises(nh.TrajectoryError, match=match) as info:
        read_path_csv(f)
    line = raw[:offset].count(b"\n") + 1
    assert info.value.value == offset and info.value.path == str(f) and info.value.line == line
    assert str(info.value).startswith(f"{f}:{line}: byte {offset} (0x{raw[offset]:02x})")
    assert main(["track", "--reference", "path", "--path", str(f), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "UTF-8 CSV" in err and "Traceback" not in err and not (tmp_path / "out").exists()


@pytest.mark.parametrize("text,line,match", [
    ("0|0\n1|0\n2|1\n", 1, "one value '0|0', expected comma-separated columns x, y"),
    ("x,y\n0,0\n1 0\n2,1\n", 3, "one value '1 0', expected comma-separated columns x, y like the rows above"),
    ("t;x;y\n0;0;0\n1;1\n", 3, "2 values, expected 3"),
    ("x;y\n0;0\n1,5;0\n", 3, "x = '1,5' is not a number; write numbers with a decimal point"),
    ("x\ty\n0\t0\n7\n", 3, "one value '7', expected space- or tab-separated columns x, y"),
])
def test_csv_rows_that_do_not_split_name_file_line_and_the_separator(tmp_path, text, line, match):
    f = write(tmp_path, text)
    with pytest.raises(nh.TrajectoryError, match=match) as info:
        read_path_csv(f)
    assert str(info.value).startswith(f"{f}:{line}: ") and (info.value.path, info.value.line) == (str(f), line)


def test_nan_one_point_duplicates_speed_and_times_are_refused(tmp_path):
    P = u_turn()
    bad = P.copy()
    bad[3, 1] = np.nan
    with pytest.raises(nh.TrajectoryError, match="waypoint 3 is not finite"):
        PathReference(bad, XAligned())
    with pytest.raises(nh.TrajectoryError, match="a path of 1 point cannot be tracked"):
        PathReference(P[:1], XAligned())
    with pytest.raises(nh.TrajectoryError, match="1 point"):
        PathReference.from_csv(write(tmp_path, "x,y\n1,2\n"), XAligned())
    with pytest.raises(nh.TrajectoryError, match="at least 3"):
        PathReference(P[:2], XAligned())
    dup = np.insert(P, 5, P[5], axis=0)
    with pytest.raises(nh.TrajectoryError, match="waypoints waypoint 5 and waypoint 6 are 0 m apart") as info:
        PathReference(dup, XAligned())
    assert info.value.index == 5
    close = np.insert(P, 5, P[5] + (1e-3, 0.0), axis=0)
    with pytest.raises(nh.TrajectoryError, match="near-duplicate"):
        PathReference(close, XAligned())
    rows = "\n".join(f"{x},{y}" for x, y in dup)
    with pytest.raises(nh.TrajectoryError, match=r"path\.csv:7 and .*path\.csv:8"):
        PathReference.from_csv(write(tmp_path, f"x,y\n{rows}\n"), XAligned())
    for speed in (0.0, -0.5, float("nan")):
        with pytest.raises(nh.TrajectoryError, match="speed must be a positive number"):
            PathReference(P, XAligned(), speed=speed)
    f = write(tmp_path, "t,x,y\n0,0,0\n1,0.5,0\n1,1,0\n2,1.5,0\n", "times.csv")
    with pytest.raises(nh.TrajectoryError, match=r"times do not increase at .*times\.csv:4") as info:
        PathReference.from_csv(f, XAligned())
    assert info.value.index == 2


def test_too_slow_a_speed_is_refused_before_the_run(tmp_path, capsys):
    """u1d = V cos(heading in the frame) reaches V cos(cone) at each switch; the controller refuses u1d < U1_MIN
    (1e-3 m/s), so V < U1_MIN / cos(cone) is refused when the reference is built (at 1e-9 m/s the spline in time
    is numerically meaningless: a path lasting 1e10 s). Just above the floor, u1d at the switches is >= U1_MIN."""
    from nonholo_pin.cli import main
    from nonholo_pin.control.references import U1_MIN

    floor = U1_MIN / math.cos(math.radians(60.0))  # 2e-3 m/s at the default cone
    for speed in (1e-9, 1e-5, 0.99 * floor):
        with pytest.raises(nh.TrajectoryError, match="too slow") as info:
            PathReference(u_turn(), XAligned(), speed=speed)
        assert floor <= info.value.limit <= 1.05 * floor and info.value.value == speed
    e = pytest.raises(nh.TrajectoryError, PathReference, u_turn(), XAligned(), speed=1e-3, cone_deg=30.0).value
    assert e.limit == pytest.approx(U1_MIN / math.cos(math.radians(30.0)), rel=0.05)
    ref = PathReference(u_turn(), CAR, speed=1.05 * floor)
    u1_at_switches = [ref.evaluate(float(np.nextafter(ta, -np.inf)))[1][0] for ta in ref.anchor_times]
    assert len(u1_at_switches) == 3 and min(u1_at_switches) >= U1_MIN
    assert main(["track", "--reference", "path", "--path", str(EXAMPLES / "waypoints.csv"), "--speed", "1e-9",
                 "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "too slow" in err and "at least 0.00202 m/s" in err and "scan step" not in err
    # timed poses: a recording in milliseconds is 1000 times too slow
    f = read_path_csv(EXAMPLES / "recorded_drive.csv")
    poses = np.c_[1000.0 * f.column("t"), f.column("x"), f.column("y")]
    with pytest.raises(nh.TrajectoryError, match="give the times in seconds") as info:
        PathReference.from_poses(poses, XAligned())
    first = math.hypot(f.column("x")[1], f.column("y")[1]) / (poses[1, 0] - poses[0, 0])  # 0.504 m/s, in m/ms
    assert info.value.t == 0.0 and info.value.value == pytest.approx(first, rel=0.02)  # too slow from the start


def test_heading_refusal_during_a_path_run_says_what_to_do_for_a_path(tmp_path, capsys):
    """The x-aligned form's own advice (use the heading transform) does not apply to a PathReference: its
    refusal names the path's frame and cone and says lower the speed, start nearer, more torque."""
    import pickle

    from nonholo_pin.cli import main

    ref = PathReference(u_turn(), XAligned())
    assert ref.transform == XAligned() and type(ref.transform) is XAligned  # the controller's per-class tables
    why = ref.transform.singularity(np.array([1.0, 2.0, -1.5]))
    assert "path's current frame" in why and "Lower the speed" in why and "heading transform" not in why
    assert "-85.9 degrees" in why  # -1.5 rad
    assert ref.transform.singularity(np.array([1.0, 2.0, 1.3])) is None  # inside 80 degrees
    assert pickle.loads(pickle.dumps(ref.transform)).singularity(np.array([0.0, 0.0, 1.5])) == \
        ref.transform.singularity(np.array([0.0, 0.0, 1.5]))
    again = PathReference(u_turn(), ref.transform)  # a reference's transform reused: not wrapped twice
    assert again.transform.singularity.transform.__dict__.get("singularity") is None
    car = PathReference(u_turn(), CAR)
    assert "Lower the speed" in car.transform.singularity(np.array([0.0, 0.0, 1.45, 0.1]))
    steer = car.transform.singularity(np.array([0.0, 0.0, 0.1, 1.56]))  # the steering singularity keeps its advice
    assert steer == CAR.singularity(np.array([0.0, 0.0, 0.1, 1.56])) and steer is not None
    # 5 m/s from rest is more than the diffdrive's 3 N m motors can follow through the U-turn
    assert main(["track", "--robot", "diffdrive", "--reference", "path", "--path", str(EXAMPLES / "waypoints.csv"),
                 "--speed", "5", "--quiet", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "Lower the speed" in err and "heading transform" not in err and not (tmp_path / "out").exists()


# ------------------------------------------------------------------------------------ example
def test_example_runs():
    """Both robots drive both files; 8 s reaches the recorded drive's switch (at 7.0 s), which the script prints."""
    res = subprocess.run([sys.executable, str(EXAMPLES / "track_waypoints.py"), "8"], capture_output=True, text=True,
                         timeout=300)
    assert res.returncode == 0, res.stderr
    assert "Traceback" not in res.stderr
    lines = res.stdout.splitlines()
    runs = [ln for ln in lines if not ln.startswith(" ")]
    for robot in ("diffdrive", "carlike"):
        for label in ("waypoints.csv", "recorded drive"):
            row = [i for i, ln in enumerate(lines) if ln.startswith(label) and f" {robot} " in ln]
            assert len(row) == 1, (robot, label, res.stdout)
            error = float(lines[row[0]].split("final error ")[1].split()[0])
            assert 0.0 < error < 0.2  # 8 s of a start 0.1 m off: converging, not diverged
            if label == "recorded drive":
                assert lines[row[0] + 1].lstrip().startswith("switch at  6.98")
    assert len(runs) == 4


def test_cli_tracks_a_path_file_and_reports_bad_lines(tmp_path):
    """``nonholo-pin track --reference path --path FILE``: the summary carries the path's facts, the arrays its
    waypoints and switch instants; a bad file exits 2 with file:line and writes nothing."""
    import json

    def cli(*args):
        return subprocess.run([sys.executable, "-m", "nonholo_pin", "track", *args], capture_output=True, text=True,
                              timeout=300)

    out = tmp_path / "out"
    res = cli("--robot", "carlike", "--reference", "path", "--path", str(EXAMPLES / "waypoints.csv"),
              "--duration", "11", "--dt", "0.002", "--quiet", "--out", str(out))
    assert res.returncode == 0, res.stderr
    s = json.loads((out / "summary.json").read_text())
    ref = PathReference.from_csv(EXAMPLES / "waypoints.csv", CAR)
    assert s["reference"] == "path" and s["transform"] == "car-x-aligned"
    assert s["path_length_m"] == pytest.approx(ref.path_length, rel=1e-12)
    assert s["anchors"] == len(ref.anchor_times) == 3
    assert s["max_curvature_per_m"] == pytest.approx(ref.max_curvature, rel=1e-12)
    data = np.load(out / "run.npz")
    assert np.array_equal(data["waypoints"], read_path_csv(EXAMPLES / "waypoints.csv").data)
    assert data["anchor_times"] == pytest.approx(ref.anchor_times, abs=1e-12)
    bad = write(tmp_path, "x,y\n0,0\n1,zz\n2,0\n", "bad.csv")
    res = cli("--reference", "path", "--path", str(bad), "--duration", "1", "--out", str(tmp_path / "none"))
    assert res.returncode == 2 and f"{bad}:3: y = 'zz' is not a number" in res.stderr
    assert "Traceback" not in res.stderr and not (tmp_path / "none").exists()


def test_cli_path_needs_a_file_and_runs_to_the_path_end(tmp_path, capsys):
    """Without --path the CLI says what to add; without --duration a path shorter than 25 s runs to its end."""
    from nonholo_pin.cli import build_parser, main
    from nonholo_pin.cli.track import build_scenario

    assert main(["track", "--reference", "path", "--out", str(tmp_path / "x")]) == 2
    assert "--reference path needs --path FILE" in capsys.readouterr().err and not (tmp_path / "x").exists()
    args = build_parser().parse_args(["track", "--reference", "path", "--path", str(EXAMPLES / "waypoints.csv")])
    reference = build_scenario(args)[1]
    assert args.duration == pytest.approx(reference.duration, rel=1e-15) and reference.duration < 25.0
    args = build_parser().parse_args(["track"])
    build_scenario(args)
    assert args.duration == 25.0  # a circle keeps the default
