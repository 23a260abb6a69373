"""The bodies the adaptive law estimates: which joint body each changes, their identifiable parameters, gains and
physical sets, found from the rank of the reduced regressor. See docs/adaptive.md ("Identifiability").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from ..errors import GainError, OptionError
from . import regressor as rg

__all__ = ["AdaptedBody", "adapted_bodies", "reduced_samples", "DEFAULT_ADAPT_GAIN", "DEFAULT_PAYLOAD_GAIN",
           "METRIC_LENGTH"]

#: Chassis and link bodies' adaptation gain gamma (Gamma = gamma diag(1, L^2 / 2 per kg m, L^4 per kg m^2)).
DEFAULT_ADAPT_GAIN = 3e5
#: A payload's point-mass gain (1 parameter, kg).
DEFAULT_PAYLOAD_GAIN = 10.0
#: Length scale (m) of the chassis and link metrics and of the pseudo-inertia projection.
METRIC_LENGTH = 0.3
_UNIT_POWER = {"kg": 0, "kg m": 1, "kg m^2": 2}


@dataclass(frozen=True)
class AdaptedBody:
    """One adapted body: which joint body it changes, how, its initial estimate, gain and physical set.

    Attributes
    ----------
    name : str
        "chassis", a link's name, or "payload@LINK".
    joint : int
        The joint whose body it changes (its 10 regressor columns).
    map : ndarray, shape (10, p)
        The joint body's parameter change per unit of each adapted parameter.
    theta0 : ndarray, shape (p,)
        Initial (nominal) values.
    gamma : ndarray, shape (p,)
        Diagonal of Gamma.
    projection : str
        "planar-cone" (m, mcx, mcy, Izz of a planar body), "pseudo-inertia" (the joint body kept physical),
        "nonnegative" (a payload mass).
    names, units : tuple of str
        Each parameter's name ("chassis.m", ...) and unit.
    fixed : tuple of str
        The body's parameters the robot's motion cannot tell apart, kept at nominal.
    gain : float
        gamma as given (Gamma's diagonal is gamma times each parameter's metric scale).
    base : ndarray, shape (10,)
        The joint body's nominal parameters.
    """

    name: str
    joint: int
    map: np.ndarray
    theta0: np.ndarray
    gamma: np.ndarray
    projection: str
    names: tuple
    units: tuple
    fixed: tuple
    gain: float
    base: np.ndarray = field(repr=False)


def reduced_samples(robot, samples: int = 40, seed: int = 0):
    """Random states on the rolling manifold: (q, v, a) with v = R nu, a = R nu' (planar root, constant R)."""
    rng = np.random.default_rng(seed)
    model, R = robot.model, robot.vehicle.constant_null_space
    q0 = robot.neutral()
    out = []
    for _ in range(samples):
        q = pin.integrate(model, q0, rng.uniform(-np.pi, np.pi, model.nv))
        out.append((q, R @ rng.standard_normal(R.shape[1]), R @ rng.standard_normal(R.shape[1])))
    return out


def _stacked_regressor(robot, cols: slice, map10: np.ndarray, states) -> np.ndarray:
    """R^T Y(q, v, a)[:, cols] map10, stacked over ``states``: the reduced dynamics' columns of a body."""
    model, data, R = robot.model, robot.model.createData(), robot.vehicle.constant_null_space
    return np.vstack([R.T @ np.asarray(pin.computeJointTorqueRegressor(model, data, q, v, a))[:, cols] @ map10
                      for q, v, a in states])


def _robot_name(robot) -> str:
    from pathlib import Path

    return Path(str(robot.source.path)).stem


def _link_joint(robot, link: str) -> int:
    model = robot.model
    links = [f.name for f in model.frames if f.type == pin.FrameType.BODY]
    if link not in links:
        raise OptionError(f"--adapt: no link {link!r} in {_robot_name(robot)}; its links: {', '.join(links)}",
                          option="adapt", value=link, known=tuple(links))
    return int(model.frames[model.getFrameId(link, pin.FrameType.BODY)].parentJoint)


def _body_parameters(robot, name: str, joint: int, gamma: float, states) -> AdaptedBody:
    """A joint body's identifiable parameters (named; the rest fixed), by the rank of its reduced regressor."""
    pi0 = robot.model.inertias[joint].toDynamicParameters()
    Ys = _stacked_regressor(robot, rg.joint_columns(joint), np.eye(10), states)
    kept, fixed = rg.column_rank(Ys)
    if not kept:
        raise OptionError(f"--adapt {name}: {_robot_name(robot)}'s motion never moves this body (none of its 10 "
                          "inertial parameters enters the reduced dynamics); adapt another body", option="adapt",
                          value=name)
    units = tuple(rg.PARAMETER_UNITS[i] for i in kept)
    scale = np.array([(METRIC_LENGTH**_UNIT_POWER[u]) ** 2 / (2.0 if u == "kg m" else 1.0) for u in units])
    planar = tuple(kept) == (0, 1, 2, 9)
    E = np.zeros((10, len(kept)))
    E[kept, range(len(kept))] = 1.0
    return AdaptedBody(name, joint, E, pi0[kept].copy(), gamma * scale, "planar-cone" if planar else "pseudo-inertia",
                       tuple(f"{name}.{rg.PARAMETER_NAMES[i]}" for i in kept), units,
                       tuple(f"{name}.{rg.PARAMETER_NAMES[i]}" for i in fixed), float(gamma), pi0)


def adapted_bodies(robot, adapt=("chassis",), gain=None, payload_point=(0.0, 0.0, 0.0)) -> list[AdaptedBody]:
    """The bodies of ``adapt``, checked, with their identifiable parameters and gains.

    Parameters
    ----------
    robot : Robot
    adapt : sequence of str
        "chassis" (the root joint's body), a link's name (its joint's body: everything fixed to it), or
        "payload@LINK" (a point mass at ``payload_point`` in LINK's frame: one parameter, its mass, from 0 kg).
    gain : float, dict or None
        gamma for every body, or {entry: gamma}; default :data:`DEFAULT_ADAPT_GAIN` (bodies) and
        :data:`DEFAULT_PAYLOAD_GAIN` (payloads).
    payload_point : (float, float, float)
        m, in the payload link's frame.

    Raises
    ------
    OptionError
        An unknown link (``.known`` lists the robot's links), a body twice, a body the motion never moves, or no
        body.
    GainError
        A gain that is not a finite number >= 0.
    """
    entries = [a.strip() for a in adapt if a.strip()]
    if not entries:
        raise OptionError("--adapt names no body; give chassis, a link, or payload@LINK", option="adapt",
                          value=list(adapt))
    gains = gain if isinstance(gain, dict) else {}
    unknown = sorted(set(gains) - set(entries))
    if unknown:
        raise OptionError(f"--adapt-gain for {', '.join(unknown)}, which --adapt does not name ({', '.join(entries)})",
                          option="adapt_gain", value=unknown, known=tuple(entries))
    point = np.asarray(payload_point, dtype=float)
    if point.shape != (3,) or not np.all(np.isfinite(point)):
        raise OptionError(f"the payload point must be three finite numbers X,Y,Z (m), got {payload_point!r}",
                          option="payload_point", value=payload_point)
    states = reduced_samples(robot)
    bodies, joints = [], set()
    for entry in entries:
        g = gains.get(entry, None if isinstance(gain, dict) else gain)
        payload = entry.startswith("payload@")
        if g is None:
            g = DEFAULT_PAYLOAD_GAIN if payload else DEFAULT_ADAPT_GAIN
        if isinstance(g, bool) or not isinstance(g, int | float) or not (math.isfinite(g) and g >= 0):
            raise GainError(f"--adapt-gain of {entry} must be a finite number >= 0, got {g!r}", gain="adapt_gain",
                            value=g)
        if payload:
            link = entry.split("@", 1)[1]
            joint = _link_joint(robot, link)
            fr = robot.model.frames[robot.model.getFrameId(link, pin.FrameType.BODY)]
            col = rg.payload_map(fr.placement) @ rg.point_mass_parameters(1.0, point)
            if not np.any(_stacked_regressor(robot, rg.joint_columns(joint), col[:, None], states)):
                raise OptionError(f"--adapt {entry}: a mass at this point never enters {_robot_name(robot)}'s reduced "
                                  "dynamics; adapt a link that moves", option="adapt", value=entry)
            body = AdaptedBody(entry, joint, col[:, None], np.zeros(1), np.array([float(g)]), "nonnegative",
                               (f"{entry}.m",), ("kg",), (), float(g),
                               robot.model.inertias[joint].toDynamicParameters())
        else:
            joint = robot.root_joint_id if entry == "chassis" else _link_joint(robot, entry)
            if joint == 0:
                raise OptionError(f"--adapt {entry}: this link is fixed to the world; it has no body to adapt",
                                  option="adapt", value=entry)
            if joint in joints:
                raise OptionError(f"--adapt {entry}: its body (joint {robot.model.names[joint]}) is adapted twice "
                                  "(a link fixed to another adapted one is part of its body)", option="adapt",
                                  value=entry)
            joints.add(joint)
            body = _body_parameters(robot, entry, joint, float(g), states)
        bodies.append(body)
    return bodies
