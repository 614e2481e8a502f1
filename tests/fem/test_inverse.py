"""The linear solvers (``numerics.inverse``, ngslimb.fem.inverse): schur-cg and tied systems against the direct one."""

import numpy as np
import pytest
from conftest import ROOT

ng = pytest.importorskip("ngsolve")
from ngslimb import shapes
from ngslimb.fem.stokes import StokesSolver
from ngslimb.mesh.domain import mesh_domain
from ngslimb.model.physics import Physics


@pytest.mark.parametrize("element", ["mini", pytest.param("taylor-hood", marks=pytest.mark.slow),
                                     pytest.param("crouzeix-raviart", marks=pytest.mark.slow)])
def test_schur_cg_gives_the_direct_solution_in_as_many_iterations_at_every_size(element):
    # The velocities eliminated (an augmented Lagrangian makes their block definite), CG on the
    # pressure and the multiplier: the direct solution to 1e-10, in iteration counts that do not
    # grow with the mesh (measured 28-29 MINI, 19-21 TH2, 29 CR at M = 48, 96, 192).
    ph = Physics(1.0, 2.0, 0.5)
    counts = []
    for M in (24, 48, 96):
        dom = mesh_domain(shapes.three_bumps(M=M), n_axis=round(20 * M / 48))
        u0 = StokesSolver(ph, element=element).solve(dom).normal_velocity()
        solver = StokesSolver(ph, element=element, inverse="schur-cg")
        u1 = solver.solve(dom).normal_velocity()
        assert np.abs(u1 - u0).max() < 1e-10 * np.abs(u0).max()
        counts.append(solver.iterations)
    assert 5 <= min(counts) and max(counts) <= 1.25 * min(counts) + 2, counts


def test_split_chords_on_a_mesh_solved_again():
    # maxh = 0.07 splits 16 chords of three-bumps (M = 48): the first solve on the mesh factorises
    # the tied system Eᵀ K E (UMFPACK here, SuperLU for the reference); the next ones refactorise
    # it in place through the kept map K -> Eᵀ K E (ngslimb.fem.tied): the same solution to round-off.
    ph = Physics(1.0, 2.0, 0.5)
    dom = mesh_domain(shapes.three_bumps(M=48), n_axis=20, maxh=0.07)
    assert len(dom.inserted) == 16
    ref = StokesSolver(ph, inverse="superlu").solve(dom).gfu.vec.FV().NumPy()
    solver = StokesSolver(ph)
    first = solver.solve(dom).gfu.vec.FV().NumPy()
    assert "tied" not in solver._cache
    assert np.abs(first - ref).max() < 1e-10 * np.abs(ref).max()
    for _ in range(2):
        again = solver.solve(dom).gfu.vec.FV().NumPy()
        assert "tied" in solver._cache
        assert np.abs(again - ref).max() < 1e-10 * np.abs(ref).max()


@pytest.mark.slow
def test_large_systems_benchmark_runs_both_solvers_to_the_same_end_points():
    import importlib.util

    path = ROOT / "benchmarks" / "large_systems.py"
    spec = importlib.util.spec_from_file_location("large_systems", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    rows = mod.main(["--sizes", "32"])
    assert [r["inverse"] for r in rows] == ["umfpack", "schur-cg", "amg-gmres"]
    assert all(r["status"] == "finished" for r in rows) and max(r["apart"] for r in rows) < 1e-10
    assert 5 <= min(rows[1]["iterations"]) and max(rows[1]["iterations"]) <= 40
    assert 5 <= min(rows[2]["iterations"]) and max(rows[2]["iterations"]) <= 80
