"""The simulation layer: the plants, the integrator, the tracking scenario, comparisons and tuning."""

from .constrained_plant import ConstrainedPlant
from .faults import Faults
from .plant import Plant
from .plant_options import KKTPlantOptions, MujocoPlantOptions, PlantOptions
from .scenario import TrackingRun, initial_state, run_tracking
from .simulator import SimulationLog, simulate

# MuJoCo's names are resolved on first use: importing mujoco costs about 0.2 s, which every process that
# never builds a MuJoCo plant (a command-line run, each sweep worker) would pay
_MUJOCO_NAMES = ("HAS_MUJOCO", "MujocoPlant", "contact_report", "require_mujoco")


def __getattr__(name: str):
    if name in _MUJOCO_NAMES:
        from . import mujoco_plant

        return getattr(mujoco_plant, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["Plant", "ConstrainedPlant", "MujocoPlant", "HAS_MUJOCO", "require_mujoco", "contact_report",
           "SimulationLog", "simulate", "TrackingRun", "run_tracking", "initial_state", "Faults", "PlantOptions",
           "KKTPlantOptions", "MujocoPlantOptions"]
