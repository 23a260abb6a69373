"""Track a circle with the shipped differential drive, using the library API.

    python examples/track_circle.py [DURATION_S]
"""

import sys

import numpy as np

import nonholo_pin as nh

duration = float(sys.argv[1]) if len(sys.argv) > 1 else 20.0
robot = nh.load_robot("diffdrive")                        # planar root, wheels found from the geometry
reference = nh.Circle(radius=1.0, speed=0.5)               # heading chained form, u1d = 0.5 rad/s
controller = nh.MotionForceController(robot, reference, gains=nh.gains_from_poles([-1.5, -1.5], k1=1.0), Kz=10.0)
q0, v0 = nh.initial_state(robot, reference, offset=(0.0, 0.5, 0.3))  # 0.5 m, 0.3 rad off, at rest
plant = nh.ConstrainedPlant(robot, controller.B)          # KKT forward dynamics + RK4 on the Lie group
log = nh.simulate(plant, controller, q0, v0, duration, 1e-3)

x_d, _, _ = reference.evaluate(log.t[-1])
pose_d = reference.pose(x_d)                               # chained values -> world pose
pose = robot.vehicle_pose(log.q[-1])
lam_d = nh.ConstraintForceAlongReference(controller, log.q[-1])(log.t[-1])
print(f"after {log.t[-1]:.1f} s:")
print(f"  position error  {np.hypot(*(pose[:2] - pose_d[:2])):.3e} m")
print(f"  heading error   {abs(np.angle(np.exp(1j * (pose[2] - pose_d[2])))):.3e} rad")
print(f"  |lam - lam_d|   {np.abs(log.lam[-1] - lam_d).max():.3e} N  (lam = {np.round(log.lam[-1], 3)} N)")
print(f"  max |J v|       {np.abs(log.jv).max():.3e} m/s")
