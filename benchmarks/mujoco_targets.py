"""The MuJoCo issue's measured targets: the same controller on MuJoCo's friction contacts and on the KKT plant.

    python benchmarks/mujoco_targets.py [--duration 25] [--tc 0.005]

Rows: the shipped diffdrive and the three-support test robot (tests/data/three_support.urdf), circle
and sine, 25 s from 0.5 m / 0.3 rad at rest, friction 1.0; the diffdrive on ice (friction 0.02);
tiago_no_hand on the circle, 15 s from 0.2 m / 0.1 rad, its arm at the preset pose held by the law.
Torque limits from the URDF, dt = MuJoCo's timestep = 1 ms, contact time constant tc. Then the
open-loop agreement: constant wheel torques (0.5, -0.3) N m for 3 s from rest, MuJoCo at tc = 0.2 ms
(and 1 ms), step 0.1 ms, against the KKT plant.

Columns: final position error (m); max contact-point slip over the run and lateral slip (m/s);
lateral slip over the second half; the controller's lambda vs MuJoCo's contact forces, rms over the
second half relative to the rms of lambda; the same for the normal forces vs the spatial balance;
wall time per simulated second, MuJoCo and KKT plants (controller included in both).
"""

from __future__ import annotations

import argparse
import platform
import time
import warnings
from pathlib import Path

import numpy as np

import nonholo_pin as nh
from nonholo_pin.control.actuation import actuation_matrix
from nonholo_pin.control.presets import joint_preset, make_reference
from nonholo_pin.sim.constrained_plant import ConstrainedPlant
from nonholo_pin.sim.mujoco_plant import MujocoPlant
from nonholo_pin.sim.scenario import run_tracking
from nonholo_pin.sim.simulator import simulate

THREE = str(Path(__file__).resolve().parents[1] / "tests" / "data" / "three_support.urdf")
ROWS = [
    ("diffdrive", "circle", 1.0, None, (0.0, 0.5, 0.3)),
    ("diffdrive", "sine", 1.0, None, (0.0, 0.5, 0.3)),
    (THREE, "circle", 1.0, None, (0.0, 0.5, 0.3)),
    (THREE, "sine", 1.0, None, (0.0, 0.5, 0.3)),
    ("diffdrive", "circle", 0.02, None, (0.0, 0.5, 0.3)),
    ("tiago_no_hand", "circle", 1.0, 15.0, (0.0, 0.2, 0.1)),
]


def closed_loop(robot, reference, plant, duration, offset, friction=1.0, tc=None):
    """The CLI's pipeline (run_tracking) on the named plant: (run, wall time s)."""
    q_joints, _ = joint_preset(robot)
    start = time.perf_counter()
    run = run_tracking(robot, reference, duration=duration, offset=offset, q_joints=q_joints, friction=friction,
                       plant=nh.MujocoPlantOptions(contact_timeconst=tc), feasibility="off")  # the law as it is
    return run, time.perf_counter() - start


def open_loop(tc: float) -> float:
    """Final position difference (m) MuJoCo (tc, step 0.1 ms) vs KKT, torques (0.5, -0.3) N m for 3 s."""
    robot = nh.load_robot("diffdrive")
    tau = np.array([0.5, -0.3])
    q0, v0 = robot.configuration(0.2, -0.1, 0.4), np.zeros(robot.nv)
    ends = []
    for plant in (ConstrainedPlant(robot, actuation_matrix(robot)[0]),
                  MujocoPlant(robot, timestep=1e-4, contact_timeconst=tc)):
        ends.append(robot.base_pose(simulate(plant, lambda t, q, v: tau, q0, v0, 3.0, 1e-3).q[-1]))
    return float(np.hypot(*(ends[0][:2] - ends[1][:2])))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=25.0)
    p.add_argument("--tc", type=float, default=5e-3, help="contact time constant, s")
    args = p.parse_args()
    warnings.simplefilter("ignore", UserWarning)  # tiago's antenna inertias, replaced (see mujoco_model)
    print(f"dt = timestep 1 ms, tc {args.tc:g} s, torque limits urdf, Python {platform.python_version()}")
    print("| robot | reference | friction | final error [m] | max slip [m/s] | max lateral slip [m/s] | "
          "lateral slip, 2nd half [m/s] | slip detected | lambda rms rel. | normal rms rel. | "
          "wall / sim s, MuJoCo [s] | wall / sim s, KKT [s] |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name, ref_name, mu, duration, offset in ROWS:
        duration = duration or args.duration
        robot = nh.load_robot(name)
        reference = make_reference(ref_name, vehicle=robot.vehicle)
        run, wall = closed_loop(robot, reference, "mujoco", duration, offset, mu, args.tc)
        _, wall_kkt = closed_loop(robot, reference, "kkt", duration, offset)
        rep, a = run.summary, run.arrays
        err = a["position_error"]
        late = a["t"] >= 0.5 * a["t"][-1]
        lat2 = float(np.abs(a["wheel_slip"][late, :, 1]).max())
        label = Path(name).stem
        print(f"| {label} | {ref_name} | {mu:g} | {err[-1]:.2e} | {rep['max_slip_m_per_s']:.2e} | "
              f"{rep['max_lateral_slip_m_per_s']:.2e} | {lat2:.2e} | {rep['slip_detected']} | "
              f"{rep['contact_force_rms_relative']:.1e} | {rep['normal_force_rms_relative']:.1e} | "
              f"{wall / duration:.3f} | {wall_kkt / duration:.3f} |", flush=True)
    for tc in (2e-4, 1e-3):
        print(f"open loop, diffdrive, (0.5, -0.3) N m for 3 s, tc = {tc * 1e3:g} ms, step 0.1 ms: "
              f"|p_MuJoCo - p_KKT| = {open_loop(tc):.2e} m", flush=True)


if __name__ == "__main__":
    main()
