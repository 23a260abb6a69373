"""Loading robots: shipped and example-robot-data URDFs, root choices, and bad input."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import nonholo_pin as nh
from nonholo_pin.model.roots import planar_to_xyyaw, xyyaw_to_planar
from nonholo_pin.model.sources import read_urdf
from nonholo_pin.model.urdf_params import parse_urdf

SHIPPED = Path(__file__).resolve().parents[1] / "urdf" / "diffdrive.urdf"


@pytest.mark.parametrize("name", ["tiago", "tiago_no_hand"])
@pytest.mark.parametrize("root", ["planar", "xyyaw"])
def test_tiago_loads_with_rank_3(name, root):
    robot = nh.load_robot(name, root=root)
    assert robot.m == 3
    assert robot.nv - robot.m == robot.nv - 3
    assert robot.root_link == "base_footprint"
    assert [w.radius for w in robot.wheels] == [0.0985, 0.0985]  # the collision cylinders
    assert robot.vehicle.track == pytest.approx(2 * 0.2022, abs=1e-12)
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = robot.random_configuration(rng)
        J, R = robot.constraint_jacobian(q), robot.null_space(q)
        assert np.linalg.matrix_rank(J) == 3
        assert np.abs(J @ R).max() <= 1e-12
        D = robot.mass_matrix(q)
        assert np.linalg.eigvalsh(D).min() > 0


def test_planar_and_textbook_models_agree_through_the_stated_map():
    """Kinetic energy and generalized forces agree under q_tb = map(q), v_tb = T v (roots module)."""
    rp = nh.load_robot("tiago_no_hand", root="planar")
    rt = nh.load_robot("tiago_no_hand", root="xyyaw")
    assert rp.joint_names()[1:] == rt.joint_names()[3:]
    rng = np.random.default_rng(1)
    for _ in range(20):
        q = rp.random_configuration(rng)
        v = rng.normal(size=rp.nv)
        qt, vt = planar_to_xyyaw(rp.model, q, v)
        q2, v2 = xyyaw_to_planar(rp.model, qt, vt)
        assert np.abs(q2 - q).max() <= 1e-12 and np.abs(v2 - v).max() <= 1e-12
        ke_p = 0.5 * v @ rp.mass_matrix(q) @ v
        ke_t = 0.5 * vt @ rt.mass_matrix(qt) @ vt
        assert ke_p == pytest.approx(ke_t, rel=1e-12)
        assert rp.vehicle_pose(q) == pytest.approx(rt.vehicle_pose(qt), abs=1e-12)


def test_configuration_places_the_vehicle_frame():
    robot = nh.load_robot("diffdrive")
    q = robot.configuration(1.0, -2.0, 0.5)
    assert robot.vehicle_pose(q) == pytest.approx([1.0, -2.0, 0.5], abs=1e-12)


def test_wheel_radius_override():
    robot = nh.load_robot("diffdrive", wheel_radius=0.12)
    assert [w.radius for w in robot.wheels] == [0.12, 0.12]


# ---------------------------------------------------------------------------- bad input
def test_missing_file():
    with pytest.raises(nh.RobotLoadError, match=r"not found: .*no_such\.urdf"):
        nh.load_robot("no_such.urdf")


def test_malformed_xml_names_file_and_line(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text('<?xml version="1.0"?>\n<robot name="x">\n  <link name="a">\n</robot>\n')
    with pytest.raises(nh.RobotLoadError, match=r"bad\.urdf, line 4"):
        nh.load_robot(bad)


def test_unknown_robot_name_lists_known():
    with pytest.raises(nh.RobotLoadError, match=r"unknown robot name 'tiagoo'.*diffdrive.*tiago_no_hand"):
        nh.load_robot("tiagoo")


def test_unresolvable_package_uri(tmp_path):
    text = SHIPPED.read_text().replace(
        '<geometry><sphere radius="0.05"/></geometry>\n      <material name="caster_grey"/>',
        '<geometry><mesh filename="package://no_such_pkg/meshes/caster.stl"/></geometry>\n'
        '      <material name="caster_grey"/>',
        1,
    )
    assert "no_such_pkg" in text
    f = tmp_path / "meshy.urdf"
    f.write_text(text)
    robot = nh.load_robot(f)  # a visual mesh is not needed: it is reported, not refused
    (mesh,) = robot.source.missing()
    assert (mesh.uri, mesh.kind, mesh.link) == ("package://no_such_pkg/meshes/caster.stl", "visual", "caster_link")
    assert mesh.where == "package 'no_such_pkg' not found"


def test_package_uri_resolves_with_package_dirs(tmp_path):
    pkg = tmp_path / "pkgs" / "my_pkg" / "meshes"
    pkg.mkdir(parents=True)
    (pkg / "caster.stl").write_text("solid x\nendsolid x\n")
    text = SHIPPED.read_text().replace(
        '<geometry><sphere radius="0.05"/></geometry>\n      <material name="caster_grey"/>',
        '<geometry><mesh filename="package://my_pkg/meshes/caster.stl"/></geometry>\n'
        '      <material name="caster_grey"/>',
        1,
    )
    f = tmp_path / "meshy.urdf"
    f.write_text(text)
    assert read_urdf(f, [tmp_path / "pkgs"]).path == f


def test_wheel_joint_not_found_lists_joints():
    with pytest.raises(nh.WheelError, match=r"'left_wheel' not found.*wheel_left_joint.*wheel_right_joint"):
        nh.load_robot("diffdrive", wheels=["left_wheel", "wheel_right_joint"])


def test_wheel_axis_not_horizontal(tmp_path):
    text = SHIPPED.read_text().replace(
        '<origin xyz="0 0.20 0" rpy="-1.5707963267948966 0 0"/>', '<origin xyz="0 0.20 0" rpy="-1.2 0 0"/>'
    )
    f = tmp_path / "tilted.urdf"
    f.write_text(text)
    with pytest.raises(nh.VehicleError, match=r"found 1.*wheel_left_joint \(spin axis .* is not horizontal"):
        nh.load_robot(f)  # searched: the tilted wheel is not taken as a wheel, and the error says why
    with pytest.raises(nh.WheelError, match=r"'wheel_left_joint'.*not horizontal"):
        nh.load_robot(f, wheels=["wheel_left_joint", "wheel_right_joint"])  # named: refused as a wheel


def test_signs_come_from_geometry_not_conventions(tmp_path):
    """Left wheel re-described: frame turned 90 deg about z,
    spin about its local +x axis (world +y, as before), cylinder
    turned onto that axis. Same physical wheel, so the same constraint rows and the same radius."""
    text = SHIPPED.read_text()
    left = text.index('<link name="wheel_left_link">')
    block_end = text.index("</joint>", left) + len("</joint>")
    block = text[left:block_end]
    new = (block.replace('<origin xyz="0 0.20 0" rpy="-1.5707963267948966 0 0"/>',
                         '<origin xyz="0 0.20 0" rpy="0 0 1.5707963267948966"/>')
                .replace('<axis xyz="0 0 1"/>', '<axis xyz="1 0 0"/>')
                .replace('<collision>\n      <geometry><cylinder',
                         '<collision>\n      <origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/>\n'
                         '      <geometry><cylinder'))
    assert new.count("rpy=\"0 1.5707963267948966 0\"") == 1 and 'axis xyz="1 0 0"' in new
    f = tmp_path / "turned.urdf"
    f.write_text(text[:left] + new + text[block_end:])
    turned, original = nh.load_robot(f), nh.load_robot("diffdrive")
    assert turned.wheels[0].radius == pytest.approx(0.10)
    rng = np.random.default_rng(3)
    for _ in range(10):
        q = original.random_configuration(rng)
        assert np.abs(turned.constraint_jacobian(q) - original.constraint_jacobian(q)).max() <= 1e-12
    # spinning about -x instead: the joint's positive direction reverses, so does its column only
    g = tmp_path / "reversed.urdf"
    g.write_text(text[:left] + new.replace('<axis xyz="1 0 0"/>', '<axis xyz="-1 0 0"/>') + text[block_end:])
    reversed_ = nh.load_robot(g)
    q = original.random_configuration(rng)
    J_expected = original.constraint_jacobian(q).copy()
    J_expected[:, original.wheels[0].idx_v] *= -1
    assert np.abs(reversed_.constraint_jacobian(q) - J_expected).max() <= 1e-12


def test_non_coaxial_wheels_cannot_form_a_differential_drive(tmp_path):
    text = SHIPPED.read_text().replace('<origin xyz="0 -0.20 0" rpy="1.5707963267948966 0 0"/>',
                                       '<origin xyz="0.1 -0.20 0" rpy="1.5707963267948966 0 0"/>')
    f = tmp_path / "skew.urdf"
    f.write_text(text)
    with pytest.raises(nh.VehicleError, match="not coaxial"):
        nh.load_robot(f)


# ---------------------------------------------------------------------------- CLI
def _cli(*args):
    return subprocess.run([sys.executable, "-m", "nonholo_pin", *args], capture_output=True, text=True, timeout=120)


def test_cli_info_prints_the_summary():
    out = _cli("info", "tiago")
    assert out.returncode == 0, out.stderr
    text = out.stdout
    assert re.search(r"nq / nv\s+54 / 51", text)
    assert "wheel_left_joint" in text and "radius 0.0985 m" in text
    assert "track 0.4044 m" in text
    assert "constraint rank m = 3" in text and "n - m = 48" in text
    mass = float(re.search(r"mass\s+([0-9.]+) kg", text).group(1))
    urdf = parse_urdf(read_urdf("tiago").xml)  # yourdfpy, independent of Pinocchio
    assert mass == pytest.approx(sum(l.inertial.mass for l in urdf.robot.links if l.inertial), abs=1e-4)


def test_cli_bad_robot_exits_nonzero_without_traceback():
    out = _cli("info", "nope")
    assert out.returncode == 2
    assert "unknown robot name 'nope'" in out.stderr
    assert "Traceback" not in out.stderr
