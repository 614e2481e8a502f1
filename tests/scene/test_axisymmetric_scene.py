"""Runs of a bud of revolution (``shape.symmetry = "axisymmetric"``) through the scene, the loop and the outputs."""

import json

import numpy as np
import pytest

import ngslimb as nl
from ngslimb.errors import ParameterError
from ngslimb.model.symmetry import SYMMETRIES
from ngslimb.verify.revolution import hemisphere_exact

pytest.importorskip("ngsolve")

AXI = SYMMETRIES["axisymmetric"]
QUIET = {"vtk": False, "figures": [], "animation": False}


def _hemisphere(M=16, dt=0.05, t_end=0.2, **numerics):
    return nl.scenes.Scene("hemi", shape={"kind": "semicircle", "M": M, "R0": 1.0, "symmetry": "axisymmetric"},
                           physics={"mu": 1.0, "S": 2.0, "gamma": 1.0},
                           numerics={"dt": dt, "t_end": t_end, "tol_rel": 0.0, **numerics}, output=QUIET)


@pytest.mark.parametrize("remesh", ["every-step", "when-needed"])
def test_forward_euler_grows_the_hemisphere_by_one_plus_s_dt_over_three_each_step(remesh):
    """(27) with v·ν = S R/3: R_N = R0 (1 + SΔt/3)^N, up to the velocity's error (1e-5 at M = 16)."""
    res = nl.simulate(_hemisphere(remesh=remesh))
    assert res.status == "finished"
    P = res.final_boundary
    R = np.hypot(*P.T)
    assert np.abs(R - (1 + 2 * 0.05 / 3) ** 4).max() < 2e-4
    np.testing.assert_array_equal(P[::-1] * (1, -1), P)  # the outline stays symmetric to the last bit
    # |Ω| is the volume of revolution of the polygon.
    assert res.area[-1] == AXI.measure(P)


def test_the_volume_follows_the_growth_integral():
    res = nl.simulate(_hemisphere(dt=0.02, integrator="rk4"))  # area_expected: the trapezoidal rule in time
    assert abs(res.area[-1] - res.area_expected[-1]) / res.area[-1] < 1e-4
    R = np.hypot(*res.final_boundary.T)
    assert np.abs(R - float(hemisphere_exact(0.2)["R"])).max() < 1e-4


def test_the_moving_mesh_moves_the_axis_with_the_tip():
    res = nl.simulate(_hemisphere(remesh="when-needed"))
    assert res.meshes == 1  # a uniform dilation is a similarity: the first mesh moves all the way


def test_the_summary_reports_the_volume_and_the_hemispheres_exact_radius(tmp_path):
    from conftest import run_cli

    code, res = run_cli(["hemisphere", "--set", "numerics.t_end=0.1", "--set", "numerics.dt=0.05",
                         "--set", "numerics.tol_rel=0",
                         "--set", "shape.M=16", "--set", "output.vtk=false", "--set", "output.figures=[\"area\"]",
                         "--set", "output.animation=false"], tmp_path)
    assert code == 0
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["volume"] == pytest.approx(res.area[-1])
    assert s["volume_balance_rel"] < 1e-2  # forward Euler's O(Δt) at Δt = 0.05
    assert s["area"] == pytest.approx(nl.curve.boundary.Boundary(res.final_boundary).area)
    assert s["area_expected"] is None
    assert s["radius_exact"] == pytest.approx(float(hemisphere_exact(0.1)["R"]))
    euler = (1 + 2 * 0.05 / 3) ** 2  # two steps of forward Euler on the exact velocity
    assert s["max_radial_error"] == pytest.approx(abs(euler - s["radius_exact"]), abs=1e-4)
    assert (tmp_path / "area.png").exists() and (tmp_path / "revolution.png").exists()  # the body, drawn too


@pytest.mark.parametrize("shape, word", [
    ({"kind": "semicircle", "M": 15}, "even M"),
    ({"kind": "three-bumps", "M": 48}, "symmetric about the axis"),
])
def test_an_outline_that_is_no_section_of_revolution_is_refused_up_front(shape, word):
    with pytest.raises(ParameterError, match=word):
        nl.scenes.Scene("bad", shape={**shape, "symmetry": "axisymmetric"}, physics={"S": 2.0})


def test_the_flux_motion_is_refused_with_the_reason():
    with pytest.raises(ParameterError, match="numerics.motion"):
        _hemisphere(motion="flux")


def test_the_semi_implicit_hemisphere_converges_to_the_explicit_one():
    """The mesh's own curvature (first order in space at the wall, where (13) holds weakly): the two runs'
    distance falls at least linearly in h (measured 1.8e-3, 8.2e-4, 2.9e-4 at M = 16, 32, 64)."""
    gap = []
    for M in (16, 32):
        a = nl.simulate(_hemisphere(M=M, t_end=0.1)).final_boundary
        b = nl.simulate(_hemisphere(M=M, t_end=0.1, surface_tension="semi-implicit")).final_boundary
        gap.append(np.abs(a - b).max())
    assert gap[1] < 0.55 * gap[0] and gap[0] < 3e-3


def test_the_free_surface_hemisphere_grows_as_the_paper_skins():
    a = nl.simulate(_hemisphere(t_end=0.1)).final_boundary
    b = nl.simulate(_hemisphere(t_end=0.1, skin="free-surface")).final_boundary
    assert np.abs(a - b).max() < 1e-4


def test_the_built_in_scenes_of_revolution_compose():
    for name in ("hemisphere", "tip-growth-3d"):
        sc = nl.scenes.load(name)
        assert sc.shape["symmetry"] == "axisymmetric"
        assert sc.compose().symmetry.name == "axisymmetric"


def test_a_field_fed_through_the_skin_gains_the_flux_times_the_surface_of_revolution():
    """d/dt ∫ c dV = ∫Γ1 g dA: with g = 1 on a resting hemisphere, 0.1 × the polygon's lateral area."""
    sc = nl.scenes.Scene("f", shape={"kind": "semicircle", "M": 16, "R0": 1.0, "symmetry": "axisymmetric"},
                         physics={"mu": 1.0, "S": 0.0, "gamma": 1.0},
                         numerics={"dt": 0.02, "t_end": 0.1, "tol_rel": 0.0},
                         fields={"c": {"D": 1.0, "gamma1": {"flux": 1.0}}}, output=QUIET)
    res = nl.simulate(sc)
    U = res.final_boundary[8:]
    lateral = np.pi * np.sum((U[:-1, 1] + U[1:, 1]) * np.linalg.norm(np.diff(U, axis=0), axis=1))
    assert res.diagnostics["total_c"][-1] == pytest.approx(0.1 * lateral, rel=1e-6)
    assert res.diagnostics["total_c"][-1] > 1.9 * 0.1 * np.pi  # a surface of revolution, not a curve's length π


def _of_revolution(name):
    """A built-in planar scene as a bud of revolution, two steps of 0.01."""
    return nl.scenes.load(name).with_values({"shape.symmetry": "axisymmetric", "numerics.t_end": 0.02,
                                             "numerics.dt": 0.01, **{f"output.{k}": v for k, v in QUIET.items()}})


def test_the_aer_scene_runs_as_a_bud_of_revolution():
    res = nl.simulate(_of_revolution("aer-outgrowth"))
    assert res.status == "finished"
    assert res.diagnostics["total_fgf"][-1] > 0


def test_a_stiff_rod_carried_by_the_tissue_runs_as_a_bud_of_revolution():
    """A variable μ read from a material field: the curl–div form's extra terms, weighted."""
    sc = _of_revolution("condensation")
    res = nl.simulate(sc)
    assert res.status == "finished"
    soft = nl.simulate(sc.with_values({"physics.mu": 1.0})).final_boundary
    assert np.abs(res.final_boundary - soft).max() > 1e-7  # the rod changes the flow (9.4e-7 by t = 0.02)


def test_a_sweep_runs_buds_of_revolution():
    res = nl.sweep("hemisphere", {"shape.M": [8, 16]}, values={"numerics.t_end": 0.01, "numerics.tol_rel": 0.0},
                   workers=0)
    assert [r["status"] for r in res.rows] == ["finished", "finished"]
    assert all(r["area"] > 0 for r in res.rows)
