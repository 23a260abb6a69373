"""Ground supports found from the geometry: the points of the ground plane through which the ground carries the robot
(wheel contacts, then touching rigid collision geometry). See docs/model.md ("Wheels from geometry").
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from ..errors import OptionError
from .meshes import mesh_vertices
from .urdf_params import link_poses, parse_urdf, rigid_links_in_root

__all__ = ["Support", "find_supports", "SUPPORT_TOL", "RIM_SAMPLES"]

#: Default largest height (m) above the ground plane of a geometry's lowest point for it to touch. Published
#: descriptions draw a caster that catches the base as it rocks a little above the ground: the TurtleBot3's 0.5 mm,
#: the Kobuki's back caster 2.0 mm (less than a degree of tilt); a chassis is drawn 5 mm (Fetch) or more above.
SUPPORT_TOL = 3e-3
#: Points sampled on each rim circle of a cylinder.
RIM_SAMPLES = 64

_EZ = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class Support:
    """One point where the ground carries the robot.

    Attributes
    ----------
    name : str
        The wheel joint's name for a wheel contact; ``"<link>"`` (or ``"<link>#<k>"``) otherwise.
    position : ndarray, shape (3,)
        In the base frame at the neutral configuration, on the ground plane (z = ground height), m.
    wheel : str or None
        The wheel joint when this is a rolling wheel's contact, else None.
    kind : {"wheel", "sphere", "box", "cylinder", "mesh", "point"}
        "point": a contact the caller added (``supports=``, ``--support X,Y``), frictionless.
    """

    name: str
    position: np.ndarray
    wheel: str | None
    kind: str

    def __post_init__(self):
        p = np.array(self.position, dtype=float).reshape(3)
        p.flags.writeable = False
        object.__setattr__(self, "position", p)


def _origin(o) -> np.ndarray:
    return np.eye(4) if o is None else np.asarray(o, dtype=float)


def _transform(T: np.ndarray, pts: np.ndarray) -> np.ndarray:
    return pts @ T[:3, :3].T + T[:3, 3]


def _sphere_points(T: np.ndarray, radius: float) -> np.ndarray:
    return (T[:3, 3] - radius * _EZ)[None, :]


def _box_points(T: np.ndarray, size) -> np.ndarray:
    half = 0.5 * np.asarray(size, dtype=float)
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
    return _transform(T, signs * half)


def _cylinder_points(T: np.ndarray, radius: float, length: float, n: int = RIM_SAMPLES) -> np.ndarray:
    a = T[:3, 2]  # a URDF cylinder's axis is its local z
    c = T[:3, 3]
    u = -_EZ + (_EZ @ a) * a
    nu = np.linalg.norm(u)
    if nu < 1e-12:  # vertical axis: the rims are level, any in-plane direction
        u = T[:3, 0]
    else:
        u = u / nu
    w = np.array([a[1] * u[2] - a[2] * u[1], a[2] * u[0] - a[0] * u[2], a[0] * u[1] - a[1] * u[0]])
    th = 2.0 * np.pi * np.arange(n) / n
    ring = radius * (np.cos(th)[:, None] * u + np.sin(th)[:, None] * w)
    return np.vstack([c + 0.5 * length * a + ring, c - 0.5 * length * a + ring])


def _mesh_points(T: np.ndarray, mesh, robot) -> np.ndarray | None:
    """The mesh's vertices in the base frame, or None where its file cannot be found."""
    path = robot.source.resolve(mesh.filename)
    if path is None:
        return None
    scale = np.ones(3) if mesh.scale is None else np.broadcast_to(np.asarray(mesh.scale, dtype=float), (3,))
    return _transform(T, mesh_vertices(str(path)) * scale)


def _geometry_points(T: np.ndarray, geometry, robot) -> tuple[str, np.ndarray] | None:
    """(kind, candidate points (n, 3) in the base frame) of one URDF geometry, or None (unknown kind)."""
    if geometry.sphere is not None:
        return "sphere", _sphere_points(T, float(geometry.sphere.radius))
    if geometry.box is not None:
        return "box", _box_points(T, geometry.box.size)
    if geometry.cylinder is not None:
        return "cylinder", _cylinder_points(T, float(geometry.cylinder.radius), float(geometry.cylinder.length))
    if geometry.mesh is not None:
        pts = _mesh_points(T, geometry.mesh, robot)
        return None if pts is None else ("mesh", pts)
    return None


def find_supports(robot, tol: float = SUPPORT_TOL) -> list[Support]:
    """The robot's ground supports: rolling wheels' contacts, then touching rigid collision geometry.

    Parameters
    ----------
    robot : Robot
        A loaded robot (:func:`nonholo_pin.load_robot`); its ``wheels``, ``ground_height``,
        ``locked_xml`` and ``source`` (mesh look-up) are read.
    tol : float
        m. A geometry touches the ground when its lowest point is within ``tol`` of the ground
        plane; its support is the centroid of its points within ``tol`` of that lowest point.

    Returns
    -------
    list of Support
        Rolling wheels first (``robot.wheels`` order), then the other supports in the URDF's link
        and collision order. Positions (3,) in the base frame, on the ground plane, m.

    Raises
    ------
    RobotLoadError
        A collision mesh that cannot be read (one that cannot be found is warned about and left out).
    """
    if not (tol > 0 and math.isfinite(tol)):
        raise OptionError(f"tol must be a positive number of metres, got {tol}", option="tol", value=tol)
    h = float(robot.ground_height)
    out = [
        Support(w.joint_name, np.array([w.centre_base[0], w.centre_base[1], w.centre_base[2] - w.radius]),
                w.joint_name, "wheel")
        for w in robot.wheels
    ]
    urdf = parse_urdf(robot.locked_xml, str(robot.source.path))
    poses = link_poses(urdf)
    rigid = rigid_links_in_root(urdf)
    wheel_links = {urdf.joint_map[w.joint_name].child for w in robot.wheels if w.joint_name in urdf.joint_map}
    unfound: list[str] = []
    for link in urdf.robot.links:
        if link.name not in rigid or link.name in wheel_links:
            continue
        touching = []
        for k, col in enumerate(link.collisions):
            got = _geometry_points(poses[link.name] @ _origin(col.origin), col.geometry, robot)
            if got is None:
                if col.geometry.mesh is not None:
                    unfound.append(f"{link.name} ({col.geometry.mesh.filename})")
                continue
            kind, pts = got
            zmin = float(pts[:, 2].min())
            if zmin < h - tol:
                warnings.warn(
                    f"collision {kind} {k} of link {link.name!r} reaches {h - zmin:.4g} m below the wheels' ground "
                    f"plane z = {h:g} m: the robot cannot rest on its wheels as modelled; left out of the supports",
                    stacklevel=2)
                continue
            if zmin > h + tol:
                continue
            low = pts[pts[:, 2] <= zmin + tol]
            p = low.mean(axis=0)
            p[2] = h
            touching.append((k, kind, p))
        for k, kind, p in touching:
            name = link.name if len(touching) == 1 else f"{link.name}#{k}"
            out.append(Support(name, p, None, kind))
    if unfound:
        warnings.warn(f"the collision meshes of {', '.join(unfound)} cannot be found: those links cannot be supports "
                      "(the normal forces leave them out); --package-dir DIR finds them", stacklevel=2)
    for x, y in robot.extra_supports:
        out.append(Support(f"support({x:g},{y:g})", np.array([x, y, h]), None, "point"))
    return out
