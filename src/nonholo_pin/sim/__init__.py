"""The simulation layer: the constrained plant, the integrator, and the tracking scenario."""

from .scenario import TrackingRun, initial_state, make_reference, run_tracking
from .mujoco_plant import HAS_MUJOCO, MujocoPlant, contact_report, require_mujoco
from .simulator import ConstrainedPlant, Plant, SimulationLog, simulate

__all__ = ["Plant", "ConstrainedPlant", "MujocoPlant", "HAS_MUJOCO", "require_mujoco", "contact_report",
           "SimulationLog", "simulate", "TrackingRun", "run_tracking", "initial_state",
           "make_reference"]
