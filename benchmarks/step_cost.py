"""Median cost of one controller step, one simulation step and one pin.rnea call, from one process.

    python benchmarks/step_cost.py [--robot diffdrive] [--repeat 2000]

The controller step is MotionForceController.step (chained transform, virtual law, one RNEA, force
split); the simulation step is one RK4 step of the constrained plant (four KKT solves). The rnea
call on the same model is the baseline the ratios are taken against.
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np
import pinocchio as pin

import nonholo_pin as nh
from nonholo_pin.controller import MotionForceController
from nonholo_pin.scenario import initial_state, make_reference
from nonholo_pin.simulator import ConstrainedPlant


def median_us(fn, repeat: int, inner: int = 20) -> float:
    """Median over ``repeat`` batches of the per-call time of ``inner`` calls, in microseconds."""
    fn()  # warm up
    samples = np.empty(repeat)
    for i in range(repeat):
        t0 = time.perf_counter()
        for _ in range(inner):
            fn()
        samples[i] = (time.perf_counter() - t0) / inner
    return float(np.median(samples) * 1e6)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--robot", default="diffdrive")
    p.add_argument("--repeat", type=int, default=300)
    args = p.parse_args()

    robot = nh.load_robot(args.robot)
    reference = make_reference(robot.vehicle.default_reference, vehicle=robot.vehicle)
    ctrl = MotionForceController(robot, reference)
    plant = ConstrainedPlant(robot, ctrl.B)
    q, _ = initial_state(robot, reference)
    rng = np.random.default_rng(0)
    R = robot.null_space(q)
    v = R @ rng.normal(size=R.shape[1])
    tau = ctrl(0.0, q, v)
    a = rng.normal(size=robot.nv)
    data = robot.model.createData()
    model = robot.model

    rows = [
        ("pin.rnea (baseline)", median_us(lambda: pin.rnea(model, data, q, v, a), args.repeat)),
        ("controller step", median_us(lambda: ctrl.step(1.0, q, v), args.repeat)),
        ("simulation step (RK4, 4 KKT)", median_us(lambda: plant.rk4_step(q, v, tau, 1e-3), args.repeat)),
        ("  one KKT solve", median_us(lambda: plant.acceleration(q, v, tau), args.repeat)),
    ]
    base = rows[0][1]
    print(f"robot {args.robot} (nv = {robot.nv}), numpy {np.__version__}, pinocchio {pin.__version__}, "
          f"Python {platform.python_version()}, {args.repeat} batches of 20 calls, median\n")
    print(f"| {'operation':<30} | {'median [us]':>11} | {'x rnea':>7} |")
    print(f"|{'-' * 32}|{'-' * 12}:|{'-' * 8}:|")
    for name, us in rows:
        print(f"| {name:<30} | {us:>11.1f} | {us / base:>7.1f} |")


if __name__ == "__main__":
    main()
