"""Error estimates of a run from companion runs (``numerics.estimate``; SPEC §4).

A run's boundary positions carry a time error (the integrator's) and a spatial /
geometric error (the element, the polygon or curved geometry, κ, the M points).
``"companions"`` estimates each by Richardson extrapolation against cheaper runs of
the same scene, run after the main run:

* **time**: the same discretisation with every one of the run's steps halved
  (``integrators.replay`` on the run's step times and their midpoints: the run's
  own scheme, without step control for an adaptive pair). With local errors
  C h^(p+1) for an integrator of order p, its error is R = 2^−p times the run's
  (two steps of h/2 for each of h, whatever the run's steps), and the estimate is
  d(main, companion) / (1 − R). Halving, not doubling, the steps: an explicit run
  at its stability limit (where the adaptive pairs settle) would be unstable on
  steps twice as long, and its companion's distance would be the instability's
  (measured on three-bumps, curved P2 graded, M = 48 and 96: doubled steps fail at rtol
  1e−3 and 1.25e−4 and read 3.4–7.8× the true time error at 1e−4 and 1e−5, where the
  halved ones read 0.88–1.58×; the same replays on a cheaper discretisation, MINI or
  uniform meshes, are unstable or 1.5–115× over: ``benchmarks/time_companions.py``).
* **space**: the run's own step times replayed on M/2 points (``n_axis`` and a given
  ``maxh`` coarsened alike; where that fails, the halved steps of the time companion,
  on which the companion also carries part of the run's time error); the estimate is d(M, M/2) / (2^q − 1) with q the
  nominal order of the numerics (:func:`nominal_order`, the orders measured on
  docs/results/space_convergence.md: 2 with κ at the nodes or on the polygon, 3 for curved P2 and 4 for fitted
  P3 with quintic κ at quadrature points, 1 with semi-implicit surface tension). A
  second companion on M/4 points gives the observed order,
  log2(d(M/2, M/4) / d(M, M/2)) at the last common time; one well below the
  nominal order is noted (M/4 too coarse to show it, or an error that does not
  shrink with M as it should). The observed order is not used: from M/4 points it
  is pessimistic (three-bumps at M = 48: 1.1 where the error falls as M^−3).
* **total**: their sum.

d is the largest distance from the companion's points to the quintic-spline curve
through the run's (finer) points (points to a smooth curve, not chord to chord: the
coarse chords' sagitta does not enter; the curve's samples put a floor of about
3e-8 κ under it), the companion taken at the run's time (its own state there, or a
cubic interpolation in time between its four nearest states).

The companions cost about 2.4 times the main run (2 for the time companion, about
¼ and 1/16 for the spatial ones when the cost of a step follows the unknowns).
Where a run remeshes, two meshes of nearly the same boundary give solutions that
differ by about the spatial error: that noise enters the time companion's distance
too, so the time estimate of a remeshing run carries up to about its spatial error.
Estimates are made at up to :data:`N_TIMES` of the saved times (always the last).
The observed order is not fitted where the spatial distance is below a thousandth
of the time estimate.
A companion that fails leaves its part NaN, and the estimate says why.
The spatial companions run first; ``numerics.tol``'s runs that may not be the last
skip the time companion where the spatial part alone is above the tolerance
(``skip_time_above``: such a run cannot be the result).
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import ParameterError
from ..model.symmetry import SYMMETRIES
from ..registry import Registry
from ..simulation.observers import ESTIMATE_COLUMNS, Checkpoint
from ..stepping.integrator import replay
from ..verify.distance import curve_samples, to_polyline

__all__ = ["Estimate", "NoEstimate", "Companions", "ESTIMATES", "N_TIMES", "nominal_order", "fine_times"]

log = logging.getLogger(__name__)

#: Saved times an estimate is made at (spread over the run, the last included).
N_TIMES = 12


@dataclass
class Estimate:
    """Estimated errors of a run's boundary positions at some of its saved times.

    Attributes
    ----------
    t, steps : ndarray, shape (K,)
        The times (and step numbers) estimated at.
    time, space, total : ndarray, shape (K,)
        The estimated time, spatial and total errors (Hausdorff distances, the
        units of the points); NaN where a companion did not get there.
    order_space : float
        The spatial order q the estimate uses (:func:`nominal_order`).
    order_observed : float
        The order seen between M, M/2 and M/4 (NaN where not fitted).
    ratio_time : float
        R = 2^−p, the ratio of the time companion's error to the run's (module docstring).
    cost_s : float
        Wall seconds of the companion runs.
    notes : list of str
        What went wrong with a companion, or a fit outside its range.
    time_run : bool
        False where the time companion was not run (``Companions.estimate``'s
        `skip_time_above`): ``time`` and ``total`` are NaN, and not for a failure.
    """

    t: np.ndarray
    steps: np.ndarray
    time: np.ndarray
    space: np.ndarray
    total: np.ndarray
    order_space: float = math.nan
    order_observed: float = math.nan
    ratio_time: float = math.nan
    cost_s: float = 0.0
    notes: list = field(default_factory=list)
    time_run: bool = True

    def columns(self, steps) -> dict:
        """``ESTIMATE_COLUMNS`` over the states `steps` (a diagnostics table's): NaN but at the estimated ones."""

        steps = np.asarray(steps, dtype=int)
        row = {int(s): i for i, s in enumerate(self.steps)}
        at = np.array([row.get(int(s), -1) for s in steps], dtype=int)
        return {c: np.where(at >= 0, np.asarray(v, dtype=float)[at], np.nan)
                for c, v in zip(ESTIMATE_COLUMNS, (self.time, self.space, self.total), strict=True)}

    def to_json(self) -> dict:
        """A JSON-ready dict (NaN as None)."""

        def clean(a):
            return [None if not np.isfinite(v) else float(v) for v in np.atleast_1d(a)]

        last = {k: clean(getattr(self, k)[-1:])[0] if len(self.t) else None for k in ("time", "space", "total")}
        return {"method": "companions", **last, "order_space": clean(self.order_space)[0],
                "order_observed": clean(self.order_observed)[0],
                "ratio_time": clean(self.ratio_time)[0], "cost_s": self.cost_s, "notes": list(self.notes),
                "time_run": bool(self.time_run),
                "at": {"t": clean(self.t), "step": [int(s) for s in self.steps], "time": clean(self.time),
                       "space": clean(self.space), "total": clean(self.total)}}


class NoEstimate:
    """No estimate (the default): a run costs what its own steps cost."""

    name = "none"
    active = False

    def check(self, boundary) -> None:
        """Nothing to check."""

    def __repr__(self) -> str:
        return "<estimate none>"


class Companions:
    """Time and spatial error estimates from three cheaper companion runs (module docstring)."""

    name = "companions"
    active = True

    def check(self, boundary) -> None:
        """ParameterError before the run if the boundary has too few points for M/4 >= 3."""
        if boundary.M // 4 < 3:
            raise ParameterError(f"numerics.estimate = companions needs M >= 12 chords (its coarsest companion "
                                 f"has M/4 >= 3), got M = {boundary.M}")

    def estimate(self, scene, res, run, skip_time_above: float | None = None) -> Estimate:
        """Run the companions of `res` (a Result of `scene`) with ``run(scene, resume, integrator) -> Result``.

        The spatial companions run first; with `skip_time_above`, where the spatial estimate
        at the last time is above it (or not known: the M/2 companion failed), the time
        companion is not run and the time part is NaN (``Estimate.time_run`` False):
        ``numerics.tol``'s runs that cannot be its result (``ngslimb.accuracy.tol``) save its
        cost, twice the run's.

        Returns
        -------
        Estimate
        """
        t0 = time.perf_counter()
        K = _times(res)
        t = res.t[K]
        main = [res.boundary_at(k) for k in K]
        notes: list[str] = []
        companions = self.companions(scene, res)
        halved = companions["time"][2]  # the run's steps halved
        num = scene.compose()
        nominal = nominal_order(num)
        # The nominal order, not the observed one: M/4 is often too coarse to show the order (three-bumps
        # at M = 48: 1.1 for a true 3), and the observed order would overestimate such runs 6-fold.
        q = nominal

        def companion(label, steps=None):
            sc, resume, integ = companions[label]
            r = run(sc, resume, integ if steps is None else steps)
            if r.status != "finished" and label != "time" and steps is None:
                # On fewer points, the run's own steps can be above the companion's stability limit where the
                # points follow a bend (a slit's tip is as sharp on M/2 points: the keyhole at M = 64, rtol =
                # 1e-3, whose M/2 companion blew up at t = 0.062): once more on the halved steps. Its distance
                # then carries part of the run's time error too, on the safe side.
                notes.append(f"{label} companion on the run's steps {r.status} ({r.message}); on halved steps")
                return companion(label, halved)
            if r.status != "finished":
                notes.append(f"{label} companion {r.status}: {r.message}")
            return r

        half = _states(companion("space M/2"), t)
        quarter = _states(companion("space M/4"), t)
        d1 = _distances(main, half)
        space_err = d1 / (2.0**q - 1.0)
        # Above the bound, or not known (the M/2 companion failed): no total within it either.
        time_run = skip_time_above is None or _last(space_err) <= skip_time_above
        if not time_run:
            notes.append(f"time companion not run: the spatial estimate alone, {_last(space_err):.3g}, is "
                         f"not within {skip_time_above:.3g}")
        ratio = 2.0 ** -num.integrator.order
        time_err = (_distances(main, _states(companion("time"), t)) / (1.0 - ratio) if time_run
                    else np.full(len(t), np.nan))
        d2 = _distances(half, quarter)
        seen = _observed_order(d1, d2, time_err)
        if np.isfinite(seen) and seen < nominal - 0.5:
            notes.append(f"observed spatial order {seen:.2f} (M, M/2, M/4) is below the nominal {nominal}: M/4 "
                         "may be too coarse to show it, or the error does not shrink with M as it should (an "
                         "error that does not shrink at all no self-convergence estimate can see)")
        est = Estimate(t=t, steps=res.steps[K], time=time_err, space=space_err, total=time_err + space_err,
                       order_space=q, order_observed=seen, ratio_time=ratio, cost_s=time.perf_counter() - t0,
                       notes=notes, time_run=time_run)
        log.info("error estimate at t = %.6g: time %.3g, space %.3g (order %d, observed %.2f), total %.3g; "
                 "companions %.3g s", t[-1], est.time[-1], est.space[-1], q, seen, est.total[-1], est.cost_s)
        return est

    def companions(self, scene, res) -> dict:
        """The companion scenes, each with the checkpoint it starts from (None: Γ1(0) of its shape) and
        its integrator (the run's, replayed on its step times)."""

        start = Checkpoint(int(res.steps[0]), float(res.t[0]), res.boundary_at(0), float(res.area_expected[0]),
                           float(res.area[0]))
        resumed = int(res.steps[0]) != 0
        base = {"numerics.estimate": "none", "numerics.t_end": float(res.t_all[-1]), "output.save_every": 1,
                "output.vtk": False}
        integ = scene.compose().integrator
        out = {"time": (scene.with_values(base), start if resumed else None, replay(integ, fine_times(res.t_all)))}
        for label, k in (("space M/2", 2), ("space M/4", 4)):
            out[label] = (*_coarser(scene, base, start, resumed, k), replay(integ, res.t_all))
        return out

    def __repr__(self) -> str:
        return "<estimate companions>"


#: How a run's errors are estimated (``numerics.estimate``).
ESTIMATES = Registry("numerics.estimate", [NoEstimate(), Companions()])


# -- the companions ------------------------------------------------------------------
def _coarser(scene, base: dict, start, resumed: bool, k: int):
    """The scene on M/k points (n_axis and a numeric maxh × k), and where it starts."""
    n = scene.numerics
    values = {**base, "numerics.n_axis": max(2, round(n["n_axis"] / k))}
    if n["maxh"] != "auto":
        values["numerics.maxh"] = n["maxh"] * k
    M = len(start.points) - 1
    if not resumed and scene.M_settable:
        # A bud of revolution needs an even M (its tip a point).
        return scene.with_values({**values, "shape.M": SYMMETRIES[scene.shape["symmetry"]].admissible_M(M // k)}), None
    # A traced outline as it is (or a resumed state): every k-th point, both ends kept.
    idx = np.unique(np.r_[np.arange(0, M + 1, k), M])
    return scene.with_values(values), dataclasses.replace(start, points=start.points[idx])


def fine_times(t_all) -> np.ndarray:
    """A run's step times and their midpoints: every step halved."""
    T = np.asarray(t_all, dtype=float)
    return np.sort(np.r_[T, 0.5 * (T[1:] + T[:-1])])


def nominal_order(num) -> int:
    """The spatial order of the boundary positions the numerics `num` should have (docs/results/space_convergence.md).

    1 with semi-implicit surface tension (the polygon's curvature), 2 with κ at the
    nodes, on the polygon or with a curve other than the quintic, else min(velocity
    order, geometry order) + 1: 3 for curved P2, 4 for fitted P3 (measured 2.9–3.0
    and 3.9–4.6).
    """
    if num.tension.implicit:
        return 1
    if num.kappa.name == "nodes" or not num.geometry.curved or num.curve != "quintic":
        return 2
    return min(num.order, num.geometry.order) + 1


def _observed_order(d1: np.ndarray, d2: np.ndarray, time_err: np.ndarray) -> float:
    """log2(d2 / d1) at the last time both are known; NaN where the spatial part is negligible."""
    ok = np.flatnonzero(np.isfinite(d1) & np.isfinite(d2) & (d1 > 0) & (d2 > 0))
    if not len(ok):
        return math.nan
    j = ok[-1]
    if d1[j] < 1e-3 * np.nanmax(np.r_[time_err, 0.0]):
        return math.nan  # a spatial error a thousandth of the time error's: nothing to fit
    return math.log2(d2[j] / d1[j])


# -- states and distances --------------------------------------------------------------
def _times(res) -> np.ndarray:
    """Indices of up to N_TIMES saved states, spread over the run, the first (t0) left out, the last kept."""
    K = len(res.t)
    if K <= 1:
        return np.array([K - 1])
    return np.unique(np.linspace(1, K - 1, min(N_TIMES, K - 1)).round().astype(int))


def _state_at(res, t: float) -> np.ndarray | None:
    """`res`'s boundary at time t: a saved state, or the cubic interpolation in time of the four nearest."""
    T = res.t
    if res.status != "finished" and t > T[-1] * (1 + 1e-12):
        return None
    j = int(np.argmin(np.abs(T - t)))
    if abs(T[j] - t) <= 1e-10 * max(abs(t), 1.0):
        return res.boundary_at(j)
    lo = max(0, min(int(np.searchsorted(T, t)) - 2, len(T) - 4))
    idx = [i for i in range(lo, min(lo + 4, len(T))) if res.npoints[i] == res.npoints[j]]
    if len(idx) < 2:
        return res.boundary_at(j)
    P = np.array([res.boundary_at(i) for i in idx])
    w = np.array([np.prod([(t - T[m]) / (T[i] - T[m]) for m in idx if m != i]) for i in idx])
    return np.tensordot(w, P, axes=(0, 0))


def _last(a) -> float:
    """The last value of an estimate's array (NaN: not known there)."""
    return float(np.asarray(a)[-1])


def _states(res, t: np.ndarray) -> list:
    return [_state_at(res, tk) for tk in t]


def _distance(P, Q) -> float:
    """From the points Q to the smooth curve through P (the quintic spline, ``convergence``): the
    error of Q's positions against P, without the sagitta of Q's chords or its own curve's error."""

    if P is None or Q is None:
        return math.nan
    try:
        return float(to_polyline(np.asarray(Q), curve_samples(P)).max())
    except Exception as exc:  # noqa: BLE001 -- an interpolated state may not be a valid boundary
        log.info("no distance at this time: %s", exc)
        return math.nan


def _distances(finer: list, coarser: list) -> np.ndarray:
    """:func:`_distance` of each pair of states (None where a run did not get there: NaN)."""
    return np.array([_distance(P, Q) for P, Q in zip(finer, coarser, strict=True)])
