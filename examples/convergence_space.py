"""Spatial convergence of one Stokes solve (18)–(25): every element × geometry × curvature option.

The semicircle of SPEC §4.1 cannot measure spatial accuracy: its velocity is linear and
lies in every velocity space (§4.3). This example uses two cases whose velocity does not.

**1. Half-ellipse against a converged reference.** Γ1 = (a cos θ, b sin θ), a = 1.5,
b = 1, θ ∈ [−π/2, π/2], M equal-angle chords (``shapes.half_ellipse``); μ = 1, S = 2,
γ = 1, f = 0. The error is max_i |v_h(A_i)·ν_i − v_ref(A_i)·ν_ref(A_i)| over A0…AM,
with ν_i the normal of the case's own boundary representation (the one the motion
(27) would use) and ν_ref the exact normal. The reference is Taylor–Hood P3/P2 with a
P3 multiplier on a mesh of geometry order 3 fitted to the exact ellipse (the
:class:`ngslimb.verify.exact.ExactEllipse` curve, also its curvature, at quadrature points) at M = 256
(``--quick``: 128); the points of every level M are points of the reference, since
M divides M_ref. Its uncertainty is stated as the difference to the same scheme at
M_ref / 2 (a bound: the scheme converges at order ≈ 4, so the true error of the
reference is about 16 times smaller).

**2. Manufactured solution on the unit semicircle** (one solve per M, no time stepping;
``ngslimb.verify.exact.mms_*``). With μ = 1, γ = 1 and E = e^{y/2}, c = cos x, s = sin x:

    v  = h (x, y),  h = cos(x) e^{y/2}                    (radial: v·τ = 0 on Γ1, v1 = 0 on Γ2)
    S  = div v = E [(2 + y/2) c − x s]                     (> 0.2 on the half disc)
    p  = γ + (1 − x² − y²) sin(x + 2y)                     (p = γκ = γ on Γ1, κ = 1)
    f  = −μ Δv + ∇p − (μ/3) ∇S,   the solver adds (μ/3)∇S itself (6), with
         Δv = E (−2s − (3/4) x c,  c (1 − (3/4) y)),
         ∇p = −2 (x, y) sin(x + 2y) + (1 − x² − y²) cos(x + 2y) (1, 2),
         ∇S = E (−(3 + y/2) s − x c,  (3/2 + y/4) c − (x/2) s).

h is even in x, so the natural condition (11), ∂v2/∂x − ∂v1/∂y = y h_x − x h_y = 0, holds
on x = 0; on Γ1 the natural condition of the curl–div form, p − μ div v + μS = γκ, is
p = γκ. So the data enter through S, f and γ alone, with no extra boundary terms.
Errors: max_i |v_h(A_i)·ν_i − v(A_i)·ν(A_i)| and the L2 error ‖v_h − v‖ over Ω_h (the
polygonal or curved mesh domain as it is; v is smooth on a neighbourhood of Ω).

The cases (``CASES``, labelled element-geometry-curvature-κ): MINI on the polygon with
κ at the nodes (the paper's P1 interpolant of κ_i) and at quadrature points, each for the
paper's spline and the quintic spline; MINI on tangent-matched rational quadratics
(``conic``: ``fit=False``) and on the mesh fitted to the curve (``fitted``: Γ1 follows
the curve itself); Taylor–Hood P2 on the polygon (paper's spline and κ at nodes, or
quintic at quadrature points), conic, and fitted (κ at nodes or quadrature points);
Taylor–Hood P3 conic, and fitted with the spline, the quintic (κ at nodes or quadrature
points) and the exact curve. Geometry order = velocity order (2 for MINI).

Every level uses n_axis = max(2, round(M |Γ2| / |Γ1|)) edges on Γ2, so the whole mesh
refines with M (n_axis = 20 for the semicircle at the paper's M = 32); h = |Γ1| / M.
Orders are the least-squares slopes of log(error) against log(h).

What to look at (full run, orders half-ellipse v·ν / manufactured v·ν / manufactured L2):
the paper's MINI is second order (1.90 / 2.02 / 2.16), and neither the quintic nor
quadrature-point κ changes that. The polygon caps Taylor–Hood P2 at 2 (2.16–2.38 /
2.02 / 1.99); curved, P2 reaches 3 (2.95 / 2.87 / 3.31), fitted or conic alike. P3 is
capped at 3 by the conics' normal (2.99 / 2.97 / 3.66) and by the paper's spline
(3.02 / 2.98 / 3.56); fitted with the quintic or the exact curve it is fourth order
(4.60 and 4.11 / 3.87 / 3.98; half-ellipse errors 2.2e-5 … 4.7e-9). κ at the nodes (the P1
interpolant) caps every element at 2 on the ellipse (TH3: 1.93); on the circle κ = 1
is constant, so there the manufactured problem sees the element and the geometry only.

Prints markdown tables (errors per case and M; fitted orders) and writes
``convergence_space.csv`` (one row per problem × case × M: element, order, geometry,
curvature, kappa_at, M, h, dofs, errors, seconds of the mesh and of the solve) and
``convergence_space_orders.csv`` into ``--out``.

Run::

    python examples/convergence_space.py [--quick] [--out DIR] [--workers N]

About 2.5 minutes on 2 cores one solve after another (148 s; M = 16, 32, 64, 128,
reference M = 256), 118 s with ``--workers 2`` (the levels of every case on the sweep
engine; the same errors; the reference, solved first, and the largest SV3 solves bound
it);
``--quick`` (M = 16, 32, 64, reference M = 128, the 8 cases of ``QUICK_CASES``) about 5 s.
"""

import argparse
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

# The factorisations here are small (at most 0.3 M dofs): threaded OpenBLAS adds only
# overhead, and on a loaded 2-core machine it made UMFPACK up to 20 times slower
# (measured). Run as a script, this keeps BLAS single-threaded from the start;
# `main` also switches it at run time (`ngslimb.fem.threads.single_blas_thread`), for
# callers that imported NGSolve first.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import ngsolve as ng
import numpy as np

from ngslimb import Physics, StokesSolver, mesh_domain
from ngslimb.curve.shapes import half_ellipse, semicircle
from ngslimb.fem.element import ELEMENTS
from ngslimb.fem.threads import single_blas_thread
from ngslimb.mesh.domain import matched_n_axis
from ngslimb.output.tables import write_csv
from ngslimb.verify.convergence import fitted_order, markdown_table
from ngslimb.verify.exact import ExactEllipse, mms_coefficients, mms_velocity

# Parameters
A, B = 1.5, 1.0  # semi-axes of the half-ellipse
MU, S_ELLIPSE, GAMMA = 1.0, 2.0, 1.0
MS, M_REF = (16, 32, 64, 128), 256
MS_QUICK, M_REF_QUICK = (16, 32, 64), 128
#: Quadrature order of the L2 error (exact data are smooth, not polynomial).
L2_ORDER = 12


_SHORT = {"taylor-hood": "th", "crouzeix-raviart": "cr", "scott-vogelius": "sv"}


@dataclass(frozen=True)
class Case:
    """One discretisation: element, geometry of Γ1, boundary representation, where κ is taken."""

    element: str  # a key of ngslimb.fem.element.ELEMENTS
    order: int  # velocity order (1: MINI)
    geometry: str  # "polygon", "conic" (tangent-matched quadratics) or "fitted"
    curvature: str  # "spline", "quintic" or "exact"
    kappa_at: str  # "nodes" or "quadrature"

    @property
    def label(self) -> str:
        elem = "mini" if self.element == "mini" else f"{_SHORT[self.element]}{self.order}"
        kap = "nodes" if self.kappa_at == "nodes" else "quad"
        return f"{elem}-{self.geometry}-{self.curvature}-{kap}"

    @property
    def geometry_order(self) -> int:
        return 1 if self.geometry == "polygon" else max(self.order, 2)


CASES = (
    Case("mini", 1, "polygon", "spline", "nodes"),  # the paper's (SPEC §3)
    Case("mini", 1, "polygon", "spline", "quadrature"),
    Case("mini", 1, "polygon", "quintic", "nodes"),
    Case("mini", 1, "polygon", "quintic", "quadrature"),
    Case("mini", 1, "conic", "quintic", "quadrature"),
    Case("mini", 1, "fitted", "quintic", "quadrature"),
    Case("taylor-hood", 2, "polygon", "spline", "nodes"),
    Case("taylor-hood", 2, "polygon", "quintic", "quadrature"),
    Case("taylor-hood", 2, "conic", "quintic", "quadrature"),
    Case("taylor-hood", 2, "fitted", "quintic", "nodes"),
    Case("taylor-hood", 2, "fitted", "quintic", "quadrature"),
    Case("taylor-hood", 3, "conic", "quintic", "quadrature"),
    Case("taylor-hood", 3, "fitted", "spline", "quadrature"),
    Case("taylor-hood", 3, "fitted", "quintic", "nodes"),
    Case("taylor-hood", 3, "fitted", "quintic", "quadrature"),
    Case("taylor-hood", 3, "fitted", "exact", "quadrature"),
    # The discontinuous-pressure elements: as Taylor–Hood of the same velocity order.
    Case("crouzeix-raviart", 2, "polygon", "quintic", "quadrature"),
    Case("crouzeix-raviart", 2, "fitted", "quintic", "quadrature"),
    Case("scott-vogelius", 2, "polygon", "quintic", "quadrature"),
    Case("scott-vogelius", 2, "fitted", "quintic", "quadrature"),
    Case("scott-vogelius", 3, "fitted", "quintic", "quadrature"),
)
PAPER = CASES[0]
#: ``--quick`` (the tests' run): the cases whose orders tests/test_convergence_space.py
#: checks, 8 of the 16: the paper's MINI, Taylor–Hood P2 on the polygon and fitted, and
#: every P3 variant (conic, fitted with the spline, the quintic at nodes and at quadrature
#: points, the exact curve).
QUICK_CASES = tuple(c for c in CASES if c.label in {
    "mini-polygon-spline-nodes", "th2-polygon-quintic-quad", "th2-fitted-quintic-quad", "th3-conic-quintic-quad",
    "th3-fitted-spline-quad", "th3-fitted-quintic-nodes", "th3-fitted-quintic-quad", "th3-fitted-exact-quad"})
REFERENCE = Case("taylor-hood", 3, "fitted", "exact", "quadrature")


def n_axis_for(b) -> int:
    """Edges on Γ2 so that they are about as long as the chords of Γ1."""
    return matched_n_axis(b, at_least=2)


@dataclass
class Problem:
    """A boundary family with its physics; `exact` gives the exact curve through the points."""

    name: str
    boundary: Callable  # M -> Boundary
    exact: Callable  # points -> ExactEllipse
    physics: Physics


def ellipse_problem() -> Problem:
    """Problem 1: the equal-angle half-ellipse, μ = 1, S = 2, γ = 1, f = 0."""
    return Problem("half-ellipse", lambda M: half_ellipse(M, a=A, b=B), lambda P: ExactEllipse(P, A, B),
                   Physics(mu=MU, S=S_ELLIPSE, gamma=GAMMA))


def manufactured_problem() -> Problem:
    """Problem 2: the unit semicircle with the manufactured S and f (module docstring)."""
    cf = mms_coefficients(mu=MU, gamma=GAMMA)
    physics = Physics(mu=MU, S=cf["S"], gamma=GAMMA, f=cf["force"])
    return Problem("manufactured", lambda M: semicircle(M, R0=1.0), lambda P: ExactEllipse(P, 1.0, 1.0), physics)


def solve_case(problem: Problem, case: Case, M: int):
    """Mesh and solve one case at level M: (solution, curve, mesh seconds, solve seconds)."""
    b = problem.boundary(M)
    curve = problem.exact(b.points) if case.curvature == "exact" else b.curve(case.curvature)
    t0 = time.perf_counter()
    dom = mesh_domain(b, n_axis=n_axis_for(b), curve=curve, geometry_order=case.geometry_order,
                      fit=case.geometry == "fitted", split=ELEMENTS.lookup(case.element).split)
    t1 = time.perf_counter()
    solver = StokesSolver(problem.physics, element=case.element, order=case.order if case.order > 1 else None,
                          kappa_at=case.kappa_at)
    sol = solver.solve(dom, curve=curve)
    return sol, curve, t1 - t0, time.perf_counter() - t1


def _solved_once(solve):
    """`solve` remembering its results by (problem, case, M)."""
    done = {}

    def once(problem, case, M):
        key = (problem.name, case, M)
        if key not in done:
            done[key] = solve(problem, case, M)
        return done[key]

    return once


def reference(problem: Problem, M_ref: int, solve=solve_case) -> dict:
    """Normal velocity v_ref(A_j)·ν_ref(A_j) at level M_ref, and its difference to level M_ref / 2."""
    levels = {}
    for M in (M_ref // 2, M_ref):
        sol, curve, tm, ts = solve(problem, REFERENCE, M)
        levels[M] = (sol.normal_velocity(curve.normal), tm + ts, sol.spaces.X.ndof)
    vn, seconds, dofs = levels[M_ref]
    uncertainty = np.abs(vn[::2] - levels[M_ref // 2][0]).max()
    return {"M": M_ref, "vn": vn, "uncertainty": float(uncertainty), "seconds": seconds, "dofs": dofs}


def errors(problem: Problem, case: Case, M: int, ref: dict | None, solve=solve_case) -> dict:
    """One row: the errors of `case` at level M (ref: the reference for the half-ellipse)."""
    sol, curve, tm, ts = solve(problem, case, M)
    vn = sol.normal_velocity(curve.normal)
    b = sol.domain.boundary
    row = {"problem": problem.name, "case": case.label, "element": case.element, "order": case.order,
           "geometry": case.geometry, "curvature": case.curvature, "kappa_at": case.kappa_at, "M": M,
           "h": b.length / M, "dofs": sol.spaces.X.ndof, "mesh_seconds": tm, "solve_seconds": ts}
    if ref is not None:
        row["err_vn"] = float(np.abs(vn - ref["vn"][:: ref["M"] // M]).max())
        row["err_l2"] = float("nan")
    else:
        P = b.points
        v1, v2 = mms_velocity(P[:, 0], P[:, 1], np)
        vn_exact = v1 * P[:, 0] + v2 * P[:, 1]  # ν = A_i on the unit circle
        row["err_vn"] = float(np.abs(vn - vn_exact).max())
        d = sol.velocity - mms_coefficients(mu=MU, gamma=GAMMA)["velocity"]
        row["err_l2"] = float(np.sqrt(ng.Integrate(ng.InnerProduct(d, d), sol.domain.mesh, order=L2_ORDER)))
    return row


PROBLEMS = {"half-ellipse": ellipse_problem, "manufactured": manufactured_problem}


def _errors_job(item) -> dict:
    """:func:`errors` of one (problem name, reference, case, M) where it lands (the problem rebuilt there)."""
    name, ref, case, M = item
    with single_blas_thread():
        return errors(PROBLEMS[name](), case, M, ref)


def _errors_on_workers(todo, workers: int) -> list:
    """The rows of `todo` ((problem, reference, case, M) each) on `workers` Dask processes, in order."""
    from ngslimb.studies.engines import map_jobs

    return map_jobs(_errors_job, [(p.name, r, c, M) for p, r, c, M in todo], workers)


def _error_table(rows, problem, key, Ms, cases=CASES):
    header = ["case", *(f"M = {M}" for M in Ms), f"dofs, M = {Ms[-1]}", f"solve s, M = {Ms[-1]}"]
    cells = []
    for case in cases:
        rs = [r for r in rows if r["problem"] == problem and r["case"] == case.label]
        cells.append([case.label, *(f"{r[key]:.2e}" for r in rs), str(rs[-1]["dofs"]),
                      f"{rs[-1]['solve_seconds']:.2f}"])
    return markdown_table(header, cells)


def main(argv=None):
    """Run the study, print the tables, write the CSV files.

    Parameters
    ----------
    argv : list of str, optional
        Command line: ``--quick`` (M = 16, 32, 64, reference M = 128, ``QUICK_CASES``), ``--out DIR``
        (default ``out/convergence_space``). None: ``sys.argv``.

    Returns
    -------
    dict
        ``rows``: one dict per problem × case × M, the CSV rows (keys ``problem``
        ("half-ellipse" or "manufactured"), ``case`` (`Case.label`), ``element``,
        ``order``, ``geometry``, ``curvature``, ``kappa_at``, ``M``, ``h``, ``dofs``,
        ``err_vn``, ``err_l2`` (NaN for the half-ellipse), ``mesh_seconds``,
        ``solve_seconds``); ``orders``: ``{(problem, label): {"vn": p, "l2": p}}``;
        ``reference``: ``{"M", "vn" (M_ref + 1,), "uncertainty", "seconds", "dofs"}``;
        ``seconds``: wall time of the computations.
    """
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true",
                    help=f"M = {MS_QUICK}, reference M = {M_REF_QUICK}, {len(QUICK_CASES)} of the {len(CASES)} cases")
    ap.add_argument("--out", default="out/convergence_space")
    ap.add_argument("--workers", type=int, default=0,
                    help="the levels of every case on N Dask worker processes (default 0: one after another here)")
    args = ap.parse_args(argv)
    Ms = MS_QUICK if args.quick else MS
    M_ref = M_REF_QUICK if args.quick else M_REF
    cases = QUICK_CASES if args.quick else CASES
    # --quick: the reference's coarser level (REFERENCE at M_ref / 2 = 64) is also a row of
    # the table; solve it once.
    solve = _solved_once(solve_case) if args.quick else solve_case
    t_start = time.perf_counter()

    # Run
    ell, mms = ellipse_problem(), manufactured_problem()
    with single_blas_thread():
        ref = reference(ell, M_ref, solve)
        todo = [(problem, r, case, M) for problem, r in ((ell, ref), (mms, None)) for case in cases for M in Ms]
        if args.workers:
            rows = _errors_on_workers(todo, args.workers)
        else:
            rows = [errors(problem, case, M, r, solve) for problem, r, case, M in todo]

    orders = {}
    for problem in (ell, mms):
        for case in cases:
            rs = [r for r in rows if r["problem"] == problem.name and r["case"] == case.label]
            h = [r["h"] for r in rs]
            orders[problem.name, case.label] = {
                "vn": fitted_order(h, [r["err_vn"] for r in rs]),
                "l2": fitted_order(h, [r["err_l2"] for r in rs]) if problem is mms else float("nan"),
            }
    seconds = time.perf_counter() - t_start

    # Check: the tables
    Mlist = ", ".join(map(str, Ms))
    print(f"## 1. Half-ellipse a = {A}, b = {B}; μ = {MU}, S = {S_ELLIPSE}, γ = {GAMMA}, f = 0; M = {Mlist}\n")
    print(f"Reference: {REFERENCE.label} (Taylor–Hood P3/P2, P3 multiplier, geometry order 3 fitted to the exact "
          f"ellipse, exact κ at quadrature points) at M = {M_ref}: {ref['dofs']} dofs, {ref['seconds']:.1f} s. "
          f"Uncertainty (max difference to M = {M_ref // 2} at its points): {ref['uncertainty']:.1e}.\n")
    print("max_i |v_h(A_i)·ν_i − v_ref(A_i)·ν_ref(A_i)|:\n")
    print(_error_table(rows, ell.name, "err_vn", Ms, cases))
    print(f"\n## 2. Manufactured solution on the unit semicircle, μ = {MU}, γ = {GAMMA}; M = {Mlist}\n")
    print("v = cos(x) e^{y/2} (x, y);  S = div v = e^{y/2} [(2 + y/2) cos x − x sin x];")
    print("p = γ + (1 − x² − y²) sin(x + 2y)  (= γκ on Γ1);  f = −μΔv + ∇p − (μ/3)∇S.\n")
    print("max_i |v_h(A_i)·ν_i − v(A_i)·ν(A_i)|:\n")
    print(_error_table(rows, mms.name, "err_vn", Ms, cases))
    print("\n‖v_h − v‖_L2(Ω_h):\n")
    print(_error_table(rows, mms.name, "err_l2", Ms, cases))
    print("\n## Fitted orders (slope of log error against log h, h = |Γ1| / M)\n")
    cells = [[case.label, case.element, str(case.order), case.geometry, case.curvature, case.kappa_at,
              f"{orders[ell.name, case.label]['vn']:.2f}", f"{orders[mms.name, case.label]['vn']:.2f}",
              f"{orders[mms.name, case.label]['l2']:.2f}"] for case in cases]
    print(markdown_table(["case", "element", "order", "geometry", "curvature", "κ at", "half-ellipse v·ν",
                          "manufactured v·ν", "manufactured L2"], cells))

    # Output
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    fields = ["problem", "case", "element", "order", "geometry", "curvature", "kappa_at", "M", "h", "dofs",
              "err_vn", "err_l2", "mesh_seconds", "solve_seconds"]
    write_csv(out / "convergence_space.csv", rows, fields)
    order_rows = [{"problem": p, "case": c, "order_vn": o["vn"], "order_l2": o["l2"]} for (p, c), o in orders.items()]
    write_csv(out / "convergence_space_orders.csv", order_rows, ["problem", "case", "order_vn", "order_l2"])
    print(f"\nwrote {out}/convergence_space.csv, convergence_space_orders.csv ({seconds:.1f} s)")
    return {"rows": rows, "orders": orders, "reference": ref, "seconds": seconds}


if __name__ == "__main__":
    main()
