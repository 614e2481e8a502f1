"""Accuracy on request: ``numerics.tol`` in, a setting chosen to meet it, with its error estimate.

With ``numerics.tol > 0`` (a length; or ``numerics.tol_rel``, relative to the bud's
size) ngslimb chooses the discretisation itself, run by run, each run estimated by
its companions (``ngslimb.accuracy.estimate``):

0. for a convex bud (Γ1(0) turning one way only, :func:`is_convex`), first the
   cheap family of the chart's semicircle front (:data:`CONVEX_FAMILY`: the paper's
   MINI on the moving mesh with ``rk45``), its pilot at max(12, M/2) points and the
   runs below in it, as long as its estimates hold: a run that fails, or whose
   observed spatial order is below its nominal one by more than ½, hands over to
   the accurate family (the M/2, M/4 companions do not show the order the estimate
   assumes, or the shape is not resolved);
1. **a pilot** at the scene's M and ``n_axis`` in the accurate family of the
   work–precision chart (:data:`FAMILY`: Taylor–Hood P2 on a curved Γ1 fitted to the
   quintic spline, κ at quadrature points, each mesh graded by a recovery estimate of
   the last solve (``numerics.mesh_size = "estimate"``, ``ngslimb.mesh.mesh_size``: three-bumps
   at M = 48, rk23 at 1e−3, is 5.2e−4 from its reference in 6.1 s, 7.8e−3 in 2.4 s on
   the uniform mesh), points kept at equal arc length, and by
   curvature, more of them, while a bend is sharper than equal arcs resolve
   (``numerics.chord_turning = 2``: a notch that closes to a slit needs more points
   than the bud it started from; three-bumps' notch, which fills, turns by at most 1.57
   times its Γ1(0)'s on equal arcs at M = 48…144 and keeps them, the keyhole's by 2.15
   at t = 0.026 and 3.3 later), the adaptive pair ``rk23`` at rtol = 1e−3, one mesh
   per step moved for the stages). M, below, is the number of points of Γ1(0); the
   run's own M follows its bends from there. Under the default's own tolerance
   (``tol_rel = "auto"``, :mod:`ngslimb.accuracy.preset`) the pilot is at half the scene's M
   (at least 24, :func:`pilot_M`), and the next run goes no higher than the scene's M, with
   the cap on rtol below taken there: the traced outline ``examples/my_bud.toml`` meets
   1.6e−3 at M = 32 in 2.2 s, where the pilot at its M = 64 sits at ``rk23``'s stability
   limit and the search took 26 s; three-bumps goes 24, then 48, 7.2 s;
2. while the estimated error is above the tolerance (at most :data:`MAX_RUNS` runs of a family;
   a run of the accurate family that fails on its way, e.g. with a step collapsing where
   a notch closes, is run again at the same M with rtol a hundredth of its own; one
   whose M/2 companion fails, with twice the points, and one whose halved steps fail,
   with a hundredth of its rtol):
   **a run** with M (a multiple of the pilot's M/2; ``n_axis`` the scene's, :func:`axis_edges`) and
   rtol scaled from the last run's estimate so that each part of the error is half
   the tolerance: the spatial error as M^−q' and the time error as rtol^r, with
   exponents below the nominal ones to stay on the safe side (q' = 2.5 for the
   family's nominal 3; r = ½: on the semicircle ``rk23``'s error falls as
   rtol^0.5…0.8 per decade; r = 1 for a time error above ten times rtol · the bud's
   size, an explicit pair's saw-tooth at its stability limit, which falls at least
   that fast, :func:`plan`). rtol is never loosened beyond the pilot's: at a loose
   tolerance an explicit pair sits at its stability limit, and on three-bumps at
   M = 144 rtol = 1.8e−4 is 40 times less accurate than 1e−5 — a time error that
   grows with M, which the pilot's estimate at its own M cannot foresee. So where M
   grows, rtol is also held at most 1e−3 · (M0/M)^k (k = 3 for ``rk23``, :func:`plan`),
   which keeps the pair's accuracy-limited step in the pilot's proportion to its
   stability limit; the next run's own estimate checks the rest. A run that may
   not be the last gets its time companion only where its spatial estimate alone
   is within the tolerance (else, or where its M/2 companion failed, it cannot be
   the result, and the companion costs
   twice the run: three-bumps' pilot at M = 48, 3.1 s instead of 7.8 s); the next
   rtol then follows the cap alone.

The result is the last run, with its own estimate; its message names the chosen
settings and says whether the tolerance is met (and if not, what was reached). M,
rtol and atol are chosen under ``tol`` (``n_axis`` follows M below the scene's); of a family's keys (element,
order, curved, curvature, kappa_at, redistribute, chord_turning, integrator, remesh, mesh_size) a scene's own value wins
where it is not the default (an adaptive integrator only), and the spatial law then
follows the numerics' nominal order (q' = nominal − ½).
"""

from __future__ import annotations

import logging
import math
import time

import numpy as np

from ..curve.spline import plane_curvature
from ..errors import ParameterError
from ..model.symmetry import SYMMETRIES
from ..stepping.integrator import get_integrator
from .estimate import nominal_order
from .preset import AUTO, PILOT_M_MIN, PRESETS

__all__ = ["FAMILY", "CONVEX_FAMILY", "MAX_RUNS", "is_convex", "tolerance_of", "tolerance_rel", "presets_own",
           "pilot_M", "check", "family_of", "plan", "axis_edges", "run_to_tolerance"]

log = logging.getLogger(__name__)

#: The accurate family of the work–precision chart (its Pareto front for non-convex buds). With the points at
#: equal arc length and a fixed M instead, the keyhole's notch closes to a slit that keeps a few points and
#: stays open to the end, 0.5 from the shape that fills (examples/work_precision.py, case (c)).
FAMILY = {"numerics.element": "taylor-hood", "numerics.order": 2, "numerics.curved": True,
          "numerics.curvature": "quintic", "numerics.kappa_at": "quadrature", "numerics.redistribute": "arclength",
          "numerics.chord_turning": 2.0, "numerics.integrator": "rk23", "numerics.remesh": "per-step",
          "numerics.mesh_size": "estimate"}
#: The cheap family for convex buds (the chart's front on the semicircle: the paper's MINI on the moving
#: mesh with rk45), tried first, at half the scene's M, where Γ1(0) turns one way only.
CONVEX_FAMILY = {"numerics.integrator": "rk45", "numerics.remesh": "when-needed"}
PILOT_RTOL = 1e-3
# Safe exponents of the error laws (module docstring).
SPACE_EXPONENT = 2.5
TIME_EXPONENT = 0.5
# A time error above SAWTOOTH · rtol · the bud's size is an explicit pair's saw-tooth at its stability limit
# (plan); there the error falls at least linearly with rtol: measured 1.3-1.6 per decade on three-bumps at
# M = 96 and 144 and on the traced outline at M = 64 -> 128, where the accuracy-limited runs below it fall
# as rtol^0.5-0.8 (the semicircle) and stay under 0.4 rtol · size (three-bumps' pilot: 0.33).
SAWTOOTH = 10.0
#: Runs at most under ``numerics.tol`` (the pilot included).
MAX_RUNS = 3
# A run that fails under tol is run again at rtol / RETRY_FACTOR (the keyhole's notch at M = 64: rtol = 1e-3 lets
# the closing slit's tip reach max |κ| = 3.9e3 and the step collapse at t = 0.038; 1e-5 resolves it).
RETRY_FACTOR = 100.0
# Bounds of the chosen settings: below 12 chords the companions have nothing to coarsen; rtol beyond.
M_MIN, M_MAX = 12, 4096
RTOL_MIN = 1e-10


def tolerance_rel(scene) -> float:
    """``numerics.tol_rel`` of `scene`, ``"auto"`` read as its preset's (0: none)."""
    rel = scene.numerics["tol_rel"]
    return PRESETS.lookup(scene.numerics["preset"]).tolerance_rel(scene) if rel == AUTO else float(rel)


def tolerance_of(scene) -> float:
    """The absolute tolerance of a scene: ``numerics.tol``, or ``tol_rel`` × the bud's size (0: off).

    The size is the larger of Γ1(0)'s height (|y_M − y_0|) and width (max x). ``tol_rel = "auto"``
    is the preset's (:func:`ngslimb.accuracy.preset.Preset.tolerance_rel`); a ``tol`` > 0 wins over it.
    """
    n = scene.numerics
    tol, rel = n["tol"], n["tol_rel"]
    if rel == AUTO and SYMMETRIES[scene.shape["symmetry"]].solid:
        rel = 0.0  # a bud in three dimensions has no companions to estimate by: it runs as written
    if rel == AUTO:
        rel = 0.0 if tol > 0 else tolerance_rel(scene)
    for key, v in (("tol", tol), ("tol_rel", rel)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
            raise ParameterError(f"numerics.{key} must be a number >= 0 (0: off), got {v!r}")
    if tol > 0 and rel > 0:
        raise ParameterError("numerics.tol and numerics.tol_rel are both set: give one of them")
    if rel > 0:
        return float(rel * bud_size(scene.make_boundary().points))
    return float(tol)


def presets_own(scene) -> bool:
    """Whether the scene's tolerance, if any, is its preset's (``tol_rel = "auto"``, no ``tol``), not its own."""
    n = scene.numerics
    return n["tol_rel"] == AUTO and not n["tol"] > 0


def pilot_M(scene, M0: int) -> int:
    """The accurate family's first M: the scene's `M0`, or under the preset's own tolerance (:func:`presets_own`)
    its ``pilot_fraction`` of it, at least ``PILOT_M_MIN`` (:mod:`ngslimb.accuracy.preset`)."""
    if not presets_own(scene):
        return M0
    M = min(M0, max(PILOT_M_MIN, round(PRESETS.lookup(scene.numerics["preset"]).pilot_fraction * M0)))
    return SYMMETRIES[scene.shape["symmetry"]].admissible_M(M)


def bud_size(points) -> float:
    """The larger of Γ1's height |y_M − y_0| and width max x (what ``tol_rel`` is relative to)."""
    P = np.asarray(points, dtype=float)
    return float(max(np.ptp(P[:, 1]), P[:, 0].max()))


def check(scene) -> None:
    """ParameterError for a scene whose M cannot be chosen (a traced outline kept as it is)."""
    if not scene.M_settable:
        raise ParameterError("numerics.tol chooses M: it needs a shape whose M can be set (a parametric shape, "
                             "or a traced outline with shape.resample = true)")


def is_convex(points) -> bool:
    """Whether the polygon A0…AM turns left at every point (Ω convex; Γ1 runs from its bottom end up):
    the discrete curvature of each corner, chord to chord, is ≥ 0 up to round-off of the length L."""
    P = np.asarray(points, dtype=float)
    d = np.diff(P, axis=0)
    L = np.linalg.norm(d, axis=1).sum()
    return bool(np.all(plane_curvature(d[:-1], np.diff(d, axis=0)) * L > -1e-9))


def family_of(scene, family: dict = FAMILY) -> dict:
    """The keys of `family` the scene leaves at their defaults, set to the family's values: a key
    the scene sets to anything else is its own and is kept (an adaptive integrator only: tol steers rtol).

    Raises
    ------
    ParameterError
        For a fixed-step integrator set by the scene.
    """
    out = {}
    for dotted, value in family.items():
        if scene.is_default(dotted):
            out[dotted] = value
    if "numerics.element" not in out:
        out.pop("numerics.order", None)  # the scene's element, at its order
    if "numerics.integrator" not in out and not get_integrator(scene.numerics["integrator"]).adaptive:
        raise ParameterError(f"numerics.tol steers rtol: it needs an adaptive integrator (rk23, rk45, ex12, ex23) "
                             f"or none set, got numerics.integrator = {scene.numerics['integrator']!r}")
    return out


def plan(M: int, rtol: float, est, tol: float, unit: int = 1, exponent: float = SPACE_EXPONENT,
         M0: int | None = None, step_exponent: int = 3, size: float | None = None,
         M_at_most: int | None = None) -> dict:
    """The next run's M and rtol (and their predicted errors) from a run's estimate `est` at M, rtol;
    the spatial error taken as M^−exponent.

    With the pilot's `M0`, rtol is also kept at most ``PILOT_RTOL · (M0 / M_new)^step_exponent``
    (`step_exponent` k = the pair's error order + 1): an explicit pair's accuracy-limited step
    grows as rtol^(1/k) and its stability limit falls as 1/M (the capillary time μh/γ), so this
    keeps the two in the pilot's proportion. Beyond it the controller sits on the stability
    limit and leaves a saw-tooth in the points that no estimate at a smaller M foresees
    (measured on three-bumps, curved P2, one mesh per step: M = 96 at rtol = 1e−3 estimates
    2.6e−2 where the pilot at M = 48 estimated 6.4e−3; at rtol = 1e−4 M = 96 is 1.3e−3 from the
    reference).

    With the bud's `size`, a time error above ``SAWTOOTH · rtol · size`` (ten times what the
    controller allows a step, relative to the coordinates) is taken as that saw-tooth, and
    rtol is scaled by its law, error ∝ rtol, instead of the safe rtol^½ of an
    accuracy-limited run (the traced outline at M = 64: a time error of 2.65e−2 at
    rtol = 1e−3 asked for rtol = 8.8e−7 by the rtol^½ law, which ended 56 times under the
    tolerance at 242 s; the linear law asks for 2.6e−5, measured 7.3e−5 of time error at
    M = 128 in 130 s). `M_at_most` bounds the next M (a pilot below the scene's M goes through it).
    """
    half = 0.5 * tol
    space, tm = float(est.space[-1]), float(est.time[-1])
    M_new = M if not space > 0 else M * (space / half) ** (1.0 / exponent)
    # A multiple of M0/2: an outline made of pieces with M-proportional point counts (three-bumps' five
    # arcs: every multiple of 24) keeps a point where its pieces meet. Measured on three-bumps (TH2, rk23):
    # M = 96 is 8.7e-4 from the reference, M = 123 3.5e-3, M = 128 1.1e-3.
    M_new = int(min(max(unit * math.ceil(M_new / unit), M_MIN), M_MAX, M_at_most or M_MAX))
    law = 1.0 if size is not None and tm > SAWTOOTH * rtol * size else TIME_EXPONENT
    rtol_new = rtol if not tm > half else rtol * (half / tm) ** (1.0 / law)
    cap = PILOT_RTOL if M0 is None or M_new <= M0 else PILOT_RTOL * (M0 / M_new) ** step_exponent
    rtol_new = float(min(max(rtol_new, RTOL_MIN), cap))
    return {"M": M_new, "rtol": rtol_new, "space": space * (M / M_new) ** exponent,
            "time": tm * (rtol_new / rtol) ** law}


def run_to_tolerance(scene, tol: float, run, deadline: float | None = None):
    """The pilot, then runs planned from the last one's estimate until it meets `tol` (module docstring).

    Parameters
    ----------
    scene : Scene
    tol : float
        The absolute tolerance (:func:`tolerance_of`).
    run : callable ``run(scene, final, above) -> Result``
        Runs one scene (``final``: a run that may be the result, which gets the observers;
        ``above``: ``simulate``'s `estimate_above`, or None).
    deadline : float, optional
        The ``time.perf_counter()`` value of ``numerics.time_limit`` (`run` stops its runs
        there): no run starts after it, and a search it cuts short ends with its best
        finished run, the one of the smallest estimate, and says so.

    Returns
    -------
    Result
        The last run, its ``estimate`` its companions'; its message names the chosen
        settings and says whether the tolerance is met. ``tolerance`` holds ``tol``,
        ``met`` and ``runs``: ``M``, ``n_axis``, ``rtol``, ``estimate``, ``seconds``,
        ``family`` and ``time_estimated`` of every run (False: its time companion was not
        run, and ``estimate`` is the spatial part alone, above ``tol``); ``summary.json``'s
        ``"tolerance"``, and ``tol_runs`` the same as tuples.
    """
    check(scene)
    b0 = scene.make_boundary()
    M0, n_axis0, size = b0.M, scene.numerics["n_axis"], bud_size(b0.points)
    families = [("accurate", FAMILY, pilot_M(scene, M0))]
    if is_convex(b0.points):
        families.insert(0, ("convex", CONVEX_FAMILY, max(M_MIN, M0 // 2)))
    runs, results = [], []
    for name, keys, M in families:
        # Every family but the last hands over when its estimates do not hold.
        res, held = _runs_of_family(scene, tol, run, name, keys, M, M0, n_axis0, size, runs, results,
                                    may_hand_over=name != families[-1][0], deadline=deadline)
        if held or _out_of_time(deadline):
            break
        log.info("numerics.tol = %g: the %s family's estimate is not to be trusted here; the accurate family next",
                 tol, name)
    timed_out = _out_of_time(deadline) and not (res.status == "finished" and runs[-1]["estimate"] <= tol)
    if timed_out:
        # The best finished run so far, the smallest estimate (the last, cut short, may have none).
        done = [i for i, r in enumerate(results) if r.status == "finished" and np.isfinite(runs[i]["estimate"])]
        if done:
            res = results[min(done, key=lambda i: runs[i]["estimate"])]
        res.time_limited = True
    last = next(r for r, x in zip(runs, results, strict=True) if x is res)
    met = res.status == "finished" and last["estimate"] <= tol
    res.tolerance = {"tol": tol, "met": bool(met), "runs": runs, "time_limited": bool(timed_out)}
    which = "the last" if last is runs[-1] else f"the result run {runs.index(last) + 1}"
    bound = "" if last["time_estimated"] else "at least "  # its spatial part alone, the time companion not run
    what = (f"numerics.tol = {tol:g}: {len(runs)} run(s), {which} in the {last['family']} family at "
            f"M = {last['M']}, n_axis = {last['n_axis']}, rtol = {last['rtol']:.3g}; estimated error "
            f"{bound}{last['estimate']:.3g}")
    if timed_out:
        what += f", above tol {tol:.3g}: time limit reached" if res.status == "finished" else ": time limit reached"
    if res.status == "finished":
        above = ", ABOVE the tolerance (not met in the runs allowed)"
        res.message = f"{res.message}; {what}" + ("" if met or timed_out else above)
    else:
        res.message = f"{res.message} ({what})"
    return res


def _out_of_time(deadline: float | None) -> bool:
    return deadline is not None and time.perf_counter() >= deadline


def _runs_of_family(scene, tol, run, name, keys, M, M0, n_axis0, size, runs, results, may_hand_over, deadline):
    """Up to :data:`MAX_RUNS` runs of one family from M, each planned from the last one's estimate (none after
    the `deadline`); appends ``{M, n_axis, rtol, estimate, seconds, family}`` of each to `runs`, and its result
    to `results`. Returns the last result and whether
    the family's estimates held: with `may_hand_over`, a run that failed or whose observed spatial order is
    below its nominal one (a shape it does not resolve) ends the family's runs, not holding."""
    family = {**family_of(scene, keys), "numerics.tol": 0.0, "numerics.tol_rel": 0.0, "numerics.estimate": "companions"}
    num = scene.with_values(family).compose()
    exponent = nominal_order(num) - 0.5
    step_exponent = (num.integrator.error_order or num.integrator.order) + 1
    rtol, M_pilot, full = PILOT_RTOL, M, False
    # Below the scene's M (the preset's pilot, pilot_M), the accurate family's runs go through the scene's M, and
    # rtol's cap is the scene's M's (no tighter than a pilot there would have had).
    rung = M0 if name == "accurate" and M < M0 else None
    for k in range(MAX_RUNS):
        n_axis = axis_edges(M, M0, n_axis0)
        # A run that may not be the last is not given its time companion where its spatial estimate alone is
        # above tol: it cannot be the result, and the companion costs twice the run (three-bumps' pilot at
        # M = 48: 4.5 s of its 7.8 s); the next rtol then follows the cap of plan.
        above = tol if k + 1 < MAX_RUNS and not full else None
        t0 = time.perf_counter()
        res = run(scene.with_values({**family, "shape.M": M, "numerics.n_axis": n_axis, "numerics.rtol": rtol,
                                     "numerics.atol": rtol / 100}), True, above)
        est = res.estimate
        skipped = est is not None and not est.time_run
        # Without its time part, the spatial part: a lower bound of the total, above tol.
        reached = float(est.space[-1] if skipped else est.total[-1]) if est is not None else math.nan
        runs.append({"M": int(M), "n_axis": int(n_axis), "rtol": float(rtol), "estimate": reached,
                     "seconds": time.perf_counter() - t0, "family": name, "time_estimated": not skipped})
        results.append(res)
        log.info("numerics.tol = %g, %s family, run %d: M = %d, n_axis = %d, rtol = %.3g: estimated error %s%.3g%s",
                 tol, name, k + 1, M, n_axis, rtol, "at least " if skipped else "", reached,
                 " (its spatial part; the time companion not run)" if skipped else "")
        ok = res.status == "finished" and np.isfinite(reached)
        if _out_of_time(deadline) or res.status == "stopped":  # the time limit, the callback or Ctrl-C: the end
            return res, True
        if may_hand_over and (not ok or est.order_observed < est.order_space - 0.5):
            return res, False
        finer = _finer(res, est, M, rtol) if k + 1 < MAX_RUNS else None
        if finer is not None:
            log.warning("numerics.tol = %g: the run at M = %d, rtol = %.3g: %s; again at M = %d, rtol = %.3g", tol, M,
                        rtol, finer[2], finer[0], finer[1])
            M, rtol = finer[:2]
            continue
        if not ok or reached <= tol:
            break
        # Up from a pilot below the scene's M (pilot_M), the scene's M first: the law fitted there is rough.
        p = plan(M, rtol, est, tol, unit=max(1, M0 // 2), exponent=exponent, M0=max(M_pilot, rung or 0),
                 step_exponent=step_exponent, size=size, M_at_most=rung if rung is not None and M < rung else None)
        if (p["M"], p["rtol"]) == (M, rtol):
            if not skipped:  # (the last run allowed is never skipped)
                break  # at the bounds: nothing more to refine
            full = True  # the result: the same run again, with its time companion
        M, rtol = SYMMETRIES[scene.shape["symmetry"]].admissible_M(p["M"]), p["rtol"]
    return res, True


def axis_edges(M: int, M0: int, n_axis0: int) -> int:
    """``n_axis`` of a run with M points: the scene's `n_axis0`, in proportion below the scene's `M0`.

    Not in proportion above it: the interior mesh is graded to the chords of Γ1 anyway, and
    more points on Γ1 buy more accuracy than more edges on the axis. Measured on three-bumps
    (the accurate family, rk23 at 1e−5, T = 0.18, from its reference): M = 96 with n_axis =
    10, 20, 40 is 1.0e−3, 8.4e−4, 5.5e−4 from it in 6.1, 7.4, 20.3 s; M = 192 with 20 and 40
    is 1.6e−4 in 16.5 s and 9.0e−5 in 34.9 s.
    """
    return max(2, min(n_axis0, round(n_axis0 * M / M0)))


def _finer(res, est, M: int, rtol: float):
    """(M, rtol, why) of the run to try instead of one that failed, or None.

    A run that failed on its way (a step that collapsed at a cusp forming, a grid-scale wave, a
    boundary crossing itself) may have been let there by its step: the same M with smaller steps.
    A finished run whose estimate a companion could not give: on M/2 points, those do not follow
    the shape (a notch closing to a slit), so twice the points (their M/2 companion is this run);
    on halved steps, smaller steps.
    """
    smaller = rtol / RETRY_FACTOR if rtol > RETRY_FACTOR * RTOL_MIN else None
    if res.status == "failed":
        return None if smaller is None else (M, smaller, f"failed ({res.message})")
    if res.status != "finished" or est is None or np.isfinite(est.total[-1]):
        return None
    if not np.isfinite(est.space[-1]) and 2 * M <= M_MAX:
        return 2 * M, rtol, "its M/2 companion failed"
    if est.time_run and not np.isfinite(est.time[-1]) and smaller is not None:
        return M, smaller, "its halved-step companion failed"
    return None  # its time companion not run (the spatial part alone above tol): planned as usual
