"""A tracking scenario end to end: reference check, controller, simulation, logged arrays, summary.

The layers meet here and only here: the scenario builds the controller and the plant, hands the
controller to the simulator as a plain callable (recording each control step on the way), and turns
the logs into arrays and a summary with units in every name.

Post-processing works on whole columns, so that it costs a small fraction of the simulation: the
logged ControlOutput fields are stacked once per field (the paper law's x, y, u, u_c, z, x_d are views of
one array per step: that array is stacked once, by one buffer join), the poses and the free joints'
positions are read from Q (N + 1, nq) at once, lambda_d along the reference is
:meth:`ConstraintForceAlongReference.many` (one batched RNEA), and the normal forces are one batched
RNEA of the free-flyer model. The per-sample implementations they replaced are kept
(:func:`_arrays_per_sample`, :func:`_contact_arrays_per_sample`) as the tests' oracle. What is left
of a run's cost after the simulation is mostly those two RNEA batches, one pass over the recorded
outputs per stacked field, and freeing the recorded outputs when the run returns.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from itertools import repeat
from operator import attrgetter, is_

import numpy as np

from ..control.controller import ConstraintForceAlongReference, MotionForceController, joint_targets_many
from ..control.references import Circle, SinePath, check_reference
from ..errors import NonholoError, SimulationError, VehicleError
from ..model.chained import wrap_angle
from ..model.friction import friction_use, wheel_forces
from ..model.loads import GroundLoads
from .simulator import ConstrainedPlant, check_timing, simulate

__all__ = ["TrackingRun", "make_reference", "references_for", "initial_state", "run_tracking", "make_plant",
           "REFERENCES", "PLANTS"]

#: Shipped references: name -> (chained form kind the vehicle is asked for, class, its CLI parameters).
_SHIPPED = {
    "circle": ("heading", Circle, ("speed", "radius")),
    "sine": ("x-aligned", SinePath, ("speed", "amplitude", "wavenumber")),
}
REFERENCES = tuple(_SHIPPED) + ("path",)
#: Tyre-ground friction coefficient assumed when none is given (rubber on dry concrete is about 0.8).
DEFAULT_FRICTION = 0.8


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
    NonholoError
        Unknown name, or a non-positive radius.
    VehicleError
        The vehicle has no chained form for this reference (the message lists those that fit).
    """
    if name == "path":
        return _path_reference(path, speed, vehicle, origin)
    if name not in _SHIPPED:
        raise NonholoError(f"unknown reference {name!r}; choose one of {', '.join(REFERENCES)}")
    kind, cls, params = _SHIPPED[name]
    given = {"speed": speed, "radius": radius, "amplitude": amplitude, "wavenumber": wavenumber}
    kw = {k: given[k] for k in params if given[k] is not None}
    if "radius" in kw and not kw["radius"] > 0:
        raise NonholoError(f"circle radius must be positive (m), got {kw['radius']}")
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
        raise NonholoError("--reference path needs --path FILE (a CSV of x, y waypoints or t, x, y[, theta] poses)")
    from ..control.path import PathReference

    return PathReference.from_csv(path, vehicle=vehicle, speed=speed, placement=tuple(float(o) for o in origin))


def initial_state(robot, reference, offset=(0.0, 0.5, 0.3), q_joints=None) -> tuple[np.ndarray, np.ndarray]:
    """Start at the reference pose at t = 0 plus ``offset`` = (dx m, dy m, dth rad), world frame, at rest.

    ``q_joints`` (nq,) places the other joints (default: neutral).
    """
    x_d, _, _ = reference.evaluate(0.0)
    s = np.array(reference.pose(x_d), dtype=float)
    s[:3] += offset  # a steering angle, if any, starts at the reference's
    return robot.configuration_from_state(s, q_joints), np.zeros(robot.nv)


#: TIAGo's arm "home" pose (rad) and a smooth torso/arm motion (amplitude rad or m, frequency rad/s).
TIAGO_HOME = {"torso_lift_joint": 0.15, "arm_1_joint": 0.2, "arm_2_joint": -1.34, "arm_3_joint": -0.2,
              "arm_4_joint": 1.94, "arm_5_joint": -1.57, "arm_6_joint": 1.37, "arm_7_joint": 0.0}
TIAGO_MOTION = {"torso_lift_joint": (0.05, 0.4), "arm_1_joint": (0.3, 0.5), "arm_2_joint": (0.2, 0.7),
                "arm_4_joint": (0.3, 0.6), "arm_6_joint": (0.4, 0.9)}
#: Joint presets of the named robots: (centre positions, moves). Data only; the controller is generic.
JOINT_PRESETS = {"tiago": (TIAGO_HOME, TIAGO_MOTION), "tiago_no_hand": (TIAGO_HOME, TIAGO_MOTION),
                 "tiago_dual": ({}, {})}


def joint_preset(robot, name: str | None = None):
    """(q_joints, JointTarget or None) for a robot's preset arm motion; (None, None) if it has none.

    The preset is looked up by ``name``, default the robot's URDF file name (``tiago.urdf`` -> ``"tiago"``),
    so a robot loaded by its path gets the same preset as by its name.
    """
    name = name if name in JOINT_PRESETS else robot.source.path.stem
    from ..control.controller import JointTarget

    if name not in JOINT_PRESETS or not robot.free_indices:
        return None, None
    centre, moves = JOINT_PRESETS[name]
    q = robot.neutral()
    for jn, val in centre.items():
        jm = robot.model.joints[robot.model.getJointId(jn)]
        q[jm.idx_q] = val
    return q, JointTarget.sinusoids(robot, q, moves)


@dataclass
class TrackingRun:
    """A finished run: arrays at the instants t_k (see :func:`run_tracking`) and a summary dict."""

    arrays: dict[str, np.ndarray]
    summary: dict
    robot: object = field(repr=False)
    controller: object = field(repr=False)


def run_tracking(
    robot,
    reference,
    *,
    duration: float = 25.0,
    dt: float = 1e-3,
    offset=(0.0, 0.5, 0.3),
    gains=None,
    Kz=10.0,
    actuated=None,
    force_reference=None,
    joint_target=None,
    baumgarte: float = 10.0,
    progress=None,
    q0: np.ndarray | None = None,
    q_joints: np.ndarray | None = None,
    sampling: str = "zoh",
    torque_limits="urdf",
    friction: float = DEFAULT_FRICTION,
    plant: str = "kkt",
    contact_timeconst: float | None = None,
    controller: str = "paper",
    plant_mass_scale: float = 1.0,
    plant_com_shift=(0.0, 0.0),
    control_rate_hz: float | None = None,
    sensor_noise=(0.0, 0.0, 0.0),
    seed: int = 0,
    rk4: str = "auto",
    kernel: str = "auto",
) -> TrackingRun:
    """Run a tracking controller (the paper's by default) on a simulated plant.

    Parameters
    ----------
    robot : Robot
    reference : Circle, SinePath or UserReference
    duration, dt : float
        s.
    offset : (float, float, float)
        Start = reference pose at t = 0 plus (dx m, dy m, dth rad), world frame, at rest
        (ignored when ``q0`` is given).
    gains, Kz, actuated, force_reference, joint_target
        See :class:`nonholo_pin.controller.MotionForceController`. Without ``force_reference`` the
        logged lambda_d is the constraint force along the reference (constrained inverse dynamics).
    baumgarte : float
        Simulator's k_b, 1/s.
    progress : callable, optional
        ``progress(k, N)``: k of the N steps done (every ceil(N / 1000) steps and after the last:
        :func:`simulate`).
    q0 : ndarray, optional
        Initial configuration (at rest), instead of the reference pose plus ``offset``.
    q_joints : ndarray, optional
        Configuration giving the initial positions of the joints other than the base.
    sampling : {"zoh", "stage"}
        Controller held over each step (default), or evaluated at every RK4 stage (see
        :func:`nonholo_pin.simulator.simulate`).
    torque_limits : "urdf", "none", None, float or sequence of float
        Actuator bounds kept by the controller (default: the URDF's effort limits); see
        :class:`nonholo_pin.controller.MotionForceController`.
    friction : float
        Tyre-ground friction coefficient mu used to report friction use and predict slip (the ideal
        plant itself never slips); on the MuJoCo plant, also the contacts' friction.
    plant : {"kkt", "mujoco"}
        The ideal constrained plant (:class:`ConstrainedPlant`) or MuJoCo's friction contacts
        (``MujocoPlant``; the ``mujoco`` extra); the controller and the outputs are the same.
    contact_timeconst : float, optional
        MuJoCo's contact time constant, s (default: the plant's; it sets the steady creep on a turn).
    controller : str
        ``"paper"`` (:class:`MotionForceController`) or a baseline of
        :data:`nonholo_pin.control.baselines.CONTROLLERS` (``"fierro-lewis"``, ``"kinematic-pid"``).
    plant_mass_scale, plant_com_shift : float, (float, float)
        Model mismatch: the plant's URDF with masses and inertias scaled and the chassis centre of
        mass moved by (dx, dy) m; the controller keeps the nominal model.
    control_rate_hz : float, optional
        The controller sampled at this rate (zero-order hold) while the plant steps at 1/dt; default 1/dt.
    sensor_noise : (float, float, float)
        Standard deviations of Gaussian noise on the measured position (m), heading (rad) and
        velocities (m/s, rad/s), drawn from ``seed``.
    rk4 : {"auto", "compiled", "python"}
        The ideal plant's RK4 step (:class:`ConstrainedPlant`): the compiled one where installed and
        applicable (``"auto"``), required, or the Python one; the same step to rounding.
    kernel : {"auto", "compiled", "python"}
        The paper controller's step (:class:`MotionForceController`), likewise: compiled where installed and
        fitting the robot, required, or the Python one; the same step to rounding.

    Returns
    -------
    TrackingRun
        ``arrays``: t (N+1,) s; q (N+1, nq); v (N+1, nv); tau (N+1, r) N m; generalized_force
        (N+1, nv) = B tau in the model's v coordinates; lam, lam_controller, lam_d (N+1, m) N
        (simulator's, controller's, desired); x, x_d, y (N+1, n); z (N+1, k); pose, pose_d (N+1, 3)
        (x m, y m, th rad); position_error (N+1,) m; heading_error (N+1,) rad;
        constraint_violation (N+1,) m/s = |J v|; normal_force (N+1, supports) N (the plant's masses: with a mass or COM
        mismatch, the perturbed robot's balance; ``summary["supports"]``
        order; negative: that support would lift); friction_use (N+1, wheels) = |f_t| / (mu N);
        saturated (N+1,) bool.

    Raises
    ------
    VehicleError
        The robot's supports cannot carry it (fewer than three, or all on one line).
    SimulationError
        friction not a positive finite number, bad timing, a diverging state.
    """
    if not (np.isfinite(friction) and friction > 0):
        raise SimulationError(f"friction coefficient mu must be a positive number, got {friction}; e.g. 0.8 "
                              "(rubber on concrete), 0.02 (ice)", friction=friction)
    check_timing(duration, dt)
    loads = GroundLoads(robot)
    robot.vehicle.check_transform(reference.transform)
    ref_check = check_reference(reference, duration, dt)
    if q0 is None:
        q0, v0 = initial_state(robot, reference, offset, q_joints)
    else:
        v0 = np.zeros(robot.nv)
    paper = MotionForceController(
        robot, reference, gains=gains, Kz=Kz, actuated=actuated, force_reference=force_reference,
        joint_target=joint_target, q_hold=q0, torque_limits=torque_limits, kernel=kernel,
    )
    lam_d_of_t = force_reference or ConstraintForceAlongReference(paper, q0)
    faults = _Faults(robot, paper, controller, plant_mass_scale, plant_com_shift, control_rate_hz, sensor_noise,
                     seed, dt, sampling)
    sim_plant = make_plant(plant, faults.plant_robot, paper.B, baumgarte=baumgarte, friction=friction,
                           contact_timeconst=contact_timeconst, rk4=rk4)
    outputs = []
    step, measure = faults.step, faults.measure

    def control(t, q, v):
        out = step(t, *measure(q, v)) if measure is not None else step(t, q, v)
        outputs.append(out)
        return out.tau

    start = time.perf_counter()
    log = simulate(sim_plant, control, q0, v0, duration, dt, progress=progress, sampling=sampling,
                   stage_controller=faults.law)
    # the paper law's outputs share one array per step (MotionForceController.step); a baseline's do not
    arrays = _arrays(robot, reference, paper, log, outputs, lam_d_of_t, shared_views=faults.law is paper)
    # the supports carry the plant's masses: under model mismatch, its own balance (the plant's URDF)
    plant_loads = loads if faults.plant_robot is robot else GroundLoads(faults.plant_robot)
    arrays.update(_contact_arrays(faults.plant_robot, plant_loads, log, friction, paper.B))
    arrays["saturated"] = np.array([o.saturated for o in outputs], dtype=bool)
    arrays.update(log.extra)
    wall = time.perf_counter() - start
    summary = _summary(robot, reference, paper, arrays, ref_check, duration, dt, offset, wall, sampling)
    summary.update(_limits_summary(paper, loads, arrays, friction))
    summary.update(faults.summary())
    summary["plant"] = log.plant
    if log.plant != "kkt":
        summary.update(_contact_summary(arrays))
    if hasattr(reference, "summary"):  # a path's length, curvature, re-anchorings
        summary.update(reference.summary())
    if hasattr(reference, "waypoints"):
        arrays["waypoints"] = np.asarray(reference.waypoints, dtype=float)
    if reference.anchor_times:
        arrays["anchor_times"] = np.asarray(reference.anchor_times, dtype=float)
    return TrackingRun(arrays=arrays, summary=summary, robot=robot, controller=faults.law)


PLANTS = ("kkt", "mujoco")


def make_plant(name: str, robot, B: np.ndarray, *, baumgarte: float = 10.0, friction: float = DEFAULT_FRICTION,
               contact_timeconst: float | None = None, rk4: str = "auto"):
    """The simulated plant by name: ``"kkt"`` (ideal rolling constraints) or ``"mujoco"`` (friction contacts).

    ``rk4`` chooses the ideal plant's RK4 step (:class:`ConstrainedPlant`); the MuJoCo plant has its own.

    Raises
    ------
    NonholoError
        An unknown name, or ``"mujoco"`` without the ``mujoco`` extra installed (the message names the
        ``pip install`` that fixes it).
    """
    if name == "kkt":
        return ConstrainedPlant(robot, B, baumgarte, rk4=rk4)
    if name == "mujoco":
        if rk4 != "auto":
            raise NonholoError(f"rk4={rk4!r} chooses the ideal plant's step; the MuJoCo plant steps with MuJoCo")
        from .mujoco_plant import MujocoPlant  # its constructor names the pip install when mujoco is missing

        kw = {} if contact_timeconst is None else {"contact_timeconst": contact_timeconst}
        return MujocoPlant(robot, B, friction=friction, **kw)
    raise NonholoError(f"unknown plant {name!r}; choose one of {', '.join(PLANTS)}")


def _contact_summary(arrays) -> dict:
    """A friction plant's slip and the predicted vs measured contact forces."""
    from .mujoco_plant import contact_report

    report = contact_report(arrays["t"], arrays["lam_controller"], arrays["contact_force"], arrays["wheel_slip"],
                            normal_predicted=arrays.get("normal_force"),
                            normal_measured=arrays.get("measured_normal_force"))
    # any other body on the ground (a chassis that sank on a soft contact, a tipped robot) is not the
    # robot the controller models
    report["max_stray_contact_force_N"] = float(np.max(arrays["stray_contact_force"], initial=0.0))
    return report


class _Faults:
    """What stands between the plant and the law: model mismatch, sampling, sensor noise; and the law."""

    def __init__(self, robot, paper, controller, mass_scale, com_shift, rate_hz, noise, seed, dt, sampling):
        from .faults import check_faults

        # every value checked before anything is built (a bad one names its option)
        self.record = {"controller": controller, **check_faults(mass_scale, com_shift, rate_hz, noise, dt, sampling,
                                                                 seed)}
        self.record.pop("control_period_steps", None)
        self.record["sensor_noise_units"] = ["m", "rad", "m/s or rad/s"]  # standard deviations of each
        com_shift, noise = tuple(self.record["plant_com_shift_m"]), tuple(self.record["sensor_noise"])
        if controller == "paper":
            self.law = paper
        else:
            from ..control.baselines import make_controller

            self.law = make_controller(controller, paper)
            g = self.law.gains
            self.record["baseline_gains"] = {"bandwidth_per_s": g.bandwidth, "kx_per_s": g.kx, "ky_per_m2": g.ky,
                                             "kth_per_m": g.kth, "K4_per_s": [float(k) for k in np.atleast_1d(g.K4)]}
        self.plant_robot = robot
        if mass_scale != 1.0 or any(com_shift):
            from ..model.perturb import perturbed_robot

            self.plant_robot = perturbed_robot(robot, mass_scale, com_shift)
        self.step = self.law.step
        if rate_hz is not None:
            from .faults import SampledController

            self.step = SampledController(self.law.step, rate_hz, dt)
        self.measure = None
        if any(noise):
            from .faults import SensorNoise

            self.measure = SensorNoise(robot, noise, seed).measure

    def summary(self) -> dict:
        return dict(self.record)


#: The ControlOutput fields logged per instant, and those the paper law makes views of one array.
_OUTPUT_FIELDS = ("lam", "x", "x_d", "y", "z", "u", "u_c")
_VIEW_FIELDS = ("x", "y", "u", "u_c", "z", "x_d")


def _view_layout(out, names) -> dict[str, slice] | None:
    """Where each named field of one ControlOutput sits in the 1-D array they are all views of, or None."""
    base = out.x.base
    if not (isinstance(base, np.ndarray) and base.ndim == 1 and base.dtype == float and base.flags.c_contiguous):
        return None
    start = base.__array_interface__["data"][0]
    layout = {}
    for name in names:
        f = getattr(out, name)
        if f.base is not base or f.ndim != 1 or f.strides != (base.itemsize,):
            return None
        i = (f.__array_interface__["data"][0] - start) // base.itemsize
        layout[name] = slice(i, i + f.size)
    return layout


def _join_rows(rows: list) -> np.ndarray | None:
    """``np.array(rows)`` for float64 1-D C-contiguous arrays of one length, by one buffer join (about half the
    cost of np.array's conversion row by row), or None if the rows are not that (a strided row cannot be
    joined; rows of another length or item size do not add up)."""
    try:
        buf = bytearray().join(rows)
    except (TypeError, ValueError, BufferError):
        return None
    width = rows[0].size
    if len(buf) != 8 * width * len(rows):
        return None
    return np.frombuffer(buf, dtype=float).reshape(len(rows), width)


def _stack_outputs(outputs, shared_views: bool) -> dict[str, np.ndarray]:
    """The ControlOutput fields of :data:`_OUTPUT_FIELDS` stacked over the steps, each (N + 1, .).

    ``shared_views``: the outputs come from :meth:`MotionForceController.step`, whose x, y, u, u_c, z and x_d
    are views of one float64 array per step at fixed places and whose lambda is float64: that array is then
    stacked once (checked: the first output's layout, and every output's x and x_d on one array) and sliced,
    and both are stacked by :func:`_join_rows`.
    """
    cols = {}
    layout = _view_layout(outputs[0], _VIEW_FIELDS) if shared_views and outputs else None
    if layout is not None:
        bases = list(map(attrgetter("x.base"), outputs))
        ends = map(attrgetter("x_d.base"), outputs)
        if all(map(is_, bases, ends)) and all(map(isinstance, bases, repeat(np.ndarray))):
            flat = _join_rows(bases)
            if flat is not None:
                cols = {name: flat[:, sl] for name, sl in layout.items()}  # views: disjoint columns of one array
        lam = _join_rows(list(map(attrgetter("lam"), outputs)))
        if lam is not None:
            cols["lam"] = lam
    for name in _OUTPUT_FIELDS:
        if name not in cols:
            cols[name] = np.array([getattr(o, name) for o in outputs])
    return cols


def _arrays(robot, reference, controller, log, outputs, lam_d_of_t,
            shared_views: bool = False) -> dict[str, np.ndarray]:
    """The logged arrays of :func:`run_tracking` from the simulation log and the control outputs."""
    cols = _stack_outputs(outputs, shared_views)
    pose = robot.vehicle_poses(log.q)
    # the reference at the plant's instants (a law sampled below 1/dt holds its own x_d between samples)
    pose_d = reference.poses_at(log.t, reference.evaluate_many(log.t)[0])[:, :3]
    targets = joint_targets_many(controller, log.t) if controller.nf else None
    if isinstance(lam_d_of_t, ConstraintForceAlongReference):
        # the same controller's targets are lambda_d's too (its q_template only stands in for an unset hold)
        lam_d = lam_d_of_t.many(log.t, targets if lam_d_of_t.c is controller else None)
    else:  # a user's force reference: a callable of t
        lam_d = np.array([lam_d_of_t(t) for t in log.t])
    joint_error = np.zeros((len(log.t), 0))
    if controller.nf:
        joint_error = robot.free_positions_many(log.q) - targets[0]
    return {
        "t": log.t,
        "q": log.q,
        "v": log.v,
        "tau": log.tau,
        "generalized_force": log.tau @ controller.B.T,
        "lam": log.lam,
        "lam_controller": cols["lam"],
        "lam_d": lam_d,
        "x": cols["x"],
        "x_d": cols["x_d"],
        "y": cols["y"],
        "z": cols["z"],
        "u": cols["u"],
        "u_c": cols["u_c"],
        "pose": pose,
        "pose_d": pose_d,
        "position_error": np.hypot(pose[:, 0] - pose_d[:, 0], pose[:, 1] - pose_d[:, 1]),
        "heading_error": wrap_angle(pose[:, 2] - pose_d[:, 2]),
        "constraint_violation": np.linalg.norm(log.jv, axis=1),
        "constraint_velocity_rows": log.jv,
        "joint_error": joint_error,
    }


def _contact_arrays(robot, loads, log, friction, B) -> dict[str, np.ndarray]:
    """Normal forces at every support (spatial balance) and each wheel's friction use."""
    base = None
    if np.any(B[:3]):  # actuators on the base coordinates push at the base origin, not the ground
        F = log.tau @ B.T
        if robot.root_coordinates.body_frame_velocity:  # f_b = T^T f with T = I
            base = F[:, :3]
        else:
            base = np.array([robot.body_force(q, f)[:3] for q, f in zip(log.q, F)])
    normal = loads.normal_forces_many(log.q, log.v, log.a, base)
    k = len(robot.wheels)  # the wheels come first among the supports
    forces = wheel_forces(robot.constraints, log.lam, normal[:, :k])
    return {"normal_force": normal, "friction_use": friction_use(forces, normal[:, :k], friction)}


def _arrays_per_sample(robot, reference, controller, log, outputs, lam_d_of_t) -> dict[str, np.ndarray]:
    """:func:`_arrays` instant by instant (the implementation it replaced; the tests' oracle)."""
    stack = lambda name: np.array([getattr(o, name) for o in outputs])  # noqa: E731
    x_d = stack("x_d")
    pose = np.array([robot.vehicle_pose(q) for q in log.q])
    # the reference at the plant's instants (a law sampled below 1/dt holds its own x_d between samples)
    pose_d = reference.poses_at(log.t, reference.evaluate_many(log.t)[0])[:, :3]
    lam_d = np.array([lam_d_of_t(t) for t in log.t])
    joint_error = np.zeros((len(log.t), 0))
    if controller.nf:
        qf = np.array([robot.free_positions(q) for q in log.q])
        qf_d = np.array([controller.joint_reference(t)[0] for t in log.t])
        joint_error = qf - qf_d
    return {
        "t": log.t,
        "q": log.q,
        "v": log.v,
        "tau": log.tau,
        "generalized_force": log.tau @ controller.B.T,
        "lam": log.lam,
        "lam_controller": stack("lam"),
        "lam_d": lam_d,
        "x": stack("x"),
        "x_d": x_d,
        "y": stack("y"),
        "z": stack("z"),
        "u": stack("u"),
        "u_c": stack("u_c"),
        "pose": pose,
        "pose_d": pose_d,
        "position_error": np.hypot(pose[:, 0] - pose_d[:, 0], pose[:, 1] - pose_d[:, 1]),
        "heading_error": wrap_angle(pose[:, 2] - pose_d[:, 2]),
        "constraint_violation": np.linalg.norm(log.jv, axis=1),
        "constraint_velocity_rows": log.jv,
        "joint_error": joint_error,
    }


def _contact_arrays_per_sample(robot, loads, log, friction, B) -> dict[str, np.ndarray]:
    """:func:`_contact_arrays` instant by instant (the implementation it replaced; the tests' oracle)."""
    base = None
    if np.any(B[:3]):  # actuators on the base coordinates push at the base origin, not the ground
        F = log.tau @ B.T
        base = np.array([robot.body_force(q, f)[:3] for q, f in zip(log.q, F)])
    normal = loads.normal_forces_per_sample(log.q, log.v, log.a, base)
    k = len(robot.wheels)  # the wheels come first among the supports
    forces = wheel_forces(robot.constraints, log.lam, normal[:, :k])
    return {"normal_force": normal, "friction_use": friction_use(forces, normal[:, :k], friction)}


def _limits_summary(controller, loads, a, friction) -> dict:
    lim = controller.limits
    tau = a["tau"]
    bound = controller.torque_bound
    finite = ~np.isnan(lim.effort)
    ratio = float(np.max(np.abs(tau[:, finite]) / lim.effort[finite])) if finite.any() and tau.size else None
    speed = np.abs(a["v"] @ controller.B)  # each actuated coordinate's rate (B has unit columns)
    vfinite = ~np.isnan(lim.velocity)
    vratio = float(np.max(speed[:, vfinite] / lim.velocity[vfinite])) if vfinite.any() and speed.size else None
    use = a["friction_use"]
    held = np.isfinite(use)
    tip = bool((a["normal_force"] < 0).any())
    return {
        "supports": loads.names,
        "actuators": lim.names,
        "torque_limits": lim.as_json(),
        "torque_limit_units": lim.units,
        "torque_limits_applied": None if bound is None else [None if not np.isfinite(b) else float(b) for b in bound],
        "peak_torque_Nm": float(np.abs(tau[:, lim.revolute]).max()) if lim.revolute.any() else 0.0,
        "peak_torque_ratio": ratio,
        "saturated_fraction": float(np.mean(a["saturated"])),
        "velocity_limits": [None if np.isnan(x) else float(x) for x in lim.velocity],
        "peak_velocity_ratio": vratio,
        "min_normal_force_N": float(a["normal_force"].min()),
        "peak_friction_use": float(use[held].max()) if held.any() else None,
        "friction_coefficient": float(friction),
        "slip_predicted": bool((use > 1.0).any()),
        "tip_over_predicted": tip,
    }


def _summary(robot, reference, controller, a, ref_check, duration, dt, offset, wall, sampling) -> dict:
    N = a["t"].size
    last_quarter = slice(int(0.75 * (N - 1)), N)
    g = controller.gains
    return {
        "robot": str(robot.source.path),
        "root": robot.root,
        "vehicle": robot.vehicle.name,
        "reference": reference.name,
        "transform": reference.transform.name,
        "reference_origin": list(reference.frame.origin),
        "chained_dim": reference.transform.n,
        "chained_units": list(reference.transform.units),
        "duration_s": duration,
        "dt_s": dt,
        "steps": N - 1,
        "sampling": sampling,
        "offset": list(map(float, offset)),
        "k1_per_s": g.k1,
        "poles_s_time": [float(p) for p in np.real(g.poles)],
        "c": [float(c) for c in g.c],
        "Kz_per_s": [float(k) for k in controller.Kz],
        "force_case": controller.allocation.case,
        "assumption1_D": ref_check.D,
        "assumption1_T": ref_check.T,
        "designed_slowest_rate_per_s": g.slowest_rate(abs(ref_check.D) - ref_check.T),
        "final_position_error_m": float(a["position_error"][-1]),
        "final_heading_error_rad": float(abs(a["heading_error"][-1])),
        "rms_position_error_m": float(np.sqrt(np.mean(a["position_error"] ** 2))),
        "final_chained_error_norm": float(np.linalg.norm(a["y"][-1])),
        "final_z_norm": float(np.linalg.norm(a["z"][-1])),
        "max_force_error_N": float(np.abs(a["lam"][last_quarter] - a["lam_d"][last_quarter]).max()),
        "max_lambda_mismatch_N": float(np.abs(a["lam"] - a["lam_controller"]).max()),
        "max_constraint_violation": float(a["constraint_violation"].max()),
        "final_joint_error_max": float(np.abs(a["joint_error"][-1]).max()) if a["joint_error"].size else 0.0,
        "constraint_labels": robot.constraint_labels,
        "wall_time_s": wall,
        "realtime_factor": duration / wall,
    }
