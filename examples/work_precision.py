"""Work–precision: error against wall time for element × integrator × resolution.

Every point of the chart is one run of ``ngslimb.simulate``: a velocity/pressure
element (MINI, the paper's; Taylor–Hood P2/P1, "TH2", on a curved Γ1, SPEC §5), a
boundary representation (the paper's cubic spline with κ at the nodes, or the quintic
spline with κ at the quadrature points), a resolution (M chords of Γ1, n_axis edges on
Γ2, the mesh size follows), a time integrator with its Δt or tolerance (rtol, atol =
rtol / 10), and for some the points kept at equal arc length along Γ1
(``redistribute = "arclength"``, a tangential motion that leaves the curve alone).
Three cases:

(a) the expanding semicircle (SPEC §4.1) to t = 0.5, error = the end-point error
    |max(|y0|, |yM|) − R0 e^{St/2}| against the exact radius;
(b) the non-convex bud (SPEC §4.2) to T = 0.18, error = the Hausdorff distance
    between the final Γ1 and the reference Γ1, both taken as their quintic spline
    curves, about 6000 points each, from every point to the other polyline, both ways
    (the polyline is off the curve by O(spacing² κ), below 1e−6 here);
(c) a bud whose notch closes (``outlines/keyhole.csv``: two lobes overhanging a keyhole
    notch, the paper's physics of (b), M = 64 equal arcs of the outline) to T = 0.1,
    when the slit the mouth closes to by t = 0.03 has filled; error as in (b), against
    its own reference (the points following the bends, ``chord_turning = 1.5``, from
    M = 128 on graded meshes, rk45 at rtol 1e−7; the check level from M = 96, the time
    check that at rtol 1e−8). Equal arcs at a fixed M keep the slit open to the end.

The reference of (b): ``numerics.tol``'s accurate family (TH2 on a curved Γ1 fitted to
the quintic spline, κ at the quadrature points, equal-arc-length points, one mesh per
step graded by the estimate of the last solve), M = 384 and 40 edges on Γ2, DOPRI5
(rk45) at rtol = 1e−7, atol = 1e−9. Its uncertainty comes from two more runs: the
same at M = 192 (the check level, whose distance to the reference bounds the
reference's own error where that falls as M^−q, q ≥ 1) and the check level at
rtol = 1e−8 (its distance to the check level is the time error). Both check runs are
points of the chart too.

What to look at (measured, 2 cores): on (a) MINI is exact in space at every M, so
the fastest runs are the coarsest M with a high-order integrator (rk45, rtol 1e−7,
M = 16, moving mesh: 1.6e−9 in 0.11 s; the paper's setting 2.1e−3 in 3.7 s). On (b)
the paper's setting (MINI, polygon, points moved along the normal only) is 0.37 from
the reference, and refining it does not help (M = 96, 40 edges: 0.37): where the notch
closes the points crowd together and the run converges to a different shape with a
deep cusp. The same MINI run with equal-arc-length points is 0.038 from the
reference, MINI on the curved boundary 0.033 (M = 96) and 0.013 (M = 144); TH2
curved reaches 8.4e−4 at M = 96 in 6.8 s, 13 times faster than the paper's setting,
and with one Netgen mesh per step (``remesh = "per-step"``, the stages on the moved
mesh) each graded by the estimate of the last solve, 9.8e−4 in 2.4 s (M = 48, rk23 at
rtol 1e−3) down to 1.3e−5 in 46 s (M = 192, rtol 1e−6): those runs make the front
below 1e−2. The discontinuous-pressure elements (CR2, SV2: mass balanced per triangle)
are on the chart at the settings of TH2's best runs, to show what that balance costs.
Failed runs are listed and left off the chart.

Prints, per case, the runs, the Pareto front (the runs no other run beats in both
wall time and error) as markdown tables, "recommended settings" read off the front,
and the targets: the fastest semicircle run with error ≤ 1e−8 and the fastest bud run
with error ≤ 5e−3, each against the paper's setting (``*`` in the tables, a star in
the chart). Writes into ``--out`` (default ``out/work_precision``):
work_precision.png, work_precision.csv (one row per run), work_precision_pareto.csv
and reference_three_bumps.npz, reference_keyhole.npz (the reference levels;
``--reuse-reference`` reads them instead of recomputing, where they hold the same
definition).

The runs are one sweep per case (``ngslimb.sweep``): one after another in this process
by default, or with ``--workers N`` on N Dask processes (one run per core; the numbers
are the same bit for bit). Wall times are each run's own, on whatever else the machine
runs: compare the points of one invocation of this script, not across machines (with
two workers on two cores, each run shares the memory bus with the other).

Run::

    python examples/work_precision.py [--quick] [--out DIR] [--reuse-reference] [--workers N]

About 80 minutes in one process with ``--reuse-reference`` (measured: 4 744 s, of which
the keyhole's two ``numerics.tol`` runs took 43 minutes and three-bumps' five 11), and
the reference levels 8 more for (b) (212, 108, 168 s) and 20 for (c) (440, 293, 448 s);
``--quick`` (fewer settings, the semicircle to t = 0.1 and the buds to T = 0.001, for
the tests) about 20 s.
"""

import argparse
import dataclasses
import os
import time
from pathlib import Path
from types import SimpleNamespace

os.environ.setdefault("MPLBACKEND", "Agg")

import matplotlib.pyplot as plt
import numpy as np

import ngslimb as nl
from ngslimb.accuracy.tol import CONVEX_FAMILY, FAMILY
from ngslimb.output.tables import write_csv
from ngslimb.stepping.integrator import INTEGRATORS
from ngslimb.studies.grid import Grid
from ngslimb.studies.pointrun import final_boundary
from ngslimb.verify.convergence import markdown_table, pareto_front
from ngslimb.verify.distance import hausdorff
from ngslimb.verify.exact import semicircle_exact

# Parameters
SEMI_T, SEMI_T_QUICK = 0.5, 0.1
BUMPS_T, BUMPS_T_QUICK = 0.18, 0.001
KEY_T, KEY_T_QUICK = 0.1, 0.001
KEYHOLE = Path(__file__).resolve().parent / "outlines" / "keyhole.csv"
SEMI_TARGET, BUMPS_TARGET = 1e-8, 5e-3

CQ = {"curved": True, "curvature": "quintic", "kappa_at": "quadrature"}
TH2 = {"element": "taylor-hood", **CQ}
TH2_AL = {**TH2, "redistribute": "arclength"}
CR2 = {"element": "crouzeix-raviart"}  # discontinuous P1 pressure: local mass balance
SV2 = {"element": "scott-vogelius"}  # on the Alfeld split mesh: div v_h = Π S pointwise
MOVING = {"remesh": "when-needed"}
PER_STEP = {"remesh": "per-step"}  # one mesh per step, moved for the stages
SEMI = {"surface_tension": "semi-implicit"}  # Bänsch's; with forward Euler only
PAPER_SEMI = {"M": 32, "n_axis": 20, "integrator": "euler", "dt": 5e-3}
PAPER_BUMPS = {"M": 48, "n_axis": 20, "integrator": "euler", "dt": 1e-4}
PAPER_KEY = {"M": 64, "n_axis": 20, "integrator": "euler", "dt": 1e-4}
# Equal arcs, and points by curvature (more of them) while a bend is sharper than equal arcs resolve.
TH2_CT = {**TH2, "redistribute": "arclength", "chord_turning": 2.0}
GRADED = {"mesh_size": "estimate"}  # each mesh graded by a recovery estimate of the last solve (ngslimb.mesh.mesh_size)


# numerics.tol runs (ngslimb.accuracy.tol), from the scene's M and n_axis: a series of their own.
TOLS_SEMI, TOLS_SEMI_QUICK = [1e-2, 1e-3, 1e-4, 1e-5, 1e-6], [1e-4]
# Three-bumps' reference is known to about 6e-6: 1e-6 is beyond it.
TOLS_BUMPS, TOLS_BUMPS_QUICK = [1e-2, 3e-3, 1e-3, 1e-4, 1e-5], [1e-2]
# The keyhole under numerics.tol = 1e-2: its pilot's M/2 companion (32 points) crosses itself where the slit
# closes, so the next run has twice the points; at M = 128 and rtol 1e-3 the step collapses at t = 0.035, and at
# 1e-5 the closing slit's tip holds the step at its capillary limit: 22 min in the chart's run.
TOLS_KEY, TOLS_KEY_QUICK = [1e-2, 1e-3], [1e-2]


def _tol(base, tols):
    return [{**base, "tol": t} for t in tols]


def _default(base):
    """The default run (``numerics.preset = "default"``: the paper's scenes pin the paper's method)."""
    return [{**base, "preset": "default"}]


def _fixed(base, name, dts):
    return [{**base, "integrator": name, "dt": dt} for dt in dts]


def _adaptive(base, name, rtols, dt=None):
    return [{**base, "integrator": name, "rtol": r, **({"dt": dt} if dt else {})} for r in rtols]


def semicircle_settings(quick):
    """Runs of case (a); the first is the paper's setting."""
    m16, m32, m64 = ({"M": 16, "n_axis": 10}, {"M": 32, "n_axis": 20}, {"M": 64, "n_axis": 40})
    if quick:
        return ([PAPER_SEMI] + _tol(m32, TOLS_SEMI_QUICK) + _default(m32) + _fixed(m16, "euler", [1e-2])
                + _fixed(m16, "rk4", [0.1, 0.05])
                + _adaptive(m16, "rk45", [1e-7], 0.05) + _fixed({**m16, **TH2}, "rk4", [0.1])
                + _fixed({**m16, **MOVING}, "rk4", [0.1]) + _fixed({**m16, **CR2}, "rk4", [0.1]))
    return (
        [PAPER_SEMI]
        + _fixed(m32, "euler", [1e-2, 2.5e-3]) + _fixed(m32, "heun", [0.05, 0.025, 0.0125])
        + _fixed(m32, "ssprk3", [0.1, 0.05]) + _fixed(m32, "rk4", [0.1, 0.05, 0.025])
        + _adaptive(m32, "rk23", [1e-4, 1e-6, 1e-7], 0.05) + _adaptive(m32, "rk45", [1e-5, 1e-7, 1e-9], 0.05)
        + _fixed(m16, "euler", [5e-3]) + _fixed(m16, "rk4", [0.1, 0.05, 0.025])
        + _adaptive(m16, "rk45", [1e-5, 1e-7, 1e-9], 0.05)
        + _fixed(m64, "euler", [5e-3]) + _adaptive(m64, "rk45", [1e-7], 0.05)
        + _fixed({**m32, **TH2}, "euler", [5e-3]) + _fixed({**m32, **TH2}, "rk4", [0.05])
        + _adaptive({**m32, **TH2}, "rk45", [1e-7, 1e-9], 0.05)
        + _fixed({**m16, **TH2}, "rk4", [0.05]) + _adaptive({**m16, **TH2}, "rk45", [1e-7], 0.05)
        + _adaptive({**m64, **TH2}, "rk45", [1e-7], 0.05)
        # The moving mesh (remesh only when it degrades) against remeshing every step.
        + _fixed({**m32, **MOVING}, "euler", [5e-3]) + _adaptive({**m16, **MOVING}, "rk45", [1e-7, 1e-9], 0.05)
        # Semi-implicit surface tension: a step beyond the capillary limit.
        + _fixed({**m32, **SEMI}, "euler", [5e-3, 0.05])
        # The discontinuous-pressure elements (exact here too: the velocity is linear).
        + _adaptive({**m16, **CR2}, "rk45", [1e-7], 0.05) + _adaptive({**m16, **SV2}, "rk45", [1e-7], 0.05)
        # One mesh per step, moved for the stages.
        + _fixed({**m32, **PER_STEP}, "rk4", [0.05]) + _adaptive({**m16, **PER_STEP}, "rk45", [1e-7], 0.05)
        + _tol(m32, TOLS_SEMI) + _default(m32)
    )


def bumps_settings(quick):
    """Runs of case (b); the first is the paper's setting."""
    m48, m96 = {"M": 48, "n_axis": 20}, {"M": 96, "n_axis": 40}
    t96 = {"M": 96, "n_axis": 20, **TH2_AL}
    g48 = {**t96, **PER_STEP, **GRADED, "M": 48}
    if quick:
        return ([PAPER_BUMPS] + _tol(m48, TOLS_BUMPS_QUICK) + _default(m48) + _fixed(m48, "euler", [1e-3])
                + _adaptive(m48, "rk23", [1e-4], 1e-3)
                + _adaptive(t96, "rk23", [1e-4], 2e-3) + _adaptive({**t96, **CR2}, "rk23", [1e-4], 2e-3)
                + _adaptive(g48, "rk23", [1e-3], 2e-3))
    return (
        [PAPER_BUMPS]
        + _fixed(m48, "euler", [1e-3]) + _adaptive(m48, "rk23", [1e-4], 1e-3)
        + _adaptive(m96, "rk23", [1e-4], 1e-3)
        + _adaptive({**m96, "redistribute": "arclength"}, "rk23", [1e-4], 1e-3)
        + _adaptive({**m96, **CQ, "redistribute": "arclength"}, "rk23", [1e-4], 1e-3)
        + _fixed(t96, "euler", [2e-3]) + _fixed(t96, "heun", [5e-3]) + _fixed(t96, "rk4", [1e-2])
        + _adaptive(t96, "rk23", [1e-4, 1e-5], 2e-3) + _adaptive(t96, "rk45", [1e-5], 2e-3)
        + _fixed(t96, "ssprk3", [5e-3]) + _fixed(t96, "rk4", [5e-3])
        + _adaptive({**t96, "n_axis": 30}, "rk23", [1e-4], 2e-3) + _fixed({**t96, "n_axis": 30}, "heun", [5e-3])
        + _fixed({**t96, "M": 72}, "heun", [5e-3])
        + _adaptive({**t96, "M": 120, "n_axis": 24}, "rk23", [1e-4], 2e-3)
        + _fixed({**t96, "M": 144, "n_axis": 30}, "heun", [2.5e-3])
        + _adaptive({"M": 144, "n_axis": 60, **CQ, "redistribute": "arclength"}, "rk23", [1e-4], 1e-3)
        # The moving mesh (MINI on the polygon only) against remeshing every step.
        + _fixed({**m48, **MOVING}, "euler", [1e-4]) + _adaptive({**m48, **MOVING}, "rk23", [1e-4], 1e-3)
        + _adaptive({**m96, **MOVING, "redistribute": "arclength"}, "rk23", [1e-4], 1e-3)
        # Semi-implicit surface tension with Euler, beyond the explicit limit (about 5e-3 here).
        + _fixed({**m48, **SEMI}, "euler", [1e-3, 5e-3, 1e-2])
        + _fixed({**m96, **SEMI, "redistribute": "arclength"}, "euler", [2e-3, 5e-3])
        # The discontinuous-pressure elements in TH2's best setting.
        + _adaptive({**t96, **CR2}, "rk23", [1e-4], 2e-3) + _adaptive({**t96, **SV2}, "rk23", [1e-4], 2e-3)
        + _adaptive({**t96, **CR2, "M": 144, "n_axis": 30}, "rk23", [1e-4], 2e-3)
        # One mesh per step, moved for the stages, in TH2's best settings.
        + _adaptive({**t96, **PER_STEP}, "rk23", [1e-4, 1e-5], 2e-3) + _fixed({**t96, **PER_STEP}, "heun", [5e-3])
        + _fixed({**t96, **PER_STEP, "M": 144, "n_axis": 30}, "heun", [2.5e-3])
        # Those meshes graded by the estimate of the last solve (finer where the notch bends, chords split there).
        + _adaptive({**g48, "M": 24, "n_axis": 10}, "rk23", [1e-3, 1e-4], 2e-3)
        + _adaptive({**g48, "M": 32}, "rk23", [1e-3, 1e-4], 2e-3)
        + _adaptive(g48, "rk23", [1e-3, 1e-4, 1e-5], 2e-3) + _adaptive({**g48, "M": 72}, "rk23", [1e-4], 2e-3)
        + _adaptive({**g48, "M": 96}, "rk23", [1e-4, 1e-5], 2e-3) + _adaptive({**g48, "M": 144}, "rk23", [1e-5], 2e-3)
        + _adaptive({**g48, "M": 192}, "rk23", [1e-5, 1e-6], 2e-3)
        + _tol(m48, TOLS_BUMPS) + _default(m48)
    )


def _short(keys) -> dict:
    """Dotted numerics keys (``numerics.rtol``) as this script's settings name them (``rtol``)."""
    return {k.split(".", 1)[1]: v for k, v in keys.items()}


# Reference of case (b): the fine level and the check level (see the docstring), numerics.tol's accurate family
# on graded meshes (benchmarks/tight_tol.py's reference).
REFERENCE = {**_short(FAMILY), "M": 384, "n_axis": 40, "integrator": "rk45", "rtol": 1e-7, "atol": 1e-9, "dt": 2e-3}
REFERENCE_CHECK = {**REFERENCE, "M": 192}
REFERENCE_QUICK = {**REFERENCE, "M": 96, "n_axis": 20}
REFERENCE_CHECK_QUICK = {**REFERENCE_QUICK, "M": 72}


def keyhole_settings(quick):
    """Runs of case (c); the first is the paper's setting."""
    t64 = {"M": 64, "n_axis": 20, **TH2_AL, **PER_STEP}
    c32, c48, c64 = ({"M": M, "n_axis": 20, **TH2_CT, **PER_STEP} for M in (32, 48, 64))
    if quick:
        return ([PAPER_KEY] + _tol({"M": 64, "n_axis": 20}, TOLS_KEY_QUICK) + _adaptive(t64, "rk23", [1e-4], 1e-3)
                + _adaptive(c32, "rk23", [1e-4], 1e-3))
    return (
        [PAPER_KEY]
        # The accurate setting of (b), equal arcs at a fixed M: the slit the notch closes to keeps a few points.
        + _adaptive({**t64, "M": 48}, "rk23", [1e-4], 1e-3) + _adaptive(t64, "rk23", [1e-4, 1e-5], 1e-3)
        + _adaptive({**t64, "M": 96, "n_axis": 30}, "rk23", [1e-5], 1e-3)
        # The points following the bends (numerics.chord_turning), from equal arcs or from curvature spacing.
        + _adaptive(c32, "rk23", [1e-4], 1e-3) + _adaptive(c48, "rk23", [1e-3, 1e-4, 1e-5], 1e-3)
        + _adaptive(c64, "rk23", [1e-4, 1e-5], 1e-3) + _adaptive({**c48, "chord_turning": 1.5}, "rk23", [1e-5], 1e-3)
        + _adaptive({**c48, "element": "mini", "curved": False}, "rk23", [1e-4], 1e-3)
        # Graded by the estimate of the last solve.
        + _adaptive({**c48, **GRADED}, "rk23", [1e-4], 1e-3) + _adaptive({**c64, **GRADED}, "rk23", [1e-5, 1e-6], 1e-3)
        + _adaptive({**c64, **GRADED, "M": 96, "n_axis": 30}, "rk23", [1e-5], 1e-3)
        + _tol({"M": 64, "n_axis": 20}, TOLS_KEY) + _default({"M": 64, "n_axis": 20})
    )


# Reference of case (c): the points following the bends from 128 (factor 1.5), on graded meshes.
KEY_REFERENCE = {"M": 128, "n_axis": 30, **TH2_CT, "chord_turning": 1.5, **PER_STEP, **GRADED, "integrator": "rk45",
                 "rtol": 1e-7, "atol": 1e-9, "dt": 1e-3}
KEY_REFERENCE_CHECK = {**KEY_REFERENCE, "M": 96}
KEY_REFERENCE_QUICK = {**KEY_REFERENCE, "M": 48, "n_axis": 20, "rtol": 1e-7}
KEY_REFERENCE_CHECK_QUICK = {**KEY_REFERENCE_QUICK, "M": 32}


def semicircle_error(scene):
    """The error of case (a) at the scene's t_end: |max(|y0|, |yM|) − R0 e^{St/2}| of a final boundary."""
    R_T = float(semicircle_exact(scene.numerics["t_end"], scene.shape["R0"], scene.physics["S"])["R"])
    return lambda b: float(abs(max(abs(b[0, 1]), abs(b[-1, 1])) - R_T))


def keyhole_scene(bumps, T):
    """Case (c): the keyhole outline with the physics of `bumps` (three-bumps), M = 64 equal arcs, to T."""
    return dataclasses.replace(bumps.with_values({"shape.kind": "points", "shape.file": str(KEYHOLE), "shape.M": 64,
                                                  "shape.resample": True, "numerics.t_end": T}), name="keyhole")


def describe(s) -> str:
    """Short name of a setting: element and geometry, resolution, integrator (or the tolerance asked for)."""
    if s.get("preset") == "default":
        return f"the default (numerics.tol_rel = 1e-3, from M={s['M']} n_axis={s['n_axis']})"
    if "tol" in s:
        return f"numerics.tol = {s['tol']:g} (from M={s['M']} n_axis={s['n_axis']})"
    short = {"mini": "MINI", "taylor-hood": "TH", "crouzeix-raviart": "CR", "scott-vogelius": "SV"}
    name = s.get("element", "mini")
    el = "MINI" if name == "mini" else f"{short[name]}{s.get('order') or 2}"
    geo = "curved" if s.get("curved") else "polygon"
    rep = "quintic/quad" if s.get("curvature") == "quintic" else "spline/nodes"
    al = {"none": "", "arclength": " arclength", "curvature": " curvature"}[s.get("redistribute", "none")]
    al += f" turning {s['chord_turning']:g}" if s.get("chord_turning") else ""
    al += " moving-mesh" if s.get("remesh") == "when-needed" else ""
    al += " per-step-mesh" if s.get("remesh") == "per-step" else ""
    al += " semi-implicit" if s.get("surface_tension") == "semi-implicit" else ""
    al += " graded" if s.get("mesh_size") == "estimate" else ""
    step = f"dt={s['dt']:g}" if "rtol" not in s else f"rtol={s['rtol']:g}"
    return f"{el} {geo} {rep}{al}, M={s['M']} n_axis={s['n_axis']}, {s['integrator']} {step}"


def point(scene, s) -> dict:
    """The sweep point of setting `s`: its keys by section (atol = rtol / 10 for the adaptive pairs, unless
    given)."""
    kw = dict(s)
    if "rtol" in kw:
        kw.setdefault("atol", kw["rtol"] / 10)
    return scene.dotted(**kw)


def run_all(scene, settings, workers):
    """Every setting run once (ngslimb.sweep: one after another, or on `workers` Dask processes): the rows,
    each with its final boundary."""
    res = nl.sweep(scene, Grid(table=[point(scene, s) for s in settings]), workers=workers,
                   collect=final_boundary, progress=False)
    return res.rows


def _levels(fine, check) -> dict:
    """Reference levels: "fine" (the reference), "check" (coarser in space, the same time control) and "time"
    (the check level at a tenth of its rtol and atol; a fixed step would have to follow the stability limit
    of the shortest chords all the way)."""
    return {"fine": fine, "check": check, "time": {**check, "rtol": check["rtol"] / 10, "atol": check["atol"] / 10}}


def reference_levels(quick):
    """The reference levels of case (b) (:func:`_levels`)."""
    return _levels(*((REFERENCE_QUICK, REFERENCE_CHECK_QUICK) if quick else (REFERENCE, REFERENCE_CHECK)))


def keyhole_reference_levels(quick):
    """The reference levels of case (c) (:func:`_levels`)."""
    return _levels(*((KEY_REFERENCE_QUICK, KEY_REFERENCE_CHECK_QUICK) if quick
                     else (KEY_REFERENCE, KEY_REFERENCE_CHECK)))


def _reference(scene, levels, out, reuse, workers=0, label="three_bumps"):
    """Run (or with `reuse`, read back) the reference levels: {name: (points or None, run stats)}."""
    key = repr((scene.numerics["t_end"], [sorted(s.items()) for s in levels.values()]))
    path = out / f"reference_{label}.npz"
    stats = ("nsteps", "nsolves", "wall_time", "status", "message")
    if reuse and path.exists():
        z = np.load(path, allow_pickle=False)
        if str(z["key"]) == key:
            print(f"  reusing {path}")
            return {name: (z[f"{name}_points"] if str(z[f"{name}_status"]) == "finished" else None,
                           SimpleNamespace(**{k: z[f"{name}_{k}"].item() for k in stats}))
                    for name in levels}
    got, save = {}, {"key": key}
    names = ("fine", "check", "time")  # the longest first: on several workers it ends last anyway
    for name, r in zip(names, run_all(scene, [levels[n] for n in names], workers), strict=True):
        ok = r["status"] == "finished"
        if not ok and name != "time":
            raise RuntimeError(f"reference level {describe(levels[name])} failed: {r['message']}")
        st = SimpleNamespace(nsteps=r.get("steps", 0), nsolves=r.get("solves", 0), wall_time=r.get("wall_time_s", 0.0),
                             status=r["status"], message=r["message"])
        got[name] = (r["final_boundary"] if ok else None, st)
        save[f"{name}_points"] = r.get("final_boundary", np.zeros((0, 2)))
        save.update({f"{name}_{k}": getattr(st, k) for k in stats})
    np.savez(path, **save)
    return got


def _row(case, s, res, err, paper=False, estimate=np.nan, family="", tol=np.nan):
    default = s.get("preset") == "default"
    if "tol" in s or default:  # the numerics.tol run's last family (ngslimb.accuracy.tol), without the prefix
        keys = CONVEX_FAMILY if family == "convex" else FAMILY
        s = {"tol": tol, **s, **_short(keys), "rtol": np.nan}
    return {
        "case": case, "setting": describe(s), "paper": paper,
        "element": s.get("element", "mini"), "order": s.get("order") or (2 if s.get("element") == "taylor-hood" else 1),
        "curved": bool(s.get("curved", False)), "curvature": s.get("curvature", "spline"),
        "kappa_at": s.get("kappa_at", "nodes"), "redistribute": s.get("redistribute", "none"),
        "mesh_size": s.get("mesh_size", "uniform"),
        "M": s["M"], "n_axis": s["n_axis"], "integrator": s["integrator"],
        "dt": s.get("dt", np.nan) if "rtol" not in s else np.nan, "rtol": s.get("rtol", np.nan),
        "nsteps": res.nsteps, "nsolves": res.nsolves, "wall_s": res.wall_time, "status": res.status,
        "error": err, "message": "" if res.status == "finished" else res.message,
        "tol": s.get("tol", np.nan), "estimate": estimate, "default": default,
    }


def _stats(r) -> SimpleNamespace:
    """A sweep row as the few run numbers _row reads."""
    return SimpleNamespace(nsteps=r.get("steps", 0), nsolves=r.get("solves", 0), wall_time=r.get("wall_time_s", np.nan),
                           status=r["status"], message=r["message"])


def _sweep(case, scene, settings, error, workers=0):
    rows = []
    for k, (s, r) in enumerate(zip(settings, run_all(scene, settings, workers), strict=True)):
        ok = r["status"] == "finished"
        err = error(r["final_boundary"]) if ok else np.nan
        st = _stats(r)
        rows.append(_row(case, s, st, err, paper=k == 0, estimate=r.get("error_estimate", np.nan),
                         family=r.get("tol_family", ""), tol=r.get("tol_value", np.nan)))
        flag = "" if ok else f"  [{r['status']}: {r['message']}]"
        print(f"  {case}: {describe(s):<70s} {st.wall_time:7.2f} s  error {err:.2e}{flag}", flush=True)
    return rows


def _mark_front(rows):
    """The Pareto front of the hand-tuned settings (the numerics.tol runs are a series of their own)."""
    ok = [r for r in rows if r["status"] == "finished" and np.isfinite(r["error"]) and not np.isfinite(r["tol"])]
    for r in rows:
        r["pareto"] = False
    idx = pareto_front([r["wall_s"] for r in ok], [r["error"] for r in ok])
    front = [ok[i] for i in idx]
    for r in front:
        r["pareto"] = True
    return front


def _setting(r):
    return f"{'`*` ' if r['paper'] else ''}{r['setting']}"


def _print_rows(title, rows):
    print(f"\n### {title}\n")
    cells = [[_setting(r), str(r["nsteps"]), str(r["nsolves"]), f"{r['wall_s']:.2f}",
              f"{r['error']:.2e}" if np.isfinite(r["error"]) else r["status"], "yes" if r.get("pareto") else ""]
             for r in sorted(rows, key=lambda r: (np.isnan(r["error"]), r["wall_s"]))]
    print(markdown_table(["setting", "steps", "solves", "wall (s)", "error", "front"], cells))


def _print_front(title, front, paper):
    print(f"\n### Pareto front: {title}\n")
    cells = [[_setting(r), f"{r['wall_s']:.2f}", f"{r['error']:.2e}", f"{paper['wall_s'] / r['wall_s']:.1f}×",
              f"{r['error'] / paper['error']:.1e}"] for r in front]
    print(markdown_table(["setting", "wall (s)", "error", "speed-up vs paper", "error vs paper"], cells))


def fastest_below(rows, target):
    """The finished hand-tuned run with error ≤ target and the least wall time, or None."""
    ok = [r for r in rows if r["status"] == "finished" and np.isfinite(r["error"]) and r["error"] <= target
          and not np.isfinite(r["tol"])]
    return min(ok, key=lambda r: r["wall_s"]) if ok else None


def tol_table(rows) -> list:
    """The numerics.tol runs against the hand-tuned ones: tol, achieved error, its estimate, wall time, and the
    cheapest hand-tuned run with an error at most the achieved one."""
    out = []
    for r in rows:
        if not np.isfinite(r["tol"]):
            continue
        best = fastest_below(rows, r["error"]) if np.isfinite(r["error"]) else None
        out.append({"tol": r["tol"], "default": r["default"], "error": r["error"], "estimate": r["estimate"],
                    "wall_s": r["wall_s"],
                    "met": bool(r["error"] <= r["tol"]), "best": best,
                    "ratio": r["wall_s"] / best["wall_s"] if best else np.nan})
    return out


def _print_tol(title, table):
    print(f"\n### numerics.tol: {title}\n")
    cells = [[f"{t['tol']:.2g}" + (" (the default)" if t["default"] else ""), f"{t['error']:.2e}",
              f"{t['estimate']:.2e}", "yes" if t["met"] else "NO",
              f"{t['wall_s']:.2f}", t["best"]["setting"] if t["best"] else "none as accurate",
              f"{t['best']['wall_s']:.2f}" if t["best"] else "", f"{t['ratio']:.1f}×" if t["best"] else ""]
             for t in table]
    print(markdown_table(["tol", "error", "estimate", "met", "wall (s)", "cheapest hand-tuned of that error",
                          "its wall (s)", "tol / it"], cells))


def recommendations(front, paper, thresholds, floor=0.0):
    """Sentences: for each error level above `floor` (what the error measure resolves), the fastest
    front setting that reaches it; each setting named once, with the tightest level it meets."""
    best = {}
    for tol in sorted((t for t in thresholds if t >= floor), reverse=True):
        r = fastest_below(front, tol)
        if r is not None and r is not paper:
            best[id(r)] = (tol, r)
    return [f"error ≤ {tol:.2g}: {r['setting']} ({r['wall_s']:.2f} s, {paper['wall_s'] / r['wall_s']:.1f}× faster "
            f"than the paper setting, error {r['error']:.1e})" for tol, r in best.values()]


def plot(cases, path):
    """Error against wall time, one panel per case: the front as a staircase (the least error
    reachable within a wall time), the paper's setting as a star; one legend for both panels."""
    from matplotlib.ticker import FuncFormatter

    markers = {("mini", False): "o", ("mini", True): "D", ("taylor-hood", False): "v", ("taylor-hood", True): "s",
               ("crouzeix-raviart", False): "^", ("crouzeix-raviart", True): "P",
               ("scott-vogelius", False): "<", ("scott-vogelius", True): "X"}
    names = {"mini": "MINI", "taylor-hood": "TH2", "crouzeix-raviart": "CR2", "scott-vogelius": "SV2"}
    shown = {(r["element"], r["curved"]) for _, rows, _, _ in cases for r in rows}
    integrators = list(INTEGRATORS)
    colors = dict(zip(integrators, plt.cm.tab10.colors, strict=False))
    fig, axes = plt.subplots(1, len(cases), figsize=(6 * len(cases), 5), squeeze=False)
    for ax, (title, rows, front, floor) in zip(axes[0], cases, strict=False):
        # The tol runs that end on the same setting (the same error) are labelled once, with their range of tol.
        same = {}
        for r in rows:
            if r["status"] == "finished" and np.isfinite(r["error"]) and r["default"]:
                ax.loglog(r["wall_s"], max(r["error"], 1e-16), "P", color="crimson", mec="k", ms=13, zorder=7)
                ax.annotate("default", (r["wall_s"], r["error"]), textcoords="offset points", xytext=(6, -10),
                            fontsize=7, color="crimson")
            elif r["status"] == "finished" and np.isfinite(r["error"]) and np.isfinite(r["tol"]):
                ax.loglog(r["wall_s"], max(r["error"], 1e-16), "X", color="k", ms=10, zorder=6)
                same.setdefault(f"{r['error']:.3e}", []).append(r)
        for group in same.values():
            tols = sorted(g["tol"] for g in group)
            label = f"tol {tols[0]:g}" + (f"…{tols[-1]:g}" if len(tols) > 1 else "")
            at = min(group, key=lambda g: g["wall_s"])
            ax.annotate(label, (at["wall_s"], at["error"]), textcoords="offset points", xytext=(6, 2), fontsize=7)
        for r in rows:
            if r["status"] == "finished" and np.isfinite(r["error"]) and not np.isfinite(r["tol"]):
                ax.loglog(r["wall_s"], max(r["error"], 1e-16), markers[(r["element"], r["curved"])], ms=7,
                          color=colors.get(r["integrator"], "k"), mfc="none" if r["redistribute"] == "none" else None,
                          mec="k" if r.get("mesh_size") == "estimate" else None,
                          mew=1.8 if r.get("mesh_size") == "estimate" else None)
        ax.loglog([r["wall_s"] for r in front], [max(r["error"], 1e-16) for r in front], "k-", lw=0.8, zorder=0,
                  drawstyle="steps-post")
        paper = next(r for r in rows if r["paper"])
        if np.isfinite(paper["error"]):
            ax.loglog(paper["wall_s"], paper["error"], "*", color="gold", mec="k", ms=18, zorder=5)
            ax.annotate("paper", (paper["wall_s"], paper["error"]), textcoords="offset points", xytext=(0, -16),
                        ha="center", fontsize=8)
        if floor:
            ax.axhline(floor, color="grey", ls=":", lw=1)
        ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        ax.xaxis.set_minor_formatter(FuncFormatter(lambda v, _: f"{v:g}" if f"{v:.0e}"[0] in "25" else ""))
        ax.set_xlabel("wall time (s)")
        ax.set_ylabel("error")
        ax.set_title(title, fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
    # Integrators by colour, element and geometry by marker; filled: points kept at equal arc length.
    h = [plt.Line2D([], [], ls="", marker="o", color=colors[n], label=n) for n in integrators]
    h += [plt.Line2D([], [], ls="", marker=m, color="k", mfc="none", label=f"{names[e]} {'curved' if c else 'polygon'}")
          for (e, c), m in markers.items() if (e, c) in shown]
    h += [plt.Line2D([], [], ls="", marker="o", color="k", label="filled: points re-placed (arc length, curvature)"),
          plt.Line2D([], [], ls="", marker="o", color="w", mec="k", mew=1.8, label="black edge: graded mesh"),
          plt.Line2D([], [], color="k", lw=0.8, label="Pareto front"),
          plt.Line2D([], [], ls="", marker="*", color="gold", mec="k", ms=12, label="paper's setting"),
          plt.Line2D([], [], ls="", marker="X", color="k", ms=9, label="numerics.tol (its whole cost)"),
          plt.Line2D([], [], ls="", marker="P", color="crimson", mec="k", ms=10,
                     label="the default: tol_rel = 1e-3 (its whole cost)"),
          plt.Line2D([], [], color="grey", ls=":", label="reference uncertainty")]
    fig.legend(handles=h, fontsize=8, loc="center left", bbox_to_anchor=(1.0, 0.5))
    fig.tight_layout()
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)


FIELDS = ["case", "setting", "paper", "pareto", "element", "order", "curved", "curvature", "kappa_at", "redistribute",
          "mesh_size", "M", "n_axis", "integrator", "dt", "rtol", "nsteps", "nsolves", "wall_s", "status", "error",
          "message", "tol", "estimate", "default"]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true",
                    help="fewer settings, the semicircle to t = 0.1, the bud to T = 0.001 (for the tests)")
    ap.add_argument("--out", default="out/work_precision")
    ap.add_argument("--workers", type=int, default=0,
                    help="run the settings on N Dask worker processes (ngslimb.sweep; default 0: one after another)")
    ap.add_argument("--reuse-reference", action="store_true",
                    help="read the bud's reference from OUT/reference_three_bumps.npz if it has the same definition")
    args = ap.parse_args(argv)
    quick = args.quick
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    wall0 = time.perf_counter()

    # (a) The semicircle against its exact radius
    T_a = SEMI_T_QUICK if quick else SEMI_T
    semi = nl.scenes.load("semicircle").replace(t_end=T_a)
    semi_error = semicircle_error(semi)
    print(f"(a) semicircle to t = {T_a}")
    rows_a = _sweep("semicircle", semi, semicircle_settings(quick), semi_error, args.workers)

    # (b) The non-convex bud against the reference
    T_b = BUMPS_T_QUICK if quick else BUMPS_T
    bumps = nl.scenes.load("three-bumps").replace(t_end=T_b)
    print(f"(b) three-bumps to T = {T_b}: reference levels")
    levels = reference_levels(quick)
    ref = _reference(bumps, levels, out, args.reuse_reference, args.workers)
    P_ref = ref["fine"][0]
    uncertainty = hausdorff(ref["check"][0], P_ref)
    # If the levels converge like h² (the quintic curve through the initial points does), the fine
    # level's own error is about H / (r² − 1), r the ratio of the two M.
    richardson = uncertainty / ((levels["fine"]["M"] / levels["check"]["M"]) ** 2 - 1)
    time_error = hausdorff(ref["time"][0], ref["check"][0]) if ref["time"][0] is not None else np.nan
    ref_unc = float(np.nanmax([uncertainty, richardson, time_error]))
    for name, label in (("fine", "reference"), ("check", "check"), ("time", "time check")):
        st = ref[name][1]
        print(f"  {label:<10s} {describe(levels[name])}: {st.status}, {st.nsolves} solves, {st.wall_time:.1f} s")
    print(f"  check level to the reference: {uncertainty:.2e}; the reference's own error if O(h²): "
          f"{richardson:.1e}; time check to check level (the time error): {time_error:.1e}")

    rows_b = _sweep("three-bumps", bumps, bumps_settings(quick), lambda b: hausdorff(b, P_ref), args.workers)
    # The check levels are settings like the others.
    rows_b.append(_row("three-bumps", levels["check"], ref["check"][1], uncertainty))
    rows_b.append(_row("three-bumps", levels["time"], ref["time"][1],
                       hausdorff(ref["time"][0], P_ref) if ref["time"][0] is not None else np.nan))

    # (c) A bud whose notch closes, against its reference
    T_c = KEY_T_QUICK if quick else KEY_T
    key = keyhole_scene(bumps, T_c)
    print(f"(c) keyhole to T = {T_c}: reference levels")
    levels_c = keyhole_reference_levels(quick)
    ref_c = _reference(key, levels_c, out, args.reuse_reference, args.workers, label="keyhole")
    P_ref_c = ref_c["fine"][0]
    check_c = hausdorff(ref_c["check"][0], P_ref_c)
    time_c = hausdorff(ref_c["time"][0], ref_c["check"][0]) if ref_c["time"][0] is not None else np.nan
    ref_unc_c = float(np.nanmax([check_c, time_c]))
    for name, label in (("fine", "reference"), ("check", "check"), ("time", "time check")):
        st = ref_c[name][1]
        print(f"  {label:<10s} {describe(levels_c[name])}: {st.status}, {st.nsolves} solves, {st.wall_time:.1f} s")
    print(f"  check level to the reference: {check_c:.2e}; time check to check level: {time_c:.1e}")
    rows_c = _sweep("keyhole", key, keyhole_settings(quick), lambda b: hausdorff(b, P_ref_c), args.workers)
    rows_c.append(_row("keyhole", levels_c["check"], ref_c["check"][1], check_c))
    rows_c.append(_row("keyhole", levels_c["time"], ref_c["time"][1],
                       hausdorff(ref_c["time"][0], P_ref_c) if ref_c["time"][0] is not None else np.nan))

    # Report
    front_a, front_b, front_c = _mark_front(rows_a), _mark_front(rows_b), _mark_front(rows_c)
    paper_a, paper_b, paper_c = rows_a[0], rows_b[0], rows_c[0]
    _print_rows(f"(a) semicircle, t = {T_a}: end-point error against R0 e^(St/2)", rows_a)
    _print_front("semicircle", front_a, paper_a)
    _print_rows(f"(b) three-bumps, T = {T_b}: Hausdorff distance to the reference "
                f"(uncertainty {ref_unc:.1e})", rows_b)
    _print_front("three-bumps", front_b, paper_b)
    _print_rows(f"(c) keyhole, T = {T_c}: Hausdorff distance to the reference (uncertainty {ref_unc_c:.1e})", rows_c)
    _print_front("keyhole", front_c, paper_c)

    print("\n### Targets\n")
    targets = {}
    for case, rows, paper, tol in (("semicircle", rows_a, paper_a, SEMI_TARGET),
                                   ("three-bumps", rows_b, paper_b, BUMPS_TARGET)):
        best = fastest_below(rows, tol)
        targets[case] = {"paper": paper, "best": best, "target": tol}
        line = f"- {case}: paper setting ({paper['setting']}) {paper['wall_s']:.2f} s, error {paper['error']:.2e}; "
        if best is None:
            line += f"no run reached error ≤ {tol:g}"
        else:
            line += (f"fastest with error ≤ {tol:g}: {best['setting']}, {best['wall_s']:.2f} s "
                     f"({paper['wall_s'] / best['wall_s']:.1f}× faster), error {best['error']:.2e}")
        print(line)

    tols = {"semicircle": tol_table(rows_a), "three-bumps": tol_table(rows_b), "keyhole": tol_table(rows_c)}
    for case, table in tols.items():
        _print_tol(case, table)

    print("\n### Recommended settings (read off the fronts)\n")
    rec_a = recommendations(front_a, paper_a, (1e-3, 1e-6, 1e-8, 1e-10))
    rec_b = recommendations(front_b, paper_b, (1e-1, 1e-2, 5e-3, 1e-3, 2.5e-4, 2.5e-5), floor=ref_unc)
    print("Semicircle-like buds (the exact velocity lies in every space): " + "; ".join(rec_a) + ".")
    print("Non-convex buds: " + "; ".join(rec_b) + f". Errors below about {ref_unc:.1e} "
          "are within the reference's uncertainty.")
    failed = [r for r in rows_a + rows_b + rows_c if r["status"] != "finished"]
    if failed:
        print(f"Not on the chart, {len(failed)} run(s) that did not finish: "
              + "; ".join(f"{r['setting']} ({r['message'].split(' (')[0]})" for r in failed))

    # Files
    plot([(f"(a) semicircle, t = {T_a}: end-point error", rows_a, front_a, None),
          (f"(b) three-bumps, T = {T_b}: Hausdorff distance to reference", rows_b, front_b, ref_unc),
          (f"(c) keyhole (a closing notch), T = {T_c}: Hausdorff distance to reference", rows_c, front_c, ref_unc_c)],
         out / "work_precision.png")
    write_csv(out / "work_precision.csv", rows_a + rows_b + rows_c, FIELDS)
    write_csv(out / "work_precision_pareto.csv", front_a + front_b + front_c, FIELDS)
    wall = time.perf_counter() - wall0
    print(f"\nwrote {out}/work_precision.png, work_precision.csv, work_precision_pareto.csv; {wall:.0f} s in all")
    return {"semicircle": rows_a, "three-bumps": rows_b, "keyhole": rows_c,
            "fronts": {"semicircle": front_a, "three-bumps": front_b, "keyhole": front_c},
            "targets": targets, "tol": tols,
            "reference": {"uncertainty": ref_unc, "check_distance": uncertainty, "richardson": richardson,
                          "time_error": time_error,
                          **{name: describe(st) for name, st in levels.items()},
                          "wall_time": {name: r[1].wall_time for name, r in ref.items()}},
            "keyhole_reference": {"uncertainty": ref_unc_c, "check_distance": check_c, "time_error": time_c,
                                  "wall_time": {name: r[1].wall_time for name, r in ref_c.items()}},
            "wall_time": wall}


if __name__ == "__main__":
    main()
