"""Run every shipped scenario end to end and print a table of measured errors and wall time.

    python benchmarks/scenarios.py [--duration 25]

Each row is the CLI's default scenario for that robot and reference (start 0.5 m lateral and 0.3 rad
off the reference, at rest; tiago's torso and arm follow their preset sinusoids), run in this process.
"""

from __future__ import annotations

import argparse
import platform

import nonholo_pin as nh
from nonholo_pin.control.presets import joint_preset, make_reference
from nonholo_pin.sim.scenario import run_tracking

SCENARIOS = [
    ("diffdrive", "circle"), ("diffdrive", "sine"), ("carlike", "sine"),
    ("tiago", "circle"), ("tiago", "sine"), ("tiago_no_hand", "circle"), ("tiago_no_hand", "sine"),
]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=25.0)
    p.add_argument("--torque-limit", default="urdf", help="urdf (default), none, or a value in N m")
    args = p.parse_args()
    print(f"duration {args.duration:g} s, dt 1 ms, torque limits {args.torque_limit}, mu 0.8, "
          f"Python {platform.python_version()}")
    print("| robot | reference | n | final position error [m] | final heading error [rad] | "
          "max arm error [rad or m] | max abs(lambda - lambda_d), last quarter [N] | max abs(J v) [m/s] | "
          "peak torque [N m] | peak torque / limit | saturated steps [%] | peak friction use | "
          "min normal force [N] | wall time [s] |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name, ref in SCENARIOS:
        robot = nh.load_robot(name)
        q_joints, target = joint_preset(robot)
        reference = make_reference(ref, vehicle=robot.vehicle)
        law = nh.MotionForceController(robot, reference, joint_target=target, torque_limits=args.torque_limit)
        run = run_tracking(robot, reference, law, duration=args.duration, q_joints=q_joints,
                           feasibility="off")  # the law as it is (the filter: benchmarks/feasibility_cost.py)
        s = run.summary
        arm = f"{s['final_joint_error_max']:.1e}" if robot.free_indices else "-"
        ratio = "-" if s["peak_torque_ratio"] is None else f"{s['peak_torque_ratio']:.2f}"
        print(f"| {name} | {ref} | {s['chained_dim']} | {s['final_position_error_m']:.1e} | "
              f"{s['final_heading_error_rad']:.1e} | {arm} | {s['max_force_error_N']:.1e} | "
              f"{s['max_constraint_violation']:.1e} | {s['peak_torque_Nm']:.1f} | {ratio} | "
              f"{100 * s['saturated_fraction']:.1f} | {s['peak_friction_use']:.2f} | {s['min_normal_force_N']:.1f} | "
              f"{s['wall_time_s']:.1f} |", flush=True)


if __name__ == "__main__":
    main()
