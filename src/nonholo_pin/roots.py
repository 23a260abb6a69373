"""The two root-joint choices and the map between their coordinates.

``"planar"``
    One ``JointModelPlanar``: q = (x, y, cos th, sin th, joints...), nq = nv + 1 + (continuous
    joints), and v = (vx, vy, omega, joint rates...) with (vx, vy) the base origin's velocity in the
    BODY frame. Continuous URDF joints stay Pinocchio's unbounded revolute (cos, sin) pairs.
``"xyyaw"``
    Textbook coordinates q = (x, y, th, joint angles...) with v = q'. The root is three one-DoF
    joints PX -> PY -> RZ (added to the URDF text as massless links and joints rather than by
    ``model.addJoint``, so that the geometry models for the replay build from the very same text;
    never as a ``JointModelComposite``, whose Coriolis matrix is wrong in pin 4.1), and continuous
    joints become plain revolute joints so that every coordinate is an angle or a length.

Mapping (both models list the same joints after the root, in the same order):

    q_xyyaw = (x, y, atan2(s, c), [atan2(s_j, c_j) for continuous j, q_j otherwise])
    v_xyyaw = (Rot(th) (vx, vy), omega, joint rates)      i.e.  v_xyyaw = T(th) v_planar

with Rot(th) the planar rotation; T is block-diagonal (Rot(th), 1, I).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin

from .errors import RobotLoadError

__all__ = ["ROOTS", "build_model", "root_link_name", "planar_to_xyyaw", "xyyaw_to_planar"]

ROOTS = ("planar", "xyyaw")
_BIG = "1e9"
_ROOT_JOINTS = ("root_x", "root_y", "root_yaw")


def root_link_name(xml_root: ET.Element) -> str:
    """Name of the URDF's root link (the one link that is no joint's child)."""
    links = [link.get("name") for link in xml_root.findall("link")]
    children = {j.find("child").get("link") for j in xml_root.findall("joint") if j.find("child") is not None}
    roots = [n for n in links if n not in children]
    if len(roots) != 1:
        raise RobotLoadError(f"the URDF must have exactly one root link, found {roots}")
    return roots[0]


def _textbook_xml(xml: str) -> str:
    """URDF text with the x-y-yaw root chain added and continuous joints made revolute."""
    root = ET.fromstring(xml.encode("utf-8"))
    top = root_link_name(root)
    for j in root.findall("joint"):
        if j.get("type") == "continuous":
            j.set("type", "revolute")
            lim = j.find("limit")
            if lim is None:
                lim = ET.SubElement(j, "limit", effort=_BIG, velocity=_BIG)
            lim.set("lower", "-" + _BIG)
            lim.set("upper", _BIG)
    chain = ["nonholo_world", "nonholo_x", "nonholo_y", top]
    for name in chain[:-1]:
        ET.SubElement(root, "link", name=name)
    for jname, jtype, axis, parent, child in zip(
        _ROOT_JOINTS, ("prismatic", "prismatic", "revolute"), ("1 0 0", "0 1 0", "0 0 1"), chain[:-1], chain[1:]
    ):
        j = ET.SubElement(root, "joint", name=jname, type=jtype)
        ET.SubElement(j, "parent", link=parent)
        ET.SubElement(j, "child", link=child)
        ET.SubElement(j, "axis", xyz=axis)
        ET.SubElement(j, "limit", lower="-" + _BIG, upper=_BIG, effort=_BIG, velocity=_BIG)
    return ET.tostring(root, encoding="unicode")


def build_model(xml: str, root: str) -> tuple[pin.Model, str]:
    """Pinocchio model of a URDF with the given root choice.

    Returns
    -------
    model : pinocchio.Model
    xml : str
        The URDF text the model was built from (the textbook variant for ``"xyyaw"``); geometry
        models must be built from the same text.
    """
    if root == "planar":
        return pin.buildModelFromXML(xml, pin.JointModelPlanar(), "root_joint"), xml
    if root == "xyyaw":
        text = _textbook_xml(xml)
        return pin.buildModelFromXML(text), text
    raise RobotLoadError(f"unknown root {root!r}; choose one of {ROOTS}")


def _continuous_layout(model_planar: pin.Model) -> list[tuple[int, int, bool]]:
    """Per joint after the root: (idx_q, nq, is an unbounded (cos, sin) joint)."""
    out = []
    for j in range(2, model_planar.njoints):
        jm = model_planar.joints[j]
        out.append((jm.idx_q, jm.nq, jm.nq == 2 and jm.nv == 1))
    return out


def planar_to_xyyaw(model_planar: pin.Model, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Map a planar-root state (q, v) to textbook coordinates (q_xyyaw, v_xyyaw = q_xyyaw')."""
    th = np.arctan2(q[3], q[2])
    c, s = np.cos(th), np.sin(th)
    qt = [q[0], q[1], th]
    for iq, nq, unbounded in _continuous_layout(model_planar):
        qt.extend([np.arctan2(q[iq + 1], q[iq])] if unbounded else q[iq : iq + nq])
    vt = np.concatenate(([c * v[0] - s * v[1], s * v[0] + c * v[1]], v[2:]))
    return np.asarray(qt, dtype=float), vt


def xyyaw_to_planar(model_planar: pin.Model, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of :func:`planar_to_xyyaw`."""
    th = q[2]
    c, s = np.cos(th), np.sin(th)
    qp = [q[0], q[1], c, s]
    k = 3
    for _, nq, unbounded in _continuous_layout(model_planar):
        if unbounded:
            qp.extend([np.cos(q[k]), np.sin(q[k])])
            k += 1
        else:
            qp.extend(q[k : k + nq])
            k += nq
    vp = np.concatenate(([c * v[0] + s * v[1], -s * v[0] + c * v[1]], v[2:]))
    return np.asarray(qp, dtype=float), vp
