"""Cost of one 3D growth step against the number of unknowns, split into its phases.

One step of a 3D run (``ngslimb.simulation.surface_run``) is one volume mesh of the
skin (``ngslimb.mesh.volume``: the wall disc, Netgen's GenerateVolumeMesh), the spaces
and forms, the assembly, UMFPACK's factorisation and solve (``ngslimb.fem.stokes3d``),
and the vertices' move with the tangential relaxation. For MINI and Taylor–Hood P2/P1 on
the hemisphere at several refinement levels (T = 4 level² skin triangles), uniform growth
(S = 2, γ = μ = 1, the free surface), a few Euler steps are timed; each case runs in its
own process so that its peak resident memory is its own. The exponent α of
time ∝ unknowns^α is fitted over the levels.

Run::

    python benchmarks/cost_3d.py                    # levels 6, 8, 12, 16 for both elements
    python benchmarks/cost_3d.py --quick            # levels 4, 6
    python benchmarks/cost_3d.py --largest 24       # also one MINI step at level 24

Prints markdown tables.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import json
import resource
import subprocess
import sys
import time

import numpy as np

PHASES = ("wall", "meshing", "spaces", "assembly", "solve", "motion")


def one(element: str, level: int, steps: int) -> dict:
    """The per-step cost of `steps` Euler steps at `level` (run in this process)."""
    from ngslimb.curve.surface import Surface
    from ngslimb.model.physics3d import Physics3D
    from ngslimb.simulation.surface_run import run_surface

    # A first step on a small mesh pays the imports and Netgen's and UMFPACK's first calls.
    run_surface(Surface.hemisphere(level=3), Physics3D(S=2.0), dt=0.01, t_end=0.01, element=element)
    s = Surface.hemisphere(level=level)
    t0 = time.perf_counter()
    run = run_surface(s, Physics3D(S=2.0), dt=0.01, t_end=steps * 0.01, element=element, smoothing=2)
    wall = time.perf_counter() - t0
    if run.status != "finished":
        raise RuntimeError(run.message)
    sol = run.last_solution
    return {"element": element, "level": level, "triangles": len(s.triangles), "tets": int(sol.volume_mesh.mesh.ne),
            "ndof": int(np.mean(run.ndof)), "ndof_total": int(sol.ndof_total),
            "ms_per_step": 1e3 * wall / run.nsteps,
            **{k: 1e3 * run.timings[k] / run.nsteps for k in PHASES},
            "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}


def _child(element: str, level: int, steps: int) -> dict:
    r = subprocess.run([sys.executable, __file__, "--one", element, str(level), str(steps)], capture_output=True,
                       text=True, check=True)
    return json.loads(r.stdout.strip().splitlines()[-1])


def _fit(rows, key="ms_per_step"):
    n = np.array([r["ndof"] for r in rows], dtype=float)
    t = np.array([r[key] for r in rows], dtype=float)
    return float(np.polyfit(np.log(n), np.log(t), 1)[0])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="levels 4 and 6 only")
    parser.add_argument("--levels", type=int, nargs="+", default=[6, 8, 12, 16])
    parser.add_argument("--steps", type=int, default=3, help="Euler steps per case")
    parser.add_argument("--largest", type=int, default=0, help="also one MINI case at this level")
    parser.add_argument("--one", nargs=3, metavar=("ELEMENT", "LEVEL", "STEPS"), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.one:
        print(json.dumps(one(args.one[0], int(args.one[1]), int(args.one[2]))))
        return 0
    levels = [4, 6] if args.quick else args.levels
    cols = ["element", "level", "triangles", "tets", "ndof", "ms_per_step", *PHASES, "peak_mb"]
    print("| " + " | ".join(cols) + " |")
    print("|" + "---|" * len(cols))
    results = {}
    for element in ("mini", "taylor-hood"):
        for level in levels:
            r = _child(element, level, args.steps)
            results.setdefault(element, []).append(r)
            print("| " + " | ".join(f"{r[c]:.0f}" if isinstance(r[c], float) else str(r[c]) for c in cols) + " |",
                  flush=True)
    if args.largest:
        r = _child("mini", args.largest, 1)
        print("| " + " | ".join(f"{r[c]:.0f}" if isinstance(r[c], float) else str(r[c]) for c in cols) + " |")
    print()
    print("| element | α (time ∝ unknowns^α) | meshing | assembly | solve |")
    print("|---|---|---|---|---|")
    for element, rows in results.items():
        if len(rows) > 1:
            print(f"| {element} | {_fit(rows):.2f} | {_fit(rows, 'meshing'):.2f} | {_fit(rows, 'assembly'):.2f} | "
                  f"{_fit(rows, 'solve'):.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
