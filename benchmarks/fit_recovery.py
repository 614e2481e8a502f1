"""Does ``nl.fit`` recover known parameters, and are its uncertainties honest?

The staged sequence of ``examples/fit_growth.py`` (a tip-focused law S = a + b·tip under a
surface tension g, four stages 12 h apart, a 100 µm bud, tracing noise of 0.5 µm) is made
from the true values with `--seeds` different noise draws; each is fitted from the same
start. Prints one markdown table: per unknown, the true value, the mean of the fitted
values, the mean reported standard error, the spread (standard deviation) of the fitted
values over the seeds, and the coverage: the share of seeds whose interval fitted ± k·error
holds the true value, for k = 1 (68 % expected) and k = 2 (95 %). Then the runs and wall
time per fit.

The data are made with the numerics the fit uses (the same M and steps), so the table
measures the statistics of the fit, not the model's discretisation error.

Run ``python benchmarks/fit_recovery.py [--seeds 20] [--quick]`` (the full one: about
25 s per seed on one core).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MPLBACKEND", "Agg")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # small problems: threads only cost

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))

import fit_growth as fg  # noqa: E402  (the example's law, truth, start and staged sequence)

import ngslimb as nl  # noqa: E402
from ngslimb.verify.convergence import markdown_table  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--quick", action="store_true", help="the example's quick sequence (coarser, two stages)")
    ap.add_argument("--register", default="rigid", choices=["rigid", "none"], help="nl.fit's register")
    args = ap.parse_args(argv)
    fits, walls, runs = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(args.seeds):
            table = fg.staged_table(Path(tmp) / f"stages{seed}.csv", args.quick, seed=seed)
            obs = nl.read_outlines(table, length=fg.LENGTH, time=fg.HOURS)
            t0 = time.perf_counter()
            f = nl.fit(fg.spec(args.quick), obs, fg.START, register=args.register)
            walls.append(time.perf_counter() - t0)
            runs.append(len(f.evaluations))
            fits.append(f)
            fitted = ", ".join(f"{n} = {v:.4g} ± {e:.2g}" for n, v, e in zip(f.names, f.values, f.stderr, strict=True))
            print(f"seed {seed}: {fitted}; {runs[-1]} runs, {walls[-1]:.1f} s, {f.message}", flush=True)
    names = fits[0].names
    V = np.array([f.values for f in fits])
    E = np.array([f.stderr for f in fits])
    T = np.array([fg.TRUE[n] for n in names])
    rows = []
    for j, n in enumerate(names):
        z = np.abs(V[:, j] - T[j]) / E[:, j]
        rows.append([n, f"{T[j]:g}", f"{V[:, j].mean():.4g}", f"{E[:, j].mean():.2g}", f"{V[:, j].std(ddof=1):.2g}",
                     f"{np.mean(z <= 1):.0%}", f"{np.mean(z <= 2):.0%}"])
    print(f"\n{args.seeds} seeds, noise {fg.NOISE_UM:g} µm on a {fg.LENGTH:g} µm bud, register = {args.register!r}"
          f"{' (quick sequence)' if args.quick else ''}\n")
    print(markdown_table(["unknown", "true", "mean fitted", "mean error", "spread over seeds", "coverage ±1 error",
                          "coverage ±2 errors"], rows))
    print(f"\nper fit: {np.mean(runs):.0f} runs (min {min(runs)}, max {max(runs)}), {np.mean(walls):.1f} s "
          f"(min {min(walls):.1f}, max {max(walls):.1f})")
    return {"values": V, "stderr": E, "true": T, "walls": walls, "runs": runs}


if __name__ == "__main__":
    main()
