"""Old path of :mod:`nonholo_pin.model.vehicles`, kept so that existing code keeps working."""

import sys

from .model import vehicles as _moved

sys.modules[__name__] = _moved
