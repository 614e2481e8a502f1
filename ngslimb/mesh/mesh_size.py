"""The interior mesh size of each new mesh (``numerics.mesh_size``).

``MESH_SIZES`` is the registry:

* ``"uniform"`` (the default): one size, the length of a Γ2 edge or the longest
  chord's (``MeshSettings.size``), every chord of Γ1 one mesh edge;
* ``"estimate"``: graded by an a-posteriori estimate of the last Stokes solve. Per
  triangle T, a recovery (Zienkiewicz–Zhu) estimate of the error of the velocity
  gradient, η_T = ‖∇v_h − G(∇v_h)‖_T, with G(∇v_h) the gradient set into the
  continuous space of v_h's order k; a triangle's next size is
  h_T (η̄ / η_T)^(1/(k+1)) (η ∝ h^(k+1) in 2D; η̄ the root mean square of the η_T),
  at most halved or doubled a step, and at least a quarter of the shortest chord.
  Netgen gets it as local sizes at the triangles' centroids (``RestrictH``), below
  the uniform size, which stays the largest (on a split mesh, ``meshing.SPLITS``, the
  sizes are Netgen's: √(children) times its own triangles'). Where the next size is below a chord's
  length Netgen splits the chord: the mesh is finer than the points along Γ1 there.

A run's sizing is a small object with ``observe(solution)`` after each solve and
``field()``, the local sizes for the next mesh ((xy, h) arrays, or None).

Measured on three-bumps (Taylor–Hood P2 on a curved Γ1, quintic κ at quadrature
points, equal arcs, rk23 at 1e−5, a mesh per step, n_axis = 20, T = 0.18, from its
reference): at M = 48, 6.5e−3 on uniform meshes (6.8 s), 2.0e−4 graded (13.7 s), as
close as uniform meshes on M = 192 (1.6e−4, 16.5 s). The uniform meshes' error is the
Stokes solution's along the notch, where one P2 edge per chord is too coarse: graded
but with every chord kept whole, 3.9e−3 (docs/results/graded_meshes.md).
"""

from __future__ import annotations

import logging
import math
import time

import numpy as np

from ..registry import Registry
from .domain import SPLIT_CHILDREN, triangles

__all__ = ["Uniform", "Recovery", "MESH_SIZES", "recovery_indicators"]

log = logging.getLogger(__name__)

# Below this fraction of ‖∇v‖ the indicators are round-off: the velocity is resolved, and the mesh stays uniform.
RESOLVED = 1e-8


class _Fixed:
    """A run's sizing with no local sizes: the uniform one."""

    seconds = 0.0

    def observe(self, solution) -> None:
        """Nothing to learn from a solve."""

    def field(self):
        """No local sizes."""
        return None


class Uniform:
    """One mesh size for the whole domain (``MeshSettings.size``)."""

    name = "uniform"
    graded = False

    def make(self, order: int, split: str | None = None):
        """The sizing of one run."""
        return _Fixed()

    def __repr__(self) -> str:
        return "<mesh size uniform>"


class Recovery:
    """Local sizes from a recovery estimate of the last solve's velocity gradient (module docstring)."""

    name = "estimate"
    graded = True
    #: Bounds of a triangle's size change from one mesh to the next.
    SHRINK, GROW = 0.5, 2.0
    #: Smallest size, relative to the shortest chord of Γ1.
    FLOOR = 0.25

    def make(self, order: int, split: str | None = None):
        """The sizing of one run whose velocity has polynomial order `order`, on meshes refined by
        `split` (a key of ``meshing.SPLITS``, or None)."""

        return _Graded(max(1, int(order)), self, SPLIT_CHILDREN.get(split, 1))

    def __repr__(self) -> str:
        return "<mesh size estimate>"


class _Graded:
    """One run's graded sizing: the field of the last solve observed."""

    def __init__(self, order: int, rule: Recovery, children: int = 1):
        self.order, self.rule = order, rule
        # A split mesh's triangles are `children` to each of Netgen's: sizes are Netgen's, √children larger.
        self.scale = math.sqrt(children)
        self._field = self._last = None
        self.seconds = 0.0  # spent on the estimate

    def observe(self, solution) -> None:
        """Keep `solution` (a StokesSolution): the next mesh's sizes come from it (:meth:`field`)."""
        if solution is not None:
            self._last, self._field = solution, None

    def field(self):
        """(xy, h): the local sizes of the next mesh, from the last solve observed; None before the first.

        Computed when a new mesh asks for them (once per new mesh, not per solve), from the
        last solve; a moved mesh is still in that solve's position then (``MovingMesh``
        asks before it lets the mesh go).
        """
        if self._field is None and self._last is not None:
            t0 = time.perf_counter()
            self._field = self._sizes(self._last)
            self.seconds += time.perf_counter() - t0
        return self._field

    def _sizes(self, solution):
        domain = solution.domain
        eta = self.indicators(solution)
        area = _areas(domain.mesh)
        h = self.scale * np.sqrt(4.0 * area / math.sqrt(3.0))  # the side of an equilateral triangle of that area
        ok = np.isfinite(eta) & (eta > 0)
        total = math.sqrt(float(np.sum(eta[ok] ** 2)))
        if not total > RESOLVED * _gradient_norm(solution.velocity, domain.mesh):
            return None  # ∇v recovered to round-off (a linear velocity: the semicircle's): nothing to grade
        ref = math.sqrt(float(np.mean(eta[ok] ** 2)))
        factor = np.ones_like(h)
        factor[ok] = (ref / eta[ok]) ** (1.0 / (self.order + 1))
        r = self.rule
        floor = r.FLOOR * float(domain.boundary.chords.min())
        sizes = np.maximum(h * np.clip(factor, r.SHRINK, r.GROW), floor)
        log.debug("graded mesh: estimate %.3g, sizes %.3g to %.3g", total, sizes.min(), sizes.max())
        return _centroids(domain), sizes

    def indicators(self, solution) -> np.ndarray:
        """η_T of every triangle of the solve's mesh (:func:`recovery_indicators`)."""
        return recovery_indicators(solution.velocity, solution.domain.mesh, self.order)


def recovery_indicators(velocity, mesh, order: int) -> np.ndarray:
    """The recovery (Zienkiewicz–Zhu) indicators η_T = ‖∇v − G(∇v)‖_T of a vector field.

    Parameters
    ----------
    velocity : ngsolve.GridFunction (or CoefficientFunction) of dimension 2
    mesh : ngsolve.Mesh
    order : int
        The order of the continuous space G(∇v) is set into (v's own).

    Returns
    -------
    ndarray, shape (number of triangles,)
        In NGSolve's element order; Σ η_T² estimates ‖∇(v − v_exact)‖²_Ω.
    """
    import ngsolve as ng

    space = ng.VectorH1(mesh, order=max(1, int(order)))
    g1, g2 = ng.GridFunction(space), ng.GridFunction(space)
    G = ng.Grad(velocity)
    g1.Set(ng.CF((G[0, 0], G[0, 1])))
    g2.Set(ng.CF((G[1, 0], G[1, 1])))
    e = ng.CF((G[0, 0] - g1[0], G[0, 1] - g1[1], G[1, 0] - g2[0], G[1, 1] - g2[1]))
    eta2 = ng.Integrate(ng.InnerProduct(e, e), mesh, element_wise=True).NumPy()
    return np.sqrt(np.abs(np.asarray(eta2, dtype=float)))


def _gradient_norm(velocity, mesh) -> float:
    import ngsolve as ng

    G = ng.Grad(velocity)
    return math.sqrt(abs(float(ng.Integrate(ng.InnerProduct(G, G), mesh))))


def _areas(mesh) -> np.ndarray:
    import ngsolve as ng

    return np.asarray(ng.Integrate(ng.CF(1.0), mesh, element_wise=True).NumPy(), dtype=float)


def _centroids(domain) -> np.ndarray:
    """The triangles' centroids in this state's position, shape (number of triangles, 2)."""

    return domain.vertex_coordinates()[triangles(domain.mesh.ngmesh)].mean(axis=1)


#: How each new mesh is sized (``numerics.mesh_size``).
MESH_SIZES = Registry("numerics.mesh_size", [Uniform(), Recovery()])
