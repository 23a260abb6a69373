"""ROS packages found as ROS finds them: ``package://PKG/...`` URIs and xacro's ``$(find PKG)``.

The search, in order: the directories the caller gives (``package_dirs=``, ``--package-dir``), ``ROS_PACKAGE_PATH``
(ROS 1), ``AMENT_PREFIX_PATH`` (ROS 2: ``PREFIX/share/PKG``), the folders above the description file, and the
installed example-robot-data. A directory there either holds package folders or is a package folder itself (it
has a ``package.xml``); a package is known by the ``<name>`` of its ``package.xml``, or by its folder's name.
See docs/model.md ("Sources").
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["PackageSearch", "package_name"]

_NAME = re.compile(rb"<name>\s*([^<\s]+)\s*</name>")


def package_name(folder: Path) -> str | None:
    """The ``<name>`` in ``folder/package.xml`` (ROS 1 and 2), or None where there is none."""
    try:
        text = (folder / "package.xml").read_bytes()
    except OSError:
        return None
    m = _NAME.search(text)
    return m.group(1).decode("utf-8", "replace") if m else None


def _env_dirs(name: str, suffix: str = "") -> list[tuple[Path, str]]:
    out = []
    for entry in os.environ.get(name, "").split(os.pathsep):
        if entry:
            out.append(((Path(entry) / suffix if suffix else Path(entry)).resolve(), name))
    return out


@dataclass
class PackageSearch:
    """Where ``package://`` URIs and ``$(find)`` look, in order.

    Parameters
    ----------
    entries : list of (Path, str)
        (directory, where it came from: "--package-dir", "ROS_PACKAGE_PATH", ...), searched in order.
    """

    entries: list[tuple[Path, str]]
    _found: dict[str, tuple[Path, str] | None] = field(default_factory=dict, repr=False)

    @classmethod
    def for_file(cls, path: Path, package_dirs=(), example_robot_data: Path | None = None) -> PackageSearch:
        """The search for a description at ``path``: the caller's directories, the environment, the folders above
        the file (nearest first), then example-robot-data's share directory."""
        entries = [(Path(d).resolve(), "--package-dir") for d in package_dirs]
        entries += _env_dirs("ROS_PACKAGE_PATH") + _env_dirs("AMENT_PREFIX_PATH", "share")
        entries += [(p, "a folder above the file") for p in Path(path).resolve().parents]
        if example_robot_data is not None:
            entries.append((example_robot_data.parent, "example-robot-data"))
        return cls(entries)

    @property
    def dirs(self) -> tuple[Path, ...]:
        """The directories searched, in order."""
        return tuple(d for d, _ in self.entries)

    def find(self, package: str) -> tuple[Path, str] | None:
        """(the package's folder, where it was found) or None."""
        if package not in self._found:
            self._found[package] = self._search(package)
        return self._found[package]

    def _search(self, package: str) -> tuple[Path, str] | None:
        for d, origin in self.entries:
            if not d.is_dir():
                continue
            if package_name(d) == package:  # the directory is the package
                return d, origin
            if (d / package).is_dir():  # it holds the package's folder (named as the URIs name it)
                return d / package, origin
        return None

    def resolve(self, uri: str, base_dir: Path | None = None) -> tuple[Path | None, str]:
        """(the existing file ``uri`` names, or None; where it was looked for or found, in words).

        ``uri``: ``package://PKG/rest``, ``file://...``, or a plain path (relative to ``base_dir``, the
        description's folder).
        """
        if uri.startswith("package://"):
            package, _, rest = uri[len("package://"):].partition("/")
            hit = self.find(package)
            if hit is None:
                return None, f"package {package!r} not found"
            path = hit[0] / rest
            return (path, f"package {package!r} in {hit[0]} ({hit[1]})") if path.is_file() else (
                None, f"package {package!r} is {hit[0]} ({hit[1]}), which has no {rest}")
        p = Path(uri[len("file://"):] if uri.startswith("file://") else uri)
        if not p.is_absolute() and base_dir is not None:
            p = base_dir / p
        return (p, "a file path") if p.is_file() else (None, f"no file {p}")
