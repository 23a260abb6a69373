"""The controller's contract: frame invariance, Assumption 1 at every step, transforms the vehicle can use,
an immutable joint target, lambda_d before any step, nu from v one way, solver failures named."""

from __future__ import annotations

import math

import numpy as np
import pytest

import nonholo_pin as nh
from nonholo_pin.control.force_reference import ConstraintForceAlongReference
from nonholo_pin.control.joint_target import JointTarget
from nonholo_pin.sim.scenario import initial_state, run_tracking

OFFSET = (0.0, 0.5, 0.3)
MOVED = (20.0, -7.0, 0.7)  # the same task, translated and rotated in the world


def _rotated_offset(offset, theta):
    c, s = math.cos(theta), math.sin(theta)
    return (c * offset[0] - s * offset[1], s * offset[0] + c * offset[1], offset[2])


def _car_sine(robot, origin):
    return nh.SinePath(transform=robot.vehicle.transform("car-x-aligned"), origin=origin)


@pytest.mark.parametrize(
    "name,root,make",
    [
        ("diffdrive", "planar", lambda robot, o: nh.Circle(origin=o)),
        ("diffdrive", "xyyaw", lambda robot, o: nh.Circle(origin=o)),
        ("diffdrive", "planar", lambda robot, o: nh.SinePath(origin=o)),
        ("carlike", "planar", _car_sine),
    ],
    ids=["heading", "heading-xyyaw", "x-aligned", "car"],
)
def test_same_task_anywhere_in_the_world_gives_the_same_torques(name, root, make):
    """Reference translated by (20, -7) m and rotated by 0.7 rad, start at the same pose relative to it:
    the torques agree to 1e-9 relative at every step (the chained forms are taken in the reference's frame)."""
    robot = nh.load_robot(name, root=root)
    here = run_tracking(robot, make(robot, (0.0, 0.0, 0.0)), duration=3.0, offset=OFFSET)
    there = run_tracking(robot, make(robot, MOVED), duration=3.0, offset=_rotated_offset(OFFSET, MOVED[2]))
    tau_here, tau_there = here.arrays["tau"], there.arrays["tau"]
    assert np.abs(tau_there - tau_here).max() <= 1e-9 * np.abs(tau_here).max()
    # and the task really moved: the reference poses differ by the rigid motion
    c, s = math.cos(MOVED[2]), math.sin(MOVED[2])
    p = here.arrays["pose_d"]
    moved = np.column_stack((MOVED[0] + c * p[:, 0] - s * p[:, 1], MOVED[1] + s * p[:, 0] + c * p[:, 1]))
    assert np.abs(there.arrays["pose_d"][:, :2] - moved).max() <= 1e-9
    assert there.arrays["position_error"][-1] == pytest.approx(here.arrays["position_error"][-1], rel=1e-6)


def _stopping_line(V=0.5, T=2.0):
    """x_d = (V (t - t^2 / 2T), 0, 0) on the x-aligned form: u1d = V (1 - t / T) reaches zero at t = T.
    Consistent with (8): x1' = u1, x2' = u2 = 0, x3' = x2 u1 = 0."""
    return nh.UserReference(
        transform=nh.XAligned(),
        x_d=lambda t: np.array([V * (t - t * t / (2 * T)), 0.0, 0.0]),
        u_d=lambda t: np.array([V * (1 - t / T), 0.0]),
        u_d_dot=lambda t: np.array([-V / T, 0.0]),
        name="stopping-line",
    )


def test_assumption_1_is_guarded_at_every_step_on_the_lower_level_path():
    """examples/track_circle.py's path (controller + plant + simulate, no pre-check): a reference whose
    u1d runs to zero stops the run at the first step where |u1d| < U1_MIN, with the time and value."""
    from nonholo_pin.control.references import U1_MIN

    robot = nh.load_robot("diffdrive")
    ref = _stopping_line()
    controller = nh.MotionForceController(robot, ref)
    q0, v0 = initial_state(robot, ref, offset=(0.0, 0.1, 0.0))
    plant = nh.ConstrainedPlant(robot, controller.B)
    with pytest.raises(nh.TrajectoryError, match="breaks Assumption 1") as info:
        nh.simulate(plant, controller, q0, v0, 3.0, 1e-3)
    t_expected = 2.0 * (1 - U1_MIN / 0.5)  # u1d = U1_MIN there
    assert info.value.t == pytest.approx(t_expected, abs=1.5e-3)
    assert abs(info.value.u1d) < U1_MIN


def test_a_reference_that_reverses_is_refused_at_the_step_where_it_changes_sign():
    robot = nh.load_robot("diffdrive")
    ref = nh.UserReference(nh.XAligned(), x_d=lambda t: np.array([0.5 * t, 0.0, 0.0]),
                           u_d=lambda t: np.array([0.5 if t < 1.0 else -0.5, 0.0]),
                           u_d_dot=lambda t: np.zeros(2), name="reversing")
    controller = nh.MotionForceController(robot, ref)
    q = robot.configuration(0.0, 0.0, 0.0)
    controller.step(0.5, q, np.zeros(robot.nv))
    with pytest.raises(nh.TrajectoryError) as info:
        controller.step(1.0, q, np.zeros(robot.nv))
    assert info.value.t == 1.0 and info.value.u1d == -0.5


def test_controller_refuses_a_transform_the_vehicle_cannot_use():
    car = nh.load_robot("carlike")
    with pytest.raises(nh.VehicleError, match="cannot track a reference in the 'heading' chained form") as info:
        nh.MotionForceController(car, nh.Circle())
    assert info.value.transform == "heading"
    with pytest.raises(nh.VehicleError, match="'x-aligned'"):
        nh.MotionForceController(car, nh.SinePath())  # the unicycle's n = 3 form
    with pytest.raises(nh.VehicleError, match="wheelbase = 0.7"):
        nh.MotionForceController(car, nh.SinePath(transform=nh.CarXAligned(wheelbase=0.7)))
    with pytest.raises(nh.VehicleError, match="car-x-aligned"):
        nh.MotionForceController(nh.load_robot("diffdrive"), _car_sine(car, (0, 0, 0)))
    with pytest.raises(nh.VehicleError):  # whatever path the user takes
        run_tracking(car, nh.Circle(), duration=1.0)


def test_joint_target_is_never_mutated_and_lambda_d_works_before_any_step():
    robot = nh.load_robot("tiago_no_hand")
    ref = nh.Circle()
    target = JointTarget()
    rng = np.random.default_rng(4)
    q_a = robot.set_free_positions(initial_state(robot, ref)[0], rng.uniform(-0.2, 0.2, len(robot.free_indices)))
    q_b = robot.set_free_positions(q_a, rng.uniform(-0.2, 0.2, len(robot.free_indices)))
    first = nh.MotionForceController(robot, ref, joint_target=target)
    first.step(0.0, q_a, np.zeros(robot.nv))
    assert target.hold is None and target.fn is None
    assert np.array_equal(first.hold_position, robot.free_positions(q_a))
    second = nh.MotionForceController(robot, ref, joint_target=target)
    second.step(0.0, q_b, np.zeros(robot.nv))
    assert np.array_equal(second.hold_position, robot.free_positions(q_b))  # not q_a's stale hold
    # the constraint force along the reference, asked before any control step
    fresh = nh.MotionForceController(robot, ref, joint_target=target)
    lam_d = ConstraintForceAlongReference(fresh, q_a)(0.0)
    assert lam_d.shape == (robot.m,) and np.all(np.isfinite(lam_d))
    with pytest.raises(AttributeError):
        target.hold = np.zeros(3)


def test_nu_is_the_weighted_projection_onto_the_admissible_velocities():
    """nu = argmin |v_b - R_b nu|_W with every row a velocity in m/s (yaw rate times half the track, spins
    times their radius); exact on the manifold. Checked for both vehicles with an independent least squares."""
    for name in ("diffdrive", "carlike"):
        robot = nh.load_robot(name)
        rng = np.random.default_rng(5)
        half_track = 0.5 * (0.40 if name == "diffdrive" else 0.44)  # from the URDFs' wheel positions
        for _ in range(5):
            q = robot.random_configuration(rng)
            R = robot.null_space_body(q)
            nu = rng.normal(size=R.shape[1])
            assert np.abs(robot.inputs_from_velocity(q, R @ nu) - nu).max() <= 1e-12
            v_b = R @ nu + 0.01 * rng.normal(size=robot.nv)  # off the manifold
            sw = np.ones(robot.nv)
            sw[2] = half_track
            for w in robot.wheels:
                sw[w.idx_v] = 0.1  # every shipped wheel has r = 0.1 m
            expected = np.linalg.lstsq(sw[:, None] * R, sw * v_b, rcond=None)[0]
            assert np.abs(robot.inputs_from_velocity(q, v_b) - expected).max() <= 1e-12


def test_a_singular_constraint_system_names_the_step_and_time():
    robot = nh.load_robot("diffdrive", root="xyyaw")  # J depends on q: the plant asks the robot every time
    ref = nh.Circle()
    controller = nh.MotionForceController(robot, ref)
    plant = nh.ConstrainedPlant(robot, controller.B, kkt="python")  # the checked solve (C++ reports no status)
    q0, v0 = initial_state(robot, ref)
    good = robot.constraint_jacobian

    def dependent_rows(q):
        J = np.array(good(q))
        J[-1] = J[0]  # J D^-1 J^T singular: LAPACK's info > 0
        return J

    robot.constraint_jacobian = dependent_rows
    try:
        with pytest.raises(nh.SimulationError, match=r"step 0 \(t = 0 s\).*LAPACK info") as info:
            nh.simulate(plant, controller, q0, v0, 0.01, 1e-3)
    finally:
        del robot.constraint_jacobian
    assert info.value.t == 0.0 and info.value.info > 0


def test_joint_sinusoids_are_their_closed_form_and_unnamed_joints_hold_their_centre():
    """JointTarget.sinusoids: q_d = c + A sin(w t), q_d' = A w cos(w t), q_d'' = -A w^2 sin(w t) for the named
    free joints (two of tiago's, given as whole numbers and floats), c and zero rates for the others; a name that
    is not a free joint is refused with the free joints listed."""
    robot = nh.load_robot("tiago_no_hand")
    names = robot.free_joint_names
    q0 = robot.neutral()
    rng = np.random.default_rng(4)
    c = rng.uniform(-0.3, 0.3, size=len(names))
    c[0] = rng.uniform(0.05, 0.3)  # the torso (m) moves 0.05 m within its [0, 0.35]
    q0 = robot.set_free_positions(q0, c)
    c = robot.free_positions(q0)  # the centres as the configuration holds them
    moves = {names[0]: (0.05, 2), names[3]: (-0.3, 0.5)}
    target = JointTarget.sinusoids(robot, q0, moves)
    for t in (0.0, 0.7, 3.1):
        q_d, qd_d, qdd_d = target(t, len(names))
        for j, n in enumerate(names):
            A, w = moves.get(n, (0.0, 0.0))
            assert q_d[j] == pytest.approx(c[j] + A * math.sin(w * t), rel=1e-15, abs=1e-15), (n, t)
            assert qd_d[j] == pytest.approx(A * w * math.cos(w * t), rel=1e-15, abs=1e-15), (n, t)
            assert qdd_d[j] == pytest.approx(-A * w * w * math.sin(w * t), rel=1e-15, abs=1e-15), (n, t)
    assert np.abs(target(0.7, len(names))[1][[0, 3]]).min() > 0.01  # the named joints do move
    with pytest.raises(nh.OptionError) as info:
        JointTarget.sinusoids(robot, q0, {"elbow": (0.1, 1.0), names[1]: (0.1, 1.0)})
    assert str(info.value).startswith(f"joint target names ['elbow'] are not free joints; free joints: "
                                      f"{', '.join(names)}")
    assert (info.value.option, info.value.value, info.value.known) == ("moves", ["elbow"], list(names))


def test_joint_sinusoids_past_a_joint_limit_are_refused_with_the_urdf_limits():
    """A moving joint whose range c +- |A| leaves its URDF limits is refused, naming the joint and the limits as the
    URDF text gives them (read here with ElementTree): tiago's arm_6 at 1.37 rad moving 0.4 rad (limit 1.41), and
    arm_1 at 0.2 moving -0.3 (a negative amplitude reaches c - 0.3 < 0, its lower limit); inside, accepted."""
    import xml.etree.ElementTree as ET

    from nonholo_pin.model.sources import read_urdf

    robot = nh.load_robot("tiago_no_hand")
    limit = {j.get("name"): j.find("limit") for j in ET.fromstring(read_urdf("tiago_no_hand").xml).iter("joint")
             if j.get("type") == "revolute"}  # a transmission's <joint> has no type
    names = robot.free_joint_names
    centres = np.zeros(len(names))
    centres[names.index("torso_lift_joint")] = 0.15
    centres[names.index("arm_1_joint")] = 0.2
    centres[names.index("arm_6_joint")] = 1.37
    q0 = robot.set_free_positions(robot.neutral(), centres)
    for joint, move in (("arm_6_joint", (0.4, 0.9)), ("arm_1_joint", (-0.3, 0.5))):
        lo, hi = float(limit[joint].get("lower")), float(limit[joint].get("upper"))
        c = centres[names.index(joint)]
        with pytest.raises(nh.OptionError) as info:
            JointTarget.sinusoids(robot, q0, {"torso_lift_joint": (0.05, 0.4), joint: move})
        assert str(info.value).startswith(f"joint target {joint}: c +- A = [{c - abs(move[0]):.4g}, "
                                          f"{c + abs(move[0]):.4g}] leaves the joint's limits [{lo:.4g}, {hi:.4g}]")
        assert (info.value.option, info.value.value) == ("moves", joint)
    inside = JointTarget.sinusoids(robot, q0, {"arm_6_joint": (0.04, 0.9), "arm_1_joint": (-0.2, 0.5)})
    assert inside(0.0, len(names))[0][names.index("arm_6_joint")] == 1.37

    # a range that reaches a limit exactly stays inside it (the joint touches the limit, never beyond): arm_6 to its
    # upper limit, arm_1 to its lower one (0.25 is exact in binary, so c +- 0.25 lands on the limit to the bit)
    hi6, lo1 = float(limit["arm_6_joint"].get("upper")), float(limit["arm_1_joint"].get("lower"))
    centres[names.index("arm_6_joint")], centres[names.index("arm_1_joint")] = hi6 - 0.25, lo1 + 0.25
    q1 = robot.set_free_positions(robot.neutral(), centres)
    assert (hi6 - 0.25) + 0.25 == hi6 and (lo1 + 0.25) - 0.25 == lo1
    JointTarget.sinusoids(robot, q1, {"arm_6_joint": (0.25, 0.9), "arm_1_joint": (-0.25, 0.5)})
    for joint, move in (("arm_6_joint", (0.25 + 1e-9, 0.9)), ("arm_1_joint", (-0.25 - 1e-9, 0.5))):
        with pytest.raises(nh.OptionError, match=joint):
            JointTarget.sinusoids(robot, q1, {joint: move})


@pytest.mark.parametrize("kz", [[3.0], [3.0, 3.0, 3.0]])
def test_the_free_joints_shared_law_is_the_cascade_written_out(kz):
    """control_plan's 3 x 5 map of (q_f, q_f', q_d, q_d', q_d'') against the free joints' law written here:
    u_c = q_d' - Kq (q_f - q_d), z = q_f' - u_c, nu' = q_d'' - Kq (q_f' - q_d') - Kz z (one joint or several
    sharing Kz); different gains or no free joint: no shared map."""
    from nonholo_pin.control.control_plan import _free_law

    Kq = 1.7
    M = _free_law(Kq, np.array(kz))
    rng = np.random.default_rng(6)
    for _ in range(5):
        qf, qfd, qd, qdd, qddd = rng.normal(size=5)
        u = qdd - Kq * (qf - qd)
        z = qfd - u
        nu_dot = qddd - Kq * (qfd - qdd) - kz[0] * z
        assert M @ np.array([qf, qfd, qd, qdd, qddd]) == pytest.approx([u, z, nu_dot], rel=1e-13, abs=1e-13)
    assert _free_law(Kq, np.array([3.0, 2.0])) is None and _free_law(Kq, np.zeros(0)) is None


def test_a_car_pushed_at_its_base_in_world_axes_splits_its_forces_state_by_state():
    """The car on the x-y-yaw root with every coordinate actuated (actuated="all"): the base's actuators push in
    world axes, so the square steered split (body axes) is not built and the split is solved state by state;
    the constraint forces it predicts are the plant's (its KKT solve) to 1e-6 N over 0.3 s."""
    robot = nh.load_robot("carlike", root="xyyaw")
    ref = nh.SinePath(transform=robot.vehicle.transform())
    law = nh.MotionForceController(robot, ref, actuated="all")
    assert law.plan.steering is not None and law.plan.steering.allocation is None
    run = run_tracking(robot, ref, law, duration=0.3, offset=(0.0, 0.05, 0.02))
    assert run.summary["max_lambda_mismatch_N"] <= 1e-6
    assert np.isfinite(run.arrays["tau"]).all() and np.abs(run.arrays["tau"]).max() > 0.0


def test_an_unknown_adaptive_law_is_refused_with_the_laws_there_are():
    """The adaptive wrapper of the paper's law: an unknown ``law`` names the option, the value and the known laws
    (the two the class documents: the nominal-gain law and certainty equivalence)."""
    from nonholo_pin.control.adaptive import AdaptiveController

    robot = nh.load_robot("diffdrive")
    paper = nh.MotionForceController(robot, nh.Circle())
    with pytest.raises(nh.OptionError) as info:
        AdaptiveController(paper, ["chassis"], law="other")
    assert (info.value.option, info.value.value) == ("adapt_law", "other")
    assert tuple(info.value.known) == ("nominal-gain", "ce")
    assert "unknown adaptive law 'other'; known: nominal-gain, ce" in str(info.value)


def test_adaptation_gains_for_bodies_not_adapted_are_refused_naming_each():
    """Gains given per body for bodies ``adapt`` does not name: every such name in the message (sorted, comma
    separated) and in ``.value``, the bodies adapted in ``.known``."""
    from nonholo_pin.control.adapted_bodies import adapted_bodies

    robot = nh.load_robot("diffdrive")
    with pytest.raises(nh.OptionError) as info:
        adapted_bodies(robot, ["chassis"], gain={"chassis": 1.0, "wheel_right_link": 2.0, "wheel_left_link": 3.0})
    assert "--adapt-gain for wheel_left_link, wheel_right_link, which --adapt does not name (chassis)" in str(
        info.value)
    assert (info.value.option, info.value.value, tuple(info.value.known)) == (
        "adapt_gain", ["wheel_left_link", "wheel_right_link"], ("chassis",))
