"""Shape distances, fitted orders and work–precision fronts (SPEC §4.3).

Distances between two boundaries Γ1 are measured from points to a smooth curve
through the other boundary's points, not chord to chord: a chord is off the curve by
its sagitta h²κ/8 (≈ 1e−3 at M = 96), as large as the errors the distance should
show (SPEC §4.3). :func:`hausdorff` therefore samples the quintic spline through each
boundary densely and measures between the samples.

Orders are least-squares slopes of log error against log h (or log Δt, log M, log
solves): :func:`fitted_order`, and :func:`fitted_order_or_nan` for tables where a
level may have failed. :func:`markdown_table` is the one table writer of the
convergence and work–precision examples.

numpy/scipy only.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.spatial import cKDTree

from .boundary import Boundary
from .diagnostics import fitted_order

__all__ = [
    "N_SAMPLES", "curve_samples", "hausdorff", "pareto_front", "fitted_order", "fitted_order_or_nan",
    "markdown_table",
]

#: Curve points per boundary for :func:`hausdorff`. With |Γ1| ≈ 3 their spacing is
#: ~5e−4, so the polyline through them is off the curve by ~spacing² κ / 8 < 1e−6.
N_SAMPLES = 6000


# Hausdorff distance between two boundary curves
def curve_samples(points, n_total: int = N_SAMPLES, curve: str = "quintic") -> np.ndarray:
    """Points along the smooth curve through A0…AM, in order from A0 to AM.

    Parameters
    ----------
    points : array_like, shape (M + 1, 2)
        The boundary points A0…AM (a valid :class:`~ngslimb.boundary.Boundary`).
    n_total : int
        About this many samples in all; at least 8 per piece.
    curve : str
        Key of ``ngslimb.curves.CURVES``; the quintic spline is O(h⁴) off a smooth Γ1.

    Returns
    -------
    ndarray, shape (n, 2)
        The samples, A0 and AM included; n = M ⌈n_total / M⌉ + 1.
    """
    b = Boundary(points)
    n = max(8, int(np.ceil(n_total / b.M)))
    i = np.repeat(np.arange(b.M), n)
    u = np.tile(np.arange(n) / n, b.M)
    return np.vstack([b.curve(curve).point(i, u), b.points[-1]])


def _to_polyline(X: np.ndarray, Y: np.ndarray, k: int = 4) -> np.ndarray:
    """Distance from each point of X, shape (n, 2), to the polyline through Y, shape (m, 2).

    Only the segments next to the k nearest vertices of Y are searched: exact when Y is
    dense compared with the distance of X to it, which is the use here.
    """
    _, idx = cKDTree(Y).query(X, k=k)
    best = np.full(len(X), np.inf)
    for j in range(k):
        for shift in (-1, 0):
            a = np.clip(idx[:, j] + shift, 0, len(Y) - 2)
            A, d = Y[a], Y[a + 1] - Y[a]
            s = np.clip(np.einsum("ij,ij->i", X - A, d) / np.einsum("ij,ij->i", d, d), 0.0, 1.0)
            best = np.minimum(best, np.linalg.norm(A + s[:, None] * d - X, axis=1))
    return best


def hausdorff(P, Q, n_total: int = N_SAMPLES) -> float:
    """Hausdorff distance between the curves through the boundary points P and Q.

    Each boundary is taken as its quintic spline curve (:func:`curve_samples`), and the
    distance is the larger of the two one-sided maxima, from every sample of one curve
    to the polyline of the other's samples (SPEC §4.3: points to a smooth curve, not
    chord to chord).

    Parameters
    ----------
    P, Q : array_like, shapes (M + 1, 2) and (M' + 1, 2)
        Two boundaries; M and M' may differ.
    n_total : int
        Samples per curve.

    Returns
    -------
    float
        The distance, in the units of the points.
    """
    X, Y = curve_samples(P, n_total), curve_samples(Q, n_total)
    return float(max(_to_polyline(X, Y).max(), _to_polyline(Y, X).max()))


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
