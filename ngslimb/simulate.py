"""The growth loop: remesh, solve, move, record (SPEC §3).

:func:`simulate` runs a :class:`~ngslimb.scenes.Scene` and returns a :class:`Result`.
It never raises for a run that goes wrong: a boundary that becomes invalid, a
mesher or solver failure, a non-finite velocity each end the run with
``status = "failed"`` and a message naming the step, the time and the reason, and
everything computed up to then is kept. Only invalid input raises (ParameterError).
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np

from .boundary import Boundary
from .errors import NgslimbError
from .integrators import get_integrator, integrator_options
from .meshing import check_mesh_size, mesh_domain
from .scenes import Scene
from .stokes import StokesSolver

__all__ = ["simulate", "solve_state", "Result", "Frame", "Observer", "Checkpoint", "PHASES"]

log = logging.getLogger(__name__)

#: Phases of a step, in the order they happen (``Result.timings`` keys).
PHASES = ("spline", "geometry", "meshing", "spaces", "assembly", "solve", "move")

# Runs of up to this many steps save the boundary at every step by default.
MAX_SAVED = 2000


@dataclass(eq=False)
class Result:
    """What a run computed.

    Attributes
    ----------
    scene : Scene
        The scene that was run.
    status : str
        "finished" (t_end reached), "stopped" (by the callback) or "failed".
    message : str
        Why it ended; for a failure: the step, the time and the reason.
    t : ndarray, shape (K,)
        Times of the saved boundaries.
    steps : ndarray of int, shape (K,)
        Step numbers of the saved boundaries.
    boundaries : ndarray, shape (K, M + 1, 2)
        Saved boundaries A0…AM.
    t_all : ndarray, shape (nsteps + 1,)
        Time at every step.
    area : ndarray, shape (nsteps + 1,)
        Polygon area |Ω_h| at every step.
    area_expected : ndarray, shape (nsteps + 1,)
        |Ω(0)| + ∫ (∫Ω S dx) dt along the computed run (trapezoid rule in time):
        what mass balance d|Ω|/dt = ∫Ω S dx predicts.
    mesh_vertices, mesh_triangles : ndarray of int, shape (nsteps + 1,)
        Size of the mesh of each step's boundary.
    nsteps, nsolves : int
        Steps taken; Stokes solves (right-hand-side evaluations).
    wall_time : float
        Seconds for the whole call, set-up included.
    checkpoint : Checkpoint
        The last state reached, to go on from with ``simulate(..., resume=...)``.
    loop_time : float
        Seconds in the time loop.
    timings : dict
        Seconds per phase (keys ``PHASES``), summed over the run.
    npoints : ndarray of int, shape (K,)
        Points in each saved boundary (M + 1). With point management M may change
        during a run; ``boundaries`` then holds each boundary padded with NaN rows.
    managed : int
        Steps after which point management re-placed the points.
    meshes : int
        Meshes Netgen built (one per solve by default; fewer with a moving mesh).
    """

    scene: Scene
    status: str = "running"
    message: str = ""
    t: np.ndarray = None
    steps: np.ndarray = None
    boundaries: np.ndarray = None
    t_all: np.ndarray = None
    area: np.ndarray = None
    area_expected: np.ndarray = None
    mesh_vertices: np.ndarray = None
    mesh_triangles: np.ndarray = None
    nsteps: int = 0
    nsolves: int = 0
    wall_time: float = 0.0
    loop_time: float = 0.0
    timings: dict = field(default_factory=dict)
    checkpoint: "Checkpoint" = None
    npoints: np.ndarray = None
    managed: int = 0
    meshes: int = 0

    @property
    def success(self) -> bool:
        """True if the run reached t_end."""
        return self.status == "finished"

    @property
    def ms_per_step(self) -> float:
        """Mean wall time of a step in the loop, milliseconds."""
        return 1e3 * self.loop_time / max(self.nsteps, 1)

    @property
    def final_boundary(self) -> np.ndarray:
        """A0…AM at the last step reached, shape (M + 1, 2)."""
        return self.boundary_at(-1)

    def boundary_at(self, k: int) -> np.ndarray:
        """Saved boundary k without padding, shape (M_k + 1, 2)."""
        return self.boundaries[k][: self.npoints[k]]


def _step_count(t_end: float, dt: float) -> tuple[int, float]:
    """Number of steps and the last step's size, so that N steps end exactly at t_end."""
    ratio = t_end / dt
    N = round(ratio)
    if N >= 1 and abs(ratio - N) <= 1e-9 * ratio:
        return N, dt
    N = math.ceil(ratio)
    return N, t_end - (N - 1) * dt


@dataclass(frozen=True, eq=False)
class Frame:
    """One state of a run, handed to observers (output writers, progress bars).

    Attributes
    ----------
    step : int
        Step number n of this state (0 = the initial boundary).
    t : float
        Time tⁿ.
    dt : float
        Size of the step taken from this state (0 for the last state).
    boundary : Boundary
        Γ1(tⁿ).
    domain : MeshedDomain or None
        Its mesh (None if it could not be meshed).
    solution : StokesSolution or None
        The Stokes solution at this state (None if not computed).
    area, area_expected : float
        |Ω_h(tⁿ)| and the mass-balance prediction.
    ms : float
        Wall time of the step taken from this state, milliseconds (0 for the last state).
    """

    step: int
    t: float
    dt: float
    boundary: Boundary
    domain: object
    solution: object
    area: float
    area_expected: float
    ms: float


@dataclass(frozen=True)
class Checkpoint:
    """Where a stopped run can go on from: step, time, points and the expected area then."""

    step: int
    t: float
    points: np.ndarray
    area_expected: float
    area0: float


class Observer:
    """Receives the states of a run. Subclasses override what they need."""

    def start(self, scene: Scene, checkpoint: Checkpoint | None) -> None:
        """Called once before the first step."""

    def frame(self, frame: Frame) -> None:
        """Called for every state, the initial and the last included."""

    def finish(self, result: "Result") -> None:
        """Called once at the end, whatever the status."""


def simulate(scene: Scene, *, integrator=None, callback=None, observers=(), resume: Checkpoint | None = None,
             **numerics) -> Result:
    """Run a scene: a new mesh and a Stokes solve per stage, the boundary moved by (27).

    Parameters
    ----------
    scene : Scene
    integrator : str or Integrator subclass, optional
        Overrides ``numerics.integrator``; a class is used as it is.
    callback : callable ``callback(integrator) -> bool | None``, optional
        Called after every step; returning False stops the run (status "stopped").
    observers : sequence of Observer
        Receive every state (:class:`Frame`), e.g. file writers and progress bars.
    resume : Checkpoint, optional
        Go on from this state instead of Γ1(0); steps are numbered on from it.
    **numerics
        Overrides of the scene's keys by name (``dt=1e-3``, ``element="taylor-hood"``),
        as in :meth:`Scene.replace`.

    Returns
    -------
    Result
        ``t``, ``boundaries`` and the per-step arrays cover the states from the start
        (or the checkpoint) on; ``nsteps`` counts from step 0.
    """
    wall0 = time.perf_counter()
    if numerics:
        scene = scene.replace(**numerics)
    num = scene.numerics
    cls = get_integrator(integrator if integrator is not None else num["integrator"])
    options = integrator_options(cls, rtol=num["rtol"], atol=num["atol"])
    physics = scene.make_physics()
    solver = _solver(scene, physics)
    meshes = _mesher(scene)
    curve_name = num["curvature"]
    N, last_dt = _step_count(num["t_end"], num["dt"])
    if cls.adaptive:  # the number of steps is not known in advance
        N = None
    every = scene.output["save_every"] or (1 if N is None else max(1, math.ceil(N / MAX_SAVED)))
    if resume is None:
        b0 = scene.make_boundary()
        n0, t0, area0, expected0 = 0, 0.0, b0.area, b0.area
    else:
        b0 = Boundary(resume.points)
        n0, t0, area0, expected0 = resume.step, resume.t, resume.area0, resume.area_expected
    if scene.maxh is not None:
        check_mesh_size(b0, scene.maxh)  # bad input: raise before the run starts
    observers = list(observers)

    res = Result(scene=scene, timings=dict.fromkeys(PHASES, 0.0))
    tm = res.timings
    # id of a boundary -> (boundary, MeshedDomain, StokesSolution) of its first solve,
    # for the observers and the mesh counts of the state a step starts from.
    at_state = {}

    def rhs(t: float, b: Boundary) -> np.ndarray:
        t_0 = time.perf_counter()
        cur = b.curve(curve_name)
        tm["spline"] += time.perf_counter() - t_0
        dom = meshes.domain(b, timings=tm)
        sol = solver.solve(dom, t, curve=cur, dt=step_size[0])
        for k, v in sol.timings.items():
            tm[k] += v
        if id(b) not in at_state or at_state[id(b)][0] is not b:
            # The growth integral now, while a moving mesh is in this state's position.
            at_state[id(b)] = (b, dom, sol, growth_integral(b, dom, t))
        return sol.normal_velocity(cur.normal)[:, None] * cur.normal

    def growth_integral(b: Boundary, dom, t: float) -> float:
        """∫Ω S dx on the polygon of b: S |Ω_h| for a constant S, else a quadrature on its mesh."""
        if physics.S_is_constant:
            return physics.S * b.area
        import ngsolve

        physics.time.Set(t)
        return float(ngsolve.Integrate(physics.S_cf(), dom.mesh))

    t_all, areas, expected, rates, steps_h = [t0], [b0.area], [expected0], [], []
    nv, ntri = [], []
    saved_t, saved_steps, saved_b = [t0], [n0], [b0.points]
    stepper = cls(rhs, b0, t0=t0, dt=num["dt"], t_end=num["t_end"], **options)
    stepper.nsteps = n0
    status, message = "finished", f"reached t_end = {num['t_end']:g} in {N} steps"
    for ob in observers:
        ob.start(scene, resume)
    if N is None:
        log.info("scene %s: adaptive %s from t = %g, rtol = %g, atol = %g, M = %d",
                 scene.name, cls.__name__, t0, options["rtol"], options["atol"], b0.M)
    else:
        log.info("scene %s: steps %d..%d of dt = %g, M = %d", scene.name, n0, N, num["dt"], b0.M)

    def arrive(b: Boundary, t: float, dom, rate=None) -> None:
        """Book the growth integral of a state; its expected area follows by the trapezoid rule."""
        rates.append(growth_integral(b, dom, t) if rate is None else rate)
        if len(rates) > 1:
            expected.append(expected[-1] + 0.5 * steps_h[-1] * (rates[-2] + rates[-1]))

    def take_state(b: Boundary, b_next: Boundary):
        """(domain, solution) of the first solve on b; keeps only b_next's (an FSAL pair's reuse)."""
        entry, keep = at_state.get(id(b)), at_state.get(id(b_next))
        at_state.clear()
        if keep is not None and keep[0] is b_next:
            at_state[id(b_next)] = keep
        return entry[1:] if entry is not None and entry[0] is b else (None, None, None)

    manage = _point_manager(scene, b0 if resume is None else scene.make_boundary())
    n_managed = 0
    loop0 = time.perf_counter()
    n = n0
    step_size = [None]  # the step being taken, for semi-implicit surface tension
    try:
        while (n < N) if N is not None else (stepper.t < num["t_end"]):
            b_n, t_n = stepper.boundary, stepper.t
            h_req = None if N is None else (last_dt if n == N - 1 else num["dt"])
            step_size[0] = h_req
            t_step = time.perf_counter()
            before = sum(tm.values())
            ok, why = stepper.step(h_req)
            h = stepper.last_dt if ok else (h_req if h_req is not None else stepper.dt)
            ms = 1e3 * (time.perf_counter() - t_step)
            tm["move"] += ms / 1e3 - (sum(tm.values()) - before)
            dom, sol, rate = take_state(b_n, stepper.boundary)
            if dom is not None:
                nv.append(dom.nv)
                ntri.append(dom.ntri)
            arrive(b_n, t_n, dom, rate)
            for ob in observers:
                ob.frame(Frame(n, t_n, h, b_n, dom, sol, areas[-1], expected[-1], ms))
            if not ok:
                status, message = "failed", f"step {n + 1}, from t = {t_n:.6g}: {why}"
                break
            b_new = stepper.boundary
            if manage:
                t_0 = time.perf_counter()
                b_new, changed = manage(b_new)
                if changed:
                    stepper.boundary = b_new  # an FSAL pair then solves afresh on it
                    n_managed += 1
                tm["move"] += time.perf_counter() - t_0
            if num["min_gap"] > 0:
                gap = b_new.narrowest_gap()
                if gap.relative < num["min_gap"]:
                    # Keep the state: it is valid, only about to pinch off.
                    status = "failed"
                    message = (f"step {n + 1}, t = {stepper.t:.6g}: a cut is forming (pinch-off): "
                               f"{gap.describe(b_new.M)} (numerics.min_gap = {num['min_gap']:g})")
            t_all.append(stepper.t)
            areas.append(b_new.area)
            steps_h.append(h)
            n += 1
            if n % every == 0 or n == N:
                saved_t.append(stepper.t)
                saved_steps.append(n)
                saved_b.append(b_new.points)
            if N is not None and N >= 10 and n % max(1, N // 10) == 0:
                log.info("step %d/%d t = %.6g area = %.6g", n, N, stepper.t, b_new.area)
            if status == "failed":
                break
            if callback is not None and callback(stepper) is False:
                status, message = "stopped", f"stopped by the callback after step {n} (t = {stepper.t:.6g})"
                break
        if N is None and status == "finished":
            message = (f"reached t_end = {num['t_end']:g} in {stepper.nsteps - n0} steps "
                       f"({stepper.nrejected} rejected, {stepper.nsolves} solves)")
    except NgslimbError as exc:
        status, message = "failed", f"step {stepper.nsteps + 1}, from t = {stepper.t:.6g}: {exc}"
    except KeyboardInterrupt:
        status, message = "failed", f"interrupted at step {stepper.nsteps + 1} (t = {stepper.t:.6g})"
    res.loop_time = time.perf_counter() - loop0

    # The last state reached: its mesh (and solution, for observers) and growth integral.
    b_end = stepper.boundary
    if len(rates) < len(t_all):
        dom, sol, rate = take_state(b_end, b_end)
        try:
            if dom is None:
                dom = meshes.domain(b_end)
                if observers:
                    sol = solver.solve(dom, stepper.t, curve=b_end.curve(curve_name), dt=num["dt"])
            nv.append(dom.nv)
            ntri.append(dom.ntri)
        except NgslimbError as exc:
            if status == "finished":
                status, message = "failed", f"the last state could not be meshed or solved: {exc}"
        if dom is not None or physics.S_is_constant:
            arrive(b_end, stepper.t, dom, rate)
        else:
            expected.append(np.nan)
        for ob in observers:
            ob.frame(Frame(stepper.nsteps, stepper.t, 0.0, b_end, dom, sol, areas[-1], expected[-1], 0.0))
    if saved_steps[-1] != stepper.nsteps:
        saved_t.append(stepper.t)
        saved_steps.append(stepper.nsteps)
        saved_b.append(b_end.points)

    res.status, res.message = status, message
    res.t, res.steps = np.array(saved_t), np.array(saved_steps)
    res.boundaries, res.npoints = _stack(saved_b)
    res.managed = n_managed
    res.meshes = meshes.nremesh
    res.t_all, res.area, res.area_expected = np.array(t_all), np.array(areas), np.array(expected)
    res.mesh_vertices, res.mesh_triangles = np.array(nv, dtype=int), np.array(ntri, dtype=int)
    res.nsteps, res.nsolves = stepper.nsteps, stepper.nsolves
    res.checkpoint = Checkpoint(stepper.nsteps, stepper.t, b_end.points, float(expected[-1]), float(area0))
    res.wall_time = time.perf_counter() - wall0
    (log.info if status == "finished" else log.warning)(
        "scene %s %s: %s; %d steps, %.3g ms/step", scene.name, status, message, res.nsteps, res.ms_per_step
    )
    for ob in observers:
        ob.finish(res)
    return res


def solve_state(scene: Scene, points, t: float = 0.0):
    """Mesh and solve one state of a run, e.g. a saved boundary, for figures and files.

    Parameters
    ----------
    scene : Scene
        Supplies the physics and numerics (mesh size, element).
    points : ndarray, shape (M + 1, 2), or Boundary
        The boundary A0…AM.
    t : float
        The time, for data that depend on it.

    Returns
    -------
    StokesSolution
        With ``.domain`` the mesh it was solved on.
    """
    b = points if isinstance(points, Boundary) else Boundary(points)
    num = scene.numerics
    return _solver(scene, scene.make_physics()).solve(_mesh(scene, b), t, curve=b.curve(num["curvature"]), dt=num["dt"])


def _stack(points: list) -> tuple[np.ndarray, np.ndarray]:
    """Boundaries of possibly different M as one array, padded with NaN rows; and their sizes."""
    sizes = np.array([len(p) for p in points], dtype=int)
    if np.all(sizes == sizes[0]):
        return np.array(points), sizes
    out = np.full((len(points), sizes.max(), 2), np.nan)
    for k, p in enumerate(points):
        out[k, : len(p)] = p
    return out, sizes


def _point_manager(scene: Scene, b_initial: Boundary):
    """``manage(b) -> (b, changed)`` for the scene's point management, or None (the paper's: none)."""
    num = scene.numerics
    mode, band = num["redistribute"], num["chord_band"]
    if mode == "none" and not band:
        return None
    from .redistribute import manage_points, redistribute

    h0 = b_initial.length / b_initial.M  # the initial mean chord: the target spacing
    mode = "arclength" if mode == "none" else mode

    def manage(b: Boundary):
        if band:
            return manage_points(b, h0, band=tuple(band), mode=mode, curve=num["curvature"],
                                 every_step=num["redistribute"] != "none")
        return redistribute(b, mode=mode, curve=num["curvature"]), True

    return manage


def _solver(scene: Scene, physics) -> StokesSolver:
    """The Stokes solver a scene's numerics ask for."""
    num = scene.numerics
    return StokesSolver(physics, element=num["element"], order=scene.order, inverse=num["inverse"],
                        kappa_at=num["kappa_at"], surface_tension=num["surface_tension"])


def geometry_order(scene: Scene) -> int:
    """Order of the mesh geometry: 1 for the polygon, else max(velocity order, 2)."""
    num = scene.numerics
    if not num["curved"]:
        return 1
    k = scene.order or (2 if num["element"] == "taylor-hood" else 1)
    return max(k, 2)


class _Remesher:
    """A new mesh for every boundary (the paper's); the interface of ``MovingMesh``."""

    def __init__(self, scene: Scene):
        self.scene = scene
        self.nremesh = 0

    def domain(self, b: Boundary, timings: dict | None = None):
        self.nremesh += 1
        return _mesh(self.scene, b, timings)


def _mesher(scene: Scene):
    """The meshes of a run: ``.domain(b, timings=None) -> MeshedDomain`` and ``.nremesh``.

    A new mesh per call (the paper's), or with ``numerics.remesh = "when-needed"`` a
    moving mesh rebuilt only when it degrades.
    """
    if scene.numerics["remesh"] == "every-step":
        return _Remesher(scene)
    from .moving import MovingMesh

    return MovingMesh(dict(n_axis=scene.numerics["n_axis"], maxh=scene.maxh))


def _mesh(scene: Scene, b: Boundary, timings: dict | None = None):
    """The mesh of b with the scene's mesh settings."""
    num = scene.numerics
    go = geometry_order(scene)
    curve = b.curve(num["curvature"]) if go > 1 else None
    return mesh_domain(b, n_axis=num["n_axis"], maxh=scene.maxh, timings=timings, curve=curve, geometry_order=go,
                       split_ok=num["element"] == "mini")
