"""URDF parameters read with yourdfpy (model/urdf_params.py), checked by hand and against Pinocchio.

Independent sources: forward kinematics written here (URDF rpy = Rz(yaw) Ry(pitch) Rx(roll), joint
rotation by scipy's rotation vector), R I R^T by hand, and Pinocchio's placements, centre of mass
and centroidal composite inertia for the same text.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial.transform import Rotation

import nonholo_pin as nh
from nonholo_pin.model.sources import read_urdf
from nonholo_pin.model.urdf_params import (
    LinkInertia,
    link_inertias,
    link_poses,
    parse_urdf,
    rigid_links_in_root,
    root_link,
    wheel_radius,
)

# two massive links on a revolute joint with an rpy origin and a non-unit axis, plus a prismatic
# slider, fixed links (one massless) and a continuous wheel for the rigid-link test
TREE = """<?xml version="1.0"?>
<robot name="tree">
  <link name="base">
    <inertial>
      <origin xyz="0.1 -0.05 0.02" rpy="0.2 0 0.4"/>
      <mass value="3.0"/>
      <inertia ixx="0.3" ixy="0.01" ixz="-0.02" iyy="0.4" iyz="0.03" izz="0.5"/>
    </inertial>
  </link>
  <link name="arm">
    <inertial>
      <origin xyz="0.3 0.02 -0.01" rpy="-0.3 0.5 0.1"/>
      <mass value="1.5"/>
      <inertia ixx="0.02" ixy="0.001" ixz="0.002" iyy="0.05" iyz="-0.003" izz="0.04"/>
    </inertial>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="base"/>
    <child link="arm"/>
    <origin xyz="0.2 0.1 0.5" rpy="0.4 -0.6 1.1"/>
    <axis xyz="0 1 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="1"/>
  </joint>
  <link name="slider">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.003"/>
    </inertial>
  </link>
  <joint name="slide" type="prismatic">
    <parent link="arm"/>
    <child link="slider"/>
    <origin xyz="0.4 0 0" rpy="0 0.3 0"/>
    <axis xyz="2 0 0"/>
    <limit lower="-1" upper="1" effort="10" velocity="1"/>
  </joint>
  <link name="tool"/>
  <joint name="tool_mount" type="fixed">
    <parent link="arm"/>
    <child link="tool"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
  </joint>
  <link name="plate">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.006"/>
    </inertial>
  </link>
  <joint name="plate_mount" type="fixed">
    <parent link="base"/>
    <child link="plate"/>
    <origin xyz="-0.1 0 0.2" rpy="0 0 0.5"/>
  </joint>
  <link name="marker"/>
  <joint name="marker_mount" type="fixed">
    <parent link="plate"/>
    <child link="marker"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
  </joint>
  <link name="wheel">
    <inertial>
      <mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.02"/>
    </inertial>
  </link>
  <joint name="wheel_joint" type="continuous">
    <parent link="base"/>
    <child link="wheel"/>
    <origin xyz="0 0.3 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
</robot>
"""

POSITIONS = {"shoulder": 0.7, "slide": 0.25, "wheel_joint": -1.3}


def rpy_matrix(r, p, y):
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def hom(R=np.eye(3), t=(0.0, 0.0, 0.0)):
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = t
    return T


def inertia_matrix(ixx, ixy, ixz, iyy, iyz, izz):
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


def hand_poses(q):
    """Forward kinematics of TREE written out."""
    a = np.array([0.0, 1.0, 1.0]) / math.sqrt(2.0)
    base = np.eye(4)
    arm = hom(rpy_matrix(0.4, -0.6, 1.1), (0.2, 0.1, 0.5)) @ hom(Rotation.from_rotvec(q["shoulder"] * a).as_matrix())
    slider = arm @ hom(rpy_matrix(0, 0.3, 0), (0.4, 0, 0)) @ hom(t=(q["slide"], 0, 0))
    tool = arm @ hom(t=(0.5, 0, 0))
    plate = hom(rpy_matrix(0, 0, 0.5), (-0.1, 0, 0.2))
    marker = plate @ hom(t=(0, 0, 0.1))
    wheel = hom(rpy_matrix(-math.pi / 2, 0, 0), (0, 0.3, 0)) @ hom(rpy_matrix(0, 0, q["wheel_joint"]))
    return dict(base=base, arm=arm, slider=slider, tool=tool, plate=plate, marker=marker, wheel=wheel)


HAND_INERTIALS = {  # name: (mass, origin xyz, origin rpy, inertia)
    "base": (3.0, (0.1, -0.05, 0.02), (0.2, 0, 0.4), inertia_matrix(0.3, 0.01, -0.02, 0.4, 0.03, 0.5)),
    "arm": (1.5, (0.3, 0.02, -0.01), (-0.3, 0.5, 0.1), inertia_matrix(0.02, 0.001, 0.002, 0.05, -0.003, 0.04)),
    "slider": (0.5, (0, 0, 0.05), (0, 0, 0), inertia_matrix(0.001, 0, 0, 0.002, 0, 0.003)),
    "plate": (0.8, (0, 0, 0), (0, 0, 0), inertia_matrix(0.004, 0, 0, 0.005, 0, 0.006)),
    "wheel": (1.0, (0, 0, 0), (0, 0, 0), inertia_matrix(0.01, 0, 0, 0.01, 0, 0.02)),
}


@pytest.fixture(scope="module")
def tree():
    return parse_urdf(TREE, "tree.urdf")


def _pinocchio_state(q_by_name):
    """Pinocchio model of TREE on a free flyer at the identity (so the root link is a body of joint 1)."""
    model = pin.buildModelFromXML(TREE, pin.JointModelFreeFlyer())
    data = model.createData()
    q = pin.neutral(model)
    for name, value in q_by_name.items():
        jm = model.joints[model.getJointId(name)]
        if jm.nq == 2:
            q[jm.idx_q : jm.idx_q + 2] = math.cos(value), math.sin(value)
        else:
            q[jm.idx_q] = value
    return model, data, q


# ---------------------------------------------------------------------------- link_poses
@pytest.mark.parametrize("positions", [POSITIONS, {}], ids=["at-q", "at-zero"])
def test_link_poses_equal_hand_written_forward_kinematics(tree, positions):
    poses = link_poses(tree, positions or None)
    expected = hand_poses({n: positions.get(n, 0.0) for n in POSITIONS})
    assert set(poses) == set(expected)
    for name, T in expected.items():
        assert np.abs(poses[name] - T).max() <= 1e-12, name


def test_link_poses_equal_pinocchio_placements(tree):
    poses = link_poses(tree, POSITIONS)
    model, data, q = _pinocchio_state(POSITIONS)
    pin.framesForwardKinematics(model, data, q)
    for name, T in poses.items():
        M = data.oMf[model.getFrameId(name)]
        assert np.abs(M.homogeneous - T).max() <= 1e-12, name


def test_root_link(tree):
    assert root_link(tree) == "base"


# ---------------------------------------------------------------------------- link_inertias
def test_link_inertias_by_hand(tree):
    out = link_inertias(tree, POSITIONS)
    assert all(isinstance(li, LinkInertia) for li in out)
    by_name = {li.name: li for li in out}
    assert set(by_name) == set(HAND_INERTIALS)  # tool and marker have no inertial: left out
    poses = hand_poses(POSITIONS)
    for name, (mass, xyz, rpy, I) in HAND_INERTIALS.items():
        li = by_name[name]
        T = poses[name]
        R = T[:3, :3] @ rpy_matrix(*rpy)
        assert li.mass == mass
        assert np.abs(li.com - (T[:3, :3] @ np.array(xyz) + T[:3, 3])).max() <= 1e-12, name
        assert np.abs(li.inertia - R @ I @ R.T).max() <= 1e-12, name
        assert np.abs(li.inertia - li.inertia.T).max() <= 1e-15
        # a rotation keeps the principal moments
        assert np.linalg.eigvalsh(li.inertia) == pytest.approx(np.linalg.eigvalsh(I), abs=1e-12)


def test_link_inertias_sum_to_pinocchios_centroidal_inertia(tree):
    """Parallel-axis sum about the total COM equals Pinocchio's composite inertia Ig at the same q."""
    out = link_inertias(tree, POSITIONS)
    mass = sum(li.mass for li in out)
    com = sum(li.mass * li.com for li in out) / mass
    I = np.zeros((3, 3))
    for li in out:
        d = li.com - com
        I += li.inertia + li.mass * (d @ d * np.eye(3) - np.outer(d, d))
    model, data, q = _pinocchio_state(POSITIONS)
    assert mass == pytest.approx(pin.computeTotalMass(model), rel=1e-14)
    assert np.abs(com - pin.centerOfMass(model, data, q)).max() <= 1e-12
    pin.ccrba(model, data, q, np.zeros(model.nv))
    assert data.Ig.mass == pytest.approx(mass, rel=1e-14)
    assert np.abs(data.Ig.inertia - I).max() <= 1e-12


def test_link_inertia_skips_zero_mass():
    urdf = parse_urdf(TREE.replace('<mass value="0.8"/>', '<mass value="0.0"/>'))
    assert "plate" not in {li.name for li in link_inertias(urdf)}


# ---------------------------------------------------------------------------- rigid_links_in_root
def test_rigid_links_in_root(tree):
    # plate and marker through fixed joints only; tool is fixed to the arm, which is behind a revolute joint
    assert rigid_links_in_root(tree) == {"base", "plate", "marker"}


def test_rigid_links_of_the_shipped_diffdrive():
    urdf = parse_urdf(read_urdf("diffdrive").xml)
    assert rigid_links_in_root(urdf) == {"base_link", "caster_link"}


# ---------------------------------------------------------------------------- wheel_radius
def _wheel_urdf(collision: str = "", visual: str = "", axis: str = "0 1 0") -> str:
    return f"""<?xml version="1.0"?>
<robot name="w">
  <link name="base"/>
  <link name="wheel_link">
    {f"<collision>{collision}</collision>" if collision else ""}
    {f"<visual>{visual}</visual>" if visual else ""}
  </link>
  <joint name="wheel_joint" type="continuous">
    <parent link="base"/>
    <child link="wheel_link"/>
    <origin xyz="0 0.2 0" rpy="0 0 0"/>
    <axis xyz="{axis}"/>
  </joint>
</robot>
"""


def _cylinder(radius, rpy=None, length=0.05):
    origin = f'<origin xyz="0 0 0" rpy="{rpy}"/>' if rpy is not None else ""
    return f'{origin}<geometry><cylinder radius="{radius}" length="{length}"/></geometry>'


ALONG_Y = "1.5707963267948966 0 0"  # turns the cylinder's z axis onto -y


@pytest.mark.parametrize("spin_axis", [(0, 1, 0), (0, -1, 0), (0, 2.5, 0)])
def test_wheel_radius_from_a_cylinder_along_the_spin_axis(spin_axis):
    urdf = parse_urdf(_wheel_urdf(collision=_cylinder(0.15, ALONG_Y)))
    assert wheel_radius(urdf, "wheel_joint", np.array(spin_axis, dtype=float)) == 0.15


def test_wheel_radius_cylinder_without_origin_spins_about_z():
    urdf = parse_urdf(_wheel_urdf(collision=_cylinder(0.11), axis="0 0 1"))
    assert wheel_radius(urdf, "wheel_joint", np.array([0.0, 0.0, 1.0])) == 0.11


def test_wheel_radius_from_a_sphere_whatever_the_axis():
    urdf = parse_urdf(_wheel_urdf(collision='<geometry><sphere radius="0.07"/></geometry>'))
    for axis in ([0, 1, 0], [1, 0, 0], [0.3, -0.2, 0.9]):
        assert wheel_radius(urdf, "wheel_joint", np.array(axis, dtype=float)) == 0.07


def test_wheel_radius_prefers_collision_and_skips_cylinders_across_the_axis():
    both = parse_urdf(_wheel_urdf(collision=_cylinder(0.2, ALONG_Y), visual=_cylinder(0.25, ALONG_Y)))
    assert wheel_radius(both, "wheel_joint", np.array([0.0, 1.0, 0.0])) == 0.2
    across_then_along = parse_urdf(_wheel_urdf(collision=_cylinder(0.3), visual=_cylinder(0.12, ALONG_Y)))
    assert wheel_radius(across_then_along, "wheel_joint", np.array([0.0, 1.0, 0.0])) == 0.12


def test_wheel_radius_tolerance_on_the_cylinder_axis():
    """Accepted when cos(angle to the spin axis) > 0.999, i.e. angle < 0.0447 rad."""
    def tilt(a):
        return parse_urdf(_wheel_urdf(collision=_cylinder(0.1, f"{math.pi / 2 + a} 0 0")))

    assert wheel_radius(tilt(0.03), "wheel_joint", np.array([0.0, 1.0, 0.0])) == 0.1
    with pytest.raises(nh.WheelError):
        wheel_radius(tilt(0.06), "wheel_joint", np.array([0.0, 1.0, 0.0]))


def test_wheel_radius_refuses_a_cylinder_across_the_axis():
    urdf = parse_urdf(_wheel_urdf(collision=_cylinder(0.1), visual=_cylinder(0.1, "0 1.5707963267948966 0")))
    with pytest.raises(nh.WheelError,
                       match=r"'wheel_joint'.*'wheel_link'.*no cylinder.*\[0\.0, 1\.0, 0\.0\].*wheel_radius="):
        wheel_radius(urdf, "wheel_joint", np.array([0.0, 1.0, 0.0]))


def test_wheel_radius_refuses_a_link_without_geometry():
    urdf = parse_urdf(_wheel_urdf())
    with pytest.raises(nh.WheelError, match=r"'wheel_joint'"):
        wheel_radius(urdf, "wheel_joint", np.array([0.0, 1.0, 0.0]))


def test_wheel_radius_of_the_shipped_diffdrive():
    urdf = parse_urdf(read_urdf("diffdrive").xml)
    # both wheel frames spin about their own z; the cylinders are drawn along z
    assert wheel_radius(urdf, "wheel_left_joint", np.array([0.0, 0.0, 1.0])) == 0.10
    assert wheel_radius(urdf, "wheel_right_joint", np.array([0.0, 0.0, -1.0])) == 0.10


# ---------------------------------------------------------------------------- parse_urdf
@pytest.mark.parametrize(
    "text",
    [
        "this is not xml",
        "",
        '<robot name="x"><link name="a"></robot>',
        "<sdf/>",
        '<robot name="x"><link name="a"><inertial><mass value="heavy"/></inertial></link></robot>',
    ],
    ids=["not-xml", "empty", "mismatched-tag", "no-robot-name", "bad-number"],
)
def test_parse_urdf_of_broken_text_raises_robot_load_error(text):
    # malformed XML is reported with the parser's line and column; well-formed but bad URDF by yourdfpy
    with pytest.raises(nh.RobotLoadError, match=r"(malformed XML in my_robot\.urdf, line \d+|yourdfpy cannot parse "
                       r"my_robot\.urdf)"):
        parse_urdf(text, "my_robot.urdf")


def test_parse_urdf_default_name_and_good_text(tree):
    with pytest.raises(nh.RobotLoadError, match="<urdf>"):
        parse_urdf("nope")
    assert set(tree.link_map) == {"base", "arm", "slider", "tool", "plate", "marker", "wheel"}
    assert tree.joint_map["shoulder"].type == "revolute"
