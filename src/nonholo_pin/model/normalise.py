"""Rounding is not geometry: a description's near-exact rotations made exact, and its wheels' frames put at their
tyres, before any model is built (see docs/model.md, "Rounding").

Real descriptions write pi/2 as 1.57 or 1.5708 (8e-4 and 4e-6 rad off), which tilts a wheel's spin axis out of
the ground plane and leaves J R at 1e-4 instead of rounding level. A rotation within :data:`SNAP_TOL` of an exact
axis alignment (a signed permutation of the axes) is replaced by it: the largest rounding seen in public files is
1.6e-3 rad (3.14 for pi), the smallest deliberate angle 0.17 rad (a tilted camera), and a camber worth modelling
1e-2 rad or more. A joint axis within SNAP_TOL of a coordinate axis is made that axis.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

__all__ = ["Snap", "snap_rotations", "rpy_matrix", "SNAP_TOL", "move_joint_origins_along_axes"]

#: rad: a rotation this close to an exact axis alignment is taken for it (module docstring).
SNAP_TOL = 5e-3


@dataclass(frozen=True)
class Snap:
    """One rotation made exact.

    Attributes
    ----------
    element : str
        ``"joint NAME"``, ``"joint NAME axis"`` or ``"link NAME visual|collision|inertial K"``.
    angle_rad : float
        How far the written rotation was from the exact one, rad.
    written : str
        The attribute as written.
    """

    element: str
    angle_rad: float
    written: str

    @property
    def joint(self) -> str | None:
        """The joint's name, for a joint's origin or axis."""
        parts = self.element.split(" ")
        return parts[1] if parts[0] == "joint" else None


def rpy_matrix(r: float, p: float, y: float) -> np.ndarray:
    """The URDF rotation Rz(yaw) Ry(pitch) Rx(roll), shape (3, 3)."""
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


#: The angles an exact alignment's rpy takes: 0, +-pi/2, pi.
_QUARTERS = (0.0, math.pi / 2, math.pi, -math.pi / 2)


def _exact_rpy(P: np.ndarray, written) -> tuple[float, float, float]:
    """The rpy of a signed permutation matrix in multiples of pi/2, the one nearest the rpy ``written``."""
    best, err = None, math.inf
    for r in _QUARTERS:
        for p in _QUARTERS:
            for y in _QUARTERS:
                if np.array_equal(np.rint(rpy_matrix(r, p, y)), P):
                    e = sum(abs(math.remainder(a - w, 2 * math.pi)) for a, w in zip((r, p, y), written))
                    if e < err:
                        best, err = (r, p, y), e
    if best is None:  # pragma: no cover - every signed permutation of determinant 1 has an rpy
        raise AssertionError(f"no rpy for {P}")
    return best


#: rad: a snap smaller than this is float noise (-6.1e-17 for 0), made exact without being reported.
_NOISE = 1e-9


def _nearest_alignment(R: np.ndarray) -> tuple[np.ndarray | None, float]:
    """(the signed permutation nearest R, the rotation angle between them) or (None, inf)."""
    P = np.zeros((3, 3))
    cols = np.argmax(np.abs(R), axis=1)
    if len(set(cols.tolist())) != 3:
        return None, math.inf
    for i, j in enumerate(cols):
        P[i, j] = math.copysign(1.0, R[i, j])
    if round(float(np.linalg.det(P))) != 1:
        return None, math.inf
    c = (float(np.trace(P.T @ R)) - 1.0) / 2.0
    return P, math.acos(max(-1.0, min(1.0, c)))


def _floats(text: str | None, n: int = 3) -> list[float] | None:
    try:
        vals = [float(t) for t in (text or "").split()]
    except ValueError:
        return None
    return vals if len(vals) == n else None


def _fmt(vals) -> str:
    return " ".join(repr(float(v)) for v in vals)


def _snap_origin(origin: ET.Element | None, element: str, tol: float, out: list[Snap]) -> None:
    if origin is None or origin.get("rpy") is None:
        return
    rpy = _floats(origin.get("rpy"))
    if rpy is None:
        return
    P, angle = _nearest_alignment(rpy_matrix(*rpy))
    if P is None or angle > tol:
        return
    exact = _exact_rpy(np.rint(P), rpy)
    if list(exact) == rpy:
        return
    if angle > _NOISE:
        out.append(Snap(element, angle, origin.get("rpy")))
    origin.set("rpy", _fmt(exact))
    out.append(None)  # the text changed


def _snap_axis(axis: ET.Element | None, element: str, tol: float, out: list[Snap]) -> None:
    vals = _floats(None if axis is None else axis.get("xyz"))
    if vals is None:
        return
    a = np.asarray(vals, dtype=float)
    n = float(np.linalg.norm(a))
    if n == 0.0:
        return
    a = a / n
    i = int(np.argmax(np.abs(a)))
    exact = np.zeros(3)
    exact[i] = math.copysign(1.0, a[i])
    angle = math.acos(max(-1.0, min(1.0, float(a @ exact))))
    if angle <= tol and vals != exact.tolist():
        if angle > _NOISE:
            out.append(Snap(element, angle, axis.get("xyz")))
        axis.set("xyz", _fmt(exact))
        out.append(None)  # the text changed


def snap_rotations(xml: str, tol: float = SNAP_TOL) -> tuple[str, list[Snap]]:
    """The URDF text with every joint origin, joint axis and link geometry or inertial origin within ``tol`` of an
    exact axis alignment made exact, and what was snapped (the text is returned unchanged when nothing is).

    Parameters
    ----------
    xml : str
    tol : float
        rad.
    """
    root = ET.fromstring(xml.encode("utf-8"))
    snaps: list[Snap] = []
    for joint in root.findall("joint"):
        name = joint.get("name", "")
        _snap_origin(joint.find("origin"), f"joint {name}", tol, snaps)
        _snap_axis(joint.find("axis"), f"joint {name} axis", tol, snaps)
    for link in root.findall("link"):
        for kind in ("visual", "collision", "inertial"):
            for k, element in enumerate(link.findall(kind)):
                _snap_origin(element.find("origin"), f"link {link.get('name', '')} {kind} {k}", tol, snaps)
    changed = bool(snaps)
    snaps = [s for s in snaps if s is not None]
    return (ET.tostring(root, encoding="unicode") if changed else xml), snaps


def move_joint_origins_along_axes(xml: str, offsets: dict[str, float]) -> str:
    """The URDF text with joint j's origin moved by ``offsets[j]`` (m) along its own axis, and its child link's
    contents (visuals, collisions, inertial, child joints) moved back: the same robot, its frame elsewhere on the
    axis (a revolute joint's motion does not depend on where along its axis its origin sits)."""
    root = ET.fromstring(xml.encode("utf-8"))
    links = {link.get("name"): link for link in root.findall("link")}
    for joint in root.findall("joint"):
        d = offsets.get(joint.get("name"))
        if not d:
            continue
        axis = np.asarray(_floats(joint.find("axis").get("xyz")) if joint.find("axis") is not None else [1, 0, 0])
        shift = d * axis / np.linalg.norm(axis)  # in the joint (= child link) frame
        origin = joint.find("origin")
        if origin is None:
            origin = ET.SubElement(joint, "origin")
        R = rpy_matrix(*(_floats(origin.get("rpy")) or [0.0, 0.0, 0.0]))
        origin.set("xyz", _fmt(np.asarray(_floats(origin.get("xyz")) or [0.0, 0.0, 0.0]) + R @ shift))
        child = joint.find("child").get("link")
        elements = [e.find("origin") if e.find("origin") is not None else ET.SubElement(e, "origin")
                    for kind in ("visual", "collision", "inertial") for e in links[child].findall(kind)]
        elements += [j.find("origin") if j.find("origin") is not None else ET.SubElement(j, "origin")
                     for j in root.findall("joint") if j.find("parent").get("link") == child]
        for o in elements:
            o.set("xyz", _fmt(np.asarray(_floats(o.get("xyz")) or [0.0, 0.0, 0.0]) - shift))
    return ET.tostring(root, encoding="unicode")
