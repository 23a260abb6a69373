"""Old path of :mod:`nonholo_pin.control.references`, kept so that existing code keeps working."""

import sys

from .control import references as _moved

sys.modules[__name__] = _moved
