"""Which vehicle class fits a wheel layout, why the others do not, and what a base is that no class is for
(skid-steer, rockers, powered casters). See docs/model.md ("Vehicles").
"""

from __future__ import annotations

from ..errors import OptionError, VehicleError
from . import cars  # noqa: F401  (importing the cars registers them in Vehicle.registry)
from .axles import coaxial_groups
from .detection import GROUND_TOL, WheelLayout
from .vehicles import Vehicle

__all__ = ["select_vehicle", "explain_vehicle", "unsupported_base", "VEHICLE_CLASSES"]


VEHICLE_CLASSES = tuple(Vehicle.registry)


def unsupported_base(layout: WheelLayout) -> tuple[str, str] | None:
    """(what the base is, why the rolling model cannot drive it) where the wheels make a base no vehicle class
    is for, or None. Every wheel on the ground counts: a class that fitted a subset would be the wrong robot."""
    def names(ws):
        return ", ".join(w.joint for w in ws)

    if layout.modules:
        powered = any("powered" in w.why for w in layout.modules)
        what = (f"{len(layout.modules)} wheels ({names(layout.modules)}) each below a vertical joint it is offset from "
                f"along its own axis ({', '.join(sorted({w.mount for w in layout.modules}))}): a "
                f"{'powered-caster' if powered else 'swerve-module'} base")
        return what, ("turning such a joint moves its wheels' contact points sideways, so they are not steered wheels "
                      "on their steering axes, and the rolling model here drives none of them")
    if len(layout.steered) >= 3:
        axles = coaxial_groups(list(layout.steered))
        what = (f"{'four' if len(layout.steered) == 4 else len(layout.steered)}-wheel steering: "
                f"{len(layout.steered)} steered wheels ({names(layout.steered)}) on {len(axles)} axle"
                f"{'s' if len(axles) > 1 else ''}, {len(layout.fixed)} wheels on the base"
                + (f" ({names(layout.fixed)})" if layout.fixed else ""))
        return what, ("the library's cars steer one front axle: their chained form is taken at the midpoint of a rear "
                      "axle fixed to the base, and no linkage between steered axles is modelled")
    ground = layout.fixed + layout.rockers
    if not layout.steered and len(ground) >= 3:
        axles = coaxial_groups(ground)
        parallel = all(abs(abs(g[0].axis[:2] @ axles[0][0].axis[:2]) - 1.0) <= 1e-6 for g in axles)
        if len(axles) >= 2 and parallel:
            what = (f"skid-steer: {len(ground)} wheels on {len(axles)} parallel axles, none steered ({names(ground)}; "
                    "or mecanum or omni wheels modelled as plain cylinders)")
            if layout.rockers:
                what += (f", {names(layout.rockers)} on the passive joint "
                         f"{', '.join(sorted({w.mount for w in layout.rockers}))} (a rocker or bogie)")
            return what, ("it cannot turn without its wheels sliding sideways, so the rolling model (wheels that "
                          "roll without slipping) does not apply")
    if layout.rockers:
        how = "; ".join(f"{w.joint} {w.why.split('; ', 1)[-1]}" for w in layout.rockers)
        if layout.welded and not layout.rolling:
            how += (f"; no wheel on the base, but cylinders on fixed joints ({', '.join(layout.welded)}): if they are "
                    "wheels, make their joints continuous")
        return f"wheels on a joint that is not a vertical swivel on the base ({how})", (
            "such a joint lets the wheels move with respect to the base, so the base's motion does not fix their "
            "contact points, and the rolling model here has no such vehicle")
    return None


def select_vehicle(layout: WheelLayout, name: str | None = None) -> type[Vehicle]:
    """The vehicle class of a wheel layout: ``name`` if given (checked), else the one class that fits.

    Raises
    ------
    VehicleError
        Unknown name, wheels off one ground plane, a base no class is for (:func:`unsupported_base`), or a layout
        no class (or ``name``) fits: the message says what was found, why, and which arguments to pass.
    """
    hint = ("pass wheels=[...] (--wheels) to name the wheel joints, steering=[...] (--steering) for a steered "
            "wheel's joint, or vehicle=... (--vehicle)")
    if layout.welded and not layout.rolling:
        hint += (f"; cylinders on fixed joints ({', '.join(layout.welded)}): if they are wheels, make their joints "
                 "continuous")
    if layout.ignored:
        hint += "; not taken as wheels: " + "; ".join(f"{j} ({why})" for j, why in layout.ignored)
    spread = layout.ground_spread()
    if spread > GROUND_TOL:
        heights = ", ".join(f"{w.joint} {w.contact_height:.4f} m" for w in layout.rolling + layout.casters)
        raise VehicleError(f"the wheels do not share one ground plane (contact heights {heights}; spread "
                           f"{spread:.3g} m > {GROUND_TOL:g} m); {hint}", found=layout.found())
    if name is not None and name not in Vehicle.registry:
        raise OptionError(f"unknown vehicle class {name!r}; known: {', '.join(Vehicle.registry)}", option="vehicle",
                          value=name, known=list(Vehicle.registry))
    base = None if layout.named else unsupported_base(layout)
    if base is not None:
        what, why = base
        raise VehicleError(f"{what}: {why}. The library drives two coaxial driven wheels (diffdrive), a driven "
                           "rear axle and one steered wheel (carlike), or a driven rear axle and two steered front "
                           "wheels held by an Ackermann linkage (ackermann); to drive a subset of these wheels, name "
                           "them (wheels=[...], --wheels)", found=layout.found())
    if name is not None:
        reason = Vehicle.registry[name].mismatch(layout)
        if reason:
            raise VehicleError(f"these wheels cannot form a {name}: a {name} {reason}. Found {layout.found()}; {hint}",
                               found=layout.found())
        return Vehicle.registry[name]
    fits = [cls for cls in Vehicle.registry.values() if cls.mismatch(layout) is None]
    if len(fits) == 1:
        return fits[0]
    why = "; ".join(f"a {cls.name} {cls.mismatch(layout)}" for cls in Vehicle.registry.values())
    raise VehicleError(f"no vehicle class fits the wheels found ({layout.found()}): {why}. Supported: two coaxial "
                       f"driven wheels (diffdrive), a driven rear axle and one steered wheel (carlike), or a driven "
                       f"rear axle and two steered front wheels (ackermann); {hint}", found=layout.found())


def explain_vehicle(layout: WheelLayout) -> str:
    """Which vehicle classes the wheel layout fits, and why each other one does not (or what the base is, where no
    class is for it)."""
    base = None if layout.named else unsupported_base(layout)
    if base is not None:
        return f"none: {base[0]}: {base[1]}"
    parts = []
    for cls in Vehicle.registry.values():
        reason = cls.mismatch(layout)
        parts.append(f"{cls.name} fits" if reason is None else f"not {cls.name}: a {cls.name} {reason}")
    return "; ".join(parts)

