"""Saving a run: ``run.npz`` (arrays) and ``summary.json``, each written atomically.

Each file is written to a temporary file in the target directory, flushed to disk, then renamed
over the final name, so a reader never sees a half-written file and a failed run leaves nothing.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import numpy as np

__all__ = ["save_run", "atomic_write"]


def atomic_write(path: Path, write) -> Path:
    """Write ``path`` by ``write(file_object)`` into a temporary sibling, then rename it over ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o644)  # mkstemp makes 0600; a result file is for everyone to read
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def save_run(run, out_dir: str | os.PathLike) -> tuple[Path, Path]:
    """Write ``out_dir/run.npz`` and ``out_dir/summary.json``; returns both paths."""
    out = Path(out_dir)
    npz = atomic_write(out / "run.npz", lambda fh: np.savez_compressed(fh, **run.arrays))
    text = json.dumps(run.summary, indent=2, sort_keys=False).encode("utf-8")
    js = atomic_write(out / "summary.json", lambda fh: fh.write(text))
    return npz, js
