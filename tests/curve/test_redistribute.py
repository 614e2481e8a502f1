"""Point management in a run: redistribution keeps the semicircle exact; refinement keeps chords in band."""

import numpy as np
import pytest
from conftest import EXAMPLES

pytest.importorskip("ngsolve")

from ngslimb import scenes, simulate
from ngslimb.output.summary import save


def test_redistribution_keeps_the_semicircle_exact():
    sc = scenes.load("semicircle").with_values({"shape.M": 16, "numerics.n_axis": 10, "numerics.t_end": 0.1,
                                                "numerics.redistribute": "arclength"})
    res = simulate(sc)
    R = (1 + 2 * 0.005 / 2) ** 20
    assert res.success and res.managed == 20
    r = np.linalg.norm(res.final_boundary, axis=1)
    assert np.abs(r - R).max() < 1e-12  # equal angles are equal arc lengths: nothing moves


def test_refinement_keeps_chords_in_the_band_and_files_record_it(tmp_path):
    # The semicircle grows 1.65x by t = 0.5: with a band [0.7, 1.3] the chords are
    # re-placed once (R = 1.3: M 16 -> 21), with M = L / h0 equal arcs.
    # The points are re-placed along numerics.curvature: the quintic keeps them on the circle.
    sc = scenes.load("semicircle").with_values({"shape.M": 16, "numerics.n_axis": 10, "numerics.dt": 0.01,
                                                "numerics.chord_band": [0.7, 1.3], "numerics.curvature": "quintic"})
    res = simulate(sc)
    assert res.success and res.managed == 1
    h0 = np.pi / 16
    for k in range(len(res.t)):
        P = res.boundary_at(k)
        c = np.linalg.norm(np.diff(P, axis=0), axis=1)
        assert c.max() <= 1.3 * h0 * (1 + 1e-9) + 0.02 and c.min() >= 0.7 * h0 * (1 - 1e-9)
    assert res.npoints[-1] > res.npoints[0]
    # Still a semicircle of the exact discrete radius, to the accuracy of the quintic
    # the new points are placed on (5e-11 off the circle at M = 16..48).
    R = (1 + 2 * 0.01 / 2) ** 50
    assert abs(res.final_boundary[-1, 1] - R) < 1e-8
    r = np.linalg.norm(res.final_boundary, axis=1)
    assert np.abs(r - R).max() < 1e-6
    save(res, tmp_path)
    with np.load(tmp_path / "boundaries.npz") as f:
        assert list(f["npoints"]) == list(res.npoints)
        last = f["points"][-1][: f["npoints"][-1]]
        assert np.all(np.isfinite(last)) and np.allclose(last, res.final_boundary)


def test_curvature_weighted_redistribution_runs_three_bumps():
    sc = scenes.load("three-bumps").with_values({"numerics.t_end": 0.01, "numerics.dt": 1e-3,
                                                 "numerics.redistribute": "curvature", "numerics.curvature": "quintic"})
    res = simulate(sc)
    assert res.success and res.managed == res.nsteps


def test_chord_turning_grows_M_as_the_tip_sharpens():
    # Growth at the tip sharpens it: once the points (moved by (27)) turn a chord by more than 1.3x
    # Γ1(0)'s largest, they are placed by curvature, and more of them when that is not enough (M 12 -> 16).
    from ngslimb.curve.placement import chord_turning

    sc = scenes.load("tip-growth").with_values({"shape.M": 12, "numerics.n_axis": 6, "numerics.chord_turning": 1.3,
                                                "numerics.t_end": 0.16, "numerics.dt": 4e-3})
    res = simulate(sc)
    assert res.success and res.managed >= 2
    M = res.npoints - 1
    assert M[0] == 12 and M[-1] > 12 and np.all(np.diff(M) >= 0)
    curve = sc.numerics["curvature"]
    theta0 = chord_turning(res.boundary_at(0), curve).max()
    theta = np.array([chord_turning(res.boundary_at(k), curve).max() for k in range(len(res.t))])
    assert theta.max() <= 1.3 * theta0 * (1 + 1e-6)  # every state after a step is inside the band
    assert theta.max() > 1.1 * theta0  # and the bend did sharpen between re-placements


def test_chord_turning_leaves_a_semicircle_alone():
    # Uniform growth of a semicircle turns every chord by π/M for ever: M stays, nothing is re-placed.
    sc = scenes.load("semicircle").with_values({"shape.M": 12, "numerics.n_axis": 6, "numerics.t_end": 0.05,
                                                "numerics.chord_turning": 1.2})
    res = simulate(sc)
    assert res.success and res.managed == 0 and set(res.npoints) == {13}


@pytest.mark.parametrize("values, match", [
    ({"numerics.chord_turning": 1.0}, "chord_turning must be 0 .off. or a factor > 1"),
    ({"numerics.chord_turning": -2.0}, "chord_turning must be 0"),
    ({"numerics.chord_turning": 1.5, "numerics.chord_band": [0.5, 1.5]}, "both choose M"),
])
def test_chord_turning_bad_values(values, match):
    from ngslimb import ParameterError

    with pytest.raises(ParameterError, match=match):
        simulate(scenes.load("semicircle").with_values({"numerics.t_end": 0.005, **values}))


def test_the_keyhole_scene_is_a_valid_outline():
    from pathlib import Path

    sc = nl_scene("keyhole.toml")
    b = sc.make_boundary()
    assert sc.warnings == [] and b.M == 48 and sc.numerics["chord_turning"] == 2.0
    assert b.points[0, 0] == 0.0 and b.points[-1, 0] == 0.0
    assert Path(sc.shape["file"]).name == "keyhole.csv"


def nl_scene(name):
    import ngslimb as nl

    return nl.Scene.from_toml(EXAMPLES / name)


def _slit_depth(points) -> float:
    """x of Γ1 where it crosses the x axis nearest the axis of symmetry's far side: the notch's bottom."""
    P = np.asarray(points)
    i = np.argmin(np.abs(P[:, 1]) + 10 * (P[:, 0] < 0.3))
    return float(P[i, 0])


@pytest.mark.slow
def test_a_closing_notch_fills_only_where_the_points_follow_the_bend():
    # The keyhole's notch closes to a slit by t = 0.03. Equal arcs at M = 48 keep a few points in it and the
    # slit stays to t = 0.2 (its bottom at x = 0.9); following the bend, the notch fills (x = 1.45, the
    # reference of examples/work_precision.py case (c)).
    sc = nl_scene("keyhole.toml")
    follow = simulate(sc)
    fixed = simulate(sc.with_values({"numerics.chord_turning": 0.0}))
    assert follow.success and fixed.success
    # By curvature while the slit is sharp (uneven chords), and back to equal arcs once it has filled.
    chords = [np.linalg.norm(np.diff(follow.boundary_at(k), axis=0), axis=1) for k in range(len(follow.t))]
    ratios = [c.min() / c.max() for c in chords]
    assert min(ratios) < 0.3 and ratios[-1] > 0.8
    assert _slit_depth(follow.final_boundary) > 1.4
    assert _slit_depth(fixed.final_boundary) < 1.1
