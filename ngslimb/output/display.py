"""What a notebook shows for a scene and a result: small HTML tables.

The data classes know nothing of their display: :func:`register_notebook_display` hands
IPython's HTML formatter :func:`scene_html` for a :class:`~ngslimb.scene.scene.Scene` and
:func:`result_html` for a :class:`~ngslimb.simulation.result.Result` (IPython's own way to
show objects of another package's types). ``import ngslimb`` calls it; outside an IPython
kernel it does nothing.
"""

from __future__ import annotations

import html
import math
import sys

import numpy as np

from ..scene.scene import Scene
from ..simulation.result import Result
from .summary import summary

__all__ = ["result_html", "scene_html", "register_notebook_display"]


def register_notebook_display(shell=None) -> bool:
    """Show scenes and results as HTML tables in an IPython kernel (or in `shell`).

    Parameters
    ----------
    shell : InteractiveShell, optional
        Default: the running IPython's, if any (IPython is not imported for this).

    Returns
    -------
    bool
        Whether a shell was there to register with.
    """
    if shell is None:
        ipython = sys.modules.get("IPython")
        shell = ipython.get_ipython() if ipython is not None else None
    if shell is None:
        return False
    formatter = shell.display_formatter.formatters["text/html"]
    formatter.for_type(Scene, scene_html)
    formatter.for_type(Result, result_html)
    return True


def _table(rows, title: str) -> str:
    body = "".join(f"<tr><th style='text-align:left'>{html.escape(str(k))}</th>"
                   f"<td style='text-align:left'>{html.escape(str(v))}</td></tr>" for k, v in rows)
    return f"<table><caption style='text-align:left'><b>{html.escape(title)}</b></caption>{body}</table>"


def result_html(res) -> str:
    """The summary of a run: status, time reached, steps, cost, end points, mass balance, meshes."""

    s = summary(res)
    (x0, y0), (xM, yM) = s["endpoints"]
    rows = [
        ("status", f"{s['status']}: {s['message']}"),
        ("t reached", f"{s['t_end']:.6g}"),
        ("steps / solves", f"{s['steps']} / {s['solves']}"),
        ("wall time", f"{s['wall_time_s']:.3g} s ({s['ms_per_step']:.3g} ms per step)"),
        ("end points", f"({x0:.6g}, {y0:.7g}), ({xM:.6g}, {yM:.7g})"
                       + ("" if math.isnan(res.error) else f" ± {res.error:.2g} (estimated)")),
        ("area (expected)", f"{s['area']:.7g} ({_maybe(s['area_expected'], '.7g')})"),
        ("|area − expected| / area", _maybe(s["area_balance_rel"], ".2g")),
    ]
    mi, mf = s["mesh"]["initial"], s["mesh"]["final"]
    if mi and mf:
        rows.append(("mesh vertices / triangles",
                     f"{mi['vertices']}/{mi['triangles']} → {mf['vertices']}/{mf['triangles']} ({res.meshes} meshes)"))
    if "radius_exact" in s:
        rows.append(("exact radius, max radial error", f"{s['radius_exact']:.7g}, {s['max_radial_error']:.3g}"))
    rows.append(("numerics", res.numerics))
    return _table(rows, f"ngslimb result: {res.scene.name}")


def _maybe(x, fmt: str) -> str:
    return "–" if x is None else format(x, fmt)


def _value(v) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(c) for c in v) + "]" if v else "[]"
    return str(v)


def scene_html(scene) -> str:
    """Every key of a scene, section by section, with its value."""
    d = scene.to_dict()
    rows = [(f"{section}.{k}", _value(v)) for section in ("shape", "physics", "numerics", "output")
            for k, v in d[section].items()]
    rows += [(f"fields.{name}.{k}", _value(v)) for name, table in d.get("fields", {}).items() for k, v in table.items()]
    b = scene.make_boundary()
    rows.insert(0, ("Γ1(0)", f"M = {b.M}, area {b.area:.6g}, ends y = {b.points[0, 1]:.6g}, {b.points[-1, 1]:.6g}, "
                              f"max x = {np.max(b.points[:, 0]):.6g}"))
    return _table(rows, f"ngslimb scene: {scene.name}")
