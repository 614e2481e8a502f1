"""Boundary validation and the paper's spline (numpy only)."""

import numpy as np
import pytest

from ngslimb import Boundary, BoundaryError
from ngslimb.curve.shapes import semicircle, three_bumps


def test_spline_curvature_of_circle_converges_to_one_over_R():
    # The uniform-ξ spline of a circle: κ_i → 1/R at second order in 1/M.
    R = 1.7
    errs = []
    Ms = [16, 32, 64, 128]
    for M in Ms:
        sp = semicircle(M=M, R0=R).spline
        errs.append(np.abs(sp.kappa - 1 / R).max())
    rate = -np.polyfit(np.log(Ms), np.log(errs), 1)[0]
    assert abs(rate - 2) < 0.2, f"curvature order {rate:.2f}, errors {errs}"
    assert errs[1] < 2e-3 / R


def test_spline_normals_unit_outward_and_radial():
    b = semicircle(M=32, R0=2.0)
    sp = b.spline
    assert np.allclose(np.linalg.norm(sp.normal, axis=1), 1.0)
    radial = b.points / np.linalg.norm(b.points, axis=1)[:, None]
    # Clamped y' = 0 makes the end normals exactly vertical, (13).
    assert np.allclose(sp.normal[[0, -1]], [[0, -1], [0, 1]], atol=1e-14)
    assert np.abs(sp.normal - radial).max() < 1e-3
    assert np.all(np.einsum("ij,ij->i", sp.normal, radial) > 0.99)


def test_three_bumps_is_the_documented_reading():
    b = three_bumps()
    assert b.M == 48
    assert np.allclose(b.points[:11], np.c_[np.linspace(0, 1, 11), -np.ones(11)])
    assert np.allclose(b.points[-11:], np.c_[np.linspace(1, 0, 11), np.ones(11)])
    assert b.points[:, 0].max() == pytest.approx(1.6)
    assert b.points[27:34, 0].min() == pytest.approx(0.8)  # the inward arc
    # The polygon's area tends to 2 + 0.18π; at M = 48 the chords cut the arcs a little.
    assert b.area == pytest.approx(2 + 0.18 * np.pi, rel=5e-3)
    assert b.area < 2 + 0.18 * np.pi


def test_area_and_moved_keep_ends_on_axis():
    b = semicircle(M=8)
    d = np.full((9, 2), 0.1)
    b2 = b.moved(d)
    assert b2.points[0, 0] == 0.0 and b2.points[-1, 0] == 0.0
    assert b.area == pytest.approx(0.5 * 8 * np.sin(np.pi / 8))


@pytest.mark.parametrize(
    "points, match",
    [
        ([[0, -1], [1, 0.5], [1, -0.5], [0, 1]], "intersects itself"),
        ([[0.1, -1], [1, 0], [0.5, 0.8], [0, 1]], "off the axis"),
        ([[0, -1], [1, 0], [0.5, 0.8], [0.2, 1]], "off the axis"),
        ([[0, 1], [1, 0], [0.5, -0.8], [0, -1]], "clockwise"),
        ([[0, -1], [1, 0], [1, 0], [0, 1]], "repeated"),
        ([[0, -1], [1, 0], [np.nan, 0.5], [0, 1]], "non-finite"),
        ([[0, -1], [1, 0], [0, 1]], "at least 4"),
        ([[0, -1], [1, -0.5], [-0.5, 0], [1, 0.5], [0, 1]], "left of the axis"),
        ([[0, -1], [1, -0.5], [2, -0.5], [1.5, -0.5], [0.5, 0.5], [0, 1]], "folds back"),
    ],
)
def test_invalid_boundaries_raise_clear_errors(points, match):
    with pytest.raises(BoundaryError, match=match):
        Boundary(np.array(points, dtype=float))


def test_self_intersection_found_in_large_boundary_quickly():
    b = semicircle(M=512)
    P = b.points.copy()
    P[200], P[300] = P[300].copy(), P[200].copy()  # swap two far points: a figure eight
    with pytest.raises(BoundaryError, match="intersects itself"):
        Boundary(P)


def test_chord_change_sees_folds_not_translations():
    b = semicircle(16)
    P = b.points
    assert b.chord_change(np.tile([0.0, 0.3], (17, 1)))[1] == pytest.approx(0.0, abs=1e-14)  # slide along the axis
    assert b.chord_change(0.1 * P)[1] == pytest.approx(0.1, rel=1e-12)  # a stretch by 1.1
    saw = 0.05 * (-1.0) ** np.arange(17)[:, None] * b.spline.normal
    i, rho = b.chord_change(saw)
    assert rho == pytest.approx(0.1 / b.chords.min(), rel=0.05) and 0 <= i < 16
    assert b.chord_change(np.full((17, 2), np.nan))[1] == np.inf
