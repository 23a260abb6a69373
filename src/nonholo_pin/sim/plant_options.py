"""The simulated plants as options: what :func:`~nonholo_pin.sim.scenario.run_tracking` builds for a run.

A run's plant carries the run's own robot (the perturbed one under model mismatch) and actuation, so the caller
gives how to build it, not the plant itself.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import OptionError

__all__ = ["PlantOptions", "KKTPlantOptions", "MujocoPlantOptions"]


class PlantOptions:
    """How to build a run's plant: ``build(robot, B, friction) -> Plant``; ``name`` is the summary's ``plant``."""

    name: str

    def build(self, robot, B: np.ndarray, friction: float):
        raise NotImplementedError

    def record(self) -> dict:
        """The options as summary fields."""
        return {}


@dataclass(frozen=True)
class KKTPlantOptions(PlantOptions):
    """The ideal constrained plant (:class:`~nonholo_pin.sim.constrained_plant.ConstrainedPlant`).

    Parameters
    ----------
    baumgarte : float
        k_b, 1/s.
    rk4 : {"auto", "compiled", "python"}
        Its RK4 step: the compiled one where installed and applicable, required, or the Python one.
    """

    baumgarte: float = 10.0
    rk4: str = "auto"
    name = "kkt"

    def build(self, robot, B, friction):
        from .constrained_plant import ConstrainedPlant

        return ConstrainedPlant(robot, B, self.baumgarte, rk4=self.rk4)


@dataclass(frozen=True)
class MujocoPlantOptions(PlantOptions):
    """MuJoCo's friction contacts (:class:`~nonholo_pin.sim.mujoco_plant.MujocoPlant`; the ``mujoco`` extra).

    Parameters
    ----------
    contact_timeconst : float, optional
        The contacts' time constant, s (default: the plant's; it sets the steady creep on a turn).
    """

    contact_timeconst: float | None = None
    name = "mujoco"

    def build(self, robot, B, friction):
        from .mujoco_plant import MujocoPlant  # its constructor names the pip install when mujoco is missing

        kw = {} if self.contact_timeconst is None else {"contact_timeconst": self.contact_timeconst}
        return MujocoPlant(robot, B, friction=friction, **kw)

    def record(self) -> dict:
        return {"contact_timeconst_s": self.contact_timeconst}


def check_plant_options(plant) -> PlantOptions:
    """``plant`` itself when it builds plants, else an OptionError saying what to pass."""
    if plant is None:
        return KKTPlantOptions()
    if not isinstance(plant, PlantOptions):
        raise OptionError(f"plant must be plant options (KKTPlantOptions(), MujocoPlantOptions(...)), got "
                          f"{plant!r}", option="plant", value=plant)
    return plant
