"""A run with its files, as the command line makes it and as ``ngslimb.run`` does from Python.

:func:`run` takes a scene (a :class:`~ngslimb.scene.scene.Scene`, a built-in name or a scene
file), changes keys if asked, and runs it; with ``out`` it writes everything
``ngslimb run`` writes (``summary.json``, ``boundaries.npz``, ``diagnostics.csv``, the
ParaView series, the figures, ``scene.toml``, ``checkpoint.npz``). A folder that holds an
earlier run is cleared of that run's files first (and of nothing else), so runs never
mix. :func:`attach` lists the observers that write the files and show progress.
"""

from __future__ import annotations

import logging
import math
import sys
from pathlib import Path

from ..model.symmetry import SYMMETRIES
from ..accuracy.driver import simulate
from ..scene.builtin import as_scene
from ..simulation.numerics import step_count
from .checkpoint import Checkpointer
from .progress import ProgressBar, interactive
from .writer import RunWriter, clear_run

__all__ = ["run", "attach"]

log = logging.getLogger(__name__)


def attach(scene, out=None, *, progress=None, append: bool = False) -> list:
    """The observers of a run: its files in `out` (if given) and a progress line.

    Parameters
    ----------
    scene : Scene
        Its ``[output]`` section says which files: ``vtk``/``vtk_every`` (the ParaView
        series: every ``vtk_every`` steps, 0 about 20 over the run), ``figures``,
        ``velocity_times``, ``animation``.
    out : str or Path, optional
    progress : bool or None
        True: always; False: never; None: on a terminal or in a notebook only.
    append : bool
        The run resumes one in `out` (``--resume``).
    """

    obs = []
    if out is not None:
        o = scene.output
        N, _ = step_count(scene.numerics["t_end"], scene.numerics["dt"])
        vtk_every = 0 if not o["vtk"] else (o["vtk_every"] or max(1, math.ceil(N / 20)))
        # The checkpoint first: if the user interrupts what follows, it is already consistent.
        obs.append(Checkpointer(out, every=max(1, min(100, N // 10 or 1))))
        obs.append(RunWriter(out, vtk_every=vtk_every, figures=o["figures"],
                             velocity_times=o["velocity_times"] or None, animation=o["animation"], append=append))
    if progress or progress is None and interactive(sys.stderr):
        obs.append(ProgressBar(scene.numerics["t_end"], measure=SYMMETRIES[scene.shape["symmetry"]].measure_name))
    return obs


def run(scene, out=None, *, progress=None, values: dict | None = None, **keys):
    """Run a scene and return its :class:`~ngslimb.simulation.history.Result`; with `out`, write its files.

    Parameters
    ----------
    scene : Scene, str or Path
        A Scene, a built-in scene's name (``ngslimb.scene.builtin.BUILTIN``), or a scene file.
    out : str or Path, optional
        Folder for everything ``ngslimb run`` writes; an earlier run's files there are
        removed first. None: no files (``Result.save(dir)`` writes them later).
    progress : bool or None
        A progress line: always, never, or (None) on a terminal or in a notebook.
    values : dict, optional
        ``{"section.key": value}`` changes (``Scene.with_values``).
    **keys
        Changes by key name (``M=64``, ``dt=1e-3``, ``element="taylor-hood"``; ``Scene.replace``).

    Returns
    -------
    Result

    Examples
    --------
    >>> res = ngslimb.run("semicircle", M=16, t_end=0.1)
    >>> res.status
    'finished'
    """

    sc = as_scene(scene)
    if values:
        sc = sc.with_values(values)
    if keys:
        sc = sc.replace(**keys)
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        clear_run(out)
        sc.write_toml(out / "scene.toml")
    return simulate(sc, observers=attach(sc, out, progress=progress))
