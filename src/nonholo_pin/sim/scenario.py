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

import numpy as np

from ..control.controller import MotionForceController
from ..control.force_reference import ConstraintForceAlongReference
from ..control.references import check_reference
from ..errors import NonholoError, SimulationError
from ..model.loads import GroundLoads
from .constrained_plant import ConstrainedPlant
from .run_arrays import contact_arrays, contact_summary, limits_summary, run_summary, tracking_arrays
from .simulator import check_timing, simulate

__all__ = ["TrackingRun", "initial_state", "run_tracking", "make_plant", "PLANTS", "DEFAULT_FRICTION"]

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
        See :class:`nonholo_pin.control.controller.MotionForceController`. Without ``force_reference`` the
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
        :func:`nonholo_pin.sim.simulator.simulate`).
    torque_limits : "urdf", "none", None, float or sequence of float
        Actuator bounds kept by the controller (default: the URDF's effort limits); see
        :class:`nonholo_pin.control.controller.MotionForceController`.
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
    arrays = tracking_arrays(robot, reference, paper, log, outputs, lam_d_of_t, shared_views=faults.law is paper)
    # the supports carry the plant's masses: under model mismatch, its own balance (the plant's URDF)
    plant_loads = loads if faults.plant_robot is robot else GroundLoads(faults.plant_robot)
    arrays.update(contact_arrays(faults.plant_robot, plant_loads, log, friction, paper.B))
    arrays["saturated"] = np.array([o.saturated for o in outputs], dtype=bool)
    arrays.update(log.extra)
    wall = time.perf_counter() - start
    summary = run_summary(robot, reference, paper, arrays, ref_check, duration, dt, offset, wall, sampling)
    summary.update(limits_summary(paper, loads, arrays, friction))
    summary.update(faults.summary())
    summary["plant"] = log.plant
    if log.plant != "kkt":
        summary.update(contact_summary(arrays))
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


