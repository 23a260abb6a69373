"""A loaded wheeled robot: the Pinocchio model composed with its root, wheels, constraints and vehicle, and
:func:`load_robot`. See docs/model.md ("The robot").
"""

from __future__ import annotations

import functools
import math
import os
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from ..errors import OptionError, VehicleError, WheelError
from . import dynamics
from .constraints import RollingConstraints
from .detection import CENTRE_TOL, WheelLayout, detect_wheels
from .dynamics import rnea_many
from .joints import JointLayout
from .normalise import move_joint_origins_along_axes, snap_rotations
from .recognition import select_vehicle
from .roots import PlanarRoot, XYYawRoot, root_coordinates, root_link_name
from .sources import UrdfSource, read_urdf
from .urdf_params import parse_urdf
from .vehicles import Vehicle
from .wheels import find_steering, find_wheels

__all__ = ["Robot", "load_robot", "rnea_many", "DEFAULT_WHEELS"]

#: The wheel joints of the shipped diffdrive and tiago (wheels are found from the geometry; the names are
#: given for code that names them, e.g. ``load_robot(..., wheels=DEFAULT_WHEELS)``).
DEFAULT_WHEELS = ("wheel_left_joint", "wheel_right_joint")


#: Pinocchio's batched RNEA (built with OpenMP) is there.
def _planar_poses(Q):
    """(x, y, th, c, s) columns of :meth:`PlanarRoot.pose_floats` for Q (N, nq): c, s are q's own entries."""
    c, s = Q[:, 2], Q[:, 3]
    return Q[:, 0], Q[:, 1], np.arctan2(s, c), c, s


def _xyyaw_poses(Q):
    """(x, y, th, c, s) columns of :meth:`XYYawRoot.pose_floats` for Q (N, nq)."""
    th = Q[:, 2]
    return Q[:, 0], Q[:, 1], th, np.cos(th), np.sin(th)


def _planar_set_poses(Q, x, y, th):
    """:meth:`PlanarRoot.set_pose` on every row of Q (N, nq), in place."""
    Q[:, 0], Q[:, 1], Q[:, 2], Q[:, 3] = x, y, np.cos(th), np.sin(th)


def _xyyaw_set_poses(Q, x, y, th):
    """:meth:`XYYawRoot.set_pose` on every row of Q (N, nq), in place."""
    Q[:, 0], Q[:, 1], Q[:, 2] = x, y, th


#: Root strategy class -> (poses of Q, set poses into Q): the root's pose formulas on (N, nq) arrays.
_BATCHED_ROOTS = {PlanarRoot: (_planar_poses, _planar_set_poses), XYYawRoot: (_xyyaw_poses, _xyyaw_set_poses)}


def _lock_joints(xml: str, names: set[str], steering: set[str] = frozenset()) -> str:
    """URDF text with the named joints made fixed (casters: supports, no constraint), and the continuous joints among
    ``steering`` made revolute without position limits (+-1e9 rad, as a continuous joint has none): the steering
    angle is then one coordinate of q, as for a revolute steering joint."""
    if not names and not steering:
        return xml
    tree = ET.fromstring(xml.encode("utf-8"))
    changed = False
    for j in tree.findall("joint"):
        if j.get("name") in names:
            j.set("type", "fixed")
            changed = True
        elif j.get("name") in steering and j.get("type") == "continuous":
            j.set("type", "revolute")
            lim = j.find("limit")
            if lim is None:
                lim = ET.SubElement(j, "limit", effort="0", velocity="0")
            lim.set("lower", "-1e9")
            lim.set("upper", "1e9")
            changed = True
    return ET.tostring(tree, encoding="unicode") if changed else xml


class Robot:
    """A wheeled robot loaded from a URDF (use :func:`load_robot`).

    Attributes
    ----------
    model : pinocchio.Model
    data : pinocchio.Data
        Scratch data for this robot's own calls (not thread-safe).
    root : str
        ``"planar"`` or ``"xyyaw"``.
    root_coordinates : RootCoordinates
    layout : WheelLayout
        What the geometry showed: fixed and steered wheels, casters, ignored joints and why.
    wheels : list of Wheel
        The rolling wheels (fixed, then steered), in the vehicle class's order.
    vehicle : Vehicle
        ``DifferentialDrive`` or ``CarLike``: frame offset, geometry, inputs, transforms.
    constraints : RollingConstraints
    joints : JointLayout
    constraint_labels : list of str
        Physical meaning of each kept constraint row (``"<wheel joint>:longitudinal|lateral"``).
    dropped_rows : list of str
        Rolling rows removed as dependent on the kept ones.
    constant : bool
        J and R are constant in body-frame base coordinates (every wheel on the base).
    """

    def __init__(self, source: UrdfSource, root: str, layout: WheelLayout, vehicle_class: type[Vehicle], urdf=None,
                 snapped=(), moved=None, supports=(), passive=()):
        self.source = source
        #: Joints without a motor (an effort limit of 0, or a <mimic>) the model holds still: no law drives them.
        self.passive_joints = tuple(passive)
        #: Rotations of the description made exact (:class:`~nonholo_pin.model.normalise.Snap`).
        self.snapped = tuple(snapped)
        #: Wheel joint -> how far (m) its frame was moved along its axis to its tyre's centre.
        self.moved_wheel_frames = dict(moved or {})
        #: (x m, y m) of ground contacts the description lacks, in the base frame (``supports=``, ``--support``).
        self.extra_supports = tuple((float(x), float(y)) for x, y in supports)
        self.root_coordinates = root_coordinates(root)
        self.layout = layout
        locked = {w.joint for w in layout.casters} | {w.mount for w in layout.casters} | set(self.passive_joints)
        #: The URDF text the model describes before the root is added (casters' joints fixed, continuous steering
        #: joints revolute).
        self.locked_xml = _lock_joints(source.xml, locked, {w.mount for w in layout.steered})
        self.model, self.xml = self.root_coordinates.build_model(self.locked_xml)
        self.data = self.model.createData()
        self.urdf = parse_urdf(source.xml, str(source.path)) if urdf is None else urdf
        self.root_link = root_link_name(ET.fromstring(source.xml.encode("utf-8")))
        self.root_joint_id = self.model.frames[self.model.getFrameId(self.root_link)].parentJoint
        order = vehicle_class.ordered(layout)
        radius_of = {w.joint: w.radius for w in layout.rolling}  # load_robot made sure every radius is known
        self.wheels = find_wheels(self.model, order, [radius_of[n] for n in order], self.root_joint_id)
        steering = find_steering(self.model, list(dict.fromkeys(w.mount for w in layout.steered)))
        self.steering_joints = [st.name for st in steering]
        self.joints = JointLayout(self.model, [w.idx_v for w in self.wheels], [st.idx_v for st in steering])
        linkage = vehicle_class.linkage_for(layout, {st.name: st for st in steering})
        self.constraints = RollingConstraints(self.model, self.wheels, steering, linkage)
        self.vehicle = vehicle_class.from_layout(layout, self.root_coordinates, self.joints, self.constraints,
                                                 {st.name: st for st in steering})
        self.constant = self.constraints.constant
        #: z of the ground plane in the base frame (the wheels' contact height), m.
        self.ground_height = float(np.mean([w.centre_base[2] - w.radius for w in self.wheels]))
        self.constraint_labels = self.constraints.labels
        self.dropped_rows = self.constraints.dropped
        k = self.vehicle.k
        if self.nv - self.m != k:
            raise VehicleError(
                f"the wheels {[w.joint_name for w in self.wheels]} give {self.m} independent rolling "
                f"constraints on nv = {self.nv}, leaving {self.nv - self.m} motion directions, but a "
                f"{self.vehicle.name} has {k} (2 + {self.joints.nf} free joints): these wheels cannot form it")
        self._no_drift = np.zeros(self.m)
        self._no_drift.flags.writeable = False
        # the hot paths call these directly
        self.vehicle_state = self.vehicle.state
        self.vehicle_pose = self.vehicle.pose
        self.body_velocity = self.root_coordinates.body_velocity
        self.body_force = self.root_coordinates.body_velocity  # f_b = T^T f: the same map, T is orthogonal
        self.model_velocity = self.root_coordinates.model_velocity
        self.model_acceleration = self.root_coordinates.model_acceleration
        self.constraint_jacobian_body = self.constraints.jacobian_body
        self.constraint_drift_body = self.constraints.drift_body
        self.null_space_body = self.vehicle.null_space_body
        self.inputs_from_velocity = self.vehicle.inputs_from_velocity
        self.body_acceleration = self.vehicle.body_acceleration
        self.free_positions = self.joints.free_positions
        self.set_free_positions = self.joints.set_free_positions

    # ------------------------------------------------------------------ sizes and layout
    @functools.cached_property
    def supports(self) -> tuple:
        """Where the ground carries the robot (:func:`~nonholo_pin.model.supports.find_supports`), found once."""
        from .supports import find_supports

        return tuple(find_supports(self))

    @property
    def root(self) -> str:
        return self.root_coordinates.name

    @property
    def nq(self) -> int:
        return self.model.nq

    @property
    def nv(self) -> int:
        return self.model.nv

    @property
    def m(self) -> int:
        """Number of independent constraint rows."""
        return self.constraints.m

    @property
    def spin_indices(self) -> list[int]:
        """Velocity indices of the wheel spin joints."""
        return list(self.joints.spin)

    @property
    def steering_indices(self) -> list[int]:
        """Velocity indices of the steering joints."""
        return list(self.joints.steering)

    @property
    def free_indices(self) -> list[int]:
        """Velocity indices of joints that are neither base, wheel spin nor steering (an arm, a head...)."""
        return list(self.joints.free)

    @property
    def free_joint_names(self) -> list[str]:
        """Names of the free joints, in ``free_indices`` order."""
        return list(self.joints.free_names)

    @property
    def total_mass(self) -> float:
        """kg."""
        return float(sum(self.model.inertias[j].mass for j in range(self.model.njoints)))

    def joint_names(self) -> list[str]:
        return [self.model.names[j] for j in range(1, self.model.njoints)]

    # ------------------------------------------------------------------ configurations
    def neutral(self) -> np.ndarray:
        """Base at the origin heading along x, every joint at zero."""
        return pin.neutral(self.model)

    def base_pose(self, q: np.ndarray) -> np.ndarray:
        """(x m, y m, th rad) of the root link frame in the world."""
        return np.array(self.root_coordinates.pose(q)[:3])

    def configuration_from_state(self, s: np.ndarray, q_joints: np.ndarray | None = None) -> np.ndarray:
        """q with the vehicle state s (pose, and steering angle for a car-like vehicle)."""
        return self.vehicle.configuration(self.neutral() if q_joints is None else q_joints, s)

    def configuration(self, x: float, y: float, th: float, q_joints: np.ndarray | None = None) -> np.ndarray:
        """q with the vehicle frame at (x, y, th) and the other joints at ``q_joints`` (default neutral)."""
        return self.vehicle.configuration(self.neutral() if q_joints is None else q_joints, np.array([x, y, th]))

    def random_configuration(self, rng: np.random.Generator, xy_range: float = 2.0) -> np.ndarray:
        """A random q: base uniform in [-xy_range, xy_range]^2 and any heading; joints within limits
        (angles of unbounded joints uniform in [-pi, pi]). pin.randomConfiguration cannot be used for
        a planar root: its limits are +-DBL_MAX."""
        lo = np.where(np.isfinite(self.model.lowerPositionLimit), self.model.lowerPositionLimit, -np.pi)
        hi = np.where(np.isfinite(self.model.upperPositionLimit), self.model.upperPositionLimit, np.pi)
        lo, hi = np.maximum(lo, -np.pi), np.minimum(hi, np.pi)
        q = self.neutral()
        for j in range(1, self.model.njoints):
            jm = self.model.joints[j]
            iq = jm.idx_q
            if jm.idx_v < 3:
                continue
            if jm.nq == 2:
                a = rng.uniform(-np.pi, np.pi)
                q[iq : iq + 2] = np.cos(a), np.sin(a)
            else:
                q[iq : iq + jm.nq] = rng.uniform(lo[iq : iq + jm.nq], hi[iq : iq + jm.nq])
        x, y = rng.uniform(-xy_range, xy_range, 2)
        s = self.vehicle.state(q)
        s[:3] = x, y, rng.uniform(-np.pi, np.pi)
        shape = self.vehicle.random_shape(rng)  # joints held by a linkage: a steering state, then the joints
        if shape is not None:
            s[3] = shape
        return self.vehicle.configuration(q, s)

    # ------------------------------------------------------------------ batched read-outs (module docstring)
    def vehicle_poses(self, Q: np.ndarray) -> np.ndarray:
        """:meth:`vehicle_pose` of every row of Q (N, nq): (x m, y m, th rad) of the vehicle frame, shape (N, 3)."""
        Q = np.asarray(Q, dtype=float)
        batched = _BATCHED_ROOTS.get(type(self.root_coordinates))
        if batched is None:
            return np.array([self.vehicle_pose(q) for q in Q]).reshape(len(Q), 3)
        x, y, th, c, s = batched[0](Q)
        ox, oy, oth = (float(o) for o in self.vehicle.offset)
        return np.column_stack((x + c * ox - s * oy, y + s * ox + c * oy, th + oth))

    def configurations_from_states(self, S: np.ndarray, q_joints: np.ndarray | None = None) -> np.ndarray:
        """:meth:`configuration_from_state` of every row of S (N, k) (vehicle states, world frame); shape (N, nq).

        Joints the state does not fix are those of ``q_joints`` (nq,) (default neutral) on every row.
        """
        S = np.asarray(S, dtype=float)
        batched = _BATCHED_ROOTS.get(type(self.root_coordinates))
        if batched is None:
            return np.array([self.configuration_from_state(s, q_joints) for s in S]).reshape(len(S), self.nq)
        q0 = self.neutral() if q_joints is None else np.asarray(q_joints, dtype=float)
        Q = np.tile(q0, (len(S), 1))
        ox, oy, oth = (float(o) for o in self.vehicle.offset)
        tb = S[:, 2] - oth  # Vehicle.configuration's arithmetic, column-wise
        c, sn = np.cos(tb), np.sin(tb)
        batched[1](Q, S[:, 0] - (c * ox - sn * oy), S[:, 1] - (sn * ox + c * oy), tb)
        self.vehicle.set_shape(Q.T, S.T)  # shape coordinates are plain index writes: rows of the transposed views
        return Q

    def free_positions_many(self, Q: np.ndarray) -> np.ndarray:
        """:meth:`free_positions` of every row of Q (N, nq), shape (N, nf) (rad or m)."""
        Q = np.asarray(Q, dtype=float)
        out = np.empty((len(Q), self.joints.nf))
        for k, j in enumerate(self.joints.free_joint_ids):
            jm = self.model.joints[j]
            out[:, k] = np.arctan2(Q[:, jm.idx_q + 1], Q[:, jm.idx_q]) if jm.nq == 2 else Q[:, jm.idx_q]
        return out

    def set_free_positions_many(self, Q: np.ndarray, P: np.ndarray) -> np.ndarray:
        """Copy of Q (N, nq) with the free joints of row i at P[i] (P: (N, nf)); :meth:`set_free_positions` per row."""
        Q = np.array(Q, dtype=float)
        P = np.asarray(P, dtype=float)
        for k, j in enumerate(self.joints.free_joint_ids):
            jm = self.model.joints[j]
            if jm.nq == 2:
                Q[:, jm.idx_q], Q[:, jm.idx_q + 1] = np.cos(P[:, k]), np.sin(P[:, k])
            else:
                Q[:, jm.idx_q] = P[:, k]
        return Q

    def textbook_state(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) in textbook coordinates (x, y, th, joint angles), v = q' (see roots module)."""
        return self.root_coordinates.textbook_state(self.model, q, v)

    # ------------------------------------------------------------------ body-frame base coordinates
    @property
    def J_body(self) -> np.ndarray:
        """Constant J in body-frame base coordinates, shape (m, nv) (read-only); only when ``constant``."""
        self._require_constant("J_body")
        return self.constraints.jacobian_body(None)

    @property
    def R_body(self) -> np.ndarray:
        """Constant R in body-frame base coordinates, shape (nv, nv - m) (read-only); only when ``constant``."""
        self._require_constant("R_body")
        return self.vehicle.null_space_body(None)

    def _require_constant(self, what):
        if not self.constant:
            raise VehicleError(f"{what}: J and R of a {self.vehicle.name} depend on q; call the (q)-methods")

    # ------------------------------------------------------------------ dynamics terms
    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """D(q), shape (nv, nv), symmetric, kg / kg m / kg m^2."""
        return dynamics.mass_matrix(self.model, self.data, q)

    def coriolis_matrix(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """C(q, v), shape (nv, nv), with D' - 2C skew-symmetric."""
        return dynamics.coriolis_matrix(self.model, self.data, q, v)

    def coriolis_times_velocity(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """C(q, v) v, shape (nv,), N / N m."""
        return dynamics.coriolis_times_velocity(self.model, self.data, q, v)

    def nonlinear_effects(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """C(q, v) v + G(q), shape (nv,)."""
        return dynamics.nonlinear_effects(self.model, self.data, q, v)

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """G(q), shape (nv,)."""
        return dynamics.gravity(self.model, self.data, q)

    def inverse_dynamics(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """D(q) a + C(q, v) v + G(q), shape (nv,) (one RNEA pass)."""
        return dynamics.inverse_dynamics(self.model, self.data, q, v, a)

    # ------------------------------------------------------------------ constraints (model coordinates)
    def constraint_jacobian(self, q: np.ndarray) -> np.ndarray:
        """J(q), shape (m, nv), full row rank; J v is the kept contact velocities in m/s.

        Planar root: J_body (constant when the wheels sit on the base; read-only then).
        x-y-yaw root: J_body Rot(th)^T on the base columns.
        """
        return self.root_coordinates.jacobian(q, self.constraints.jacobian_body(q))

    def constraint_drift(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """(d/dt J) v, shape (m,), m/s^2: the plant's gamma without Baumgarte's term (docs/simulation.md)."""
        rc = self.root_coordinates
        drift_b = self._no_drift if self.constant else self.constraints.drift_body(q, rc.body_velocity(q, v))
        return rc.drift(q, v, self.constraints.jacobian_body(q), drift_b)

    def constraint_jacobian_generic(self, q: np.ndarray) -> np.ndarray:
        """J(q) from the wheels' frame Jacobians at q (the reference the fast path is tested against)."""
        return self.constraints.jacobian_generic(q)

    def constraint_drift_generic(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """(d/dt J) v from frame velocities and classical accelerations at q'' = 0 (reference)."""
        return self.constraints.drift_generic(q, v)

    def null_space(self, q: np.ndarray) -> np.ndarray:
        """R(q), shape (nv, nv - m), with J R = 0: v = R (inputs, free joint rates)."""
        return self.root_coordinates.null_space(q, self.vehicle.null_space_body(q))


def load_robot(
    source: str | os.PathLike,
    *,
    root: str = "planar",
    wheels: Sequence[str] | None = None,
    wheel_radius: float | Sequence[float] | None = None,
    vehicle: str | None = None,
    steering: Sequence[str] | None = None,
    package_dirs: Sequence[str | os.PathLike] | None = None,
    xacro_args=None,
    supports: Sequence[tuple[float, float]] = (),
) -> Robot:
    """Load a wheeled robot; its wheels, steered wheels, casters and vehicle class come from its geometry.

    Parameters
    ----------
    source : str or path-like
        A URDF or xacro path, or a known name (``"diffdrive"``, ``"carlike"``, ``"tiago"``, ...; see
        :func:`nonholo_pin.model.sources.known_robot_names`).
    root : {"planar", "xyyaw"}
        Root joint: Pinocchio's planar Lie group (body-frame velocity), or x-y-yaw textbook
        coordinates (v = q').
    wheels : sequence of str, optional
        Only these joints are wheels (override). Default: every joint whose child link carries a cylinder about
        the joint axis, a sphere, or a collision mesh round about it, with the axis horizontal
        (:func:`nonholo_pin.model.detection.detect_wheels`).
    wheel_radius : float or sequence of float, optional
        Radius in metres (one for all, or one per wheel named in ``wheels``); default from each
        wheel link's geometry.
    vehicle : {"diffdrive", "carlike"}, optional
        Vehicle class (checked against the wheels); default: the one class the wheels fit.
    steering : sequence of str, optional
        Steering joints (a wheel below one is steered even when detection would call it a caster).
    package_dirs : sequence of path-like, optional
        Directories searched first for ``package://`` URIs and ``$(find)`` (each holds package folders, or is
        one); then ROS_PACKAGE_PATH, AMENT_PREFIX_PATH and the folders above the file.
    xacro_args : dict or sequence of "NAME:=VALUE", optional
        Arguments of a xacro source.
    supports : sequence of (float, float)
        Ground contacts (x m, y m, base frame) the description lacks (casters it leaves out): frictionless
        points for the normal forces.

    Returns
    -------
    Robot

    Raises
    ------
    RobotLoadError, WheelError, VehicleError
        Unreadable file, a named joint that is no wheel, a wheel whose collision mesh cannot be found, or wheels
        that fit no vehicle class (the message says what was found and which arguments to pass).

    Examples
    --------
    >>> robot = load_robot("diffdrive")
    >>> robot.nq, robot.nv, robot.m, robot.vehicle.name
    (8, 5, 3, 'diffdrive')
    """
    root_coordinates(root)  # an unknown root is refused before any file is read
    for what, value in (("wheels", wheels), ("steering", steering)):
        if isinstance(value, str):
            raise OptionError(f"{what} must be a list of joint names, got the string {value!r}; "
                              f"write {what}=[{value!r}]", option=what, value=value)
    extra = [_support_point(p) for p in supports]
    src = read_urdf(source, package_dirs, xacro_args)
    xml, snapped = snap_rotations(src.xml)
    urdf = parse_urdf(xml, str(src.path))
    for name in steering or ():
        if name not in urdf.joint_map:
            raise VehicleError(f"steering joint {name!r} not found in {src.path}; its joints are: "
                               f"{', '.join(urdf.joint_map)}", joint=name)
    names = tuple(wheels) if wheels is not None else None
    layout, radii = _layout(src, urdf, names, wheel_radius, steering)
    # a tyre off its joint's origin along the axis (the racecar's rear wheels): the joint's frame moved to the tyre,
    # so that the contact point is the tyre's (the same motion: a revolute joint may sit anywhere on its axis). Only
    # on the base: a steered wheel's contact stays on its steering axis (a tyre outboard of it is a scrub radius)
    moved = {w.joint: w.shape.offset for w in layout.fixed
             if w.shape is not None and abs(w.shape.offset) > CENTRE_TOL and w.joint not in (radii or {})}
    if moved:
        xml = move_joint_origins_along_axes(xml, moved)
        urdf = parse_urdf(xml, str(src.path))
        layout, radii = _layout(src, urdf, names, wheel_radius, steering)
    src = src.with_xml(xml)
    if names is not None:
        found = detect_wheels(urdf, steering=steering, resolve=src.resolve)
        left_out = [w.joint for w in found.rolling if w.joint not in names]
        if left_out:
            warnings.warn(
                f"{src.path}: the geometry shows wheels {left_out} that are not among wheels={list(names)}: they get "
                "no rolling constraint and move as free joints; name them too if they touch the ground",
                UserWarning, stacklevel=2)
    elif layout.missing:
        raise WheelError(
            f"{src.path}: " + "; ".join(f"joint {m.joint!r} may be a wheel, but its collision mesh {m.uri!r} cannot be "
                                        "found" for m in layout.missing)
            + ". Pass --package-dir DIR (package_dirs=[...]: the folder holding its package, or the package "
            "folder), or name the wheels and their radius: --wheels J1,J2 --wheel-radius R (wheels=, "
            "wheel_radius=)", joint=layout.missing[0].joint)
    for w in layout.rolling + layout.casters:
        if w.radius is None:
            raise WheelError(
                f"wheel joint {w.joint!r}: its link has no cylinder about the joint axis, sphere or round collision "
                "mesh centred on it to read the radius from; pass wheel_radius=<metres> (--wheel-radius)",
                joint=w.joint)
    if steering:
        mounts = {w.mount for w in layout.steered}
        missing = [s for s in steering if s not in mounts]
        if missing:
            raise VehicleError(f"steering joints {missing} carry none of the wheels found ({layout.found()}); "
                               "name the joint each steered wheel hangs on", found=layout.found())
    cls = select_vehicle(layout, vehicle)
    _refuse_steering_mimic(urdf, layout, src.path)
    rolling = {w.joint for w in layout.rolling + layout.casters} | {w.mount for w in layout.steered + layout.casters}
    passive = [j.name for j in urdf.robot.joints if j.type in ("revolute", "continuous", "prismatic")
               and j.name not in rolling and (j.mimic is not None or (j.limit is not None and j.limit.effort == 0))]
    if passive:
        warnings.warn(f"{src.path}: joints {passive} have no motor (effort 0, or a <mimic>): no law drives them, so "
                      "the model holds them still", UserWarning, stacklevel=2)
    return Robot(src, root, layout, cls, urdf, snapped=snapped, moved=moved, supports=extra, passive=passive)


def _refuse_steering_mimic(urdf, layout, path) -> None:
    """A ``<mimic>`` on a steering joint is refused: it couples the joints linearly, q_2 = m q_1 + o.

    With m = 1 (in the physical angles) and o = 0 it is parallel steering: on a turn the front axles are parallel and
    meet the rear axle line nowhere, so the wheels cannot roll without slipping. Any other linear law meets the
    Ackermann relation cot dR - cot dL = W / L at isolated angles only: the ideal model would lock the base (its
    rolling rows change rank off the relation), a friction plant would scrub. The library holds the linkage itself
    (a holonomic constraint, model/linkage.py), so the description needs no mimic.
    """
    up = {w.mount: float(np.sign(w.mount_axis[2])) for w in layout.steered}  # the physical angle is up * joint's
    steering = set(up)
    if len(steering) < 2:  # a tricycle's one steering joint: nothing of the car is coupled
        return
    for name in sorted(steering):
        j = urdf.joint_map[name]
        if j.mimic is None:
            continue
        mult = 1.0 if j.mimic.multiplier is None else float(j.mimic.multiplier)
        offset = 0.0 if j.mimic.offset is None else float(j.mimic.offset)
        other = urdf.joint_map.get(j.mimic.joint)
        found = f"steering joint {name!r} mimics {j.mimic.joint!r} (multiplier {mult:g}, offset {offset:g})"
        if other is not None and j.mimic.joint in steering:
            # physical angles: the axes' directions turn the joints' multiplier into the angles'
            if abs(mult * up[name] * up[j.mimic.joint] - 1.0) < 1e-9 and abs(offset) < 1e-12:
                raise VehicleError(
                    f"{path}: parallel steering: {found}, so both front wheels turn by the same angle. Parallel "
                    "wheels cannot roll without slipping on a turn: their axles never meet the rear axle line in one "
                    "point (an Ackermann car's do: cot dR - cot dL = W / L). Remove the <mimic> and the library holds "
                    "the Ackermann linkage itself", joint=name, found=layout.found())
        raise VehicleError(
            f"{path}: {found}. A <mimic> is a linear coupling, and the Ackermann relation cot dR - cot dL = W / L is "
            "not linear: the wheels would roll without slipping at isolated angles only, so it is refused rather than "
            "used. Remove the <mimic>: the library holds the Ackermann linkage itself as a constraint",
            joint=name, found=layout.found())


def _support_point(p) -> tuple[float, float]:
    try:
        x, y = (float(c) for c in p)
    except (TypeError, ValueError):
        raise OptionError(f"a support is a point (x, y) in metres in the base frame, got {p!r}", option="supports",
                          value=p) from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise OptionError(f"a support's coordinates must be finite numbers of metres, got ({x}, {y})",
                          option="supports", value=(x, y))
    return x, y


def _layout(src, urdf, names, wheel_radius, steering):
    """(WheelLayout, the radii given per wheel or None) of the parsed description."""
    radii = None
    if wheel_radius is not None:
        if names is None:
            if not np.isscalar(wheel_radius):
                raise OptionError("a list of wheel radii needs the wheels named (wheels=[...], --wheels)",
                                  option="wheel_radius", value=wheel_radius)
            layout0 = detect_wheels(urdf, steering=steering, resolve=src.resolve)
            radii = {w.joint: float(wheel_radius) for w in layout0.rolling + layout0.casters}
        else:
            per = [wheel_radius] * len(names) if np.isscalar(wheel_radius) else list(wheel_radius)
            if len(per) != len(names):
                raise OptionError(f"{len(per)} wheel radii given for {len(names)} wheels {list(names)}",
                                  option="wheel_radius", value=per)
            radii = dict(zip(names, map(float, per)))
    return detect_wheels(urdf, names=names, radii=radii, steering=steering, resolve=src.resolve), radii
