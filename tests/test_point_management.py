"""Point management in a run: redistribution keeps the semicircle exact; refinement keeps chords in band."""

import numpy as np
import pytest

pytest.importorskip("ngsolve")

from ngslimb import io, scenes, simulate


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
    io.save(res, tmp_path)
    with np.load(tmp_path / "boundaries.npz") as f:
        assert list(f["npoints"]) == list(res.npoints)
        last = f["points"][-1][: f["npoints"][-1]]
        assert np.all(np.isfinite(last)) and np.allclose(last, res.final_boundary)


def test_curvature_weighted_redistribution_runs_three_bumps():
    sc = scenes.load("three-bumps").with_values({"numerics.t_end": 0.01, "numerics.dt": 1e-3,
                                                 "numerics.redistribute": "curvature", "numerics.curvature": "quintic"})
    res = simulate(sc)
    assert res.success and res.managed == res.nsteps
