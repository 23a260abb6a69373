"""Wheels found in a Pinocchio model: which joint, which spin axis, which radius, which row signs.

Every sign is derived from the geometry at the neutral configuration (base frame = world frame
there, for both root choices); no naming or axis convention is assumed. Real URDFs rotate wheel
frames (rpy), spin about any local axis and point the two axes opposite ways.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import WheelError
from .detection import AXIS_TOL

__all__ = ["Wheel", "SteeringJoint", "find_wheels", "find_steering", "joint_frames_at_neutral", "HORIZONTAL_TOL"]

#: Largest |z component| of a unit spin axis still called horizontal (the detection's tolerance).
HORIZONTAL_TOL = AXIS_TOL


@dataclass(frozen=True)
class Wheel:
    """One rolling wheel.

    Attributes
    ----------
    joint_name : str
        The wheel's spin joint.
    joint_id : int
        Its index in the Pinocchio model.
    idx_v : int
        Its velocity index.
    radius : float
        Rolling radius, m.
    axis_local : ndarray, shape (3,)
        Unit spin axis in the joint frame.
    row_sign : float
        +1 or -1: orients the wheel's constraint rows so that its longitudinal row points along the
        base's +x (or +y when the wheel faces sideways) and its lateral row 90 degrees to the left of
        it, whichever way the URDF points the spin axis.
    centre_base : ndarray, shape (3,)
        Wheel centre (the joint origin) in the base frame at the neutral configuration, m.
    axis_base : ndarray, shape (3,)
        Spin axis in the base frame at the neutral configuration.
    on_base : bool
        The wheel's parent joint is the root joint (no steering joint between): its constraint rows
        are constant in body-frame base velocity coordinates.
    """

    joint_name: str
    joint_id: int
    idx_v: int
    radius: float
    axis_local: np.ndarray
    row_sign: float
    centre_base: np.ndarray
    axis_base: np.ndarray
    on_base: bool


@dataclass(frozen=True)
class SteeringJoint:
    """A steering joint at the neutral configuration (base frame).

    Attributes
    ----------
    name : str
    idx_q, idx_v : int
        Its configuration and velocity indices.
    axis : ndarray, shape (3,)
        Unit axis (vertical: +z or -z).
    centre : ndarray, shape (3,)
        Joint origin, m.
    sign : float
        +1 for a +z axis, -1 for -z: the physical steering angle (about +z, positive steers left)
        is ``sign * q[idx_q]`` and its rate ``sign * v[idx_v]``.
    """

    name: str
    idx_q: int
    idx_v: int
    axis: np.ndarray
    centre: np.ndarray
    sign: float


def find_steering(model: pin.Model, names) -> list[SteeringJoint]:
    """The named steering joints, checked to be one-coordinate revolute joints with a vertical axis."""
    from ..errors import VehicleError

    out = []
    frame_of = joint_frames_at_neutral(model)
    for name in names:
        if not model.existJointName(name):
            raise VehicleError(f"steering joint {name!r} not found; the model's joints are: {_joint_list(model)}",
                               joint=name)
        jid = model.getJointId(name)
        jm = model.joints[jid]
        if jm.nq != 1 or jm.nv != 1:
            raise VehicleError(f"steering joint {name!r} ({jm.shortname()}) must be a revolute joint with limits",
                               joint=name)
        col, placement = frame_of(jid)
        axis = col[3:]
        if abs(abs(axis[2]) - 1.0) > AXIS_TOL:
            raise VehicleError(f"steering joint {name!r}: axis {np.round(axis, 4).tolist()} is not vertical",
                               joint=name)
        out.append(SteeringJoint(name, jm.idx_q, jm.idx_v, axis.copy(), placement.translation.copy(),
                                 float(np.sign(axis[2]))))
    return out


def joint_frames_at_neutral(model: pin.Model):
    """``jid -> (motion column (6,), placement)`` at the neutral configuration (base frame = world).

    The column is the joint's LOCAL_WORLD_ALIGNED Jacobian column: angular part = its axis for a
    revolute joint, linear part zero at its own origin.
    """
    data = model.createData()
    pin.computeJointJacobians(model, data, pin.neutral(model))

    def frame(jid):
        jm = model.joints[jid]
        return pin.getJointJacobian(model, data, jid, pin.LOCAL_WORLD_ALIGNED)[:, jm.idx_v].copy(), data.oMi[jid]

    return frame


def _joint_list(model: pin.Model) -> str:
    return ", ".join(model.names[j] for j in range(1, model.njoints))


def find_wheels(
    model: pin.Model,
    names: list[str] | tuple[str, ...],
    radii: list[float | None],
    root_joint_id: int,
    urdf_radius=None,
) -> list[Wheel]:
    """Describe the wheels named by joint.

    Parameters
    ----------
    model : pinocchio.Model
    names : sequence of str
        Wheel (spin) joint names.
    radii : sequence of float or None
        Radius per wheel in metres; None reads it with ``urdf_radius(joint_name, axis_local)`` (required then).
    root_joint_id : int
        Joint carrying the root link (the planar joint, or the yaw joint of the x-y-yaw chain).
    urdf_radius : callable
        ``(joint_name, spin_axis_in_child_frame) -> radius``.

    Raises
    ------
    WheelError
        Unknown joint (the message lists the model's joints), a joint that does not spin about one
        axis, or a spin axis that is not horizontal.
    """
    frame_of = joint_frames_at_neutral(model)
    wheels = []
    for name, radius in zip(names, radii):
        if not model.existJointName(name):
            raise WheelError(f"wheel joint {name!r} not found; the model's joints are: {_joint_list(model)}",
                             joint=name)
        jid = model.getJointId(name)
        jm = model.joints[jid]
        col, placement = frame_of(jid)
        if jm.nv != 1 or np.linalg.norm(col[3:]) < 0.5 or np.linalg.norm(col[:3]) > 1e-9:
            raise WheelError(
                f"wheel joint {name!r} ({jm.shortname()}) is not a single revolute joint; a wheel spins "
                "about one axis: name the wheel's revolute or continuous joint.", joint=name
            )
        a = col[3:] / np.linalg.norm(col[3:])
        if abs(a[2]) > HORIZONTAL_TOL:
            raise WheelError(
                f"wheel joint {name!r}: spin axis {np.round(a, 4).tolist()} (base frame, neutral configuration) "
                f"is not horizontal (z component {a[2]:.3g}); a wheel rolling on the ground plane needs a "
                "horizontal axis: check the joint's <axis> and the rpy of its <origin>.", joint=name
            )
        axis_local = placement.rotation.T @ a
        if radius is None and urdf_radius is None:
            raise WheelError(f"wheel joint {name!r}: no radius given; pass wheel_radius=<metres>", joint=name)
        r = urdf_radius(name, axis_local) if radius is None else float(radius)
        if not np.isfinite(r) or r <= 0:
            raise WheelError(f"wheel joint {name!r}: radius must be a positive number of metres, got {r}", joint=name)
        e_long = np.array([a[1], -a[0], 0.0])
        sign = np.sign(e_long[0]) if abs(e_long[0]) > 1e-9 else np.sign(e_long[1])
        wheels.append(
            Wheel(
                joint_name=name,
                joint_id=jid,
                idx_v=jm.idx_v,
                radius=r,
                axis_local=axis_local,
                row_sign=float(sign),
                centre_base=placement.translation.copy(),
                axis_base=a,
                on_base=model.parents[jid] == root_joint_id,
            )
        )
    return wheels
