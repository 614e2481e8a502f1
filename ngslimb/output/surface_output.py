"""What a run of a bud in three dimensions writes (``shape.symmetry = "none"``).

The files of a planar run, where they have a meaning in 3D:

- ``summary.json``: :func:`surface_summary` — the keys of a planar run's summary that a
  3D run has (``endpoints``: the rim where the plane z = 0 cuts it; ``volume``,
  ``volume_expected``, ``volume_balance_rel``; ``mesh``: the skin's vertices and
  triangles) and its own: ``tip`` (the skin's largest x), ``centroid`` (of the skin, by
  area: off the axis where the bud leans), ``skin_area``, ``unknowns`` (of the last
  solve), ``symmetry``;
- ``boundaries.npz``: the meridian section z = 0 of each saved skin as a planar
  boundary (``t``, ``step``, ``points`` (K, n, 2) padded with NaN, ``npoints``), so that
  scripts reading a planar run read it; ``surfaces.npz``: the skins themselves
  (``ngslimb.output.surface_figures.write_surface_history``);
- ``diagnostics.csv``: ``step``, ``t``, ``volume``, ``volume_expected`` per step;
- ``skin.pvd`` and ``vtk/skin_NNNNNN.vtu``: the saved skins with their vertices' velocity
  and normal velocity, the series ParaView opens, and ``solution.vtu``: the last state's
  velocity and pressure on its tetrahedra (with ``output.vtk``);
- ``surface.png``: the skin at three times coloured by x, and its sections z = 0 and
  y = 0 (with figures asked for).
"""

from __future__ import annotations

import json
import logging
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from ..curve.surface import Surface
from ..simulation.surface_run import SurfaceRun
from .boundaries import write_history
from .surface_figures import bud_figure, write_surface_history, write_volume_vtu
from .vtk import write_pvd, write_vtu

__all__ = ["surface_summary", "write_surface_run", "write_skin_series", "redraw_surface", "meridian"]

log = logging.getLogger(__name__)


def _finite(x):
    x = float(x)
    return x if math.isfinite(x) else None


def meridian(surface) -> np.ndarray:
    """The section of `surface` by the plane z = 0 as one polyline (x, y), from its end at y < 0 to y > 0."""
    seg = surface.section(2, 0.0)[:, :, :2]
    if not len(seg):
        return np.zeros((0, 2))
    scale = 1e-9 * max(float(np.abs(seg).max()), 1e-300)
    key = np.round(seg / scale).astype(np.int64)
    ends: dict = {}
    for k in range(len(seg)):
        for e in (0, 1):
            ends.setdefault(tuple(key[k, e]), []).append((k, e))
    # The ends of the polyline are the points on one segment only; start at the lower one.
    loose = [p for p, users in ends.items() if len(users) == 1]
    start = min(loose, key=lambda p: p[1]) if loose else tuple(key[0, 0])
    k, e = ends[start][0]
    line, used = [seg[k, e]], set()
    while k not in used:
        used.add(k)
        line.append(seg[k, 1 - e])
        nxt = [(j, f) for j, f in ends[tuple(key[k, 1 - e])] if j not in used]
        if not nxt:
            break
        k, e = nxt[0]
    return np.array(line)


def surface_summary(res: SurfaceRun) -> dict:
    """The summary of a 3D run as a JSON-ready dict (the module docstring)."""
    s = res.surfaces[-1]
    P = meridian(s)
    ends = [[float(P[0, 0]), float(P[0, 1])], [float(P[-1, 0]), float(P[-1, 1])]] if len(P) else None
    A = s.vertex_areas
    vol, expected = float(res.volume[-1]), float(res.volume_expected[-1])
    steps = max(res.nsteps, 1)
    mesh = {"vertices": int(len(s.vertices)), "triangles": int(len(s.triangles))}
    first = res.surfaces[0]
    return {
        "scene": getattr(res.scene, "name", None),
        "status": res.status,
        "message": res.message,
        "symmetry": "none",
        "t_end": float(res.step_t[-1]),
        "steps": int(res.nsteps),
        "solves": int(res.nsolves),
        "wall_time_s": float(res.wall_time),
        "ms_per_step": res.ms_per_step,
        "endpoints": ends,
        "volume": vol,
        "volume_expected": _finite(expected),
        "volume_balance_rel": _finite(abs(vol - expected) / vol),
        "area": None, "area_expected": None, "area_balance_rel": None,
        "skin_area": float(s.area),
        "tip": float(s.vertices[:, 0].max()),
        "centroid": [float(c) for c in (A[:, None] * s.vertices).sum(axis=0) / A.sum()],
        "unknowns": int(res.ndof[-1]) if res.ndof else None,
        "mesh": {"initial": {"vertices": int(len(first.vertices)), "triangles": int(len(first.triangles))},
                 "final": mesh},
        "M": int(res.scene.make_boundary().M) if res.scene is not None else None,
        "dt": float(res.scene.numerics["dt"]) if res.scene is not None else None,
        "timings_ms_per_step": {k: 1e3 * v / steps for k, v in res.timings.items()},
    }


def _saved_steps(res: SurfaceRun) -> np.ndarray:
    """The step number of each saved skin."""
    return np.searchsorted(res.step_t, res.t - 1e-12 * max(1.0, float(res.step_t[-1]))).astype(int)


def write_skin_series(res: SurfaceRun, out_dir) -> Path:
    """``vtk/skin_NNNNNN.vtu`` for each saved skin (its vertices' velocity and normal velocity, where
    solved) and ``skin.pvd``, the series ParaView opens; returns the .pvd."""
    out = Path(out_dir)
    (out / "vtk").mkdir(exist_ok=True)
    entries = []
    for s, t, step, V in zip(res.surfaces, res.t, _saved_steps(res), res.velocities or [None] * len(res.t),
                             strict=True):
        data = {}
        if V is not None:
            data = {"velocity": V, "normal_velocity": np.einsum("ij,ij->i", V, s.vertex_normals)}
        rel = f"vtk/skin_{int(step):06d}.vtu"
        write_vtu(out / rel, s.vertices, s.triangles, point_data=data, time=float(t))
        entries.append((float(t), rel))
    return write_pvd(out / "skin.pvd", entries)


def _meridians(res: SurfaceRun) -> dict:
    """The sections z = 0 of the saved skins as a planar boundary history (``boundaries.npz``)."""
    lines = [meridian(s) for s in res.surfaces]
    n = max(len(p) for p in lines)
    points = np.full((len(lines), n, 2), np.nan)
    for k, p in enumerate(lines):
        points[k, : len(p)] = p
    return {"t": np.asarray(res.t), "step": _saved_steps(res), "points": points,
            "npoints": np.array([len(p) for p in lines])}


def write_surface_run(res: SurfaceRun, out_dir, *, vtk: bool = True, figures: bool = True) -> list[Path]:
    """Write a 3D run's files into `out_dir` (the module docstring); returns the paths written.

    A figure or a VTU that cannot be written is logged and skipped; the summary and the
    histories always are.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.json").write_text(json.dumps(surface_summary(res), indent=1) + "\n")
    write_history(out / "boundaries.npz", _meridians(res))
    written = [out / "summary.json", out / "boundaries.npz", write_surface_history(res, out / "surfaces.npz")]
    rows = ["step,t,volume,volume_expected"] + [f"{k},{t!r},{v!r},{e!r}" for k, (t, v, e) in enumerate(
        zip(res.step_t.tolist(), res.volume.tolist(), res.volume_expected.tolist(), strict=True))]
    (out / "diagnostics.csv").write_text("\n".join(rows) + "\n")
    written.append(out / "diagnostics.csv")
    try:
        if vtk:
            written.append(write_skin_series(res, out))
        if vtk and res.last_solution is not None:
            written.append(write_volume_vtu(res.last_solution, out / "solution.vtu", time=float(res.step_t[-1])))
        if figures:
            written.append(bud_figure(res, out / "surface.png", values=lambda s: s.vertices[:, 0], label="x"))
    except Exception as exc:  # noqa: BLE001 -- a figure is never worth the run's other files
        log.warning("a 3D output was not written: %s: %s", type(exc).__name__, exc)
    return written


def redraw_surface(out_dir) -> list[Path]:
    """``surface.png`` again from a 3D run's ``surfaces.npz`` (``ngslimb plot DIR``); [] without one."""
    out = Path(out_dir)
    path = out / "surfaces.npz"
    if not path.exists():
        return []
    with np.load(path) as f:
        skins = [Surface(X[:nv], T[:nt], validate=False)
                 for X, T, nv, nt in zip(f["vertices"], f["triangles"], f["nvertices"], f["ntriangles"], strict=True)]
        history = SimpleNamespace(t=f["t"], surfaces=skins)
    return [bud_figure(history, out / "surface.png", values=lambda s: s.vertices[:, 0], label="x")]
