"""Distances between two boundaries Γ1, measured curve to curve (SPEC §4.3).

Distances are measured from points to a smooth curve through the other boundary's
points, not chord to chord: a chord is off the curve by its sagitta h²κ/8 (≈ 1e−3 at
M = 96), as large as the errors the distance should show (SPEC §4.3). :func:`hausdorff`
therefore samples the quintic spline through each boundary densely and measures between
the samples.

numpy/scipy only.
"""

from __future__ import annotations

import numpy as np

from ..curve.boundary import Boundary

__all__ = ["N_SAMPLES", "curve_samples", "hausdorff", "to_polyline"]


#: Curve points per boundary for :func:`hausdorff`. With |Γ1| ≈ 3 their spacing is
#: ~5e−4, so the polyline through them is off the curve by ~spacing² κ / 8 < 1e−6.
N_SAMPLES = 6000


# Hausdorff distance between two boundary curves
def curve_samples(points, n_total: int = N_SAMPLES, curve: str = "quintic") -> np.ndarray:
    """Points along the smooth curve through A0…AM, in order from A0 to AM.

    Parameters
    ----------
    points : array_like, shape (M + 1, 2)
        The boundary points A0…AM (a valid :class:`~ngslimb.curve.boundary.Boundary`).
    n_total : int
        About this many samples in all; at least 8 per piece.
    curve : str
        Key of ``ngslimb.curve.curvature.CURVES``; the quintic spline is O(h⁴) off a smooth Γ1.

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


def to_polyline(X: np.ndarray, Y: np.ndarray, k: int = 4) -> np.ndarray:
    """Distance from each point of X, shape (n, 2), to the polyline through Y, shape (m, 2).

    Only the segments next to the k nearest vertices of Y are searched: exact when Y is
    dense compared with the distance of X to it, which is the use here.
    """
    from scipy.spatial import cKDTree  # here: `ngslimb --help` need not load scipy.spatial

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
    return float(max(to_polyline(X, Y).max(), to_polyline(Y, X).max()))
