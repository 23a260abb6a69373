"""What the simulator drives: a plant whose state is read in the robot model's (q, v)."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

__all__ = ["Plant"]


class Plant(ABC):
    """What :func:`simulate` drives: a robot whose state is read in the robot model's (q, v).

    Attributes
    ----------
    robot : Robot
        The model whose coordinates the state is read in (and the controller's robot).
    B : ndarray, shape (nv, r)
        Actuation matrix: tau (r,) acts as the generalized force B tau.
    name : str
        ``"kkt"`` or ``"mujoco"`` (recorded in the summary as ``plant``).
    extra_fields : tuple of str
        Names of the per-step arrays :meth:`extra` returns (logged in ``SimulationLog.extra``).
    linkage_fit_error_rad : float or None
        How far the plant's own steering linkage departs from the model's (a fitted stand-in, rad), or None where it
        holds the model's (the ideal plant) or the robot has none.
    """

    name: str = "plant"
    extra_fields: tuple[str, ...] = ()
    linkage_fit_error_rad: float | None = None

    @abstractmethod
    def reset(self, q: np.ndarray, v: np.ndarray) -> None:
        """Put the plant at the configuration q (nq,) and velocity v (nv,), model coordinates."""

    @abstractmethod
    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """The current (q (nq,), v (nv,)) in the robot model's coordinates."""

    @abstractmethod
    def step(self, tau: np.ndarray, dt: float, torque_at=None, t: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Advance by dt (s) under tau (r,) held over the step; return (a (nv,), lambda (m,)).

        a is the acceleration and lambda the contact force on the constraint rows (N, same order and
        signs as the controller's lambda), both at the state the step started from. ``torque_at(t, q, v)``,
        where a plant supports it, samples the torque at intermediate stages.
        """

    def extra(self) -> tuple[np.ndarray, ...]:
        """Per-step arrays named by ``extra_fields``, for the step just taken (default: none)."""
        return ()

    def constraint_velocity(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """J(q) v (m,), m/s: the contact points' velocity along the rolling rows (slip on a friction plant)."""
        return self.robot.constraint_jacobian(q) @ v

    def constraint_velocity_many(self, Q: np.ndarray, V: np.ndarray) -> np.ndarray:
        """:meth:`constraint_velocity` at N states: Q (N, nq), V (N, nv) -> (N, m), m/s (row by row here)."""
        out = np.empty((len(Q), self.robot.m))
        for k, (q, v) in enumerate(zip(Q, V)):
            out[k] = self.constraint_velocity(q, v)
        return out


