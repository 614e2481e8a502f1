"""The cost of knowing against the cost of choosing: the chart's cheapest hand-tuned runs with their estimate.

``numerics.tol`` delivers a run with its error estimate (``numerics.estimate =
"companions"``); the work–precision chart compares its cost with the cheapest hand-tuned
run of the same error, which has none. This benchmark runs those hand-tuned settings
(``examples/work_precision.py``'s, to its end times) in one process: as they are, with
the companions, and the chart's ``numerics.tol`` runs it is the cheapest hand-tuned
setting for, so that tol's cost splits into what the estimate costs on the best setting
(with estimate / without) and what tol's search for a setting adds (tol / with
estimate). Prints one line per setting: the walls and their ratios, the estimates, the
true errors (the semicircle's exact radius; the chart's references,
``OUT/reference_three_bumps.npz`` and ``reference_keyhole.npz``, their final points). The
keyhole's tol runs (21 minutes each) are not run again: their walls are read from the
chart's ``OUT/work_precision.csv``, another process.

Run::

    python benchmarks/known_cost.py [--out out/work_precision] [--long]

About 8 minutes; ``--long`` adds the keyhole's setting and three-bumps' check level (about
25 minutes more).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import csv
import importlib.util
import time
from pathlib import Path

import numpy as np

import ngslimb as nl
from ngslimb.verify.distance import hausdorff

ROOT = Path(__file__).resolve().parents[1]


def _chart():
    """examples/work_precision.py as a module (its settings and scenes' end times)."""
    spec = importlib.util.spec_from_file_location("work_precision", ROOT / "examples" / "work_precision.py")
    wp = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(wp)
    return wp


def cases(wp, out: Path, long: bool):
    """(case, scene, setting, error of a final boundary, the tol values it is the cheapest for, the chart's
    setting of those tol runs)."""
    semi = nl.scenes.load("semicircle").replace(t_end=wp.SEMI_T)
    bumps = nl.scenes.load("three-bumps").replace(t_end=wp.BUMPS_T)
    key = wp.keyhole_scene(bumps, wp.KEY_T)

    def against(label):
        path = out / f"reference_{label}.npz"
        if not path.exists():
            return lambda b: np.nan
        P = np.load(path)["fine_points"]
        return lambda b: hausdorff(b, P)

    g48 = {"M": 48, "n_axis": 20, **wp.TH2_AL, **wp.PER_STEP, **wp.GRADED, "integrator": "rk23", "dt": 2e-3}
    yield ("semicircle", semi, {"M": 16, "n_axis": 10, **wp.MOVING, "integrator": "rk45", "rtol": 1e-7, "dt": 0.05},
           wp.semicircle_error(semi), wp.TOLS_SEMI, {"M": 32, "n_axis": 20})
    bump_error, m48 = against("three_bumps"), {"M": 48, "n_axis": 20}
    yield "three-bumps", bumps, {**g48, "rtol": 1e-4}, bump_error, [1e-2, 3e-3], m48
    yield "three-bumps", bumps, {**g48, "M": 96, "rtol": 1e-4}, bump_error, [1e-3], m48
    yield "three-bumps", bumps, {**g48, "M": 192, "rtol": 1e-6}, bump_error, [1e-4], m48
    if long:
        yield "three-bumps", bumps, wp.REFERENCE_CHECK, bump_error, [1e-5], m48
        c96 = {"M": 96, "n_axis": 30, **wp.TH2_CT, **wp.PER_STEP, **wp.GRADED, "integrator": "rk23", "rtol": 1e-5,
               "dt": 1e-3}
        yield "keyhole", key, c96, against("keyhole"), wp.TOLS_KEY, None


def tol_walls(out: Path) -> dict:
    """{(case, tol): wall seconds} of the chart's numerics.tol runs (empty without its csv)."""
    path = out / "work_precision.csv"
    if not path.exists():
        return {}
    with path.open() as f:
        return {(r["case"], float(r["tol"])): float(r["wall_s"]) for r in csv.DictReader(f) if r["tol"] != "nan"}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/work_precision"), help="the chart's output directory")
    parser.add_argument("--long", action="store_true", help="also the keyhole's setting and three-bumps' check level")
    args = parser.parse_args(argv)
    wp = _chart()
    walls = tol_walls(args.out)

    def timed(scene):
        t0 = time.perf_counter()
        res = nl.simulate(scene)
        return res, time.perf_counter() - t0

    timed(nl.scenes.load("semicircle").replace(t_end=0.01))  # the first run in a process loads the libraries
    for case, scene, s, error, tols, tol_setting in cases(wp, args.out, args.long):
        sc = scene.with_values(wp.point(scene, s))
        plain, w_plain = timed(sc)
        est, w_est = timed(sc.with_values({"numerics.estimate": "companions"}))
        line = (f"{case}, {wp.describe(s)}: {plain.status}/{est.status}; {w_plain:.2f} s, with its estimate "
                f"{w_est:.2f} s ({w_est / w_plain:.2f}×); estimate {est.estimate.total[-1]:.3g}, error "
                f"{error(plain.final_boundary):.3g}")
        for t in tols:
            if tol_setting is not None:
                res, w = timed(scene.with_values(wp.point(scene, {**tol_setting, "tol": t})))
                how = f"estimate {res.estimate.total[-1]:.3g}, error {error(res.final_boundary):.3g}"
            elif (case, t) in walls:
                w, how = walls[(case, t)], "the chart's run"
            else:
                continue
            line += (f"; tol {t:g}: {w:.2f} s ({how}; {w / w_plain:.2f}× the setting, "
                     f"{w / w_est:.2f}× with its estimate)")
        print(line, flush=True)


if __name__ == "__main__":
    main()
