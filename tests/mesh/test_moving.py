"""The fast paths give the slow path's results: static condensation, refactorisation, moving mesh."""

import numpy as np
import pytest

ng = pytest.importorskip("ngsolve")

from ngslimb import scenes, shapes, simulate
from ngslimb.fem.stokes import StokesSolver
from ngslimb.mesh.moving import MovingMesh
from ngslimb.model.physics import Physics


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


