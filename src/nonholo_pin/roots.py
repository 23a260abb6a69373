"""Old path of :mod:`nonholo_pin.model.roots`, kept so that existing code keeps working."""

import sys

from .model import roots as _moved

sys.modules[__name__] = _moved
