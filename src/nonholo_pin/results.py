"""Old path of :mod:`nonholo_pin.outputs.results`, kept so that existing code keeps working."""

import sys

from .outputs import results as _moved

sys.modules[__name__] = _moved
