"""Figures and files of a 3D run: the skin drawn in 3D, its meridian section, the history as npz, a VTU.

- :func:`plot_surface`: Γ1 as a Poly3DCollection, coloured by a value per vertex (γ,
  v·ν), on an Axes3D; :func:`plot_meridian`: the surfaces cut by the plane z = 0, the
  section a 2D run would show; :func:`bud_figure` puts a few times of a run side by
  side with the sections and writes a PNG.
- :func:`write_surface_history`: ``t`` (K,), ``vertices`` (K, N, 3) and ``triangles``
  (T, 3) in an npz (the triangles do not change during a run).
- :func:`write_volume_vtu`: the volume solution (velocity, pressure) through NGSolve's
  VTKOutput, for ParaView.

Plot functions take ``ax`` and return it; nothing here calls ``plt.show()``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..curve.surface import Surface
from ..simulation.surface_run import SurfaceRun

__all__ = ["plot_surface", "plot_meridian", "bud_figure", "write_surface_history", "write_volume_vtu"]


def plot_surface(surface: Surface, values: np.ndarray | None = None, ax=None, cmap: str = "viridis",
                 vmin: float | None = None, vmax: float | None = None, label: str | None = None):
    """Draw Γ1 on a 3D Axes, each triangle coloured by the mean of `values` at its vertices (shape (N,)).

    Returns
    -------
    mpl_toolkits.mplot3d.Axes3D
    """
    import matplotlib.pyplot as plt
    from matplotlib import cm, colors
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    if ax is None:
        ax = plt.figure().add_subplot(projection="3d")
    P = surface.vertices[surface.triangles]
    poly = Poly3DCollection(P, linewidths=0.1, edgecolors=(0, 0, 0, 0.3))
    if values is not None:
        v = np.asarray(values, dtype=float)[surface.triangles].mean(axis=1)
        norm = colors.Normalize(v.min() if vmin is None else vmin, v.max() if vmax is None else vmax)
        poly.set_facecolor(plt.get_cmap(cmap)(norm(v)))
        if label:
            ax.figure.colorbar(cm.ScalarMappable(norm=norm, cmap=cmap), ax=ax, shrink=0.6, label=label)
    else:
        poly.set_facecolor((0.8, 0.7, 0.6, 1.0))
    ax.add_collection3d(poly)
    X = surface.vertices
    half = 0.5 * (X.max(axis=0) - X.min(axis=0)).max()
    mid = 0.5 * (X.max(axis=0) + X.min(axis=0))
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(mid[2] - half, mid[2] + half)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("z")
    return ax


def plot_meridian(surfaces, times=None, ax=None, axis: int = 2, mirror: bool = False):
    """The surfaces cut by the plane X[axis] = 0 (default z = 0), drawn in the other two coordinates.

    With `mirror`, the last section is drawn again mirrored in the x axis (dashed): where
    the two differ the bud has lost its symmetry of revolution.

    Returns
    -------
    matplotlib.axes.Axes
    """
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    if ax is None:
        ax = plt.figure().add_subplot()
    keep = [k for k in range(3) if k != axis]
    cmap = plt.get_cmap("viridis")
    for i, s in enumerate(surfaces):
        seg = s.section(axis)[:, :, keep]
        label = None if times is None else f"t = {times[i]:.3g}"
        ax.add_collection(LineCollection(seg, colors=[cmap(i / max(1, len(surfaces) - 1))], label=label))
    if mirror and surfaces:
        seg = surfaces[-1].section(axis)[:, :, keep] * (1.0, -1.0)
        ax.add_collection(LineCollection(seg, colors="k", linestyles="--", lw=0.8, label="last, mirrored"))
    ax.axvline(0.0, color="0.5", lw=0.8)
    ax.autoscale()
    ax.set_aspect("equal")
    ax.set_xlabel("xyz"[keep[0]])
    ax.set_ylabel("xyz"[keep[1]])
    if times is not None:
        ax.legend(fontsize="small")
    return ax


def bud_figure(run: SurfaceRun, path, values=None, label: str | None = None, n_panels: int = 3, dpi: int = 120,
               azim: float = 60.0):
    """A PNG of a run: Γ1 at `n_panels` saved times coloured by `values` (a function Surface → (N,)), seen
    from the azimuth `azim`, and the meridian sections z = 0 and y = 0 of all of them, the last one also
    mirrored (:func:`plot_meridian`). Returns the path."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    idx = np.unique(np.linspace(0, len(run.surfaces) - 1, n_panels).round().astype(int))
    fig = plt.figure(figsize=(4 * len(idx) + 4, 4.4))
    data = [None if values is None else np.asarray(values(run.surfaces[k])) for k in idx]
    lo = min(d.min() for d in data) if values is not None else None
    hi = max(d.max() for d in data) if values is not None else None
    for j, k in enumerate(idx):
        ax = fig.add_subplot(1, len(idx) + 2, j + 1, projection="3d")
        plot_surface(run.surfaces[k], data[j], ax=ax, vmin=lo, vmax=hi,
                     label=label if j == len(idx) - 1 else None)
        ax.set_title(f"t = {run.t[k]:.3g}")
        ax.view_init(elev=20, azim=azim)
    chosen = [run.surfaces[k] for k in idx]
    times = run.t[idx]
    plot_meridian(chosen, times, ax=fig.add_subplot(1, len(idx) + 2, len(idx) + 1), axis=2,
                  mirror=True).set_title("z = 0")
    plot_meridian(chosen, times, ax=fig.add_subplot(1, len(idx) + 2, len(idx) + 2), axis=1,
                  mirror=True).set_title("y = 0")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def write_surface_history(run: SurfaceRun, path) -> Path:
    """A run's history as an npz: ``t`` (K,), ``vertices`` (K, N, 3) and ``triangles`` (K, T, 3) padded
    with NaN and −1 where point management added vertices later, ``nvertices`` and ``ntriangles`` (K,),
    ``volume``, ``volume_expected``, ``step_t``."""
    path = Path(path)
    K = len(run.surfaces)
    N = max(len(s.vertices) for s in run.surfaces)
    T = max(len(s.triangles) for s in run.surfaces)
    V = np.full((K, N, 3), np.nan)
    F = np.full((K, T, 3), -1, dtype=np.int64)
    for k, s in enumerate(run.surfaces):
        V[k, : len(s.vertices)] = s.vertices
        F[k, : len(s.triangles)] = s.triangles
    np.savez_compressed(path, t=run.t, vertices=V, triangles=F,
                        nvertices=np.array([len(s.vertices) for s in run.surfaces]),
                        ntriangles=np.array([len(s.triangles) for s in run.surfaces]), volume=run.volume,
                        volume_expected=run.volume_expected, step_t=run.step_t)
    return path


def write_volume_vtu(solution, path, time: float = 0.0) -> Path:
    """The velocity and pressure of a 3D solution as a VTU (P1 cells; NGSolve's VTKOutput); `path` without
    the extension is the file's stem. Returns the file written."""
    import ngsolve as ng

    path = Path(path)
    stem = str(path.with_suffix(""))
    ng.VTKOutput(solution.volume_mesh.mesh, coefs=[solution.velocity, solution.pressure],
                 names=["velocity", "pressure"], filename=stem, subdivision=0).Do(time=time)
    return Path(stem + ".vtu")
