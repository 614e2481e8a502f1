"""The figures a run leaves in its folder, as in the paper (Figs 3–8): drawn at the end, or again from the files.

``boundary.png``, ``mesh.png``, ``velocity.png``, ``area.png``, ``observed.png`` (where the scene
has ``output.observed``) (:data:`FIGURES`), ``fields.png`` for a run with fields, and ``growth.gif``.
With ``[units]``, the outlines' axes read in the named length (µm). :func:`write_figures` draws them from a run's
history; :func:`redraw` from its files alone (``ngslimb plot DIR``).
"""

from __future__ import annotations

import logging
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from ..errors import NgslimbError, ParameterError
from ..model.symmetry import SYMMETRIES
from ..scene.scene import Scene
from ..scene.schema import FIGURES
from ..simulation.state import solve_state
from ..verify.observed import SavedStates
from .boundaries import read_boundaries, unpad
from .diagnostics import CSV_NAME, read_diagnostics
from .surface_output import redraw_surface
from .plotting import (animate_boundaries, in_units, plot_area, plot_boundaries, plot_mesh, plot_observed,
                       plot_revolution, plot_scalar, plot_velocity)

__all__ = ["GIF_NAME", "write_figures", "redraw", "check_figures", "fields_figure"]

log = logging.getLogger(__name__)


GIF_NAME = "growth.gif"


# States drawn in boundary.png (the paper's Figs 3 and 8 show three to five).
_HISTORY_STATES = 5


# The paper's arrow scale for Figs 5 and 7.
_VELOCITY_SCALE = 0.2


_DPI = 120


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

            self.cache[s] = solve_state(self.scene, unpad(self.points[k]), float(self.t[k]))
        return self.cache[s]


def _units(states):
    return states.scene.make_units() if states is not None and states.scene is not None else None


def _boundary_png(path, history, curve="spline", diagnostics=None, states=None, **_):
    fig, (ax,) = _figure()

    idx = _spread(len(history["t"]), _HISTORY_STATES)
    plot_boundaries(history, steps=history["step"][idx], ax=ax, curve=curve)
    # With an estimate (numerics.estimate, the default's tolerance), the error of the last boundary.
    err = np.asarray((diagnostics or {}).get("err_total", ()), dtype=float)
    if np.isfinite(err).any():
        ax.set_title(f"last boundary ± {err[np.isfinite(err)][-1]:.2g} (estimated)", fontsize=10)
    in_units(ax, _units(states))
    return _save(fig, path)


def _observed_png(path, history, curve="spline", states=None, **_):
    obs = states.scene.observed() if states is not None and states.scene is not None else None
    if obs is None:
        return None  # no output.observed: nothing to compare with
    reached = obs.up_to(float(history["t"][-1]))
    if not reached:
        log.info("%s not drawn: the run stopped before the first observed time", path.name)
        return None
    fig, (ax,) = _figure()
    # The last state saved at each time (a resumed run may hold one twice), as Result.boundary_at_time.
    saved = SavedStates({float(t): unpad(P) for t, P in zip(history["t"], history["points"], strict=True)})
    plot_observed(saved, reached, ax=ax, curve=curve, units=_units(states))
    ax.set_title("the run (solid) against the observed outlines (dashed)", fontsize=10)
    return _save(fig, path)


def _revolution_png(path, history, curve="spline", states=None, **_):
    scene = states.scene if states is not None else None
    if scene is None or not SYMMETRIES[scene.shape["symmetry"]].weighted:
        return None  # a planar bud: its outline is the whole of it
    idx = _spread(len(history["t"]), 3)
    return _save(plot_revolution(history, times=history["t"][idx], curve=curve), path)


def _area_png(path, history, diagnostics=None, measure="area", **_):
    if diagnostics is None or not len(diagnostics.get("t", ())):
        log.info("no diagnostics: %s not drawn", path.name)
        return None

    fig, (ax,) = _figure()
    d = SimpleNamespace(t_all=diagnostics["t"], area=diagnostics["area"], area_expected=diagnostics["area_expected"])
    plot_area(d, ax=ax, measure=measure)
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
    def draw(sol, ax):
        return plot_mesh(sol.domain, ax=ax).get_title()

    return _solved_panels(path, states, _spread(len(history["t"]), 2), draw)


def _velocity_png(path, history, states=None, velocity_times=None, **_):
    t = np.asarray(history["t"], dtype=float)
    if velocity_times is None:
        idx = _spread(len(t), 2)
    else:
        idx = sorted({int(np.argmin(np.abs(t - float(x)))) for x in np.atleast_1d(velocity_times)})

    def draw(sol, ax):
        plot_velocity(sol, ax=ax, scale=_VELOCITY_SCALE)
        return f"scale {_VELOCITY_SCALE:g}"

    return _solved_panels(path, states, idx, draw)


_DRAW = {"boundary": _boundary_png, "mesh": _mesh_png, "velocity": _velocity_png, "area": _area_png,
         "observed": _observed_png, "revolution": _revolution_png}


def fields_figure(path, history, frame, scene) -> Path:
    """fields.png: each field of the last state in colour, under the boundary history."""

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


def check_figures(figures) -> tuple[str, ...]:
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
        `velocity_times`), ``area`` (|Ω_h| and the mass balance against t), ``observed``
        (the run against the scene's ``output.observed``; added wherever it is set).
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
    figures = check_figures(figures)
    if figures and "observed" not in figures and scene is not None and scene.observed() is not None:
        figures += ("observed",)  # a run given observations shows them
    if figures and "revolution" not in figures and scene is not None and SYMMETRIES[scene.shape["symmetry"]].weighted:
        figures += ("revolution",)  # a bud of revolution is shown as the body too
    history = {k: np.asarray(history[k]) for k in ("t", "step", "points")}
    if len(history["t"]) == 0:
        log.warning("no saved boundary in %s: no figures", out)
        return []
    states = _States(history, scene, solutions)
    # The run's own boundary representation, as everywhere it needs κ or ν.
    curve = scene.numerics["curvature"] if scene is not None else "spline"
    measure = SYMMETRIES[scene.shape["symmetry"]].measure_name if scene is not None else "area"
    written = []
    for name in figures:
        try:
            path = _DRAW[name](out / f"{name}.png", history, diagnostics=diagnostics, states=states,
                               velocity_times=velocity_times, curve=curve, measure=measure)
        # Any error at all: a figure is never worth losing the other files of a run for.
        except Exception as exc:  # noqa: BLE001
            log.warning("%s.png not written: %s: %s", name, type(exc).__name__, exc)
            continue
        if path is not None:
            written.append(path)
    if animation:

        try:
            written.append(animate_boundaries(history, out / GIF_NAME, curve=curve))
        except Exception as exc:  # noqa: BLE001 -- as above
            log.warning("%s not written: %s: %s", GIF_NAME, type(exc).__name__, exc)
    log.info("figures in %s: %s", out, ", ".join(p.name for p in written) or "none")
    return written


def _load_scene(out: Path):
    """The scene saved beside the results (``scene.toml``), or None, saying why."""

    path = out / "scene.toml"
    if not path.exists():
        log.info("no %s: meshes and velocities cannot be solved again", path)
        return None
    try:
        return Scene.from_toml(path)
    except NgslimbError as exc:
        log.warning("%s not read: %s", path, exc)
        return None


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
    if (out / "surfaces.npz").exists():  # a bud in three dimensions
        return redraw_surface(out)
    history = read_boundaries(npz)
    diag = read_diagnostics(out / CSV_NAME) if (out / CSV_NAME).exists() else None
    if scene is None:
        scene = _load_scene(out)
    return write_figures(out, history, diag, scene, figures=figures, velocity_times=velocity_times,
                         animation=animation)
