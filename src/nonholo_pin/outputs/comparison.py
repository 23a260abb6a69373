"""A comparison's files: comparison.csv, comparison.md, comparison.json and comparison.png."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np

from ..sim.compare import COLUMNS, EXTRA_COLUMNS, SETTLE_TOL_M, Comparison, jsonable

__all__ = ["write_csv", "markdown_table", "scenario_lines", "write_markdown", "write_json", "write_plot",
           "write_comparison"]


def _missing(value) -> bool:
    """None, or a float NaN: a cell with no number (empty in the CSV, "-" in the table)."""
    return value is None or (isinstance(value, float | np.floating) and math.isnan(value))


def _fmt(value, key: str) -> str:
    if _missing(value):
        return "not settled" if key == "settling_time_s" else "-"
    if isinstance(value, str):
        return value
    if key in ("settling_time_s", "velocity_gain_scale"):
        return f"{value:.3f}"
    if key in ("step_cost_us", "peak_torque_Nm", "saturated_fraction"):
        return f"{value:.3g}"
    return f"{value:.2e}"


def write_csv(rows: list[dict], path) -> Path:
    """``comparison.csv``: :data:`COLUMNS` then :data:`EXTRA_COLUMNS`; empty cells for None and NaN."""
    path = Path(path)
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(COLUMNS + EXTRA_COLUMNS))
        w.writeheader()
        for row in rows:
            w.writerow({k: ("" if _missing(row.get(k)) else row[k]) for k in COLUMNS + EXTRA_COLUMNS})
    return path


def markdown_table(rows: list[dict]) -> str:
    """The rows as a Markdown table (the CSV's columns, numbers rounded)."""
    keys = COLUMNS + EXTRA_COLUMNS
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    lines += ["| " + " | ".join(_fmt(row.get(k), k) for k in keys) + " |" for row in rows]
    return "\n".join(lines)


def _scenario_value(value) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, list):
        return ", ".join(_scenario_value(v) for v in value)
    if isinstance(value, dict):
        return ", ".join(f"{k} {_scenario_value(v)}" for k, v in value.items())
    return str(value)


def scenario_lines(scenario: dict) -> list[str]:
    """The scenario as Markdown list items, ``- key: value`` (the keys of :func:`scenario_record`)."""
    return [f"- {key}: {_scenario_value(value)}" for key, value in scenario.items()]


def write_markdown(comparison: Comparison, path, title: str = "") -> Path:
    """``comparison.md``: a title line, the scenario (:func:`scenario_lines`), how the gains were made equal,
    the table."""
    path = Path(path)
    how = ("equal linearised bandwidth (the paper's gains; the baselines' from matched_gains)"
           if comparison.equal == "bandwidth" else
           f"equal peak torque {comparison.target_peak_torque_Nm:.4g} N m (velocity-level gains scaled)")
    scenario = "\n".join(scenario_lines(comparison.scenario)) + "\n\n" if comparison.scenario else ""
    text = ((f"# {title}\n\n" if title else "") + scenario + f"Gains: {how}.\n\n" + markdown_table(comparison.rows)
            + "\n")
    path.write_text(text)
    return path


def write_json(comparison: Comparison, path) -> Path:
    """``comparison.json``: {"scenario": :func:`scenario_record`, "columns": the CSV's, "rows": [...]}, with
    null for a missing number (strict JSON: no NaN)."""
    path = Path(path)
    doc = {"scenario": comparison.scenario, "columns": list(COLUMNS + EXTRA_COLUMNS),
           "rows": [{k: row.get(k) for k in COLUMNS + EXTRA_COLUMNS} for row in comparison.rows]}
    path.write_text(json.dumps(jsonable(doc), indent=2, allow_nan=False) + "\n")
    return path


def write_plot(comparison: Comparison, path, title: str = "") -> Path:
    """``comparison.png``: position and heading errors (log scale) and the driven wheels' torques over time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    fig, axes = plt.subplots(3, 1, figsize=(9, 9), sharex=True)
    floor = 1e-12  # log axes: exact zeros drawn at the floor
    for i, (name, s) in enumerate(comparison.series.items()):
        colour = f"C{i}"
        axes[0].semilogy(s["t"], np.maximum(s["position_error"], floor), color=colour, label=name)
        axes[1].semilogy(s["t"], np.maximum(np.abs(s["heading_error"]), floor), color=colour, label=name)
        for j, wheel in enumerate(comparison.wheel_names):
            axes[2].plot(s["t"], s["wheel_torque"][:, j], color=colour, ls=("-", "--", ":")[j % 3],
                         label=f"{name}: {wheel}")
    axes[0].axhline(SETTLE_TOL_M, color="grey", lw=0.8, ls=":")
    axes[0].set_ylabel("position error [m]")
    axes[1].set_ylabel("|heading error| [rad]")
    axes[2].set_ylabel("wheel torque [N m]")
    axes[2].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
    if comparison.series:
        axes[0].legend(loc="upper right")
        axes[2].legend(loc="upper right", fontsize="small", ncol=2)
    if title:
        axes[0].set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_comparison(comparison: Comparison, out_dir, title: str = "") -> list[Path]:
    """Write ``comparison.csv``, ``comparison.md``, ``comparison.json`` and ``comparison.png`` into ``out_dir``
    (created)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return [write_csv(comparison.rows, out / "comparison.csv"),
            write_markdown(comparison, out / "comparison.md", title),
            write_json(comparison, out / "comparison.json"),
            write_plot(comparison, out / "comparison.png", title)]
