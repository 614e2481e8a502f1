"""Fitted orders, work–precision fronts and the tables of the convergence studies (SPEC §4.3).

Orders are least-squares slopes of log error against log h (or log Δt, log M, log
solves): :func:`fitted_order`, and :func:`fitted_order_or_nan` for tables where a
level may have failed. :func:`markdown_table` is the one table writer of the
convergence and work–precision examples. Shape distances are ``ngslimb.verify.distance``'s.

numpy only.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["pareto_front", "fitted_order", "fitted_order_or_nan", "markdown_table"]


# Work–precision
def pareto_front(wall, err) -> np.ndarray:
    """Indices of the non-dominated points of a work–precision chart, sorted by wall time.

    Point i is dominated when another point is at least as fast and as accurate and
    strictly better in one of the two; exact duplicates therefore dominate neither
    each other and both stay on the front (in index order).

    Parameters
    ----------
    wall, err : array_like, shape (n,)
        Cost (e.g. wall time, s) and error of each run.

    Returns
    -------
    ndarray of int, shape (k,)
        Indices into `wall`, increasing in wall time (decreasing in error).
    """
    wall, err = np.asarray(wall, float), np.asarray(err, float)
    front = []
    for i in np.argsort(wall, kind="stable"):
        dominated = np.any((wall <= wall[i]) & (err <= err[i]) & ((wall < wall[i]) | (err < err[i])))
        if not dominated:
            front.append(int(i))
    return np.array(front, dtype=int)


# Orders and tables
def fitted_order_or_nan(x, err, min_points: int = 2) -> float:
    """:func:`fitted_order` over the levels with a finite, positive error.

    Failed levels (NaN error, or None) and exact zeros have no logarithm; they are
    left out, and with fewer than `min_points` levels left the order is NaN.

    Parameters
    ----------
    x : array_like, shape (n,)
        Step or mesh size h, Δt (order p > 0), or a count M, solves (order −p).
    err : array_like, shape (n,)
        Errors; None counts as NaN.
    min_points : int
        Fewest levels to fit a slope through.

    Returns
    -------
    float
        The slope p of log err against log x (err ≈ C x^p), or NaN.
    """
    x = np.asarray(x, dtype=float)
    err = np.asarray([np.nan if e is None else e for e in err], dtype=float)
    ok = np.isfinite(err) & (err > 0)
    if np.count_nonzero(ok) < max(2, min_points):
        return float("nan")
    return fitted_order(x[ok], err[ok])


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A markdown table: the header, the ``|---|`` line, one line per row.

    Parameters
    ----------
    header : sequence of str
        Column titles.
    rows : sequence of sequence of str
        Cells, already formatted; each row has ``len(header)`` cells.

    Returns
    -------
    str
        The lines joined by newlines, no trailing newline.
    """
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for row in rows:
        if len(row) != len(header):
            raise ValueError(f"a row of {len(row)} cells in a table of {len(header)} columns")
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines)


def fitted_order(x, err) -> float:
    """Least-squares slope p of log err against log x (err ≈ C x^p).

    Against a step or mesh size h it is the order of convergence; against a number
    of points M or of solves it is minus the order.
    """
    return float(np.polyfit(np.log(np.asarray(x, dtype=float)), np.log(np.asarray(err, dtype=float)), 1)[0])
