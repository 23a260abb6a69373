"""The compiled RK4 step of a constant-J or a steered plant: ``_rk4_kernel``, built at install time by
hatch_build.py; :meth:`~nonholo_pin.sim.constrained_plant.ConstrainedPlant.rk4_step` in one C++ call. Where the
wheel was built without a compiler, :func:`unavailable_reason` says why and the plant takes its Python step. See
docs/performance.md ("Compiled kernels").
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import OptionError
from ..model import kernels

_rk4_kernel, _IMPORT_ERROR = kernels.import_kernel(f"{__package__}._rk4_kernel")
_SOURCE = Path(__file__).with_name("_rk4_kernel.cpp")


def unavailable_reason() -> str | None:
    """None if the compiled step can be used, else why not (and what to do)."""
    return kernels.unavailable_reason(_rk4_kernel, _IMPORT_ERROR, _SOURCE, "the compiled RK4 step")


def steered_rk4(model, B: np.ndarray, expansion, baumgarte: float, position_gain: float):
    """The compiled RK4 step for steered wheels on the planar root: J and its drift per stage as the steering
    sums of ``expansion`` (:class:`~nonholo_pin.model.steering.SteeringExpansion`), Baumgarte's k_b J v and, on a
    linkage row, k_p h.

    Parameters
    ----------
    model : pinocchio.Model
        Planar root (joint 1) and joints of the types in :data:`nonholo_pin.model.kernels.JOINT_TYPES`.
    B : ndarray, shape (nv, r)
    expansion : SteeringExpansion
    baumgarte, position_gain : float
        k_b (1/s) and k_p (1/s^2).

    Returns
    -------
    kernel
        As :func:`constant_jacobian_rk4`'s.

    Raises
    ------
    OptionError
        As :func:`constant_jacobian_rk4`.
    """
    ex = expansion
    J0 = ex.jacobian(ex.constraints.jacobian_functions(pin.neutral(model)))
    kernel = constant_jacobian_rk4(model, B, J0, baumgarte, True)
    kinds, idx = kernels.jacobian_function_codes(ex.jacobian_names)
    lk = ex.linkage
    joints = ex.steering
    if lk is None:
        link = (-1, 0.0, 0.0, 0, 0)
    else:
        link = (int(ex.linkage_row), lk.wheelbase, lk.width, *ex.linkage_joints)
    try:
        kernel.set_steered(np.asarray(ex.J_stack, dtype=float), int(ex.m), kinds, idx, [st.idx_q for st in joints],
                           [st.idx_v for st in joints], [float(st.sign) for st in joints],
                           np.asarray(ex.J_rot, dtype=float), *link, float(position_gain))
    except ValueError as exc:
        raise OptionError(f"the compiled RK4 step refuses these steering sums: {exc}; use rk4='python'",
                          option="rk4", value="compiled") from None
    return kernel


def constant_jacobian_rk4(model, B: np.ndarray, J: np.ndarray, baumgarte: float, lie: bool):
    """The compiled RK4 step for a constant constraint Jacobian.

    Parameters
    ----------
    model : pinocchio.Model
        Joints of the types in :data:`nonholo_pin.model.kernels.JOINT_TYPES`; with ``lie``, joint 1 is the planar root.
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
