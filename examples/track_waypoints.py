"""Track your own path: a CSV of waypoints (a U-turn) and a recorded drive (timed poses), library API.

    python examples/track_waypoints.py [DURATION_S]

Both robots drive both files. ``waypoints.csv`` (x, y in m, with a header) is driven at a constant
0.5 m/s; the reference re-anchors its x-aligned frame every 60 degrees of turning, so the U-turn is
tracked on the x-aligned chained forms (n = 3 for the differential drive, n = 4 for the car).
``recorded_drive.csv`` (t, x, y, theta) is driven at its recorded times. Each run starts 0.1 m and
0.1 rad off, at rest, with the ideal (unclipped) law; by default it lasts the whole path, DURATION_S
cuts every run short (the test runs it so). At each re-anchoring the script prints the torque step
over the switch next to the tracking error there: the step scales with the error.
"""

import sys
from pathlib import Path

import numpy as np

import nonholo_pin as nh

here = Path(__file__).resolve().parent
duration = float(sys.argv[1]) if len(sys.argv) > 1 else None
PATHS = (("waypoints.csv (U-turn)", "waypoints.csv"), ("recorded drive (timed poses)", "recorded_drive.csv"))


def switches(reference, a):
    """Per re-anchoring inside the run: (t_k s, |dtau| over the step that crosses it N m, position error m,
    heading error rad at t_k)."""
    out = []
    for ta in reference.anchor_times:
        k = int(np.searchsorted(a["t"], ta))  # t[k-1] < ta <= t[k]: the first step in the new frame
        if 0 < k < len(a["t"]):
            out.append((ta, float(np.abs(a["tau"][k] - a["tau"][k - 1]).max()), float(a["position_error"][k]),
                        float(abs(a["heading_error"][k]))))
    return out


def track(robot, reference, label):
    T = reference.duration if duration is None else min(duration, reference.duration)
    run = nh.run_tracking(robot, reference, nh.MotionForceController(robot, reference, torque_limits=None),
                          duration=T, dt=2e-3, offset=(0.0, 0.1, 0.1))
    a, p = run.arrays, reference.summary()
    last = a["position_error"][int(0.75 * (len(a["t"]) - 1)):]
    print(f"{label:<28} {robot.vehicle.name:<9} {p['path_length_m']:6.2f} m  {T:5.1f} s  anchors {p['anchors']}  "
          f"max kappa {p['max_curvature_per_m']:.2f} 1/m  final error {a['position_error'][-1]:.2e} m  "
          f"rms last quarter {np.sqrt(np.mean(last ** 2)):.2e} m")
    for ta, jump, e_pos, e_head in switches(reference, a):
        print(f"    switch at {ta:6.3f} s: |dtau| {jump:.1e} N m, error {e_pos:.1e} m / {e_head:.1e} rad")


for name in ("diffdrive", "carlike"):
    robot = nh.load_robot(name)
    transform = robot.vehicle.transform("x-aligned")        # n = 3 (diffdrive) or n = 4 (car)
    for label, file in PATHS:  # waypoints at 0.5 m/s; the recorded drive at its own times
        track(robot, nh.PathReference.from_csv(here / file, transform, speed=0.5 if file == "waypoints.csv" else None),
              label)
