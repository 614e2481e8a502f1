"""A bud in three dimensions (``shape.symmetry = "none"``) through the scene, ``nl.simulate``, ``ngslimb run``
and sweeps: the files a planar run writes, where they mean something in 3D."""

import json

import numpy as np
import pytest

import ngslimb as nl
from ngslimb.errors import ParameterError
from ngslimb.simulation.surface_run import SurfaceRun

pytest.importorskip("ngsolve")

SHORT = {"numerics.t_end": 0.04, "numerics.dt": 0.02}


def _lopsided(**values):
    return nl.scenes.load("lopsided-3d").with_values({**SHORT, **values})


def test_ngslimb_run_writes_a_3d_runs_files(tmp_path):
    from conftest import run_cli

    code, res = run_cli(["lopsided-3d", "--set", "numerics.t_end=0.04"], tmp_path)
    assert code == 0 and isinstance(res, SurfaceRun)
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["symmetry"] == "none" and s["status"] == "finished" and s["steps"] == 2
    assert s["volume"] == pytest.approx(res.volume[-1])
    assert s["volume_balance_rel"] < 1e-2
    (x0, y0), (xM, yM) = s["endpoints"]
    assert abs(x0) < 1e-12 and abs(xM) < 1e-12 and y0 < 0 < yM  # the rim, cut by the plane z = 0
    b = nl.output.boundaries.read_boundaries(tmp_path / "boundaries.npz")
    assert b["points"].shape[0] == len(b["t"]) == 3 and b["points"].shape[2] == 2
    surf = np.load(tmp_path / "surfaces.npz")
    assert surf["vertices"].shape[2] == 3
    for name in ("surface.png", "solution.vtu", "diagnostics.csv", "scene.toml"):
        assert (tmp_path / name).exists(), name
    meshio = pytest.importorskip("meshio")
    assert "velocity" in meshio.read(tmp_path / "solution.vtu").point_data
    series = nl.output.vtk.read_pvd(tmp_path / "skin.pvd")
    assert [t for t, _ in series] == pytest.approx(list(b["t"]))
    skin = meshio.read(tmp_path / series[-1][1])
    assert skin.points.shape[1] == 3 and np.isfinite(skin.point_data["normal_velocity"]).all()
    (tmp_path / "surface.png").unlink()
    from ngslimb import cli

    assert cli.main(["plot", str(tmp_path), "--quiet"]) == 0 and (tmp_path / "surface.png").exists()  # drawn again


@pytest.mark.slow  # the run's asymmetry itself: tests/simulation/test_surface_run.py, in the default suite
def test_a_slack_patch_of_skin_off_the_axis_makes_the_bud_lean():
    res = nl.simulate(_lopsided())
    s = nl.output.summary.summary(res)
    lean = abs(s["centroid"][1])
    # Off the axis in y, the patch's side; in z only by the meshes' asymmetry (Netgen's, 3e-6 here).
    assert lean > 1e-4 and abs(s["centroid"][2]) < 0.05 * lean
    # A uniform γ leans too, by the coarse skin's and Netgen's asymmetry (8.5e-5 against 4.3e-4 at t = 0.04,
    # 1.7e-4 against 2.2e-3 at t = 0.2): the patch leans it several times more.
    even = nl.simulate(_lopsided(**{"physics.gamma": 1.0}))
    assert abs(nl.output.summary.summary(even)["centroid"][1]) < lean / 3


@pytest.mark.parametrize("values, word", [
    ({"numerics.kappa_at": "quadrature"}, "numerics.kappa_at"),
    ({"numerics.tol": 1e-3}, "numerics.tol"),
    ({"numerics.integrator": "rk45"}, "numerics.integrator"),
    ({"physics.body_wall": "attached"}, "physics.body_wall"),
    ({"numerics.element": "crouzeix-raviart"}, "numerics.element"),
])
def test_what_a_3d_run_cannot_take_is_refused_up_front(values, word):
    with pytest.raises(ParameterError, match=word):
        _lopsided(**values)


def test_fields_are_refused_for_a_3d_bud():
    sc = nl.scenes.load("aer-outgrowth")
    with pytest.raises(ParameterError, match="fields"):
        sc.with_values({"shape.symmetry": "none"})


def test_a_formula_may_read_z_only_in_three_dimensions():
    with pytest.raises(ParameterError, match="physics.gamma"):
        nl.scenes.load("lopsided-3d").with_values({"shape.symmetry": "axisymmetric"})


@pytest.mark.slow
def test_a_sweep_runs_buds_in_three_dimensions():
    res = nl.sweep(_lopsided(**{"numerics.t_end": 0.02}), {"physics.S": [0.0, 2.0]}, workers=0)
    rows = res.rows
    assert [r["status"] for r in rows] == ["finished", "finished"]
    assert rows[1]["yM"] > rows[0]["yM"]  # growth spreads the base


def test_the_3d_and_axisymmetric_runs_of_one_scene_agree():
    """A symmetric S: the bud of revolution and the bud in three dimensions reach the same tip."""
    S3 = "0.4 + 4*exp(-((x-1)**2 + y**2 + z**2)/0.15)"
    three = nl.simulate(_lopsided(**{"physics.gamma": 1.0, "physics.S": S3, "numerics.skin": "free-surface"}))
    axi = nl.simulate(_lopsided(**{"physics.gamma": 1.0, "physics.S": S3.replace(" + z**2", ""),
                                   "numerics.skin": "free-surface", "shape.symmetry": "axisymmetric",
                                   "numerics.tol_rel": 0.0}))
    tip3 = nl.output.summary.summary(three)["tip"]
    tip2 = float(axi.final_boundary[:, 0].max())
    assert abs(tip3 - tip2) < 0.01 * (tip2 - 1.0) + 2e-3
