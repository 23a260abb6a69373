"""The adaptive law and integral action against the issue's targets: the tables of docs/adaptive.md.

    python benchmarks/adaptive_study.py [--part circle|poles|sine|mujoco|noise|noise-short|tiago|defaults|all]
                                        [--duration 25] [--noise-duration 600]

Every run: diffdrive (tiago_no_hand for ``tiago``), 25 s, dt 1 ms, the CLI's default start (reference pose + 0.5 m
lateral, 0.3 rad, at rest), URDF torque limits, the ideal plant unless "MuJoCo", the feasibility filter off (it
wraps the paper's law only: the laws compared as they are). "tail" is the largest position
error over the last 5 s, against the reference evaluated at every step.

circle: paper, paper-adaptive (defaults: chassis, gamma 3e5, schedule 2 cm, composite term 10/s with the
    dissipated power's estimate, sigma-modification 0.01/s), the tracking term alone (composite and leak 0),
    paper-integral (0.75), on the nominal plant and the plant's masses x 0.8 / 1.2 / 1.5 and its chassis COM 3 cm
    forward.
poles: the same with Sigma2's poles at (-2, -2) in s-time (the nominal <= 1e-6 m target).
sine: the sine path, mass x 1.2: the mass estimate at 5 / 10 / 15 / 20 / 25 s against the identifiable value and
    the plant's chassis body: the defaults, the tracking term alone, the composite term without the dissipated
    power's estimate and without sigma-modification.
mujoco: the MuJoCo plant (mu 1): paper, paper-integral 0.75 and 1.5, paper-adaptive + integral (defaults, the
    tracking term alone, the composite term without the dissipated power's estimate): final error, mass estimate,
    dissipated power estimate.
noise: sensor noise 1 cm (1e-2 m, rad, m/s or rad/s; seed 0), mass x 1.2, ``--noise-duration`` s: the error per
    minute and the estimates' drift: the defaults, the tracking term alone, sigma-modification 0.05/s alone.
noise-short: sensor noise 1 mm, nominal plant, 25 s: the estimates' bias under noise with and without the composite
    term.
defaults: candidate defaults (sigma-modification, composite rate, dissipation weight) against every target at
    once: the sine's mass, the circle's tails, MuJoCo with integral action, the noise run's drift
    (``--noise-duration`` 0: not run). Not part of "all" (a noise run per candidate).
tiago: tiago_no_hand with 2 kg at arm_tool_link on the plant, base on the circle, arm on its preset sinusoids:
    base and arm errors, payload estimate, the plant's normal forces; paper against the payload mass adapted.
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np

import nonholo_pin as nh
from nonholo_pin.control.baselines import make_controller
from nonholo_pin.control.presets import joint_preset, make_reference
from nonholo_pin.sim.compare import tracking_errors

FAULTS = [("nominal", {}), ("mass x 0.8", {"plant_mass_scale": 0.8}), ("mass x 1.2", {"plant_mass_scale": 1.2}),
          ("mass x 1.5", {"plant_mass_scale": 1.5}), ("COM +3 cm", {"plant_com_shift": (0.03, 0.0)})]


def run(robot_name, ref_name, law_name, duration, poles=None, plant=None, q_joints=None, joint_target=None,
        friction=0.8, **options):
    robot = ROBOTS.setdefault(robot_name, nh.load_robot(robot_name))
    reference = make_reference(ref_name, vehicle=robot.vehicle)
    gains = None if poles is None else nh.gains_from_poles(poles)
    faults = options.pop("faults", {})
    paper = nh.MotionForceController(robot, reference, gains=gains, torque_limits="urdf", joint_target=joint_target)
    law = make_controller(law_name, paper, **options)
    t0 = time.perf_counter()
    # the laws as they are: the feasibility filter wraps the paper's law only (docs/feasibility.md)
    r = nh.run_tracking(robot, reference, law, plant, duration=duration, q_joints=q_joints,
                        faults=nh.Faults(**faults), friction=friction, feasibility="off")
    a = r.arrays
    pos, _ = tracking_errors(reference, a["t"], a["pose"])
    tail = a["t"] >= a["t"][-1] - 5.0
    return r, {"tail": float(pos[tail].max()), "final": float(pos[-1]), "wall": time.perf_counter() - t0,
               "sat": 100 * r.summary["saturated_fraction"], "pos": pos}


ROBOTS: dict = {}
#: The adaptive law's tracking (Slotine-Li) term alone: no composite term, no sigma-modification.
TRACKING_ONLY = {"composite": 0.0, "leak": 0.0}


def part_circle(duration, poles=None):
    title = "default gains" if poles is None else f"poles {poles}"
    print(f"\n## Circle, {title}: largest position error over the last 5 s [m]\n")
    laws = [("paper", {}), ("paper-adaptive", {}), ("paper-adaptive", TRACKING_ONLY), ("paper-integral", {})]
    print("| fault | paper | paper-adaptive (defaults) | tracking term only | paper-integral 0.75 | defaults: "
          "theta_hat final (m, mcx, mcy, Izz) | tracking term only | identifiable | lambda ctrl - plant, last "
          "quarter: paper / defaults / tracking term only [N] |")
    print("|---|" + "---|" * (len(laws) + 4))
    for label, fault in FAULTS:
        cells, est, ident, lam = [], [], "", []
        for name, opts in laws:
            r, m = run("diffdrive", "circle", name, duration, poles=poles, faults=fault, **opts)
            cells.append(f"{m['tail']:.2e}")
            if name in ("paper", "paper-adaptive"):
                lam.append(f"{r.summary['max_lambda_mismatch_last_quarter_N']:.3g}")
            if name == "paper-adaptive":
                est.append(", ".join(f"{x:.4g}" for x in r.summary["theta_hat_final"]))
                ident = ", ".join(f"{x:.4g}" for x in r.summary["theta_identifiable"])
        print(f"| {label} | " + " | ".join(cells) + f" | {' | '.join(est)} | {ident} | {' / '.join(lam)} |",
              flush=True)


def part_sine(duration):
    print("\n## Sine path, mass x 1.2: the chassis mass estimate\n")
    print("| law | tail [m] | m at 5 / 10 / 15 / 20 / 25 s [kg] | final (m, mcx, mcy, Izz) | vs identifiable m | "
          "vs plant chassis body m |")
    print("|---|---|---|---|---|---|")
    for label, name, opts in [("paper", "paper", {}), ("adaptive (defaults)", "paper-adaptive", {}),
                              ("adaptive, tracking term only", "paper-adaptive", TRACKING_ONLY),
                              ("defaults without the dissipation estimate", "paper-adaptive",
                               {"dissipation_gain": 0.0}),
                              ("defaults without sigma-modification", "paper-adaptive", {"leak": 0.0})]:
        r, m = run("diffdrive", "sine", name, duration, faults={"plant_mass_scale": 1.2}, **opts)
        if name == "paper":
            print(f"| {label} | {m['tail']:.2e} | - | - | - | - |", flush=True)
            continue
        a, s = r.arrays, r.summary
        th = a["theta_hat"]
        at = [th[np.searchsorted(a["t"], tt - 1e-9), 0] for tt in (5, 10, 15, 20, duration)]
        mi, mp = s["theta_identifiable"][0], s["theta_plant"][0]
        mf = s["theta_hat_final"][0]
        print(f"| {label} | {m['tail']:.2e} | {' / '.join(f'{x:.3f}' for x in at)} | "
              f"{', '.join(f'{x:.4g}' for x in s['theta_hat_final'])} | {mi:.3f}: {100 * (mf - mi) / mi:+.2f} % | "
              f"{mp:.3f}: {100 * (mf - mp) / mp:+.2f} % |", flush=True)


def part_mujoco(duration):
    print("\n## MuJoCo plant (mu 1), circle\n")
    print("| law | final [m] | tail [m] | m at the end [kg] | dissipated power estimate [W] |")
    print("|---|---|---|---|---|")
    plant = nh.MujocoPlantOptions()
    for label, name, opts in [("paper", "paper", {}), ("paper-integral 0.75", "paper-integral", {"integral": 0.75}),
                              ("paper-integral 1.5", "paper-integral", {"integral": 1.5}),
                              ("paper-adaptive + integral 0.75 (defaults)", "paper-adaptive", {"integral": 0.75}),
                              ("paper-adaptive + integral 0.75, tracking term only", "paper-adaptive",
                               {"integral": 0.75, **TRACKING_ONLY}),
                              ("paper-adaptive + integral 0.75, without the dissipation estimate", "paper-adaptive",
                               {"integral": 0.75, "dissipation_gain": 0.0})]:
        try:
            r, m = run("diffdrive", "circle", name, duration, plant=plant, friction=1.0, **opts)
            s = r.summary
            mass = f"{s['theta_hat_final'][0]:.4g}" if "theta_hat_final" in s else "-"
            d = s.get("dissipation_estimate_W")
            print(f"| {label} | {m['final']:.2e} | {m['tail']:.2e} | {mass} | {'-' if d is None else f'{d:.3g}'} |",
                  flush=True)
        except nh.MissingExtraError as exc:
            print(f"| {label} | {exc} | |")
            return


def part_noise(duration):
    print(f"\n## Sensor noise 1 cm, mass x 1.2, circle, {duration:g} s\n")
    print("| law | largest error per minute after the first [m] | rms after 60 s [m] | theta at 60 s | "
          f"theta at {duration:g} s | slope of theta over the second half, per minute |")
    print("|---|---|---|---|---|---|")
    fault = {"plant_mass_scale": 1.2, "sensor_noise": (1e-2, 1e-2, 1e-2), "seed": 0}
    for label, name, opts in [("paper", "paper", {}), ("adaptive (defaults)", "paper-adaptive", {}),
                              ("adaptive, tracking term only", "paper-adaptive", TRACKING_ONLY),
                              ("adaptive, tracking term + sigma-mod 0.05/s", "paper-adaptive",
                               {"leak": 0.05, "composite": 0.0})]:
        r, m = run("diffdrive", "circle", name, duration, faults=fault, **opts)
        t, pos = r.arrays["t"], m["pos"]
        minutes = [float(pos[(t >= 60 * k) & (t < 60 * (k + 1))].max()) for k in range(1, int(duration // 60))]
        rms = float(np.sqrt(np.mean(pos[t >= 60] ** 2)))
        if name == "paper":
            print(f"| {label} | {min(minutes):.2g}-{max(minutes):.2g} | {rms:.2g} | - | - | - |", flush=True)
            continue
        th = r.arrays["theta_hat"]
        half = t >= duration / 2
        slope = [np.polyfit(t[half] / 60.0, th[half, i], 1)[0] for i in range(th.shape[1])]
        k60 = np.searchsorted(t, 60.0)
        print(f"| {label} | {min(minutes):.2g}-{max(minutes):.2g} | {rms:.2g} | "
              f"{', '.join(f'{x:.3g}' for x in th[k60])} | {', '.join(f'{x:.3g}' for x in th[-1])} | "
              f"{', '.join(f'{x:+.3g}' for x in slope)} |", flush=True)


def part_noise_short(duration):
    print(f"\n## Sensor noise 1 mm, nominal plant, circle, {duration:g} s: the estimates under noise\n")
    print("| law | tail [m] | theta at the end (m, mcx, mcy, Izz) |")
    print("|---|---|---|")
    fault = {"sensor_noise": (1e-3, 1e-3, 1e-3), "seed": 0}
    for label, opts in [("adaptive (defaults)", {}), ("without the dissipation estimate", {"dissipation_gain": 0.0}),
                        ("tracking term + sigma-mod 0.01/s", {"composite": 0.0}), ("tracking term only", TRACKING_ONLY),
                        ("tracking term + sigma-mod 0.05/s", {"composite": 0.0, "leak": 0.05})]:
        r, m = run("diffdrive", "circle", "paper-adaptive", duration, faults=fault, **opts)
        th = ", ".join(f"{x:.4g}" for x in r.summary["theta_hat_final"])
        print(f"| {label} | {m['tail']:.2e} | {th} |", flush=True)


def part_tiago(duration):
    print("\n## tiago_no_hand, 2 kg at arm_tool_link (plant), base on the circle, arm on its preset\n")
    print("| law | plant payload | base tail [m] | arm tail [rad] | arm max [rad] | payload estimate at 0.5 / 1 / 2 / "
          "end [kg] | min normal force [N] | saturated [%] |")
    print("|---|---|---|---|---|---|---|---|")
    robot = ROBOTS.setdefault("tiago_no_hand", nh.load_robot("tiago_no_hand"))
    q_joints, target = joint_preset(robot)
    cases = [("paper", "none", "paper", {}, {}),
             ("paper", "2 kg", "paper", {}, {"plant_payload": ("arm_tool_link", 2.0)}),
             ("adaptive (payload mass)", "2 kg", "paper-adaptive", {"adapt": ["payload@arm_tool_link"]},
              {"plant_payload": ("arm_tool_link", 2.0)}),
             ("adaptive (payload mass), tracking term only", "2 kg", "paper-adaptive",
              {"adapt": ["payload@arm_tool_link"], **TRACKING_ONLY}, {"plant_payload": ("arm_tool_link", 2.0)}),
             ("adaptive (payload mass), ce law", "2 kg", "paper-adaptive",
              {"adapt": ["payload@arm_tool_link"], "law": "ce"}, {"plant_payload": ("arm_tool_link", 2.0)}),
             ("adaptive (payload mass)", "none", "paper-adaptive", {"adapt": ["payload@arm_tool_link"]}, {})]
    for label, pl, name, opts, fault in cases:
        r, m = run("tiago_no_hand", "circle", name, duration, q_joints=q_joints, joint_target=target, faults=fault,
                   **opts)
        a, s = r.arrays, r.summary
        t = a["t"]
        tail = t >= t[-1] - 5.0
        je = np.abs(a["joint_error"]).max(axis=1) if "joint_error" in a else np.zeros_like(t)
        est = "-"
        if "theta_hat" in a:
            est = " / ".join(f"{a['theta_hat'][np.searchsorted(t, x - 1e-9), 0]:.3f}" for x in (0.5, 1.0, 2.0, t[-1]))
        mn = s.get("min_normal_force_N")
        print(f"| {label} | {pl} | {m['tail']:.2e} | {je[tail].max():.2e} | {je.max():.2f} | {est} | "
              f"{'-' if mn is None else f'{mn:.1f}'} | {m['sat']:.1f} |", flush=True)


# (leak, composite, dissipation weight)
CANDIDATES = [(0.0, 0.0, 0.0), (0.05, 0.0, 0.0), (0.01, 10.0, 0.0), (0.01, 10.0, 0.3), (0.005, 10.0, 0.3),
              (0.01, 10.0, 3.0)]


def part_defaults(duration, noise_duration):
    print("\n## Candidate defaults (sigma-modification, composite rate, dissipation weight): every target at once\n")
    print("| leak [1/s] | composite [1/s] | dissipation weight | sine, mass x 1.2: m vs identifiable | circle tails: "
          "nominal / x 0.8 / x 1.2 / x 1.5 / COM + 3 cm [m] | MuJoCo + integral 0.75: final [m], m | noise: m at the "
          "end [kg], its slope over the second half [kg/min] |")
    print("|---|---|---|---|---|---|---|")
    noise = {"plant_mass_scale": 1.2, "sensor_noise": (1e-2, 1e-2, 1e-2), "seed": 0}
    for leak, comp, gd in CANDIDATES:
        opts = {"leak": leak, "composite": comp, "dissipation_gain": gd}
        r, _ = run("diffdrive", "sine", "paper-adaptive", duration, faults={"plant_mass_scale": 1.2}, **opts)
        mi, mf = r.summary["theta_identifiable"][0], r.summary["theta_hat_final"][0]
        tails = [run("diffdrive", "circle", "paper-adaptive", duration, faults=f, **opts)[1]["tail"] for _, f in FAULTS]
        try:
            r, m = run("diffdrive", "circle", "paper-adaptive", duration, plant=nh.MujocoPlantOptions(), friction=1.0,
                       integral=0.75, **opts)
            mj = f"{m['final']:.2e}, {r.summary['theta_hat_final'][0]:.0f} kg"
        except nh.MissingExtraError as exc:
            mj = str(exc)
        nz = "-"
        if noise_duration > 0:
            r, _ = run("diffdrive", "circle", "paper-adaptive", noise_duration, faults=noise, **opts)
            t, th = r.arrays["t"], r.arrays["theta_hat"][:, 0]
            late = t >= noise_duration / 2
            nz = f"{th[-1]:.3g}, {np.polyfit(t[late] / 60.0, th[late], 1)[0]:+.3g}"
        print(f"| {leak:g} | {comp:g} | {gd:g} | {100 * (mf - mi) / mi:+.2f} % | "
              f"{' / '.join(f'{x:.2e}' for x in tails)} | {mj} | {nz} |", flush=True)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--part", default="all", choices=("circle", "poles", "sine", "mujoco", "noise", "noise-short",
                                                      "tiago", "defaults", "all"))
    p.add_argument("--duration", type=float, default=25.0)
    p.add_argument("--noise-duration", type=float, default=600.0)
    args = p.parse_args()
    start = time.perf_counter()
    print(f"nonholo_pin {nh.__version__}, Python {platform.python_version()}, numpy {np.__version__}; dt 1 ms, "
          f"start 0.5 m / 0.3 rad off at rest, URDF torque limits")
    parts = (("circle", "poles", "sine", "mujoco", "tiago", "noise", "noise-short") if args.part == "all"
             else (args.part,))
    for part in parts:
        if part == "circle":
            part_circle(args.duration)
        elif part == "poles":
            part_circle(args.duration, poles=[-2.0, -2.0])
        elif part == "sine":
            part_sine(args.duration)
        elif part == "mujoco":
            part_mujoco(args.duration)
        elif part == "tiago":
            part_tiago(args.duration)
        elif part == "defaults":
            part_defaults(args.duration, args.noise_duration)
        elif part == "noise-short":
            part_noise_short(args.duration)
        else:
            part_noise(args.noise_duration)
    print(f"\n(wall time {time.perf_counter() - start:.0f} s)")


if __name__ == "__main__":
    main()
