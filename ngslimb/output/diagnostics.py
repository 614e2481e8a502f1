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


def prepare_append(path: Path) -> set[int]:
    """Steps already in an existing CSV; checks its header and drops a half-written last row."""
    text = path.read_text()
    if not text:
        return set()
    header = text.split("\n", 1)[0]
    names = header.split(",")
    extra = names[len(COLUMNS):]
    if names[: len(COLUMNS)] == list(COLUMNS) and set(extra) & set(ESTIMATE_COLUMNS) and all(
            c.startswith("total_") or c in ESTIMATE_COLUMNS for c in extra):
        # An estimated run's file: the estimate was of that run, the resumed one is not estimated yet.
        diag = read_diagnostics(path)
        write_diagnostics(path, {c: diag[c] for c in diag if c not in ESTIMATE_COLUMNS})
        return set(int(s) for s in diag["step"])
    if header != ",".join(COLUMNS):
        raise ParameterError(f"{path}: cannot append, its columns are {header!r}, expected {','.join(COLUMNS)!r}")
    if not text.endswith("\n"):
        # The previous run died in the middle of a row: keep only the complete ones.
        with open(path, "r+") as fh:
            fh.truncate(len(text[: text.rfind("\n") + 1].encode()))
    return set(int(s) for s in read_diagnostics(path)["step"])
