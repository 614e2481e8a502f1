"""A run against observed outlines (ngslimb.verify.observed): distances that are right, and say where."""

import numpy as np
import pytest

pytest.importorskip("ngsolve")
from conftest import small_semicircle

import ngslimb as nl
from ngslimb.errors import NgslimbError, ParameterError
from ngslimb.output.plotting import plot_observed
from ngslimb.verify.observed import compare, outline_distance


def _arc(R, M=48, bump=0.0, where=0.5, width=0.1):
    """A half circle of radius R, with a radial bump of height `bump` centred at arc fraction `where`."""
    s = np.linspace(0, 1, M + 1)
    r = R + bump * np.exp(-(((s - where) / width) ** 2))
    th = -np.pi / 2 + np.pi * s
    P = np.c_[r * np.cos(th), r * np.sin(th)]
    P[[0, -1], 0] = 0.0
    return P


def test_two_half_circles_are_their_radii_apart_everywhere():
    d = outline_distance(_arc(1.0), _arc(1.05, M=200))
    # The axis ends differ too (the radius there is the same 0.05): every sample 0.05 away.
    assert d.mean == pytest.approx(0.05, rel=2e-3) and d.max == pytest.approx(0.05, rel=2e-3)
    assert np.allclose(d.d, 0.05, rtol=5e-3) and d.s[0] == 0 and d.s[-1] == 1


def test_the_profile_shows_where_the_run_misses():
    d = outline_distance(_arc(1.0), _arc(1.0, M=400, bump=0.03, where=0.7))
    assert d.max == pytest.approx(0.03, rel=2e-2)
    assert d.to_json()["worst_s"] == pytest.approx(0.7, abs=0.01)
    assert d.d[d.s < 0.4].max() < 1e-4  # far from the bump the run is on the outline
    assert d.mean < 0.2 * d.max


def test_a_bad_observed_outline_is_refused():
    with pytest.raises(ParameterError, match=r"finite points of shape \(k, 2\)"):
        outline_distance(_arc(1.0), np.zeros((5, 3)))
    bad = _arc(1.0)
    bad[3] = np.nan
    with pytest.raises(ParameterError, match="non-finite"):
        outline_distance(_arc(1.0), bad)


def test_a_run_is_compared_at_its_output_times_and_drawn(tmp_path):
    # The semicircle grows as R0 (1 + S dt / 2)^n under forward Euler: observed as the continuum R0 e^(St/2).
    times = [0.1, 0.2]
    res = nl.simulate(small_semicircle(**{"numerics.dt": 0.01, "output.times": times}))
    observed = {t: _arc(np.exp(t), M=100) for t in times}
    rows = compare(res, observed)
    assert [r.t for r in rows] == times
    for r, t in zip(rows, times, strict=True):
        radius = np.linalg.norm(res.boundary_at_time(t)[0])
        assert r.max == pytest.approx(abs(np.exp(t) - radius), rel=0.05, abs=2e-4)
    two = compare(res, {0.1: [observed[0.1], _arc(1.2, M=60)]})  # two embryos at one stage
    assert len(two) == 2 and two[1].max > 0.05
    ax = plot_observed(res, observed)
    assert len(ax.get_lines()) == 4 and "t = 0.1: run (mean" in ax.get_legend().get_texts()[0].get_text()
    with pytest.raises(NgslimbError, match="observed at t = 0.15: no state saved.*set output.times"):
        compare(res, {0.15: observed[0.1]})


def test_register_finds_the_rigid_motion_that_moved_an_outline():
    from ngslimb.verify.distance import curve_samples
    from ngslimb.verify.observed import move_rigidly, register, rigid_modes

    th = np.linspace(-np.pi / 2, np.pi / 2, 33)
    run = np.c_[1.2 * np.cos(th), np.sin(th)]  # a run's points A0…AM
    traced = curve_samples(run, 300)
    moved = move_rigidly(traced, (0.02, -0.01, np.radians(2.0)))
    m = register(run, moved)
    back = move_rigidly(moved, m)
    # Back to 1e-3 of the motion: near the ends a moved outline's samples see the run's end, not its normal.
    assert np.abs(back - traced).max() < 3e-5
    assert outline_distance(run, back).mean < 3e-5 and outline_distance(run, moved).mean > 5e-3
    # The modes are the first order of the motion: a small motion changes the signed distances by A m.
    A = rigid_modes(traced, 50)
    small = (1e-5, -2e-5, 3e-5)
    before = outline_distance(run, traced, n=50).signed
    change = outline_distance(run, move_rigidly(traced, small), n=50).signed - before
    assert np.abs(change - A @ small)[1:-1].max() < 1e-7  # the two ends see the run's ends: not its normal
