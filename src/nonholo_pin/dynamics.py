"""Old path of :mod:`nonholo_pin.model.dynamics`, kept so that existing code keeps working."""

import sys

from .model import dynamics as _moved

sys.modules[__name__] = _moved
