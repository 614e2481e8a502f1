"""One point of a sweep, run where it lands (this process or a Dask worker): a row of the table.

:func:`run_point` is the whole task a worker receives. It rebuilds the scene from a
plain dict (scenes hold read-only mappings, which do not pickle), applies the point's
changes, runs it (with its files in its own folder if the sweep has one) and returns
the row: the point's values, the status and message, and the run's numbers. It never
raises for what a run or a point can do wrong — a refused point, a failed run, a
time limit, an error in the user's ``collect`` — so one point cannot stop a sweep.
"""

from __future__ import annotations

import json
import logging
import math
import os
import socket
import time
import traceback
from pathlib import Path

from ..accuracy.driver import simulate
from ..errors import NgslimbError, TimeLimitError
from ..output.runner import attach
from ..output.summary import summary
from ..output.writer import clear_run
from ..scene.scene import Scene
from ..simulation.observers import Observer

__all__ = ["run_point", "row_of", "final_boundary", "TimeLimit", "QUIET_OUTPUT", "ROW_FILE"]

log = logging.getLogger(__name__)

#: A sweep's runs write no figures, ParaView series or animation unless the point asks.
QUIET_OUTPUT = {"output.vtk": False, "output.figures": [], "output.animation": False}
#: The row of a finished point, in its folder (what ``--resume`` reads).
ROW_FILE = "row.json"


class TimeLimit(Observer):
    """Stops a run (status "failed") once it has run longer than `seconds` of wall time.

    Checked after every step, so a limit is overrun by at most one step.
    """

    def __init__(self, seconds: float):
        self.seconds = float(seconds)
        self.t0 = time.perf_counter()

    def start(self, scene, resume=None) -> None:
        self.t0 = time.perf_counter()

    def frame(self, frame) -> None:
        if time.perf_counter() - self.t0 > self.seconds:
            raise TimeLimitError(f"the time limit of {self.seconds:g} s per run is reached")


def row_of(res) -> dict:
    """The numbers of a run for the sweep's table (``io.summary`` flattened, and the last state's diagnostics)."""

    s = summary(res)
    (x0, y0), (xM, yM) = s["endpoints"]
    mf = s["mesh"]["final"] or {}
    row = {k: s[k] for k in ("status", "message", "steps", "solves", "wall_time_s", "ms_per_step", "t_end")}
    row.update(x0=x0, y0=y0, xM=xM, yM=yM, area=s["area"], area_expected=s["area_expected"],
               area_balance_rel=s["area_balance_rel"], M=s["M"], dt=s["dt"], vertices=mf.get("vertices"),
               triangles=mf.get("triangles"))
    for key in ("radius_exact", "max_radial_error"):
        if key in s:
            row[key] = s[key]
    for key in ("min_chord", "max_chord", "max_abs_kappa"):
        col = res.diagnostics.get(key)
        if col is not None and len(col):
            row[key] = float(col[-1])
    return row


def final_boundary(res) -> dict:
    """A ``collect`` for sweeps: ``{"final_boundary": A0…AM at the last step}`` (importable, so it pickles),
    and ``"error_estimate"`` (the estimated total error at the end) for a run with an estimate, and
    ``"tol_family"`` (the family of its last run, ``ngslimb.accuracy.tol``) and ``"tol_value"`` (the absolute
    tolerance) for a run under ``numerics.tol``, the default's included."""
    out = {"final_boundary": res.final_boundary}
    if getattr(res, "estimate", None) is not None:
        out["error_estimate"] = float(res.estimate.total[-1])
    if getattr(res, "tolerance", None):
        out["tol_family"] = res.tolerance["runs"][-1]["family"]
        out["tol_value"] = float(res.tolerance["tol"])
    return out


def _failed(message: str) -> dict:
    return {"status": "failed", "message": message}


def run_point(job: dict) -> dict:
    """Run one point; returns its row (never raises for what the point or run does wrong).

    Parameters
    ----------
    job : dict
        ``id``; ``scene`` (``Scene.to_dict()``); ``values`` (``{"section.key": value}``);
        ``folder`` (str, or None for no files); ``time_limit`` (seconds or None);
        ``collect`` (None, or a callable ``f(result) -> dict`` whose scalars join the row);
        ``outputs`` (False: no figures, VTU or animation unless the point sets them).

    Returns
    -------
    dict
        ``id``, the values, ``status`` ("finished", "failed", "stopped" or "refused": the
        point is not a valid scene), ``message``, the run's numbers (:func:`row_of`), the
        ``collect`` entries, ``worker`` (host:pid) and ``folder``.
    """

    t0 = time.perf_counter()
    head = {"id": job["id"], **job["values"]}
    tail = {"worker": f"{socket.gethostname()}:{os.getpid()}", "folder": job.get("folder")}
    try:
        scene = Scene(**job["scene"])
        if not job.get("outputs", False):
            scene = scene.with_values(QUIET_OUTPUT)
        scene = scene.with_values(job["values"])
    except NgslimbError as exc:
        return {**head, "status": "refused", "message": str(exc), **tail}
    out = Path(job["folder"]) if job.get("folder") else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        (out / ROW_FILE).unlink(missing_ok=True)
        clear_run(out)
        scene.write_toml(out / "scene.toml")
    observers = attach(scene, out, progress=False)
    if job.get("time_limit"):
        observers.append(TimeLimit(job["time_limit"]))
    try:
        res = simulate(scene, observers=observers)
        row = {**head, **row_of(res)}
        if job.get("collect") is not None:
            row.update(job["collect"](res))
    except Exception as exc:  # noqa: BLE001 - a bug in one point (or in collect) must not end the sweep
        log.error("point %s: %s", job["id"], traceback.format_exc())
        row = {**head, **_failed(f"{type(exc).__name__}: {exc}")}
    row.update(tail, point_s=time.perf_counter() - t0)
    if out is not None:
        (out / ROW_FILE).write_text(json.dumps(_jsonable(row), indent=1) + "\n")
    return row


def _jsonable(row: dict) -> dict:
    """The row's JSON-ready part: numbers, strings, booleans, None and lists of them (arrays left out)."""
    out = {}
    for k, v in row.items():
        if isinstance(v, float) and not math.isfinite(v):
            v = None
        if v is None or isinstance(v, (bool, int, float, str)):
            out[k] = v
        elif isinstance(v, (list, tuple)) and all(isinstance(c, (bool, int, float, str)) for c in v):
            out[k] = list(v)
        elif hasattr(v, "item") and getattr(v, "ndim", 1) == 0:  # numpy scalars
            out[k] = v.item()
    return out
