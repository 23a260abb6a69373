"""Old path of :mod:`nonholo_pin.model.constraints`, kept so that existing code keeps working."""

import sys

from .model import constraints as _moved

sys.modules[__name__] = _moved
