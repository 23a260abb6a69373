"""Old path of :mod:`nonholo_pin.outputs.replay`, kept so that existing code keeps working."""

import sys

from .outputs import replay as _moved

sys.modules[__name__] = _moved
