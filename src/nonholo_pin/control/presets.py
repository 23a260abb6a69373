"""Shipped references by name and the named robots' joint presets: data for the command line and examples."""

from __future__ import annotations

from ..errors import OptionError, VehicleError
from .joint_target import JointTarget
from .references import Circle, SinePath

__all__ = ["REFERENCES", "make_reference", "references_for", "joint_preset", "JOINT_PRESETS"]

#: Shipped references: name -> (chained form kind the vehicle is asked for, class, its CLI parameters).
_SHIPPED = {
    "circle": ("heading", Circle, ("speed", "radius")),
    "sine": ("x-aligned", SinePath, ("speed", "amplitude", "wavenumber")),
}
REFERENCES = tuple(_SHIPPED) + ("path",)


def references_for(vehicle) -> list[str]:
    """Names of the shipped references whose chained form the vehicle can use."""
    out = []
    for name, (kind, _, _) in _SHIPPED.items():
        try:
            vehicle.transform(kind)
        except VehicleError:
            continue
        out.append(name)
    return out


def make_reference(name: str, *, speed: float | None = None, radius: float | None = None,
                   amplitude: float | None = None, wavenumber: float | None = None, vehicle=None,
                   origin=(0.0, 0.0, 0.0), path=None):
    """A shipped reference by name, in the chained form the vehicle gives for it.

    ``"circle"`` needs a heading form (differential drive), ``"sine"`` an x-aligned one (the
    differential drive's n = 3 form, the car's n = 4 form). ``origin`` = (x m, y m, theta rad): the
    pose of the frame the reference is defined in. Without ``vehicle``: the differential drive's forms.

    Raises
    ------
    OptionError
        Unknown name (``.known``: the references), a non-positive radius, or ``"path"`` without a file.
    VehicleError
        The vehicle has no chained form for this reference (the message lists those that fit).
    """
    if name == "path":
        return _path_reference(path, speed, vehicle, origin)
    if name not in _SHIPPED:
        raise OptionError(f"unknown reference {name!r}; choose one of {', '.join(REFERENCES)}", option="reference",
                          value=name, known=REFERENCES)
    kind, cls, params = _SHIPPED[name]
    given = {"speed": speed, "radius": radius, "amplitude": amplitude, "wavenumber": wavenumber}
    kw = {k: given[k] for k in params if given[k] is not None}
    if "radius" in kw and not kw["radius"] > 0:
        raise OptionError(f"circle radius must be positive (m), got {kw['radius']}", option="radius",
                          value=kw["radius"])
    if vehicle is not None:
        try:
            kw["transform"] = vehicle.transform(kind)
        except VehicleError as exc:
            raise VehicleError(f"{exc}. References that fit a {vehicle.name}: {', '.join(references_for(vehicle))} "
                               "(--reference)", reference=name) from None
    return cls(origin=tuple(float(o) for o in origin), **kw)


def _path_reference(path, speed, vehicle, origin):
    """A :class:`~nonholo_pin.control.path.PathReference` from a CSV file for the vehicle; ``origin`` is the
    pose of the frame the file's coordinates are given in."""
    if path is None:
        raise OptionError("--reference path needs --path FILE (a CSV of x, y waypoints or t, x, y[, theta] poses)",
                          option="path")
    from .path import PathReference

    return PathReference.from_csv(path, vehicle=vehicle, speed=speed, placement=tuple(float(o) for o in origin))


#: TIAGo's arm "home" pose (rad) and a smooth torso/arm motion (amplitude rad or m, frequency rad/s) inside the
#: URDF's joint limits (arm_1 [0, 2.75], arm_2 [-1.57, 1.09], arm_4 [-0.39, 2.36], arm_5 +-2.09; arm_6, at 1.37 of
#: its 1.41, is held): a target past a limit is one the robot, and the MuJoCo plant, cannot follow.
TIAGO_HOME = {"torso_lift_joint": 0.15, "arm_1_joint": 0.2, "arm_2_joint": -1.34, "arm_3_joint": -0.2,
              "arm_4_joint": 1.94, "arm_5_joint": -1.57, "arm_6_joint": 1.37, "arm_7_joint": 0.0}
TIAGO_MOTION = {"torso_lift_joint": (0.05, 0.4), "arm_1_joint": (0.15, 0.5), "arm_2_joint": (0.2, 0.7),
                "arm_4_joint": (0.3, 0.6), "arm_5_joint": (0.4, 0.9)}
#: Joint presets of the named robots: (centre positions, moves). Data only; the controller is generic.
JOINT_PRESETS = {"tiago": (TIAGO_HOME, TIAGO_MOTION), "tiago_no_hand": (TIAGO_HOME, TIAGO_MOTION),
                 "tiago_dual": ({}, {})}


def joint_preset(robot, name: str | None = None):
    """(q_joints, JointTarget or None) for a robot's preset arm motion; (None, None) if it has none.

    The preset is looked up by ``name``, default the robot's URDF file name (``tiago.urdf`` -> ``"tiago"``),
    so a robot loaded by its path gets the same preset as by its name.
    """
    name = name if name in JOINT_PRESETS else robot.source.path.stem
    if name not in JOINT_PRESETS or not robot.free_indices:
        return None, None
    centre, moves = JOINT_PRESETS[name]
    q = robot.neutral()
    for jn, val in centre.items():
        jm = robot.model.joints[robot.model.getJointId(jn)]
        q[jm.idx_q] = val
    try:
        return q, JointTarget.sinusoids(robot, q, moves)
    except OptionError as e:  # the user did not choose these moves: say whose they are and the way out
        raise OptionError(f"{robot.source.path}: the preset arm motion of '{name}' does not fit this description: "
                          f"{e}; hold the joints (--hold-joints on the command line) or give a JointTarget of "
                          "your own", option="hold_joints", value=name) from e


