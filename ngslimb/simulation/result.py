"""What a run computed: :class:`Result`, plain data.

A Result knows no writer: ``Result.save`` hands it to the writer the outputs layer
registers (``ngslimb.output.writer.save_result``, registered when ``ngslimb.output.writer`` is
imported, as ``import ngslimb`` does), and a notebook shows it through the HTML
formatter that ``ngslimb.output.display`` registers with IPython.
"""

from __future__ import annotations

import math

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from ..errors import NgslimbError
from .observers import Checkpoint

__all__ = ["Result", "PHASES"]


#: Phases of a step, in the order they happen (``Result.timings`` keys).
PHASES = ("spline", "geometry", "meshing", "spaces", "assembly", "solve", "move")


@dataclass(eq=False)
class Result:
    """What a run computed.

    Attributes
    ----------
    scene : Scene
        The scene that was run.
    status : str
        "finished" (t_end reached), "stopped" (by the callback or the user) or "failed".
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
    nsteps : int
        The last step reached, counted from step 0 (a resumed run's steps before the checkpoint included).
    first_step : int
        The step the run started from: 0, or the checkpoint's for a resumed run, which took the steps
        ``first_step + 1`` … ``nsteps`` (:attr:`steps_run`); ``nsolves``, ``wall_time``, ``loop_time``,
        ``timings`` and :attr:`ms_per_step` are of those.
    nsolves : int
        Stokes solves (right-hand-side evaluations) of this call.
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
    numerics : str
        The composed numerics, one line (``Numerics.describe``).
    diagnostics : dict
        Column (``ngslimb.simulation.observers.COLUMNS``) -> array over the states of the run: what
        ``diagnostics.csv`` holds.
    interrupted : bool
        The user stopped the run (Ctrl-C); writers then skip what takes long (figures).
    estimate : Estimate or None
        The estimated time, spatial and total errors (``numerics.estimate``).
    tolerance : dict or None
        For a run under ``numerics.tol``: ``tol`` (absolute), ``met`` and ``runs``, one dict per
        run (``M``, ``n_axis``, ``rtol``, ``estimate``, ``seconds``, ``family``), the last the
        result's own (``ngslimb.accuracy.tol``); :attr:`tol_runs` reads them as tuples.
    advice : list of str
        What an advisory guard noted on the way (``ngslimb.simulation.guards``: the points no
        longer resolving Γ1), with the step; the run went on.
    time_limited : bool
        The run stopped at ``numerics.time_limit`` (status "stopped"; under ``numerics.tol``, the
        search did, and the result is its best run).
    fields : dict
        For a run with fields (``ngslimb.fem.fields``): ``remesh_errors`` (per carry-over, the
        largest relative error of ∫ c before the correction), ``peclet`` (the largest mesh
        Péclet number met), ``ms_per_step`` (the field step and carry-over); empty otherwise.
    """

    scene: object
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
    first_step: int = 0
    nsolves: int = 0
    wall_time: float = 0.0
    loop_time: float = 0.0
    timings: dict = field(default_factory=dict)
    checkpoint: Checkpoint = None
    npoints: np.ndarray = None
    managed: int = 0
    meshes: int = 0
    numerics: str = ""
    diagnostics: dict = field(default_factory=dict)
    interrupted: bool = False
    estimate: object = None
    tolerance: dict = None
    fields: dict = field(default_factory=dict)
    time_limited: bool = False
    advice: list = field(default_factory=list)

    @property
    def error(self) -> float:
        """The estimated error of the last boundary (the estimate's total there; NaN without an estimate)."""
        if self.estimate is None or not len(self.estimate.total):
            return math.nan
        return float(self.estimate.total[-1])

    @property
    def tol_runs(self) -> list | None:
        """``(M, n_axis, rtol, estimate, seconds)`` of every run under ``numerics.tol`` (None without it)."""
        if self.tolerance is None:
            return None
        return [tuple(r[k] for k in ("M", "n_axis", "rtol", "estimate", "seconds")) for r in self.tolerance["runs"]]

    @property
    def success(self) -> bool:
        """True if the run reached t_end."""
        return self.status == "finished"

    @property
    def steps_run(self) -> int:
        """Steps this call took: ``nsteps`` less a resumed run's ``first_step``."""
        return self.nsteps - self.first_step

    @property
    def ms_per_step(self) -> float:
        """Mean wall time of a step in the loop (of the steps this call took), milliseconds."""
        return 1e3 * self.loop_time / max(self.steps_run, 1)

    @property
    def final_boundary(self) -> np.ndarray:
        """A0…AM at the last step reached, shape (M + 1, 2)."""
        return self.boundary_at(-1)

    def boundary_at_time(self, t: float) -> np.ndarray:
        """The saved boundary at time `t` exactly (one of ``output.times``, or a saved step's time).

        Raises
        ------
        NgslimbError
            If no state at `t` was saved (the saved times are ``self.t``).
        """
        hit = np.flatnonzero(self.t == t)
        if not len(hit):
            raise NgslimbError(f"no state saved at t = {t!r}: output.times lands on a time and saves it "
                               f"(saved: {len(self.t)} states from t = {self.t[0]:g} to {self.t[-1]:g})")
        return self.boundary_at(int(hit[-1]))

    def boundary_at(self, k: int) -> np.ndarray:
        """Saved boundary k without padding, shape (M_k + 1, 2)."""
        return self.boundaries[k][: self.npoints[k]]

    #: The writer of :meth:`save`, ``writer(result, out_dir, **options) -> Path``: registered by the outputs
    #: layer (``ngslimb.output.writer``), which knows the files; the data does not import it.
    writer: ClassVar[Callable | None] = None

    def save(self, out_dir, *, vtk: bool | None = None, figures=None, animation: bool | None = None):
        """Write everything ``ngslimb run`` writes into `out_dir` (``ngslimb.output.writer.save_result``).

        The ParaView series and the figures solve the saved states they show again
        (the run kept no solutions); by default they follow the scene's ``[output]``.
        Returns the folder.
        """
        if Result.writer is None:
            raise NgslimbError("Result.save needs the outputs layer: import ngslimb (or ngslimb.output.writer) first")
        return Result.writer(self, out_dir, vtk=vtk, figures=figures, animation=animation)

    def __repr__(self) -> str:
        return (f"Result({self.scene.name!r}, status={self.status!r}, steps={self.nsteps}, "
                f"t={self.t_all[-1] if self.t_all is not None else 0.0:.6g})")
