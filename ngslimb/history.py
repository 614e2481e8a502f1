"""The record of a run as it goes: per-step arrays, saved boundaries, and the :class:`Result`.

:class:`History` owns every array a run fills (times, areas, the mass-balance
prediction, mesh sizes, the saved boundaries) and builds the :class:`Result` at the
end. The loop (``ngslimb.simulate``) only tells it what happened.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .boundary import Boundary
from .observers import COLUMNS, Checkpoint, Frame

__all__ = ["Result", "History", "Start", "PHASES", "MAX_SAVED"]

#: Phases of a step, in the order they happen (``Result.timings`` keys).
PHASES = ("spline", "geometry", "meshing", "spaces", "assembly", "solve", "move")

#: Runs of up to this many steps save the boundary at every step by default.
MAX_SAVED = 2000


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
    numerics : str
        The composed numerics, one line (``Numerics.describe``).
    diagnostics : dict
        Column (``observers.COLUMNS``) -> array over the states of the run: what
        ``diagnostics.csv`` holds.
    interrupted : bool
        The user stopped the run (Ctrl-C); writers then skip what takes long (figures).
    estimate : Estimate or None
        The estimated time, spatial and total errors (``numerics.estimate``).
    tolerance : dict or None
        For a run under ``numerics.tol``: ``tol`` (absolute), ``met`` and ``runs``, one dict per
        run (``M``, ``n_axis``, ``rtol``, ``estimate``, ``seconds``, ``family``), the last the
        result's own (``ngslimb.accuracy``); :attr:`tol_runs` reads them as tuples.
    fields : dict
        For a run with fields (``ngslimb.fields``): ``remesh_errors`` (per carry-over, the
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

    def save(self, out_dir, *, vtk: bool | None = None, figures=None, animation: bool | None = None):
        """Write everything ``ngslimb run`` writes into `out_dir` (see ``output.save_result``).

        The ParaView series and the figures solve the saved states they show again
        (the run kept no solutions); by default they follow the scene's ``[output]``.
        Returns the folder.
        """
        from .output import save_result

        return save_result(self, out_dir, vtk=vtk, figures=figures, animation=animation)

    def _repr_html_(self) -> str:
        from .display import result_html

        return result_html(self)

    def __repr__(self) -> str:
        return (f"Result({self.scene.name!r}, status={self.status!r}, steps={self.nsteps}, "
                f"t={self.t_all[-1] if self.t_all is not None else 0.0:.6g})")


@dataclass(frozen=True)
class Start:
    """Where a run starts: Γ1(0), or a checkpoint's state."""

    boundary: Boundary
    step: int
    t: float
    area0: float
    area_expected: float

    @classmethod
    def of(cls, scene, checkpoint: Checkpoint | None) -> "Start":
        if checkpoint is None:
            b = scene.make_boundary()
            return cls(b, 0, 0.0, b.area, b.area)
        return cls(Boundary(checkpoint.points), checkpoint.step, checkpoint.t, checkpoint.area0,
                   checkpoint.area_expected)


class History:
    """The arrays of a run, filled state by state.

    Parameters
    ----------
    start : Start
    save_every : int
        Save the boundary every this many steps (and the last).
    curve : str
        The run's boundary representation, for the frames.
    """

    def __init__(self, start: Start, save_every: int, curve: str = "spline"):
        b0 = start.boundary
        self.start = start
        self.every = max(1, int(save_every))
        self.curve = curve
        self.t_all, self.areas, self.expected = [start.t], [b0.area], [start.area_expected]
        self.rates, self.steps_h = [], []
        self.nv, self.ntri = [], []
        self.saved_t, self.saved_steps, self.saved_b = [start.t], [start.step], [b0.points]
        self.managed = 0
        self.rows: list[tuple] = []  # Frame.diagnostics of every state
        self.field_rows: list[dict] = []  # Frame.field_totals of every state (runs with fields)

    @property
    def booked(self) -> int:
        """States whose growth integral is booked."""
        return len(self.rates)

    def arrive(self, n: int, t: float, dt: float, boundary: Boundary, solve, ms: float,
               rate: float | None = None, fields: dict | None = None, field_values: dict | None = None,
               field_snapshot: dict | None = None) -> Frame:
        """Book state n (its mesh size and growth integral) and make its Frame.

        `solve` is its first Solve (``RightHandSide.solved``), or None if it was not
        meshed; its growth integral is then `rate` (S |Ω_h| for a constant S), or NaN.
        """
        if solve is not None and solve.domain is not None:
            self.nv.append(solve.domain.nv)
            self.ntri.append(solve.domain.ntri)
        if rate is None:
            rate = np.nan if solve is None else solve.growth
        self.rates.append(rate)
        if len(self.rates) > 1:
            self.expected.append(self.expected[-1] + 0.5 * self.steps_h[-1] * (self.rates[-2] + self.rates[-1]))
        dom, sol = (None, None) if solve is None else (solve.domain, solve.solution)
        frame = Frame(n, t, dt, boundary, dom, sol, self.areas[-1], self.expected[-1], ms, self.curve,
                      saved=self.saved_steps[-1] == n, fields=fields,
                      field_values=field_values, field_snapshot=field_snapshot)
        self.rows.append(frame.diagnostics())
        if fields is not None:
            self.field_rows.append(frame.field_totals())
        return frame

    def step(self, n: int, t: float, boundary: Boundary, h: float, last: bool = False) -> None:
        """Step n (counted from 1) reached time t with `boundary`, after a step of size h."""
        self.t_all.append(t)
        self.areas.append(boundary.area)
        self.steps_h.append(h)
        if n % self.every == 0 or last:
            self._save(n, t, boundary)

    def save_last(self, n: int, t: float, boundary: Boundary) -> None:
        """Make sure the last state reached is among the saved ones."""
        if self.saved_steps[-1] != n:
            self._save(n, t, boundary)

    def _save(self, n, t, boundary):
        self.saved_t.append(t)
        self.saved_steps.append(n)
        self.saved_b.append(boundary.points)

    def result(self, res: Result, stepper) -> Result:
        """Fill `res` with the arrays and the integrator's counts."""
        res.t, res.steps = np.array(self.saved_t), np.array(self.saved_steps)
        res.boundaries, res.npoints = _stack(self.saved_b)
        res.managed = self.managed
        res.t_all, res.area, res.area_expected = np.array(self.t_all), np.array(self.areas), np.array(self.expected)
        res.mesh_vertices, res.mesh_triangles = np.array(self.nv, dtype=int), np.array(self.ntri, dtype=int)
        res.nsteps, res.nsolves = stepper.nsteps, stepper.nsolves
        table = np.array(self.rows, dtype=float).reshape(-1, len(COLUMNS))
        res.diagnostics = {c: table[:, k] for k, c in enumerate(COLUMNS)}
        res.diagnostics["step"] = table[:, 0].astype(int)
        if self.field_rows and len(self.field_rows) == len(self.rows):
            for column in self.field_rows[0]:
                res.diagnostics[column] = np.array([r[column] for r in self.field_rows], dtype=float)
        b_end = stepper.boundary
        res.checkpoint = Checkpoint(stepper.nsteps, stepper.t, b_end.points, float(self.expected[-1]),
                                    float(self.start.area0))
        return res


def _stack(points: list) -> tuple[np.ndarray, np.ndarray]:
    """Boundaries of possibly different M as one array, padded with NaN rows; and their sizes."""
    sizes = np.array([len(p) for p in points], dtype=int)
    if np.all(sizes == sizes[0]):
        return np.array(points), sizes
    out = np.full((len(points), sizes.max(), 2), np.nan)
    for k, p in enumerate(points):
        out[k, : len(p)] = p
    return out, sizes
