"""The paper's two cases (SPEC §4.1, §4.2) at the paper's settings: meshes, end points, all 1800 steps."""

import numpy as np
import pytest

from ngslimb import scenes, simulate
from ngslimb.mesh.domain import mesh_domain
from ngslimb.verify.exact import euler_semicircle_radius


def test_paper_semicircle_initial_mesh():
    # SPEC §4.1: the paper's initial mesh, 200 vertices and 346 triangles (M = 32, 20 edges on Γ2).
    dom = mesh_domain(scenes.load("semicircle").make_boundary(), n_axis=20)
    assert (dom.nv, dom.ntri) == (200, 346)


@pytest.mark.slow
def test_paper_semicircle_endpoints():
    res = simulate(scenes.load("semicircle"))
    R = euler_semicircle_radius(1.0, 2.0, 0.005, 100)
    assert R == pytest.approx(1.6466685, abs=1e-7)
    assert np.abs(res.boundaries[-1][[0, -1], 1] - [-R, R]).max() < 1e-10
    assert (res.mesh_vertices[0], res.mesh_triangles[0]) == (200, 346)


@pytest.mark.slow
def test_paper_three_bumps_runs_all_1800_steps():
    res = simulate(scenes.load("three-bumps"))
    assert res.success and res.nsteps == 1800, res.message
    assert abs(res.area[-1] - res.area_expected[-1]) / res.area[-1] < 1e-4
    # It grows along Oy: both ends have moved out.
    assert res.boundaries[-1][0, 1] < -1.2 and res.boundaries[-1][-1, 1] > 1.2
