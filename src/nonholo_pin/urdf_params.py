"""Old path of :mod:`nonholo_pin.model.urdf_params`, kept so that existing code keeps working."""

import sys

from .model import urdf_params as _moved

sys.modules[__name__] = _moved
