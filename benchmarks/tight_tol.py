"""``numerics.tol`` below the work–precision chart's reference: three-bumps against a graded one.

The chart's earlier three-bumps reference (uniform meshes, M = 192) was known to about
1.4e−4, so it could not judge tolerances of 1e−4 and below. The meshes graded by the
estimate reach smaller errors for less (the chart's front), so this reference is graded
too (and the chart's now is the same): the accurate
family of ``numerics.tol`` (``ngslimb.accuracy.tol.FAMILY``) with ``rk45`` at rtol 1e−7, at
M = 384 (the fine level) and 192 (the check level, whose distance to the fine level is the
fine level's uncertainty: an upper bound where the error falls as M^−q, q ≥ 1), both with
40 edges on Γ2, and the fine level with 20 (the axis' share).

Then, at t = 0.18: the ``numerics.tol`` runs of three-bumps at the tolerances asked for
(whole cost: every run and its companions), and hand-tuned runs of the same family on
graded meshes (rk23), each against the fine level (Hausdorff distance of the quintic
curves, ``ngslimb.verify.convergence.hausdorff``). Prints the reference levels, the hand-tuned
runs, and a table of the tol runs with the cheapest hand-tuned run at least as accurate.

Run::

    python benchmarks/tight_tol.py [--tols 1e-3 1e-4 1e-5]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse

import ngslimb as nl
from ngslimb.accuracy.tol import FAMILY
from ngslimb.verify.convergence import markdown_table
from ngslimb.verify.distance import hausdorff

T_END = 0.18
LEVELS = {"fine": (384, 40), "check": (192, 40), "axis": (384, 20)}
HAND = [(48, 1e-4), (96, 1e-4), (96, 1e-5), (144, 1e-5), (192, 1e-5), (192, 1e-6)]


def bumps(**values):
    """Three-bumps to T_END with `values` (dotted keys)."""
    return nl.scenes.load("three-bumps").with_values({"numerics.t_end": T_END, **values})


def family(M: int, n_axis: int, integrator: str, rtol: float):
    """The accurate family at M, n_axis, an adaptive pair at rtol (atol rtol/100)."""
    return bumps(**{**FAMILY, "shape.M": M, "numerics.n_axis": n_axis, "numerics.integrator": integrator,
                    "numerics.rtol": rtol, "numerics.atol": rtol / 100, "numerics.dt": 2e-3})


def finished(scene):
    """The result of one run (its ``wall_time`` the cost); a failed run is an error here."""
    res = nl.simulate(scene)
    if res.status != "finished":
        raise RuntimeError(f"{scene.name}: {res.message}")
    return res


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tols", type=float, nargs="+", default=[1e-3, 1e-4, 1e-5])
    args = ap.parse_args(argv)

    ref = {name: finished(family(M, n, "rk45", 1e-7)) for name, (M, n) in LEVELS.items()}
    P = ref["fine"].final_boundary
    unc = hausdorff(ref["check"].final_boundary, P)
    axis = hausdorff(ref["axis"].final_boundary, P)
    print("reference levels (accurate family, graded, rk45 1e-7):")
    for name, (M, n) in LEVELS.items():
        print(f"  {name}: M = {M}, n_axis = {n}: {ref[name].nsteps} steps, {ref[name].wall_time:.1f} s")
    print(f"  check to fine (the fine level's uncertainty): {unc:.2e}; n_axis 20 to 40 at M = 384: {axis:.2e}")

    hand = []
    for M, rtol in HAND:
        r = finished(family(M, 20, "rk23", rtol))
        hand.append({"M": M, "rtol": rtol, "wall": r.wall_time, "error": hausdorff(r.final_boundary, P)})
    print("\nhand-tuned, graded, rk23:\n")
    print(markdown_table(["M", "rtol", "wall (s)", "error"],
                         [[str(h["M"]), f"{h['rtol']:g}", f"{h['wall']:.1f}", f"{h['error']:.2e}"] for h in hand]))

    rows = []
    for tol in args.tols:
        r = finished(bumps(**{"numerics.tol": tol}))
        w = r.wall_time
        err = hausdorff(r.final_boundary, P)
        runs = "; ".join(f"{x['M']}, {x['rtol']:.2g}" for x in r.tolerance["runs"])
        best = min((h for h in hand if h["error"] <= err), key=lambda h: h["wall"], default=None)
        rows.append([f"{tol:g}", runs, f"{r.tolerance['runs'][-1]['estimate']:.2e}", f"{err:.2e}",
                     "yes" if err <= tol else "NO", f"{w:.1f}",
                     f"M = {best['M']}, rtol {best['rtol']:g}: {best['wall']:.1f} s, {best['error']:.2e}" if best
                     else "none as accurate", f"{w / best['wall']:.1f}×" if best else "–"])
    print(f"\nnumerics.tol on three-bumps, t = {T_END}, against the graded reference (uncertainty {unc:.1e}):\n")
    print(markdown_table(["tol", "runs: M, rtol", "estimate", "error", "met", "wall (s)",
                          "cheapest hand-tuned at least as accurate", "ratio"], rows))


if __name__ == "__main__":
    main()
