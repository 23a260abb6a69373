"""What a control step needs, fixed when the controller is built: read by the Python step and the compiled one.

See docs/controller.md ("The control step") for the step these quantities feed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import VehicleError
from .actuation import ForceAllocation, SteeredAllocation

__all__ = ["ControlPlan", "SteeringPlan", "control_plan", "frame_floats"]


def frame_floats(frame) -> tuple[float, float, float, float, float]:
    """(x0, y0, theta0, cos theta0, sin theta0) of a Frame: what the step's frame change reads."""
    x0, y0, th0 = frame.origin
    return x0, y0, th0, math.cos(th0), math.sin(th0)


def _read_only(a: np.ndarray | None) -> np.ndarray | None:
    if a is not None:
        a.flags.writeable = False
    return a


@dataclass(frozen=True, eq=False)
class SteeringPlan:
    """A steered vehicle's maps as sums over the steering basis
    (:class:`~nonholo_pin.model.steering.SteeringExpansion`).

    Attributes
    ----------
    expansion : SteeringExpansion
    allocation : SteeredAllocation or None
        The square force split as basis sums, where the actuators allow it.
    extra : tuple
        The allocation's stacks and shapes, for :meth:`SteeringExpansion.snapshot`.
    stack : ndarray, shape (5, p)
        Every sum the step refills per angle (the snapshot's layout), read-only.
    yaw_rate_map : ndarray, shape (3,)
        Base body velocity per unit yaw rate of the vehicle frame (the car's base_map_dot direction).
    """

    expansion: object
    allocation: SteeredAllocation | None
    extra: tuple
    stack: np.ndarray
    yaw_rate_map: np.ndarray


@dataclass(frozen=True, eq=False)
class ControlPlan:
    """The control step's fixed data (arrays read-only).

    Attributes
    ----------
    k1, sigma : float
        Sigma1's gain (1/s) and sign(u1d).
    weights : tuple of float
        c_j sigma^j, j = 2..n: the Sigma2 law's weights.
    Kz : ndarray, shape (k,)
        Backstepping gains, 1/s.
    Kq : float
        Free joints' position gain, 1/s.
    body : bool
        The model's velocity is the body-frame one (planar root).
    P, R : ndarray or None
        Constant projection nu = P v_b (k, nv) and null space v_b = R nu (nv, k), where the wheels sit on the base.
    K : ndarray or None
        Constant force split [tau; lambda] = K w_b ((r + m), nv), where B in body coordinates is constant.
    varying_allocation : bool
        The split depends on the state (steered wheels, or a base actuated in world axes on the x-y-yaw root).
    r, m, nf, k : int
        Actuators, constraint rows, free joints, motion directions (2 + nf).
    bounds : tuple of float or None
        |tau_i| <= bounds[i] (inf: unlimited); None for the ideal law.
    frame : tuple of 5 floats or None
        :func:`frame_floats` of the reference's frame, None where it is the world's.
    vehicle_offset : tuple of 3 floats
        The vehicle frame in the base frame (m, m, rad).
    free_law : ndarray, shape (3, 5), or None
        (u_c,f; z_f; nu'_f) = free_law (q_f; q_f'; q_d; q_d'; q_d'') when every free joint has one Kz.
    views : tuple of slice
        Where x, y, u, u_c, z, x_d sit in the one array a step logs them in.
    steering : SteeringPlan or None
    """

    k1: float
    sigma: float
    weights: tuple
    Kz: np.ndarray
    Kq: float
    body: bool
    P: np.ndarray | None
    R: np.ndarray | None
    K: np.ndarray | None
    varying_allocation: bool
    r: int
    m: int
    nf: int
    k: int
    bounds: tuple | None
    frame: tuple | None
    vehicle_offset: tuple
    free_law: np.ndarray | None
    views: tuple
    steering: SteeringPlan | None

    def free_joint_law(self, qf, qfd, q_d, qd_d, qdd_d, nu_dot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(u_c,f, z_f) of the free joints' law at their positions qf, rates qfd and targets (q_d, q_d', q_d'')
        (each (nf,)), writing their nu'_f into ``nu_dot[2:]``: one 3 x 5 map when they share one Kz
        (:attr:`free_law`), else u_c,f = q_d' - Kq (q_f - q_d), z_f = q_f' - u_c,f and
        nu'_f = q_d'' - Kq (q_f' - q_d') - Kz_f z_f."""
        if self.free_law is not None:
            uc_f, z_f, nu_dot[2:] = self.free_law.dot(np.array((qf, qfd, q_d, qd_d, qdd_d)))
        else:
            Kq = self.Kq
            uc_f = qd_d - Kq * (qf - q_d)
            z_f = qfd - uc_f
            nu_dot[2:] = (qdd_d - Kq * (qfd - qd_d)) - self.Kz[2:] * z_f
        return uc_f, z_f


def _free_law(Kq: float, kz: np.ndarray) -> np.ndarray | None:
    """The free joints' law as one 3 x 5 map, when they share one Kz:
    u_c,f = q_d' - Kq (q_f - q_d),  z_f = q_f' - u_c,f,  nu'_f = q_d'' - Kq (q_f' - q_d') - Kz z_f."""
    if not kz.size or not np.all(kz == kz[0]):
        return None
    Kz = float(kz[0])
    return np.array([[-Kq, 0.0, Kq, 1.0, 0.0],
                     [Kq, 1.0, -Kq, -1.0, 0.0],
                     [-Kq * Kz, -(Kq + Kz), Kq * Kz, Kq + Kz, 1.0]])


def _steering_plan(robot, B: np.ndarray, base_in_world: bool) -> SteeringPlan | None:
    ex = robot.vehicle.steering_expansion
    if ex is None:
        return None
    allocation = None
    if not base_in_world:
        try:
            allocation = SteeredAllocation(ex, B)
        except VehicleError:
            allocation = None
    extra = () if allocation is None else ((allocation.F_stack, (robot.nv, robot.nv)),
                                           (allocation.T_stack, (B.shape[1], ex.k)))
    yaw = robot.vehicle.yaw_rate_map
    return SteeringPlan(ex, allocation, extra, _read_only(ex.stack(extra)), _read_only(np.array(yaw, dtype=float)))


def control_plan(robot, reference, gains, sigma: float, Kz: np.ndarray, Kq: float, B: np.ndarray,
                 allocation: ForceAllocation, torque_bound: np.ndarray | None) -> ControlPlan:
    """The :class:`ControlPlan` of a controller on ``robot`` tracking ``reference`` (its checked parameters)."""
    body = robot.root_coordinates.body_frame_velocity
    base_actuated = bool(np.any(B[:3]))
    # B in body coordinates depends on the heading only where the base is actuated and the model's velocity is
    # not the body's (x-y-yaw root)
    varying = not robot.constant or (base_actuated and not body)
    nf = len(robot.free_indices)
    k, n = 2 + nf, reference.transform.n
    views = (slice(0, n), slice(n, 2 * n), slice(2 * n, 2 * n + k), slice(2 * n + k, 2 * n + 2 * k),
             slice(2 * n + 2 * k, 2 * n + 3 * k), slice(2 * n + 3 * k, 3 * n + 3 * k))
    steering = None if robot.constant else _steering_plan(robot, B, base_actuated and not body)
    return ControlPlan(
        k1=float(gains.k1), sigma=float(sigma), weights=tuple(gains.weights(sigma).tolist()),
        Kz=_read_only(np.array(Kz, dtype=float)), Kq=float(Kq), body=body,
        P=robot.vehicle.constant_projection, R=robot.vehicle.constant_null_space,
        K=None if varying else allocation.K, varying_allocation=varying,
        r=B.shape[1], m=robot.m, nf=nf, k=k,
        bounds=None if torque_bound is None else tuple(float(b) for b in torque_bound),
        frame=None if reference.frame.identity else frame_floats(reference.frame),
        vehicle_offset=tuple(float(o) for o in robot.vehicle.offset),
        free_law=_read_only(_free_law(float(Kq), np.asarray(Kz, dtype=float)[2:])) if nf else None,
        views=views, steering=steering)
