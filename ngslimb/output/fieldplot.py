"""Figures of one solution's fields on its mesh, with matplotlib only (no webgui).

The fields are sampled on a subdivided copy of the mesh: every triangle is cut into
n² small ones whose corners are placed by the element's own map, curved and
deformed meshes included, and the field is evaluated there. So P2/P3 fields and
curved elements draw as they are (n = 1 is the plain P1 picture). Each function
draws into `ax` (a new figure when None), returns the Axes and never calls
``plt.show()``; shown in a notebook, the figure appears inline.

Examples
--------
>>> sol = ngslimb.solve_state(scene, result.final_boundary)
>>> ax = plot_field(sol, "speed")
>>> plot_streamlines(sol, ax=ax)
"""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError

__all__ = ["FIELDS", "sample_field", "plot_field", "plot_streamlines", "plot_multiplier"]


def _speed(sol):
    import ngsolve as ng

    return ng.Norm(sol.velocity)


def _vorticity(sol):
    import ngsolve as ng

    g = ng.Grad(sol.velocity)
    return g[1, 0] - g[0, 1]


#: Fields by name: a function of the solution giving a scalar CoefficientFunction, and a label.
FIELDS = {
    "speed": (_speed, "|v|"),
    "vx": (lambda sol: sol.velocity[0], "v₁"),
    "vy": (lambda sol: sol.velocity[1], "v₂"),
    "pressure": (lambda sol: sol.pressure, "p"),
    "divergence": (lambda sol: __import__("ngsolve").div(sol.velocity), "∇·v"),
    "vorticity": (_vorticity, "∂v₂/∂x − ∂v₁/∂y"),
}


def _axes(ax):
    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots()
    return ax


def _lattice(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Points (i/n, j/n), i + j ≤ n, of the reference triangle and the n² small triangles on them."""
    index, pts = {}, []
    for j in range(n + 1):
        for i in range(n + 1 - j):
            index[i, j] = len(pts)
            pts.append((i / n, j / n))
    tris = []
    for j in range(n):
        for i in range(n - j):
            tris.append((index[i, j], index[i + 1, j], index[i, j + 1]))
            if i + j < n - 1:
                tris.append((index[i + 1, j], index[i + 1, j + 1], index[i, j + 1]))
    return np.array(pts), np.array(tris)


def _default_subdivision(sol) -> int:
    order = 1 if sol.spaces.name == "mini" else sol.spaces.order
    return 1 if max(order, sol.domain.geometry_order) == 1 else 2 * max(order, sol.domain.geometry_order)


def sample_field(solution, field="speed", subdivision: int | None = None):
    """A field on the subdivided mesh: ``(matplotlib Triangulation, values)``.

    Parameters
    ----------
    solution : StokesSolution
    field : str or ngsolve.CoefficientFunction
        A key of :data:`FIELDS` or any scalar CoefficientFunction.
    subdivision : int, optional
        n: each triangle is drawn as n² triangles (default 1 for P1 on the polygon,
        else twice the order).

    Returns
    -------
    (matplotlib.tri.Triangulation, ndarray)
    """
    import ngsolve as ng
    from matplotlib.tri import Triangulation

    if isinstance(field, str):
        try:
            cf = FIELDS[field][0](solution)
        except KeyError:
            raise ParameterError(f"field must be one of {sorted(FIELDS)} or a CoefficientFunction, got {field!r}") \
                from None
    else:
        cf = field
    n = _default_subdivision(solution) if subdivision is None else int(subdivision)
    if n < 1:
        raise ParameterError(f"subdivision must be >= 1, got {subdivision!r}")
    ref, small = _lattice(n)
    # NGSolve's reference triangle has its vertices at (1, 0), (0, 1), (0, 0): the lattice
    # in its first two coordinates covers it.
    ir = ng.IntegrationRule([tuple(p) for p in ref], [0.0] * len(ref))
    mesh = solution.domain.mesh
    with solution.domain.in_place():  # a moving mesh may be at a later state by now
        mp = mesh.MapToAllElements(ir, ng.VOL)
        X = np.asarray(ng.CF((ng.x, ng.y))(mp)).reshape(-1, 2)
        values = np.asarray(cf(mp), dtype=float).reshape(-1)
    ne = len(X) // len(ref)
    triangles = (small[None, :, :] + len(ref) * np.arange(ne)[:, None, None]).reshape(-1, 3)
    return Triangulation(X[:, 0], X[:, 1], triangles), values


def plot_field(solution, field="speed", ax=None, subdivision: int | None = None, contours: int = 0,
               colorbar: bool = True, cmap: str = "viridis", outline: bool = True):
    """Draw a field of the solution in colour (``tripcolor``, Gouraud shading), optionally with contours.

    Parameters
    ----------
    solution : StokesSolution
    field : str or ngsolve.CoefficientFunction
        "speed" (default), "vx", "vy", "pressure", "divergence", "vorticity" (:data:`FIELDS`), or a
        scalar CoefficientFunction.
    ax : matplotlib.axes.Axes, optional
    subdivision : int, optional
        See :func:`sample_field`.
    contours : int
        Number of contour lines drawn over the colours (0: none).
    colorbar : bool
    cmap : str
    outline : bool
        Draw Γ1 (the polygon of the points) and Γ2 in black.

    Returns
    -------
    matplotlib.axes.Axes
    """
    tri, values = sample_field(solution, field, subdivision)
    ax = _axes(ax)
    art = ax.tripcolor(tri, values, shading="gouraud", cmap=cmap)
    if contours:
        ax.tricontour(tri, values, levels=contours, colors="k", linewidths=0.5)
    if colorbar:
        label = FIELDS[field][1] if isinstance(field, str) else "field"
        ax.figure.colorbar(art, ax=ax, label=label)
    if outline:
        P = solution.domain.boundary.points
        closed = np.vstack([P, P[:1]])
        ax.plot(closed[:, 0], closed[:, 1], "-", color="k", lw=0.8)
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    return ax


def plot_streamlines(solution, ax=None, density: float = 1.0, grid: int = 120, color: str = "white"):
    """Draw streamlines of v_h (``streamplot`` on a grid, masked outside Ω).

    Parameters
    ----------
    solution : StokesSolution
    ax : matplotlib.axes.Axes, optional
    density : float
        matplotlib's streamline density.
    grid : int
        Grid points along the longer side of the bounding box.
    color : str

    Returns
    -------
    matplotlib.axes.Axes
    """
    from matplotlib.path import Path as MPath

    P = solution.domain.boundary.points
    closed = np.vstack([P, P[:1]])
    lo, hi = closed.min(axis=0), closed.max(axis=0)
    step = (hi - lo).max() / grid
    xs = np.arange(lo[0], hi[0] + step / 2, step)
    ys = np.arange(lo[1], hi[1] + step / 2, step)
    X, Y = np.meshgrid(xs, ys)
    inside = MPath(closed).contains_points(np.c_[X.ravel(), Y.ravel()]).reshape(X.shape)
    U = np.full(X.shape, np.nan)
    V = np.full(X.shape, np.nan)
    mesh = solution.domain.mesh
    with solution.domain.in_place():
        mp = mesh(X[inside], Y[inside])
        found = mp["nr"] >= 0  # inside the polygon but outside a curved mesh: left blank
        vel = np.asarray(solution.velocity(mp[found])).reshape(-1, 2)
    where = np.flatnonzero(inside.ravel())[found]
    U.flat[where], V.flat[where] = vel[:, 0], vel[:, 1]
    ax = _axes(ax)
    ax.streamplot(xs, ys, np.ma.masked_invalid(U), np.ma.masked_invalid(V), density=density, color=color,
                  linewidth=0.8, arrowsize=0.8)
    ax.set_aspect("equal")
    return ax


def plot_multiplier(solution, ax=None, samples: int = 8):
    """Draw the multiplier ω_h along Γ1 against the normalised arc length s (the vorticity of (20)).

    Parameters
    ----------
    solution : StokesSolution
    ax : matplotlib.axes.Axes, optional
    samples : int
        Points per boundary element.

    Returns
    -------
    matplotlib.axes.Axes
    """
    import ngsolve as ng

    dom = solution.domain
    u = (np.arange(samples) + 0.5) / samples
    ir = ng.IntegrationRule([(float(x),) for x in u], [0.0] * samples)
    with dom.in_place():
        mp = dom.mesh.MapToAllElements(ir, ng.BND)
        X = np.asarray(ng.CF((ng.x, ng.y))(mp)).reshape(-1, samples, 2)
        om = np.asarray(solution.omega(mp)).reshape(-1, samples)
    on = dom.element_chord >= 0
    chord = dom.element_chord[on]
    P = dom.boundary.points
    d = P[chord + 1] - P[chord]
    # Position along the chord (the projection, as the multiplier's ties), then along Γ1.
    s_local = np.einsum("eqk,ek->eq", X[on] - P[chord][:, None, :], d) / np.einsum("ek,ek->e", d, d)[:, None]
    arc = np.concatenate([[0.0], np.cumsum(dom.boundary.chords)])
    s = (arc[chord][:, None] + s_local * dom.boundary.chords[chord][:, None]) / arc[-1]
    order = np.argsort(s.ravel())
    ax = _axes(ax)
    ax.plot(s.ravel()[order], om[on].ravel()[order], "-", lw=1.2)
    ax.set_xlabel("s (arc length along Γ1, normalised)")
    ax.set_ylabel("ω_h")
    return ax
