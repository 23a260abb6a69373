"""Root coordinates (model/roots.py): the planar <-> x-y-yaw maps and the RootCoordinates strategy.

Independent sources: the planar rotation Rot(th) and T = blockdiag(Rot(th), 1, I) written here,
Pinocchio's frame placements and LOCAL frame velocities of both models, the generic frame-Jacobian
builder of J, and central finite differences in time.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import nonholo_pin as nh
from nonholo_pin.model.roots import (
    ROOTS,
    PlanarRoot,
    XYYawRoot,
    planar_to_xyyaw,
    root_coordinates,
    xyyaw_to_planar,
)

from .conftest import rel_err

NAMES = ["diffdrive", "tiago_no_hand"]
N = 20


@pytest.fixture(scope="module")
def robots():
    cache = {}

    def get(name, root):
        if (name, root) not in cache:
            cache[name, root] = nh.load_robot(name, root=root)
        return cache[name, root]

    return get


def rot(th):
    c, s = math.cos(th), math.sin(th)
    return np.array([[c, -s], [s, c]])


def T_of(th, nv):
    """v_xyyaw = T v_body, T = blockdiag(Rot(th), 1, I)."""
    T = np.eye(nv)
    T[:2, :2] = rot(th)
    return T


def dT_of(th, omega, nv):
    """d/dt T along th' = omega."""
    dT = np.zeros((nv, nv))
    c, s = math.cos(th), math.sin(th)
    dT[:2, :2] = omega * np.array([[-s, -c], [c, -s]])
    return dT


def wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def _frame_ids(model):
    return {model.frames[i].name: i for i in range(model.nframes)}


# ---------------------------------------------------------------------------- the maps
@pytest.mark.parametrize("name", NAMES)
def test_planar_to_xyyaw_and_back_are_inverse(robots, name):
    rp, rt = robots(name, "planar"), robots(name, "xyyaw")
    rng = np.random.default_rng(100)
    worst = 0.0
    for _ in range(N):
        q = rp.random_configuration(rng)
        v = rng.normal(size=rp.nv)
        qt, vt = planar_to_xyyaw(rp.model, q, v)
        assert qt.shape == (rt.nq,) and vt.shape == (rt.nv,)
        q2, v2 = xyyaw_to_planar(rp.model, qt, vt)
        worst = max(worst, np.abs(q2 - q).max(), np.abs(v2 - v).max())
        # heading from (cos, sin), base velocity rotated into the world by the heading
        th = math.atan2(q[3], q[2])
        assert qt[2] == pytest.approx(th, abs=1e-12)
        assert np.abs(vt - T_of(th, rp.nv) @ v).max() <= 1e-12
        # and from the textbook side: angles in (-pi, pi) come back unchanged
        qt0 = rt.random_configuration(rng)
        qt0[2] = rng.uniform(-np.pi, np.pi)
        vt0 = rng.normal(size=rt.nv)
        qp, vp = xyyaw_to_planar(rp.model, qt0, vt0)
        assert np.abs(vp - T_of(qt0[2], rp.nv).T @ vt0).max() <= 1e-12
        qt1, vt1 = planar_to_xyyaw(rp.model, qp, vp)
        worst = max(worst, np.abs(qt1 - qt0).max(), np.abs(vt1 - vt0).max())
    assert worst <= 1e-12, worst


@pytest.mark.parametrize("name", NAMES)
def test_mapped_states_give_the_same_frame_placements_and_velocities(robots, name):
    """Both Pinocchio models put every frame at the same pose and speed for mapped states."""
    rp, rt = robots(name, "planar"), robots(name, "xyyaw")
    ids_p, ids_t = _frame_ids(rp.model), _frame_ids(rt.model)
    common = [n for n in ids_p if n in ids_t and n != "universe"]
    assert rp.root_link in common and len(common) > 5
    dp, dt = rp.model.createData(), rt.model.createData()
    rng = np.random.default_rng(101)
    worst_pose = worst_vel = 0.0
    for _ in range(10):
        q = rp.random_configuration(rng)
        v = rng.normal(size=rp.nv)
        qt, vt = planar_to_xyyaw(rp.model, q, v)
        pin.forwardKinematics(rp.model, dp, q, v)
        pin.updateFramePlacements(rp.model, dp)
        pin.forwardKinematics(rt.model, dt, qt, vt)
        pin.updateFramePlacements(rt.model, dt)
        for n in common:
            Mp, Mt = dp.oMf[ids_p[n]], dt.oMf[ids_t[n]]
            worst_pose = max(worst_pose, np.abs(Mp.homogeneous - Mt.homogeneous).max())
            Vp = pin.getFrameVelocity(rp.model, dp, ids_p[n], pin.LOCAL_WORLD_ALIGNED).vector
            Vt = pin.getFrameVelocity(rt.model, dt, ids_t[n], pin.LOCAL_WORLD_ALIGNED).vector
            worst_vel = max(worst_vel, np.abs(Vp - Vt).max() / max(1.0, np.abs(Vp).max()))
    assert worst_pose <= 1e-12, worst_pose
    assert worst_vel <= 1e-12, worst_vel


@pytest.mark.parametrize("name", NAMES)
def test_textbook_velocity_is_the_time_derivative_of_textbook_coordinates(robots, name):
    """v_xyyaw = d/dt q_xyyaw(q(t)) along q(t) = q (+) t v (central differences, h = 1e-6)."""
    rp = robots(name, "planar")
    rng = np.random.default_rng(102)
    h = 1e-6
    worst = 0.0
    for _ in range(N):
        q = rp.random_configuration(rng)
        v = rng.normal(size=rp.nv)
        qt_plus = planar_to_xyyaw(rp.model, pin.integrate(rp.model, q, h * v), v)[0]
        qt_minus = planar_to_xyyaw(rp.model, pin.integrate(rp.model, q, -h * v), v)[0]
        fd = wrap(qt_plus - qt_minus) / (2 * h)  # angles may cross +-pi
        # q (+) t v with a constant body velocity: the textbook velocity at t = 0
        worst = max(worst, rel_err(fd, planar_to_xyyaw(rp.model, q, v)[1]))
    assert worst <= 1e-7, worst


# ---------------------------------------------------------------------------- body-frame maps
@pytest.mark.parametrize("name", NAMES)
def test_xyyaw_body_and_model_velocity_are_inverse_rotations_by_the_heading(robots, name):
    robot = robots(name, "xyyaw")
    rc = robot.root_coordinates
    frame = robot.model.getFrameId(robot.root_link)
    data = robot.model.createData()
    rng = np.random.default_rng(103)
    for _ in range(N):
        q = robot.random_configuration(rng)
        v = rng.normal(size=robot.nv)
        T = T_of(q[2], robot.nv)
        vb = rc.body_velocity(q, v)
        assert np.abs(vb - T.T @ v).max() <= 1e-12
        assert np.abs(rc.model_velocity(q, vb) - v).max() <= 1e-12
        vb2 = rng.normal(size=robot.nv)
        assert np.abs(rc.model_velocity(q, vb2) - T @ vb2).max() <= 1e-12
        assert np.abs(rc.body_velocity(q, rc.model_velocity(q, vb2)) - vb2).max() <= 1e-12
        # the body-frame base velocity is the root link's own (LOCAL) velocity
        pin.forwardKinematics(robot.model, data, q, v)
        V = pin.getFrameVelocity(robot.model, data, frame, pin.LOCAL)
        assert np.abs(vb[:3] - [V.linear[0], V.linear[1], V.angular[2]]).max() <= 1e-12
        # and the input is not modified
        assert np.abs(rc.body_velocity(q, v) - vb).max() == 0.0


@pytest.mark.parametrize("name", NAMES)
def test_planar_body_velocity_is_the_identity_and_the_root_links_local_velocity(robots, name):
    robot = robots(name, "planar")
    rc = robot.root_coordinates
    assert rc.body_frame_velocity and rc.lie_group
    frame = robot.model.getFrameId(robot.root_link)
    data = robot.model.createData()
    rng = np.random.default_rng(104)
    for _ in range(N):
        q = robot.random_configuration(rng)
        v, a = rng.normal(size=robot.nv), rng.normal(size=robot.nv)
        assert np.array_equal(rc.body_velocity(q, v), v)
        assert np.array_equal(rc.model_velocity(q, v), v)
        assert np.array_equal(rc.model_acceleration(q, v, a), a)
        pin.forwardKinematics(robot.model, data, q, v)
        V = pin.getFrameVelocity(robot.model, data, frame, pin.LOCAL)
        assert np.abs(v[:3] - [V.linear[0], V.linear[1], V.angular[2]]).max() <= 1e-12


@pytest.mark.parametrize("root", ROOTS)
@pytest.mark.parametrize("name", NAMES)
def test_model_acceleration_is_the_time_derivative_of_model_velocity(robots, name, root):
    """v' = d/dt model_velocity(q(t), v_b(t)) with q' = model_velocity(q, v_b), v_b' = a_b (central, h = 1e-5)."""
    robot = robots(name, root)
    rc = robot.root_coordinates
    rng = np.random.default_rng(105)
    h = 1e-5
    worst = 0.0
    for _ in range(N):
        q0 = robot.random_configuration(rng)
        vb0, ab = rng.normal(size=robot.nv), rng.normal(size=robot.nv)
        v0 = rc.model_velocity(q0, vb0)
        c = rng.normal(size=robot.nv)  # any q'' : model_velocity depends on q through the heading only

        def q_at(t):
            return pin.integrate(robot.model, q0, t * v0 + 0.5 * t * t * c)

        def model_v(t):
            return rc.model_velocity(q_at(t), vb0 + t * ab)

        fd = (model_v(h) - model_v(-h)) / (2 * h)
        acc = rc.model_acceleration(q0, vb0, ab)
        worst = max(worst, rel_err(acc, fd))
        if root == "xyyaw":  # the closed form, written here: T a_b + T' v_b
            expected = T_of(q0[2], robot.nv) @ ab + dT_of(q0[2], vb0[2], robot.nv) @ vb0
            assert np.abs(acc - expected).max() <= 1e-12
    assert worst <= 1e-6, worst


# ---------------------------------------------------------------------------- J, R, drift
@pytest.mark.parametrize("name", NAMES + ["carlike"])
def test_xyyaw_jacobian_and_null_space_match_the_generic_builder(robots, name):
    robot = robots(name, "xyyaw")
    rc = robot.root_coordinates
    rng = np.random.default_rng(106)
    for _ in range(N):
        q = robot.random_configuration(rng)
        T = T_of(q[2], robot.nv)
        J_b = robot.constraint_jacobian_body(q)
        R_b = robot.null_space_body(q)
        J = rc.jacobian(q, J_b)
        assert np.abs(J - J_b @ T.T).max() <= 1e-12
        assert np.abs(J - robot.constraint_jacobian_generic(q)).max() <= 1e-12
        R = rc.null_space(q, R_b)
        assert R.shape == (robot.nv, robot.nv - robot.m)
        assert np.abs(R - T @ R_b).max() <= 1e-12
        assert np.abs(robot.constraint_jacobian_generic(q) @ R).max() <= 1e-12
        assert np.linalg.matrix_rank(R) == robot.nv - robot.m
        # the inputs are not modified
        assert np.array_equal(J_b, robot.constraint_jacobian_body(q))


@pytest.mark.parametrize("name", NAMES + ["carlike"])
def test_planar_jacobian_and_null_space_are_the_body_ones(robots, name):
    robot = robots(name, "planar")
    rc = robot.root_coordinates
    rng = np.random.default_rng(107)
    for _ in range(10):
        q = robot.random_configuration(rng)
        J_b, R_b = robot.constraint_jacobian_body(q), robot.null_space_body(q)
        assert np.array_equal(rc.jacobian(q, J_b), J_b)
        assert np.array_equal(rc.null_space(q, R_b), R_b)
        assert np.abs(J_b - robot.constraint_jacobian_generic(q)).max() <= 1e-12
        assert np.abs(robot.constraint_jacobian_generic(q) @ R_b).max() <= 1e-12


@pytest.mark.parametrize("on_manifold", [True, False], ids=["on-manifold", "off-manifold"])
@pytest.mark.parametrize("name", NAMES + ["carlike"])
def test_xyyaw_drift_equals_finite_differences_of_J_v(robots, name, on_manifold):
    """constraint_drift(q, v) = d/dt[J(q(t)) v(t)] - J a, J from the generic frame-Jacobian builder,
    along q = q0 + t v + t^2 a / 2 (central differences, h = 1e-5, tolerance 1e-6 relative)."""
    robot = robots(name, "xyyaw")
    rc = robot.root_coordinates
    J = robot.constraint_jacobian_generic
    rng = np.random.default_rng(108)
    h = 1e-5
    worst = biggest_rotation_term = 0.0
    for _ in range(N):
        q = robot.random_configuration(rng)
        v = robot.null_space(q) @ rng.normal(size=robot.nv - robot.m) if on_manifold else rng.normal(size=robot.nv)
        a = rng.normal(size=robot.nv)

        def Jv(t):
            return J(q + t * v + 0.5 * t * t * a) @ (v + t * a)

        fd = (Jv(h) - Jv(-h)) / (2 * h) - J(q) @ a
        drift = robot.constraint_drift(q, v)
        worst = max(worst, rel_err(drift, fd))
        # the rotation term, written here: J_b (d/dt T^T) v with th' = v[2]
        J_b = robot.constraint_jacobian_body(q)
        rotation = J_b @ dT_of(q[2], v[2], robot.nv).T @ v
        assert np.abs(rc.drift(q, v, J_b, np.zeros(robot.m)) - rotation).max() <= 1e-12
        drift_b = robot.constraint_drift_body(q, rc.body_velocity(q, v))
        assert np.abs(drift - (rotation + drift_b)).max() <= 1e-12
        biggest_rotation_term = max(biggest_rotation_term, np.abs(rotation).max())
    assert worst <= 1e-6, worst
    assert biggest_rotation_term > 0.1  # the rotation term is exercised, not zero


# ---------------------------------------------------------------------------- pose
@pytest.mark.parametrize("root", ROOTS)
@pytest.mark.parametrize("name", NAMES)
def test_set_pose_then_pose_round_trip_and_place_the_root_link(robots, name, root):
    robot = robots(name, root)
    rc = robot.root_coordinates
    frame = robot.model.getFrameId(robot.root_link)
    data = robot.model.createData()
    rng = np.random.default_rng(109)
    for _ in range(N):
        q = robot.random_configuration(rng)
        joints_before = robot.free_positions(q).copy()
        x, y = rng.uniform(-5, 5, 2)
        th = rng.uniform(-np.pi, np.pi)
        rc.set_pose(q, x, y, th)
        px, py, pth, c, s = rc.pose(q)
        assert (px, py, pth, c, s) == pytest.approx((x, y, th, math.cos(th), math.sin(th)), abs=1e-12)
        assert np.array_equal(robot.free_positions(q), joints_before)
        pin.framesForwardKinematics(robot.model, data, q)
        M = data.oMf[frame]
        assert np.abs(M.translation[:2] - [x, y]).max() <= 1e-12
        Rz = np.eye(3)
        Rz[:2, :2] = rot(th)
        assert np.abs(M.rotation - Rz).max() <= 1e-12
    # a heading outside (-pi, pi]: cos and sin are those of the angle given
    q = robot.neutral()
    rc.set_pose(q, 0.0, 0.0, 7.0)
    _, _, pth, c, s = rc.pose(q)
    assert (c, s) == pytest.approx((math.cos(7.0), math.sin(7.0)), abs=1e-12)
    assert math.cos(pth) == pytest.approx(math.cos(7.0), abs=1e-12)
    assert math.sin(pth) == pytest.approx(math.sin(7.0), abs=1e-12)


# ---------------------------------------------------------------------------- the strategy
def test_root_coordinates_names_and_bogus():
    assert isinstance(root_coordinates("planar"), PlanarRoot)
    assert isinstance(root_coordinates("xyyaw"), XYYawRoot)
    assert [root_coordinates(n).name for n in ROOTS] == ["planar", "xyyaw"]
    with pytest.raises(nh.OptionError, match=r"unknown root 'bogus'.*planar.*xyyaw") as err:
        root_coordinates("bogus")
    assert (err.value.option, err.value.value, err.value.known) == ("root", "bogus", ROOTS)
    # load_robot checks the name itself, before any file is read
    with pytest.raises(nh.OptionError, match=r"unknown root 'bogus'.*planar.*xyyaw"):
        nh.load_robot("diffdrive", root="bogus")


@pytest.mark.parametrize("name", NAMES)
def test_flags_match_the_configuration_space(robots, name):
    rp, rt = robots(name, "planar"), robots(name, "xyyaw")
    rng = np.random.default_rng(110)
    # planar: a Lie group (nq > nv, q (+) v is not q + v), body-frame velocity
    assert rp.root_coordinates.lie_group and rp.root_coordinates.body_frame_velocity
    assert rp.nq > rp.nv
    # xyyaw: a vector space (q (+) v = q + v, every joint nq = nv = 1), world-frame base velocity
    assert not rt.root_coordinates.lie_group and not rt.root_coordinates.body_frame_velocity
    assert rt.nq == rt.nv
    for _ in range(5):
        q, v = rt.random_configuration(rng), rng.normal(size=rt.nv)
        assert np.abs(pin.integrate(rt.model, q, v) - (q + v)).max() <= 1e-12
        q[2] = rng.uniform(0.3, 1.2)
        assert np.abs(rt.root_coordinates.body_velocity(q, v)[:2] - v[:2]).max() > 1e-3


@pytest.mark.parametrize("name", NAMES)
def test_xyyaw_model_structure(robots, name):
    rp, rt = robots(name, "planar"), robots(name, "xyyaw")
    shortnames = [rt.model.joints[j].shortname() for j in range(1, 4)]
    assert rt.joint_names()[:3] == ["root_x", "root_y", "root_yaw"]
    assert shortnames == ["JointModelPX", "JointModelPY", "JointModelRZ"]
    assert all(rt.model.joints[j].nq == rt.model.joints[j].nv == 1 for j in range(1, rt.model.njoints))
    assert rt.joint_names()[3:] == rp.joint_names()[1:]
    assert rp.model.joints[1].shortname() == "JointModelPlanar"
    # same mass in both
    assert rt.total_mass == pytest.approx(rp.total_mass, rel=1e-12)


@pytest.mark.parametrize("name", NAMES)
def test_textbook_state(robots, name):
    rp, rt = robots(name, "planar"), robots(name, "xyyaw")
    rng = np.random.default_rng(111)
    q, v = rp.random_configuration(rng), rng.normal(size=rp.nv)
    qt, vt = rp.textbook_state(q, v)
    qt2, vt2 = planar_to_xyyaw(rp.model, q, v)
    assert np.array_equal(qt, qt2) and np.array_equal(vt, vt2)
    q, v = rt.random_configuration(rng), rng.normal(size=rt.nv)
    qt, vt = rt.textbook_state(q, v)
    assert np.array_equal(qt, q) and np.array_equal(vt, v)
