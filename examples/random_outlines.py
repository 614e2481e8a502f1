"""Robustness on seeded random outlines: every run finishes or stops with a reason.

Each outline is a smooth, generally non-convex bud

    r(φ) = R0 (1 + Σ_{k=2..K} a_k cos(k φ)),   φ = θ + π/2 ∈ [0, π],   a_k ~ N(0, (σ/k)²),

with M equal-angle points (the cosine series has dr/dφ = 0 at both ends, so Γ1 meets
the axis at a right angle). Outlines whose polygon is not valid (r ≤ 0, a fold) are
drawn again. Each is run with the paper's method (MINI, forward Euler) and the given
Δt to t_end; the outcome is counted by kind: finished, failed (with the reason's
class: self-intersection, pinch-off, point on the axis, mesher, solver), or an
exception that escaped (which would be a bug). A NaN in a finished result is a bug too.

Run ``python examples/random_outlines.py`` (20 outlines of three sizes, a few minutes)
or ``--quick``.
"""

from __future__ import annotations

import argparse
import collections
import os
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # small problems: threads only cost

import numpy as np

from ngslimb import Boundary, scenes, simulate
from ngslimb.errors import BoundaryError
from ngslimb.output.tables import write_csv
from ngslimb.verify.convergence import markdown_table

SIZES = (0.5, 1.0, 2.0)  # R0
KINDS = (
    ("intersects itself", "self-intersection"),
    ("cut is forming", "pinch-off"),
    ("left of the axis", "crossed the axis"),
    ("folds back", "fold"),
    ("mesh", "mesher"),
    ("solution", "solver"),
    ("grid-scale wave", "unstable step"),
    ("step has collapsed", "step collapse"),
    ("would change chord", "step too large"),
)


def random_outline(seed: int, M: int = 48, R0: float = 1.0, sigma: float = 0.25, K: int = 6) -> np.ndarray:
    """Points (M + 1, 2) of a valid random bud (see the module docstring); redrawn until valid."""
    rng = np.random.default_rng(seed)
    phi = np.pi * np.arange(M + 1) / M
    while True:
        k = np.arange(2, K + 1)
        a = rng.normal(0.0, sigma / k)
        r = R0 * (1 + np.cos(np.outer(phi, k)) @ a)
        theta = phi - np.pi / 2
        P = r[:, None] * np.c_[np.cos(theta), np.sin(theta)]
        P[[0, -1], 0] = 0.0
        if np.all(r > 0.2 * R0):
            try:
                Boundary(P)
                return P
            except BoundaryError:
                pass


def outcome(res) -> str:
    """The kind of end of a run: "finished", or the failure's class."""
    if res.status == "finished":
        return "finished" if np.all(np.isfinite(res.boundaries[np.isfinite(res.boundaries[:, :, 0])])) else "NaN (bug)"
    for words, kind in KINDS:
        if words in res.message:
            return f"failed: {kind}"
    return f"failed: other ({res.message[:60]})"


def run(seeds, sizes=SIZES, M=48, dt=2e-3, t_end=0.2, out=None) -> list[dict]:
    """Run every (seed, size); returns one row per run."""
    rows = []
    for R0 in sizes:
        for seed in seeds:
            P = random_outline(seed, M=M, R0=R0)
            path = Path(out or ".") / f"outline_{seed}_{R0:g}.csv"
            path.parent.mkdir(parents=True, exist_ok=True)
            np.savetxt(path, P, delimiter=",")
            # Mesh size with the boundary: n_axis edges on Γ2 of about one chord each.
            chord = np.linalg.norm(np.diff(P, axis=0), axis=1).mean()
            n_axis = max(2, round((P[-1, 1] - P[0, 1]) / chord))
            sc = scenes.Scene(f"random-{seed}-{R0:g}", shape={"kind": "points", "file": str(path.resolve())},
                              numerics={"preset": "paper", "dt": dt * R0, "t_end": t_end, "n_axis": n_axis})
            t0 = time.perf_counter()
            try:
                res = simulate(sc)
                kind, msg, steps = outcome(res), res.message, res.nsteps
            except Exception as exc:  # an escaped exception is a bug: count it, keep going
                kind, msg, steps = "exception (bug)", f"{type(exc).__name__}: {exc}", -1
            rows.append(dict(seed=seed, R0=R0, outcome=kind, steps=steps, seconds=round(time.perf_counter() - t0, 2),
                             message=msg))
            print(f"seed {seed:3d} R0 {R0:4g}: {kind:28s} {steps:5d} steps  {msg[:90]}", flush=True)
    return rows


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="3 outlines of one size, few steps (tests)")
    p.add_argument("--seeds", type=int, default=20, help="outlines per size")
    p.add_argument("--out", default="out/random_outlines")
    args = p.parse_args(argv)
    out = Path(args.out)
    if args.quick:
        rows = run(range(3), sizes=(1.0,), M=32, dt=2e-3, t_end=0.02, out=out)
    else:
        rows = run(range(args.seeds), out=out)
    counts = collections.Counter(r["outcome"] for r in rows)
    print("\n" + markdown_table(["outcome", "runs"], [[kind, str(n)] for kind, n in sorted(counts.items())]))
    write_csv(out / "random_outlines.csv", rows)
    return {"rows": rows, "counts": dict(counts)}


if __name__ == "__main__":
    main()
