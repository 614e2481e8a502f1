"""Continuous against discontinuous pressure: MINI and Taylor–Hood against Crouzeix–Raviart and Scott–Vogelius.

The elements (``numerics.element``): MINI (P1 + bubble / P1, the paper's), Taylor–Hood
Pk/Pk−1 ("TH2", "TH3"), the conforming Crouzeix–Raviart element (P2 + bubble / P1
discontinuous, "CR2") and Scott–Vogelius Pk / Pk−1 discontinuous on the Alfeld split
mesh ("SV2", "SV3"), on the polygon and (curved = true, the quintic spline with κ at
quadrature points) on the curved Γ1. Per element:

1. **Mass balance of one solve**, on the paper's bud at t = 0 (M = 48, 20 axis edges,
   S = 2): the local defect max_K |∫_K div v_h − ∫_K S| / max_K ∫_K S, the global
   one (∫_Γ1 v_h·n − ∫_Ω S) / ∫_Ω S, and ‖div v_h − S‖ / ‖S‖ (``ngslimb.verify.balance``).
2. **Area balance of runs.** The tracked polygon moves by (27), A_i' = (v_h(A_i)·ν_i) ν_i,
   not with the flux: the rate at which (27) changes its area, against S |Ω_h|, is the
   space part of the area balance (``balance.motion_area_rate``; zero on the
   semicircle, whose velocity is exact). Runs: the paper's semicircle (M = 32, Euler,
   Δt = 5e−3, T = 0.5) and the bud (M = 48, Euler, Δt = 1e−4, 200 steps to T = 0.02),
   each also with RK4 at Δt = 0.01 and 5e−4 (the time integrator's part then far below
   the Euler runs'): |area − area_expected| / area at T for both, and the largest rate
   defect of (27) over the RK4 run's states; on the polygon the same RK4 runs with
   ``motion = "flux"`` (``ngslimb.stepping.motion``), whose rate defect is round-off.
3. **Cost**: ms per step of those runs (every step remeshed), and unknowns.
4. **Inf-sup constant** β_h (``ngslimb.verify.infsup``: the smallest generalised eigenvalue of
   the Schur complement, velocities constrained by the multiplier) on the semicircle,
   M = 8, 16, 32, 64.

The spatial orders of these elements are in examples/convergence_space.py (cases
``cr2-*``, ``sv2-*``, ``sv3-*``), their accuracy against cost in examples/work_precision.py.

Prints markdown tables and writes ``pressure_elements.csv`` (one row per element),
``pressure_elements_infsup.csv`` into ``--out`` (default ``out/pressure_elements``).

Run::

    python examples/pressure_elements.py [--quick] [--out DIR]

About 11 minutes on 2 cores (7 of them SV3's runs); ``--quick`` (the four elements on
the polygon, shorter runs, β_h at M = 8, 16, 32) about 15 s.
"""

import argparse
import os
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

import ngslimb as nl
from ngslimb.fem.element import ELEMENTS
from ngslimb.mesh.domain import MeshSettings, matched_n_axis, mesh_domain
from ngslimb.output.tables import write_csv
from ngslimb.simulation.observers import Observer
from ngslimb.stepping.motion import MOTIONS
from ngslimb.verify.balance import divergence_error, flux_balance, local_mass_balance, motion_area_rate
from ngslimb.verify.convergence import fitted_order, markdown_table
from ngslimb.verify.infsup import infsup_constant

# Parameters
CQ = {"numerics.curved": True, "numerics.curvature": "quintic", "numerics.kappa_at": "quadrature"}
SETTINGS = {
    "MINI": {"numerics.element": "mini"},
    "TH2": {"numerics.element": "taylor-hood"},
    "CR2": {"numerics.element": "crouzeix-raviart"},
    "SV2": {"numerics.element": "scott-vogelius"},
    "TH2 curved": {"numerics.element": "taylor-hood", **CQ},
    "CR2 curved": {"numerics.element": "crouzeix-raviart", **CQ},
    "SV2 curved": {"numerics.element": "scott-vogelius", **CQ},
    "TH3 curved": {"numerics.element": "taylor-hood", "numerics.order": 3, **CQ},
    "SV3 curved": {"numerics.element": "scott-vogelius", "numerics.order": 3, **CQ},
}
QUICK = ("MINI", "TH2", "CR2", "SV2")
BUMPS_T, BUMPS_T_QUICK = 0.02, 0.002
SEMI_T_QUICK = 0.1
# The time integrator's part made negligible: RK4 with steps whose time error is far below
# the Euler runs' (an adaptive pair at a tight tolerance would fight the remeshing's
# round-off: every new mesh perturbs the right-hand side by ~1e-9).
RK4 = {"semi": {"numerics.integrator": "rk4", "numerics.dt": 0.01},
       "bumps": {"numerics.integrator": "rk4", "numerics.dt": 5e-4}}
INFSUP_MS, INFSUP_MS_QUICK = (8, 16, 32, 64), (8, 16, 32)


class _RateDefect(Observer):
    """The largest |d|Ω_h|/dt of the motion / (S |Ω_h|) − 1| over the states of a run (constant S)."""

    def __init__(self, S: float, motion: str = "nodal"):
        self.S, self.motion, self.worst = S, MOTIONS.lookup(motion), 0.0

    def frame(self, frame):
        sol = frame.solution
        if sol is None:
            return
        b = frame.boundary
        V = self.motion.velocity(sol, b, b.curve(frame.curve).normal)
        self.worst = max(self.worst, abs(motion_area_rate(b.points, V) / (self.S * b.area) - 1))


def _fmt(x: float) -> str:
    return "–" if np.isnan(x) else f"{x:.1e}"


def _area_defect(res) -> float:
    return float(abs(res.area[-1] - res.area_expected[-1]) / res.area[-1])


def runs(name, values, quick):
    """The paper's two runs and their RK4 twins (nodal and, on the polygon, flux motion) for one setting: a CSV row."""
    row = {"setting": name, "element": values["numerics.element"], "order": values.get("numerics.order", 0),
           "curved": bool(values.get("numerics.curved", False))}
    semi = nl.scenes.load("semicircle").with_values(values)
    bumps = nl.scenes.load("three-bumps").with_values({**values, "numerics.t_end": BUMPS_T_QUICK if quick else BUMPS_T})
    if quick:
        semi = semi.with_values({"numerics.t_end": SEMI_T_QUICK})
    for case, sc in (("semi", semi), ("bumps", bumps)):
        euler = nl.simulate(sc)
        rate = _RateDefect(sc.physics["S"])
        tight = nl.simulate(sc.with_values(RK4[case]), observers=[rate])
        for r in (euler, tight):
            if not r.success:
                raise RuntimeError(f"{name} {case}: {r.message}")
        row.update({f"{case}_ms_per_step": euler.ms_per_step, f"{case}_steps": euler.nsteps,
                    f"{case}_area_euler": _area_defect(euler), f"{case}_area_rk4": _area_defect(tight),
                    f"{case}_rate_defect": rate.worst})
        # The flux motion (polygon only): the space part of the area balance gone.
        row[f"{case}_area_rk4_flux"] = row[f"{case}_rate_defect_flux"] = float("nan")
        if not row["curved"]:
            rate_f = _RateDefect(sc.physics["S"], "flux")
            flux = nl.simulate(sc.with_values({**RK4[case], "numerics.motion": "flux"}), observers=[rate_f])
            if not flux.success:
                raise RuntimeError(f"{name} {case}, flux motion: {flux.message}")
            row[f"{case}_area_rk4_flux"], row[f"{case}_rate_defect_flux"] = _area_defect(flux), rate_f.worst
        if case == "semi":
            R = np.exp(sc.physics["S"] * euler.t[-1] / 2)
            row["semi_end_error"] = float(abs(np.abs(euler.final_boundary[[0, -1], 1]).max() - R))
    return row


def one_solve(name, values):
    """Mass balance of the bud's first solve: local, global, pointwise."""
    sc = nl.scenes.load("three-bumps").with_values(values)
    num, ph = sc.compose(), sc.make_physics()
    dom = num.make_mesher().domain(sc.make_boundary())
    sol = num.make_solver(ph).solve(dom)
    defect, scale = local_mass_balance(sol, ph)
    return {"local_balance": float(np.abs(defect).max() / scale.max()), "flux_balance": abs(flux_balance(sol, ph)),
            "div_error": divergence_error(sol, ph), "unknowns": sol.spaces.X.ndof, "triangles": dom.ntri}


def infsup_row(name, values, Ms):
    """β_h on the semicircle at each M (the setting's element, order and geometry)."""
    el = ELEMENTS.lookup(values["numerics.element"])
    k = el.order_of(values.get("numerics.order", 0))
    curved = bool(values.get("numerics.curved", False))
    betas = []
    for M in Ms:
        b = nl.shapes.semicircle(M=M)
        dom = mesh_domain(b, MeshSettings(n_axis=matched_n_axis(b, at_least=2), whole_chords=True, split=el.split,
                                          geometry_order=el.geometry_order(k, curved), curve="quintic"))
        betas.append(infsup_constant(dom, el.name, k))
    return {"setting": name, **{f"beta_M{M}": b for M, b in zip(Ms, betas, strict=True)},
            "slope": fitted_order(np.pi / np.array(Ms), betas)}


def main(argv=None):
    """Run the comparison, print the tables, write the CSV files; returns ``{"rows", "infsup", "seconds"}``."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="the four elements on the polygon, shorter runs")
    ap.add_argument("--out", default="out/pressure_elements")
    args = ap.parse_args(argv)
    names = QUICK if args.quick else tuple(SETTINGS)
    Ms = INFSUP_MS_QUICK if args.quick else INFSUP_MS
    t0 = time.perf_counter()

    # Run
    rows, infsup = [], []
    for name in names:
        values = SETTINGS[name]
        t1 = time.perf_counter()
        rows.append({**runs(name, values, args.quick), **one_solve(name, values)})
        infsup.append(infsup_row(name, values, Ms))
        print(f"  {name}: {time.perf_counter() - t1:.1f} s", flush=True)
    seconds = time.perf_counter() - t0

    # Check: the tables
    print("\n## Mass balance of one solve (the bud at t = 0, M = 48, S = 2)\n")
    print(markdown_table(["element", "unknowns", "local max_K |∫_K div v_h − S| / ∫_K S", "global (flux)",
                          "‖div v_h − S‖ / ‖S‖"],
                         [[r["setting"], str(r["unknowns"]), f"{r['local_balance']:.1e}", f"{r['flux_balance']:.1e}",
                           f"{r['div_error']:.1e}"] for r in rows]))
    T_b = BUMPS_T_QUICK if args.quick else BUMPS_T
    print("\n## Runs: ms per step, and the area balance |area − expected| / area at T (Euler; RK4, Δt = 0.01 "
          "and 5e-4) and the largest rate defect of (27) over the RK4 states\n")
    print(markdown_table(
        ["element", "semicircle ms/step", "end-point error", "area (Euler)", "area (RK4)",
         f"bud ms/step (T = {T_b:g})", "area (Euler)", "area (RK4)", "rate defect of (27)", "area (RK4, flux)",
         "rate defect (flux)"],
        [[r["setting"], f"{r['semi_ms_per_step']:.1f}", f"{r['semi_end_error']:.1e}", f"{r['semi_area_euler']:.1e}",
          f"{r['semi_area_rk4']:.1e}", f"{r['bumps_ms_per_step']:.1f}", f"{r['bumps_area_euler']:.1e}",
          f"{r['bumps_area_rk4']:.1e}", f"{r['bumps_rate_defect']:.1e}", _fmt(r["bumps_area_rk4_flux"]),
          _fmt(r["bumps_rate_defect_flux"])] for r in rows]))
    print("\n## Inf-sup constant β_h on the semicircle (velocities constrained by the multiplier)\n")
    print(markdown_table(["element", *(f"M = {M}" for M in Ms), "slope in h"],
                         [[r["setting"], *(f"{r[f'beta_M{M}']:.3f}" for M in Ms), f"{r['slope']:+.2f}"]
                          for r in infsup]))

    # Output
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_csv(out / "pressure_elements.csv", rows)
    write_csv(out / "pressure_elements_infsup.csv", infsup)
    print(f"\nwrote {out / 'pressure_elements.csv'}, pressure_elements_infsup.csv ({seconds:.0f} s)")
    return {"rows": rows, "infsup": infsup, "seconds": seconds}


if __name__ == "__main__":
    main()
