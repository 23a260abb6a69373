"""The two root-joint choices, planar (Lie group, body-frame velocity) and x-y-yaw (v = q'), and the map between
their coordinates: the only place that branches on the root. See docs/method.md ("Coordinates") and
docs/model.md ("Roots").
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from abc import ABC, abstractmethod

import numpy as np
import pinocchio as pin

from ..errors import OptionError, RobotLoadError

__all__ = [
    "ROOTS",
    "RootCoordinates",
    "PlanarRoot",
    "XYYawRoot",
    "root_coordinates",
    "build_model",
    "root_link_name",
    "planar_to_xyyaw",
    "xyyaw_to_planar",
]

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
    return root_coordinates(root).build_model(xml)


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


class RootCoordinates(ABC):
    """How the base's planar pose and velocity sit in the model's (q, v).

    The controller and the constraints work in body-frame base coordinates v_b = T(q)^T v, where J
    and R do not depend on the heading; these methods convert. Every method takes the model's own
    q (nq,) and v (nv,).
    """

    name: str
    #: RK4 stages need the Lie-group correction ``pin.dIntegrate`` (non-vector-space root).
    lie_group: bool
    #: The model's base velocity already is the body-frame one (T = I).
    body_frame_velocity: bool

    @abstractmethod
    def build_model(self, xml: str) -> tuple[pin.Model, str]:
        """(model, the URDF text it was built from)."""

    @abstractmethod
    def pose(self, q: np.ndarray) -> tuple[float, float, float, float, float]:
        """(x m, y m, th rad, cos th, sin th) of the root link frame."""

    def pose_floats(self, q) -> tuple[float, float, float, float, float]:
        """:meth:`pose` as plain floats (the hot paths); q (nq,) an array or a list of floats (``q.tolist()``)."""
        return tuple(float(p) for p in self.pose(np.asarray(q, dtype=float)))

    def base_tangent_rate(self, delta, v) -> tuple[float, float, float]:
        """Jr(delta)^-1 v on the root's three velocity coordinates (plain floats in and out): the rate of an
        RK4 stage's tangent offset delta (module docstring). Vector-space roots: v itself."""
        return v[0], v[1], v[2]

    @abstractmethod
    def set_pose(self, q: np.ndarray, x: float, y: float, th: float) -> None:
        """Write the root link's pose into q (in place)."""

    @abstractmethod
    def body_velocity(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """v_b = T(q)^T v (also maps generalized forces: f_b = T^T f)."""

    @abstractmethod
    def model_velocity(self, q: np.ndarray, v_b: np.ndarray) -> np.ndarray:
        """v = T(q) v_b."""

    @abstractmethod
    def model_acceleration(self, q: np.ndarray, v_b: np.ndarray, a_b: np.ndarray) -> np.ndarray:
        """v' = T a_b + T' v_b."""

    @abstractmethod
    def body_acceleration(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """a_b = d/dt v_b = T^T a + (d/dt T^T) v (the inverse of :meth:`model_acceleration`)."""

    @abstractmethod
    def jacobian(self, q: np.ndarray, J_b: np.ndarray) -> np.ndarray:
        """J = J_b T^T (model coordinates) from the body-frame J_b (m, nv)."""

    @abstractmethod
    def drift(self, q: np.ndarray, v: np.ndarray, J_b: np.ndarray, drift_b: np.ndarray) -> np.ndarray:
        """(d/dt J) v from J_b and the body-frame drift (d/dt J_b) v_b (m,)."""

    @abstractmethod
    def null_space(self, q: np.ndarray, R_b: np.ndarray) -> np.ndarray:
        """R = T R_b (model coordinates) from the body-frame R_b (nv, k)."""

    @abstractmethod
    def textbook_state(self, model: pin.Model, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) in textbook coordinates (x, y, th, joint angles), v = q'; ``model`` is the robot's own."""


class PlanarRoot(RootCoordinates):
    """``JointModelPlanar``: q = (x, y, cos th, sin th, ...), v already in the body frame (T = I)."""

    name = "planar"
    lie_group = True
    body_frame_velocity = True

    def build_model(self, xml):
        return pin.buildModelFromXML(xml, pin.JointModelPlanar(), "root_joint"), xml

    def pose(self, q):
        c, s = q[2], q[3]
        return q[0], q[1], math.atan2(s, c), c, s

    def pose_floats(self, q):
        x, y, c, s = q[:4].tolist() if isinstance(q, np.ndarray) else q[:4]
        return x, y, math.atan2(s, c), c, s

    def base_tangent_rate(self, delta, v):
        r1, r2, th = delta[0], delta[1], delta[2]
        vx, vy, w = v[0], v[1], v[2]
        t2 = th * th
        if abs(th) < 1e-2:  # an RK4 stage's angle: three terms are exact to round-off (next: theta^6 / 6e4)
            g = th / 6.0 * (1.0 - t2 / 20.0 * (1.0 - t2 / 42.0))
        elif abs(th) < 1.0:  # (theta - sin theta) cancels: its series, to theta^17 (Horner)
            g = th / 6.0 * (1.0 - t2 / 20.0 * (1.0 - t2 / 42.0 * (1.0 - t2 / 72.0 * (1.0 - t2 / 110.0 * (
                1.0 - t2 / 156.0 * (1.0 - t2 / 210.0 * (1.0 - t2 / 272.0 * (1.0 - t2 / 342.0))))))))
        else:
            g = (th - math.sin(th)) / t2
        ch, sh = math.cos(0.5 * th), math.sin(0.5 * th)
        if th == 0.0:
            b, scale = 0.5, 1.0
        else:  # (1 - cos theta) / theta^2 = (sin h / h)^2 / 2 has no cancellation
            scale = 0.5 * th / sh
            b = 0.5 / (scale * scale)
        ex, ey = vx - w * (g * r1 - b * r2), vy - w * (b * r1 + g * r2)
        return scale * (ch * ex - sh * ey), scale * (sh * ex + ch * ey), w

    def set_pose(self, q, x, y, th):
        q[0], q[1], q[2], q[3] = x, y, math.cos(th), math.sin(th)

    def body_velocity(self, q, v):
        return v

    def model_velocity(self, q, v_b):
        return v_b

    def model_acceleration(self, q, v_b, a_b):
        return a_b

    def body_acceleration(self, q, v, a):
        return a

    def jacobian(self, q, J_b):
        return J_b

    def drift(self, q, v, J_b, drift_b):
        return drift_b

    def null_space(self, q, R_b):
        return R_b

    def textbook_state(self, model, q, v):
        return planar_to_xyyaw(model, q, v)


class XYYawRoot(RootCoordinates):
    """Three joints PX -> PY -> RZ: q = (x, y, th, ...), v = q'; T = blockdiag(Rot(th), 1, I)."""

    name = "xyyaw"
    lie_group = False
    body_frame_velocity = False

    def build_model(self, xml):
        text = _textbook_xml(xml)
        return pin.buildModelFromXML(text), text

    def pose(self, q):
        th = q[2]
        return q[0], q[1], th, math.cos(th), math.sin(th)

    def pose_floats(self, q):
        x, y, th = q[:3].tolist() if isinstance(q, np.ndarray) else q[:3]
        return x, y, th, math.cos(th), math.sin(th)

    def set_pose(self, q, x, y, th):
        q[0], q[1], q[2] = x, y, th

    def body_velocity(self, q, v):
        vb = np.array(v, dtype=float)
        c, s = math.cos(q[2]), math.sin(q[2])
        vb[0], vb[1] = c * v[0] + s * v[1], -s * v[0] + c * v[1]
        return vb

    def model_velocity(self, q, v_b):
        v = np.array(v_b, dtype=float)
        c, s = math.cos(q[2]), math.sin(q[2])
        v[0], v[1] = c * v_b[0] - s * v_b[1], s * v_b[0] + c * v_b[1]
        return v

    def model_acceleration(self, q, v_b, a_b):
        a = self.model_velocity(q, a_b)
        c, s, w = math.cos(q[2]), math.sin(q[2]), v_b[2]
        a[0] += w * (-s * v_b[0] - c * v_b[1])
        a[1] += w * (c * v_b[0] - s * v_b[1])
        return a

    def body_acceleration(self, q, v, a):
        a_b = self.body_velocity(q, a)
        c, s, w = math.cos(q[2]), math.sin(q[2]), v[2]
        a_b[0] += w * (-s * v[0] + c * v[1])
        a_b[1] += w * (-c * v[0] - s * v[1])
        return a_b

    def jacobian(self, q, J_b):
        c, s = math.cos(q[2]), math.sin(q[2])
        J = J_b.copy()
        J[:, 0] = c * J_b[:, 0] - s * J_b[:, 1]
        J[:, 1] = s * J_b[:, 0] + c * J_b[:, 1]
        return J

    def drift(self, q, v, J_b, drift_b):
        # J = J_b T^T: (d/dt J) v = (d/dt J_b) v_b + J_b (d/dt T^T) v, and d/dt T^T rotates the base block.
        c, s, w = math.cos(q[2]), math.sin(q[2]), v[2]
        d0, d1 = w * (-s * v[0] + c * v[1]), w * (-c * v[0] - s * v[1])
        return J_b[:, 0] * d0 + J_b[:, 1] * d1 + drift_b

    def null_space(self, q, R_b):
        c, s = math.cos(q[2]), math.sin(q[2])
        R = R_b.copy()
        R[0] = c * R_b[0] - s * R_b[1]
        R[1] = s * R_b[0] + c * R_b[1]
        return R

    def textbook_state(self, model, q, v):
        return np.array(q, dtype=float), np.array(v, dtype=float)


_ROOT_CLASSES = {cls.name: cls for cls in (PlanarRoot, XYYawRoot)}


def root_coordinates(name: str) -> RootCoordinates:
    """The strategy for ``"planar"`` or ``"xyyaw"``."""
    try:
        return _ROOT_CLASSES[name]()
    except KeyError:
        raise OptionError(f"unknown root {name!r}; choose one of {ROOTS}", option="root", value=name,
                          known=ROOTS) from None
