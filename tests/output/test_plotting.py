"""Figures (ngslimb.plotting): each function draws, returns its Axes, and saves a PNG."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest

import ngslimb as nl
from ngslimb import plotting
from ngslimb.errors import ParameterError
from ngslimb.output.boundaries import read_boundaries, write_boundaries


@pytest.fixture(scope="module")
def result():
    # Three Euler steps of the paper's semicircle at M = 16: saved steps 0, 1, 2, 3.
    return nl.simulate(nl.scenes.load("semicircle").replace(M=16, dt=0.005, t_end=0.015))


@pytest.fixture(scope="module")
def solution():
    domain = nl.mesh_domain(nl.shapes.semicircle(M=16))
    return nl.StokesSolver(nl.Physics(mu=1, S=2, gamma=1)).solve(domain)


@pytest.fixture(autouse=True)
def close_figures():
    yield
    plt.close("all")


def saved_png(ax, tmp_path, name):
    path = tmp_path / name
    ax.figure.savefig(path, dpi=60)
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 1000
    return path


def legend_texts(ax):
    return [t.get_text() for t in ax.get_legend().get_texts()]


def test_plot_boundaries_result_default_steps(result, tmp_path):
    ax = plotting.plot_boundaries(result)
    assert isinstance(ax, matplotlib.axes.Axes)
    # first, middle and last saved boundaries (Fig. 3 shows steps 0, 50, 100)
    assert legend_texts(ax) == ["t = 0", "t = 0.005", "t = 0.015"]
    assert ax.get_aspect() == 1.0 and ax.get_xlabel() == "x" and ax.get_ylabel() == "y"
    saved_png(ax, tmp_path, "boundaries.png")


def test_plot_boundaries_spline_passes_through_points_and_closes_on_axis(result):
    ax = plotting.plot_boundaries(result, steps=[3])
    (line,) = ax.get_lines()
    xy = line.get_xydata()
    P = result.boundaries[3]
    M = len(P) - 1
    # spline samples hit A_i every 12 samples, then the axis closes the curve at A0
    np.testing.assert_allclose(xy[:-1:12], P, atol=1e-14)
    np.testing.assert_allclose(xy[-1], P[0])
    assert len(xy) == 12 * M + 2
    # between the points the spline bulges outside the chords, towards the circle
    r = np.hypot(*xy[6:-1:12].T)
    assert np.all(r > np.hypot(*(0.5 * (P[:-1] + P[1:])).T))


def test_plot_boundaries_from_npz_dict_by_times_polygon(result, tmp_path):
    write_boundaries(result, tmp_path / "boundaries.npz")
    data = read_boundaries(tmp_path / "boundaries.npz")
    fig, given = plt.subplots()
    ax = plotting.plot_boundaries(data, times=[0.0, 0.0099], ax=given, spline=False)
    assert ax is given
    assert legend_texts(ax) == ["t = 0", "t = 0.01"]  # nearest saved times
    lines = ax.get_lines()
    np.testing.assert_array_equal(lines[1].get_xydata()[:-1], result.boundaries[2])
    # a dict without "step" works too
    plotting.plot_boundaries({"t": data["t"], "points": data["points"]})
    saved_png(ax, tmp_path, "boundaries_npz.png")


def test_plot_boundaries_rejects_bad_selection(result):
    with pytest.raises(ParameterError, match="not saved"):
        plotting.plot_boundaries(result, steps=[0, 7])
    with pytest.raises(ParameterError, match="not both"):
        plotting.plot_boundaries(result, steps=[0], times=[0.0])
    with pytest.raises(ParameterError, match="'points'"):
        plotting.plot_boundaries({"t": result.t})


def test_plot_mesh(solution, tmp_path):
    domain = solution.domain
    ax = plotting.plot_mesh(domain)
    assert isinstance(ax, matplotlib.axes.Axes)
    assert ax.get_title() == f"{domain.nv} vertices, {domain.ntri} triangles"
    assert ax.get_aspect() == 1.0 and ax.get_xlabel() == "x"
    gamma1 = [line for line in ax.get_lines() if line.get_label() == "Γ1"]
    np.testing.assert_array_equal(gamma1[0].get_xydata(), domain.boundary.points)
    saved_png(ax, tmp_path, "mesh.png")


def test_plot_velocity_arrow_length_is_scale_times_speed(solution, tmp_path):
    ax = plotting.plot_velocity(solution, scale=0.2)
    (q,) = [c for c in ax.collections if isinstance(c, matplotlib.quiver.Quiver)]
    assert q.scale_units == "xy" and q.angles == "xy" and q.scale == pytest.approx(5.0)
    assert q.N == solution.domain.nv
    # v = (x, y) on the unit semicircle: the tip at (1, 0) + 0.2 (1, 0) must be in view
    assert ax.get_xlim()[1] >= 1.2
    assert ax.get_aspect() == 1.0 and ax.get_ylabel() == "y"
    saved_png(ax, tmp_path, "velocity.png")
    with pytest.raises(ParameterError, match="scale"):
        plotting.plot_velocity(solution, scale=0.0)


def test_plot_area(result, tmp_path):
    ax = plotting.plot_area(result)
    measured, expected = ax.get_lines()
    np.testing.assert_array_equal(measured.get_ydata(), result.area)
    np.testing.assert_array_equal(expected.get_xdata(), result.t_all)
    np.testing.assert_array_equal(expected.get_ydata(), result.area_expected)
    assert ax.get_xlabel() == "t" and ax.get_ylabel() == "area"
    saved_png(ax, tmp_path, "area.png")
