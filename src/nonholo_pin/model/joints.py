"""Where each joint sits in (q, v): base, wheel spins, steering, and the free joints (an arm, a head), whose rates are
appended to the vehicle's inputs nu with an identity block in R. See docs/model.md ("The robot").
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

__all__ = ["JointLayout"]


class JointLayout:
    """Index layout of a model with a planar base (velocity indices 0..2 are the base).

    Parameters
    ----------
    model : pinocchio.Model
    spin : sequence of int
        Velocity indices of the wheel spin joints.
    steering : sequence of int
        Velocity indices of the steering joints.

    Attributes
    ----------
    spin, steering, free : list of int
        Velocity indices; ``free`` in model order.
    free_joint_ids : list of int
        Pinocchio joint ids of the free joints.
    free_names : list of str
    others : list of int
        Every velocity index that is not a wheel spin (base, steering, free).
    """

    def __init__(self, model: pin.Model, spin: Sequence[int], steering: Sequence[int]):
        self.model = model
        self.spin = list(spin)
        self.steering = list(steering)
        taken = set(self.spin) | set(self.steering)
        self.free_joint_ids = [
            j for j in range(1, model.njoints) if model.joints[j].idx_v >= 3 and model.joints[j].idx_v not in taken
        ]
        self.free = [model.joints[j].idx_v for j in self.free_joint_ids]
        self.free_names = [model.names[j] for j in self.free_joint_ids]
        self.others = [i for i in range(model.nv) if i not in set(self.spin)]
        one_coord = all(model.joints[j].nq == 1 for j in self.free_joint_ids)
        self._free_idx_q = (np.array([model.joints[j].idx_q for j in self.free_joint_ids], dtype=int)
                            if one_coord else None)

    @property
    def nf(self) -> int:
        """Number of free joints."""
        return len(self.free)

    def free_positions(self, q: np.ndarray) -> np.ndarray:
        """Positions (rad or m) of the free joints, shape (nf,); unbounded joints' angles by atan2."""
        if self._free_idx_q is not None:  # all one-coordinate joints: one fancy index
            return q[self._free_idx_q]
        out = np.empty(self.nf)
        for k, j in enumerate(self.free_joint_ids):
            jm = self.model.joints[j]
            out[k] = np.arctan2(q[jm.idx_q + 1], q[jm.idx_q]) if jm.nq == 2 else q[jm.idx_q]
        return out

    def set_free_positions(self, q: np.ndarray, positions: np.ndarray) -> np.ndarray:
        """Copy of q with the free joints at ``positions`` (nf,)."""
        q = np.array(q, dtype=float)
        for j, p in zip(self.free_joint_ids, positions):
            jm = self.model.joints[j]
            if jm.nq == 2:
                q[jm.idx_q : jm.idx_q + 2] = np.cos(p), np.sin(p)
            else:
                q[jm.idx_q] = p
        return q

    def velocity_labels(self) -> list[str]:
        """Joint name (or ``root_vx``, ``root_vy``, ``root_omega``) of every velocity index."""
        model = self.model
        labels = ["root_vx", "root_vy", "root_omega"]
        for j in range(1, model.njoints):
            jm = model.joints[j]
            if jm.idx_v >= 3:
                labels.extend([model.names[j]] * jm.nv)
        return labels
