"""ngslimb.verify.convergence: curve distances against closed forms, Pareto fronts, order fits, tables."""

import numpy as np
import pytest

from ngslimb.verify.convergence import fitted_order, fitted_order_or_nan, markdown_table, pareto_front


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
