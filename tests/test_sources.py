"""Where robot descriptions come from (model/sources.py): names, directories, URIs, read errors.

tests/test_loading.py already covers (through load_robot): a missing relative .urdf, malformed XML at
line 4, an unknown robot name, an unresolvable package:// mesh and a package:// mesh found through
package_dirs. The cases here are the others, mostly through read_urdf and resolve_package_uri
directly, on files written into tmp_path.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

import nonholo_pin as nh
from nonholo_pin.model.sources import (
    UrdfSource,
    example_robot_data_dir,
    known_robot_names,
    read_urdf,
    resolve_package_uri,
    shipped_urdf_dir,
)

REPO_URDF = Path(__file__).resolve().parents[1] / "urdf"

MINIMAL = """<?xml version="1.0"?>
<robot name="mini">
  <link name="base">
    <visual>
      <geometry>{geometry}</geometry>
    </visual>
  </link>
</robot>
"""


def _write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def _mesh_urdf(path: Path, filename: str) -> Path:
    return _write(path, MINIMAL.format(geometry=f'<mesh filename="{filename}"/>'))


# ---------------------------------------------------------------------------- names and directories
def test_known_robot_names():
    names = known_robot_names()
    assert names == ["diffdrive", "carlike", "tiago", "tiago_no_hand", "tiago_dual"]
    assert nh.known_robot_names() == names
    names.append("mutated")  # a fresh list each call
    assert "mutated" not in known_robot_names()


def test_shipped_urdf_dir_holds_the_shipped_robots():
    d = shipped_urdf_dir()
    assert d.is_dir()
    # an editable install reads the repository's urdf/, a wheel its packaged copy: the same files either way
    for name in ("diffdrive", "carlike"):
        assert (d / f"{name}.urdf").is_file()
        assert (d / f"{name}.urdf").read_bytes() == (REPO_URDF / f"{name}.urdf").read_bytes()
        src = read_urdf(name)
        assert src.path == d / f"{name}.urdf"
        assert f'<robot name="{name}">' in src.xml


def test_example_robot_data_dir_holds_tiago():
    d = example_robot_data_dir()
    assert d is not None and d.is_dir()
    assert d.name == "example-robot-data" and d.parent.name == "share"
    assert (d / "package.xml").is_file()
    for f in ("tiago.urdf", "tiago_no_hand.urdf", "tiago_dual.urdf"):
        assert (d / "robots" / "tiago_description" / "robots" / f).is_file()


@pytest.mark.parametrize("name", ["tiago", "tiago_no_hand", "tiago_dual"])
def test_example_robot_data_names_read_with_their_meshes(name):
    src = read_urdf(name)
    assert isinstance(src, UrdfSource)
    assert src.path == example_robot_data_dir() / "robots" / "tiago_description" / "robots" / f"{name}.urdf"
    # its package://example-robot-data/... meshes resolve through the default package dirs
    uris = re.findall(r'<mesh filename="(package://[^"]+)"', src.xml)
    assert uris and all(u.startswith("package://example-robot-data/") for u in uris)
    assert example_robot_data_dir().parent in src.package_dirs
    for u in set(uris):
        p = resolve_package_uri(u, src.package_dirs)
        assert p is not None and p.is_file()
        assert p == example_robot_data_dir().parent / u[len("package://"):]


# ---------------------------------------------------------------------------- resolve_package_uri
def test_package_uri_searches_the_directories_in_order(tmp_path):
    first, second = tmp_path / "a", tmp_path / "b"
    _write(second / "pkg" / "meshes" / "m.stl", "solid\nendsolid\n")
    uri = "package://pkg/meshes/m.stl"
    assert resolve_package_uri(uri, [first, second]) == second / "pkg" / "meshes" / "m.stl"
    _write(first / "pkg" / "meshes" / "m.stl", "solid\nendsolid\n")
    assert resolve_package_uri(uri, [first, second]) == first / "pkg" / "meshes" / "m.stl"
    assert resolve_package_uri(uri, (str(second),)) == second / "pkg" / "meshes" / "m.stl"  # str dirs too
    assert resolve_package_uri(uri, []) is None
    assert resolve_package_uri("package://pkg/meshes/other.stl", [first, second]) is None
    assert resolve_package_uri("package://pkg/meshes", [first, second]) is None  # a directory, not a file


def test_file_uri_and_absolute_path(tmp_path):
    f = _write(tmp_path / "meshes" / "m.stl", "solid\nendsolid\n")
    assert resolve_package_uri(f"file://{f}", []) == f
    assert resolve_package_uri(str(f), []) == f
    assert resolve_package_uri(f"file://{tmp_path / 'meshes' / 'nope.stl'}", []) is None
    # an absolute path ignores base_dir
    assert resolve_package_uri(str(f), [], base_dir=tmp_path / "elsewhere") == f


def test_relative_path_is_taken_from_base_dir_else_cwd(tmp_path, monkeypatch):
    f = _write(tmp_path / "robot" / "meshes" / "m.stl", "solid\nendsolid\n")
    (tmp_path / "other").mkdir()
    assert resolve_package_uri("meshes/m.stl", [],
                               base_dir=tmp_path / "robot") == tmp_path / "robot" / "meshes" / "m.stl"
    assert resolve_package_uri("../robot/meshes/m.stl", [], base_dir=tmp_path / "other").resolve() == f.resolve()
    assert resolve_package_uri("meshes/m.stl", [], base_dir=tmp_path) is None
    monkeypatch.chdir(tmp_path / "robot")
    assert Path(resolve_package_uri("meshes/m.stl", [])).resolve() == f.resolve()
    monkeypatch.chdir(tmp_path)
    assert resolve_package_uri("meshes/m.stl", []) is None
    assert resolve_package_uri("", [], base_dir=tmp_path) is None


# ---------------------------------------------------------------------------- read_urdf: good files
def test_read_urdf_resolves_meshes_relative_to_the_file_not_the_cwd(tmp_path, monkeypatch):
    _write(tmp_path / "robot" / "meshes" / "m.stl", "solid\nendsolid\n")
    f = _mesh_urdf(tmp_path / "robot" / "r.urdf", "meshes/m.stl")
    monkeypatch.chdir(tmp_path)  # meshes/m.stl does not exist from here
    src = read_urdf(f)
    assert src.path == f and src.xml == f.read_text().split("?>", 1)[1]  # the text without its XML declaration
    assert [m.path for m in src.meshes] == [tmp_path / "robot" / "meshes" / "m.stl"]


def test_read_urdf_accepts_str_pathlike_and_xml_extension(tmp_path):
    f = _write(tmp_path / "r.xml", MINIMAL.format(geometry='<box size="1 1 1"/>'))
    for source in (f, str(f)):
        assert read_urdf(source).path == Path(f)
    # a path without a known extension is still a path when it has a directory part
    g = _write(tmp_path / "robot_description", MINIMAL.format(geometry='<box size="1 1 1"/>'))
    assert read_urdf(str(g)).path == g


def test_package_uri_found_through_an_ancestor_of_the_file(tmp_path):
    """A URDF inside a ROS-style package: an ancestor directory holds the package folder."""
    ws = tmp_path / "ws"
    _write(ws / "my_robot" / "meshes" / "m.stl", "solid\nendsolid\n")
    f = _mesh_urdf(ws / "my_robot" / "urdf" / "r.urdf", "package://my_robot/meshes/m.stl")
    src = read_urdf(f)
    assert ws.resolve() in [Path(d).resolve() for d in src.package_dirs]


def test_package_uri_found_through_ros_package_path(tmp_path, monkeypatch):
    far = tmp_path / "far" / "away" / "deep" / "down" / "below"
    _write(far / "pkg_x" / "m.stl", "solid\nendsolid\n")
    f = _mesh_urdf(tmp_path / "r.urdf", "package://pkg_x/m.stl")
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    (mesh,) = read_urdf(f).meshes
    assert mesh.path is None and mesh.where == "package 'pkg_x' not found"
    monkeypatch.setenv("ROS_PACKAGE_PATH", os.pathsep.join([str(tmp_path / "nothing_here"), str(far)]))
    src = read_urdf(f)
    assert Path(far) in src.package_dirs
    assert src.meshes[0].path == far / "pkg_x" / "m.stl" and src.meshes[0].where.endswith("(ROS_PACKAGE_PATH)")


def test_explicit_package_dirs_come_first(tmp_path):
    _write(tmp_path / "pkgs" / "p" / "m.stl", "solid\nendsolid\n")
    f = _mesh_urdf(tmp_path / "r.urdf", "package://p/m.stl")
    src = read_urdf(f, [str(tmp_path / "pkgs")])
    assert src.package_dirs[0] == tmp_path / "pkgs"
    assert all(isinstance(d, Path) for d in src.package_dirs)


# ---------------------------------------------------------------------------- read_urdf: errors
def test_missing_absolute_path_names_the_path(tmp_path):
    missing = tmp_path / "sub" / "absent.urdf"
    with pytest.raises(nh.RobotLoadError, match=re.escape(f"URDF file not found: {missing}")):
        read_urdf(missing)


def test_a_directory_is_not_a_urdf_file(tmp_path):
    d = tmp_path / "looks.urdf"
    d.mkdir()
    with pytest.raises(nh.RobotLoadError, match=re.escape(str(d))):
        read_urdf(d)


def test_xml_that_is_not_a_urdf(tmp_path):
    f = _write(tmp_path / "world.urdf", '<?xml version="1.0"?>\n<sdf version="1.6"><model name="m"/></sdf>\n')
    with pytest.raises(nh.RobotLoadError, match=re.escape(str(f)) + r" is XML but not a URDF.*<sdf>"):
        read_urdf(f)


def test_malformed_xml_names_path_line_and_column(tmp_path):
    text = '<?xml version="1.0"?>\n<robot name="x">\n  <link name="a"/>\n  <link name="b">\n  </lnk>\n</robot>\n'
    f = _write(tmp_path / "sub dir" / "broken.urdf", text)  # the mismatched </lnk> is on line 5
    with pytest.raises(nh.RobotLoadError, match=re.escape(f"malformed XML in {f}, line 5, column ")) as exc:
        read_urdf(f)
    assert "mismatched tag" in str(exc.value)


def test_empty_file_is_malformed_xml(tmp_path):
    f = _write(tmp_path / "empty.urdf", "")
    with pytest.raises(nh.RobotLoadError, match=re.escape(f"malformed XML in {f}, line 1")):
        read_urdf(f)


@pytest.mark.parametrize("kind", ["relative", "file", "absolute"])
def test_unresolvable_mesh_names_the_urdf_and_the_uri(tmp_path, kind):
    uri = {
        "relative": "meshes/nope.stl",
        "file": f"file://{tmp_path / 'meshes' / 'nope.stl'}",
        "absolute": str(tmp_path / "meshes" / "nope.stl"),
    }[kind]
    f = _mesh_urdf(tmp_path / "r.urdf", uri)
    src = read_urdf(f)  # a missing mesh is said where it is needed, not refused when read
    assert [(m.uri, m.path) for m in src.missing()] == [(uri, None)]
    assert src.missing()[0].where == f"no file {tmp_path / 'meshes' / 'nope.stl'}"


def test_load_robot_passes_read_errors_through(tmp_path):
    f = _write(tmp_path / "world.urdf", "<sdf/>")
    with pytest.raises(nh.RobotLoadError, match="not a URDF"):
        nh.load_robot(f)
