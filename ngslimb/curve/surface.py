"""The tracked skin Γ1 of a bud in 3D: a triangulated surface on the body wall x = 0.

The 3D counterpart of :class:`~ngslimb.curve.boundary.Boundary`. The bud lies in x > 0,
its proximodistal axis is the x axis, the body wall Γ2 is the plane x = 0. Γ1 is a
triangulated surface with one boundary, the rim: a closed loop of vertices kept exactly
on x = 0. The triangles are oriented outward (their vertex order gives the normal out
of the bud by the right-hand rule); the region is closed by the flat disc the rim bounds
in the wall, so that |Ω| is the volume under Γ1.

The slip wall is a mirror (v_x = 0, no shear, SPEC (10)–(11)): the bud and its mirror
image are one closed body. The vertex normals of the rim are taken as that closed body's,
which lie in the wall plane (the mirrored faces cancel the x-component), so a rim that
moves along its normals stays on the wall and Γ1 meets the wall at a right angle,
the 3D form of (13).

Constructors: :meth:`Surface.hemisphere` (an octahedron's four faces in x ≥ 0, each cut
into level² triangles and projected onto the sphere) and :func:`revolve` (the surface of
revolution of the meridian outline A0 … AM of ``shape.symmetry = "axisymmetric"``).
numpy and scipy only.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np

from ..errors import BoundaryError, ParameterError
from .boundary import mirror_gap, mirrored

__all__ = ["Surface", "revolve", "triangle_intersections"]

#: Relative tolerance (of the surface's size) for "on the wall".
_WALL_TOL = 1e-12
#: The smallest triangle quality (:meth:`Surface.quality`, 1 for an equilateral one) that
#: validation accepts: below it a triangle is degenerate (a smallest angle of about 0.5°).
MIN_QUALITY = 1e-2


def _edges_of(triangles: np.ndarray) -> np.ndarray:
    """The directed edges (a, b) of the triangles, shape (3T, 2), in the triangles' order."""
    T = triangles
    return np.concatenate([T[:, [0, 1]], T[:, [1, 2]], T[:, [2, 0]]])


def _segment_hits(P0, P1, A, B, C, eps=1e-12) -> np.ndarray:
    """Whether segments P0→P1 cross triangles ABC (row by row; Möller–Trumbore), shape (k,)."""
    d = P1 - P0
    e1, e2 = B - A, C - A
    pv = np.cross(d, e2)
    det = np.einsum("ij,ij->i", e1, pv)
    ok = np.abs(det) > eps * np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1) * np.linalg.norm(d, axis=1)
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    tv = P0 - A
    u = np.einsum("ij,ij->i", tv, pv) * inv
    qv = np.cross(tv, e1)
    v = np.einsum("ij,ij->i", d, qv) * inv
    s = np.einsum("ij,ij->i", e2, qv) * inv
    return ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (s >= 0) & (s <= 1)


def triangle_intersections(vertices: np.ndarray, triangles: np.ndarray, limit: int = 10) -> list[tuple[int, int]]:
    """Pairs of triangles that share no vertex yet cross (an edge of one through the other).

    A cheap test: candidate pairs are the triangles whose centroids are closer than twice
    the longest edge (a KD-tree), each tested edge by edge (Möller–Trumbore). It finds a
    surface folding through itself or two parts touching; it does not see two triangles
    that overlap while coplanar.

    Parameters
    ----------
    vertices : ndarray, shape (N, 3)
    triangles : ndarray of int, shape (T, 3)
    limit : int
        Stop after this many pairs.

    Returns
    -------
    list of (int, int)
        Index pairs of crossing triangles (empty for an embedded surface).
    """
    from scipy.spatial import cKDTree

    X, T = np.asarray(vertices, dtype=float), np.asarray(triangles)
    P = X[T]
    centroid = P.mean(axis=1)
    edge = np.linalg.norm(P - np.roll(P, -1, axis=1), axis=2).max()
    pairs = cKDTree(centroid).query_pairs(r=2 * edge, output_type="ndarray")
    if len(pairs) == 0:
        return []
    i, j = pairs[:, 0], pairs[:, 1]
    shared = (T[i][:, :, None] == T[j][:, None, :]).any(axis=(1, 2))
    i, j = i[~shared], j[~shared]
    hit = np.zeros(len(i), dtype=bool)
    for a, b in ((i, j), (j, i)):
        for k in range(3):
            hit |= _segment_hits(P[a, k], P[a, (k + 1) % 3], P[b, 0], P[b, 1], P[b, 2])
    return [(int(p), int(q)) for p, q in zip(i[hit][:limit], j[hit][:limit], strict=True)]


class Surface:
    """The skin Γ1 of a bud in 3D (see the module docstring); immutable.

    Parameters
    ----------
    vertices : array_like, shape (N, 3)
    triangles : array_like of int, shape (T, 3)
        Oriented outward.
    validate : bool
        Check the surface (:meth:`validate`); default True.

    Attributes
    ----------
    rim : ndarray of int, shape (K,)
        The vertices of the boundary loop, in order around it (found from the triangles).

    Raises
    ------
    BoundaryError
        If `validate` and the surface is not a valid Γ1 (the message names the problem).
    """

    def __init__(self, vertices, triangles, validate: bool = True):
        X = np.array(vertices, dtype=float)
        T = np.array(triangles)
        if X.ndim != 2 or X.shape[1] != 3 or len(X) < 3:
            raise BoundaryError(f"a surface needs vertices of shape (N, 3), N >= 3, got {X.shape}")
        if T.ndim != 2 or T.shape[1] != 3 or len(T) == 0 or not np.issubdtype(T.dtype, np.integer):
            raise BoundaryError(f"a surface needs integer triangles of shape (T, 3), got {T.shape} {T.dtype}")
        if T.min() < 0 or T.max() >= len(X):
            raise BoundaryError(f"a triangle names a vertex outside 0..{len(X) - 1}")
        X.setflags(write=False)
        T = T.astype(np.int64)
        T.setflags(write=False)
        self.vertices = X
        self.triangles = T
        if validate:
            self.validate()

    # -- constructors ------------------------------------------------------------------
    @classmethod
    def hemisphere(cls, R: float = 1.0, level: int = 4) -> Surface:
        """The hemisphere x ≥ 0, |X| = R: four octahedron faces cut into level² triangles each, on the sphere.

        The rim (4·level vertices) lies on the great circle x = 0 exactly; the triangles'
        edges are about πR/(2·level) and their quality (:meth:`quality`) is at least 0.6.

        Parameters
        ----------
        R : float
            Radius, > 0.
        level : int
            Subdivisions of each octahedron edge, ≥ 1 (T = 4 level² triangles).
        """
        if not np.isfinite(R) or R <= 0:
            raise ParameterError(f"the hemisphere's radius must be positive, got {R!r}")
        n = int(level)
        if n < 1 or n != level:
            raise ParameterError(f"the hemisphere's level must be an integer >= 1, got {level!r}")
        e = np.eye(3)
        index: dict = {}
        tris = []

        def vertex(p):
            key = tuple(np.round(p * n).astype(int))  # the subdivision's integer lattice: no duplicates
            return index.setdefault(key, len(index))

        for a, b, c in ((e[0], e[1], e[2]), (e[0], e[2], -e[1]), (e[0], -e[1], -e[2]), (e[0], -e[2], e[1])):
            g = {(i, j): vertex(a + (b - a) * i / n + (c - a) * j / n) for i in range(n + 1) for j in range(n + 1 - i)}
            for i in range(n):
                for j in range(n - i):
                    tris.append((g[i, j], g[i + 1, j], g[i, j + 1]))
                    if j < n - i - 1:
                        tris.append((g[i + 1, j], g[i + 1, j + 1], g[i, j + 1]))
        X = np.zeros((len(index), 3))
        for key, k in index.items():
            X[k] = np.array(key, dtype=float) / n
        X = R * X / np.linalg.norm(X, axis=1)[:, None]
        X[np.abs(X[:, 0]) < 1e-14 * R, 0] = 0.0
        return cls(X, np.array(tris))

    # -- topology ----------------------------------------------------------------------
    @cached_property
    def _topology(self):
        """(rim loop, undirected edges, reason or None): the manifold and orientation check's findings."""
        T = self.triangles
        directed = _edges_of(T)
        key = np.sort(directed, axis=1)
        edges, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
        inverse = inverse.ravel()
        if counts.max() > 2:
            e = edges[np.argmax(counts)]
            return None, edges, f"the edge ({e[0]}, {e[1]}) belongs to {counts.max()} triangles (not a surface)"
        # An inner edge is walked once each way by two consistently oriented triangles.
        inner = counts[inverse] == 2
        forward = directed[:, 0] < directed[:, 1]
        fw = np.bincount(inverse[inner & forward], minlength=len(edges))
        bad = np.flatnonzero((counts == 2) & (fw != 1))
        if len(bad):
            e = edges[bad[0]]
            return None, edges, (f"the two triangles at the edge ({e[0]}, {e[1]}) are oriented against each other "
                                 "(the triangles must all be oriented outward)")
        border = directed[counts[inverse] == 1]
        if len(border) == 0:
            return None, edges, "the surface has no rim (it is closed): Γ1 must end on the wall x = 0"
        nxt = dict(zip(border[:, 0].tolist(), border[:, 1].tolist(), strict=True))
        if len(nxt) != len(border):
            return None, edges, "the rim passes a vertex twice (the surface is pinched at the rim)"
        start = int(border[0, 0])
        loop = [start]
        while True:
            k = nxt[loop[-1]]
            if k == start:
                break
            loop.append(k)
            if len(loop) > len(border):
                break
        if len(loop) != len(border):
            return None, edges, (f"the surface's boundary is {len(border)} edges in more than one loop (the rim of "
                                 f"Γ1 must be one closed loop; the loop through vertex {start} has {len(loop)})")
        return np.array(loop), edges, None

    @property
    def rim(self) -> np.ndarray:
        """The rim's vertices in order around the loop, shape (K,)."""
        loop, _, reason = self._topology
        if reason:
            raise BoundaryError(reason)
        return loop

    @property
    def edges(self) -> np.ndarray:
        """The undirected edges (a < b), shape (E, 2)."""
        return self._topology[1]

    @cached_property
    def interior(self) -> np.ndarray:
        """Whether each vertex is off the rim, shape (N,)."""
        inner = np.ones(len(self.vertices), dtype=bool)
        inner[self.rim] = False
        return inner

    # -- geometry ----------------------------------------------------------------------
    @cached_property
    def _cross(self) -> np.ndarray:
        P = self.vertices[self.triangles]
        return np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0])

    @property
    def triangle_areas(self) -> np.ndarray:
        """The triangles' areas, shape (T,)."""
        return 0.5 * np.linalg.norm(self._cross, axis=1)

    @property
    def triangle_normals(self) -> np.ndarray:
        """The triangles' unit outward normals, shape (T, 3) (NaN rows for degenerate triangles)."""
        with np.errstate(invalid="ignore", divide="ignore"):
            return self._cross / np.linalg.norm(self._cross, axis=1)[:, None]

    @property
    def area(self) -> float:
        """|Γ1|."""
        return float(self.triangle_areas.sum())

    @property
    def volume(self) -> float:
        """|Ω|: the volume under Γ1, closed by the wall disc.

        (1/3)∮ X·ν over the closed surface; the disc adds nothing (X·ν = −x = 0 on the
        wall), so |Ω| = Σ det(A, B, C)/6 over Γ1's triangles.
        """
        P = self.vertices[self.triangles]
        return float(np.einsum("ij,ij->i", P[:, 0], np.cross(P[:, 1], P[:, 2])).sum() / 6)

    @cached_property
    def vertex_normals(self) -> np.ndarray:
        """Unit outward normals at the vertices, angle-weighted, shape (N, 3).

        The weight of a triangle at a vertex is its angle there (Thürmer & Wüthrich):
        independent of how the neighbourhood is cut into triangles. At the rim the
        normals are those of the bud closed by its mirror image in the wall (the module
        docstring): their x-component is dropped.
        """
        X, T = self.vertices, self.triangles
        n = self.triangle_normals
        N = np.zeros_like(X)
        P = X[T]
        for k in range(3):
            a = P[:, (k + 1) % 3] - P[:, k]
            b = P[:, (k + 2) % 3] - P[:, k]
            cos = np.einsum("ij,ij->i", a, b) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1))
            angle = np.arccos(np.clip(cos, -1.0, 1.0))
            np.add.at(N, T[:, k], angle[:, None] * n)
        N[self.rim, 0] = 0.0
        with np.errstate(invalid="ignore", divide="ignore"):
            return N / np.linalg.norm(N, axis=1)[:, None]

    @cached_property
    def vertex_areas(self) -> np.ndarray:
        """A third of the area of the triangles at each vertex (the lumped mass), shape (N,)."""
        A = np.zeros(len(self.vertices))
        for k in range(3):
            np.add.at(A, self.triangles[:, k], self.triangle_areas / 3)
        return A

    @property
    def edge_lengths(self) -> np.ndarray:
        """The lengths of the undirected edges, shape (E,)."""
        e = self.edges
        return np.linalg.norm(self.vertices[e[:, 1]] - self.vertices[e[:, 0]], axis=1)

    @property
    def h(self) -> float:
        """The mean edge length, the surface's mesh size."""
        return float(self.edge_lengths.mean())

    def quality(self) -> np.ndarray:
        """Each triangle's quality 4√3 A / (a² + b² + c²), shape (T,): 1 equilateral, 0 degenerate."""
        P = self.vertices[self.triangles]
        sq = (np.linalg.norm(P - np.roll(P, -1, axis=1), axis=2) ** 2).sum(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            return 4 * np.sqrt(3) * self.triangle_areas / sq

    @property
    def scale(self) -> float:
        """The largest |coordinate| (a length for the tolerances)."""
        return max(float(np.abs(self.vertices).max()), 1e-300)

    # -- validation --------------------------------------------------------------------
    def problem(self) -> str | None:
        """Why this is not a valid Γ1, or None (see :meth:`validate`)."""
        X, T = self.vertices, self.triangles
        if not np.all(np.isfinite(X)):
            k = int(np.flatnonzero(~np.isfinite(X).all(axis=1))[0])
            return f"vertex {k} is not finite ({X[k].tolist()})"
        unused = np.setdiff1d(np.arange(len(X)), T.ravel())
        if len(unused):
            return f"vertex {int(unused[0])} belongs to no triangle"
        if np.any((T[:, 0] == T[:, 1]) | (T[:, 1] == T[:, 2]) | (T[:, 0] == T[:, 2])):
            k = int(np.flatnonzero((T[:, 0] == T[:, 1]) | (T[:, 1] == T[:, 2]) | (T[:, 0] == T[:, 2]))[0])
            return f"triangle {k} repeats a vertex ({T[k].tolist()})"
        q = self.quality()
        if not np.all(q >= MIN_QUALITY):
            k = int(np.nanargmin(np.where(np.isfinite(q), q, -1.0)))
            return (f"triangle {k} is degenerate (quality {q[k]:.3g} < {MIN_QUALITY:g}; vertices "
                    f"{T[k].tolist()})")
        _, _, reason = self._topology
        if reason:
            return reason
        tol = _WALL_TOL * self.scale
        off = np.abs(X[self.rim, 0]) > tol
        if off.any():
            k = int(self.rim[np.argmax(np.abs(X[self.rim, 0]))])
            return f"the rim is off the wall x = 0: vertex {k} has x = {X[k, 0]:.3g}"
        behind = self.interior & (X[:, 0] <= tol)
        if behind.any():
            k = int(np.flatnonzero(behind)[np.argmin(X[behind, 0])])
            return f"vertex {k} off the rim is on or behind the wall (x = {X[k, 0]:.3g}; the bud lies in x > 0)"
        if self.volume <= 0:
            return (f"the enclosed volume is {self.volume:.3g} <= 0: the triangles are oriented inward "
                    "(they must be oriented outward)")
        n = self.triangle_normals
        vn = self.vertex_normals
        turned = np.einsum("tij,tj->ti", vn[T], n).min(axis=1)
        if turned.min() < 0:
            k = int(np.argmin(turned))
            return (f"triangle {k} is inverted: its normal points against the surface's at vertex "
                    f"{int(T[k][np.argmin(vn[T[k]] @ n[k])])} (cos = {turned[k]:.3g})")
        hits = triangle_intersections(X, T, limit=1)
        if hits:
            i, j = hits[0]
            return f"the surface intersects itself: triangles {i} and {j} cross"
        return None

    def validate(self) -> None:
        """Raise BoundaryError naming the first problem found: non-finite, unused or repeated vertices,
        degenerate triangles, a non-manifold or inconsistently oriented surface, a rim that is not one
        closed loop or is off the wall, vertices on or behind the wall, inward orientation, an inverted
        triangle, a self-intersection (:func:`triangle_intersections`)."""
        reason = self.problem()
        if reason:
            raise BoundaryError(reason)

    # -- new surfaces ------------------------------------------------------------------
    def moved(self, D: np.ndarray, validate: bool = True) -> Surface:
        """The surface with its vertices moved by `D` (shape (N, 3)); the rim moves in the wall plane only.

        The x-component of the rim's displacement is dropped: the rim stays exactly on
        x = 0 (the 3D form of A0, AM kept on the axis, SPEC §3).
        """
        D = np.array(D, dtype=float)
        if D.shape != self.vertices.shape:
            raise ParameterError(f"a displacement of shape {self.vertices.shape} is needed, got {D.shape}")
        D[self.rim, 0] = 0.0
        X = self.vertices + D
        X[self.rim, 0] = 0.0
        return Surface(X, self.triangles, validate=validate)

    def with_vertices(self, X: np.ndarray, validate: bool = True) -> Surface:
        """The same triangles on new vertex positions `X` (shape (N, 3)); the rim put on x = 0."""
        X = np.array(X, dtype=float)
        X[self.rim, 0] = 0.0
        return Surface(X, self.triangles, validate=validate)

    def refined(self, max_edge: float) -> Surface:
        """The surface with every edge longer than `max_edge` split at its middle (point management).

        The new vertex is the midpoint of the cubic Hermite curve between the edge's ends
        and their vertex normals, (a + b)/2 + (−((b − a)·n_a) n_a + ((b − a)·n_b) n_b)/8 (a
        circle's sagitta to leading order), so the skin keeps its shape to third order; a
        rim edge's stays on the wall (the rim's normals lie in it). A triangle with one,
        two or three split edges becomes two, three (its quadrilateral cut along the shorter
        diagonal) or four triangles, oriented as it was. Itself where no edge is so long.
        """
        X, T, nrm = self.vertices, self.triangles, self.vertex_normals
        E = self.edges
        L = np.linalg.norm(X[E[:, 1]] - X[E[:, 0]], axis=1)
        long = np.flatnonzero(L > max_edge)
        if not len(long):
            return self
        a, b = X[E[long, 0]], X[E[long, 1]]
        na, nb = nrm[E[long, 0]], nrm[E[long, 1]]
        ch = b - a
        mid = 0.5 * (a + b) + (-np.einsum("ij,ij->i", ch, na)[:, None] * na
                               + np.einsum("ij,ij->i", ch, nb)[:, None] * nb) / 8
        new_of = {tuple(e): len(X) + k for k, e in enumerate(E[long].tolist())}
        V = np.vstack([X, mid])

        def m(i, j):
            return new_of.get((i, j) if i < j else (j, i))

        out = []
        for t in T.tolist():
            marks = [m(t[k], t[(k + 1) % 3]) for k in range(3)]
            n = sum(x is not None for x in marks)
            if n == 0:
                out.append(t)
                continue
            # Rotate so that the first edge (t0, t1) is split, and with two, the third (t2, t0) is not.
            for r in range(3):
                tt = t[r:] + t[:r]
                mm = marks[r:] + marks[:r]
                if mm[0] is not None and (n != 2 or mm[2] is None):
                    break
            p, q, s = tt
            if n == 1:
                out += [[p, mm[0], s], [mm[0], q, s]]
            elif n == 2:
                out.append([mm[0], q, mm[1]])
                if np.linalg.norm(V[p] - V[mm[1]]) <= np.linalg.norm(V[mm[0]] - V[s]):
                    out += [[p, mm[0], mm[1]], [p, mm[1], s]]
                else:
                    out += [[p, mm[0], s], [mm[0], mm[1], s]]
            else:
                out += [[p, mm[0], mm[2]], [mm[0], q, mm[1]], [mm[2], mm[1], s], [mm[0], mm[1], mm[2]]]
        on_wall = np.array([*self.rim.tolist(), *(v for k, v in new_of.items() if k in self._rim_edges)], dtype=int)
        V[on_wall, 0] = 0.0
        return Surface(V, np.array(out, dtype=np.int64))

    @cached_property
    def _rim_edges(self) -> set:
        """The rim's edges as (a, b) pairs with a < b."""
        r = self.rim
        return {(min(i, j), max(i, j)) for i, j in zip(r.tolist(), np.roll(r, -1).tolist(), strict=True)}

    def smoothed(self, iterations: int = 3, relax: float = 0.5) -> Surface:
        """Tangential area-equalising relaxation: the triangles made rounder, the shape kept to second order.

        Each vertex off the rim moves towards the area-weighted centroid of the
        triangles around it, the move projected onto its tangent plane (the normal part
        dropped, so the shape changes only by the curvature times the move squared);
        each rim vertex moves towards the midpoint of its two rim neighbours along the
        rim's tangent (in the wall plane). Without it the vertices, which move along the
        normal only (27), crowd where the bud stretches least and the triangles shear
        as the bud elongates.

        Parameters
        ----------
        iterations : int
            Relaxation sweeps (Jacobi).
        relax : float
            The fraction of the move to the target taken each sweep, in (0, 1].
        """
        if not 0 < relax <= 1:
            raise ParameterError(f"relax must be in (0, 1], got {relax!r}")
        X = np.array(self.vertices)
        T = self.triangles
        rim = self.rim
        prev, nxt = np.roll(rim, 1), np.roll(rim, -1)
        inner = self.interior
        for _ in range(int(iterations)):
            s = Surface(X, T, validate=False)
            A = s.triangle_areas
            c = X[T].mean(axis=1)
            W = np.zeros(len(X))
            C = np.zeros_like(X)
            for k in range(3):
                np.add.at(W, T[:, k], A)
                np.add.at(C, T[:, k], A[:, None] * c)
            D = C / W[:, None] - X
            n = s.vertex_normals
            D -= np.einsum("ij,ij->i", D, n)[:, None] * n
            t = X[nxt] - X[prev]
            t /= np.linalg.norm(t, axis=1)[:, None]
            d = 0.5 * (X[nxt] + X[prev]) - X[rim]
            D[rim] = np.einsum("ij,ij->i", d, t)[:, None] * t
            D[rim, 0] = 0.0
            X[inner] += relax * D[inner]
            X[rim] += relax * D[rim]
        X[rim, 0] = 0.0
        return Surface(X, T, validate=False)

    def roughness(self) -> tuple[float, int]:
        """The grid-scale roughness of the skin and the vertex where it is largest.

        e_i = (mean of X_i's neighbours − X_i)·ν_i / h_i, h_i the mean length of its edges, is
        the turning at X_i (about κ h / 4 on a smooth surface); its part that its neighbours
        do not share, |e_i − mean_j e_j| over the interior vertices, cancels a smooth
        curvature and keeps a wave from vertex to vertex (radians per edge, as the planar
        saw-tooth of ``ngslimb.simulation.guards.saw_tooth``).
        """
        import scipy.sparse as sps

        X, E = self.vertices, self.edges
        n = len(X)
        A = sps.coo_matrix((np.ones(2 * len(E)), (np.r_[E[:, 0], E[:, 1]], np.r_[E[:, 1], E[:, 0]])),
                           shape=(n, n)).tocsr()
        deg = np.asarray(A.sum(axis=1)).ravel()
        L = np.linalg.norm(X[E[:, 0]] - X[E[:, 1]], axis=1)
        h = np.bincount(E[:, 0], L, n) + np.bincount(E[:, 1], L, n)
        h = h / np.maximum(deg, 1)
        e = np.einsum("ij,ij->i", A @ X / deg[:, None] - X, self.vertex_normals) / h
        inner = self.interior
        r = np.zeros(n)
        r[inner] = np.abs(e[inner] - (A @ e)[inner] / deg[inner])
        k = int(np.argmax(r))
        return float(r[k]), k

    def section(self, axis: int = 2, value: float = 0.0) -> np.ndarray:
        """The surface cut by the plane X[axis] = value: the segments, shape (k, 2, 3).

        The meridian section of a bud is ``section(2)`` (the plane z = 0).
        """
        P = self.vertices[self.triangles]
        d = P[:, :, axis] - value
        segments = []
        # A vertex on the plane counts as above it, so that a plane through vertices (the
        # hemisphere's z = 0) is cut once, along the edges of the triangles below it.
        for t in np.flatnonzero((d.min(axis=1) < 0) & (d.max(axis=1) >= 0)):
            pts = []
            for k in range(3):
                a, b = d[t, k], d[t, (k + 1) % 3]
                if (a < 0) != (b < 0):
                    s = a / (a - b)
                    pts.append(P[t, k] + s * (P[t, (k + 1) % 3] - P[t, k]))
            if len(pts) == 2:
                segments.append(pts)
        return np.array(segments).reshape(-1, 2, 3)

    def __repr__(self) -> str:
        return (f"<Surface: {len(self.vertices)} vertices, {len(self.triangles)} triangles, rim {len(self.rim)}, "
                f"volume {self.volume:.6g}>")


def _ring_count(rho: float, rho_rim: float, n: int) -> int:
    """Points on the ring of radius `rho` when the rim (radius `rho_rim`) has `n`: spacing like the rim's."""
    return max(6, int(round(n * rho / rho_rim)))


def revolve(points_2d, n: int | None = None) -> Surface:
    """The surface of revolution about the x axis of a symmetric meridian outline.

    The outline is ngslimb's axisymmetric one (``shape.symmetry = "axisymmetric"``): the
    points A0 … AM from (0, −r) round the tip A_{M/2} on the axis y = 0 to (0, r), A_{M−i}
    the mirror image of A_i. The half A_{M/2} … A_M is the meridian (x, ρ); each of its
    points but the tip becomes a ring of vertices (x, ρ cos φ, ρ sin φ), the last ring the
    rim on the wall. Neighbouring rings are joined by a strip of triangles that follows
    the angles of both (a zipper), the tip by a fan.

    Parameters
    ----------
    points_2d : array_like, shape (M + 1, 2), or a Boundary
        The outline (M even, ≥ 2).
    n : int, optional
        Vertices on the rim (≥ 6). The other rings get n ρ/ρ_rim (at least 6), so the
        azimuthal spacing is the rim's everywhere. Default: the azimuthal spacing equal
        to the meridian's mean chord (near-equilateral triangles).

    Raises
    ------
    BoundaryError
        If the outline is not symmetric, has an odd M, its ends are off the wall, its tip
        off the axis, or the surface is not valid.
    """
    P = np.array(getattr(points_2d, "points", points_2d), dtype=float)
    if P.ndim != 2 or P.shape[1] != 2 or len(P) < 3:
        raise BoundaryError(f"an outline of shape (M + 1, 2), M >= 2, is needed, got {P.shape}")
    if not np.all(np.isfinite(P)):
        raise BoundaryError("the outline has a point that is not finite")
    M = len(P) - 1
    if M % 2:
        raise BoundaryError(f"an outline of revolution needs an even M (the tip A_M/2 on the axis), got M = {M}")
    scale = float(np.abs(P).max())
    gap = mirror_gap(P)[0]
    if gap > 1e-9 * scale:
        raise BoundaryError(f"the outline is not symmetric about the axis y = 0 (off by {gap:.3g})")
    if abs(P[0, 0]) > 1e-9 * scale or abs(P[-1, 0]) > 1e-9 * scale:
        raise BoundaryError("the outline's ends A0, AM must lie on the wall x = 0")
    U = mirrored(P)[M // 2:]  # the meridian, exactly symmetric
    U[-1, 0] = 0.0
    if np.any(U[1:, 1] <= 0):
        raise BoundaryError("the meridian A_M/2 … A_M must stay above the axis (ρ = y > 0) after its tip")
    rho_rim = U[-1, 1]
    if n is None:
        chord = np.linalg.norm(np.diff(U, axis=0), axis=1).mean()
        n = max(6, int(round(2 * np.pi * rho_rim / chord)))
    n = int(n)
    if n < 6:
        raise ParameterError(f"a surface of revolution needs n >= 6 vertices on the rim, got {n}")
    X = [np.array([U[0, 0], 0.0, 0.0])]
    rings = []
    for i in range(1, len(U)):
        m = n if i == len(U) - 1 else _ring_count(U[i, 1], rho_rim, n)
        phi = 2 * np.pi * np.arange(m) / m
        start = len(X)
        X.extend(np.c_[np.full(m, U[i, 0]), U[i, 1] * np.cos(phi), U[i, 1] * np.sin(phi)])
        rings.append((start + np.arange(m), phi))
    tris = []
    ids, _ = rings[0]
    tris += [(0, int(ids[(k + 1) % len(ids)]), int(ids[k])) for k in range(len(ids))]
    for (a, pa), (b, pb) in zip(rings[:-1], rings[1:], strict=True):
        pa, pb = np.r_[pa, 2 * np.pi], np.r_[pb, 2 * np.pi]
        i = j = 0
        na, nb = len(a), len(b)
        while i < na or j < nb:
            if i < na and (j == nb or pa[i + 1] <= pb[j + 1]):
                tris.append((int(a[i]), int(a[(i + 1) % na]), int(b[j % nb])))
                i += 1
            else:
                tris.append((int(a[i % na]), int(b[(j + 1) % nb]), int(b[j % nb])))
                j += 1
    X = np.array(X)
    X[rings[-1][0], 0] = 0.0
    T = np.array(tris)
    if Surface(X, T, validate=False).volume < 0:  # walked the meridian the other way round
        T = T[:, ::-1]
    return Surface(X, T)
