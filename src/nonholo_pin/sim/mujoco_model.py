"""A MuJoCo model of a loaded robot, built from its own URDF by MuJoCo's compiler (wheels as spheres, frictionless
casters, soft contacts), and the map between its state and the robot model's. See docs/simulation.md ("MuJoCo
plant").
"""

from __future__ import annotations

import hashlib
import math
import os
import re
import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import MissingExtraError, RobotLoadError, SimulationError
from ..model.limits import actuator_limits

try:
    import mujoco
except ImportError:  # the optional extra is not installed
    mujoco = None

__all__ = [
    "HAS_MUJOCO",
    "INSTALL_HINT",
    "MujocoModel",
    "RestPose",
    "StateMap",
    "build_mujoco_model",
    "convert_meshes",
    "mesh_cache_dir",
    "repair_inertia",
    "yaw_pitch_roll_quaternion",
    "heading_and_vertical",
    "require_mujoco",
    "ROOT_JOINT",
    "GROUND_GEOM",
    "LINKAGE_EQUALITY",
    "linkage_polynomial",
]

HAS_MUJOCO = mujoco is not None
INSTALL_HINT = 'pip install "nonholo_pin[mujoco]"'
#: Names given to what the builder adds.
ROOT_JOINT = "nonholo_root"
GROUND_GEOM = "nonholo_ground"
BASE_SITE = "nonholo_base_site"
WORLD_SITE = "nonholo_world_site"
#: Extensions MuJoCo decodes itself; every other mesh is converted to STL.
MUJOCO_MESH_FORMATS = (".stl", ".obj", ".msh")
#: m: the sphere standing for a ground contact the description lacks (``--support``).
_POINT_RADIUS = 0.01
#: contype / conaffinity bits: robot geoms meet the ground, never each other.
_ROBOT_BITS, _GROUND_BITS = 2, 1


def require_mujoco(available: bool | None = None) -> None:
    """Raise :class:`~nonholo_pin.errors.MissingExtraError` (``.fix``: the ``pip install`` that fixes it) when
    mujoco is not importable (``available``: the caller's own flag, default this module's :data:`HAS_MUJOCO`)."""
    if not (HAS_MUJOCO if available is None else available):
        raise MissingExtraError(f"the MuJoCo plant needs the mujoco package, which is not installed: "
                                f"{INSTALL_HINT}", extra="mujoco", fix=INSTALL_HINT)


# ---------------------------------------------------------------------------------------------- rotations
def yaw_pitch_roll_quaternion(yaw: float, pitch: float, roll: float) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of R = Rz(yaw) Ry(pitch) Rx(roll) (angles in rad)."""
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    return np.array([cy * cp * cr + sy * sp * sr, cy * cp * sr - sy * sp * cr,
                     cy * sp * cr + sy * cp * sr, sy * cp * cr - cy * sp * sr])


def heading_and_vertical(quat) -> tuple[float, float, tuple[float, float, float]]:
    """(R_00, R_10, R's last row (R_20, R_21, R_22)) of the rotation of a quaternion (w, x, y, z),
    normalised first as MuJoCo does: the heading is atan2(R_10, R_00), and R's last row is the world
    vertical in body axes. Plain floats (the hot path needs these five entries, not a matrix)."""
    w, x, y, z = (float(c) for c in quat)
    k = 2.0 / (w * w + x * x + y * y + z * z)
    return (1.0 - k * (y * y + z * z), k * (x * y + w * z),
            (k * (x * z - w * y), k * (y * z + w * x), 1.0 - k * (x * x + y * y)))


@dataclass(frozen=True)
class RestPose:
    """What the planar state does not fix: the base frame's height z (m, world), roll and pitch (rad)."""

    z: float
    roll: float = 0.0
    pitch: float = 0.0

    @classmethod
    def level(cls, robot) -> RestPose:
        """The base at its URDF height over the plane z = 0, level (rigid contact)."""
        return cls(-float(robot.ground_height))


# ---------------------------------------------------------------------------------------------- meshes
def mesh_cache_dir(cache_dir: str | os.PathLike | None = None) -> Path:
    """Where converted meshes are kept: ``cache_dir``, else ``$NONHOLO_PIN_CACHE/mujoco_meshes``, else
    ``$XDG_CACHE_HOME`` (default ``~/.cache``) ``/nonholo_pin/mujoco_meshes``."""
    if cache_dir is not None:
        return Path(cache_dir)
    if os.environ.get("NONHOLO_PIN_CACHE"):
        return Path(os.environ["NONHOLO_PIN_CACHE"]) / "mujoco_meshes"
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "nonholo_pin" / "mujoco_meshes"


def _converted_mesh(path: Path, cache: Path) -> Path:
    """An STL copy of a mesh MuJoCo cannot decode, in metres, cached by the source's content hash."""
    import trimesh

    digest = hashlib.sha256(path.read_bytes()).hexdigest()[:20]
    out = cache / f"{path.stem}-{digest}.stl"
    if out.is_file():
        return out
    try:
        loaded = trimesh.load(str(path), process=False)
    except Exception as exc:  # trimesh raises assorted types for unreadable files
        raise RobotLoadError(f"cannot convert mesh {path} for MuJoCo (trimesh: {exc}); Collada needs pycollada: "
                             f"{INSTALL_HINT}", path=str(path)) from exc
    units = getattr(loaded, "units", None)
    if isinstance(loaded, trimesh.Scene):  # a scene's node transforms are applied by to_geometry/dump
        if not loaded.geometry:
            raise RobotLoadError(f"mesh {path} holds no geometry", path=str(path))
        loaded = loaded.to_geometry() if hasattr(loaded, "to_geometry") else loaded.dump(concatenate=True)
    if units:
        loaded.apply_scale(trimesh.units.unit_conversion(units, "meters"))
    cache.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.{os.getpid()}.tmp")
    loaded.export(str(tmp), file_type="stl")
    os.replace(tmp, out)  # atomic: parallel workers may convert the same mesh
    return out


def convert_meshes(xml: str, source, cache_dir: str | os.PathLike | None = None) -> str:
    """URDF text MuJoCo can compile: visuals removed, mesh URIs absolute, Collada (and any format
    MuJoCo does not decode) converted to cached STL files.

    Parameters
    ----------
    xml : str
        URDF text.
    source : UrdfSource
        Where the robot came from (its package search resolves the URIs).
    cache_dir : path-like, optional
        See :func:`mesh_cache_dir`.

    Raises
    ------
    RobotLoadError
        A collision mesh that cannot be converted (the URI is named); one that cannot be found is left out, with a
        warning.
    """
    root = ET.fromstring(xml.encode("utf-8"))
    for link in root.findall("link"):
        for visual in link.findall("visual"):
            link.remove(visual)
    cache = mesh_cache_dir(cache_dir)
    unfound = []
    for link in root.findall("link"):
        for collision in list(link.findall("collision")):
            for mesh in collision.iter("mesh"):
                if source.resolve(mesh.get("filename", "")) is None:
                    unfound.append(f"{link.get('name')} ({mesh.get('filename')})")
                    link.remove(collision)
                    break
    if unfound:
        warnings.warn(f"the collision meshes of {', '.join(unfound)} cannot be found: those links do not collide on "
                      "the MuJoCo plant; --package-dir DIR finds them", stacklevel=2)
    for mesh in root.iter("mesh"):
        uri = mesh.get("filename", "")
        path = source.resolve(uri)
        if path.suffix.lower() not in MUJOCO_MESH_FORMATS:
            path = _converted_mesh(path, cache)
        mesh.set("filename", str(Path(path).resolve()))
    return ET.tostring(root, encoding="unicode")


# ---------------------------------------------------------------------------------------------- inertia
def _full_matrix(fi: np.ndarray) -> np.ndarray:
    ixx, iyy, izz, ixy, ixz, iyz = fi
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


def repair_inertia(fullinertia: np.ndarray, rtol: float = 1e-12) -> np.ndarray | None:
    """None for an inertia a rigid body can have, else the isotropic one with the same trace.

    Parameters
    ----------
    fullinertia : ndarray, shape (6,)
        (ixx, iyy, izz, ixy, ixz, iyz), kg m^2 (MuJoCo's order).

    Returns
    -------
    ndarray, shape (6,) or None
        A body's principal moments must be positive and meet the triangle inequality
        I1 + I2 >= I3; one that breaks either is replaced by (t, t, t, 0, 0, 0), t = trace / 3
        (the mean moment kept; always a valid inertia when the trace is positive).
    """
    ev = np.linalg.eigvalsh(_full_matrix(np.asarray(fullinertia, dtype=float)))
    scale = max(abs(ev[-1]), 1e-300)
    if ev[0] > rtol * scale and ev[0] + ev[1] >= ev[2] * (1.0 - rtol):
        return None
    t = float(np.sum(ev)) / 3.0
    return np.array([t, t, t, 0.0, 0.0, 0.0])


def _repair_inertias(spec) -> list[str]:
    repaired = []
    for body in spec.bodies:
        fi = np.array(body.fullinertia, dtype=float)
        if not (np.all(np.isfinite(fi)) and np.any(fi != 0.0)):
            continue
        fixed = repair_inertia(fi)
        if fixed is not None:
            warnings.warn(f"link {body.name!r}: inertia {fi.tolist()} (ixx iyy izz ixy ixz iyz, kg m^2) is no rigid "
                          f"body's (MuJoCo refuses it); the MuJoCo model uses the isotropic inertia {fixed[0]:.6g} "
                          "kg m^2 of the same trace", UserWarning, stacklevel=4)
            body.fullinertia = fixed
            repaired.append(body.name)
    return repaired


# ---------------------------------------------------------------------------------------------- model
@dataclass(frozen=True)
class MujocoModel:
    """A compiled MuJoCo model of a robot and what the plant needs to read it.

    Attributes
    ----------
    model : mujoco.MjModel
    root_body : int
        Body id of the robot's root link (carries the free joint).
    wheel_bodies : ndarray of int, shape (w,)
        Body of each rolling wheel, ``robot.wheels`` order.
    support_names : list of str
        The supports (:func:`find_supports` order: wheels first), as ``GroundLoads(robot).names``.
    geom_support : ndarray of int, shape (ngeom,)
        Per geom: index of the support it belongs to, -1 for any other robot geom, -2 for the ground.
    ground_geom : int
    actuators : list of str
        Label of each motor (a joint name or ``root_vx`` / ``root_vy`` / ``root_omega``), B's column order.
    repaired_inertias : list of str
        Links whose impossible inertia was replaced (see :func:`repair_inertia`).
    xml : str
        The URDF text MuJoCo compiled.
    linkage_equality : int or None
        Id of the joint equality holding a steering linkage (q_R = sum_i a_i q_L^i, :func:`linkage_polynomial`),
        None without one.
    linkage_polynomial : ndarray or None
        Its coefficients a_0..a_4 (joint coordinates).
    linkage_fit_error_rad : float or None
        The polynomial's largest error against the linkage over the steering range, rad.
    """

    model: object
    root_body: int
    wheel_bodies: np.ndarray
    support_names: list
    geom_support: np.ndarray
    ground_geom: int
    actuators: list
    repaired_inertias: list
    xml: str
    linkage_equality: int | None = None
    linkage_polynomial: np.ndarray | None = None
    linkage_fit_error_rad: float | None = None


def _compile_error(source, exc: Exception, joints=()) -> RobotLoadError:
    """MuJoCo's refusal to compile, the element it names in ``.joint`` (one of ``joints``) or ``.link``."""
    # MuJoCo's message: "Error: ...", then "Element name '...', id k", then notes on the spec's state
    lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
    keep = [ln for ln in lines[:2] if ln.startswith(("Error", "Element"))] or lines[:1]
    msg = " ".join(keep).rstrip(".")
    m = re.search(r"Element name '([^']*)'", str(exc))
    element = m.group(1) if m else None
    where = f" (element {element!r})" if element else ""
    named = {} if element is None else {"joint": element} if element in joints else {"link": element.split("#")[0]}
    return RobotLoadError(f"MuJoCo cannot compile {source.path}{where}: {msg}. "
                          f"Fix the URDF{' there' if element else ''}, "
                          "or use the KKT plant (--plant kkt)", path=str(source.path), **named)


def _column_coordinates(B: np.ndarray) -> list[int]:
    """The velocity index each column of B actuates (B must have unit columns, one nonzero each)."""
    B = np.asarray(B, dtype=float)
    idx = []
    for j in range(B.shape[1]):
        col = B[:, j]
        i = int(np.argmax(np.abs(col)))
        if col[i] != 1.0 or np.count_nonzero(col) != 1:
            raise SimulationError(f"the MuJoCo plant needs B with unit columns (one motor per coordinate); column {j} "
                                  f"is {col.tolist()}", option="B", value=col.tolist())
        idx.append(i)
    return idx


def _velocity_owner(robot) -> list[str | None]:
    """Joint name owning each velocity index (None for the root's three)."""
    model = robot.model
    owner: list[str | None] = [None] * robot.nv
    for j in range(1, model.njoints):
        jm = model.joints[j]
        if jm.idx_v >= 3:
            for i in range(jm.idx_v, jm.idx_v + jm.nv):
                owner[i] = model.names[j]
    return owner


_BASE_GEAR = {0: (1, 0, 0, 0, 0, 0), 1: (0, 1, 0, 0, 0, 0), 2: (0, 0, 0, 0, 0, 1)}


def _add_motors(spec, robot, B: np.ndarray, base_body) -> list[str]:
    labels = robot.joints.velocity_labels()
    owner = _velocity_owner(robot)
    coords = _column_coordinates(B)
    names = [labels[i] for i in coords]
    effort = actuator_limits(robot, names).effort
    if any(i < 3 for i in coords):
        base_body.add_site(name=BASE_SITE)
        if not robot.root_coordinates.body_frame_velocity:
            spec.worldbody.add_site(name=WORLD_SITE)
    for col, (i, name) in enumerate(zip(coords, names)):
        act = spec.add_actuator(name=f"nonholo_motor_{col}_{name}")
        if i < 3:
            act.trntype = mujoco.mjtTrn.mjTRN_SITE
            act.target = BASE_SITE
            act.gear = _BASE_GEAR[i]
            if not robot.root_coordinates.body_frame_velocity:
                act.refsite = WORLD_SITE
        else:
            act.trntype = mujoco.mjtTrn.mjTRN_JOINT
            act.target = owner[i]
        if np.isfinite(effort[col]):
            act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
            act.ctrlrange = [-effort[col], effort[col]]
        else:
            act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
    return names


#: The name of the joint equality holding a steering linkage.
LINKAGE_EQUALITY = "nonholo_linkage"
#: Degree of the polynomial MuJoCo's joint equality holds (its data has room for degree 4).
LINKAGE_DEGREE = 4


def linkage_polynomial(robot) -> tuple[np.ndarray, float] | None:
    """(coefficients a_0..a_4, largest error rad) of the steering linkage as MuJoCo's joint equality holds it,
    q_R = sum_i a_i q_L^i in the joints' coordinates, fitted over the car's steering range (|phi| <= its
    max_steering), or None for a robot without a linkage."""
    lk = robot.constraints.linkage
    if lk is None:
        return None
    return lk.polynomial(robot.vehicle.max_steering, LINKAGE_DEGREE)


def _add_linkage(spec, robot, tc: float):
    """The steering linkage as a joint equality (joint1 = the right steering joint, a polynomial of joint2 = the
    left one), as stiff as the contacts (solref (tc, 1)); (coefficients, fit error) or None."""
    fit = linkage_polynomial(robot)
    if fit is None:
        return None
    lk = robot.constraints.linkage
    data = np.zeros(int(mujoco.mjNEQDATA))
    data[: LINKAGE_DEGREE + 1] = fit[0]
    spec.add_equality(name=LINKAGE_EQUALITY, type=int(mujoco.mjtEq.mjEQ_JOINT), objtype=int(mujoco.mjtObj.mjOBJ_JOINT),
                      name1=lk.right.name, name2=lk.left.name, data=data.tolist(), solref=[tc, 1.0])
    return fit


def _robot_geom(geom, friction: float, condim: int, tc: float) -> None:
    geom.contype, geom.conaffinity = _ROBOT_BITS, 0
    geom.priority = 1
    geom.condim = condim
    geom.friction = [friction, 0.0, 0.0]
    geom.solref = [tc, 1.0]


def _geom_name(link: str, k: int) -> str:
    return f"{link}#{k}"


def build_mujoco_model(robot, B: np.ndarray, *, friction: float, contact_timeconst: float, impratio: float,
                       noslip_iterations: int, cache_dir: str | os.PathLike | None = None) -> MujocoModel:
    """Compile the MuJoCo model of ``robot`` described in the module docstring.

    Parameters
    ----------
    robot : Robot
    B : ndarray, shape (nv, r)
        Actuation, unit columns: one motor per column, ctrl = tau.
    friction : float
        Wheel-ground friction coefficient mu.
    contact_timeconst : float
        s; solref = (tc, 1) (critically damped) on every contact with the ground.
    impratio : float
        Ratio of frictional to normal constraint impedance (MuJoCo's ``impratio``).
    noslip_iterations : int
        Iterations of MuJoCo's no-slip post-processing of the friction forces.
    cache_dir : path-like, optional
        Converted meshes (:func:`mesh_cache_dir`).

    Returns
    -------
    MujocoModel

    Raises
    ------
    MissingExtraError
        mujoco is not installed.
    RobotLoadError
        MuJoCo cannot compile the URDF (the element it names is in the message and ``.link`` or ``.joint``),
        or a mesh cannot be found or converted.
    SimulationError
        B without unit columns.
    """
    require_mujoco()
    source = robot.source
    xml = convert_meshes(robot.locked_xml, source, cache_dir)
    try:
        spec = mujoco.MjSpec.from_string(xml)
    except ValueError as exc:
        raise _compile_error(source, exc, robot.joint_names()) from None
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    repaired = _repair_inertias(spec)
    for joint in spec.joints:
        joint.damping = np.zeros(3)
        joint.stiffness = np.zeros(3)
        joint.frictionloss = 0.0
        joint.armature = 0.0
    tc = float(contact_timeconst)
    base = spec.body(robot.root_link)
    if base is None:
        raise RobotLoadError(f"{source.path}: MuJoCo's reading has no body {robot.root_link!r} (the root link)",
                             path=str(source.path), link=robot.root_link)
    base.add_freejoint(name=ROOT_JOINT)
    # every collision geometry (named link#k, k its index among the link's <collision> elements, as
    # find_supports names them) may touch the ground with friction mu, never the robot itself
    for body in spec.bodies:
        for k, geom in enumerate(body.geoms):
            geom.name = _geom_name(body.name, k)
            _robot_geom(geom, friction, 3, tc)
    ground = spec.worldbody.add_geom(name=GROUND_GEOM, type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0.0, 0.0, 1.0])
    ground.contype, ground.conaffinity = _GROUND_BITS, _ROBOT_BITS
    ground.condim, ground.friction = 1, [0.0, 0.0, 0.0]
    wheel_links = []
    for k, w in enumerate(robot.wheels):
        link = spec.joint(w.joint_name).parent
        for geom in link.geoms:
            geom.contype = 0  # the sphere replaces the wheel's own shape
        sphere = link.add_geom(name=f"nonholo_wheel_{k}", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[w.radius, 0, 0])
        _robot_geom(sphere, friction, 3, tc)
        wheel_links.append(link.name)
    # contacts the description lacks (supports=, --support): small frictionless spheres on the base, touching the
    # ground at their points
    for k, (x, y) in enumerate(robot.extra_supports):
        ball = base.add_geom(name=f"nonholo_support_{k}", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[_POINT_RADIUS, 0, 0],
                             pos=[x, y, robot.ground_height + _POINT_RADIUS])
        _robot_geom(ball, 0.0, 1, tc)
    _add_motors(spec, robot, B, base)
    linkage = _add_linkage(spec, robot, tc)
    opt = spec.option
    opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    opt.impratio = float(impratio)
    opt.noslip_iterations = int(noslip_iterations)
    opt.gravity = np.asarray(robot.model.gravity.linear, dtype=float)
    opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
    try:
        model = spec.compile()
    except ValueError as exc:
        raise _compile_error(source, exc, robot.joint_names()) from None
    expected = 6 + robot.nv - 3
    if model.nv != expected:
        raise RobotLoadError(f"{source.path}: MuJoCo's model has nv = {model.nv}, the robot's planar model needs "
                             f"{expected}: the two readings of the URDF disagree on its joints", path=str(source.path))
    ground_id = model.geom(GROUND_GEOM).id
    supports = robot.supports
    geom_support = np.full(model.ngeom, -1, dtype=int)
    geom_support[ground_id] = -2
    for k in range(len(robot.wheels)):
        geom_support[model.geom(f"nonholo_wheel_{k}").id] = k
    level = _level_data(robot, model)
    points = iter(range(len(robot.extra_supports)))
    for s_idx in range(len(robot.wheels), len(supports)):
        if supports[s_idx].kind == "point":
            g = model.geom(f"nonholo_support_{next(points)}").id
        else:
            g = _support_geom(model, level, ground_id, supports[s_idx].name)
        geom_support[g] = s_idx
        model.geom_condim[g] = 1  # an ideal caster: no friction
        model.geom_friction[g] = 0.0
    return MujocoModel(
        model=model,
        root_body=model.body(robot.root_link).id,
        wheel_bodies=np.array([model.body(name).id for name in wheel_links], dtype=int),
        support_names=[s.name for s in supports],
        geom_support=geom_support,
        ground_geom=ground_id,
        actuators=[model.actuator(i).name for i in range(model.nu)],
        repaired_inertias=repaired,
        xml=xml,
        linkage_equality=None if linkage is None else model.equality(LINKAGE_EQUALITY).id,
        linkage_polynomial=None if linkage is None else linkage[0],
        linkage_fit_error_rad=None if linkage is None else linkage[1],
    )


def _level_data(robot, model):
    """MjData with the robot at its neutral configuration, level at its URDF height (kinematics done)."""
    data = mujoco.MjData(model)
    qpos, _ = StateMap(robot, model).to_mujoco(robot.neutral(), np.zeros(robot.nv), RestPose.level(robot))
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    return data


def _support_geom(model, data, ground: int, name: str) -> int:
    """The geom of a support named ``link#k`` or ``link`` (the link's one touching collision: the one
    nearest the ground at the level neutral pose)."""
    link, _, k = name.partition("#")
    if k:
        candidates = [model.geom(_geom_name(link, int(k))).id]
    else:
        prefix = link + "#"
        candidates = [g for g in range(model.ngeom) if model.geom(g).name.startswith(prefix)
                      and model.geom(g).name[len(prefix):].isdigit()]
    if not candidates:
        raise RobotLoadError(f"support {name!r}: MuJoCo's reading of link {link!r} has no collision geometry",
                             link=link)
    dist = [mujoco.mj_geomDistance(model, data, g, ground, 1.0, None) for g in candidates]
    return candidates[int(np.argmin(dist))]


# ---------------------------------------------------------------------------------------------- state map
class StateMap:
    """Between MuJoCo's (qpos, qvel, qacc) and the robot model's (q, v, a); see the module docstring.

    Parameters
    ----------
    robot : Robot
        Either root.
    model : mujoco.MjModel
        Built by :func:`build_mujoco_model` (free joint first, then the robot's joints by name).
    """

    def __init__(self, robot, model):
        self.robot = robot
        self.rc = robot.root_coordinates
        rmodel = robot.model
        self.nq_mj, self.nv_mj = model.nq, model.nv
        if model.jnt_qposadr[0] != 0 or int(model.jnt_type[0]) != int(mujoco.mjtJoint.mjJNT_FREE):
            raise RobotLoadError("the MuJoCo model's first joint must be the root's free joint")
        scalar_q, scalar_mq, cs_q, cs_mq, rv, mv = [], [], [], [], [], []
        for j in range(1, rmodel.njoints):
            jm = rmodel.joints[j]
            if jm.idx_v < 3:
                continue
            name = rmodel.names[j]
            mj = model.joint(name)
            if (int(mj.type[0]) not in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
                    or jm.nv != 1):
                raise RobotLoadError(f"joint {name!r}: only one-coordinate joints map to MuJoCo "
                                     f"(got nq {jm.nq}, nv {jm.nv})",
                                     joint=name)
            adr_q, adr_v = int(mj.qposadr[0]), int(mj.dofadr[0])
            if jm.nq == 2:  # Pinocchio's unbounded revolute: (cos, sin)
                cs_q.append(jm.idx_q)
                cs_mq.append(adr_q)
            else:
                scalar_q.append(jm.idx_q)
                scalar_mq.append(adr_q)
            rv.append(jm.idx_v)
            mv.append(adr_v)
        self._sq, self._smq = np.array(scalar_q, dtype=int), np.array(scalar_mq, dtype=int)
        self._cq, self._cmq = np.array(cs_q, dtype=int), np.array(cs_mq, dtype=int)
        self._rv, self._mv = np.array(rv, dtype=int), np.array(mv, dtype=int)
        self._neutral = robot.neutral()

    # -------------------------------------------------------------- robot -> MuJoCo
    def to_mujoco(self, q: np.ndarray, v: np.ndarray, rest: RestPose) -> tuple[np.ndarray, np.ndarray]:
        """(qpos (nq_mj,), qvel (nv_mj,)) of the robot state (q (nq,), v (nv,)) at the rest height and tilt."""
        q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
        x, y, th = self.rc.pose(q)[:3]
        vb = self.rc.body_velocity(q, v)
        qpos, qvel = np.zeros(self.nq_mj), np.zeros(self.nv_mj)
        quat = yaw_pitch_roll_quaternion(th, rest.pitch, rest.roll)
        qpos[:3] = x, y, rest.z
        qpos[3:7] = quat
        c, s = math.cos(th), math.sin(th)
        qvel[0], qvel[1] = c * vb[0] - s * vb[1], s * vb[0] + c * vb[1]
        qvel[3:6] = np.multiply(vb[2], heading_and_vertical(quat)[2])  # R^T (0, 0, omega), body axes
        qpos[self._smq] = q[self._sq]
        qpos[self._cmq] = np.arctan2(q[self._cq + 1], q[self._cq])
        qvel[self._mv] = v[self._rv]
        return qpos, qvel

    def velocity_matrix(self, q: np.ndarray, rest: RestPose) -> np.ndarray:
        """T (nv_mj, nv) with qvel = T v at q (the map is linear in v): generalized forces map as f = T^T f_mj."""
        nv = self.robot.nv
        return np.column_stack([self.to_mujoco(q, e, rest)[1] for e in np.eye(nv)])

    # -------------------------------------------------------------- MuJoCo -> robot
    @staticmethod
    def _base(qpos, qvel):
        """(th, cos th, sin th, (vx_b, vy_b, omega), R's last row) of the free joint; scalar arithmetic
        (the hot path: a 3x3 matrix is not needed, only R_00, R_10 and R's last row)."""
        r00, r10, r2 = heading_and_vertical(qpos[3:7].tolist())
        th = math.atan2(r10, r00)
        c, s = math.cos(th), math.sin(th)
        vx, vy, _, wx, wy, wz = qvel[:6].tolist()
        omega = r2[0] * wx + r2[1] * wy + r2[2] * wz
        return th, c, s, (c * vx + s * vy, -s * vx + c * vy, omega), r2

    def from_mujoco(self, qpos: np.ndarray, qvel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(q (nq,), v (nv,)) in the robot model's coordinates."""
        th, _, _, vb, _ = self._base(qpos, qvel)
        q = self._neutral.copy()
        self.rc.set_pose(q, qpos[0], qpos[1], th)
        q[self._sq] = qpos[self._smq]
        ang = qpos[self._cmq]
        q[self._cq], q[self._cq + 1] = np.cos(ang), np.sin(ang)
        v_b = np.empty(self.robot.nv)
        v_b[:3] = vb
        v_b[self._rv] = qvel[self._mv]
        return q, self.rc.model_velocity(q, v_b)

    def acceleration(self, qpos: np.ndarray, qvel: np.ndarray, qacc: np.ndarray) -> np.ndarray:
        """a = v' (nv,) in the robot model's coordinates from MuJoCo's qacc at (qpos, qvel)."""
        th, c, s, vb, r2 = self._base(qpos, qvel)
        q = self._neutral.copy()
        self.rc.set_pose(q, qpos[0], qpos[1], th)
        ax, ay, _, bx, by, bz = qacc[:6].tolist()
        v_b, a_b = np.empty(self.robot.nv), np.empty(self.robot.nv)
        v_b[:3] = vb
        v_b[self._rv] = qvel[self._mv]
        # d/dt of the body-frame velocity Rot(th)^T (x', y'): the rotated acceleration plus the frame's turn
        a_b[0] = c * ax + s * ay + vb[2] * vb[1]
        a_b[1] = -s * ax + c * ay - vb[2] * vb[0]
        a_b[2] = r2[0] * bx + r2[1] * by + r2[2] * bz
        a_b[self._rv] = qacc[self._mv]
        return self.rc.model_acceleration(q, v_b, a_b)

    def rest_of(self, qpos: np.ndarray) -> RestPose:
        """Height, roll and pitch of a MuJoCo configuration (Z-Y-X angles)."""
        r20, r21, r22 = heading_and_vertical(qpos[3:7])[2]
        return RestPose(float(qpos[2]), math.atan2(r21, r22), math.atan2(-r20, math.hypot(r21, r22)))
