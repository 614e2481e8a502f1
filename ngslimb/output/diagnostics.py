"""``diagnostics.csv``: one row per state of a run, written as it goes, appended on resume, read back.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from ..errors import ParameterError
from ..simulation.observers import COLUMNS, ESTIMATE_COLUMNS

__all__ = ["CSV_NAME", "write_diagnostics", "add_estimate", "read_diagnostics", "prepare_append"]


CSV_NAME = "diagnostics.csv"


def _num(x) -> str:
    """Shortest text that reads back as the same float64 ('nan' for NaN)."""
    return repr(float(x))


def csv_row(values) -> str:
    """One line of ``diagnostics.csv`` from the values of :data:`COLUMNS` (``Frame.diagnostics``)."""
    step, *floats, nv, ntri, ms = values

    def count(n):  # a state that could not be meshed has no mesh size: an empty field reads back as NaN
        return "" if not np.isfinite(n) else str(int(n))

    return ",".join([str(int(step)), *map(_num, floats), count(nv), count(ntri), f"{ms:.3f}"]) + "\n"


def csv_row_with_fields(base: str, totals) -> str:
    """A row of :func:`csv_row` with the fields' totals (``total_NAME`` columns) after it."""
    return base if not len(totals) else base[:-1] + "," + ",".join(map(_num, totals)) + "\n"


def write_diagnostics(path, diagnostics: dict) -> Path:
    """Write ``diagnostics.csv`` from columns (``Result.diagnostics``), the format :class:`RunWriter` writes:
    :data:`COLUMNS`, then ``total_NAME`` (∫Ω c) of each field of a run with fields."""
    path = Path(path)
    extra = [c for c in diagnostics if c.startswith("total_")] + [c for c in ESTIMATE_COLUMNS if c in diagnostics]
    rows = list(zip(*(diagnostics[c] for c in COLUMNS), strict=True))
    more = list(zip(*(diagnostics[c] for c in extra), strict=True)) if extra else [()] * len(rows)
    text = "".join(csv_row_with_fields(csv_row(r), vals) for r, vals in zip(rows, more, strict=True))
    path.write_text(",".join(COLUMNS + tuple(extra)) + "\n" + text)
    return path


def add_estimate(path, result) -> None:
    """Add the estimate's columns to a run's ``diagnostics.csv`` (rows matched by step; a resumed run's earlier
    rows get empty fields)."""
    path = Path(path)
    diag = read_diagnostics(path)
    diag.update(result.estimate.columns(diag["step"]))
    write_diagnostics(path, diag)


def read_diagnostics(path) -> dict:
    """Read ``diagnostics.csv`` into a dict of arrays, one per column.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    dict
        Column name -> ndarray of shape (rows,): ``step`` as int, the others as
        float (an empty field, e.g. the mesh size of a state that could not be
        meshed, is NaN). A row cut short by a run that died is ignored.
    """
    with open(path, newline="") as fh:
        reader = csv.reader(fh)
        header = next(reader, None)
        if header is None:
            raise ParameterError(f"{path}: empty file, expected the header {','.join(COLUMNS)}")
        rows = [r for r in reader if len(r) == len(header)]
    out = {}
    for i, name in enumerate(header):
        col = np.array([float(r[i]) if r[i] != "" else np.nan for r in rows], dtype=float)
        out[name] = col.astype(int) if name == "step" else col
    return out


def prepare_append(path: Path, extra=(), from_step: int | None = None) -> set[int]:
    """Make an existing CSV ready for a resumed run to add its rows; returns the steps it keeps.

    Checks its header (:data:`COLUMNS`, then the run's `extra` columns, ``total_NAME`` of its fields),
    and drops a half-written last row, the columns of an estimate (it was of the earlier run; the resumed
    one is not estimated yet) and the rows from step `from_step` on (the resumed run's own: its first
    state gets its step size and mesh, which the earlier run's last row, the end of that run, has not).
    """
    text = path.read_text()
    if not text:
        return set()
    header = text.split("\n", 1)[0]
    names = header.split(",")
    own = [c for c in names[len(COLUMNS):] if c not in ESTIMATE_COLUMNS]
    if names[: len(COLUMNS)] != list(COLUMNS) or own != list(extra):
        raise ParameterError(f"{path}: cannot append, its columns are {header!r}, expected "
                             f"{','.join(COLUMNS + tuple(extra))!r}")
    if len(own) < len(names) - len(COLUMNS):
        diag = read_diagnostics(path)
        write_diagnostics(path, {c: diag[c] for c in diag if c not in ESTIMATE_COLUMNS})
        text = path.read_text()
        header = text.split("\n", 1)[0]
    # The last piece is "" after a complete row, or a row the earlier run died in the middle of.
    rows = text.split("\n")[1:-1]
    keep = [r for r in rows if from_step is None or int(r.split(",", 1)[0]) < from_step]
    again = header + "\n" + "".join(r + "\n" for r in keep)
    if again != text:
        path.write_text(again)
    return {int(r.split(",", 1)[0]) for r in keep}
