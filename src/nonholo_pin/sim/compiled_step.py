"""The compiled RK4 step of a constant-J plant: ``_rk4_kernel``, built at install time by hatch_build.py.

:meth:`ConstrainedPlant._rk4_constant <nonholo_pin.sim.simulator.ConstrainedPlant._rk4_constant>` in one C++
call (DESIGN.md section 8: its cost is Python's small calls between Pinocchio's, not Pinocchio). The kernel
owns a copy of the model, rebuilt from the Python model's description (:mod:`nonholo_pin.model.kernels`): a model
changed after the plant was made is not seen by it.

It exists only where the wheel was built with a C++ compiler; :func:`unavailable_reason` says why not
otherwise, and the plant then takes its Python step (the same RK4 step, rounded differently).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import OptionError
from ..model import kernels
from ..model.kernels import JOINT_TYPES  # noqa: F401  (kept where it was first published)

_rk4_kernel, _IMPORT_ERROR = kernels.import_kernel(f"{__package__}._rk4_kernel")
_SOURCE = Path(__file__).with_name("_rk4_kernel.cpp")


def unavailable_reason() -> str | None:
    """None if the compiled step can be used, else why not (and what to do)."""
    return kernels.unavailable_reason(_rk4_kernel, _IMPORT_ERROR, _SOURCE, "the compiled RK4 step")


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
    OptionError
        ``rk4="compiled"`` cannot be had (``.option`` "rk4", ``.value`` "compiled"): the kernel is not installed,
        or the model has a joint it does not rebuild (the message names it).
    """
    reason = unavailable_reason()
    if reason is not None:
        raise OptionError(reason, option="rk4", value="compiled")
    description, why = kernels.model_arguments(model)
    if description is None:
        raise OptionError(f"{why}: the compiled RK4 step cannot take this model; use rk4='python'", option="rk4",
                          value="compiled")
    kernel, why = kernels.build(lambda: _rk4_kernel.ConstantJacobianRk4(
        description, np.asarray(B, dtype=float), np.asarray(J, dtype=float), float(baumgarte), bool(lie)), model)
    if kernel is None:
        raise OptionError(f"the compiled RK4 step refuses this model: {why}; use rk4='python'", option="rk4",
                          value="compiled")
    return kernel
