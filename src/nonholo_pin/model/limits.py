"""Actuator limits from the URDF: effort (N m for a revolute joint, N for a prismatic one) and velocity.

Read with yourdfpy from the robot's own URDF text (not from Pinocchio's ``effortLimit``, which the
x-y-yaw root variant rewrites for its added joints). A joint without a ``<limit effort>`` has no
effort limit (``nan`` here, ``null`` in summary.json). Base coordinates actuated as ``"all"``
(``root_vx``, ``root_vy``, ``root_omega``) have none.

:func:`free_position_limits` gives the free joints' position limits (an arm's range of motion), which a target
must stay within: the MuJoCo plant holds a joint at its limit, the ideal plant does not.

:func:`torque_limits` turns the user's choice (``"urdf"``, ``"none"``, a number, or one number per
actuator) into the per-actuator bound the controller clips tau to.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import OptionError

__all__ = ["ActuatorLimits", "actuator_limits", "free_position_limits", "torque_limits", "TORQUE_LIMIT_CHOICES"]

TORQUE_LIMIT_CHOICES = ("urdf", "none")


@dataclass(frozen=True)
class ActuatorLimits:
    """Limits of the actuators, one entry per column of B.

    Attributes
    ----------
    names : list of str
        Actuator labels (joint names, or root_vx / root_vy / root_omega).
    effort : ndarray, shape (r,)
        N m (revolute) or N (prismatic); nan where the URDF gives none.
    velocity : ndarray, shape (r,)
        rad/s or m/s; nan where the URDF gives none.
    units : list of str
        ``"N m"``, ``"N"``, or ``""`` for base coordinates.
    revolute : ndarray of bool, shape (r,)
        The actuator is a revolute (or continuous) joint: its effort is a torque.
    """

    names: list[str]
    effort: np.ndarray
    velocity: np.ndarray
    units: list[str]
    revolute: np.ndarray

    def as_json(self) -> list[float | None]:
        """Effort limits with None where there is none (for summary.json)."""
        return [None if math.isnan(e) else float(e) for e in self.effort]


def _value(limit, attr: str) -> float:
    v = None if limit is None else getattr(limit, attr, None)
    return float("nan") if v is None or not math.isfinite(float(v)) or float(v) <= 0 else float(v)


def actuator_limits(robot, names: Sequence[str]) -> ActuatorLimits:
    """Effort and velocity limits of the actuators ``names`` (labels of :func:`actuation_matrix`)."""
    joints = robot.urdf.joint_map
    effort, velocity, units, revolute = [], [], [], []
    for name in names:
        j = joints.get(name)
        if j is None:  # a base coordinate
            effort.append(float("nan"))
            velocity.append(float("nan"))
            units.append("")
            revolute.append(False)
            continue
        effort.append(_value(j.limit, "effort"))
        velocity.append(_value(j.limit, "velocity"))
        units.append("N" if j.type == "prismatic" else "N m")
        revolute.append(j.type in ("revolute", "continuous"))
    return ActuatorLimits(list(names), np.array(effort), np.array(velocity), units, np.array(revolute, dtype=bool))


def free_position_limits(robot) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) position limits of the free joints, each shape (nf,), rad or m, ``free_joint_names`` order.

    From the robot model (its URDF's ``<limit lower upper>``); -inf / inf for a joint without a range (an unbounded
    revolute joint, or a URDF limit with lower >= upper).
    """
    model = robot.model
    lo, hi = np.full(len(robot.free_joint_names), -np.inf), np.full(len(robot.free_joint_names), np.inf)
    for k, name in enumerate(robot.free_joint_names):
        jm = model.joints[model.getJointId(name)]
        if jm.nq != 1:
            continue
        a, b = float(model.lowerPositionLimit[jm.idx_q]), float(model.upperPositionLimit[jm.idx_q])
        if a < b:
            lo[k], hi[k] = a, b
    return lo, hi


def torque_limits(spec, limits: ActuatorLimits) -> np.ndarray | None:
    """The per-actuator bound |tau_i| <= bound_i the controller keeps (inf where unlimited), or None.

    Parameters
    ----------
    spec : "urdf", "none", None, float or sequence of float
        ``"urdf"``: the URDF's effort limits (unlimited where it gives none); ``"none"`` / None: no
        limit; a number: the same bound, in N m, for every revolute (or continuous) actuator, the others
        (a prismatic torso in N, base coordinates) keeping the URDF's; a sequence: one per actuator.
    limits : ActuatorLimits

    Raises
    ------
    OptionError
        An unknown word, a negative, zero or non-finite value, a sequence of the wrong length, or a
        value for a robot without actuators (``.option`` "torque_limits", ``.value`` what was given).
    """
    if spec is None or (isinstance(spec, str) and spec == "none"):
        return None
    r = len(limits.names)
    if isinstance(spec, str):
        if spec != "urdf":
            try:
                spec = float(spec)
            except ValueError:
                raise OptionError(f"torque limit must be 'urdf', 'none' or a number of N m, got {spec!r}",
                                  option="torque_limits", value=spec, known=("urdf", "none")) from None
        else:
            bound = np.where(np.isnan(limits.effort), np.inf, limits.effort)
            return None if not np.isfinite(bound).any() else bound
    values = np.atleast_1d(np.asarray(spec, dtype=float))
    if r == 0:
        raise OptionError("a torque limit was given, but the robot has no actuators", option="torque_limits",
                          value=values.tolist())
    if values.size == 1:
        one = float(values[0])
        if not (math.isfinite(one) and one > 0):
            raise OptionError(f"torque limits must be positive numbers (N m), got {one}; use 'none' for no limit",
                              option="torque_limits", value=one)
        urdf = np.where(np.isnan(limits.effort), np.inf, limits.effort)
        return np.where(limits.revolute, one, urdf)
    if values.shape != (r,):
        raise OptionError(f"{values.size} torque limits given for {r} actuators ({', '.join(limits.names)})",
                          option="torque_limits", value=values.tolist())
    if not np.all(np.isfinite(values)) or np.any(values <= 0):
        raise OptionError(f"torque limits must be positive numbers (N m or N), got {values.tolist()}; "
                          "use 'none' for no limit", option="torque_limits", value=values.tolist())
    return values
