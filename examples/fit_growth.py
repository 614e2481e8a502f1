"""Which law made these shapes? A growth law fitted to a staged sequence of outlines.

The sequence is made by the tool itself from a known law, so that the answer is known: a
bud growing fastest at its tip, S = a + b exp(−((x − 1)² + y²)/0.1), under a surface
tension g, traced in micrometres (a 100 µm bud) at three stages 12 h apart (12, 24 and
36 h; one model time is 120 h) with a tracing error of 0.5 µm. ``nl.fit`` then recovers
a, b and g from a start far from them, and each outline's place on the body wall. The
table compares the truth with the fit and its standard errors, the rates also per hour
(``[units]``); the residuals per stage
compare the fit with uniform growth of the same area (S = a + b times the mean of the
tip factor), the simplest law a user might try first. The figure shows the observed
outlines against the fitted run.

Run ``python examples/fit_growth.py [--workers N] [--quick] [--out DIR]``.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

os.environ.setdefault("MPLBACKEND", "Agg")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # small problems: threads only cost

import numpy as np

import ngslimb as nl
from ngslimb.verify.convergence import markdown_table
from ngslimb.verify.distance import curve_samples

TRUE = {"a": 0.5, "b": 3.0, "g": 1.0}
START = {"a": (1.0, 0.0, 5.0, "rate"), "b": (1.0, 0.0, 10.0, "rate"), "g": (0.5, 0.05, 5.0)}
TIP = "exp(-((x-1)**2 + y**2)/0.1)"
LENGTH, HOURS = 100.0, 120.0  # µm and h per model unit: the stages t = 0.1, 0.2, 0.3 are 12, 24, 36 h
NOISE_UM = 0.5


def spec(quick: bool) -> dict:
    """The scene to fit: the law with {a}, {b}, {g}; the accurate numerics at a fixed M and fixed steps.

    Fixed steps (rk4): an adaptive pair's step sequence changes with the unknowns, and with it the
    residuals, by about its tolerance, which would swamp the Jacobian's finite differences."""
    return dict(name="tip-law", shape={"kind": "semicircle", "M": 16 if quick else 24, "R0": 1.0},
                physics={"mu": 1.0, "S": f"{{a}} + {{b}}*{TIP}", "gamma": "{g}"},
                numerics={"element": "taylor-hood", "curved": True, "curvature": "quintic", "kappa_at": "quadrature",
                          "redistribute": "arclength", "integrator": "rk4", "dt": 0.02, "remesh": "per-step",
                          "n_axis": 10, "t_end": 0.3},
                units={"length": LENGTH, "length_unit": "µm", "time": HOURS, "time_unit": "h"})


def staged_table(path: Path, quick: bool, seed: int = 0) -> Path:
    """The staged sequence, made from TRUE: traced densely, in µm and h, with tracing noise."""
    times = [0.1, 0.2, 0.3] if not quick else [0.15, 0.3]
    d = spec(quick)
    d["physics"] = {"mu": 1.0, "S": f"{TRUE['a']!r} + {TRUE['b']!r}*{TIP}", "gamma": TRUE["g"]}
    d["output"] = {"times": times}
    res = nl.simulate(nl.Scene(**d))
    if res.status != "finished":
        raise SystemExit(f"the synthetic run failed: {res.message}")
    rng = np.random.default_rng(seed)
    lines = ["# a synthetic staged sequence: t in h, x and y in µm", "t,x,y"]
    for t in times:
        Q = curve_samples(res.boundary_at_time(t), 400) * LENGTH
        Q = Q + rng.normal(0, NOISE_UM, Q.shape)
        lines += [f"{t * HOURS!r},{float(x)!r},{float(y)!r}" for x, y in Q]
    path.write_text("\n".join(lines) + "\n")
    return path


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--workers", type=int, default=0, help="Dask worker processes for the runs (0: this one)")
    ap.add_argument("--quick", action="store_true", help="coarser and two stages (for the tests)")
    ap.add_argument("--out", default="out/fit_growth")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    obs = nl.read_outlines(staged_table(out / "stages.csv", args.quick), length=LENGTH, time=HOURS)
    print(f"{sum(map(len, obs.outlines.values()))} outlines at t = {', '.join(f'{t:g}' for t in obs.times)} "
          f"(model units: {LENGTH:g} µm, {HOURS:g} h)")
    t0 = time.perf_counter()
    fitted = nl.fit(spec(args.quick), obs, START, workers=args.workers, cache=out / "evaluations.json")
    wall = time.perf_counter() - t0
    nl.save_fit(fitted, out)
    print(f"{'converged' if fitted.success else 'stopped'} after {len(fitted.evaluations)} runs in {wall:.1f} s "
          f"({args.workers or 'no'} workers): {fitted.message}\n")
    physical = {p["name"]: p for p in fitted.physical}
    rows = [[n, f"{TRUE[n]:g}", f"{v:.4g}", f"{e:.2g}", f"{(v - TRUE[n]) / e:+.1f}",
             f"{physical[n]['value']:.4g} ± {physical[n]['stderr']:.2g} {physical[n]['unit']}" if n in physical else ""]
            for n, v, e in zip(fitted.names, fitted.values, fitted.stderr, strict=True)]
    print(markdown_table(["unknown", "true", "fitted", "standard error", "(fitted − true) / error", "in µm and h"],
                         rows))

    # Uniform growth of the same area: S the fitted law's mean over Γ1(0)'s half disc.
    a, b, g = fitted.values
    x, y = np.meshgrid(np.linspace(0, 1, 201), np.linspace(-1, 1, 401))
    inside = x ** 2 + y ** 2 <= 1
    S_mean = a + b * float(np.mean(np.exp(-((x - 1) ** 2 + y ** 2) / 0.1)[inside]))
    uniform = spec(args.quick)
    uniform["physics"] = {"mu": 1.0, "S": S_mean, "gamma": g}
    uniform["output"] = {"times": obs.times}
    res_u = nl.simulate(nl.Scene(**uniform))
    # Each outline in the place that fits the uniform law best, as the fit placed it for its own.
    per_u = {d.t: d for d in nl.compare(res_u, obs.outlines, register_outlines=True)}
    rows = [[f"{p['t'] * HOURS:g} h", f"{p['mean'] * LENGTH:.2f}", f"{p['max'] * LENGTH:.2f}",
             f"{per_u[p['t']].mean * LENGTH:.2f}", f"{per_u[p['t']].max * LENGTH:.2f}"] for p in fitted.per_time]
    print("\n" + markdown_table(["stage", "fitted: mean (µm)", "fitted: max (µm)", f"uniform S = {S_mean:.3g}: mean",
                                 "uniform: max"], rows))

    res_f = nl.simulate(fitted.scene)
    ax = nl.plotting.plot_observed(res_f, obs.outlines, units=fitted.units)
    ax.set_title(f"observed (dashed) against the fitted law: a = {a:.3g}, b = {b:.3g}, g = {g:.3g}", fontsize=9)
    ax.figure.savefig(out / "observed.png", dpi=120, bbox_inches="tight")
    print(f"\nwrote {out}/observed.png, fit.json, fitted.toml, evaluations.json")
    return {"fit": fitted, "wall_s": wall, "uniform": per_u}


if __name__ == "__main__":
    main()
