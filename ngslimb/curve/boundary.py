"""The tracked free boundary Γ1: the points A0…AM and the paper's cubic spline.

Γ1(tⁿ) is the polygon A0 … AM (SPEC §3), walked counter-clockwise from its bottom
end A0 to its top end AM, both on the axis x = 0. Γ2 is the segment AM → A0 of the
axis. This module is numpy/scipy only, so everything in it can be tested without
NGSolve.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..errors import BoundaryError
from .curvature import make_curve
from .spline import BoundarySpline

__all__ = ["Boundary", "Gap", "segment_intersections", "mirror_gap", "mirrored"]

# Relative tolerance (of the boundary's length) for "on the axis" and "repeated point".
_REL_TOL = 1e-10


def mirror_gap(points) -> tuple[float, int]:
    """How far an outline is from its mirror image in the axis y = 0 (A_{M−i} against A_i, the outline of a
    body of revolution): the largest distance and the point where it is."""
    P = np.asarray(points, dtype=float)
    d = np.abs(P[::-1] * (1.0, -1.0) - P).max(axis=1)
    k = int(np.argmax(d))
    return float(d[k]), k


def mirrored(points) -> np.ndarray:
    """The outline made its own mirror image in y = 0: the mean of each pair A_i, A_{M−i} mirrored, the
    middle point (the tip, M even) put on the axis."""
    P = np.asarray(points, dtype=float)
    Q = 0.5 * (P + P[::-1] * (1.0, -1.0))
    Q[(len(P) - 1) // 2, 1] = 0.0
    return Q


def _close_pairs(A: np.ndarray, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs (k, l), l ≥ k + 2, of segments A→Q whose bounding circles may overlap.

    Small polylines take all pairs; long ones a KD-tree on the midpoints with the
    radius of the longest segment, so the cost stays near O(n log n) for the
    boundaries a run produces (the few long segments, e.g. the axis, are paired
    with everything).
    """
    n = len(A)
    if n <= 128:
        return np.triu_indices(n, k=2)
    from scipy.spatial import cKDTree

    mid = 0.5 * (A + Q)
    half = 0.5 * np.linalg.norm(Q - A, axis=1)
    # Segments far longer than the typical one would blow up the search radius.
    big = half > 8 * np.median(half)
    small = np.flatnonzero(~big)
    pairs = cKDTree(mid[small]).query_pairs(r=2 * half[small].max() * (1 + 1e-9), output_type="ndarray")
    i, j = small[pairs[:, 0]], small[pairs[:, 1]]
    for b in np.flatnonzero(big):
        others = np.arange(n)
        i, j = np.concatenate([i, np.full(n, b)]), np.concatenate([j, others])
    i, j = np.minimum(i, j), np.maximum(i, j)
    keep = j >= i + 2
    ij = np.unique(np.c_[i[keep], j[keep]], axis=0)
    return ij[:, 0], ij[:, 1]


def segment_intersections(P: np.ndarray, closed: bool = True) -> list[tuple[int, int]]:
    """Pairs of non-adjacent segments of a polyline that intersect or touch.

    Parameters
    ----------
    P : ndarray, shape (n, 2)
        Vertices. Segment k joins ``P[k]`` and ``P[k + 1]``; if `closed`, a last
        segment joins ``P[-1]`` and ``P[0]``.
    closed : bool
        Whether the polyline is closed.

    Returns
    -------
    list of (int, int)
        Index pairs (k, l), k < l, of segments that share a point although they
        are not neighbours. Empty for a simple polygon.
    """
    P = np.asarray(P, dtype=float)
    Q = np.roll(P, -1, axis=0) if closed else P[1:]
    A = P if closed else P[:-1]
    n = len(A)
    if n < 3:
        return []
    lo = np.minimum(A, Q)
    hi = np.maximum(A, Q)
    scale = np.abs(P).max() + 1.0
    eps = 1e-13 * scale
    i, j = _close_pairs(A, Q)
    if closed:
        keep = ~((i == 0) & (j == n - 1))
        i, j = i[keep], j[keep]
    # Bounding-box prefilter keeps the exact orientation test to the few close pairs.
    box = np.all((lo[i] <= hi[j] + eps) & (lo[j] <= hi[i] + eps), axis=1)
    i, j = i[box], j[box]
    if len(i) == 0:
        return []

    def orient(a, b, c):
        return (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])

    a, b, c, d = A[i], Q[i], A[j], Q[j]
    area_eps = eps * scale
    o1, o2 = orient(a, b, c), orient(a, b, d)
    o3, o4 = orient(c, d, a), orient(c, d, b)
    # Sign products ≤ 0 (with a tolerance) include touching and collinear overlap,
    # both invalid for a Jordan curve; the box test above already ensured overlap
    # of the extents, which settles the collinear case.
    hit = (o1 * o2 <= area_eps**2) & (o3 * o4 <= area_eps**2)
    return [(int(k), int(m)) for k, m in zip(i[hit], j[hit], strict=True)]


@dataclass(frozen=True, eq=False)
class Boundary:
    """The tracked points A0 … AM of Γ1 (SPEC §3), validated on construction.

    Parameters
    ----------
    points : array_like, shape (M + 1, 2)
        A0 … AM, counter-clockwise (the domain on the left), A0 the bottom end
        and AM the top end, both on x = 0 (within 1e-10 of the length; they are
        then put exactly on the axis).
    validate : bool
        Check that the points make a valid Γ1 (default). Only internal code that
        has just checked them passes False.

    Raises
    ------
    BoundaryError
        If the points are not finite, fewer than 4, not on the axis at the ends,
        clockwise, repeated, cross the axis, or the closed polygon Γ1 ∪ Γ2
        intersects itself. The message names the problem and the indices.
    """

    points: np.ndarray
    validate: bool = True

    def __post_init__(self):
        P = np.array(self.points, dtype=float, copy=True)
        if P.ndim != 2 or P.shape[1] != 2:
            raise BoundaryError(f"boundary points must have shape (M + 1, 2), got {P.shape}")
        if self.validate:
            _check_points(P)
        P[0, 0] = 0.0
        P[-1, 0] = 0.0
        P.setflags(write=False)
        object.__setattr__(self, "points", P)

    # -- basic geometry ---------------------------------------------------------
    @property
    def M(self) -> int:
        """Number of chords of Γ1."""
        return len(self.points) - 1

    @property
    def chords(self) -> np.ndarray:
        """Chord lengths |A_{i+1} − A_i|, shape (M,)."""
        return np.linalg.norm(np.diff(self.points, axis=0), axis=1)

    @property
    def length(self) -> float:
        """Length of the polygon Γ1."""
        return float(self.chords.sum())

    @property
    def area(self) -> float:
        """Area |Ω_h| of the polygon bounded by Γ1 and the axis segment Γ2 (shoelace)."""
        x, y = self.points[:, 0], self.points[:, 1]
        return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))

    @property
    def axis_length(self) -> float:
        """Length of Γ2, y_M − y_0."""
        return float(self.points[-1, 1] - self.points[0, 1])

    def moved(self, displacement: np.ndarray, validate: bool = True) -> "Boundary":
        """A new boundary A_i + d_i; the ends move along the axis only (x0 = xM = 0).

        Parameters
        ----------
        displacement : ndarray, shape (M + 1, 2)
            The x-components at A0 and AM are ignored: the ends slide on x = 0.
        validate : bool
            Check the new boundary (default True).
        """
        D = np.asarray(displacement, dtype=float)
        P = self.points + D
        P[[0, -1], 0] = 0.0
        try:
            return Boundary(P, validate=validate)
        except BoundaryError as exc:
            raise BoundaryError(f"{exc}{self._step_size_hint(D)}") from None

    def chord_change(self, displacement: np.ndarray) -> tuple[int, float]:
        """The chord a displacement changes most, relative to its length.

        ρ_i = |d_{i+1} − d_i| / |A_{i+1} − A_i| (the ends' x-components of d dropped, as in
        `moved`): 0 for a translation, ε for a uniform stretch by 1 + ε, and about
        2|d|/|chord| for a saw-tooth d, so it sees the moves that fold Γ1 and not those
        that carry it along.

        Returns
        -------
        i : int
            The chord A_iA_{i+1} with the largest ρ_i.
        rho : float
            That ρ_i (inf or NaN for a non-finite displacement).
        """
        D = np.array(displacement, dtype=float)
        D[[0, -1], 0] = 0.0
        with np.errstate(invalid="ignore", over="ignore"):
            rho = np.linalg.norm(np.diff(D, axis=0), axis=1) / self.chords
        if not np.all(np.isfinite(rho)):
            return int(np.argmax(~np.isfinite(rho))), math.inf
        i = int(np.argmax(rho))
        return i, float(rho[i])

    def _step_size_hint(self, D: np.ndarray) -> str:
        """What a displacement that broke the boundary did: the point it moved farthest in units of
        its chords, and how much smaller a step would move no point by more than half a chord."""
        ch = self.chords
        near = np.minimum(np.r_[ch[0], ch], np.r_[ch, ch[-1]])  # the shorter chord at each point
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.linalg.norm(D, axis=1) / near
        if not np.all(np.isfinite(r)) or r.max() <= 0.5:
            return ""
        i = int(np.argmax(r))
        return (f" (the step moved A_{i} by {r[i]:.2g} times its shorter chord; a step {2 * r[i]:.2g} times "
                "smaller would move no point by more than half a chord)")

    def self_intersections(self) -> list[tuple[int, int]]:
        """Pairs of segments of Γ1 ∪ Γ2 that meet; segment M is Γ2 (see `segment_intersections`)."""
        return segment_intersections(self.points, closed=True)

    @cached_property
    def spline(self) -> "BoundarySpline":
        """The paper's cubic spline through A0…AM (SPEC §3), computed once."""
        return BoundarySpline(self.points)

    def curve(self, name="spline"):
        """The curve representation `name` through A0…AM (see `ngslimb.curve.curvature`), computed once per name.

        Parameters
        ----------
        name : str or ngslimb.curve.curvature.Curve subclass
            A key of ``ngslimb.curve.curvature.CURVES`` ("spline": the paper's spline, κ and ν
            as `spline`; "quintic": O(M⁻⁴) curvature), or a Curve subclass.

        Raises
        ------
        ParameterError
            For an unknown name.
        """

        # The dataclass is frozen; like cached_property, write the cache into __dict__.
        cache = self.__dict__.setdefault("_curves", {})
        if name not in cache:
            cache[name] = make_curve(name, self.points)
        return cache[name]

    def narrowest_gap(self, skip: int = 2) -> "Gap":
        """Where two parts of Γ1 ∪ Γ2 that are not neighbours come closest.

        A "cut" or pinch-off forms when two arcs of the boundary approach each other
        (a notch closing, a neck narrowing, a bud touching the axis). The gap is
        measured between chords at least `skip` chords apart along the closed curve
        Γ1 ∪ Γ2 (the axis counts as one segment), relative to the shorter of the two
        local chord lengths, so that it reads "how many mesh cells fit across".

        Parameters
        ----------
        skip : int
            Chords closer than this along the curve are neighbours and not compared
            (2: adjacent chords and their next neighbours share a vertex or nearly).

        Returns
        -------
        Gap
            ``distance``, ``relative`` (distance / local chord length), the chords
            ``i``, ``j`` (``M`` is Γ2) and the midpoint ``where`` of the closest pair;
            ``relative = inf`` if no pair is close.
        """
        return _narrowest_gap(self.points, skip)

    def __repr__(self) -> str:
        return f"Boundary(M={self.M}, area={self.area:.6g}, ends=({self.points[0, 1]:.6g}, {self.points[-1, 1]:.6g}))"


def _check_points(P: np.ndarray) -> None:
    """Raise BoundaryError naming the first problem found in P, shape (n, 2)."""
    if not np.all(np.isfinite(P)):
        bad = np.flatnonzero(~np.all(np.isfinite(P), axis=1))
        raise BoundaryError(f"boundary has non-finite coordinates (NaN or inf) at points {bad[:5].tolist()}")
    if len(P) < 4:
        raise BoundaryError(f"boundary needs at least 4 points (M >= 3), got {len(P)}")
    chords = np.linalg.norm(np.diff(P, axis=0), axis=1)
    length = chords.sum()
    tol = _REL_TOL * max(length, 1e-300)
    if length <= 0:
        raise BoundaryError("boundary is degenerate: all points coincide")
    for name, k in (("first", 0), ("last", -1)):
        if abs(P[k, 0]) > tol:
            raise BoundaryError(
                f"boundary's {name} point ({P[k, 0]:.6g}, {P[k, 1]:.6g}) is off the axis x = 0: "
                "both ends of Γ1 must lie on the axis"
            )
    short = np.flatnonzero(chords <= 1e-8 * length)
    if len(short):
        raise BoundaryError(
            f"boundary is degenerate: repeated (or nearly repeated) points at A{short[0]} and A{short[0] + 1}"
        )
    inner = P[1:-1, 0]
    if np.any(inner <= tol):
        k = int(np.flatnonzero(inner <= tol)[0]) + 1
        raise BoundaryError(f"boundary point A{k} = ({P[k, 0]:.6g}, {P[k, 1]:.6g}) is on or left of the axis x = 0")
    Pc = P.copy()
    Pc[0, 0] = Pc[-1, 0] = 0.0
    if P[-1, 1] <= P[0, 1]:
        raise BoundaryError(
            "boundary is clockwise (or its ends coincide): A0 must be the bottom end and AM the top end "
            f"(got y0 = {P[0, 1]:.6g}, yM = {P[-1, 1]:.6g})"
        )
    # Adjacent chords folding back onto each other (a cusp): the intersection test
    # skips neighbours, so this is checked on its own, first.
    d = np.diff(Pc, axis=0) / chords[:, None]
    cosang = np.einsum("ij,ij->i", d[:-1], d[1:])
    if np.any(cosang < -1 + 1e-12):
        k = int(np.flatnonzero(cosang < -1 + 1e-12)[0]) + 1
        raise BoundaryError(f"boundary is degenerate: it folds back on itself at A{k}")
    hits = segment_intersections(Pc, closed=True)
    if hits:
        k, m = hits[0]
        M = len(P) - 1

        def name(s):
            return "Γ2 (the axis)" if s == M else f"chord A{s}A{s + 1}"

        raise BoundaryError(f"boundary intersects itself: {name(k)} meets {name(m)} ({len(hits)} crossing pairs)")


@dataclass(frozen=True)
class Gap:
    """The narrowest gap between non-neighbouring chords (see `Boundary.narrowest_gap`)."""

    distance: float
    relative: float
    i: int
    j: int
    where: tuple

    def describe(self, M: int) -> str:
        """One line: which parts approach, where, how close."""
        def name(k):
            return "the axis Γ2" if k == M else f"chord A{k}A{k + 1}"

        x, y = self.where
        return (f"{name(self.i)} and {name(self.j)} are {self.distance:.3g} apart near ({x:.4g}, {y:.4g}), "
                f"{self.relative:.2g} chord lengths")


def _point_segment(p, a, b):
    """Distance from points p to segments ab and the closest points, vectorised."""
    d = b - a
    t = np.clip(np.einsum("ij,ij->i", p - a, d) / np.maximum(np.einsum("ij,ij->i", d, d), 1e-300), 0, 1)
    c = a + t[:, None] * d
    return np.linalg.norm(p - c, axis=1), c


def _narrowest_gap(P: np.ndarray, skip: int) -> Gap:
    from scipy.spatial import cKDTree

    A = P
    B = np.roll(P, -1, axis=0)  # segment k: P[k] -> P[k+1]; segment M: AM -> A0 (the axis)
    n = len(A)
    M = n - 1
    L = np.linalg.norm(B - A, axis=1)
    mid = 0.5 * (A + B)
    # Candidate pairs: midpoints within (half lengths + the largest chord of Γ1) of each other.
    h = L[:M].max()
    tree = cKDTree(mid[:M])
    pairs = tree.query_pairs(r=2 * h, output_type="ndarray")
    # The axis segment: test it against every chord whose midpoint is within 2h of x = 0.
    near_axis = np.flatnonzero(mid[:M, 0] < 2 * h)
    pairs = np.vstack([pairs.reshape(-1, 2), np.c_[near_axis, np.full(len(near_axis), M)]])
    i, j = pairs[:, 0], pairs[:, 1]
    sep = np.abs(i - j)
    sep = np.minimum(sep, n - sep)  # distance along the closed curve
    keep = sep > skip
    i, j = i[keep], j[keep]
    if len(i) == 0:
        return Gap(np.inf, np.inf, -1, -1, (np.nan, np.nan))
    # Segment-segment distance of non-crossing segments: the least of the four
    # end-point-to-segment distances (crossings are caught by validation first).
    cands = [(A[i], A[j], B[j]), (B[i], A[j], B[j]), (A[j], A[i], B[i]), (B[j], A[i], B[i])]
    dist = np.empty((4, len(i)))
    where = np.empty((4, len(i), 2))
    for k, (p, a, b) in enumerate(cands):
        dist[k], c = _point_segment(p, a, b)
        where[k] = 0.5 * (p + c)
    kmin = dist.argmin(axis=0)
    dmin = dist[kmin, np.arange(len(i))]
    local = np.minimum(np.where(i == M, np.inf, L[i]), np.where(j == M, np.inf, L[j]))
    local = np.where(np.isfinite(local), local, np.maximum(L[i], L[j]))
    rel = dmin / local
    m = int(rel.argmin())
    w = where[kmin[m], m]
    a, b = sorted((int(i[m]), int(j[m])))
    return Gap(float(dmin[m]), float(rel[m]), a, b, (float(w[0]), float(w[1])))


