"""Where robot descriptions come from: the shipped URDFs, example-robot-data, ``package://`` URIs.

The example-robot-data wheel on PyPI is data only (URDFs and meshes under its install prefix, no
Python loader), so its location is found from the installed distribution's file list, and every
``package://NAME/rest`` URI is resolved against a list of package directories.
"""

from __future__ import annotations

import functools
import importlib.metadata
import importlib.resources
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from ..errors import RobotLoadError

__all__ = [
    "UrdfSource",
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
class UrdfSource:
    """A URDF read from disk and checked.

    Attributes
    ----------
    path : Path
        The file the description came from.
    xml : str
        Its text.
    package_dirs : tuple of Path
        Directories ``package://NAME/...`` URIs resolve against (each holds a folder NAME).
    """

    path: Path
    xml: str
    package_dirs: tuple[Path, ...]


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
            raise RobotLoadError(
                f"robot {name!r} comes from example-robot-data, which is not installed: "
                "run `pip install example-robot-data`."
            )
        return root / EXAMPLE_ROBOT_DATA_ROBOTS[name]
    raise RobotLoadError(
        f"unknown robot name {name!r}; known robots: {', '.join(known_robot_names())}. "
        "Or pass the path of a .urdf file."
    )


def _default_package_dirs(path: Path) -> list[Path]:
    dirs: list[Path] = []
    erd = example_robot_data_dir()
    if erd is not None:
        dirs.append(erd.parent)  # holds the folder "example-robot-data"
    # A URDF inside a ROS-style package: ancestors may hold the package folder.
    dirs.extend(path.resolve().parents[:4])
    for entry in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep):
        if entry:
            dirs.append(Path(entry))
    return dirs


def resolve_package_uri(
    uri: str, package_dirs: tuple[Path, ...] | list[Path], base_dir: Path | None = None
) -> Path | None:
    """Resolve ``package://NAME/rest`` (or a plain or ``file://`` path) to an existing file.

    Parameters
    ----------
    uri : str
        The filename attribute of a URDF mesh.
    package_dirs : sequence of Path
        Directories that may hold the folder NAME.
    base_dir : Path, optional
        Directory relative paths are taken from (the URDF's own directory).

    Returns
    -------
    Path or None
        The existing file, or None when no directory holds it.
    """
    if uri.startswith("package://"):
        rest = uri[len("package://") :]
        for d in package_dirs:
            candidate = Path(d) / rest
            if candidate.is_file():
                return candidate
        return None
    p = Path(uri[len("file://") :] if uri.startswith("file://") else uri)
    if not p.is_absolute() and base_dir is not None:
        p = base_dir / p
    return p if p.is_file() else None


def read_urdf(source: str | os.PathLike, package_dirs=None) -> UrdfSource:
    """Read a URDF given by path or known name, check its XML and that every mesh resolves.

    Parameters
    ----------
    source : str or path-like
        Path of a ``.urdf`` file, or one of :func:`known_robot_names`.
    package_dirs : sequence of path-like, optional
        Extra directories for ``package://`` URIs, searched before the defaults
        (example-robot-data's prefix, the file's ancestors, ``ROS_PACKAGE_PATH``).

    Raises
    ------
    RobotLoadError
        Missing file, malformed XML (with file and line), unknown name, unresolvable mesh URI.
    """
    s = os.fspath(source)
    looks_like_path = s.endswith((".urdf", ".xml")) or os.sep in s or "/" in s
    path = Path(s) if looks_like_path else _named_robot_path(s)
    if not path.is_file():
        what = "URDF file" if looks_like_path else f"URDF of robot {s!r}"
        raise RobotLoadError(f"{what} not found: {path}. Check the path (it is relative to {Path.cwd()}).")
    text = path.read_text(encoding="utf-8", errors="replace")
    try:
        root = ET.fromstring(text.encode("utf-8"))
    except ET.ParseError as exc:
        line, col = exc.position
        raise RobotLoadError(
            f"malformed XML in {path}, line {line}, column {col}: {exc.msg if hasattr(exc, 'msg') else exc}. "
            "Fix the URDF (a validator such as `check_urdf` or `xmllint` shows the context)."
        ) from None
    if root.tag != "robot":
        raise RobotLoadError(f"{path} is XML but not a URDF: its root element is <{root.tag}>, not <robot>.")
    dirs = tuple(Path(d) for d in (package_dirs or ())) + tuple(_default_package_dirs(path))
    for mesh in root.iter("mesh"):
        uri = mesh.get("filename", "")
        if resolve_package_uri(uri, dirs, path.parent) is None:
            raise RobotLoadError(
                f"{path}: mesh {uri!r} cannot be resolved; searched {[str(d) for d in dirs]}. "
                "Pass package_dirs=[...] (the directory holding the package folder) or set ROS_PACKAGE_PATH."
            )
    return UrdfSource(path=path, xml=text, package_dirs=dirs)
