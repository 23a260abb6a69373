"""Old path of :mod:`nonholo_pin.control.projection`, kept so that existing code keeps working."""

import sys

from .control import projection as _moved

sys.modules[__name__] = _moved
