"""Mutation testing of the physics modules with mutmut (PyPI, 3.x), module group by module group, and its report.

    python benchmarks/mutation.py                       # every group, the default sample
    python benchmarks/mutation.py --groups loads,faults --per-module 20
    python benchmarks/mutation.py --report-only         # rebuild the report from the last runs

What it does, per group of modules (:data:`GROUPS`: the modules and the test files that cover them):

1. a workspace ``build/mutation/<group>/`` (links to src/, tests/, urdf/, examples/ and a pyproject.toml whose
   ``[tool.mutmut]`` is the project's with ``only_mutate`` and the test selection narrowed to the group; a few
   tests that cannot pass inside mutmut's runner are left out there, GROUPS says which and why);
2. mutmut generates every mutant of the group's modules (its mutation operators on every function);
3. a sample of ``--per-module`` mutants of each module, drawn with ``random.Random(f"{seed}:{module}")`` from
   the sorted mutant names (reproducible: the same source, seed and size give the same mutants);
4. ``mutmut run --max-children N <the sample>``: mutmut's stats run records which tests call which function,
   and each mutant runs only the tests (of the group's files) that called its function, fastest first, up to
   the first failure;
5. the report (``--report``, default benchmarks/mutation_report.md): per module the mutants generated,
   sampled, killed, survived, timed out and the kill rate; every survivor with file:line, its diff and the
   explanation of why it is not killed (benchmarks/mutation_notes.toml: equivalent, or why not).

The full set (about 19,000 mutants over these modules) is for a bigger machine: ``mutmut run`` in the repository
root with the project's ``[tool.mutmut]`` (pyproject.toml) runs all of them against every covering test file.
Not part of the test suite: it is slow (the stats run alone runs the group's test files once).
"""

from __future__ import annotations

import argparse
import json
import random
import re
import shutil
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import tomllib

ROOT = Path(__file__).resolve().parents[1]
WORK = ROOT / "build" / "mutation"
NOTES = ROOT / "benchmarks" / "mutation_notes.toml"
REPORT = ROOT / "benchmarks" / "mutation_report.md"
PKG = "src/nonholo_pin/"

#: group -> (modules under src/nonholo_pin, the test files that cover them)
GROUPS = {
    "loads": (["model/loads.py", "model/friction.py", "model/supports.py", "sim/run_arrays.py"],
              ["tests/test_supports.py", "tests/test_postprocessing.py", "tests/test_limits.py",
               "tests/test_ackermann.py"]),
    "geometry": (["model/detection.py", "model/wheels.py"],
                 ["tests/test_wheels.py", "tests/test_loading.py", "tests/test_vehicles.py"]),
    "vehicles": (["model/vehicles.py", "model/cars.py", "model/recognition.py", "model/axles.py", "model/steering.py",
                  "model/linkage.py"],
                 ["tests/test_vehicles.py", "tests/test_carlike.py", "tests/test_ackermann.py",
                  "tests/test_fast_paths.py"]),
    "law": (["control/controller.py", "control/control_plan.py", "control/actuation.py", "control/cascade.py",
             "control/force_reference.py", "control/joint_target.py", "control/compiled_control.py",
             "control/adaptive.py", "control/adapted_bodies.py", "control/regressor.py", "control/feasibility.py",
             "control/feasible_set.py"],
            ["tests/test_adaptive.py", "tests/test_feasibility.py", "tests/test_actuation.py", "tests/test_cascade.py",
             "tests/test_controller.py",
             "tests/test_compiled_control.py", "tests/test_fast_paths.py", "tests/test_tracking.py",
             "tests/test_postprocessing.py"]),
    "baselines": (["control/baselines.py"], ["tests/test_baselines.py", "tests/test_compare.py"]),
    "references": (["control/references.py", "control/presets.py", "control/path.py", "control/path_curve.py",
                    "control/path_file.py"],
                   ["tests/test_references.py", "tests/test_path_reference.py", "tests/test_errors.py"]),
    "faults": (["sim/faults.py"], ["tests/test_faults.py"]),
    # mutmut's trampolines add a frame between a caller and the mutated function: a warning's stacklevel lands in
    # trampoline.py there, so the test of the caller's line cannot pass in the workspace
    "mujoco": (["sim/mujoco_model.py", "sim/mujoco_plant.py"],
               ["tests/test_mujoco_plant.py", "tests/test_mujoco_compile_error.py",
                "--deselect=tests/test_mujoco_plant.py::"
                "test_a_collision_mesh_that_cannot_be_found_is_warned_about_at_the_callers_line"]),
    # the serial track runs and the loopback cluster's `dask worker` two tests compare with run in processes of
    # their own, which import the unmutated package: their robot paths are not the mutated copy's; the local
    # clusters' worker processes do not finish inside mutmut's forked runner (mutants of a branch Linux never takes
    # time out there): those tests cannot pass in the workspace
    "sweep": (["cli/sweep_cases.py", "cli/sweep_runner.py", "sim/cluster.py"],
              ["tests/test_sweep.py"] + [f"--deselect=tests/test_sweep.py::{t}" for t in (
                  "test_rows_equal_serial_track_runs_bit_for_bit", "test_loopback_cluster_gives_the_serial_rows",
                  "test_local_cluster_of_two_workers_gives_the_serial_rows",
                  "test_local_cluster_workers_start_as_asked_with_one_thread_per_pool",
                  "test_forked_and_spawned_workers_give_the_same_rows")]),
}

STATUS = {1: "killed", 3: "killed", 0: "survived", 5: "no tests", 33: "no tests", 34: "skipped", 36: "timeout",
          24: "timeout", -24: "timeout", 152: "timeout", 255: "timeout", 37: "type check", None: "not checked",
          -11: "segfault", -9: "segfault"}


def _toml_list(items) -> str:
    return "[" + ", ".join(json.dumps(str(x)) for x in items) + "]"


def workspace(group: str) -> Path:
    """build/mutation/<group>/ with the links and the group's pyproject.toml (rewritten each time)."""
    modules, tests = GROUPS[group]
    ws = WORK / group
    ws.mkdir(parents=True, exist_ok=True)
    for name in ("src", "tests", "urdf", "examples"):
        link = ws / name
        if not link.exists():
            link.symlink_to(ROOT / name, target_is_directory=True)
    text = (ROOT / "pyproject.toml").read_text()
    head = text.split("[tool.mutmut]")[0]
    base = tomllib.loads(text)["tool"]["mutmut"]
    table = ["[tool.mutmut]", f"source_paths = {_toml_list(base['source_paths'])}",
             f"only_mutate = {_toml_list(PKG + m for m in modules)}",
             f"also_copy = {_toml_list(base['also_copy'])}",
             f"pytest_add_cli_args_test_selection = {_toml_list(tests)}",
             f"pytest_add_cli_args = {_toml_list(base.get('pytest_add_cli_args', []))}"]
    (ws / "pyproject.toml").write_text(head + "\n".join(table) + "\n")
    return ws


GENERATE = """
import os
import mutmut.__main__ as m
m.set_mutant_under_test("mutant_generation")
m.config()
os.makedirs(m.get_mutants_dir(), exist_ok=True)
m.copy_src_dir(); m.copy_also_copy_files(); m.setup_source_paths(); m.store_lines_covered_by_tests()
print(m.create_mutants({children}))
"""


def _meta(ws: Path, module: str) -> dict:
    path = ws / "mutants" / PKG / (module + ".meta")
    return json.loads(path.read_text()) if path.exists() else {}


def generate(ws: Path, children: int, log) -> None:
    subprocess.run([sys.executable, "-c", GENERATE.format(children=children)], cwd=ws, check=True, stdout=log,
                   stderr=subprocess.STDOUT)


def sample(ws: Path, group: str, per_module: int, seed: int) -> dict[str, list[str]]:
    """module -> the sampled mutant names (sorted), drawn reproducibly from all of the module's mutants."""
    out = {}
    for module in GROUPS[group][0]:
        names = sorted(_meta(ws, module).get("exit_code_by_key", {}))
        rng = random.Random(f"{seed}:{module}")
        out[module] = sorted(rng.sample(names, min(per_module, len(names))))
    return out


def _mutmut_run(ws: Path, names: list[str], children: int, log) -> None:
    log.write(f"\n== {ws.name}: {len(names)} mutants\n")
    log.flush()
    subprocess.run([str(Path(sys.executable).parent / "mutmut"), "run", "--max-children", str(children), *names],
                   cwd=ws, stdout=log, stderr=subprocess.STDOUT)


def _unrun(ws: Path, chosen: dict[str, list[str]]) -> list[str]:
    """The chosen mutants mutmut has no result for yet (a run stopped part way)."""
    return [n for module, ns in chosen.items() for n in ns
            if _meta(ws, module).get("exit_code_by_key", {}).get(n) is None]


def run_group(group: str, per_module: int, seed: int, children: int, resume: bool = False) -> dict:
    """Generate the group's mutants, run the sample; ``resume``: keep the mutants and results a stopped run left
    (the same source) and run only the sampled mutants without a result (a smaller sample of the same seed is a
    subset of a larger one: ``random.sample`` draws the same first names)."""
    ws = workspace(group)
    with open(ws / "mutation.log", "a") as log:
        start = time.perf_counter()
        if not (resume and (ws / "mutants").is_dir()):
            generate(ws, children, log)
        chosen = sample(ws, group, per_module, seed)
        names = _unrun(ws, chosen) if resume else [n for ns in chosen.values() for n in ns]
        if names:
            _mutmut_run(ws, names, children, log)
        seconds = time.perf_counter() - start
    return _record(ws, group, per_module, seed, seconds, chosen, resume)


def _record(ws: Path, group: str, per_module: int, seed: int, seconds: float, chosen: dict[str, list[str]],
            resumed: bool) -> dict:
    """The group's result.json from mutmut's results for the sample (``not checked``: a mutant a stopped run left
    without a result; the report leaves those out of the kill rate and says how many). ``resumed``: the last
    record's first results, reruns and time are kept (a sample grown with --resume keeps its history)."""
    old = json.loads(p.read_text()) if resumed and (p := ws / "result.json").exists() else {}
    record = {"group": group, "per_module": per_module, "seed": seed, "seconds": seconds + old.get("seconds", 0.0),
              "reruns": old.get("reruns", []), "modules": {}, "resumed": resumed}
    for module, ns in chosen.items():
        meta = _meta(ws, module)
        codes = meta.get("exit_code_by_key", {})
        first = old.get("modules", {}).get(module, {}).get("first_run", {})
        record["modules"][module] = {
            "generated": len(codes),
            "sampled": {n: STATUS.get(codes.get(n), "suspicious") for n in ns},
            "first_run": {n: first[n] if first.get(n, "not checked") != "not checked"
                          else STATUS.get(codes.get(n), "suspicious") for n in ns},
            "spans": {n: meta.get("source_span_by_key", {}).get(n) for n in ns},
        }
    (ws / "result.json").write_text(json.dumps(record, indent=1))
    return record


def rerun_survivors(group: str, children: int) -> dict:
    """The group's last sample again, only the mutants not killed (the tests written since may kill them)."""
    ws = workspace(group)
    record = json.loads((ws / "result.json").read_text())
    names = [n for m in record["modules"].values() for n, s in m["sampled"].items() if s != "killed"]
    for m in record["modules"].values():
        m.setdefault("first_run", dict(m["sampled"]))
    if names:
        with open(ws / "mutation.log", "a") as log:
            start = time.perf_counter()
            _mutmut_run(ws, names, children, log)
            record.setdefault("reruns", []).append({"mutants": len(names), "seconds": time.perf_counter() - start})
        for module, m in record["modules"].items():
            codes = _meta(ws, module).get("exit_code_by_key", {})
            for n in m["sampled"]:
                if n in names:
                    m["sampled"][n] = STATUS.get(codes.get(n), "suspicious")
        (ws / "result.json").write_text(json.dumps(record, indent=1))
    return record


def _diff(group: str, name: str) -> str:
    ws = WORK / group
    res = subprocess.run([str(Path(sys.executable).parent / "mutmut"), "show", name], cwd=ws, capture_output=True,
                         text=True)
    lines = [ln for ln in res.stdout.splitlines() if ln.startswith(("-", "+")) and not ln.startswith(("---", "+++"))]
    return "\n".join(lines) or res.stdout.strip()


def _pct(k: int, n: int) -> str:
    return f"{100.0 * k / n:.1f} %" if n else "-"


def report(path: Path) -> str:
    notes = tomllib.loads(NOTES.read_text()) if NOTES.exists() else {}
    records = [json.loads(p.read_text()) for g in GROUPS if (p := WORK / g / "result.json").exists()]
    rows, survivors, total, first = [], [], Counter(), Counter()
    for rec in records:
        for module, m in rec["modules"].items():
            c = Counter(m["sampled"].values())
            first.update(m.get("first_run", m["sampled"]).values())
            judged = len(m["sampled"]) - c["no tests"] - c["not checked"]
            killed = c["killed"] + c["timeout"]
            total.update(c)
            total["generated"] += m["generated"]
            total["judged"] += judged
            rows.append(f"| {module} | {rec['group']} | {m['generated']} | {len(m['sampled'])} | {c['killed']} | "
                        f"{c['timeout']} | {c['survived']} | {c['no tests']} | {_pct(killed, judged)} |")
            for name, status in m["sampled"].items():
                if status in ("survived", "suspicious", "no tests"):  # "not checked": counted in the Runs line
                    span = m["spans"].get(name) or [0]
                    survivors.append((module, span[0], name, status, rec["group"]))
    killed = total["killed"] + total["timeout"]
    lines = [
        "# Mutation testing report",
        "",
        "Written by `python benchmarks/mutation.py` (mutmut "
        f"{_mutmut_version()}, the groups and sample in its docstring); the numbers below are the last run's.",
        "",
        f"Over the runs: {total['generated']} mutants generated in these modules, "
        f"{sum(len(m['sampled']) for r in records for m in r['modules'].values())} sampled "
        f"({total['not checked']} of them not run: a stopped run), "
        f"{total['killed']} killed by a failing test, {total['timeout']} by a timeout, {total['survived']} survived, "
        f"{total['no tests']} reached by no test: kill rate {_pct(killed, total['judged'])} of those run "
        "(killed + timed out over the mutants a test reached).",
        "",
        f"Before the tests written for the survivors (the first run of each sample): {first['killed']} killed, "
        f"{first['timeout']} timed out, {first['survived']} survived, {first['no tests']} reached by no test: "
        f"{_pct(first['killed'] + first['timeout'], sum(first.values()) - first['no tests'] - first['not checked'])}; "
        "then the survivors were run again against the new tests (mutmut runs a named mutant again).",
        "",
        "| module | group | generated | sampled | killed | timeout | survived | no tests | kill rate |",
        "|---|---|---|---|---|---|---|---|---|",
        *rows,
        "",
        "Runs: " + "; ".join(f"{r['group']} {r['seconds'] / 60:.0f} min ({r['per_module']} a module, seed "
                             f"{r['seed']}" + (", grown or resumed with --resume: the minutes its runs recorded"
                                               if r.get("resumed") else "")
                             + (f", {nc} not run before the run was stopped" if (nc := sum(
                                 list(m["sampled"].values()).count("not checked") for m in r["modules"].values()))
                                else "")
                             + "".join(f", rerun of {x['mutants']}: {x['seconds'] / 60:.0f} min"
                                                      for x in r.get("reruns", [])) + ")" for r in records) + ".",
        "",
        "## Survivors",
        "",
        "Each mutant that no test killed, with where it is, the mutation, and why it is not killed "
        "(benchmarks/mutation_notes.toml).",
        "",
    ]
    for module, line, name, status, group in sorted(survivors):
        lines += [f"### {PKG}{module}:{line} ({status})", "", f"`{name}`", "", "```diff", _diff(group, name), "```",
                  "", notes.get(name, "NOT EXPLAINED YET"), ""]
    text = "\n".join(lines)
    path.write_text(text)
    return text


def _mutmut_version() -> str:
    from importlib.metadata import version

    return version("mutmut")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--groups", default=",".join(GROUPS), help="comma-separated, of: " + ", ".join(GROUPS))
    p.add_argument("--per-module", type=int, default=10, help="mutants sampled from each module (default 10)")
    p.add_argument("--seed", type=int, default=25)
    p.add_argument("--max-children", type=int, default=2, help="mutants run at once (default 2)")
    p.add_argument("--report", type=Path, default=REPORT)
    p.add_argument("--report-only", action="store_true")
    p.add_argument("--rerun-survivors", action="store_true",
                   help="run again only the last sample's mutants that were not killed (after new tests)")
    p.add_argument("--clean", action="store_true", help="remove build/mutation/<group> first (a fresh stats run)")
    p.add_argument("--record-only", action="store_true",
                   help="write the group's result.json from the results mutmut has (a run stopped part way)")
    p.add_argument("--resume", action="store_true",
                   help="keep a stopped run's mutants and results; run only the sampled mutants without a result")
    args = p.parse_args(argv)
    groups = [g for g in args.groups.split(",") if g]
    unknown = sorted(set(groups) - set(GROUPS))
    if unknown:
        p.error(f"unknown groups {unknown}")
    if not args.report_only:
        for g in groups:
            if args.clean:
                shutil.rmtree(WORK / g, ignore_errors=True)
            if args.record_only:
                ws = workspace(g)
                rec = _record(ws, g, args.per_module, args.seed, 0.0, sample(ws, g, args.per_module, args.seed), True)
            elif args.rerun_survivors:
                rec = rerun_survivors(g, args.max_children)
            else:
                rec = run_group(g, args.per_module, args.seed, args.max_children, args.resume)
            c = Counter(s for m in rec["modules"].values() for s in m["sampled"].values())
            print(f"{g}: {dict(c)} in {rec['seconds'] / 60:.1f} min", flush=True)
    text = report(args.report)
    print(re.search(r"Over the runs: [^\n]*", text).group(0))
    return 0


if __name__ == "__main__":
    sys.exit(main())
