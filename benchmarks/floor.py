"""The floor of a growth step: what each phase costs against what its arithmetic needs.

The paper's semicircle (M = 32, 20 axis edges; 200 vertices, 346 triangles) on the
moving mesh (``numerics.remesh = "when-needed"``, the fastest path), MINI. For each
phase of a step: its time in a run (``Result.timings``), the work it holds, and a
bare implementation of that work on the same mesh or matrix:

- **assembly** of (18)–(23) with the bubbles condensed: against NGSolve assembling the
  cheapest form on the same space and pattern (a mass matrix: NGSolve's element loop
  with almost no integrand), and a vectorised numpy/scipy assembly of the P1 vector
  Laplacian on the same triangles (the element loop done as array operations);
- **factorisation** of the condensed system: UMFPACK's refactorisation in place
  (``Update``), scipy's SuperLU from scratch, and the flop count of the LU (from
  SuperLU's factors: 2 Σ_k |L_{:,k}| |U_{k,:}|);
- **solve**: the triangular solves, 2 (nnz L + nnz U) flops;
- **spline** (the curvature and normals of the M + 1 points), **move** (the update
  (27), the validity checks, point management), **meshing** (moving the mesh: a
  harmonic extension): against a bare numpy version of the spline's arithmetic (one
  periodic-free tridiagonal solve of size M + 1 per coordinate).

Prints a markdown table (``benchmarks/README.md``). Run::

    python benchmarks/floor.py
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import time

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sps
import scipy.sparse.linalg as spla

import ngslimb as nl
from ngslimb.fem.stokes import StokesSolver
from ngslimb.fem.threads import single_blas_thread


def timed(f, n=300) -> float:
    """Mean wall time of f() in ms (after one warm call)."""
    f()
    t = time.perf_counter()
    for _ in range(n):
        f()
    return 1e3 * (time.perf_counter() - t) / n


def run_phases() -> dict:
    """ms per step of each phase in the paper's semicircle run on the moving mesh (best of 3)."""
    sc = nl.scenes.load("semicircle").with_values({"numerics.remesh": "when-needed"})
    best = None
    for _ in range(3):
        r = nl.simulate(sc)
        ph = {k: 1e3 * v / r.nsteps for k, v in r.timings.items()}
        ph["total"] = r.ms_per_step
        if best is None or ph["total"] < best["total"]:
            best = ph
    return best


def bare_p1_laplacian(mesh_points: np.ndarray, tris: np.ndarray):
    """∫ ∇u:∇v of P1 vectors on the triangles, assembled with numpy and scipy (COO → CSR)."""
    P = mesh_points[tris]  # (T, 3, 2)
    d1, d2 = P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]
    det = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    # Gradients of the barycentric coordinates: rows of the inverse Jacobian.
    g1 = np.stack([d2[:, 1], -d2[:, 0]], axis=1) / det[:, None]
    g2 = np.stack([-d1[:, 1], d1[:, 0]], axis=1) / det[:, None]
    G = np.stack([-g1 - g2, g1, g2], axis=1)  # (T, 3, 2)
    Ke = np.einsum("tik,tjk->tij", G, G) * (0.5 * np.abs(det))[:, None, None]
    n = len(mesh_points)
    rows = np.repeat(tris, 3, axis=1).ravel()
    cols = np.tile(tris, (1, 3)).ravel()
    K = sps.coo_matrix((Ke.ravel(), (rows, cols)), shape=(n, n)).tocsr()
    return sps.block_diag([K, K], format="csr")


def main():
    ph = run_phases()
    b = nl.shapes.semicircle(M=32)
    dom = nl.mesh_domain(b, n_axis=20)
    s = StokesSolver(nl.Physics(mu=1, S=2, gamma=1))
    s.solve(dom)
    c = s._cache
    sp, a = c["sp"], c["a"]
    import ngsolve as ng

    (v, p, om), (w, q, lam) = sp.X.TnT()
    mass = ng.BilinearForm(sp.X, condense=True)
    mass += (v * w + p * q) * ng.dx
    t_mass = timed(lambda: mass.Assemble())
    t_asm = timed(lambda: a.Assemble())
    mesh = dom.mesh
    pts = np.array([v_.point for v_ in mesh.vertices])
    tris = np.array([[vv.nr for vv in el.vertices] for el in mesh.Elements(ng.VOL)])
    t_bare_asm = timed(lambda: bare_p1_laplacian(pts, tris))
    # flops of the MINI element matrices: per triangle, the 11 × 11 (8 velocity, 3
    # pressure) matrix at the quadrature points of the bubble's degree (6 points), ~4 flops
    # per entry and point, plus the condensation of 2 bubble dofs (~2 · 11² flops).
    ntri = len(tris)
    flops_asm = ntri * (4 * 11 * 11 * 6 + 2 * 11 * 11)

    vals, cols, ip = a.mat.CSR()
    n = a.mat.height
    K = sps.csr_matrix((np.array(vals), np.array(cols), np.array(ip)), shape=(n, n))
    free = np.flatnonzero(np.array(list(c["free"]), dtype=bool))
    Kf = K[free][:, free].tocsc()
    with single_blas_thread():
        inv = c["inv"]
        t_update = timed(lambda: inv.Update())
        t_splu = timed(lambda: spla.splu(Kf), 100)
        lu = spla.splu(Kf)
        rhs = np.random.default_rng(0).random(Kf.shape[0])
        t_lusolve = timed(lambda: lu.solve(rhs))
        F = a.mat.CreateColVector()
        F.FV().NumPy()[:] = 1.0
        X = a.mat.CreateColVector()

        def ngsolve_solve():
            X.data = inv * F

        t_solve = timed(ngsolve_solve)
    Lc = np.diff(lu.L.tocsc().indptr)
    Ur = np.diff(lu.U.tocsr().indptr)
    flops_lu = int(2 * np.sum(Lc * Ur))
    flops_solve = 2 * (lu.L.nnz + lu.U.nnz)

    # The spline's arithmetic: a tridiagonal solve of size M + 1 per coordinate.
    M = 32
    ab = np.zeros((3, M + 1))
    ab[0, 1:], ab[1], ab[2, :-1] = 1.0, 4.0, 1.0
    rhs2 = np.random.default_rng(1).random((M + 1, 2))
    t_tri = timed(lambda: sla.solve_banded((1, 1), ab, rhs2))

    rows = [
        ("assembly (bilinear + linear form)", ph["assembly"], f"{t_asm:.2f} ms the bilinear form alone",
         f"{flops_asm / 1e6:.2f} MFlop ({ntri} triangles)",
         f"NGSolve mass form on the same space {t_mass:.2f} ms; numpy P1 vector Laplacian {t_bare_asm:.2f} ms"),
        ("factorisation (condensed, refactorised in place)", None, f"UMFPACK Update {t_update:.2f} ms",
         f"{flops_lu / 1e6:.2f} MFlop ({Kf.shape[0]} unknowns, {Kf.nnz} nonzeros; L + U {lu.L.nnz + lu.U.nnz})",
         f"scipy SuperLU from scratch {t_splu:.2f} ms"),
        ("triangular solves", None, f"NGSolve {t_solve:.3f} ms", f"{flops_solve / 1e6:.3f} MFlop",
         f"SuperLU solve {t_lusolve:.3f} ms"),
        ("solve phase (factorisation + solves + condensation)", ph["solve"], "", "", ""),
        ("spline (κ, ν of the M + 1 points)", ph["spline"], "", "2 tridiagonal solves of size 33",
         f"banded solve {t_tri:.3f} ms"),
        ("move ((27), checks, point management)", ph["move"], "", "O(M²) segment tests (M = 32)", ""),
        ("meshing (the mesh moved: harmonic extension)", ph["meshing"], "", "", ""),
        ("spaces, geometry", ph["spaces"] + ph["geometry"], "", "", ""),
        ("total", ph["total"], "", "", ""),
    ]
    print("| phase | ms per step (run) | measured alone | arithmetic | bare implementation |")
    print("|---|---|---|---|---|")
    for name, ms, alone, arith, bare in rows:
        print(f"| {name} | {'' if ms is None else f'{ms:.2f}'} | {alone} | {arith} | {bare} |")


if __name__ == "__main__":
    main()
