"""A tracking scenario end to end: reference check, law, plant, simulation, logged arrays, summary.

The layers meet here: the law is handed to the simulator as a plain callable (each control step recorded on the
way) and the logs become arrays and a summary with units in every name (:mod:`.run_arrays`).
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field, replace

import numpy as np

from ..control.controller import MotionForceController
from ..control.feasibility import (
    DEFAULT_FRICTION_MARGIN,
    DEFAULT_NORMAL_FLOOR,
    FeasibilityFilter,
    check_feasibility_options,
    feasibility_problem,
)
from ..control.force_reference import ConstraintForceAlongReference
from ..control.references import check_reference
from ..errors import OptionError, SimulationError
from ..model.loads import GroundLoads, ground_loads, stance_text
from ..model.perturb import perturbed_robot
from .faults import Faults, SampledController, SensorNoise, check_faults
from .plant_options import KKTPlantOptions, MujocoPlantOptions, PlantOptions, check_plant_options
from .run_arrays import contact_arrays, contact_summary, limits_summary, run_summary, tracking_arrays
from .simulator import check_timing, simulate

__all__ = ["TrackingRun", "Faults", "initial_state", "check_run", "run_tracking", "KKTPlantOptions",
           "MujocoPlantOptions",
           "DEFAULT_FRICTION", "DEFAULT_FRICTION_MARGIN", "DEFAULT_NORMAL_FLOOR"]

#: Tyre-ground friction coefficient assumed when none is given (rubber on dry concrete is about 0.8).
DEFAULT_FRICTION = 0.8


def initial_state(robot, reference, offset=(0.0, 0.5, 0.3), q_joints=None) -> tuple[np.ndarray, np.ndarray]:
    """Start at the reference pose at t = 0 plus ``offset`` = (dx m, dy m, dth rad), world frame, at rest.

    ``q_joints`` (nq,) places the other joints (default: neutral).
    """
    x_d, _, _ = reference.evaluate(0.0)
    s = np.array(reference.pose(x_d), dtype=float)
    s[:3] += offset  # a steering angle, if any, starts at the reference's
    return robot.configuration_from_state(s, q_joints), np.zeros(robot.nv)


@dataclass
class TrackingRun:
    """A finished run: arrays at the instants t_k (see :func:`run_tracking`) and a summary dict."""

    arrays: dict[str, np.ndarray]
    summary: dict
    robot: object = field(repr=False)
    controller: object = field(repr=False)


#: Where each keyword of the former run_tracking went (a caller that still passes one is told).
_MOVED = {
    **{k: "the controller: run_tracking(robot, reference, MotionForceController(robot, reference, "
          f"{k}=...))" for k in ("gains", "Kz", "actuated", "force_reference", "joint_target", "torque_limits",
                                 "kernel")},
    **{k: f"the plant options: plant=KKTPlantOptions({k}=...)" for k in ("baumgarte", "rk4")},
    "contact_timeconst": "the plant options: plant=MujocoPlantOptions(contact_timeconst=...)",
    **{k: f"the faults: faults=Faults({k}=...)" for k in ("plant_mass_scale", "plant_com_shift", "control_rate_hz",
                                                           "sensor_noise", "seed")},
}


def check_run(robot, reference, duration: float, dt: float, friction: float = DEFAULT_FRICTION):
    """What :func:`run_tracking` checks before anything is built, in its order; (GroundLoads or None, ReferenceCheck).

    A robot whose supports cannot carry it (a description without its casters) is warned about: its normal forces
    are not computed (GroundLoads None), the run goes on.

    Raises
    ------
    SimulationError
        friction not a positive finite number, bad timing.
    VehicleError
        The reference's chained form does not fit the robot's vehicle.
    TrajectoryError
        The reference breaks Assumption 1 or 2 over the horizon.
    """
    if not (np.isfinite(friction) and friction > 0):
        raise SimulationError(f"friction coefficient mu must be a positive number, got {friction}; e.g. 0.8 "
                              "(rubber on concrete), 0.02 (ice)", option="friction", value=friction)
    check_timing(duration, dt)
    loads, stance = ground_loads(robot)
    if loads is None:
        warnings.warn(f"{stance}. The run goes on without normal forces: no friction use, slip or tip-over is "
                      "predicted", UserWarning, stacklevel=3)
    robot.vehicle.check_transform(reference.transform)
    return loads, check_reference(reference, duration, dt)


def run_tracking(robot, reference, controller=None, plant: PlantOptions | None = None, *, duration: float = 25.0,
                 dt: float = 1e-3, offset=(0.0, 0.5, 0.3), q0: np.ndarray | None = None,
                 q_joints: np.ndarray | None = None, faults: Faults | None = None,
                 friction: float = DEFAULT_FRICTION, sampling: str = "zoh", progress=None, feasibility: str = "on",
                 friction_margin: float = DEFAULT_FRICTION_MARGIN, normal_floor: float = DEFAULT_NORMAL_FLOOR,
                 **moved) -> TrackingRun:
    """Run a tracking law on a simulated plant and log it.

    Parameters
    ----------
    robot : Robot
    reference : Reference
    controller : MotionForceController or a baseline built on one, optional
        The law (built for ``robot`` and ``reference``). Default: the paper's law with its default gains and the
        URDF's torque limits, ``MotionForceController(robot, reference, torque_limits="urdf")``. A controller whose
        free joints have no hold position yet holds them where the run starts.
    plant : PlantOptions, optional
        How to build the plant: :class:`KKTPlantOptions` (default, the ideal constrained plant) or
        :class:`MujocoPlantOptions` (MuJoCo's friction contacts; the ``mujoco`` extra).
    duration, dt : float
        s.
    offset : (float, float, float)
        Start = reference pose at t = 0 plus (dx m, dy m, dth rad), world frame, at rest (ignored when ``q0``
        is given).
    q0 : ndarray, optional
        Initial configuration (at rest), instead of the reference pose plus ``offset``.
    q_joints : ndarray, optional
        Configuration giving the initial positions of the joints other than the base.
    faults : Faults, optional
        Model mismatch, sampling and sensor noise between the plant and the law.
    friction : float
        Tyre-ground friction coefficient mu: friction use and slip prediction (the ideal plant never slips); on
        the MuJoCo plant, also the contacts' friction.
    sampling : {"zoh", "stage"}
        The law held over each step (default) or evaluated at every RK4 stage (:func:`simulate`).
    progress : callable, optional
        ``progress(k, N)``: k of the N steps done (every ceil(N / 1000) steps and after the last).
    feasibility : {"on", "off"}
        "on" (default): the paper law's torque goes through the feasibility filter
        (:class:`~nonholo_pin.control.feasibility.FeasibilityFilter`, docs/feasibility.md): the torque closest
        to it that keeps the controller's actuator bounds, every wheel within its friction cone and every support
        above its normal-force floor. Where the filter cannot be built (no stance, steered wheels, the x-y-yaw
        root, actuators on the base, a baseline law) the run goes on without it and ``summary["feasibility_reason"]``
        says why. "off": the law as it is (its own clipping to the bounds).
    friction_margin : float
        The filter's cones keep (1 - margin) mu, in [0, 1).
    normal_floor : float
        The filter keeps every support's normal force above this fraction of its static share, in [0, 1).

    Returns
    -------
    TrackingRun
        ``arrays``: t (N+1,) s; q (N+1, nq); v (N+1, nv); tau (N+1, r) N m; generalized_force (N+1, nv) = B tau
        in the model's v coordinates; lam, lam_controller, lam_d (N+1, m) N (simulator's, controller's,
        desired); x, x_d, y (N+1, n); z (N+1, k); pose, pose_d (N+1, 3) (x m, y m, th rad); position_error
        (N+1,) m; heading_error (N+1,) rad; constraint_violation (N+1,) m/s = |J v|; normal_force (N+1,
        supports) N (the plant's masses; ``summary["supports"]`` order; negative: that support would lift);
        friction_use (N+1, wheels) = |f_t| / (mu N); saturated (N+1,) bool (with the filter: it changed tau).

    Raises
    ------
    VehicleError
        The robot's supports cannot carry it (fewer than three, or all on one line).
    SimulationError
        friction not a positive finite number, bad timing or faults, a diverging state.
    OptionError
        A controller built for another robot or reference, a keyword of the former signature (the message
        says where it went), or a ``plant`` that is not plant options.

    Examples
    --------
    >>> import nonholo_pin as nh
    >>> robot = nh.load_robot("diffdrive")
    >>> circle = nh.Circle(radius=1.0, speed=0.5)
    >>> run = nh.run_tracking(robot, circle, duration=2.0)
    >>> run.summary["plant"], run.summary["controller"]
    ('kkt', 'paper')
    """
    if moved:
        where = "; ".join(f"{k} goes to {_MOVED.get(k, 'nowhere: run_tracking has no such option')}" for k in moved)
        raise OptionError(f"run_tracking takes built objects and option dataclasses: {where}",
                          option=", ".join(moved))
    check_feasibility_options(feasibility, friction_margin, normal_floor)
    loads, ref_check = check_run(robot, reference, duration, dt, friction)
    plant = check_plant_options(plant)
    if q0 is None:
        q0, v0 = initial_state(robot, reference, offset, q_joints)
    else:
        v0 = np.zeros(robot.nv)
    law = MotionForceController(robot, reference, torque_limits="urdf") if controller is None else controller
    paper = law.paper
    if paper.robot is not robot or paper.reference is not reference:
        raise OptionError("the controller was built for another robot or reference than the run's; build it with "
                          "the robot and reference given to run_tracking", option="controller", value=law.name)
    for c in (paper, law):  # free joints held where the run starts, unless the caller set them
        if c.nf and c.hold_position is None:
            c.hold_position = robot.free_positions(np.asarray(q0, dtype=float)).copy()
    lam_d_of_t = paper.force_reference or ConstraintForceAlongReference(paper, q0)
    feasible = _Feasible(robot, loads, law, feasibility, friction, friction_margin, normal_floor)
    wiring = _Faults(robot, law, faults or Faults(), dt, sampling, feasible.step)
    sim_plant = plant.build(wiring.plant_robot, paper.B, friction)
    outputs = []
    step, measure = wiring.step, wiring.measure

    def control(t, q, v):
        out = step(t, *measure(q, v)) if measure is not None else step(t, q, v)
        outputs.append(out)
        return out.tau

    start = time.perf_counter()
    log = simulate(sim_plant, control, q0, v0, duration, dt, progress=progress, sampling=sampling,
                   stage_controller=feasible.stage or law)
    # the paper law's outputs share one array per step (MotionForceController.step); a baseline's do not
    arrays = tracking_arrays(robot, reference, paper, log, outputs, lam_d_of_t, shared_views=law is paper)
    # the supports carry the plant's masses: under model mismatch, its own balance (the plant's URDF)
    plant_loads = loads if loads is None or wiring.plant_robot is robot else GroundLoads(wiring.plant_robot)
    arrays.update(contact_arrays(wiring.plant_robot, plant_loads, log, friction, paper.B))
    arrays["saturated"] = np.array([o.saturated for o in outputs], dtype=bool)
    arrays.update(log.extra)
    law_arrays = getattr(law, "log_arrays", None)  # a law's own states (the adaptive law's estimates)
    if law_arrays is not None:
        arrays.update(law_arrays(outputs))
    wall = time.perf_counter() - start
    summary = run_summary(robot, reference, paper, arrays, ref_check, duration, dt, offset, wall, sampling)
    summary.update(limits_summary(paper, loads, arrays, friction))
    summary["stance"] = stance_text(robot, loads)
    summary["snapped_joints"] = [{"joint": x.joint, "angle_rad": x.angle_rad} for x in robot.snapped
                                 if x.joint is not None]
    summary.update(wiring.summary())
    law_summary = getattr(law, "summary_fields", None)  # a baseline's gains, the adaptive law's estimates
    if law_summary is not None:
        summary.update(law_summary(wiring.plant_robot))
    summary.update(feasible.summary())
    summary["plant"] = log.plant
    summary["linkage_fit_error_rad"] = sim_plant.linkage_fit_error_rad
    if log.plant != "kkt":
        summary.update(contact_summary(arrays))
    if hasattr(reference, "summary"):  # a path's length, curvature, re-anchorings
        summary.update(reference.summary())
    if hasattr(reference, "waypoints"):
        arrays["waypoints"] = np.asarray(reference.waypoints, dtype=float)
    if reference.anchor_times:
        arrays["anchor_times"] = np.asarray(reference.anchor_times, dtype=float)
    return TrackingRun(arrays=arrays, summary=summary, robot=robot, controller=law)


class _Faults:
    """What stands between the plant and the law: model mismatch, sampling, sensor noise."""

    def __init__(self, robot, law, faults: Faults, dt: float, sampling: str, step=None):
        # every value checked before anything is built (a bad one names its option)
        self.record = {"controller": law.name, **check_faults(
            faults.plant_mass_scale, faults.plant_com_shift, faults.control_rate_hz, faults.sensor_noise, dt,
            sampling, faults.seed, faults.plant_payload)}
        self.record.pop("control_period_steps", None)
        self.record["sensor_noise_units"] = ["m", "rad", "m/s or rad/s"]  # standard deviations of each
        com_shift, noise = tuple(self.record["plant_com_shift_m"]), tuple(self.record["sensor_noise"])
        payload = self.record["plant_payload"]
        self.plant_robot = robot
        if faults.plant_mass_scale != 1.0 or any(com_shift) or payload is not None:
            self.plant_robot = perturbed_robot(robot, faults.plant_mass_scale, com_shift,
                                               None if payload is None else (payload["link"], payload["mass_kg"],
                                                                             payload["xyz_m"]))
        self.step = step or law.step
        if faults.control_rate_hz is not None:
            self.step = SampledController(self.step, faults.control_rate_hz, dt)
        self.measure = None
        if any(noise):
            self.measure = SensorNoise(robot, noise, faults.seed).measure

    def summary(self) -> dict:
        return dict(self.record)


class _Feasible:
    """The law's step through the feasibility filter where it is on and can be built; else the law's own."""

    def __init__(self, robot, loads, law, mode: str, friction: float, margin: float, floor: float):
        self.filter, self.step, self.stage = None, None, None
        self.mode, self.reason = mode, "feasibility='off'"
        if mode != "on":
            return
        paper = law.paper
        self.reason = (f"{type(law).__name__} keeps its own torque bound (a baseline, the adaptive or the integral "
                       "law): the filter wraps the paper's law only" if law is not paper
                       else feasibility_problem(robot, loads, paper.B))
        if self.reason is not None:
            return
        filt = self.filter = FeasibilityFilter(robot, loads, paper.B, paper.torque_bound, mu=friction, margin=margin,
                                               floor_fraction=floor)
        inner = paper.unbounded().step  # the filter keeps the actuator box itself, direction kept

        def step(t, q, v):
            out = inner(t, q, v)
            tau, lam, changed = filt(q, v, out.tau)
            if changed:
                out = replace(out, tau=tau, lam=lam, saturated=True)
            return out

        def stage(t, q, v):
            return filt(q, v, inner(t, q, v).tau, count=False)[0]

        self.step, self.stage = step, stage

    def summary(self) -> dict:
        if self.filter is not None:
            return self.filter.summary()
        return {"feasibility": "off", "feasibility_reason": self.reason, "feasibility_changed_fraction": None,
                "feasibility_scaled_fraction": None, "feasibility_qp_fraction": None,
                "feasibility_infeasible_fraction": None, "feasibility_infeasible_steps": None,
                "feasibility_max_violation_N": None, "feasibility_friction_margin": None,
                "feasibility_normal_floor": None}
