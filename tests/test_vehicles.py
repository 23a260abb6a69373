"""One generic checker over every vehicle implementation and many re-described URDFs.

A URDF variant generator (below) re-describes the shipped car and differential drive without changing
the physical robot, or changes it on purpose: steering axes pointing down, spin axes flipped, wheel
frames yawed and rolled, steering frames rolled by pi, a ``base_footprint`` root above the ground,
forks of non-zero height, casters, and combinations. :func:`check_vehicle` is applied to every variant
with both root choices and loads it with NO wheels / steering / vehicle arguments.

Every expected number is computed here from the URDF text (xml.etree and a small forward kinematics
written in this file), never from the library: the vehicle class, the wheelbase, the sign of the
steering joint (+1 for a +z axis in the root frame, -1 for -z), the wheel centres, axes and radii,
and from those the closed-form tricycle / differential-drive kinematics that R(q) must reproduce.
"""

from __future__ import annotations

import math
import re
import subprocess
import sys
import xml.etree.ElementTree as ET
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

import nonholo_pin as nh

URDF_DIR = Path(__file__).parents[1] / "urdf"
CAR_URDF = URDF_DIR / "carlike.urdf"
DIFF_URDF = URDF_DIR / "diffdrive.urdf"
ROOTS = ("planar", "xyyaw")
N_CONFIGS = 50
TOL = 1e-12
REAR = ("wheel_left_joint", "wheel_right_joint")
FRONT = "front_wheel_joint"
STEER = "steering_joint"
PI = math.pi


# ============================================================================ rotations (own code)
def rot_x(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1.0, 0], [-s, 0, c]])


def rot_z(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def rpy_matrix(rpy):
    """URDF convention: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = rpy
    return rot_z(y) @ rot_y(p) @ rot_x(r)


def matrix_rpy(R):
    """Inverse of :func:`rpy_matrix` (checked by a round trip)."""
    p = math.asin(max(-1.0, min(1.0, -R[2, 0])))
    if abs(abs(R[2, 0]) - 1.0) < 1e-12:  # gimbal lock: put everything into yaw
        r, y = 0.0, math.atan2(-R[0, 1], R[1, 1])
    else:
        r, y = math.atan2(R[2, 1], R[2, 2]), math.atan2(R[1, 0], R[0, 0])
    assert np.abs(rpy_matrix((r, p, y)) - R).max() < 1e-12
    return r, p, y


def fmt(v) -> str:
    return " ".join(repr(float(x)) for x in v)


def z_to(a_local) -> np.ndarray:
    """A rotation taking the link's z axis onto the coordinate axis ``a_local`` (a cylinder about it)."""
    a = np.asarray(a_local, dtype=float)
    for R in (np.eye(3), rot_x(PI), rot_y(PI / 2), rot_y(-PI / 2), rot_x(-PI / 2), rot_x(PI / 2)):
        if np.abs(R[:, 2] - a).max() < 1e-12:
            return R
    raise AssertionError(f"not a coordinate axis: {a_local}")


# ============================================================================ wheel descriptions
# A wheel style is (R_b, a_local): the joint frame's rotation in the BASE frame and the spin axis in
# the joint frame. The generator converts R_b to the joint's rpy below whatever parent frame it has.
Z, X, Y = np.array([0.0, 0, 1]), np.array([1.0, 0, 0]), np.array([0.0, 1, 0])
STYLES = {
    # the shipped descriptions: +y for the left wheel, -y for the right
    "ship+y": (rot_x(-PI / 2), Z),
    "ship-y": (rot_x(PI / 2), Z),
    # spin axis flipped: <axis xyz="0 0 -1"/> with the shipped rpy
    "flip-y": (rot_x(-PI / 2), -Z),
    "flip+y": (rot_x(PI / 2), -Z),
    # frame yawed by pi (rpy 0 0 pi), axis moved to local y to stay horizontal
    "yawpi-y": (rot_z(PI), Y),
    "yawpi+y": (rot_z(PI), -Y),
    # the shipped roll composed with a yaw of pi
    "yawpi_roll-y": (rot_z(PI) @ rot_x(-PI / 2), Z),
    "yawpi_roll+y": (rot_z(PI) @ rot_x(PI / 2), Z),
    # rolled about the spin axis itself, and other frames whose spin axis stays horizontal
    "axleroll+y": (rot_x(-PI / 2) @ rot_z(0.7), Z),
    "axisx+y": (rot_z(PI / 2) @ rot_x(1.1), X),
    "axisx-y": (rot_z(-PI / 2) @ rot_x(-0.3), X),
    "pitch+y": (rot_y(1.3), Y),
    "pitch-y": (rot_y(-2.0), -Y),
}


def _origin(el: ET.Element, create: bool = True) -> ET.Element | None:
    o = el.find("origin")
    if o is None and create:
        o = ET.Element("origin", xyz="0 0 0", rpy="0 0 0")
        el.insert(0, o)
    return o


def _vec(text, default=(0.0, 0.0, 0.0)):
    return np.array([float(t) for t in text.split()]) if text else np.array(default, dtype=float)


def _joint(tree, name) -> ET.Element:
    return next(j for j in tree.findall("joint") if j.get("name") == name)


def _link(tree, name) -> ET.Element:
    return next(link for link in tree.findall("link") if link.get("name") == name)


def _set_wheel(tree, joint: str, style: str, R_parent: np.ndarray, xyz=None):
    """Re-describe a wheel: joint rpy and axis from ``style``, the link's shapes turned onto the axis."""
    R_b, a_local = STYLES[style]
    assert abs((R_b @ a_local)[2]) < 1e-12  # the style keeps the wheel horizontal
    j = _joint(tree, joint)
    o = _origin(j)
    o.set("rpy", fmt(matrix_rpy(R_parent.T @ R_b)))
    if xyz is not None:
        o.set("xyz", fmt(xyz))
    j.find("axis").set("xyz", fmt(a_local))
    Rc = z_to(a_local)  # the shipped cylinder and inertia are about the link's z axis
    link = _link(tree, j.find("child").get("link"))
    for tag in ("inertial", "visual", "collision"):
        for el in link.findall(tag):
            _origin(el).set("rpy", fmt(matrix_rpy(Rc)))


def _add_footprint(tree, xyz, rpy):
    top = "base_link"
    tree.insert(0, ET.Element("link", name="base_footprint"))
    j = ET.SubElement(tree, "joint", name="base_footprint_joint", type="fixed")
    ET.SubElement(j, "parent", link="base_footprint")
    ET.SubElement(j, "child", link=top)
    ET.SubElement(j, "origin", xyz=fmt(xyz), rpy=fmt(rpy))


def _inertial(parent: ET.Element, mass: float, ixx: float):
    inertial = ET.SubElement(parent, "inertial")
    ET.SubElement(inertial, "mass", value=repr(mass))
    ET.SubElement(inertial, "inertia", ixx=repr(ixx), ixy="0", ixz="0", iyy=repr(ixx), iyz="0", izz=repr(ixx))


def _add_caster(tree, at=(-0.20, 0.0, -0.02), trail=0.05, radius=0.05, ground_z=-0.10):
    """A swivel (continuous, axis +z) on base_link with a wheel ``trail`` m behind its axis."""
    swivel = ET.SubElement(tree, "link", name="caster_swivel_link")
    _inertial(swivel, 0.1, 1e-5)
    vis = ET.SubElement(swivel, "visual")
    ET.SubElement(ET.SubElement(vis, "geometry"), "box", size="0.04 0.02 0.02")
    wheel = ET.SubElement(tree, "link", name="caster_wheel_link")
    _inertial(wheel, 0.2, 1e-4)
    for tag in ("visual", "collision"):
        el = ET.SubElement(wheel, tag)
        ET.SubElement(ET.SubElement(el, "geometry"), "cylinder", radius=repr(radius), length="0.02")
    j = ET.SubElement(tree, "joint", name="caster_swivel_joint", type="continuous")
    ET.SubElement(j, "parent", link="base_link")
    ET.SubElement(j, "child", link="caster_swivel_link")
    ET.SubElement(j, "origin", xyz=fmt(at), rpy="0 0 0")
    ET.SubElement(j, "axis", xyz="0 0 1")
    centre_z = ground_z + radius - at[2]
    j = ET.SubElement(tree, "joint", name="caster_wheel_joint", type="continuous")
    ET.SubElement(j, "parent", link="caster_swivel_link")
    ET.SubElement(j, "child", link="caster_wheel_link")
    ET.SubElement(j, "origin", xyz=fmt((-trail, 0.0, centre_z)), rpy=fmt((-PI / 2, 0.0, 0.0)))
    ET.SubElement(j, "axis", xyz="0 0 1")


def _remove_ball_caster(tree):
    tree.remove(_joint(tree, "caster_joint"))
    tree.remove(_link(tree, "caster_link"))


@dataclass(frozen=True)
class Variant:
    """One generated robot description: ``kind`` is the vehicle class it physically is."""

    name: str
    kind: str  # "carlike" or "diffdrive"
    options: dict = field(default_factory=dict)

    def text(self) -> str:
        return car_urdf(**self.options) if self.kind == "carlike" else diffdrive_urdf(**self.options)

    def write(self, directory: Path) -> Path:
        path = directory / f"{self.kind}_{self.name}.urdf"
        path.write_text(self.text())
        return path


def car_urdf(*, left="ship+y", right="ship-y", front="ship+y", steer_axis=1.0, steer_rpy=(0.0, 0.0, 0.0),
             fork_height=0.0, limits=(-1.0, 1.0), footprint=None, caster=False) -> str:
    """The shipped car (urdf/carlike.urdf) re-described.

    The physical front wheel stays at (0.5, 0, 0) in base_link whatever the steering frame: the steering
    joint sits ``fork_height`` above it, with rpy ``steer_rpy`` and <axis> (0, 0, ``steer_axis``).
    ``footprint``: (xyz, rpy) of base_link below a new root link base_footprint.
    """
    tree = ET.fromstring(CAR_URDF.read_text())
    _set_wheel(tree, "wheel_left_joint", left, np.eye(3))
    _set_wheel(tree, "wheel_right_joint", right, np.eye(3))
    st = _joint(tree, STEER)
    R_s = rpy_matrix(steer_rpy)
    st.find("origin").set("xyz", fmt((0.5, 0.0, fork_height)))
    st.find("origin").set("rpy", fmt(steer_rpy))
    st.find("axis").set("xyz", fmt((0.0, 0.0, steer_axis)))
    st.find("limit").set("lower", repr(float(limits[0])))
    st.find("limit").set("upper", repr(float(limits[1])))
    _set_wheel(tree, FRONT, front, R_s, xyz=R_s.T @ np.array([0.0, 0.0, -fork_height]))
    if caster:
        _add_caster(tree)
    if footprint is not None:
        _add_footprint(tree, *footprint)
    return ET.tostring(tree, encoding="unicode")


def diffdrive_urdf(*, left="ship+y", right="ship-y", footprint=None, caster=False) -> str:
    """The shipped differential drive (urdf/diffdrive.urdf) re-described; ``caster`` replaces its ball
    caster by a swivel caster with 0.05 m of trail."""
    tree = ET.fromstring(DIFF_URDF.read_text())
    _set_wheel(tree, "wheel_left_joint", left, np.eye(3))
    _set_wheel(tree, "wheel_right_joint", right, np.eye(3))
    if caster:
        _remove_ball_caster(tree)
        _add_caster(tree)
    if footprint is not None:
        _add_footprint(tree, *footprint)
    return ET.tostring(tree, encoding="unicode")


FOOT = ((0.0, 0.0, 0.1), (0.0, 0.0, 0.0))  # base_link 0.1 m (one wheel radius) above base_footprint
FOOT_OFFSET_YAWED = ((0.25, 0.05, 0.1), (0.0, 0.0, PI))  # root mid-chassis, base_link turned round
FOOT_SIDEWAYS = ((0.1, -0.2, 0.1), (0.0, 0.0, PI / 2))  # the axle lies along the root's x axis

CAR_VARIANTS = [
    Variant("shipped", "carlike"),
    Variant("steer_axis_down", "carlike", dict(steer_axis=-1.0)),
    Variant("spin_flipped", "carlike", dict(left="flip-y", right="flip+y", front="flip-y")),
    Variant("wheels_yaw_pi", "carlike", dict(left="yawpi+y", right="yawpi-y", front="yawpi_roll-y")),
    Variant("wheels_rolled", "carlike", dict(left="axleroll+y", right="axisx-y", front="pitch+y")),
    Variant("wheels_rolled_2", "carlike", dict(left="pitch+y", right="pitch-y", front="axisx-y")),
    Variant("steer_frame_rolled_pi", "carlike", dict(steer_rpy=(PI, 0.0, 0.0))),
    Variant("steer_frame_rolled_pi_axis_down", "carlike", dict(steer_rpy=(PI, 0.0, 0.0), steer_axis=-1.0)),
    Variant("steer_frame_yawed", "carlike", dict(steer_rpy=(0.0, 0.0, 0.4))),
    Variant("fork_height", "carlike", dict(fork_height=0.08, steer_rpy=(PI, 0.0, 0.0))),
    Variant("footprint_root", "carlike", dict(footprint=FOOT)),
    Variant("combo_footprint_axis_down_flipped", "carlike",
            dict(footprint=FOOT, steer_axis=-1.0, left="flip-y", right="flip+y", front="flip-y",
                 fork_height=0.08, limits=(-0.7, 0.9))),
    Variant("combo_offset_yawed_root", "carlike",
            dict(footprint=FOOT_OFFSET_YAWED, steer_rpy=(PI, 0.0, 0.4), left="axisx+y", right="yawpi_roll+y",
                 front="pitch-y", limits=(-0.9, 0.6))),
    Variant("combo_caster", "carlike", dict(footprint=FOOT, steer_axis=-1.0, caster=True)),
    Variant("combo_sideways_root", "carlike", dict(footprint=FOOT_SIDEWAYS, steer_axis=-1.0, front="axisx-y")),
]
DIFF_VARIANTS = [
    Variant("shipped", "diffdrive"),
    Variant("spin_flipped", "diffdrive", dict(left="flip-y", right="flip+y")),
    Variant("wheels_yaw_pi", "diffdrive", dict(left="yawpi-y", right="yawpi_roll+y")),
    Variant("wheels_rolled", "diffdrive", dict(left="axleroll+y", right="axisx-y")),
    Variant("footprint_root", "diffdrive", dict(footprint=FOOT)),
    Variant("combo_offset_yawed_root", "diffdrive", dict(footprint=FOOT_OFFSET_YAWED, left="pitch-y", right="flip+y")),
    Variant("caster", "diffdrive", dict(caster=True)),
    Variant("combo_caster_footprint", "diffdrive", dict(caster=True, footprint=FOOT, left="axisx+y", right="pitch-y")),
    Variant("combo_sideways_root", "diffdrive", dict(footprint=FOOT_SIDEWAYS, right="flip+y")),
]
ALL_VARIANTS = CAR_VARIANTS + DIFF_VARIANTS


# ============================================================================ geometry from the text
@dataclass(frozen=True)
class JointInfo:
    name: str
    type: str
    parent: str
    child: str
    origin: np.ndarray  # 4x4, child joint frame in parent link frame
    axis: np.ndarray  # unit, joint frame
    lower: float | None
    upper: float | None


@dataclass
class Geometry:
    """What the URDF text says, in the root link's frame at the zero configuration."""

    root: str
    joints: dict[str, JointInfo]
    link_pose: dict[str, np.ndarray]
    xml: ET.Element

    def frame(self, joint: str) -> np.ndarray:
        j = self.joints[joint]
        return self.link_pose[j.parent] @ j.origin

    def centre(self, joint: str) -> np.ndarray:
        return self.frame(joint)[:3, 3]

    def axis(self, joint: str) -> np.ndarray:
        return self.frame(joint)[:3, :3] @ self.joints[joint].axis

    def radius(self, joint: str) -> float:
        """The wheel link's collision cylinder (or sphere) radius, read from the text."""
        link = _link(self.xml, self.joints[joint].child)
        for tag in ("collision", "visual"):
            for el in link.findall(tag):
                for shape in ("cylinder", "sphere"):
                    g = el.find(f"geometry/{shape}")
                    if g is not None:
                        return float(g.get("radius"))
        raise AssertionError(f"no wheel geometry on {joint}")

    def steering_sign(self, joint: str = STEER) -> float:
        """+1 when the steering axis is +z in the root frame, -1 for -z."""
        a = self.axis(joint)
        assert abs(abs(a[2]) - 1.0) < 1e-9, a
        return float(np.sign(a[2]))


def geometry(text: str) -> Geometry:
    tree = ET.fromstring(text)
    joints = {}
    for j in tree.findall("joint"):
        o = j.find("origin")
        T = np.eye(4)
        if o is not None:
            T[:3, :3] = rpy_matrix(_vec(o.get("rpy")))
            T[:3, 3] = _vec(o.get("xyz"))
        ax = j.find("axis")
        a = _vec(ax.get("xyz")) if ax is not None else np.array([1.0, 0, 0])
        a = a if np.linalg.norm(a) > 0 else np.array([1.0, 0, 0])  # fixed joints may say "0 0 0"
        lim = j.find("limit")
        lo = float(lim.get("lower")) if lim is not None and lim.get("lower") is not None else None
        hi = float(lim.get("upper")) if lim is not None and lim.get("upper") is not None else None
        joints[j.get("name")] = JointInfo(j.get("name"), j.get("type"), j.find("parent").get("link"),
                                          j.find("child").get("link"), T, a / np.linalg.norm(a), lo, hi)
    children = {j.child for j in joints.values()}
    (root,) = [link.get("name") for link in tree.findall("link") if link.get("name") not in children]
    pose = {root: np.eye(4)}
    todo = [root]
    while todo:
        parent = todo.pop()
        for j in joints.values():
            if j.parent == parent:
                pose[j.child] = pose[parent] @ j.origin
                todo.append(j.child)
    return Geometry(root, joints, pose, tree)


def expected_kinematics(geo: Geometry, kind: str):
    """Vehicle frame and geometry from the text: (axle midpoint m (2,), forward f (2,), wheelbase L)."""
    cl, cr = geo.centre(REAR[0])[:2], geo.centre(REAR[1])[:2]
    mid = 0.5 * (cl + cr)
    lat = (cl - cr) / np.linalg.norm(cl - cr)
    f = np.array([lat[1], -lat[0]])
    if kind == "carlike":
        d = geo.centre(FRONT)[:2] - mid
        assert abs(d @ lat) < 1e-12
        f = f if f @ d > 0 else -f
        return mid, f, float(d @ f)
    f = f if f[0] > 1e-9 or (abs(f[0]) <= 1e-9 and f[1] > 0) else -f  # the side of root +x
    return mid, f, None


def closed_form_rates(geo: Geometry, kind: str, th: float, phi: float, nu: np.ndarray) -> dict:
    """Textbook velocities (x', y', th' of the root, and every wheel / steering joint's rate).

    Vehicle frame at the rear-axle midpoint m, heading th + atan2(f); car: th' = v tan(phi) / L,
    diffdrive: th' = omega. The midpoint moves along the heading at v; the root origin at
    p' - th' Rot(th) (e_z x m). A wheel (centre c, unit horizontal axis a, radius r) with centre
    velocity v_c (root frame) spins at v_c . (a x e_z) / r (rolling: v_c + spin a x (-r e_z) = 0);
    the steered wheel's axis is turned by the physical angle phi about +z; the steering joint's
    rate is sign * phi'.
    """
    mid, f, L = expected_kinematics(geo, kind)
    v = nu[0]
    omega = v * math.tan(phi) / L if kind == "carlike" else nu[1]
    c, s = math.cos(th), math.sin(th)
    Rot = np.array([[c, -s], [s, c]])
    p_dot = v * (Rot @ f)
    b_dot = p_dot - omega * (Rot @ np.array([-mid[1], mid[0]]))
    v_body = Rot.T @ b_dot
    out = {"x": b_dot[0], "y": b_dot[1], "th": omega}
    wheels = REAR + ((FRONT,) if kind == "carlike" else ())
    for w in wheels:
        cw = geo.centre(w)
        a = geo.axis(w)
        if w == FRONT:
            a = rot_z(phi) @ a
        v_c = v_body + omega * np.array([-cw[1], cw[0]])
        out[w] = float(v_c @ np.array([a[1], -a[0]]) / geo.radius(w))
    if kind == "carlike":
        out[STEER] = geo.steering_sign() * nu[1]
    return out


# ============================================================================ the generic checker
def _idx(robot, joint, what="idx_v"):
    return getattr(robot.model.joints[robot.model.getJointId(joint)], what)


def random_q(robot, rng, geo: Geometry):
    """A random q with the steering angle uniform across the steering joint's limits."""
    q = robot.random_configuration(rng)
    if geo.joints.get(STEER) is not None:
        iq = _idx(robot, STEER, "idx_q")
        q[iq] = rng.uniform(robot.model.lowerPositionLimit[iq], robot.model.upperPositionLimit[iq])
    return q


def check_vehicle(robot, rng, kind: str | None = None):
    """Assert everything a detected vehicle must satisfy; expectations come from robot.source.xml.

    - the detected class is ``kind`` (car when the text has a steering joint, else diffdrive);
    - wheelbase and steering sign are those of the text's geometry;
    - at N_CONFIGS random q: |J R| <= 1e-12; the fast-path J equals the frame-Jacobian J entry by
      entry to 1e-12 (and the fast-path drift (d/dt J) v the generic one, at a random v); R nu equals
      the closed-form kinematics (textbook coordinates) to 1e-12.
    """
    geo = geometry(robot.source.xml)
    kind = kind or ("carlike" if STEER in geo.joints else "diffdrive")
    assert robot.vehicle.name == kind
    assert robot.nv - robot.m == 2
    assert {w.joint for w in robot.layout.fixed} == set(REAR)
    if kind == "carlike":
        sign = geo.steering_sign()
        _, _, L = expected_kinematics(geo, kind)
        assert robot.m == 5
        assert [w.joint for w in robot.layout.steered] == [FRONT]
        assert robot.vehicle.wheelbase == pytest.approx(L, abs=1e-12)
        assert robot.vehicle.steering_joint.sign == sign
        iq = _idx(robot, STEER, "idx_q")
        lo, hi = robot.model.lowerPositionLimit[iq], robot.model.upperPositionLimit[iq]
        assert (lo, hi) == (geo.joints[STEER].lower, geo.joints[STEER].upper)
    else:
        sign, iq = None, None
        assert robot.m == 3 and not robot.layout.steered
    worst_jr = worst_generic = worst_kin = 0.0
    for _ in range(N_CONFIGS):
        q = random_q(robot, rng, geo)
        J, R = robot.constraint_jacobian(q), robot.null_space(q)
        worst_jr = max(worst_jr, float(np.abs(J @ R).max()))
        worst_generic = max(worst_generic, float(np.abs(robot.constraint_jacobian_generic(q) - J).max()))
        v_any = rng.normal(size=robot.nv)  # the drift's fast path against its frame-acceleration reference
        worst_generic = max(worst_generic, float(np.abs(robot.constraint_drift_generic(q, v_any)
                                                        - robot.constraint_drift(q, v_any)).max()))
        nu = rng.normal(size=2)
        qt, vt = robot.textbook_state(q, R @ nu)
        phi = sign * q[iq] if kind == "carlike" else 0.0
        want = closed_form_rates(geo, kind, qt[2], phi, nu)
        got = {"x": vt[0], "y": vt[1], "th": vt[2]}
        got.update({name: vt[_idx(robot, name)] for name in want if name not in ("x", "y", "th")})
        assert set(got) == set(want)
        worst_kin = max(worst_kin, max(abs(got[k] - want[k]) for k in want))
    assert worst_jr <= TOL, f"|J R| = {worst_jr:.3g}"
    assert worst_generic <= TOL, f"|fast path - generic| (J and drift) = {worst_generic:.3g}"
    assert worst_kin <= TOL, f"|R nu - closed form| = {worst_kin:.3g}"


@pytest.mark.parametrize("root", ROOTS)
@pytest.mark.parametrize("variant", ALL_VARIANTS, ids=lambda v: f"{v.kind}-{v.name}")
def test_every_variant_is_detected_and_moves_as_its_closed_form(variant, root, tmp_path):
    path = variant.write(tmp_path)
    robot = nh.load_robot(path, root=root)
    check_vehicle(robot, np.random.default_rng(zlib.crc32(f"{variant.kind}/{variant.name}/{root}".encode())),
                  kind=variant.kind)


def test_generator_changes_only_the_description():
    """Sanity of the generator itself (independent of the library): every re-described wheel keeps its
    centre, its axle line and its radius; only the axis sign may change."""
    for variants, base in ((CAR_VARIANTS, geometry(CAR_URDF.read_text())),
                           (DIFF_VARIANTS, geometry(DIFF_URDF.read_text()))):
        for v in variants:
            g = geometry(v.text())
            dz = g.centre(REAR[0])[2] - base.centre(REAR[0])[2]  # the footprint lifts everything
            yaw = v.options.get("footprint", ((0, 0, 0), (0, 0, 0)))[1][2]
            for w in REAR + ((FRONT,) if v.kind == "carlike" else ()):
                a = g.axis(w)
                assert abs(a[2]) < 1e-12 and abs(abs(a @ (rot_z(yaw) @ Y)) - 1.0) < 1e-12, (v.name, w, a)
                assert g.radius(w) == base.radius(w)
                assert g.centre(w)[2] - base.centre(w)[2] == pytest.approx(dz, abs=1e-12)


# ============================================================================ physical sameness
@pytest.mark.parametrize("root", ROOTS)
def test_steering_axis_down_gives_the_same_motion(root, tmp_path):
    """Steering <axis> 0 0 -1: joint angle +a on the variant is the shipped car at -a. The same nu
    must give the same base velocity and wheel spins, and the opposite steering joint rate."""
    original = nh.load_robot(CAR_URDF, root=root)
    flipped = nh.load_robot(Variant("down", "carlike", dict(steer_axis=-1.0)).write(tmp_path), root=root)
    assert original.joint_names() == flipped.joint_names()
    iq, iv = _idx(original, STEER, "idx_q"), _idx(original, STEER)
    rng = np.random.default_rng(70)
    worst = 0.0
    for _ in range(N_CONFIGS):
        q = original.random_configuration(rng)
        a = rng.uniform(-1.0, 1.0)
        q_o, q_f = q.copy(), q.copy()
        q_o[iq], q_f[iq] = -a, a
        nu = rng.normal(size=2)
        v_o, v_f = original.null_space(q_o) @ nu, flipped.null_space(q_f) @ nu
        expected = v_o.copy()
        expected[iv] *= -1
        worst = max(worst, float(np.abs(v_f - expected).max()))
        assert abs(v_f[iv] + v_o[iv]) <= TOL and abs(v_f[iv] + nu[1]) <= TOL  # physical rate +nu[1] = -joint rate
    assert worst <= TOL
    assert flipped.vehicle.wheelbase == pytest.approx(original.vehicle.wheelbase, abs=1e-15)


# ============================================================================ detection and refusals
def _four_steered_urdf() -> str:
    """A box on four tricycle forks (vertical steering axes through each wheel's centre), no fixed wheel."""
    parts = ['<robot name="four_forks">',
             '<link name="base_link"><inertial><mass value="10"/>'
             '<inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>']
    for k, (x, y) in enumerate(((0.3, 0.2), (0.3, -0.2), (-0.3, 0.2), (-0.3, -0.2))):
        parts.append(f'''
  <link name="fork_{k}"><inertial><mass value="0.2"/>
    <inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>
  <joint name="steer_{k}" type="revolute">
    <parent link="base_link"/><child link="fork_{k}"/>
    <origin xyz="{x} {y} 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="10" velocity="3"/>
  </joint>
  <link name="wheel_{k}_link"><inertial><mass value="1"/>
    <inertia ixx="0.0026" ixy="0" ixz="0" iyy="0.0026" iyz="0" izz="0.005"/></inertial>
    <collision><geometry><cylinder radius="0.1" length="0.04"/></geometry></collision></link>
  <joint name="wheel_{k}_joint" type="continuous">
    <parent link="fork_{k}"/><child link="wheel_{k}_link"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
  </joint>''')
    parts.append("</robot>")
    return "\n".join(parts)


def test_four_steered_wheels_are_refused(tmp_path):
    path = tmp_path / "four_forks.urdf"
    path.write_text(_four_steered_urdf())
    wheels = [f"wheel_{k}_joint" for k in range(4)]
    # four-wheel steering is said as such, with what was found (the verdict), whatever class is asked for
    with pytest.raises(nh.VehicleError, match=r"four-wheel steering: 4 steered wheels \(wheel_0_joint, ") as info:
        nh.load_robot(path)
    assert "0 fixed" in info.value.found and "4 steered" in info.value.found
    assert all(w in info.value.found for w in wheels)
    with pytest.raises(nh.VehicleError, match=r"four-wheel steering.*steer one front axle") as info:
        nh.load_robot(path, vehicle="carlike")
    assert all(w in info.value.found for w in wheels)


def test_non_coaxial_pair_alone_is_refused(tmp_path):
    tree = ET.fromstring(DIFF_URDF.read_text())
    _remove_ball_caster(tree)
    _joint(tree, "wheel_right_joint").find("origin").set("xyz", "0.1 -0.20 0")
    path = tmp_path / "skew_pair.urdf"
    path.write_text(ET.tostring(tree, encoding="unicode"))
    with pytest.raises(nh.VehicleError, match=r"'wheel_left_joint' and 'wheel_right_joint' are not coaxial") as info:
        nh.load_robot(path)
    assert info.value.found == "2 fixed (wheel_left_joint, wheel_right_joint), 0 steered, 0 casters"
    # the left wheel's spin axis: its joint's z axis turned by rpy (-pi/2, 0, 0), +y; the line between the wheel
    # centres (0, 0.2) and (0.1, -0.2), from the right wheel to the left, normalised
    lat = np.array([-0.1, 0.4]) / math.hypot(0.1, 0.4)
    assert (f"(axis of 'wheel_left_joint': [0.0, 1.0, 0.0], line between centres: "
            f"{np.round(lat, 4).tolist()})") in str(info.value)


def test_wheels_off_one_ground_plane_are_refused(tmp_path):
    """Right wheel r = 0.12 m, centre at the same height as the left (r = 0.1 m): contacts 2 cm apart."""
    tree = ET.fromstring(DIFF_URDF.read_text())
    for cyl in _link(tree, "wheel_right_link").iter("cylinder"):
        cyl.set("radius", "0.12")
    path = tmp_path / "uneven.urdf"
    path.write_text(ET.tostring(tree, encoding="unicode"))
    with pytest.raises(nh.VehicleError, match=r"do not share one ground plane.*spread 0\.02 m") as info:
        nh.load_robot(path)
    # each wheel's lowest point below the base origin: centre height 0 minus its radius
    assert "(contact heights wheel_left_joint -0.1000 m, wheel_right_joint -0.1200 m; " in str(info.value)
    assert "wheel_left_joint" in info.value.found and "wheel_right_joint" in info.value.found
    # the same with the wheels named: the geometry is still refused
    with pytest.raises(nh.VehicleError, match="do not share one ground plane"):
        nh.load_robot(path, wheels=list(REAR))


@pytest.mark.parametrize("root", ROOTS)
def test_caster_adds_no_constraint_and_is_locked(root, tmp_path):
    robot = nh.load_robot(Variant("caster", "diffdrive", dict(caster=True)).write(tmp_path), root=root)
    (caster,) = robot.layout.casters
    assert caster.joint == "caster_wheel_joint" and caster.mount == "caster_swivel_joint"
    assert caster.radius == 0.05
    geo = geometry(robot.source.xml)
    trail = np.linalg.norm((geo.centre("caster_wheel_joint") - geo.centre("caster_swivel_joint"))[:2])
    assert trail == pytest.approx(0.05, abs=1e-12)
    assert caster.contact_height == pytest.approx(geo.centre(REAR[0])[2] - geo.radius(REAR[0]), abs=1e-12)
    assert robot.vehicle.name == "diffdrive"
    assert robot.m == 3 and robot.nv == 5
    assert not robot.model.existJointName("caster_swivel_joint")
    assert not robot.model.existJointName("caster_wheel_joint")
    assert "caster_wheel_joint" not in [w.joint_name for w in robot.wheels]
    check_vehicle(robot, np.random.default_rng(71), kind="diffdrive")


@pytest.mark.parametrize("root", ROOTS)
def test_naming_the_car_gives_the_detected_car(root):
    detected = nh.load_robot(CAR_URDF, root=root)
    rng = np.random.default_rng(72)
    for wheels in ([*REAR, FRONT], [FRONT, REAR[1], REAR[0]]):
        named = nh.load_robot(CAR_URDF, root=root, wheels=wheels, steering=[STEER], vehicle="carlike")
        assert named.layout.named and not detected.layout.named
        assert named.vehicle.name == "carlike"
        assert named.constraint_labels == detected.constraint_labels
        assert named.dropped_rows == detected.dropped_rows
        for _ in range(10):
            q = detected.random_configuration(rng)
            assert np.array_equal(named.constraint_jacobian(q), detected.constraint_jacobian(q))
            assert np.array_equal(named.null_space(q), detected.null_space(q))


# ============================================================================ CLI
def _info(path: Path) -> str:
    out = subprocess.run([sys.executable, "-m", "nonholo_pin", "info", str(path)], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    return out.stdout


def test_cli_info_on_generated_variants(tmp_path):
    car = _info(Variant("combo", "carlike", dict(footprint=FOOT, steer_axis=-1.0, left="flip-y")).write(tmp_path))
    assert re.search(r"^vehicle\s+carlike,", car, re.M)
    assert re.search(r"^\s+steered\s+front_wheel_joint: .*'steering_joint'", car, re.M)
    assert "1 steered (front_wheel_joint)" in car
    assert "axis -z: phi = -joint angle" in car
    assert "root link 'base_footprint'" in car
    caster = _info(Variant("caster", "diffdrive", dict(caster=True)).write(tmp_path))
    assert re.search(r"^vehicle\s+diffdrive,", caster, re.M)
    assert re.search(r"^\s+caster\s+caster_wheel_joint: .*'caster_swivel_joint' with 0\.05 m of trail", caster, re.M)
    assert "1 casters (caster_wheel_joint)" in caster


def _wheel(joint, role, mount=None, why=""):
    from nonholo_pin.model.detection import DetectedWheel

    return DetectedWheel(joint, role, 0.1, np.array([0.0, 0.2, 0.1]), np.array([0.0, 1.0, 0.0]), mount=mount,
                         why=why)


def test_cylinders_welded_to_the_base_are_hinted_only_when_no_wheel_rolls():
    """Layouts written by hand: cylinders on fixed joints and no rolling wheel (wheels drawn welded, perhaps):
    the refusal keeps its hint on the arguments and adds the welded cylinders; with a wheel that rolls, or on a
    base whose only wheels hang on a rocker, the same rule."""
    from nonholo_pin.model.detection import WheelLayout
    from nonholo_pin.model.recognition import select_vehicle, unsupported_base

    welded = WheelLayout(fixed=(), steered=(), casters=(), welded=("axle_l", "axle_r"))
    with pytest.raises(nh.VehicleError) as info:
        select_vehicle(welded)
    msg = str(info.value)
    assert msg.startswith("no vehicle class fits the wheels found (0 fixed, 0 steered, 0 casters)")
    assert msg.endswith("pass wheels=[...] (--wheels) to name the wheel joints, steering=[...] (--steering) for a "
                        "steered wheel's joint, or vehicle=... (--vehicle); cylinders on fixed joints (axle_l, "
                        "axle_r): if they are wheels, make their joints continuous")
    one = WheelLayout(fixed=(_wheel("w", "fixed"),), steered=(), casters=(), welded=("axle_l",))
    with pytest.raises(nh.VehicleError) as info:
        select_vehicle(one)
    assert "cylinders on fixed joints" not in str(info.value) and str(info.value).endswith("or vehicle=... (--vehicle)")

    rocker = _wheel("rw", "rocker", mount="bogie", why="below the base; hangs on the passive joint 'bogie'")
    what, why = unsupported_base(WheelLayout(fixed=(), steered=(), casters=(), rockers=(rocker,), welded=("axle",)))
    assert what == ("wheels on a joint that is not a vertical swivel on the base (rw hangs on the passive joint "
                    "'bogie'; no wheel on the base, but cylinders on fixed joints (axle): if they are wheels, make "
                    "their joints continuous)")
    assert why.startswith("such a joint lets the wheels move with respect to the base, so the base's motion does "
                          "not fix their contact points")
    what, _ = unsupported_base(WheelLayout(fixed=(_wheel("w", "fixed"),), steered=(), casters=(), rockers=(rocker,),
                                           welded=("axle",)))
    assert what == "wheels on a joint that is not a vertical swivel on the base (rw hangs on the passive joint 'bogie')"


@pytest.mark.parametrize("name,s", [("diffdrive", [0.3, -0.2, 0.7]), ("carlike", [0.3, -0.2, 0.7, 0.25])])
def test_configuration_from_a_whole_number_array_is_a_float_copy(name, s):
    """q given as integers (a user's np.zeros(nq, int)): the configuration is a float copy holding the state
    exactly as given (cos and sin of the yaw, the steering angle), the input untouched."""
    robot = nh.load_robot(name)
    q_int = np.zeros(robot.nq, dtype=int)
    q = robot.vehicle.configuration(q_int, np.array(s))
    assert q.dtype == float and not q_int.any()
    np.testing.assert_allclose(robot.vehicle.state(q), s, rtol=0, atol=1e-12)


def test_the_steering_range_is_checked_on_both_sides_of_its_middle():
    """The kinematics check's steering samples: the steering joint at -0.9, -0.45, 0.45 and 0.9 of its half range
    about the middle of its limits (carlike.urdf: lower -1, upper 1 rad), every other coordinate as given."""
    robot = nh.load_robot("carlike")
    q0 = robot.neutral()
    samples = robot.vehicle._steering_samples(q0)
    idx = robot.model.joints[robot.model.getJointId(STEER)].idx_q
    assert [float(q[idx]) for q in samples] == pytest.approx([-0.9, -0.45, 0.45, 0.9], abs=1e-15)
    for q in samples:
        assert np.array_equal(np.delete(q, idx), np.delete(q0, idx))


def test_a_powered_caster_base_is_refused_as_driving_none_of_its_wheels():
    """mpo_700 (tests/data/robots): four driven wheels below vertical joints they are offset from; the refusal says what
    the base is and that the rolling model drives none of its wheels."""
    path = Path(__file__).parent / "data" / "robots" / "mpo_700" / "neo_mpo_700-2" / "robot_model" / "mpo_700"
    with pytest.raises(nh.VehicleError) as info:
        nh.load_robot(path / "mpo_700.urdf.xacro")
    assert re.search(r"4 wheels \(.*\) each below a vertical joint it is offset from along its own axis .*: a "
                     r"powered-caster base: turning such a joint moves its wheels' contact points sideways, so they "
                     r"are not steered wheels on their steering axes, and the rolling model here drives none of "
                     r"them\. ", str(info.value)), str(info.value)


def _car_layout(theta):
    """An Ackermann layout written by hand, turned by theta (rad) in the base frame: rear axle through the origin,
    front axle 0.3 m ahead, track 0.2 m; joints named for where they sit (front_left is on the left of forward)."""
    from nonholo_pin.model.detection import DetectedWheel, WheelLayout

    c, s = np.cos(theta), np.sin(theta)
    Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    def wheel(name, role, x, y):
        return DetectedWheel(name, role, 0.05, Rz @ np.array([x, y, 0.05]), Rz @ np.array([0.0, 1.0, 0.0]))

    return WheelLayout(fixed=(wheel("rear_right", "fixed", 0.0, -0.1), wheel("rear_left", "fixed", 0.0, 0.1)),
                       steered=(wheel("front_right", "steered", 0.3, -0.1), wheel("front_left", "steered", 0.3, 0.1)),
                       casters=())


@pytest.mark.parametrize("theta", [0.0, 0.5 * np.pi, 2.0, -2.5])
def test_an_ackermann_front_axle_is_found_left_and_right_however_the_car_is_turned(theta):
    """The front pair's sides, wheelbase and steering-axis distance of a car turned in its base frame are the
    construction's (left of forward = +90 degrees from it), whatever the turn; ordered() lists the joints rear
    left, rear right, front left, front right."""
    from nonholo_pin.model.cars import Ackermann

    layout = _car_layout(theta)
    left, right, L, W = Ackermann._front(layout)
    assert (left.joint, right.joint) == ("front_left", "front_right")
    assert L == pytest.approx(0.3, abs=1e-12) and W == pytest.approx(0.2, abs=1e-12)
    assert Ackermann.ordered(layout) == ["rear_left", "rear_right", "front_left", "front_right"]


def test_coaxial_groups_are_the_wheels_on_each_axle_line():
    """Four wheels on two axle lines (x = 0 and x = 0.5, axes along y) and one whose axis is turned: the groups
    hold the wheels themselves, each axle's in the order met."""
    from nonholo_pin.model.axles import coaxial_groups
    from nonholo_pin.model.detection import DetectedWheel

    def wheel(name, x, y, axis=(0.0, 1.0, 0.0)):
        return DetectedWheel(name, "fixed", 0.1, np.array([x, y, 0.1]), np.array(axis))

    a, b, c, d = wheel("a", 0.0, 0.2), wheel("b", 0.5, 0.2), wheel("c", 0.0, -0.2), wheel("d", 0.5, -0.2)
    e = wheel("e", 1.0, 0.0, axis=(1.0, 0.0, 0.0))
    groups = coaxial_groups([a, b, c, d, e])
    assert [[w.joint for w in g] for g in groups] == [["a", "c"], ["b", "d"], ["e"]]
    assert all(w is x for g, h in zip(groups, [[a, c], [b, d], [e]]) for w, x in zip(g, h))
