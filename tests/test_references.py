"""References: analytic x_d, u_d, u_d' consistent with (8); Assumptions 1 and 2 checked."""

from __future__ import annotations

import numpy as np
import pytest

import nonholo_pin as nh
from nonholo_pin.control.references import Circle, SinePath, UserReference, check_reference
from nonholo_pin.model.chained import CarXAligned, Heading, XAligned

from .test_chained import chain_rhs


@pytest.mark.parametrize(
    "ref",
    [Circle(), Circle(radius=2.0, speed=0.8, center=(0.5, -1.0), ccw=False, heading0=0.4), SinePath(),
     SinePath(amplitude=1.0, wavenumber=0.8, speed=-0.4, x0=1.0, y0=-0.5),
     SinePath(transform=CarXAligned(wheelbase=0.5))],
    ids=["circle", "circle-cw-offcentre", "sine", "sine-reverse", "sine-car-n4"],
)
def test_reference_is_consistent_with_the_chained_ode(ref):
    h = 1e-5
    for t in np.linspace(0, 30, 61):
        x, u, ud = ref.evaluate(t)
        xp, up, _ = ref.evaluate(t + h)
        xm, um, _ = ref.evaluate(t - h)
        assert np.abs((xp - xm) / (2 * h) - chain_rhs(x, u)).max() <= 1e-8
        assert np.abs((up - um) / (2 * h) - ud).max() <= 1e-8
        # the vectorised evaluation used by check_reference gives the same numbers
        xa, ua, uda = ref.evaluate(np.array([t]))
        assert np.allclose(xa[:, 0], x) and np.allclose(ua[:, 0], u) and np.allclose(uda[:, 0], ud)


@pytest.mark.parametrize(
    "ref",
    [Circle(), Circle(radius=2.0, speed=0.8, center=(0.5, -1.0), ccw=False, heading0=0.4), SinePath(),
     SinePath(amplitude=1.0, wavenumber=0.8, speed=-0.4, x0=1.0, y0=-0.5),
     SinePath(transform=CarXAligned(wheelbase=0.5)),
     UserReference(XAligned(), x_d=lambda t: np.array([0.5 * t, 0.0, 0.0]), u_d=lambda t: np.array([0.5, 0.0]),
                   u_d_dot=lambda t: np.zeros(2))],
    ids=["circle", "circle-cw-offcentre", "sine", "sine-reverse", "sine-car-n4", "user"],
)
def test_scalar_floats_equal_the_vectorised_evaluation(ref):
    """evaluate_floats (the control step's plain-float path) against the numpy evaluation of many times, a
    separate code path (np.sin on arrays vs math.sin), to 1e-14 relative; lists of floats of the right lengths."""
    T = np.linspace(0.0, 30.0, 61)
    X, U, UD = ref.evaluate_many(T)
    n = ref.transform.n
    for i, t in enumerate(T.tolist()):
        x, u, ud = ref.evaluate_floats(t)
        assert [len(x), len(u), len(ud)] == [n, 2, 2]
        assert all(type(c) is float for c in (*x, *u, *ud))
        for got, want in ((x, X[i]), (u, U[i]), (ud, UD[i])):
            assert np.abs(np.array(got) - want).max() <= 1e-14 * max(1.0, np.abs(want).max())


@pytest.mark.parametrize("base", [Circle, SinePath])
def test_a_subclass_that_redefines_evaluate_is_evaluated_through_it_by_the_control_step(base):
    """A user's offset on a shipped reference, written as an evaluate override calling the parent's: the
    control step's evaluate_floats follows the override (not the parent's scalar math), without recursion."""
    from dataclasses import dataclass

    @dataclass(frozen=True)
    class Shifted(base):
        def evaluate(self, t):
            x, u, ud = super().evaluate(t)
            return x + 0.01, u, ud

    ref, parent = Shifted(), base()
    for t in (0.0, 0.7, 3.1):
        x, u, ud = ref.evaluate_floats(t)
        assert np.array_equal(x, ref.evaluate(t)[0]) and np.array_equal(u, ref.evaluate(t)[1])
        assert np.allclose(np.array(x) - np.array(parent.evaluate_floats(t)[0]), 0.01, rtol=0, atol=1e-12)
    ctrl = nh.MotionForceController(nh.load_robot("diffdrive"), ref)
    q = ctrl.robot.neutral()
    assert np.array_equal(ctrl.step(0.7, q, np.zeros(ctrl.robot.nv)).x_d, ref.evaluate(0.7)[0])


@pytest.mark.parametrize("origin", [(0.0, 0.0, 0.0), (3.0, -4.0, 0.7)])
def test_circle_is_a_circle(origin):
    """World poses (reference.pose) lie on the circle of radius 1.5 about the centre, which is given in the
    frame at ``origin``; the heading grows at V / R from heading0 (measured in that frame)."""
    ref = Circle(radius=1.5, speed=0.6, center=(1.0, 2.0), origin=origin)
    c, s_ = np.cos(origin[2]), np.sin(origin[2])
    centre = (origin[0] + c * 1.0 - s_ * 2.0, origin[1] + s_ * 1.0 + c * 2.0)
    for t in np.linspace(0, 20, 21):
        s = ref.pose(ref.evaluate(t)[0])
        assert np.hypot(s[0] - centre[0], s[1] - centre[1]) == pytest.approx(1.5, abs=1e-12)
        assert s[2] == pytest.approx(origin[2] + 0.6 / 1.5 * t, abs=1e-12)


def test_sine_path_lies_on_y_equals_A_sin_kx():
    ref = SinePath(amplitude=0.5, wavenumber=0.5, speed=0.5)
    for t in np.linspace(0, 20, 21):
        s = ref.transform.state_from_x(ref.evaluate(t)[0])
        assert s[1] == pytest.approx(0.5 * np.sin(0.5 * s[0]), abs=1e-12)
        assert np.tan(s[2]) == pytest.approx(0.25 * np.cos(0.5 * s[0]), abs=1e-12)


def test_shipped_references_pass_the_checks():
    c = check_reference(Circle(), 60.0, 1e-3)
    assert c.u1_range == pytest.approx((0.5, 0.5)) and abs(c.D) > c.T > 0
    s = check_reference(SinePath(), 60.0, 1e-3)
    assert abs(s.D) > s.T > 0


def _user(u1):
    # x1 = integral of u1, x2 = x3 = 0 exactly (u2 = 0): consistent with (8)
    return UserReference(
        transform=Heading(),
        x_d=lambda t: np.array([0.5 * t - 0.05 * t * t if u1 == "ramp" else 0.5 * t, 0.0, 1.0]),
        u_d=lambda t: np.array([0.5 - 0.1 * t if u1 == "ramp" else 0.5, -0.5 * 0.0]),
        u_d_dot=lambda t: np.array([-0.1 if u1 == "ramp" else 0.0, 0.0]),
    )


def test_assumption_1_violation_names_first_failing_time():
    with pytest.raises(nh.TrajectoryError, match=r"Assumption 1 at t = 4\.99\d* s: u1d = 0\.001"):
        check_reference(_user("ramp"), 10.0, 1e-3)
    with pytest.raises(nh.TrajectoryError, match=r"circle speed must be a positive number, got 0"):
        Circle(speed=0.0)  # refused when built: u1d = V / R = 0 breaks Assumption 1 everywhere


def test_user_reference_inconsistent_with_the_chained_form_is_refused():
    bad = UserReference(Heading(), lambda t: np.array([0.5 * t, 0.1 * t, 1.0]),
                        lambda t: np.array([0.5, 0.0]), lambda t: np.zeros(2))
    with pytest.raises(nh.TrajectoryError, match="not consistent with the chained form"):
        check_reference(bad, 5.0, 1e-2)
    assert check_reference(_user("const"), 5.0, 1e-2).u1_range == (0.5, 0.5)


def test_reference_near_x_aligned_singularity_is_refused():
    with pytest.raises(nh.TrajectoryError, match=r"t = 0 s: heading 1\.4\d+ rad .*singularity"):
        check_reference(SinePath(amplitude=2.0, wavenumber=3.0), 10.0, 1e-3)


def test_non_finite_reference_is_refused():
    bad = UserReference(XAligned(), lambda t: np.array([t, 0.0, np.inf if t > 1.005 else 0.0]),
                        lambda t: np.array([1.0, 0.0]), lambda t: np.zeros(2))
    with pytest.raises(nh.TrajectoryError, match=r"not finite at t = 1\.01 s"):
        check_reference(bad, 5.0, 1e-2)


# ------------------------------------------------------------------------------------------ names and presets
def test_references_for_lists_the_shipped_references_each_vehicle_can_use():
    """The circle needs a heading form, the sine an x-aligned one: the differential drive has both, the car only
    its n = 4 x-aligned form; asking the car for the circle says which fit."""
    from nonholo_pin.control.presets import make_reference, references_for

    car = nh.load_robot("carlike")
    assert references_for(nh.load_robot("diffdrive").vehicle) == ["circle", "sine"]
    assert references_for(car.vehicle) == ["sine"]
    with pytest.raises(nh.VehicleError) as err:
        make_reference("circle", vehicle=car.vehicle)
    assert "References that fit a carlike: sine (--reference)" in str(err.value) and err.value.reference == "circle"


def test_tiago_joint_preset_is_the_home_pose_moving_as_its_sinusoids():
    """TIAGo's preset: q_joints at the home pose (torso 0.15 m, arm_2 -1.34 rad, ...), and the target
    q_d(t) = c + A sin(w t) for the moving joints (torso 0.05 m at 0.4 rad/s), c for the others."""
    from nonholo_pin.control.presets import joint_preset

    robot = nh.load_robot("tiago_no_hand")
    q, target = joint_preset(robot)
    model = robot.model
    for name, value in (("torso_lift_joint", 0.15), ("arm_2_joint", -1.34), ("arm_4_joint", 1.94)):
        assert q[model.joints[model.getJointId(name)].idx_q] == value
    names = robot.free_joint_names
    t = 1.7
    qd, qd_dot, _ = target(t, len(names))
    i = names.index("torso_lift_joint")
    assert qd[i] == pytest.approx(0.15 + 0.05 * np.sin(0.4 * t), rel=1e-14)
    assert qd_dot[i] == pytest.approx(0.05 * 0.4 * np.cos(0.4 * t), rel=1e-14)
    j = names.index("arm_3_joint")  # not among the moves: held at its centre
    assert qd[j] == -0.2 and qd_dot[j] == 0.0
    assert joint_preset(nh.load_robot("diffdrive")) == (None, None)


@pytest.mark.parametrize("name", ["tiago", "tiago_no_hand"])
def test_tiago_joint_preset_stays_within_the_urdf_joint_limits(name):
    """Every free joint's preset target, sampled over 60 s at 10 ms, stays inside the limits of the URDF text
    (read here with ElementTree, not the robot model): the MuJoCo plant, like the robot, stops a joint there."""
    import xml.etree.ElementTree as ET

    from nonholo_pin.control.presets import joint_preset
    from nonholo_pin.model.sources import read_urdf

    robot = nh.load_robot(name)
    limits = {j.get("name"): j.find("limit") for j in ET.fromstring(read_urdf(name).xml).iter("joint")
              if j.get("type") in ("revolute", "prismatic")}
    _, target = joint_preset(robot)
    names = robot.free_joint_names
    qd = np.array([target(t, len(names))[0] for t in np.arange(0.0, 60.0, 0.01)])
    checked = 0
    for k, joint in enumerate(names):
        if joint in limits:
            lo, hi = float(limits[joint].get("lower")), float(limits[joint].get("upper"))
            assert lo <= qd[:, k].min() and qd[:, k].max() <= hi, (joint, qd[:, k].min(), qd[:, k].max(), lo, hi)
            checked += 1
    assert checked >= 10 and np.ptp(qd, axis=0).max() > 0.5  # the arm's joints are checked, and they move


@pytest.mark.parametrize("make", [lambda: SinePath(), lambda: nh.Circle()], ids=["sine", "circle"])
def test_whole_number_times_evaluate_as_the_same_floats(make):
    ref = make()
    for a, b in zip(ref.evaluate_many(np.arange(0, 12)), ref.evaluate_many(np.arange(0, 12, dtype=float))):
        np.testing.assert_array_equal(a, b)
