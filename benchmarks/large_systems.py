"""Large systems: the direct solver against ``numerics.inverse = "schur-cg"`` and ``"amg-gmres"``, time and memory.

Each (M, solver) runs in a fresh process (so that its peak resident memory is its own):
a perturbed semicircle growing (S = 2, a 2 % wave of 8 half-waves, so that the flow is
not the exact one whose pressure the conjugate gradients find in one step), the mesh
size following the boundary (``n_axis`` = 20 M / 32: M = 512 is the 370 000 unknowns of
the step-cost table), on the moving mesh (``remesh = "when-needed"``: the first mesh
is made once, then moved), 3 Euler steps of 5e-3, outputs off. Reported per step: the
assembly and solve phases, the whole step, the iterations of the conjugate gradients
or of GMRES, the peak resident memory of the process, and how far the end points of
each solver's run are from UMFPACK's. For "amg-gmres" also the split of its solve:
the setup (blocks, augmented Lagrangian, multigrid hierarchy) against GMRES itself.

Run ``python benchmarks/large_systems.py`` (about 6 minutes; ``--sizes 64 128`` for
fewer, ``--solvers umfpack amg-gmres`` for some solvers, ``--element taylor-hood`` for P2).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

SOLVERS = ("umfpack", "schur-cg", "amg-gmres")

CHILD = r"""
import json, logging, resource, sys, time
import ngslimb as nl
M, inverse, element = int(sys.argv[1]), sys.argv[2], sys.argv[3]
its, phases = [], []

class Count(logging.Handler):
    def emit(self, record):
        msg = record.getMessage()
        if msg.endswith(" iterations"):
            its.append(int(msg.split(": ")[1].split()[0]))
        elif "GMRES" in msg:  # "amg-gmres: setup 0.123 s (levels [...]), GMRES 0.456 s"
            phases.append((float(msg.split("setup ")[1].split()[0]), float(msg.split("GMRES ")[1].split()[0]),
                           msg.split("levels ")[1].split(")")[0]))

for name in ("ngslimb.fem.stokes", "ngslimb.fem.inverse"):
    log = logging.getLogger(name)
    log.setLevel(logging.DEBUG)
    log.addHandler(Count())
sc = nl.scenes.Scene("large", shape={"kind": "perturbed-semicircle", "M": M, "R0": 1.0, "amplitude": 0.02, "mode": 8},
                     physics={"mu": 1.0, "S": 2.0, "gamma": 1.0},
                     numerics={"dt": 5e-3, "t_end": 1.5e-2, "n_axis": round(20 * M / 32), "remesh": "when-needed",
                               "inverse": inverse, "element": element, "wave_check": False},
                     output={"vtk": False, "figures": [], "animation": False})
t = time.perf_counter()
r = nl.simulate(sc)
wall = time.perf_counter() - t
n = r.nsteps
print(json.dumps(dict(M=M, inverse=inverse, status=r.status, wall=wall, step=1e3 * r.loop_time / n,
                      assembly=1e3 * r.timings["assembly"] / n, solve=1e3 * r.timings["solve"] / n,
                      iterations=its, phases=phases, peak_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                      ends=[r.final_boundary[0, 1], r.final_boundary[-1, 1]], unknowns=r.numerics)))
"""


def run(M: int, inverse: str, element: str = "mini") -> dict:
    out = subprocess.run([sys.executable, "-c", CHILD, str(M), inverse, element], capture_output=True, text=True,
                         check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None) -> list[dict]:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", type=int, nargs="+", default=[64, 128, 256, 512])
    p.add_argument("--solvers", nargs="+", default=list(SOLVERS), help="numerics.inverse values; umfpack first")
    p.add_argument("--element", default="mini", help="numerics.element (default: mini)")
    args = p.parse_args(argv)
    solvers = ["umfpack"] + [s for s in args.solvers if s != "umfpack"]  # the reference of "apart"
    rows = []
    print("| M | solver | ms per step | assembly | solve | of which setup / GMRES | iterations | peak memory (MB) "
          "| end points apart |")
    print("|---|---|---|---|---|---|---|---|---|")
    for M in args.sizes:
        runs = [run(M, inv, args.element) for inv in solvers]
        for r in runs:
            apart = max(abs(a - b) for a, b in zip(runs[0]["ends"], r["ends"], strict=True))
            its = r["iterations"]
            count = f"{min(its)}–{max(its)}" if its else ""
            split = ""
            if r["phases"]:
                n = len(r["phases"])
                split = (f"{1e3 * sum(ph[0] for ph in r['phases']) / n:.0f} / "
                         f"{1e3 * sum(ph[1] for ph in r['phases']) / n:.0f} ms a solve")
            print(f"| {M} | {r['inverse']} | {r['step']:.0f} | {r['assembly']:.0f} | {r['solve']:.0f} | {split} | "
                  f"{count} | {r['peak_mb']:.0f} | {apart:.1e} |", flush=True)
            rows.append({**r, "apart": apart})
    return rows


if __name__ == "__main__":
    main()
