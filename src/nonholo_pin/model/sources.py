"""Where robot descriptions come from: the shipped URDFs, example-robot-data, files (URDF or xacro) and their meshes.

The example-robot-data wheel on PyPI is data only (URDFs and meshes under its install prefix, no Python loader), so
its location is found from the installed distribution's file list. Packages and meshes: :mod:`.packages`; xacro:
:mod:`.xacro_source`; docs/model.md ("Sources").
"""

from __future__ import annotations

import codecs
import functools
import importlib.metadata
import importlib.resources
import os
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field, replace
from pathlib import Path

from ..errors import MissingExtraError, RobotLoadError
from .packages import PackageSearch
from .xacro_source import expand_xacro, is_xacro, parse_xacro_args

__all__ = [
    "UrdfSource",
    "MeshRef",
    "known_robot_names",
    "example_robot_data_dir",
    "shipped_urdf_dir",
    "read_urdf",
    "resolve_package_uri",
]

#: example-robot-data robots this library knows by name: path below the data directory.
EXAMPLE_ROBOT_DATA_ROBOTS = {
    "tiago": "robots/tiago_description/robots/tiago.urdf",
    "tiago_no_hand": "robots/tiago_description/robots/tiago_no_hand.urdf",
    "tiago_dual": "robots/tiago_description/robots/tiago_dual.urdf",
}

#: Robots shipped with nonholo_pin (``urdf/`` at the top of the repository).
SHIPPED_ROBOTS = ("diffdrive", "carlike")


@dataclass(frozen=True)
class MeshRef:
    """One ``<mesh>`` of the description and where it was found.

    Attributes
    ----------
    uri : str
        Its filename attribute as written.
    link : str
    kind : {"visual", "collision"}
    path : Path or None
        The file, or None where it cannot be found.
    where : str
        Where it was found, or where it was looked for, in words.
    """

    uri: str
    link: str
    kind: str
    path: Path | None
    where: str


@dataclass(frozen=True)
class UrdfSource:
    """A robot description read from disk and checked.

    Attributes
    ----------
    path : Path
        The file the description came from (a .urdf, or the .xacro it was expanded from).
    xml : str
        The URDF text (expanded where the file is xacro; without its XML declaration).
    package_dirs : tuple of Path
        The directories ``package://`` URIs and ``$(find)`` were searched in, in order.
    packages : PackageSearch
    meshes : tuple of MeshRef
        Every mesh of the description, found or not (a missing one is refused only where it is needed).
    xacro_args : dict or None
        The arguments it was expanded with, None when the file is plain URDF.
    """

    path: Path
    xml: str
    package_dirs: tuple[Path, ...]
    packages: PackageSearch = field(repr=False, compare=False)
    meshes: tuple[MeshRef, ...] = ()
    xacro_args: dict | None = None

    def resolve(self, uri: str) -> Path | None:
        """The existing file a mesh URI names (``package://``, ``file://`` or relative to the file), or None."""
        return self.packages.resolve(uri, self.path.parent)[0]

    def missing(self, kind: str | None = None) -> list[MeshRef]:
        """The meshes that cannot be found (of ``kind`` only, when given)."""
        return [m for m in self.meshes if m.path is None and kind in (None, m.kind)]

    def with_xml(self, xml: str) -> UrdfSource:
        """The same source describing ``xml`` (a normalised copy of its text)."""
        return replace(self, xml=xml)


@functools.cache
def example_robot_data_dir() -> Path | None:
    """Directory ``share/example-robot-data`` of the installed example-robot-data, or None."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        return None
    marker = "share/example-robot-data/"
    for f in dist.files or ():
        s = str(f).replace("\\", "/")
        i = s.find(marker)
        if i >= 0:
            d = Path(dist.locate_file(s[: i + len(marker) - 1]))
            if d.is_dir():
                return d
    return None


def shipped_urdf_dir() -> Path:
    """Directory holding the URDFs shipped with nonholo_pin."""
    packaged = importlib.resources.files("nonholo_pin") / "urdf"
    if packaged.is_dir():
        return Path(str(packaged))
    # Editable install / source checkout: urdf/ sits at the top of the repository.
    return Path(__file__).resolve().parents[3] / "urdf"


def known_robot_names() -> list[str]:
    """Names :func:`nonholo_pin.load_robot` accepts besides a path."""
    return list(SHIPPED_ROBOTS) + list(EXAMPLE_ROBOT_DATA_ROBOTS)


def _named_robot_path(name: str) -> Path:
    if name in SHIPPED_ROBOTS:
        return shipped_urdf_dir() / f"{name}.urdf"
    if name in EXAMPLE_ROBOT_DATA_ROBOTS:
        root = example_robot_data_dir()
        if root is None:
            raise MissingExtraError(
                f"robot {name!r} comes from example-robot-data, which is not installed: "
                "run `pip install example-robot-data`.", extra="example-robot-data",
                fix="pip install example-robot-data"
            )
        return root / EXAMPLE_ROBOT_DATA_ROBOTS[name]
    raise RobotLoadError(
        f"unknown robot name {name!r}; known robots: {', '.join(known_robot_names())}. "
        "Or pass the path of a .urdf or .xacro file.", path=name
    )


_DECLARATION = re.compile(rb"^\s*<\?xml[^>]*\?>")
_ENCODING = re.compile(rb"""encoding\s*=\s*["']([A-Za-z0-9._-]+)["']""")


def _decode(raw: bytes, path: Path) -> str:
    """The file's text: its declared encoding (UTF-8 by default, a byte-order mark dropped), without the XML
    declaration (parsers of text refuse one that names an encoding)."""
    if raw.startswith(codecs.BOM_UTF8):
        raw = raw[len(codecs.BOM_UTF8):]
    encoding = "utf-8"
    m = _DECLARATION.match(raw)
    if m:
        e = _ENCODING.search(m.group(0))
        encoding = e.group(1).decode("ascii") if e else "utf-8"
        raw = raw[m.end():]
    try:
        return raw.decode(encoding, errors="replace")
    except LookupError:
        raise RobotLoadError(f"{path}: unknown encoding {encoding!r} in its XML declaration; save it as UTF-8",
                             path=str(path)) from None


def _meshes(root: ET.Element, source: PackageSearch, base: Path) -> tuple[MeshRef, ...]:
    out = []
    for link in root.findall("link"):
        for kind in ("visual", "collision"):
            for element in link.findall(kind):
                for mesh in element.iter("mesh"):
                    uri = mesh.get("filename", "")
                    path, where = source.resolve(uri, base)
                    out.append(MeshRef(uri, link.get("name", ""), kind, path, where))
    return tuple(out)


def resolve_package_uri(uri: str, package_dirs, base_dir: Path | None = None) -> Path | None:
    """The existing file ``uri`` names (``package://NAME/rest``, ``file://`` or a plain path, relative to
    ``base_dir``), searching ``package_dirs`` in order (each holds package folders, or is one), or None."""
    search = PackageSearch([(Path(d), "package_dirs") for d in package_dirs])
    return search.resolve(uri, base_dir)[0]


def read_urdf(source: str | os.PathLike, package_dirs=None, xacro_args=None) -> UrdfSource:
    """Read a robot description given by path or known name: a URDF, or xacro expanded without ROS.

    Parameters
    ----------
    source : str or path-like
        Path of a ``.urdf``, ``.xacro`` or ``.xml`` file, or one of :func:`known_robot_names`.
    package_dirs : sequence of path-like, optional
        Directories searched first for ``package://`` URIs and ``$(find)`` (each holds package folders, or is
        one): :class:`~nonholo_pin.model.packages.PackageSearch`.
    xacro_args : dict or sequence of "NAME:=VALUE", optional
        Arguments of a xacro source.

    Raises
    ------
    RobotLoadError
        Missing file, malformed XML or xacro (with file and line), unknown name, arguments for a file that is no
        xacro. A mesh that cannot be found is not refused here (:attr:`UrdfSource.meshes` says where each was
        looked for): only where it is needed.
    """
    s = os.fspath(source)
    looks_like_path = s.endswith((".urdf", ".xml", ".xacro")) or os.sep in s or "/" in s
    path = Path(s) if looks_like_path else _named_robot_path(s)
    if not path.is_file():
        what = "URDF file" if looks_like_path else f"URDF of robot {s!r}"
        raise RobotLoadError(f"{what} not found: {path}. Check the path (it is relative to {Path.cwd()}).",
                             path=str(path))
    text = _decode(path.read_bytes(), path)
    packages = PackageSearch.for_file(path, package_dirs or (), example_robot_data_dir())
    args = xacro_args if isinstance(xacro_args, dict) else parse_xacro_args(xacro_args)
    expanded = is_xacro(path, text)
    if expanded:
        text = expand_xacro(path, args, packages)
        m = _DECLARATION.match(text.encode("utf-8"))
        text = text[m.end():] if m else text
    elif args:
        raise RobotLoadError(f"{path} is plain URDF (no xacro in it): the xacro arguments {sorted(args)} would be "
                             "ignored; drop --xacro-arg", path=str(path))
    try:
        root = ET.fromstring(text.encode("utf-8"))
    except ET.ParseError as exc:
        line, col = exc.position
        raise RobotLoadError(
            f"malformed XML in {path}{' (as expanded by xacro)' if expanded else ''}, line {line}, column {col}: "
            f"{exc.msg if hasattr(exc, 'msg') else exc}. Fix the file (a validator such as `check_urdf` or "
            "`xmllint` shows the context).", path=str(path), line=line, column=col) from None
    if root.tag != "robot":
        raise RobotLoadError(f"{path} is XML but not a URDF: its root element is <{root.tag}>, not <robot>.",
                             path=str(path))
    if root.find("link") is None:
        raise RobotLoadError(f"{path} describes no link{' once expanded' if expanded else ''}: "
                             + ("a xacro file that only defines macros is included by another, which is the one "
                                "to load" if expanded else "it is not a robot description"), path=str(path))
    return UrdfSource(path=path, xml=text, package_dirs=packages.dirs, packages=packages,
                      meshes=_meshes(root, packages, path.parent), xacro_args=dict(args) if expanded else None)
