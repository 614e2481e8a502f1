"""A run of a 3D bud: the skin's vertices moved with the normal velocity, a new volume mesh every stage.

The 3D form of the paper's motion (27): every vertex X_i of Γ1 moves with
(v_h(X_i)·ν_i) ν_i, ν_i the surface's vertex normal, and the rim stays on the wall (its
normals lie in the wall plane, ``ngslimb.curve.surface``). One right-hand side is one
volume mesh (``ngslimb.mesh.volume``) and one Stokes solve (``ngslimb.fem.stokes3d``).
The integrators are explicit Runge–Kutta schemes on the vertex positions, given as
tables (``SURFACE_INTEGRATORS``: forward Euler, Heun's RK2, the classical RK4). After
every step the tangential relaxation of ``Surface.smoothed`` keeps the triangles round
(point management; the shape changes only at second order in the move).

A run stops, keeping what it computed, at the first step that fails: a triangle that
inverts, the surface touching itself, a vertex crossing the wall (the surface's
validation), Netgen failing, a solution that is not finite. :func:`run_surface`
returns a :class:`SurfaceRun`, plain data.
"""

from __future__ import annotations

import logging
import time as _time
from dataclasses import dataclass, field

import numpy as np

from ..curve.surface import Surface
from ..errors import NgslimbError, ParameterError
from ..fem.stokes3d import Stokes3D
from ..mesh.volume import mesh_volume
from ..model.physics3d import Physics3D
from .guards import GridWave

__all__ = ["SurfaceRun", "run_surface", "SURFACE_INTEGRATORS", "surface_velocity"]

log = logging.getLogger(__name__)

#: Explicit Runge–Kutta schemes as (c, A, b) tables.
SURFACE_INTEGRATORS = {
    "euler": ((0.0,), ((),), (1.0,)),
    "rk2": ((0.0, 1.0), ((), (1.0,)), (0.5, 0.5)),  # Heun
    "rk4": ((0.0, 0.5, 0.5, 1.0), ((), (0.5,), (0.0, 0.5), (0.0, 0.0, 1.0)), (1 / 6, 1 / 3, 1 / 3, 1 / 6)),
}


@dataclass(eq=False)
class SurfaceRun:
    """What a 3D run computed.

    Attributes
    ----------
    status : str
        "finished" or "failed".
    message : str
        Why it stopped (the step, the time and the reason for a failure).
    t : ndarray, shape (K,)
        The saved times.
    surfaces : list of Surface
        Γ1 at each saved time.
    step_t : ndarray, shape (n + 1,)
        The time after each step (0 first).
    volume : ndarray, shape (n + 1,)
        |Ω| after each step.
    volume_expected : ndarray, shape (n + 1,)
        |Ω(0)| + ∫∫ S dV dt with the integrator's own weights (equal to `volume` in the continuum).
    timings : dict
        Seconds per phase over the run: "wall" (the body wall's disc), "meshing", "spaces", "assembly",
        "solve", "motion"; and "total", the whole run.
    ndof : list of int
        Unknowns of each solve.
    nsolves : int
    last_solution : Stokes3DSolution or None
        The last solve (for a VTU of the volume solution): on the last state of a finished run.
    scene : Scene or None
        The scene it ran (``ngslimb.simulation.surface_scene``), if any.
    wall_time : float
        Seconds of the whole run.
    velocities : list of ndarray or None
        The vertices' velocity (v·ν)ν of each saved skin, shape (N, 3); None where not solved (the
        last state of a failed run).
    """

    status: str
    message: str
    t: np.ndarray
    surfaces: list
    step_t: np.ndarray
    volume: np.ndarray
    volume_expected: np.ndarray
    timings: dict = field(default_factory=dict)
    ndof: list = field(default_factory=list)
    nsolves: int = 0
    last_solution: object = None
    scene: object = None
    wall_time: float = 0.0
    velocities: list = field(default_factory=list)
    interrupted = False  # a 3D run is not interrupted by the user halfway (as a Result can be)
    tolerance = estimate = None  # nor run to a tolerance, nor estimated

    @property
    def diagnostics(self) -> dict:
        """The per-step columns of ``diagnostics.csv``: step, t, volume, volume_expected."""
        return {"step": np.arange(len(self.step_t)), "t": self.step_t, "volume": self.volume,
                "volume_expected": self.volume_expected}

    @property
    def nsteps(self) -> int:
        """Steps taken."""
        return len(self.step_t) - 1

    @property
    def success(self) -> bool:
        """Whether the run reached its end."""
        return self.status == "finished"

    @property
    def ms_per_step(self) -> float:
        """Milliseconds of wall time per step."""
        return 1e3 * self.timings.get("total", 0.0) / max(self.nsteps, 1)

    def __repr__(self) -> str:
        name = getattr(self.scene, "name", "3D")
        return f"SurfaceRun({name!r}, status={self.status!r}, steps={self.nsteps}, t={self.step_t[-1]:.4g})"

    @property
    def volume_balance_rel(self) -> np.ndarray:
        """(|Ω| − expected) / |Ω| after each step."""
        return (self.volume - self.volume_expected) / self.volume


class SkinWave(GridWave):
    """The planar guard's grid-scale wave (``guards.GridWave``: growing at every one of the last steps,
    by 3 in all, at a steady rate), measured on the skin by ``Surface.roughness``."""

    what = "the skin Γ1"

    def size(self, surface) -> int:
        return len(surface.vertices)

    def measure(self, surface) -> tuple[float, str]:
        w, k = surface.roughness()
        x, y, z = surface.vertices[k]
        return w, f"vertex {k} at ({x:.3g}, {y:.3g}, {z:.3g})"


def surface_velocity(solution, surface: Surface) -> np.ndarray:
    """The vertices' velocity (v_h·ν) ν of (27), shape (N, 3); the rim's in the wall plane."""
    nu = surface.vertex_normals
    V = solution.normal_velocity(nu)[:, None] * nu
    V[surface.rim, 0] = 0.0
    return V


def run_surface(surface: Surface, physics: Physics3D, dt: float, t_end: float, integrator: str = "euler",
                element: str = "mini", skin: str = "free-surface", smoothing: int = 2, save_every: int = 1,
                maxh: float | None = None, surface_tension: str = "explicit",
                max_steps: int = 100_000, wave_check: bool = True, curved: bool = False,
                refine: float | None = 1.6) -> SurfaceRun:
    """Grow the bud from `surface` to `t_end` in fixed steps `dt`.

    Parameters
    ----------
    surface : Surface
        Γ1(0).
    physics : Physics3D
    dt, t_end : float
        The step and the final time (the last step is shortened to end on `t_end`).
    integrator : str
        A key of ``SURFACE_INTEGRATORS``: "euler", "rk2" or "rk4".
    element, skin, surface_tension : str
        As ``Stokes3D``.
    smoothing : int
        Sweeps of the tangential relaxation after each step (0: none).
    save_every : int
        Keep the surface every this many steps (and the last).
    maxh : float, optional
        The volume mesh's interior size (default: ``mesh_volume``'s).
    wave_check : bool
        Stop the run when a grid-scale wave of the skin grows (:class:`SkinWave`): a step above
        the explicit stability limit.
    curved : bool
        Bend each volume mesh's skin through the vertex normals (``ngslimb.mesh.volume.curve_skin``):
        what Taylor–Hood P2 needs.
    refine : float or None
        After a step, split the skin's edges longer than this many times Γ1(0)'s mean edge
        (``Surface.refined``; the planar ``chord_band``'s upper end): where the bud elongates
        the skin gets more vertices instead of longer triangles. None: the vertices stay.

    Returns
    -------
    SurfaceRun

    Raises
    ------
    ParameterError
        For bad parameters (the failures of the run itself are its status).
    """
    _check_options(surface, integrator, dt, t_end, save_every, refine)
    rhs = _Solves(Stokes3D(physics, element=element, skin=skin, surface_tension=surface_tension), maxh, curved)
    timings, ndof = rhs.timings, rhs.ndof
    tableau = SURFACE_INTEGRATORS[integrator]
    b = tableau[2]

    wave = SkinWave() if wave_check else None
    max_edge = None if refine is None else refine * surface.h
    wall0 = _time.perf_counter()
    t = 0.0
    rec = _Record(surface)
    status, message = "finished", f"reached t = {t_end:g}"
    step = 0
    while t < t_end * (1 - 1e-12) and step < max_steps:
        h = min(dt, t_end - t)
        try:
            # A saved skin's velocity is its step's first stage (kept even if a later stage fails).
            keep = rec.velocities.__setitem__ if surface is rec.saved[-1] else None
            K, Q = _stages(rhs, tableau, surface, t, h, keep)
            t_m = _time.perf_counter()
            new = _managed(surface.moved(h * sum(bi * k for bi, k in zip(b, K, strict=True))), smoothing,
                           max_edge, step + 1)
            timings["motion"] += _time.perf_counter() - t_m
        except NgslimbError as exc:
            status = "failed"
            message = f"step {step + 1} at t = {t:.6g} failed: {exc}"
            log.warning("%s", message)
            break
        surface = new
        t += h
        step += 1
        unstable = None if wave is None else wave.check(surface)
        rec.step(t, surface, h * sum(bi * q for bi, q in zip(b, Q, strict=True)),
                 save=step % int(save_every) == 0 or t >= t_end * (1 - 1e-12))
        log.info("3D step %d: t = %.4g, volume = %.6g, %d unknowns", step, t, surface.volume, ndof[-1])
        if unstable:
            status, message = "failed", f"step {step}, t = {t:.6g}: {unstable}"
            log.warning("%s", message)
            break
    if status == "finished" and t < t_end * (1 - 1e-12):
        status, message = "failed", f"stopped after max_steps = {max_steps} at t = {t:.6g}"
    rec.keep(t, surface)
    if status == "finished":
        # One solve more, on the last state: its velocity (the last frame's) and the volume solution of it.
        try:
            rec.velocities[id(surface)] = rhs(t, surface, dt)[0]
        except NgslimbError as exc:
            log.warning("the last state could not be solved for its velocity: %s", exc)
    timings["total"] = _time.perf_counter() - wall0  # ("wall" is the body wall's disc, ngslimb.mesh.volume)
    return SurfaceRun(status, message, np.array(rec.saved_t), rec.saved, np.array(rec.times), np.array(rec.volumes),
                      np.array(rec.expected), timings, ndof, len(ndof), rhs.last,
                      velocities=[rec.velocities.get(id(s)) for s in rec.saved])


class _Solves:
    """The right-hand side of a 3D run: ``(velocities, ∫ S dV)`` of a skin, from a new volume mesh and one
    solve; it adds up the phases' seconds and keeps every solve's unknowns and the last solution."""

    def __init__(self, solver: Stokes3D, maxh: float | None, curved: bool):
        self.solver, self.maxh, self.curved = solver, maxh, curved
        self.timings = dict.fromkeys(("wall", "meshing", "curving", "spaces", "assembly", "solve", "motion"), 0.0)
        self.ndof: list[int] = []
        self.last = None

    def __call__(self, t: float, s: Surface, h: float):
        vm = mesh_volume(s, maxh=self.maxh, curved=self.curved)
        sol = self.solver.solve(vm, t, dt=h)
        for k, v in (*vm.timings.items(), *sol.timings.items()):
            self.timings[k] += v
        self.ndof.append(sol.ndof)
        self.last = sol
        return surface_velocity(sol, s), self.solver.source_integral(vm, t)


class _Record:
    """What a run keeps of its states: per step the time, |Ω| and the expected |Ω|; the saved skins
    and the velocities solved on them."""

    def __init__(self, surface: Surface):
        self.times, self.volumes, self.expected = [0.0], [surface.volume], [surface.volume]
        self.saved_t, self.saved = [0.0], [surface]
        self.velocities = {}  # id of a saved skin -> its vertices' velocity

    def step(self, t: float, surface: Surface, growth: float, save: bool) -> None:
        """A step reached `t` with `surface`, the volume growing by `growth` (its ∫∫ S dV dt)."""
        self.times.append(t)
        self.volumes.append(surface.volume)
        self.expected.append(self.expected[-1] + growth)
        if save:
            self.keep(t, surface)

    def keep(self, t: float, surface: Surface) -> None:
        """Save the state at `t` (once)."""
        if self.saved_t[-1] != t:
            self.saved_t.append(t)
            self.saved.append(surface)


def _check_options(surface, integrator: str, dt: float, t_end: float, save_every: int, refine) -> None:
    """ParameterError for a run's bad options (what the run itself meets is its status)."""
    if integrator not in SURFACE_INTEGRATORS:
        raise ParameterError(f"unknown integrator {integrator!r} (3D runs: {', '.join(SURFACE_INTEGRATORS)})")
    for name, value in (("dt", dt), ("t_end", t_end)):
        if not np.isfinite(value) or value <= 0:
            raise ParameterError(f"{name} must be positive, got {value!r}")
    if int(save_every) < 1:
        raise ParameterError(f"save_every must be >= 1, got {save_every!r}")
    if refine is not None and not (np.isfinite(refine) and refine > 1):
        raise ParameterError(f"refine must be a factor > 1 of the mean edge (or None), got {refine!r}")
    if not isinstance(surface, Surface):
        raise ParameterError(f"surface must be a Surface, got {type(surface).__name__}")
    surface.validate()


def _stages(rhs, tableau, surface: Surface, t: float, h: float, keep=None) -> tuple[list, list]:
    """The stages of one explicit Runge–Kutta step from `surface`: the vertex velocities K and the growth
    integrals Q, each stage on the skin moved by the earlier ones; ``keep(id(surface), K[0])`` as soon as
    the first is known, if given."""
    c, A, _ = tableau
    K, Q = [], []
    for i in range(len(c)):
        stage = surface if i == 0 else surface.with_vertices(
            surface.vertices + h * sum(a * k for a, k in zip(A[i], K, strict=False)))
        k, q = rhs(t + c[i] * h, stage, h)
        K.append(k)
        Q.append(q)
        if i == 0 and keep is not None:
            keep(id(surface), k)
    return K, Q


def _managed(new: Surface, smoothing: int, max_edge: float | None, step: int) -> Surface:
    """Point management after a step: the tangential relaxation, then the long edges split (relaxed again)."""
    if smoothing:
        new = new.smoothed(iterations=smoothing)
        new.validate()
    if max_edge is None:
        return new
    finer = new.refined(max_edge)
    if finer is new:
        return new
    log.info("3D step %d: %d skin edges above %.3g split", step, len(finer.vertices) - len(new.vertices), max_edge)
    new = finer.smoothed(iterations=max(1, smoothing)) if smoothing else finer
    new.validate()
    return new
