"""Track your own path: a CSV of waypoints (a U-turn) and a recorded drive (timed poses), library API.

    python examples/track_waypoints.py [DURATION_S]

``waypoints.csv`` (x, y in m, with a header) is driven at a constant 0.5 m/s by the differential drive
and by the car; the reference re-anchors its x-aligned frame every 60 degrees of turning, so the
U-turn is tracked on the x-aligned chained forms (n = 3 and n = 4). ``recorded_drive.csv`` (t, x, y,
theta) is driven at its recorded times. Each run starts 0.1 m and 0.1 rad off, at rest, with the
ideal (unclipped) law; by default it lasts the whole path.
"""

import sys
from pathlib import Path

import numpy as np

import nonholo_pin as nh
from nonholo_pin.control.path import PathReference

here = Path(__file__).resolve().parent
duration = float(sys.argv[1]) if len(sys.argv) > 1 else None


def track(robot, reference, label):
    T = reference.duration if duration is None else min(duration, reference.duration)
    run = nh.run_tracking(robot, reference, duration=T, dt=2e-3, offset=(0.0, 0.1, 0.1), torque_limits=None)
    a, p = run.arrays, reference.summary()
    last = a["position_error"][int(0.75 * (len(a["t"]) - 1)):]
    # the torque step over each switch of frame that happened in the run
    k = [int(np.searchsorted(a["t"], ta)) for ta in reference.anchor_times if ta < a["t"][-1]]
    jumps = [float(np.abs(a["tau"][i] - a["tau"][i - 1]).max()) for i in k]
    print(f"{label:<28} {robot.vehicle.name:<9} {p['path_length_m']:6.2f} m  {T:5.1f} s  anchors {p['anchors']}  "
          f"max kappa {p['max_curvature_per_m']:.2f} 1/m  final error {a['position_error'][-1]:.2e} m  "
          f"rms last quarter {np.sqrt(np.mean(last ** 2)):.2e} m  |dtau| at switches "
          f"{', '.join(f'{j:.1e}' for j in jumps) or '-'} N m")


for name in ("diffdrive", "carlike"):
    robot = nh.load_robot(name)
    transform = robot.vehicle.transform("x-aligned")        # n = 3 (diffdrive) or n = 4 (car)
    track(robot, PathReference.from_csv(here / "waypoints.csv", transform, speed=0.5), "waypoints.csv (U-turn)")
robot = nh.load_robot("carlike")
drive = PathReference.from_csv(here / "recorded_drive.csv", robot.vehicle.transform("x-aligned"))
track(robot, drive, "recorded drive (timed poses)")
