"""Old path of :mod:`nonholo_pin.control.controller`, kept so that existing code keeps working."""

import sys

from .control import controller as _moved

sys.modules[__name__] = _moved
