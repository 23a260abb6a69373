"""tiago from example-robot-data: base block of D against yourdfpy, base tracking while the arm moves."""

from __future__ import annotations

import numpy as np
import pytest

import nonholo_pin as nh
from nonholo_pin.control.presets import joint_preset, make_reference
from nonholo_pin.model.sources import read_urdf
from nonholo_pin.model.urdf_params import link_inertias, parse_urdf
from nonholo_pin.sim.scenario import run_tracking


def composite_base_block(urdf, positions: dict, pose) -> np.ndarray:
    """D restricted to (x, y, yaw) from yourdfpy forward kinematics and summed link inertias.

    A point of the robot at world offset d from the base origin moves with (x', y') + yaw' e_z x d, so
    D_xx = D_yy = M, D_xy = 0, D_x,yaw = -sum m d_y, D_y,yaw = sum m d_x,
    D_yaw,yaw = sum (m |d_xy|^2 + e_z^T I_world e_z).
    """
    x, y, th = pose
    c, s = np.cos(th), np.sin(th)
    Rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    D = np.zeros((3, 3))
    for li in link_inertias(urdf, positions):
        d = Rz @ li.com
        I = Rz @ li.inertia @ Rz.T
        D[0, 0] += li.mass
        D[1, 1] += li.mass
        D[0, 2] -= li.mass * d[1]
        D[1, 2] += li.mass * d[0]
        D[2, 2] += li.mass * (d[0] ** 2 + d[1] ** 2) + I[2, 2]
    D[2, 0], D[2, 1] = D[0, 2], D[1, 2]
    return D


@pytest.mark.parametrize("name", ["tiago", "tiago_no_hand"])
def test_base_block_of_D_equals_the_composite_rigid_body(name):
    robot = nh.load_robot(name, root="xyyaw")
    urdf = parse_urdf(read_urdf(name).xml)
    rng = np.random.default_rng(50)
    worst = 0.0
    for _ in range(20):
        q = robot.random_configuration(rng)  # arm, torso, head, fingers anywhere within their limits
        positions = {robot.model.names[j]: float(q[robot.model.joints[j].idx_q])
                     for j in range(4, robot.model.njoints)}
        D_cf = composite_base_block(urdf, positions, q[:3])
        D = robot.mass_matrix(q)[:3, :3]
        worst = max(worst, np.linalg.norm(D - D_cf) / np.linalg.norm(D_cf))
    assert worst <= 1e-9, worst


@pytest.mark.parametrize("name,ref", [("tiago", "circle"), ("tiago", "sine"), ("tiago_no_hand", "circle"),
                                      ("tiago_no_hand", "sine")])
def test_base_tracks_while_the_arm_moves(name, ref):
    robot = nh.load_robot(name)
    q_joints, target = joint_preset(robot, name)
    reference = make_reference(ref)
    run = run_tracking(robot, reference, nh.MotionForceController(robot, reference, joint_target=target),
                       duration=20.0, dt=1e-3, q_joints=q_joints)
    a = run.arrays
    assert a["position_error"][-1] <= 1e-3
    assert abs(a["heading_error"][-1]) <= 1e-3
    arm = [name.startswith(("arm_", "torso")) for name in robot.free_joint_names]
    assert np.abs(a["joint_error"][-1][arm]).max() <= 1e-3  # torso (m) and arm (rad) follow their sinusoids
    assert np.abs(a["joint_error"][-1]).max() <= 1e-3  # fingers and head held
    qf = np.array([robot.free_positions(q) for q in a["q"][::100]])
    assert np.ptp(qf[:, arm], axis=0).max() > 0.5  # the arm really moved (0.4 rad amplitude on arm_5)
    assert np.abs(a["lam_controller"] - a["lam"]).max() <= 1e-6
    movable = [j for j in parse_urdf(read_urdf(name).xml).robot.joints if j.type != "fixed"]
    assert robot.nv == 3 + len(movable)  # nothing removed or locked in the model


def test_a_preset_that_does_not_fit_a_description_names_the_way_out(tmp_path, capsys):
    """tiago_no_hand's URDF with arm_5's limits narrowed to +-1 rad (the preset moves it over [-1.97, -1.17]): the
    run is refused with exit 2, the joint and both ranges named and --hold-joints offered; with it the run goes."""
    import re

    from nonholo_pin.cli import main

    src = read_urdf("tiago_no_hand")
    xml, n = re.subn(r'(<joint name="arm_5_joint".*?<limit[^>]*?)lower="[^"]*"([^>]*?)upper="[^"]*"',
                     r'\1lower="-1.0"\2upper="1.0"', src.xml, count=1, flags=re.S)
    assert n == 1
    path = tmp_path / "tiago_no_hand.urdf"  # the same file name: the preset is looked up by it
    path.write_text(xml)
    argv = ["track", "--robot", str(path), "--duration", "0.01", "--quiet", "--out", str(tmp_path / "run")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "arm_5_joint" in err and "[-1, 1]" in err and "[-1.97, -1.17]" in err and "--hold-joints" in err
    assert main(argv + ["--hold-joints"]) == 0
