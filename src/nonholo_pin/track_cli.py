"""Old path of :mod:`nonholo_pin.cli.track`, kept so that existing code keeps working."""

import sys

from .cli import track as _moved

sys.modules[__name__] = _moved
