"""``nonholo-pin info ROBOT``: what the model is and what its geometry showed."""

from __future__ import annotations

from ..model.normalise import SNAP_TOL
from .options import robot_kwargs

__all__ = ["cmd_info", "robot_summary"]


def cmd_info(args) -> int:
    from ..model.robot import load_robot

    robot = load_robot(args.robot, **robot_kwargs(args))
    print(robot_summary(robot))
    return 0


def robot_summary(robot) -> str:
    """Human-readable model summary: joints, sizes, mass, what the geometry showed, the vehicle, constraints."""
    from ..control.presets import references_for
    from ..model.recognition import explain_vehicle

    m = robot.model
    v = robot.vehicle
    lines = [
        f"robot      {robot.source.path}",
        f"root       {robot.root} (root link {robot.root_link!r})",
        f"nq / nv    {robot.nq} / {robot.nv}",
        f"mass       {robot.total_mass:.4f} kg",
        f"vehicle    {v.name}, chained dimension n = {v.chained_dim}, " + ", ".join(v.describe()),
        f"inputs     {', '.join(v.inputs)}; chained transforms: {', '.join(v.transforms)}; "
        f"references: {', '.join(references_for(v))}",
        f"detected   {robot.layout.found()}" + (" (wheels named by the caller)" if robot.layout.named else ""),
    ]
    lines.extend("  " + line for line in robot.layout.describe().splitlines())
    lines.append(f"class      {explain_vehicle(robot.layout)}")
    lines.extend(_description_lines(robot))
    lines.append("joints:")
    for j in range(1, m.njoints):
        jm = m.joints[j]
        lines.append(f"  {m.names[j]:<32} {jm.shortname():<28} nq={jm.nq} nv={jm.nv} idx_v={jm.idx_v}")
    lines.append("wheels:")
    for w in robot.wheels:
        lines.append(
            f"  {w.joint_name:<32} radius {w.radius:.4f} m  centre {w.centre_base.round(4).tolist()} m  "
            f"axis {w.axis_base.round(4).tolist()}" + ("  driven" if w.joint_name in v.driven else "")
        )
    from ..control.actuation import actuation_matrix
    from ..model.limits import actuator_limits

    lim = actuator_limits(robot, actuation_matrix(robot)[1])
    lines.append("actuators (default: driven wheels, steering, free joints), limits from the URDF:")
    for name, e, vel, unit in zip(lim.names, lim.effort, lim.velocity, lim.units):
        vunit = "m/s" if unit == "N" else "rad/s"
        lines.append(f"  {name:<32} effort {'none' if e != e else f'{e:g} {unit}':<12} "
                     f"velocity {'none' if vel != vel else f'{vel:g} {vunit}'}")
    from ..errors import VehicleError as _VehicleError
    from ..model.loads import GroundLoads

    try:
        loads = GroundLoads(robot)
    except _VehicleError as exc:
        lines.append(f"supports   cannot stand: {exc}")
    else:
        margin = loads.stance_margin()
        lines.append(f"supports   {len(loads.supports)}, mass {loads.mass:.3f} kg; normal forces at rest "
                     f"(equal-springs distribution){'' if margin > 0 else ': TIPS OVER at rest (a force < 0)'}:")
        lines.extend("  " + line for line in loads.describe())
    lk = robot.constraints.linkage
    if lk is not None:
        from ..sim.mujoco_model import LINKAGE_DEGREE

        _, err = lk.polynomial(v.max_steering, LINKAGE_DEGREE)
        lines.append(f"linkage    h = L sin(dL - dR) - W sin dL sin dR, L {lk.wheelbase:.4f} m, W {lk.width:.4f} m: a "
                     f"holonomic row of J; on MuJoCo a joint equality {lk.right.name} = polynomial of degree "
                     f"{LINKAGE_DEGREE} in {lk.left.name}, fitted over |phi| <= {v.max_steering:.4f} rad: largest "
                     f"error {err:.2g} rad")
    lines.append(f"constraint rank m = {robot.m} ({', '.join(robot.constraint_labels)})")
    if robot.dropped_rows:
        lines.append(f"  dropped as dependent: {', '.join(robot.dropped_rows)}")
    lines.append(f"n - m = {robot.nv - robot.m} independent velocities")
    return "\n".join(lines)


def _description_lines(robot) -> list[str]:
    """How the description was read: xacro, rotations made exact, wheel frames moved, every mesh and where it is."""
    src, lines = robot.source, []
    if src.xacro_args is not None:
        args = ", ".join(f"{k}:={v}" for k, v in src.xacro_args.items()) or "no arguments"
        lines.append(f"xacro      expanded ({args})")
    if robot.snapped:
        lines.append(f"snapped    {len(robot.snapped)} rotations within {SNAP_TOL:g} rad of exact (rounding, not "
                     "geometry):")
        lines.extend(f"  {x.element}: {x.angle_rad:.3g} rad off (written {x.written!r})" for x in robot.snapped)
    if robot.passive_joints:
        lines.append(f"passive    {', '.join(robot.passive_joints)}: no motor (effort 0, or a <mimic>), held still")
    for joint, d in robot.moved_wheel_frames.items():
        lines.append(f"tyre       {joint}: frame moved {d:+.4g} m along its axis to its tyre's centre")
    found = [m for m in src.meshes if m.path is not None]
    lines.append(f"meshes     {len(src.meshes)}: {len(found)} found, {len(src.meshes) - len(found)} missing"
                 + (" (visual ones are not needed; a collision one only for a support or a wheel)"
                    if len(found) < len(src.meshes) else ""))
    lines.extend(f"  {m.kind:<9} {m.link}: {m.uri} -> {'found: ' + m.where if m.path else 'MISSING: ' + m.where}"
                 for m in src.meshes)
    return lines
