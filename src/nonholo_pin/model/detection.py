"""Wheels, steered wheels, casters and the wheels no vehicle class drives, found from a URDF's geometry; no joint
or link name is looked at. See docs/model.md ("Wheels from geometry").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import yourdfpy

from ..errors import WheelError
from .meshes import mesh_vertices
from .urdf_params import link_poses, rigid_links_in_root, root_link

__all__ = ["DetectedWheel", "WheelShape", "WheelLayout", "MissingWheelMesh", "detect_wheels", "AXIS_TOL",
           "CENTRE_TOL", "GROUND_TOL", "MESH_ROUND_TOL"]

#: Largest |z| of a unit axis called horizontal; smallest |z| of one called vertical is 1 - AXIS_TOL. The
#: description's near-exact rotations are made exact before (:mod:`.normalise`), so a tilt above this is drawn.
AXIS_TOL = 1e-6
#: Largest distance (m) between an axis and a point on it (a tyre's centre, a wheel centre on a steering axis).
CENTRE_TOL = 1e-6
#: Largest spread (m) of the contact heights of wheels on one ground plane.
GROUND_TOL = 1e-4
#: A mesh is round about an axis when its extent in every direction across it is within this fraction of its
#: radius of the largest (a wheel mesh's facets: 64 sides leave 0.12 %, 32 sides 0.5 %).
MESH_ROUND_TOL = 0.01

_MOVABLE = ("revolute", "continuous")
#: Directions across the axis a mesh's roundness is checked in.
_ROUND_SAMPLES = 36


@dataclass(frozen=True)
class WheelShape:
    """A wheel's tyre as its link's geometry shows it.

    Attributes
    ----------
    radius : float
        m.
    width : float or None
        m (None for a sphere).
    offset : float
        The tyre's centre along the spin axis from the joint's origin, m.
    what : str
        Where it was read, in words (``collision cylinder r = 0.033 m``, ``collision mesh FILE: ...``).
    mesh : str or None
        The mesh file it was read from.
    """

    radius: float
    width: float | None
    offset: float
    what: str
    mesh: str | None = None


@dataclass(frozen=True)
class MissingWheelMesh:
    """A joint that may be a wheel whose collision mesh cannot be found: ``joint``, the mesh's ``uri``."""

    joint: str
    uri: str


@dataclass(frozen=True)
class DetectedWheel:
    """One wheel as the geometry shows it (root frame, zero configuration).

    Attributes
    ----------
    joint : str
        Its spin joint.
    role : {"fixed", "steered", "caster", "module", "rocker"}
        On the base; below a vertical joint through its centre; below a vertical swivel with trail (passive); below
        a vertical joint it is offset from along its own axis (a powered caster or a swerve module); below a joint
        that is not a vertical swivel on the base (a rocker or bogie).
    radius : float or None
        m (None when the geometry gives none and the caller supplies it).
    centre : ndarray, shape (3,)
        Joint origin, m.
    axis : ndarray, shape (3,)
        Unit spin axis.
    mount : str or None
        The joint it hangs on; None for a wheel on the base.
    mount_axis : ndarray or None
        Unit axis of ``mount``.
    why : str
        How the role was decided, in words.
    shape : WheelShape or None
    effort : float or None
        The joint's URDF effort limit (N m); 0 or None: it spins free.
    """

    joint: str
    role: str
    radius: float | None
    centre: np.ndarray
    axis: np.ndarray
    mount: str | None = None
    mount_axis: np.ndarray | None = None
    why: str = ""
    shape: WheelShape | None = None
    effort: float | None = None

    @property
    def contact_height(self) -> float:
        """z of the contact point (centre minus radius), m."""
        return float(self.centre[2] - (self.radius or 0.0))

    @property
    def driven(self) -> bool:
        """It has a motor: the URDF gives it an effort limit above zero."""
        return self.effort is not None and self.effort > 0


@dataclass(frozen=True)
class WheelLayout:
    """What :func:`detect_wheels` found.

    Attributes
    ----------
    fixed, steered, casters : tuple of DetectedWheel
    modules, rockers : tuple of DetectedWheel
        Wheels the rolling model has no vehicle for: offset along their axis from a vertical joint (powered
        casters, swerve modules); below a rocker or bogie.
    ignored : tuple of (str, str)
        (joint, reason) for joints with wheel geometry that are not wheels here.
    missing : tuple of MissingWheelMesh
        Joints that may be wheels whose collision mesh cannot be found.
    welded : tuple of str
        Fixed joints whose child is a cylinder with a horizontal axis: wheels drawn welded to the base, perhaps.
    named : bool
        The wheels were named by the caller (not searched for).
    """

    fixed: tuple[DetectedWheel, ...]
    steered: tuple[DetectedWheel, ...]
    casters: tuple[DetectedWheel, ...]
    ignored: tuple[tuple[str, str], ...] = field(default=())
    named: bool = False
    modules: tuple[DetectedWheel, ...] = field(default=())
    rockers: tuple[DetectedWheel, ...] = field(default=())
    missing: tuple[MissingWheelMesh, ...] = field(default=())
    welded: tuple[str, ...] = field(default=())

    @property
    def rolling(self) -> tuple[DetectedWheel, ...]:
        """The wheels that give rolling constraints: fixed, then steered."""
        return self.fixed + self.steered

    @property
    def unsupported(self) -> tuple[DetectedWheel, ...]:
        """Wheels on the ground no vehicle class models: modules and rocker wheels."""
        return self.modules + self.rockers

    def ground_spread(self) -> float:
        """Spread (m) of the contact heights of the rolling wheels and casters (0 for one wheel)."""
        z = [w.contact_height for w in self.rolling + self.casters if w.radius is not None]
        return float(max(z) - min(z)) if z else 0.0

    def describe(self) -> str:
        """One line per wheel: role, joint and why; then the ignored joints."""
        lines = []
        for w in self.fixed + self.steered + self.casters + self.modules + self.rockers:
            lines.append(f"{w.role:<8} {w.joint}: {w.why}")
        for m in self.missing:
            lines.append(f"missing  {m.joint}: its collision mesh {m.uri!r} cannot be found")
        for joint, reason in self.ignored:
            lines.append(f"ignored  {joint}: {reason}")
        return "\n".join(lines) if lines else "no wheel found"

    def found(self) -> str:
        """Short account: ``2 fixed (a, b), 1 steered (c), 0 casters``, and modules and rocker wheels if any."""
        def part(ws, what):
            names = ", ".join(w.joint for w in ws)
            return f"{len(ws)} {what}" + (f" ({names})" if names else "")

        parts = [part(self.fixed, "fixed"), part(self.steered, "steered"), part(self.casters, "casters")]
        if self.modules:
            parts.append(part(self.modules, "offset from their steering axes"))
        if self.rockers:
            parts.append(part(self.rockers, "on rockers"))
        return ", ".join(parts)


def _unit(a) -> np.ndarray:
    a = np.asarray(a, dtype=float)
    return a / np.linalg.norm(a)


def _cross_basis(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors across the unit vector a, orthogonal to it and to each other."""
    u = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    return u, np.cross(a, u)


def round_mesh(vertices: np.ndarray, axis: np.ndarray, tol: float = MESH_ROUND_TOL) -> tuple | None:
    """(radius, width, offset along the axis, off-axis distance of its centre) of vertices (n, 3) that are round
    about the line through the origin along ``axis`` (unit), or None.

    Round: the mesh's extent in every direction across the axis (its support function) is within ``tol`` times
    the radius of the largest, in opposite directions alike, so that its centre lies on the axis. The radius is
    the largest distance of a vertex from the axis; the width, their extent along it.
    """
    along = vertices @ axis
    across = vertices - along[:, None] * axis
    radius = float(np.sqrt((across**2).sum(axis=1)).max())
    if radius <= 0.0:
        return None
    u, w = _cross_basis(axis)
    th = np.linspace(0.0, 2.0 * np.pi, _ROUND_SAMPLES, endpoint=False)
    dirs = np.cos(th)[:, None] * u + np.sin(th)[:, None] * w
    reach = (across @ dirs.T).max(axis=0)  # how far the mesh reaches in each direction across the axis
    if reach.min() < (1.0 - tol) * radius:
        return None
    centre_off = float(np.abs(reach - np.roll(reach, _ROUND_SAMPLES // 2)).max() / 2.0)
    return radius, float(along.max() - along.min()), float(0.5 * (along.max() + along.min())), centre_off


def _wheel_shape(link, axis_child: np.ndarray, resolve) -> WheelShape | MissingWheelMesh | None:
    """The tyre of ``link`` about ``axis_child`` (link frame): a cylinder about it or a sphere centred on it
    (collision geometry first, then visual), or a collision mesh round about it; a MissingWheelMesh where its
    collision is a mesh that cannot be found; None where it has no wheel geometry."""
    missing = None
    for kind, shapes in (("collision", link.collisions), ("visual", link.visuals)):
        for s in shapes:
            g = s.geometry
            T = np.eye(4) if s.origin is None else np.asarray(s.origin, dtype=float)
            centre = T[:3, 3]
            along = float(centre @ axis_child)
            off_axis = np.linalg.norm(centre - along * axis_child)
            if g.mesh is not None and kind == "collision":
                path = resolve(g.mesh.filename)
                if path is None:
                    missing = missing or MissingWheelMesh("", g.mesh.filename)
                    continue
                scale = np.ones(3) if g.mesh.scale is None else np.broadcast_to(np.asarray(g.mesh.scale, float), (3,))
                pts = (mesh_vertices(str(path)) * scale) @ T[:3, :3].T + centre
                got = round_mesh(pts, axis_child)
                if got is not None and got[3] <= max(CENTRE_TOL, 1e-3 * got[0]):
                    r, width, offset, _ = got
                    return WheelShape(r, width, offset, f"{kind} mesh {path}: r = {r:.4g} m, width {width:.4g} m, "
                                      "round about the joint axis", str(path))
                continue
            if off_axis > CENTRE_TOL:
                continue
            if g.cylinder is not None and abs(T[:3, 2] @ axis_child) > 0.999:
                r = float(g.cylinder.radius)
                return WheelShape(r, float(g.cylinder.length), along,
                                  f"{kind} cylinder r = {g.cylinder.radius:g} m about the joint axis")
            if g.sphere is not None:
                return WheelShape(float(g.sphere.radius), None, along,
                                  f"{kind} sphere r = {g.sphere.radius:g} m on the joint axis")
    return missing


def _parent_joint_map(urdf: yourdfpy.URDF) -> dict[str, object]:
    return {j.child: j for j in urdf.robot.joints}


def _first_movable_above(link: str, parent_of: dict, top: str):
    """The first non-fixed joint met walking up from ``link`` to the root, or None (welded to the root)."""
    while link != top:
        j = parent_of[link]
        if j.type != "fixed":
            return j
        link = j.parent
    return None


def _spins_freely(j) -> bool:
    """A continuous joint, or a revolute one that can turn a full turn (a wheel's range; an arm's is less)."""
    if j.type == "continuous":
        return True
    lim = j.limit
    lo, hi = (None, None) if lim is None else (lim.lower, lim.upper)
    return lo is None or hi is None or hi - lo >= 2.0 * np.pi


def _leaf(urdf: yourdfpy.URDF, link: str) -> bool:
    """No movable joint below ``link`` (a wheel's link carries at most fixed parts)."""
    stack = [link]
    while stack:
        for j in urdf.robot.joints:
            if j.parent == stack[-1]:
                if j.type != "fixed":
                    return False
                stack.insert(0, j.child)
        stack.pop()
    return True


def _effort(j) -> float | None:
    e = None if j.limit is None else j.limit.effort
    return None if e is None else float(e)


def _tilt(axis: np.ndarray) -> str:
    t = math.asin(min(1.0, abs(float(axis[2]))))
    return f"{t:.3g} rad ({math.degrees(t):.3g} degrees)"


def detect_wheels(
    urdf: yourdfpy.URDF,
    names: tuple[str, ...] | list[str] | None = None,
    radii: dict[str, float] | None = None,
    steering: tuple[str, ...] | list[str] | None = None,
    resolve=None,
) -> WheelLayout:
    """Find the wheels of a URDF from its geometry.

    Parameters
    ----------
    urdf : yourdfpy.URDF
    names : sequence of str, optional
        Only these joints are wheels (the caller's override); each needs wheel geometry or an entry
        in ``radii``. Default: every joint whose geometry makes it a wheel.
    radii : dict, optional
        ``joint -> radius`` in metres, overriding the geometry.
    steering : sequence of str, optional
        Joints named as steering joints: a wheel below one is steered (never a caster).
    resolve : callable, optional
        ``uri -> Path or None``: finds a mesh file (:meth:`UrdfSource.resolve`); without it, mesh wheels are
        not looked for.

    Returns
    -------
    WheelLayout
        The roles; a wheel whose mount cannot be classified is in ``ignored`` (searched) or raises
        (named).

    Raises
    ------
    WheelError
        A named joint that is not one, is not revolute, or has a spin axis out of the ground plane.
    RobotLoadError
        A wheel's collision mesh that cannot be read.
    """
    radii = dict(radii or {})
    steering = set(steering or ())
    resolve = resolve or (lambda uri: None)
    poses = link_poses(urdf)
    parent_of = _parent_joint_map(urdf)
    top = root_link(urdf)
    joints = urdf.joint_map
    if names is not None:
        for n in names:
            if n not in joints:
                raise WheelError(f"wheel joint {n!r} not found; the URDF's joints are: {', '.join(joints)}", joint=n)
    candidates = names if names is not None else [j.name for j in urdf.robot.joints if j.type in _MOVABLE]
    found = {role: [] for role in ("fixed", "steered", "caster", "module", "rocker")}
    ignored, missing, rocker_reason = [], [], {}
    for name in candidates:
        j = joints[name]
        if j.type not in _MOVABLE:
            raise WheelError(
                f"wheel joint {name!r} is {j.type}, not a single revolute joint; a wheel spins about one axis: "
                "name the wheel's revolute or continuous joint.", joint=name)
        axis_child = _unit(j.axis if j.axis is not None else (1.0, 0.0, 0.0))
        pose = poses[j.child]
        axis = pose[:3, :3] @ axis_child
        centre = pose[:3, 3].copy()
        shape = _wheel_shape(urdf.link_map[j.child], axis_child, resolve)
        if isinstance(shape, MissingWheelMesh):
            if names is None and abs(axis[2]) <= AXIS_TOL and _spins_freely(j) and _leaf(urdf, j.child):
                missing.append(MissingWheelMesh(name, shape.uri))
                continue
            shape = None
        if name in radii:
            radius, what = float(radii[name]), f"radius {radii[name]:g} m given"
        elif shape is not None:
            radius, what = shape.radius, shape.what
        elif names is not None:
            radius, what = None, "no wheel geometry (radius to be given)"
        else:
            continue  # not wheel-like: an arm or head joint
        if abs(axis[2]) > AXIS_TOL:
            reason = (f"spin axis {np.round(axis, 4).tolist()} is not horizontal: tilted {_tilt(axis)} out of the "
                      f"ground plane (z component {axis[2]:.3g})")
            if names is not None:
                raise WheelError(
                    f"wheel joint {name!r}: {reason} (root frame, zero configuration); a wheel rolling on the "
                    "ground plane needs a horizontal axis: check the joint's <axis> and the rpy of its <origin> "
                    "(rotations within 5e-3 rad of an exact one are made exact, larger ones are geometry).",
                    joint=name)
            ignored.append((name, reason))
            continue
        effort = _effort(j)
        mount = _first_movable_above(j.parent, parent_of, top)

        def wheel(role, why, mount_joint=None, mount_axis=None):
            found[role].append(DetectedWheel(name, role, radius, centre, axis, mount_joint, mount_axis, why, shape,
                                             effort))

        if mount is None:
            wheel("fixed", f"{what}; horizontal axis; on the base")
            continue
        m_axis = poses[mount.child][:3, :3] @ _unit(mount.axis if mount.axis is not None else (1.0, 0.0, 0.0))
        m_origin = poses[mount.child][:3, 3]
        on_base = _first_movable_above(mount.parent, parent_of, top) is None
        if mount.type not in _MOVABLE or abs(abs(m_axis[2]) - 1.0) > AXIS_TOL or not on_base:
            reason = (f"hangs on joint {mount.name!r} ({mount.type}, axis {np.round(m_axis, 4).tolist()}), which is "
                      "not a vertical swivel on the base")
            if mount.type in _MOVABLE and np.array_equal(np.asarray(mount.axis, dtype=float), [1.0, 0.0, 0.0]):
                reason += " (x is the URDF's default axis: is its <axis> missing?)"
            if names is not None and mount.name in steering:
                raise WheelError(f"wheel joint {name!r}: {reason}; a steering joint must be a revolute joint with "
                                 "a vertical axis, mounted on the base", joint=name)
            wheel("rocker", f"{what}; {reason} (a suspension, rocker or bogie)", mount.name, m_axis)
            rocker_reason[name] = reason
            ignored.append((name, None))  # its place, kept if it is no wheel on the ground (below)
            continue
        d = (centre - m_origin)[:2]
        lateral = float(d @ _unit(axis[:2]))  # along the wheel's own axis
        trail = float(np.linalg.norm(d - lateral * _unit(axis[:2])))
        if (trail <= CENTRE_TOL and abs(lateral) <= CENTRE_TOL) or mount.name in steering:
            wheel("steered", f"{what}; below vertical joint {mount.name!r} whose axis passes "
                  f"{math.hypot(trail, lateral):.3g} m from its centre", mount.name, m_axis)
        elif trail > CENTRE_TOL:
            wheel("caster", f"{what}; below vertical swivel {mount.name!r} with {trail:.4g} m of trail: passive, no "
                  "constraint", mount.name, m_axis)
        else:
            powered = "powered " if (_effort(mount) or 0.0) > 0 else ""
            wheel("module", f"{what}; below {powered}vertical joint {mount.name!r}, {abs(lateral):.4g} m from its "
                  "axis along the wheel's own axis (no trail): a powered caster or swerve module", mount.name, m_axis)
    # below a rocker: a wheel only where it reaches the ground the others roll on (an arm's round link does not)
    on_ground = [w.contact_height for role in ("fixed", "steered", "caster", "module") for w in found[role]
                 if w.radius is not None]
    rockers = [w for w in found["rocker"] if w.radius is not None]
    plane = float(np.mean(on_ground)) if on_ground else min((w.contact_height for w in rockers), default=0.0)
    grounded = [w for w in rockers if abs(w.contact_height - plane) <= GROUND_TOL]
    found["rocker"] = grounded
    # a fork's, swivel's or rocker's own round geometry is no wheel
    mounts = {w.mount for role in ("steered", "caster", "module", "rocker") for w in found[role]}
    found = {role: [w for w in ws if w.joint not in mounts] for role, ws in found.items()}
    on_rocker = {w.joint for w in found["rocker"]}
    ignored = [(j, rocker_reason.get(j, why)) for j, why in ignored if j not in mounts and j not in on_rocker]
    rigid = rigid_links_in_root(urdf)
    welded = tuple(j.name for j in urdf.robot.joints if j.type == "fixed" and j.child in rigid
                   and _horizontal_cylinder(urdf.link_map[j.child], poses[j.child]))
    return WheelLayout(tuple(found["fixed"]), tuple(found["steered"]), tuple(found["caster"]), tuple(ignored),
                       names is not None, tuple(found["module"]), tuple(found["rocker"]), tuple(missing), welded)


def _horizontal_cylinder(link, pose: np.ndarray) -> bool:
    """The link's collision is a cylinder whose axis is horizontal in the root frame."""
    for c in link.collisions:
        if c.geometry.cylinder is not None:
            T = pose @ (np.eye(4) if c.origin is None else np.asarray(c.origin, dtype=float))
            if abs(T[2, 2]) <= AXIS_TOL:
                return True
    return False
