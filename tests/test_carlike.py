"""The car-like robot (n = 4): chained form vs closed-form car kinematics, steered rows, convergence,
and the least-squares force channel of the in-between actuation case (3 actuators, n - m = 2)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import nonholo_pin as nh
from nonholo_pin.control.force_reference import ConstraintForceAlongReference
from nonholo_pin.control.references import SinePath, check_reference
from nonholo_pin.model.chained import CarXAligned
from nonholo_pin.sim.scenario import run_tracking

from .test_chained import chain_rhs

L = 0.5


def car_kinematics(s, nu):
    """Closed-form car: x' = v cos th, y' = v sin th, th' = v tan(phi) / L, phi' = steering rate."""
    return np.array([nu[0] * np.cos(s[2]), nu[0] * np.sin(s[2]), nu[0] * np.tan(s[3]) / L, nu[1]])


@pytest.fixture(scope="module", params=["planar", "xyyaw"])
def car(request):
    return nh.load_robot("carlike", root=request.param)


def test_shipped_car_geometry(car):
    assert car.vehicle.name == "carlike" and car.vehicle.wheelbase == pytest.approx(L, abs=1e-12)
    assert car.m == 5 and car.nv - car.m == 2
    assert car.dropped_rows == ["wheel_right_joint:lateral"]
    assert not car.constant


def test_chained_form_against_closed_form_car_kinematics():
    tr = CarXAligned(wheelbase=L)
    rng = np.random.default_rng(60)
    h = 1e-6
    for _ in range(100):
        s = np.array([*rng.uniform(-2, 2, 2), rng.uniform(-1.0, 1.0), rng.uniform(-0.8, 0.8)])
        nu = rng.normal(size=2)
        u = tr.u_from_nu(s, nu)
        assert tr.nu_from_u(s, u) == pytest.approx(nu, abs=1e-12)
        assert tr.state_from_x(tr.psi(s)) == pytest.approx(s, abs=1e-12)
        sd = car_kinematics(s, nu)
        x_dot = (tr.psi(s + h * sd) - tr.psi(s - h * sd)) / (2 * h)
        assert np.abs(x_dot - chain_rhs(tr.psi(s), u)).max() <= 1e-6 * max(1, np.abs(x_dot).max())
        om_dot = (tr.omega1(s + h * sd) - tr.omega1(s - h * sd)) / (2 * h)
        assert np.abs(om_dot @ u - tr.omega1_dot_u(s, u)).max() <= 1e-6 * max(1, np.abs(om_dot @ u).max())
        du = rng.normal(size=2)
        assert tr.nu_dot(s, u, du) == pytest.approx(tr.omega1(s) @ du + tr.omega1_dot_u(s, u), abs=1e-10)


def test_robot_null_space_is_the_car_kinematics(car):
    rng = np.random.default_rng(61)
    h = 1e-6
    for _ in range(30):
        q = car.random_configuration(rng)
        nu = rng.normal(size=2)
        v = car.null_space(q) @ nu
        assert np.abs(car.constraint_jacobian(q) @ v).max() <= 1e-12
        s = car.vehicle_state(q)
        fd = (car.vehicle_state(pin.integrate(car.model, q, h * v))
              - car.vehicle_state(pin.integrate(car.model, q, -h * v))) / (2 * h)
        assert fd == pytest.approx(car_kinematics(s, nu), abs=1e-7)


def test_steered_rows_equal_the_frame_jacobian_rows(car):
    rng = np.random.default_rng(62)
    for _ in range(50):
        q = car.random_configuration(rng)
        v = rng.normal(size=car.nv)
        assert np.abs(car.constraint_jacobian(q) - car.constraint_jacobian_generic(q)).max() <= 1e-12
        assert np.abs(car.constraint_drift(q, v) - car.constraint_drift_generic(q, v)).max() <= 1e-12


@pytest.mark.parametrize("on_manifold", [True, False], ids=["on-manifold", "off-manifold"])
def test_steered_drift_equals_finite_differences(car, on_manifold):
    rng = np.random.default_rng(63)
    h = 1e-5
    for _ in range(30):
        q = car.random_configuration(rng)
        v = car.null_space(q) @ rng.normal(size=2) if on_manifold else rng.normal(size=car.nv)
        a = rng.normal(size=car.nv)

        def Jv(t):
            return car.constraint_jacobian(pin.integrate(car.model, q, t * v + 0.5 * t * t * a)) @ (v + t * a)

        fd = (Jv(h) - Jv(-h)) / (2 * h) - car.constraint_jacobian(q) @ a
        assert np.abs(fd - car.constraint_drift(q, v)).max() <= 1e-6


@pytest.fixture(scope="module")
def car_reference():
    return SinePath(transform=CarXAligned(wheelbase=L))


def test_sine_reference_passes_the_checks_for_the_car(car_reference):
    """Assumption 1's numbers for the sine path y = A sin(k x) at speed V (defaults A = 0.5, k = 0.5 1/m, V = 0.5
    m/s) on x = V t: u1d = x' = V is constant over 30 s, so D = V and |u1d - D| = 0, and the margin T must lie
    strictly between that 0 and |D|; (8) for n = 4 is checked with the other references (test_references.py)."""
    check = check_reference(car_reference, 30.0, 1e-3)
    assert check.u1_range == pytest.approx((0.5, 0.5), rel=1e-12) and check.D == pytest.approx(0.5, rel=1e-12)
    assert 0.0 < check.T < abs(check.D)  # |u1d - D| = 0 < T < |D|


def test_body_acceleration_is_the_time_derivative_of_the_admissible_velocity():
    """v_b = R_b(q) nu on the car (R_b changes with the steering angle, the spin rows with it): along
    q(s) = q (+) s v, nu(s) = nu + s nu', Vehicle.body_acceleration(q, v_b, nu, nu') equals d/ds R_b(q(s)) nu(s)
    by central differences (h = 1e-6), 1e-7 relative, at random states across the steering range."""
    car = nh.load_robot("carlike")
    rng = np.random.default_rng(8)
    h = 1e-6
    for _ in range(10):
        q = car.random_configuration(rng)
        nu, nu_dot = rng.normal(size=2), rng.normal(size=2)
        v = car.null_space(q) @ nu

        def vb(s):
            return car.null_space(pin.integrate(car.model, q, s * v)) @ (nu + s * nu_dot)

        fd = (vb(h) - vb(-h)) / (2 * h)
        got = car.vehicle.body_acceleration(q, v, nu, nu_dot)
        assert np.abs(got - fd).max() <= 1e-7 * max(1.0, np.abs(fd).max())


def test_sharp_car_reference_is_refused_at_the_steering_limit():
    sharp = SinePath(amplitude=1.0, wavenumber=3.0, transform=CarXAligned(wheelbase=L))  # curvature up to 9 1/m
    # closed form: tan(phi) = L y'' cos^3(th), tan(th) = y', y = A sin(k x), x = V t
    t = np.arange(0, 10.0005, 1e-3)
    kx = 3.0 * 0.5 * t
    phi = np.arctan(L * 9.0 * np.sin(kx) * np.cos(np.arctan(3.0 * np.cos(kx))) ** 3)
    first = t[np.argmax(np.abs(phi) > np.deg2rad(60.0))]
    with pytest.raises(nh.TrajectoryError, match=r"steering angle -?1\.\d+ rad is beyond 1\.0472 rad") as info:
        check_reference(sharp, 10.0, 1e-3)
    assert f"at t = {first:.6g} s" in str(info.value)


@pytest.fixture(scope="module")
def car_run(car_reference):
    robot = nh.load_robot("carlike")
    return run_tracking(robot, car_reference, nh.MotionForceController(robot, car_reference, torque_limits=None),
                        duration=25.0, dt=1e-3, offset=(0.0, 0.5, 0.3))


def test_car_converges_from_an_offset(car_run):
    """0.5 m lateral, 0.3 rad heading, at rest; triple pole at -1.5 (s-time), k1 = 1, Kz = 10."""
    a = car_run.arrays
    assert a["position_error"][-1] <= 1e-4
    assert abs(a["heading_error"][-1]) <= 1e-4
    assert np.abs(a["lam_controller"] - a["lam"]).max() <= 1e-8
    assert a["constraint_violation"].max() <= 1e-8
    assert np.abs(a["lam"][-1] - a["lam_d"][-1]).max() <= 1e-3


def test_least_squares_force_channel(car_reference):
    """r = 3 actuators (rear wheels, steering) for n - m = 2: one force direction is assignable.

    Ask for the reference constraint force plus a 3 N longitudinal force couple on the rear wheels
    (+3 N left, -3 N right: torque vectoring). The couple's yaw moment must be held by lateral forces,
    so only part of the request is assignable.
    The law meets the motion rows exactly and the force rows in least squares: the residual
    lambda - lambda_d is orthogonal to the assignable direction G = L B N at every step (the normal
    equations, checked here independently of the solver), and smaller than without the channel.
    """
    robot = nh.load_robot("carlike")
    extra = np.zeros(robot.m)
    extra[robot.constraint_labels.index("wheel_left_joint:longitudinal")] = 3.0
    extra[robot.constraint_labels.index("wheel_right_joint:longitudinal")] = -3.0
    holder = {}

    def lam_d(t):
        return holder["ref"](t) + extra

    from nonholo_pin.control.controller import MotionForceController

    probe = MotionForceController(robot, car_reference)
    q0 = robot.configuration_from_state(car_reference.transform.state_from_x(car_reference.evaluate(0.0)[0]))
    holder["ref"] = ConstraintForceAlongReference(probe, q0)
    run = run_tracking(robot, car_reference,
                       nh.MotionForceController(robot, car_reference, force_reference=lam_d, torque_limits=None),
                       duration=10.0, dt=1e-3, offset=(0.0, 0.2, 0.1))
    assert run.summary["force_case"] == "least-squares"
    a = run.arrays
    B = run.controller.B
    worst_orth, res_ls, res_plain = 0.0, [], []
    for k in range(0, len(a["t"]), 250):
        q = a["q"][k]
        R, J = robot.null_space_body(q), robot.constraint_jacobian_body(q)
        M = R.T @ B
        N = np.linalg.svd(M)[2][2:].T  # null(R^T B), 3 x 1
        G = np.linalg.solve(J @ J.T, J) @ B @ N
        r = a["lam_controller"][k] - a["lam_d"][k]
        worst_orth = max(worst_orth, abs(float(G[:, 0] @ r)) / np.linalg.norm(G))
        res_ls.append(np.linalg.norm(r))
        res_plain.append(np.linalg.norm(holder["ref"](a["t"][k]) - a["lam_d"][k]))
    assert worst_orth <= 1e-8
    assert np.abs(a["lam_controller"] - a["lam"]).max() <= 1e-8
    # the channel takes part of the request; the rest is the reported residual
    print(f"LS residual {max(res_ls[-10:]):.4f} N vs {min(res_plain[-10:]):.4f} N without the channel")
    assert max(res_ls[-10:]) < 0.9 * min(res_plain[-10:])
    assert min(res_ls[-10:]) > 1e-3  # and it is a least-squares case, not an exact one
    assert a["position_error"][-1] <= 1e-2  # the motion still converges while the forces fight


def test_precomputed_and_per_step_force_splits_agree():
    """ForceAllocation (pseudo-inverses computed once) and allocate (solved each step) are two
    implementations of one split; they must give the same tau and lambda."""
    from nonholo_pin.control.actuation import ForceAllocation, actuation_matrix, allocate

    rng = np.random.default_rng(64)
    for name, actuated in (("diffdrive", None), ("diffdrive", "all"), ("carlike", None), ("carlike", "all")):
        robot = nh.load_robot(name)
        B, _ = actuation_matrix(robot, actuated)
        for _ in range(10):
            q = robot.random_configuration(rng)
            R, J = robot.null_space_body(q), robot.constraint_jacobian_body(q)
            w, lam_d = rng.normal(size=robot.nv), rng.normal(size=robot.m)
            for target in (None, lam_d):
                tau_a, lam_a = ForceAllocation(R, J, B).solve(w, target)
                tau_b, lam_b = allocate(R, J, B, w, target)
                assert np.abs(lam_a - lam_b).max() <= 1e-9
                assert np.abs(tau_a - tau_b).max() <= 1e-9


def test_steering_axis_off_the_wheel_centre_is_refused(tmp_path):
    text = (Path(__file__).resolve().parents[1] / "urdf" / "carlike.urdf").read_text()
    text = text.replace('<parent link="steering_link"/>\n    <child link="front_wheel_link"/>\n    <origin xyz="0 0 0"',
                        '<parent link="steering_link"/>\n    <child link="front_wheel_link"/>\n'
                        '    <origin xyz="0.05 0 0"')
    assert 'origin xyz="0.05 0 0"' in text
    f = tmp_path / "offset_fork.urdf"
    f.write_text(text)
    with pytest.raises(nh.VehicleError, match="vertical axis through the wheel's centre"):
        nh.load_robot(f, vehicle="carlike", wheels=("wheel_left_joint", "wheel_right_joint", "front_wheel_joint"),
                      steering=("steering_joint",))
    # searched instead of named: a swivel with 0.05 m of trail is a caster (passive, locked), so a diffdrive
    robot = nh.load_robot(f)
    assert robot.vehicle.name == "diffdrive" and [w.joint for w in robot.layout.casters] == ["front_wheel_joint"]
    assert robot.m == 3 and robot.nv == 5 and not robot.model.existJointName("steering_joint")


def test_a_car_loaded_by_its_path_is_a_car():
    """The vehicle class comes from the geometry, not from the name the file is loaded by."""
    by_path = nh.load_robot(str(Path(__file__).resolve().parents[1] / "urdf" / "carlike.urdf"))
    by_name = nh.load_robot("carlike")
    assert by_path.vehicle.name == "carlike" and by_path.m == 5
    assert by_path.constraint_labels == by_name.constraint_labels
    rng = np.random.default_rng(8)
    for _ in range(5):
        q = by_name.random_configuration(rng)
        assert np.array_equal(by_path.constraint_jacobian(q), by_name.constraint_jacobian(q))


def test_a_chained_form_the_vehicle_lacks_is_refused_with_those_it_fits():
    """The car has the n = 4 x-aligned form only (a shipped x-aligned reference gets it); the differential drive
    has heading and x-aligned: asking either for another names the ones it fits."""
    car, dd = nh.load_robot("carlike").vehicle, nh.load_robot("diffdrive").vehicle
    assert isinstance(car.transform("x-aligned"), CarXAligned) and isinstance(car.transform(), CarXAligned)
    with pytest.raises(nh.VehicleError) as info:
        car.transform("heading")
    assert str(info.value).startswith(f"a {car.name} has no 'heading' chained form; it fits car-x-aligned (the "
                                      "heading form exists for the differential drive only)")
    assert info.value.transform == "heading"
    with pytest.raises(nh.VehicleError) as info:
        dd.transform("car-x-aligned")
    assert str(info.value).startswith(f"a {dd.name} has no 'car-x-aligned' chained form; it fits heading, x-aligned")
    assert info.value.transform == "car-x-aligned"
