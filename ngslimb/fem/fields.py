"""Morphogen fields on the growing bud: one step of each species, and its carry-over to the next mesh.

Each species c (``ngslimb.model.fieldspec``) solves, in conservative form on the moving domain,

    ∂c/∂t + ∇·(c v) = ∇·(D ∇c) − λ c + P     in Ω(t),
    D ∂c/∂ν = g1 (or c = g1) on Γ1,   D ∂c/∂ν = g2 (or c = g2) on Γ2,

with v the Stokes velocity of the step. The discretisation is H1 P1, Lagrangian: the
fields keep a mesh of their own (a mesh of the run, taken when they start), whose
vertices move with the tissue, so the transport term needs no stabilisation and a field
is not interpolated from step to step.

1. **The step.** The fields' mesh is in the position X ↦ X + d (d: the P1 displacement
   so far); the step moves it on by Δt v_h (v_h, the P1 velocity of the step's Stokes
   solve, interpolated where the vertices are). With G = I + ∇d, J = det G before and
   after the step (constant per triangle), basis functions that move with the vertices
   and Reynolds' transport theorem, d/dt ∫ c φ_i = ∫ (−D ∇c·∇φ_i − λ c φ_i + P φ_i) +
   ∫_∂Ω g φ_i, and the implicit Euler step is, on the fields' mesh,

       ∫ c¹ φ J¹ + Δt ∫ (D G¹⁻ᵀ∇c¹·G¹⁻ᵀ∇φ + λ c¹ φ) J¹ = ∫ c⁰ φ J⁰ + Δt ∫ P φ J¹ + Δt ∫_∂Ω g φ |G¹ τ| ds,

   the terms c φ lumped (vertex quadrature: exact for the totals, and no undershoot next
   to a source band; for a bud of revolution, every integral weighted by 2π r
   (``ngslimb.model.symmetry``), the consistent mass, which keeps the totals exact). The
   sum over i (the φ_i add up to 1) is the discrete balance d/dt ∫ c = ∫ (P − λc) + ∫_∂Ω g
   exactly; the boundary moves with the tissue, so the advective flux through Γ1 ((v·ν −
   V_n) c) is zero. D, λ, P are taken at the moved positions and t^{n+1}; the fields they
   read at state n (reactions linearised: λ(cⁿ) c^{n+1}). A field of ``form = "material"``
   (a property of the tissue, dc/dt = … along v, no dilution) has ∫ c⁰ φ J¹ on the right:
   with D = λ = P = 0 its vertex values never change.
2. **The state's mesh.** The Stokes solve of a state reads the fields interpolated onto
   its mesh (:meth:`FieldSet.values_on`); that copy is never stepped, so the
   interpolation does not accumulate.
3. **Carry-over.** Γ1's points move by Δt (v·ν) ν, the fields' mesh by Δt v: when their
   mesh's points on Γ1 have drifted by :attr:`FieldSet.DRIFT` mean chords from A0…AM,
   or its smallest angle has halved, the fields move onto the state's mesh: c is
   interpolated at its vertices (a vertex in the strip outside the moved mesh takes the
   nearest moved vertex's value), then corrected so that ∫ c equals the transport's total
   (scaled when c ≥ 0, positivity kept; shifted by a constant otherwise). Without
   sources and with zero flux ∫ c is then kept through every carry-over to round-off;
   the relative error before the correction is recorded (:attr:`FieldSet.remesh_errors`).

The boundary step and the field step are split (Lie splitting: the boundary moves with
the fields frozen, then the fields step with that step's first velocity): first order
in Δt.
"""

from __future__ import annotations

import logging
import time

import numpy as np

from ..errors import ParameterError, SolverError
from ..mesh.domain import triangle_quality
from ..model.expressions import compile_expression

__all__ = ["FieldSet", "transfer_p1", "peclet_number"]

log = logging.getLogger(__name__)


def transfer_p1(points, triangles, values, targets) -> tuple[np.ndarray, int]:
    """Values at `targets` of the P1 function with `values` at the vertices `points` of `triangles`.

    Targets outside the triangulation take the value of the nearest vertex.

    Parameters
    ----------
    points : ndarray, shape (nv, 2)
    triangles : ndarray of int, shape (ntri, 3)
    values : ndarray, shape (nv,) or (nv, k)
        One or k functions (one point search for all).
    targets : ndarray, shape (m, 2)

    Returns
    -------
    ndarray, shape (m,) or (m, k)
    int
        How many targets were outside.
    """
    from matplotlib.tri import TrapezoidMapTriFinder, Triangulation
    from scipy.spatial import cKDTree

    tri = Triangulation(points[:, 0], points[:, 1], triangles)
    finder = TrapezoidMapTriFinder(tri)
    k = finder(targets[:, 0], targets[:, 1])
    values = np.asarray(values, dtype=float)
    out = np.empty((len(targets),) + values.shape[1:])
    inside = k >= 0
    T = triangles[k[inside]]
    a, b, c = points[T[:, 0]], points[T[:, 1]], points[T[:, 2]]
    p = targets[inside]
    det = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])
    l1 = ((p[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (p[:, 1] - a[:, 1])) / det
    l2 = ((b[:, 0] - a[:, 0]) * (p[:, 1] - a[:, 1]) - (p[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])) / det
    if values.ndim > 1:
        l1, l2 = l1[:, None], l2[:, None]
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

    def __init__(self, specs, time=None, symmetry=None):
        import ngsolve as ng

        self.specs = tuple(specs)
        # The body (ngslimb.model.symmetry): a bud of revolution weights every integral by 2π r.
        self.symmetry = symmetry
        self.names = tuple(s.name for s in self.specs)
        self.time = ng.Parameter(0.0) if time is None else time
        self.domain = None
        self.values = {}
        self.remesh_errors = []
        self.peclet = 0.0
        self.seconds = 0.0
        self._frozen = (None, None)  # (mesh, values) of the fields carried to a stage's mesh
        self.current_totals = {}  # name -> ∫ c at the current state
        self.disp = np.zeros((0, 2))  # the fields' mesh vertices: where they moved with the tissue

    # -- values -----------------------------------------------------------------------------
    def _gf(self, domain, vec=None):
        import ngsolve as ng

        gf = ng.GridFunction(ng.H1(domain.mesh, order=1))
        if vec is not None:
            gf.vec.FV().NumPy()[:] = vec
        return gf

    def positions(self) -> np.ndarray:
        """Where the vertices of the fields' mesh are now (it moves with the tissue), shape (nv, 2)."""
        return self.domain.vertex_coordinates() + self.disp

    def _moved(self) -> bool:
        return bool(np.any(self.disp))

    def start(self, domain, t: float = 0.0) -> None:
        """The initial values on the first mesh (interpolated at its vertices)."""

        X = domain.vertex_coordinates()
        values = {}
        for spec in self.specs:
            init = spec.initial
            if isinstance(init, float):
                vals = np.full(len(X), init)
            else:
                e = compile_expression(init, {"x": 0.0, "y": 0.0}, name=f"fields.{spec.name}.initial")
                vals = np.broadcast_to(e.evaluate(x=X[:, 0], y=X[:, 1]), (len(X),)).astype(float)
            values[spec.name] = self._gf(domain, vals)
        self._settle(domain, values)
        self.current_totals = self.totals()

    def _settle(self, domain, values) -> None:
        """The fields now live on `domain`'s mesh, in its position."""

        self.domain, self.values = domain, values
        self.disp = np.zeros((domain.nv, 2))
        angle, _ = triangle_quality(domain.vertex_coordinates(), domain.triangles())
        self._angle0 = float(angle.min())
        self._frozen = (None, None)

    def rebase(self, domain) -> None:
        """Carry the current values to another mesh of the same state, ∫ c kept."""
        totals = self.totals()
        self._carry(self.values, totals, domain)
        self.current_totals = totals

    def values_on(self, domain) -> dict:
        """The current values on `domain`'s mesh: the fields themselves on their own mesh (in its
        position), else interpolated (frozen values for a solve, kept for that mesh). Before
        :meth:`start`, the initial values on `domain`."""
        if self.domain is None:
            self.start(domain)  # the first mesh of a run: the initial values
        if domain is self.domain and not self._moved():
            return self.values
        mesh, values = self._frozen
        if mesh is not domain:
            Y, tri, Z = self.positions(), self.domain.triangles(), domain.vertex_coordinates()
            names = list(self.values)
            carried = transfer_p1(Y, tri, np.stack([self.values[k].vec.FV().NumPy() for k in names], 1), Z)[0]
            values = {k: self._gf(domain, carried[:, i]) for i, k in enumerate(names)}
            self._frozen = (domain, values)
        return values

    def _map(self, disp):
        """Grad, det and the GridFunction of the map X ↦ X + disp from the fields' mesh (P1); the det
        times the body's density at the moved point (2π r for a bud of revolution)."""
        import ngsolve as ng

        gd = ng.GridFunction(ng.VectorH1(self.domain.mesh, order=1))
        gd.vec.FV().NumPy()[:] = np.concatenate([disp[:, 0], disp[:, 1]])
        G = ng.Id(2) + ng.Grad(gd)
        return gd, G, self._weighted(ng.Det(G), ng.y + gd[1])

    def _weighted(self, cf, y):
        """`cf` times the body's density at height `y` (itself for a planar body)."""
        rho = None if self.symmetry is None else self.symmetry.density(y)
        return cf if rho is None else cf * rho

    def totals(self) -> dict:
        """∫Ω c dx of each species, over the fields' mesh in its present position."""
        import ngsolve as ng

        with self.domain.in_place():
            J = self._map(self.disp)[2] if self._moved() else self._weighted(1.0, ng.y)
            return {k: float(ng.Integrate(gf * J, self.domain.mesh)) for k, gf in self.values.items()}

    # -- one step -------------------------------------------------------------------------------
    def step(self, dt: float, t_new: float, velocity=None, new_domain=None, velocity_domain=None) -> dict:
        """Advance every species by `dt` (implicit Euler, in the frame that moves with the tissue).

        Parameters
        ----------
        dt : float
        t_new : float
            t^{n+1}, where the data are taken.
        velocity : ndarray, shape (nv, 2), optional
            v_h at the vertices of `velocity_domain` (default: of the fields' mesh where it is
            now); None: the tissue does not move.
        new_domain : MeshedDomain, optional
            The mesh of the next state: the fields move to it when their own mesh has
            drifted from Γ1 or degraded (:meth:`needs_new_mesh`).
        velocity_domain : MeshedDomain, optional
            The mesh `velocity` is given on (the step's Stokes solve).

        Returns
        -------
        dict
            name -> ∫ c after the step (the transport's total, which a carry-over keeps).
        """
        import ngsolve as ng

        t0 = time.perf_counter()
        dom = self.domain
        mesh = dom.mesh
        self.time.Set(t_new)
        Y = self.positions()
        if velocity is None:
            vel = np.zeros_like(Y)
        elif velocity_domain is None or (velocity_domain is dom and not self._moved()):
            vel = np.asarray(velocity, dtype=float)
        else:  # the Stokes velocity where the fields' vertices are now
            X, tri = velocity_domain.vertex_coordinates(), velocity_domain.triangles()
            vel = transfer_p1(X, tri, np.asarray(velocity, dtype=float), Y)[0]
        with dom.in_place():
            _, G0, J0 = self._map(self.disp)
            gd, G1, J1 = self._map(self.disp + dt * vel)
            Fit = ng.Inv(G1).trans
            nu = ng.specialcf.normal(2)
            tau = ng.CoefficientFunction((-nu[1], nu[0]))
            # ds of the moved boundary over ds of the fields' mesh (times 2π r for a bud of revolution)
            stretch = self._weighted(ng.Norm(G1 * tau), ng.y + gd[1])
            leaves = {"x": ng.x + gd[0], "y": ng.y + gd[1], "t": self.time, **self.values}
            s = self._arc_length(dom, Y + dt * vel)
            new, totals = {}, {}
            for spec in self.specs:
                new[spec.name], totals[spec.name] = self._step_one(spec, mesh, dt, (J0, J1), Fit, stretch, leaves, s)
            self._measure_peclet(dom, vel)
        self.disp = self.disp + dt * vel
        self.values = new
        self._frozen = (None, None)
        if new_domain is not None and self.needs_new_mesh(new_domain):
            self._carry(new, totals, new_domain)
        self.current_totals = dict(totals)
        self.seconds += time.perf_counter() - t0
        return totals

    #: The fields move to the state's new mesh when their own mesh's points on Γ1 are this
    #: many mean chords away from A0…AM, or its smallest angle has halved.
    DRIFT = 0.05

    def needs_new_mesh(self, domain) -> bool:
        """Whether the fields' mesh, moved with the tissue, no longer fits `domain` (the state's mesh)."""

        b = domain.boundary
        if b.M != self.domain.boundary.M:
            return True
        Y = self.positions()
        on = self.domain.meshed  # the points on the mesh (the meridian half of a bud of revolution)
        drift = np.abs(Y[self.domain.vertex_of[on]] - b.points[on]).max() / b.chords.mean()
        angle, area = triangle_quality(Y, self.domain.triangles())
        return bool(drift > self.DRIFT or angle.min() < 0.5 * self._angle0 or area.min() <= 0)

    def _step_one(self, spec, mesh, dt, Js, Fit, stretch, leaves, s):
        import ngsolve as ng

        J0, J = Js  # det of the map to the fields' positions before and after the step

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
        if self.symmetry is not None and self.symmetry.weighted:
            # Weighted by 2π r the vertex rule is no longer exact for the totals ∫ c J (quadratic per
            # triangle) and would break their balance: the consistent mass keeps it.
            lumped = ng.dx
        a = ng.BilinearForm(fes, symmetric=True)
        a += (c * phi + dt * lam * c * phi) * J * lumped
        if not (isinstance(spec.D, float) and spec.D == 0.0):
            a += dt * D * (Fit * ng.grad(c)) * (Fit * ng.grad(phi)) * J * ng.dx
        f = ng.LinearForm(fes)
        # Conservative: ∫ c⁰ φ on the old mesh (c dilutes as the tissue grows). Material:
        # ∫ c⁰ φ J, so that the value, not the amount, follows the tissue (dc/dt along v).
        f += self.values[spec.name] * phi * (J0 if spec.conservative else J) * lumped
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

            raise SolverError(f"the field {spec.name} is not finite after its step")
        total = float(ng.Integrate(gf * J, mesh))
        return gf, total

    def _arc_length(self, dom, Y):
        """The normalised arc length s along Γ1 of the fields' mesh at positions Y (a P1 GridFunction)."""
        A = Y[dom.vertex_of]
        A[dom.mirrored, 1] *= -1.0  # the mirror half of a bud of revolution
        arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(A, axis=0).T))])
        return self._gf(dom, dom.chord_interpolant(arc / arc[-1]))

    def _carry(self, new: dict, totals: dict, new_domain) -> None:
        """Interpolate the fields onto the new mesh and correct ∫ c to the transport's total."""
        self._carry_from(self.positions(), self.domain.triangles(),
                         {name: gf.vec.FV().NumPy() for name, gf in new.items()}, totals, new_domain)

    def mark(self) -> tuple:
        """The present state of the fields, to go back to with :meth:`back_to` (the step a run drops when
        the user interrupts it). Cheap: a step replaces the values, it never changes them in place."""
        return (self.domain, self.values, self.disp, self._frozen, dict(self.current_totals),
                getattr(self, "_angle0", None))

    def back_to(self, mark: tuple) -> None:
        """The state of :meth:`mark` again."""
        self.domain, self.values, self.disp, self._frozen, self.current_totals, self._angle0 = mark

    def snapshot(self) -> dict:
        """The fields as plain arrays, for a checkpoint: their mesh in its present position
        (``points``, ``triangles``), ``values`` {name: (nv,)} and ``totals`` {name: ∫ c}."""
        return {"points": self.positions(), "triangles": self.domain.triangles(),
                "values": {k: gf.vec.FV().NumPy().copy() for k, gf in self.values.items()},
                "totals": dict(self.current_totals)}

    def restore(self, snap: dict, domain) -> None:
        """Go on from a :meth:`snapshot` (a resumed run): its values carried onto `domain`'s mesh,
        ∫ c corrected to the snapshot's totals (as at a carry-over)."""
        self.start(domain)
        missing = set(self.names) - set(snap["values"])
        if missing:
            raise ParameterError(f"the checkpoint has no values of the fields {sorted(missing)}")
        self._carry_from(snap["points"], snap["triangles"], {k: snap["values"][k] for k in self.names},
                         snap["totals"], domain)
        self.current_totals = self.totals()

    def _carry_from(self, Y, tri, new: dict, totals: dict, new_domain) -> None:
        """P1 values `new` {name: (nv,)} on the triangulation (Y, tri) onto `new_domain`'s mesh, ∫ c
        corrected to `totals`."""
        import ngsolve as ng

        Z = new_domain.vertex_coordinates()
        worst = 0.0
        values = {}
        with new_domain.in_place():
            area = float(ng.Integrate(self._weighted(ng.CoefficientFunction(1.0), ng.y), new_domain.mesh))
            for name, vec in new.items():
                vals, _ = transfer_p1(Y, tri, vec, Z)
                g = self._gf(new_domain, vals)
                m = float(ng.Integrate(self._weighted(g, ng.y), new_domain.mesh))
                target = totals[name]
                scale = max(abs(target), abs(m))
                worst = max(worst, abs(m - target) / scale if scale > 0 else 0.0)
                if vals.min() >= 0 and m > 0 and target >= 0:
                    vals = vals * (target / m)
                else:
                    vals = vals + (target - m) / area
                values[name] = self._gf(new_domain, vals)
        self.remesh_errors.append(worst)
        self._settle(new_domain, values)

    def _measure_peclet(self, dom, vel) -> None:
        speed = float(np.sqrt((vel**2).sum(1)).max()) if len(vel) else 0.0
        h = float(np.mean(dom.boundary.chords))
        for spec in self.specs:
            if isinstance(spec.D, float):
                self.peclet = max(self.peclet, peclet_number(h, speed, spec.D))
