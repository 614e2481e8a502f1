"""A 3D bud grown with a non-uniform surface tension: the figure of the 3D results page.

The hemisphere (level 8, 256 skin triangles) grows at S = 1 with the paper's skin
(``--skin free-surface`` for the other) and γ = 1 − 0.7 exp(−((x − 0.6)² + (y − 0.7)² + z²)/0.08):
the skin is slack around the point (0.6, 0.7, 0) of Γ1(0), so it pulls less there and the
bud bulges towards +y; γ is even in z, so the bud stays symmetric about z = 0. (With the
free surface the skin also slides towards high γ, and the bulge nearly vanishes.) γ is
fixed in space: as the bud grows past the spot, its skin leaves the slack region. Forward
Euler, Δt = 0.05 to t = 1.2, a new volume mesh every step (``ngslimb.simulation.surface_run``).

Run::

    python benchmarks/bud_3d.py                       # writes docs/figures/bud_3d_gamma.png
    python benchmarks/bud_3d.py --quick --out /tmp    # level 4, to t = 0.3

Prints the centroid of Γ1 at the end, the volume balance and the cost.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import time
from pathlib import Path

import numpy as np

from ngslimb.curve.surface import Surface
from ngslimb.model.physics3d import Physics3D
from ngslimb.output.surface_figures import bud_figure, write_surface_history
from ngslimb.simulation.surface_run import run_surface

GAMMA = "1 - 0.7*exp(-((x - 0.6)**2 + (y - 0.7)**2 + z**2)/0.08)"
ROOT = Path(__file__).resolve().parent.parent


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="level 4, to t = 0.3")
    parser.add_argument("--skin", default="paper", choices=["paper", "free-surface"])
    parser.add_argument("--out", default=str(ROOT / "docs" / "figures"), help="folder of the PNG and the npz")
    args = parser.parse_args(argv)
    level, t_end = (4, 0.3) if args.quick else (8, 1.2)
    physics = Physics3D(S=1.0, gamma=GAMMA)
    t0 = time.perf_counter()
    run = run_surface(Surface.hemisphere(level=level), physics, dt=0.05, t_end=t_end, smoothing=2, save_every=4,
                      skin=args.skin)
    seconds = time.perf_counter() - t0
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    png = bud_figure(run, out / "bud_3d_gamma.png", values=lambda s: physics.evaluate("gamma", s.vertices),
                     label="γ")
    if args.quick:
        write_surface_history(run, out / "bud_3d_gamma.npz")
    s = run.surfaces[-1]
    c = (s.vertex_areas[:, None] * s.vertices).sum(axis=0) / s.area
    print(f"{run.status}: {run.message}; {run.nsteps} steps in {seconds:.1f} s, {run.ndof[-1]} unknowns at the end")
    print(f"centroid of Γ1 at t = {run.t[-1]:g}: ({c[0]:.4f}, {c[1]:.4f}, {c[2]:.2e}); "
          f"y from {s.vertices[:, 1].min():.4f} to {s.vertices[:, 1].max():.4f}")
    print(f"volume {run.volume[-1]:.5f}, expected {run.volume_expected[-1]:.5f} "
          f"(balance {np.abs(run.volume_balance_rel).max():.2e}); min triangle quality {s.quality().min():.3f}")
    print(f"wrote {png}")
    return 0 if run.status == "finished" else 1


if __name__ == "__main__":
    raise SystemExit(main())
