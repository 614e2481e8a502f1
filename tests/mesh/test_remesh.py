"""How a run gets its meshes (``numerics.remesh``, ngslimb.mesh.remesh): one per step, moved for its stages."""

import numpy as np
import pytest

ng = pytest.importorskip("ngsolve")
from ngslimb import scenes, simulate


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
