"""Time convergence of every integrator in ``INTEGRATORS``: error at T against Δt.

The boundary motion (12), dA_i/dt = (v_h(A_i)·ν_i) ν_i, is an ODE in the points
A0…AM whose right-hand side is one remesh and one Stokes solve (18)–(25). This
example measures the time error alone, on two cases:

(a) the expanding semicircle (SPEC §4.1, MINI, M = 32, 20 edges on Γ2) to T = 0.5,
    against the exact R(T) = R0 e^{ST/2}. Its discrete velocity is exact (SPEC §4.3),
    so the error is the integrator's: the end-point error max(|y0|, |yM|) − R(T) in
    absolute value and the max radial error max_i | |A_i| − R(T) |. Forward Euler
    (27) must give R0 (1 + SΔt/2)^N to round-off.
(b) the non-convex bud (SPEC §4.2, the paper's M = 48, MINI, 20 edges on Γ2) to
    T = 0.02, against a reference run with RK4 at a Δt 4 times smaller than the
    finest one below, on the same spatial discretisation (the same M, so the points
    correspond): the error is max_i |A_i − A_i^ref|. The Δt stay inside forward
    Euler's stability limit (it fails from Δt ≈ 5e−3 on this mesh, SPEC §4.3).

Fixed-step integrators run at Δt halved from level to level; the fitted order is
the least-squares slope of log error against log Δt. The adaptive pairs (rk23, rk45)
choose their own steps: they run at several tolerances (rtol, atol = rtol / 10) and
their order is fitted against the number of Stokes solves, the cost of a run
(err ∝ solves^−p; for a fixed-step method this p is its order as well).

What to look at: on (a) every fixed-step scheme shows its order (fitted 0.97, 1.97,
2.97, 3.97 for euler, heun, ssprk3, rk4) and rk45 reaches 4e−10 in 49 solves. On (b)
they do not: each solve meshes the points anew, and Netgen's mesh changes as the
points move (in the reference run its size changes in 208 of 320 steps), so the
right-hand side is only piecewise smooth, with jumps of the size of the spatial
error. Measured: fitted orders 1.4 (euler) to 2.1 (rk4), no error below about 1e−5
at Δt = 2.5e−4, and runs that straddle a mesh change differently land about 8e−4
apart, even rk45 at rtol = 1e−6. Beyond that level a smaller Δt or a higher order
buys nothing; the spatial error (far larger, see work_precision.py) is what to reduce.

Prints a markdown table per case and the fitted orders; writes
``convergence_time.csv`` (one row per run) and ``convergence_time_orders.csv`` into
``--out`` (default ``out/convergence_time``).

Run::

    python examples/convergence_time.py [--quick] [--out DIR] [--workers N]

About 2 minutes on 2 cores (110 s, 4700 Stokes solves). ``--quick`` (for the tests,
about 5 s): the semicircle at M = 16 on the moving mesh (its velocity is exact on any
mesh, so the fixed-step errors are those of M = 32 remeshed every step, to all printed
digits, at a seventh of the cost of a solve; the adaptive pairs' steps depend a little
on M through their error norm), three Δt levels and three tolerances per pair (a
decade looser for the order-2 pair, so that it takes tens of steps like the others,
not a thousand); the bud to T = 0.001, two steps of 5e-4, against RK4 at half that step.
"""

import argparse
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np

import ngslimb as nl
from ngslimb.output.tables import write_csv
from ngslimb.stepping.integrator import INTEGRATORS
from ngslimb.studies.grid import Grid
from ngslimb.studies.pointrun import final_boundary
from ngslimb.verify.convergence import fitted_order_or_nan, markdown_table
from ngslimb.verify.exact import euler_semicircle_radius, radial_error, semicircle_exact

# Parameters
SEMI_T = 0.5
SEMI_DTS = (0.1, 0.05, 0.025, 0.0125)
SEMI_DTS_QUICK = (0.125, 0.0625, 0.03125)  # 4, 8, 16 steps to T = 0.5
SEMI_RTOLS = (1e-4, 1e-5, 1e-6, 1e-7, 1e-8)
SEMI_RTOLS_QUICK = (1e-4, 1e-5, 1e-6)
SEMI_RTOLS_QUICK_LOW = (1e-3, 1e-4, 1e-5)  # pairs of order <= 2 (ex12: 1000 steps at rtol 1e-7)
SEMI_QUICK = {"shape.M": 16, "numerics.n_axis": 10, "numerics.remesh": "when-needed"}
BUMPS_T, BUMPS_T_QUICK = 0.02, 0.001
BUMPS_DTS = (2e-3, 1e-3, 5e-4, 2.5e-4)
BUMPS_DTS_QUICK = (5e-4,)
BUMPS_RTOLS = (1e-3, 1e-4, 1e-5, 1e-6)
BUMPS_RTOLS_QUICK = (1e-4,)
REF_INTEGRATOR, REF_FACTOR = "rk4", 4  # reference: RK4 at min(Δt) / REF_FACTOR
REF_FACTOR_QUICK = 2
FIELDS = ["case", "integrator", "order", "adaptive", "dt", "rtol", "atol", "nsteps", "nsolves", "wall_s",
          "status", "error", "radial_error"]


def _run(scene, name, dt, rtol=None):
    kw = {} if rtol is None else {"rtol": rtol, "atol": rtol / 10}
    return nl.simulate(scene, integrator=name, dt=dt, **kw)


def _sweep(case, scene, dts, rtols, error, dt_first, workers=0):
    """Every integrator of the registry on `scene`; ``error(result) -> (error, radial or nan)``.

    `rtols`: the tolerances of the adaptive pairs, or ``rtols(cls)`` giving them per pair.
    The runs are one sweep (``ngslimb.sweep``): here, or on `workers` Dask processes.
    """
    levels = []
    for name, cls in INTEGRATORS.items():
        tols = rtols(cls) if callable(rtols) else rtols
        levels += [(name, cls, dt_first, r) for r in tols] if cls.adaptive else [(name, cls, dt, None) for dt in dts]
    points = [{"numerics.integrator": name, "numerics.dt": dt,
               **({} if rtol is None else {"numerics.rtol": rtol, "numerics.atol": rtol / 10})}
              for name, _, dt, rtol in levels]
    runs = nl.sweep(scene, Grid(table=points), workers=workers, collect=final_boundary, progress=False).rows
    rows = []
    for (name, cls, dt, rtol), r in zip(levels, runs, strict=True):
        ok = r["status"] == "finished"
        err, rad = error(SimpleNamespace(final_boundary=r["final_boundary"])) if ok else (np.nan, np.nan)
        rows.append({
            "case": case, "integrator": name, "order": cls.order, "adaptive": cls.adaptive,
            "dt": dt if not cls.adaptive else np.nan, "rtol": rtol if rtol else np.nan,
            "atol": rtol / 10 if rtol else np.nan, "nsteps": r.get("steps", 0), "nsolves": r.get("solves", 0),
            "wall_s": r.get("wall_time_s", np.nan), "status": r["status"], "error": err, "radial_error": rad,
            "final_boundary": r.get("final_boundary"),
        })
        if not ok:
            print(f"  {case} {name} dt={dt:g} rtol={rtol}: {r['status']}: {r['message']}")
    return rows


def _orders(rows):
    """Fitted order per (case, integrator): against Δt (fixed step) or 1 / solves (adaptive)."""
    out = {}
    for case in dict.fromkeys(r["case"] for r in rows):
        out[case] = {}
        for name, cls in INTEGRATORS.items():
            rs = [r for r in rows if r["case"] == case and r["integrator"] == name]
            err = [r["error"] for r in rs]  # failed runs (NaN) are left out of the fit
            if cls.adaptive:
                out[case][name] = -fitted_order_or_nan([r["nsolves"] for r in rs], err)
            else:
                out[case][name] = fitted_order_or_nan([r["dt"] for r in rs], err)
    return out


def _table(rows, orders, case, title):
    print(f"\n### {title}\n")
    rad = case == "semicircle"
    header = ["integrator", "order", "Δt", "rtol", "steps", "solves", "error at T"]
    header += (["max radial error"] if rad else []) + ["wall (s)"]
    cells = []
    for r in rows:
        if r["case"] != case:
            continue
        cells.append([r["integrator"], str(r["order"]), "adaptive" if r["adaptive"] else f"{r['dt']:g}",
                      f"{r['rtol']:g}" if r["adaptive"] else "", str(r["nsteps"]), str(r["nsolves"]),
                      f"{r['error']:.3e}"] + ([f"{r['radial_error']:.3e}"] if rad else []) + [f"{r['wall_s']:.2f}"])
    print(markdown_table(header, cells))
    print("\n" + markdown_table(
        ["integrator", "order (theory)", "observed order", "fitted against"],
        [[name, str(cls.order), f"{orders[case][name]:.2f}", "Stokes solves" if cls.adaptive else "Δt"]
         for name, cls in INTEGRATORS.items()]))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer, cheaper levels, the bud to T = 0.001 (for the tests)")
    ap.add_argument("--workers", type=int, default=0,
                    help="run the levels on N Dask worker processes (ngslimb.sweep; default 0: one after another)")
    ap.add_argument("--out", default="out/convergence_time")
    args = ap.parse_args(argv)
    quick = args.quick
    wall0 = time.perf_counter()

    # (a) The semicircle, exact
    semi = nl.scenes.load("semicircle").replace(t_end=SEMI_T)
    if quick:
        semi = semi.with_values(SEMI_QUICK)
    R0, S = semi.shape["R0"], semi.physics["S"]
    R_T = float(semicircle_exact(SEMI_T, R0, S)["R"])

    def semi_error(res):
        b = res.final_boundary
        return abs(max(abs(b[0, 1]), abs(b[-1, 1])) - R_T), radial_error(b, R_T)

    def quick_rtols(cls):
        return SEMI_RTOLS_QUICK_LOW if cls.order <= 2 else SEMI_RTOLS_QUICK

    rows = _sweep("semicircle", semi, SEMI_DTS_QUICK if quick else SEMI_DTS,
                  quick_rtols if quick else SEMI_RTOLS, semi_error, dt_first=0.05, workers=args.workers)

    # Check: forward Euler on the semicircle is R0 (1 + SΔt/2)^N exactly (SPEC §4.3)
    euler_dev = max(radial_error(r["final_boundary"], euler_semicircle_radius(R0, S, r["dt"], r["nsteps"]))
                    for r in rows if r["integrator"] == "euler")

    # (b) The non-convex bud against a fine RK4 run on the same spatial discretisation
    T_b = BUMPS_T_QUICK if quick else BUMPS_T
    dts_b = BUMPS_DTS_QUICK if quick else BUMPS_DTS
    bumps = nl.scenes.load("three-bumps").replace(t_end=T_b)
    dt_ref = min(dts_b) / (REF_FACTOR_QUICK if quick else REF_FACTOR)
    ref = _run(bumps, REF_INTEGRATOR, dt_ref)
    if not ref.success:
        raise RuntimeError(f"reference run failed: {ref.message}")
    P_ref = ref.final_boundary
    # Each solve meshes anew (SPEC §3): where the mesh changes, the right-hand side jumps by
    # about the spatial error, which caps the time order on cases whose velocity is not exact.
    mesh_changes = int(np.count_nonzero(np.diff(ref.mesh_vertices) | np.diff(ref.mesh_triangles)))

    def bumps_error(res):
        return float(np.linalg.norm(res.final_boundary - P_ref, axis=1).max()), np.nan

    rows += _sweep("three-bumps", bumps, dts_b, BUMPS_RTOLS_QUICK if quick else BUMPS_RTOLS, bumps_error,
                   dt_first=1e-3, workers=args.workers)
    orders = _orders(rows)

    # Report
    print(f"# Time convergence, integrators {', '.join(INTEGRATORS)}")
    _table(rows, orders, "semicircle",
           f"(a) semicircle, MINI, M = {semi.shape['M']}{', moving mesh' if quick else ''}, T = {SEMI_T}: "
           f"error |max(|y0|, |yM|) − R0 e^(ST/2)|")
    print(f"\nforward Euler against R0 (1 + SΔt/2)^N: max deviation {euler_dev:.1e} (SPEC §4.3: round-off)")
    _table(rows, orders, "three-bumps",
           f"(b) three-bumps, MINI, M = {bumps.shape['M']}, T = {T_b}: error max_i |A_i − A_i^ref|, "
           f"reference {REF_INTEGRATOR} Δt = {dt_ref:g} ({ref.nsolves} solves, {ref.wall_time:.1f} s)")
    print(f"\nthe reference's mesh changed size (vertices or triangles) in {mesh_changes} of its {ref.nsteps} steps")

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_csv(out / "convergence_time.csv", rows, FIELDS)
    write_csv(out / "convergence_time_orders.csv",
               [{"case": c, "integrator": n, "order": INTEGRATORS[n].order, "adaptive": INTEGRATORS[n].adaptive,
                 "observed_order": o, "fitted_against": "solves" if INTEGRATORS[n].adaptive else "dt"}
                for c, d in orders.items() for n, o in d.items()],
               ["case", "integrator", "order", "adaptive", "observed_order", "fitted_against"])
    wall = time.perf_counter() - wall0
    print(f"\nwrote {out}/convergence_time.csv, convergence_time_orders.csv; {wall:.0f} s in all")
    return {"rows": rows, "orders": orders, "euler_deviation": euler_dev, "reference": ref,
            "mesh_changes": mesh_changes, "wall_time": wall}


if __name__ == "__main__":
    main()
