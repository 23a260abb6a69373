"""Old path of :mod:`nonholo_pin.model.analytic`, kept so that existing code keeps working."""

import sys

from .model import analytic as _moved

sys.modules[__name__] = _moved
