"""Buds of revolution (``shape.symmetry = "axisymmetric"``): exact tests, orders, cost, and 2D against 3D.

Prints the tables of ``docs/results/axisymmetric.md``:

1. a manufactured solution of the r-weighted problem (``ngslimb.verify.revolution.meridian_mms``)
   on the unit hemisphere: the r-weighted L2 errors of v and p, MINI on the polygon and
   Taylor–Hood P2 on the curved mesh, M = 16 … 128, and their fitted orders;
2. the decay rates of a sphere's shape modes l = 2, 4, 6 (S = 0) from two solves (ε = 1e-6
   and 0) against Lamb's closed forms (``sphere_mode_rate``), both skins: MINI with the
   quintic's κ at the nodes at M = 32, 64, 128 (fitted order), Taylor–Hood P2 curved with
   κ at the quadrature points at M = 64;
3. the hemisphere and the planar semicircle, the same numerics (M = 32, Euler, Δt = 5e-3 to
   t = 0.5): the end radius against its exact value and the cost of a step by phase;
4. the hemisphere's ms per step against its unknowns, M = 32 … 256, and the fitted exponent;
5. tip-growth as a planar bud and as a bud of revolution (Δt = 1e-3 to t = 0.4): the tip,
   the base and the aspect ratio reached.

Run ``python benchmarks/axisymmetric.py`` (about a minute).
"""

from __future__ import annotations

import time

import numpy as np

import ngslimb as nl
from ngslimb.fem.stokes import StokesSolver
from ngslimb.mesh.domain import MeshSettings, mesh_domain
from ngslimb.model.physics import Physics
from ngslimb.model.symmetry import SYMMETRIES
from ngslimb.output.summary import summary
from ngslimb.verify.convergence import fitted_order, markdown_table
from ngslimb.verify.revolution import legendre_amplitude, meridian_mms, sphere_mode_rate

QUIET = {"vtk": False, "figures": [], "animation": False}


def _domain(b, geometry_order=1, curve="spline"):
    M = b.M
    return mesh_domain(b, MeshSettings(symmetry="axisymmetric", geometry_order=geometry_order, curve=curve,
                                       n_axis=max(4, round(20 * M / 32))))


def manufactured() -> str:
    import ngsolve as ng

    mms = meridian_mms()
    ph = Physics(mu=1, S=mms["S"], gamma=1, f=mms["f"])
    vx, vy = mms["velocity"](ng.x, ng.y)
    p = mms["pressure"](ng.x, ng.y)
    rows, levels = [], (16, 32, 64, 128)
    pairs = (("MINI, polygon", "mini", None, 1), ("Taylor–Hood P2, curved", "taylor-hood", 2, 2))
    for name, element, order, geo in pairs:
        ev, ep = [], []
        for M in levels:
            sol = StokesSolver(ph, element=element, order=order, symmetry="axisymmetric").solve(
                _domain(nl.shapes.semicircle(M=M), geo))
            v, mesh = sol.velocity, sol.domain.mesh
            ev.append(np.sqrt(ng.Integrate(((v[0] - vx) ** 2 + (v[1] - vy) ** 2) * ng.y, mesh, order=10)))
            ep.append(np.sqrt(ng.Integrate((sol.pressure - p) ** 2 * ng.y, mesh, order=10)))
        h = 1 / np.array(levels)
        rows.append([name, "v"] + [f"{e:.3g}" for e in ev] + [f"{fitted_order(h[1:], ev[1:]):.2f}"])
        rows.append([name, "p"] + [f"{e:.3g}" for e in ep] + [f"{fitted_order(h[1:], ep[1:]):.2f}"])
    return markdown_table(["element", "field"] + [f"M = {M}" for M in levels] + ["order (M = 32…128)"], rows)


def mode_rate(M, ell, skin, eps=1e-6, curve="quintic", geometry_order=1, **options) -> float:
    """−(dε/dt)/ε of P_l(cos θ) from two solves, ε and 0 (S = 0)."""
    rates = []
    for e in (0.0, eps):
        b = SYMMETRIES["axisymmetric"].symmetrized(
            nl.shapes.perturbed_semicircle(M=M, amplitude=e, mode=ell, profile="legendre"))
        sol = StokesSolver(Physics(mu=1, S=0, gamma=1), skin=skin, symmetry="axisymmetric", **options).solve(
            _domain(b, geometry_order, curve), curve=b.curve(curve))
        rates.append(legendre_amplitude(b.points, sol.normal_velocity(b.curve(curve).normal), ell))
    return (rates[0] - rates[1]) / eps


def modes() -> str:
    rows, levels = [], (32, 64, 128)
    for skin in ("paper", "free-surface"):
        for ell in (2, 4, 6):
            exact = sphere_mode_rate(ell, skin)
            err = [abs(mode_rate(M, ell, skin) - exact) / exact for M in levels]
            th = abs(mode_rate(64, ell, skin, element="taylor-hood", order=2, geometry_order=2,
                               kappa_at="quadrature") - exact) / exact
            rows.append([skin, str(ell), f"{exact:.6f}"] + [f"{e:.2g}" for e in err]
                        + [f"{fitted_order(1 / np.array(levels), err):.2f}", f"{th:.2g}"])
    return markdown_table(["skin", "l", "σ_l μR/γ (Lamb)"] + [f"MINI M = {M}" for M in levels]
                          + ["MINI order", "Taylor–Hood P2 curved, M = 64"], rows)


def _scene(name, symmetry, **numerics):
    return nl.scenes.Scene(name, shape={"kind": "semicircle", "M": 32, "R0": 1.0, "symmetry": symmetry},
                           physics={"mu": 1.0, "S": 2.0, "gamma": 1.0},
                           numerics={"preset": "paper", "dt": 5e-3, "t_end": 0.5, "n_axis": 20, **numerics},
                           output=QUIET)


def cost() -> str:
    rows = []
    for symmetry in ("planar", "axisymmetric"):
        res = nl.simulate(_scene("growth", symmetry))
        s = summary(res)
        R = np.hypot(*res.final_boundary.T)
        # Forward Euler's own radius: R0 (1 + SΔt/2)^N (a disc), R0 (1 + SΔt/3)^N (a ball).
        R_euler = (1 + 2 * 5e-3 / (2 if symmetry == "planar" else 3)) ** res.nsteps
        t = s["timings_ms_per_step"]
        m = s["mesh"]["final"]
        rows.append([symmetry, f"{np.abs(R - R_euler).max():.2g}", f"{res.ms_per_step:.1f}",
                     f"{t.get('geometry', 0) + t.get('meshing', 0):.1f}", f"{t.get('assembly', 0):.1f}",
                     f"{t.get('solve', 0):.1f}", f"{m['vertices']}/{m['triangles']}", f"{res.area[-1]:.6g}",
                     f"{abs(res.area[-1] - res.area_expected[-1]) / res.area[-1]:.2g}"])
    return markdown_table(["body", "end radius − Euler's", "ms per step", "meshing", "assembly", "solve",
                           "vertices/triangles", "|Ω| at t = 0.5", "balance"], rows)


def scaling() -> str:
    """ms per step of the hemisphere against its unknowns (MINI, a mesh per step, 5 Euler steps)."""
    rows, n, ms = [], [], []
    for M in (32, 64, 128, 256):
        sc = _scene("scaling", "axisymmetric").with_values({"shape.M": M, "numerics.n_axis": round(20 * M / 32),
                                                            "numerics.dt": 1e-3, "numerics.t_end": 5e-3})
        res = nl.simulate(sc)
        s = summary(res)
        t = s["timings_ms_per_step"]
        m = s["mesh"]["final"]
        unknowns = 3 * m["vertices"] + 2 * m["triangles"]  # MINI: v (P1 + bubble), p (P1); ω on Γ1 aside
        n.append(unknowns), ms.append(res.ms_per_step)
        meshing = t.get("geometry", 0) + t.get("meshing", 0)
        rows.append([str(M), str(unknowns), f"{res.ms_per_step:.1f}", f"{meshing:.1f}", f"{t.get('assembly', 0):.1f}",
                     f"{t.get('solve', 0):.1f}"])
    rows.append(["exponent", "", f"{fitted_order(n[1:], ms[1:]):.2f}", "", "", ""])
    return markdown_table(["M", "unknowns", "ms per step", "meshing", "assembly", "solve"], rows)


def tips() -> str:
    rows = []
    for name in ("tip-growth", "tip-growth-3d"):
        sc = nl.scenes.load(name).with_values({"numerics.tol_rel": 0.0, "numerics.dt": 1e-3, **{
            f"output.{k}": v for k, v in QUIET.items()}})
        t0 = time.perf_counter()
        res = nl.simulate(sc)
        P = res.final_boundary
        tip, base = float(P[:, 0].max()), float(P[-1, 1] - P[0, 1])
        rows.append([name, res.status, f"{tip:.4f}", f"{base:.4f}", f"{tip / base:.3f}",
                     f"{res.ms_per_step:.1f}", f"{time.perf_counter() - t0:.1f}"])
    return markdown_table(["scene", "status", "tip x at t = 0.4", "base length", "tip / base", "ms per step",
                           "s"], rows)


def main() -> None:
    for title, table in (("manufactured solution", manufactured), ("sphere modes", modes), ("cost", cost),
                         ("scaling", scaling), ("tip growth, 2D and 3D", tips)):
        t0 = time.perf_counter()
        out = table()
        print(f"## {title} ({time.perf_counter() - t0:.1f} s)\n\n{out}\n", flush=True)


if __name__ == "__main__":
    main()
