"""ngslimb.verify.convergence: curve distances against closed forms, Pareto fronts, order fits, tables."""

import numpy as np
import pytest

from ngslimb.curve.shapes import semicircle
from ngslimb.verify.convergence import fitted_order, fitted_order_or_nan, markdown_table, pareto_front
from ngslimb.verify.distance import to_polyline
from ngslimb.verify.distance import curve_samples, hausdorff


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


# Pareto front
def _dominated(i, wall, err):
    return any(wall[j] <= wall[i] and err[j] <= err[i] and (wall[j] < wall[i] or err[j] < err[i])
               for j in range(len(wall)))


def test_pareto_front_of_a_known_set_with_ties():
    wall = [1.0, 2.0, 3.0, 0.5, 2.0, 4.0, 1.0, 2.0]
    err = [1e-2, 1e-3, 1e-3, 1e-1, 1e-4, 1e-5, 1e-2, 1e-4]
    # 2 ties 1 in error but is slower; 1 ties 4 in time but is less accurate: both off.
    # 6 and 7 repeat 0 and 4 exactly: a duplicate dominates neither, so both copies stay.
    assert pareto_front(wall, err).tolist() == [3, 0, 6, 4, 7, 5]
    assert pareto_front([1.0], [1.0]).tolist() == [0]
    assert pareto_front([], []).tolist() == []


def test_pareto_front_against_brute_force():
    rng = np.random.default_rng(3)
    for _ in range(20):
        wall, err = np.round(rng.uniform(0, 1, (2, 30)), 1)  # coarse values: many ties
        front = pareto_front(wall, err)
        assert sorted(front.tolist()) == [i for i in range(30) if not _dominated(i, wall, err)]
        assert np.all(np.diff(wall[front]) >= 0) and np.all(np.diff(err[front]) <= 0)


# Orders and tables
def test_fitted_order_is_the_slope_of_the_log_log_fit():
    h = np.array([0.4, 0.2, 0.1, 0.05])
    assert fitted_order(h, 3 * h**2) == pytest.approx(2.0, abs=1e-12)


def test_fitted_order_or_nan_leaves_out_failed_levels():
    h = np.array([0.4, 0.2, 0.1, 0.05])
    err = 3 * h**3
    assert fitted_order_or_nan(h, err) == pytest.approx(3.0, abs=1e-12)
    # A failed level (NaN or None) and an exact zero are left out; the rest still fit.
    assert fitted_order_or_nan(h, [err[0], np.nan, 0.0, err[3]]) == pytest.approx(3.0, abs=1e-12)
    assert fitted_order_or_nan(h, [None, err[1], err[2], None]) == pytest.approx(3.0, abs=1e-12)
    assert fitted_order_or_nan(1 / h, err) == pytest.approx(-3.0, abs=1e-12)  # against M: minus the order
    assert np.isnan(fitted_order_or_nan(h, [np.nan, np.nan, np.nan, err[3]]))
    assert np.isnan(fitted_order_or_nan(h, err, min_points=5))
    assert np.isnan(fitted_order_or_nan([], []))


def test_markdown_table():
    text = markdown_table(["M", "error"], [["16", "1.0e-02"], ["32", ""]])
    assert text == "| M | error |\n|---|---|\n| 16 | 1.0e-02 |\n| 32 |  |"
    assert markdown_table(["a"], []) == "| a |\n|---|"
    with pytest.raises(ValueError, match="2 cells in a table of 3"):
        markdown_table(["a", "b", "c"], [["1", "2"]])
