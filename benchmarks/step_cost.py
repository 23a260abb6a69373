"""Median cost of one controller step, one simulation step and one pin.rnea call, from one process.

    python benchmarks/step_cost.py [--robot diffdrive carlike tiago] [--repeat 300]

The controller step is MotionForceController.step (chained transform, virtual law, one RNEA, force
split); the simulation step is one RK4 step of the constrained plant (four KKT solves), with the
plant's own KKT solver (``kkt="auto"``) and, side by side, with the Python Schur-complement solve it
replaced where J is constant (``kkt="python"``, kept as the tests' oracle). The rnea call on the same
model is the baseline the ratios are taken against.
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
    p.add_argument("--robot", nargs="+", default=["diffdrive", "carlike", "tiago"])
    p.add_argument("--repeat", type=int, default=300)
    args = p.parse_args()
    for name in args.robot:
        table(name, args.repeat)
        print()


def table(name: str, repeat: int) -> None:
    robot = nh.load_robot(name)
    reference = make_reference(robot.vehicle.default_reference, vehicle=robot.vehicle)
    ctrl = MotionForceController(robot, reference)
    plant = ConstrainedPlant(robot, ctrl.B)
    python_plant = ConstrainedPlant(robot, ctrl.B, kkt="python")
    q, _ = initial_state(robot, reference)
    rng = np.random.default_rng(0)
    R = robot.null_space(q)
    v = R @ rng.normal(size=R.shape[1])
    tau = ctrl(0.0, q, v)
    a = rng.normal(size=robot.nv)
    data = robot.model.createData()
    model = robot.model

    rows = [
        ("pin.rnea (baseline)", median_us(lambda: pin.rnea(model, data, q, v, a), repeat)),
        ("controller step", median_us(lambda: ctrl.step(1.0, q, v), repeat)),
        (f"simulation step (RK4, {plant.kkt} KKT)", median_us(lambda: plant.rk4_step(q, v, tau, 1e-3), repeat)),
        (f"  one KKT solve ({plant.kkt})", median_us(lambda: plant.acceleration(q, v, tau), repeat)),
    ]
    if plant.kkt != "python":  # the replaced solve, side by side
        rows += [
            ("simulation step (RK4, python KKT)", median_us(lambda: python_plant.rk4_step(q, v, tau, 1e-3), repeat)),
            ("  one KKT solve (python)", median_us(lambda: python_plant.acceleration(q, v, tau), repeat)),
        ]
    base = rows[0][1]
    print(f"robot {name} (nv = {robot.nv}), numpy {np.__version__}, pinocchio {pin.__version__}, "
          f"Python {platform.python_version()}, {repeat} batches of 20 calls, median\n")
    print(f"| {'operation':<34} | {'median [us]':>11} | {'x rnea':>7} |")
    print(f"|{'-' * 36}|{'-' * 12}:|{'-' * 8}:|")
    for label, us in rows:
        print(f"| {label:<34} | {us:>11.1f} | {us / base:>7.1f} |")


if __name__ == "__main__":
    main()
