"""Plant, one at a time, the physics bugs of issue 25 that every test once let through, and check that the test
pinning each one now fails (and passes again once the file is restored).

    python benchmarks/planted_bugs.py              # every bug
    python benchmarks/planted_bugs.py zoh resume   # some, by name

Each bug is one textual edit of one source file (it must match exactly once), made in a private copy of the
repository (build/planted/: src, tests, urdf, examples, pyproject.toml; the tests import that copy's package
through PYTHONPATH), never in the working tree; the copy's file is restored after each bug. A line per bug: its
name, the pinned tests, and whether they failed with the bug (they must) and passed without it. Exit status 1 if
a planted bug went unseen. Not part of the test suite: each bug runs its tests in a fresh pytest process (a few
seconds to a minute each).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
COPY = ROOT / "build" / "planted"
SRC = COPY / "src" / "nonholo_pin"

#: name -> (file under src/nonholo_pin, text, planted text, pinned test node ids, what a user would see)
BUGS = {
    "lateral-push": (
        "model/loads.py", "W = np.column_stack((t[:, 2], t[:, 3] + h * fy, t[:, 4] - h * fx))",
        "W = np.column_stack((t[:, 2], t[:, 3] - h * fy, t[:, 4] - h * fx))",
        ["tests/test_limits.py::test_a_lateral_push_above_the_ground_loads_the_wheel_on_its_side",
         "tests/test_postprocessing.py::test_contact_arrays_equal_the_momentum_balance_and_the_wheels_own_forces"],
        "a lateral push of a base actuator loads the wrong wheel"),
    "lateral-push-one-state": (
        "model/loads.py", "return t[3] + h * fy, t[4] - h * fx", "return t[3] - h * fy, t[4] - h * fx",
        ["tests/test_limits.py::test_a_lateral_push_above_the_ground_loads_the_wheel_on_its_side"],
        "the same, in GroundLoads.normal_forces (one state)"),
    "joint-accelerations": (
        "model/loads.py", "Vf[:, self._vd], Af[:, self._vd] = V[:, self._vs], A[:, self._vs]",
        "Vf[:, self._vd] = V[:, self._vs]",
        ["tests/test_postprocessing.py::test_normal_forces_many_match_the_momentum_balance",
         "tests/test_postprocessing.py::test_contact_arrays_equal_the_momentum_balance_and_the_wheels_own_forces"],
        "joint accelerations (wheel spin-up, tiago's torso and arm) left out of the normal forces"),
    "joint-accelerations-one-state": (
        "model/loads.py", "af[self._vd] = a[self._vs]", "af[self._vd] = 0.0",
        ["tests/test_supports.py::test_tiago_torso_lifting_adds_the_lifted_mass_times_its_acceleration",
         "tests/test_postprocessing.py::test_normal_forces_many_match_the_momentum_balance"],
        "the same, in GroundLoads.normal_forces (one state)"),
    "collada-unit": (
        "model/meshes.py", 'if units and Path(path).suffix.lower() == ".dae":', "if False:",
        ["tests/test_supports.py::test_box_cylinder_mesh_supports_and_names"],
        "a Collada mesh's <unit> ignored: a skid drawn in centimetres is a support far below the ground"),
    "pi-anti-windup": (
        "control/baselines.py", "(np.sign(e) == np.sign(tau))", "(np.sign(e) != np.sign(tau))",
        ["tests/test_baselines.py::test_pi_holds_its_integrator_while_the_clip_acts_along_the_error"],
        "the PI baseline's anti-windup inverted: its integrator winds up while clipped"),
    "path-end-condition": (
        "control/path_curve.py", "(2, (d2 * ss * ss + d1 * sss) * V * V)", "(2, d2 * ss * ss * V * V)",
        ["tests/test_path_reference.py::test_an_open_path_ending_on_a_curve_keeps_its_speed_to_the_end"],
        "the open path's end condition of the speed re-timing wrong: the speed drifts on a path ending on a curve"),
    "resume-failed": (
        "cli/sweep_runner.py", 'if rec.get("status") not in ("ok", "error")', 'if rec.get("status") != "ok"',
        ["tests/test_sweep.py::test_failing_case_is_a_row_and_the_sweep_goes_on"],
        "--resume re-runs failed cases on every resume"),
    "rows-order": (
        "cli/sweep_runner.py", "ordered = [rows[i] for i in sorted(rows)]", "ordered = list(rows.values())",
        ["tests/test_sweep.py::test_resume_runs_only_the_missing_cases"],
        "results.csv rows in completion order after a resume"),
    "zoh-truncated": (
        "sim/faults.py", "k = int(round(t / self.dt))", "k = int(t / self.dt)",
        ["tests/test_faults.py::test_the_sampled_law_runs_on_the_control_grid_for_the_whole_run"],
        "the zero-order hold's sample index truncated: torque updates fall off the control-rate grid"),
    "peak-ratio-bound": (
        "sim/run_arrays.py", "np.abs(tau[:, finite]) / lim.effort[finite]", "np.abs(tau[:, finite]) / bound[finite]",
        ["tests/test_limits.py::test_peak_torque_ratio_is_taken_against_the_urdf_effort_not_the_applied_bound"],
        "peak_torque_ratio against the applied bound instead of the URDF effort"),
    "xyyaw-base-axes": (
        "sim/run_arrays.py", "base = np.array([robot.body_force(q, f)[:3] for q, f in zip(log.q, F)])",
        "base = F[:, :3]",
        ["tests/test_postprocessing.py::test_normal_forces_many_match_the_momentum_balance",
         "tests/test_postprocessing.py::test_contact_arrays_equal_the_momentum_balance_and_the_wheels_own_forces"],
        "on the x-y-yaw root, the base actuators' force passed to the load balance in world axes"),
    "baseline-gains-swapped": (
        "control/baselines.py", "self._k = (g.kx, g.ky, g.kth)", "self._k = (g.ky, g.kx, g.kth)",
        ["tests/test_baselines.py::test_the_law_uses_each_gain_where_kanayama_puts_it"],
        "the baselines' kx and ky swapped inside the law"),
    "body-acceleration-drift": (
        "model/vehicles.py", "a[:3] = self.base_map(s) @ nu_dot[:2] + self.base_map_dot(s, nu)",
        "a[:3] = self.base_map(s) @ nu_dot[:2] - self.base_map_dot(s, nu)",
        ["tests/test_carlike.py::test_body_acceleration_is_the_time_derivative_of_the_admissible_velocity"],
        "Vehicle.body_acceleration's R_b' nu term with the wrong sign"),
    "friction-share": (
        "model/friction.py", "share = np.divide(Ni, total,", "share = np.divide(Nj, total,",
        ["tests/test_postprocessing.py::test_contact_arrays_equal_the_momentum_balance_and_the_wheels_own_forces",
         "tests/test_postprocessing.py::test_normal_forces_many_match_the_momentum_balance"],
        "a shared lateral row split against the normal forces (the old oracle reused wheel_forces)"),
    "slip-threshold-default": (
        "sim/mujoco_plant.py", "SLIP_THRESHOLD_M_PER_S = 1e-2", "SLIP_THRESHOLD_M_PER_S = 2e-2",
        ["tests/test_mujoco_plant.py::test_contact_report_closed_forms"],
        "the slip threshold's default off the documented 1 cm/s (the old test compared the constant with itself)"),
    "step-cost-mean": (
        "sim/compare.py", "return float(np.median(per) * 1e6)", "return float(np.mean(per) * 1e6)",
        ["tests/test_compare.py::test_step_cost_is_the_median_step_time_on_states_of_the_run"],
        "the comparison's step cost a mean (one slow step moves it), not the median (the old test: cost > 0)"),
    "plot-path-axes": (
        "outputs/plots.py", 'ax.plot(a["pose"][:, 0], a["pose"][:, 1], color="tab:red", label="actual")',
        'ax.plot(a["pose"][:, 1], a["pose"][:, 0], color="tab:red", label="actual")',
        ["tests/test_outputs.py::test_plots_draw_the_runs_series_against_labelled_axes"],
        "the x-y plot's actual path drawn with its axes swapped (the old test: the image is not blank)"),
    "plot-wrong-series": (
        "outputs/plots.py", 'ax.plot(t, a["normal_force"][:, i], lw=1.0, label=s["supports"][i])',
        'ax.plot(t, a["normal_force"][:, -1 - i], lw=1.0, label=s["supports"][i])',
        ["tests/test_outputs.py::test_plots_draw_the_runs_series_against_labelled_axes"],
        "each support's normal force drawn under another support's name"),
}


def _copy() -> None:
    """build/planted/ afresh: the package (with its compiled kernels), the tests and their data."""
    shutil.rmtree(COPY, ignore_errors=True)
    for name in ("src", "tests", "urdf", "examples"):
        shutil.copytree(ROOT / name, COPY / name, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy2(ROOT / "pyproject.toml", COPY / "pyproject.toml")


def _pytest(tests: list[str]) -> tuple[int, set[str], float]:
    """(pytest's exit status, the node ids that failed, seconds)."""
    start = time.perf_counter()
    env = {**os.environ, "PYTHONPATH": str(COPY / "src")}
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-rf", "-p", "no:cacheprovider", *tests], cwd=COPY,
                          capture_output=True, text=True, env=env)
    failed = {ln.split()[1] for ln in proc.stdout.splitlines() if ln.startswith("FAILED ")}
    return proc.returncode, failed, time.perf_counter() - start


def plant(name: str) -> tuple[bool, bool, float]:
    """(every pinned test failed with the bug (one of its parameters at least), they all pass without it,
    seconds with the bug)."""
    rel, old, new, tests, _ = BUGS[name]
    path = SRC / rel
    original = path.read_bytes()
    text = original.decode("utf-8")
    if text.count(old) != 1:
        raise SystemExit(f"{name}: the text to replace occurs {text.count(old)} times in {rel}, not once")
    try:
        path.write_text(text.replace(old, new), encoding="utf-8")
        code, failed, seconds = _pytest(tests)
    finally:
        path.write_bytes(original)
    clean, _, _ = _pytest(tests)
    every = all(any(f == t or f.startswith(t + "[") for f in failed) for t in tests)
    return code == 1 and every, clean == 0, seconds


def main(argv: list[str]) -> int:
    names = argv or list(BUGS)
    unknown = [n for n in names if n not in BUGS]
    if unknown:
        raise SystemExit(f"unknown bugs {unknown}; known: {', '.join(BUGS)}")
    _copy()
    missed = 0
    for name in names:
        failed, clean, seconds = plant(name)
        missed += not (failed and clean)
        verdict = f"{'caught' if failed else 'NOT CAUGHT'} ({seconds:.0f} s), clean {'passes' if clean else 'FAILS'}"
        tests = " ".join(t.split("::")[1] for t in BUGS[name][3])
        print(f"{name:<32} {verdict}  [{BUGS[name][4]}]  {tests}", flush=True)
    print(f"{len(names) - missed} of {len(names)} planted bugs caught")
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
