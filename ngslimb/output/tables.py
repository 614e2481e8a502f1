"""Tables of a study as CSV: one row per dict, the columns named."""

from __future__ import annotations

import csv

__all__ = ["write_csv"]


def write_csv(path, rows, fields=None) -> None:
    """Write a list of dicts as CSV, one column per name in `fields` (default: the first row's keys).

    Keys of a row that are not in `fields` are left out.
    """
    fields = list(rows[0]) if fields is None else list(fields)
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
