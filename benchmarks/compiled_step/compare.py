"""A compiled RK4 step (kernel.cpp, built by build.sh) against ConstrainedPlant's Python one, in one process.

    bash benchmarks/compiled_step/build.sh && python benchmarks/compiled_step/compare.py [--robot diffdrive tiago]

A measurement for issue 11 (how far a compiled simulation step gets), not part of the library. For each
robot (constant J on the C++ KKT: planar root, unbounded and bounded revolute and prismatic joints):

1. the same step: the compiled step against ``ConstrainedPlant._rk4_constant`` on the states of a
   recorded 2 s closed loop (every 50th step), the largest difference (q+ as a tangent vector; v+, a_1
   and lambda_1 relative to max(1, |x|));
2. the cost of one step, interleaved batch by batch with one ``pin.rnea`` call (the baseline of
   benchmarks/step_cost.py) and the Python step, medians;
3. (``--run``, diffdrive) the whole 25 s circle: ``simulate`` with the paper controller on the Python
   plant and on the same plant stepping through the compiled kernel, each twice, interleaved.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

import nonholo_pin as nh
from nonholo_pin.controller import MotionForceController
from nonholo_pin.scenario import initial_state, make_reference, run_tracking
from nonholo_pin.simulator import ConstrainedPlant, simulate

sys.path.insert(0, str(Path(__file__).resolve().parent / "build"))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from step_cost import interleaved_median_us  # noqa: E402

try:
    import compiled_rk4  # noqa: E402
except ImportError:
    raise SystemExit("build the kernel first: bash benchmarks/compiled_step/build.sh") from None

_TYPES = {"JointModelPlanar": "planar", "JointModelRUBZ": "rubz", "JointModelRZ": "rz", "JointModelPZ": "pz"}


def kernel(robot, plant: ConstrainedPlant):
    """The compiled step for the robot's model (the same joints, placements, inertias and armature)."""
    m = robot.model
    joints = range(1, m.njoints)
    types = [_TYPES.get(m.joints[j].shortname()) for j in joints]
    if None in types:
        raise SystemExit(f"{robot.name}: joint types {sorted({m.joints[j].shortname() for j in joints})}; the kernel "
                         f"has {sorted(_TYPES)}")
    return compiled_rk4.Rk4Step(types, [int(m.parents[j]) for j in joints], [m.jointPlacements[j].homogeneous for j in joints],
                                [m.inertias[j].mass for j in joints], [m.inertias[j].lever for j in joints],
                                [m.inertias[j].inertia for j in joints], np.array(m.armature), plant._J_const, plant.kb)


class CompiledPlant(ConstrainedPlant):
    """ConstrainedPlant whose held-torque step is the compiled kernel's."""

    def __init__(self, robot, B):
        super().__init__(robot, B)
        self._kernel = kernel(robot, self)

    def step(self, tau, dt, torque_at=None, t: float = 0.0):
        self._q, self._v, a, lam = self._kernel.step(self._q, self._v, self.B.dot(tau), dt)
        return a, lam


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--robot", nargs="+", default=["diffdrive", "tiago"])
    p.add_argument("--repeat", type=int, default=100)
    p.add_argument("--run", action="store_true", help="also the whole 25 s diffdrive circle on both plants")
    args = p.parse_args()
    for name in args.robot:
        robot = nh.load_robot(name)
        ref = make_reference(robot.vehicle.default_reference, vehicle=robot.vehicle)
        ctrl = MotionForceController(robot, ref)
        plant = ConstrainedPlant(robot, ctrl.B)
        if not plant._constant_cpp:
            raise SystemExit(f"{name}: not a constant-J robot on the C++ KKT")
        k = kernel(robot, plant)
        run = run_tracking(robot, ref, duration=2.0)
        worst = 0.0
        for q, v, tau in zip(run.arrays["q"][::50], run.arrays["v"][::50], run.arrays["tau"][::50]):
            a, b = plant._rk4_constant(q, v, tau, 1e-3), k.step(q, v, ctrl.B.dot(tau), 1e-3)
            # q+ as the tangent difference (m, rad); v+, a_1 and lambda_1 relative to max(1, |x|)
            worst = max(worst, np.abs(pin.difference(robot.model, a[0], b[0])).max(),
                        *(np.abs(x - y).max() / max(1.0, np.abs(x).max()) for x, y in zip(a[1:], b[1:])))
        q, v, tau = run.arrays["q"][500], run.arrays["v"][500], run.arrays["tau"][500]
        f, data = ctrl.B.dot(tau), robot.model.createData()
        us = interleaved_median_us({"rnea": lambda: pin.rnea(robot.model, data, q, v, v),
                                    "python": lambda: plant._rk4_constant(q, v, tau, 1e-3),
                                    "compiled": lambda: k.step(q, v, f, 1e-3)}, args.repeat)
        print(f"{name} (nv = {robot.nv}): compiled vs Python RK4 step, largest relative difference {worst:.1e}")
        print(f"  pin.rnea {us['rnea']:.2f} us; RK4 step: Python {us['python']:.1f} us = {us['python'] / us['rnea']:.1f}x "
              f"rnea, compiled {us['compiled']:.1f} us = {us['compiled'] / us['rnea']:.1f}x rnea "
              f"({us['python'] / us['compiled']:.1f}x faster)")
    if args.run:
        robot = nh.load_robot("diffdrive")
        ref = make_reference("circle", vehicle=robot.vehicle)
        ctrl = MotionForceController(robot, ref)
        q0, v0 = initial_state(robot, ref)
        plants = {"Python plant": ConstrainedPlant(robot, ctrl.B), "compiled plant": CompiledPlant(robot, ctrl.B)}
        logs = {}
        for _ in range(2):
            for label, plant in plants.items():
                t0 = time.perf_counter()
                logs[label] = simulate(plant, ctrl, q0, v0, 25.0, 1e-3)
                wall = time.perf_counter() - t0
                print(f"  simulate, diffdrive circle 25 s, paper controller, {label}: {wall:.2f} s = {25.0 / wall:.1f}x "
                      "real time")
        a, b = logs["Python plant"], logs["compiled plant"]
        print(f"  final states differ by {np.abs(pin.difference(robot.model, a.q[-1], b.q[-1])).max():.1e}")


if __name__ == "__main__":
    main()
