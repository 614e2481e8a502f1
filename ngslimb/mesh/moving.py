"""Moving mesh: between remeshes, move the mesh with the boundary instead of rebuilding it.

The paper builds a new mesh every step (SPEC §3), and on small meshes meshing is the
largest cost of a step. Here the mesh of the last remesh (the *reference*) is kept
and deformed to each new boundary, for a polygonal or a curved Γ1 alike:

* on Γ1 the displacement takes a point of the reference that projects to s on its
  chord to the point of the new boundary representation that projects to s on the
  new chord (for the polygon: the point at s on the new chord). A0…AM go to the new
  points, vertices Netgen inserted in a chord keep their position s;
* on the axis Γ2 points keep their relative position between the two ends (and on
  the symmetry axis of a body of revolution between the body wall and the tip);
* inside, the displacement is the harmonic extension of the boundary one, in the
  continuous space of the geometry order k (a Laplacian on the reference mesh,
  factorised once per remesh, so a move is one sparse back-substitution per
  component);
* the displacement reaches NGSolve as a deformation of order k
  (``Mesh.SetDeformation``), so spaces, forms and the sparsity pattern are reused
  (see ``StokesSolver``).

With ``fresh_each_step`` (``numerics.remesh = "per-step"``) every step starts on a new
mesh and only the other stages of the step (a Runge–Kutta step's) move it: one Netgen
call per step instead of one per stage. Otherwise a new mesh is made when the moved one
has degraded: a triangle inverted or its
smallest angle below ``min_angle`` (default: 60 % of the reference's smallest angle,
and never below 10°), a triangle whose area changed more than ``max_stretch`` times,
or a boundary with another number of points. A uniform growth (the semicircle) is a
similarity, which the harmonic extension reproduces exactly: the mesh is then never
rebuilt.
"""

from __future__ import annotations

import logging
import time
from dataclasses import replace

import numpy as np

from ..curve.boundary import Boundary
from ..errors import ParameterError
from ..model.symmetry import symmetry_of
from .chord_functions import ChordData, chord_polynomials
from .curved import curve_displacement, set_deformation
from .domain import MeshedDomain, MeshSettings, mesh_domain, triangle_quality

__all__ = ["MovingMesh"]

log = logging.getLogger(__name__)


class _Reference:
    """A freshly made mesh and what moving it needs, all computed once."""

    def __init__(self, domain: MeshedDomain, min_angle: float | None, symmetry: str = "planar"):
        import ngsolve as ng
        import scipy.sparse as sps
        import scipy.sparse.linalg as spla

        mesh = domain.mesh
        self.k = k = domain.geometry_order
        b = domain.boundary
        self.X0 = domain.vertex_coordinates()
        self.tri = domain.triangles()
        angle, self.area = triangle_quality(self.X0, self.tri)
        self.min_angle = np.radians(min_angle) if min_angle is not None else max(0.6 * angle.min(), np.radians(10.0))
        # Vertices on the straight pieces that close Γ1 (Γ2; and the axis of a body of
        # revolution), each with its piece and its place between the piece's ends.
        self.symmetry = symmetry_of(symmetry)
        seg = mesh.ngmesh.Elements1D().NumPy()
        self.closing = np.unique(seg["nodes"][seg["index"] - 1 >= b.M - domain.first, :2] - 1)
        ends = self._ends(b.points)
        dist, rel = [], []
        for a, e in ends:
            d = e - a
            t = (self.X0[self.closing] - a) @ d / (d @ d)
            dist.append(np.linalg.norm(self.X0[self.closing] - (a + np.clip(t, 0, 1)[:, None] * d), axis=1))
            rel.append(t)
        self.piece = np.argmin(np.array(dist), axis=0)
        self.rel = np.array(rel)[self.piece, np.arange(len(self.closing))]
        # The Laplacian of the scalar space of order k: K_II d_I = −K_IB d_B.
        V = ng.H1(mesh, order=k, dirichlet="gamma1|gamma2|axis")
        u, v = V.TnT()
        lap = ng.BilinearForm(V)
        lap += ng.grad(u) * ng.grad(v) * ng.dx
        lap.Assemble()
        vals, cols, ptr = lap.mat.CSR()
        K = sps.csr_matrix((np.array(vals), np.array(cols), np.array(ptr)), shape=(V.ndof, V.ndof))
        free = np.array(list(V.FreeDofs()), dtype=bool)
        self.ndof = V.ndof
        self.interior = np.flatnonzero(free)
        self.bnd = np.flatnonzero(~free)
        self.K_IB = K[self.interior][:, self.bnd].tocsc()
        self.lu = spla.splu(K[self.interior][:, self.interior].tocsc()) if len(self.interior) else None
        self.gf = ng.GridFunction(ng.VectorH1(mesh, order=k))  # the moved states' deformation
        self.domain = replace(domain, coordinates=self.X0)
        if k > 1:

            # Edge dofs of the displacement on Γ1 come from an interpolation on the
            # undeformed mesh; its coefficients are refilled for every new boundary.
            self.chords = ChordData(domain)
            self.gf_g1 = ng.GridFunction(ng.VectorH1(mesh, order=k))
            self._cfs = None
            g1 = ng.H1(mesh, order=k, dirichlet="gamma1")
            self.g1 = np.flatnonzero(~np.array(list(g1.FreeDofs()), dtype=bool))  # the dofs on Γ1

    def displacement(self, boundary: Boundary, curve) -> np.ndarray:
        """The displacement of every dof of the scalar order-k space for `boundary`, shape (2, ndof).

        On Γ2 the affine map between the ends; on Γ1 the chord-linear map (the polygon)
        or ``geometry.curve_displacement`` of the new representation (curved, the same
        interpolation as a fresh mesh's fit); inside, the harmonic extension.
        """
        dom = self.domain
        P = boundary.points
        X = self.X0.copy()
        a, e = (np.array(z) for z in zip(*self._ends(P), strict=True))
        X[self.closing] = a[self.piece] + self.rel[:, None] * (e - a)[self.piece]
        X[dom.vertex_of[dom.meshed]] = P[dom.meshed]
        if len(dom.inserted) and self.k == 1:
            i, s = dom.inserted_chord, dom.inserted_s[:, None]
            X[dom.inserted] = (1 - s) * P[i] + s * P[i + 1]
        d = np.zeros((2, self.ndof))
        d[:, : len(X)] = (X - self.X0).T
        if self.k > 1:

            coef = chord_polynomials(P, curve, values=curve.point)
            if self._cfs is None:
                self._cfs = self.chords.cfs(coef)
            else:
                self.chords.refill(coef)
            dom.mesh.UnsetDeformation()  # the interpolation is on the reference geometry
            curve_displacement(dom, self._cfs, self.gf_g1)
            # All of Γ1 from it, its vertices too, exactly as a fresh mesh's fit.
            d[:, self.g1] = self.gf_g1.vec.FV().NumPy().reshape(2, self.ndof)[:, self.g1]
        if self.lu is not None:
            rhs = self.K_IB @ d[:, self.bnd].T
            d[:, self.interior] = -self.lu.solve(np.asfortranarray(rhs)).T
        return d

    def _ends(self, P: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """The ends of each straight piece that closes Γ1 (``Symmetry.closing``) for the points P."""
        return [(X[0], X[-1]) for _, X in self.symmetry.closing(P, 1)]

    def degraded(self, X: np.ndarray, max_stretch: float) -> bool:
        """Whether the moved vertex positions X make a triangle too flat, inverted, or stretched."""
        angle, area = triangle_quality(X, self.tri)
        ratio = area / self.area
        return bool(angle.min() < self.min_angle or np.any(ratio <= 1 / max_stretch) or np.any(ratio >= max_stretch))


class MovingMesh:
    """Meshes for a sequence of boundaries, moved between remeshes.

    Parameters
    ----------
    settings : MeshSettings or dict
        How a remesh is made (a dict: the fields of :class:`MeshSettings`); the same
        settings as a new mesh every step, any geometry order.
    min_angle : float, optional
        Smallest angle (degrees) a moved triangle may have; default 60 % of the
        reference mesh's smallest angle, at least 10°.
    max_stretch : float
        Largest factor by which a triangle's area may grow or shrink (default 4).
    fresh_each_step : bool
        A new mesh for every step, moved for its other stages (``"per-step"``).
    sizing : optional
        The run's sizing (``ngslimb.mesh.mesh_size``): local sizes for each new mesh.

    Attributes
    ----------
    nremesh : int
        Meshes built so far.
    nmoves : int
        Domains produced by moving the reference mesh.
    """

    def __init__(self, settings: MeshSettings | dict | None = None, min_angle: float | None = None,
                 max_stretch: float = 4.0, fresh_each_step: bool = False, sizing=None):
        if not isinstance(settings, MeshSettings):
            settings = MeshSettings(**dict(settings or {}))
        if not max_stretch > 1:
            raise ParameterError(f"max_stretch must be > 1, got {max_stretch!r}")
        self.settings = settings
        self.min_angle = min_angle
        self.max_stretch = float(max_stretch)
        self.fresh_each_step = bool(fresh_each_step)
        self.sizing = sizing
        self.nremesh = 0
        self.nmoves = 0
        self._ref: _Reference | None = None
        self._new: MeshedDomain | None = None  # a fresh mesh not moved yet (its _Reference made when it is)
        self._fresh = False

    def new_step(self) -> None:
        """A step ends: with ``fresh_each_step`` the next state gets a new mesh (its stages move it)."""
        self._fresh = self.fresh_each_step

    def domain(self, boundary: Boundary, timings: dict | None = None) -> MeshedDomain:
        """A mesh of Ω_h(boundary): the reference moved to it, or a new one.

        Parameters
        ----------
        boundary : Boundary
        timings : dict, optional
            Seconds added under "geometry" and "meshing" (a remesh) or "meshing" (a move).

        Returns
        -------
        MeshedDomain
            Shares the reference's mesh (deformed to this boundary) when moved; its
            ``coordinates`` are this state's vertex positions.
        """
        t0 = time.perf_counter()
        moved = None
        if not self._fresh and (self._ref is not None or self._new is not None):
            if self._ref is None:  # what moving needs, once the fresh mesh is first moved
                self._ref, self._new = _Reference(self._new, self.min_angle, self.settings.symmetry), None
            moved = self._move(boundary)
        if moved is not None:
            self.nmoves += 1
            if timings is not None:
                timings["meshing"] = timings.get("meshing", 0.0) + (time.perf_counter() - t0)
            return moved
        # The local sizes first: from the last solve, on the mesh still in that solve's position.
        field = None if self.sizing is None else self.sizing.field()
        if self._ref is not None:
            log.debug("moving mesh: remesh after %d moves", self.nmoves)
            self._ref.domain.mesh.UnsetDeformation()
        new = mesh_domain(boundary, self.settings, timings=timings, size_field=field)
        # A fresh mesh is its own state (with the fit of a curved Γ1, if any).
        self._ref, self._new, self._fresh = None, replace(new, coordinates=new.vertex_coordinates()), False
        self.nremesh += 1
        return self._new

    def _move(self, boundary: Boundary) -> MeshedDomain | None:
        ref = self._ref
        if boundary.M != ref.domain.boundary.M:
            return None
        curve = boundary.curve(self.settings.curve) if ref.k > 1 else None
        d = ref.displacement(boundary, curve)
        # The vertex values of the order-k field are the vertices' displacements.
        X = ref.X0 + d[:, : len(ref.X0)].T
        if ref.degraded(X, self.max_stretch):
            return None
        ref.gf.vec.FV().NumPy()[:] = d.ravel()
        set_deformation(ref.domain.mesh, ref.gf)
        return ref.domain.moved_to(boundary, X, ref.gf)

    @property
    def mesh(self):
        """The current reference mesh (None before the first call)."""
        if self._ref is not None:
            return self._ref.domain.mesh
        return None if self._new is None else self._new.mesh
