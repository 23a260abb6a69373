"""The paper's law and the baselines, nominal and under faults: the README's comparison tables.

    python benchmarks/faults_study.py [--duration 25] [--skip-tiago] [--skip-peak] [--faults-only]
                                      [--laws paper,fierro-lewis,...]

Laws: the paper's, the two baselines, the adaptive law (paper-adaptive: the chassis, default gains) and the
paper's law with integral action (paper-integral, KI 0.75); ``--laws`` picks some.

1. The laws (paper, fierro-lewis, kinematic-pid, paper-adaptive, paper-integral) at equal linearised bandwidth on
   the shipped diffdrive's circle and sine and on tiago_no_hand's circle and sine (its torso and arm on their
   preset sinusoids); then the same diffdrive scenarios at equal peak torque.
2. Faults on the diffdrive circle, for each law: the plant's masses x 0.8, 1.2, 1.5; its chassis
   centre of mass 3 cm forward; the law sampled at 1000 / 200 / 100 / 50 Hz, and 20 / 10 / 5 Hz to find
   where each breaks (plant at 1 kHz); sensor noise 0, 1 mm and 1 cm (levels (s m, s rad, s m/s or
   rad/s) on position, heading and every velocity, seed 0).

Every run starts 0.5 m lateral and 0.3 rad off the reference, at rest, dt = 1 ms, URDF torque limits.
Columns: final position and heading errors, rms position error, the largest position error over
the last 5 s (a bounded error where the law does not converge), the settling time (last time the
error exceeds 1 cm), peak torque, saturated steps, and the verdict from the last 5 s: converges
(<= 1e-4 m), bounded error (<= 5 cm), diverges; a run that stops says where. Errors are taken
against the reference evaluated at every step (not the held x_d of a sampled law).
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np

import nonholo_pin as nh
from nonholo_pin.control.baselines import ALL_CONTROLLERS, make_controller
from nonholo_pin.control.presets import joint_preset, make_reference
from nonholo_pin.errors import SimulationError, StateError, TrajectoryError
from nonholo_pin.outputs.comparison import markdown_table
from nonholo_pin.sim.compare import run_comparison, tracking_errors
from nonholo_pin.sim.scenario import run_tracking
from nonholo_pin.sim.tuning import settling_time

NOMINAL = [("diffdrive", "circle"), ("diffdrive", "sine"), ("tiago_no_hand", "circle"), ("tiago_no_hand", "sine")]
FAULTS = [
    ("nominal", {}),
    ("mass x 0.8", {"plant_mass_scale": 0.8}),
    ("mass x 1.2", {"plant_mass_scale": 1.2}),
    ("mass x 1.5", {"plant_mass_scale": 1.5}),
    ("COM +3 cm (forward)", {"plant_com_shift": (0.03, 0.0)}),
    ("control 1000 Hz", {"control_rate_hz": 1000.0}),
    ("control 200 Hz", {"control_rate_hz": 200.0}),
    ("control 100 Hz", {"control_rate_hz": 100.0}),
    ("control 50 Hz", {"control_rate_hz": 50.0}),
    ("control 20 Hz", {"control_rate_hz": 20.0}),  # beyond the list: where each law breaks
    ("control 10 Hz", {"control_rate_hz": 10.0}),
    ("control 5 Hz", {"control_rate_hz": 5.0}),
    ("noise 0", {"sensor_noise": (0.0, 0.0, 0.0)}),
    ("noise 1 mm", {"sensor_noise": (1e-3, 1e-3, 1e-3)}),
    ("noise 1 cm", {"sensor_noise": (1e-2, 1e-2, 1e-2)}),
]


def measure(robot, reference, controller, duration, q_joints=None, joint_target=None, **faults) -> dict:
    """The numbers of one run, or why it stopped (``faults``: the fields of nh.Faults)."""
    try:
        paper = nh.MotionForceController(robot, reference, joint_target=joint_target, torque_limits="urdf")
        run = run_tracking(robot, reference, make_controller(controller, paper), duration=duration,
                           q_joints=q_joints, faults=nh.Faults(**faults), feasibility="off")  # the law as it is
    except (SimulationError, StateError, TrajectoryError) as exc:
        return {"stopped": f"stopped at t = {getattr(exc, 't', float('nan')):.3g} s ({type(exc).__name__})"}
    a, s = run.arrays, run.summary
    position, heading = tracking_errors(reference, a["t"], a["pose"])  # not the held x_d of a sampled law
    tail = a["t"] >= a["t"][-1] - 5.0
    return {"final": float(position[-1]), "heading": float(abs(heading[-1])),
            "rms": float(np.sqrt(np.mean(position**2))), "tail_max": float(position[tail].max()),
            "settle": settling_time(a["t"], position, 0.01), "peak": s["peak_torque_Nm"],
            "saturated": 100 * s["saturated_fraction"]}


#: Largest position error over the last 5 s called converged, and called a bounded error, m.
CONVERGED_M, BOUNDED_M = 1e-4, 0.05


def verdict(m: dict) -> str:
    """converges / bounded error / diverges, from the largest position error over the last 5 s."""
    if "stopped" in m:
        return "diverges (run stopped)"
    if m["tail_max"] <= CONVERGED_M:
        return "converges"
    if m["tail_max"] <= BOUNDED_M:
        return f"bounded error {m['tail_max']:.1e} m"
    return "diverges" + (f" (torques saturated on {m['saturated']:.0f} % of the steps)" if m["saturated"] > 5 else "")


def _cells(m: dict) -> str:
    if "stopped" in m:
        return f"{m['stopped']} | - | - | - | - | - | - | {verdict(m)}"
    settle = "not settled" if m["settle"] is None else f"{m['settle']:.2f}"
    return (f"{m['final']:.1e} | {m['heading']:.1e} | {m['rms']:.3f} | {m['tail_max']:.1e} | {settle} | "
            f"{m['peak']:.2f} | {m['saturated']:.1f} | {verdict(m)}")


HEADER = ("final position error [m] | final heading error [rad] | rms position error [m] | "
          "max position error, last 5 s [m] | settling time (1 cm) [s] | peak torque [N m] | saturated steps [%] | "
          "verdict")


def scenario(name: str, ref_name: str):
    robot = nh.load_robot(name)
    q_joints, target = joint_preset(robot)
    return robot, make_reference(ref_name, vehicle=robot.vehicle), {"q_joints": q_joints, "joint_target": target}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=25.0)
    p.add_argument("--skip-tiago", action="store_true")
    p.add_argument("--skip-peak", action="store_true", help="leave out the equal-peak-torque tables")
    p.add_argument("--faults-only", action="store_true", help="only the faults table")
    p.add_argument("--laws", default=",".join(ALL_CONTROLLERS), help="laws, comma separated (default: all)")
    args = p.parse_args()
    laws = [n.strip() for n in args.laws.split(",") if n.strip()]
    start = time.perf_counter()
    print(f"duration {args.duration:g} s, dt 1 ms, start 0.5 m / 0.3 rad off at rest, URDF torque limits, "
          f"nonholo_pin {nh.__version__}, Python {platform.python_version()}, numpy {np.__version__}\n")

    if not args.faults_only:
        print("## The laws at equal linearised bandwidth\n")
        print(f"| robot | reference | controller | {HEADER} |")
        print("|---|---|---|" + "---|" * 8)
    for name, ref_name in [] if args.faults_only else NOMINAL:
        if args.skip_tiago and name.startswith("tiago"):
            continue
        robot, reference, kw = scenario(name, ref_name)
        for c in laws:
            print(f"| {name} | {ref_name} | {c} | {_cells(measure(robot, reference, c, args.duration, **kw))} |",
                  flush=True)

    if not args.skip_peak and not args.faults_only:
        for ref_name in ("circle", "sine"):
            robot, reference, _ = scenario("diffdrive", ref_name)
            cmp = run_comparison(robot, reference, duration=args.duration, equal="peak-torque")
            print(f"\n## diffdrive {ref_name} at equal peak torque {cmp.target_peak_torque_Nm:.3f} N m\n")
            print(markdown_table(cmp.rows), flush=True)

    robot, reference, kw = scenario("diffdrive", "circle")
    print("\n## Faults, diffdrive circle\n")
    print(f"| fault | controller | {HEADER} |")
    print("|---|---|" + "---|" * 8)
    for label, fault in FAULTS:
        for c in laws:
            m = measure(robot, reference, c, args.duration, **kw, **fault)
            print(f"| {label} | {c} | {_cells(m)} |", flush=True)
    print(f"\n(wall time {time.perf_counter() - start:.0f} s)")


if __name__ == "__main__":
    main()
