"""Which law made these shapes: named unknowns of a scene fitted to observed outlines by least squares.

:func:`fit` takes a scene whose values hold placeholders (``physics.S = "{a} + {b}*exp(-x)"``,
``physics.gamma = "{g}"``), the unknowns with their start values and bounds, and outlines
observed at several times (:func:`ngslimb.curve.staged.read_outlines`, or ``{t: outline}``).
Each evaluation is one run of the scene with the unknowns put in, landing on the observed
times (``output.times``); its residuals are the distances of the observed outlines from the
run, sampled along each outline (:func:`ngslimb.verify.observed.outline_distance`), so that
every observed point counts alike. ``scipy.optimize.least_squares`` (trust region, within
the bounds) minimises their sum of squares; the Jacobian's columns are runs at the unknowns
moved one at a time, run together on the sweep engine (this process, local cores, or any
Dask cluster: :func:`ngslimb.studies.sweep.sweep`).

Every evaluation is kept (:attr:`FitResult.evaluations`; with `cache`, in a JSON file that
a later call reads back, so a fit that stops goes on where it was). A run that fails is
not fatal: its residuals are a penalty, larger than any distance between the outlines.

Each observed outline's place is fitted with the unknowns (``register = "rigid"``): a small
shift and turn per outline, eliminated from the problem (variable projection: each outline's
residuals are projected off the span of its rigid modes, :func:`ngslimb.verify.observed.rigid_modes`).
A traced outline is put on the body wall by its two ends, so their tracing error moves all
of it; fitted, that error enters the uncertainties instead of the values.

The uncertainties are those of a linearised least-squares problem: the covariance
s² (JᵀJ)⁻¹ at the optimum, s² the residuals' mean square over the degrees of freedom
(the observed samples less the unknowns and the outlines' motions).
Directions of the unknowns the data do not determine show as small singular values of
the scaled Jacobian (:attr:`FitResult.undetermined`).
"""

from __future__ import annotations

import copy
import json
import logging
import math
import re
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..curve.staged import read_outlines
from ..errors import NgslimbError, ParameterError
from ..model.units import DIMENSIONS, Units
from ..scene.scene import Scene, files_relative_to
from ..verify.observed import SavedStates, as_outlines, compare, outline_distance, rigid_modes
from .engines import SerialEngine, make_engine
from .grid import Grid
from .sweep import sweep

__all__ = ["Unknown", "FitResult", "fit", "save_fit", "saved_states", "scene_spec", "observed_outlines"]

log = logging.getLogger(__name__)

#: A singular value of the scaled Jacobian below this fraction of the largest marks a direction the data do
#: not determine.
UNDETERMINED = 1e-3
_PLACEHOLDER = re.compile(r"\{([A-Za-z_]\w*)\}")

#: The dimension of an unknown that is the whole value of one of these keys (``physics.S = "{S}"``).
KEY_DIMENSIONS = {"physics.S": "rate", "physics.base_rate": "rate", "D": "diffusivity", "decay": "rate"}


@dataclass(frozen=True)
class Unknown:
    """One unknown: its start value and bounds (lo < start < hi, finite or ±inf), and its dimension
    (a key of ``ngslimb.model.units.DIMENSIONS``, e.g. ``"rate"``; "": not known), for its value in ``[units]``."""

    name: str
    start: float
    lo: float = -math.inf
    hi: float = math.inf
    dimension: str = ""

    @classmethod
    def of(cls, name: str, spec) -> "Unknown":
        """From a number (the start), a tuple ``(start, lo, hi)`` or ``(start, lo, hi, dimension)``, or a dict
        ``{start, bounds: [lo, hi], dimension}``."""
        dimension = ""
        if isinstance(spec, dict):
            lo, hi = spec.get("bounds", (-math.inf, math.inf))
            start, dimension = spec.get("start"), spec.get("dimension", "")
        elif isinstance(spec, (tuple, list)):
            if len(spec) not in (3, 4):
                raise ParameterError(f"unknown {name}: give (start, lo, hi) or (start, lo, hi, dimension), "
                                     f"got {spec!r}")
            start, lo, hi, *rest = spec
            dimension = rest[0] if rest else ""
        else:
            start, lo, hi = spec, -math.inf, math.inf
        if dimension and dimension not in DIMENSIONS:
            raise ParameterError(f"unknown {name}: dimension {dimension!r} is none of {', '.join(DIMENSIONS)}")
        try:
            u = cls(name, float(start), float(lo), float(hi), str(dimension))
        except (TypeError, ValueError):
            raise ParameterError(f"unknown {name}: start and bounds must be numbers, got {spec!r}") from None
        if not math.isfinite(u.start) or not (u.lo < u.hi):
            raise ParameterError(f"unknown {name}: a finite start and lo < hi, got {spec!r}")
        if not (u.lo < u.start < u.hi):
            raise ParameterError(f"unknown {name}: its start {u.start:g} is not inside its bounds ({u.lo:g}, {u.hi:g})")
        return u


@dataclass
class FitResult:
    """What :func:`fit` found.

    Attributes
    ----------
    names : list of str
    values, stderr : ndarray
        The fitted unknowns and their standard errors (NaN where not determined).
    covariance, correlation : ndarray, shape (p, p)
    undetermined : list of dict
        The directions of the unknowns the data do not determine: ``vector`` (a unit
        vector in the unknowns, each scaled by its value) and ``singular_value`` (relative).
    rms : float
        The residuals' root mean square (a length, the outlines' units).
    per_time : list of dict
        ``t``, ``mean`` and ``max`` distance of each observed outline from the fitted run.
    scene : Scene
        The scene with the fitted values put in (runs as it is); :func:`save_fit` writes it.
    evaluations : list of dict
        Every run: ``values``, ``status``, ``rms``.
    success : bool
    message : str
    wall_s : float
    units : Units
        The scene's ``[units]``.
    physical : list of dict
        Per unknown of known dimension: ``name``, ``value``, ``stderr`` and ``unit`` in the scene's units
        (a rate in 1/h, a diffusivity in µm²/h).
    alignment : list of dict
        What the alignment of the observed outlines did (``ObservedOutlines.alignment``), where they were read.
    registration : str
        How each observed outline's place was fitted with the unknowns (see :func:`fit`).
    """

    names: list
    values: np.ndarray
    stderr: np.ndarray
    covariance: np.ndarray
    correlation: np.ndarray
    undetermined: list
    rms: float
    per_time: list
    scene: object
    evaluations: list = field(default_factory=list)
    success: bool = True
    message: str = ""
    wall_s: float = 0.0
    units: Units = field(default_factory=Units)
    physical: list = field(default_factory=list)
    alignment: list = field(default_factory=list)
    registration: str = "none"

    def to_json(self) -> dict:
        def clean(a):
            return [[None if not np.isfinite(v) else float(v) for v in row] for row in np.atleast_2d(a)]

        return {"names": self.names, "values": clean(self.values)[0], "stderr": clean(self.stderr)[0],
                "correlation": clean(self.correlation), "undetermined": self.undetermined, "rms": self.rms,
                "per_time": self.per_time, "success": self.success, "message": self.message,
                "evaluations": len(self.evaluations), "wall_s": self.wall_s, "units": self.units.to_json(),
                "physical": self.physical, "registration": self.registration}



def save_fit(res: FitResult, out) -> Path:
    """``fit.json`` and ``fitted.toml`` (the scene with the fitted values, runs as it is) in folder `out`."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "fit.json").write_text(json.dumps(res.to_json(), indent=2) + "\n")
    res.scene.write_toml(out / "fitted.toml")
    return out


def saved_states(res) -> dict:
    """A sweep's ``collect``: the run's saved times and boundaries (importable, so it pickles)."""
    return {"saved_t": np.asarray(res.t), "saved_points": [res.boundary_at(k) for k in range(len(res.t))]}


def fit(scene, observed, unknowns: dict, *, n_samples: int = 40, cache=None, max_evaluations: int = 100,
        rel_step: float = 1e-2, workers: int | None = 0, scheduler: str | None = None, client=None,
        ftol: float = 1e-6, register: str = "rigid") -> FitResult:
    """Fit the unknowns of `scene` to the `observed` outlines (module docstring).

    Parameters
    ----------
    scene : dict, str or Path
        A scene (``Scene``'s arguments, or a scene file) whose string values hold ``{name}`` for
        each unknown (TOML: ``S = "{a} + {b}*x"``; a number as ``gamma = "{g}"``).
    observed : ObservedOutlines, mapping of float to array or list of arrays, str, Path or None
        Outlines at their times in model units (``read_outlines``), or a file of them read in the
        scene's ``[units]`` and aligned; None: the scene's ``output.observed``.
    unknowns : dict
        name → start, ``(start, lo, hi)`` or ``{"start": ..., "bounds": [lo, hi]}``.
    n_samples : int
        Residuals per observed outline (its distances from the run at equal arc length).
    cache : str or Path, optional
        A JSON file of the evaluations: read first if it is there, written after each batch.
    max_evaluations : int
        Runs at most (the Jacobian's included).
    rel_step : float
        The finite-difference step, relative to each unknown (at least ``rel_step`` itself).
    workers, scheduler, client
        Where the runs go (:func:`ngslimb.studies.sweep.sweep`); 0: this process.
    ftol : float
        ``least_squares``' relative tolerance on the sum of squares.
    register : {"rigid", "none"}
        ``"rigid"`` (default): each observed outline's place is fitted too, a small shift and turn
        (three more unknowns per outline, eliminated: variable projection). A traced outline is
        put on the body wall by its two ends (``read_outlines``), so the tracing error of two points
        moves all of it. Measured on ``examples/fit_growth.py``'s sequence over noise draws
        (``docs/results/fitting.md``): without the placement the standard errors of two of its three
        unknowns were half the scatter of the fitted values, with it 0.8–1.2 times. ``"none"``: the
        outlines stay where they are (ends known exactly, e.g. a synthetic sequence not aligned).

    Raises
    ------
    ParameterError
        An unknown the scene does not use, a placeholder without an unknown, a start outside its
        bounds, observed times outside the run, or no observed outline.
    """
    from scipy.optimize import least_squares  # here: `ngslimb --help` need not load scipy.optimize

    t0 = time.perf_counter()
    spec = scene_spec(scene)
    units = Units(**spec.get("units", {}))
    observed = observed_outlines(spec, observed)
    us = [Unknown.of(name, u) for name, u in unknowns.items()]
    problem = _Problem(spec, as_outlines(observed), us, n_samples, cache, max_evaluations, rel_step, register)
    # One engine for the whole fit: a LocalCluster started for each batch of 1-4 runs costs more than they do.
    # The trial points come one at a time, only the Jacobian's columns in a batch: on 2 cores a fit of 3
    # unknowns gains nothing from 2 workers (examples/fit_growth.py, 41 runs of 0.84 s: 34.5 s here, 34.9 s;
    # benchmarks/fit_wall.py's attached base, 42 runs of 4 s: 167 s, 170 s), where runs side by side are each
    # about 1.2x slower. Running the Jacobian's points with every trial point did worse there (72 runs, 184 s).
    engine = make_engine(workers, scheduler, client)
    problem.where = {"workers": 0} if isinstance(engine, SerialEngine) else {"client": engine.client}
    us = problem.unknowns
    try:
        try:
            sol = least_squares(problem.fun, [u.start for u in us], jac=problem.jac, method="trf", ftol=ftol,
                                bounds=([u.lo for u in us], [u.hi for u in us]), xtol=1e-8, x_scale="jac")
            x, success, message = sol.x, bool(sol.success), str(sol.message)
        except _Budget:
            x = problem.best()
            success, message = False, f"stopped at max_evaluations = {max_evaluations}: the best run so far"
        problem.budget = math.inf  # the Jacobian at the result, for its uncertainties (mostly known already)
        out = _statistics(x, problem.fun(x), problem.jac(x), [u.name for u in us], problem.nuisance)
        fitted = problem.scene_at(x, for_file=True)
        per_time = problem.distances(fitted)
        failed = problem.failure(x)
        if failed:  # every run about the result failed: the penalty is flat there, nothing was fitted
            success, message = False, f"the run at the result failed ({failed}): start where the scene runs"
    finally:
        engine.close()
    log.info("fit: %s after %d runs: %s", "converged" if success else "stopped", len(problem.evaluations), message)
    physical = [{"name": u.name, "value": units.physical(v, u.dimension), "stderr": units.physical(e, u.dimension)
                 if math.isfinite(e) else None, "unit": units.label(u.dimension), "dimension": u.dimension}
                for u, v, e in zip(us, out["values"], out["stderr"], strict=True) if u.dimension]
    return FitResult(names=[u.name for u in us], **out, per_time=per_time, scene=fitted,
                     evaluations=problem.evaluations, success=success, message=message,
                     wall_s=time.perf_counter() - t0, units=units, physical=physical,
                     alignment=list(getattr(observed, "alignment", [])), registration=register)


class _Problem:
    """The least-squares problem of :func:`fit`: the scene at given unknowns, its runs (cached, within a
    budget of runs), their residuals and their finite-difference Jacobian."""

    def __init__(self, spec: dict, obs: dict, us: list, n_samples: int, cache, max_evaluations: int,
                 rel_step: float, register: str = "rigid"):
        if not obs or not any(obs.values()):
            raise ParameterError("fit: no observed outline")
        if register not in ("rigid", "none"):
            raise ParameterError(f"fit: register must be 'rigid' or 'none', got {register!r}")
        self.spec, self.obs, self.n_samples = spec, obs, n_samples
        self.template = _template(spec, [u.name for u in us])
        self.unknowns = [_with_dimension(u, self.template) for u in us]
        self.times = sorted(obs)
        if self.times[0] < 0:
            raise ParameterError(f"fit: observed time {self.times[0]:g} is before the run starts (t = 0)")
        self.fixed = {"numerics.t_end": max(self.times[-1], 1e-300), "output.times": [t for t in self.times if t > 0]}
        scale = max(float(np.ptp(np.vstack([o for outs in obs.values() for o in outs]), axis=0).max()), 1e-300)
        self.penalty = 10.0 * scale  # a failed run's residual: larger than any distance between the outlines
        self.n_res = n_samples * sum(len(v) for v in obs.values())
        self.cache, self.budget, self.rel_step = cache, max_evaluations, rel_step
        self.evaluations, self.known = _read_cache(cache)
        # Each outline's rigid motion, eliminated: its block of residuals projected off the span of its modes.
        outlines = [Q for t in self.times for Q in obs[t]]
        self.modes = [rigid_modes(Q, n_samples) for Q in outlines] if register == "rigid" else []
        self.nuisance = 3 * len(self.modes)
        # The sweeps' base: every point sets all of the template's keys.
        self.base = self.scene_at([u.start for u in us])
        self.where = {"workers": 0}

    def scene_at(self, x, for_file: bool = False) -> Scene:
        """The scene with the unknowns `x` put in, landing on the observed times (quiet, but `for_file`)."""
        # The runs of the fit compare nothing themselves (output.observed off); the fitted scene's file does.
        quiet = {} if for_file else {"output.figures": [], "output.animation": False, "output.vtk": False,
                                     "output.observed": ""}
        return _scene_of(self.spec, self.template, self.unknowns, x).with_values({**self.fixed, **quiet})

    def residuals_of(self, row) -> np.ndarray:
        """The signed distances of the observed outlines from a run (a sweep's row), or the penalty."""
        saved = _saved(row)
        if saved is None or any(t not in saved for t in self.times):
            return np.full(self.n_res, self.penalty)
        return np.concatenate([outline_distance(saved[t], Q, t=t, n=self.n_samples).signed
                               for t in self.times for Q in self.obs[t]])

    def evaluate(self, xs: list) -> list[np.ndarray]:
        """The residuals at each of `xs`: runs for those not known yet, together on the sweep engine."""
        todo = [x for x in xs if _key(x) not in self.known]
        if len(self.evaluations) + len(todo) > self.budget:
            raise _Budget()
        if todo:
            points = [_filled(self.template, self.unknowns, x) for x in todo]
            res = sweep(self.base, Grid(table=points), collect=saved_states, progress=False, **self.where)
            for x, row in zip(todo, res.rows, strict=True):
                r = self.residuals_of(row)
                self.known[_key(x)] = r
                rms = float(np.sqrt(np.mean(self.project(r) ** 2)))
                self.evaluations.append({"values": [float(v) for v in x], "status": row.get("status"),
                                         "message": row.get("message", ""), "rms": rms})
            _write_cache(self.cache, self.evaluations, self.known)
        return [self.known[_key(x)] for x in xs]

    def project(self, r: np.ndarray) -> np.ndarray:
        """The residuals (or Jacobian columns) with each outline's best rigid motion taken out; a failed run's
        penalty as it is."""
        if not self.modes or np.all(r == self.penalty):
            return r
        n = self.n_samples
        out = np.array(r, dtype=float, copy=True)
        for k, A in enumerate(self.modes):
            block = out[k * n:(k + 1) * n]
            block -= A @ np.linalg.lstsq(A, block, rcond=None)[0]
        return out

    def fun(self, x) -> np.ndarray:
        return self.project(self.evaluate([x])[0])

    def steps(self, x) -> list:
        """The points of the forward differences at `x`: each unknown moved by its step (backward where a step
        would leave the bounds)."""
        x = np.asarray(x, dtype=float)
        xs = []
        for i, u in enumerate(self.unknowns):
            h = max(self.rel_step * abs(x[i]), self.rel_step)
            xi = x.copy()
            xi[i] = x[i] + h if x[i] + h < u.hi else x[i] - h
            xs.append(xi)
        return xs

    def jac(self, x) -> np.ndarray:
        """Forward differences (:meth:`steps`), the columns run together."""
        x = np.asarray(x, dtype=float)
        xs = self.steps(x)
        f0, *cols = self.evaluate([x, *xs])
        J = np.column_stack([(c - f0) / (xi[i] - x[i]) for i, (c, xi) in enumerate(zip(cols, xs, strict=True))])
        if any(np.all(r == self.penalty) for r in (f0, *cols)):
            return J
        return np.column_stack([self.project(col) for col in J.T])

    def failure(self, x) -> str:
        """The message of the run at `x` if it failed (its residuals are the penalty), else ""."""
        key = _key(x)
        if not np.all(self.known[key] == self.penalty):
            return ""
        return next((e["message"] or e["status"] for e in self.evaluations if _key(e["values"]) == key), "failed")

    def best(self) -> np.ndarray:
        """The unknowns of the finished run of the smallest residual (the budget ran out)."""
        done = [e for e in self.evaluations if e["status"] == "finished"]
        if not done:
            last = self.evaluations[-1]["message"] if self.evaluations else "none"
            raise NgslimbError(f"fit: no run finished in {self.budget} evaluations (the last: {last})")
        return np.array(min(done, key=lambda e: e["rms"])["values"])

    def distances(self, fitted) -> list[dict]:
        """``OutlineDistance.to_json`` of each observed outline from the fitted scene's run ([] if it fails)."""
        row = sweep(fitted.with_values({"output.figures": [], "output.animation": False, "output.vtk": False}),
                    Grid(table=[{}]), collect=saved_states, progress=False, **self.where).rows[0]
        saved = _saved(row)
        if saved is None:
            return []
        return [d.to_json() for d in compare(SavedStates(saved), self.obs, register_outlines=bool(self.modes))]


def _saved(row) -> dict | None:
    """time → boundary of a finished run's sweep row (:func:`saved_states`), or None."""
    if row.get("status") != "finished":
        return None
    return {float(t): P for t, P in zip(row["saved_t"], row["saved_points"], strict=True)}


class _Budget(Exception):
    """More runs than max_evaluations asked for."""


def observed_outlines(spec: dict, observed=None, *, length: float | None = None, time: float | None = None,
                      align: bool = True):
    """The observed outlines of a fit: as given, or read from a file (`observed`, else the scene's
    ``output.observed``) in the scene's ``[units]`` (`length`, `time`: other units of the file), aligned
    unless not `align`; `spec` is :func:`scene_spec`'s."""
    if observed is None:
        observed = spec.get("output", {}).get("observed") or None
        if observed is None:
            raise ParameterError("fit: no observed outlines: pass them, or set the scene's output.observed")
    if isinstance(observed, (str, Path)):
        units = Units(**spec.get("units", {}))
        return read_outlines(observed, length=length or units.length, time=time or units.time, align=align)
    return observed


def _with_dimension(u: Unknown, template: dict) -> Unknown:
    """`u` with the dimension of the key it is the whole value of (``KEY_DIMENSIONS``), unless it has one."""
    if u.dimension:
        return u
    for key, text in template.items():
        dim = KEY_DIMENSIONS.get(key.rsplit(".", 1)[-1] if key.startswith("fields.") else key)
        if dim and text.strip() == f"{{{u.name}}}":
            return Unknown(u.name, u.start, u.lo, u.hi, dim)
    return u


def scene_spec(scene) -> dict:
    """The scene's sections as plain values, placeholders unfilled: from a dict (``Scene``'s arguments) or a
    scene file (read as TOML, not yet a Scene: ``{a}`` is no formula until filled)."""
    if isinstance(scene, dict):
        return copy.deepcopy(scene)
    path = Path(scene)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ParameterError(f"{path}: cannot read the scene to fit: {exc}") from None
    data.setdefault("name", path.stem)
    files_relative_to(data, path.parent)
    return data


def _scene_of(spec: dict, template: dict, us: list, x) -> Scene:
    """The Scene of `spec` with the unknowns `x` put in."""
    d = copy.deepcopy(spec)
    for dotted, value in _filled(template, us, x).items():
        *path, key = dotted.split(".")
        table = d
        for part in path:
            table = table[part]
        table[key] = value
    return Scene(**d)


def _template(spec: dict, names: list[str]) -> dict:
    """``{"section.key": text}`` of the scene's string values that hold placeholders; every one known, every
    unknown used."""
    d = spec
    template, used = {}, set()
    for section in ("physics", "numerics"):
        for key, value in d.get(section, {}).items():
            if isinstance(value, str) and _PLACEHOLDER.search(value):
                template[f"{section}.{key}"] = value
                used |= set(_PLACEHOLDER.findall(value))
    for name, table in d.get("fields", {}).items():
        for key, value in table.items():
            if isinstance(value, str) and _PLACEHOLDER.search(value):
                template[f"fields.{name}.{key}"] = value
                used |= set(_PLACEHOLDER.findall(value))
    missing, unused = used - set(names), set(names) - used
    if missing:
        raise ParameterError(f"fit: the scene's {{{sorted(missing)[0]}}} is not among the unknowns {sorted(names)}")
    if unused:
        raise ParameterError(f"fit: unknown {sorted(unused)[0]!r} appears in no value of the scene "
                             "(write it as {name} in a formula: physics.S = \"{a} + {b}*x\")")
    return template


def _filled(template: dict, us: list, x) -> dict:
    """The template's values with the unknowns put in (numbers where a value is a placeholder alone)."""
    values = {u.name: float(v) for u, v in zip(us, x, strict=True)}
    out = {}
    for key, text in template.items():
        filled = _PLACEHOLDER.sub(lambda m: repr(values[m.group(1)]), text)
        out[key] = float(filled) if _PLACEHOLDER.fullmatch(text) else filled
    return out


def _key(x) -> tuple:
    return tuple(float(f"{v:.12g}") for v in x)


def _statistics(x, r, J, names, nuisance: int = 0) -> dict:
    """The covariance s² (JᵀJ)⁻¹, standard errors, correlations and the undetermined directions; s² over the
    degrees of freedom left by the unknowns and the `nuisance` ones eliminated (the outlines' motions)."""
    m, p = len(r), len(x)
    s2 = float(r @ r) / max(m - p - nuisance, 1)
    scale = np.where(np.abs(x) > 0, np.abs(x), 1.0)
    Js = J * scale  # columns in relative units: how each unknown's relative change moves the residuals
    _, sv, Vt = np.linalg.svd(Js, full_matrices=False)
    rel = sv / sv[0] if sv[0] > 0 else np.zeros_like(sv)
    undetermined = [{"vector": {n: float(v) for n, v in zip(names, Vt[k], strict=True)},
                     "singular_value": float(rel[k])} for k in range(p) if rel[k] < UNDETERMINED]
    try:
        cov = s2 * np.linalg.inv(J.T @ J) if not undetermined else np.full((p, p), np.nan)
    except np.linalg.LinAlgError:
        cov = np.full((p, p), np.nan)
    err = np.sqrt(np.diag(cov))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(err, err)
    return {"values": np.asarray(x, dtype=float), "stderr": err, "covariance": cov, "correlation": corr,
            "undetermined": undetermined, "rms": float(np.sqrt(np.mean(r ** 2)))}


def _read_cache(cache):
    """(evaluations, {key: residuals}) from a cache file, or empty ones."""
    if cache is None or not Path(cache).is_file():
        return [], {}
    data = json.loads(Path(cache).read_text())
    known = {_key(e["values"]): np.asarray(e["residuals"]) for e in data["evaluations"]}
    return [{k: v for k, v in e.items() if k != "residuals"} for e in data["evaluations"]], known


def _write_cache(cache, evaluations, known) -> None:
    if cache is None:
        return
    rows = [{**e, "residuals": [float(v) for v in known[_key(e["values"])]]} for e in evaluations]
    path = Path(cache)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps({"evaluations": rows}) + "\n")
    tmp.replace(path)
