"""The fast paths give the slow path's results: static condensation, refactorisation, moving mesh."""

import numpy as np
import pytest

ng = pytest.importorskip("ngsolve")

from ngslimb import scenes, shapes, simulate
from ngslimb.fem.stokes import StokesSolver
from ngslimb.mesh.domain import mesh_domain
from ngslimb.mesh.moving import MovingMesh
from ngslimb.model.physics import Physics


@pytest.mark.parametrize("element, order", [("mini", None), ("taylor-hood", 2)])
def test_static_condensation_is_round_off(element, order):
    b = shapes.three_bumps(M=48)
    dom = mesh_domain(b)
    ph = Physics(1.0, 2.0, 0.5)
    u0 = StokesSolver(ph, element, order, condense=False).solve(dom).gfu.vec.FV().NumPy()
    u1 = StokesSolver(ph, element, order, condense=True).solve(dom).gfu.vec.FV().NumPy()
    assert np.abs(u1 - u0).max() < 1e-12 * np.abs(u0).max()


def test_moved_mesh_solution_equals_a_fresh_solve_on_it():
    b0 = shapes.three_bumps(M=48)
    mover = MovingMesh(dict(n_axis=20))
    solver = StokesSolver(Physics(1.0, 2.0, 0.5))
    d0 = mover.domain(b0)
    v0 = solver.solve(d0).normal_velocity()
    b1 = b0.moved(0.01 * v0[:, None] * b0.spline.normal)
    d1 = mover.domain(b1)
    assert d1.mesh is d0.mesh and mover.nremesh == 1 and mover.nmoves == 1
    cached = solver.solve(d1)  # same spaces and forms, refactorised
    fresh = StokesSolver(Physics(1.0, 2.0, 0.5)).solve(d1)
    assert np.abs(cached.gfu.vec.FV().NumPy() - fresh.gfu.vec.FV().NumPy()).max() < 1e-12
    # The moved mesh is the boundary's: its Γ1 vertices are the new points.
    assert np.array_equal(d1.vertex_coordinates()[d1.vertex_of], b1.points)
    assert ng.Integrate(1, d1.mesh) == pytest.approx(b1.area, rel=1e-12)


def test_moving_mesh_keeps_the_semicircle_exact_without_remeshing():
    sc = scenes.load("semicircle").with_values({"numerics.remesh": "when-needed"})
    res = simulate(sc)
    R = (1 + 2 * 0.005 / 2) ** 100
    assert res.success and np.abs(np.linalg.norm(res.final_boundary, axis=1) - R).max() < 1e-12
    assert res.meshes == 1  # a similarity: the moved mesh never degrades
    assert simulate(sc, remesh="every-step", t_end=0.01).meshes == 3  # two steps and the last state


def test_moving_mesh_three_bumps_within_the_discretisation_error(three_bumps_short):
    # conftest.three_bumps_short: Δt = 1e-3 to t = 0.02, a new mesh every step. At the
    # paper's Δt = 1e-4 the two runs differ by the same 1.5e-3: a spatial difference.
    a = three_bumps_short
    b = simulate(a.scene, remesh="when-needed")
    assert a.success and b.success and a.meshes == 21 and b.meshes < a.meshes
    # Two different meshes of the same resolution: they differ by the spatial error of
    # the paper's setting, which is 5e-2 at t = 0.18 (SPEC §4.3); at t = 0.02, 1e-2.
    d = np.abs(a.final_boundary - b.final_boundary).max()
    assert 0 < d < 1e-2, d


def test_scipy_superlu_gives_umfpacks_solution():
    dom = mesh_domain(shapes.three_bumps(M=48))
    ph = Physics(1.0, 2.0, 0.5)
    u0 = StokesSolver(ph).solve(dom).gfu.vec.FV().NumPy()
    u1 = StokesSolver(ph, inverse="superlu").solve(dom).gfu.vec.FV().NumPy()
    assert np.abs(u1 - u0).max() < 1e-10 * np.abs(u0).max()


def test_per_step_meshing_is_every_step_for_euler_and_one_mesh_per_step_for_rk4():
    # One-stage steps: the same meshes as every-step, so the same run bit for bit.
    sc = scenes.load("three-bumps").with_values({"numerics.t_end": 5e-4})
    a, b = simulate(sc), simulate(sc.with_values({"numerics.remesh": "per-step"}))
    assert np.array_equal(a.final_boundary, b.final_boundary) and a.meshes == b.meshes == 6
    # RK4 on the semicircle: one Netgen mesh per step (not per stage), still exact (the
    # velocity is exact on any mesh): the run is the integrator on dR/dt = R.
    sc = scenes.load("semicircle").with_values({"numerics.integrator": "rk4", "numerics.dt": 0.05,
                                                "numerics.t_end": 0.2, "numerics.remesh": "per-step"})
    res = simulate(sc)
    z = 0.05
    R = (1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24) ** 4
    assert res.meshes == res.nsteps + 1 == 5
    assert np.abs(np.linalg.norm(res.final_boundary, axis=1) - R).max() < 1e-12


@pytest.mark.slow
def test_per_step_meshing_on_the_bud_is_within_the_mesh_dependence():
    # RK4 on three-bumps (5 steps of 1e-3): per-step against every-step differs by what two
    # valid meshes differ by (measured 4.8e-4 at 20 steps; the moving mesh 1.6e-3), with a
    # quarter of the meshes.
    sc = scenes.load("three-bumps").with_values({"numerics.integrator": "rk4", "numerics.dt": 1e-3,
                                                 "numerics.t_end": 5e-3})
    a, b = simulate(sc), simulate(sc.with_values({"numerics.remesh": "per-step"}))
    assert a.meshes == 4 * 5 + 1 and b.meshes == 5 + 1
    d = np.abs(a.final_boundary - b.final_boundary).max()
    assert 1e-6 < d < 2e-3, d


def test_fewer_netgen_passes_give_other_meshes_and_the_same_exact_semicircle():
    from ngslimb import ParameterError
    from ngslimb.mesh.domain import MeshSettings

    b = shapes.semicircle(M=32)
    full, quick = mesh_domain(b, n_axis=20), mesh_domain(b, MeshSettings(n_axis=20, passes=0))
    nv = (len(full.vertex_coordinates()), len(quick.vertex_coordinates()))
    assert nv[0] == 200 and nv[1] != 200, nv  # passes = 3 is Netgen's own: the paper's mesh
    sc = scenes.load("semicircle").with_values({"shape.M": 16, "numerics.n_axis": 10, "numerics.t_end": 0.025,
                                                "numerics.mesh_passes": 0})
    res = simulate(sc)
    R = (1 + 2 * 0.005 / 2) ** 5
    assert np.abs(np.linalg.norm(res.final_boundary, axis=1) - R).max() < 1e-12
    with pytest.raises(ParameterError, match="numerics.mesh_passes must be an integer from 0 to 10"):
        sc.with_values({"numerics.mesh_passes": 11})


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
    from pathlib import Path

    path = Path(__file__).resolve().parent.parent / "benchmarks" / "large_systems.py"
    spec = importlib.util.spec_from_file_location("large_systems", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    rows = mod.main(["--sizes", "32"])
    assert [r["inverse"] for r in rows] == ["umfpack", "schur-cg"]
    assert all(r["status"] == "finished" for r in rows) and rows[0]["apart"] < 1e-12
    assert 5 <= min(rows[1]["iterations"]) and max(rows[1]["iterations"]) <= 40
