"""What the compiled kernels share: loading one, knowing whether it is current, and the model they rebuild.

Two kernels are compiled at install time by hatch_build.py, header-only against Pinocchio: the plant's RK4 step
(:mod:`nonholo_pin.sim.compiled_step`) and the controller's step (:mod:`nonholo_pin.control.compiled_control`).
Each owns a copy of the robot's model, rebuilt in C++ (``_rebuilt_model.hpp``, beside this module) from the
description :func:`model_arguments` extracts: nothing of the Python model's C++ objects crosses the module
boundary, so a model changed after a kernel was made is not seen by it.
"""

from __future__ import annotations

import functools
import hashlib
import importlib
from pathlib import Path
from types import ModuleType

import numpy as np
import pinocchio as pin

__all__ = ["JOINT_TYPES", "import_kernel", "source_digest", "unavailable_reason", "model_arguments", "rebuilt_mismatch",
           "build"]

#: Pinocchio's joint models (JointModel.shortname()) the kernels rebuild, by their names for them
JOINT_TYPES = {
    "JointModelPlanar": "planar",
    "JointModelRX": "rx", "JointModelRY": "ry", "JointModelRZ": "rz",
    "JointModelRUBX": "rubx", "JointModelRUBY": "ruby", "JointModelRUBZ": "rubz",
    "JointModelPX": "px", "JointModelPY": "py", "JointModelPZ": "pz",
    "JointModelRevoluteUnaligned": "revolute_unaligned", "JointModelPrismaticUnaligned": "prismatic_unaligned",
    "JointModelRevoluteUnboundedUnaligned": "revolute_unbounded_unaligned",
}

_HEADER = Path(__file__).with_name("_rebuilt_model.hpp")

# The steering basis' J-term functions (SteeringExpansion.jacobian_names) by the codes both kernels read.
_J_FUNCTIONS = {"one": 0, "cos": 1, "sin": 2}


def jacobian_function_codes(names) -> tuple[list[int], list[int]]:
    """(kind, index) per J term, as both kernels read them: kind 0 one, 1 cos / 2 sin of the steering joint
    ``index``, 3 / 4 the linkage row's dh/d dL, dh/d dR (index 0)."""
    kinds, idx = [], []
    for name in names:
        if name[0] == "linkage":
            kinds.append(3 + int(name[1]))
            idx.append(0)
        else:
            kinds.append(_J_FUNCTIONS[name[0]])
            idx.append(int(name[1]) if len(name) > 1 else 0)
    return kinds, idx


def import_kernel(module: str) -> tuple[ModuleType | None, str | None]:
    """(the compiled module, None), or (None, the import error) where the wheel was built without it."""
    try:  # import_module: a missing module says "No module named ...", not a circular-import guess
        return importlib.import_module(module), None
    except ImportError as exc:  # a pure wheel (no compiler at install time, or NONHOLO_PIN_COMPILE=0)
        return None, str(exc)


@functools.cache
def source_digest(source: Path) -> str | None:
    """sha256 of a kernel's source followed by the shared header, as hatch_build.py stamps it into the module
    (None where the sources are not shipped); read once per process."""
    if not (source.is_file() and _HEADER.is_file()):
        return None
    return hashlib.sha256(source.read_bytes() + _HEADER.read_bytes()).hexdigest()


def unavailable_reason(kernel: ModuleType | None, import_error: str | None, source: Path, what: str) -> str | None:
    """None if the kernel can be used, else why not and what to do; ``what`` names it ("the compiled RK4 step")."""
    if kernel is None:
        return (f"{what} is not installed ({import_error}); reinstall with a C++ compiler on PATH "
                "(pip install . builds it unless NONHOLO_PIN_COMPILE=0)")
    digest = source_digest(source)
    if digest is not None and digest != kernel.source_sha256:
        return f"{what} is older than {source}; reinstall the package to rebuild it"
    import pinocchio

    # the kernel computes with the Pinocchio headers of its build, the Python steps with the installed pin
    built = getattr(kernel, "pinocchio_version", None)
    if built != pinocchio.__version__:
        return (f"{what} was built against Pinocchio {built}, but pin {pinocchio.__version__} is installed; reinstall "
                "the package to rebuild it against the installed pin")
    return None


def model_arguments(model) -> tuple[tuple | None, str | None]:
    """The description a kernel rebuilds ``model`` from, or (None, why not).

    Parameters
    ----------
    model : pinocchio.Model
        Joints of the types in :data:`JOINT_TYPES`.

    Returns
    -------
    description : tuple or None
        (types, parents, placements (4, 4), axes (3,), masses kg, levers (3,) m, inertias (3, 3) kg m^2 about the
        COM, armature (nv,), gravity (3,) m/s^2), one list entry per joint after the universe.
    why : str or None
        The first joint the kernels do not rebuild, named, with its type.
    """
    joints = range(1, model.njoints)
    types, axes = [], []
    subspace = None
    for j in joints:
        jm = model.joints[j]
        kind = JOINT_TYPES.get(jm.shortname())
        if kind is None:
            return None, (f"joint {model.names[j]!r} is a {jm.shortname()}, which the compiled kernels do not "
                          f"rebuild (they have {', '.join(sorted(JOINT_TYPES))})")
        types.append(kind)
        if kind.endswith("_unaligned"):  # the axis is the joint's motion subspace (Python has no .axis for all)
            if subspace is None:
                data = model.createData()
                pin.forwardKinematics(model, data, pin.neutral(model))
                subspace = data.joints
            S = np.asarray(subspace[j].S, dtype=float).reshape(6)
            axes.append(S[:3].copy() if kind == "prismatic_unaligned" else S[3:].copy())
        else:
            axes.append(np.zeros(3))
    inertias = [model.inertias[j] for j in joints]
    return (types, [int(model.parents[j]) for j in joints], [model.jointPlacements[j].homogeneous for j in joints],
            axes, [I.mass for I in inertias], [I.lever for I in inertias], [I.inertia for I in inertias],
            np.asarray(model.armature, dtype=float), np.asarray(model.gravity.linear, dtype=float)), None


def rebuilt_mismatch(kernel, model) -> str | None:
    """None if the kernel's rebuilt model has the model's nq and nv, else what differs."""
    if (kernel.nq, kernel.nv) == (model.nq, model.nv):
        return None
    return f"it rebuilt nq, nv = {kernel.nq}, {kernel.nv}, not the model's {model.nq}, {model.nv}"


def build(make, model) -> tuple[object | None, str | None]:
    """(kernel, None) from ``make()``, or (None, why not): the kernel's own refusal (its std::invalid_argument,
    a ValueError here) or a rebuilt model whose sizes are not ``model``'s (:func:`rebuilt_mismatch`)."""
    try:
        kernel = make()
    except ValueError as exc:
        return None, str(exc)
    mismatch = rebuilt_mismatch(kernel, model)
    return (None, mismatch) if mismatch is not None else (kernel, None)
