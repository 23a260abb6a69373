"""Old path of :mod:`nonholo_pin.model.sources`, kept so that existing code keeps working."""

import sys

from .model import sources as _moved

sys.modules[__name__] = _moved
