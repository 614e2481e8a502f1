"""Mesh Ω_h from the tracked points alone: a Netgen spline geometry, a new mesh every step.

This is the only module that talks to ``netgen.geom2d``. The geometry has one
segment per chord of Γ1 (boundary name ``"gamma1"``; a ``line``, or a ``spline3``
for a curved geometry, see ``ngslimb.mesh.curved``) and `n_axis` equal lines on the
axis (``"gamma2"``). By default the mesh size follows the boundary spacing, so
Netgen keeps exactly one mesh edge per chord; a smaller `maxh` makes Netgen split
chords, and :class:`MeshedDomain` then records every inserted vertex with its chord
and position, so that boundary data stay right there (SPEC §3).

:class:`MeshSettings` is the one description of how a run's meshes are made; both
meshers (a new mesh every step, and the moving mesh) take it. Triangle arrays and
their quality are computed here too (:func:`triangles`, :func:`triangle_quality`).
"""

from __future__ import annotations

import contextlib
import logging
import time
from dataclasses import dataclass, replace

import numpy as np

from ..curve.boundary import Boundary
from ..errors import MeshingError, ParameterError
from ..model.symmetry import symmetry_of
from .curved import Geometry, geometry_of, set_deformation

__all__ = ["MeshSettings", "MeshedDomain", "SPLITS", "SPLIT_CHILDREN", "mesh_domain", "check_mesh_size",
           "matched_n_axis", "triangles", "triangle_quality"]

log = logging.getLogger(__name__)

#: Seconds a single mesh generation may take before it is stopped (Netgen's own
#: terminate flag, set from a timer thread: Netgen releases the GIL while meshing).
TIME_LIMIT = 20.0
#: Triangles with a smallest angle below this (degrees) are reported as degenerate.
MIN_ANGLE = 0.5
#: Largest number of triangles an automatic or user mesh size may ask for.
MAX_TRIANGLES = 2_000_000

#: Refinements of Netgen's mesh an element may need (``Element.split``): "alfeld"
#: splits every triangle at its barycentre into three (Netgen keeps the vertex
#: numbers and the boundary segments, and appends the barycentres).
SPLITS = {"alfeld": lambda ngmesh: ngmesh.SplitAlfeld()}
#: Triangles each split makes of one of Netgen's (a local size measured on the split mesh is
#: √(this) times smaller than the size Netgen meshed at).
SPLIT_CHILDREN = {"alfeld": 3}

# Netgen rounds a segment's length over the local mesh size to a number of pieces:
# measured, a chord stays whole up to 1.45 × maxh and splits from 1.5 × maxh on.
# The automatic size keeps every chord below 1.4 × maxh.
_WHOLE = 1.4


def matched_n_axis(boundary: Boundary, at_least: int = 1, at_most: int | None = None) -> int:
    """Edges on Γ2 as long as the mean chord of Γ1: round(|Γ2| / mean chord), clipped.

    Short axis edges next to long chords make Netgen grade the mesh and split the
    chords near the ends; edges matched to the chords do not.
    """
    n = max(at_least, round(boundary.axis_length / boundary.chords.mean()))
    return n if at_most is None else min(n, at_most)


@dataclass(frozen=True)
class MeshSettings:
    """How the meshes of a run are made (both meshers use the same).

    Parameters
    ----------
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
    geometry_order : int
        1 (default): Γ1 is the polygon A0…AM (the paper's). k ≥ 2: curved elements of
        order k along Γ1 (``ngslimb.mesh.curved.Curved``).
    curve : str
        The boundary representation a curved Γ1 follows (a key of ``ngslimb.curve.curvature.CURVES``).
    fit : bool
        For a curved Γ1: deform it onto the representation (default True).
    whole_chords : bool
        With the automatic size, make a mesh that splits a chord again, with a free
        grading, then a 1.5× larger size, then Γ2 edges matched to the chords; if all
        of them split, the first mesh is kept (the element's multiplier is then tied
        on the split chords). Elements with a multiplier of degree ≥ 2 ask for it.
    time_limit : float or None
        Seconds one mesh generation may take (None: ``TIME_LIMIT``).
    split : str or None
        A refinement of every mesh (a key of :data:`SPLITS`, e.g. "alfeld" for
        Scott–Vogelius), after the checks of Netgen's mesh; None (default): none.
    symmetry : str
        The body the outline is a section of (``ngslimb.model.symmetry``): "planar"
        meshes Ω whole; "axisymmetric" its half y ≥ 0, with the axis as a third
        boundary ``"axis"``.
    passes : int
        Netgen's optimisation passes over a new 2D mesh (``optsteps2d``; 3, its own
        default, gives the paper's meshes). Fewer make meshing faster and the triangles
        less regular (measured: the paper's semicircle 18.7 → 13.1 ms per step with 1,
        the same exact end points; the paper's bud 61 → 49 s with 1, 0.003 from the
        3-pass result; with 0 the bud meets a degenerate triangle at t = 0.086).
    """

    n_axis: int = 20
    maxh: float | None = None
    grading: float = 0.3
    geometry_order: int = 1
    curve: str = "spline"
    fit: bool = True
    whole_chords: bool = False
    time_limit: float | None = None
    split: str | None = None
    passes: int = 3
    symmetry: str = "planar"

    def __post_init__(self):
        n = self.n_axis
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise ParameterError(f"numerics.n_axis must be an integer >= 1, got {n!r}")
        if self.maxh is not None:
            h = self.maxh
            if isinstance(h, bool) or not isinstance(h, (int, float, np.number)) or not np.isfinite(h) or h <= 0:
                raise ParameterError(f"numerics.maxh must be positive, got {h!r}")
        if self.time_limit is not None and not (isinstance(self.time_limit, (int, float)) and self.time_limit > 0):
            raise ParameterError(f"the mesher's time limit must be positive, got {self.time_limit!r}")
        geometry_of(self.geometry_order)  # checks the order
        k = self.passes
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 0 <= k <= 10:
            raise ParameterError(f"numerics.mesh_passes must be an integer from 0 to 10, got {k!r}")
        symmetry_of(self.symmetry)  # checks the name
        if self.split is not None and self.split not in SPLITS:
            raise ParameterError(f"unknown mesh split {self.split!r} (known: {', '.join(SPLITS)})")

    @property
    def geometry(self) -> Geometry:
        """The geometry of Γ1 these settings ask for."""
        return geometry_of(self.geometry_order, self.fit)

    def size(self, boundary: Boundary) -> float:
        """The interior mesh size for `boundary` (see `maxh`), checked by :func:`check_mesh_size`."""
        if self.maxh is None:
            h = max(boundary.axis_length / self.n_axis, boundary.chords.max() / _WHOLE)
        else:
            h = float(self.maxh)
        check_mesh_size(boundary, h)
        return h


@dataclass(frozen=True, eq=False)
class MeshedDomain:
    """A mesh of Ω_h and how its vertices relate to the tracked points.

    Attributes
    ----------
    mesh : ngsolve.Mesh
        The triangulation, boundaries ``"gamma1"`` and ``"gamma2"`` (and ``"axis"``
        for a body of revolution).
    boundary : Boundary
        The points it was built from.
    vertex_of : ndarray of int, shape (M + 1,)
        Mesh vertex number of A_i; for a point left out of the mesh (i < `first`, the
        mirror half of a body of revolution) the vertex of its mirror image A_{M−i}.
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
        1 for the polygon (the paper's Ω_h); k ≥ 2 if Γ1 is curved.
    curved_chords : ndarray of bool, shape (M,)
        Which chords Netgen's geometry bends (all False for the polygon; a chord at
        an inflection point stays straight, see ``geometry.control_points``).
    deformation : ngsolve.GridFunction or None
        The mesh deformation this state has (the fit onto the curve, or a moved
        mesh's displacement); None if there is none.
    coordinates : ndarray, shape (nv, 2), or None
        Vertex positions of this state when the mesh is moved rather than rebuilt
        (``ngslimb.mesh.moving``); None: Netgen's own coordinates.
    curve : str
        The boundary representation of the run (κ, ν), a key of ``ngslimb.curve.curvature.CURVES``.
    displacement : ndarray or None
        This state's values of `deformation`, when the GridFunction is shared with
        later states (a moved mesh); see :meth:`in_place`.
    first : int
        The first point on the mesh's Γ1: 0, or M/2 for a body of revolution, whose
        mesh holds A_{M/2} … AM (``ngslimb.model.symmetry``).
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
    curve: str = "spline"
    displacement: np.ndarray = None
    first: int = 0

    @property
    def meshed(self) -> slice:
        """The points A_first … AM that are vertices of the mesh."""
        return slice(self.first, None)

    @property
    def mirrored(self) -> np.ndarray:
        """The points that are not (the mirror half, whose vertex is their mirror image's), shape (first,)."""
        return np.arange(self.first)

    def vertex_coordinates(self) -> np.ndarray:
        """Vertex positions of this state, shape (nv, 2)."""
        if self.coordinates is not None:
            return self.coordinates
        return np.array(self.mesh.ngmesh.Coordinates(), dtype=float)[:, :2]

    def moved_to(self, boundary: Boundary, coordinates: np.ndarray, deformation) -> "MeshedDomain":
        """The same mesh as the domain of another state (a moved mesh), its deformation's values kept."""
        return replace(self, boundary=boundary, coordinates=coordinates, deformation=deformation,
                       displacement=deformation.vec.FV().NumPy().copy())

    @contextlib.contextmanager
    def in_place(self):
        """The mesh in this state's position while the block runs.

        A moved mesh is shared by the states of a run and holds the latest one's
        deformation; evaluating an earlier state's fields between its elements (files,
        figures) needs its own geometry back. Restored afterwards.
        """

        mesh, gf = self.mesh, self.deformation
        current = mesh.deformation
        vec = saved = None
        if gf is not None and self.displacement is not None:
            vec = gf.vec.FV().NumPy()
            saved = vec.copy()
            vec[:] = self.displacement
        if gf is None:
            mesh.UnsetDeformation()
        else:
            set_deformation(mesh, gf)
        try:
            yield self
        finally:
            if saved is not None:
                vec[:] = saved
            if current is None:
                mesh.UnsetDeformation()
            else:
                mesh.SetDeformation(current)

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

    def triangles(self) -> np.ndarray:
        """0-based vertex numbers of each triangle, shape (ntri, 3)."""
        return triangles(self.mesh.ngmesh)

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
        out[self.vertex_of[self.first:]] = values[self.first:]
        if len(self.inserted):
            i, s = self.inserted_chord, self.inserted_s
            if values.ndim > 1:
                s = s[:, None]
            out[self.inserted] = (1 - s) * values[i] + s * values[i + 1]
        return out


    def chord_restrict(self, vertex_values: np.ndarray) -> np.ndarray:
        """The transpose of :meth:`chord_interpolant`: vertex data gathered onto A0…AM.

        For a load vector b̃ over the mesh's hat functions on Γ1 this is the load over the
        chord hats: b_i = b̃(A_i) + the inserted vertices' values, weighted 1 − s on
        chord i and s on chord i − 1.

        Parameters
        ----------
        vertex_values : ndarray, shape (nv,)

        Returns
        -------
        ndarray, shape (M + 1,)
        """
        v = np.asarray(vertex_values, dtype=float)
        out = v[self.vertex_of].copy()
        if len(self.inserted):
            i, s, x = self.inserted_chord, self.inserted_s, v[self.inserted]
            np.add.at(out, i, (1 - s) * x)
            np.add.at(out, i + 1, s * x)
        M = len(out) - 1
        out[self.mirrored] = out[M - self.mirrored]  # the mirror half: its mirror image's values
        return out


def triangles(ngmesh) -> np.ndarray:
    """0-based vertex numbers of the triangles of a Netgen mesh, shape (ntri, 3)."""
    return np.array(ngmesh.Elements2D().NumPy()["nodes"][:, :3], dtype=np.int64) - 1


def triangle_quality(X: np.ndarray, tri: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Smallest angle (radians) and signed area of each triangle, shapes (ntri,).

    Parameters
    ----------
    X : ndarray, shape (nv, 2)
        Vertex positions.
    tri : ndarray of int, shape (ntri, 3)
    """
    a, b, c = X[tri[:, 0]], X[tri[:, 1]], X[tri[:, 2]]
    area2 = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    # sin of the smallest angle = 2·area / (product of the two longest edges)
    e2 = np.sort(np.stack([np.sum((b - c) ** 2, 1), np.sum((c - a) ** 2, 1), np.sum((a - b) ** 2, 1)]), axis=0)
    sin_min = np.clip(np.abs(area2) / np.sqrt(e2[1] * e2[2]), 0, 1)
    return np.arcsin(sin_min), 0.5 * area2


def _spline_geometry(boundary: Boundary, n_axis: int, C, bent, symmetry="planar"):
    """Netgen's geometry: a segment per chord of the meshed Γ1 (``spline3`` where bent), then the
    pieces that close it (Γ2 in `n_axis` lines; and the axis for a body of revolution)."""
    from netgen.geom2d import SplineGeometry

    sym = symmetry_of(symmetry)
    P, M = boundary.points, boundary.M
    f = sym.first(M)
    verts, names = [], []  # the closing pieces' vertices from AM round to A_f, and each edge's name
    for name, X in sym.closing(P, n_axis):
        verts.extend(X[1:] if verts else X)
        names.extend([name] * (len(X) - 1))
    geo = SplineGeometry()
    # Netgen numbers the mesh vertices as the points were appended: A_f … AM first, then the
    # closing pieces' vertices; the control points of bent chords (not vertices) come last.
    ids = {i: geo.AppendPoint(float(x), float(y)) for i, (x, y) in enumerate(P[f:], start=f)}
    chain = [ids[M]] + [geo.AppendPoint(float(x), float(y)) for x, y in verts[1:-1]] + [ids[f]]
    ctrl = {i: geo.AppendPoint(float(C[i, 0]), float(C[i, 1])) for i in np.flatnonzero(bent) if i >= f}
    for i in range(f, M):
        seg = ["spline3", ids[i], ctrl[i], ids[i + 1]] if bent[i] else ["line", ids[i], ids[i + 1]]
        geo.Append(seg, bc="gamma1", leftdomain=1, rightdomain=0)
    for a, b, name in zip(chain[:-1], chain[1:], names, strict=True):
        geo.Append(["line", a, b], bc=name, leftdomain=1, rightdomain=0)
    return geo


def mesh_domain(boundary: Boundary, settings: MeshSettings | None = None, *, curve=None, timings: dict | None = None,
                split_ok: bool | None = None, size_field=None, **options) -> MeshedDomain:
    """Triangulate Ω_h bounded by Γ1 (the points A0…AM) and the axis Γ2 (SPEC §3).

    Parameters
    ----------
    boundary : Boundary
        The tracked points; already validated (a self-intersecting polygon can make
        Netgen spin forever, so nothing reaches it unchecked).
    settings : MeshSettings, optional
        How to mesh; default ``MeshSettings(**options)``.
    curve : Curve, optional
        The boundary representation a curved Γ1 follows; default
        ``boundary.curve(settings.curve)``.
    timings : dict, optional
        If given, seconds spent are added under "geometry" and "meshing".
    split_ok : bool, optional
        The opposite of ``whole_chords`` (kept for older scripts).
    size_field : (ndarray (n, 2), ndarray (n,)), optional
        Local mesh sizes at points (``ngslimb.mesh.mesh_size``), below the uniform size; a
        chord longer than the size there is split, on purpose (no whole-chord retries).
    **options
        Fields of :class:`MeshSettings` (n_axis, maxh, grading, geometry_order, fit,
        whole_chords, time_limit, split), when `settings` is not given.

    Raises
    ------
    MeshingError
        If Netgen fails, does not finish within the time limit, or returns a mesh
        with an inverted or degenerate triangle.
    ParameterError
        For bad settings, or a mesh size that would make more than ``MAX_TRIANGLES``
        triangles.

    Returns
    -------
    MeshedDomain
    """
    import ngsolve as ng

    if split_ok is not None:
        options["whole_chords"] = not split_ok
    if settings is None:
        settings = MeshSettings(**options)
    elif options:
        settings = replace(settings, **options)
    geometry = settings.geometry
    h = settings.size(boundary)
    if geometry.curved and curve is None:
        curve = boundary.curve(settings.curve)
    C, bent = geometry.chords(boundary.points, curve)
    first = symmetry_of(settings.symmetry).first(boundary.M)  # the mesh's Γ1 is A_first … AM

    t0 = time.perf_counter()
    geo = _spline_geometry(boundary, settings.n_axis, C, bent, settings.symmetry)
    t1 = time.perf_counter()
    params = dict(maxh=h, grading=settings.grading, optsteps2d=settings.passes, **geometry.mesher_options())
    if size_field is not None:
        params = {"mp": _local_sizes(params, h, *size_field)}
    ngmesh = _generate(geo, settings.time_limit or TIME_LIMIT, **params)
    whole = size_field is None and settings.whole_chords and settings.maxh is None
    if whole and _splits_chords(ngmesh, boundary.M - first):
        ngmesh = _whole_chord_mesh(boundary, settings, C, bent, h, ngmesh)
    _check_triangles(ngmesh)
    if settings.split is not None:
        SPLITS[settings.split](ngmesh)
    mesh = ng.Mesh(ngmesh)
    domain = _meshed_domain(mesh, ngmesh, boundary, geometry.order, bent, settings.curve, first)
    deformation = geometry.finish(domain, curve)
    if deformation is not None:
        domain = replace(domain, deformation=deformation)
    if timings is not None:
        timings["geometry"] = timings.get("geometry", 0.0) + (t1 - t0)
        timings["meshing"] = timings.get("meshing", 0.0) + (time.perf_counter() - t1)
    return domain


def _whole_chord_mesh(boundary, settings, C, bent, h, first):
    """A mesh that keeps every chord whole, or `first` if no try does (see ``MeshSettings.whole_chords``)."""
    limit = settings.time_limit or TIME_LIMIT
    n_axis = settings.n_axis
    n_match = matched_n_axis(boundary, at_most=n_axis)
    for h_try, n_try in ((h, n_axis), (1.5 * h, n_axis), (h, n_match)):
        geo = _spline_geometry(boundary, n_try, C, bent, settings.symmetry)
        ngmesh = _generate(geo, limit, maxh=h_try, grading=1.0, curvaturesafety=0.01, optsteps2d=settings.passes)
        if not _splits_chords(ngmesh, boundary.M - symmetry_of(settings.symmetry).first(boundary.M)):
            return ngmesh
    log.info("Netgen splits chords of Γ1 even with a free grading: the multiplier is tied on the split chords")
    return first


def _local_sizes(params: dict, h: float, xy, sizes):
    """Netgen's meshing parameters `params` with the local sizes below `h` at the points `xy`."""
    from netgen.meshing import MeshingParameters

    mp = MeshingParameters(**params)
    for (x, y), hk in zip(np.asarray(xy, dtype=float), np.asarray(sizes, dtype=float), strict=True):
        if hk < h:
            mp.RestrictH(x=float(x), y=float(y), z=0.0, h=float(hk))
    return mp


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


def within_time_limit(make, time_limit: float, what: str = "meshing", failed: str = "to mesh the domain"):
    """``make()`` (a Netgen call that releases the GIL), stopped after `time_limit` seconds.

    Netgen's own terminate flag is set from a timer thread. MeshingError: "Netgen did not
    finish `what` within …" when stopped, "Netgen failed `failed`: …" for Netgen's own error.
    """
    import threading

    from netgen.libngpy import _meshing

    timer = threading.Timer(time_limit, _meshing._SetTerminate, args=(True,))
    timer.daemon = True
    timer.start()
    try:
        out = make()
        error = None
    except Exception as exc:  # Netgen raises bare NgExceptions with its own text
        out, error = None, exc
    finally:
        timer.cancel()
    if _meshing._GetTerminate():
        _meshing._SetTerminate(False)  # or every later mesh would stop at once
        raise MeshingError(f"Netgen did not finish {what} within {time_limit:g} s and was stopped")
    if error is not None:
        raise MeshingError(f"Netgen failed {failed}: {error}")
    return out


def _generate(geo, time_limit: float, **params):
    """geo.GenerateMesh(**params), stopped after `time_limit` seconds."""
    return within_time_limit(lambda: geo.GenerateMesh(**params), time_limit)


def _check_triangles(ngmesh) -> None:
    """MeshingError for no triangles, an inverted one, or one with a smallest angle < MIN_ANGLE."""
    tri = triangles(ngmesh)
    if len(tri) == 0:
        raise MeshingError("Netgen returned a mesh without triangles")
    X = np.asarray(ngmesh.Coordinates())[:, :2]
    angle, area = triangle_quality(X, tri)
    bad = np.flatnonzero(angle < np.radians(MIN_ANGLE))
    # Netgen orients all triangles alike; a sign change means an inverted one.
    flipped = np.flatnonzero(area * np.sign(np.median(area)) <= 0)
    if len(flipped) or len(bad):
        k = int(flipped[0] if len(flipped) else bad[0])
        x, y = X[tri[k]].mean(axis=0)
        what = "an inverted" if len(flipped) else "a degenerate"
        raise MeshingError(
            f"the mesh has {what} triangle near ({x:.4g}, {y:.4g}) (smallest angle {np.degrees(angle[k]):.2g}°)"
        )


def _meshed_domain(mesh, ngmesh, boundary: Boundary, geometry_order: int, bent, curve: str,
                   first: int = 0) -> MeshedDomain:
    P = boundary.points
    M = boundary.M
    U = P[first:]  # the points on the mesh's Γ1
    n = len(U)
    coords = ngmesh.Coordinates()
    # Netgen numbers the geometry points first, in the order they were appended
    # (control points of curved chords are not mesh vertices).
    if len(coords) > n and np.array_equal(coords[:n, :2], U):
        meshed = np.arange(n)
    else:  # never seen, but cheap to handle: match by position
        from scipy.spatial import cKDTree

        dist, meshed = cKDTree(coords[:, :2]).query(U)
        if dist.max() > 1e-12 * (1 + np.abs(P).max()):
            raise MeshingError("mesh vertices do not contain the boundary points A_i")
    vertex_of = np.empty(M + 1, dtype=meshed.dtype)
    vertex_of[first:] = meshed
    vertex_of[:first] = meshed[M - np.arange(first) - first]  # the mirror half: its mirror image's vertex
    seg = ngmesh.Elements1D().NumPy()
    chord = seg["index"] - 1 + first  # segment number: the first M − first are the chords A_first … AM
    on_g1 = chord < M
    # NGSolve numbers its boundary elements as Netgen's segments (checked in the tests).
    element_chord = np.where(on_g1, chord, -1)
    nodes = seg["nodes"][on_g1, :2] - 1
    known = np.zeros(len(coords), dtype=bool)
    known[vertex_of] = True
    ins_mask = ~known[nodes]
    inserted = nodes[ins_mask]
    inserted_chord = np.broadcast_to(chord[on_g1][:, None], nodes.shape)[ins_mask]
    inserted, first_seen = np.unique(inserted, return_index=True)
    inserted_chord = inserted_chord[first_seen]
    if len(inserted):
        a, b = P[inserted_chord], P[inserted_chord + 1]
        d = b - a
        s = np.einsum("ij,ij->i", coords[inserted, :2] - a, d) / np.einsum("ij,ij->i", d, d)
        log.debug("Netgen split chords: %d vertices inserted on Γ1", len(inserted))
    else:
        s = np.zeros(0)
    return MeshedDomain(mesh, boundary, vertex_of, inserted, inserted_chord, s, element_chord, geometry_order,
                        np.asarray(bent, dtype=bool), curve=curve, first=first)
