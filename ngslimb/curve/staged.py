"""Staged outlines as traced: read, put in the model's units, aligned to the body wall.

A staged sequence is the traced outline of a bud at several times (stages 12 h apart,
say), perhaps several per time (individual embryos). :func:`read_outlines` reads

- one table with a time column: ``t, x, y`` per line (a header names the columns;
  an ``id`` column, if there is one, tells the outlines of one time apart), or
- one file per time: ``{t: "stage1.csv", ...}``, each read as ``shape.kind = "points"``
  reads its file (CSV of x, y, ``.npz``, ``.npy``).

Lengths are divided by `length` and times by `time` (the model's units: with outlines
in µm and ``length = 100``, a model length is 100 µm; times kept to 12 digits), and each outline is moved
rigidly so that its base chord lies on the axis (:func:`ngslimb.curve.shapes.align_to_axis`),
bottom end first. What the alignment did is kept, outline by outline.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import ParameterError
from .shapes import align_to_axis, read_points, resolve_file

__all__ = ["ObservedOutlines", "read_outlines"]


@dataclass
class ObservedOutlines:
    """Outlines observed at several times, in the model's units.

    Attributes
    ----------
    outlines : dict of float to list of ndarray
        Time → the outlines traced then, each of shape (k, 2), bottom end first, both ends
        on x = 0 when aligned.
    alignment : list of dict
        Per outline, in time order: ``t``, ``angle_deg`` and ``moved`` (how far its two ends
        moved, model units), as :func:`~ngslimb.curve.shapes.align_to_axis` reports.
    length, time : float
        The units: one model length is `length` of the file's, one model time `time` of its.
    """

    outlines: dict
    alignment: list = field(default_factory=list)
    length: float = 1.0
    time: float = 1.0

    @property
    def times(self) -> list[float]:
        """The observed times, increasing (what ``output.times`` should hold)."""
        return sorted(self.outlines)

    def up_to(self, t: float) -> dict:
        """The outlines observed at times up to `t` (what a run that reached t can be compared with)."""
        return {s: o for s, o in self.outlines.items() if s <= t}

    def first(self) -> np.ndarray:
        """The first time's first outline (a run's Γ1(0), e.g. to write as ``shape.file``)."""
        return self.outlines[self.times[0]][0]


def read_outlines(source, *, length: float = 1.0, time: float = 1.0, align: bool = True, t_column: str = "t",
                  id_column: str = "id", base_dir: str = "") -> ObservedOutlines:
    """Staged outlines from one table with a time column, or from one file per time (module docstring).

    Parameters
    ----------
    source : str, Path or mapping of float to str or Path
        A CSV table (columns `t_column`, ``x``, ``y`` and optionally `id_column`), or time → file.
    length, time : float
        The model's units in the file's (positive).
    align : bool
        Move each outline rigidly so that its base chord lies on the axis (bottom end first).
    t_column, id_column : str
        The table's time column, and the column that tells several outlines of one time apart.
    base_dir : str
        Folder relative files are read from.

    Raises
    ------
    ParameterError
        One line naming the file: unreadable, a missing column, times out of order or not
        finite, an outline of fewer than 4 points, non-positive units, an outline that
        cannot be aligned.
    """
    for name, v in (("length", length), ("time", time)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ParameterError(f"read_outlines: {name} must be a positive number (the model's unit in the file's), "
                                 f"got {v!r}")
    if isinstance(source, dict):
        raw = {}
        for t, file in source.items():
            if not (isinstance(t, (int, float)) and math.isfinite(t)):
                raise ParameterError(f"read_outlines: the time {t!r} of {file} is not a finite number")
            raw.setdefault(float(t), []).append((str(file), read_points(resolve_file(file, base_dir))))
    else:
        raw = _read_table(resolve_file(source, base_dir), t_column, id_column)
    out, alignment = {}, []
    # Times to 12 digits: 24 h / 12 h is 2 exactly, not 2.0000000000000004 (a time a run lands on exactly).
    def model_time(t):
        return float(f"{t / time:.12g}")

    for t in sorted(raw):
        for where, P in raw[t]:
            if len(P) < 4:
                raise ParameterError(f"{where}: an outline needs at least 4 points, got {len(P)} at t = {t:g}")
            P = np.asarray(P, dtype=float) / length
            if P[-1, 1] < P[0, 1]:
                P = P[::-1].copy()  # bottom end first
            if align:
                try:
                    P, report = align_to_axis(P)
                except ParameterError as exc:
                    raise ParameterError(f"{where}, t = {t:g}: {exc}") from None
                alignment.append({"t": model_time(t), **report})
            out.setdefault(model_time(t), []).append(P)
    return ObservedOutlines(outlines=out, alignment=alignment, length=float(length), time=float(time))


def _read_table(path: Path, t_column: str, id_column: str) -> dict:
    """time → [(where, points)] from a CSV table with a header; the outlines of one time told apart by id."""
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise ParameterError(f"{path}: cannot read the outlines: {exc}") from None
    # (line number, fields) of the lines that are neither blank nor a # comment; the first is the header.
    rows = [(k, r) for k, r in zip(range(1, len(lines) + 1), csv.reader(lines), strict=True)
            if lines[k - 1].strip() and not lines[k - 1].lstrip().startswith("#")]
    if not rows:
        raise ParameterError(f"{path}: no outlines in it")
    header = [h.strip() for h in rows[0][1]]
    missing = [c for c in (t_column, "x", "y") if c not in header]
    if missing:
        raise ParameterError(f"{path}: no column {', '.join(missing)} in its header {header} (a table of "
                             f"{t_column}, x, y per line; one file per time: pass {{t: file}})")
    col = {c: header.index(c) for c in header}
    groups: dict = {}
    for lineno, r in rows[1:]:
        try:
            t, x, y = (float(r[col[c]]) for c in (t_column, "x", "y"))
        except (ValueError, IndexError):
            raise ParameterError(f"{path}, line {lineno}: expected numbers {t_column}, x, y, got {r!r}") from None
        if not all(math.isfinite(v) for v in (t, x, y)):
            raise ParameterError(f"{path}, line {lineno}: not finite: {r!r}")
        key = (t, r[col[id_column]].strip() if id_column in col else "")
        if groups and key not in groups and t < max(k[0] for k in groups):
            raise ParameterError(f"{path}, line {lineno}: t = {t:g} comes after t = {max(k[0] for k in groups):g}: "
                                 "the times must not go back")
        groups.setdefault(key, []).append((x, y))
    out: dict = {}
    for (t, ident), pts in groups.items():
        out.setdefault(t, []).append((f"{path}" + (f" (id {ident})" if ident else ""), np.array(pts)))
    return out
