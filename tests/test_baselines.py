"""The baselines (Kanayama's law; Fierro-Lewis computed torque; wheel-speed PI): the kinematic law against
finite differences and its linearisation, convergence on pure unicycle kinematics at the designed rate, the
computed-torque layer's exact exponential, the logged fields, and the refusals."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin
import pytest

import nonholo_pin as nh
from nonholo_pin.control.baselines import (
    ALL_CONTROLLERS,
    FierroLewisController,
    KinematicPIDController,
    error_rate,
    kanayama,
    kanayama_linearisation,
    kanayama_rate,
    make_controller,
    matched_gains,
    robot_frame_error,
)
from nonholo_pin.control.controller import MotionForceController
from nonholo_pin.sim.constrained_plant import ConstrainedPlant
from nonholo_pin.sim.scenario import initial_state
from nonholo_pin.sim.simulator import simulate

V, RADIUS = 0.5, 1.0
#: The paper's default design: k1 = 1, double pole at -1.5 in s-time; |u1d| = 0.5 on both shipped references
#: (circle: yaw rate V / R; sine: progress along x), so its slowest designed rate is min(1, 1.5 * 0.5).
B_DESIGN = 0.75
PAPER_GAINS = nh.gains_from_poles([-1.5, -1.5], 1.0)


def _circle_pose(t):
    """Counter-clockwise circle about the origin, at (0, -R) heading +x at t = 0 (closed form)."""
    w = V / RADIUS
    return np.array([RADIUS * math.sin(w * t), -RADIUS * math.cos(w * t), w * t]), V, w


def _line_pose(t):
    return np.array([V * t, 0.0, 0.0]), V, 0.0


def _unicycle_errors(ref, gains, start_offset, duration=20.0, dt=1e-3):
    """RK4 of the pure unicycle x' = v cos th, y' = v sin th, th' = omega under Kanayama's law; e(t) (N+1, 3)."""
    kx, ky, kth = gains

    def f(t, s):
        s_r, v_r, w_r = ref(t)
        v, w = kanayama(robot_frame_error(s, s_r), v_r, w_r, kx, ky, kth)
        return np.array([v * math.cos(s[2]), v * math.sin(s[2]), w])

    s = ref(0.0)[0] + np.asarray(start_offset, dtype=float)
    out = [robot_frame_error(s, ref(0.0)[0])]
    for k in range(int(round(duration / dt))):
        t = k * dt
        k1 = f(t, s)
        k2 = f(t + dt / 2, s + dt / 2 * k1)
        k3 = f(t + dt / 2, s + dt / 2 * k2)
        k4 = f(t + dt, s + dt * k3)
        s = s + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        out.append(robot_frame_error(s, ref(t + dt)[0]))
    return np.array(out)


# ------------------------------------------------------------------------ the kinematic law
def test_error_rate_and_law_rate_match_finite_differences_along_a_motion():
    """Robot and reference move on arbitrary smooth (v, omega) profiles (closed-form unicycle integrals are not
    needed: both poses are integrated finely); e' and (v_c', omega_c') against central differences, 1e-6."""
    rng = np.random.default_rng(4)
    kx, ky, kth = 1.3, 2.1, 2.7
    v = lambda t: 0.4 + 0.2 * math.sin(1.3 * t)  # noqa: E731
    w = lambda t: -0.3 + 0.5 * math.cos(0.7 * t)  # noqa: E731
    v_r = lambda t: 0.6 + 0.1 * math.cos(0.9 * t)  # noqa: E731
    w_r = lambda t: 0.4 * math.sin(0.5 * t)  # noqa: E731
    v_r_dot = lambda t: -0.09 * math.sin(0.9 * t)  # noqa: E731
    w_r_dot = lambda t: 0.2 * math.cos(0.5 * t)  # noqa: E731

    def poses(t_end, h=1e-5):
        s, s_r = rng_start.copy(), rng_start_r.copy()
        n = int(round(t_end / h))
        for k in range(n):  # midpoint rule, fine steps: error O(h^2) ~ 1e-10
            t = (k + 0.5) * h
            th, th_r = s[2] + 0.5 * h * w(t), s_r[2] + 0.5 * h * w_r(t)
            s += h * np.array([v(t) * math.cos(th), v(t) * math.sin(th), w(t)])
            s_r += h * np.array([v_r(t) * math.cos(th_r), v_r(t) * math.sin(th_r), w_r(t)])
        return s, s_r

    rng_start = rng.normal(size=3)
    rng_start_r = rng_start + np.array([0.3, -0.2, 0.4])
    t0, d = 0.3, 1e-3
    sm, srm = poses(t0 - d)
    s0, sr0 = poses(t0)
    sp, srp = poses(t0 + d)
    e = robot_frame_error(s0, sr0)
    fd = (robot_frame_error(sp, srp) - robot_frame_error(sm, srm)) / (2 * d)
    e_dot = error_rate(e, v(t0), w(t0), v_r(t0), w_r(t0))
    assert np.abs(e_dot - fd).max() <= 1e-6
    def law(tt, ss, ssr):
        return np.array(kanayama(robot_frame_error(ss, ssr), v_r(tt), w_r(tt), kx, ky, kth))

    fd_law = (law(t0 + d, sp, srp) - law(t0 - d, sm, srm)) / (2 * d)
    rate = kanayama_rate(e, e_dot, v_r(t0), w_r(t0), v_r_dot(t0), w_r_dot(t0), kx, ky, kth)
    assert np.abs(np.array(rate) - fd_law).max() <= 1e-6


def test_the_law_at_zero_error_is_the_reference_and_its_linearisation_matches_finite_differences():
    kx, ky, kth, v_r, w_r = 1.5, 1.25, 3.0, 0.5, 0.5
    assert kanayama(np.zeros(3), v_r, w_r, kx, ky, kth) == pytest.approx((v_r, w_r), abs=1e-15)

    def closed_loop(e):
        v, w = kanayama(e, v_r, w_r, kx, ky, kth)
        return error_rate(e, v, w, v_r, w_r)

    h = 1e-6
    fd = np.column_stack([(closed_loop(h * ei) - closed_loop(-h * ei)) / (2 * h) for ei in np.eye(3)])
    assert np.abs(kanayama_linearisation(v_r, w_r, kx, ky, kth) - fd).max() <= 1e-8


@pytest.mark.parametrize("reference", [nh.Circle(radius=RADIUS, speed=V), nh.SinePath(speed=V)], ids=["circle", "sine"])
def test_matched_gains_place_the_linearisation_at_the_papers_slowest_rate(reference):
    """(s + 2b)(s + b)^2 with b = the paper's slowest designed rate (computed by hand above)."""
    g = matched_gains(PAPER_GAINS, 10.0, reference)
    assert g.bandwidth == pytest.approx(B_DESIGN, rel=1e-12)
    eig = np.sort(np.linalg.eigvals(kanayama_linearisation(g.v_ref, g.omega_ref, g.kx, g.ky, g.kth)).real)
    assert eig == pytest.approx([-2 * B_DESIGN, -B_DESIGN, -B_DESIGN], abs=1e-6)
    assert g.K4.tolist() == [10.0, 10.0] and g.pi_rate.tolist() == [10.0, 10.0]
    Kp, Ki = g.pi_gains(np.array([0.02, 0.03]))
    for m, kp, ki in zip((0.02, 0.03), Kp, Ki):  # m s^2 + Kp s + Ki has its double root at -Kz
        assert np.roots([m, kp, ki]) == pytest.approx([-10.0, -10.0], abs=1e-5)


@pytest.mark.parametrize("ref,reference", [(_circle_pose, nh.Circle(radius=RADIUS, speed=V)),
                                           (_line_pose, nh.SinePath(amplitude=0.0, speed=V))], ids=["circle", "line"])
def test_kanayama_on_pure_unicycle_kinematics_converges_at_the_linearised_rate(ref, reference):
    """From 5 cm / 0.03 rad off, |e| decays over [10 s, 20 s] at the linearisation's slowest rate b within 20 %
    (a double pole: t e^(-b t) makes the fitted rate about 9 % low on that window)."""
    g = matched_gains(PAPER_GAINS, 10.0, reference)
    e = np.linalg.norm(_unicycle_errors(ref, (g.kx, g.ky, g.kth), (0.0, 0.05, 0.03)), axis=1)
    rate = -math.log(e[20000] / e[10000]) / 10.0
    assert rate == pytest.approx(B_DESIGN, rel=0.2)


def test_matched_gains_refuse_a_bandwidth_below_the_yaw_rate_and_a_reference_that_does_not_move_forward():
    slow = nh.gains_from_poles([-0.5, -0.5], 1.0)  # b = 0.25 < omega_r = 0.5
    with pytest.raises(nh.GainError) as err:
        matched_gains(slow, 10.0, nh.Circle(radius=RADIUS, speed=V))
    assert err.value.gain == "bandwidth" and err.value.value == pytest.approx(0.25)
    with pytest.raises(nh.GainError) as err:
        matched_gains(PAPER_GAINS, 10.0, nh.SinePath(speed=-0.5))
    assert err.value.gain == "v_ref" and err.value.value < 0


# ------------------------------------------------------------------------ on the robot
@pytest.fixture(scope="module")
def planar():
    return nh.load_robot("diffdrive", root="planar")


def _paper(robot, reference=None, **kw):
    reference = reference or nh.Circle()
    q0, _ = initial_state(robot, reference, (0.0, 0.5, 0.3))
    return MotionForceController(robot, reference, q_hold=q0, **kw), q0


def _on_manifold_state(robot, rng):
    q = robot.random_configuration(rng, xy_range=1.0)
    R = robot.null_space(q)
    return q, R @ rng.normal(size=R.shape[1])


def test_computed_torque_makes_nu_track_nu_c_exponentially_at_K4(diffdrive):
    """The law evaluated at every RK4 stage (a continuous-time law), unbounded torques, exact model:
    nu - nu_c = exp(-K4 t) (nu - nu_c)(0) to 1e-6 over 1 s, on both root coordinates."""
    paper, q0 = _paper(diffdrive)
    law = FierroLewisController(paper)
    plant = ConstrainedPlant(diffdrive, paper.B)
    outputs = []

    def control(t, q, v):
        out = law.step(t, q, v)
        outputs.append(out)
        return out.tau

    log = simulate(plant, control, q0, np.zeros(diffdrive.nv), 1.0, 1e-3, sampling="stage", stage_controller=law)
    z = np.array([o.z for o in outputs])
    assert np.abs(z[0]).max() > 0.1  # starts far from nu_c (at rest, 0.5 m off)
    predicted = np.exp(-10.0 * log.t)[:, None] * z[0]
    assert np.abs(z - predicted).max() <= 1e-6


def test_fierro_lewis_torque_solves_the_reduced_dynamics(planar):
    """B_bar tau = M_bar nu'_des + V_bar nu + G_bar with M_bar = R^T D R from CRBA and R^T (C v + G) from
    nonLinearEffects (R constant in the planar root's body coordinates: R' = 0), 1e-9 relative."""
    paper, _ = _paper(planar)
    law = FierroLewisController(paper)
    rng = np.random.default_rng(7)
    for _ in range(5):
        q, v = _on_manifold_state(planar, rng)
        t = float(rng.uniform(0, 10))
        x, x_d, y, v_b, nu, nu_c, nu_c_dot = law._kinematics(t, q, v, need_rate=True)
        nu_dot_des, _ = law.desired_acceleration(q, v_b, nu, nu_c, nu_c_dot)
        tau = law.step(t, q, v).tau
        R = planar.null_space(q)
        D = pin.crba(planar.model, planar.data, q)
        D = np.triu(D) + np.triu(D, 1).T
        lhs = R.T @ (D @ R @ nu_dot_des + pin.nonLinearEffects(planar.model, planar.data, q, v))
        assert np.abs(R.T @ paper.B @ tau - lhs).max() <= 1e-9 * max(1.0, np.abs(lhs).max())


@pytest.mark.parametrize("name", ["fierro-lewis", "kinematic-pid"])
def test_logged_fields_match_the_papers_chained_values_and_the_plants_lambda(planar, name):
    """x, x_d, y equal the paper's at the same state (a second implementation of the transform's read-out); lam
    equals the KKT plant's multipliers under the applied tau (on the manifold, where Baumgarte's term is 0)."""
    paper, _ = _paper(planar, nh.SinePath())
    law = make_controller(name, paper)
    plant = ConstrainedPlant(planar, paper.B)
    rng = np.random.default_rng(11)
    for _ in range(5):
        q = planar.configuration(*(rng.uniform(-1, 1, 2)), rng.uniform(-0.5, 0.5))  # x-aligned: |th| small
        R = planar.null_space(q)
        v = R @ rng.normal(size=R.shape[1])
        t = float(rng.uniform(0, 10))
        out, ref = law.step(t, q, v), paper.step(t, q, v)
        for key in ("x", "x_d", "y"):
            assert getattr(out, key) == pytest.approx(getattr(ref, key), abs=1e-12)
        assert out.lam == pytest.approx(plant.acceleration(q, v, out.tau)[1], abs=1e-8)
        assert out.z == pytest.approx(out.u - out.u_c, abs=1e-15)
        assert out.u[:2] == pytest.approx(planar.vehicle.inputs_from_velocity(q, v)[:2], abs=1e-12)


def test_pi_actuator_inertia_is_the_kinetic_energy_of_one_wheel_turning(planar):
    """M_ii = 2 T for phi_i' = 1, phi_j' = 0 on the manifold, T from pinocchio.computeKineticEnergy."""
    paper, q0 = _paper(planar)
    law = KinematicPIDController(paper)
    M = law.actuator_inertia(q0)
    R = planar.null_space(q0)
    for i in range(2):
        nu = np.linalg.solve(law.A, np.eye(2)[i])
        T = pin.computeKineticEnergy(planar.model, planar.data, q0, R @ nu)
        assert M[i] == pytest.approx(2 * T, rel=1e-12)


def test_pi_stage_evaluations_do_not_advance_the_integrator(planar):
    paper, q0 = _paper(planar)
    a, b = KinematicPIDController(paper), KinematicPIDController(paper)
    rng = np.random.default_rng(2)
    states = [_on_manifold_state(planar, rng) for _ in range(4)]
    for k, (q, v) in enumerate(states):
        t = 1e-3 * k
        a(t + 5e-4, q, v)  # what RK4 stages call
        a(t + 5e-4, *states[0])
        assert np.array_equal(a.step(t, q, v).tau, b.step(t, q, v).tau)


def test_pi_integrator_sums_the_speed_error_over_the_sample_spacing(planar):
    """tau = Kp e + Ki sum_k h_k e_k: two steps at the same state, h apart, differ by Ki h e (unclipped)."""
    paper, q0 = _paper(planar)
    law = KinematicPIDController(paper)
    t, h = 0.0, 0.01
    v = np.zeros(planar.nv)
    law.step(t, q0, v)
    tau1 = law.step(t + h, q0, v).tau  # the reference moved by h: its set point too
    e = law.A @ law._kinematics(t + h, q0, v, need_rate=False)[5]  # speed error at rest: the set point itself
    assert tau1 == pytest.approx(law.Kp * e + law.Ki * h * e, rel=1e-12)  # the first step integrates over h = 0


@pytest.mark.parametrize("name", ["fierro-lewis", "kinematic-pid"])
def test_the_law_uses_each_gain_where_kanayama_puts_it(planar, name):
    """nu_c at a state with an error on every axis, against Kanayama's law written out here with gains chosen
    apart (kx = 1.1, ky = 2.3, kth = 3.7): v_c = v_r cos e3 + kx e1, omega_c = omega_r + v_r (ky e2 + kth sin e3),
    with e the reference pose seen from the robot's and (v_r, omega_r) the circle's (0.5 m/s, 0.5 rad/s)."""
    paper, _ = _paper(planar)
    g = matched_gains(PAPER_GAINS, 10.0, nh.Circle())
    gains = type(g)(**{**g.__dict__, "kx": 1.1, "ky": 2.3, "kth": 3.7})
    law = make_controller(name, paper, gains=gains)
    t = 1.3
    x_r, y_r, th_r = _circle_pose(t)[0]
    x, y, th = x_r - 0.2, y_r + 0.1, th_r - 0.3  # world offsets of the robot from the reference
    q = planar.configuration(x, y, th)
    dx, dy = x_r - x, y_r - y
    e1, e2, e3 = math.cos(th) * dx + math.sin(th) * dy, -math.sin(th) * dx + math.cos(th) * dy, th_r - th
    out = law.step(t, q, np.zeros(planar.nv))
    assert out.u_c[:2] == pytest.approx([V * math.cos(e3) + 1.1 * e1,
                                         V / RADIUS + V * (2.3 * e2 + 3.7 * math.sin(e3))], rel=1e-12)


def test_pi_holds_its_integrator_while_the_clip_acts_along_the_error(planar):
    """Conditional integration: with 0.05 N m motors and the robot at rest 0.5 m off, every step asks more than
    the bound in the direction of the speed error, so the integral stays 0 (the torque is the bound) however
    long it lasts; unbounded, the same steps integrate sum_k h e_k."""
    v = np.zeros(planar.nv)
    h = 1e-2
    clipped = KinematicPIDController(_paper(planar, torque_limits=0.05)[0])
    free = KinematicPIDController(_paper(planar)[0])
    q0 = _paper(planar)[1]
    errs = []
    for k in range(20):
        out = clipped.step(k * h, q0, v)
        assert out.saturated and np.abs(out.tau) == pytest.approx([0.05, 0.05], abs=1e-15)
        free.step(k * h, q0, v)
        errs.append(free.A @ free._kinematics(k * h, q0, v, need_rate=False)[5])  # the speed error at rest
    np.testing.assert_array_equal(clipped._I, np.zeros(2))
    assert free._I == pytest.approx(h * np.sum(errs[1:], axis=0), rel=1e-12)  # the first step integrates over 0
    assert np.abs(free._I).min() > 1e-3


# ------------------------------------------------------------------------ names and refusals
def test_make_controller_names():
    robot = nh.load_robot("diffdrive")
    paper, _ = _paper(robot)
    assert make_controller("paper", paper) is paper
    assert isinstance(make_controller("fierro-lewis", paper), FierroLewisController)
    assert isinstance(make_controller("kinematic-pid", paper), KinematicPIDController)
    with pytest.raises(nh.NonholoError) as err:
        make_controller("lqr", paper)
    assert err.value.known == ALL_CONTROLLERS
    for name in ALL_CONTROLLERS:
        assert name in str(err.value)


@pytest.mark.parametrize("name", ["fierro-lewis", "kinematic-pid"])
def test_car_like_is_refused_clearly(name):
    car = nh.load_robot("carlike")
    paper = MotionForceController(car, nh.SinePath(transform=car.vehicle.transform("car-x-aligned")))
    with pytest.raises(nh.VehicleError) as err:
        make_controller(name, paper)
    assert err.value.vehicle == "carlike" and err.value.controller == name


def test_pi_refuses_an_actuation_that_is_not_one_loop_per_motion_direction(planar):
    paper, _ = _paper(planar, actuated="all")
    with pytest.raises(nh.VehicleError):
        KinematicPIDController(paper)
    FierroLewisController(paper)  # computed torque works through the force split with any B


@pytest.mark.parametrize("K4", [[10.0, 0.0], [10.0, -1.0], [10.0]])
def test_fierro_lewis_refuses_k4_that_is_not_one_positive_rate_per_velocity(K4):
    """K4 is the decay rate of each of the k = 2 velocity errors of a differential drive with no free joint: a
    zero or negative rate, or a count other than k, is refused with the gains as given."""
    robot = nh.load_robot("diffdrive")
    paper, _ = _paper(robot)
    gains = dataclasses.replace(matched_gains(PAPER_GAINS, 10.0, nh.Circle()), K4=np.array(K4))
    with pytest.raises(nh.GainError) as err:
        FierroLewisController(paper, gains)
    assert err.value.gain == "K4" and err.value.value == K4 and "K4 must be 2 positive values" in str(err.value)


@pytest.mark.parametrize("name", ["fierro-lewis", "kinematic-pid"])
def test_torques_are_clipped_to_the_papers_bounds(planar, name):
    paper, q0 = _paper(planar, torque_limits=0.5)
    out = make_controller(name, paper).step(0.0, q0, np.zeros(planar.nv))  # 0.5 m off at rest: a large demand
    assert out.saturated and np.abs(out.tau).max() == pytest.approx(0.5, abs=1e-15)
