"""The feasibility filter: its affine maps against the library's constrained dynamics and ground loads, its QP
against a brute-force search, the direction kept under saturation, the run with the filter on and off."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import nonholo_pin as nh
from nonholo_pin.control.actuation import actuation_matrix
from nonholo_pin.control.feasibility import VIOLATION_TOL, FeasibilityFilter, feasibility_problem
from nonholo_pin.control.feasible_set import constrained_maps, friction_use_exact, scale_into_box
from nonholo_pin.model.dynamics import constrained_forward_dynamics
from nonholo_pin.model.friction import friction_use, wheel_forces
from nonholo_pin.model.limits import actuator_limits, torque_limits
from nonholo_pin.model.loads import GroundLoads

MU = 0.8


@pytest.fixture(scope="module", params=["diffdrive", "tiago_no_hand"])
def setup(request):
    robot = nh.load_robot(request.param)
    B, names = actuation_matrix(robot, None)
    loads = GroundLoads(robot)
    bound = torque_limits("urdf", actuator_limits(robot, names))
    return robot, B, loads, bound


@pytest.fixture(scope="module")
def diffdrive_filter():
    robot = nh.load_robot("diffdrive")
    B, names = actuation_matrix(robot, None)
    loads = GroundLoads(robot)
    bound = torque_limits("urdf", actuator_limits(robot, names))
    return robot, B, loads, bound, FeasibilityFilter(robot, loads, B, bound, mu=MU)


def _state(robot, rng, speed=1.0):
    q = robot.random_configuration(rng)
    v = robot.null_space(q) @ (speed * rng.normal(size=robot.nv - robot.m))  # on the manifold: J v = 0
    return q, v


def _library(robot, B, loads, q, v, tau):
    """(a, lambda, N, friction use) of the library's own constrained dynamics and ground loads at tau."""
    a, lam = constrained_forward_dynamics(robot.model, robot.model.createData(), q, v, B @ tau,
                                          robot.constraint_jacobian(q), robot.constraint_drift(q, v))
    N = loads.normal_forces(q, v, a)
    k = len(robot.wheels)
    use = friction_use(wheel_forces(robot.constraints, lam, N[None, :k]), N[None, :k], MU)[0]
    return a, lam, N, use


def test_affine_maps_match_constrained_dynamics_and_ground_loads(setup):
    robot, B, loads, bound = setup
    filt = FeasibilityFilter(robot, loads, B, bound, mu=MU)
    rng = np.random.default_rng(0)
    for _ in range(10):
        q, v = _state(robot, rng)
        tau = 3.0 * rng.normal(size=B.shape[1])
        m = filt.maps(q, v)
        a, lam, N, use = _library(robot, B, loads, q, v, tau)
        assert np.abs(m["a0"] + m["A"] @ tau - a).max() <= 1e-10 * (1 + np.abs(a).max())
        assert np.abs(m["lam0"] + m["L"] @ tau - lam).max() <= 1e-10 * (1 + np.abs(lam).max())
        assert np.abs(m["N0"] + m["SN"] @ tau - N).max() <= 1e-10 * (1 + np.abs(N).max())
        k = len(robot.wheels)
        mine = friction_use_exact(filt.rows, lam, N[:k], MU)
        assert np.allclose(mine, use, rtol=1e-12, atol=0.0)
        # the generic Schur-complement maps (a second algorithm) agree with the reduced ones
        D = pin.crba(robot.model, robot.model.createData(), q)
        D = np.triu(D) + np.triu(D, 1).T
        h = pin.nonLinearEffects(robot.model, robot.model.createData(), q, v)
        a0, A, lam0, L, Pc = constrained_maps(D, h, B, robot.constraint_jacobian(q), robot.constraint_drift(q, v))
        assert np.abs(A - m["A"]).max() <= 1e-10 * (1 + np.abs(A).max())
        assert np.abs(L - m["L"]).max() <= 1e-10 * (1 + np.abs(L).max())
        H = B.T @ Pc @ B  # Gauss's metric: ||a(tau) - a(tau')||_D^2 = (tau - tau')^T H (tau - tau')
        assert np.abs(H - m["H"]).max() <= 1e-10 * (1 + np.abs(H).max())


def _grid_measure(filt, m, taus, mu_k):
    """Largest row violation (N) of each torque in ``taus`` (n, r): circular cones of radius mu_k (inside the
    filter's polygon), floors and barrier, from the maps."""
    y = np.column_stack((taus, np.ones(len(taus)))) @ m["K"].T
    nl, ns, kw = filt._m, len(filt.floor), filt.kw
    lam, N = y[:, :nl], y[:, nl: nl + ns]
    rows = filt.rows
    Nw = N[:, :kw]
    forces = np.empty((len(taus), kw, 2))
    for i, (kl, kt, s, j) in enumerate(zip(rows.long, rows.lat, rows.lat_sign, rows.partner)):
        rho = np.ones(len(taus))
        if j >= 0:
            Ni, Nj = np.maximum(Nw[:, i], 0), np.maximum(Nw[:, j], 0)
            rho = np.divide(Ni, Ni + Nj, out=np.full(len(taus), 0.5), where=Ni + Nj > 0)
        forces[:, i, 0], forces[:, i, 1] = lam[:, kl], s * rho * lam[:, kt]
    cone = np.hypot(forces[..., 0], forces[..., 1]) - mu_k * Nw
    worst = np.maximum(cone.max(axis=1), (filt.floor - N).max(axis=1))
    if y.shape[1] > nl + ns:
        worst = np.maximum(worst, y[:, nl + ns:].max(axis=1))
    return worst


def test_qp_against_brute_force_on_random_states(diffdrive_filter):
    """No torque of a dense grid over the box that meets every row is closer to the target than the filter's
    answer; where no torque meets them, none of the grid violates less."""
    robot, B, loads, bound, filt = diffdrive_filter
    rng = np.random.default_rng(3)
    g = np.linspace(-1.0, 1.0, 301)
    grid = np.array(np.meshgrid(g * bound[0], g * bound[1])).reshape(2, -1).T
    spacing = 2 * bound / 300
    mu_k = filt.mu_eff * math.cos(math.pi / filt.facets)  # the polygon's inscribed circle
    seen = {"qp": 0, "infeasible": 0}
    for _ in range(60):
        q, v = _state(robot, rng, speed=rng.uniform(0.2, 2.5))
        tau_p = rng.uniform(-4, 4, 2) * bound
        m = filt.maps(q, v)
        alpha, tau_s = scale_into_box(m["tau_b"], tau_p, filt.lo, filt.hi)
        if filt.violation(m, tau_s) <= VIOLATION_TOL:
            continue  # the closed form answers: the direction test covers it
        before = filt.infeasible
        tau, _, changed = filt(q, v, tau_p)
        assert changed
        measure = _grid_measure(filt, m, grid, mu_k)
        if filt.infeasible == before:
            seen["qp"] += 1
            assert filt.violation(m, tau) <= VIOLATION_TOL
            ok = measure <= 0.0
            if ok.any():
                d = grid[ok] - tau_s
                best = np.einsum("ij,jk,ik->i", d, m["H"], d).min()
                mine = (tau - tau_s) @ m["H"] @ (tau - tau_s)
                # grid resolution: a feasible grid point lies within one spacing of the grid's optimum
                slack = 2 * math.sqrt(best) * math.sqrt(spacing @ m["H"] @ spacing) + spacing @ m["H"] @ spacing
                assert mine <= best + slack
        else:
            seen["infeasible"] += 1
            # against the grid on the filter's own exact rows (cones of radius mu'): none violates less, to the
            # grid's resolution (a row moves by at most |G| spacing between grid points)
            exact = _grid_measure(filt, m, grid, filt.mu_eff)
            G = np.abs(m["K"][:, :-1]).max()
            assert filt.violation(m, tau) <= exact.min() + 1e-6
            assert filt.violation(m, tau) >= exact.min() - 2 * G * spacing.max() - 1e-9
    assert seen["qp"] >= 5  # the check ran on states where the QP decides
    assert seen["infeasible"] >= 1  # and on states where no torque meets every row


def test_direction_kept_when_only_the_box_binds(diffdrive_filter):
    """(V', W') of the filtered torque is the paper's scaled by alpha in (0, 1): the closed form against the
    library's constrained dynamics and a bisection on the box."""
    robot, B, loads, bound, filt = diffdrive_filter
    P = robot.vehicle.constant_projection
    rng = np.random.default_rng(5)
    done = 0
    for _ in range(200):
        q, v = _state(robot, rng, speed=0.3)
        tau_p = rng.uniform(-2.0, 2.0, 2) * bound
        m = filt.maps(q, v)
        alpha, tau_s = scale_into_box(m["tau_b"], tau_p, filt.lo, filt.hi)
        if alpha >= 1.0 or alpha <= 0.0 or filt.violation(m, tau_s) > VIOLATION_TOL:
            continue
        tau, _, changed = filt(q, v, tau_p)
        assert changed and np.array_equal(tau, tau_s)
        nu_p = P @ _library(robot, B, loads, q, v, tau_p)[0]
        nu_f = P @ _library(robot, B, loads, q, v, tau)[0]
        # parallel, same sense, scaled by alpha
        assert abs(nu_p[0] * nu_f[1] - nu_p[1] * nu_f[0]) <= 1e-9 * (1 + np.abs(nu_p).max() ** 2)
        assert nu_f @ nu_p > 0
        assert np.allclose(nu_f, alpha * nu_p, rtol=1e-9, atol=1e-9)
        # alpha is the largest scale inside the box: bisection on the segment where nu' = 0 at its start
        tau_b = m["tau_b"]
        assert np.abs(P @ _library(robot, B, loads, q, v, tau_b)[0]).max() <= 1e-9
        lo_, hi_ = 0.0, 1.0
        for _ in range(60):
            mid = 0.5 * (lo_ + hi_)
            inside = np.all(np.abs(tau_b + mid * (tau_p - tau_b)) <= bound)
            lo_, hi_ = (mid, hi_) if inside else (lo_, mid)
        assert alpha == pytest.approx(lo_, abs=1e-12)
        # clipping each actuator alone turns the acceleration (what the filter avoids)
        done += 1
    assert done >= 10


def test_filter_not_built_says_why():
    car = nh.load_robot("carlike")
    B, _ = actuation_matrix(car, None)
    assert "steered" in feasibility_problem(car, GroundLoads(car), B)
    dd = nh.load_robot("diffdrive")
    Ball, _ = actuation_matrix(dd, "all")
    assert "base" in feasibility_problem(dd, GroundLoads(dd), Ball)
    assert "stance" in feasibility_problem(dd, None, actuation_matrix(dd, None)[0])
    xy = nh.load_robot("diffdrive", root="xyyaw")
    assert "planar root" in feasibility_problem(xy, GroundLoads(xy), actuation_matrix(xy, None)[0])


def test_run_with_filter_keeps_friction_and_floors():
    """The issue's quoted start that tips and slips without the filter: with it, the run's own friction use and
    normal forces (the simulator's lambda and the ground balance) stay within the margin and the floor."""
    robot = nh.load_robot("diffdrive")
    ref = nh.Circle(radius=1.0, speed=0.5)
    offset = (1.927, -2.978, -2.5)
    off = nh.run_tracking(robot, ref, duration=3.0, offset=offset, feasibility="off")
    on = nh.run_tracking(robot, ref, duration=3.0, offset=offset)
    assert off.summary["slip_predicted"] and off.summary["tip_over_predicted"]
    s = on.summary
    assert s["feasibility"] == "on" and s["feasibility_infeasible_steps"] == 0
    assert s["feasibility_changed_fraction"] > 0.1
    assert np.nanmax(on.arrays["friction_use"]) <= 0.95 + 1e-6
    rest = GroundLoads(robot).at_rest()
    assert (on.arrays["normal_force"] >= 0.05 * rest - 1e-6).all()
    assert (np.abs(on.arrays["tau"]) <= np.asarray(s["torque_limits_applied"]) + 1e-12).all()


def test_filter_off_is_the_law_unfiltered():
    """feasibility='off' runs the law as it is: the same arrays, bit for bit, as the simulator stepping the law
    directly (no filter anywhere), and as a run where the filter cannot be built."""
    from nonholo_pin.sim.plant_options import KKTPlantOptions
    from nonholo_pin.sim.scenario import initial_state
    from nonholo_pin.sim.simulator import simulate

    robot = nh.load_robot("diffdrive")
    ref = nh.Circle(radius=1.0, speed=0.5)
    law = nh.MotionForceController(robot, ref, torque_limits="urdf")
    run = nh.run_tracking(robot, ref, law, duration=1.0, offset=(1.0, -2.0, 2.0), feasibility="off")
    q0, v0 = initial_state(robot, ref, (1.0, -2.0, 2.0))
    plant = KKTPlantOptions().build(robot, law.B, 0.8)
    log = simulate(plant, law, q0, v0, 1.0, 1e-3)
    assert run.summary["saturated_fraction"] > 0  # the law's own clipping acted
    for key in ("q", "v", "tau", "lam"):
        assert np.array_equal(run.arrays[key], getattr(log, key)), key
    assert run.summary["feasibility"] == "off" and run.summary["feasibility_changed_fraction"] is None
    car = nh.load_robot("carlike")
    sine = nh.make_reference("sine", vehicle=car.vehicle) if hasattr(nh, "make_reference") else None
    if sine is not None:
        a = nh.run_tracking(car, sine, duration=0.5)
        b = nh.run_tracking(car, sine, duration=0.5, feasibility="off")
        assert a.summary["feasibility"] == "off" and "steered" in a.summary["feasibility_reason"]
        assert np.array_equal(a.arrays["tau"], b.arrays["tau"])


@pytest.mark.parametrize("kw, what", [({"feasibility": "maybe"}, "feasibility"),
                                      ({"friction_margin": 1.0}, "friction_margin"),
                                      ({"normal_floor": -0.1}, "normal_floor")])
def test_bad_feasibility_options_refused(kw, what):
    robot = nh.load_robot("diffdrive")
    with pytest.raises(nh.OptionError, match=what):
        nh.run_tracking(robot, nh.Circle(), duration=0.1, **kw)


def _cli(*args, timeout=300):
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-m", "nonholo_pin", *args], capture_output=True, text=True,
                          timeout=timeout)


@pytest.mark.parametrize("args, words", [
    (("track", "--feasibility", "maybe"), ["invalid choice", "maybe"]),
    (("track", "--friction-margin", "1.5"), ["friction_margin", "[0, 1)"]),
    (("track", "--normal-floor=-0.1"), ["normal_floor", "[0, 1)"]),
    (("track", "--normal-floor", "x"), ["invalid float value"]),
    (("sweep", "--offsets", "random:0:3", "--out", "never"), ["N >= 1"]),
    (("sweep", "--offsets", "random:5", "--out", "never"), ["random:N:RADIUS"]),
    (("sweep", "--offsets", "random:5:-1", "--out", "never"), ["radius > 0"]),
    (("sweep", "--offsets", "0,0.1,0", "--friction-margin", "2", "--out", "never"), ["case 0", "friction_margin"]),
    (("sweep", "--offsets", "0,0.1,0", "--normal-floor", "1", "--out", "never"), ["case 0", "normal_floor"]),
])
def test_cli_refuses_bad_feasibility_and_random_offsets(args, words, tmp_path):
    res = _cli(*[str(tmp_path / a) if a == "never" else a for a in args])
    assert res.returncode == 2, res.stderr
    assert "Traceback" not in res.stderr
    for w in words:
        assert w in res.stderr, res.stderr
    assert not (tmp_path / "never").exists()


def test_random_offsets_uniform_in_the_disc():
    from nonholo_pin.cli.sweep_cases import random_offsets

    n, R = 4000, 3.0
    off = np.array(random_offsets(n, R, seed=7))
    r2 = (off[:, 0] ** 2 + off[:, 1] ** 2) / R**2
    assert r2.max() <= 1.0
    # uniform in area: r^2 / R^2 is uniform on [0, 1] (mean 1/2, sd 1/sqrt(12 n)); the heading on [-pi, pi)
    assert abs(r2.mean() - 0.5) < 4 / math.sqrt(12 * n)
    assert abs(off[:, 2].mean()) < 4 * math.pi / math.sqrt(3 * n)
    assert off[:, 2].min() >= -math.pi and off[:, 2].max() < math.pi
    # the angle about the centre is uniform too: as many starts left of the centre as right of it
    assert abs(np.mean(off[:, 0] > 0) - 0.5) < 4 * 0.5 / math.sqrt(n)
    assert random_offsets(5, R, 7) == random_offsets(5, R, 7) != random_offsets(5, R, 8)


def test_basin_sweep_without_kz(tmp_path):
    """An offsets-only sweep needs no --kz (track's default) and draws its map."""
    import csv

    out = tmp_path / "basin"
    res = _cli("sweep", "--offsets", "random:3:1", "--seed", "3", "--duration", "0.3", "--workers", "0",
               "--feasibility", "off", "--save-runs", "--out", str(out))
    assert res.returncode == 0, res.stderr
    rows = list(csv.DictReader(open(out / "results.csv")))
    from nonholo_pin.cli.sweep_cases import random_offsets

    assert [tuple(float(x) for x in r["offset"].split(",")) for r in rows] == random_offsets(3, 1.0, 3)
    import json

    summaries = sorted(out.glob("cases/*/summary.json"))
    assert len(summaries) == 3
    assert all(json.loads(p.read_text())["Kz_per_s"] == [10.0, 10.0] for p in summaries)  # track's default
    assert (out / "summary.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _row_values(filt, m, tau, mu_k):
    """Every exact row at tau (N, <= 0 where met): circular cones of radius mu_k, floors, barrier."""
    y = m["K"] @ np.append(tau, 1.0)
    nl, ns = filt._m, len(filt.floor)
    lam, N = y[:nl], y[nl: nl + ns]
    rows, out = filt.rows, []
    for i, (kl, kt, s, j) in enumerate(zip(rows.long, rows.lat, rows.lat_sign, rows.partner)):
        rho = 1.0
        if j >= 0:
            Ni, Nj = max(N[i], 0.0), max(N[j], 0.0)
            rho = Ni / (Ni + Nj) if Ni + Nj > 0 else 0.5
        out.append(math.hypot(lam[kl], s * rho * lam[kt]) - mu_k * N[i])
    return np.concatenate((out, filt.floor - N, y[nl + ns:]))


def test_qp_against_scipy_on_tiago():
    """tiago_no_hand (12 actuators): no torque that a general nonlinear solver (SLSQP) finds inside the exact rows
    (cones of the polygon's inscribed circle) is closer to the target than the filter's answer."""
    from scipy.optimize import minimize

    robot = nh.load_robot("tiago_no_hand")
    B, names = actuation_matrix(robot, None)
    loads = GroundLoads(robot)
    bound = torque_limits("urdf", actuator_limits(robot, names))
    filt = FeasibilityFilter(robot, loads, B, bound, mu=MU)
    mu_k = filt.mu_eff * math.cos(math.pi / filt.facets)
    rng = np.random.default_rng(11)
    checked = seen_beyond = 0
    for _ in range(10):
        q, v = _state(robot, rng, speed=rng.uniform(0.2, 1.5))
        tau_p = rng.uniform(-3, 3, B.shape[1]) * bound
        m = filt.maps(q, v)
        _, tau_s = scale_into_box(m["tau_b"], tau_p, filt.lo, filt.hi)
        # the torque of zero base acceleration with the free joints' accelerations as commanded (docs/feasibility.md,
        # "Direction"), from the maps: beyond the box, the filter starts from the law's torque clipped per actuator
        PA, a0 = m["nu_dot"][:, :-1], m["nu_dot"][:, -1]
        want = PA @ tau_p + a0
        want[:2] = 0.0
        tau_b = np.linalg.solve(PA, want - a0)
        beyond = bool(np.any(np.abs(tau_b) > bound))
        if beyond:
            tau_s = np.clip(tau_p, -bound, bound)
            seen_beyond += 1
        if filt.violation(m, tau_s) <= VIOLATION_TOL:
            continue
        before = filt.infeasible
        tau, _, _ = filt(q, v, tau_p)
        if filt.infeasible != before:
            continue
        H = m["H"]
        res = minimize(lambda x: (x - tau_s) @ H @ (x - tau_s), tau, jac=lambda x: 2 * H @ (x - tau_s),
                       bounds=list(zip(-bound, bound)), method="SLSQP", options={"maxiter": 300, "ftol": 1e-12},
                       constraints=[{"type": "ineq", "fun": lambda x: -_row_values(filt, m, x, mu_k)}])
        if not res.success or _row_values(filt, m, res.x, mu_k).max() > 1e-6:
            continue
        mine = (tau - tau_s) @ H @ (tau - tau_s)
        assert filt.violation(m, tau) <= VIOLATION_TOL
        assert mine <= res.fun * (1 + 1e-6) + 1e-9
        checked += 1
    assert checked >= 3 and seen_beyond >= 1


def test_a_free_joint_beyond_its_bound_keeps_the_base_command_as_clipping_does():
    """tiago_no_hand, a head joint commanded at 1.5x its bound: no torque keeps the base's direction with the free
    joints as commanded, and the filter answers with the law's torque clipped per actuator (where that meets every
    row), not with the zero-base-acceleration torque clipped (which would drop the base's command)."""
    robot = nh.load_robot("tiago_no_hand")
    B, names = actuation_matrix(robot, None)
    bound = torque_limits("urdf", actuator_limits(robot, names))
    filt = FeasibilityFilter(robot, GroundLoads(robot), B, bound, mu=MU)
    head = next(i for i, n in enumerate(names) if "head_2" in n)
    rng = np.random.default_rng(21)
    checked = 0
    for _ in range(10):
        q, v = _state(robot, rng, speed=0.2)
        m = filt.maps(q, v)
        PA, a0 = m["nu_dot"][:, :-1], m["nu_dot"][:, -1]
        want = a0.copy()
        want[:2] += (0.3, 0.2)  # the base's (V', W'), the free joints at their zero-torque acceleration
        tau_p = np.linalg.solve(PA, want - a0)
        tau_p[head] = 1.5 * bound[head]
        clipped = np.clip(tau_p, -bound, bound)
        if filt.violation(m, clipped) > VIOLATION_TOL:
            continue
        tau, _, changed = filt(q, v, tau_p)
        assert changed and np.abs(tau - clipped).max() <= 1e-12
        base = (PA @ tau + a0)[:2]
        assert np.linalg.norm(base - (PA @ clipped + a0)[:2]) <= 1e-9
        checked += 1
    assert checked >= 3
