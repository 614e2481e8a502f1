"""Scenes: everything a run needs, in four sections (shape, physics, numerics, output).

A :class:`Scene` is a frozen record of plain values (numbers, strings), validated on
construction, so that a bad value is reported before any mesh is built. Keys are
addressed as ``SECTION.KEY`` (``numerics.dt``), which is what ``ngslimb run --set``
takes. ``BUILTIN`` holds the paper's two cases (SPEC §4.1, §4.2).
"""

from __future__ import annotations

import copy
import functools
import inspect
import math
import tomllib
from pathlib import Path
from dataclasses import dataclass, field
from types import MappingProxyType

from .boundary import Boundary
from .errors import BoundaryError, ParameterError
from .numerics import compose
from .fieldspec import check_fields, normalised
from .physics import check_physics
from .registry import did_you_mean
from .shapes import SHAPES

__all__ = ["Scene", "BUILTIN", "load", "parse_value"]

_AUTO = "auto"

# Value kinds beyond plain Python types.
EXPR = "number or formula"      # a number, or a formula in x, y, t (γ: also s)
FLOATS = "list of numbers"
WORDS = "list of words"
VECTOR = "pair of numbers or formulas"

# Key -> (kind, default). float keys accept ints.
PHYSICS = {"mu": (EXPR, 1.0), "S": (EXPR, 2.0), "gamma": (EXPR, 1.0), "f": (VECTOR, [0.0, 0.0])}
NUMERICS = {
    "dt": (float, 5e-3),
    "t_end": (float, 0.5),
    "n_axis": (int, 20),
    "maxh": (float, _AUTO),  # "auto": the Γ2 edge length, one mesh edge per chord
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
    "mesh_size": (str, "uniform"),  # "estimate": graded by a recovery estimate of the last solve (ngslimb.sizing)
    "remesh": (str, "every-step"),  # "when-needed": move the mesh with Γ1; "per-step": moved for the stages
    "min_gap": (float, 0.1),  # stop when two non-neighbouring parts of Γ1 come closer (in chord lengths); 0: off
    "max_chord_change": (float, 0.5),  # refuse a step changing a chord by more than this of its length; 0: off
    "wave_check": (bool, True),  # stop when a grid-scale wave of Γ1 grows step after step (Δt above the limit)
    "estimate": (str, "none"),  # error estimates from companion runs (ngslimb.estimate): none or companions
    "tol": (float, 0.0),  # wanted accuracy of the boundary positions (a length); ngslimb chooses M, rtol, ...; 0: off
    "tol_rel": (float, 0.0),  # the same relative to the bud's size (its height or width); 0: off
    "inverse": (str, "umfpack"),
}
FIGURES = ("boundary", "mesh", "velocity", "area")
OUTPUT = {
    "save_every": (int, 0),  # boundaries.npz cadence in steps; 0: every step up to 2000 steps
    "vtk": (bool, True),  # ParaView series (one .vtu per snapshot, a .pvd index)
    "vtk_every": (int, 0),  # steps between .vtu snapshots; 0: about 20 over the run
    "figures": (WORDS, list(FIGURES)),
    "velocity_times": (FLOATS, []),  # times of the velocity figure; empty: first and last state
    "animation": (bool, True),  # growth.gif
}
SECTIONS = {"physics": PHYSICS, "numerics": NUMERICS, "output": OUTPUT}


def _shape_schema(kind: str) -> dict:
    try:
        make = SHAPES[kind]
    except KeyError:
        raise ParameterError(f"shape.kind must be one of {sorted(SHAPES)}, got {kind!r}"
                             + did_you_mean(kind, SHAPES)) from None
    return {n: (type(p.default), p.default) for n, p in inspect.signature(make).parameters.items()}


def _is_num(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _coerce(key: str, typ, value):
    """Check `value` against `typ` (ints are accepted as floats); ParameterError if it does not fit."""
    if typ is float:
        if value == _AUTO and key == "numerics.maxh":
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
        return [_coerce(f"{key}[{i}]", EXPR, c) for i, c in enumerate(value)]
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


def _toml_value(v) -> str:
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
        return "[" + ", ".join(_toml_value(c) for c in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {_toml_value(c)}" for k, c in v.items()) + "}"
    raise TypeError(f"cannot write {v!r} to TOML")


def parse_value(text: str):
    """A ``--set`` value: a TOML literal (``1e-3``, ``64``, ``[0, 1]``, ``"mini"``) or a bare string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def _shape_boundary(kind: str, params: dict) -> Boundary:
    """Γ1(0) of a shape; built-in shapes are remembered, since sweeps make many scenes of one shape
    (a Boundary is immutable). An outline file is read every time: it may have changed."""
    items = tuple(sorted(params.items()))
    try:
        hash(items)
    except TypeError:
        items = None
    if kind == "points" or items is None:
        return SHAPES[kind](**params)
    return _cached_shape_boundary(kind, items)


@functools.lru_cache(maxsize=128)
def _cached_shape_boundary(kind: str, items: tuple) -> Boundary:
    return SHAPES[kind](**dict(items))


@dataclass(frozen=True, eq=False)
class Scene:
    """A complete, validated description of a run.

    Parameters
    ----------
    name : str
        Name (the built-in's name, or the scene file's).
    shape : dict
        ``kind`` (a key of ``shapes.SHAPES``) and that function's parameters.
    physics : dict
        mu, S, gamma (numbers), f (two numbers).
    numerics : dict
        dt, t_end, n_axis, maxh ("auto" or a number), element, order (0 = default),
        integrator, rtol, atol, curved, curvature, kappa_at, surface_tension, redistribute, motion,
        chord_band, chord_turning, remesh, min_gap, max_chord_change, inverse.
    output : dict
        save_every (0: every step, thinned to 2000 saved steps for longer runs).

    Missing keys take their defaults; unknown keys and wrong types raise
    ParameterError naming ``section.key``.
    """

    name: str
    shape: dict
    physics: dict = field(default_factory=dict)
    numerics: dict = field(default_factory=dict)
    output: dict = field(default_factory=dict)
    fields: dict = field(default_factory=dict)

    def __post_init__(self):
        shape = dict(self.shape)
        kind = shape.pop("kind", None)
        if kind is None:
            raise ParameterError("shape.kind is required")
        schema = _shape_schema(kind)
        full = {"kind": kind}
        for key, (typ, default) in schema.items():
            full[key] = _coerce(f"shape.{key}", typ, shape.pop(key)) if key in shape else default
        if shape:
            key = next(iter(shape))
            raise ParameterError(f"unknown key shape.{key} for shape.kind = {kind!r}" + did_you_mean(key, schema))
        object.__setattr__(self, "shape", MappingProxyType(full))
        for section, schema in SECTIONS.items():
            given = dict(getattr(self, section))
            out = {}
            for key, (typ, default) in schema.items():
                out[key] = _coerce(f"{section}.{key}", typ, given.pop(key)) if key in given else copy.copy(default)
            if given:
                key = next(iter(given))
                raise ParameterError(f"unknown key {section}.{key}" + did_you_mean(key, schema))
            object.__setattr__(self, section, MappingProxyType(out))
        object.__setattr__(self, "_boundary", self._build_boundary())
        self._check_values()

    def _check_values(self):
        """Values beyond their types: the physics (no NGSolve), then the numerics composed from the registries."""
        o = self.output
        for key in ("save_every", "vtk_every"):
            if o[key] < 0:
                raise ParameterError(f"output.{key} must be >= 0, got {o[key]!r}")
        unknown = set(o["figures"]) - set(FIGURES)
        if unknown:
            raise ParameterError(f"output.figures: unknown figure {sorted(unknown)[0]!r} (known: {', '.join(FIGURES)})")
        specs = check_fields(dict(self.fields))
        object.__setattr__(self, "fields", normalised(dict(self.fields)))
        object.__setattr__(self, "_field_specs", specs)
        p = self.physics
        info = check_physics(p["mu"], p["S"], p["gamma"], p["f"], tuple(s.name for s in specs))
        object.__setattr__(self, "_physics_info", info)
        object.__setattr__(self, "_numerics", compose(self.numerics, gamma_uses_s=info.gamma_uses_s))

    @property
    def physics_info(self):
        """What the physics section's data depend on (``physics.PhysicsInfo``: S constant, γ using s)."""
        return self._physics_info

    @property
    def M_settable(self) -> bool:
        """Whether ``shape.M`` can be set: a parametric shape, or a traced outline that is resampled."""
        sh = self.shape
        return "M" in sh and (sh["kind"] != "points" or bool(sh.get("resample")))

    def _repr_html_(self) -> str:
        from .display import scene_html

        return scene_html(self)

    def compose(self, integrator=None, solver=None):
        """The scene's :class:`~ngslimb.numerics.Numerics` (with another integrator or solver, if given)."""
        if integrator is None and solver is None:
            return self._numerics
        return compose(self.numerics, gamma_uses_s=self._physics_info.gamma_uses_s, integrator=integrator,
                       solver=solver)

    # -- derived objects -------------------------------------------------------------
    def make_boundary(self) -> Boundary:
        """Γ1(0) from the shape section (made and checked once, when the scene is)."""
        return self._boundary

    def _build_boundary(self) -> Boundary:
        """Γ1(0); a BoundaryError (a bad outline) becomes a ParameterError naming the key."""
        params = dict(self.shape)
        kind = params.pop("kind")
        try:
            return _shape_boundary(kind, params)
        except BoundaryError as exc:
            # The outline's errors name its file already.
            raise ParameterError(f"{'shape.file' if kind == 'points' else 'shape'}: {exc}") from None

    @property
    def warnings(self) -> list[str]:
        """One line per doubtful input, naming the scene and the key (the CLI prints them, runs log them)."""
        from .shapes import right_angle_warnings

        kind = self.shape["kind"]
        key = f"shape.file {self.shape['file']}" if kind == "points" else f"shape.kind {kind}"
        return [f"scene {self.name}: {key}: {w}" for w in right_angle_warnings(self._boundary)]

    def make_physics(self):
        """The :class:`~ngslimb.physics.Physics` of the physics section."""
        from .physics import Physics

        p = self.physics
        return Physics(mu=p["mu"], S=p["S"], gamma=p["gamma"], f=tuple(p["f"]),
                       fields=tuple(s.name for s in self._field_specs))

    @property
    def field_specs(self) -> tuple:
        """The species of the ``[fields]`` section (``fieldspec.FieldSpec``), in order."""
        return self._field_specs

    def make_fields(self, physics=None):
        """The run's :class:`~ngslimb.fields.FieldSet` (None without fields), attached to `physics`."""
        if not self._field_specs:
            return None
        from .fields import FieldSet

        fs = FieldSet(self._field_specs)
        if physics is not None:
            physics.attach(fs)
        return fs

    @property
    def maxh(self) -> float | None:
        """Interior mesh size, None for "auto"."""
        m = self.numerics["maxh"]
        return None if m == _AUTO else m

    @property
    def order(self) -> int | None:
        """Element order, None for the element's default."""
        return self.numerics["order"] or None

    # -- changes ----------------------------------------------------------------------
    def to_dict(self) -> dict:
        """Plain nested dict of the scene (what a TOML file holds)."""
        d = {
            "name": self.name,
            "shape": dict(self.shape),
            **{s: copy.deepcopy(dict(getattr(self, s))) for s in SECTIONS},
        }
        if self.fields:
            d["fields"] = copy.deepcopy({k: dict(v) for k, v in self.fields.items()})
        return d

    def with_values(self, values: dict) -> "Scene":
        """A new scene with ``{"section.key": value}`` changed (validated)."""
        d = self.to_dict()
        for dotted, value in values.items():
            section, _, key = dotted.partition(".")
            if section == "fields":
                name, _, fkey = key.partition(".")
                if name not in d.get("fields", {}) or not fkey:
                    raise ParameterError(f"unknown key {dotted!r}: fields.NAME.KEY with NAME one of "
                                         f"{', '.join(d.get('fields', {})) or '(no fields)'}")
                d["fields"][name][fkey] = value
                continue
            if section not in ("shape",) + tuple(SECTIONS) or not key:
                raise ParameterError(
                    f"unknown key {dotted!r}: use SECTION.KEY with SECTION one of shape, physics, numerics, output")
            if section == "shape" and key == "kind":
                d["shape"] = {"kind": value}
                continue
            schema = _shape_schema(d["shape"]["kind"]) if section == "shape" else SECTIONS[section]
            if key not in schema:
                raise ParameterError(f"unknown key {dotted}" + did_you_mean(key, schema))
            d[section][key] = value
        return Scene(**d)

    # -- files ------------------------------------------------------------------------
    @classmethod
    def from_toml(cls, path) -> "Scene":
        """Read a scene file: ``name`` (optional, default the file's stem) and the sections
        ``[shape]`` (required), ``[physics]``, ``[numerics]``, ``[output]``.

        A relative ``shape.file`` (traced outline) is relative to the scene file.

        Raises
        ------
        ParameterError
            One line naming the file and the key: unreadable TOML, an unknown section
            or key, a wrong type, a missing ``[shape]`` or ``shape.kind``.
        """
        path = Path(path)
        try:
            data = tomllib.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise ParameterError(f"{path}: no such scene file") from None
        except (OSError, UnicodeDecodeError) as exc:
            raise ParameterError(f"{path}: cannot read: {exc}") from None
        except tomllib.TOMLDecodeError as exc:
            raise ParameterError(f"{path}: not valid TOML: {exc}") from None
        try:
            name = data.pop("name", path.stem)
            if not isinstance(name, str):
                raise ParameterError(f"name: expected a string, got {name!r}")
            unknown = set(data) - ({"shape", "fields"} | set(SECTIONS))
            if unknown:
                raise ParameterError(
                    f"unknown section [{sorted(unknown)[0]}] (known: shape, physics, numerics, output, fields)")
            if "shape" not in data:
                raise ParameterError("missing section [shape]")
            for section, table in data.items():
                if not isinstance(table, dict):
                    raise ParameterError(f"{section}: expected a section [{section}], got a value")
            shape = dict(data["shape"])
            if shape.get("kind") == "points" and not shape.get("base_dir"):
                shape["base_dir"] = str(path.parent.resolve())
            return cls(name=name, shape=shape, **{k: v for k, v in data.items() if k != "shape"})
        except ParameterError as exc:
            raise ParameterError(f"{path}: {exc}") from None

    def to_toml(self) -> str:
        """The scene as TOML text; ``Scene.from_toml`` of it gives the same scene."""
        d = self.to_dict()
        lines = [f"name = {_toml_value(d.pop('name'))}"]
        for section in ("shape",) + tuple(SECTIONS):
            lines += ["", f"[{section}]"]
            lines += [f"{k} = {_toml_value(v)}" for k, v in d[section].items()]
        for name, table in d.get("fields", {}).items():
            lines += ["", f"[fields.{name}]"]
            lines += [f"{k} = {_toml_value(v)}" for k, v in table.items()]
        return "\n".join(lines) + "\n"

    def write_toml(self, path) -> Path:
        """Write :meth:`to_toml` to `path`."""
        path = Path(path)
        path.write_text(self.to_toml(), encoding="utf-8")
        return path

    def replace(self, **values) -> "Scene":
        """A new scene with keys changed by name, each found in its section (``dt=1e-3``)."""
        return self.with_values(self.dotted(**values))

    def dotted(self, **values) -> dict:
        """``{"section.key": value}`` of changes given by name (``dt=1e-3`` → ``{"numerics.dt": 1e-3}``).

        Raises
        ------
        ParameterError
            A name in no section, or in more than one.
        """
        dotted = {}
        shape_keys = _shape_schema(self.shape["kind"])
        for key, value in values.items():
            where = [s for s, schema in SECTIONS.items() if key in schema] + (["shape"] if key in shape_keys else [])
            if len(where) != 1:
                raise ParameterError(f"unknown scene key {key!r}" if not where else f"ambiguous key {key!r}")
            dotted[f"{where[0]}.{key}"] = value
        return dotted


BUILTIN = {
    # SPEC §4.1: the expanding semicircle, the paper's run.
    "semicircle": dict(
        shape={"kind": "semicircle", "M": 32, "R0": 1.0},
        physics={"mu": 1.0, "S": 2.0, "gamma": 1.0},
        numerics={"dt": 5e-3, "t_end": 0.5, "n_axis": 20},
    ),
    # SPEC §4.2: the non-convex bud, 48 points, the documented reading.
    "three-bumps": dict(
        shape={"kind": "three-bumps", "M": 48, "reading": "out-in-out"},
        physics={"mu": 1.0, "S": 2.0, "gamma": 0.5},
        numerics={"dt": 1e-4, "t_end": 0.18, "n_axis": 20},
    ),
    # Beyond the paper (its §2 biology): growth concentrated near the distal tip (1, 0)
    # and a surface tension weaker there (the epithelium under the AER), so the bud
    # elongates along x instead of swelling like the uniform semicircle.
    "tip-growth": dict(
        shape={"kind": "semicircle", "M": 48, "R0": 1.0},
        physics={
            "mu": 1.0,
            "S": "0.4 + 4*exp(-((x-1)**2 + y**2)/0.15)",
            "gamma": "1 - 0.6*exp(-((s-0.5)/0.15)**2)",
        },
        numerics={"dt": 2e-3, "t_end": 0.4, "n_axis": 20},
    ),
    # Fields (ngslimb.fields): an FGF-like signal fed through the skin at the tip (the AER,
    # a band around s = 0.5), diffusing and decaying (length sqrt(D/decay) ≈ 0.55), and
    # growth that saturates with it. Against uniform growth of the same total, the bud
    # elongates (tip height / width 0.657 at t = 1, against 0.5).
    "aer-outgrowth": dict(
        shape={"kind": "semicircle", "M": 32, "R0": 1.0},
        physics={"mu": 1.0, "S": "0.5 + 1.5*fgf/(0.2 + fgf)", "gamma": 1.0},
        numerics={"dt": 5e-3, "t_end": 1.0, "n_axis": 20},
        fields={"fgf": {"D": 0.3, "decay": 1.0, "gamma1": {"flux": "2*exp(-((s-0.5)/0.15)**2)"}}},
    ),
    # The AER's growth with a condensation: a rod of tissue 20 times stiffer along the
    # bud's axis (a material field: it moves with the tissue, without diffusing).
    "condensation": dict(
        shape={"kind": "semicircle", "M": 32, "R0": 1.0},
        physics={"mu": "1 + 19*cartilage", "S": "0.5 + 1.5*fgf/(0.2 + fgf)", "gamma": 1.0},
        numerics={"dt": 5e-3, "t_end": 1.0, "n_axis": 20},
        fields={"fgf": {"D": 0.3, "decay": 1.0, "gamma1": {"flux": "2*exp(-((s-0.5)/0.15)**2)"}},
                "cartilage": {"initial": "exp(-(y**2/0.02 + (x-0.3)**2/0.05))", "form": "material"}},
    ),
}


DESCRIPTIONS = {
    "semicircle": "the expanding semicircle with its exact solution (paper §4.1: M = 32, dt = 0.005, 100 steps)",
    "three-bumps": "the paper's non-convex bud (48 points, S = 2, gamma = 0.5, 1800 steps of 1e-4)",
    "tip-growth": "growth concentrated at the tip and a weaker skin there (the AER), from a half disc",
    "aer-outgrowth": "an FGF-like field fed at the tip drives the growth S (fields: fgf)",
    "condensation": "the AER's growth and a stiff rod of cartilage carried by the tissue (fields: fgf, cartilage)",
}


def load(name: str) -> Scene:
    """A built-in scene by name (see ``BUILTIN``)."""
    try:
        spec = BUILTIN[name]
    except KeyError:
        raise ParameterError(f"unknown scene {name!r}{did_you_mean(name, BUILTIN)}; built-in scenes: "
                             f"{', '.join(sorted(BUILTIN))} (or a scene file .toml)") from None
    return Scene(name=name, **copy.deepcopy(spec))
