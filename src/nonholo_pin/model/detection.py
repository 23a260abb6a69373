"""Wheels, steered wheels and casters found from a URDF's geometry; no joint or link name is looked at. See
docs/model.md ("Wheels from geometry").
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import yourdfpy

from .urdf_params import link_poses, root_link

__all__ = ["DetectedWheel", "WheelLayout", "detect_wheels", "AXIS_TOL", "CENTRE_TOL", "GROUND_TOL"]

#: Largest |z| of a unit axis called horizontal, and smallest |z| of one called vertical is 1 - AXIS_TOL.
AXIS_TOL = 1e-6
#: Largest distance (m) between a steering axis and the wheel centre for a steered (not caster) wheel.
CENTRE_TOL = 1e-6
#: Largest spread (m) of the contact heights of wheels on one ground plane.
GROUND_TOL = 1e-4

_MOVABLE = ("revolute", "continuous")


@dataclass(frozen=True)
class DetectedWheel:
    """One wheel as the geometry shows it (root frame, zero configuration).

    Attributes
    ----------
    joint : str
        Its spin joint.
    role : {"fixed", "steered", "caster"}
    radius : float or None
        m (None when the geometry gives none and the caller supplies it).
    centre : ndarray, shape (3,)
        Joint origin, m.
    axis : ndarray, shape (3,)
        Unit spin axis.
    mount : str or None
        The steering (or caster swivel) joint it hangs on; None for a fixed wheel.
    mount_axis : ndarray or None
        Unit axis of ``mount``.
    why : str
        How the role was decided, in words.
    """

    joint: str
    role: str
    radius: float | None
    centre: np.ndarray
    axis: np.ndarray
    mount: str | None = None
    mount_axis: np.ndarray | None = None
    why: str = ""

    @property
    def contact_height(self) -> float:
        """z of the contact point (centre minus radius), m."""
        return float(self.centre[2] - (self.radius or 0.0))


@dataclass(frozen=True)
class WheelLayout:
    """What :func:`detect_wheels` found.

    Attributes
    ----------
    fixed, steered, casters : tuple of DetectedWheel
    ignored : tuple of (str, str)
        (joint, reason) for joints with wheel geometry that are not wheels here.
    named : bool
        The wheels were named by the caller (not searched for).
    """

    fixed: tuple[DetectedWheel, ...]
    steered: tuple[DetectedWheel, ...]
    casters: tuple[DetectedWheel, ...]
    ignored: tuple[tuple[str, str], ...] = field(default=())
    named: bool = False

    @property
    def rolling(self) -> tuple[DetectedWheel, ...]:
        """The wheels that give rolling constraints: fixed, then steered."""
        return self.fixed + self.steered

    def ground_spread(self) -> float:
        """Spread (m) of the contact heights of the rolling wheels and casters (0 for one wheel)."""
        z = [w.contact_height for w in self.rolling + self.casters if w.radius is not None]
        return float(max(z) - min(z)) if z else 0.0

    def describe(self) -> str:
        """One line per wheel: role, joint and why; then the ignored joints."""
        lines = []
        for w in self.fixed + self.steered + self.casters:
            lines.append(f"{w.role:<8} {w.joint}: {w.why}")
        for joint, reason in self.ignored:
            lines.append(f"ignored  {joint}: {reason}")
        return "\n".join(lines) if lines else "no wheel found"

    def found(self) -> str:
        """Short account: ``2 fixed (a, b), 1 steered (c), 0 casters``."""
        def part(ws, what):
            names = ", ".join(w.joint for w in ws)
            return f"{len(ws)} {what}" + (f" ({names})" if names else "")

        return ", ".join((part(self.fixed, "fixed"), part(self.steered, "steered"), part(self.casters, "casters")))


def _unit(a) -> np.ndarray:
    a = np.asarray(a, dtype=float)
    return a / np.linalg.norm(a)


def _wheel_geometry(link, axis_child: np.ndarray) -> tuple[float, str] | None:
    """(radius, what) of a cylinder about ``axis_child`` or a sphere, centred on that axis (link frame)."""
    for kind, shapes in (("collision", link.collisions), ("visual", link.visuals)):
        for s in shapes:
            g = s.geometry
            T = np.eye(4) if s.origin is None else np.asarray(s.origin, dtype=float)
            centre = T[:3, 3]
            off_axis = np.linalg.norm(centre - (centre @ axis_child) * axis_child)
            if off_axis > CENTRE_TOL:
                continue
            if g.cylinder is not None and abs(T[:3, 2] @ axis_child) > 0.999:
                return float(g.cylinder.radius), f"{kind} cylinder r = {g.cylinder.radius:g} m about the joint axis"
            if g.sphere is not None:
                return float(g.sphere.radius), f"{kind} sphere r = {g.sphere.radius:g} m on the joint axis"
    return None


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


def detect_wheels(
    urdf: yourdfpy.URDF,
    names: tuple[str, ...] | list[str] | None = None,
    radii: dict[str, float] | None = None,
    steering: tuple[str, ...] | list[str] | None = None,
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

    Returns
    -------
    WheelLayout
        The roles; a wheel whose mount cannot be classified is in ``ignored`` (searched) or raises
        (named).
    """
    from ..errors import WheelError

    radii = dict(radii or {})
    steering = set(steering or ())
    poses = link_poses(urdf)
    parent_of = _parent_joint_map(urdf)
    top = root_link(urdf)
    joints = urdf.joint_map
    if names is not None:
        for n in names:
            if n not in joints:
                raise WheelError(f"wheel joint {n!r} not found; the URDF's joints are: {', '.join(joints)}", joint=n)
    candidates = names if names is not None else [j.name for j in urdf.robot.joints if j.type in _MOVABLE]
    fixed, steered, casters, ignored = [], [], [], []
    for name in candidates:
        j = joints[name]
        if j.type not in _MOVABLE:
            raise WheelError(
                f"wheel joint {name!r} is {j.type}, not a single revolute joint; a wheel spins about one axis: "
                "name the wheel's revolute or continuous joint.", joint=name)
        axis_child = _unit(j.axis if j.axis is not None else (1.0, 0.0, 0.0))
        geom = _wheel_geometry(urdf.link_map[j.child], axis_child)
        if name in radii:
            radius, what = float(radii[name]), f"radius {radii[name]:g} m given"
        elif geom is not None:
            radius, what = geom
        elif names is not None:
            radius, what = None, "no wheel geometry (radius to be given)"
        else:
            continue  # not wheel-like: an arm or head joint
        pose = poses[j.child]
        axis = pose[:3, :3] @ axis_child
        centre = pose[:3, 3].copy()
        if abs(axis[2]) > AXIS_TOL:
            reason = f"spin axis {np.round(axis, 4).tolist()} is not horizontal (z component {axis[2]:.3g})"
            if names is not None:
                raise WheelError(
                    f"wheel joint {name!r}: {reason} (root frame, zero configuration); a wheel rolling on the "
                    "ground plane needs a horizontal axis: check the joint's <axis> and the rpy of its <origin>.",
                    joint=name)
            ignored.append((name, reason))
            continue
        mount = _first_movable_above(j.parent, parent_of, top)
        if mount is None:
            fixed.append(DetectedWheel(name, "fixed", radius, centre, axis,
                                       why=f"{what}; horizontal axis; on the base"))
            continue
        m_axis = poses[mount.child][:3, :3] @ _unit(mount.axis if mount.axis is not None else (1.0, 0.0, 0.0))
        m_origin = poses[mount.child][:3, 3]
        on_base = _first_movable_above(mount.parent, parent_of, top) is None
        if mount.type not in _MOVABLE or abs(abs(m_axis[2]) - 1.0) > AXIS_TOL or not on_base:
            reason = (f"hangs on joint {mount.name!r} ({mount.type}, axis {np.round(m_axis, 4).tolist()}), which is "
                      "not a vertical swivel on the base")
            if names is not None and mount.name in steering:
                raise WheelError(f"wheel joint {name!r}: {reason}; a steering joint must be a revolute joint with "
                                 "a vertical axis, mounted on the base", joint=name)
            ignored.append((name, reason))
            continue
        miss = float(np.linalg.norm((centre - m_origin)[:2]))
        if miss <= CENTRE_TOL or mount.name in steering:
            steered.append(DetectedWheel(name, "steered", radius, centre, axis, mount.name, m_axis,
                                         why=f"{what}; below vertical joint {mount.name!r} whose axis passes "
                                         f"{miss:.3g} m from its centre"))
        else:
            casters.append(DetectedWheel(name, "caster", radius, centre, axis, mount.name, m_axis,
                                         why=f"{what}; below vertical swivel {mount.name!r} with {miss:.4g} m of "
                                         "trail: passive, no constraint"))
    mounts = {w.mount for w in steered + casters}
    ignored = [(j, why) for j, why in ignored if j not in mounts]  # a fork's own cylinder is no wheel
    return WheelLayout(tuple(fixed), tuple(steered), tuple(casters), tuple(ignored), named=names is not None)
