"""Distances between boundaries (ngslimb.verify.distance): curve to curve, against closed forms."""

import numpy as np
import pytest

from ngslimb.curve.shapes import semicircle
from ngslimb.verify.distance import curve_samples, hausdorff, to_polyline


def _circle(M, R=1.0, dy=0.0):
    """Equal-angle semicircle of radius R centred at (0, dy): a valid boundary for every dy."""
    return semicircle(M, R0=R).points + [0.0, dy]


# Hausdorff distance
@pytest.mark.parametrize("R, dy, expected", [
    (1.01, 0.0, 0.01),  # concentric: |R − R'|
    (1.0, 0.02, 0.02),  # shifted along the axis: the end points are δ apart, every other point less
    (1.01, 0.02, 0.03),  # both: |R − R'| + δ, reached at an end point
    (0.97, -0.01, 0.04),
])
def test_hausdorff_of_circles_is_the_known_distance(R, dy, expected):
    # From a point p of one semicircle the nearest point of the other (centre c) is on its
    # radius through p, at distance | |p − c| − R' |; the maximum is at an end point.
    P, Q = _circle(32), _circle(20, R, dy)
    assert hausdorff(P, Q) == pytest.approx(expected, abs=1e-6)
    assert hausdorff(Q, P) == hausdorff(P, Q)


def test_hausdorff_of_identical_curves_is_far_below_the_chord_sagitta():
    P, Q = _circle(32), _circle(20)  # the same circle, different points
    assert hausdorff(P, P) == 0.0
    sagitta = 1 - np.cos(np.pi / 40)  # of the chords of Q: 3.1e-3, h²κ/8 (SPEC §4.3)
    # Chord to chord, the distance would be the sagitta itself (this is what the curves avoid) ...
    assert to_polyline(curve_samples(P), Q).max() == pytest.approx(sagitta, rel=1e-3)
    # ... curve to curve it is the quintic spline's O(h⁴) error only.
    assert hausdorff(P, Q) < 1e-3 * sagitta


def test_curve_samples_lie_on_the_curve_in_order():
    P = _circle(16)
    X = curve_samples(P, n_total=400)
    assert X.shape == (16 * 25 + 1, 2)
    assert np.array_equal(X[[0, -1]], P[[0, -1]])
    assert np.abs(np.linalg.norm(X, axis=1) - 1).max() < 1e-5
    angle = np.arctan2(X[:, 1], X[:, 0])
    assert np.all(np.diff(angle) > 0)
    # At least 8 samples per piece, whatever n_total asks.
    assert len(curve_samples(P, n_total=10)) == 16 * 8 + 1


def test_distance_to_polyline():
    Y = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [2.0, 1.0], [2.0, 2.0]])
    X = np.array([[0.5, 0.2], [1.5, -0.3], [-1.0, 0.0], [2.5, 1.5], [1.8, 0.1], [3.0, 3.0]])
    expected = [0.2, 0.3, 1.0, 0.5, 0.1, np.sqrt(2)]  # foot on a segment, or the nearest end
    assert np.allclose(to_polyline(X, Y), expected, atol=1e-15)
