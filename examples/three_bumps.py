"""The non-convex bud (SPEC §4.2): the paper's second test case, no exact solution.

Solves (6)–(12) with S = 2, γ = 0.5, μ = 1 from the documented reading of the
paper's three-bump outline (flat bottom and top, semicircles of radii 0.6 out,
0.2 in, 0.2 out; 48 points), with the paper's discretisation: MINI, 20 edges on Γ2,
forward Euler, Δt = 1e−4, 1800 steps to t = 0.18. The bud grows along Oy and the
inward notch closes towards a "cut" (Figs 6–8). Reported: mesh sizes (paper
302/534), end points, and the mass balance |area − area_expected| / area.

Writes, into ``out/three-bumps/`` (or ``--out``): summary.json, boundaries.npz,
three_bumps_boundary.png (Fig. 8: t = 0, 0.1, 0.18), three_bumps_mesh.png (Fig. 6:
steps 0 and 1800), three_bumps_velocity.png (Fig. 7: t = 0, 0.1, 0.18) and
three_bumps_area.png.

Run::

    python examples/three_bumps.py [--quick] [--out DIR]

About 40–70 s (1800 remesh-and-solve steps); ``--quick`` (10 steps) about 1 s.
"""

import argparse
import os

os.environ.setdefault("MPLBACKEND", "Agg")

import matplotlib.pyplot as plt

import ngslimb as nl
from ngslimb import plotting
from ngslimb.output.summary import save


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="10 steps only")
    ap.add_argument("--out", default="out/three-bumps")
    args = ap.parse_args(argv)

    # Parameters: the paper's run (SPEC §4.2)
    scene = nl.scenes.load("three-bumps")
    if args.quick:
        scene = scene.with_values({"numerics.t_end": 10 * scene.numerics["dt"]})
    t_end = scene.numerics["t_end"]

    # Run
    res = nl.simulate(scene)
    s = save(res, args.out)

    # Report
    ends = res.boundaries[-1][[0, -1]]
    print(f"{res.status}: {res.message}")
    print(f"mesh {s['mesh']['initial']['vertices']}/{s['mesh']['initial']['triangles']} (paper 302/534) -> "
          f"{s['mesh']['final']['vertices']}/{s['mesh']['final']['triangles']} vertices/triangles")
    print(f"end points at t = {res.t[-1]:.4g}: ({ends[0, 0]:.0f}, {ends[0, 1]:.6f}), "
          f"({ends[1, 0]:.0f}, {ends[1, 1]:.6f})")
    print(f"area {s['area']:.6f}, expected {s['area_expected']:.6f}, relative difference {s['area_balance_rel']:.2e}")
    print(f"{s['ms_per_step']:.1f} ms per step, {s['wall_time_s']:.1f} s in all")

    # Figures (Figs 6-8)
    times = [0.0, min(0.1, t_end / 2), t_end]
    ax = plotting.plot_boundaries(res, times=times)
    ax.set_title("Boundary history")
    ax.figure.savefig(os.path.join(args.out, "three_bumps_boundary.png"), dpi=120)
    fig_m, axes_m = plt.subplots(1, 2, figsize=(9, 5))
    for k, am in zip([0, -1], axes_m, strict=False):
        dom = nl.solve_state(scene, res.boundaries[k], res.t[k]).domain
        plotting.plot_mesh(dom, ax=am).set_title(f"step {res.steps[k]}: {dom.nv} vertices, {dom.ntri} triangles")
    fig_m.savefig(os.path.join(args.out, "three_bumps_mesh.png"), dpi=120)
    fig_v, axes_v = plt.subplots(1, 3, figsize=(12, 5))
    for t, av in zip(times, axes_v, strict=False):
        k = int(abs(res.t - t).argmin())
        sol = nl.solve_state(scene, res.boundaries[k], res.t[k])
        plotting.plot_velocity(sol, ax=av, scale=0.2).set_title(f"velocity at t = {res.t[k]:.3g}")
    fig_v.savefig(os.path.join(args.out, "three_bumps_velocity.png"), dpi=120)
    plotting.plot_area(res).figure.savefig(os.path.join(args.out, "three_bumps_area.png"), dpi=120)
    plt.close("all")
    return res


if __name__ == "__main__":
    main()
