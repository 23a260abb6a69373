"""A sweep's summary.png: the final position error and the settling time over the swept grid; for a sweep of start
offsets alone (a basin study), a map of the starts coloured by settling time."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .results import atomic_write

__all__ = ["Grid", "sweep_grid", "summary_figure", "basin_figure", "write_summary_png"]


def _text(value: tuple[float, ...]) -> str:
    """A swept value as its CSV cell: its numbers by ``repr``, comma-separated."""
    return ",".join(repr(float(x)) for x in value)


@dataclass
class Grid:
    """One quantity over the swept grid.

    Attributes
    ----------
    row_name, col_name : str
        What the rows / columns vary ("" when nothing does).
    row_labels, col_labels : list of str
        Cell texts of the row / column values (a column label joins several parameters).
    row_values : ndarray (nr,) or None
        Numeric values of the rows when their parameter is a scalar (for line plots), else None.
    values : ndarray (nr, nc)
        The quantity; NaN where the case failed, never settled, or has no row yet.
    notes : ndarray (nr, nc) of str
        "" for a value, else "error", "never" (ended above the tolerance) or "missing".
    """

    row_name: str
    col_name: str
    row_labels: list[str]
    col_labels: list[str]
    row_values: np.ndarray | None
    values: np.ndarray
    notes: np.ndarray


def _distinct(cases: Sequence, name: str) -> list[tuple[float, ...]]:
    seen: list[tuple[float, ...]] = []
    for c in cases:
        if c.values[name] not in seen:
            seen.append(c.values[name])
    return seen


def sweep_grid(cases: Sequence, rows: Mapping[int, Mapping[str, str]], key: str) -> Grid:
    """The column ``key`` of ``rows`` laid out over the grid of the parameters that vary.

    Rows of the grid: the values of the first varying parameter; columns: the combinations of the
    others (one column when only one varies; one cell when none does).
    """
    varying = [n for n in (cases[0].values if cases else {}) if len(_distinct(cases, n)) > 1]
    row_name = varying[0] if varying else ""
    rest = varying[1:]
    row_vals = _distinct(cases, row_name) if row_name else [()]
    col_vals: list[tuple] = []
    for c in cases:
        combo = tuple(c.values[n] for n in rest)
        if combo not in col_vals:
            col_vals.append(combo)
    values = np.full((len(row_vals), len(col_vals)), np.nan)
    notes = np.full(values.shape, "missing", dtype=object)
    for c in cases:
        i = row_vals.index(c.values[row_name]) if row_name else 0
        j = col_vals.index(tuple(c.values[n] for n in rest))
        row = rows.get(c.index)
        if row is None:
            continue
        cell = row.get(key, "")
        if row.get("status") != "ok":
            notes[i, j] = "error"
        elif cell == "":
            notes[i, j] = "never"
        else:
            values[i, j], notes[i, j] = float(cell), ""
    scalar = row_name and all(len(v) == 1 for v in row_vals)

    def text(name, v):
        return _text(v)

    return Grid(
        row_name=row_name,
        col_name=", ".join(rest),
        row_labels=[text(row_name, v) if row_name else "" for v in row_vals],
        col_labels=[text(rest[0], combo[0]) if len(rest) == 1
                    else ", ".join(f"{n}={text(n, v)}" for n, v in zip(rest, combo)) for combo in col_vals],
        row_values=np.array([v[0] for v in row_vals]) if scalar else None,
        values=values,
        notes=notes,
    )


#: The figure's panels: CSV column, title with unit.
_PANELS = (("final_position_error_m", "final position error [m]"), ("settling_time_s", "settling time [s]"))


def _fmt(v: float) -> str:
    return f"{v:.2e}" if v != 0 and (abs(v) < 1e-2 or abs(v) >= 1e3) else f"{v:.3g}"


def _is_true(cell) -> bool:
    return str(cell).strip().lower() == "true"


def _positive(cell) -> bool:
    try:
        return float(cell) > 0.0
    except (TypeError, ValueError):
        return False


def basin_figure(cases: Sequence, rows: Mapping[int, Mapping[str, str]]):
    """A basin study's figure: each start (dx, dy) with an arrow along its heading offset, coloured by its
    settling time; starts that failed, never settled, predict slip or tip-over, or touched the ground with other
    parts (a friction plant) are marked. Returns the matplotlib Figure."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    off = np.array([c.values["offset"] for c in cases], dtype=float)
    settle = np.full(len(cases), np.nan)
    marks = {"failed": [], "never settled": [], "slip predicted": [], "tip-over predicted": [],
             "other parts touched the ground": []}
    for k, c in enumerate(cases):
        row = rows.get(c.index)
        if row is None:
            continue
        if row.get("status") != "ok":
            marks["failed"].append(k)
            continue
        if row.get("settling_time_s", "") == "":
            marks["never settled"].append(k)
        else:
            settle[k] = float(row["settling_time_s"])
        if _is_true(row.get("slip_predicted")):
            marks["slip predicted"].append(k)
        if _is_true(row.get("tip_over_predicted")):
            marks["tip-over predicted"].append(k)
        if _positive(row.get("max_stray_contact_force_N")):
            marks["other parts touched the ground"].append(k)
    fig, ax = plt.subplots(figsize=(7.6, 6.4))
    span = float(np.abs(off[:, :2]).max()) if len(off) else 1.0
    length = 0.12 * max(span, 1e-3)
    cmap = plt.get_cmap("viridis").with_extremes(bad="0.7")
    ok = np.isfinite(settle)
    colours = cmap((settle - np.nanmin(settle)) / max(np.ptp(settle[ok]), 1e-12)) if ok.any() else None
    norm = matplotlib.colors.Normalize(*(np.nanmin(settle), np.nanmax(settle)) if ok.any() else (0.0, 1.0))
    for k, (dx, dy, dth) in enumerate(off):
        colour = colours[k] if ok[k] else "0.6"
        ax.annotate("", xy=(dx + length * np.cos(dth), dy + length * np.sin(dth)), xytext=(dx, dy),
                    arrowprops=dict(arrowstyle="->", color=colour, lw=1.4))
    ax.scatter(off[ok, 0], off[ok, 1], c=settle[ok], cmap=cmap, norm=norm, s=28, zorder=3)
    fig.colorbar(matplotlib.cm.ScalarMappable(norm=norm, cmap=cmap), ax=ax, label="settling time [s]")
    styles = {"failed": dict(marker="X", color="k", s=90), "never settled": dict(marker="x", color="tab:red", s=90),
              "slip predicted": dict(marker="o", facecolors="none", edgecolors="tab:orange", s=170, linewidths=1.6),
              "tip-over predicted": dict(marker="s", facecolors="none", edgecolors="tab:red", s=230, linewidths=1.6),
              "other parts touched the ground": dict(marker="D", facecolors="none", edgecolors="m", s=300,
                                                     linewidths=1.6)}
    for name, idx in marks.items():
        if idx:
            ax.scatter(off[idx, 0], off[idx, 1], label=f"{name} ({len(idx)})", zorder=4, **styles[name])
    ax.plot(0.0, 0.0, "+", color="k", ms=12, label="the reference's start")
    ax.set_aspect("equal")
    pad = 1.15 * span + length
    ax.set_xlim(-pad, pad)
    ax.set_ylim(-pad, pad)
    ax.set_xlabel("start offset dx [m]")
    ax.set_ylabel("start offset dy [m]")
    ax.legend(loc="upper left", fontsize=8, framealpha=0.8)
    ax.grid(alpha=0.3)
    failed, never = len(marks["failed"]), len(marks["never settled"])
    ax.set_title(f"basin: {len(cases)} starts ({len(rows)} done, {failed} failed, {never} never settled); arrows: "
                 "heading offset", fontsize=10)
    fig.tight_layout()
    return fig


def _offsets_only(cases: Sequence) -> bool:
    """A sweep over start offsets alone, with more than one (a basin study)."""
    if not cases or "offset" not in cases[0].values:
        return False
    return all(n == "offset" or len(_distinct(cases, n)) == 1 for n in cases[0].values) \
        and len(_distinct(cases, "offset")) > 1


def summary_figure(cases: Sequence, rows: Mapping[int, Mapping[str, str]]):
    """The sweep's figure: for start offsets alone, :func:`basin_figure`; else per quantity of ``_PANELS``, lines
    over one varying parameter, or a heat map over two or more (:func:`sweep_grid`). Returns the matplotlib
    Figure."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if _offsets_only(cases):
        return basin_figure(cases, rows)

    grids = [(sweep_grid(cases, rows, key), title) for key, title in _PANELS]
    heat = grids[0][0].values.shape[1] > 1
    fig, axes = plt.subplots(1, len(grids), figsize=(12.0 if heat else 11.0, 4.8), squeeze=False)
    for ax, (g, title) in zip(axes[0], grids):
        if heat:
            _heat_map(fig, ax, g)
        else:
            _lines(ax, g)
        ax.set_title(title)
    failed = sum(1 for r in rows.values() if r.get("status") != "ok")
    fig.suptitle(f"sweep of {len(cases)} cases ({len(rows)} done, {failed} failed)")
    fig.tight_layout()
    return fig


def _heat_map(fig, ax, g: Grid) -> None:
    import matplotlib.pyplot as plt

    cmap = plt.get_cmap("viridis").with_extremes(bad="0.8")  # grey: failed, never settled, not run yet
    im = ax.imshow(np.ma.masked_invalid(g.values), cmap=cmap, aspect="auto", origin="lower")
    fig.colorbar(im, ax=ax)
    ax.set_xticks(range(len(g.col_labels)), g.col_labels, rotation=30, ha="right", fontsize=8)
    ax.set_yticks(range(len(g.row_labels)), g.row_labels, fontsize=8)
    ax.set_xlabel(g.col_name)
    ax.set_ylabel(g.row_name)
    for (i, j), v in np.ndenumerate(g.values):
        ax.text(j, i, g.notes[i, j] or _fmt(v), ha="center", va="center", fontsize=7, color="w" if g.notes[i, j] == ""
                else "k")


def _lines(ax, g: Grid) -> None:
    x = g.row_values if g.row_values is not None else np.arange(len(g.row_labels), dtype=float)
    y = g.values[:, 0]
    ax.plot(x, y, "o-", color="tab:blue")
    if g.row_values is None:
        ax.set_xticks(x, g.row_labels, rotation=30, ha="right", fontsize=8)
    ax.set_xlabel(g.row_name or "(one case)")
    low = np.nanmin(y) if np.isfinite(y).any() else 0.0
    for xi, note in zip(x, g.notes[:, 0]):
        if note:
            ax.annotate(note, (xi, low), ha="center", va="bottom", color="tab:red", fontsize=8)


def write_summary_png(cases: Sequence, rows: Mapping[int, Mapping[str, str]], path: Path) -> Path:
    """Write :func:`summary_figure` to ``path`` (PNG, atomically)."""
    import matplotlib.pyplot as plt

    fig = summary_figure(cases, rows)
    try:
        return atomic_write(Path(path), lambda fh: fig.savefig(fh, format="png", dpi=100))
    finally:
        plt.close(fig)
