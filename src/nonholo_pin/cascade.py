"""Old path of :mod:`nonholo_pin.control.cascade`, kept so that existing code keeps working."""

import sys

from .control import cascade as _moved

sys.modules[__name__] = _moved
