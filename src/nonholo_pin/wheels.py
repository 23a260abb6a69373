"""Old path of :mod:`nonholo_pin.model.wheels`, kept so that existing code keeps working."""

import sys

from .model import wheels as _moved

sys.modules[__name__] = _moved
