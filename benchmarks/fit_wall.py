"""Which body wall made these shapes? A base held to the wall against one that slides.

A staged sequence made by the tool: a 200 µm half disc growing uniformly (S per 12 h) with its
base attached to the body wall and growing at its own rate (``physics.body_wall = "attached"``,
``base_rate``: 200 → 255 µm in 36 h), traced at 12, 24 and 36 h with 0.5 µm of tracing noise.
Two laws are fitted to it: the paper's free slip (S and γ unknown: the base spreads with the
flow) and an attached base (S, γ and the base's rate unknown). Prints, per law, the fitted values
with their standard errors in 1/h and µm/h, the runs and wall time, and the mean and largest
distance at each stage; then the base's length at 36 h of each fitted run against the truth.

Run ``python benchmarks/fit_wall.py`` (about 3 minutes on one core).
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MPLBACKEND", "Agg")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # small problems: threads only cost

import numpy as np

import ngslimb as nl
from ngslimb.verify.convergence import markdown_table
from ngslimb.verify.distance import curve_samples

UNITS = {"length": 100.0, "length_unit": "µm", "time": 12.0, "time_unit": "h"}
TRUE = {"S": 0.35, "g": 1.0, "r": math.log(255 / 200) / 3}  # per model time (12 h); base 200 → 255 µm in 36 h
TIMES = [1.0, 2.0, 3.0]
NUMERICS = {"element": "taylor-hood", "curved": True, "curvature": "quintic", "kappa_at": "quadrature",
            "redistribute": "arclength", "integrator": "rk4", "dt": 0.05, "remesh": "per-step", "n_axis": 10,
            "t_end": 3.0}


def scene(physics: dict) -> dict:
    return dict(name="wall", shape={"kind": "semicircle", "M": 20, "R0": 1.0}, physics=physics,
                numerics=dict(NUMERICS), units=UNITS)


def stages(path: Path, seed: int = 0) -> Path:
    d = scene({"S": TRUE["S"], "gamma": TRUE["g"], "body_wall": "attached", "base_rate": TRUE["r"]})
    d["output"] = {"times": TIMES}
    res = nl.simulate(nl.Scene(**d))
    if res.status != "finished":
        raise SystemExit(f"the synthetic run failed: {res.message}")
    rng = np.random.default_rng(seed)
    lines = ["t,x,y"]
    for t in TIMES:
        Q = curve_samples(res.boundary_at_time(t), 400) * UNITS["length"]
        lines += [f"{t * UNITS['time']!r},{float(x)!r},{float(y)!r}" for x, y in Q + rng.normal(0, 0.5, Q.shape)]
    path.write_text("\n".join(lines) + "\n")
    return path


def _g(v) -> str:
    return "n/a" if v is None else f"{v:.2g}"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cache", help="a folder for the fits' evaluations (a second call reads them back)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        table = stages(Path(tmp) / "stages.csv")
        obs = nl.read_outlines(table, length=UNITS["length"], time=UNITS["time"])
        laws = {
            "slip (the paper's)": (scene({"S": "{S}", "gamma": "{g}"}),
                                   {"S": (0.3, 0.05, 2.0), "g": (0.5, 0.05, 5.0, "velocity")}),
            "attached, base at its own rate": (
                scene({"S": "{S}", "gamma": "{g}", "body_wall": "attached", "base_rate": "{r}"}),
                {"S": (0.3, 0.05, 2.0), "g": (0.5, 0.05, 5.0, "velocity"), "r": (0.05, -0.5, 0.5)}),
        }
        rows, stage_rows, bases = [], [], []
        for law, (spec, unknowns) in laws.items():
            t0 = time.perf_counter()
            f = nl.fit(spec, obs, unknowns, cache=args.cache and Path(args.cache) / f"{law.split()[0]}.json")
            wall = time.perf_counter() - t0
            phys = {p["name"]: p for p in f.physical}
            for u in f.undetermined:
                print(f"{law}: not determined: {u}")
            rows.append([law, ", ".join(f"{n} = {phys[n]['value']:.4g} ± {_g(phys[n]['stderr'])} {phys[n]['unit']}"
                                        for n in f.names), f"{len(f.evaluations)}", f"{wall:.0f}",
                         f"{f.rms * UNITS['length']:.2f}"])
            stage_rows.append([law] + ([f"{p['mean'] * UNITS['length']:.2f} / {p['max'] * UNITS['length']:.2f}"
                                        for p in f.per_time] or ["(the fitted run failed)"] * len(TIMES)))
            res = nl.simulate(f.scene)
            P = res.final_boundary
            bases.append([law, f"{(P[-1, 1] - P[0, 1]) * UNITS['length']:.1f}"])
    truth = {"S": TRUE["S"] / 12, "g": TRUE["g"] * 100 / 12, "r": TRUE["r"] / 12}
    print(f"truth: S = {truth['S']:.4g} 1/h, g = {truth['g']:.4g} µm/h (γ/μ), r = {truth['r']:.4g} 1/h; "
          "base 200 → 255 µm in 36 h\n")
    print(markdown_table(["law", "fitted (± standard error)", "runs", "wall s", "rms distance (µm)"], rows))
    print("\n" + markdown_table(["law"] + [f"{t * 12:g} h: mean / max (µm)" for t in TIMES], stage_rows))
    print("\n" + markdown_table(["law", "base at 36 h (µm; true 255)"], bases))


if __name__ == "__main__":
    main()
