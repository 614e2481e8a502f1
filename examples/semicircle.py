"""The expanding semicircle (SPEC §4.1): the paper's first test case, with its exact solution.

Solves the free-boundary Stokes growth problem (6)–(12) with constant growth S = 2,
surface tension γ = 1, μ = 1, from the half disc of radius R0 = 1: the exact solution
is R(t) = R0 e^{St/2}, v = (Sx/2, Sy/2), p = γ/R. With the paper's discretisation
(MINI element, M = 32 chords, 20 edges on Γ2, forward Euler (27), Δt = 0.005, 100 steps)
the velocity is exact, so the end points must be R0 (1 + SΔt/2)^N = 1.6466685
(SPEC §4.3); the paper itself reports (0, −1.63703), (0, 1.64173).

Writes, into ``out/semicircle/`` (or ``--out``): summary.json, boundaries.npz, and
the paper's figures: semicircle_boundary.png (Fig. 3, steps 0, 50, 100),
semicircle_mesh.png (Fig. 4, steps 0 and 100), semicircle_velocity.png (Fig. 5,
steps 0 and 100, arrow scale 0.2).

Run::

    python examples/semicircle.py [--quick] [--out DIR]

About 3 s (2 s of it the 100 steps); ``--quick`` (M = 16, 10 steps) under 1 s.
"""

import argparse
import os

os.environ.setdefault("MPLBACKEND", "Agg")

import matplotlib.pyplot as plt
import numpy as np

import ngslimb as nl
from ngslimb import plotting
from ngslimb.output.summary import save
from ngslimb.verify.exact import euler_semicircle_radius


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="M = 16, 10 steps")
    ap.add_argument("--out", default="out/semicircle")
    args = ap.parse_args(argv)

    # Parameters: the paper's run (SPEC §4.1)
    scene = nl.scenes.load("semicircle")
    if args.quick:
        scene = scene.with_values({"shape.M": 16, "numerics.t_end": 0.05})
    dt = scene.numerics["dt"]

    # Run
    res = nl.simulate(scene)
    summary = save(res, args.out)

    # Check against the exact discrete growth and the continuum solution
    N = res.nsteps
    R_euler = euler_semicircle_radius(scene.shape["R0"], scene.physics["S"], dt, N)
    ends = res.boundaries[-1][[0, -1]]
    print(f"{res.status}: {res.message}")
    print(f"initial mesh {summary['mesh']['initial']['vertices']} vertices / "
          f"{summary['mesh']['initial']['triangles']} triangles (paper: 200 / 346)")
    print(f"end points at t = {res.t[-1]:.3g}: ({ends[0, 0]:.0f}, {ends[0, 1]:.7f}), "
          f"({ends[1, 0]:.0f}, {ends[1, 1]:.7f})")
    print(f"  forward Euler exactly: ±{R_euler:.7f}  (error {np.abs(np.abs(ends[:, 1]) - R_euler).max():.1e})")
    print(f"  continuum R0 e^(St/2): ±{summary['radius_exact']:.7f}  (paper: -1.63703, 1.64173)")
    print(f"{summary['ms_per_step']:.1f} ms per step, {summary['wall_time_s']:.2f} s in all")

    # Figures (Figs 3-5)
    steps = [0, N // 2, N]
    ax = plotting.plot_boundaries(res, steps=steps)
    ax.set_title("Boundary at steps " + ", ".join(map(str, steps)))
    ax.figure.savefig(os.path.join(args.out, "semicircle_boundary.png"), dpi=120)
    fig_m, axes_m = plt.subplots(1, 2, figsize=(9, 5))
    fig_v, axes_v = plt.subplots(1, 2, figsize=(9, 5))
    for k, (am, av) in zip([0, -1], zip(axes_m, axes_v, strict=False), strict=False):
        sol = nl.solve_state(scene, res.boundaries[k], res.t[k])
        plotting.plot_mesh(sol.domain, ax=am).set_title(
            f"step {res.steps[k]}: {sol.domain.nv} vertices, {sol.domain.ntri} triangles")
        plotting.plot_velocity(sol, ax=av, scale=0.2).set_title(f"velocity at step {res.steps[k]}")
    fig_m.savefig(os.path.join(args.out, "semicircle_mesh.png"), dpi=120)
    fig_v.savefig(os.path.join(args.out, "semicircle_velocity.png"), dpi=120)
    plt.close("all")
    return res


if __name__ == "__main__":
    main()
