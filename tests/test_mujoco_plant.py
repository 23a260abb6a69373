"""MuJoCo contact plant: mapping checked against Pinocchio, open loop against the KKT plant, the closed-loop
targets of the MuJoCo issue, the contact report, and bad input.

Independent sources: Pinocchio's mass matrix and constraint Jacobian (the robot model), MuJoCo's own
``mj_fullM``, ``mj_jac``, ``mj_contactForce`` and ``qfrc_constraint``, the KKT plant, and closed forms
for the report.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest

import nonholo_pin as nh
from nonholo_pin.control.actuation import actuation_matrix
from nonholo_pin.control.presets import joint_preset, make_reference
from nonholo_pin.model.loads import GroundLoads
from nonholo_pin.model.roots import planar_to_xyyaw
from nonholo_pin.sim import mujoco_model, mujoco_plant
from nonholo_pin.sim.constrained_plant import ConstrainedPlant
from nonholo_pin.sim.mujoco_model import RestPose
from nonholo_pin.sim.mujoco_plant import MujocoPlant, contact_report
from nonholo_pin.sim.scenario import initial_state
from nonholo_pin.sim.simulator import simulate

mujoco = pytest.importorskip("mujoco")

DATA = Path(__file__).parent / "data"
THREE = str(DATA / "three_support.urdf")
ROBOTS = ["diffdrive", THREE]
#: Every robot the mapping is checked on: the car's steered wheel moves its rows with the steering angle.
MAPPED = ROBOTS + ["carlike", "tiago_no_hand"]


@pytest.fixture(scope="module")
def tiago():
    return nh.load_robot("tiago_no_hand")


def _plant(robot, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # tiago's antenna inertias (tested below)
        return MujocoPlant(robot, **kw)


def _mj_state(plant, q, v, rest):
    """Write (q, v) into the plant's MjData at ``rest`` and run MuJoCo's forward pass."""
    qpos, qvel = plant.map.to_mujoco(q, v, rest)
    plant.data.qpos[:], plant.data.qvel[:] = qpos, qvel
    mujoco.mj_forward(plant.model, plant.data)


def _contact_rows(plant, robot):
    """MuJoCo's rolling rows (2w, nv_mj): mj_jac at each wheel's lowest point, onto the rolling directions."""
    m, d = plant.model, plant.data
    rows = []
    for k, w in enumerate(robot.wheels):
        b = int(plant.mj.wheel_bodies[k])
        point = d.xpos[b] - np.array([0.0, 0.0, w.radius])
        jacp = np.zeros((3, m.nv))
        mujoco.mj_jac(m, d, jacp, None, point, b)
        a = d.xmat[b].reshape(3, 3) @ w.axis_local
        rows += [w.row_sign * np.array([a[1], -a[0], 0.0]) @ jacp, w.row_sign * a @ jacp]
    return np.array(rows)


# ------------------------------------------------------------------------------------------------ mapping
@pytest.mark.parametrize("name", MAPPED)
def test_mass_matrix_equals_pinocchio(name):
    """MuJoCo's M restricted to (x, y, yaw, joints) at a level pose equals Pinocchio's x-y-yaw D: 1e-9
    relative on the shipped and test robots (tiago: 1e-8, its two antennas' impossible inertias are
    replaced by isotropic ones of the same trace, 1e-7 kg m^2 of change). And T^T M T with the
    plant's velocity map T equals the planar root's D."""
    robot, robot_x = nh.load_robot(name), nh.load_robot(name, root="xyyaw")
    plant = _plant(robot, timestep=1e-3)
    m = plant.model
    perm = [0, 1, 5] + [int(m.joint(robot_x.model.names[j]).dofadr[0]) for j in range(4, robot_x.model.njoints)]
    rest = RestPose.level(robot)
    tol = 1e-8 if plant.mj.repaired_inertias else 1e-9
    rng = np.random.default_rng(7)
    for _ in range(10):
        q, v = robot.random_configuration(rng), rng.normal(size=robot.nv)
        _mj_state(plant, q, v, rest)
        M = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, plant.data, M)
        D = robot_x.mass_matrix(planar_to_xyyaw(robot.model, q, v)[0])
        assert np.abs(M[np.ix_(perm, perm)] - D).max() <= tol * np.abs(D).max()
        T = plant.map.velocity_matrix(q, rest)
        assert np.abs(T.T @ M @ T - robot.mass_matrix(q)).max() <= tol * np.abs(D).max()


@pytest.mark.parametrize("root", ["planar", "xyyaw"])
@pytest.mark.parametrize("name", MAPPED)
def test_contact_point_jacobian_rows_equal_J(name, root):
    """mj_jac at every wheel's contact point, projected on its rolling directions and mapped by T, gives
    the kept rows of J(q) to 1e-12, at random configurations (either root)."""
    robot = nh.load_robot(name, root=root)
    plant = _plant(robot, timestep=1e-3)
    rest = RestPose.level(robot)
    rng = np.random.default_rng(8)
    for _ in range(10):
        q = robot.random_configuration(rng)
        _mj_state(plant, q, np.zeros(robot.nv), rest)
        J_mj = _contact_rows(plant, robot)[robot.constraints.rows] @ plant.map.velocity_matrix(q, rest)
        assert np.abs(J_mj - robot.constraint_jacobian(q)).max() <= 1e-12


@pytest.mark.parametrize("root", ["planar", "xyyaw"])
@pytest.mark.parametrize("name", MAPPED)
def test_reset_then_state_returns_the_state(name, root):
    robot = nh.load_robot(name, root=root)
    plant = _plant(robot, timestep=1e-3)
    rng = np.random.default_rng(9)
    for _ in range(5):
        q, v = robot.random_configuration(rng), rng.normal(size=robot.nv)
        plant.reset(q, v)
        q2, v2 = plant.state()
        assert np.abs(q2 - q).max() <= 1e-12 and np.abs(v2 - v).max() <= 1e-12
    assert plant.rest.z == pytest.approx(-robot.ground_height, abs=1e-3)  # settled a little into the ground


@pytest.mark.parametrize("root", ["planar", "xyyaw"])
def test_acceleration_map_against_finite_differences(root):
    """MuJoCo's Euler step gives qvel_{k+1} = qvel_k + h qacc_k exactly, so the mapped velocity's finite
    difference over one short step (h = 1e-5 s) is the mapped acceleration to O(h): a fast turn
    (omega = 2 rad/s, 1 m/s) makes the rotating-frame terms (omega x v, 2 m/s^2) matter."""
    robot = nh.load_robot("diffdrive", root=root)
    plant = _plant(robot, timestep=1e-5, contact_timeconst=1e-3)
    q = robot.configuration(0.3, -0.2, 0.9)
    v = robot.model_velocity(q, robot.R_body @ np.array([1.0, 2.0])) if root == "xyyaw" else robot.R_body @ [1.0, 2.0]
    plant.reset(q, v)
    v0 = plant.state()[1]
    a, _ = plant.step(np.array([1.0, -0.5]), 1e-5)
    fd = (plant.state()[1] - v0) / 1e-5
    assert np.abs(fd - a).max() <= 1e-3 * max(1.0, np.abs(a).max())
    # the turn's terms matter: on this first step the soft contacts carry 1.1 of the 2 m/s^2 centripetal demand
    assert np.hypot(*plant.data.qacc[:2]) > 0.5


def test_base_motors_apply_B_tau():
    """actuated='all' (B = I): MuJoCo's actuator force mapped by T^T is B tau, base site motors included
    (body axes for the planar root, world axes for x-y-yaw)."""
    for root in ("planar", "xyyaw"):
        robot = nh.load_robot("diffdrive", root=root)
        B = actuation_matrix(robot, "all")[0]
        plant = _plant(robot, B=B, timestep=1e-3)
        q = robot.configuration(0.1, 0.4, 2.2)
        plant.reset(q, np.zeros(robot.nv))
        tau = np.array([3.0, -2.0, 0.7, 0.4, -0.1])
        plant.data.ctrl[:] = tau
        mujoco.mj_forward(plant.model, plant.data)
        T = plant.map.velocity_matrix(q, plant.rest)
        f = T.T @ plant.data.qfrc_actuator
        assert np.abs(f - B @ tau).max() <= 1e-6 * np.abs(tau).max()  # the settled tilt: 1e-4 rad x height


# ------------------------------------------------------------------------------------------------ forces
@pytest.mark.parametrize("name", ROBOTS)
def test_contact_forces_measured_and_projected(name):
    """At rest the measured normal forces are the spatial balance's (statically determinate: three
    supports) and carry the weight; under torque, lambda is MuJoCo's own generalized constraint force
    T^T qfrc_constraint solved on J^T, and the per-support normals are the sums of mj_contactForce."""
    robot = nh.load_robot(name)
    plant = _plant(robot, timestep=1e-3)
    loads = GroundLoads(robot)
    plant.reset(robot.configuration(0.1, 0.2, 0.3), np.zeros(robot.nv))
    q, _ = plant.state()
    plant.step(np.zeros(2), 1e-3)
    normal = plant.extra()[1]
    expected = loads.at_rest(q)
    assert np.abs(normal - expected).max() <= 1e-4 * expected.max()  # the settled tilt moves the supports 1e-5 m
    assert normal.sum() == pytest.approx(loads.mass * loads.gravity, rel=1e-6)
    tau = np.array([0.5, -0.3])
    for _ in range(200):
        q, _ = plant.state()
        _, lam = plant.step(tau, 1e-3)
    d = plant.data
    f = plant.map.velocity_matrix(q, plant.rest).T @ d.qfrc_constraint
    lam_ref = np.linalg.lstsq(robot.constraint_jacobian(q).T, f, rcond=None)[0]
    assert np.abs(lam - lam_ref).max() <= 1e-4 * np.abs(lam_ref).max()
    per_support = np.zeros(len(loads.names))
    f6 = np.zeros(6)
    for i in range(d.ncon):
        mujoco.mj_contactForce(plant.model, d, i, f6)
        force = d.contact.frame[i].reshape(3, 3).T @ f6[:3]
        g1, g2 = d.contact.geom[i]
        robot_geom, sign = (g2, 1.0) if g1 == plant.mj.ground_geom else (g1, -1.0)
        per_support[plant.mj.geom_support[robot_geom]] += sign * force[2]
    assert np.abs(plant.extra()[1] - per_support).max() <= 1e-12 * per_support.max()


def test_open_loop_agrees_with_the_kkt_plant():
    """Constant wheel torques (0.5, -0.3) N m for 3 s from rest: MuJoCo with a stiff contact (tc = 0.2 ms,
    step 0.1 ms) stays within 1e-3 m of the KKT plant (measured 5.7e-5 m), and its contact forces
    within 1 % of the KKT multipliers once the start transient (a few tc) is over.

    Why the difference shrinks with tc: MuJoCo's friction rows are soft constraints that drive the
    contact-point velocity J v to zero at a rate ~1/tc (reference acceleration -b J v) and leave out the
    drift J' v; on a turn the contact point must keep accelerating sideways, so J v settles at a creep
    of order tc times that acceleration (omega V tc / 2), and the position difference is its integral:
    proportional to tc. The second run at tc = 1 ms shows it (measured 4.6e-4 m, 8x)."""
    robot = nh.load_robot("diffdrive")
    tau = np.array([0.5, -0.3])
    q0, v0 = robot.configuration(0.2, -0.1, 0.4), np.zeros(robot.nv)
    B = actuation_matrix(robot)[0]
    kkt = simulate(ConstrainedPlant(robot, B), lambda t, q, v: tau, q0, v0, 3.0, 1e-3)
    pose_kkt = np.array([robot.base_pose(q) for q in kkt.q])
    diffs = {}
    for tc in (2e-4, 1e-3):
        log = simulate(MujocoPlant(robot, timestep=1e-4, contact_timeconst=tc), lambda t, q, v: tau, q0, v0, 3.0, 1e-3)
        pose = np.array([robot.base_pose(q) for q in log.q])
        diffs[tc] = float(np.hypot(*(pose[-1, :2] - pose_kkt[-1, :2])))
        if tc == 2e-4:
            late = kkt.t >= 0.5
            assert np.abs(log.lam[late] - kkt.lam[late]).max() <= 1e-2 * np.abs(kkt.lam[late]).max()
    assert diffs[2e-4] <= 1e-3
    assert np.hypot(*(pose_kkt[-1, :2] - pose_kkt[0, :2])) > 1.0  # the robot did travel
    assert 2.5 <= diffs[1e-3] / diffs[2e-4] <= 15.0  # roughly proportional to tc (5x)


# ------------------------------------------------------------------------------------------------ closed loop
def _closed_loop(robot, reference, duration, friction=1.0, offset=(0.0, 0.5, 0.3), q_joints=None):
    ref = make_reference(reference, vehicle=robot.vehicle)
    q0, v0 = initial_state(robot, ref, offset, q_joints)
    controller = nh.MotionForceController(robot, ref, torque_limits="urdf", q_hold=q0)
    outputs = []

    def control(t, q, v):
        out = controller.step(t, q, v)
        outputs.append(out)
        return out.tau

    plant = _plant(robot, B=controller.B, friction=friction)
    log = simulate(plant, control, q0, v0, duration, 1e-3)
    pose = np.array([robot.vehicle_pose(q) for q in log.q])
    pose_d = ref.poses_at(log.t, np.array([o.x_d for o in outputs]))
    error = np.hypot(*(pose[:, :2] - pose_d[:, :2]).T)
    lam_c = np.array([o.lam for o in outputs])
    loads = GroundLoads(robot)
    report = contact_report(log.t, lam_c, log.extra["contact_force"], log.extra["wheel_slip"],
                            loads.normal_forces_many(log.q, log.v, log.a), log.extra["measured_normal_force"])
    return log, error, report, plant


@pytest.mark.parametrize("name,reference", [("diffdrive", "circle"), ("diffdrive", "sine"), (THREE, "circle")])
def test_closed_loop_targets_at_friction_1(name, reference):
    """25 s from 0.5 m / 0.3 rad, mu = 1: final error <= 2e-3 m (the soft contact's steady offset on
    the circle: 1.6 mm), lateral slip <= 1e-3 m/s over the whole run (measured 6e-4 circle, 9.2e-4 sine
    during its start transient, 7e-5 after it), the controller's lambda within 1 % rms of MuJoCo's
    contact forces over the second half (measured 3e-5 circle, 3e-4 sine), the normal forces within 1 %
    of the spatial balance, no slip detected, nothing but the supports touching the ground."""
    robot = nh.load_robot(name)
    log, error, report, _ = _closed_loop(robot, reference, 25.0)
    assert error[-1] <= 2e-3
    assert error[0] >= 0.49  # it started 0.5 m off
    assert report["max_lateral_slip_m_per_s"] <= 1e-3
    assert report["contact_force_rms_relative"] <= 1e-2
    assert report["normal_force_rms_relative"] <= 1e-2
    assert not report["slip_detected"]
    assert log.extra["stray_contact_force"].max() == 0.0
    assert log.plant == "mujoco" and log.extra["wheel_slip"].shape == (log.t.size, 2, 2)


def test_car_with_a_steered_wheel_matches_the_kkt_plant():
    """The car-like robot on the sine (steered front wheel: its rows and the force projection change
    with the steering angle every step): MuJoCo's closed loop stays within 3 mm of the KKT plant's over
    10 s (measured 0.9 mm, in the start transient) and ends within 1 mm of it (measured 0.1 mm); its
    contact forces are within 1 % rms of the controller's lambda (measured 6e-4)."""
    robot = nh.load_robot("carlike")
    log, error, report, _ = _closed_loop(robot, "sine", 10.0)
    ref = make_reference("sine", vehicle=robot.vehicle)
    q0, v0 = initial_state(robot, ref, (0.0, 0.5, 0.3))
    controller = nh.MotionForceController(robot, ref, torque_limits="urdf", q_hold=q0)
    kkt = simulate(ConstrainedPlant(robot, controller.B), controller, q0, v0, 10.0, 1e-3)
    gap = [np.hypot(*(robot.vehicle_pose(a)[:2] - robot.vehicle_pose(b)[:2])) for a, b in zip(log.q, kkt.q)]
    assert max(gap) <= 3e-3 and gap[-1] <= 1e-3
    assert report["contact_force_rms_relative"] <= 1e-2 and not report["slip_detected"]


def test_ice_run_completes_and_reports_slip():
    """mu = 0.02: the wheels cannot carry the torques the controller asks for; the run completes and
    the report says the wheels slipped (measured over 1 m/s against the 1 cm/s threshold)."""
    robot = nh.load_robot("diffdrive")
    log, error, report, _ = _closed_loop(robot, "circle", 5.0, friction=0.02)
    assert np.all(np.isfinite(log.q))
    assert report["slip_detected"] and report["max_slip_m_per_s"] > 10 * report["slip_threshold_m_per_s"]
    assert error[-1] > 0.1  # and it did not track


def test_tiago_tracks_the_circle_with_its_arm_held(tiago):
    """tiago_no_hand from 0.2 m / 0.1 rad, arm at its preset pose and held by the same law: <= 2e-2 m after
    15 s (measured 1.6e-3 m), the arm's joints back at their hold positions, lambda within 1 % rms.

    Its six supports are statically indeterminate: the spatial balance's equal-springs rule and
    MuJoCo's soft contacts (each as stiff as its own effective mass makes it) split the load
    differently (29 % rms per support), but the total and its two moments are the balance's."""
    q_joints, _ = joint_preset(tiago)
    log, error, report, plant = _closed_loop(tiago, "circle", 15.0, offset=(0.0, 0.2, 0.1), q_joints=q_joints)
    assert error[-1] <= 2e-2
    assert plant.mj.repaired_inertias == ["base_antenna_left_link", "base_antenna_right_link"]
    hold = tiago.free_positions(log.q[0])
    assert np.abs(tiago.free_positions(log.q[-1]) - hold).max() <= 1e-2
    assert report["contact_force_rms_relative"] <= 1e-2
    loads = GroundLoads(tiago)
    A = np.column_stack([np.ones(len(loads.supports)), [s.position[:2] for s in loads.supports]])  # (1, x, y)
    late = log.t >= 7.5
    predicted = loads.normal_forces_many(log.q[late], log.v[late], log.a[late]) @ A
    measured = log.extra["measured_normal_force"][late] @ A
    assert np.sqrt(np.mean((predicted - measured) ** 2)) <= 1e-2 * np.sqrt(np.mean(predicted ** 2))


def test_tiago_arm_follows_its_preset_motion_on_mujoco(tiago):
    """tiago_no_hand on the circle from 0.5 m / 0.3 rad with its torso and arm on the preset sinusoids, 12 s on
    MuJoCo at mu = 0.8. Every free joint within 5e-4 rad (or m) of its closed-form target c + A sin(w t) after 3 s
    (measured 5.0e-5), every moving joint at least 1e-3 inside MuJoCo's joint limits (measured 0.031, arm_2) and the
    base within 5e-3 m of the circle at 12 s (measured 4.9e-4). A preset past the limits fails all three (arm_6
    moving 0.4 rad about 1.37 against its 1.41 limit, arm_1 0.3 about 0.2 against 0: joint error 0.36 rad, 2.8e-3
    past a limit, base 3.4e-2 m off)."""
    from nonholo_pin.control.presets import TIAGO_HOME, TIAGO_MOTION
    from nonholo_pin.sim.plant_options import MujocoPlantOptions
    from nonholo_pin.sim.scenario import run_tracking

    q_joints, target = joint_preset(tiago)
    ref = make_reference("circle", vehicle=tiago.vehicle)
    law = nh.MotionForceController(tiago, ref, joint_target=target, torque_limits="urdf")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # the antennas' inertias (see the mapping tests)
        run = run_tracking(tiago, ref, law, MujocoPlantOptions(), duration=12.0, q_joints=q_joints, friction=0.8)
    a = run.arrays
    names = tiago.free_joint_names
    t = a["t"]
    qf = tiago.free_positions_many(a["q"])
    centre = np.array([TIAGO_HOME.get(n, 0.0) for n in names])
    amp = np.array([TIAGO_MOTION.get(n, (0.0, 0.0))[0] for n in names])
    w = np.array([TIAGO_MOTION.get(n, (0.0, 0.0))[1] for n in names])
    q_d = centre + amp * np.sin(np.outer(t, w))
    late = t >= 3.0
    assert np.abs(qf[late] - q_d[late]).max() <= 5e-4
    m = mujoco_plant.MujocoPlant(tiago, law.B, friction=0.8).model
    lo = np.array([m.jnt_range[m.joint(n).id][0] for n in names])
    hi = np.array([m.jnt_range[m.joint(n).id][1] for n in names])
    moving = amp != 0.0
    assert min((qf - lo)[:, moving].min(), (hi - qf)[:, moving].min()) >= 1e-3
    assert a["position_error"][-1] <= 5e-3


# ------------------------------------------------------------------------------------------------ report
def test_contact_report_closed_forms():
    t = np.linspace(0.0, 10.0, 101)
    first = t < 5.0
    lam_p = np.full((101, 3), 3.0)
    lam_m = lam_p + np.where(np.arange(101) % 2, 0.3, -0.3)[:, None]  # +-0.3 N: rms 0.3 N
    lam_m[first] = 100.0  # the first half is left out
    jv = np.zeros((101, 2, 2))
    jv[40, 1] = (3e-3, -4e-3)  # one wheel slipping at 5 mm/s
    n_p = np.full((101, 2), 50.0)
    n_m = n_p + 1.0
    rep = contact_report(t, lam_p, lam_m, jv, n_p, n_m)
    assert rep["contact_force_rms_error_N"] == pytest.approx(0.3, rel=1e-12)
    assert rep["contact_force_rms_relative"] == pytest.approx(0.1, rel=1e-12)
    assert rep["normal_force_rms_error_N"] == pytest.approx(1.0, rel=1e-12)
    assert rep["normal_force_rms_relative"] == pytest.approx(0.02, rel=1e-12)
    assert rep["max_slip_m_per_s"] == pytest.approx(5e-3, rel=1e-12)
    assert rep["max_lateral_slip_m_per_s"] == pytest.approx(4e-3, rel=1e-12)
    # the documented default, 1 cm/s (docs/simulation.md, README): 5 mm/s is under it, 1.1 cm/s over it
    assert not rep["slip_detected"] and rep["slip_threshold_m_per_s"] == 1e-2
    fast = jv.copy()
    fast[40, 1] = (6.6e-3, -8.8e-3)  # 1.1 cm/s
    assert contact_report(t, lam_p, lam_m, fast)["slip_detected"]
    assert contact_report(t, lam_p, lam_m, jv, slip_threshold=4.9e-3)["slip_detected"]
    assert not contact_report(t, lam_p, lam_m, jv, slip_threshold=5.1e-3)["slip_detected"]
    flat = contact_report(t, lam_p, lam_m, jv.reshape(101, 4))  # rows one by one: |J v| per row
    assert flat["max_slip_m_per_s"] == pytest.approx(4e-3) and flat["max_lateral_slip_m_per_s"] is None
    assert flat["normal_force_rms_error_N"] is None
    with pytest.raises(ValueError, match="same number of samples"):
        contact_report(t[:-1], lam_p, lam_m, jv)
    with pytest.raises(nh.OptionError, match="slip_threshold must be a positive speed") as info:
        contact_report(t, lam_p, lam_m, jv, slip_threshold=0.0)
    assert info.value.option == "slip_threshold" and info.value.value == 0.0


# ------------------------------------------------------------------------------------------------ input
def test_missing_mujoco_names_the_pip_install(monkeypatch):
    monkeypatch.setattr(mujoco_plant, "HAS_MUJOCO", False)
    for call in (mujoco_plant.require_mujoco, lambda: MujocoPlant(nh.load_robot("diffdrive"))):
        with pytest.raises(nh.NonholoError, match=r'pip install "nonholo_pin\[mujoco\]"') as info:
            call()
        assert isinstance(info.value, nh.MissingExtraError) and isinstance(info.value, ImportError)
        assert info.value.fix == 'pip install "nonholo_pin[mujoco]"' and info.value.extra == "mujoco"


def test_urdf_mujoco_cannot_compile_names_the_element(tmp_path):
    """A massless link on a moving joint loads in Pinocchio; MuJoCo refuses it, and the error names it."""
    text = (nh.load_robot("diffdrive").source.path).read_text()
    text = text.replace("</robot>", """
  <link name="flag_link"/>
  <joint name="flag_joint" type="revolute">
    <parent link="base_link"/><child link="flag_link"/>
    <origin xyz="-0.1 0 0.1"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
</robot>""")
    path = tmp_path / "flag.urdf"
    path.write_text(text)
    robot = nh.load_robot(str(path))
    with pytest.raises(nh.RobotLoadError, match="flag_link") as info:
        MujocoPlant(robot)
    assert info.value.link == "flag_link" and info.value.joint is None and info.value.path == str(path)
    assert str(path) in str(info.value)


def test_a_compile_error_names_the_joint_or_link_mujoco_names():
    """MuJoCo's message ("Error: ...", then "Element name '...', id k", then notes) becomes one line naming the
    URDF and the element: a joint of the robot in ``.joint``, anything else as its link (a geom's "#k" suffix
    dropped) in ``.link``; no element named: neither, and no "there"."""
    from types import SimpleNamespace

    from nonholo_pin.sim.mujoco_model import _compile_error

    src = SimpleNamespace(path=Path("robot.urdf"))
    joints = ["wheel_left_joint", "wheel_right_joint"]
    err = _compile_error(src, ValueError("Error: zero mass on a moving body\nElement name 'wheel_left_joint', "
                                         "id 3\nspec state: compiled"), joints)
    assert str(err) == ("MuJoCo cannot compile robot.urdf (element 'wheel_left_joint'): Error: zero mass on a moving "
                        "body Element name 'wheel_left_joint', id 3. Fix the URDF there, or use the KKT plant "
                        "(--plant kkt)")
    assert (err.joint, err.link, err.path) == ("wheel_left_joint", None, "robot.urdf")
    err = _compile_error(src, ValueError("Error: bad inertia.\nElement name 'caster_link#1', id 7"), joints)
    assert (err.joint, err.link) == (None, "caster_link")
    assert "(element 'caster_link#1'): Error: bad inertia" in str(err)
    err = _compile_error(src, ValueError("something else went wrong.\nmore"), joints)
    assert (err.joint, err.link) == (None, None)
    assert str(err) == ("MuJoCo cannot compile robot.urdf: something else went wrong. Fix the URDF, or use the KKT "
                        "plant (--plant kkt)")


def test_divergent_run_stops_with_the_step_and_time(tmp_path, monkeypatch):
    """A base force of 5e9 N from t = 10 ms (B = I): MuJoCo flags a huge qacc or qvel; the run stops with
    a SimulationError carrying the step, the time, the warning and MuJoCo's own text, and writes no
    MUJOCO_LOG.TXT (MuJoCo's default) into the working directory."""
    monkeypatch.chdir(tmp_path)
    robot = nh.load_robot("diffdrive")
    plant = MujocoPlant(robot, B=actuation_matrix(robot, "all")[0])

    def control(t, q, v):
        tau = np.zeros(robot.nv)
        tau[0] = 5e9 if t > 0.01 else 0.0
        return tau

    with pytest.raises(nh.SimulationError, match=r"step \d+ \(t = .* s\): MuJoCo warning mjWARN_BAD") as info:
        simulate(plant, control, robot.neutral(), np.zeros(robot.nv), 1.0, 1e-3)
    assert 0.01 < info.value.t < 1.0 and f"(t = {info.value.t:.6g} s)" in str(info.value)
    assert info.value.info["warning"].startswith("mjWARN_BAD") and "huge value" in str(info.value)
    assert not list(tmp_path.iterdir()) and mujoco.get_mju_user_warning() is None


def test_timestep_rules():
    robot = nh.load_robot("diffdrive")
    q0, v0 = robot.neutral(), np.zeros(robot.nv)
    with pytest.raises(nh.SimulationError, match="below 2 timesteps") as info:
        MujocoPlant(robot, timestep=1e-3, contact_timeconst=1e-3)
    assert info.value.option == "contact_timeconst" and info.value.value == 1e-3
    plant = MujocoPlant(robot, timestep=4e-4)
    with pytest.raises(nh.SimulationError, match="not a whole multiple") as info:
        simulate(plant, lambda t, q, v: np.zeros(2), q0, v0, 0.01, 1e-3)
    assert info.value.option == "dt" and info.value.value == 1e-3
    for bad in ({"friction": 0.0}, {"friction": math.nan}, {"contact_timeconst": -1.0}, {"impratio": 0.0}):
        with pytest.raises(nh.SimulationError) as info:
            MujocoPlant(robot, **bad)
        (option, value), = bad.items()
        assert info.value.option == option and (info.value.value == value or math.isnan(info.value.value))
    # timestep None takes the first dt; a dt of 2 timesteps takes 2 MuJoCo steps, the stages sampled once more
    plant = MujocoPlant(robot)
    log = simulate(plant, lambda t, q, v: np.zeros(2), q0, v0, 0.01, 1e-3)
    assert plant.timestep == 1e-3 and log.q.shape == (11, robot.nq)
    plant = MujocoPlant(robot, timestep=5e-4)
    calls = []

    def control(t, q, v):
        calls.append(t)
        return np.zeros(2)

    simulate(plant, control, q0, v0, 0.01, 1e-3, sampling="stage")
    assert plant.data.time == pytest.approx(0.011) and len(calls) == 2 * 11


def test_collada_meshes_are_converted_in_metres_and_cached(tmp_path):
    """A Collada collision mesh in centimetres: converted to STL at build time (its unit applied: a 1 x 2 x 3
    cm box), written to the cache, reused by the next build; MuJoCo's compiled mesh has those extents."""
    trimesh = pytest.importorskip("trimesh")
    dae = trimesh.exchange.dae.export_collada(trimesh.creation.box(extents=[1.0, 2.0, 3.0]))
    dae = dae.decode() if isinstance(dae, bytes) else dae
    dae = dae.replace("<asset>", '<asset>\n    <unit meter="0.01" name="centimeter"/>', 1)
    (tmp_path / "mast.dae").write_text(dae)
    text = nh.load_robot("diffdrive").source.path.read_text().replace("</robot>", """
  <link name="mast"><collision><origin xyz="0 0 0.2"/><geometry><mesh filename="mast.dae"/></geometry>\
</collision></link>
  <joint name="mast_joint" type="fixed"><parent link="base_link"/><child link="mast"/></joint>
</robot>""")
    (tmp_path / "mast.urdf").write_text(text)
    robot = nh.load_robot(str(tmp_path / "mast.urdf"))
    cache = tmp_path / "cache"
    plant = MujocoPlant(robot, cache_dir=cache)
    stl = list(cache.glob("mast-*.stl"))
    assert len(stl) == 1
    mtime = stl[0].stat().st_mtime_ns
    verts = plant.model.mesh_vert
    assert np.sort(verts.max(axis=0) - verts.min(axis=0)) == pytest.approx([0.01, 0.02, 0.03], rel=1e-6)
    MujocoPlant(robot, cache_dir=cache)
    assert stl[0].stat().st_mtime_ns == mtime


def test_tiago_impossible_inertias_are_replaced_with_a_warning(tiago):
    with pytest.warns(UserWarning) as record:
        MujocoPlant(tiago)
    assert sorted(str(w.message).split("'")[1] for w in record) == ["base_antenna_left_link", "base_antenna_right_link"]
    fixed = mujoco_model.repair_inertia(np.array([2.371e-8, 2.833e-8, 3.849e-8, 6.119e-8, 1.179e-8, 7.74e-9]))
    assert fixed == pytest.approx(np.r_[[(2.371e-8 + 2.833e-8 + 3.849e-8) / 3] * 3, 0, 0, 0], rel=1e-12)
    assert mujoco_model.repair_inertia(np.array([0.1, 0.17, 0.25, 0.005, -0.008, 0.003])) is None


def test_a_collision_mesh_that_cannot_be_found_is_warned_about_at_the_callers_line():
    """convert_meshes leaves a collision mesh it cannot find out (the link does not collide), and says so in
    one warning naming the link and its URI, attributed to the caller's line (not the library's)."""
    from nonholo_pin.sim.mujoco_model import convert_meshes

    robot = nh.load_robot("diffdrive")
    text = robot.source.xml.replace("</robot>", """
  <link name="bumper_link"><collision><geometry><mesh filename="package://nowhere/bumper.stl"/></geometry>
  </collision></link>
  <joint name="bumper_joint" type="fixed"><parent link="base_link"/><child link="bumper_link"/></joint>
</robot>""")
    with pytest.warns(UserWarning, match=r"the collision meshes of bumper_link \(package://nowhere/bumper\.stl\) "
                                         r"cannot be found: those links do not collide on the MuJoCo plant; "
                                         r"--package-dir DIR finds them") as seen:
        convert_meshes(text, robot.source)
    assert [Path(w.filename).name for w in seen if "cannot be found" in str(w.message)] == [Path(__file__).name]
