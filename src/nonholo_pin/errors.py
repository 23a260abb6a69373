"""The library's exceptions: one hierarchy whose messages say what to do and whose fields carry the data.

Every error raised on purpose derives from :class:`NonholoError`; those about a value the caller gave (a gain, a
reference, a file, an option) also derive from :class:`ValueError`. Each class declares its fields (keyword-only,
None when not known), so callers and tests read ``exc.t`` or ``exc.joint`` instead of parsing the message.
"""

from __future__ import annotations

__all__ = [
    "NonholoError",
    "OptionError",
    "RobotLoadError",
    "WheelError",
    "VehicleError",
    "TrajectoryError",
    "GainError",
    "StateError",
    "SimulationError",
    "SweepError",
    "MissingExtraError",
]


class NonholoError(Exception):
    """Base class of every error nonholo_pin raises on purpose (raise a subclass: it says what went wrong).

    A subclass passes its keyword arguments on (an undeclared one too, so the TypeError names its fields).
    """

    #: The names of the data an error of this class carries (attributes, None when not known).
    fields: tuple[str, ...] = ()

    def __init__(self, message: str = "", **data):
        super().__init__(message)
        unknown = sorted(set(data) - set(self.fields))
        if unknown:
            raise TypeError(f"{type(self).__name__} has no field {', '.join(unknown)} (its fields: "
                            f"{', '.join(self.fields) or 'none'})")
        for name in self.fields:
            setattr(self, name, data.get(name))

    def data(self) -> dict:
        """The fields that are known, as a dict."""
        return {name: getattr(self, name) for name in self.fields if getattr(self, name) is not None}


class OptionError(NonholoError, ValueError):
    """An option or argument that is not one the library takes: unknown name, bad value, a combination that
    would be ignored.

    Fields: ``option`` (its name), ``value`` (what was given), ``known`` (the accepted values, where a list).
    """

    fields = ("option", "value", "known")

    def __init__(self, message: str, *, option: str | None = None, value=None, known=None, **undeclared):
        super().__init__(message, option=option, value=value, known=known, **undeclared)


class RobotLoadError(NonholoError, ValueError):
    """A robot could not be loaded: missing file, malformed URDF or xacro, unknown name, unresolvable mesh.

    Fields: ``path`` (the file), ``line`` and ``column`` (where in it), ``uri`` (a mesh or package URI),
    ``link`` and ``joint`` (the element concerned).
    """

    fields = ("path", "line", "column", "uri", "link", "joint")

    def __init__(self, message: str, *, path=None, line: int | None = None, column: int | None = None,
                 uri: str | None = None, link: str | None = None, joint: str | None = None, **undeclared):
        super().__init__(message, path=path, line=line, column=column, uri=uri, link=link, joint=joint, **undeclared)


class WheelError(NonholoError, ValueError):
    """A wheel joint is missing or its geometry cannot roll on the ground plane.

    Fields: ``joint`` (the wheel joint), ``found`` (what the geometry showed).
    """

    fields = ("joint", "found")

    def __init__(self, message: str, *, joint: str | None = None, found: str | None = None, **undeclared):
        super().__init__(message, joint=joint, found=found, **undeclared)


class VehicleError(NonholoError, ValueError):
    """The wheels found cannot form the requested vehicle class, a steering joint is missing, or a reference or
    law does not fit the vehicle.

    Fields: ``vehicle`` (the class concerned), ``found`` (what the geometry showed), ``joint``, ``transform``
    (a chained form's name), ``reference``, ``controller``, ``supports``.
    """

    fields = ("vehicle", "found", "joint", "transform", "reference", "controller", "supports")

    def __init__(self, message: str, *, vehicle: str | None = None, found: str | None = None,
                 joint: str | None = None, transform: str | None = None, reference: str | None = None,
                 controller: str | None = None, supports=None, **undeclared):
        super().__init__(message, vehicle=vehicle, found=found, joint=joint, transform=transform,
                         reference=reference, controller=controller, supports=supports, **undeclared)


class TrajectoryError(NonholoError, ValueError):
    """A reference violates the paper's assumptions, gets near a singularity of the transform, or cannot be built
    from the path given.

    Fields: ``t`` (s, the instant), ``u1d`` (the reference's u1 there), ``value`` and ``limit`` (the quantity
    that breaks a bound, and the bound), ``line`` (of a path file), ``index`` (of a waypoint or sample).
    ``path``: the path file (its name, as given).
    """

    fields = ("t", "u1d", "value", "limit", "line", "index", "path")

    def __init__(self, message: str, *, t: float | None = None, u1d: float | None = None, value=None, limit=None,
                 line: int | None = None, index: int | None = None, path: str | None = None, **undeclared):
        super().__init__(message, t=t, u1d=u1d, value=value, limit=limit, line=line, index=index, path=path,
                         **undeclared)


class GainError(NonholoError, ValueError):
    """Controller gains or poles are invalid (not Hurwitz, not positive, wrong count).

    Fields: ``gain`` (its name), ``value`` (what was given).
    """

    fields = ("gain", "value")

    def __init__(self, message: str, *, gain: str | None = None, value=None, **undeclared):
        super().__init__(message, gain=gain, value=value, **undeclared)


class StateError(NonholoError):
    """A state is not usable: NaN or inf, or near a singularity of the chained transform.

    Fields: ``t`` (s).
    """

    fields = ("t",)

    def __init__(self, message: str, *, t: float | None = None, **undeclared):
        super().__init__(message, t=t, **undeclared)


class SimulationError(NonholoError):
    """A simulation could not proceed: bad time step, duration or fault option, a singular solve, or a diverging
    state.

    Fields: ``t`` (s), ``option`` and ``value`` (a bad option), ``info`` (LAPACK's status of a failed solve;
    for the MuJoCo plant, ``{"warning": its name or None, "mujoco_info": its number}``).
    """

    fields = ("t", "option", "value", "info")

    def __init__(self, message: str, *, t: float | None = None, option: str | None = None, value=None,
                 info: int | dict | None = None, **undeclared):
        super().__init__(message, t=t, option=option, value=value, info=info, **undeclared)


class SweepError(NonholoError, ValueError):
    """A sweep cannot start: malformed case list, unknown parameter or option, unreachable scheduler, or an
    output directory holding another sweep.

    Fields: ``parameter`` (a swept one), ``option``, ``value``, ``case`` (its index), ``out`` (the directory),
    ``address`` (a scheduler's).
    """

    fields = ("parameter", "option", "value", "case", "out", "address")

    def __init__(self, message: str, *, parameter: str | None = None, option: str | None = None, value=None,
                 case=None, out: str | None = None, address: str | None = None, **undeclared):
        super().__init__(message, parameter=parameter, option=option, value=value, case=case, out=out,
                         address=address, **undeclared)


class MissingExtraError(NonholoError, ImportError):
    """An optional part of the library is asked for but its extra is not installed (MuJoCo, Dask).

    Fields: ``extra`` (the extra's name), ``fix`` (the command that installs it).
    """

    fields = ("extra", "fix")

    def __init__(self, message: str, *, extra: str | None = None, fix: str | None = None, **undeclared):
        super().__init__(message, extra=extra, fix=fix, **undeclared)
