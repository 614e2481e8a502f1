"""Moving mesh: between remeshes, move the mesh with the boundary instead of rebuilding it.

The paper builds a new mesh every step (SPEC §3), and on small meshes meshing is the
largest cost of a step. Here the mesh of the last remesh (the *reference*) is kept
and its vertices are moved to the new boundary:

* A0…AM go to the new points; vertices Netgen inserted in a chord keep their
  position s along it; vertices on the axis Γ2 keep their relative position between
  the two ends;
* interior vertices follow the harmonic extension of the boundary displacement
  (a P1 Laplacian on the reference mesh, factorised once per remesh, so a move is
  one sparse back-substitution);
* the moved positions reach NGSolve as a P1 deformation (``Mesh.SetDeformation``),
  so spaces, forms and the sparsity pattern are reused (see ``StokesSolver``).

A new mesh is made when the moved one has degraded: a triangle inverted or its
smallest angle below ``min_angle`` (default: 60 % of the reference's smallest angle,
and never below 10°), or a triangle whose area changed more than ``max_stretch``
times. A uniform growth (the semicircle) is a similarity, which the harmonic
extension reproduces exactly: the mesh is then never rebuilt.
"""

from __future__ import annotations

import logging
from dataclasses import replace

import numpy as np

from .boundary import Boundary
from .errors import ParameterError
from .meshing import MeshedDomain, mesh_domain

__all__ = ["MovingMesh"]

log = logging.getLogger(__name__)


def _angles_and_areas(X: np.ndarray, tri: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Smallest angle (radians) and signed area of each triangle."""
    a, b, c = X[tri[:, 0]], X[tri[:, 1]], X[tri[:, 2]]
    area2 = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    e2 = np.sort(np.stack([np.sum((b - c) ** 2, 1), np.sum((c - a) ** 2, 1), np.sum((a - b) ** 2, 1)]), axis=0)
    sin_min = np.clip(np.abs(area2) / np.sqrt(e2[1] * e2[2]), 0, 1)
    return np.arcsin(sin_min), 0.5 * area2


class MovingMesh:
    """Meshes for a sequence of boundaries, moved between remeshes.

    Parameters
    ----------
    mesh_options : dict
        Keyword arguments of :func:`~ngslimb.meshing.mesh_domain` for a remesh
        (n_axis, maxh, …). Only the polygonal Γ1 (geometry order 1) is supported.
    min_angle : float, optional
        Smallest angle (degrees) a moved triangle may have; default 60 % of the
        reference mesh's smallest angle, at least 10°.
    max_stretch : float
        Largest factor by which a triangle's area may grow or shrink (default 4).

    Attributes
    ----------
    nremesh : int
        Meshes built so far.
    nmoves : int
        Domains produced by moving the reference mesh.
    """

    def __init__(self, mesh_options: dict | None = None, min_angle: float | None = None, max_stretch: float = 4.0):
        opts = dict(mesh_options or {})
        if opts.get("geometry_order", 1) != 1:
            raise ParameterError("the moving mesh supports the polygonal boundary only (numerics.curved = false)")
        if not max_stretch > 1:
            raise ParameterError(f"max_stretch must be > 1, got {max_stretch!r}")
        self.options = opts
        self.min_angle = min_angle
        self.max_stretch = float(max_stretch)
        self.nremesh = 0
        self.nmoves = 0
        self._ref = None

    # -- a new reference ----------------------------------------------------------------
    def _remesh(self, boundary: Boundary, timings=None) -> MeshedDomain:
        import ngsolve as ng
        import scipy.sparse as sps
        import scipy.sparse.linalg as spla

        dom = mesh_domain(boundary, timings=timings, **self.options)
        mesh = dom.mesh
        X0 = dom.vertex_coordinates()
        tri = np.array(mesh.ngmesh.Elements2D().NumPy()["nodes"][:, :3], dtype=np.int64) - 1
        ang, area = _angles_and_areas(X0, tri)
        # Vertices on Γ2 (x = 0), besides the corners.
        seg = mesh.ngmesh.Elements1D().NumPy()
        M = boundary.M
        g2 = np.unique(seg["nodes"][seg["index"] - 1 >= M, :2] - 1)
        on_boundary = np.zeros(len(X0), dtype=bool)
        on_boundary[np.unique(seg["nodes"][:, :2] - 1)] = True
        interior = np.flatnonzero(~on_boundary)
        bnd = np.flatnonzero(on_boundary)
        # P1 Laplacian on the reference mesh: K_II d_I = −K_IB d_B.
        V = ng.H1(mesh, order=1)
        u, v = V.TnT()
        lap = ng.BilinearForm(V)
        lap += ng.grad(u) * ng.grad(v) * ng.dx
        lap.Assemble()
        vals, cols, ptr = lap.mat.CSR()
        K = sps.csr_matrix((np.array(vals), np.array(cols), np.array(ptr)), shape=(V.ndof, V.ndof))
        K_II = K[interior][:, interior].tocsc()
        K_IB = K[interior][:, bnd].tocsc()
        lu = spla.splu(K_II) if len(interior) else None
        D = ng.VectorH1(mesh, order=1)
        yb, yt = boundary.points[0, 1], boundary.points[-1, 1]
        self._ref = dict(
            domain=dom, X0=X0, tri=tri, area=area, boundary=boundary,
            min_angle=np.radians(self.min_angle) if self.min_angle is not None
            else max(0.6 * ang.min(), np.radians(10.0)),
            g2=g2[np.abs(X0[g2, 0]) <= 1e-12 * (1 + np.abs(X0).max())], g2_rel=None,
            interior=interior, bnd=bnd, K_IB=K_IB, lu=lu,
            gf=ng.GridFunction(D), yb=yb, yt=yt,
        )
        ref = self._ref
        ref["g2_rel"] = (X0[ref["g2"], 1] - yb) / (yt - yb)
        self.nremesh += 1
        return dom

    # -- a moved mesh ---------------------------------------------------------------------
    def _moved(self, boundary: Boundary) -> np.ndarray | None:
        """New vertex positions for `boundary`, or None if the reference does not fit it."""
        ref = self._ref
        dom0 = ref["domain"]
        if boundary.M != dom0.boundary.M:
            return None
        X = ref["X0"].copy()
        P = boundary.points
        X[dom0.vertex_of] = P
        if len(dom0.inserted):
            i, s = dom0.inserted_chord, dom0.inserted_s[:, None]
            X[dom0.inserted] = (1 - s) * P[i] + s * P[i + 1]
        yb, yt = P[0, 1], P[-1, 1]
        X[ref["g2"], 0] = 0.0
        X[ref["g2"], 1] = yb + ref["g2_rel"] * (yt - yb)
        dB = X[ref["bnd"]] - ref["X0"][ref["bnd"]]
        if ref["lu"] is not None:
            X[ref["interior"]] = ref["X0"][ref["interior"]] - ref["lu"].solve(ref["K_IB"] @ dB)
        ang, area = _angles_and_areas(X, ref["tri"])
        ratio = area / ref["area"]
        if ang.min() < ref["min_angle"] or np.any(ratio <= 1 / self.max_stretch) or np.any(ratio >= self.max_stretch):
            return None
        return X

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
        import time

        t0 = time.perf_counter()
        X = self._moved(boundary) if self._ref is not None else None
        if X is None:
            if self._ref is not None:
                log.debug("moving mesh: remesh after %d moves", self.nmoves)
                self._ref["domain"].mesh.UnsetDeformation()
            dom = self._remesh(boundary, timings)
            X = self._ref["X0"]
            # A fresh reference is its own state (no deformation).
            return replace(dom, coordinates=X)
        ref = self._ref
        dom0 = ref["domain"]
        gf = ref["gf"]
        n = len(X)
        d = X - ref["X0"]
        vec = gf.vec.FV().NumPy()
        vec[:n] = d[:, 0]
        vec[n:] = d[:, 1]
        dom0.mesh.SetDeformation(gf)
        self.nmoves += 1
        if timings is not None:
            timings["meshing"] = timings.get("meshing", 0.0) + (time.perf_counter() - t0)
        return replace(dom0, boundary=boundary, coordinates=X)

    @property
    def mesh(self):
        """The current reference mesh (None before the first call)."""
        return None if self._ref is None else self._ref["domain"].mesh

