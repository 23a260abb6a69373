"""Mesh files read for their geometry (supports, mesh wheels): vertices in metres, with trimesh."""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

from ..errors import RobotLoadError

__all__ = ["mesh_vertices"]


@functools.lru_cache(maxsize=64)
def mesh_vertices(path: str) -> np.ndarray:
    """Vertices (n, 3) of a mesh file in metres (a DAE's unit applied), read-only."""
    import trimesh

    try:
        loaded = trimesh.load(path, process=False)
    except Exception as exc:  # trimesh raises assorted types for unreadable files
        raise RobotLoadError(f"cannot read mesh {path}: {exc}", path=path) from exc
    units = getattr(loaded, "units", None)
    if isinstance(loaded, trimesh.Scene):
        if not loaded.geometry:
            raise RobotLoadError(f"mesh {path} holds no geometry", path=path)
        loaded = loaded.to_geometry() if hasattr(loaded, "to_geometry") else loaded.dump(concatenate=True)
    vertices = np.asarray(getattr(loaded, "vertices", np.zeros((0, 3))), dtype=float)
    if len(vertices) == 0:
        raise RobotLoadError(f"mesh {path} has no vertices", path=path)
    if units and Path(path).suffix.lower() == ".dae":
        vertices = vertices * trimesh.units.unit_conversion(units, "meters")
    vertices = vertices.copy()
    vertices.flags.writeable = False
    return vertices
