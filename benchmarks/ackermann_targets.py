"""The Ackermann issue's measured targets: the MIT racecar (two steered front wheels held by a linkage) on the ideal
plant and on MuJoCo, beside the shipped tricycle.

    python benchmarks/ackermann_targets.py [--duration 25] [--no-mujoco]

Rows: the racecar (tests/data/robots/racecar, its xacro as published) and the shipped carlike, the CLI's default
scenario: 0.5 m lateral and 0.3 rad off at rest, URDF torque limits, default gains, dt 1 ms; the default sine for
``--duration`` s and the U-turn of examples/waypoints.csv (its own 22.3 s; its horizon ends there) on the ideal
(KKT) plant; the sine on MuJoCo (friction 1.0, contact time constant 5 ms, the linkage as a joint equality).

Columns: final position error (m); the largest position error over the last 5 s (m); the largest |J v| (m/s, every
kept row, the linkage's included) and |h| (m, the linkage's residual) over the run; peak torque (N m) and the
saturated steps (%); peak friction use (mu 0.8; 1.0 on MuJoCo) and the smallest normal force (N); on MuJoCo also
the largest contact-point slip (m/s), the controller's lambda against MuJoCo's contact forces (rms over the second
half, relative) and the linkage polynomial's fit error (rad); wall time (s).
"""

from __future__ import annotations

import argparse
import platform
import time
from pathlib import Path

import numpy as np

import nonholo_pin as nh
from nonholo_pin.control.presets import make_reference

ROOT = Path(__file__).resolve().parents[1]
RACECAR = ROOT / "tests" / "data" / "robots" / "racecar" / "racecar_description" / "urdf" / "racecar.xacro"
UTURN = ROOT / "examples" / "waypoints.csv"


def one(robot, reference_name, plant, duration, friction):
    ref = make_reference(reference_name, vehicle=robot.vehicle, path=UTURN if reference_name == "path" else None)
    horizon = getattr(ref, "duration", None)
    if horizon is not None:
        duration = min(duration, float(horizon))
    start = time.perf_counter()
    run = nh.run_tracking(robot, ref, plant=plant, duration=duration, friction=friction)
    wall = time.perf_counter() - start
    a, s = run.arrays, run.summary
    last = a["t"] >= a["t"][-1] - 5.0
    h = a.get("linkage_residual")
    return {
        "duration": duration,
        "final": s["final_position_error_m"],
        "last5": float(a["position_error"][last].max()),
        "jv": float(np.abs(a["constraint_velocity_rows"]).max()),
        "h": None if h is None else float(np.abs(h).max()),
        "peak": s["peak_torque_Nm"],
        "sat": 100.0 * s["saturated_fraction"],
        "use": s["peak_friction_use"],
        "nmin": s["min_normal_force_N"],
        "slip": s.get("max_slip_m_per_s"),
        "force": s.get("contact_force_rms_relative"),
        "fit": s.get("linkage_fit_error_rad"),
        "wall": wall,
    }


def fmt(x, spec=".1e"):
    return "-" if x is None else format(x, spec)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=25.0)
    p.add_argument("--no-mujoco", action="store_true")
    args = p.parse_args()
    robots = [("carlike", "carlike")]
    if RACECAR.exists():
        robots.insert(0, ("racecar", RACECAR))
    else:
        print(f"{RACECAR} is not in this copy (tests/data/robots/README.md, Licences): the tricycle only\n")
    print(f"numpy {np.__version__}, Python {platform.python_version()}, dt 1 ms, from 0.5 m / 0.3 rad at rest\n")
    print("| robot | plant | reference | duration [s] | final position error [m] | max error, last 5 s [m] | "
          "max abs(J v) [m/s] | max abs(h) [m] | peak torque [N m] | saturated [%] | peak friction use | "
          "min normal force [N] | max slip [m/s] | lambda vs contact forces, rms rel. | linkage fit error [rad] | "
          "wall [s] |")
    print("|" + "---|" * 16)
    for name, source in robots:
        robot = nh.load_robot(source)
        rows = [("kkt", "sine", nh.KKTPlantOptions(), 0.8), ("kkt", "path", nh.KKTPlantOptions(), 0.8)]
        if not args.no_mujoco:
            rows.append(("mujoco", "sine", nh.MujocoPlantOptions(), 1.0))
        for plant_name, ref, plant, mu in rows:
            r = one(robot, ref, plant, args.duration, mu)
            label = "U-turn (examples/waypoints.csv)" if ref == "path" else ref
            print(f"| {name} | {plant_name} | {label} | {r['duration']:.1f} | {fmt(r['final'])} | {fmt(r['last5'])} | "
                  f"{fmt(r['jv'])} | {fmt(r['h'])} | {fmt(r['peak'], '.2f')} | {r['sat']:.1f} | "
                  f"{fmt(r['use'], '.2f')} | {fmt(r['nmin'], '.1f')} | {fmt(r['slip'])} | {fmt(r['force'])} | "
                  f"{fmt(r['fit'])} | {r['wall']:.1f} |", flush=True)


if __name__ == "__main__":
    main()
