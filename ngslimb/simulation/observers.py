"""What a run hands to the code that watches it: :class:`Frame`, :class:`Observer`, :class:`Checkpoint`.

Writers of files, progress lines and checkpoints are observers: they receive one
:class:`Frame` per state of a run, the initial and the last included. This module
is what they import; it does not import the loop, nor NGSolve.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..curve.boundary import Boundary

__all__ = ["Frame", "Observer", "Checkpoint", "COLUMNS", "ESTIMATE_COLUMNS"]

#: What a run records of every state (``diagnostics.csv``, ``Result.diagnostics``), in order.
COLUMNS = (
    "step", "t", "dt", "area", "area_expected", "min_chord", "max_chord", "max_abs_kappa",
    "vertices", "triangles", "ms",
)
#: Columns a run with ``numerics.estimate`` adds after :data:`COLUMNS` (filled at the estimated states).
ESTIMATE_COLUMNS = ("err_time", "err_space", "err_total")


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
    curve : str
        The run's boundary representation (``numerics.curvature``).
    saved : bool
        Whether the run's history (``Result.boundaries``) holds this state.
    fields : dict or None
        ∫Ω c of each field at this state (None for a run without fields).
    field_values : dict or None
        name -> the field's P1 GridFunction on this state's mesh (``domain``).
    field_snapshot : dict or None
        The fields as arrays (``FieldSet.snapshot``), for a checkpoint of this state.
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
    curve: str = "spline"
    saved: bool = False
    fields: dict | None = None
    field_values: dict | None = None
    field_snapshot: dict | None = None

    def field_totals(self) -> dict:
        """``{"total_NAME": ∫Ω c}`` of each field (the extra columns of ``diagnostics.csv``)."""
        return {f"total_{k}": float(v) for k, v in (self.fields or {}).items()}

    @property
    def kappa(self) -> np.ndarray:
        """κ_i at A0…AM of the run's representation, shape (M + 1,)."""
        return self.boundary.curve(self.curve).kappa

    def diagnostics(self) -> tuple:
        """This state's values of :data:`COLUMNS` (NaN mesh sizes for a state without a mesh)."""
        chords = self.boundary.chords
        nv, ntri = (self.domain.nv, self.domain.ntri) if self.domain is not None else (np.nan, np.nan)
        return (self.step, self.t, self.dt, self.area, self.area_expected, float(chords.min()), float(chords.max()),
                float(np.abs(self.kappa).max()), nv, ntri, self.ms)


@dataclass(frozen=True)
class Checkpoint:
    """Where a stopped run can go on from: step, time, points and the expected area then (and, for a
    run with fields, their values: ``FieldSet.snapshot``)."""

    step: int
    t: float
    points: np.ndarray
    area_expected: float
    area0: float
    fields: dict | None = None  # FieldSet.snapshot() of a run with fields


class Observer:
    """Receives the states of a run. Subclasses override what they need."""

    def start(self, scene, checkpoint: Checkpoint | None) -> None:
        """Called once before the first step."""

    def frame(self, frame: Frame) -> None:
        """Called for every state, the initial and the last included."""

    def finish(self, result) -> None:
        """Called once at the end, whatever the status."""
