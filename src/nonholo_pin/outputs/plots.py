"""Figures of a run (matplotlib, no display needed): paths, chained errors, z, torques with their
limits, lambda, |J v|, normal forces at the supports, friction use of the wheels.

Every axis is labelled with its unit. :func:`write_plots` writes one PNG per figure and returns the
paths; file names are fixed (``PLOT_FILES``) so scripts can rely on them.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .results import atomic_write

__all__ = ["write_plots", "PLOT_FILES", "CONTACT_PLOT", "PARAMETER_PLOT"]

PLOT_FILES = (
    "path_xy.png",
    "chained_errors.png",
    "backstepping_error.png",
    "torques.png",
    "constraint_forces.png",
    "constraint_violation.png",
    "normal_forces.png",
    "friction_use.png",
)

#: Written too when the plant measured its contact forces (MuJoCo): predicted vs measured.
CONTACT_PLOT = "contact_forces.png"

#: Written too for an adaptive run: the estimates against the plant's and the identifiable values.
PARAMETER_PLOT = "parameters.png"

_FLOOR = 1e-18  # log axes: exact zeros drawn at the floor


def _save(fig, path: Path) -> Path:
    out = atomic_write(path, lambda fh: fig.savefig(fh, format="png", dpi=110))
    import matplotlib.pyplot as plt

    plt.close(fig)
    return out


def write_plots(run, out_dir: str | os.PathLike) -> list[Path]:
    """Write the run's figures as PNG files into ``out_dir``; returns their paths (``PLOT_FILES`` order,
    then ``CONTACT_PLOT`` for a plant that measures its contact forces).

    A path reference's waypoints are drawn on the x-y path, its re-anchoring instants on the error plots.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    a, s = run.arrays, run.summary
    out = Path(out_dir)
    t = a["t"]
    paths = []
    title = f"{Path(s['robot']).stem}, {s['reference']} ({s['transform']} transform)"

    fig, ax = plt.subplots(figsize=(6.4, 5.6))
    ax.plot(a["pose_d"][:, 0], a["pose_d"][:, 1], "--", color="tab:green", label="desired")
    ax.plot(a["pose"][:, 0], a["pose"][:, 1], color="tab:red", label="actual")
    ax.plot(*a["pose"][0, :2], "o", color="tab:red", label="start")
    if "waypoints" in a and len(a["waypoints"]):
        ax.plot(a["waypoints"][:, 0], a["waypoints"][:, 1], "s", ms=4, color="tab:blue", label="waypoints")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(f"x-y path: {title}")
    ax.legend()
    ax.grid(True, alpha=0.3)
    paths.append(_save(fig, out / PLOT_FILES[0]))

    fig, ax = plt.subplots(figsize=(7.2, 4.4))
    units = s.get("chained_units", [])
    for i in range(a["y"].shape[1]):
        ax.semilogy(t, np.maximum(np.abs(a["y"][:, i]), _FLOOR),
                    label=f"|y{i + 1}| [{units[i] if i < len(units) else '-'}]")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("chained error |y_i| [units of x_i]")
    ax.set_title("chained-form tracking errors y = x - x_d")
    _mark_anchors(ax, a)
    ax.legend()
    ax.grid(True, which="both", alpha=0.3)
    paths.append(_save(fig, out / PLOT_FILES[1]))

    fig, ax = plt.subplots(figsize=(7.2, 4.4))
    for i in range(min(a["z"].shape[1], 12)):
        ax.semilogy(t, np.maximum(np.abs(a["z"][:, i]), _FLOOR), label=f"|z{i + 1}|")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("backstepping error |z_i| = |u_i - u_c,i| [units of u_i]")
    ax.set_title("backstepping error z = u - u_c")
    _mark_anchors(ax, a)
    ax.legend(ncol=2)
    ax.grid(True, which="both", alpha=0.3)
    paths.append(_save(fig, out / PLOT_FILES[2]))

    names = s["actuators"]
    limits = s.get("torque_limits_applied") or s.get("torque_limits") or [None] * len(names)
    units = s.get("torque_limit_units") or ["N m"] * len(names)
    groups = [(u, [i for i, ui in enumerate(units) if ui == u]) for u in ("N m", "N", "")]
    groups = [(u, idx) for u, idx in groups if idx]  # torques and forces on their own axes
    fig, axes = plt.subplots(len(groups), 1, figsize=(7.2, 3.0 * len(groups) + 1.4), sharex=True, squeeze=False)
    for ax, (unit, idx) in zip(axes[:, 0], groups):
        for k, i in enumerate(idx):
            (line,) = ax.plot(t, a["tau"][:, i], lw=1.0, label=names[i] if k < 10 else None)
            if limits[i] is not None and k < 10:
                for sign in (1, -1):
                    ax.axhline(sign * limits[i], color=line.get_color(), ls=":", lw=1.0)
        ax.set_ylabel({"N m": "torque [N m]", "N": "force [N]"}.get(unit, "base force [N or N m]"))
        ax.legend(fontsize="small", ncol=2)
        ax.grid(True, alpha=0.3)
    axes[0, 0].set_title("actuator commands tau (dotted: the limits kept in the loop)")
    axes[-1, 0].set_xlabel("t [s]")
    paths.append(_save(fig, out / PLOT_FILES[3]))

    m = a["lam"].shape[1]
    fig, axes = plt.subplots(m, 1, figsize=(7.2, 2.2 * m + 0.8), sharex=True, squeeze=False)
    for i, ax in enumerate(axes[:, 0]):
        ax.plot(t, a["lam_d"][:, i], "--", color="tab:green", label="lambda_d")
        ax.plot(t, a["lam"][:, i], color="tab:blue", lw=1.0, label="lambda")
        ax.set_ylabel(f"{s['constraint_labels'][i].replace(':', chr(10))} [N]", fontsize="small")
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend()
    axes[0, 0].set_title("constraint forces lambda vs lambda_d (per contact row)")
    axes[-1, 0].set_xlabel("t [s]")
    paths.append(_save(fig, out / PLOT_FILES[4]))

    fig, ax = plt.subplots(figsize=(7.2, 4.0))
    ax.semilogy(t, np.maximum(a["constraint_violation"], _FLOOR), color="tab:purple")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("|J(q) v| [m/s]")
    ax.set_title("constraint violation (rolling without slipping)")
    ax.grid(True, which="both", alpha=0.3)
    paths.append(_save(fig, out / PLOT_FILES[5]))

    fig, ax = plt.subplots(figsize=(7.2, 4.4))
    for i in range(a["normal_force"].shape[1]):
        ax.plot(t, a["normal_force"][:, i], lw=1.0, label=s["supports"][i])
    if not a["normal_force"].shape[1]:  # no stance: the description leaves out supports
        ax.text(0.5, 0.5, "no normal forces: " + str(s.get("stance", "no stance")).split(";")[0], ha="center",
                va="center", transform=ax.transAxes, wrap=True)
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("normal force N [N]")
    ax.set_title("normal forces at the supports (below 0: the support lifts, tip-over)")
    if a["normal_force"].shape[1]:
        ax.legend(fontsize="small", ncol=2)
    ax.grid(True, alpha=0.3)
    paths.append(_save(fig, out / PLOT_FILES[6]))

    fig, ax = plt.subplots(figsize=(7.2, 4.4))
    wheels = s["supports"][: a["friction_use"].shape[1]]
    for i, name in enumerate(wheels):
        ax.plot(t, np.minimum(a["friction_use"][:, i], 10.0), lw=1.0, label=name)
    ax.axhline(1.0, color="tab:red", ls="--", lw=1.2, label="slip (use = 1)")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("friction use |f_t| / (mu N) [1]")
    ax.set_title(f"friction use of the wheels, mu = {s['friction_coefficient']:g}")
    ax.legend(fontsize="small")
    ax.grid(True, alpha=0.3)
    paths.append(_save(fig, out / PLOT_FILES[7]))
    if "contact_force" in a:
        paths.append(_contact_plot(plt, a, s, out / CONTACT_PLOT))
    if "theta_hat" in a:
        paths.append(_parameter_plot(plt, a, s, out / PARAMETER_PLOT))
    return paths


def _parameter_plot(plt, a, s, path: Path) -> Path:
    """Each adapted parameter's estimate over time, with the plant's own value and the identifiable one."""
    t, th = a["t"], a["theta_hat"]
    p = th.shape[1]
    fig, axes = plt.subplots(p, 1, figsize=(7.2, 1.9 * p + 0.8), sharex=True, squeeze=False)
    for i in range(p):
        ax = axes[i, 0]
        ax.plot(t, th[:, i], color="tab:blue", lw=1.2, label="estimate")
        if s.get("theta_plant") is not None:
            ax.axhline(s["theta_plant"][i], color="tab:red", ls="--", lw=1.0, label="plant's body")
            ax.axhline(s["theta_identifiable"][i], color="tab:green", ls=":", lw=1.4, label="identifiable")
        ax.set_ylabel(f"{s['theta_hat_names'][i]}\n[{s['theta_hat_units'][i]}]", fontsize="small")
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize="small")
    axes[0, 0].set_title("adapted inertial parameters")
    axes[-1, 0].set_xlabel("t [s]")
    return _save(fig, path)


def _mark_anchors(ax, a) -> None:
    """Dotted vertical lines where a path reference re-anchors its chained frame."""
    for i, ta in enumerate(np.asarray(a.get("anchor_times", ()), dtype=float)):
        ax.axvline(ta, color="0.4", ls=":", lw=1.0, label="re-anchoring" if i == 0 else None)


def _contact_plot(plt, a, s, path: Path) -> Path:
    """Predicted (controller's lambda, spatial balance) vs measured (plant's contacts) forces."""
    t = a["t"]
    m = a["contact_force"].shape[1]
    has_normal = "measured_normal_force" in a
    rows = m + (1 if has_normal else 0)
    fig, axes = plt.subplots(rows, 1, figsize=(7.2, 2.1 * rows + 0.8), sharex=True, squeeze=False)
    for i in range(m):
        ax = axes[i, 0]
        ax.plot(t, a["lam_controller"][:, i], "--", color="tab:green", label="predicted (controller)")
        ax.plot(t, a["contact_force"][:, i], color="tab:blue", lw=1.0, label=f"measured ({s.get('plant')})")
        ax.set_ylabel(f"{s['constraint_labels'][i].replace(':', chr(10))} [N]", fontsize="small")
        ax.grid(True, alpha=0.3)
    if has_normal:
        ax = axes[m, 0]
        for i, name in enumerate(s["supports"]):
            predicted = a["normal_force"][:, i] if i < a["normal_force"].shape[1] else np.full(len(t), np.nan)
            (line,) = ax.plot(t, predicted, "--", lw=1.0)
            ax.plot(t, a["measured_normal_force"][:, i], color=line.get_color(), lw=1.0, label=name)
        ax.set_ylabel("normal force [N]\n(dashed: predicted)", fontsize="small")
        ax.legend(fontsize="small", ncol=2)
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize="small")
    axes[0, 0].set_title("contact forces: predicted vs measured on the plant's contacts")
    axes[-1, 0].set_xlabel("t [s]")
    return _save(fig, path)
