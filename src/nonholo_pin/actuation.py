"""Old path of :mod:`nonholo_pin.control.actuation`, kept so that existing code keeps working."""

import sys

from .control import actuation as _moved

sys.modules[__name__] = _moved
