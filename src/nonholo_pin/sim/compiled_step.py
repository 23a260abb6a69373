"""The compiled RK4 step of a constant-J plant: ``_rk4_kernel``, built at install time by hatch_build.py.

:meth:`ConstrainedPlant._rk4_constant <nonholo_pin.sim.simulator.ConstrainedPlant._rk4_constant>` in one C++
call (DESIGN.md section 8: its cost is Python's small calls between Pinocchio's, not Pinocchio). The kernel
owns a copy of the model, rebuilt from the Python model's joints, placements, inertias, armature and gravity:
a model changed after the plant was made is not seen by it.

It exists only where the wheel was built with a C++ compiler; :func:`unavailable_reason` says why not
otherwise, and the plant then takes its Python step (the same RK4 step, rounded differently).
"""

from __future__ import annotations

import functools
import hashlib
import importlib
from pathlib import Path

import numpy as np

from ..errors import SimulationError

try:  # import_module: a missing module says "No module named ...", not a circular-import guess
    _rk4_kernel = importlib.import_module(f"{__package__}._rk4_kernel")
except ImportError as exc:  # a pure wheel (no compiler at install time, or NONHOLO_PIN_COMPILE=0)
    _rk4_kernel = None
    _IMPORT_ERROR = str(exc)
else:
    _IMPORT_ERROR = None

# Pinocchio's joint models (JointModel.shortname()) the kernel rebuilds, by its names for them
JOINT_TYPES = {
    "JointModelPlanar": "planar",
    "JointModelRX": "rx", "JointModelRY": "ry", "JointModelRZ": "rz",
    "JointModelRUBX": "rubx", "JointModelRUBY": "ruby", "JointModelRUBZ": "rubz",
    "JointModelPX": "px", "JointModelPY": "py", "JointModelPZ": "pz",
    "JointModelRevoluteUnaligned": "revolute_unaligned", "JointModelPrismaticUnaligned": "prismatic_unaligned",
}


_SOURCE = Path(__file__).with_name("_rk4_kernel.cpp")


@functools.cache
def _source_sha256() -> str | None:
    """The sha256 of the kernel's source beside this module (None where it is not shipped); read once, not per
    plant."""
    return hashlib.sha256(_SOURCE.read_bytes()).hexdigest() if _SOURCE.is_file() else None


def unavailable_reason() -> str | None:
    """None if the compiled step can be used, else why not (and what to do)."""
    if _rk4_kernel is None:
        return (f"the compiled RK4 step is not installed ({_IMPORT_ERROR}); reinstall with a C++ compiler on PATH "
                "(pip install . builds it unless NONHOLO_PIN_COMPILE=0)")
    digest = _source_sha256()
    if digest is not None and digest != _rk4_kernel.source_sha256:
        return f"the compiled RK4 step is older than {_SOURCE}; reinstall the package to rebuild it"
    return None


def constant_jacobian_rk4(model, B: np.ndarray, J: np.ndarray, baumgarte: float, lie: bool):
    """The compiled RK4 step for a constant constraint Jacobian.

    Parameters
    ----------
    model : pinocchio.Model
        Joints of the types in :data:`JOINT_TYPES`; with ``lie``, joint 1 is the planar root.
    B : ndarray, shape (nv, r)
        Actuation matrix.
    J : ndarray, shape (m, nv)
        The constant constraint Jacobian (body-frame velocity), rows independent.
    baumgarte : float
        k_b in 1/s: gamma = k_b J v.
    lie : bool
        Whether the root block's stage rates get the Lie-group correction k = Jr(delta)^-1 v.

    Returns
    -------
    kernel
        ``kernel.step(q, v, tau, dt) -> (q+, v+, a_1, lambda_1)``, shapes (nq,), (nv,), (nv,), (m,).

    Raises
    ------
    SimulationError
        The kernel is not installed, or the model has a joint it does not rebuild (the message names it).
    """
    reason = unavailable_reason()
    if reason is not None:
        raise SimulationError(reason)
    joints = range(1, model.njoints)
    types, axes = [], []
    for j in joints:
        jm = model.joints[j]
        kind = JOINT_TYPES.get(jm.shortname())
        if kind is None:
            raise SimulationError(f"joint {model.names[j]!r} is a {jm.shortname()}, which the compiled RK4 step "
                                  f"does not rebuild (it has {', '.join(sorted(JOINT_TYPES))}); use rk4='python'")
        types.append(kind)
        axes.append(np.asarray(jm.extract().axis, dtype=float) if kind.endswith("_unaligned") else np.zeros(3))
    inertias = [model.inertias[j] for j in joints]
    try:
        kernel = _rk4_kernel.ConstantJacobianRk4(
            types, [int(model.parents[j]) for j in joints], [model.jointPlacements[j].homogeneous for j in joints],
            axes, [I.mass for I in inertias], [I.lever for I in inertias], [I.inertia for I in inertias],
            np.asarray(model.armature, dtype=float), np.asarray(model.gravity.linear, dtype=float),
            np.asarray(B, dtype=float), np.asarray(J, dtype=float), float(baumgarte), bool(lie))
    except ValueError as exc:  # the kernel's std::invalid_argument
        raise SimulationError(f"the compiled RK4 step refuses this model: {exc}; use rk4='python'") from None
    if (kernel.nq, kernel.nv) != (model.nq, model.nv):
        raise SimulationError(f"the compiled RK4 step rebuilt nq, nv = {kernel.nq}, {kernel.nv}, not the model's "
                              f"{model.nq}, {model.nv}; use rk4='python'")
    return kernel
