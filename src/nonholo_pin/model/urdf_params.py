"""URDF parameters read with yourdfpy, independently of Pinocchio.

Used for what Pinocchio does not give directly (a wheel's radius from its cylinder geometry) and for
the closed-form models that check Pinocchio (link masses, inertias and placements).
"""

from __future__ import annotations

import io
import logging
from dataclasses import dataclass

import numpy as np
import yourdfpy

from ..errors import RobotLoadError, WheelError

__all__ = ["parse_urdf", "wheel_radius", "LinkInertia", "rigid_links_in_root"]


def parse_urdf(xml: str, name: str = "<urdf>") -> yourdfpy.URDF:
    """Parse URDF text with yourdfpy (no meshes loaded, no scene graph)."""
    import xml.etree.ElementTree as ET

    try:  # yourdfpy's own message for malformed XML is unhelpful: report the parser's, with the line
        ET.fromstring(xml.encode("utf-8"))
    except ET.ParseError as exc:
        line, col = exc.position
        raise RobotLoadError(f"malformed XML in {name}, line {line}, column {col}: {exc}", path=name, line=line,
                             column=col) from None
    log = logging.getLogger("yourdfpy")
    level = log.level
    log.setLevel(logging.CRITICAL)  # its log lines would repeat, out of context, the error raised below
    try:
        return yourdfpy.URDF.load(
            io.BytesIO(xml.encode("utf-8")),  # bytes: an XML declaration naming an encoding is then fine
            build_scene_graph=False,
            load_meshes=False,
            build_collision_scene_graph=False,
            load_collision_meshes=False,
        )
    except Exception as exc:  # yourdfpy raises assorted types for bad files
        raise RobotLoadError(f"yourdfpy cannot parse {name}: {exc}", path=name) from exc
    finally:
        log.setLevel(level)


def _origin(o) -> np.ndarray:
    return np.eye(4) if o is None else np.asarray(o, dtype=float)


def wheel_radius(urdf: yourdfpy.URDF, joint_name: str, spin_axis_in_child: np.ndarray) -> float:
    """Radius of the wheel on ``joint_name``, from its link's cylinder (or sphere) geometry, in metres.

    Collision geometry is preferred over visual geometry. A cylinder counts only if its axis is the
    spin axis (cos angle > 0.999).

    Raises
    ------
    WheelError
        No cylinder or sphere whose axis is the spin axis: pass the radius explicitly.
    """
    link = urdf.link_map[urdf.joint_map[joint_name].child]
    a = np.asarray(spin_axis_in_child, dtype=float)
    a = a / np.linalg.norm(a)
    for shapes in (link.collisions, link.visuals):
        for s in shapes:
            g = s.geometry
            if g.cylinder is not None:
                cyl_axis = _origin(s.origin)[:3, 2]
                if abs(cyl_axis @ a) > 0.999:
                    return float(g.cylinder.radius)
            if g.sphere is not None:
                return float(g.sphere.radius)
    raise WheelError(
        f"wheel joint {joint_name!r}: link {link.name!r} has no cylinder geometry along its spin axis "
        f"{np.round(a, 3).tolist()} (nor a sphere) to read the radius from; pass wheel_radius=<metres>.",
        joint=joint_name)


@dataclass(frozen=True)
class LinkInertia:
    """Mass properties of one link in a frame of reference F.

    Attributes
    ----------
    name : str
    mass : float
        kg.
    com : ndarray, shape (3,)
        Centre of mass in F, m.
    inertia : ndarray, shape (3, 3)
        Rotational inertia about the centre of mass, axes of F, kg m^2.
    """

    name: str
    mass: float
    com: np.ndarray
    inertia: np.ndarray


def _joint_transform(joint, position: float) -> np.ndarray:
    """Child-in-parent transform of a URDF joint at a joint position (rad or m)."""
    T = _origin(joint.origin).copy()
    if joint.type in ("revolute", "continuous"):
        a = np.asarray(joint.axis, dtype=float)
        a = a / np.linalg.norm(a)
        K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
        Rj = np.eye(3) + np.sin(position) * K + (1 - np.cos(position)) * K @ K
        T[:3, :3] = T[:3, :3] @ Rj
    elif joint.type == "prismatic":
        a = np.asarray(joint.axis, dtype=float)
        T[:3, 3] = T[:3, 3] + T[:3, :3] @ (position * a / np.linalg.norm(a))
    return T


def root_link(urdf: yourdfpy.URDF) -> str:
    """The link that is no joint's child."""
    children = {j.child for j in urdf.robot.joints}
    return next(link.name for link in urdf.robot.links if link.name not in children)


def link_poses(urdf: yourdfpy.URDF, positions: dict[str, float] | None = None) -> dict[str, np.ndarray]:
    """Pose (4x4) of every link in the root link's frame, by forward kinematics over the URDF tree."""
    positions = positions or {}
    children: dict[str, list] = {}
    for j in urdf.robot.joints:
        children.setdefault(j.parent, []).append(j)
    top = root_link(urdf)
    poses = {top: np.eye(4)}
    stack = [top]
    while stack:
        parent = stack.pop()
        for j in children.get(parent, []):
            poses[j.child] = poses[parent] @ _joint_transform(j, positions.get(j.name, 0.0))
            stack.append(j.child)
    return poses


def link_inertias(urdf: yourdfpy.URDF, positions: dict[str, float] | None = None) -> list[LinkInertia]:
    """Every massive link's inertia expressed in the root link's frame (forward kinematics)."""
    poses = link_poses(urdf, positions)
    out = []
    for link in urdf.robot.links:
        if link.inertial is None or link.inertial.mass == 0.0:
            continue
        T = poses[link.name] @ _origin(link.inertial.origin)
        Rl = T[:3, :3]
        out.append(LinkInertia(link.name, float(link.inertial.mass), T[:3, 3].copy(),
                               Rl @ link.inertial.inertia @ Rl.T))
    return out


def rigid_links_in_root(urdf: yourdfpy.URDF) -> set[str]:
    """Links welded to the root link (reached from it through fixed joints only)."""
    children: dict[str, list] = {}
    for j in urdf.robot.joints:
        children.setdefault(j.parent, []).append(j)
    top = root_link(urdf)
    out, stack = {top}, [top]
    while stack:
        for j in children.get(stack.pop(), []):
            if j.type == "fixed":
                out.add(j.child)
                stack.append(j.child)
    return out
