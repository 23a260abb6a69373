"""Old path of :mod:`nonholo_pin.model.robot`, kept so that existing code keeps working."""

import sys

from .model import robot as _moved

sys.modules[__name__] = _moved
