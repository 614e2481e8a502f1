"""Cost of one growth step, split into its phases, for the paper's two scenes.

Phases (``ngslimb.simulate.PHASES``): spline (curvature and normals, SPEC §3),
geometry (Netgen SplineGeometry), meshing (GenerateMesh), spaces (FE spaces and
boundary data), assembly (forms (18)–(25)), solve (direct factorisation and solve),
move (Euler update (27) and validity checks of the new boundary).

Run::

    python benchmarks/step_cost.py [--steps N] [--scenes semicircle three-bumps]

Prints a markdown table of ms per step; about 10 s with the default 200 steps.
"""

import argparse

import ngslimb as nl
from ngslimb.simulate import PHASES


def measure(name: str, steps: int) -> dict:
    """Run `steps` steps of a built-in scene; ms per step by phase."""
    scene = nl.scenes.load(name)
    dt = scene.numerics["dt"]
    scene = scene.with_values({"numerics.t_end": steps * dt})
    res = nl.simulate(scene)
    row = {k: 1e3 * v / res.nsteps for k, v in res.timings.items()}
    row["total"] = res.ms_per_step
    row["vertices"] = int(res.mesh_vertices[0])
    row["dofs"] = nl.solve_state(scene, res.boundaries[0]).spaces.X.ndof
    return row


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--scenes", nargs="+", default=["semicircle", "three-bumps"])
    args = ap.parse_args(argv)
    rows = {name: measure(name, args.steps) for name in args.scenes}
    cols = list(PHASES) + ["total"]
    print(f"ms per step ({args.steps} steps, MINI, forward Euler)\n")
    print("| scene | vertices | dofs | " + " | ".join(cols) + " |")
    print("|---" * (len(cols) + 3) + "|")
    for name, r in rows.items():
        print(f"| {name} | {r['vertices']} | {r['dofs']} | " + " | ".join(f"{r[c]:.2f}" for c in cols) + " |")
    return rows


if __name__ == "__main__":
    main()
