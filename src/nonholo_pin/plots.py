"""Old path of :mod:`nonholo_pin.outputs.plots`, kept so that existing code keeps working."""

import sys

from .outputs import plots as _moved

sys.modules[__name__] = _moved
