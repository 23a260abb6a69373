"""Supports found from the geometry and normal forces from the spatial balance (DESIGN.md section 10).

Expected values are computed here independently of the library: support positions from the URDF text
(xml.etree, forward kinematics over fixed joints written below), masses and centres of mass from
Pinocchio's own ``computeTotalMass`` / ``centerOfMass`` on the robot's planar model, the equal-springs
distribution from its normal equations solved here, and the steady-circle load transfer from a closed
form derived in :func:`test_steady_circle_load_transfer_matches_closed_form`.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest

import nonholo_pin as nh
from nonholo_pin.model.loads import GroundLoads, ground_loads, stance_text
from nonholo_pin.model.sources import resolve_package_uri
from nonholo_pin.model.supports import Support, find_supports


# ---------------------------------------------------------------------------------------------- helpers
def _floats(s, default="0 0 0"):
    return np.array([float(t) for t in (s or default).split()])


def _rpy(r, p, y):
    """URDF rpy: R = Rz(y) Ry(p) Rx(r)."""
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def _origin_T(elem):
    T = np.eye(4)
    o = None if elem is None else elem.find("origin")
    if o is not None:
        T[:3, :3] = _rpy(*_floats(o.get("rpy")))
        T[:3, 3] = _floats(o.get("xyz"))
    return T


def _fixed_link_poses(xml: str) -> tuple[str, dict[str, np.ndarray]]:
    """(root link, {link: 4x4 pose in the root frame}) over FIXED joints only."""
    root = ET.fromstring(xml)
    links = [link.get("name") for link in root.findall("link")]
    joints = root.findall("joint")
    children = {j.find("child").get("link") for j in joints}
    top = next(n for n in links if n not in children)
    poses, stack = {top: np.eye(4)}, [top]
    while stack:
        parent = stack.pop()
        for j in joints:
            if j.find("parent").get("link") == parent and j.get("type") == "fixed":
                child = j.find("child").get("link")
                poses[child] = poses[parent] @ _origin_T(j)
                stack.append(child)
    return top, poses


def _sphere_bottoms(xml: str) -> dict[str, np.ndarray]:
    """Bottom point of every collision sphere on a link welded to the root: {link: (3,)}."""
    _, poses = _fixed_link_poses(xml)
    out = {}
    for link in ET.fromstring(xml).findall("link"):
        if link.get("name") not in poses:
            continue
        for col in link.findall("collision"):
            sph = col.find("geometry/sphere")
            if sph is not None:
                T = poses[link.get("name")] @ _origin_T(col)
                out[link.get("name")] = T[:3, 3] - np.array([0.0, 0.0, float(sph.get("radius"))])
    return out


def _wheel_contacts(xml: str, joints) -> dict[str, np.ndarray]:
    """Contact (3,) of wheels on the root link: joint origin minus the child's cylinder radius along z."""
    root = ET.fromstring(xml)
    _, poses = _fixed_link_poses(xml)
    out = {}
    for j in root.findall("joint"):
        if j.get("name") in joints:
            parent = j.find("parent").get("link")
            child = j.find("child").get("link")
            link = next(lk for lk in root.findall("link") if lk.get("name") == child)
            r = float(link.find("collision/geometry/cylinder").get("radius"))
            centre = (poses[parent] @ _origin_T(j))[:3, 3]
            out[j.get("name")] = centre - np.array([0.0, 0.0, r])
    return out


def _mass_and_com(robot):
    """(m kg, centre of mass (3,) in the base frame at q = neutral) from Pinocchio on the robot's model."""
    m = pin.computeTotalMass(robot.model)
    com = pin.centerOfMass(robot.model, robot.model.createData(), robot.neutral())
    return m, np.asarray(com).copy()


def _equal_springs_by_hand(xy: np.ndarray, Fz: float, sum_xN: float, sum_yN: float) -> np.ndarray:
    """N_i = a + b x_i + c y_i meeting sum N = Fz, sum x N = sum_xN, sum y N = sum_yN (normal equations)."""
    n = len(xy)
    x, y = xy[:, 0], xy[:, 1]
    S = np.array([[n, x.sum(), y.sum()],
                  [x.sum(), (x * x).sum(), (x * y).sum()],
                  [y.sum(), (x * y).sum(), (y * y).sum()]])
    a, b, c = np.linalg.solve(S, [Fz, sum_xN, sum_yN])
    return a + b * x + c * y


def _without_spheres(xml: str, move=None) -> str:
    """URDF text with every link that has a collision sphere (and its joint) removed."""
    root = ET.fromstring(xml)
    drop = {lk.get("name") for lk in root.findall("link") if lk.find("collision/geometry/sphere") is not None}
    for lk in [lk for lk in root.findall("link") if lk.get("name") in drop]:
        root.remove(lk)
    for j in [j for j in root.findall("joint") if j.find("child").get("link") in drop]:
        root.remove(j)
    return ET.tostring(root, encoding="unicode")


@pytest.fixture(scope="module")
def diffdrive():
    return nh.load_robot("diffdrive")


@pytest.fixture(scope="module")
def tiago():
    return nh.load_robot("tiago")


# ---------------------------------------------------------------------------------------------- supports
def test_diffdrive_supports_from_urdf_text(diffdrive):
    """Two wheel contacts at (0, +-0.2, -0.1), then the ball caster's bottom point, to 1e-12 m."""
    text = diffdrive.source.xml
    sup = find_supports(diffdrive)
    wheels = [w.joint_name for w in diffdrive.wheels]
    contacts = _wheel_contacts(text, wheels)
    spheres = _sphere_bottoms(text)
    assert [s.name for s in sup] == wheels + list(spheres), [s.name for s in sup]
    assert [s.kind for s in sup] == ["wheel"] * 2 + ["sphere"] * len(spheres)
    assert [s.wheel for s in sup] == wheels + [None] * len(spheres)
    for s in sup[:2]:
        np.testing.assert_allclose(s.position, contacts[s.name], rtol=0, atol=1e-12)
        np.testing.assert_allclose(np.abs(s.position), [0.0, 0.2, 0.1], rtol=0, atol=1e-12)
    assert {np.sign(s.position[1]) for s in sup[:2]} == {-1.0, 1.0}
    for s in sup[2:]:
        np.testing.assert_allclose(s.position, spheres[s.name], rtol=0, atol=1e-12)
        assert abs(s.position[2] - diffdrive.ground_height) < 1e-12
    assert isinstance(sup[0], Support)
    with pytest.raises(ValueError):
        sup[0].position[0] = 1.0  # read-only


def test_tiago_supports_two_wheels_four_caster_spheres(tiago):
    """Tiago: 2 wheel contacts + 4 fixed caster spheres at positions read off its URDF by hand (1e-9 m);
    the base's collision mesh does not reach the ground (its lowest vertex is checked to be > 2 mm up)."""
    text = tiago.source.xml
    root = ET.fromstring(text)
    joint = {j.get("name"): j for j in root.findall("joint")}

    def xyz(name):
        o = joint[name].find("origin")
        assert np.allclose(_floats(o.get("rpy")), 0.0) or name.endswith("_2_joint"), name
        return _floats(o.get("xyz"))

    z_base = xyz("base_footprint_joint")  # base_link above the footprint (the root link, on the ground)
    expected = {}
    for side in ("left", "right"):
        name = f"wheel_{side}_joint"
        o = joint[name].find("origin")
        r = float(next(lk for lk in root.findall("link") if lk.get("name") == f"wheel_{side}_link")
                  .find("collision/geometry/cylinder").get("radius"))
        expected[name] = z_base + _floats(o.get("xyz")) - [0.0, 0.0, r]
    for corner in ("front_right", "front_left", "back_right", "back_left"):
        link = next(lk for lk in root.findall("link") if lk.get("name") == f"caster_{corner}_2_link")
        r = float(link.find("collision/geometry/sphere").get("radius"))
        # the sphere sits at the _2 link's origin: the _2 joint's rotation does not move it
        expected[f"caster_{corner}_2_link"] = (z_base + xyz(f"caster_{corner}_1_joint")
                                               + xyz(f"caster_{corner}_2_joint") - [0.0, 0.0, r])
    sup = find_supports(tiago)
    names = [s.name for s in sup]
    assert names[:2] == [w.joint_name for w in tiago.wheels]
    assert sorted(names) == sorted(expected), names
    assert [s.kind for s in sup] == ["wheel"] * 2 + ["sphere"] * 4
    for s in sup:
        np.testing.assert_allclose(s.position, expected[s.name], rtol=0, atol=1e-9, err_msg=s.name)
    # and by the numbers: wheels (0, +-0.2022, 0), casters (0.1535 | -0.1895, +-0.102, 0)
    np.testing.assert_allclose(sorted(abs(s.position[1]) for s in sup), [0.102] * 4 + [0.2022] * 2, atol=1e-12)
    np.testing.assert_allclose(sorted({round(s.position[0], 12) for s in sup}), [-0.1895, 0.0, 0.1535], atol=1e-12)
    assert max(abs(s.position[2]) for s in sup) < 1e-12

    # the base's collision mesh: not a support, because its lowest vertex is above the ground
    import trimesh

    base = next(lk for lk in root.findall("link") if lk.get("name") == "base_link")
    uri = base.find("collision/geometry/mesh").get("filename")
    path = resolve_package_uri(uri, tiago.source.package_dirs, tiago.source.path.parent)
    verts = np.asarray(trimesh.load(path, force="mesh", process=False).vertices)
    lowest = z_base[2] + verts[:, 2].min() - tiago.ground_height
    assert "base_link" not in names and lowest > 2e-3, (
        f"tiago's base collision mesh: lowest vertex {lowest:.6f} m above the ground plane (tol 2e-3 m)")


_GEOMETRY_URDF = """<?xml version="1.0"?>
<robot name="skids">
  <link name="base">
    <inertial><origin xyz="0.1 0 0"/><mass value="5"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>\
</inertial>
    <collision><origin xyz="0.1 0 0.1"/><geometry><box size="0.3 0.2 0.1"/></geometry></collision>
  </link>
  <link name="wl"><inertial><mass value="1"/><inertia ixx="0.003" ixy="0" ixz="0" iyy="0.003" iyz="0" izz="0.005"/>\
</inertial>
    <collision><geometry><cylinder radius="0.1" length="0.04"/></geometry></collision></link>
  <link name="wr"><inertial><mass value="1"/><inertia ixx="0.003" ixy="0" ixz="0" iyy="0.003" iyz="0" izz="0.005"/>\
</inertial>
    <collision><geometry><cylinder radius="0.1" length="0.04"/></geometry></collision></link>
  <joint name="jl" type="continuous"><parent link="base"/><child link="wl"/>
    <origin xyz="0 0.2 0" rpy="-1.5707963267948966 0 0"/><axis xyz="0 0 1"/></joint>
  <joint name="jr" type="continuous"><parent link="base"/><child link="wr"/>
    <origin xyz="0 -0.2 0" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="skid">
    <collision><origin xyz="0.3 0 -0.08"/><geometry><box size="0.06 0.04 0.04"/></geometry></collision>
    <collision><origin xyz="0.3 0 0.2"/><geometry><sphere radius="0.01"/></geometry></collision>
  </link>
  <joint name="skid_joint" type="fixed"><parent link="base"/><child link="skid"/><origin xyz="0 0 0"/></joint>
  <link name="rollers">
    <collision><origin xyz="-0.2 0.05 -0.07" rpy="1.5707963267948966 0 0"/>\
<geometry><cylinder radius="0.03" length="0.02"/></geometry></collision>
    <collision><origin xyz="-0.2 -0.05 -0.07" rpy="0 0 0.3"/>\
<geometry><mesh filename="MESH" scale="0.5 0.5 0.5"/></geometry></collision>
  </link>
  <joint name="rollers_joint" type="fixed"><parent link="base"/><child link="rollers"/><origin xyz="0 0 0"/></joint>
</robot>
"""


@pytest.mark.parametrize("mesh", ["stl", "dae-centimetres"])
def test_box_cylinder_mesh_supports_and_names(tmp_path, mesh):
    """A box skid (bottom-face centre), a cylinder roller lying on its side (middle of its bottom line) and a
    scaled mesh cube (bottom-face centre) on one link: names "<link>#k"; a geometry above the ground is none.
    The cube as an STL in metres, or as a Collada file drawn in centimetres (4 x 4 x 12 with
    ``<unit meter="0.01">``): the same 2 x 2 x 6 cm block once the file's unit is applied."""
    import trimesh

    if mesh == "stl":
        file = tmp_path / "cube.stl"
        trimesh.creation.box(extents=(0.04, 0.04, 0.12)).export(file)  # scaled by 0.5: a 2 x 2 x 6 cm block
    else:
        file = tmp_path / "cube.dae"
        dae = trimesh.exchange.dae.export_collada(trimesh.creation.box(extents=(4.0, 4.0, 12.0)))
        dae = dae.decode() if isinstance(dae, bytes) else dae
        assert "<unit" not in dae
        file.write_text(dae.replace("<asset>", '<asset>\n    <unit meter="0.01" name="centimeter"/>', 1))
    path = tmp_path / "skids.urdf"
    path.write_text(_GEOMETRY_URDF.replace("MESH", str(file)))
    robot = nh.load_robot(path)
    sup = find_supports(robot)
    got = {s.name: s for s in sup}
    assert [s.name for s in sup] == ["jl", "jr", "skid", "rollers#0", "rollers#1"], list(got)
    assert [got[n].kind for n in got] == ["wheel", "wheel", "box", "cylinder", "mesh"]
    np.testing.assert_allclose(got["skid"].position, [0.3, 0.0, -0.1], atol=1e-12)
    np.testing.assert_allclose(got["rollers#0"].position, [-0.2, 0.05, -0.1], atol=1e-12)
    np.testing.assert_allclose(got["rollers#1"].position, [-0.2, -0.05, -0.1], atol=1e-12)
    assert robot.ground_height == pytest.approx(-0.1, abs=1e-15)
    GroundLoads(robot)  # five supports, not on a line: it stands


# ---------------------------------------------------------------------------------------------- at rest
@pytest.mark.parametrize("root", ["planar", "xyyaw"])
@pytest.mark.parametrize("name", ["diffdrive", "carlike", "tiago"])
def test_at_rest_balance(name, root):
    """At rest: sum N = m g, sum x N = m g x_com, sum y N = m g y_com, 1e-9 relative (to m g, m g * extent)."""
    robot = nh.load_robot(name, root=root)
    loads = GroundLoads(robot)
    m, com = _mass_and_com(robot)
    g = 9.81
    assert loads.mass == pytest.approx(m, rel=1e-14)
    assert loads.gravity == pytest.approx(g, rel=1e-14)
    xy = np.array([s.position[:2] for s in loads.supports])
    N = loads.at_rest()
    assert N.shape == (len(loads.supports),) and loads.names == [s.name for s in loads.supports]
    L = np.abs(xy).max()
    assert abs(N.sum() - m * g) <= 1e-9 * m * g
    assert abs(xy[:, 0] @ N - m * g * com[0]) <= 1e-9 * m * g * L, (xy[:, 0] @ N, m * g * com[0])
    assert abs(xy[:, 1] @ N - m * g * com[1]) <= 1e-9 * m * g * L, (xy[:, 1] @ N, m * g * com[1])
    w = loads.wrench(robot.neutral(), np.zeros(robot.nv), np.zeros(robot.nv))
    np.testing.assert_allclose(w, [0, 0, m * g, m * g * com[1], -m * g * com[0], 0], rtol=0, atol=1e-9 * m * g)
    assert loads.stance_margin() == pytest.approx(N.min() / (m * g), rel=1e-12)


def test_at_rest_balance_with_tiago_arm_moved(tiago):
    """Tiago with its arm, torso and head away from zero (base at the origin): the balance still holds, 1e-9."""
    loads = GroundLoads(tiago)
    rng = np.random.default_rng(3)
    data = tiago.model.createData()
    for _ in range(3):
        q = tiago.random_configuration(rng)
        tiago.root_coordinates.set_pose(q, 0.0, 0.0, 0.0)
        m = pin.computeTotalMass(tiago.model)
        com = pin.centerOfMass(tiago.model, data, q)
        xy = np.array([s.position[:2] for s in loads.supports])
        N = loads.at_rest(q)
        mg = m * 9.81
        assert abs(N.sum() - mg) <= 1e-9 * mg
        assert abs(xy[:, 0] @ N - mg * com[0]) <= 1e-9 * mg * 0.2022
        assert abs(xy[:, 1] @ N - mg * com[1]) <= 1e-9 * mg * 0.2022


def test_tiago_at_rest_distribution_by_hand(tiago):
    """Tiago's six at-rest normal forces equal the equal-springs distribution computed here from its centre of
    mass (normal equations solved in the test), 1e-9 relative to m g; all positive (it stands)."""
    loads = GroundLoads(tiago)
    m, com = _mass_and_com(tiago)
    mg = m * 9.81
    xy = np.array([s.position[:2] for s in loads.supports])
    N_hand = _equal_springs_by_hand(xy, mg, mg * com[0], mg * com[1])
    N = loads.at_rest()
    print("tiago at rest:", dict(zip(loads.names, np.round(N, 4))), "com", com, "m", m)
    np.testing.assert_allclose(N, N_hand, rtol=0, atol=1e-9 * mg)
    assert (N > 0).all() and loads.stance_margin() > 0


def test_tiago_torso_lifting_adds_the_lifted_mass_times_its_acceleration(tiago):
    """At rest, the torso lift (prismatic, vertical) accelerating up at a = 2 m/s^2 moves its subtree (torso,
    arm, head) rigidly: the ground carries sum N = m g + m_s a, and its moments about the ground point below
    the base sum x_i N_i = m g x_com + m_s a x_s (same for y), with m_s and (x_s, y_s) the subtree's mass and
    centre of mass from Pinocchio's subtree sums; the load grows by m_s a (2 x 19 kg here)."""
    loads = GroundLoads(tiago)
    model = tiago.model
    j = model.getJointId("torso_lift_joint")
    q = tiago.neutral()
    data = model.createData()
    com = pin.centerOfMass(model, data, q, True)
    m_s, c_s = data.mass[j], data.oMi[j].act(data.com[j])  # the subtree's centre: in its joint's frame
    m = data.mass[0]
    a = np.zeros(tiago.nv)
    a[model.joints[j].idx_v] = 2.0
    N = loads.normal_forces(q, np.zeros(tiago.nv), a)
    xy = np.array([s.position[:2] for s in loads.supports])
    g = 9.81
    assert m_s > 10.0
    assert N.sum() == pytest.approx(m * g + m_s * 2.0, rel=1e-12)
    assert xy[:, 0] @ N == pytest.approx(m * g * com[0] + m_s * 2.0 * c_s[0], abs=1e-9 * m * g)
    assert xy[:, 1] @ N == pytest.approx(m * g * com[1] + m_s * 2.0 * c_s[1], abs=1e-9 * m * g)


# ---------------------------------------------------------------------------------------------- steady circle
_CIRCLE = dict(
    m_c=8.0, c_c=(0.06, 0.015, 0.05), I_c=(0.05, 0.08, 0.1),            # chassis: mass, COM, diagonal inertia
    m_p=3.0, c_p=(-0.05, -0.03, 0.15), I_p=(0.01, 0.02, 0.03),          # payload on a fixed joint
    m_k=0.4, c_k=(0.25, 0.0, -0.06), r_k=0.04,                          # front ball caster
    m_w=1.2, r_w=0.1, w_w=0.04, b=0.18,                                 # wheels at (0, +-b, 0)
)


def _circle_urdf(p) -> str:
    Is = p["m_w"] * p["r_w"] ** 2 / 2
    Ip = p["m_w"] * (3 * p["r_w"] ** 2 + p["w_w"] ** 2) / 12
    Ik = 0.4 * p["m_k"] * p["r_k"] ** 2

    def xyz(v):
        return " ".join(repr(float(t)) for t in v)

    def wheel(side, y, roll):
        return f"""
  <link name="wheel_{side}_link"><inertial><mass value="{p['m_w']}"/>
    <inertia ixx="{Ip}" ixy="0" ixz="0" iyy="{Ip}" iyz="0" izz="{Is}"/></inertial>
    <collision><geometry><cylinder radius="{p['r_w']}" length="{p['w_w']}"/></geometry></collision></link>
  <joint name="wheel_{side}_joint" type="continuous"><parent link="base_link"/><child link="wheel_{side}_link"/>
    <origin xyz="0 {y} 0" rpy="{roll} 0 0"/><axis xyz="0 0 1"/></joint>"""

    return f"""<?xml version="1.0"?>
<robot name="circle3">
  <link name="base_link"><inertial><origin xyz="{xyz(p['c_c'])}"/><mass value="{p['m_c']}"/>
    <inertia ixx="{p['I_c'][0]}" ixy="0" ixz="0" iyy="{p['I_c'][1]}" iyz="0" izz="{p['I_c'][2]}"/></inertial>
    <collision><origin xyz="{xyz(p['c_c'])}"/><geometry><box size="0.3 0.25 0.08"/></geometry></collision></link>
  <link name="payload"><inertial><mass value="{p['m_p']}"/>
    <inertia ixx="{p['I_p'][0]}" ixy="0" ixz="0" iyy="{p['I_p'][1]}" iyz="0" izz="{p['I_p'][2]}"/></inertial></link>
  <joint name="payload_joint" type="fixed"><parent link="base_link"/><child link="payload"/>
    <origin xyz="{xyz(p['c_p'])}"/></joint>
  <link name="caster"><inertial><mass value="{p['m_k']}"/>
    <inertia ixx="{Ik}" ixy="0" ixz="0" iyy="{Ik}" iyz="0" izz="{Ik}"/></inertial>
    <collision><geometry><sphere radius="{p['r_k']}"/></geometry></collision></link>
  <joint name="caster_joint" type="fixed"><parent link="base_link"/><child link="caster"/>
    <origin xyz="{xyz(p['c_k'])}"/></joint>{wheel('left', p['b'], -math.pi / 2)}{wheel('right', -p['b'], math.pi / 2)}
</robot>
"""


@pytest.mark.parametrize("root", ["planar", "xyyaw"])
@pytest.mark.parametrize("V, rho", [(0.8, 1.5), (-0.6, -0.9), (1.2, 0.4)])
def test_steady_circle_load_transfer_matches_closed_form(tmp_path, root, V, rho):
    r"""Steady circle, three supports: N from the library equals the closed form below, 1e-9 relative (to m g).

    The robot (two wheels at (0, +-b, 0), radius r; a front ball caster; a chassis and a payload whose
    centres of mass are off every axis; all written above) drives forward at V with yaw rate
    omega = V / rho: v = R(q) nu, nu = (V, omega), body-frame acceleration 0. In the base frame (x forward,
    z up, origin O at the axle midpoint, ground plane z = h = -r) every point P fixed to the base turns
    about C = (0, rho) with acceleration -omega^2 (P - C)_xy; wheel i (at y_i) also spins forward at
    s_i = u_i / r about +y, u_i = V - omega y_i the speed of its centre (rolling without slip).

    Linear momentum (m total mass, c = (x_c, y_c, z_c) its centre of mass): the ground supplies

        F = m a_c - m g_vec = (-m omega^2 x_c,  -m omega^2 (y_c - rho),  m g).

    Angular momentum about the centre of mass: the rigid part is I_c omega e_z (I_c the composite inertia
    about c: own inertias, all diagonal in base axes here, plus the parallel-axis products
    I_c,xz = -sum m_k (x_k - x_c)(z_k - z_c), I_c,yz likewise), the wheels' spin adds sum_i I_s s_i e_y
    (I_s = m_w r^2 / 2). Both are constant in base axes, which turn at omega e_z, so

        dH/dt = omega e_z x H = (-omega^2 I_c,yz - omega sum_i I_s s_i,   omega^2 I_c,xz,   0):

    the second term of the x row is the wheels' gyroscopic roll moment I_spin omega_spin omega_yaw.
    The ground's moment about G = (0, 0, h) balances it together with the force's lever arm
    p = c - G = (x_c, y_c, z_c - h) (gravity acts at c and has no moment about c):

        M_G = dH/dt + p x F
        M_Gx = m g y_c + m omega^2 (y_c - rho) (z_c - h) - omega^2 I_c,yz - omega sum_i I_s s_i
        M_Gy = -m g x_c - m omega^2 x_c (z_c - h) + omega^2 I_c,xz

    i.e. the centrifugal force m omega^2 (rho - y_c) acting outwards at the centre of mass's height
    z_c - h above the ground moves load to the outer wheel: sum y_i N_i = m g y_c - m a_y (z_c - h) + ...
    with a_y = omega^2 (rho - y_c) the centripetal acceleration. Tangential forces at ground level have no
    roll or pitch moment about G, so with three supports
    sum N_i = F_z, sum x_i N_i = -M_Gy, sum y_i N_i = M_Gx fix N exactly (a 3 x 3 solve here).
    """
    p = _CIRCLE
    path = tmp_path / "circle3.urdf"
    path.write_text(_circle_urdf(p))
    robot = nh.load_robot(path, root=root)
    loads = GroundLoads(robot)
    assert len(loads.supports) == 3 and robot.vehicle.name == "diffdrive"

    # closed form, from the parameters above only
    g, r, b = 9.81, p["r_w"], p["b"]
    h = -r
    Is = p["m_w"] * r ** 2 / 2
    Ip = p["m_w"] * (3 * r ** 2 + p["w_w"] ** 2) / 12
    Ik = 0.4 * p["m_k"] * p["r_k"] ** 2
    bodies = [  # (mass, COM, own diagonal inertia in base axes); the wheels' spin axis is y
        (p["m_c"], np.array(p["c_c"]), np.array(p["I_c"])),
        (p["m_p"], np.array(p["c_p"]), np.array(p["I_p"])),
        (p["m_k"], np.array(p["c_k"]), np.array([Ik, Ik, Ik])),
        (p["m_w"], np.array([0.0, b, 0.0]), np.array([Ip, Is, Ip])),
        (p["m_w"], np.array([0.0, -b, 0.0]), np.array([Ip, Is, Ip])),
    ]
    m = sum(mk for mk, _, _ in bodies)
    c = sum(mk * ck for mk, ck, _ in bodies) / m
    Ixz = -sum(mk * (ck[0] - c[0]) * (ck[2] - c[2]) for mk, ck, _ in bodies)
    Iyz = -sum(mk * (ck[1] - c[1]) * (ck[2] - c[2]) for mk, ck, _ in bodies)
    w = V / rho
    spin = sum(Is * (V - w * yi) / r for yi in (b, -b))
    zc = c[2] - h
    F = np.array([-m * w ** 2 * c[0], -m * w ** 2 * (c[1] - rho), m * g])
    Mx = m * g * c[1] + m * w ** 2 * (c[1] - rho) * zc - w ** 2 * Iyz - w * spin
    My = -m * g * c[0] - m * w ** 2 * c[0] * zc + w ** 2 * Ixz
    xs = np.array([s.position[:2] for s in loads.supports])
    N_cf = np.linalg.solve(np.vstack([np.ones(3), xs[:, 0], xs[:, 1]]), [F[2], -My, Mx])
    # the supports are where the parameters put them
    contacts = {"wheel_left_joint": (0.0, b), "wheel_right_joint": (0.0, -b), "caster": tuple(p["c_k"][:2])}
    for s in loads.supports:
        np.testing.assert_allclose(s.position, [*contacts[s.name], h], atol=1e-12)

    # the library, on the circle state
    assert m == pytest.approx(loads.mass, rel=1e-14)
    nu = np.array([V, w])
    Q, Vs, As = [], [], []
    for x0, y0, th0 in ((0.0, 0.0, 0.0), (1.3, -2.1, 0.7), (-0.4, 0.9, -2.6)):
        q = robot.configuration(x0, y0, th0)
        v = robot.null_space(q) @ nu
        vb = robot.root_coordinates.body_velocity(q, v)
        np.testing.assert_allclose(vb[:3], [V, 0.0, w], atol=1e-14)
        a = robot.root_coordinates.model_acceleration(q, vb, np.zeros(robot.nv))
        wr = loads.wrench(q, v, a)
        np.testing.assert_allclose(wr[:5], [*F, Mx, My], rtol=0, atol=1e-9 * m * g)
        N = loads.normal_forces(q, v, a)
        np.testing.assert_allclose(N, N_cf, rtol=0, atol=1e-9 * m * g)
        Q.append(q), Vs.append(v), As.append(a)
    np.testing.assert_allclose(loads.normal_forces_many(np.array(Q), np.array(Vs), np.array(As)),
                               np.tile(N_cf, (3, 1)), rtol=0, atol=1e-9 * m * g)
    # the outer wheel carries more than at rest (the load transfer is there and has the right sign)
    rest = loads.at_rest()
    outer = loads.names.index("wheel_right_joint" if rho > 0 else "wheel_left_joint")
    assert N_cf[outer] > rest[outer]


@pytest.mark.parametrize("tol", [0.0, -1e-3, float("nan"), float("inf")])
def test_a_contact_tolerance_that_is_not_a_positive_length_is_refused(diffdrive, tol):
    with pytest.raises(nh.OptionError) as info:
        find_supports(diffdrive, tol=tol)
    assert str(info.value).startswith(f"tol must be a positive number of metres, got {tol}")
    assert info.value.option == "tol" and (info.value.value == tol or math.isnan(tol))


# ---------------------------------------------------------------------------------------------- bad stances
def test_two_wheels_only_is_no_stable_stance(tmp_path):
    """The shipped diffdrive without its caster(s): GroundLoads refuses it (VehicleError, names listed)."""
    text = _without_spheres(nh.load_robot("diffdrive").source.xml)
    path = tmp_path / "two_wheels.urdf"
    path.write_text(text)
    robot = nh.load_robot(path)
    assert [s.kind for s in find_supports(robot)] == ["wheel", "wheel"]
    with pytest.raises(nh.VehicleError, match="no stable stance") as exc:
        GroundLoads(robot)
    assert exc.value.supports == ["wheel_left_joint", "wheel_right_joint"]
    assert "caster" in str(exc.value)
    # what a run's summary says instead of its normal forces: the same reason, with the two wheels named
    loads, why = ground_loads(robot)
    assert loads is None and why.startswith("no stable stance: 2 support(s) found (wheel_left_joint (wheel) at (")
    assert stance_text(robot, None) == why
    names = [s.name for s in find_supports(nh.load_robot("diffdrive"))]
    loads, text = ground_loads(nh.load_robot("diffdrive"))
    assert text == stance_text(None, loads) == f"{len(names)} supports: {', '.join(names)}" and len(names) >= 3


def test_supports_on_one_line_is_no_stable_stance(tmp_path):
    """Two wheels and a caster on the axle line between them: no stance either."""
    root = ET.fromstring(_circle_urdf(dict(_CIRCLE, c_k=(0.0, 0.05, -0.06))))
    path = tmp_path / "line.urdf"
    path.write_text(ET.tostring(root, encoding="unicode"))
    robot = nh.load_robot(path)
    with pytest.raises(nh.VehicleError, match="on one line") as exc:
        GroundLoads(robot)
    assert exc.value.supports == ["wheel_left_joint", "wheel_right_joint", "caster"]


def test_centre_of_mass_behind_the_rear_caster_has_negative_margin(tmp_path):
    """Caster 0.2 m behind the axle, a 15 kg payload 0.45 m behind it: the wheels would have to pull.
    Three supports on the axis: the caster carries m g x_c / x_k and each wheel (m g - N_k) / 2, so the
    margin is (1 - x_c / x_k) / 2 < 0 (checked to 1e-9)."""
    p = dict(_CIRCLE, c_k=(-0.2, 0.0, -0.06), c_p=(-0.45, 0.0, 0.05), m_p=15.0, c_c=(0.0, 0.0, 0.05))
    path = tmp_path / "tail_heavy.urdf"
    path.write_text(_circle_urdf(p))
    robot = nh.load_robot(path)
    loads = GroundLoads(robot)  # not refused: the caller reports N < 0 as tip-over
    m, com = _mass_and_com(robot)
    assert com[0] < -0.2
    margin = loads.stance_margin()
    assert margin < 0
    assert margin == pytest.approx((1 - com[0] / -0.2) / 2, rel=1e-9)
    N = loads.at_rest()
    assert N[loads.names.index("caster")] > m * 9.81
