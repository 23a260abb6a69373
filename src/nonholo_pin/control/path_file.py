"""A path file: waypoints (x, y) or timed poses (t, x, y[, theta]) from a CSV, checked cell by cell.

Format rules (encodings, separators, headers) and why: docs/paths.md ("Path files").
"""

from __future__ import annotations

import codecs
import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import TrajectoryError

__all__ = ["PathFile", "read_path_csv"]

_COLUMN_SETS = {2: ("x", "y"), 3: ("t", "x", "y"), 4: ("t", "x", "y", "theta")}
_SEP_NAMES = {",": "comma", ";": "semicolon", None: "space- or tab"}
_ALIASES = {"x": "x", "y": "y", "t": "t", "time": "t", "theta": "theta", "yaw": "theta", "heading": "theta"}


# ---------------------------------------------------------------------------------------------- CSV
@dataclass(frozen=True)
class PathFile:
    """The numeric rows of a path CSV.

    Attributes
    ----------
    columns : tuple of str
        ``("x", "y")``, ``("t", "x", "y")`` or ``("t", "x", "y", "theta")``: the order of ``data``'s columns.
    data : ndarray, shape (N, len(columns))
        m, s, rad.
    lines : tuple of int
        1-based line number of each row in the file.
    path : str
    """

    columns: tuple[str, ...]
    data: np.ndarray
    lines: tuple[int, ...]
    path: str

    @property
    def timed(self) -> bool:
        return "t" in self.columns

    def column(self, name: str) -> np.ndarray:
        return self.data[:, self.columns.index(name)]

    def labels(self) -> list[str]:
        """``file:line`` of every row (for messages)."""
        return [f"{self.path}:{line}" for line in self.lines]


def _header_columns(cells: list[str], path: str, line: int) -> tuple[str, ...] | None:
    """The canonical column names of a header row (line ``line`` of ``path``), None if the row is numeric."""
    numeric = []
    for c in cells:
        try:
            float(c)
            numeric.append(True)
        except ValueError:
            numeric.append(False)
    if all(numeric):
        return None
    names = tuple(_ALIASES.get(c.strip().lower()) for c in cells)
    if any(n is None for n in names) or sorted(names) not in [sorted(v) for v in _COLUMN_SETS.values()]:
        if any(numeric):  # a data row with a bad cell, not a header
            return None
        raise TrajectoryError(
            f"{path}:{line}: header {cells} is not a path header; use x,y (waypoints, m), t,x,y or t,x,y,theta "
            "(timed poses: s, m, m, rad), or leave the header out", path=path, line=line)
    return names


def _decode(raw: bytes, path: str) -> str:
    """The text of a path file: UTF-8, a leading byte-order mark (spreadsheet exports write one) dropped."""
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        utf16 = raw[:2] in (codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE)
        kind = " (the file is UTF-16, as a spreadsheet's 'Unicode text' export is)" if utf16 else ""
        raise TrajectoryError(
            f"{path}:{line}: byte {exc.start} (0x{raw[exc.start]:02x}) is not UTF-8 text{kind}: save the file as "
            "UTF-8 CSV (in a spreadsheet: 'CSV UTF-8'), columns x, y or t, x, y[, theta]",
            path=path, line=line, value=exc.start) from None


def _separator(row: str) -> str | None:
    """The column separator of a file, read off its first row: ';' (a spreadsheet's export where the
    decimal mark is a comma), else ',', else None (runs of spaces or tabs)."""
    return ";" if ";" in row else "," if "," in row else None


def _cells(row: str, sep: str | None) -> list[str]:
    if sep is None:
        return row.split()
    return [c.strip() for c in next(csv.reader([row], delimiter=sep))]


def _not_a_number(path: str, line: int, name: str, cell: str, sep: str | None) -> TrajectoryError:
    hint = "; write numbers with a decimal point" if sep == ";" and "," in cell else ""
    return TrajectoryError(f"{path}:{line}: {name} = {cell!r} is not a number{hint}", path=path, line=line,
                           value=cell)


def _one_value(path: str, line: int, cell: str, sep: str | None, columns: tuple[str, ...] | None) -> TrajectoryError:
    """A row of one cell: columns the reader could not split (``columns``: those of the rows above)."""
    if columns is None:
        expected = ("comma-separated columns x, y (or t, x, y[, theta]); semicolons, spaces or tabs between "
                    "the columns are read too")
    else:
        expected = f"{_SEP_NAMES[sep]}-separated columns {', '.join(columns)} like the rows above"
    return TrajectoryError(f"{path}:{line}: one value {cell!r}, expected {expected}", path=path, line=line,
                           value=cell)


def read_path_csv(path) -> PathFile:
    """Read a path CSV: columns x, y (m), or t, x, y[, theta] (s, m, m, rad).

    Text in UTF-8 (a byte-order mark is dropped). Columns are separated by commas, by semicolons or
    by spaces and tabs: the first row that is not blank or a comment decides which, for the whole file
    (a row with a ``;`` means semicolons, else a ``,`` commas, else whitespace), so a file's rows cannot
    be read two ways. A header row is optional (names x, y, t or time, theta or yaw or heading, any
    order); without one the column count decides (2: x, y; 3: t, x, y; 4: t, x, y, theta). Blank lines
    and lines starting with ``#`` are skipped.

    Raises
    ------
    TrajectoryError
        Missing file, text that is not UTF-8 (``.value``: the byte's offset), no rows, a cell that is not a
        number, NaN or inf (``.value``: the cell), or a row whose column count differs from the first one or
        is not 2, 3 or 4 (``.value``: its count); the message starts with ``file:line`` (``.path`` and ``.line``
        hold them).
    """
    p = Path(path)
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise TrajectoryError(f"cannot read the path file {str(p)!r}: {exc.strerror or exc}", path=str(p)) from None
    text = _decode(raw, str(p))
    columns: tuple[str, ...] | None = None
    sep: str | None = ""  # "" until the first row decides
    rows, lines = [], []
    for lineno, row in enumerate(text.splitlines(), start=1):
        row = row.strip()
        if not row or row.startswith("#"):
            continue
        if sep == "":
            sep = _separator(row)
        cells = _cells(row, sep)
        where = f"{p}:{lineno}"
        if len(cells) == 1:
            raise _one_value(str(p), lineno, cells[0], sep, columns if rows else None)
        if columns is None and not rows:
            named = _header_columns(cells, str(p), lineno)
            if named is not None:
                columns = named
                continue
            if len(cells) not in _COLUMN_SETS:
                raise TrajectoryError(
                    f"{where}: {len(cells)} columns; a path file has 2 (x, y), 3 (t, x, y) or 4 (t, x, y, theta) "
                    "numeric columns", path=str(p), line=lineno, value=len(cells))
            columns = _COLUMN_SETS[len(cells)]
        if len(cells) != len(columns):
            raise TrajectoryError(
                f"{where}: {len(cells)} values, expected {len(columns)} ({', '.join(columns)}) like the rows above",
                path=str(p), line=lineno, value=len(cells), limit=len(columns))
        values = []
        for name, cell in zip(columns, cells):
            try:
                value = float(cell)
            except ValueError:
                raise _not_a_number(str(p), lineno, name, cell, sep) from None
            if not math.isfinite(value):
                raise TrajectoryError(f"{where}: {name} = {cell!r}; every value must be a finite number", path=str(p),
                                      line=lineno, value=cell)
            values.append(value)
        rows.append(values)
        lines.append(lineno)
    if not rows:
        raise TrajectoryError(f"{p}: no numeric rows; a path file has rows x,y (m) or t,x,y[,theta]", path=str(p))
    return PathFile(columns=columns, data=np.array(rows, dtype=float), lines=tuple(lines), path=str(p))


