"""A scene: everything a run needs, in four sections (shape, physics, numerics, output) and its fields.

A :class:`Scene` is a frozen record of plain values (numbers, strings), validated on
construction, so that a bad value is reported before any mesh is built. Keys are
addressed as ``SECTION.KEY`` (``numerics.dt``), which is what ``ngslimb run --set``
takes; their kinds and defaults are ``ngslimb.scene.schema``'s. A scene composes its
run's parts: its numerics (``ngslimb.simulation.numerics.compose``), its Γ1(0), its physics
and its fields.
"""

from __future__ import annotations

import copy
import functools
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

import numpy as np

from ..accuracy.estimate import ESTIMATES
from ..accuracy.preset import PRESETS
from ..curve.boundary import Boundary
from ..curve.shapes import SHAPES, alignment_report, right_angle_warnings
from ..curve.staged import read_outlines
from ..errors import BoundaryError, ParameterError
from ..fem.body_wall import BODY_WALLS
from ..fem.fields import FieldSet
from ..model.fieldspec import check_fields, normalised
from ..model.physics import Physics, check_physics, resorption
from ..model.symmetry import SYMMETRIES
from ..model.units import Units
from ..registry import did_you_mean
from ..simulation.numerics import compose
from ..simulation.surface_scene import check as check_surface_scene
from .schema import AUTO, FIGURES, SECTIONS, coerce, shape_schema, toml_value

__all__ = ["Scene", "files_relative_to"]


def files_relative_to(data: dict, folder) -> None:
    """Make the files a scene file's sections name relative to its `folder` (in place): a traced outline's
    (``shape.base_dir``) and the observed outlines (``output.observed``, made absolute)."""
    folder = Path(folder)
    shape = data.get("shape")
    if isinstance(shape, dict) and shape.get("kind") == "points" and not shape.get("base_dir"):
        data["shape"] = {**shape, "base_dir": str(folder.resolve())}
    output = data.get("output")
    observed = output.get("observed") if isinstance(output, dict) else None
    if isinstance(observed, str) and observed and not Path(observed).is_absolute():
        data["output"] = {**output, "observed": str((folder / observed).resolve())}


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
        save_every (0: every step, thinned to 2000 saved steps for longer runs), times,
        observed (a table of observed outlines, compared with the run), ...
    units : dict
        length, length_unit, time, time_unit: what one model length and time are
        (``ngslimb.model.units``).

    Missing keys take their defaults; unknown keys and wrong types raise
    ParameterError naming ``section.key``.
    """

    name: str
    shape: dict
    physics: dict = field(default_factory=dict)
    numerics: dict = field(default_factory=dict)
    output: dict = field(default_factory=dict)
    fields: dict = field(default_factory=dict)
    units: dict = field(default_factory=dict)

    def __post_init__(self):
        shape = dict(self.shape)
        kind = shape.pop("kind", None)
        if kind is None:
            raise ParameterError("shape.kind is required")
        schema = shape_schema(kind)
        full = {"kind": kind}
        for key, (typ, default) in schema.items():
            full[key] = coerce(f"shape.{key}", typ, shape.pop(key)) if key in shape else default
        if shape:
            key = next(iter(shape))
            raise ParameterError(f"unknown key shape.{key} for shape.kind = {kind!r}" + did_you_mean(key, schema))
        object.__setattr__(self, "shape", MappingProxyType(full))
        for section, schema in SECTIONS.items():
            given = dict(getattr(self, section))
            out = {}
            for key, (typ, default) in schema.items():
                out[key] = coerce(f"{section}.{key}", typ, given.pop(key)) if key in given else copy.copy(default)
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
        times = o["times"]
        if any(not (0 <= t <= self.numerics["t_end"]) for t in times) or any(np.diff(times) <= 0):
            raise ParameterError(f"output.times must be increasing times in [0, t_end = {self.numerics['t_end']:g}], "
                                 f"got {times!r}")
        object.__setattr__(self, "_units", Units(**self.units))
        object.__setattr__(self, "_observed", self._read_observed())
        unknown = set(o["figures"]) - set(FIGURES)
        if unknown:
            raise ParameterError(f"output.figures: unknown figure {sorted(unknown)[0]!r} (known: {', '.join(FIGURES)})")
        specs = check_fields(dict(self.fields))
        object.__setattr__(self, "fields", normalised(dict(self.fields)))
        object.__setattr__(self, "_field_specs", specs)
        p = self.physics
        info = check_physics(p["mu"], p["S"], p["gamma"], p["f"], tuple(s.name for s in specs),
                             coordinates=SYMMETRIES[self.shape["symmetry"]].coordinates)
        object.__setattr__(self, "_physics_info", info)
        reason = BODY_WALLS.lookup(p["body_wall"]).refuses(p["base_rate"])
        if reason:
            raise ParameterError(reason)
        if SYMMETRIES[self.shape["symmetry"]].solid:
            check_surface_scene(self)  # what a run in three dimensions cannot take, refused up front
        object.__setattr__(self, "_numerics", compose(self.numerics, gamma_uses_s=info.gamma_uses_s,
                                                      symmetry=self.shape["symmetry"]))
        # numerics.estimate, preset and time_limit drive runs above the loop (ngslimb.accuracy): checked here.
        ESTIMATES.lookup(self.numerics["estimate"])
        PRESETS.lookup(self.numerics["preset"])
        if self.numerics["time_limit"] < 0:
            raise ParameterError(f"numerics.time_limit must be >= 0 (0: no limit), got {self.numerics['time_limit']!r}")

    def _read_observed(self):
        """``output.observed`` read in the scene's units and aligned (read once, when the scene is made), or None."""
        file = self.output["observed"]
        if not file:
            return None
        u = self._units
        try:
            obs = read_outlines(file, length=u.length, time=u.time)
        except ParameterError as exc:
            raise ParameterError(f"output.observed: {exc}") from None
        t_end = self.numerics["t_end"]
        late = [t for t in obs.times if not 0 <= t <= t_end * (1 + 1e-12)]
        if late:
            unit = f" ({u.physical(late[0], 'time'):g} {u.time_unit})" if u.time_unit else ""
            raise ParameterError(f"output.observed {file}: observed at t = {late[0]:g}{unit}, outside the run "
                                 f"[0, numerics.t_end = {t_end:g}]")
        return obs

    def make_units(self):
        """The scene's :class:`~ngslimb.model.units.Units` (``[units]``)."""
        return self._units

    def observed(self):
        """The outlines of ``output.observed`` (``ngslimb.curve.staged.ObservedOutlines``, model units), or None."""
        return self._observed

    @property
    def output_times(self) -> list[float]:
        """The times a run lands on exactly: ``output.times`` and the observed times (``output.observed``)."""
        extra = [] if self._observed is None else [t for t in self._observed.times if t > 0]
        return sorted(set(self.output["times"]) | set(extra))

    @property
    def physics_info(self):
        """What the physics section's data depend on (``physics.PhysicsInfo``: S constant, γ using s)."""
        return self._physics_info

    def is_default(self, dotted: str) -> bool:
        """Whether key ``SECTION.KEY`` of physics, numerics or output holds its default (``ngslimb.scene.schema``)."""
        section, _, key = dotted.partition(".")
        return getattr(self, section)[key] == SECTIONS[section][key][1]

    @property
    def M_settable(self) -> bool:
        """Whether ``shape.M`` can be set: a parametric shape, or a traced outline that is resampled."""
        sh = self.shape
        return "M" in sh and (sh["kind"] != "points" or bool(sh.get("resample")))

    def compose(self, integrator=None, solver=None):
        """The scene's :class:`~ngslimb.simulation.numerics.Numerics` (with another integrator or solver, if given)."""
        if integrator is None and solver is None:
            return self._numerics
        return compose(self.numerics, gamma_uses_s=self._physics_info.gamma_uses_s, integrator=integrator,
                       solver=solver, symmetry=self.shape["symmetry"])

    # -- derived objects -------------------------------------------------------------
    def make_boundary(self) -> Boundary:
        """Γ1(0) from the shape section (made and checked once, when the scene is)."""
        return self._boundary

    def _build_boundary(self) -> Boundary:
        """Γ1(0); a BoundaryError (a bad outline) becomes a ParameterError naming the key."""
        params = dict(self.shape)
        kind = params.pop("kind")
        symmetry = SYMMETRIES.lookup(params.pop("symmetry"))
        try:
            b = _shape_boundary(kind, params)
        except BoundaryError as exc:
            # The outline's errors name its file already.
            raise ParameterError(f"{'shape.file' if kind == 'points' else 'shape'}: {exc}") from None
        reason = symmetry.check(b.points)
        if reason:
            raise ParameterError(f"{'shape.file ' + params['file'] if kind == 'points' else 'shape'}: {reason}")
        return symmetry.symmetrized(b)

    @property
    def warnings(self) -> list[str]:
        """One line per doubtful input, naming the scene and the key (the CLI prints them, runs log them)."""
        kind = self.shape["kind"]
        key = f"shape.file {self.shape['file']}" if kind == "points" else f"shape.kind {kind}"
        out = [f"scene {self.name}: {key}: {w}" for w in right_angle_warnings(self._boundary)]
        negative = resorption(self.physics["S"], self._boundary.points, (0.0, self.numerics["t_end"]),
                              tuple(f.name for f in self._field_specs),
                              coordinates=SYMMETRIES[self.shape["symmetry"]].coordinates)
        return out + ([f"scene {self.name}: {negative}"] if negative else [])

    @property
    def notes(self) -> list[str]:
        """One line per change made to the input as asked (an outline aligned to the axis: by how much)."""
        sh = self.shape
        if sh["kind"] != "points" or not sh.get("align"):
            return []
        r = alignment_report(sh["file"], sh["base_dir"])
        return [f"scene {self.name}: shape.file {sh['file']}: aligned to the axis (shape.align): turned by "
                f"{r['angle_deg']:.3g}°, the first point moved {r['moved'][0]:.3g}, the last {r['moved'][1]:.3g} "
                f"(base chord {r['base']:.4g})"]

    def make_physics(self):
        """The :class:`~ngslimb.model.physics.Physics` of the physics section."""
        p = self.physics
        return Physics(mu=p["mu"], S=p["S"], gamma=p["gamma"], f=tuple(p["f"]),
                       fields=tuple(s.name for s in self._field_specs), body_wall=p["body_wall"],
                       base_rate=p["base_rate"])

    @property
    def field_specs(self) -> tuple:
        """The species of the ``[fields]`` section (``fieldspec.FieldSpec``), in order."""
        return self._field_specs

    def make_fields(self, physics=None):
        """The run's :class:`~ngslimb.fem.fields.FieldSet` (None without fields), attached to `physics`."""
        if not self._field_specs:
            return None
        fs = FieldSet(self._field_specs, symmetry=SYMMETRIES[self.shape["symmetry"]])
        if physics is not None:
            physics.attach(fs)
        return fs

    @property
    def maxh(self) -> float | None:
        """Interior mesh size, None for "auto"."""
        m = self.numerics["maxh"]
        return None if m == AUTO else m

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
                    f"unknown key {dotted!r}: use SECTION.KEY with SECTION one of shape, physics, numerics, output, "
                    "units")
            if section == "shape" and key == "kind":
                d["shape"] = {"kind": value}
                continue
            schema = shape_schema(d["shape"]["kind"]) if section == "shape" else SECTIONS[section]
            if key not in schema:
                raise ParameterError(f"unknown key {dotted}" + did_you_mean(key, schema))
            d[section][key] = value
        return Scene(**d)

    # -- files ------------------------------------------------------------------------
    @classmethod
    def from_toml(cls, path) -> "Scene":
        """Read a scene file: ``name`` (optional, default the file's stem) and the sections
        ``[shape]`` (required), ``[physics]``, ``[numerics]``, ``[output]``, ``[units]``, ``[fields.NAME]``.

        A relative ``shape.file`` (traced outline) or ``output.observed`` is relative to the scene file.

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
                    f"unknown section [{sorted(unknown)[0]}] (known: shape, physics, numerics, output, units, fields)")
            if "shape" not in data:
                raise ParameterError("missing section [shape]")
            for section, table in data.items():
                if not isinstance(table, dict):
                    raise ParameterError(f"{section}: expected a section [{section}], got a value")
            files_relative_to(data, path.parent)
            return cls(name=name, shape=data["shape"], **{k: v for k, v in data.items() if k != "shape"})
        except ParameterError as exc:
            raise ParameterError(f"{path}: {exc}") from None

    def to_toml(self) -> str:
        """The scene as TOML text; ``Scene.from_toml`` of it gives the same scene."""
        d = self.to_dict()
        lines = [f"name = {toml_value(d.pop('name'))}"]
        for section in ("shape",) + tuple(SECTIONS):
            lines += ["", f"[{section}]"]
            lines += [f"{k} = {toml_value(v)}" for k, v in d[section].items()]
        for name, table in d.get("fields", {}).items():
            lines += ["", f"[fields.{name}]"]
            lines += [f"{k} = {toml_value(v)}" for k, v in table.items()]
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
        shape_keys = shape_schema(self.shape["kind"])
        for key, value in values.items():
            where = [s for s, schema in SECTIONS.items() if key in schema] + (["shape"] if key in shape_keys else [])
            if len(where) != 1:
                raise ParameterError(f"unknown scene key {key!r}" if not where else f"ambiguous key {key!r}")
            dotted[f"{where[0]}.{key}"] = value
        return dotted


