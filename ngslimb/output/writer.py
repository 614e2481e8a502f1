"""The files a run leaves in its folder, written while it runs: :class:`RunWriter`.

A :class:`RunWriter` is an :class:`~ngslimb.simulation.observers.Observer`. Pass it to
:func:`ngslimb.simulate` and the output folder fills up as the run goes:

===========================  ===========================================================
``diagnostics.csv``          one row per state (:data:`COLUMNS`), flushed as it arrives
``vtk/step_NNNNNN.vtu``      v_h and p_h on that step's mesh (with ``vtk_every > 0``)
``solution.pvd``             ParaView index of the ``.vtu`` files, rewritten after each
``summary.json``             :func:`ngslimb.output.summary.summary`, at the end
``boundaries.npz``           the saved boundaries (``t``, ``step``, ``points``), every few
                             seconds while it runs (atomically) and at the end
``*.png``, ``growth.gif``    figures of :data:`FIGURES` and an animation, at the end
===========================  ===========================================================

Nothing written during the run is lost if the run dies: the CSV is flushed row by
row, the ``.pvd`` and ``boundaries.npz`` are replaced atomically, so the index only
ever lists complete files and a hard kill costs at most the last few seconds of the
boundary history. A run the user interrupts (Ctrl-C) gets its files but no figures,
so it ends at once.
:func:`redraw` makes the figures again from the files alone (``ngslimb plot DIR``);
both it and the writer draw through :func:`write_figures`.

Examples
--------
>>> res = simulate(scene, observers=[RunWriter("out/semicircle", vtk_every=10)])
>>> redraw("out/semicircle", scene)                     # after changing a plot function
"""

from __future__ import annotations

import json
import logging
import math
import os
import re
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from ..errors import ParameterError
from ..scene.schema import FIGURES
from ..simulation.history import stack_boundaries
from ..simulation.observers import COLUMNS, Observer
from ..simulation.state import solve_state
from ..simulation.surface_run import SurfaceRun
from .boundaries import merge_boundaries, read_boundaries, write_history
from .checkpoint import write_checkpoint
from .diagnostics import (
    CSV_NAME,
    add_estimate,
    csv_row,
    csv_row_with_fields,
    prepare_append,
    read_diagnostics,
    write_diagnostics,
)
from .figures import check_figures, fields_figure, write_figures
from .summary import save, summary
from .surface_output import write_surface_run
from .vtk import PVDIndex, read_pvd, write_solution_vtu

__all__ = ["RunWriter", "save_result", "write_scene", "clear_run", "RUN_FILES"]

log = logging.getLogger(__name__)

PVD_NAME = "solution.pvd"
VTK_DIR = "vtk"

_VTU_NAME = re.compile(r"step_(\d+)\.vtu$")


# -- diagnostics.csv ------------------------------------------------------------------


# -- boundaries.npz and the .pvd ----------------------------------------------------------


def _vtu_time(path: Path) -> float:
    """The ``time`` field data of a .vtu written by :func:`ngslimb.output.vtk.write_vtu` (read up to it only)."""
    for _, el in ET.iterparse(path):
        if el.tag == "DataArray" and el.get("Name") == "time":
            return float(el.text.split()[0])
    raise ParameterError(f"{path} has no 'time' field data")


def _pvd_from_files(out: Path) -> list[tuple[float, str]]:
    """Rebuild the index from the .vtu files themselves, when the .pvd is gone."""
    files = sorted((out / VTK_DIR).glob("step_*.vtu"), key=lambda p: int(_VTU_NAME.search(p.name).group(1)))
    return [(_vtu_time(p), f"{VTK_DIR}/{p.name}") for p in files]


# -- figures ----------------------------------------------------------------------


def save_result(res, out_dir, *, vtk: bool | None = None, figures=None, animation: bool | None = None) -> Path:
    """Write a finished :class:`~ngslimb.simulation.history.Result` as ``ngslimb run`` would have: the same files.

    ``scene.toml``, ``summary.json``, ``boundaries.npz``, ``diagnostics.csv``,
    ``checkpoint.npz``, the ParaView series (``solution.pvd``, ``vtk/``; the states
    solved again from the saved boundaries, at the scene's ``vtk_every`` cadence or
    about 20 of them) and the figures. An earlier run's files in `out_dir` are
    removed first.

    Parameters
    ----------
    res : Result
    out_dir : str or Path
        Created if missing.
    vtk, figures, animation : optional
        Override the scene's ``output.vtk``, ``output.figures``, ``output.animation``.

    Returns
    -------
    Path
        `out_dir`.
    """

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    clear_run(out)
    sc, o = res.scene, res.scene.output
    write_scene(res, out)
    save(res, out)
    write_diagnostics(out / CSV_NAME, res.diagnostics)
    write_checkpoint(res.checkpoint, out / "checkpoint.npz")
    if (o["vtk"] if vtk is None else vtk) and sc.physics_info.fields_read:
        log.warning("no ParaView series: the physics reads fields, which the saved states do not hold "
                    "(a RunWriter, as ngslimb run uses, writes them during the run)")
    elif o["vtk"] if vtk is None else vtk:
        _series_from(res, out)
    history = {"t": res.t, "step": res.steps, "points": res.boundaries}
    write_figures(out, history, res.diagnostics, sc, figures=o["figures"] if figures is None else figures,
                  velocity_times=o["velocity_times"] or None,
                  animation=o["animation"] if animation is None else animation)
    return out


def write_scene(res, out_dir) -> Path:
    """``scene.toml``: the scene the result ran, every key written, so that ``ngslimb run DIR/scene.toml``
    repeats it whatever the defaults become (under ``numerics.tol``: the chosen run, with its companions)."""
    path = Path(out_dir) / "scene.toml"
    head = ""
    if res.tolerance is not None:
        head = (f"# The run numerics.tol = {res.tolerance['tol']:.6g} chose (summary.json's \"tolerance\" lists "
                f"the runs): running this file repeats it, with its error estimate.\n")
    path.write_text(head + res.scene.to_toml(), encoding="utf-8")
    return path


def _series_from(res, out: Path) -> None:
    """The ParaView series of the saved states at the scene's cadence, each solved again."""

    every = res.scene.output["vtk_every"] or max(1, math.ceil(max(res.nsteps, 1) / 20))
    picks = [k for k, s in enumerate(res.steps) if s % every == 0 or k == len(res.steps) - 1]
    (out / VTK_DIR).mkdir(exist_ok=True)
    index = PVDIndex(out / PVD_NAME)
    for k in picks:
        rel = f"{VTK_DIR}/step_{int(res.steps[k]):06d}.vtu"
        sol = solve_state(res.scene, res.boundary_at(k), float(res.t[k]))
        write_solution_vtu(out / rel, sol, time=float(res.t[k]))
        index.add(float(res.t[k]), rel)


# -- the observer -----------------------------------------------------------------


class RunWriter(Observer):
    """Write a run's files into a folder while it runs (see the module docstring).

    Parameters
    ----------
    out_dir : str or Path
        Created if missing.
    vtk_every : int
        Write ``vtk/step_NNNNNN.vtu`` every this many steps and for the last state,
        indexed by ``solution.pvd``; 0 (default) writes none.
    figures : sequence of str
        Figures drawn at the end, any of :data:`FIGURES`.
    velocity_times : sequence of float, optional
        Times of the velocity figure's panels (default: first and last state).
    animation : bool
        Also write ``growth.gif``.
    append : bool
        The run resumes an earlier one in the same folder: add to its
        ``diagnostics.csv`` and ``solution.pvd`` (steps already there are not
        written again) and merge ``boundaries.npz``; ``summary.json`` keeps the
        initial mesh of the earlier run.

    Notes
    -----
    Only the first and the latest state's solutions are held, for the mesh and
    velocity figures; other states are solved again at the end if a figure needs them.
    """

    #: Seconds between rewrites of boundaries.npz during a run (the environment variable
    #: NGSLIMB_FLUSH_SECONDS sets another).
    flush_seconds = 5.0

    def __init__(self, out_dir, *, vtk_every: int = 0, figures=FIGURES, velocity_times=None,
                 animation: bool = True, append: bool = False):
        if isinstance(vtk_every, bool) or not isinstance(vtk_every, int) or vtk_every < 0:
            raise ParameterError(f"vtk_every must be an integer >= 0, got {vtk_every!r}")
        self.out_dir = Path(out_dir)
        self.vtk_every = vtk_every
        self.figures = check_figures(figures)
        self.velocity_times = velocity_times
        self.animation = animation
        self.append = append
        self.flush_seconds = float(os.environ.get("NGSLIMB_FLUSH_SECONDS", type(self).flush_seconds))
        self._csv = None

    # -- Observer ----------------------------------------------------------------
    def start(self, scene, checkpoint) -> None:
        """Open ``diagnostics.csv`` (and read the existing ``.pvd`` when appending)."""
        out = self.out_dir
        out.mkdir(parents=True, exist_ok=True)
        earlier = getattr(self, "_pvd", None)
        if earlier is not None and not self.append:
            # Started again for a run that replaces the last (the runs of numerics.tol): its snapshots go too.
            for rel in earlier.files:
                (out / rel).unlink(missing_ok=True)
        self._first = self._last = None
        self._scene = scene
        self._csv_steps: set[int] = set()
        pvd_entries = []
        path = out / CSV_NAME
        self._extra = tuple(f"total_{f.name}" for f in getattr(scene, "field_specs", ()))
        if self.append and path.exists():
            self._csv_steps = prepare_append(path, self._extra, None if checkpoint is None else checkpoint.step)
            self._csv = open(path, "a")
        else:
            self._csv = open(path, "w")
        if self._csv.tell() == 0:
            self._write(",".join(COLUMNS + self._extra) + "\n")
        if self.append and self.vtk_every:
            pvd = out / PVD_NAME
            if pvd.exists():
                pvd_entries = read_pvd(pvd)
            elif (out / VTK_DIR).is_dir():
                pvd_entries = _pvd_from_files(out)
        self._pvd = PVDIndex(out / PVD_NAME, pvd_entries)
        npz = out / "boundaries.npz"
        self._old = read_boundaries(npz) if self.append and npz.exists() else None
        self._saved: list = []  # (t, step, points) of the states the run's history keeps
        self._flushed = time.monotonic()

    def frame(self, frame) -> None:
        """Add the state's CSV row; write its .vtu when it is due."""
        if frame.step not in self._csv_steps:
            totals = frame.field_totals()
            self._write(csv_row_with_fields(csv_row(frame.diagnostics()), [totals.get(c, np.nan) for c in self._extra]))
            self._csv_steps.add(frame.step)
        if self._first is None:
            self._first = frame
        self._last = frame
        # dt = 0 marks the last state of a run that got to its end (finished or stopped).
        if self.vtk_every and (frame.step % self.vtk_every == 0 or frame.dt == 0):
            self._write_vtu(frame)
        if frame.saved:
            self._saved.append((frame.t, frame.step, frame.boundary.points))
            if time.monotonic() - self._flushed > self.flush_seconds:
                self._flush_boundaries()

    def _flush_boundaries(self) -> None:
        """boundaries.npz of the states so far (merged with a resumed run's), replaced atomically."""

        t, step, points = zip(*self._saved, strict=True)
        P, npoints = stack_boundaries(list(points))
        history = {"t": np.array(t), "step": np.array(step), "points": P, "npoints": npoints}
        if self._old is not None:
            history = merge_boundaries(self._old, history)
        write_history(self.out_dir / "boundaries.npz", history)
        self._flushed = time.monotonic()

    def finish(self, result) -> None:
        """Close the CSV; write summary.json, boundaries.npz and (unless interrupted) the figures."""
        if self._csv is not None:
            self._csv.close()
            self._csv = None
        if isinstance(result, SurfaceRun):  # a bud in three dimensions: its own files
            write_scene(result, self.out_dir)
            write_surface_run(result, self.out_dir, vtk=bool(self.vtk_every), figures=bool(self.figures))
            return
        write_scene(result, self.out_dir)
        if result.scene is not getattr(self, "_scene", result.scene) and not self.append:
            # The result is not the run whose states came last (numerics.tol's best run, at its time limit):
            # its own table, and no snapshots of the other.
            write_diagnostics(self.out_dir / CSV_NAME, result.diagnostics)
            for rel in self._pvd.files:
                (self.out_dir / rel).unlink(missing_ok=True)
            (self.out_dir / PVD_NAME).unlink(missing_ok=True)
            self._pvd, self._last = PVDIndex(self.out_dir / PVD_NAME, []), None
        if result.estimate is not None:
            add_estimate(self.out_dir / CSV_NAME, result)
        history = self._save(result)
        if result.interrupted:
            log.info("interrupted: no figures drawn (ngslimb plot %s draws them)", self.out_dir)
            return
        # A failed run's last state came with the step that failed (dt ≠ 0): it is due too.
        if self.vtk_every and self._last is not None:
            self._write_vtu(self._last)
        try:
            diag = read_diagnostics(self.out_dir / CSV_NAME)
            solutions = {f.step: f.solution for f in (self._first, self._last) if f is not None}
            write_figures(self.out_dir, history, diag, result.scene, solutions, figures=self.figures,
                          velocity_times=self.velocity_times, animation=self.animation)
            if self._last is not None and self._last.field_values and self.figures:
                fields_figure(self.out_dir / "fields.png", history, self._last, result.scene)
        except Exception as exc:  # noqa: BLE001 -- figures must never cost the run its files
            log.warning("figures not written: %s: %s", type(exc).__name__, exc)
        self._first = self._last = None

    # -- helpers -------------------------------------------------------------------
    def _write(self, text: str) -> None:
        self._csv.write(text)
        # Flushed row by row: the CSV is complete up to the last state even if the process dies.
        self._csv.flush()

    def _write_vtu(self, frame) -> None:
        rel = f"{VTK_DIR}/step_{frame.step:06d}.vtu"
        if frame.solution is None or rel in self._pvd.files:
            return
        (self.out_dir / VTK_DIR).mkdir(exist_ok=True)
        write_solution_vtu(self.out_dir / rel, frame.solution, time=frame.t, extra=frame.field_values)
        self._pvd.add(frame.t, rel)

    def _save(self, result) -> dict:
        """summary.json and boundaries.npz; returns the whole boundary history."""
        out = self.out_dir
        new = {"t": result.t, "step": result.steps, "points": result.boundaries, "npoints": result.npoints}
        npz, js = out / "boundaries.npz", out / "summary.json"
        if not self.append:
            save(result, out)
            return new
        history = merge_boundaries(self._old, new) if self._old is not None else new
        write_history(npz, history)
        data = summary(result)
        data["resumed_from_step"] = int(result.first_step)
        if js.exists():
            earlier = json.loads(js.read_text())
            # The resumed result starts at the checkpoint: the first mesh is the earlier run's.
            data["mesh"]["initial"] = earlier["mesh"]["initial"]
            whole = _whole_run(earlier, result)
            if whole is not None:
                data["whole_run"] = whole
        js.write_text(json.dumps(data, indent=2) + "\n")
        return history


def _whole_run(earlier: dict, result) -> dict | None:
    """``steps``, ``solves``, ``wall_time_s`` and ``ms_per_step`` over every step from 0 of a resumed run:
    its own and those of the `earlier` run's summary (its ``whole_run`` if it was resumed too). None if
    that summary does not end where the resumed run starts, or does not reach back to step 0."""
    if earlier.get("steps") != result.first_step:
        return None
    before = earlier.get("whole_run")
    if before is None:
        if earlier.get("resumed_from_step"):
            return None
        before = {k: earlier[k] for k in ("steps", "solves", "wall_time_s", "ms_per_step")}
    loop_ms = before["ms_per_step"] * before["steps"] + 1e3 * result.loop_time
    return {"steps": int(result.nsteps), "solves": int(before["solves"] + result.nsolves),
            "wall_time_s": before["wall_time_s"] + result.wall_time, "ms_per_step": loop_ms / max(result.nsteps, 1)}


#: What a run writes into its folder (globs, relative to it); :func:`clear_run` removes these only.
RUN_FILES = ("scene.toml", "summary.json", "boundaries.npz", "diagnostics.csv", "solution.pvd", "checkpoint.npz",
             "growth.gif", "boundary.png", "mesh.png", "velocity.png", "area.png", "vtk/step_*.vtu",
             "*.tmp.npz", "*.pvd.tmp")


def clear_run(out) -> list[Path]:
    """Remove the files of an earlier run (``RUN_FILES``) from folder `out`; returns what was removed."""
    out = Path(out)
    removed = [p for pattern in RUN_FILES for p in sorted(out.glob(pattern)) if p.is_file()]
    for p in removed:
        p.unlink()
    vtk_dir = out / "vtk"
    if vtk_dir.is_dir() and not any(vtk_dir.iterdir()):
        vtk_dir.rmdir()
    if removed:
        log.info("%s: removed %d files of an earlier run", out, len(removed))
    return removed
