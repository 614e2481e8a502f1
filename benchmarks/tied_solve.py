"""Cost of a step on graded meshes, whose split chords tie the multiplier (``ngslimb.fem.tied``).

Three-bumps in the accurate family of ``numerics.tol`` (Taylor–Hood P2 on a curved Γ1,
quintic κ at quadrature points, points at equal arcs, one mesh per step moved for the
stages of ``rk23``, each mesh graded by the recovery estimate), to t = 0.18 at rtol = 1e−3
(atol 1e−5), for each M: every solve is the tied system Eᵀ K E, formed by the mesh's map,
and factorised by UMFPACK (refactorised in place for the stages on the same mesh) or by
SuperLU (from scratch each time; the SuperLU run replays the UMFPACK run's step times, so
both take the same steps). Prints ms per step by phase, the solve phase per solve, and the
two solvers' ratio.

Run::

    python benchmarks/tied_solve.py            # M = 48, 96
    python benchmarks/tied_solve.py --M 48
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import time

import numpy as np

import ngslimb as nl
from ngslimb.accuracy.tol import FAMILY
from ngslimb.stepping.integrator import replay

PHASES = ("meshing", "assembly", "solve", "sizing")


def measure(M: int, inverse: str, times=None) -> dict:
    """One run (on the step times `times`, if given); its steps, wall time, ms per step in all and by
    phase, the solve phase per solve, and the final boundary."""
    scene = nl.scenes.load("three-bumps").with_values(
        {**FAMILY, "shape.M": M, "numerics.t_end": 0.18, "numerics.rtol": 1e-3, "numerics.atol": 1e-5,
         "numerics.inverse": inverse})
    t0 = time.perf_counter()
    res = nl.simulate(scene, integrator=None if times is None else replay("rk23", times))
    wall = time.perf_counter() - t0
    row = {"M": M, "inverse": inverse, "status": res.status, "steps": res.nsteps, "wall_s": wall,
           "ms_per_step": 1e3 * wall / max(res.nsteps, 1), "triangles": res.diagnostics["triangles"][-1]}
    row.update({k: 1e3 * res.timings.get(k, 0.0) / max(res.nsteps, 1) for k in PHASES})
    row["solves"] = res.nsolves
    row["ms_per_solve"] = 1e3 * res.timings.get("solve", 0.0) / max(res.nsolves, 1)
    row["final"], row["t_all"] = res.final_boundary, res.t_all
    return row


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--M", type=int, nargs="+", default=[48, 96])
    args = ap.parse_args(argv)
    rows = []
    print("| M | solver | steps | solves | triangles | ms/step | " + " | ".join(PHASES) + " | solve per solve |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for M in args.M:
        first = measure(M, "umfpack")
        pair = [first, measure(M, "superlu", first["t_all"])]
        for r in pair:
            print(f"| {M} | {r['inverse']} | {r['steps']} | {r['solves']} | {r['triangles']:.0f} | "
                  f"{r['ms_per_step']:.0f} | " + " | ".join(f"{r[k]:.0f}" for k in PHASES)
                  + f" | {r['ms_per_solve']:.1f} |")
        apart = float(np.abs(pair[0]["final"] - pair[1]["final"]).max())
        print(f"|   | superlu / umfpack | | | | {pair[1]['ms_per_step'] / pair[0]['ms_per_step']:.2f} | | | "
              f"{pair[1]['solve'] / pair[0]['solve']:.2f} | | {pair[1]['ms_per_solve'] / pair[0]['ms_per_solve']:.2f} "
              f"(final points {apart:.1e} apart) |")
        rows += pair
    return rows


if __name__ == "__main__":
    main()
