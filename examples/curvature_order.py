"""Convergence order of the curvature κ itself, for every curve representation in CURVES.

κ enters the surface-tension term of (24) and the normal ν the motion (27); both come
from a curve through the tracked points A0…AM (SPEC §3, ``ngslimb.curve.curvature``). This
example measures how fast κ converges as M grows, on the half-ellipse a = 1.5, b = 1
(x = a cos θ, y = b sin θ, θ ∈ [−π/2, π/2]), whose curvature is exact:

    κ(θ) = a b / (a² sin²θ + b² cos²θ)^{3/2}.

Three spacings of the points A_i = (a cos θ_i, b sin θ_i), s_i = i/M:

- ``equal-angle``: θ_i = −π/2 + π s_i (``shapes.half_ellipse``);
- ``smooth``: θ_i = −π/2 + π g(s_i), g(s) = s + 0.5 sin(2πs)/(2π); the angle step
  varies smoothly by a factor 3, largest at the ends (g − s is odd about both ends,
  so the spacing also stays smooth across the axis once Γ1 is reflected);
- ``jittered``: the equal-angle points with every odd interior θ_i moved on by a
  quarter step, so consecutive chords alternate in length 5 : 3 (a rough spacing).

For each M = 16, 32, 64, 128, 256 it takes the max |κ − κ_exact| at the nodes A_i,
and at u = 0.25, 0.5, 0.75 of every piece against the exact κ at the closest point of
the ellipse (Newton steps in θ), and fits the order as the least-squares slope of
log(error) against log M. Prints a markdown table and writes it, the errors per M,
and the construction time of each curve at M = 48 and 512, as CSV into ``--out``.

Run::

    python examples/curvature_order.py [--quick] [--out DIR]

About 1 s; ``--quick`` (M = 16, 32, 64, no timing) about 0.1 s.
"""

import argparse
import timeit
from pathlib import Path

import numpy as np

from ngslimb.curve.curvature import CURVES
from ngslimb.curve.shapes import half_ellipse
from ngslimb.output.tables import write_csv
from ngslimb.verify import exact
from ngslimb.verify.convergence import fitted_order, markdown_table

# Parameters
A, B = 1.5, 1.0
MS = (16, 32, 64, 128, 256)
MS_QUICK = (16, 32, 64)
U_INTERIOR = (0.25, 0.5, 0.75)


def spacing_theta(case, M):
    """The angles θ_0 … θ_M of the points for one spacing case."""
    s = np.arange(M + 1) / M
    if case == "smooth":
        s = s + 0.5 * np.sin(2 * np.pi * s) / (2 * np.pi)
    elif case == "jittered":
        s[1:-1:2] += 0.25 / M
    return -np.pi / 2 + np.pi * s


def ellipse_points(case, M):
    """The points A0…AM, shape (M + 1, 2), and their angles θ_i for one spacing case."""
    theta = spacing_theta(case, M)
    if case == "equal-angle":
        return half_ellipse(M, a=A, b=B).points, theta
    return exact.ellipse_points(theta, A, B), theta


def curvature_errors(cls, case, M):
    """Max curvature error of curve class `cls` at the nodes and inside the pieces."""
    P, theta = ellipse_points(case, M)
    curve = cls(P)
    err_nodes = np.abs(curve.kappa - exact.kappa_exact(theta, A, B)).max()
    i = np.repeat(np.arange(M), len(U_INTERIOR))
    u = np.tile(U_INTERIOR, M)
    # The curve point is off the ellipse by the interpolation error: compare with κ at
    # the closest ellipse point, starting Newton from θ interpolated along the chord.
    th = exact.closest_theta(curve.point(i, u), (1 - u) * theta[i] + u * theta[i + 1], A, B)
    err_inside = np.abs(curve.curvature(i, u) - exact.kappa_exact(th, A, B)).max()
    return err_nodes, err_inside


def construction_time(cls, M, number=20, repeat=5):
    """Best time (s) to build `cls` through the equal-angle half-ellipse with M chords."""
    P = half_ellipse(M, a=A, b=B).points
    return min(timeit.repeat(lambda: cls(P), number=number, repeat=repeat)) / number


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="M = 16, 32, 64 and no timing")
    ap.add_argument("--out", default="out/curvature_order")
    args = ap.parse_args(argv)
    Ms = np.array(MS_QUICK if args.quick else MS)

    # Run: every representation in the registry, every spacing
    rows, per_M = [], []
    for name, cls in CURVES.items():
        for case in ("equal-angle", "smooth", "jittered"):
            errs = np.array([curvature_errors(cls, case, M) for M in Ms])
            rows.append({
                "curve": name, "case": case,
                "order_nodes": -fitted_order(Ms, errs[:, 0]), "order_interior": -fitted_order(Ms, errs[:, 1]),
                "err_nodes": errs[-1, 0], "err_interior": errs[-1, 1], "M": int(Ms[-1]),
                "errors": errs,
            })
            per_M += [{"curve": name, "case": case, "M": int(M), "err_nodes": e[0], "err_interior": e[1]}
                      for M, e in zip(Ms, errs, strict=False)]

    # Check: the table
    print(f"Curvature order on the half-ellipse a = {A}, b = {B}, M = {', '.join(map(str, Ms))}\n")
    print(markdown_table(
        ["curve", "spacing", "order at nodes", "order inside pieces", f"error at nodes, M = {Ms[-1]}",
         f"error inside, M = {Ms[-1]}"],
        [[r["curve"], r["case"], f"{r['order_nodes']:.2f}", f"{r['order_interior']:.2f}", f"{r['err_nodes']:.2e}",
          f"{r['err_interior']:.2e}"] for r in rows]))

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    fields = ["curve", "case", "order_nodes", "order_interior", "M", "err_nodes", "err_interior"]
    write_csv(out / "curvature_order.csv", rows, fields)
    write_csv(out / "curvature_errors.csv", per_M, ["curve", "case", "M", "err_nodes", "err_interior"])

    # Cost of building each curve (once per time step in a run)
    if not args.quick:
        times = [{"curve": name, "M": M, "ms": 1e3 * construction_time(cls, M)}
                 for name, cls in CURVES.items() for M in (48, 512)]
        print("\n" + markdown_table(["curve", "M", "construction (ms)"],
                                    [[t["curve"], str(t["M"]), f"{t['ms']:.3f}"] for t in times]))
        write_csv(out / "construction_time.csv", times, ["curve", "M", "ms"])
    print(f"\nwrote {out}/curvature_order.csv, curvature_errors.csv")
    return rows


if __name__ == "__main__":
    main()
