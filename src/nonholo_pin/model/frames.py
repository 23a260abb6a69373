"""Planar frames: a vehicle state seen from the frame a reference is defined in, so that the chained coordinates do
not depend on where the task sits. See docs/method.md ("Frame invariance").
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["Frame", "WORLD"]


class Frame:
    """A planar frame given by its pose ``origin = (x0, y0, theta0)`` in the world (m, m, rad)."""

    __slots__ = ("origin", "identity", "_x0", "_y0", "_th0", "_c", "_s")

    def __init__(self, origin=(0.0, 0.0, 0.0)):
        o = tuple(float(v) for v in origin)
        if len(o) != 3 or not all(math.isfinite(v) for v in o):
            from ..errors import TrajectoryError

            raise TrajectoryError(f"origin must be three finite numbers (x m, y m, theta rad), got {origin!r}",
                                  value=origin)
        self.origin = o
        self._x0, self._y0, self._th0 = o
        self._c, self._s = math.cos(o[2]), math.sin(o[2])
        self.identity = o == (0.0, 0.0, 0.0)

    def to_local(self, s: np.ndarray) -> np.ndarray:
        """State (x, y, th, ...) in the world -> in this frame; shape (k,) or (N, k)."""
        if self.identity:
            return s
        out = np.array(s, dtype=float)
        dx, dy = out[..., 0] - self._x0, out[..., 1] - self._y0
        out[..., 0] = self._c * dx + self._s * dy
        out[..., 1] = -self._s * dx + self._c * dy
        out[..., 2] = out[..., 2] - self._th0
        return out

    def to_world(self, s: np.ndarray) -> np.ndarray:
        """State (x, y, th, ...) in this frame -> in the world; shape (k,) or (N, k)."""
        if self.identity:
            return s
        out = np.array(s, dtype=float)
        x, y = out[..., 0].copy(), out[..., 1].copy()
        out[..., 0] = self._x0 + self._c * x - self._s * y
        out[..., 1] = self._y0 + self._s * x + self._c * y
        out[..., 2] = out[..., 2] + self._th0
        return out

    def __repr__(self) -> str:
        return f"Frame(origin={self.origin})"


WORLD = Frame()
