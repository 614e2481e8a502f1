"""Large systems: the direct solver against ``numerics.inverse = "schur-cg"``, time and memory.

Each (M, solver) runs in a fresh process (so that its peak resident memory is its own):
a perturbed semicircle growing (S = 2, a 2 % wave of 8 half-waves, so that the flow is
not the exact one whose pressure the conjugate gradients find in one step), the mesh
size following the boundary (``n_axis`` = 20 M / 32: M = 512 is the 370 000 unknowns of
the step-cost table), on the moving mesh (``remesh = "when-needed"``: the first mesh
is made once, then moved), 3 Euler steps of 5e-3, outputs off. Reported per step: the
assembly and solve phases, the whole step, the iterations of the conjugate gradients,
the peak resident memory of the process, and how far the end points of the two
solvers' runs are apart.

Run ``python benchmarks/large_systems.py`` (about 3 minutes; ``--sizes 64 128`` for
fewer).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

CHILD = r"""
import json, logging, resource, sys, time
import ngslimb as nl
M, inverse = int(sys.argv[1]), sys.argv[2]
its = []

class Count(logging.Handler):
    def emit(self, record):
        if "iterations" in record.getMessage():
            its.append(int(record.getMessage().split(": ")[1].split()[0]))

log = logging.getLogger("ngslimb.fem.stokes")
log.setLevel(logging.DEBUG)
log.addHandler(Count())
sc = nl.scenes.Scene("large", shape={"kind": "perturbed-semicircle", "M": M, "R0": 1.0, "amplitude": 0.02, "mode": 8},
                     physics={"mu": 1.0, "S": 2.0, "gamma": 1.0},
                     numerics={"dt": 5e-3, "t_end": 1.5e-2, "n_axis": round(20 * M / 32), "remesh": "when-needed",
                               "inverse": inverse, "wave_check": False},
                     output={"vtk": False, "figures": [], "animation": False})
t = time.perf_counter()
r = nl.simulate(sc)
wall = time.perf_counter() - t
n = r.nsteps
print(json.dumps(dict(M=M, inverse=inverse, status=r.status, wall=wall, step=1e3 * r.loop_time / n,
                      assembly=1e3 * r.timings["assembly"] / n, solve=1e3 * r.timings["solve"] / n,
                      iterations=its, peak_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                      ends=[r.final_boundary[0, 1], r.final_boundary[-1, 1]], unknowns=r.numerics)))
"""


def run(M: int, inverse: str) -> dict:
    out = subprocess.run([sys.executable, "-c", CHILD, str(M), inverse], capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None) -> list[dict]:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", type=int, nargs="+", default=[64, 128, 256, 512])
    args = p.parse_args(argv)
    rows = []
    print("| M | solver | ms per step | assembly | solve | CG iterations | peak memory (MB) | end points apart |")
    print("|---|---|---|---|---|---|---|---|")
    for M in args.sizes:
        pair = [run(M, inv) for inv in ("umfpack", "schur-cg")]
        apart = max(abs(a - b) for a, b in zip(pair[0]["ends"], pair[1]["ends"], strict=True))
        for r in pair:
            its = r["iterations"]
            cg = f"{min(its)}–{max(its)}" if its else ""
            print(f"| {M} | {r['inverse']} | {r['step']:.0f} | {r['assembly']:.0f} | {r['solve']:.0f} | {cg} | "
                  f"{r['peak_mb']:.0f} | {apart:.1e} |", flush=True)
            rows.append({**r, "apart": apart})
    return rows


if __name__ == "__main__":
    main()
