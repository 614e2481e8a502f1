"""The files a run leaves in its folder, written while it runs: :class:`RunWriter`.

A :class:`RunWriter` is an :class:`~ngslimb.observers.Observer`. Pass it to
:func:`~ngslimb.simulate.simulate` and the output folder fills up as the run goes:

===========================  ===========================================================
``diagnostics.csv``          one row per state (:data:`COLUMNS`), flushed as it arrives
``vtk/step_NNNNNN.vtu``      v_h and p_h on that step's mesh (with ``vtk_every > 0``)
``solution.pvd``             ParaView index of the ``.vtu`` files, rewritten after each
``summary.json``             :func:`ngslimb.io.summary`, at the end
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

import csv
import json
import logging
import math
import os
import re
import time
import xml.etree.ElementTree as ET
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from . import io, vtk
from .vtk import read_pvd
from .errors import NgslimbError, ParameterError
from .observers import COLUMNS, ESTIMATE_COLUMNS, Observer
from .scenes import FIGURES

__all__ = [
    "RunWriter", "write_figures", "redraw", "save_result", "merge_boundaries", "read_diagnostics",
    "write_diagnostics", "read_pvd",
    "COLUMNS", "FIGURES",
]

log = logging.getLogger(__name__)

CSV_NAME = "diagnostics.csv"
PVD_NAME = "solution.pvd"
VTK_DIR = "vtk"
GIF_NAME = "growth.gif"

# States drawn in boundary.png (the paper's Figs 3 and 8 show three to five).
_HISTORY_STATES = 5
# The paper's arrow scale for Figs 5 and 7.
_VELOCITY_SCALE = 0.2
_DPI = 120
_VTU_NAME = re.compile(r"step_(\d+)\.vtu$")


# -- diagnostics.csv ------------------------------------------------------------------


def _num(x) -> str:
    """Shortest text that reads back as the same float64 ('nan' for NaN)."""
    return repr(float(x))


def _row(values) -> str:
    """One line of ``diagnostics.csv`` from the values of :data:`COLUMNS` (``Frame.diagnostics``)."""
    step, *floats, nv, ntri, ms = values

    def count(n):  # a state that could not be meshed has no mesh size: an empty field reads back as NaN
        return "" if not np.isfinite(n) else str(int(n))

    return ",".join([str(int(step)), *map(_num, floats), count(nv), count(ntri), f"{ms:.3f}"]) + "\n"


def _field_row(base: str, totals) -> str:
    """A row of :func:`_row` with the fields' totals (``total_NAME`` columns) after it."""
    return base if not len(totals) else base[:-1] + "," + ",".join(map(_num, totals)) + "\n"


def write_diagnostics(path, diagnostics: dict) -> Path:
    """Write ``diagnostics.csv`` from columns (``Result.diagnostics``), the format :class:`RunWriter` writes:
    :data:`COLUMNS`, then ``total_NAME`` (∫Ω c) of each field of a run with fields."""
    path = Path(path)
    extra = [c for c in diagnostics if c.startswith("total_")] + [c for c in ESTIMATE_COLUMNS if c in diagnostics]
    rows = list(zip(*(diagnostics[c] for c in COLUMNS), strict=True))
    more = list(zip(*(diagnostics[c] for c in extra), strict=True)) if extra else [()] * len(rows)
    text = "".join(_field_row(_row(r), vals) for r, vals in zip(rows, more, strict=True))
    path.write_text(",".join(COLUMNS + tuple(extra)) + "\n" + text)
    return path


def add_estimate(path, result) -> None:
    """Add the estimate's columns to a run's ``diagnostics.csv`` (rows matched by step; a resumed run's earlier
    rows get empty fields)."""
    path = Path(path)
    diag = read_diagnostics(path)
    diag.update(result.estimate.columns(diag["step"]))
    write_diagnostics(path, diag)


def read_diagnostics(path) -> dict:
    """Read ``diagnostics.csv`` into a dict of arrays, one per column.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    dict
        Column name -> ndarray of shape (rows,): ``step`` as int, the others as
        float (an empty field, e.g. the mesh size of a state that could not be
        meshed, is NaN). A row cut short by a run that died is ignored.
    """
    with open(path, newline="") as fh:
        reader = csv.reader(fh)
        header = next(reader, None)
        if header is None:
            raise ParameterError(f"{path}: empty file, expected the header {','.join(COLUMNS)}")
        rows = [r for r in reader if len(r) == len(header)]
    out = {}
    for i, name in enumerate(header):
        col = np.array([float(r[i]) if r[i] != "" else np.nan for r in rows], dtype=float)
        out[name] = col.astype(int) if name == "step" else col
    return out


def _prepare_append(path: Path) -> set[int]:
    """Steps already in an existing CSV; checks its header and drops a half-written last row."""
    text = path.read_text()
    if not text:
        return set()
    header = text.split("\n", 1)[0]
    names = header.split(",")
    extra = names[len(COLUMNS):]
    if names[: len(COLUMNS)] == list(COLUMNS) and set(extra) & set(ESTIMATE_COLUMNS) and all(
            c.startswith("total_") or c in ESTIMATE_COLUMNS for c in extra):
        # An estimated run's file: the estimate was of that run, the resumed one is not estimated yet.
        diag = read_diagnostics(path)
        write_diagnostics(path, {c: diag[c] for c in diag if c not in ESTIMATE_COLUMNS})
        return set(int(s) for s in diag["step"])
    if header != ",".join(COLUMNS):
        raise ParameterError(f"{path}: cannot append, its columns are {header!r}, expected {','.join(COLUMNS)!r}")
    if not text.endswith("\n"):
        # The previous run died in the middle of a row: keep only the complete ones.
        with open(path, "r+") as fh:
            fh.truncate(len(text[: text.rfind("\n") + 1].encode()))
    return set(int(s) for s in read_diagnostics(path)["step"])


# -- boundaries.npz and the .pvd ----------------------------------------------------------


def _unpad(P: np.ndarray) -> np.ndarray:
    """A saved boundary without its NaN padding rows."""
    return P[np.isfinite(P[:, 0])]


def merge_boundaries(old: dict, new: dict) -> dict:
    """Join the saved boundaries of a run and of its resumed continuation.

    Parameters
    ----------
    old, new : dict
        ``t`` (K,), ``step`` (K,), ``points`` (K, M + 1, 2) and optionally ``npoints``, as read by
        :func:`ngslimb.io.read_boundaries`; `new` starts where `old` stopped
        (the checkpoint state is in both).

    Returns
    -------
    dict
        The same keys, sorted by step, each step once. Where both hold a step,
        `old`'s state is kept, as ``diagnostics.csv`` keeps its first row of a
        step: the checkpoint is the same state in both.

    Raises
    ------
    ParameterError
        If the arrays are not boundary histories.
    """
    t_o, s_o, p_o = (np.asarray(old[k]) for k in ("t", "step", "points"))
    t_n, s_n, p_n = (np.asarray(new[k]) for k in ("t", "step", "points"))
    if p_o.shape[2:] != p_n.shape[2:] or p_o.ndim != 3 or p_n.ndim != 3:
        raise ParameterError(f"cannot merge boundaries of shapes {p_o.shape[1:]} and {p_n.shape[1:]}")
    n_o = np.asarray(old.get("npoints", np.full(len(t_o), p_o.shape[1])))
    n_n = np.asarray(new.get("npoints", np.full(len(t_n), p_n.shape[1])))
    width = max(p_o.shape[1], p_n.shape[1])  # point management may change M: pad with NaN

    def padded(p):
        return p if p.shape[1] == width else np.concatenate(
            [p, np.full((len(p), width - p.shape[1], 2), np.nan)], axis=1)

    keep = ~np.isin(s_n, s_o)
    t = np.concatenate([t_o, t_n[keep]])
    step = np.concatenate([s_o, s_n[keep]])
    points = np.concatenate([padded(p_o), padded(p_n)[keep]])
    npoints = np.concatenate([n_o, n_n[keep]])
    order = np.argsort(step, kind="stable")
    return {"t": t[order].astype(float), "step": step[order].astype(int), "points": points[order],
            "npoints": npoints[order].astype(int)}


def _vtu_time(path: Path) -> float:
    """The ``time`` field data of a .vtu written by :func:`ngslimb.vtk.write_vtu` (read up to it only)."""
    for _, el in ET.iterparse(path):
        if el.tag == "DataArray" and el.get("Name") == "time":
            return float(el.text.split()[0])
    raise ParameterError(f"{path} has no 'time' field data")


def _pvd_from_files(out: Path) -> list[tuple[float, str]]:
    """Rebuild the index from the .vtu files themselves, when the .pvd is gone."""
    files = sorted((out / VTK_DIR).glob("step_*.vtu"), key=lambda p: int(_VTU_NAME.search(p.name).group(1)))
    return [(_vtu_time(p), f"{VTK_DIR}/{p.name}") for p in files]


# -- figures ----------------------------------------------------------------------


def _figure(ncols: int = 1):
    """A figure with `ncols` axes in a row; no pyplot, so no backend is involved."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5 * ncols, 5), layout="constrained")
    return fig, list(fig.subplots(1, ncols, squeeze=False)[0])


def _save(fig, path: Path) -> Path:
    # zlib level 1: measured 0.049 s a figure against 0.081 s at matplotlib's default, and no larger file.
    fig.savefig(path, dpi=_DPI, pil_kwargs={"compress_level": 1})
    return path


def _spread(K: int, n: int) -> list[int]:
    """Up to n indices out of 0..K-1, evenly spaced, first and last included."""
    return sorted(set(np.round(np.linspace(0, K - 1, min(K, n))).astype(int).tolist()))


class _States:
    """Stokes solutions of saved states: those handed in, else solved again from the boundary."""

    def __init__(self, history: dict, scene, solutions: dict | None):
        self.t, self.step, self.points = history["t"], history["step"], history["points"]
        self.scene = scene
        self.cache = {int(s): sol for s, sol in (solutions or {}).items() if sol is not None}

    def get(self, k: int):
        """The solution of saved state k; None (logged) if there is none and no scene to solve it."""
        s = int(self.step[k])
        if s not in self.cache:
            if self.scene is None:
                return None
            from .simulate import solve_state

            self.cache[s] = solve_state(self.scene, _unpad(self.points[k]), float(self.t[k]))
        return self.cache[s]


def _boundary_png(path, history, curve="spline", **_):
    fig, (ax,) = _figure()
    from .plotting import plot_boundaries

    idx = _spread(len(history["t"]), _HISTORY_STATES)
    plot_boundaries(history, steps=history["step"][idx], ax=ax, curve=curve)
    return _save(fig, path)


def _area_png(path, history, diagnostics=None, **_):
    if diagnostics is None or not len(diagnostics.get("t", ())):
        log.info("no diagnostics: %s not drawn", path.name)
        return None
    from .plotting import plot_area

    fig, (ax,) = _figure()
    d = SimpleNamespace(t_all=diagnostics["t"], area=diagnostics["area"], area_expected=diagnostics["area_expected"])
    plot_area(d, ax=ax)
    return _save(fig, path)


def _solved_panels(path, states: _States, idx: list[int], draw) -> Path | None:
    """One panel per saved state in idx, drawn by ``draw(solution, ax)``; None if a state has no solution."""
    sols = [states.get(k) for k in idx]
    if any(s is None for s in sols):
        log.info("%s not drawn: no scene to solve saved states with, and no solution kept for them", path.name)
        return None
    fig, axes = _figure(len(idx))
    for k, sol, ax in zip(idx, sols, axes, strict=True):
        title = draw(sol, ax)
        ax.set_title(f"step {int(states.step[k])}, t = {states.t[k]:.4g}" + (f": {title}" if title else ""))
    return _save(fig, path)


def _mesh_png(path, history, states=None, **_):
    from .plotting import plot_mesh

    def draw(sol, ax):
        return plot_mesh(sol.domain, ax=ax).get_title()

    return _solved_panels(path, states, _spread(len(history["t"]), 2), draw)


def _velocity_png(path, history, states=None, velocity_times=None, **_):
    from .plotting import plot_velocity

    t = np.asarray(history["t"], dtype=float)
    if velocity_times is None:
        idx = _spread(len(t), 2)
    else:
        idx = sorted({int(np.argmin(np.abs(t - float(x)))) for x in np.atleast_1d(velocity_times)})

    def draw(sol, ax):
        plot_velocity(sol, ax=ax, scale=_VELOCITY_SCALE)
        return f"scale {_VELOCITY_SCALE:g}"

    return _solved_panels(path, states, idx, draw)


_DRAW = {"boundary": _boundary_png, "mesh": _mesh_png, "velocity": _velocity_png, "area": _area_png}


def _fields_png(path, history, frame, scene) -> Path:
    """fields.png: each field of the last state in colour, under the boundary history."""
    from .plotting import plot_boundaries, plot_scalar

    names = list(frame.field_values)
    fig, axes = _figure(len(names))
    idx = _spread(len(history["t"]), _HISTORY_STATES)
    curve = scene.numerics["curvature"] if scene is not None else "spline"
    for ax, name in zip(axes, names, strict=True):
        plot_scalar(frame.domain, frame.field_values[name], ax=ax, label=name)
        plot_boundaries({k: history[k][idx] for k in ("t", "step", "points")}, ax=ax, curve=curve)
        # Below the axes: inside, the legend would hide the field where it is (at the axis).
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=len(idx), fontsize=8, frameon=False)
        ax.set_title(f"{name} at t = {frame.t:.4g}")
    return _save(fig, path)


def _check_figures(figures) -> tuple[str, ...]:
    figures = tuple(figures)
    unknown = [f for f in figures if f not in _DRAW]
    if unknown:
        raise ParameterError(f"unknown figures {unknown}; known: {', '.join(FIGURES)}")
    return figures


def write_figures(out_dir, history: dict, diagnostics: dict | None = None, scene=None, solutions: dict | None = None,
                  *, figures=FIGURES, velocity_times=None, animation: bool = True) -> list[Path]:
    """Draw a run's figures into `out_dir`: ``NAME.png`` for each of `figures`, ``growth.gif``.

    A figure that cannot be drawn is logged (warning) and skipped; the others are
    still written, so a failed run gets whatever its states allow.

    Parameters
    ----------
    out_dir : str or Path
        Existing folder.
    history : dict
        ``t`` (K,), ``step`` (K,), ``points`` (K, M + 1, 2): the saved boundaries.
    diagnostics : dict, optional
        Columns of ``diagnostics.csv`` (:func:`read_diagnostics`); ``area.png``
        needs ``t``, ``area`` and ``area_expected``.
    scene : Scene, optional
        To mesh and solve saved states again (``mesh.png``, ``velocity.png``) when
        `solutions` does not have them; without either those figures are skipped.
    solutions : dict, optional
        Step -> StokesSolution already computed (the writer keeps the first and
        the last state's).
    figures : sequence of str
        Any of :data:`FIGURES`: ``boundary`` (~5 states from first to last),
        ``mesh`` (first and last state), ``velocity`` (arrows, scale 0.2, at
        `velocity_times`), ``area`` (|Ω_h| and the mass balance against t).
    velocity_times : sequence of float, optional
        Times of ``velocity.png``'s panels, each drawn at the nearest saved state;
        default the first and the last.
    animation : bool
        Also write ``growth.gif``: the boundary over the saved states (≤ 60 frames).

    Returns
    -------
    list of Path
        The files written.
    """
    out = Path(out_dir)
    figures = _check_figures(figures)
    history = {k: np.asarray(history[k]) for k in ("t", "step", "points")}
    if len(history["t"]) == 0:
        log.warning("no saved boundary in %s: no figures", out)
        return []
    states = _States(history, scene, solutions)
    # The run's own boundary representation, as everywhere it needs κ or ν.
    curve = scene.numerics["curvature"] if scene is not None else "spline"
    written = []
    for name in figures:
        try:
            path = _DRAW[name](out / f"{name}.png", history, diagnostics=diagnostics, states=states,
                               velocity_times=velocity_times, curve=curve)
        # Any error at all: a figure is never worth losing the other files of a run for.
        except Exception as exc:  # noqa: BLE001
            log.warning("%s.png not written: %s: %s", name, type(exc).__name__, exc)
            continue
        if path is not None:
            written.append(path)
    if animation:
        from .plotting import animate_boundaries

        try:
            written.append(animate_boundaries(history, out / GIF_NAME, curve=curve))
        except Exception as exc:  # noqa: BLE001 -- as above
            log.warning("%s not written: %s: %s", GIF_NAME, type(exc).__name__, exc)
    log.info("figures in %s: %s", out, ", ".join(p.name for p in written) or "none")
    return written


def _load_scene(out: Path):
    """The scene saved beside the results (``scene.toml``), or None, saying why."""
    from .scenes import Scene

    path = out / "scene.toml"
    if not path.exists():
        log.info("no %s: meshes and velocities cannot be solved again", path)
        return None
    try:
        return Scene.from_toml(path)
    except NgslimbError as exc:
        log.warning("%s not read: %s", path, exc)
        return None


def save_result(res, out_dir, *, vtk: bool | None = None, figures=None, animation: bool | None = None) -> Path:
    """Write a finished :class:`~ngslimb.history.Result` as ``ngslimb run`` would have: the same files.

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
    from .checkpoint import write_checkpoint
    from .runner import clear_run

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    clear_run(out)
    sc, o = res.scene, res.scene.output
    sc.write_toml(out / "scene.toml")
    io.save(res, out)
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


def _series_from(res, out: Path) -> None:
    """The ParaView series of the saved states at the scene's cadence, each solved again."""
    from .simulate import solve_state

    every = res.scene.output["vtk_every"] or max(1, math.ceil(max(res.nsteps, 1) / 20))
    picks = [k for k, s in enumerate(res.steps) if s % every == 0 or k == len(res.steps) - 1]
    (out / VTK_DIR).mkdir(exist_ok=True)
    index = vtk.PVDIndex(out / PVD_NAME)
    for k in picks:
        rel = f"{VTK_DIR}/step_{int(res.steps[k]):06d}.vtu"
        sol = solve_state(res.scene, res.boundary_at(k), float(res.t[k]))
        vtk.write_solution_vtu(out / rel, sol, time=float(res.t[k]))
        index.add(float(res.t[k]), rel)


def redraw(out_dir, scene=None, *, figures=FIGURES, velocity_times=None, animation: bool = True) -> list[Path]:
    """Draw a finished run's figures again from its files (``ngslimb plot DIR``).

    Reads ``boundaries.npz`` (required), ``diagnostics.csv`` (for ``area.png``)
    and, when `scene` is not given, ``scene.toml`` to solve the states that the
    mesh and velocity figures show; without a scene those two are skipped.

    Parameters
    ----------
    out_dir : str or Path
        A run's output folder.
    scene : Scene, optional
    figures, velocity_times, animation
        As for :func:`write_figures`.

    Returns
    -------
    list of Path
        The files written.

    Raises
    ------
    ParameterError
        If there is no ``boundaries.npz`` in `out_dir`.
    """
    out = Path(out_dir)
    npz = out / "boundaries.npz"
    if not npz.exists():
        raise ParameterError(f"no {npz}: not a run's output folder")
    history = io.read_boundaries(npz)
    diag = read_diagnostics(out / CSV_NAME) if (out / CSV_NAME).exists() else None
    if scene is None:
        scene = _load_scene(out)
    return write_figures(out, history, diag, scene, figures=figures, velocity_times=velocity_times,
                         animation=animation)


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
        self.figures = _check_figures(figures)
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
        self._csv_steps: set[int] = set()
        pvd_entries = []
        path = out / CSV_NAME
        if self.append and path.exists():
            self._csv_steps = _prepare_append(path)
            self._csv = open(path, "a")
        else:
            self._csv = open(path, "w")
        self._extra = tuple(f"total_{f.name}" for f in getattr(scene, "field_specs", ()))
        if self._csv.tell() == 0:
            self._write(",".join(COLUMNS + self._extra) + "\n")
        if self.append and self.vtk_every:
            pvd = out / PVD_NAME
            if pvd.exists():
                pvd_entries = read_pvd(pvd)
            elif (out / VTK_DIR).is_dir():
                pvd_entries = _pvd_from_files(out)
        self._pvd = vtk.PVDIndex(out / PVD_NAME, pvd_entries)
        npz = out / "boundaries.npz"
        self._old = io.read_boundaries(npz) if self.append and npz.exists() else None
        self._saved: list = []  # (t, step, points) of the states the run's history keeps
        self._flushed = time.monotonic()

    def frame(self, frame) -> None:
        """Add the state's CSV row; write its .vtu when it is due."""
        if frame.step not in self._csv_steps:
            totals = frame.field_totals()
            self._write(_field_row(_row(frame.diagnostics()), [totals.get(c, np.nan) for c in self._extra]))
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
        from .history import _stack

        t, step, points = zip(*self._saved, strict=True)
        P, npoints = _stack(list(points))
        history = {"t": np.array(t), "step": np.array(step), "points": P, "npoints": npoints}
        if self._old is not None:
            history = merge_boundaries(self._old, history)
        io.write_history(self.out_dir / "boundaries.npz", history)
        self._flushed = time.monotonic()

    def finish(self, result) -> None:
        """Close the CSV; write summary.json, boundaries.npz and (unless interrupted) the figures."""
        if self._csv is not None:
            self._csv.close()
            self._csv = None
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
                _fields_png(self.out_dir / "fields.png", history, self._last, result.scene)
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
        vtk.write_solution_vtu(self.out_dir / rel, frame.solution, time=frame.t, extra=frame.field_values)
        self._pvd.add(frame.t, rel)

    def _save(self, result) -> dict:
        """summary.json and boundaries.npz; returns the whole boundary history."""
        out = self.out_dir
        new = {"t": result.t, "step": result.steps, "points": result.boundaries, "npoints": result.npoints}
        npz, js = out / "boundaries.npz", out / "summary.json"
        if not self.append:
            io.save(result, out)
            return new
        history = merge_boundaries(self._old, new) if self._old is not None else new
        io.write_history(npz, history)
        data = io.summary(result)
        if js.exists():
            # The resumed result starts at the checkpoint: the first mesh is the earlier run's.
            data["mesh"]["initial"] = json.loads(js.read_text())["mesh"]["initial"]
        data["resumed_from_step"] = int(result.steps[0])
        js.write_text(json.dumps(data, indent=2) + "\n")
        return history
