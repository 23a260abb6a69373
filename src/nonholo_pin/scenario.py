"""Old path of :mod:`nonholo_pin.sim.scenario`, kept so that existing code keeps working."""

import sys

from .sim import scenario as _moved

sys.modules[__name__] = _moved
