"""The free joints' reference: q_d(t), q_d'(t), q_d''(t) of an arm or a torso on the base."""

from __future__ import annotations

import numpy as np

from ..errors import OptionError
from ..model.limits import free_position_limits

__all__ = ["JointTarget"]


class JointTarget:
    """Joint-space reference of the free joints: q_d(t), q_d'(t), q_d''(t), each shape (nf,). Immutable.

    Parameters
    ----------
    fn : callable or None
        ``t -> (q_d, qd_d, qdd_d)``; None holds the joints still, at ``hold``.
    hold : ndarray, shape (nf,), optional
        Positions (rad or m) to hold; None: the controller holds them where its first state has them.
    """

    __slots__ = ("_fn", "_hold")

    def __init__(self, fn=None, hold: np.ndarray | None = None):
        self._fn = fn
        if hold is not None:
            hold = np.array(hold, dtype=float)
            hold.flags.writeable = False
        self._hold = hold

    @property
    def fn(self):
        return self._fn

    @property
    def hold(self) -> np.ndarray | None:
        return self._hold

    def __call__(self, t: float, nf: int, hold: np.ndarray | None = None):
        """(q_d, q_d', q_d'') at t; ``hold`` is used when the target has neither ``fn`` nor ``hold``."""
        if self._fn is not None:
            return self._fn(t)
        q_d = self._hold if self._hold is not None else hold
        if q_d is None:
            raise OptionError("the free joints' hold position is not known yet: give JointTarget(hold=...) or "
                              "build the controller with q_hold=...", option="hold")
        z = np.zeros(nf)
        return q_d, z, z

    @classmethod
    def sinusoids(cls, robot, q_center: np.ndarray, moves: dict[str, tuple[float, float]]) -> JointTarget:
        """q_d,j(t) = c_j + A_j sin(w_j t) for the named free joints, c_j for the others.

        Parameters
        ----------
        robot : Robot
        q_center : ndarray, shape (nq,)
            Configuration whose free-joint positions are the centres c (rad or m).
        moves : dict
            ``joint name -> (amplitude A in rad or m, angular frequency w in rad/s)``.

        Raises
        ------
        OptionError
            A name that is not a free joint (``.known``: the free joints), or a moving joint whose range
            c +- |A| leaves its position limits (``.value``: the joint; the MuJoCo plant, like the robot, would
            stop it at the limit and the base's law would carry the arm's unplanned forces).
        """
        names = robot.free_joint_names
        unknown = sorted(set(moves) - set(names))
        if unknown:
            raise OptionError(f"joint target names {unknown} are not free joints; free joints: {', '.join(names)}",
                              option="moves", value=unknown, known=list(names))
        c = robot.free_positions(q_center)
        A = np.array([moves.get(n, (0.0, 0.0))[0] for n in names], dtype=float)
        w = np.array([moves.get(n, (0.0, 0.0))[1] for n in names], dtype=float)
        lo, hi = free_position_limits(robot)
        for k, n in enumerate(names):
            if n in moves and (c[k] - abs(A[k]) < lo[k] or c[k] + abs(A[k]) > hi[k]):
                raise OptionError(f"joint target {n}: c +- A = [{c[k] - abs(A[k]):.4g}, {c[k] + abs(A[k]):.4g}] "
                                  f"leaves the joint's limits [{lo[k]:.4g}, {hi[k]:.4g}]; lower the amplitude or "
                                  "move the centre", option="moves", value=n)
        Aw, mAww = A * w, -A * w * w  # the products of the derivatives, formed once

        def fn(t):
            wt = w * t
            sw = np.sin(wt)
            return c + A * sw, Aw * np.cos(wt), mAww * sw

        return cls(fn)

