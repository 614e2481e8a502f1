"""Mesh Ω_h from the tracked points alone: a Netgen spline geometry, a new mesh every step.

This is the only module that talks to ``netgen.geom2d``. The geometry has one
``line`` per chord of Γ1 (boundary name ``"gamma1"``) and `n_axis` equal lines on
the axis (``"gamma2"``). By default the mesh size follows the boundary spacing, so
Netgen keeps exactly one mesh edge per chord; a smaller `maxh` makes Netgen split
chords, and :class:`MeshedDomain` then records every inserted vertex with its chord
and position, so that boundary data stay right there (SPEC §3).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np

from .boundary import Boundary
from .errors import MeshingError, ParameterError

__all__ = ["MeshedDomain", "mesh_domain"]

log = logging.getLogger(__name__)

#: Seconds a single mesh generation may take before it is stopped (Netgen's own
#: terminate flag, set from a timer thread: Netgen releases the GIL while meshing).
TIME_LIMIT = 20.0
#: Triangles with a smallest angle below this (degrees) are reported as degenerate.
MIN_ANGLE = 0.5
#: Largest number of triangles an automatic or user mesh size may ask for.
MAX_TRIANGLES = 2_000_000

# Netgen rounds a segment's length over the local mesh size to a number of pieces:
# measured, a chord stays whole up to 1.45 × maxh and splits from 1.5 × maxh on.
# The automatic size keeps every chord below 1.4 × maxh.
_WHOLE = 1.4


@dataclass(frozen=True, eq=False)
class MeshedDomain:
    """A mesh of Ω_h and how its vertices relate to the tracked points.

    Attributes
    ----------
    mesh : ngsolve.Mesh
        The triangulation, boundaries ``"gamma1"`` and ``"gamma2"``.
    boundary : Boundary
        The points it was built from.
    vertex_of : ndarray of int, shape (M + 1,)
        Mesh vertex number of A_i.
    inserted : ndarray of int, shape (k,)
        Mesh vertices on Γ1 that Netgen added inside chords (empty by default).
    inserted_chord : ndarray of int, shape (k,)
        Chord i (between A_i and A_{i+1}) that each inserted vertex lies on.
    inserted_s : ndarray of float, shape (k,)
        Position s ∈ (0, 1) of each inserted vertex along its chord.
    element_chord : ndarray of int, shape (number of boundary elements,)
        Chord i of Γ1 that each boundary element (NGSolve's BND numbering) lies
        on; −1 on Γ2.
    geometry_order : int
        1 for the polygon (the paper's Ω_h); k ≥ 2 if Γ1 is curved (one rational
        quadratic per chord, elements of order k along it).
    curved_chords : ndarray of bool, shape (M,)
        Which chords are curved (all False for the polygon; a chord at an
        inflection point stays straight, see `mesh_domain`).
    deformation : ngsolve.GridFunction or None
        The mesh deformation that puts Γ1 onto the boundary representation
        (set on the mesh; None if there is none).
    coordinates : ndarray, shape (nv, 2), or None
        Vertex positions of this state when the mesh is moved rather than rebuilt
        (``ngslimb.moving``); None: Netgen's own coordinates.
    """

    mesh: object
    boundary: Boundary
    vertex_of: np.ndarray
    inserted: np.ndarray
    inserted_chord: np.ndarray
    inserted_s: np.ndarray
    element_chord: np.ndarray = None
    geometry_order: int = 1
    curved_chords: np.ndarray = None
    deformation: object = None
    coordinates: np.ndarray = None

    def vertex_coordinates(self) -> np.ndarray:
        """Vertex positions of this state, shape (nv, 2)."""
        if self.coordinates is not None:
            return self.coordinates
        return np.array(self.mesh.ngmesh.Coordinates(), dtype=float)[:, :2]

    @property
    def curved(self) -> bool:
        """True if the mesh follows a curved Γ1."""
        return self.geometry_order > 1

    @property
    def nv(self) -> int:
        """Number of mesh vertices."""
        return self.mesh.nv

    @property
    def ntri(self) -> int:
        """Number of triangles."""
        return self.mesh.ne

    def chord_interpolant(self, values: np.ndarray) -> np.ndarray:
        """Vertex values on Γ1 of the function linear on each chord with values[i] at A_i.

        Parameters
        ----------
        values : ndarray, shape (M + 1,) or (M + 1, d)

        Returns
        -------
        ndarray, shape (nv,) or (nv, d)
            Zero away from Γ1; at A_i the given value; at an inserted vertex the
            linear interpolant along its chord (the P1-on-chords function of SPEC §3).
        """
        values = np.asarray(values, dtype=float)
        out = np.zeros((self.nv,) + values.shape[1:])
        out[self.vertex_of] = values
        if len(self.inserted):
            i, s = self.inserted_chord, self.inserted_s
            if values.ndim > 1:
                s = s[:, None]
            out[self.inserted] = (1 - s) * values[i] + s * values[i + 1]
        return out


def _axis_points(b: Boundary, n_axis: int) -> np.ndarray:
    """Interior points of Γ2, from the top end down, shape (n_axis − 1, 2)."""
    yb, yt = b.points[0, 1], b.points[-1, 1]
    y = yt + (yb - yt) * np.arange(1, n_axis) / n_axis
    return np.c_[np.zeros_like(y), y]


def control_points(points: np.ndarray, tangent: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Control points of one rational quadratic per chord, from the tangents at its ends.

    The control point C_i of chord A_i A_{i+1} is where the tangent lines at A_i and
    A_{i+1} meet; Netgen's ``spline3`` through A_i, C_i, A_{i+1} is then tangent to
    the boundary representation at both ends (exact for circular arcs).

    Parameters
    ----------
    points : ndarray, shape (M + 1, 2)
    tangent : ndarray, shape (M + 1, 2)
        Unit tangents at A0…AM, pointing from A0 towards AM.

    Returns
    -------
    C : ndarray, shape (M, 2)
    ok : ndarray of bool, shape (M,)
        False where the chord should stay straight: at an inflection (the tangent
        lines meet behind an end or not at all) or where C would lie so far out that
        the arc is badly shaped (a leg shorter than 5 % or longer than the chord).
    """
    A, B = points[:-1], points[1:]
    ta, tb = tangent[:-1], tangent[1:]
    d = B - A
    # A + α ta = B − β tb, solved by Cramer's rule.
    det = ta[:, 0] * tb[:, 1] - ta[:, 1] * tb[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        alpha = (d[:, 0] * tb[:, 1] - d[:, 1] * tb[:, 0]) / det
        beta = (ta[:, 0] * d[:, 1] - ta[:, 1] * d[:, 0]) / det
    L = np.linalg.norm(d, axis=1)
    ok = np.isfinite(alpha) & np.isfinite(beta)
    ok &= (alpha > 0.05 * L) & (beta > 0.05 * L) & (alpha < L) & (beta < L)
    C = A + np.where(ok, alpha, 0.5 * L)[:, None] * ta
    return C, ok


def mesh_domain(
    boundary: Boundary,
    n_axis: int = 20,
    maxh: float | None = None,
    grading: float = 0.3,
    timings: dict | None = None,
    curve=None,
    geometry_order: int = 1,
    fit: bool = True,
    time_limit: float | None = None,
    split_ok: bool = True,
) -> MeshedDomain:
    """Triangulate Ω_h bounded by the polygon Γ1 = A0…AM and the axis Γ2 (SPEC §3).

    Parameters
    ----------
    boundary : Boundary
        The tracked points; already validated (a self-intersecting polygon can make
        Netgen spin forever, so nothing reaches it unchecked).
    n_axis : int
        Number of equal edges on Γ2 (the paper uses 20).
    maxh : float or None
        Interior mesh size. None (default): the length of a Γ2 edge, |Γ2| / n_axis
        (with the paper's 20 edges this gives its meshes: 200 vertices for the
        semicircle), raised where needed so that no chord of Γ1 is split: the mesh
        size follows the boundary spacing and every chord stays one mesh edge. A
        smaller value refines the interior; Netgen then splits chords longer than
        about 1.5 `maxh`.
    grading : float
        Netgen's mesh grading (how fast the size may change), default 0.3.
    timings : dict, optional
        If given, seconds spent are added under "geometry" and "meshing".
    curve : Curve, optional
        The boundary representation (``ngslimb.curves``); needed for a curved Γ1.
    geometry_order : int
        1 (default): Γ1 is the polygon A0…AM (the paper's). k ≥ 2: each chord becomes
        a ``spline3`` segment tangent to the curve at its ends (see `control_points`),
        and the mesh is curved with elements of order k (``mesh.Curve(k)``).
    fit : bool
        For a curved Γ1: also deform the mesh (``SetDeformation``, order k) so that
        Γ1 follows `curve` itself rather than the rational quadratics, which only
        match its tangents at the A_i: the normal of a tangent-matched quadratic is
        O(h³) off, which caps the velocity error at O(h³) (measured), while the fitted
        geometry is as accurate as the curve (O(h^{k+1}) in position).
    time_limit : float, optional
        Seconds Netgen may take (default ``TIME_LIMIT``); then it is stopped and
        MeshingError raised.
    split_ok : bool
        Whether Netgen may split chords (default True: MINI ties the multiplier at
        inserted vertices). False (Taylor–Hood): with the automatic mesh size, a mesh
        that splits a chord is made again with a free grading, then a 1.5× larger
        size; MeshingError if every try splits.

    Raises
    ------
    MeshingError
        If Netgen fails, does not finish within `time_limit`, or returns a mesh
        with an inverted or degenerate triangle.
    ParameterError
        For a bad `n_axis`, `maxh`, or a mesh size that would make more than
        ``MAX_TRIANGLES`` triangles.

    Returns
    -------
    MeshedDomain
    """
    from netgen.geom2d import SplineGeometry
    import ngsolve as ng

    if isinstance(n_axis, bool) or not isinstance(n_axis, (int, np.integer)) or n_axis < 1:
        raise ParameterError(f"numerics.n_axis must be an integer >= 1, got {n_axis!r}")
    P = boundary.points
    M = boundary.M
    if maxh is None:
        h = max(boundary.axis_length / n_axis, boundary.chords.max() / _WHOLE)
    else:
        h = float(maxh)
        if not np.isfinite(h) or h <= 0:
            raise ParameterError(f"numerics.maxh must be positive, got {maxh!r}")
    check_mesh_size(boundary, h)

    if isinstance(geometry_order, bool) or not isinstance(geometry_order, (int, np.integer)) or geometry_order < 1:
        raise ParameterError(f"geometry order must be an integer >= 1, got {geometry_order!r}")
    curved = geometry_order > 1
    if curved:
        if curve is None:
            raise ParameterError("a curved boundary needs a boundary representation (curve)")
        C, bent = control_points(P, curve.tangent)
    else:
        bent = np.zeros(M, dtype=bool)

    t0 = time.perf_counter()

    def geometry(n_ax: int):
        geo = SplineGeometry()
        pts = np.vstack([P, _axis_points(boundary, n_ax)])
        ids = [geo.AppendPoint(float(x), float(y)) for x, y in pts]
        # Control points after all vertices, so that Netgen still numbers A0…AM first.
        ctrl = {i: geo.AppendPoint(float(C[i, 0]), float(C[i, 1])) for i in np.flatnonzero(bent)}
        for i in range(M):
            if bent[i]:
                geo.Append(["spline3", ids[i], ctrl[i], ids[i + 1]], bc="gamma1", leftdomain=1, rightdomain=0)
            else:
                geo.Append(["line", ids[i], ids[i + 1]], bc="gamma1", leftdomain=1, rightdomain=0)
        axis = [ids[M]] + ids[M + 1 :] + [ids[0]]
        for k in range(n_ax):
            geo.Append(["line", axis[k], axis[k + 1]], bc="gamma2", leftdomain=1, rightdomain=0)
        return geo

    geo = geometry(n_axis)
    t1 = time.perf_counter()
    # Curved chords: Netgen would refine by curvature (curvaturesafety) and split
    # chords; the mesh size here follows the tracked points instead.
    extra = {"curvaturesafety": 0.2} if curved else {}
    limit = TIME_LIMIT if time_limit is None else time_limit
    ngmesh = _generate(geo, limit, maxh=h, grading=grading, **extra)
    if not split_ok and maxh is None and _splits_chords(ngmesh, M):
        # Netgen split a chord (its grading from short Γ2 edges, or curvature): try a
        # freer grading, then a larger size, before giving up.
        # Last, Γ2 edges as long as the mean chord (short axis edges next to long
        # chords are what makes Netgen split them).
        n_match = max(1, min(n_axis, round(boundary.axis_length / boundary.chords.mean())))
        for h_try, n_try in ((h, n_axis), (1.5 * h, n_axis), (h, n_match)):
            if n_try != n_axis:
                geo = geometry(n_try)
            ngmesh = _generate(geo, limit, maxh=h_try, grading=1.0, curvaturesafety=0.01)
            if not _splits_chords(ngmesh, M):
                break
        else:
            raise MeshingError("Netgen splits chords of Γ1 even with a free grading; the element's multiplier "
                               "needs one mesh edge per chord (MINI handles split chords)")
    _check_triangles(ngmesh)
    mesh = ng.Mesh(ngmesh)
    if curved:
        mesh.Curve(int(geometry_order))
    domain = _meshed_domain(mesh, ngmesh, boundary, int(geometry_order), bent)
    if curved and fit:
        object.__setattr__(domain, "deformation", _fit_to_curve(domain, curve))
    if timings is not None:
        timings["geometry"] = timings.get("geometry", 0.0) + (t1 - t0)
        timings["meshing"] = timings.get("meshing", 0.0) + (time.perf_counter() - t1)
    return domain


def _splits_chords(ngmesh, M: int) -> bool:
    """Whether Netgen made more than one segment of any of the M chords of Γ1."""
    seg = ngmesh.Elements1D().NumPy()
    return int(np.count_nonzero(seg["index"] - 1 < M)) > M


def check_mesh_size(boundary: Boundary, maxh: float) -> None:
    """ParameterError if a mesh of size `maxh` would have more than ``MAX_TRIANGLES`` triangles."""
    # An equilateral triangle of side h has area √3 h²/4; Netgen's are close to that.
    estimate = boundary.area / (np.sqrt(3) / 4 * maxh * maxh)
    if estimate > MAX_TRIANGLES:
        raise ParameterError(
            f"numerics.maxh = {maxh:.3g} would make about {estimate:.2g} triangles (more than {MAX_TRIANGLES:.0e}): "
            "choose a larger mesh size"
        )


def _generate(geo, time_limit: float, **params):
    """geo.GenerateMesh(**params), stopped after `time_limit` seconds."""
    import threading

    from netgen.libngpy import _meshing

    timer = threading.Timer(time_limit, _meshing._SetTerminate, args=(True,))
    timer.daemon = True
    timer.start()
    try:
        ngmesh = geo.GenerateMesh(**params)
        error = None
    except Exception as exc:  # Netgen raises bare NgExceptions with its own text
        ngmesh, error = None, exc
    finally:
        timer.cancel()
    if _meshing._GetTerminate():
        _meshing._SetTerminate(False)  # or every later mesh would stop at once
        raise MeshingError(f"Netgen did not finish meshing within {time_limit:g} s and was stopped")
    if error is not None:
        raise MeshingError(f"Netgen failed to mesh the domain: {error}")
    return ngmesh


def _check_triangles(ngmesh) -> None:
    """MeshingError for no triangles, an inverted one, or one with a smallest angle < MIN_ANGLE."""
    tri = ngmesh.Elements2D().NumPy()["nodes"][:, :3].astype(np.int64) - 1
    if len(tri) == 0:
        raise MeshingError("Netgen returned a mesh without triangles")
    X = ngmesh.Coordinates()[:, :2]
    a, b, c = X[tri[:, 0]], X[tri[:, 1]], X[tri[:, 2]]
    area2 = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    e2 = np.stack([np.sum((b - c) ** 2, 1), np.sum((c - a) ** 2, 1), np.sum((a - b) ** 2, 1)])
    # sin of the smallest angle = 2·area / (product of the two longest edges)
    e2.sort(axis=0)
    sin_min = np.abs(area2) / np.sqrt(e2[1] * e2[2])
    bad = np.flatnonzero(sin_min < np.sin(np.radians(MIN_ANGLE)))
    # Netgen orients all triangles alike; a sign change means an inverted one.
    sign = np.sign(np.median(area2))
    flipped = np.flatnonzero(area2 * sign <= 0)
    if len(flipped) or len(bad):
        k = int(flipped[0] if len(flipped) else bad[0])
        x, y = (a[k] + b[k] + c[k]) / 3
        what = "an inverted" if len(flipped) else "a degenerate"
        raise MeshingError(
            f"the mesh has {what} triangle near ({x:.4g}, {y:.4g}) "
            f"(smallest angle {np.degrees(np.arcsin(min(sin_min[k], 1.0))):.2g}°)"
        )


def _meshed_domain(mesh, ngmesh, boundary: Boundary, geometry_order: int = 1, bent=None) -> MeshedDomain:
    P = boundary.points
    M = boundary.M
    coords = ngmesh.Coordinates()
    # Netgen numbers the geometry points first, in the order they were appended
    # (control points of curved chords are not mesh vertices).
    if len(coords) > M and np.array_equal(coords[: M + 1], P):
        vertex_of = np.arange(M + 1)
    else:  # never seen, but cheap to handle: match by position
        from scipy.spatial import cKDTree

        dist, vertex_of = cKDTree(coords).query(P)
        if dist.max() > 1e-12 * (1 + np.abs(P).max()):
            raise MeshingError("mesh vertices do not contain the boundary points A_i")
    seg = ngmesh.Elements1D().NumPy()
    chord = seg["index"] - 1  # segment number: the first M are the chords of Γ1
    on_g1 = chord < M
    # NGSolve numbers its boundary elements as Netgen's segments (checked in the tests).
    element_chord = np.where(on_g1, chord, -1)
    nodes = seg["nodes"][on_g1, :2] - 1
    known = np.zeros(len(coords), dtype=bool)
    known[vertex_of] = True
    ins_mask = ~known[nodes]
    inserted = nodes[ins_mask]
    inserted_chord = np.broadcast_to(chord[on_g1][:, None], nodes.shape)[ins_mask]
    inserted, first = np.unique(inserted, return_index=True)
    inserted_chord = inserted_chord[first]
    if len(inserted):
        a, b = P[inserted_chord], P[inserted_chord + 1]
        d = b - a
        s = np.einsum("ij,ij->i", coords[inserted] - a, d) / np.einsum("ij,ij->i", d, d)
        log.debug("Netgen split chords: %d vertices inserted on Γ1", len(inserted))
    else:
        s = np.zeros(0)
    if bent is None:
        bent = np.zeros(M, dtype=bool)
    return MeshedDomain(mesh, boundary, vertex_of, inserted, inserted_chord, s, element_chord, geometry_order, bent)


def _fit_to_curve(domain: MeshedDomain, curve):
    """Deform the curved mesh so that Γ1 follows `curve`: X ↦ X + (C(s(X)) − X) on Γ1.

    C(s) is the curve point that projects to s on the chord (a per-chord polynomial,
    ``boundary_cf``); the displacement is the order-k interpolant of C − X on Γ1 and
    zero at all other dofs (it lives in the boundary elements' neighbours only).
    """
    import ngsolve as ng

    from .boundary_cf import ChordData, chord_polynomials

    mesh = domain.mesh
    k = domain.geometry_order
    cx, cy = ChordData(domain).cfs(chord_polynomials(domain.boundary.points, curve, values=curve.point))
    D = ng.VectorH1(mesh, order=k)
    gf = ng.GridFunction(D)
    gf.Set(ng.CF((cx - ng.x, cy - ng.y)), definedon=mesh.Boundaries("gamma1"))
    mesh.SetDeformation(gf)
    return gf
