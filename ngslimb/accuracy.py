"""Accuracy on request: ``numerics.tol`` in, a setting chosen to meet it, with its error estimate.

With ``numerics.tol > 0`` (a length; or ``numerics.tol_rel``, relative to the bud's
size) ngslimb chooses the discretisation itself, in two runs:

1. **a pilot** at the scene's M and ``n_axis`` in the accurate family of the
   work–precision chart (Taylor–Hood P2 on a curved Γ1 fitted to the quintic spline,
   κ at quadrature points, points kept at equal arc length, the adaptive pair
   ``rk23`` at rtol = 1e−3), with the companion estimate of ``ngslimb.estimate``
   (its time and spatial errors);
2. **the run** with M (a multiple of the pilot's M/2; ``n_axis`` in proportion) and
   rtol scaled so that each part of the predicted error is half the tolerance: the spatial error as M^−q' and the time
   error as rtol^r, with exponents below the nominal ones to stay on the safe side
   (q' = 2.5 for the family's nominal 3; r = ½ when tightening, 1 when loosening:
   measured on the semicircle, ``rk23``'s error falls as rtol^0.5…0.8 per decade).

The run's ``estimate`` is the pilot's, carried to the run's M and rtol by the same
laws (``Estimate.notes`` say so); the pilot costs about 3.4 times a run at its M,
which is a quarter or less of the final run's cost where the tolerance is tight.
``numerics.verify = true`` estimates the final run again with its own companions.
The keys the family sets (element, order, curved, curvature, kappa_at, redistribute,
integrator, rtol, atol, shape.M, n_axis) are chosen under ``tol``: set ``tol = 0``
to choose them yourself.
"""

from __future__ import annotations

import logging
import math
import time

import numpy as np

from .errors import ParameterError

__all__ = ["FAMILY", "tolerance_of", "check", "plan", "run_to_tolerance"]

log = logging.getLogger(__name__)

#: The accurate family of the work–precision chart (its Pareto front for non-convex buds).
FAMILY = {"numerics.element": "taylor-hood", "numerics.order": 2, "numerics.curved": True,
          "numerics.curvature": "quintic", "numerics.kappa_at": "quadrature", "numerics.redistribute": "arclength",
          "numerics.integrator": "rk23"}
PILOT_RTOL = 1e-3
# Safe exponents of the error laws (module docstring).
SPACE_EXPONENT = 2.5
TIME_EXPONENT_TIGHTEN, TIME_EXPONENT_LOOSEN = 0.5, 1.0
# Bounds of the chosen settings: below 12 chords the companions have nothing to coarsen; rtol beyond.
M_MIN, M_MAX = 12, 4096
RTOL_MIN, RTOL_MAX = 1e-10, 1e-2


def tolerance_of(scene) -> float:
    """The absolute tolerance of a scene: ``numerics.tol``, or ``tol_rel`` × the bud's size (0: off).

    The size is the larger of Γ1(0)'s height (|y_M − y_0|) and width (max x).
    """
    n = scene.numerics
    tol, rel = n["tol"], n["tol_rel"]
    for key, v in (("tol", tol), ("tol_rel", rel)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
            raise ParameterError(f"numerics.{key} must be a number >= 0 (0: off), got {v!r}")
    if tol > 0 and rel > 0:
        raise ParameterError("numerics.tol and numerics.tol_rel are both set: give one of them")
    if rel > 0:
        P = scene.make_boundary().points
        return float(rel * max(np.ptp(P[:, 1]), P[:, 0].max()))
    return float(tol)


def check(scene) -> None:
    """ParameterError for a scene whose M cannot be chosen (a traced outline kept as it is)."""
    sh = scene.shape
    if "M" not in sh or (sh["kind"] == "points" and not sh.get("resample")):
        raise ParameterError("numerics.tol chooses M: it needs a shape whose M can be set (a parametric shape, "
                             "or a traced outline with shape.resample = true)")


def plan(pilot_M: int, pilot_rtol: float, est, tol: float) -> dict:
    """M, rtol and the predicted time and space errors of the run, from the pilot's estimate `est`."""
    half = 0.5 * tol
    space, tm = float(est.space[-1]), float(est.time[-1])
    M = pilot_M if not space > 0 else pilot_M * (space / half) ** (1.0 / SPACE_EXPONENT)
    # A multiple of M0/2: an outline made of pieces with M-proportional point counts (three-bumps' five
    # arcs: every multiple of 24) keeps a point where its pieces meet. Measured on three-bumps (TH2, rk23):
    # M = 96 is 8.7e-4 from the reference, M = 123 3.5e-3, M = 128 1.1e-3.
    unit = max(1, pilot_M // 2)
    M = int(min(max(unit * math.ceil(M / unit), M_MIN), M_MAX))
    if tm > 0:
        r = TIME_EXPONENT_TIGHTEN if tm > half else TIME_EXPONENT_LOOSEN
        rtol = pilot_rtol * (half / tm) ** (1.0 / r)
    else:
        rtol = RTOL_MAX
    rtol = float(min(max(rtol, RTOL_MIN), RTOL_MAX))
    r = TIME_EXPONENT_TIGHTEN if rtol < pilot_rtol else TIME_EXPONENT_LOOSEN
    return {"M": M, "rtol": rtol, "space": space * (pilot_M / M) ** SPACE_EXPONENT,
            "time": tm * (rtol / pilot_rtol) ** r}


class _Predicted:
    """The estimator of the chosen run: the pilot's estimate carried to its M and rtol (``plan``)."""

    active = True

    def __init__(self, p: dict, pilot, M0: int, pilot_s: float):
        self.p, self.pilot, self.M0, self.pilot_s = p, pilot, M0, pilot_s

    def estimate(self, scene, res, run):
        from .estimate import Estimate

        e, p = self.pilot.estimate, self.p
        return Estimate(t=res.t[-1:], steps=res.steps[-1:], time=np.array([p["time"]]), space=np.array([p["space"]]),
                        total=np.array([p["time"] + p["space"]]), order_space=SPACE_EXPONENT, cost_s=self.pilot_s,
                        notes=[f"predicted from a pilot run at M = {self.M0}, rtol = {PILOT_RTOL:g} (whose estimate "
                               f"was time {e.time[-1]:.3g}, space {e.space[-1]:.3g})", *e.notes])


def run_to_tolerance(scene, tol: float, run, *, verify: bool = False):
    """The pilot, the plan and the run (module docstring).

    Parameters
    ----------
    scene : Scene
    tol : float
        The absolute tolerance (:func:`tolerance_of`).
    run : callable ``run(scene, final, estimator=None) -> Result``
        Runs one scene (``final``: the chosen run, which gets the observers).
    verify : bool
        Estimate the chosen run with its own companions instead of the prediction.

    Returns
    -------
    Result
        The chosen run, its ``estimate`` the prediction (or its companions'), its
        message naming what was chosen and saying whether the tolerance is met.
    """
    check(scene)
    t0 = time.perf_counter()
    M0, n_axis0 = scene.make_boundary().M, scene.numerics["n_axis"]
    family = {**FAMILY, "numerics.tol": 0.0, "numerics.tol_rel": 0.0}
    pilot = run(scene.with_values({**family, "numerics.rtol": PILOT_RTOL, "numerics.atol": PILOT_RTOL / 100,
                                   "numerics.estimate": "companions"}), False)
    if pilot.estimate is None or not np.isfinite(pilot.estimate.total[-1]):
        pilot.message = f"numerics.tol = {tol:g}: the pilot run gave no estimate ({pilot.status}: {pilot.message})"
        return pilot
    p = plan(M0, PILOT_RTOL, pilot.estimate, tol)
    n_axis = max(2, round(n_axis0 * p["M"] / M0))
    chosen = {**family, "shape.M": p["M"], "numerics.n_axis": n_axis, "numerics.rtol": p["rtol"],
              "numerics.atol": p["rtol"] / 100, "numerics.estimate": "companions" if verify else "none"}
    pilot_s = time.perf_counter() - t0
    res = run(scene.with_values(chosen), True, None if verify else _Predicted(p, pilot, M0, pilot_s))
    reached = float(res.estimate.total[-1]) if res.estimate is not None else math.nan
    what = (f"numerics.tol = {tol:g}: M = {p['M']}, n_axis = {n_axis}, rtol = {p['rtol']:.3g} "
            f"(pilot {pilot_s:.3g} s); estimated error {reached:.3g}")
    if res.status == "finished":
        res.message = f"{res.message}; {what}" + ("" if reached <= tol else f", ABOVE the tolerance {tol:g}")
    else:
        res.message = f"{res.message} ({what})"
    log.info("%s", what)
    return res
