"""The library's exceptions: one hierarchy, messages that say what to do.

Every error raised on purpose by nonholo_pin derives from :class:`NonholoError`, so a caller (and the
CLI) can catch the library's own failures without catching programming errors.
"""

from __future__ import annotations

__all__ = [
    "NonholoError",
    "RobotLoadError",
    "WheelError",
    "VehicleError",
    "TrajectoryError",
    "GainError",
    "StateError",
    "SimulationError",
    "SweepError",
]


class NonholoError(Exception):
    """Base class of every error nonholo_pin raises on purpose.

    Keyword arguments become attributes (``TrajectoryError(msg, t=1.2, u1d=0.0)`` has ``.t`` and
    ``.u1d``), so callers and tests can react to the data rather than parse the message.
    """

    def __init__(self, message: str = "", **fields):
        super().__init__(message)
        for key, value in fields.items():
            setattr(self, key, value)


class RobotLoadError(NonholoError):
    """A robot could not be loaded: missing file, malformed URDF, unknown name, unresolvable mesh."""


class WheelError(NonholoError):
    """A wheel joint is missing or its geometry cannot roll on the ground plane."""


class VehicleError(NonholoError):
    """The wheels found cannot form the requested vehicle class (or a steering joint is missing)."""


class TrajectoryError(NonholoError):
    """A reference violates the paper's assumptions, or gets near a singularity of the transform."""


class GainError(NonholoError):
    """Controller gains or poles are invalid (not Hurwitz, not positive, wrong count)."""


class StateError(NonholoError):
    """A state is not usable: NaN or inf, or near a singularity of the chained transform."""


class SimulationError(NonholoError):
    """A simulation could not proceed: bad time step or duration, or a diverging state."""


class SweepError(NonholoError):
    """A sweep cannot start: malformed case list, unknown parameter or option, unreachable scheduler,
    or an output directory holding another sweep."""
