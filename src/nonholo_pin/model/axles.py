"""Axle geometry: two wheels' midpoint, lateral direction and track, whether they are one axle, which is left, and
the base's velocity per unit motion of a vehicle frame offset from it. Shared by the vehicle classes and their
recognition. See docs/model.md ("Vehicles").
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["axle_geometry", "coaxial_reason", "left_right", "offset_map", "coaxial_groups"]


def axle_geometry(a, b):
    """(midpoint (2,), unit lateral (2,) from b to a, track) of two wheels given by centre/axis arrays."""
    lat = a.centre[:2] - b.centre[:2]
    track = float(np.linalg.norm(lat))
    return 0.5 * (a.centre[:2] + b.centre[:2]), (lat / track if track > 0 else lat), track


def coaxial_reason(a, b) -> str | None:
    """Why two wheels (anything with ``centre``, ``axis``, ``joint``) are not one axle, or None."""
    _, lat, track = axle_geometry(a, b)
    if track < 1e-6:
        return f"needs its two wheels on one axle, but {a.joint!r} and {b.joint!r} are at the same place"
    for w in (a, b):
        if abs(abs(w.axis[:2] @ lat) - 1.0) > 1e-6:
            return (f"needs its two wheels on one axle, but {a.joint!r} and {b.joint!r} are not coaxial (axis of "
                    f"{w.joint!r}: {np.round(w.axis, 4).tolist()}, line between centres: {np.round(lat, 4).tolist()})")
    return None


def left_right(a, b, forward_hint):
    """(left, right, forward unit (2,)) of an axle: forward is the perpendicular on the side of ``forward_hint``."""
    _, lat, _ = axle_geometry(a, b)
    fwd = np.array([lat[1], -lat[0]])  # lat points to a's side; fwd x lat = +z means a is on the left
    if fwd @ forward_hint < 0:
        return b, a, -fwd
    return a, b, fwd


def offset_map(offset) -> np.ndarray:
    """Base body velocity (vx, vy, omega) per unit (v, omega) of the vehicle frame; shape (3, 2).

    The base origin sits at -m from the vehicle origin (m = offset[:2], base frame), so its velocity
    is v f + omega e_z x (-m), f the vehicle's forward direction.
    """
    mx, my, phi0 = offset
    return np.array([[math.cos(phi0), my], [math.sin(phi0), -mx], [0.0, 1.0]])



def coaxial_groups(wheels) -> list[list]:
    """The wheels grouped by the line their axis lies on (coaxial groups, in the order met)."""
    groups: list[list] = []
    for w in wheels:
        for g in groups:
            if coaxial_reason(g[0], w) is None:
                g.append(w)
                break
        else:
            groups.append([w])
    return groups
