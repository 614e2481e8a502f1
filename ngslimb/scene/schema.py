"""The keys of a scene: their kinds and defaults per section, checked and written as TOML.

``PHYSICS``, ``NUMERICS`` and ``OUTPUT`` map each key of their section to ``(kind, default)``
(a Python type, or one of the value kinds below); ``shape_schema(kind)`` reads a shape's keys
from the signature of its function in ``ngslimb.curve.shapes.SHAPES``. What every key means is
``ngslimb.scene.keys``.
"""

from __future__ import annotations

import inspect
import math
import tomllib

from ..curve.shapes import SHAPES
from ..errors import ParameterError
from ..registry import did_you_mean

__all__ = ["PHYSICS", "NUMERICS", "OUTPUT", "UNITS", "SECTIONS", "FIGURES", "AUTO", "EXPR", "FLOATS", "WORDS", "VECTOR",
           "shape_schema", "coerce", "toml_value", "parse_value"]


AUTO = "auto"


# Value kinds beyond plain Python types.
EXPR = "number or formula"      # a number, or a formula in x, y, t (γ: also s)


FLOATS = "list of numbers"


WORDS = "list of words"


VECTOR = "pair of numbers or formulas"


# Key -> (kind, default). float keys accept ints.
PHYSICS = {"mu": (EXPR, 1.0), "S": (EXPR, 2.0), "gamma": (EXPR, 1.0), "f": (VECTOR, [0.0, 0.0]),
           "body_wall": (str, "slip"),  # the condition on Γ2: "slip" (the paper's) or "attached" (fem/body_wall.py)
           "base_rate": (float, 0.0)}  # an attached base grows along the wall at this rate (1/time)


NUMERICS = {
    "dt": (float, 5e-3),
    "t_end": (float, 0.5),
    "n_axis": (int, 20),
    "maxh": (float, AUTO),  # "auto": the Γ2 edge length, one mesh edge per chord
    "element": (str, "mini"),
    "order": (int, 0),  # 0: the element's default order
    "integrator": (str, "euler"),
    "rtol": (float, 1e-5),  # adaptive integrators: relative tolerance on the boundary positions
    "atol": (float, 1e-7),  # adaptive integrators: absolute tolerance on the boundary positions
    "first_step": (str, "given"),  # adaptive integrators' first try: "given" (numerics.dt) or "auto" (chosen)
    "curved": (bool, False),  # Γ1 curved (spline3 per chord, mesh.Curve(k), fitted to the curve)
    "curvature": (str, "spline"),  # boundary representation: "spline" (the paper's) or "quintic"
    "kappa_at": (str, "nodes"),  # κ in (24): "nodes" (P1 interpolant, the paper's) or "quadrature"
    "surface_tension": (str, "explicit"),  # or "semi-implicit" (Bänsch: γΔt ∫ ∇Γv:∇Γw in the matrix)
    "skin": (str, "paper"),  # the condition on Γ1: "paper" ((8)-(9)) or "free-surface" (σν = −γκν)
    "redistribute": (str, "none"),  # move the points along Γ1 every step: "none", "arclength", "curvature"
    "motion": (str, "nodal"),  # how the points follow v_h: "nodal" (27, the paper's) or "flux" (area-exact)
    "chord_band": (FLOATS, []),  # [lo, hi]: re-place M = L/h0 points when a chord leaves [lo h0, hi h0]
    "chord_turning": (float, 0.0),  # f > 1: points by curvature (and more) where a chord turns > f x Γ1(0)'s
    "mesh_passes": (int, 3),  # Netgen's optimisation passes over a new mesh (3: its default, the paper's meshes)
    "mesh_size": (str, "uniform"),  # "estimate": graded by a recovery estimate of the last solve (mesh/mesh_size.py)
    "remesh": (str, "every-step"),  # "when-needed": move the mesh with Γ1; "per-step": moved for the stages
    "min_gap": (float, 0.1),  # stop when two non-neighbouring parts of Γ1 come closer (in chord lengths); 0: off
    "max_chord_change": (float, 0.5),  # refuse a step changing a chord by more than this of its length; 0: off
    "wave_check": (bool, True),  # stop when a grid-scale wave of Γ1 grows step after step (Δt above the limit)
    "estimate": (str, "none"),  # error estimates from companion runs (ngslimb.accuracy.estimate): none or companions
    "tol": (float, 0.0),  # wanted accuracy of the boundary positions (a length); ngslimb chooses M, rtol, ...; 0: off
    "tol_rel": (float, AUTO),  # the same relative to the bud's size (its height or width); 0: off; auto: the preset's
    "preset": (str, "default"),  # tol_rel = "auto" is "default": 1e-3 unless the scene sets its method; "paper": 0
    "time_limit": (float, 0.0),  # wall seconds a run (all runs of numerics.tol) may take; 0: no limit
    "inverse": (str, "umfpack"),
}


FIGURES = ("boundary", "mesh", "velocity", "area", "observed", "revolution")


OUTPUT = {
    "save_every": (int, 0),  # boundaries.npz cadence in steps; 0: every step up to 2000 steps
    "vtk": (bool, True),  # ParaView series (one .vtu per snapshot, a .pvd index)
    "vtk_every": (int, 0),  # steps between .vtu snapshots; 0: about 20 over the run
    "figures": (WORDS, list(FIGURES[:4])),  # and observed.png wherever output.observed is set
    "velocity_times": (FLOATS, []),  # times of the velocity figure; empty: first and last state
    "times": (FLOATS, []),  # states at these times exactly (a step shortened to land on each), always saved
    "observed": (str, ""),  # observed outlines (a table t, x, y in [units]), compared with the run at their times
    "animation": (bool, True),  # growth.gif
}


# What the model's units are (ngslimb.model.units): one model length is `length` length_unit.
UNITS = {"length": (float, 1.0), "length_unit": (str, ""), "time": (float, 1.0), "time_unit": (str, "")}


SECTIONS = {"physics": PHYSICS, "numerics": NUMERICS, "output": OUTPUT, "units": UNITS}


def shape_schema(kind: str) -> dict:
    try:
        make = SHAPES[kind]
    except KeyError:
        raise ParameterError(f"shape.kind must be one of {sorted(SHAPES)}, got {kind!r}"
                             + did_you_mean(kind, SHAPES)) from None
    keys = {n: (type(p.default), p.default) for n, p in inspect.signature(make).parameters.items()}
    keys["symmetry"] = (str, "planar")  # every shape: the body it is a section of (ngslimb.model.symmetry)
    return keys


def _is_num(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def coerce(key: str, typ, value):
    """Check `value` against `typ` (ints are accepted as floats); ParameterError if it does not fit."""
    if typ is float:
        if value == AUTO and key in ("numerics.maxh", "numerics.tol_rel"):
            return value
        if not _is_num(value):
            raise ParameterError(f"{key}: expected a number, got {value!r}")
        if not math.isfinite(value):
            raise ParameterError(f"{key}: must be finite, got {value!r}")
        return float(value)
    if typ is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ParameterError(f"{key}: expected an integer, got {value!r}")
        return value
    if typ == EXPR:
        if _is_num(value):
            return float(value)
        if isinstance(value, str) and value.strip():
            return value.strip()
        raise ParameterError(f"{key}: expected a number or a formula, got {value!r}")
    if typ == VECTOR:
        if not isinstance(value, (list, tuple)) or len(value) != 2:
            raise ParameterError(f"{key}: expected two components [fx, fy], got {value!r}")
        return [coerce(f"{key}[{i}]", EXPR, c) for i, c in enumerate(value)]
    if typ == FLOATS:
        if not isinstance(value, (list, tuple)) or not all(_is_num(c) for c in value):
            raise ParameterError(f"{key}: expected a list of numbers, got {value!r}")
        return [float(c) for c in value]
    if typ == WORDS:
        if not isinstance(value, (list, tuple)) or not all(isinstance(c, str) for c in value):
            raise ParameterError(f"{key}: expected a list of words, got {value!r}")
        return list(value)
    if not isinstance(value, typ) or (typ is not bool and isinstance(value, bool)):
        raise ParameterError(f"{key}: expected a {typ.__name__}, got {value!r}")
    return value


def toml_value(v) -> str:
    """A TOML literal for the values scenes hold: bool, int, float, str, lists of them."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("inf" if v > 0 else "-inf") if not math.isnan(v) else "nan"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(c) for c in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {toml_value(c)}" for k, c in v.items()) + "}"
    raise TypeError(f"cannot write {v!r} to TOML")


def parse_value(text: str):
    """A ``--set`` value: a TOML literal (``1e-3``, ``64``, ``[0, 1]``, ``"mini"``) or a bare string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text
