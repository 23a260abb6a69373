"""Robot descriptions as people publish them (tests/data/robots, see its README): each loads or is refused for the
right reason, through the library and the command line.

Independent sources: the files' own bytes (sha256 of the upstream copies), their authors' numbers (wheel radii,
tracks), the rolling constraints themselves (J R and J v at rounding level), the total weight for the normal forces.
"""

from __future__ import annotations

import hashlib
import json
import math
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

import nonholo_pin as nh

DATA = Path(__file__).resolve().parent / "data" / "robots"
STUBS = DATA / "_xacro_stubs"
#: Folders the source distribution leaves out (their licence, README.md there): their tests skip without them.
RESTRICTED = ("fetch", "freight", "racecar")


def _needs(path: str) -> None:
    if not (DATA / path).exists():
        pytest.skip(f"{path} is not in this copy of the tests (tests/data/robots/README.md, Licences)")

#: name -> (file below DATA, load_robot keywords, wheel radius m, track m)
LOADS = {
    "turtlebot3-burger": ("turtlebot3_burger/plain_2.2.5/turtlebot3_description/urdf/turtlebot3_burger.urdf", {},
                          0.033, 0.16),
    "turtlebot3-burger-main": ("turtlebot3_burger/main_namespace/turtlebot3_description/urdf/turtlebot3_burger.urdf",
                               {}, 0.033, 0.16),
    "turtlebot3-burger-noetic": ("turtlebot3_burger/noetic_xacro/turtlebot3_description/urdf/"
                                 "turtlebot3_burger.urdf.xacro", {}, 0.033, 0.16),
    "turtlebot3-waffle": ("turtlebot3_waffle/plain_2.2.5/turtlebot3_description/urdf/turtlebot3_waffle.urdf", {},
                          0.033, 0.288),
    "kobuki": ("kobuki/kobuki_description/urdf/kobuki_standalone.urdf.xacro", {}, 0.035, 0.23),
    "sam_bot": ("sam_bot/sam_bot_description/src/description/sam_bot_description.urdf", {}, 0.10, 0.36),
    "fetch": ("fetch/fetch_description/robots/fetch.urdf", {}, 0.0603, 0.3748),
    "freight": ("freight/fetch_description/robots/freight.urdf", {}, 0.0603, 0.3748),
}

#: name -> (file, load_robot keywords, the words the refusal must hold)
REFUSED = {
    "husky": ("husky/husky_description/urdf/husky.urdf.xacro",
              {"xacro_args": ["gazebo_controllers:=control.yaml"]},
              ["skid-steer: 4 wheels on 2 parallel axles, none steered", "cannot turn without its wheels sliding"]),
    "jackal": ("jackal/jackal_description/urdf/jackal.urdf.xacro", {"package_dirs": [STUBS]},
               ["skid-steer: 4 wheels on 2 parallel axles", "cannot turn without its wheels sliding"]),
    "leo": ("leo_rover/leo_description/urdf/leo.urdf.xacro", {},
            ["skid-steer: 4 wheels on 2 parallel axles", "mecanum or omni wheels modelled as plain cylinders"]),
    "leo-sim": ("leo_rover/leo_description/urdf/leo_sim.urdf.xacro", {},
                ["skid-steer", "on the passive joint rocker_L_joint, rocker_R_joint (a rocker or bogie)"]),
    "ridgeback": ("ridgeback/ridgeback_description/urdf/ridgeback.urdf.xacro", {"package_dirs": [STUBS]},
                  ["skid-steer: 4 wheels on 2 parallel axles", "front_left_wheel, front_right_wheel on the passive "
                   "joint front_rocker"]),
    "mpo_700": ("mpo_700/neo_mpo_700-2/robot_model/mpo_700/mpo_700.urdf.xacro", {},
                ["4 wheels", "offset from along its own axis", "moves its wheels' contact points sideways"]),
    "pr2": ("pr2/pr2_description/robots/pr2.urdf.xacro", {},
            ["8 wheels", "a powered-caster base", "moves its wheels' contact points sideways"]),
    "pioneer3dx": ("pioneer3dx/amr_robots_description/urdf/pioneer3dx.urdf", {},
                   ["caster_swivel_hubcap_joint hangs on joint 'base_caster_swivel_joint'", "is its <axis> missing?",
                    "cylinders on fixed joints (", "make their joints continuous"]),
    "mp_400": ("mp_400/neo_mp_400-2/robot_model/mp_400/mp_400.urdf", {},
               ["no vehicle class fits the wheels found (0 fixed, 0 steered, 0 casters)"]),
}


def test_the_copies_are_the_upstream_bytes():
    """Every file README.md lists as copied is byte for byte its repository's (provenance.json's sha256)."""
    entries = json.loads((DATA / "provenance.json").read_text())
    assert len(entries) >= 100
    for e in entries:
        if e["file"].split("/")[0] in RESTRICTED and not (DATA / e["file"]).exists():
            continue  # a source distribution without them
        data = (DATA / e["file"]).read_bytes()
        assert hashlib.sha256(data).hexdigest() == e["sha256"], e["file"]
        assert len(e["commit"]) == 40 and "/" in e["repository"]
    robots = {e["file"].split("/")[0] for e in entries}
    assert len(robots) >= 15  # the 15 robots of the issue (TurtleBot3 burger in three variants)


@pytest.fixture(scope="module", params=list(LOADS))
def loaded(request):
    file, kw, radius, track = LOADS[request.param]
    _needs(file)
    with warnings.catch_warnings():  # Fetch's missing collision meshes: their own test
        warnings.simplefilter("ignore")
        robot = nh.load_robot(DATA / file, **kw)
    return request.param, robot, radius, track


def test_published_differential_drives_load_with_their_authors_geometry(loaded):
    name, robot, radius, track = loaded
    assert robot.vehicle.name == "diffdrive"
    assert [w.radius for w in robot.wheels] == pytest.approx([radius, radius], abs=1e-4)
    assert robot.vehicle.track == pytest.approx(track, abs=1e-4)
    assert not any("${" in n for n in robot.joint_names())  # xacro expanded, not parsed as text
    rng = np.random.default_rng(0)
    for _ in range(5):  # the rounded rpy made exact: the rolling model holds to rounding
        q = robot.random_configuration(rng)
        assert np.abs(robot.constraint_jacobian(q) @ robot.null_space(q)).max() <= 1e-12, name


def test_rounded_rotations_are_snapped_and_reported():
    robot = nh.load_robot(DATA / LOADS["turtlebot3-burger"][0])
    snapped = {x.element: x for x in robot.snapped}
    assert {"joint wheel_left_joint", "joint wheel_right_joint", "joint caster_back_joint"} <= set(snapped)
    assert snapped["joint wheel_left_joint"].angle_rad == pytest.approx(math.pi / 2 - 1.57, rel=1e-9)
    assert snapped["joint wheel_left_joint"].written == "-1.57 0 0"
    assert np.abs(np.array([w.axis_base for w in robot.wheels]) - [0.0, 1.0, 0.0]).max() <= 1e-15  # rounding only


def test_a_real_tilt_is_refused_with_the_tilt(tmp_path):
    text = (DATA / LOADS["turtlebot3-burger"][0]).read_text().replace(
        '<origin xyz="0.0 0.08 0.023" rpy="-1.57 0 0"/>', '<origin xyz="0.0 0.08 0.023" rpy="-1.4707963 0 0"/>')
    assert "-1.4707963" in text
    f = tmp_path / "tilted.urdf"
    f.write_text(text)
    with pytest.raises(nh.VehicleError, match=r"wheel_left_joint \(spin axis .* tilted 0\.1 rad"):
        nh.load_robot(f)


def test_mesh_wheels_come_from_their_collision_meshes():
    _needs("freight")
    robot = nh.load_robot(DATA / LOADS["freight"][0])
    for w in robot.layout.fixed:
        assert w.shape.mesh is not None and w.shape.mesh.endswith("_wheel_link_collision.STL")
        assert w.shape.radius == pytest.approx(0.0603, abs=1e-4)
        assert w.shape.width == pytest.approx(0.0895, abs=1e-4)


@pytest.mark.parametrize("name", list(REFUSED))
def test_bases_the_rolling_model_cannot_drive_are_refused_with_the_reason(name):
    file, kw, words = REFUSED[name]
    with pytest.raises(nh.VehicleError) as info:
        nh.load_robot(DATA / file, **kw)
    message = str(info.value)
    for w in words:
        assert w in message, (name, w, message)
    assert "diffdrive fits" not in message and "it the " not in message


def test_a_xacro_that_needs_a_package_says_which_and_how():
    with pytest.raises(nh.RobotLoadError, match=r"husky\.urdf\.xacro: \$\(find husky_control\): package "
                                                r"'husky_control' not found .* --package-dir DIR"):
        nh.load_robot(DATA / REFUSED["husky"][0])


def test_an_encoding_declaration_is_read(tmp_path):
    shipped = Path(nh.load_robot("diffdrive").source.path).read_text()
    f = tmp_path / "declared.urdf"
    f.write_bytes(b'<?xml version="1.0" encoding="utf-8"?>\n' + shipped.split("?>", 1)[-1].encode("utf-8"))
    assert nh.load_robot(f).vehicle.name == "diffdrive"


# ---------------------------------------------------------------------------------------------- xacro
_XACRO = """<?xml version="1.0"?>
<robot name="x" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:arg name="r" default="0.05"/>
  <xacro:property name="r" value="$(arg r)"/>
  <link name="base"><inertial><mass value="5"/><inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/>
  </inertial></link>
  <xacro:macro name="wheel" params="side y">
    <link name="${side}"><inertial><mass value="0.5"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0"
    iyz="0"/></inertial><collision><origin rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="${r}"
    length="0.02"/></geometry></collision></link>
    <joint name="${side}_joint" type="continuous"><parent link="base"/><child link="${side}"/>
      <origin xyz="0 ${y} ${r}"/><axis xyz="0 1 0"/><limit effort="2" velocity="10"/></joint>
  </xacro:macro>
  <xacro:wheel side="left" y="0.1"/>
  <xacro:wheel side="right" y="-0.1"/>
  <link name="ball"><collision><geometry><sphere radius="0.02"/></geometry></collision></link>
  <joint name="ball_joint" type="fixed"><parent link="base"/><child link="ball"/><origin xyz="0.15 0 0.02"/></joint>
  BAD
</robot>
"""


def test_xacro_arguments_reach_the_description(tmp_path):
    f = tmp_path / "two_wheels.urdf.xacro"
    f.write_text(_XACRO.replace("BAD", ""))
    assert [w.radius for w in nh.load_robot(f).wheels] == [0.05, 0.05]
    robot = nh.load_robot(f, xacro_args=["r:=0.07"])
    assert [w.radius for w in robot.wheels] == [0.07, 0.07]
    assert robot.source.xacro_args == {"r": "0.07"}
    plain = Path(nh.load_robot("diffdrive").source.path)
    with pytest.raises(nh.RobotLoadError, match="plain URDF .* would be ignored"):
        nh.load_robot(plain, xacro_args=["r:=1"])
    with pytest.raises(nh.RobotLoadError, match="not NAME:=VALUE"):
        nh.load_robot(f, xacro_args=["r=1"])


def test_a_xacro_error_names_the_file_and_the_line(tmp_path):
    f = tmp_path / "broken.xacro"
    text = _XACRO.replace("BAD", '<link name="${undefined_length}"/>')
    f.write_text(text)
    line = next(i for i, t in enumerate(text.splitlines(), 1) if "undefined_length" in t)
    with pytest.raises(nh.RobotLoadError) as info:
        nh.load_robot(f)
    assert info.value.line == line and info.value.path == str(f)
    assert f"{f}, line {line}" in str(info.value)
    assert "undefined_length" in str(info.value)


# ---------------------------------------------------------------------------------------------- packages
def _package(root: Path, name: str) -> Path:
    pkg = root / name
    (pkg / "meshes").mkdir(parents=True)
    (pkg / "package.xml").write_text(f"<package><name>{name}</name></package>")
    return pkg


def test_packages_are_found_in_ros_order(tmp_path, monkeypatch):
    """--package-dir, then ROS_PACKAGE_PATH, then AMENT_PREFIX_PATH/share, then the folders above the file."""
    from nonholo_pin.model.packages import PackageSearch

    where = {origin: _package(tmp_path / origin, "pkg").resolve() for origin in ("given", "ros", "ament/share", "up")}
    f = tmp_path / "up" / "pkg" / "robot.urdf"
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(tmp_path / "ros"))
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path / "ament"))
    assert PackageSearch.for_file(f, [tmp_path / "given"]).find("pkg") == (where["given"], "--package-dir")
    assert PackageSearch.for_file(f).find("pkg") == (where["ros"], "ROS_PACKAGE_PATH")
    monkeypatch.delenv("ROS_PACKAGE_PATH")
    assert PackageSearch.for_file(f).find("pkg") == (where["ament/share"], "AMENT_PREFIX_PATH")
    monkeypatch.delenv("AMENT_PREFIX_PATH")
    assert PackageSearch.for_file(f).find("pkg") == (where["up"], "a folder above the file")
    # a package folder given itself is known by its package.xml's name
    odd = _package(tmp_path / "elsewhere", "folder_name")
    (odd / "package.xml").write_text("<package><name>real_name</name></package>")
    assert PackageSearch.for_file(f, [odd]).find("real_name") == (odd.resolve(), "--package-dir")
    assert PackageSearch.for_file(f, [odd]).find("nothing_of_the_sort") is None


def test_info_says_where_each_mesh_was_found(tmp_path):
    pkg = _package(tmp_path, "looks")
    (pkg / "meshes" / "body.stl").write_text("solid x\nendsolid x\n")
    text = Path(nh.load_robot("diffdrive").source.path).read_text().replace(
        "</link>", '<visual><geometry><mesh filename="package://looks/meshes/body.stl"/></geometry></visual>'
        '<visual><geometry><mesh filename="package://looks/meshes/gone.stl"/></geometry></visual></link>', 1)
    f = tmp_path / "robot.urdf"
    f.write_text(text)
    out = _cli("info", str(f), "--package-dir", str(tmp_path))
    assert out.returncode == 0, out.stderr
    assert "meshes     2: 1 found, 1 missing" in out.stdout
    assert f"package://looks/meshes/body.stl -> found: package 'looks' in {pkg.resolve()} (--package-dir)" in out.stdout
    assert "package://looks/meshes/gone.stl -> MISSING" in out.stdout


def test_a_wheel_whose_collision_mesh_is_missing_is_refused_with_the_ways_out(tmp_path):
    _needs("freight")
    text = (DATA / LOADS["freight"][0]).read_text()
    f = tmp_path / "freight.urdf"  # away from its package: the wheel meshes cannot be found
    f.write_text(text)
    with pytest.raises(nh.WheelError) as info:
        nh.load_robot(f)
    message = str(info.value)
    for words in ("joint 'r_wheel_joint' may be a wheel, but its collision mesh "
                  "'package://fetch_description/meshes/r_wheel_link_collision.STL' cannot be found",
                  "--package-dir DIR", "--wheels J1,J2 --wheel-radius R"):
        assert words in message
    named = nh.load_robot(f, wheels=["l_wheel_joint", "r_wheel_joint"], wheel_radius=0.0603)
    assert named.vehicle.name == "diffdrive"
    found = nh.load_robot(f, package_dirs=[DATA / "freight"])
    assert [w.radius for w in found.wheels] == pytest.approx([0.0603, 0.0603], abs=1e-4)


def test_a_missing_collision_mesh_off_the_wheels_costs_only_that_support(tmp_path):
    _needs("freight")
    robot = nh.load_robot(DATA / LOADS["freight"][0])
    with pytest.warns(UserWarning, match=r"collision meshes of base_link \(package://fetch_description/meshes/"
                                         r"base_link_collision.STL\).* cannot be supports") as seen:
        robot.supports
    assert len([w for w in seen if "cannot be supports" in str(w.message)]) == 1  # one warning, every link named


# ---------------------------------------------------------------------------------------------- stance
def test_a_description_without_casters_runs_without_normal_forces_and_says_why():
    _needs("freight")
    robot = nh.load_robot(DATA / LOADS["freight"][0])
    with pytest.warns(UserWarning, match="no stable stance: 2 support"):
        run = nh.run_tracking(robot, nh.Circle(), duration=0.5)
    s = run.summary
    assert s["stance"].startswith("no stable stance: 2 support(s)")
    assert s["min_normal_force_N"] is None and s["tip_over_predicted"] is None and s["slip_predicted"] is None
    assert run.arrays["normal_force"].shape == (len(run.arrays["t"]), 0)
    assert np.isnan(run.arrays["friction_use"]).all()
    assert s["max_constraint_violation"] <= 1e-9


def test_supports_given_carry_the_robot_with_its_weight():
    """Four frictionless contacts added at the corners: the normal forces at rest sum to the robot's weight."""
    _needs("freight")
    robot = nh.load_robot(DATA / LOADS["freight"][0], supports=[(0.2, 0.2), (0.2, -0.2), (-0.2, 0.2), (-0.2, -0.2)])
    from nonholo_pin.model.loads import GroundLoads

    with pytest.warns(UserWarning, match="cannot be supports"):  # its base's collision mesh is not kept
        loads = GroundLoads(robot)
    assert [s.kind for s in loads.supports] == ["wheel", "wheel", "point", "point", "point", "point"]
    weight = robot.total_mass * 9.81
    assert loads.at_rest().sum() == pytest.approx(weight, rel=1e-6)
    run = nh.run_tracking(robot, nh.Circle(), duration=0.5)
    assert run.summary["min_normal_force_N"] > 0 and run.summary["stance"].startswith("6 supports")


# ---------------------------------------------------------------------------------------------- the command line
def _cli(*argv, cwd=None):
    return subprocess.run([sys.executable, "-m", "nonholo_pin", *argv], capture_output=True, text=True, cwd=cwd,
                          timeout=300)


@pytest.mark.parametrize("name", ["turtlebot3-burger-noetic", "sam_bot", "fetch"])
def test_published_robots_track_from_the_command_line(tmp_path, name):
    _needs(LOADS[name][0])
    file = DATA / LOADS[name][0]
    out = _cli("track", "--robot", str(file), "--duration", "2", "--out", str(tmp_path / "run"), "--html",
               str(tmp_path / "replay.html"))
    assert out.returncode == 0, out.stderr
    assert all(line.startswith("nonholo-pin: ") for line in out.stderr.splitlines()), out.stderr  # no stray logs
    if name != "sam_bot":  # sam_bot draws boxes and cylinders only
        assert out.stderr.count("replay draws") == 1  # the missing visual meshes, said once
    s = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert s["vehicle"] == "diffdrive" and s["max_constraint_violation"] <= 1e-9
    a = np.load(tmp_path / "run" / "run.npz")
    assert a["position_error"][-1] < a["position_error"][0]
    assert (tmp_path / "replay.html").stat().st_size > 100_000


@pytest.mark.parametrize("name", ["husky", "ridgeback", "pr2"])
def test_refusals_from_the_command_line_exit_2_with_a_sentence(name):
    file, kw, words = REFUSED[name]
    argv = ["info", str(DATA / file)]
    for d in kw.get("package_dirs", ()):
        argv += ["--package-dir", str(d)]
    for a in kw.get("xacro_args", ()):
        argv += ["--xacro-arg", a]
    out = _cli(*argv)
    assert out.returncode == 2 and out.stdout == ""
    assert out.stderr.startswith("nonholo-pin: error: ") and words[0] in out.stderr
    assert "Traceback" not in out.stderr


def test_a_sweep_passes_the_repeatable_robot_options_on(tmp_path):
    from nonholo_pin.cli import build_parser
    from nonholo_pin.cli.sweep import base_argv

    args = build_parser().parse_args(["sweep", "--robot", "x.urdf", "--package-dir", str(tmp_path), "--package-dir",
                                      "rel", "--xacro-arg", "a:=1", "--support", "0.1,0.2", "--kz", "5",
                                      "--offsets", "0,0,0", "--out", str(tmp_path / "o")])
    argv = base_argv(args, args.sweep_track_actions)
    assert f"--package-dir={tmp_path.resolve()}" in argv and "--package-dir=rel" in argv
    assert "--xacro-arg=a:=1" in argv and "--support=0.1,0.2" in argv


# ---------------------------------------------------------------------------------------------- every robot, by the CLI
def _cli_argv(kw) -> list[str]:
    argv = []
    for d in kw.get("package_dirs", ()):
        argv += ["--package-dir", str(d)]
    for a in kw.get("xacro_args", ()):
        argv += ["--xacro-arg", a]
    return argv


@pytest.mark.parametrize("name", list(LOADS) + list(REFUSED))
def test_every_description_through_info_and_track(name, tmp_path, capsys):
    """`info` and `track` (in this process) on each description: the verdict, the exit code, the message; for those
    that load, tracking on the rolling model (|J v| at rounding level, the error shrinking)."""
    from nonholo_pin.cli import main

    file, kw = (LOADS[name][0], LOADS[name][1]) if name in LOADS else REFUSED[name][:2]
    _needs(file)
    rc = main(["info", str(DATA / file), *_cli_argv(kw)])
    out = capsys.readouterr()
    if name in REFUSED:
        assert rc == 2 and out.out == "" and out.err.startswith("nonholo-pin: error: ")
        assert REFUSED[name][2][0] in out.err
        return
    assert rc == 0 and "vehicle    diffdrive" in out.out, out.err
    rc = main(["track", "--robot", str(DATA / file), *_cli_argv(kw), "--duration", "2", "--quiet", "--out",
               str(tmp_path / "run")])
    assert rc == 0, capsys.readouterr().err
    s = json.loads((tmp_path / "run" / "summary.json").read_text())
    a = np.load(tmp_path / "run" / "run.npz")
    assert s["max_constraint_violation"] <= 1e-9 and a["position_error"][-1] < a["position_error"][0]
