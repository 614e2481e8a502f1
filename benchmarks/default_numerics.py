"""The default numerics against the paper's, scene by scene: cost, estimate and true error.

For each scene: the paper's method (``numerics.preset = "paper"``), the default
(``preset = "default"``, the scene's method keys back to their defaults, so that
``tol_rel = "auto"`` is 1e−3 of the bud's size) and a reference (the accurate family of
``numerics.tol`` at a fine M and rtol, or the exact radius of the semicircle). Prints one
markdown table: wall seconds of both, their ratio, the default's runs, its estimate,
both true errors, the estimate over the true error, and the result's companions against
its own run.

Run ``python benchmarks/default_numerics.py`` (about 8 minutes; the keyhole
outline's default under a time limit of ``--keyhole-limit`` seconds) or ``--quick``.
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # small problems: threads only cost

import numpy as np

import ngslimb as nl
from ngslimb.accuracy.preset import METHOD_KEYS
from ngslimb.accuracy.tol import FAMILY, tolerance_of
from ngslimb.scene.builtin import as_scene
from ngslimb.scene.schema import NUMERICS
from ngslimb.verify.convergence import markdown_table
from ngslimb.verify.distance import hausdorff

# (scene, reference M, reference rtol); None: the exact radius.
SCENES = (("semicircle", None, None), ("tip-growth", 96, 1e-6), ("examples/my_bud.toml", 128, 1e-6),
          ("three-bumps", 192, 1e-6), ("examples/keyhole.toml", 96, 1e-5))


def unpinned(name: str):
    """The scene with its method keys at their defaults (the paper's), whatever its file sets."""
    sc = as_scene(name)
    return sc.with_values({f"numerics.{k}": NUMERICS[k][1] for k in METHOD_KEYS})


def last(res) -> np.ndarray:
    P = res.boundaries[-1]
    return P[~np.isnan(P[:, 0])]


def reference(sc, M, rtol):
    """The accurate family at M and rtol (atol = rtol/100), its last boundary."""
    ref = sc.with_values({**FAMILY, "shape.M": M, "numerics.rtol": rtol, "numerics.atol": rtol / 100,
                          "numerics.tol_rel": 0.0})
    res = nl.simulate(ref)
    if res.status != "finished":
        raise RuntimeError(f"reference of {sc.name}: {res.message}")
    return last(res)


def error_of(sc, P, ref) -> float:
    if ref is None:  # the semicircle: R0 exp(S t / 2)
        R = sc.shape["R0"] * np.exp(sc.physics["S"] * sc.numerics["t_end"] / 2)
        return float(np.abs(np.linalg.norm(P, axis=1) - R).max())
    return hausdorff(P, ref)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="the semicircle and the traced outline, coarse references")
    ap.add_argument("--keyhole-limit", type=float, default=600.0, help="numerics.time_limit of the keyhole's default")
    args = ap.parse_args(argv)
    rows = []
    for name, M_ref, rtol_ref in SCENES[:3] if args.quick else SCENES:
        sc = unpinned(name)
        out = {}
        for label, values in (("paper", {"numerics.preset": "paper"}),
                              ("default", {"numerics.preset": "default",
                                           "numerics.time_limit": args.keyhole_limit if "keyhole" in name else 0})):
            s = sc.with_values(values)
            t0 = time.perf_counter()
            res = nl.simulate(s)
            out[label] = (res, time.perf_counter() - t0)
            print(f"{sc.name} {label}: {res.status}, {out[label][1]:.1f} s: {res.message}", flush=True)
        ref = None if M_ref is None else reference(sc, M_ref // (2 if args.quick else 1), rtol_ref)
        (paper, w_paper), (default, w_default) = out["paper"], out["default"]
        e_paper = error_of(sc, last(paper), ref) if paper.status == "finished" else np.nan
        e_default = error_of(sc, last(default), ref) if default.status == "finished" else np.nan
        runs = "; ".join(f"{r['family']} M = {r['M']}, rtol {r['rtol']:.2g}" for r in default.tolerance["runs"])
        runs += "" if default.status == "finished" else f" ({default.status}: {default.message.split(' (')[0]})"
        rows.append([sc.name, f"{tolerance_of(sc.with_values({'numerics.preset': 'default'})):.2g}",
                     f"{w_paper:.1f} ({paper.status})", f"{e_paper:.2g}", f"{w_default:.1f}",
                     f"{w_default / w_paper:.2f}" if paper.status == "finished" else "–",
                     runs, f"{default.error:.2g}", f"{e_default:.2g}",
                     f"{default.error / e_default:.2f}", "yes" if default.tolerance["met"] else "NO",
                     _companions(default)])
    print()
    print(markdown_table(["scene", "tol", "paper: wall s", "paper: error", "default: wall s", "ratio",
                          "default: runs", "estimate", "error", "estimate / error", "met",
                          "the result's companions / its run"], rows))


def _companions(res) -> str:
    """The result's companions' seconds over its own run's (the last entry of its runs, less the companions)."""
    if res.estimate is None or res.status != "finished":
        return "–"
    run = res.tolerance["runs"][-1]["seconds"] - res.estimate.cost_s
    return f"{res.estimate.cost_s:.2f} / {run:.2f} s = {res.estimate.cost_s / run:.1f}"


if __name__ == "__main__":
    main()
