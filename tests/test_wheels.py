"""Wheel detection and wheel geometry: roles, radii, named wheels, refusals and constraint-row signs.

Covers ``model/detection.py`` (:func:`detect_wheels`) and ``model/wheels.py`` (:func:`find_wheels`,
:func:`find_steering`). Expected radii, centres and axes are read from the URDF text by hand
(xml.etree and the small forward kinematics of ``test_vehicles``), never from the library.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import nonholo_pin as nh
from nonholo_pin.model.detection import detect_wheels
from nonholo_pin.model.urdf_params import parse_urdf
from nonholo_pin.model.wheels import find_steering, find_wheels

from .test_vehicles import (
    CAR_URDF,
    DIFF_URDF,
    FOOT,
    FOOT_OFFSET_YAWED,
    FRONT,
    REAR,
    ROOTS,
    STEER,
    Variant,
    _joint,
    _link,
    geometry,
)

TOL = 1e-12


def _write(tmp_path: Path, name: str, tree: ET.Element) -> Path:
    path = tmp_path / name
    path.write_text(ET.tostring(tree, encoding="unicode"))
    return path


def _hand_radius(text: str, joint: str) -> float:
    """The collision cylinder radius of the joint's child link, read with xml.etree only."""
    tree = ET.fromstring(text)
    j = next(j for j in tree.findall("joint") if j.get("name") == joint)
    link = next(link for link in tree.findall("link") if link.get("name") == j.find("child").get("link"))
    (cyl,) = link.findall("collision/geometry/cylinder")
    return float(cyl.get("radius"))


# ============================================================================ shipped robots, tiago
@pytest.mark.parametrize("path", [DIFF_URDF, CAR_URDF], ids=["diffdrive", "carlike"])
def test_shipped_robots_roles_radii_and_geometry(path):
    text = path.read_text()
    geo = geometry(text)
    layout = nh.load_robot(path).layout
    assert not layout.named and layout.casters == () and layout.ignored == ()
    assert [w.joint for w in layout.fixed] == list(REAR)
    if path == CAR_URDF:
        (front,) = layout.steered
        assert front.joint == FRONT and front.role == "steered" and front.mount == STEER
        assert np.abs(front.mount_axis - geo.axis(STEER)).max() <= TOL
    else:
        assert layout.steered == ()
    for w in layout.rolling:
        assert w.radius == _hand_radius(text, w.joint) == 0.10
        assert np.abs(w.centre - geo.centre(w.joint)).max() <= TOL
        assert np.abs(w.axis - geo.axis(w.joint)).max() <= TOL
        assert w.contact_height == pytest.approx(-0.10, abs=TOL)  # the files' stated ground plane
    assert layout.ground_spread() <= TOL


@pytest.fixture(scope="module")
def tiago():
    return nh.load_robot("tiago")


def test_tiago_has_two_fixed_wheels_with_the_urdf_cylinder_radius(tiago):
    text = Path(tiago.source.path).read_text()  # the file itself, parsed by hand
    layout = tiago.layout
    assert {w.joint for w in layout.fixed} == set(REAR)
    assert layout.steered == () and layout.casters == ()  # its casters are fixed joints: supports only
    geo = geometry(text)
    assert geo.root == "base_footprint"
    for w in layout.fixed:
        r = _hand_radius(text, w.joint)
        assert r == 0.0985
        assert w.radius == r
        assert np.abs(w.centre - geo.centre(w.joint)).max() <= TOL
        assert abs(w.axis[2]) <= 1e-6 and abs(abs(w.axis[1]) - 1.0) <= 1e-9
    assert [w.radius for w in tiago.wheels] == [0.0985, 0.0985]
    assert not {j for j, _ in layout.ignored} & set(REAR)
    assert all("not horizontal" in why for _, why in layout.ignored)  # hand joints with cylinders


# ============================================================================ what is a wheel
def _diff_with_left_geometry(shape: ET.Element, origin: dict | None = None) -> ET.Element:
    """The shipped diffdrive with the left wheel link's visual and collision geometry replaced."""
    tree = ET.fromstring(DIFF_URDF.read_text())
    link = _link(tree, "wheel_left_link")
    for tag in ("visual", "collision"):
        for el in link.findall(tag):
            for o in el.findall("origin"):
                el.remove(o)
            if origin is not None:
                el.insert(0, ET.Element("origin", **origin))
            g = el.find("geometry")
            for child in list(g):
                g.remove(child)
            g.append(ET.Element(shape.tag, **shape.attrib))
    return tree


@pytest.mark.parametrize("root", ROOTS)
def test_sphere_wheel_is_detected_with_its_radius(root, tmp_path):
    path = _write(tmp_path, "sphere.urdf", _diff_with_left_geometry(ET.Element("sphere", radius="0.1")))
    robot = nh.load_robot(path, root=root)
    left = next(w for w in robot.layout.fixed if w.joint == "wheel_left_joint")
    assert left.radius == 0.1 and "sphere" in left.why
    assert robot.vehicle.name == "diffdrive"
    # a sphere of the same radius rolls like the cylinder: same rows as the shipped robot
    shipped = nh.load_robot(DIFF_URDF, root=root)
    rng = np.random.default_rng(80)
    for _ in range(10):
        q = shipped.random_configuration(rng)
        assert np.abs(robot.constraint_jacobian(q) - shipped.constraint_jacobian(q)).max() <= TOL


NOT_WHEELS = {
    "cylinder-across": ("cylinder", dict(xyz="0 0 0", rpy="1.5707963267948966 0 0")),  # about link y, joint z
    "cylinder-off-axis": ("cylinder", dict(xyz="0.05 0 0", rpy="0 0 0")),  # about the joint axis, 5 cm off it
    "sphere-off-axis": ("sphere", dict(xyz="0 0.05 0", rpy="0 0 0")),  # 5 cm off the joint axis
}


def _not_a_wheel(tmp_path, case, radius="0.1") -> Path:
    shape, origin = NOT_WHEELS[case]
    el = ET.Element(shape, radius=radius, **({"length": "0.04"} if shape == "cylinder" else {}))
    return _write(tmp_path, f"{case}.urdf", _diff_with_left_geometry(el, origin))


@pytest.mark.parametrize("case", list(NOT_WHEELS))
def test_geometry_not_about_the_joint_axis_is_not_a_wheel(case, tmp_path):
    path = _not_a_wheel(tmp_path, case)
    layout = detect_wheels(parse_urdf(path.read_text()))
    assert [w.joint for w in layout.rolling + layout.casters] == ["wheel_right_joint"]
    assert "wheel_left_joint" not in {j for j, _ in layout.ignored}  # not wheel-like at all
    with pytest.raises(nh.VehicleError, match="needs exactly two wheels on the base") as info:
        nh.load_robot(path)
    assert info.value.found == "1 fixed (wheel_right_joint), 0 steered, 0 casters"
    # named, the joint is a wheel, with the radius the caller gives
    named = detect_wheels(parse_urdf(path.read_text()), names=list(REAR), radii={"wheel_left_joint": 0.1})
    assert [w.joint for w in named.fixed] == list(REAR) and named.fixed[0].radius == 0.1
    assert detect_wheels(parse_urdf(path.read_text()), names=list(REAR)).fixed[0].radius is None
    robot = nh.load_robot(path, wheels=list(REAR), wheel_radius=0.1)
    shipped = nh.load_robot(DIFF_URDF)
    q = shipped.random_configuration(np.random.default_rng(81))
    assert np.abs(robot.constraint_jacobian(q) - shipped.constraint_jacobian(q)).max() <= TOL


@pytest.mark.parametrize("case", [
    "cylinder-across",
    "cylinder-off-axis",
    "sphere-off-axis",
])
def test_named_wheel_without_wheel_geometry_needs_a_radius(case, tmp_path):
    """Detection says of the named left wheel 'no wheel geometry (radius to be given)': loading without
    wheel_radius must then refuse and ask for it, not take the radius of a shape that is no wheel."""
    with pytest.raises(nh.WheelError, match=r"'wheel_left_joint'.*pass wheel_radius"):
        nh.load_robot(_not_a_wheel(tmp_path, case), wheels=list(REAR))


def test_named_wheel_radius_read_later_still_meets_the_ground_plane_check(tmp_path):
    """Left wheel named, its only shape a 0.3 m cylinder 5 cm off the axis: whatever radius is used, a
    robot whose contacts are 0.2 m apart (r = 0.3 vs 0.1, same centre height) must not load."""
    path = _not_a_wheel(tmp_path, "cylinder-off-axis", radius="0.3")
    with pytest.raises((nh.WheelError, nh.VehicleError)):
        robot = nh.load_robot(path, wheels=list(REAR))
        print("loaded with radii", [w.radius for w in robot.wheels])


def test_named_wheels_with_a_radius_override():
    urdf = parse_urdf(DIFF_URDF.read_text())
    layout = detect_wheels(urdf, names=list(REAR), radii={"wheel_left_joint": 0.11})
    assert layout.named
    left, right = layout.fixed
    assert (left.joint, left.radius) == ("wheel_left_joint", 0.11) and "given" in left.why
    assert (right.joint, right.radius) == ("wheel_right_joint", _hand_radius(DIFF_URDF.read_text(), right.joint))
    # through load_robot: one radius per named wheel, and the rows' spin entries scale with it
    robot = nh.load_robot(DIFF_URDF, wheels=list(REAR), wheel_radius=[0.12, 0.12])
    assert [w.radius for w in robot.wheels] == [0.12, 0.12]
    J = robot.constraint_jacobian(robot.neutral())
    for w in robot.wheels:
        row = robot.constraint_labels.index(f"{w.joint_name}:longitudinal")
        assert J[row, w.idx_v] == pytest.approx(-0.12 * w.row_sign, abs=TOL)
    car = nh.load_robot(CAR_URDF, wheel_radius=0.12)  # one radius for every detected wheel
    assert sorted(w.radius for w in car.wheels) == [0.12, 0.12, 0.12]


def test_named_joint_that_does_not_exist_raises_with_the_joint():
    urdf = parse_urdf(DIFF_URDF.read_text())
    with pytest.raises(nh.WheelError, match=r"'no_such_joint' not found.*wheel_left_joint") as info:
        detect_wheels(urdf, names=["wheel_left_joint", "no_such_joint"])
    assert info.value.joint == "no_such_joint"
    with pytest.raises(nh.WheelError, match="'no_such_joint' not found") as info:
        nh.load_robot(DIFF_URDF, wheels=["wheel_left_joint", "no_such_joint"])
    assert info.value.joint == "no_such_joint"
    with pytest.raises(nh.WheelError, match="'caster_joint' is fixed") as info:
        detect_wheels(urdf, names=["caster_joint", "wheel_right_joint"])
    assert info.value.joint == "caster_joint"
    model = pin.buildModelFromXML(DIFF_URDF.read_text(), pin.JointModelPlanar())
    with pytest.raises(nh.WheelError, match="'ghost' not found") as info:
        find_wheels(model, ["ghost"], [0.1], 1, lambda name, axis: 0.1)
    assert info.value.joint == "ghost"
    with pytest.raises(nh.VehicleError, match="steering joint 'ghost_steer' not found") as info:
        nh.load_robot(CAR_URDF, steering=["ghost_steer"])
    assert info.value.joint == "ghost_steer"


def test_detection_looks_at_no_name(tmp_path):
    """Every joint and link of the car renamed to opaque names: the same layout is found."""
    text = CAR_URDF.read_text()
    names = re.findall(r'<(?:link|joint) name="([^"]+)"', text)
    mapping = {n: f"n{k}" for k, n in enumerate(names)}
    text = re.sub(r'(name|link)="([^"]+)"', lambda m: f'{m.group(1)}="{mapping.get(m.group(2), m.group(2))}"', text)
    path = tmp_path / "opaque.urdf"
    path.write_text(text)
    robot = nh.load_robot(path)
    assert robot.vehicle.name == "carlike"
    assert {w.joint for w in robot.layout.fixed} == {mapping[j] for j in REAR}
    (front,) = robot.layout.steered
    assert (front.joint, front.mount) == (mapping[FRONT], mapping[STEER])


def test_a_caster_named_as_steering_is_steered():
    urdf = parse_urdf(Variant("caster", "diffdrive", dict(caster=True)).text())
    found = detect_wheels(urdf)
    (caster,) = found.casters
    assert caster.role == "caster" and "0.05 m of trail" in caster.why
    named = detect_wheels(urdf, steering=["caster_swivel_joint"])
    assert named.casters == () and [w.joint for w in named.steered] == ["caster_wheel_joint"]


def test_ground_spread_of_uneven_wheels(tmp_path):
    tree = ET.fromstring(DIFF_URDF.read_text())
    for cyl in _link(tree, "wheel_right_link").iter("cylinder"):
        cyl.set("radius", "0.12")
    layout = detect_wheels(parse_urdf(ET.tostring(tree, encoding="unicode")))
    heights = {w.joint: w.contact_height for w in layout.fixed}
    assert heights == pytest.approx({"wheel_left_joint": -0.10, "wheel_right_joint": -0.12}, abs=TOL)
    assert layout.ground_spread() == pytest.approx(0.02, abs=TOL)


# ============================================================================ find_steering
@pytest.mark.parametrize("options", [
    dict(), dict(steer_axis=-1.0), dict(steer_rpy=(np.pi, 0.0, 0.0)),
    dict(steer_rpy=(np.pi, 0.0, 0.0), steer_axis=-1.0), dict(steer_rpy=(0.0, 0.0, 0.4), footprint=FOOT),
], ids=["+z", "axis-down", "frame-rolled", "rolled-and-down", "yawed-footprint"])
def test_find_steering_sign_from_the_geometry(options):
    text = Variant("s", "carlike", options).text()
    model = pin.buildModelFromXML(text, pin.JointModelPlanar())
    (st,) = find_steering(model, [STEER])
    geo = geometry(text)
    assert st.sign == geo.steering_sign()
    assert np.abs(st.axis - geo.axis(STEER)).max() <= TOL
    assert np.abs(st.centre - geo.centre(STEER)).max() <= TOL
    jm = model.joints[model.getJointId(STEER)]
    assert (st.idx_q, st.idx_v) == (jm.idx_q, jm.idx_v)


def test_find_steering_refuses_a_tilted_or_missing_joint():
    tree = ET.fromstring(CAR_URDF.read_text())
    _joint(tree, STEER).find("axis").set("xyz", "1 0 0")
    model = pin.buildModelFromXML(ET.tostring(tree, encoding="unicode"), pin.JointModelPlanar())
    with pytest.raises(nh.VehicleError, match=r"'steering_joint': axis \[1\.0, 0\.0, 0\.0\] is not vertical") as info:
        find_steering(model, [STEER])
    assert info.value.joint == STEER
    with pytest.raises(nh.VehicleError, match="'nope' not found") as info:
        find_steering(model, ["nope"])
    assert info.value.joint == "nope"


# ============================================================================ row signs
SIGN_VARIANTS = [
    Variant("shipped", "diffdrive"),
    Variant("spin_flipped", "diffdrive", dict(left="flip-y", right="flip+y")),
    Variant("both_plus_y", "diffdrive", dict(left="ship+y", right="flip+y", footprint=FOOT)),
    Variant("rolled", "diffdrive", dict(left="yawpi-y", right="axisx-y", footprint=FOOT_OFFSET_YAWED)),
    Variant("shipped", "carlike"),
    Variant("spin_flipped", "carlike", dict(left="flip-y", right="flip+y", front="flip-y")),
    Variant("rolled", "carlike", dict(left="pitch-y", right="axleroll+y", front="yawpi_roll-y",
                                      steer_rpy=(np.pi, 0.0, 0.0), footprint=FOOT)),
]


@pytest.mark.parametrize("root", ROOTS)
@pytest.mark.parametrize("variant", SIGN_VARIANTS, ids=lambda v: f"{v.kind}-{v.name}")
def test_row_signs_point_the_longitudinal_row_along_base_x(variant, root, tmp_path):
    """At the neutral configuration every wheel's longitudinal row is (vx, vy, omega) = (1, 0, -c_y),
    its lateral row (0, 1, c_x), whichever way its URDF axis points; the spin entry is -r s with
    s = sign((a x e_z)_x) for the axis a read from the text, and a steering rate moves no contact."""
    robot = nh.load_robot(variant.write(tmp_path), root=root)
    geo = geometry(robot.source.xml)
    J = robot.constraint_jacobian(robot.neutral())
    steering = robot.steering_indices
    for w in robot.wheels:
        a, c, r = geo.axis(w.joint_name), geo.centre(w.joint_name), geo.radius(w.joint_name)
        s = float(np.sign(a[1]))  # (a x e_z)_x = a_y for the lateral axles here
        assert w.row_sign == s
        long_row = J[robot.constraint_labels.index(f"{w.joint_name}:longitudinal")]
        assert np.abs(long_row[:3] - [1.0, 0.0, -c[1]]).max() <= TOL
        assert long_row[w.idx_v] == pytest.approx(-r * s, abs=TOL)
        assert np.abs(long_row[steering]).max(initial=0.0) <= TOL
        label = f"{w.joint_name}:lateral"
        if label in robot.constraint_labels:
            lat_row = J[robot.constraint_labels.index(label)]
            assert np.abs(lat_row[:3] - [0.0, 1.0, c[0]]).max() <= TOL
            assert abs(lat_row[w.idx_v]) <= TOL
            assert np.abs(lat_row[steering]).max(initial=0.0) <= TOL
    assert robot.dropped_rows == [f"{robot.wheels[1].joint_name}:lateral"]


def test_a_screw_joint_is_not_a_wheel_and_a_callers_radius_gets_the_spin_axis():
    """A helical joint (nv = 1, turning about y while it advances 0.1 m a radian) is refused as a wheel: only a
    joint that turns without moving its origin rolls. ``urdf_radius`` (radius None) is asked with each wheel's
    name and its spin axis in the joint frame, and the wheel takes what it returns."""
    model = pin.Model()
    root = model.addJoint(0, pin.JointModelPlanar(), pin.SE3.Identity(), "root")
    model.appendBodyToJoint(root, pin.Inertia.FromSphere(10.0, 0.1), pin.SE3.Identity())
    screw = model.addJoint(root, pin.JointModelHelicalUnaligned(np.array([0.0, 1.0, 0.0]), 0.1),
                           pin.SE3(np.eye(3), np.array([0.0, 0.2, 0.0])), "screw")
    model.appendBodyToJoint(screw, pin.Inertia.FromSphere(1.0, 0.1), pin.SE3.Identity())
    with pytest.raises(nh.WheelError, match="is not a single revolute joint") as info:
        find_wheels(model, ["screw"], [0.1], 1)
    assert info.value.joint == "screw"
    model = pin.buildModelFromXML(DIFF_URDF.read_text(), pin.JointModelPlanar())
    asked = []
    wheels = find_wheels(model, ["wheel_left_joint", "wheel_right_joint"], [None, None], 1,
                         lambda name, axis: asked.append((name, axis)) or (0.1 if "left" in name else 0.11))
    assert [w.radius for w in wheels] == [0.1, 0.11]
    assert [n for n, _ in asked] == ["wheel_left_joint", "wheel_right_joint"]
    for (_, axis), w in zip(asked, wheels):
        np.testing.assert_array_equal(axis, w.axis_local)


def test_round_mesh_radius_width_and_centre_offset_of_a_ring():
    """A dense ring of radius r = 0.1 m, 0.04 m wide along its axis (y), its centre d = 3e-4 m off the axis (x):
    radius r + d (the farthest vertex), width 0.04, offset along the axis 0.005 (it spans [-0.015, 0.025]), and
    the centre's distance from the axis d (half the largest difference of the reach in opposite directions);
    vertices all on the axis are no wheel (radius 0)."""
    from nonholo_pin.model.detection import round_mesh

    r, d = 0.1, 3e-4
    th = np.linspace(0.0, 2 * np.pi, 7200, endpoint=False)
    ring = np.array([(d + r * np.cos(t), y, r * np.sin(t)) for y in (-0.015, 0.025) for t in th])
    radius, width, offset, off = round_mesh(ring, np.array([0.0, 1.0, 0.0]))
    assert radius == pytest.approx(r + d, rel=1e-12)
    assert width == pytest.approx(0.04, rel=1e-12) and offset == pytest.approx(0.005, rel=1e-12)
    assert off == pytest.approx(d, rel=1e-6)
    assert round_mesh(np.array([[0.0, -0.01, 0.0], [0.0, 0.02, 0.0]]), np.array([0.0, 1.0, 0.0])) is None


_MESH_WHEELS = """<?xml version="1.0"?>
<robot name="mesh_wheels">
  <link name="base"><inertial><mass value="5"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>\
</inertial></link>
  <link name="wl"><inertial><mass value="1"/><inertia ixx="0.003" ixy="0" ixz="0" iyy="0.003" iyz="0" izz="0.005"/>\
</inertial><collision><origin xyz="0 0 0.01"/><geometry><mesh filename="MESH"/></geometry></collision></link>
  <link name="wr"><inertial><mass value="1"/><inertia ixx="0.003" ixy="0" ixz="0" iyy="0.003" iyz="0" izz="0.005"/>\
</inertial><collision><origin xyz="0 0 0.01"/><geometry><mesh filename="MESH"/></geometry></collision></link>
  <joint name="jl" type="continuous"><parent link="base"/><child link="wl"/>
    <origin xyz="0 0.2 0" rpy="-1.5707963267948966 0 0"/><axis xyz="0 0 1"/></joint>
  <joint name="jr" type="continuous"><parent link="base"/><child link="wr"/>
    <origin xyz="0 -0.2 0" rpy="-1.5707963267948966 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="caster"><collision><origin xyz="0.3 0 -0.07"/><geometry><sphere radius="0.03"/></geometry></collision>\
</link>
  <joint name="caster_joint" type="fixed"><parent link="base"/><child link="caster"/></joint>
</robot>
"""


def test_wheels_from_collision_meshes_take_the_meshs_radius_width_and_offset(tmp_path):
    """Wheels whose only geometry is a collision mesh (an STL cylinder r = 0.1 m, 0.04 m long, about its z axis
    = the joint's axis) placed 0.01 m along the axis: each is a wheel of radius 0.1 m, width 0.04 m, its tyre
    0.01 m along the axis from the joint (the mesh's placement applied), read from the collision mesh."""
    import trimesh

    from nonholo_pin.model.urdf_params import parse_urdf

    stl = tmp_path / "tyre.stl"
    trimesh.creation.cylinder(radius=0.1, height=0.04, sections=256).export(stl)
    urdf = parse_urdf(_MESH_WHEELS.replace("MESH", str(stl)))
    assert detect_wheels(urdf).fixed == ()  # a mesh that cannot be looked up makes no wheel
    layout = detect_wheels(urdf, resolve=Path)
    assert [w.joint for w in layout.fixed] == ["jl", "jr"]
    for w in layout.fixed:
        # an STL holds float32 vertices
        assert w.shape.radius == pytest.approx(0.1, rel=1e-6) and w.shape.width == pytest.approx(0.04, rel=1e-6)
        assert w.shape.offset == pytest.approx(0.01, abs=1e-7)
        assert w.shape.what.startswith(f"collision mesh {stl}") and w.shape.mesh == str(stl)
