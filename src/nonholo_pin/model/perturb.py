"""Model mismatch: the plant's URDF perturbed while the controller keeps the nominal model.

Two perturbations of the URDF text, nothing else touched (geometry, joints, limits, wheels stay):

- every link's mass and rotational inertia scaled by one factor S > 0 (a uniformly denser robot:
  the centre of mass of each link stays, so the whole robot's does too);
- the chassis's centre of mass moved by (dx, dy) m, given in the root link's frame (x forward,
  y left: the base frame the robot is described in), its inertia about the centre of mass kept.

The chassis is the root link when it carries mass; otherwise (tiago's massless ``base_footprint``)
the heaviest link welded to it through fixed joints (tiago's ``base_link``). The perturbed robot is
built with the nominal robot's root, wheel layout (wheels, radii, casters, steering: geometry the
perturbation does not change) and vehicle class, so its coordinates are the nominal ones and a
controller built on the nominal robot reads the plant's state unchanged.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np

from ..errors import RobotLoadError, SimulationError
from .urdf_params import link_poses, parse_urdf, rigid_links_in_root, root_link

__all__ = ["check_mass_scale", "check_com_shift", "find_chassis_link", "perturbed_urdf", "payload_urdf",
           "perturbed_robot"]

_INERTIA = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")


def check_mass_scale(mass_scale: float) -> float:
    """The mass scale as a float; refuses a non-finite value or one <= 0 (SimulationError)."""
    try:
        s = float(mass_scale)
    except (TypeError, ValueError):
        raise SimulationError(f"plant mass scale must be a number, got {mass_scale!r}", option="plant_mass_scale",
                              value=mass_scale) from None
    if not (math.isfinite(s) and s > 0):
        raise SimulationError(f"plant mass scale must be a positive number (1 = nominal, 1.2 = 20 % heavier), got {s}",
                              option="plant_mass_scale", value=s)
    return s


def check_com_shift(com_shift) -> tuple[float, float]:
    """(dx, dy) m as floats; refuses anything but two finite numbers (SimulationError)."""
    try:
        d = tuple(float(c) for c in com_shift)
    except (TypeError, ValueError):
        raise SimulationError(f"plant COM shift must be two numbers DX,DY in m, got {com_shift!r}",
                              option="plant_com_shift", value=com_shift) from None
    if len(d) != 2 or not all(math.isfinite(c) for c in d):
        raise SimulationError(f"plant COM shift must be two finite numbers DX,DY in m, got {com_shift!r}",
                              option="plant_com_shift", value=com_shift)
    return d


def _mass(link: ET.Element) -> float:
    m = link.find("inertial/mass")
    return 0.0 if m is None else float(m.get("value", "0"))


def find_chassis_link(xml: str) -> str:
    """The link whose centre of mass a COM shift moves: the root link if it has mass, else the heaviest
    link welded to it (module docstring).

    Raises
    ------
    RobotLoadError
        No link welded to the root carries mass.
    """
    urdf = parse_urdf(xml)
    top = root_link(urdf)
    links = {link.get("name"): link for link in ET.fromstring(xml.encode("utf-8")).findall("link")}
    if _mass(links[top]) > 0:
        return top
    welded = sorted(rigid_links_in_root(urdf), key=lambda n: (-_mass(links[n]), n))
    if not welded or _mass(links[welded[0]]) <= 0:
        raise RobotLoadError(f"no link welded to the root link {top!r} carries mass: there is no chassis whose centre "
                             "of mass could be moved", link=top)
    return welded[0]


def perturbed_urdf(xml: str, mass_scale: float = 1.0, com_shift=(0.0, 0.0),
                   chassis_link: str | None = None) -> str:
    """URDF text with every mass and inertia times ``mass_scale`` and the chassis's COM moved by ``com_shift``.

    Parameters
    ----------
    xml : str
        URDF text.
    mass_scale : float
        S > 0: every ``<mass value>`` and the six ``<inertia>`` entries of every link times S.
    com_shift : (float, float)
        (dx, dy) m in the root link's frame, added to the chassis's ``<inertial><origin xyz>``.
    chassis_link : str, optional
        The link to move; default :func:`find_chassis_link`.

    Raises
    ------
    SimulationError
        A scale <= 0 or a shift that is not two finite numbers.
    RobotLoadError
        The chassis link has no ``<inertial>`` (nothing to move), or the named link does not exist.
    """
    s = check_mass_scale(mass_scale)
    dx, dy = check_com_shift(com_shift)
    tree = ET.fromstring(xml.encode("utf-8"))
    for inertial in tree.iter("inertial"):
        m = inertial.find("mass")
        if m is not None:
            m.set("value", repr(float(m.get("value", "0")) * s))
        inertia = inertial.find("inertia")
        if inertia is not None:
            for key in _INERTIA:
                if inertia.get(key) is not None:
                    inertia.set(key, repr(float(inertia.get(key)) * s))
    if dx or dy:
        name = chassis_link or find_chassis_link(xml)
        link = next((lk for lk in tree.findall("link") if lk.get("name") == name), None)
        if link is None:
            raise RobotLoadError(f"chassis link {name!r} not found in the URDF", link=name)
        inertial = link.find("inertial")
        if inertial is None:
            raise RobotLoadError(f"chassis link {name!r} has no <inertial>: there is no centre of mass to move",
                                 link=name)
        rot = link_poses(parse_urdf(xml))[name][:3, :3]
        shift = rot.T @ np.array([dx, dy, 0.0])  # root-frame shift in the chassis link's axes
        origin = inertial.find("origin")
        if origin is None:
            origin = ET.SubElement(inertial, "origin", xyz="0 0 0", rpy="0 0 0")
        xyz = np.array([float(c) for c in origin.get("xyz", "0 0 0").split()]) + shift
        origin.set("xyz", " ".join(repr(float(c)) for c in xyz))
    return ET.tostring(tree, encoding="unicode")


def payload_urdf(xml: str, link: str, mass: float, xyz=(0.0, 0.0, 0.0)) -> str:
    """The URDF with a point mass ``mass`` kg at ``xyz`` (m, in ``link``'s frame) fixed to ``link``.

    A new link ``payload_<link>`` with only an ``<inertial>`` (a 1e-9 kg m^2 isotropic inertia about its centre keeps
    it physical) on a fixed joint: the URDF parser merges it into the body of the joint that carries ``link``.

    Raises
    ------
    SimulationError
        No link ``link`` (``.option`` "plant_payload"; the message lists the links).
    """
    tree = ET.fromstring(xml.encode("utf-8"))
    names = [lk.get("name") for lk in tree.findall("link")]
    if link not in names:
        raise SimulationError(f"plant payload: no link {link!r} in the URDF; its links: {', '.join(names)}",
                              option="plant_payload", value=link)
    name = f"payload_{link}"
    while name in names:
        name += "_"
    lk = ET.SubElement(tree, "link", name=name)
    inertial = ET.SubElement(lk, "inertial")
    ET.SubElement(inertial, "origin", xyz="0 0 0", rpy="0 0 0")
    ET.SubElement(inertial, "mass", value=repr(float(mass)))
    ET.SubElement(inertial, "inertia", ixx="1e-9", ixy="0", ixz="0", iyy="1e-9", iyz="0", izz="1e-9")
    joint = ET.SubElement(tree, "joint", name=f"{name}_joint", type="fixed")
    ET.SubElement(joint, "parent", link=link)
    ET.SubElement(joint, "child", link=name)
    ET.SubElement(joint, "origin", xyz=" ".join(repr(float(c)) for c in xyz), rpy="0 0 0")
    return ET.tostring(tree, encoding="unicode")


def perturbed_robot(robot, mass_scale: float = 1.0, com_shift=(0.0, 0.0), payload=None):
    """The robot with its URDF perturbed (:func:`perturbed_urdf`, then :func:`payload_urdf` for ``payload`` =
    (link, kg, (x, y, z))); ``robot`` itself when nominal.

    Same root, wheel layout and vehicle class as ``robot``, so (q, v) mean the same in both models.

    Raises
    ------
    SimulationError, RobotLoadError
        As :func:`perturbed_urdf` and :func:`payload_urdf`.
    """
    from .robot import Robot

    s = check_mass_scale(mass_scale)
    d = check_com_shift(com_shift)
    if s == 1.0 and d == (0.0, 0.0) and payload is None:
        return robot
    xml = robot.source.xml if s == 1.0 and d == (0.0, 0.0) else perturbed_urdf(robot.source.xml, s, d)
    if payload is not None:
        xml = payload_urdf(xml, payload[0], payload[1], payload[2])
    source = robot.source.with_xml(xml)
    return Robot(source, robot.root, robot.layout, type(robot.vehicle), parse_urdf(xml, str(robot.source.path)),
                 snapped=robot.snapped, moved=robot.moved_wheel_frames, supports=robot.extra_supports,
                 passive=robot.passive_joints)
