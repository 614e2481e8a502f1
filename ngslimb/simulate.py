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
from .diagnostics import trapezoid_cumulative
from .errors import NgslimbError, ParameterError
from .integrators import get_integrator
from .meshing import mesh_domain
from .scenes import Scene
from .stokes import StokesSolver

__all__ = ["simulate", "solve_state", "Result", "PHASES"]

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
    loop_time : float
        Seconds in the time loop.
    timings : dict
        Seconds per phase (keys ``PHASES``), summed over the run.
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
        return self.boundaries[-1]


def _step_count(t_end: float, dt: float) -> tuple[int, float]:
    """Number of steps and the last step's size, so that N steps end exactly at t_end."""
    ratio = t_end / dt
    N = round(ratio)
    if N >= 1 and abs(ratio - N) <= 1e-9 * ratio:
        return N, dt
    N = math.ceil(ratio)
    return N, t_end - (N - 1) * dt


def simulate(scene: Scene, *, integrator=None, callback=None, **numerics) -> Result:
    """Run a scene: a new mesh and a Stokes solve per stage, the boundary moved by (27).

    Parameters
    ----------
    scene : Scene
    integrator : str or Integrator subclass, optional
        Overrides ``numerics.integrator``; a class is used as it is.
    callback : callable ``callback(integrator) -> bool | None``, optional
        Called after every step; returning False stops the run (status "stopped").
    **numerics
        Overrides of the scene's keys by name (``dt=1e-3``, ``element="taylor-hood"``),
        as in :meth:`Scene.replace`.

    Returns
    -------
    Result
    """
    wall0 = time.perf_counter()
    if numerics:
        scene = scene.replace(**numerics)
    num = scene.numerics
    cls = get_integrator(integrator if integrator is not None else num["integrator"])
    physics = scene.make_physics()
    solver = StokesSolver(physics, element=num["element"], order=scene.order, inverse=num["inverse"])
    b0 = scene.make_boundary()
    N, last_dt = _step_count(num["t_end"], num["dt"])
    every = scene.output["save_every"] or max(1, math.ceil(N / MAX_SAVED))

    res = Result(scene=scene, timings=dict.fromkeys(PHASES, 0.0))
    tm = res.timings
    at_step = {}  # id of a step's boundary -> its MeshedDomain, for the growth integral

    def rhs(t: float, b: Boundary) -> np.ndarray:
        t0 = time.perf_counter()
        sp = b.spline
        tm["spline"] += time.perf_counter() - t0
        dom = mesh_domain(b, n_axis=num["n_axis"], maxh=scene.maxh, timings=tm)
        sol = solver.solve(dom, t)
        for k, v in sol.timings.items():
            tm[k] += v
        at_step.setdefault(id(b), dom)
        return sol.normal_velocity(sp.normal)[:, None] * sp.normal

    def growth_integral(b: Boundary, t: float) -> float:
        """∫Ω S dx on the polygon of b: S |Ω_h| for a constant S, else a quadrature on its mesh."""
        if physics.S_is_constant:
            return physics.S * b.area
        import ngsolve

        dom = at_step.get(id(b)) or mesh_domain(b, n_axis=num["n_axis"], maxh=scene.maxh)
        physics.time.Set(t)
        return float(ngsolve.Integrate(physics.S_cf(), dom.mesh))

    t_all, areas, rates, nv, ntri = [0.0], [b0.area], [], [], []
    saved_t, saved_steps, saved_b = [0.0], [0], [b0.points]
    stepper = cls(rhs, b0, t0=0.0, dt=num["dt"])
    status, message = "finished", f"reached t_end = {num['t_end']:g} in {N} steps"
    log.info("scene %s: %d steps of dt = %g, M = %d", scene.name, N, num["dt"], b0.M)
    loop0 = time.perf_counter()
    try:
        for n in range(N):
            b_n = stepper.boundary
            t_step = time.perf_counter()
            before = sum(tm.values())
            ok, why = stepper.step(last_dt if n == N - 1 else num["dt"])
            tm["move"] += (time.perf_counter() - t_step) - (sum(tm.values()) - before)
            dom = at_step.get(id(b_n))
            if dom is not None:
                nv.append(dom.nv)
                ntri.append(dom.ntri)
            rates.append(growth_integral(b_n, t_all[-1]))
            at_step.clear()
            if not ok:
                status, message = "failed", f"step {n + 1}, from t = {stepper.t:.6g}: {why}"
                break
            t_all.append(stepper.t)
            areas.append(stepper.boundary.area)
            if (n + 1) % every == 0 or n == N - 1:
                saved_t.append(stepper.t)
                saved_steps.append(n + 1)
                saved_b.append(stepper.boundary.points)
            if N >= 10 and (n + 1) % max(1, N // 10) == 0:
                log.info("step %d/%d t = %.6g area = %.6g", n + 1, N, stepper.t, stepper.boundary.area)
            if callback is not None and callback(stepper) is False:
                status, message = "stopped", f"stopped by the callback after step {n + 1} (t = {stepper.t:.6g})"
                break
    except NgslimbError as exc:
        status, message = "failed", f"step {stepper.nsteps + 1}, from t = {stepper.t:.6g}: {exc}"
    except KeyboardInterrupt:
        status, message = "failed", f"interrupted at step {stepper.nsteps + 1} (t = {stepper.t:.6g})"
    res.loop_time = time.perf_counter() - loop0

    # The mesh of the last boundary reached, and its growth integral.
    b_end = stepper.boundary
    if len(rates) < len(t_all):
        try:
            dom = mesh_domain(b_end, n_axis=num["n_axis"], maxh=scene.maxh)
            at_step[id(b_end)] = dom
            nv.append(dom.nv)
            ntri.append(dom.ntri)
            rates.append(growth_integral(b_end, t_all[-1]))
        except NgslimbError as exc:
            if status == "finished":
                status, message = "failed", f"the final boundary could not be meshed: {exc}"
            rates.append(physics.S * b_end.area if physics.S_is_constant else np.nan)
    if saved_steps[-1] != stepper.nsteps:
        saved_t.append(stepper.t)
        saved_steps.append(stepper.nsteps)
        saved_b.append(b_end.points)

    res.status, res.message = status, message
    res.t, res.steps, res.boundaries = np.array(saved_t), np.array(saved_steps), np.array(saved_b)
    res.t_all, res.area = np.array(t_all), np.array(areas)
    res.area_expected = trapezoid_cumulative(res.t_all, np.array(rates[: len(t_all)]), b0.area)
    res.mesh_vertices, res.mesh_triangles = np.array(nv, dtype=int), np.array(ntri, dtype=int)
    res.nsteps, res.nsolves = stepper.nsteps, stepper.nsolves
    res.wall_time = time.perf_counter() - wall0
    (log.info if status == "finished" else log.warning)(
        "scene %s %s: %s; %d steps, %.3g ms/step", scene.name, status, message, res.nsteps, res.ms_per_step
    )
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
    solver = StokesSolver(scene.make_physics(), element=num["element"], order=scene.order, inverse=num["inverse"])
    return solver.solve(mesh_domain(b, n_axis=num["n_axis"], maxh=scene.maxh), t)
