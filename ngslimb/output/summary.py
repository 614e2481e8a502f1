"""``summary.json``: what a run reached, in one JSON file; :func:`save` writes it with ``boundaries.npz``.

The two files are the contract scripts rely on; fields are only ever added.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from ..curve.boundary import Boundary
from ..model.symmetry import SYMMETRIES
from ..simulation.result import Result
from ..simulation.surface_run import SurfaceRun
from ..verify.exact import radial_error, semicircle_exact
from ..verify.revolution import hemisphere_exact
from ..verify.observed import compare
from .boundaries import write_boundaries
from .surface_output import surface_summary

__all__ = ["summary", "write_summary", "save"]


def _mesh_counts(res: Result, k: int):
    if len(res.mesh_vertices) == 0:
        return None
    return {"vertices": int(res.mesh_vertices[k]), "triangles": int(res.mesh_triangles[k])}


def _finite(x):
    """JSON has no NaN: non-finite numbers become null."""
    x = float(x)
    return x if math.isfinite(x) else None


def summary(res: Result) -> dict:
    """The summary of a run as a JSON-ready dict.

    Keys: scene, status, message, t_end (time reached), steps (the last step reached, from
    step 0), solves, wall_time_s, ms_per_step, endpoints [[x0, y0], [xM, yM]], area, area_expected,
    area_balance_rel (|area − area_expected| / area); for a bud of revolution volume, volume_expected,
    volume_balance_rel instead, and area the meridian section's (its balance null); mesh {initial, final}
    {vertices, triangles}, timings_ms_per_step (per phase), M, dt; for a resumed run:
    resumed_from_step, and solves, wall_time_s, ms_per_step and timings_ms_per_step are of the
    steps after it, the ones this run took (``ngslimb run --resume`` adds whole_run: the same
    over every step from 0, when the folder's earlier summary covers the steps before); for a semicircle
    with constant S: radius_exact (R0 e^{St/2}) and max_radial_error; with
    ``numerics.estimate``: error_estimate (``Estimate.to_json``); with ``numerics.tol``:
    tolerance {tol, met, time_limited, runs [{M, n_axis, rtol, estimate, seconds, family}]}; advice (what
    an advisory guard noted, the run going on), where there is any; with ``[units]``: units
    (``Units.to_json``) and physical (:func:`physical`: the same results in the named units); with
    ``output.observed``: observed (:func:`observed`: the run's distance from each observed outline).
    """
    if isinstance(res, SurfaceRun):
        return surface_summary(res)  # a bud in three dimensions
    P = res.final_boundary
    area, expected = float(res.area[-1]), float(res.area_expected[-1])
    steps = max(res.steps_run, 1)
    out = {
        "scene": res.scene.name,
        "status": res.status,
        "message": res.message,
        "t_end": float(res.t_all[-1]),
        "steps": int(res.nsteps),
        "solves": int(res.nsolves),
        "wall_time_s": res.wall_time,
        "ms_per_step": res.ms_per_step,
        "endpoints": [[float(P[0, 0]), float(P[0, 1])], [float(P[-1, 0]), float(P[-1, 1])]],
        "area": area,
        "area_expected": _finite(expected),
        "area_balance_rel": _finite(abs(area - expected) / area),
        "mesh": {"initial": _mesh_counts(res, 0), "final": _mesh_counts(res, -1)},
        "M": int(P.shape[0] - 1),
        "dt": res.scene.numerics["dt"],
        "timings_ms_per_step": {k: 1e3 * v / steps for k, v in res.timings.items()},
    }
    if res.first_step:
        out["resumed_from_step"] = int(res.first_step)
    shape, phys = res.scene.shape, res.scene.physics
    exact_case = all(isinstance(phys[k], float) for k in ("S", "gamma")) and phys["f"] == [0.0, 0.0]
    symmetry = SYMMETRIES[shape["symmetry"]]
    if symmetry.measure_name != "area":  # a body of revolution: |Ω| and its balance are the volume's
        out[symmetry.measure_name] = out.pop("area")
        for key in ("expected", "balance_rel"):
            out[f"{symmetry.measure_name}_{key}"] = out.pop(f"area_{key}")
        out["area"] = float(Boundary(P, validate=False).area)  # the meridian section's
        out["area_expected"] = out["area_balance_rel"] = None
    if shape["kind"] == "semicircle" and exact_case:
        exact = semicircle_exact if symmetry.name == "planar" else hemisphere_exact
        R = float(exact(out["t_end"], shape["R0"], phys["S"], phys["gamma"])["R"])
        out["radius_exact"] = R
        out["max_radial_error"] = radial_error(P, R)
    if getattr(res, "estimate", None) is not None:
        out["error_estimate"] = res.estimate.to_json()
    if getattr(res, "advice", None):
        out["advice"] = list(res.advice)
    if getattr(res, "tolerance", None) is not None:
        tol = res.tolerance
        out["tolerance"] = {"tol": tol["tol"], "met": tol["met"], "time_limited": bool(tol.get("time_limited")),
                            "runs": [{k: _finite(v) if isinstance(v, float) else v for k, v in r.items()}
                                     for r in tol["runs"]]}
    units = res.scene.make_units()
    if units.named:
        out["units"] = units.to_json()
        out["physical"] = physical(res, units)
    seen = observed(res)
    if seen is not None:
        out["observed"] = seen
    return out


def physical(res: Result, units) -> dict:
    """The run's end in the named units: t_end, endpoints, area (volume for a bud of revolution), base (the Γ2
    chord's length), and the constant data of known dimension (S and base_rate as rates, γ/μ as a velocity),
    with ``unit``: each one's unit."""
    P = res.final_boundary
    L = units.factor("length")
    out = {"t_end": units.physical(res.t_all[-1], "time"),
           "endpoints": [[float(P[0, 0]) * L, float(P[0, 1]) * L], [float(P[-1, 0]) * L, float(P[-1, 1]) * L]],
           "base": float(P[-1, 1] - P[0, 1]) * L}
    m = SYMMETRIES[res.scene.shape["symmetry"]].measure_name  # |Ω|: "area", or "volume" for a bud of revolution
    out[m] = units.physical(res.area[-1], m)
    dims = {"t_end": "time", "endpoints": "length", m: m, "base": "length"}
    phys = res.scene.physics
    for key, value, dim in (("S", phys["S"], "rate"), ("base_rate", phys["base_rate"], "rate"),
                            ("gamma_over_mu", _ratio(phys["gamma"], phys["mu"]), "velocity")):
        if isinstance(value, float):
            out[key], dims[key] = units.physical(value, dim), dim
    out["unit"] = {k: units.label(d) for k, d in dims.items()}
    return out


def _ratio(a, b):
    return a / b if isinstance(a, float) and isinstance(b, float) else None


def observed(res: Result) -> dict | None:
    """The run against ``output.observed`` (``ngslimb.verify.observed.compare``), or None without it: ``file``,
    ``per_time`` [{t, mean, max, worst_s}] (model units; with ``[units]`` also ``t_phys``, ``mean_phys``,
    ``max_phys``), and ``not_reached``: the observed times after the run's end (a run that stopped)."""
    obs = res.scene.observed()
    if obs is None:
        return None
    t_reached = float(res.t_all[-1])
    reached = obs.up_to(t_reached)
    units = res.scene.make_units()
    rows = []
    for d in compare(res, reached):
        row = d.to_json()
        if units.named:
            row.update(t_phys=units.physical(d.t, "time"), mean_phys=units.physical(d.mean, "length"),
                       max_phys=units.physical(d.max, "length"))
        rows.append(row)
    return {"file": res.scene.output["observed"], "per_time": rows,
            "not_reached": [t for t in obs.times if t > t_reached]}


def write_summary(res: Result, path) -> dict:
    """Write :func:`summary` as JSON to `path`; returns the dict."""
    data = summary(res)
    Path(path).write_text(json.dumps(data, indent=2) + "\n")
    return data


def save(res: Result, out_dir) -> dict:
    """Write ``summary.json`` and ``boundaries.npz`` into `out_dir` (created); returns the summary."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_boundaries(res, out / "boundaries.npz")
    return write_summary(res, out / "summary.json")


