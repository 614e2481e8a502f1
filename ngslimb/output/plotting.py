"""Figures of a run, as in the paper (Murea & Hentschel 2007, Figs 3–8): matplotlib only.

Every function draws into `ax` (a new figure when None) and returns the Axes; none
calls ``plt.show()``. Shapes are drawn with equal aspect, x and y in the paper's
units. Batch scripts should select the Agg backend themselves (``MPLBACKEND=Agg``).

The fields of one solution (speed, components, pressure, vorticity on a subdivided
mesh; streamlines; the multiplier along Γ1) are drawn by ``ngslimb.output.fieldplot``, whose
functions are here too; convergence tables and work–precision charts by
:func:`plot_convergence` and :func:`plot_work_precision`.

Examples
--------
>>> ax = plot_boundaries(result, steps=[0, 50, 100])       # Fig. 3
>>> ax.figure.savefig("semicircle_boundary.png", dpi=150)
"""

from __future__ import annotations

import numpy as np

from ..curve.curvature import make_curve
from ..errors import ParameterError
from ..verify.convergence import fitted_order, pareto_front
from ..verify.observed import as_outlines, compare
from .fieldplot import plot_field, plot_multiplier, plot_streamlines
from .vtk import mesh_arrays

__all__ = ["plot_boundaries", "plot_observed", "in_units", "plot_scalar", "plot_mesh", "plot_velocity", "plot_area",
           "animate_boundaries", "plot_field", "plot_streamlines", "plot_multiplier", "plot_convergence",
           "plot_work_precision"]

# Spline samples per chord of Γ1: smooth at any zoom a figure is looked at.
_SAMPLES_PER_CHORD = 12


def _sampled(P: np.ndarray, curve: str | None) -> np.ndarray:
    """Γ1 through the points P, shape (M + 1, 2), sampled along the representation `curve`
    (a key of ``ngslimb.curve.curvature.CURVES``), or the polygon itself for None."""
    if curve is None:
        return P

    M = len(P) - 1
    u = np.arange(_SAMPLES_PER_CHORD) / _SAMPLES_PER_CHORD
    pts = make_curve(curve, P).point(np.arange(M)[:, None], u[None, :]).reshape(-1, 2)
    return np.vstack([pts, P[-1:]])


def _representation(curve, spline) -> str | None:
    """The `curve` argument of the drawing functions; ``spline=False`` (older scripts) means the polygon."""
    return None if spline is False else curve


def _axes(ax):
    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots()
    return ax


def _shape_axes(ax):
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")


def _history(data) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t (K,), step (K,), points (K, M + 1, 2)) of a Result or a boundaries.npz dict."""
    if isinstance(data, dict):
        try:
            t, points = np.asarray(data["t"], dtype=float), np.asarray(data["points"], dtype=float)
        except KeyError as exc:
            raise ParameterError(f"boundary history needs keys 't' and 'points', missing {exc}") from None
        step = np.asarray(data.get("step", np.arange(len(t))))
    else:
        t, step, points = np.asarray(data.t, dtype=float), np.asarray(data.steps), np.asarray(data.boundaries)
    if points.ndim != 3 or points.shape[2] != 2 or len(points) != len(t) or len(step) != len(t):
        raise ParameterError(
            f"boundary history has inconsistent shapes: t {t.shape}, step {step.shape}, points {points.shape}"
        )
    return t, step, points


def _select(t, step, steps, times) -> list[int]:
    """Indices of the saved boundaries to draw."""
    if steps is not None and times is not None:
        raise ParameterError("give steps or times, not both")
    if steps is not None:
        where = {int(s): k for k, s in enumerate(step)}
        missing = [s for s in np.atleast_1d(steps) if int(s) not in where]
        if missing:
            raise ParameterError(
                f"steps {missing} were not saved; saved steps are {step.tolist()[:10]}"
                + (" …" if len(step) > 10 else "")
            )
        return [where[int(s)] for s in np.atleast_1d(steps)]
    if times is not None:
        return [int(np.argmin(np.abs(t - float(x)))) for x in np.atleast_1d(times)]
    # The paper's Fig. 3: first, middle and last.
    return sorted({0, (len(t) - 1) // 2, len(t) - 1})


def plot_boundaries(result_or_arrays, steps=None, times=None, ax=None, curve: str | None = "spline", spline=None):
    """Draw the boundary Γ1 ∪ Γ2 at several saved times (the paper's Figs 3 and 8).

    Parameters
    ----------
    result_or_arrays : Result or dict
        A :class:`~ngslimb.simulation.result.Result`, or a dict with ``"t"`` (K,) and
        ``"points"`` (K, M + 1, 2) and optionally ``"step"`` (K,), as read from
        ``boundaries.npz`` by :func:`ngslimb.output.summary.read_boundaries`.
    steps : sequence of int, optional
        Step numbers to draw; each must be a saved step.
    times : sequence of float, optional
        Times to draw: the nearest saved boundary to each. Default (neither given):
        the first, middle and last saved boundaries.
    ax : matplotlib.axes.Axes, optional
    curve : str or None
        Draw Γ1 along this boundary representation through A0…AM (a key of
        ``ngslimb.curve.curvature.CURVES``; default the paper's cubic spline, SPEC §3; a run's
        figures use its ``numerics.curvature``), or as the polygon A0…AM for None.
        Γ2 is the axis segment from A_M to A0.
    spline : bool, optional
        False: the polygon (the same as ``curve=None``).

    Returns
    -------
    matplotlib.axes.Axes
        With one legend entry ``t = …`` per boundary.
    """
    t, step, points = _history(result_or_arrays)
    curve = _representation(curve, spline)
    ax = _axes(ax)
    for k in _select(t, step, steps, times):
        P = points[k][np.isfinite(points[k][:, 0])]  # point management may pad with NaN
        line = _sampled(P, curve)
        # Γ1 from A0 to A_M, then down Γ2 back to A0: one closed line, one colour per time.
        closed = np.vstack([line, line[:1]])
        ax.plot(closed[:, 0], closed[:, 1], lw=1.2, label=f"t = {t[k]:.4g}")
    ax.legend(loc="best")
    _shape_axes(ax)
    return ax


def in_units(ax, units) -> None:
    """Label the axes of an outline figure in the named length (``[units]``): the ticks read in µm, the data
    stay in model units. Nothing without named units."""
    if units is None or not units.named:
        return
    from matplotlib.ticker import FuncFormatter

    L, name = units.factor("length"), units.label("length")
    fmt = FuncFormatter(lambda v, _: f"{v * L:.4g}")
    for axis, label in ((ax.xaxis, "x"), (ax.yaxis, "y")):
        axis.set_major_formatter(fmt)
        axis.set_label_text(f"{label} ({name})")


def plot_observed(result, observed, ax=None, curve: str | None = "quintic", units=None):
    """The run's boundary (solid) against the observed outlines (dashed) at each observed time, one
    colour per time, each labelled with its mean and largest distance (``ngslimb.verify.observed``).

    Parameters
    ----------
    result : Result
        A run that saved its state at the observed times (``output.times``).
    observed : mapping of float to array or list of arrays
        Observed time → one traced outline (or several), as :func:`ngslimb.verify.observed.compare` takes.
    ax : matplotlib.axes.Axes, optional
    curve : str or None
        The run's boundary representation (a key of ``ngslimb.curve.curvature.CURVES``, or None: the polygon).
    units : Units, optional
        The scene's units (``scene.make_units()``): axes, times and distances in them.

    Returns
    -------
    matplotlib.axes.Axes
    """
    ax = _axes(ax)
    dist = compare(result, observed)
    named = units is not None and units.named
    T, L = (units.factor("time"), units.factor("length")) if named else (1.0, 1.0)
    tu, lu = (f" {units.label('time')}", f" {units.label('length')}") if named else ("", "")
    for i, (t, outlines) in enumerate(as_outlines(observed).items()):
        color = f"C{i % 10}"  # matplotlib's colour cycle, one colour per time
        line = _sampled(result.boundary_at_time(t), curve)
        closed = np.vstack([line, line[:1]])
        here = [d for d in dist if d.t == t]
        ax.plot(closed[:, 0], closed[:, 1], color=color, lw=1.4,
                label=f"t = {t * T:.4g}{tu}: run (mean {np.mean([d.mean for d in here]) * L:.2g}{lu}, max "
                      f"{max(d.max for d in here) * L:.2g}{lu})")
        for k, Q in enumerate(outlines):
            ax.plot(Q[:, 0], Q[:, 1], color=color, ls="--", lw=1.0, label="observed" if k == 0 else None)
    # Below the axes: inside, the legend would hide the outlines where they are compared.
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), fontsize=8, frameon=False)
    _shape_axes(ax)
    in_units(ax, units)
    return ax


def plot_scalar(domain, gf, ax=None, label: str | None = None, cmap: str = "viridis"):
    """A P1 field (a field of ``ngslimb.fem.fields``) in colour on its mesh, with a colour bar.

    Parameters
    ----------
    domain : MeshedDomain
        The mesh the field lives on.
    gf : ngsolve.GridFunction
        Scalar H1 field; its vertex values are drawn (Gouraud shading).
    ax : matplotlib.axes.Axes, optional
    label : str, optional
        The colour bar's label.

    Returns
    -------
    matplotlib.axes.Axes
    """
    ax = _axes(ax)
    X = domain.vertex_coordinates()
    values = np.asarray(gf.vec.FV().NumPy()[: len(X)], dtype=float)
    art = ax.tripcolor(X[:, 0], X[:, 1], domain.triangles(), values, shading="gouraud", cmap=cmap)
    ax.figure.colorbar(art, ax=ax, label=label)
    _shape_axes(ax)
    return ax


def plot_mesh(domain, ax=None):
    """Draw the triangles of a mesh with Γ1 highlighted (the paper's Figs 4 and 6).

    Parameters
    ----------
    domain : MeshedDomain
        As made by :func:`ngslimb.mesh.domain.mesh_domain`.
    ax : matplotlib.axes.Axes, optional

    Returns
    -------
    matplotlib.axes.Axes
        Titled with the number of vertices and triangles, the figures the paper
        reports for its meshes.
    """

    points, triangles = mesh_arrays(domain)
    ax = _axes(ax)
    ax.triplot(points[:, 0], points[:, 1], triangles, color="0.45", lw=0.5)
    P = domain.boundary.points
    ax.plot(P[:, 0], P[:, 1], "-", color="C3", lw=1.5, label="Γ1")
    ax.set_title(f"{len(points)} vertices, {len(triangles)} triangles")
    _shape_axes(ax)
    return ax


def _outline(ax, P):
    """Γ1 as the polygon A0…AM and Γ2 on the axis, thin and black."""
    closed = np.vstack([P, P[:1]])
    ax.plot(closed[:, 0], closed[:, 1], "-", color="k", lw=0.8)


def plot_velocity(solution, ax=None, scale: float = 0.2):
    """Draw v_h as arrows at the mesh vertices over the boundary (the paper's Figs 5 and 7).

    Parameters
    ----------
    solution : StokesSolution
    ax : matplotlib.axes.Axes, optional
    scale : float
        Arrow length in data units per unit speed: an arrow is ``scale * |v|`` long,
        as in the paper's "scale 0.2". Must be positive.

    Returns
    -------
    matplotlib.axes.Axes
    """
    if not np.isfinite(scale) or scale <= 0:
        raise ParameterError(f"scale must be positive, got {scale!r}")

    points, _ = mesh_arrays(solution.domain)
    v = solution.vertex_velocity(np.arange(len(points)))
    ax = _axes(ax)
    _outline(ax, solution.domain.boundary.points)
    # matplotlib's quiver divides by its `scale` (data units per arrow length).
    ax.quiver(
        points[:, 0], points[:, 1], v[:, 0], v[:, 1],
        angles="xy", scale_units="xy", scale=1.0 / scale, width=0.003, color="C0",
    )
    _shape_axes(ax)
    # quiver does not enlarge the data limits for arrow tips that leave the domain.
    tips = points + scale * v
    lo = np.minimum(points.min(axis=0), tips.min(axis=0))
    hi = np.maximum(points.max(axis=0), tips.max(axis=0))
    pad = 0.03 * (hi - lo).max()
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    return ax


def plot_revolution(result_or_arrays, times=None, fig=None, curve: str | None = "spline", n_theta: int = 48):
    """Draw a bud of revolution (``shape.symmetry = "axisymmetric"``) as a surface, one 3D panel per time.

    The meridian outline Γ1, upper half, turned about the axis y = 0 (the x axis), with
    the section z = 0 drawn on it; the body wall is the plane x = 0.

    Parameters
    ----------
    result_or_arrays : Result or dict
        As for :func:`plot_boundaries`.
    times : sequence of float, optional
        Times to draw (the nearest saved states); default the first, middle and last.
    fig : matplotlib.figure.Figure, optional
        Where to draw (default a new Figure, no pyplot).
    curve : str or None
        The boundary representation the outline follows (None: the polygon).
    n_theta : int
        Azimuthal samples of the surface.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    t, step, points = _history(result_or_arrays)
    ks = _select(t, step, None, times)
    fig = fig if fig is not None else Figure(figsize=(4.2 * len(ks), 4.2), layout="constrained")
    theta = np.linspace(0.0, 2 * np.pi, n_theta + 1)
    reach = max(float(np.nanmax(np.abs(points[k]))) for k in ks)
    for j, k in enumerate(ks):
        ax = fig.add_subplot(1, len(ks), j + 1, projection="3d")
        P = points[k][np.isfinite(points[k][:, 0])]
        line = _sampled(P, curve)
        U = line[line[:, 1] >= 0]  # the upper half, tip to wall
        X = np.repeat(U[:, :1], len(theta), axis=1)
        Y = U[:, 1:] * np.cos(theta)[None, :]
        Z = U[:, 1:] * np.sin(theta)[None, :]
        ax.plot_surface(X, Y, Z, color="#9ecae1", alpha=0.55, linewidth=0.2, edgecolor="#3182bd", shade=True,
                        rstride=max(1, len(U) // 16), cstride=max(1, n_theta // 24))
        ax.plot(line[:, 0], line[:, 1], 0 * line[:, 0], color="k", lw=1.2)  # the meridian section z = 0
        ax.set_xlim(0, reach), ax.set_ylim(-reach, reach), ax.set_zlim(-reach, reach)
        ax.set_box_aspect((1, 2, 2))
        ax.set_xlabel("x"), ax.set_ylabel("y"), ax.set_zlabel("z")
        ax.view_init(elev=20, azim=-60)
        ax.set_title(f"t = {t[k]:.4g}", fontsize=10)
    return fig


def plot_area(result, ax=None, measure: str = "area"):
    """Draw the area |Ω_h| of each step (the volume of a bud of revolution) and what mass balance predicts.

    For d|Ω|/dt = ∫Ω S dx (SPEC §1) the two curves coincide up to the time
    discretisation; for constant S both grow like |Ω(0)| e^{St}.

    Parameters
    ----------
    result : Result
        Uses ``t_all``, ``area`` and ``area_expected`` (all (nsteps + 1,)).
    ax : matplotlib.axes.Axes, optional
    measure : str
        What |Ω| is: "area", or "volume" (``ngslimb.model.symmetry``).

    Returns
    -------
    matplotlib.axes.Axes
    """
    ax = _axes(ax)
    what = "polygon" if measure == "area" else "the polygon's volume of revolution"
    ax.plot(result.t_all, result.area, "-", label=f"|Ω_h| ({what})")
    ax.plot(result.t_all, result.area_expected, "--", label="|Ω(0)| + ∫∫S dx dt")
    ax.set_xlabel("t")
    ax.set_ylabel(measure)
    ax.legend(loc="best")
    return ax


def _ink_palette(inks) -> np.ndarray:
    """256 RGB colours (uint8) running from white to each of `inks` (matplotlib colours)."""
    from matplotlib.colors import to_rgb

    n = 256 // len(inks)
    w = np.linspace(0.0, 1.0, n)[:, None]
    rgb = np.vstack([(1 - w) + w * np.asarray(to_rgb(c)) for c in inks] + [np.ones((256 - n * len(inks), 3))])
    return np.round(255 * rgb).astype(np.uint8)


def _paletted(rgb: np.ndarray, palette: np.ndarray):
    """A "P" image of an RGB frame, each pixel the nearest colour of `palette`.

    A frame holds a few hundred distinct colours: they are matched, not the pixels
    (Pillow's own palette lookup rounds white to 252 grey)."""
    from PIL import Image

    packed = (rgb[..., 0].astype(np.uint32) << 16) | (rgb[..., 1].astype(np.uint32) << 8) | rgb[..., 2]
    colours, inverse = np.unique(packed.ravel(), return_inverse=True)
    c = np.stack([colours >> 16, (colours >> 8) & 255, colours & 255], axis=1).astype(float)
    nearest = np.argmin(((c[:, None, :] - palette[None, :, :].astype(float)) ** 2).sum(axis=-1), axis=1)
    im = Image.fromarray(nearest.astype(np.uint8)[inverse].reshape(rgb.shape[:2]), "P")
    im.putpalette(palette.ravel().tolist())
    return im


def animate_boundaries(result_or_arrays, path, max_frames: int = 60, fps: float = 10.0,
                       curve: str | None = "spline", dpi: int = 80, spline=None):
    """Write a GIF of Γ1 ∪ Γ2 growing over the saved states.

    The axes are the same in every frame (they cover all states) so that growth
    is seen as growth, not as a rescaling; the first boundary stays in grey.

    Parameters
    ----------
    result_or_arrays : Result or dict
        As for :func:`plot_boundaries`.
    path : str or Path
        The ``.gif`` file (its folder must exist).
    max_frames : int
        At most this many frames, evenly subsampled from the saved states; the
        first and the last are always shown.
    fps : float
        Frames per second.
    curve : str or None
        As for :func:`plot_boundaries`.
    dpi : int

    Returns
    -------
    Path
        `path`.
    """
    from pathlib import Path

    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if max_frames < 1:
        raise ParameterError(f"max_frames must be >= 1, got {max_frames!r}")
    t, _, points = _history(result_or_arrays)
    K = len(t)
    if K == 0:
        raise ParameterError("no saved boundary to animate")
    idx = np.unique(np.round(np.linspace(0, K - 1, min(K, max_frames))).astype(int))
    curve = _representation(curve, spline)

    def closed(P):
        line = _sampled(P, curve)
        return np.vstack([line, line[:1]])

    curves = [closed(points[k][np.isfinite(points[k][:, 0])]) for k in idx]
    allxy = np.vstack(curves)
    lo, hi = allxy.min(axis=0), allxy.max(axis=0)
    pad = 0.05 * (hi - lo).max()
    # No pyplot: the figure belongs to no GUI backend, so this works wherever it runs.
    fig = Figure(figsize=(5, 5), dpi=dpi, layout="constrained")
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ax.plot(curves[0][:, 0], curves[0][:, 1], color="0.7", lw=1.0)
    (line,) = ax.plot([], [], color="C0", lw=1.5, animated=True)
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    _shape_axes(ax)
    title = ax.set_title("t = 0", animated=True)  # laid out with a title, drawn per frame
    # The frames differ only in one line and the title: lay out and draw the rest once,
    # then draw those two onto a copy of it per frame (a full redraw costs ~20x more).
    canvas.draw()
    fig.set_layout_engine("none")
    canvas.draw()  # the axes' equal aspect is applied within the final layout's box
    background = canvas.copy_from_bbox(fig.bbox)
    frames = []
    for k, xy in zip(idx, curves, strict=True):
        canvas.restore_region(background)
        line.set_data(xy[:, 0], xy[:, 1])
        title.set_text(f"t = {t[k]:.4g}")
        ax.draw_artist(line)
        ax.draw_artist(title)
        frames.append(np.asarray(canvas.buffer_rgba())[..., :3].copy())
    # One fixed palette: white blended with each ink (the text, the first boundary's grey,
    # the line's colour) is every colour an antialiased frame holds.
    palette = _ink_palette(("k", "0.7", line.get_color()))
    frames = [_paletted(f, palette) for f in frames]
    path = Path(path)
    frames[0].save(path, save_all=True, append_images=frames[1:], duration=round(1000 / fps), loop=0)
    return path


def plot_convergence(h, errors, ax=None, label: str | None = None, marker: str = "o"):
    """Draw errors against a step or mesh size on log–log axes, the fitted order in the legend.

    Parameters
    ----------
    h : array_like, shape (n,)
        Mesh sizes, step sizes, or numbers of points or solves (a decreasing error
        against an increasing count has a negative slope: the order is minus it).
    errors : array_like, shape (n,)
    ax : matplotlib.axes.Axes, optional
    label : str, optional
        Prefix of the legend entry ``label: order p``.
    marker : str

    Returns
    -------
    matplotlib.axes.Axes
    """

    h, errors = np.asarray(h, float), np.asarray(errors, float)
    if h.shape != errors.shape or h.ndim != 1 or len(h) < 2:
        raise ParameterError(f"h and errors must be 1-D of the same length >= 2, got {h.shape} and {errors.shape}")
    p = fitted_order(h, errors)
    ax = _axes(ax)
    ax.loglog(h, errors, marker + "-", label=f"{label + ': ' if label else ''}order {abs(p):.2f}")
    ax.set_ylabel("error")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="best")
    return ax


def plot_work_precision(cost, errors, ax=None, labels=None, front: bool = True):
    """Draw error against cost for a set of runs, their Pareto front joined (``convergence.pareto_front``).

    Parameters
    ----------
    cost : array_like, shape (n,)
        Wall time (s) or solves of each run.
    errors : array_like, shape (n,)
    ax : matplotlib.axes.Axes, optional
    labels : sequence of str, optional
        One per run, written beside the points of the front.
    front : bool
        Join the runs no other run beats in both cost and error.

    Returns
    -------
    matplotlib.axes.Axes
    """

    cost, errors = np.asarray(cost, float), np.asarray(errors, float)
    ax = _axes(ax)
    ax.loglog(cost, errors, "o", color="0.6", ms=4)
    if front and len(cost):
        idx = pareto_front(cost, errors)
        ax.loglog(cost[idx], errors[idx], "o-", color="C3", label="Pareto front")
        if labels is not None:
            for i in idx:
                ax.annotate(str(labels[i]), (cost[i], errors[i]), fontsize=7, xytext=(3, 3),
                            textcoords="offset points")
        ax.legend(loc="best")
    ax.set_xlabel("cost")
    ax.set_ylabel("error")
    ax.grid(True, which="both", alpha=0.3)
    return ax
