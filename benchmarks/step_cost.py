"""Median cost of one controller step, one simulation step and one pin.rnea call, from one process.

    python benchmarks/step_cost.py [--robot diffdrive carlike racecar tiago] [--repeat 100] [--best] [--run]

The controller step is MotionForceController.step (chained transform, virtual law, one RNEA, force
split) as the controller takes it by default (``kernel="auto"``: the compiled step of
nonholo_pin.control.compiled_control where it is installed and fits the robot), and its Python step
(``python_step``) beside it;
the simulation step is one RK4 step of the constrained plant (four KKT solves) as the plant takes
it by default (``rk4="auto"``: the compiled step of nonholo_pin.sim.compiled_step where it is installed: J
constant, or steered wheels on the planar root), its Python step (``rk4="python"``) with the plant's own KKT
solver (``kkt="auto"``) and,
side by side, with the checked Python Schur-complement solve (``kkt="python"``, the tests' oracle where the
C++ one is used; for a robot with one steering joint whose default is the Python solve, the C++ one its rank
certificate allows, ``kkt="cpp"``). ``racecar`` is the MIT racecar of tests/data/robots (an Ackermann car: two
steered front wheels held by a linkage), where that copy has it. Each fast path is timed against
the implementation it replaced, kept in the library as the tests' oracle
(``tests/oracles/control_step.step_reference``, ``ConstrainedPlant.rk4_step_reference`` and
``ConstrainedPlant.acceleration``): "previous" columns. "its Pinocchio calls only" is what an RK4 step with
the C++ KKT cannot do without: four times ``integrate``, ``crba``, ``nonLinearEffects`` and
``forwardDynamics(f, J, gamma)``, with nothing between them; the rest of the step's cost is Python. The
rnea call on the same model is the baseline every ratio is taken against. The operations are
interleaved batch by batch (the machine may be shared) and each figure is the median over the
batches; ``--best`` takes the fastest batch instead (where other jobs hold the cores for much of the time, the
median mixes their share in, and the fastest batch is what the code itself costs). ``--run`` adds the whole
diffdrive circle (25 s, ``run_tracking`` as ``nonholo-pin track`` runs it, three times, interleaved with the
same run on the Python controller step and on both Python steps): its real-time factor by wall clock and by
the process's CPU time (the latter does not count the time other jobs hold the cores).
``--adaptive`` adds the adaptive law's step (nonholo_pin.control.adaptive, docs/adaptive.md) on the diffdrive
circle: replayed closed-loop states (the run with the plant's masses x 1.2, t = 15-17 s, 2000 consecutive steps,
each law stepping through them in order so its updates, schedule and integral states run as in a simulation; after
the last state a fresh copy of the law starts again),
against one RNEA, the paper's compiled step and its Python step, all in this one process, interleaved in two
groups (the chassis law; the other options), each with the RNEA and the paper's two steps. ``--cpu-clock`` times
by this thread's CPU time instead of the wall clock.
"""

from __future__ import annotations

import argparse
import copy
import platform
import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

import nonholo_pin as nh
from nonholo_pin.control.controller import MotionForceController
from nonholo_pin.control.presets import make_reference
from nonholo_pin.sim.constrained_plant import ConstrainedPlant
from nonholo_pin.sim.scenario import initial_state, run_tracking

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the tests' oracles: the reference steps
from tests.oracles.control_step import step_reference  # noqa: E402

#: The clock of :func:`interleaved_median_us`: wall time, or with ``--cpu-clock`` this thread's CPU time (which does
#: not count the time other jobs hold the cores: the figures of a loaded machine).
CLOCK = {"clock": time.perf_counter}

#: Robots by name: a shipped or known name, or the racecar's description in the tests' data.
SOURCES = {"racecar": Path(__file__).resolve().parents[1] / "tests" / "data" / "robots" / "racecar" /
           "racecar_description" / "urdf" / "racecar.xacro"}


def interleaved_median_us(fns: dict, repeat: int, inner: int = 100, best: bool = False) -> dict[str, float]:
    """Median (``best``: minimum) over ``repeat`` rounds of the per-call time of ``inner`` calls of each function,
    in microseconds; every round times each function once, in turn."""
    clock = CLOCK["clock"]
    for fn in fns.values():
        fn()  # warm up
    samples = {name: np.empty(repeat) for name in fns}
    for i in range(repeat):
        for name, fn in fns.items():
            t0 = clock()
            for _ in range(inner):
                fn()
            samples[name][i] = (clock() - t0) / inner
    stat = np.min if best else np.median
    return {name: float(stat(s) * 1e6) for name, s in samples.items()}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--robot", nargs="+", default=["diffdrive", "carlike", "racecar", "tiago"])
    p.add_argument("--repeat", type=int, default=100)
    p.add_argument("--best", action="store_true", help="the fastest round instead of the median (a busy machine)")
    p.add_argument("--run", action="store_true", help="also time the whole 25 s diffdrive circle run")
    p.add_argument("--adaptive", action="store_true", help="also time the adaptive law's step (diffdrive circle)")
    p.add_argument("--adaptive-only", action="store_true", help="only the adaptive law's table")
    p.add_argument("--cpu-clock", action="store_true", help="time by this thread's CPU time, not the wall clock")
    args = p.parse_args()
    if args.cpu_clock:
        CLOCK["clock"] = time.thread_time
    if args.adaptive_only:
        adaptive_table(args.repeat)
        return
    print(f"numpy {np.__version__}, pinocchio {pin.__version__}, Python {platform.python_version()}, "
          f"{args.repeat} interleaved rounds of 100 calls, {'fastest round' if args.best else 'median'}\n")
    for name in args.robot:
        if name in SOURCES and not SOURCES[name].exists():
            print(f"{name}: {SOURCES[name]} is not in this copy (tests/data/robots/README.md, Licences)\n")
            continue
        table(name, args.repeat, args.best)
        print()
    if args.run:
        whole_run()
    if args.adaptive:
        adaptive_table(args.repeat)


def adaptive_table(repeat: int) -> None:
    """The adaptive step's cost on the diffdrive circle (module docstring), against one RNEA and the paper's steps."""
    from nonholo_pin.control.adaptive import AdaptiveController

    robot = nh.load_robot("diffdrive")
    reference = make_reference("circle", vehicle=robot.vehicle)
    record = AdaptiveController(MotionForceController(robot, reference, torque_limits="urdf"), ["chassis"])
    run = run_tracking(robot, reference, record, duration=17.0, faults=nh.Faults(plant_mass_scale=1.2))
    keep = run.arrays["t"] >= 15.0
    states = list(zip(run.arrays["t"][keep][:2000], run.arrays["q"][keep][:2000], run.arrays["v"][keep][:2000]))
    model, data = robot.model, robot.model.createData()
    t0, q0, v0 = states[0]
    a0 = np.random.default_rng(0).normal(size=robot.nv)

    def law(kernel, **kw):
        return AdaptiveController(MotionForceController(robot, reference, torque_limits="urdf", kernel=kernel), **kw)

    laws = {
        "paper step (compiled)": MotionForceController(robot, reference, torque_limits="urdf"),
        "paper step (Python)": MotionForceController(robot, reference, torque_limits="urdf", kernel="python"),
        "adaptive, chassis (compiled)": law("auto", adapt=["chassis"]),
        "adaptive, chassis (Python)": law("python", adapt=["chassis"]),
        "adaptive + integral 0.75 (compiled)": law("auto", adapt=["chassis"], integral=0.75),
        "adaptive + integral 0.75 (Python)": law("python", adapt=["chassis"], integral=0.75),
        "integral 0.75 only (compiled)": law("auto", adapt=None, integral=0.75),
        "integral 0.75 only (Python)": law("python", adapt=None, integral=0.75),
        "adaptive, ce law (Python)": law("auto", adapt=["chassis"], law="ce"),
        "adaptive, tracking term only (compiled)": law("auto", adapt=["chassis"], leak=0.0, composite=0.0),
    }
    for name, c in laws.items():
        if "compiled" in name and c.kernel != "compiled":
            print(f"({name}: the compiled step is not installed or is older than its source; Python step timed)")

    def replay(c):
        pristine = copy.deepcopy(c)
        pos = {"k": 0, "c": c}

        def call():  # the next recorded state, in order; after the last, a fresh copy starts again (no time jump)
            k = pos["k"]
            t, q, v = states[k]
            pos["c"].step(t, q, v)
            k += 1
            if k == len(states):
                k, pos["c"] = 0, copy.deepcopy(pristine)
            pos["k"] = k

        return call

    base = ["paper step (compiled)", "paper step (Python)"]
    groups = [base + ["adaptive, chassis (compiled)", "adaptive, chassis (Python)"],
              base + [n for n in laws if n not in base and not n.startswith("adaptive, chassis")]]
    print(f"robot diffdrive (nv = {robot.nv}), circle, replayed states (mass x 1.2, t = 15-17 s); two groups, each "
          "interleaved on its own (fewer operations per round: less cache competition between them)\n")
    print(f"| {'operation':<40} | {'median [us]':>11} | {'x rnea':>7} | {'x paper compiled':>16} | "
          f"{'x paper Python':>14} |")
    print(f"|{'-' * 42}|{'-' * 12}:|{'-' * 8}:|{'-' * 17}:|{'-' * 15}:|")
    for i, group in enumerate(groups):
        fns = {"pin.rnea": lambda: pin.rnea(model, data, q0, v0, a0)}
        if i == 0:
            fns["pin.computeJointTorqueRegressor"] = lambda: pin.computeJointTorqueRegressor(model, data, q0, v0, a0)
        fns.update({name: replay(laws[name]) for name in group})
        us = interleaved_median_us(fns, repeat)
        rnea, comp, py = us["pin.rnea"], us["paper step (compiled)"], us["paper step (Python)"]
        for name, u in us.items():
            kernel = laws[name].kernel if name in laws else ""
            label = name if not kernel or kernel in name.lower() else f"{name} [{kernel}]"
            print(f"| {label:<40} | {u:>11.1f} | {u / rnea:>7.1f} | {u / comp:>16.2f} | {u / py:>14.2f} |")


def whole_run(duration: float = 25.0, runs: int = 3) -> None:
    """Real-time factor of the diffdrive circle run, by wall clock and by CPU time, over ``runs`` runs of each
    configuration, interleaved: the defaults (the compiled controller and RK4 steps where installed), the compiled
    RK4 step under the Python controller step, and both Python steps."""
    robot = nh.load_robot("diffdrive")
    reference = make_reference("circle", vehicle=robot.vehicle)
    configs = {"defaults": ("auto", "auto"), "Python controller": ("python", "auto"),
               "both Python": ("python", "python")}

    def one_run(kernel, rk4, duration):
        law = nh.MotionForceController(robot, reference, torque_limits="urdf", kernel=kernel)
        # the law's own cost (the filter's: benchmarks/feasibility_cost.py)
        return run_tracking(robot, reference, law, nh.KKTPlantOptions(rk4=rk4), duration=duration,
                            feasibility="off")

    for kernel, rk4 in configs.values():
        one_run(kernel, rk4, 1.0)  # first-run costs
    walls = {name: [] for name in configs}
    finals = {}
    for _ in range(runs):
        for name, kw in configs.items():
            wall, cpu = time.perf_counter(), time.process_time()
            run = one_run(*kw, duration)
            wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
            walls[name].append(wall)
            finals[name] = run.arrays["q"][-1]
            print(f"whole run (diffdrive circle, {duration:g} s, run_tracking, {name}): {wall:.2f} s wall = "
                  f"{duration / wall:.1f}x real time; {cpu:.2f} s CPU = {duration / cpu:.1f}x")
    for name in configs:
        w = walls[name]
        print(f"{name}: median {duration / float(np.median(w)):.1f}x real time, best {duration / min(w):.1f}x")
    gap = max(np.abs(pin.difference(robot.model, finals["defaults"], q)).max() for q in finals.values())
    print(f"final configurations of the three runs differ by at most {gap:.1e} (m, rad)")


def table(name: str, repeat: int, best: bool = False) -> None:
    robot = nh.load_robot(SOURCES.get(name, name))
    reference = make_reference(robot.vehicle.default_reference, vehicle=robot.vehicle)
    ctrl = MotionForceController(robot, reference)
    plant = ConstrainedPlant(robot, ctrl.B)
    python_step = ConstrainedPlant(robot, ctrl.B, rk4="python")
    python_plant = ConstrainedPlant(robot, ctrl.B, kkt="python")
    q, _ = initial_state(robot, reference)
    rng = np.random.default_rng(0)
    R = robot.null_space(q)
    v = R @ rng.normal(size=R.shape[1])
    tau = ctrl(0.0, q, v)
    a = rng.normal(size=robot.nv)
    data = robot.model.createData()
    model = robot.model

    # (label, new, previous or None), in the table's order
    ops = [
        ("pin.rnea (baseline)", lambda: pin.rnea(model, data, q, v, a), None),
        (f"controller step ({ctrl.kernel})", lambda: ctrl.step(1.0, q, v), lambda: step_reference(ctrl, 1.0, q, v)),
    ]
    if ctrl.kernel == "compiled":  # the Python step it replaces
        ops.append(("controller step (Python)", lambda: ctrl.python_step(1.0, q, v),
                    lambda: step_reference(ctrl, 1.0, q, v)))
    ops.append((f"simulation step (RK4, {plant.kkt} KKT)" if plant.rk4 == "python"
                else "simulation step (RK4, compiled)",
                lambda: plant.rk4_step(q, v, tau, 1e-3), lambda: plant.rk4_step_reference(q, v, tau, 1e-3)))
    if plant.rk4 == "compiled":  # the Python step it replaces, on the same C++ KKT
        ops.append((f"simulation step (RK4, Python, {plant.kkt} KKT)", lambda: python_step.rk4_step(q, v, tau, 1e-3),
                    lambda: python_step.rk4_step_reference(q, v, tau, 1e-3)))
    if plant.kkt == "cpp":  # the Pinocchio calls an RK4 step cannot do without; the rest of its cost is Python
        J, f, gamma = robot.constraint_jacobian(q), plant.B.dot(tau), np.zeros(robot.m)

        def pinocchio_calls_only():
            for _ in range(4):
                pin.integrate(model, q, v)
                pin.crba(model, data, q)
                pin.nonLinearEffects(model, data, q, v)
                pin.forwardDynamics(model, data, f, J, gamma, 0.0)

        ops.append(("  its Pinocchio calls only", pinocchio_calls_only, None))
    ops.append((f"  one KKT solve ({plant.kkt})", lambda: plant._kkt(q, v, plant.B.dot(tau)),
                lambda: plant.acceleration(q, v, tau)))
    ex = robot.vehicle.steering_expansion
    if plant.kkt == "python" and ex is not None and len(ex.steering) == 1:  # one steering joint: the certified C++
        cpp_plant = ConstrainedPlant(robot, ctrl.B, kkt="cpp")
        ops += [
            ("simulation step (RK4, cpp KKT)", lambda: cpp_plant.rk4_step(q, v, tau, 1e-3),
             lambda: cpp_plant.rk4_step_reference(q, v, tau, 1e-3)),
            ("  one KKT solve (cpp)", lambda: cpp_plant._kkt(q, v, cpp_plant.B.dot(tau)),
             lambda: cpp_plant.acceleration(q, v, tau)),
        ]
    if plant.kkt != "python":
        ops += [
            ("simulation step (RK4, python KKT)", lambda: python_plant.rk4_step(q, v, tau, 1e-3),
             lambda: python_plant.rk4_step_reference(q, v, tau, 1e-3)),
            ("  one KKT solve (python)", lambda: python_plant._kkt(q, v, python_plant.B.dot(tau)),
             lambda: python_plant.acceleration(q, v, tau)),
        ]
    fns = {}
    for i, (_, new, old) in enumerate(ops):
        fns[(i, "new")] = new
        if old is not None:
            fns[(i, "old")] = old
    us = interleaved_median_us(fns, repeat, best=best)
    base = us[(0, "new")]
    print(f"robot {name} ({robot.vehicle.name}, nv = {robot.nv}, plant step {plant.rk4} on the {plant.kkt} KKT)\n")
    stat = "best [us]" if best else "median [us]"
    print(f"| {'operation':<40} | {stat:>11} | {'x rnea':>7} | {'previous [us]':>13} | {'x rnea':>7} "
          f"| {'speed-up':>8} |")
    print(f"|{'-' * 42}|{'-' * 12}:|{'-' * 8}:|{'-' * 14}:|{'-' * 8}:|{'-' * 9}:|")
    for i, (label, _, old) in enumerate(ops):
        new_us = us[(i, "new")]
        row = f"| {label:<40} | {new_us:>11.1f} | {new_us / base:>7.1f} |"
        if old is None:
            row += f" {'':>13} | {'':>7} | {'':>8} |"
        else:
            old_us = us[(i, "old")]
            row += f" {old_us:>13.1f} | {old_us / base:>7.1f} | {old_us / new_us:>7.2f}x |"
        print(row)


if __name__ == "__main__":
    main()
