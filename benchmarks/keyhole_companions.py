"""The keyhole's spatial companions: why ``numerics.tol`` doubles M there.

The work–precision chart's case (c) (``examples/work_precision.py``: the keyhole outline,
M = 64 equal arcs, three-bumps' physics, to T = 0.1) in ``numerics.tol``'s accurate family
at its pilot's rtol (1e−3, atol 1e−5). ``numerics.estimate`` needs a coarser companion
that follows the run; where the slit the notch closes to is too fine for M/2 points, the
M/2 companion crosses itself and ``numerics.tol`` runs again on twice the points. A
companion on 3M/4 points, d(M, 3M/4) / ((4/3)^q − 1), would keep the pilot's M if it
followed the slit. Prints, for each companion (3M/4 and M/2, on the run's step times and,
where that fails, on halved ones, as the estimate does) and for the time companion (the
run's steps halved): how it ended, its wall time, its distance to the run at the end
(points to the quintic curve, ``ngslimb.accuracy.estimate``) and, with the chart's reference in
``--reference`` (``reference_keyhole.npz``), the true errors of the run and the companion.

Run::

    python benchmarks/keyhole_companions.py [--reference out/work_precision/reference_keyhole.npz]

About 10 minutes (2 cores, one process).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import dataclasses
from pathlib import Path

import numpy as np

import ngslimb as nl
from ngslimb.accuracy.estimate import _distances, fine_times, nominal_order
from ngslimb.accuracy.tol import FAMILY, PILOT_RTOL
from ngslimb.stepping.integrator import replay
from ngslimb.verify.distance import hausdorff

KEYHOLE = Path(__file__).resolve().parents[1] / "examples" / "outlines" / "keyhole.csv"
M, N_AXIS, T = 64, 20, 0.1


def keyhole(**values):
    """Case (c) of the chart in the accurate family at the pilot's rtol, every step saved."""
    sc = nl.scenes.load("three-bumps").with_values(
        {"shape.kind": "points", "shape.file": str(KEYHOLE), "shape.M": M, "shape.resample": True,
         "numerics.t_end": T, "numerics.n_axis": N_AXIS, **FAMILY, "numerics.rtol": PILOT_RTOL,
         "numerics.atol": PILOT_RTOL / 100, "output.save_every": 1, **values})
    return dataclasses.replace(sc, name="keyhole")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reference", type=Path,
                        default=Path("out/work_precision/reference_keyhole.npz"),
                        help="the chart's keyhole reference (its fine_points), for true errors if present")
    args = parser.parse_args(argv)
    ref = np.load(args.reference)["fine_points"] if args.reference.exists() else None

    def true(P):
        return f", {hausdorff(P, ref):.3g} from the reference" if ref is not None else ""

    scene = keyhole()
    res = nl.simulate(scene)
    print(f"run M = {M}, rtol = {PILOT_RTOL:g}: {res.status}, {res.nsteps} steps, {res.wall_time:.1f} s"
          f"{true(res.final_boundary) if res.status == 'finished' else ''}", flush=True)
    if res.status != "finished":
        return
    num = scene.compose()
    integ, q = num.integrator, nominal_order(num)
    base = {"numerics.t_end": float(res.t_all[-1]), "output.save_every": 1}
    for Mc in (3 * M // 4, M // 2):
        sc = scene.with_values({**base, "shape.M": Mc, "numerics.n_axis": max(2, round(N_AXIS * Mc / M))})
        for name, times in (("the run's steps", res.t_all), ("halved steps", fine_times(res.t_all))):
            c = nl.simulate(sc, integrator=replay(integ, times))
            line = f"  M = {Mc} on {name}: {c.status}, {c.wall_time:.1f} s"
            if c.status == "finished":
                d = float(_distances([res.final_boundary], [c.final_boundary])[0])
                line += (f"; d = {d:.3g}, spatial estimate d / ((M/{Mc})^{q} - 1) = {d / ((M / Mc) ** q - 1):.3g}"
                         f"{true(c.final_boundary)}")
                print(line, flush=True)
                break
            print(f"{line} ({c.message})", flush=True)
    c = nl.simulate(scene.with_values(base), integrator=replay(integ, fine_times(res.t_all)))
    line = f"  time companion (M = {M}, halved steps): {c.status}, {c.wall_time:.1f} s"
    if c.status == "finished":
        d = float(_distances([res.final_boundary], [c.final_boundary])[0])
        line += f"; time estimate {d / (1 - 2.0 ** -integ.order):.3g}{true(c.final_boundary)}"
    else:
        line += f" ({c.message})"
    print(line, flush=True)


if __name__ == "__main__":
    main()
