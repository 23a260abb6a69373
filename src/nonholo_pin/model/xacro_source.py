"""xacro sources expanded without ROS: the PyPI ``xacro`` package, with ``$(find PKG)`` answered by our package
search (the same one ``package://`` URIs use). See docs/model.md ("Sources").
"""

from __future__ import annotations

import contextlib
import io
import re
import warnings
import xml.parsers.expat
from pathlib import Path

from ..errors import RobotLoadError
from .packages import PackageSearch

__all__ = ["is_xacro", "expand_xacro", "parse_xacro_args"]

_COMMENT = re.compile(r"<!--.*?-->", re.S)
#: What makes a file xacro: the namespace, an xacro element or a substitution (comments aside).
_XACRO_MARKS = re.compile(r"xmlns:xacro\s*=|<\s*xacro:|\$\{|\$\(")
_ARG = re.compile(r"^([A-Za-z_][\w.-]*):=(.*)$", re.S)


def is_xacro(path: Path, text: str) -> bool:
    """A ``.xacro`` file, or one whose text (outside comments) declares or uses xacro."""
    return path.suffix == ".xacro" or bool(_XACRO_MARKS.search(_COMMENT.sub("", text)))


def parse_xacro_args(items) -> dict[str, str]:
    """``["NAME:=VALUE", ...]`` (``--xacro-arg``) -> ``{NAME: VALUE}``.

    Raises
    ------
    RobotLoadError
        An item that is not ``NAME:=VALUE``.
    """
    out = {}
    for item in items or ():
        m = _ARG.match(str(item))
        if m is None:
            raise RobotLoadError(f"xacro argument {item!r} is not NAME:=VALUE (e.g. --xacro-arg prefix:=robot1_)")
        out[m.group(1)] = m.group(2)
    return out


def _line_of(path: str, expression: str) -> int | None:
    """The first line of ``path`` holding ``expression`` (what xacro was evaluating when it failed), or None."""
    if not expression:
        return None
    try:
        text = Path(path).read_text(encoding="utf-8", errors="replace")
    except OSError:
        return None
    for marker in ("${" + expression, expression):
        i = text.find(marker)
        if i >= 0:
            return text.count("\n", 0, i) + 1
    return None


def _where(xacro_module, message: str) -> tuple[str | None, int | None]:
    """(file, line) of a xacro failure: the file being processed (or the macro's), and the line of the expression."""
    stack = [f for f in (xacro_module.filestack or []) if f]
    files = stack[-1:]
    for m in reversed(xacro_module.macrostack or []):
        history = getattr(m, "history", None)
        if history and history[-1] and history[-1][-1]:
            files.insert(0, history[-1][-1])  # a macro's body lives where it was defined
    m = re.search(r"evaluating expression '([^']*)'", message)
    expression = m.group(1) if m else ""
    for f in files:
        line = _line_of(f, expression)
        if line is not None:
            return f, line
    return (files[0] if files else None), None


def expand_xacro(path: Path, args: dict[str, str], packages: PackageSearch) -> str:
    """The URDF text a xacro file expands to, with ``args`` as its ``xacro:arg`` values.

    Raises
    ------
    RobotLoadError
        Malformed XML, an undefined property or argument, a package ``$(find)`` cannot find, a missing include:
        the message names the file and, where it can be found, the line.
    """
    try:
        import xacro
        from xacro import substitution_args
    except ImportError:  # pragma: no cover - xacro is a dependency
        raise RobotLoadError(f"{path} is a xacro file and the xacro package is not installed: pip install xacro",
                             path=str(path)) from None

    def find(package: str) -> str:
        hit = packages.find(package)
        if hit is None:
            raise RobotLoadError(
                f"$(find {package}): package {package!r} not found (searched {len(packages.entries)} places: the "
                "--package-dir given, ROS_PACKAGE_PATH, AMENT_PREFIX_PATH, the folders above the file); pass "
                "--package-dir DIR (a folder holding the package, or the package folder itself)")
        return str(hit[0])

    # xacro answers $(find) only through ament_index_python (ROS 2): its one hook is this module function, set for
    # the time of this expansion (xacrodoc sets it for the whole process)
    saved, substitution_args._eval_find = substitution_args._eval_find, find
    log = io.StringIO()
    try:
        with contextlib.redirect_stderr(log):  # xacro prints its warnings; they become Python warnings below
            doc = xacro.process_file(str(path), mappings=dict(args))
        text = doc.toprettyxml(indent="  ")
    except RobotLoadError as exc:
        file, line = _where(xacro, str(exc))
        raise RobotLoadError(f"{file or path}{f', line {line}' if line else ''}: {exc}", path=file or str(path),
                             line=line) from None
    except xml.parsers.expat.ExpatError as exc:
        file = (xacro.filestack or [str(path)])[-1] or str(path)
        raise RobotLoadError(f"malformed XML in {file}, line {exc.lineno}, column {exc.offset + 1}: "
                             f"{xml.parsers.expat.errors.messages[exc.code]}. Fix the file (xmllint shows the "
                             "context)", path=file, line=exc.lineno, column=exc.offset + 1) from None
    except Exception as exc:  # noqa: BLE001 - xacro raises its own and Python's exceptions alike
        inner = getattr(exc, "exc", None)
        if isinstance(inner, RobotLoadError):  # our $(find) refusal, wrapped by xacro
            file, line = _where(xacro, "")
            raise RobotLoadError(f"{file or path}: {inner}", path=file or str(path)) from None
        message = " ".join(str(exc).split()) or type(exc).__name__
        file, line = _where(xacro, message)
        raise RobotLoadError(f"xacro cannot expand {file or path}{f', line {line}' if line else ''}: {message}. "
                             "Fix the xacro source, or pass the argument it needs (--xacro-arg NAME:=VALUE)",
                             path=file or str(path), line=line) from None
    finally:
        substitution_args._eval_find = saved
    for line in log.getvalue().splitlines():
        if line.strip():
            warnings.warn(f"xacro ({path.name}): {line.strip()}", UserWarning, stacklevel=3)
    return text
