"""The right-hand side of the boundary motion (12), (27): mesh, Stokes solve, normal velocity.

A :class:`RightHandSide` is what the integrators call, ``rhs(t, boundary[, dt])``:
it meshes the boundary (with the run's mesher), solves (18)–(25) and returns the
point velocities of the run's motion (``ngslimb.stepping.motion``: (v_h(A_i)·ν_i) ν_i of (27) by default). It
keeps the first solve on each boundary object of the current step
(:meth:`RightHandSide.solved`), so the loop hands a state's mesh, solution and growth
integral to the observers without solving again, and an FSAL pair's last stage is
its next step's first.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..curve.boundary import Boundary

__all__ = ["Solve", "RightHandSide"]


@dataclass(frozen=True, eq=False)
class Solve:
    """One solve of a run: the state it was on and what it gave.

    Attributes
    ----------
    boundary : Boundary
    t : float
    domain : MeshedDomain
    solution : StokesSolution or None
    growth : float
        ∫Ω S dx on this state (the growth integral of the mass balance).
    """

    boundary: Boundary
    t: float
    domain: object
    solution: object
    growth: float


class RightHandSide:
    """Point velocities of a boundary, one mesh and one Stokes solve per call.

    Parameters
    ----------
    physics : Physics
    numerics : Numerics
        The run's composed numerics (mesher, solver, representation).
    timings : dict, optional
        Seconds per phase are added here ("spline", "geometry", "meshing", "spaces",
        "assembly", "solve").

    Attributes
    ----------
    uses_dt : bool
        True when a solve depends on the step it is taken for (semi-implicit surface
        tension); the integrators then call ``rhs(t, boundary, dt)``.
    mesher
        The run's mesher (``nremesh`` counts its meshes).
    """

    def __init__(self, physics, numerics, timings: dict | None = None):
        self.physics = physics
        self.curve = numerics.curve
        self.motion = numerics.motion
        self.symmetry = numerics.symmetry
        self.sizing, self.graded = numerics.make_sizing(), numerics.mesh_size.graded
        self.mesher = numerics.make_mesher(self.sizing)
        self.solver = numerics.make_solver(physics)
        self.uses_dt = numerics.tension.implicit
        self.dt = numerics.dt  # the step size of a solve that is not part of a step
        self.timings = {} if timings is None else timings
        self._solves: list[Solve] = []

    def capillary_time(self, boundary: Boundary) -> float | None:
        """μh/γ for the shortest chord h, the time scale of an explicit step's stability limit.

        None where it does not apply: semi-implicit surface tension, or μ or γ not constants.
        """
        ph = self.physics
        if self.uses_dt or not (ph.mu_is_constant and ph.gamma_is_constant):
            return None
        return ph.mu * float(boundary.chords.min()) / ph.gamma  # γ > 0: Physics checks it

    def __call__(self, t: float, boundary: Boundary, dt: float | None = None) -> np.ndarray:
        """The velocity of each point, shape (M + 1, 2): (v_h(A_i)·ν_i) ν_i of (27) by default (``numerics.motion``)."""
        solve = self.solve(t, boundary, dt)
        return self.motion.velocity(solve.solution, boundary, boundary.curve(self.curve).normal)

    def solve(self, t: float, boundary: Boundary, dt: float | None = None, mesh_only: bool = False,
              growth: bool = True) -> Solve:
        """Mesh and solve one state (or only mesh it); the first solve of each boundary is kept.

        A state meshed only (for the fields carried to it) is solved on that mesh, and keeps
        its growth integral if it has one; ``growth=False`` leaves it to a later call.
        """
        tm = self.timings
        t0 = time.perf_counter()
        curve = boundary.curve(self.curve)
        tm["spline"] = tm.get("spline", 0.0) + time.perf_counter() - t0
        kept = self.solved(boundary)
        known = np.nan
        if kept is not None and kept.solution is None and kept.domain is not None:
            # Meshed only, for the fields carried to it (ngslimb.fem.fields): solve on that mesh.
            domain, known = kept.domain, kept.growth
            self._solves.remove(kept)
        else:
            domain = self.mesher.domain(boundary, timings=tm)
        sol = None
        if not mesh_only:
            sol = self.solver.solve(domain, t, curve=curve, dt=self.dt if dt is None else dt)
            for k, v in sol.timings.items():
                tm[k] = tm.get(k, 0.0) + v
            if self.graded:
                self.sizing.observe(sol)  # the next mesh's local sizes come from it
                tm["sizing"] = self.sizing.seconds
        first = self.solved(boundary) is None
        # The growth integral now, while a moving mesh is in this state's position.
        if first and np.isnan(known) and growth:
            known = self.growth_integral(boundary, domain, t)
        record = Solve(boundary, t, domain, sol, known if first else np.nan)
        if first:
            self._solves.append(record)
        return record

    def solved(self, boundary: Boundary) -> Solve | None:
        """The first solve on this very boundary object in the current step, or None."""
        return next((s for s in self._solves if s.boundary is boundary), None)

    def keep_only(self, boundary: Boundary) -> None:
        """Forget the solves of the step just taken, except the one on `boundary` (the new state);
        tell the mesher that a step ended."""
        self._solves = [s for s in self._solves if s.boundary is boundary][:1]
        self.mesher.new_step()

    def growth_integral(self, boundary: Boundary, domain, t: float) -> float:
        """∫Ω S dx: S |Ω_h| for a constant S, else a quadrature on the state's mesh (|Ω| and ∫ over the
        body: a volume for a body of revolution, ``ngslimb.model.symmetry``)."""
        ph = self.physics
        if ph.S_is_constant:
            return ph.S * self.symmetry.measure(boundary.points)
        import ngsolve

        ph.time.Set(t)
        if ph.fields_read:
            ph.bind(domain)
        return float(ngsolve.Integrate(self.symmetry.integral(ph.S_cf()), domain.mesh))
