"""Cost of the feasibility filter per control step against one pin.rnea and one paper-law step, from one process.

    python benchmarks/feasibility_cost.py [--robot diffdrive tiago_no_hand] [--duration 6]

States: recorded along a filtered run from a far start (diffdrive: (1.927, -2.978, -2.5), a start that slips and
tips without the filter; tiago_no_hand: track's default start), so that they include steps where the QP decides.
On each recorded state, interleaved state by state: one ``pin.rnea`` (the baseline of every ratio), the paper law's
step (``MotionForceController.step``, the compiled step where installed) and the filter's step
(``FeasibilityFilter.__call__``), each timed with the process's CPU time (the machine may be shared: CPU time does
not count the waits for a core). The filter's steps are reported apart where the closed form answered (only the
box binds, or nothing does) and where the QP ran; medians over the states of each kind.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np
import pinocchio as pin

import nonholo_pin as nh
from nonholo_pin.control.feasibility import FeasibilityFilter
from nonholo_pin.control.presets import joint_preset
from nonholo_pin.model.loads import GroundLoads

STARTS = {"diffdrive": (1.927, -2.978, -2.5), "tiago_no_hand": (0.0, 0.5, 0.3)}


def record(robot, name, duration):
    """(run, states): a filtered run and its (q, v, tau_p) at every step."""
    q_joints, joint_target = joint_preset(robot)
    ref = nh.Circle()
    law = nh.MotionForceController(robot, ref, torque_limits="urdf", joint_target=joint_target)
    states = []
    inner = FeasibilityFilter.__call__

    def spy(self, q, v, tau_p, count=True):
        if count:
            states.append((q.copy(), v.copy(), tau_p.copy()))
        return inner(self, q, v, tau_p, count)

    FeasibilityFilter.__call__ = spy
    try:
        run = nh.run_tracking(robot, ref, law, duration=duration, offset=STARTS.get(name, (0.0, 0.5, 0.3)),
                              q_joints=q_joints)
    finally:
        FeasibilityFilter.__call__ = inner
    return run, law, states


def cpu_us(fn, *args) -> float:
    t0 = time.process_time_ns()
    fn(*args)
    return (time.process_time_ns() - t0) / 1e3


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", nargs="+", default=["diffdrive", "tiago_no_hand"])
    ap.add_argument("--duration", type=float, default=6.0, help="s of the recorded run (default 6)")
    ap.add_argument("--states", type=int, default=1500, help="states timed (evenly spaced, default 1500)")
    args = ap.parse_args(argv)
    print(f"python {platform.python_version()}, pinocchio {pin.__version__}, load average {os.getloadavg()[0]:.1f}")
    print("| robot | nv | actuators | rows | states (closed form / QP) | rnea [us] | paper step [us] | "
          "filter, closed form [us] | filter, QP [us] | closed form / rnea | QP / rnea | QP steps in the run [%] |")
    print("|" + "---|" * 12)
    for name in args.robot:
        robot = nh.load_robot(name)
        run, law, states = record(robot, name, args.duration)
        filt = FeasibilityFilter(robot, GroundLoads(robot), law.B, law.torque_bound, mu=0.8)
        stepper = law.unbounded()
        data = robot.model.createData()
        zero = np.zeros(robot.nv)
        sel = states[:: max(1, len(states) // args.states)]
        rnea, step, closed, qp = [], [], [], []
        for k, (q, v, tau_p) in enumerate(sel):
            rnea.append(cpu_us(pin.rnea, robot.model, data, q, v, zero))
            step.append(cpu_us(stepper.step, k * 1e-3, q, v))
            before = filt.qp_steps
            t = cpu_us(filt, q, v, tau_p)
            (qp if filt.qp_steps > before else closed).append(t)
        r = float(np.median(rnea))
        med = lambda x: float(np.median(x)) if x else float("nan")  # noqa: E731
        s = run.summary
        print(f"| {name} | {robot.nv} | {law.B.shape[1]} | {filt.qp.nin} | {len(closed)} / {len(qp)} | {r:.2f} | "
              f"{med(step):.2f} | {med(closed):.1f} | {med(qp):.1f} | {med(closed) / r:.0f} | {med(qp) / r:.0f} | "
              f"{100 * s['feasibility_qp_fraction']:.1f} |")


if __name__ == "__main__":
    main()
