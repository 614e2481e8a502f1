"""Parameter sweeps: one run per point of a grid, on this machine's cores or any Dask cluster.

:func:`sweep` is ``ngslimb sweep`` from Python. Each point of the :class:`~ngslimb.studies.grid.Grid`
is the scene with that point's keys changed; its run lands in ``OUT/runs/<id>/`` (its
``scene.toml``, ``summary.json``, ``boundaries.npz``, ``diagnostics.csv``, ``row.json``;
figures, ParaView files and animation off unless asked), and its row in the tables
``OUT/sweep.csv`` and ``OUT/sweep.json`` (the grid values, status, message, steps,
solves, wall time, end points, area balance, mesh, the last state's diagnostics).

A point whose keys make no valid scene is "refused" (its row says why) without being
sent anywhere; a failed run, a time limit, or a worker that dies is "failed" with the
reason; none of them stops the sweep. The tables are rewritten as rows arrive, and
each run leaves its ``row.json`` last, so a killed sweep loses no finished run:
``sweep(..., resume=True)`` (``ngslimb sweep --resume OUT``) runs again only the points
without a finished row.
"""

from __future__ import annotations

import json
import logging
import math
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import NgslimbError, ParameterError
from ..output.progress import interactive
from ..scene.builtin import as_scene
from ..scene.scene import Scene
from .engines import make_engine
from .grid import Grid, point_id
from .pointrun import QUIET_OUTPUT, ROW_FILE, _jsonable, run_point

__all__ = ["sweep", "resume_sweep", "SweepResult", "SweepProgress", "read_sweep"]

log = logging.getLogger(__name__)

TABLE = "sweep.csv"
STATE = "sweep.json"
#: The columns of a sweep's table after the grid keys, in order (those a run has).
COLUMNS = ("status", "message", "steps", "solves", "wall_time_s", "ms_per_step", "t_end", "x0", "y0", "xM", "yM",
           "area", "area_expected", "area_balance_rel", "M", "dt", "vertices", "triangles", "radius_exact",
           "max_radial_error", "min_chord", "max_chord", "max_abs_kappa")
TRAILING = ("worker", "folder", "point_s")


@dataclass
class SweepResult:
    """The rows of a sweep, in grid order.

    Attributes
    ----------
    rows : list of dict
        One per point: ``id``, the point's keys, ``status`` ("finished", "failed",
        "refused", "stopped", or "missing" for a point a stopped sweep did not reach),
        ``message`` and the run's numbers; a ``collect`` function's entries (arrays
        too, kept here only).
    keys : list of str
        The grid's keys.
    out : Path or None
    seconds : float
        Wall time of the sweep (this call).
    engine : str
        Where the points ran.
    ran : int
        Points run by this call (the others were refused, or finished before a resume).
    """

    rows: list
    keys: list
    out: Path | None = None
    seconds: float = 0.0
    engine: str = ""
    ran: int = 0
    interrupted: bool = field(default=False, repr=False)

    def column(self, name: str) -> np.ndarray:
        """One column over the rows (NaN where a row has no value)."""
        vals = [r.get(name) for r in self.rows]
        if all(isinstance(v, (int, float, np.number)) or v is None for v in vals):
            return np.array([np.nan if v is None else v for v in vals], dtype=float)
        return np.array(vals, dtype=object)

    def counts(self) -> dict:
        out: dict = {}
        for r in self.rows:
            out[r["status"]] = out.get(r["status"], 0) + 1
        return out

    @property
    def success(self) -> bool:
        """Every point finished."""
        return all(r["status"] == "finished" for r in self.rows)

    def where(self, status: str = "finished") -> list:
        """The rows of one status."""
        return [r for r in self.rows if r["status"] == status]

    def __repr__(self) -> str:
        c = ", ".join(f"{v} {k}" for k, v in self.counts().items())
        return f"SweepResult({len(self.rows)} points: {c}; {self.seconds:.1f} s, {self.engine})"


def _fields(rows: list, keys: list) -> list:
    seen = dict.fromkeys(["id", *keys])
    for c in COLUMNS:
        if any(c in r for r in rows):
            seen[c] = None
    for r in rows:
        for k, v in r.items():
            if k not in seen and k not in TRAILING and _jsonable({k: v}):
                seen[k] = None
    return [*seen, *TRAILING]


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def _write_tables(out: Path, state: dict, rows: list, keys: list) -> None:
    import csv
    import io

    fields = _fields(rows, keys)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=fields, extrasaction="ignore")
    w.writeheader()
    for r in rows:
        w.writerow({k: v for k, v in _jsonable(r).items() if k in fields})
    _write_atomic(out / TABLE, buf.getvalue())
    _write_atomic(out / STATE, json.dumps({**state, "rows": [_jsonable(r) for r in rows]}, indent=1) + "\n")


class SweepProgress:
    """``sweep: 12/32 done (1 failed), 2 running, 0.8 s/run, ETA 16 s``.

    On a terminal or in a notebook one line redrawn at every arrival; elsewhere (a log,
    a batch job) a line every 10 % of the points or every 30 s.
    """

    def __init__(self, total: int, slots: int, stream=None, live: bool | None = None):
        self.total, self.slots = total, max(1, slots)
        self.stream = sys.stderr if stream is None else stream
        self.live = interactive(self.stream) if live is None else live
        self.t0 = self.last = time.perf_counter()
        self.done = self.failed = 0
        self._next_frac = 0.1

    def line(self) -> str:
        el = time.perf_counter() - self.t0
        running = min(self.slots, self.total - self.done)
        rate = el / self.done if self.done else float("nan")
        eta = rate * (self.total - self.done)
        eta_s = f"ETA {eta:.0f} s" if math.isfinite(eta) else "ETA –"
        fail = f" ({self.failed} failed)" if self.failed else ""
        return (f"sweep: {self.done}/{self.total} done{fail}, {running} running, "
                f"{rate:.2g} s/run, {eta_s}" if self.done else f"sweep: 0/{self.total} done, {running} running")

    def __call__(self, row: dict) -> None:
        self.done += 1
        self.failed += row["status"] not in ("finished",)
        now = time.perf_counter()
        if self.live:
            end = "\n" if self.done == self.total else ""
            print("\r" + self.line(), end=end, file=self.stream, flush=True)
        elif self.done / self.total >= self._next_frac or now - self.last >= 30 or self.done == self.total:
            print(self.line(), file=self.stream, flush=True)
            self._next_frac = math.floor(10 * self.done / self.total + 1) / 10
            self.last = now


def read_sweep(out) -> dict:
    """The saved state of the sweep in folder `out` (``sweep.json``), with each run's ``row.json`` read again."""
    out = Path(out)
    try:
        state = json.loads((out / STATE).read_text())
    except FileNotFoundError:
        raise ParameterError(f"{out}: no sweep here ({STATE} is missing)") from None
    except (OSError, ValueError) as exc:
        raise ParameterError(f"{out}/{STATE}: cannot read: {exc}") from None
    return state


def _finished_rows(out: Path, points: list, ids: list) -> dict:
    """The points of folder `out` whose run finished with the same values (their row.json)."""
    done = {}
    for pid, p in zip(ids, points, strict=True):
        f = out / "runs" / pid / ROW_FILE
        try:
            row = json.loads(f.read_text())
        except (OSError, ValueError):
            continue
        same = all(row.get(k) == _jsonable({k: v}).get(k) for k, v in p.items())
        if row.get("status") == "finished" and same:
            done[pid] = row
    return done


def sweep(scene, grid, *, out=None, workers: int | None = None, scheduler: str | None = None, client=None,
          time_limit: float | None = None, collect=None, outputs: bool = False, resume: bool = False,
          progress=None, values: dict | None = None, **keys) -> SweepResult:
    """Run `scene` at every point of `grid`; returns the rows (and writes the tables, with `out`).

    Parameters
    ----------
    scene : Scene, str or Path
        The base scene: a Scene, a built-in scene's name, or a scene file.
    grid : Grid or dict
        The points; a dict is the axes of a product (``{"physics.gamma": [0.1, 1, 10]}``).
    out : str or Path, optional
        Folder of the sweep: ``runs/<id>/`` per point, ``sweep.csv``, ``sweep.json``,
        ``scene.toml``. None: nothing written (the rows are returned).
    workers : int, optional
        0: the points one after another in this process. N: a Dask ``LocalCluster`` of N
        processes (one thread each). None (and no `scheduler`, `client`): one per core.
    scheduler : str, optional
        Address of a running Dask scheduler.
    client : distributed.Client, optional
        A Dask client of the caller's.
    time_limit : float, optional
        Wall-time limit of one run, seconds (checked after every step).
    collect : callable, optional
        ``collect(result) -> dict``, called where the run ran; its entries join the row
        (scalars go into the tables, arrays stay in ``SweepResult.rows``). Must pickle
        (a module-level function) for Dask.
    outputs : bool
        Let the runs write their figures, ParaView series and animation (off by default).
    resume : bool
        `out` holds this sweep: keep its finished runs, run the others.
    progress : bool, callable or None
        A progress line on stderr (True), none (False), or on a terminal or notebook
        only (None); a callable receives every row as it arrives.
    values : dict, optional
        ``{"section.key": value}`` changes of the base scene (as in :func:`ngslimb.run`).
    **keys
        Changes of the base scene by key name (``t_end=0.1``).

    Returns
    -------
    SweepResult

    Raises
    ------
    ParameterError
        An unknown key in the grid, a bad time limit, `out` holding another sweep
        (without `resume`), Dask missing.

    Examples
    --------
    >>> res = ngslimb.sweep("semicircle", {"physics.gamma": [0.5, 1.0]}, workers=0)  # doctest: +SKIP
    >>> res.column("y0")  # doctest: +SKIP
    """

    t0 = time.perf_counter()
    base = as_scene(scene)
    if values:
        base = base.with_values(values)
    if keys:
        base = base.replace(**keys)
    grid = grid if isinstance(grid, Grid) else Grid(dict(grid))
    if time_limit is not None and not (isinstance(time_limit, (int, float)) and time_limit > 0):
        raise ParameterError(f"time_limit must be a positive number of seconds, got {time_limit!r}")
    _check_keys(base, grid.keys)
    points = grid.points()
    ids = [point_id(i, len(points)) for i in range(len(points))]
    out = Path(out) if out is not None else None
    state = {"format": "ngslimb-sweep 1", "scene": base.to_dict(), "grid": grid.to_dict(),
             "time_limit": time_limit, "outputs": outputs}
    table = _Table(out, state, ids, points, grid.keys, _prepare(out, state, points, ids, resume))
    jobs = _jobs(base, state, table, collect, out)
    engine = make_engine(workers, scheduler, client) if jobs else None
    where = engine.describe() if engine else "nothing to run"  # before the run closes it
    interrupted = _run(engine, jobs, table, _progress(progress, len(jobs), engine), where)
    return SweepResult(rows=table.rows(), keys=grid.keys, out=out, seconds=time.perf_counter() - t0,
                       engine=where, ran=len(jobs), interrupted=interrupted)


class _Table:
    """The rows of a sweep by point id, and its tables in `out` rewritten as rows arrive (at most once a second)."""

    def __init__(self, out, state, ids, points, keys, rows):
        self.out, self.state, self.ids, self.points, self.keys = out, state, ids, points, keys
        self.by_id = dict(rows)
        self._written = 0.0

    def rows(self) -> list:
        return [self.by_id.get(pid) or {"id": pid, **p, "status": "missing", "message": "not run"}
                for pid, p in zip(self.ids, self.points, strict=True)]

    def add(self, row: dict) -> None:
        self.by_id[row["id"]] = row
        if self.out and time.perf_counter() - self._written > 1.0:
            self.write()

    def write(self) -> None:
        if self.out:
            _write_tables(self.out, self.state, self.rows(), self.keys)
            self._written = time.perf_counter()


def _jobs(base, state, table: _Table, collect, out) -> list:
    """The runs to do: every point without a row yet whose scene is valid; the others' rows
    ("refused") are booked here, needing no worker (a scene is checked in about a millisecond)."""
    quiet = {} if state["outputs"] else QUIET_OUTPUT
    jobs = []
    for pid, p in zip(table.ids, table.points, strict=True):
        if pid in table.by_id:
            continue
        try:
            base.with_values({**quiet, **p})
        except NgslimbError as exc:
            table.by_id[pid] = {"id": pid, **p, "status": "refused", "message": str(exc)}
            continue
        jobs.append({"id": pid, "scene": state["scene"], "values": p, "time_limit": state["time_limit"],
                     "collect": collect, "outputs": state["outputs"],
                     "folder": str(out / "runs" / pid) if out else None})
    return jobs


def _progress(progress, njobs: int, engine):
    """What receives each row: the caller's callable, a :class:`SweepProgress`, or None."""
    if callable(progress):
        return progress
    if progress is False or not njobs:
        return None
    bar = SweepProgress(njobs, engine.slots)
    return bar if progress or bar.live else None


def _run(engine, jobs, table: _Table, show, where: str = "") -> bool:
    """Run the jobs, booking each row as it arrives; whether the user stopped it (Ctrl-C). The tables
    are written whatever happens."""
    def on_row(job, row):
        table.add(row)
        if show:
            show(row)

    if engine is None:
        table.write()
        return False
    log.info("sweep of %d points (%d to run) %s", len(table.ids), len(jobs), where)
    try:
        engine.run(run_point, jobs, on_row)
    except KeyboardInterrupt:
        log.warning("sweep stopped: %d of %d points have rows", len(table.by_id), len(table.ids))
        return True
    finally:
        engine.close()
        table.write()
    return False


def _check_keys(base, keys) -> None:
    """Unknown keys end the sweep before it starts: a misspelt axis is a mistake, not a refused point."""
    d = base.to_dict()
    for key in keys:
        section, _, name = key.partition(".")
        if section == "shape" and "shape.kind" in keys:
            continue  # the keys of the other shapes are checked point by point
        table = d.get(section)
        if not isinstance(table, dict) or name not in table:
            try:
                base.with_values({key: None})
            except ParameterError as exc:
                raise ParameterError(f"grid: {exc}") from None


def _prepare(out: Path | None, state: dict, points: list, ids: list, resume: bool) -> dict:
    """Make the sweep's folder; with `resume`, the finished rows it holds."""
    if out is None:
        if resume:
            raise ParameterError("resume needs the sweep's folder (out)")
        return {}
    if (out / STATE).exists() and not resume:
        raise ParameterError(f"{out}/ holds a sweep already: resume it (--resume {out}) or choose another --out")
    if resume:
        old = read_sweep(out)
        if old.get("scene") != json.loads(json.dumps(state["scene"])) or old.get("grid") != json.loads(
                json.dumps(state["grid"])):
            raise ParameterError(f"{out}/ holds another sweep (a different scene or grid)")
    (out / "runs").mkdir(parents=True, exist_ok=True)

    Scene(**state["scene"]).write_toml(out / "scene.toml")
    return _finished_rows(out, points, ids) if resume else {}


def resume_sweep(out, **kw) -> SweepResult:
    """Go on with the sweep in folder `out`: its scene and grid from ``sweep.json``; `kw` as :func:`sweep`."""

    state = read_sweep(out)
    kw.setdefault("time_limit", state.get("time_limit"))
    kw.setdefault("outputs", state.get("outputs", False))
    return sweep(Scene(**state["scene"]), Grid.from_dict(state["grid"]), out=out, resume=True, **kw)
