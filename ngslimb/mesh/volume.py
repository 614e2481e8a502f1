"""A Netgen volume mesh of a 3D bud from its skin Γ1 (:class:`~ngslimb.curve.surface.Surface`).

Every step builds a new mesh from the surface alone, as the 2D method does from the
points A0 … AM (SPEC §3). The closed boundary is Γ1's triangles ("gamma1") and a
triangulation of the disc its rim bounds in the wall x = 0 ("gamma2"): the rim's
vertices and a hexagonal lattice of points inside at the rim's spacing, joined by a
Delaunay triangulation (which contains every rim edge as long as the rim is convex,
and is checked to). Netgen fills the closed surface with tetrahedra
(``netgen.meshing.Mesh.GenerateVolumeMesh``), keeping the surface triangles as they
are, so the mesh's first N vertices are the surface's (:attr:`VolumeMesh.vertex_of`).
The meshing is stopped after a time limit (as ``ngslimb.mesh.domain`` does in 2D), and
the surface is validated first: Netgen may hang or crash on a self-intersecting one.
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass, field

import numpy as np

from ..curve.surface import Surface
from ..errors import MeshingError, ParameterError
from .domain import TIME_LIMIT, within_time_limit

__all__ = ["VolumeMesh", "mesh_volume", "wall_disc"]

#: Netgen's 3D optimisation passes: 1 gives tetrahedra as good as 3 here at a tenth of the time.
OPTSTEPS3D = 1
#: A mesh with more tetrahedra than this is refused before meshing (about 2 GB for Taylor–Hood).
MAX_TETS = 400_000


@dataclass(eq=False)
class VolumeMesh:
    """A volume mesh of the bud and how it relates to its surface.

    Attributes
    ----------
    mesh : ngsolve.Mesh
        Boundaries "gamma1" (the skin) and "gamma2" (the wall disc).
    surface : Surface
        The surface it was made from.
    vertex_of : ndarray of int, shape (N,)
        The mesh vertex (0-based) of each surface vertex.
    timings : dict
        Seconds: "wall" (the disc's triangulation), "meshing" (Netgen's volume mesh).
    """

    mesh: object
    surface: Surface
    vertex_of: np.ndarray
    timings: dict = field(default_factory=dict)

    @property
    def ngmesh(self):
        """The Netgen mesh."""
        return self.mesh.ngmesh

    @property
    def coordinates(self) -> np.ndarray:
        """The mesh vertices, shape (nv, 3)."""
        return np.array(self.ngmesh.Coordinates())

    @property
    def tets(self) -> np.ndarray:
        """The tetrahedra's vertices (0-based), shape (ne, 4)."""
        return np.array([[v.nr - 1 for v in el.vertices] for el in self.ngmesh.Elements3D()])

    def with_vertices(self, X: np.ndarray, surface: Surface | None = None) -> VolumeMesh:
        """The same tetrahedra on new vertex positions `X` (shape (nv, 3)): a mesh moved, not a new one.

        Two solves on meshes of the same connectivity differ only by the motion of the
        vertices, so a difference of their solutions divided by a small amplitude is not
        drowned by the difference of two Netgen meshes (the linear rate of a shape mode).
        `surface` (default: the surface's vertices taken from `X`) is the new surface.
        """
        from netgen.meshing import Element2D, Element3D, FaceDescriptor, Mesh, MeshPoint, Pnt

        import ngsolve as ng

        X = np.asarray(X, dtype=float)
        old = self.ngmesh
        if X.shape != (len(old.Points()), 3):
            raise ParameterError(f"new positions of shape {(len(old.Points()), 3)} are needed, got {X.shape}")
        m = Mesh(dim=3)
        ids = [m.Add(MeshPoint(Pnt(*p))) for p in X]
        fd = [m.Add(FaceDescriptor(surfnr=k + 1, domin=1, domout=0, bc=k + 1)) for k in range(2)]
        m.SetBCName(0, "gamma1")
        m.SetBCName(1, "gamma2")
        for el in old.Elements2D():
            m.Add(Element2D(fd[el.index - 1], [ids[v.nr - 1] for v in el.vertices]))
        for el in old.Elements3D():
            m.Add(Element3D(1, [ids[v.nr - 1] for v in el.vertices]))
        if surface is None:
            surface = self.surface.with_vertices(X[self.vertex_of])
        return VolumeMesh(ng.Mesh(m), surface, self.vertex_of.copy(), dict(self.timings))


def _inside(loop: np.ndarray, P: np.ndarray) -> np.ndarray:
    """Points P (shape (k, 2)) inside the closed polygon `loop` (even-odd rule), shape (k,)."""
    a, b = loop, np.roll(loop, -1, axis=0)
    inside = np.zeros(len(P), dtype=bool)
    for (y0, z0), (y1, z1) in zip(a, b, strict=True):
        crosses = (z0 > P[:, 1]) != (z1 > P[:, 1])
        with np.errstate(divide="ignore", invalid="ignore"):
            yc = y0 + (P[:, 1] - z0) * (y1 - y0) / (z1 - z0)
        inside ^= crosses & (P[:, 0] < yc)
    return inside


def wall_disc(loop_yz: np.ndarray, h: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """A triangulation of the disc the rim bounds in the wall, outward (normal −e_x).

    Parameters
    ----------
    loop_yz : ndarray, shape (K, 2)
        The rim's (y, z), in order around it.
    h : float, optional
        The spacing of the interior points (default: the rim's mean edge).

    Returns
    -------
    points : ndarray, shape (K + k, 2)
        The rim's points first, then the interior ones.
    triangles : ndarray of int, shape (t, 3)

    Raises
    ------
    MeshingError
        If a rim edge is not in the triangulation (a rim too far from convex).
    """
    from scipy.spatial import Delaunay

    L = np.asarray(loop_yz, dtype=float)
    K = len(L)
    if h is None:
        h = float(np.linalg.norm(np.roll(L, -1, axis=0) - L, axis=1).mean())
    lo, hi = L.min(axis=0), L.max(axis=0)
    dz = h * np.sqrt(3) / 2
    rows = np.arange(lo[1] - dz, hi[1] + dz, dz)
    P = [np.c_[np.arange(lo[0] - h + (k % 2) * h / 2, hi[0] + h, h), np.full_like(
        np.arange(lo[0] - h + (k % 2) * h / 2, hi[0] + h, h), z)] for k, z in enumerate(rows)]
    P = np.concatenate(P)
    P = P[_inside(L, P)]
    # Keep the lattice away from the rim so that no sliver forms there.
    d = np.min(np.linalg.norm(P[:, None, :] - L[None, :, :], axis=2), axis=1) if len(P) else np.zeros(0)
    P = P[d > 0.6 * h]
    pts = np.concatenate([L, P])
    tri = Delaunay(pts).simplices
    c = pts[tri].mean(axis=1)
    tri = tri[_inside(L, c)]
    a, b, cc = pts[tri[:, 0]], pts[tri[:, 1]], pts[tri[:, 2]]
    cross = (b[:, 0] - a[:, 0]) * (cc[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (cc[:, 0] - a[:, 0])
    tri = np.where((cross > 0)[:, None], tri[:, [0, 2, 1]], tri)  # normal −e_x: clockwise in (y, z)
    edges = {tuple(sorted(e)) for t in tri.tolist() for e in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0]))}
    missing = [k for k in range(K) if tuple(sorted((k, (k + 1) % K))) not in edges]
    if missing:
        raise MeshingError(f"the wall disc could not be triangulated: the rim edge {missing[0]} is not in its "
                           "Delaunay triangulation (the rim is too far from convex)")
    return pts, tri


def _generate_volume(ngmesh, time_limit: float, **params) -> None:
    """ngmesh.GenerateVolumeMesh(**params), stopped after `time_limit` seconds."""
    from netgen.meshing import MeshingParameters

    within_time_limit(lambda: ngmesh.GenerateVolumeMesh(MeshingParameters(**params)), time_limit,
                      "the volume mesh", "to mesh the volume")


def curve_skin(vm: VolumeMesh):
    """Curve the mesh's skin: a P2 deformation that bends every edge of Γ1 to the cubic Hermite curve
    between its ends with their vertex normals, set on ``vm.mesh`` and returned.

    The edge from a to b (normals n_a, n_b) has its midpoint moved by
    (−((b − a)·n_a) n_a + ((b − a)·n_b) n_b) / 8, the midpoint of the Hermite cubic whose end
    tangents are the chord projected on the tangent planes (a circle's L²/8R, its sagitta, to
    leading order). The rim's normals lie in the wall plane, so the wall disc stays flat.
    Only the edges of the skin move; the tetrahedra behind them take the bend (it is O(h²)
    against their size h). Measured (uniform growth of the hemisphere, free surface):
    Taylor–Hood P2's error of v·ν falls from 0.17, 0.075, 0.049 on the flat skin to 0.015,
    0.0024, 0.00088 at levels 4, 8, 12 (order 2.5); MINI gains nothing.
    """
    import ngsolve as ng

    s, mesh = vm.surface, vm.mesh
    mesh.UnsetDeformation()
    X, nrm = s.vertices, s.vertex_normals
    V = ng.H1(mesh, order=2)
    # The value of an edge's P2 function at the edge's midpoint (NGSolve's scaling of it).
    edges = list(mesh.edges)
    probe = ng.GridFunction(V)
    probe.vec.FV().NumPy()[V.GetDofNrs(ng.NodeId(ng.EDGE, edges[0].nr))[0]] = 1.0
    a, b = (np.array(mesh.vertices[v.nr].point) for v in edges[0].vertices)
    scale = probe(mesh(*(0.5 * (a + b))))
    skin = {tuple(e) for e in np.sort(s.edges, axis=1).tolist()}
    surface_of = -np.ones(mesh.nv, dtype=int)
    surface_of[vm.vertex_of] = np.arange(len(vm.vertex_of))
    gf = ng.GridFunction(ng.VectorH1(mesh, order=2))
    vec = gf.vec.FV().NumPy()
    n = V.ndof
    for e in edges:
        ia, ib = (int(surface_of[v.nr]) for v in e.vertices)
        if ia < 0 or ib < 0 or (min(ia, ib), max(ia, ib)) not in skin:
            continue
        ch = X[ib] - X[ia]
        delta = (-(ch @ nrm[ia]) * nrm[ia] + (ch @ nrm[ib]) * nrm[ib]) / 8
        d = V.GetDofNrs(ng.NodeId(ng.EDGE, e.nr))[0]
        vec[[d, n + d, 2 * n + d]] = delta / scale
    mesh.SetDeformation(gf)
    return gf


def mesh_volume(surface: Surface, maxh: float | None = None, time_limit: float | None = None,
                grading: float = 0.3, curved: bool = False) -> VolumeMesh:
    """The tetrahedral mesh of the bud under `surface` (see the module docstring).

    Parameters
    ----------
    surface : Surface
        Γ1; validated first.
    maxh : float, optional
        The largest tetrahedron edge inside; default 1.5 × the surface's mean edge.
    time_limit : float, optional
        Seconds Netgen may take (default ``ngslimb.mesh.domain.TIME_LIMIT``).
    grading : float
        Netgen's grading from the surface inwards.
    curved : bool
        Bend the skin's edges to the surface through its vertex normals (:func:`curve_skin`).

    Returns
    -------
    VolumeMesh

    Raises
    ------
    BoundaryError
        If the surface is not valid (``Surface.validate``).
    MeshingError
        If the wall disc cannot be triangulated, Netgen fails or runs out of time, or
        the mesh it returns is not of the surface.
    """
    from netgen.meshing import Element2D, FaceDescriptor, Mesh, MeshPoint, Pnt

    import ngsolve as ng

    t0 = _time.perf_counter()
    surface.validate()
    h = surface.h
    maxh = 1.5 * h if maxh is None else float(maxh)
    if not np.isfinite(maxh) or maxh <= 0:
        raise ParameterError(f"maxh must be positive, got {maxh!r}")
    estimate = surface.volume / (maxh**3 / (6 * np.sqrt(2))) + surface.area / (np.sqrt(3) / 4 * h * h) * 3
    if estimate > MAX_TETS:
        raise ParameterError(f"the volume mesh would have about {estimate:.2g} tetrahedra (more than {MAX_TETS:.0e}): "
                             "choose a coarser surface or a larger maxh")
    X = surface.vertices
    rim = surface.rim
    pts, disc = wall_disc(X[rim, 1:])
    t1 = _time.perf_counter()
    m = Mesh(dim=3)
    ids = [m.Add(MeshPoint(Pnt(*p))) for p in X]
    extra = [m.Add(MeshPoint(Pnt(0.0, *p))) for p in pts[len(rim):]]
    disc_ids = [ids[k] for k in rim] + extra
    fd1 = m.Add(FaceDescriptor(surfnr=1, domin=1, domout=0, bc=1))
    fd2 = m.Add(FaceDescriptor(surfnr=2, domin=1, domout=0, bc=2))
    m.SetBCName(0, "gamma1")
    m.SetBCName(1, "gamma2")
    for t in surface.triangles:
        m.Add(Element2D(fd1, [ids[k] for k in t]))
    for t in disc:
        m.Add(Element2D(fd2, [disc_ids[k] for k in t]))
    _generate_volume(m, TIME_LIMIT if time_limit is None else time_limit, maxh=maxh, grading=grading,
                     optsteps3d=OPTSTEPS3D)
    if m.ne == 0:
        raise MeshingError("Netgen returned a volume mesh without tetrahedra")
    Y = np.array(m.Coordinates())
    if len(Y) < len(X) or np.abs(Y[:len(X)] - X).max() > 1e-12 * surface.scale:
        raise MeshingError("Netgen moved the surface's vertices: the mesh is not of this surface")
    if len(m.Elements2D()) != len(surface.triangles) + len(disc):
        raise MeshingError("Netgen changed the surface's triangles: the mesh is not of this surface")
    mesh = ng.Mesh(m)
    t2 = _time.perf_counter()
    vm = VolumeMesh(mesh, surface, np.arange(len(X)), {"wall": t1 - t0, "meshing": t2 - t1})
    if curved:
        t3 = _time.perf_counter()
        curve_skin(vm)
        vm.timings["curving"] = _time.perf_counter() - t3
    return vm
