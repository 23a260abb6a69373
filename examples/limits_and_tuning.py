"""The same start, three ways: the ideal law, the law within the motors' limits, and tuned gains.

    python examples/limits_and_tuning.py [DURATION_S]

The shipped differential drive (3 N m motors) starts 0.5 m / 0.3 rad off a circle, at rest. The
ideal law asks more than the motors give; bounded, it saturates for a moment and still converges;
the tuner finds gains that never saturate, slip or tip over from this start.
"""

import sys

import nonholo_pin as nh

duration = float(sys.argv[1]) if len(sys.argv) > 1 else 20.0
robot = nh.load_robot("diffdrive")
circle = nh.Circle()
for label, limits in (("ideal", None), ("bounded", "urdf")):
    s = nh.run_tracking(robot, circle, nh.MotionForceController(robot, circle, torque_limits=limits),
                        duration=duration).summary
    print(f"{label:<8} peak |tau|/limit {s['peak_torque_ratio']:.2f}  saturated {100 * s['saturated_fraction']:.1f} %  "
          f"min normal force {s['min_normal_force_N']:.1f} N  final error {s['final_position_error_m']:.2e} m")
result = nh.tune_gains(robot, circle, duration=duration, kz_ratios=(1.0, 0.5), settle_tol_m=0.05)
s, row = result.run.summary, result.chosen
print(f"tuned    scale {row['scale']:.3f}, Kz {row['kz']:.3f}: saturated {100 * s['saturated_fraction']:.1f} %  "
      f"final error {s['final_position_error_m']:.2e} m  ({len(result.candidates)} runs)")
