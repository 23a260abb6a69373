"""Old path of :mod:`nonholo_pin.sim.simulator`, kept so that existing code keeps working."""

import sys

from .sim import simulator as _moved

sys.modules[__name__] = _moved
