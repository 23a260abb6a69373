"""A car-like URDF the library has never seen: wheels, steering and vehicle class from its geometry.

    python examples/car_from_geometry.py [DURATION_S]

Every joint of the shipped car is renamed, so nothing can be found by name; the robot is then tracked
on the car's own chained form (n = 4) of a sine path from 0.5 m / 0.3 rad off.
"""

import sys
import tempfile
from pathlib import Path

import nonholo_pin as nh

duration = float(sys.argv[1]) if len(sys.argv) > 1 else 15.0
shipped = Path(nh.model.sources.shipped_urdf_dir()) / "carlike.urdf"
text = shipped.read_text()
for old, new in {"wheel_left": "rl", "wheel_right": "rr", "front_wheel": "fork_spin", "steering": "fork_yaw"}.items():
    text = text.replace(old, new)
path = Path(tempfile.mkdtemp()) / "my_car.urdf"
path.write_text(text)

robot = nh.load_robot(path)                                   # nothing named
print(robot.layout.describe())                                # roles and why
print("vehicle:", robot.vehicle.name, "| wheelbase", round(robot.vehicle.wheelbase, 4), "m")
reference = nh.SinePath(transform=robot.vehicle.transform("car-x-aligned"))
run = nh.run_tracking(robot, reference, duration=duration, offset=(0.0, 0.5, 0.3))
s = run.summary
print(f"after {duration:g} s: position error {s['final_position_error_m']:.3e} m, "
      f"peak |tau| / limit {s['peak_torque_ratio']:.2f}, saturated {100 * s['saturated_fraction']:.1f} % of steps")
