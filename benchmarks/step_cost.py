"""Cost of one growth step, split into its phases, against the size of the problem.

Phases (``ngslimb.simulate.PHASES``): spline (curvature and normals, SPEC §3),
geometry (Netgen SplineGeometry), meshing (GenerateMesh, or moving the mesh),
spaces (FE spaces and boundary data), assembly (forms (18)–(25)), solve (direct
factorisation and solve), move (the update (27), validity checks, point management).

For each scene (semicircle, three-bumps), M, element (MINI, Taylor–Hood P2) and
path, a short run of forward Euler steps at the scene's Δt is timed. The mesh size
follows the boundary (``n_axis`` scaled with M from the paper's 20), so the number of
dofs grows like M². Paths:

* ``remesh``: a new mesh every step, the paper's algorithm (the default);
* ``moving``: ``numerics.remesh = "when-needed"`` (``ngslimb.mesh.moving``);
* ``plain``: the remesh path without static condensation (the code before it was added).

Run::

    python benchmarks/step_cost.py                     # the table of benchmarks/README.md
    python benchmarks/step_cost.py --quick             # M = 32, 64 only
    python benchmarks/step_cost.py --targets           # the paper-setting runs of the targets
    python benchmarks/step_cost.py --memory 10000      # peak RSS over a long moving-mesh run

Prints markdown tables; writes ``step_cost.csv`` and ``scaling.png`` into ``--out``.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import resource
import sys
import time
from pathlib import Path

import numpy as np

import ngslimb as nl
from ngslimb.output.tables import write_csv
from ngslimb.simulation.result import PHASES
from ngslimb.verify.convergence import fitted_order

SCENES = {"semicircle": (32, 20), "three-bumps": (48, 20)}  # paper M and n_axis


def _scene(name: str, M: int, element: str, path: str, steps: int):
    M0, n0 = SCENES[name]
    scene = nl.scenes.load(name)
    dt = scene.numerics["dt"]
    values = {"shape.M": M, "numerics.n_axis": max(2, round(n0 * M / M0)), "numerics.t_end": steps * dt,
              "numerics.element": element}
    if path == "moving":
        values["numerics.remesh"] = "when-needed"
    return scene.with_values(values)


def measure(name: str, M: int, element: str = "mini", path: str = "remesh", steps: int = 50) -> dict:
    """Time `steps` steps; ms per step by phase, plus sizes of the system."""
    scene = _scene(name, M, element, path, steps)
    if path == "plain":
        from ngslimb.simulation.numerics import Numerics

        orig = Numerics.make_solver
        Numerics.make_solver = lambda num, ph: nl.StokesSolver(ph, element=num.element.name, order=num.order,
                                                               condense=False)
        try:
            res = nl.simulate(scene)
        finally:
            Numerics.make_solver = orig
    else:
        res = nl.simulate(scene)
    row = {"scene": name, "M": M, "element": element, "path": path, "steps": res.nsteps, "status": res.status}
    row.update({k: 1e3 * v / max(res.nsteps, 1) for k, v in res.timings.items()})
    row["total"] = res.ms_per_step
    sol = nl.solve_state(scene, res.boundaries[0])
    sp = sol.spaces
    a = nl.StokesSolver(scene.make_physics(), element, condense=False)._bilinear(sp)
    a.Assemble()
    row.update(vertices=int(res.mesh_vertices[0]), triangles=int(res.mesh_triangles[0]), dofs=sp.X.ndof,
               nnz=a.mat.nze)
    return row


def table(rows: list[dict]) -> str:
    cols = list(PHASES) + ["total"]
    out = ["| scene | M | element | path | vertices | dofs | nnz | " + " | ".join(cols) + " |",
           "|---" * (len(cols) + 7) + "|"]
    for r in rows:
        out.append(f"| {r['scene']} | {r['M']} | {r['element']} | {r['path']} | {r['vertices']} | {r['dofs']} | "
                   f"{r['nnz']} | " + " | ".join(f"{r[c]:.2f}" for c in cols) + " |")
    return "\n".join(out)


def scaling(rows: list[dict], out: Path) -> dict:
    """Log–log fit of ms per step against dofs, per (scene, element, path); PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fits = {}
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    groups = sorted({(r["scene"], r["element"], r["path"]) for r in rows})
    for g in groups:
        rs = sorted([r for r in rows if (r["scene"], r["element"], r["path"]) == g], key=lambda r: r["dofs"])
        if len(rs) < 2:
            continue
        n = np.array([r["dofs"] for r in rs], float)
        ms = np.array([r["total"] for r in rs])
        p = fitted_order(n, ms)
        fits[g] = p
        ax.loglog(n, ms, "o-", label=f"{g[0]} {g[1]} {g[2]} (slope {p:.2f})")
    ax.set_xlabel("dofs")
    ax.set_ylabel("ms per step")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "scaling.png", dpi=120)
    plt.close(fig)
    return fits


def targets() -> None:
    """The paper-setting runs: semicircle 100 steps, three-bumps 1800 steps; both paths."""
    for name in ("semicircle", "three-bumps"):
        for remesh in ("every-step", "when-needed"):
            t0 = time.perf_counter()
            res = nl.simulate(nl.scenes.load(name), remesh=remesh)
            wall = time.perf_counter() - t0
            print(f"| {name} | {remesh} | {res.nsteps} | {res.ms_per_step:.2f} | {wall:.2f} | {res.status} |")


def memory(steps: int) -> None:
    """Peak resident memory along a long run (moving mesh, semicircle with S = 0: it stays put)."""
    scene = nl.scenes.load("semicircle").with_values(
        {"physics.S": 0.0, "numerics.t_end": steps * 5e-3, "numerics.remesh": "every-step"})
    marks = []

    def cb(stepper):
        if stepper.nsteps % max(1, steps // 10) == 0:
            marks.append((stepper.nsteps, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024))
            print(f"step {stepper.nsteps}: peak RSS {marks[-1][1]:.1f} MB", flush=True)

    nl.simulate(scene, callback=cb)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="M = 32, 64 only")
    ap.add_argument("--steps", type=int, default=0, help="steps per measurement (default: by size)")
    ap.add_argument("--targets", action="store_true", help="time the paper-setting runs")
    ap.add_argument("--memory", type=int, default=0, help="peak RSS over this many remesh-every-step steps")
    ap.add_argument("--out", default="out/benchmarks")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.targets:
        print("| scene | remesh | steps | ms/step | whole run s | status |\n|---|---|---|---|---|---|")
        targets()
        return
    if args.memory:
        memory(args.memory)
        return
    Ms = (32, 64) if args.quick else (32, 64, 128, 256, 512)
    rows = []
    for name in SCENES:
        for element in ("mini", "taylor-hood"):
            for path in ("plain", "remesh", "moving"):
                for M in Ms:
                    # The before-and-after comparison needs the small sizes only, and P2 at
                    # M = 512 (about 1.5 million dofs) is beyond the direct solver here.
                    if (path == "plain" and M > 128) or (element == "taylor-hood" and M > 256):
                        continue
                    steps = args.steps or max(5, int(3000 / M))
                    r = measure(name, M, element, path, steps)
                    rows.append(r)
                    print(f"{name} M={M} {element} {path}: {r['total']:.2f} ms/step ({r['dofs']} dofs)",
                          file=sys.stderr, flush=True)
    print(table(rows))
    fits = scaling(rows, out)
    print("\nfitted exponent of ms/step against dofs:\n")
    for g, p in fits.items():
        print(f"- {' '.join(g)}: {p:.2f}")
    write_csv(out / "step_cost.csv", rows)
    print(f"\npeak RSS {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")
    return rows


if __name__ == "__main__":
    main()
