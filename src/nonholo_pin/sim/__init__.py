"""The simulation layer: the constrained plant, the integrator, and the tracking scenario."""

from .scenario import TrackingRun, initial_state, make_reference, run_tracking
from .simulator import ConstrainedPlant, SimulationLog, simulate

__all__ = ["ConstrainedPlant", "SimulationLog", "simulate", "TrackingRun", "run_tracking", "initial_state",
           "make_reference"]
