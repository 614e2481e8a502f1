"""Morphogen fields on the growing bud: one step of each species, and its carry-over to the next mesh.

Each species c (``ngslimb.fieldspec``) solves, in conservative form on the moving domain,

    ∂c/∂t + ∇·(c v) = ∇·(D ∇c) − λ c + P     in Ω(t),
    D ∂c/∂ν = g1 (or c = g1) on Γ1,   D ∂c/∂ν = g2 (or c = g2) on Γ2,

with v the Stokes velocity of the step. The discretisation is H1 P1 on the run's meshes
with an implicit Euler step in the Lagrangian (ALE with mesh velocity v) frame, so the
transport term needs no stabilisation:

1. **Step on the old mesh.** The mesh of state n is moved with the P1 part of v_h,
   X ↦ X + Δt v_h(X) (F = I + Δt ∇v_h, J = det F, both constant per triangle). Basis
   functions move with it, so by Reynolds' transport theorem
   d/dt ∫ c φ_i = ∫ (−D ∇c·∇φ_i − λ c φ_i + P φ_i) + ∫_∂Ω g φ_i, and the implicit step is

       ∫ c¹ φ J + Δt ∫ (D F⁻ᵀ∇c¹·F⁻ᵀ∇φ + λ c¹ φ) J = ∫ c⁰ φ + Δt ∫ P φ J + Δt ∫_∂Ω g φ |F τ| ds,

   integrated on the old mesh, the terms c φ lumped (vertex quadrature: exact for the
   totals, and no undershoot next to a source band). The sum over i (the φ_i add up to 1) is the discrete
   balance d/dt ∫ c = ∫ (P − λc) + ∫_∂Ω g exactly; the boundary moves with the tissue, so
   the advective flux through Γ1 ((v·ν − V_n) c) is zero and no advective term appears.
   D, λ, P are taken at the moved positions and t^{n+1}; the fields they read at
   state n (reactions linearised: λ(cⁿ) c^{n+1}). A field of ``form = "material"`` (a
   property of the tissue, dc/dt = ... along v, no dilution) has ∫ c⁰ φ J on the right.
2. **Carry-over to the new mesh.** The new mesh of Γ1(t^{n+1}) is another triangulation
   of nearly the moved domain (its boundary moved by Δt (v·ν) ν, the moved mesh's by
   Δt v). c¹ is interpolated at the new vertices (a point search in the moved mesh; a
   vertex in the thin strip outside it takes the nearest moved vertex's value), then
   corrected so that ∫ c over the new mesh equals the moved mesh's ∫ c¹ J: scaled when
   c ≥ 0 (positivity kept), shifted by a constant otherwise. Without sources and with zero
   flux ∫ c is then carried through every remesh to round-off; the relative error before
   the correction is recorded (:attr:`FieldSet.remesh_errors`).

The boundary step and the field step are split (Lie splitting: the boundary moves with
the fields frozen, then the fields step with that step's velocity): first order in Δt.
"""

from __future__ import annotations

import logging
import time

import numpy as np


__all__ = ["FieldSet", "transfer_p1", "peclet_number"]

log = logging.getLogger(__name__)


def transfer_p1(points, triangles, values, targets) -> tuple[np.ndarray, int]:
    """Values at `targets` of the P1 function with `values` at the vertices `points` of `triangles`.

    Targets outside the triangulation take the value of the nearest vertex.

    Returns
    -------
    ndarray, shape (len(targets),)
    int
        How many targets were outside.
    """
    from matplotlib.tri import Triangulation, TrapezoidMapTriFinder
    from scipy.spatial import cKDTree

    tri = Triangulation(points[:, 0], points[:, 1], triangles)
    finder = TrapezoidMapTriFinder(tri)
    k = finder(targets[:, 0], targets[:, 1])
    out = np.empty(len(targets))
    inside = k >= 0
    T = triangles[k[inside]]
    a, b, c = points[T[:, 0]], points[T[:, 1]], points[T[:, 2]]
    p = targets[inside]
    det = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])
    l1 = ((p[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (p[:, 1] - a[:, 1])) / det
    l2 = ((b[:, 0] - a[:, 0]) * (p[:, 1] - a[:, 1]) - (p[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])) / det
    out[inside] = (1 - l1 - l2) * values[T[:, 0]] + l1 * values[T[:, 1]] + l2 * values[T[:, 2]]
    if not inside.all():
        out[~inside] = values[cKDTree(points).query(targets[~inside])[1]]
    return out, int((~inside).sum())


def peclet_number(h: float, speed: float, D: float) -> float:
    """The mesh Péclet number |v| h / (2D) (inf without diffusion)."""
    return np.inf if D == 0 else speed * h / (2 * D)


class _Species:
    """One species: its spec and its coefficients compiled for one step."""

    def __init__(self, spec, names):
        self.spec, self.names = spec, names

    def cf(self, value, leaves, key):
        import ngsolve as ng
        from .expressions import compile_expression

        if isinstance(value, float):
            return ng.CoefficientFunction(value)
        return compile_expression(value, leaves, name=f"fields.{self.spec.name}.{key}").cf

    def condition_cf(self, cond, leaves, s, part):
        return self.cf(cond.data, {**leaves, "s": s}, part + "." + cond.kind)


class FieldSet:
    """The fields of a run: their values on the current mesh, the step and the carry-over.

    Parameters
    ----------
    specs : sequence of FieldSpec
    time : ngsolve.Parameter, optional
        The t of the formulas (the physics' own, so both see the same time).

    Attributes
    ----------
    names : tuple of str
    domain : MeshedDomain or None
        The mesh the values live on.
    values : dict
        name -> P1 GridFunction on ``domain.mesh``.
    remesh_errors : list of float
        Per carry-over, the largest relative mass error over the species before the
        correction.
    peclet : float
        The largest mesh Péclet number |v| h / (2D) met so far (inf for a species without
        diffusion).
    seconds : float
        Wall time spent in field steps and carry-overs.
    """

    def __init__(self, specs, time=None):
        import ngsolve as ng

        self.specs = tuple(specs)
        self.names = tuple(s.name for s in self.specs)
        self.time = ng.Parameter(0.0) if time is None else time
        self.domain = None
        self.values = {}
        self.remesh_errors = []
        self.peclet = 0.0
        self.seconds = 0.0
        self._frozen = (None, None)  # (mesh, values) of the fields carried to a stage's mesh
        self.current_totals = {}  # name -> ∫ c at the current state

    # -- values -----------------------------------------------------------------------------
    def _gf(self, domain, vec=None):
        import ngsolve as ng

        gf = ng.GridFunction(ng.H1(domain.mesh, order=1))
        if vec is not None:
            gf.vec.FV().NumPy()[:] = vec
        return gf

    def start(self, domain, t: float = 0.0) -> None:
        """The initial values on the first mesh (interpolated at its vertices)."""
        from .expressions import compile_expression

        X = domain.vertex_coordinates()
        self.domain, self.values = domain, {}
        for spec in self.specs:
            init = spec.initial
            if isinstance(init, float):
                vals = np.full(len(X), init)
            else:
                e = compile_expression(init, {"x": 0.0, "y": 0.0}, name=f"fields.{spec.name}.initial")
                vals = np.broadcast_to(e.evaluate(x=X[:, 0], y=X[:, 1]), (len(X),)).astype(float)
            self.values[spec.name] = self._gf(domain, vals)
        self._frozen = (None, None)
        self.current_totals = self.totals()

    def rebase(self, domain) -> None:
        """Carry the current values to another mesh of the same state, ∫ c kept."""
        totals = self.totals()
        self._carry(self.values, totals, np.zeros((self.domain.nv, 2)), 0.0, domain)
        self.current_totals = totals

    def values_on(self, domain) -> dict:
        """The current values on `domain`'s mesh: the fields themselves on their own mesh, else
        carried over to it (frozen fields for a stage's mesh, kept for that mesh). Before
        :meth:`start`, the initial values on `domain`."""
        if self.domain is None:
            self.start(domain)  # the first mesh of a run: the initial values
        if domain.mesh is self.domain.mesh and domain is self.domain:
            return self.values
        mesh, values = self._frozen
        if mesh is not domain:
            Y = self.domain.vertex_coordinates()
            tri = self.domain.triangles()
            Z = domain.vertex_coordinates()
            values = {k: self._gf(domain, transfer_p1(Y, tri, gf.vec.FV().NumPy(), Z)[0])
                      for k, gf in self.values.items()}
            self._frozen = (domain, values)
        return values

    def totals(self, domain=None) -> dict:
        """∫Ω c dx of each species on its current mesh."""
        import ngsolve as ng

        dom = self.domain if domain is None else domain
        vals = self.values if domain is None else self.values_on(domain)
        with dom.in_place():
            return {k: float(ng.Integrate(gf, dom.mesh)) for k, gf in vals.items()}

    # -- one step -------------------------------------------------------------------------------
    def step(self, dt: float, t_new: float, velocity=None, new_domain=None) -> dict:
        """Advance every species from the current mesh by `dt` (implicit Euler, moved frame).

        Parameters
        ----------
        dt : float
        t_new : float
            t^{n+1}, where the data are taken.
        velocity : ndarray, shape (nv, 2), optional
            v_h at the vertices of the current mesh (the step's Stokes velocity); None: the
            domain does not move.
        new_domain : MeshedDomain, optional
            The mesh of the next state, to carry the fields to (default: stay).

        Returns
        -------
        dict
            name -> ∫ c after the step (the transport's total, which the carry-over keeps).
        """
        import ngsolve as ng

        t0 = time.perf_counter()
        dom = self.domain
        mesh = dom.mesh
        self.time.Set(t_new)
        nv = mesh.nv
        vel = np.zeros((nv, 2)) if velocity is None else np.asarray(velocity, dtype=float)
        with dom.in_place():
            gv = ng.GridFunction(ng.VectorH1(mesh, order=1))
            gv.vec.FV().NumPy()[:] = np.concatenate([vel[:, 0], vel[:, 1]])
            F = ng.Id(2) + dt * ng.Grad(gv)
            J, Fit = ng.Det(F), ng.Inv(F).trans
            nu = ng.specialcf.normal(2)
            tau = ng.CoefficientFunction((-nu[1], nu[0]))
            stretch = ng.Norm(tau + dt * (ng.Grad(gv) * tau))  # |F τ|: ds of the moved boundary
            leaves = {"x": ng.x + dt * gv[0], "y": ng.y + dt * gv[1], "t": self.time, **self.values}
            s = self._arc_length(dom)
            new, totals = {}, {}
            for spec in self.specs:
                new[spec.name], totals[spec.name] = self._step_one(spec, mesh, dt, J, Fit, stretch, leaves, s)
            self._measure_peclet(dom, vel)
        if new_domain is None:
            self.values = new
        else:
            self._carry(new, totals, vel, dt, new_domain)
        self.current_totals = dict(totals)
        self._frozen = (None, None)
        self.seconds += time.perf_counter() - t0
        return totals

    def _step_one(self, spec, mesh, dt, J, Fit, stretch, leaves, s):
        import ngsolve as ng

        sp = _Species(spec, self.names)
        D = sp.cf(spec.D, leaves, "D")
        lam = sp.cf(spec.decay, leaves, "decay")
        P = sp.cf(spec.production, leaves, "production")
        dirichlet = "|".join(p for p, c in (("gamma1", spec.gamma1), ("gamma2", spec.gamma2)) if c.is_value)
        fes = ng.H1(mesh, order=1, dirichlet=dirichlet)
        c, phi = fes.TnT()
        # The mass terms lumped (vertex quadrature, exact for the P1 totals ∫ c J): no
        # undershoot below zero next to a source band on a coarse mesh.
        lumped = ng.dx(intrules={ng.TRIG: ng.IntegrationRule([(0, 0), (1, 0), (0, 1)], [1 / 6] * 3)})
        a = ng.BilinearForm(fes, symmetric=True)
        a += (c * phi + dt * lam * c * phi) * J * lumped
        if not (isinstance(spec.D, float) and spec.D == 0.0):
            a += dt * D * (Fit * ng.grad(c)) * (Fit * ng.grad(phi)) * J * ng.dx
        f = ng.LinearForm(fes)
        # Conservative: ∫ c⁰ φ on the old mesh (c dilutes as the tissue grows). Material:
        # ∫ c⁰ φ J, so that the value, not the amount, follows the tissue (dc/dt along v).
        f += self.values[spec.name] * phi * (1 if spec.conservative else J) * lumped
        if not (isinstance(spec.production, float) and spec.production == 0.0):
            f += dt * P * phi * J * ng.dx
        for part, cond in (("gamma1", spec.gamma1), ("gamma2", spec.gamma2)):
            if not cond.is_value and not (isinstance(cond.data, float) and cond.data == 0.0):
                g = sp.condition_cf(cond, leaves, s, part)
                f += dt * g * phi * stretch * ng.ds(part)
        a.Assemble()
        f.Assemble()
        gf = ng.GridFunction(fes)
        for part, cond in (("gamma1", spec.gamma1), ("gamma2", spec.gamma2)):
            if cond.is_value:
                gf.Set(sp.condition_cf(cond, leaves, s, part), ng.BND, definedon=mesh.Boundaries(part))
        r = f.vec.CreateVector()
        r.data = f.vec - a.mat * gf.vec
        # umfpack: 0.4 ms for 200 dofs here; NGSolve's sparsecholesky took 23 ms.
        gf.vec.data += a.mat.Inverse(fes.FreeDofs(), inverse="umfpack") * r
        if not np.all(np.isfinite(gf.vec.FV().NumPy())):
            from .errors import SolverError

            raise SolverError(f"the field {spec.name} is not finite after its step")
        total = float(ng.Integrate(gf * J, mesh))
        return gf, total

    def _arc_length(self, dom):
        """The normalised arc length s on Γ1 of the current mesh (a P1 GridFunction, zero elsewhere)."""
        arc = np.concatenate([[0.0], np.cumsum(dom.boundary.chords)])
        return self._gf(dom, dom.chord_interpolant(arc / arc[-1]))

    def _carry(self, new: dict, totals: dict, vel, dt, new_domain) -> None:
        """Interpolate the stepped fields onto the new mesh and correct ∫ c to the transport's total."""
        import ngsolve as ng

        Y = self.domain.vertex_coordinates() + dt * vel
        tri = self.domain.triangles()
        Z = new_domain.vertex_coordinates()
        worst = 0.0
        values = {}
        with new_domain.in_place():
            area = float(ng.Integrate(ng.CoefficientFunction(1.0), new_domain.mesh))
            for name, gf in new.items():
                vals, _ = transfer_p1(Y, tri, gf.vec.FV().NumPy(), Z)
                g = self._gf(new_domain, vals)
                m = float(ng.Integrate(g, new_domain.mesh))
                target = totals[name]
                scale = max(abs(target), abs(m))
                worst = max(worst, abs(m - target) / scale if scale > 0 else 0.0)
                if vals.min() >= 0 and m > 0 and target >= 0:
                    vals = vals * (target / m)
                else:
                    vals = vals + (target - m) / area
                values[name] = self._gf(new_domain, vals)
        self.remesh_errors.append(worst)
        self.domain, self.values = new_domain, values

    def _measure_peclet(self, dom, vel) -> None:
        speed = float(np.sqrt((vel**2).sum(1)).max()) if len(vel) else 0.0
        h = float(np.mean(dom.boundary.chords))
        for spec in self.specs:
            if isinstance(spec.D, float):
                self.peclet = max(self.peclet, peclet_number(h, speed, spec.D))
