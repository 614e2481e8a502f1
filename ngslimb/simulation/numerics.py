"""A run's numerics, composed from the option registries and checked together.

:func:`compose` turns a scene's ``[numerics]`` section into a :class:`Numerics`: one
small object per option axis, each looked up in its registry (which checks the
name and suggests the closest one), then asked whether it can run with the
others. Only combinations that cannot work are refused, with the reason:

* the element (``ELEMENTS``): Taylor–Hood and Scott–Vogelius P3 need the curved geometry;
* the surface tension (``TENSION``): semi-implicit needs an integrator made of Euler
  steps (``euler``, ``ex2``, ``ex3``, ``ex12``, ``ex23``) and a γ that does not depend
  on s;
* the motion (``MOTIONS``): the flux motion needs the polygon.

Every other combination of element, order, geometry, boundary representation, κ
source, surface tension, integrator, mesher, point management and linear solver
runs. This module imports no NGSolve: scenes are validated with it.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass

from ..curve.curvature import CURVES
from ..curve.redistribute import POINTS, PointMode, check_band, check_turning, point_manager
from ..errors import ParameterError
from ..fem.element import ELEMENTS, Element
from ..fem.inverse import LinearSolver, linear_solver
from ..fem.kappa_at import KAPPA, KappaSource
from ..fem.skin import SKINS
from ..fem.stokes import StokesSolver
from ..fem.surface_tension import TENSION, SurfaceTension
from ..mesh.curved import Geometry, geometry_of
from ..mesh.domain import MeshSettings
from ..mesh.mesh_size import MESH_SIZES
from ..mesh.remesh import MESHERS
from ..model.symmetry import Symmetry, symmetry_of
from ..stepping.base import chord_limit
from ..stepping.integrator import INTEGRATORS, get_integrator, integrator_options
from ..stepping.motion import MOTIONS, Motion
from .guards import guards_for

__all__ = ["Numerics", "compose", "Schedule"]


#: The integrators made of Euler steps alone, which semi-implicit surface tension can take.
_EULER_STEPPERS = tuple(n for n, c in INTEGRATORS.items() if getattr(c, "linearly_implicit", False))


@dataclass(frozen=True)
class Numerics:
    """The composed numerics of a run (see :func:`compose`).

    Attributes
    ----------
    element : Element
    order : int
        The element's velocity order.
    geometry : Geometry
        The polygon or curved elements of the geometry order the element asks for.
    curve : str
        The boundary representation used wherever the run needs κ or ν.
    kappa : KappaSource
    tension : SurfaceTension
    skin : Skin
        The condition on Γ1 (``ngslimb.fem.skin``).
    integrator : type[Integrator]
    integrator_options : dict
        Keyword options of the integrator (rtol, atol for the adaptive ones).
    mesher : registry entry of ``meshers.MESHERS``
    mesh : MeshSettings
        The one set of mesh settings both meshers use.
    points : PointMode
    motion : Motion
        How the points follow the velocity (27).
    chord_band : tuple or None
    chord_turning : float
        0, or the factor of ``numerics.chord_turning`` (the points follow the bends, ``ngslimb.curve.redistribute``).
    solver : LinearSolver
    guards : tuple of Guard
    dt, t_end : float
    mesh_size : registry entry of ``sizing.MESH_SIZES``
        How each new mesh is sized: uniformly, or graded by an estimate of the last solve.
    symmetry : Symmetry
        The body the outline is a section of (``shape.symmetry``, ``ngslimb.model.symmetry``).
    max_chord_change : float
        The largest change of a chord in one step, relative to its length (0: no
        limit); see ``Integrator.max_chord_change``.
    """

    element: Element
    order: int
    geometry: Geometry
    curve: str
    kappa: KappaSource
    tension: SurfaceTension
    skin: object
    integrator: type
    integrator_options: dict
    mesher: object
    mesh: MeshSettings
    points: PointMode
    motion: Motion
    chord_band: tuple | None
    solver: LinearSolver
    guards: tuple
    dt: float
    t_end: float
    max_chord_change: float = 0.5
    chord_turning: float = 0.0
    mesh_size: object = MESH_SIZES["uniform"]
    symmetry: Symmetry = symmetry_of("planar")

    # -- what a run builds from them ----------------------------------------------------
    def make_sizing(self):
        """A run's sizing: ``observe(solution)`` after each solve, ``field()`` for the next mesh
        (``ngslimb.mesh.mesh_size``)."""
        return self.mesh_size.make(self.order, split=self.mesh.split)

    def make_mesher(self, sizing=None):
        """The mesher of a run: ``domain(boundary, timings=None)`` and ``nremesh``; each new mesh gets the local
        sizes of `sizing` (:meth:`make_sizing`), if given."""
        return self.mesher.make(self.mesh, sizing)

    def make_solver(self, physics):
        """The :class:`~ngslimb.fem.stokes.StokesSolver` of these numerics."""

        return StokesSolver(physics, element=self.element.name, order=self.order, inverse=self.solver,
                            kappa_at=self.kappa.name, surface_tension=self.tension.name, skin=self.skin.name,
                            symmetry=self.symmetry.name)

    def make_point_manager(self, b_initial):
        """``manage(b) -> (b, changed)`` after each step, or None (see ``ngslimb.curve.redistribute``)."""
        manage = point_manager(self.points, self.chord_band or [], self.curve, b_initial, self.chord_turning)
        return self.symmetry.managed(manage, self.curve, self.points.spacing)

    def schedule(self, times=()) -> "Schedule":
        """The steps of a run: fixed (N steps ending exactly at t_end) or adaptive; with `times`
        (``output.times``), landing exactly on each of them too."""
        return Schedule(self.t_end, self.dt, self.integrator.adaptive,
                        tuple(float(t) for t in times if 0 < t < self.t_end), land_end=self.t_end in times)

    def cost(self, boundary) -> dict:
        """About how big a run's solves are, from the cost models of the element and integrator.

        Returns ``triangles`` (an equilateral mesh of the settings' size), ``unknowns``
        (the element's unknowns per triangle times that) and ``solves_per_step`` (the
        integrator's stages; with semi-implicit surface tension an extrapolation scheme
        solves once per Euler sub-step).
        """
        h = self.mesh.size(boundary)
        triangles = boundary.area / (math.sqrt(3) / 4 * h * h)
        stages = self.integrator.stages
        if self.tension.implicit and hasattr(self.integrator, "sequence"):
            stages = sum(self.integrator.sequence)
        return {"triangles": triangles, "unknowns": triangles * self.element.unknowns_per_triangle(self.order),
                "solves_per_step": stages}

    def describe(self) -> str:
        """One line: the choice on every axis."""
        geo = self.geometry.name + (f" {self.geometry.order}" if self.geometry.curved else "")
        return (f"{self.element.name} {self.order}, {geo}, {self.curve} curvature at {self.kappa.name}, "
                f"{self.tension.name} surface tension, {self.integrator.name}, {self.mesher.name} meshing"
                + ("" if not self.mesh_size.graded else f" graded by the {self.mesh_size.name}")
                + f", points {self.points.name}, {self.motion.name} motion, {self.solver.name}"
                + ("" if self.skin.name == "paper" else f", {self.skin.name} skin"))


def compose(numerics: Mapping, *, gamma_uses_s: bool = False, integrator=None, solver=None,
            symmetry="planar") -> Numerics:
    """The :class:`Numerics` of a scene's numerics section, checked.

    Parameters
    ----------
    numerics : mapping
        The keys of ``[numerics]`` (all present, as a Scene holds them).
    gamma_uses_s : bool
        Whether physics.gamma depends on the arc length s.
    integrator : str or Integrator subclass, optional
        Overrides ``numerics.integrator`` (a class is used as it is).
    solver : str, LinearSolver or callable ``solver(K, b) -> x``, optional
        Overrides ``numerics.inverse`` (``ngslimb.fem.inverse.linear_solver``).
    symmetry : str
        ``shape.symmetry``: "planar" or "axisymmetric" (``ngslimb.model.symmetry``).

    Raises
    ------
    ParameterError
        For an unknown name (with the closest known one), a bad value, or a
        combination that cannot work (naming the keys and why).
    """
    n = numerics
    element = ELEMENTS.lookup(n["element"])
    order = element.order_of(n["order"])
    curved = bool(n["curved"])
    CURVES.lookup(n["curvature"])
    integ = get_integrator(n["integrator"] if integrator is None else integrator)
    tension = TENSION.lookup(n["surface_tension"])
    motion = MOTIONS.lookup(n["motion"])
    sym = symmetry_of(symmetry)
    reasons = (element.refuses(order, curved), tension.refuses(integ, gamma_uses_s, _EULER_STEPPERS),
               motion.refuses(curved), sym.refuses(tension=tension.name, motion=motion.name))
    for reason in reasons:
        if reason:
            raise ParameterError(reason)
    geometry = geometry_of(element.geometry_order(order, curved))
    maxh = None if n["maxh"] == "auto" else n["maxh"]
    mesh = MeshSettings(n_axis=n["n_axis"], maxh=maxh, geometry_order=geometry.order, curve=n["curvature"],
                        whole_chords=element.whole_chords, split=element.split, passes=n["mesh_passes"],
                        symmetry=sym.name)
    for key in ("dt", "t_end"):
        if not (isinstance(n[key], (int, float)) and math.isfinite(n[key]) and n[key] > 0):
            raise ParameterError(f"numerics.{key} must be positive, got {n[key]!r}")
    if n["min_gap"] < 0:
        raise ParameterError(f"numerics.min_gap must be >= 0 (0 switches the check off), got {n['min_gap']!r}")
    return Numerics(
        element=element, order=order, geometry=geometry, curve=n["curvature"], kappa=KAPPA.lookup(n["kappa_at"]),
        tension=tension, skin=SKINS.lookup(n["skin"]), integrator=integ,
        integrator_options=integrator_options(integ, rtol=n["rtol"], atol=n["atol"], first_step=n["first_step"]),
        mesher=MESHERS.lookup(n["remesh"]), mesh=mesh, points=POINTS.lookup(n["redistribute"]),
        motion=motion,
        chord_band=check_band(n["chord_band"]), chord_turning=check_turning(n["chord_turning"]),
        solver=linear_solver(n["inverse"] if solver is None else solver),
        guards=guards_for(n),
        dt=float(n["dt"]), t_end=float(n["t_end"]),
        max_chord_change=chord_limit(n["max_chord_change"]), mesh_size=MESH_SIZES.lookup(n["mesh_size"]),
        symmetry=sym,
    )


@dataclass(frozen=True)
class Schedule:
    """The steps of a run.

    Fixed step: ``N`` steps of ``dt``, the last one shortened so that the run ends
    exactly at t_end. Adaptive: until t_end, ``N`` is None. With `stops` (the times of
    ``output.times`` inside (0, t_end)), the run lands exactly on each: a fixed-step run
    steps from stop to stop as it would to t_end (the last step of each stretch
    shortened), an adaptive one shortens the step that would pass one.
    """

    t_end: float
    dt: float
    adaptive: bool
    stops: tuple = ()
    land_end: bool = False  # t_end is one of output.times: a fixed run's last step lands on it exactly too

    @functools.cached_property
    def _stretches(self) -> list[tuple[int, float, float]]:
        """Fixed steps: (steps so far at its end, its last step's size, its end time) per stretch between stops."""
        out, n, a = [], 0, 0.0
        for b in (*self.stops, self.t_end):
            N, last = step_count(b - a, self.dt)
            n += N
            out.append((n, last, b))
            a = b
        return out

    @property
    def N(self) -> int | None:
        """The number of steps (None for an adaptive run)."""
        return None if self.adaptive else self._stretches[-1][0]

    def step_size(self, n: int) -> float | None:
        """The size of step n + 1 (None for an adaptive run: the integrator proposes it)."""
        if self.adaptive:
            return None
        end, last, _ = next(s for s in self._stretches if n < s[0])
        return last if n == end - 1 else self.dt

    def landing(self, n: int, t: float) -> float | None:
        """The stop that step n + 1, from time t, is to land on exactly (None: t_end or nowhere)."""
        if not self.stops and not self.land_end:
            return None
        if self.adaptive:
            return next((s for s in self.stops if s > t), None)
        end, _, b = next(s for s in self._stretches if n < s[0])
        return b if n == end - 1 and (b < self.t_end or self.land_end) else None

    def done(self, n: int, t: float) -> bool:
        """Whether the run has arrived after n steps at time t."""
        return t >= self.t_end if self.adaptive else n >= self.N


def step_count(t_end: float, dt: float) -> tuple[int, float]:
    """Number of steps and the last step's size, so that N steps end exactly at t_end."""
    ratio = t_end / dt
    N = round(ratio)
    if N >= 1 and abs(ratio - N) <= 1e-9 * ratio:
        return N, dt
    N = math.ceil(ratio)
    return N, t_end - (N - 1) * dt
