"""The record of a run as it goes: per-step arrays, saved boundaries, and the :class:`Result`.

:class:`History` owns every array a run fills (times, areas, the mass-balance
prediction, mesh sizes, the saved boundaries) and builds the :class:`Result` at the
end. The loop (:mod:`ngslimb.simulation.loop`) only tells it what happened.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..curve.boundary import Boundary
from ..model.symmetry import SYMMETRIES
from .observers import COLUMNS, Checkpoint, Frame
from .result import Result

__all__ = ["History", "Start", "MAX_SAVED", "stack_boundaries"]


#: Runs of up to this many steps save the boundary at every step by default.
MAX_SAVED = 2000


@dataclass(frozen=True)
class Start:
    """Where a run starts: Γ1(0), or a checkpoint's state."""

    boundary: Boundary
    step: int
    t: float
    area0: float
    area_expected: float

    @classmethod
    def of(cls, scene, checkpoint: Checkpoint | None, measure=None) -> "Start":
        """The start of a run of `scene`; `measure(points)` is |Ω| (default the polygon's area)."""
        if checkpoint is None:
            b = scene.make_boundary()
            m = b.area if measure is None else measure(b.points)
            return cls(b, 0, 0.0, m, m)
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
    measure : callable, optional
        ``measure(points)``: |Ω| of a state (default the polygon's area).
    """

    def __init__(self, start: Start, save_every: int, curve: str = "spline", measure=None):
        b0 = start.boundary
        self.start = start
        # |Ω| of a state: the polygon's area, or the volume of a body of revolution (``ngslimb.model.symmetry``).
        self.measure = SYMMETRIES["planar"].measure if measure is None else measure
        self.every = max(1, int(save_every))
        self.curve = curve
        self.t_all, self.areas, self.expected = [start.t], [self.measure(b0.points)], [start.area_expected]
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
        self.areas.append(self.measure(boundary.points))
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
        res.boundaries, res.npoints = stack_boundaries(self.saved_b)
        res.managed = self.managed
        res.t_all, res.area, res.area_expected = np.array(self.t_all), np.array(self.areas), np.array(self.expected)
        res.mesh_vertices, res.mesh_triangles = np.array(self.nv, dtype=int), np.array(self.ntri, dtype=int)
        res.nsteps, res.first_step, res.nsolves = stepper.nsteps, self.start.step, stepper.nsolves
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


def stack_boundaries(points: list) -> tuple[np.ndarray, np.ndarray]:
    """Boundaries of possibly different M as one array, padded with NaN rows; and their sizes."""
    sizes = np.array([len(p) for p in points], dtype=int)
    if np.all(sizes == sizes[0]):
        return np.array(points), sizes
    out = np.full((len(points), sizes.max(), 2), np.nan)
    for k, p in enumerate(points):
        out[k, : len(p)] = p
    return out, sizes
