"""Old path of :mod:`nonholo_pin.model.chained`, kept so that existing code keeps working."""

import sys

from .model import chained as _moved

sys.modules[__name__] = _moved
