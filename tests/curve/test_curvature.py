"""Curve representations (ngslimb.curve.curvature): one interface, orders measured per registry entry."""


import numpy as np
import pytest
from conftest import load_example
from scipy.interpolate import make_interp_spline

from ngslimb import Boundary, BoundarySpline, ParameterError
from ngslimb.curve.curvature import CURVES, Curve, PaperSpline, QuinticSpline, make_curve
from ngslimb.curve.shapes import half_ellipse, semicircle, three_bumps

# Curvature order on the half-ellipse a = 1.5, b = 1, M = 16…256 (as in
# examples/curvature_order.py), at the nodes and at interior points: the theory's 2 for
# the paper's cubic spline and 4 for the quintic. "jittered" (chords alternating 5 : 3)
# is absent for "spline": with the uniform ξ the paper's κ does not converge at all
# there (error ≈ 1.2 at every M). Measured fits: spline 2.00 everywhere; quintic 4.20 /
# 4.18 (equal-angle), 4.09 / 4.12 (smooth), 3.82 / 3.65 (jittered, nodes / interior).
EXPECTED_ORDER = {
    "spline": {"equal-angle": 2.0, "smooth": 2.0},
    "quintic": {"equal-angle": 4.0, "smooth": 4.0, "jittered": 4.0},
}
ORDER_TOL = 0.2
# Not within ORDER_TOL of theory, so the measured value is pinned: the quintic's
# interior curvature on jittered chords is pre-asymptotic at M = 16 (rates between
# successive M 3.22, 3.56, 3.82, 3.95, reaching 4 only at the finest levels).
MEASURED_ORDER = {("quintic", "jittered", "interior points"): 3.65}
A, B = 1.5, 1.0
MS = np.array([16, 32, 64, 128, 256])


def _ellipse(case, M):
    s = np.arange(M + 1) / M
    if case == "smooth":
        s = s + 0.5 * np.sin(2 * np.pi * s) / (2 * np.pi)
    elif case == "jittered":
        s[1:-1:2] += 0.25 / M
    theta = -np.pi / 2 + np.pi * s
    P = np.c_[A * np.cos(theta), B * np.sin(theta)]
    P[[0, -1], 0] = 0.0
    return P, theta


def _kappa(theta):
    return A * B / (A**2 * np.sin(theta) ** 2 + B**2 * np.cos(theta) ** 2) ** 1.5


def _errors(cls, case, M):
    P, theta = _ellipse(case, M)
    c = cls(P)
    i = np.repeat(np.arange(M), 3)
    u = np.tile([0.25, 0.5, 0.75], M)
    p, th = c.point(i, u), (1 - u) * theta[i] + u * theta[i + 1]
    for _ in range(6):  # Newton for the closest ellipse point: (e(θ) − p)·e'(θ) = 0, e'' = −e
        e = np.c_[A * np.cos(th), B * np.sin(th)]
        d1 = np.c_[-A * np.sin(th), B * np.cos(th)]
        th = th - ((e - p) * d1).sum(1) / ((d1 * d1).sum(1) - ((e - p) * e).sum(1))
    return np.abs(c.kappa - _kappa(theta)).max(), np.abs(c.curvature(i, u) - _kappa(th)).max()


def _rate(errs):
    return -np.polyfit(np.log(MS), np.log(errs), 1)[0]


def test_every_curve_has_an_expected_order():
    assert set(EXPECTED_ORDER) == set(CURVES), "measure the order of a new curve and add it to EXPECTED_ORDER"


@pytest.mark.parametrize("name, case", [(n, c) for n in sorted(EXPECTED_ORDER) for c in EXPECTED_ORDER[n]])
def test_curvature_order_on_half_ellipse(name, case):
    errs = np.array([_errors(CURVES[name], case, M) for M in MS])
    expected = EXPECTED_ORDER[name][case]
    for where, e in zip(("nodes", "interior points"), errs.T, strict=False):
        rate = _rate(e)
        target = MEASURED_ORDER.get((name, case, where), expected)
        assert abs(rate - target) <= ORDER_TOL, (
            f"{name}, {case} spacing: curvature order at {where} {rate:.2f}, expected {target} "
            f"(theory {expected}); errors {e}"
        )


def test_half_ellipse_shape_is_the_equal_angle_case():
    P, _ = _ellipse("equal-angle", 32)
    assert np.allclose(half_ellipse(32, a=A, b=B).points, P, atol=1e-15)


def test_quintic_beats_spline_on_half_ellipse():
    for case in ("equal-angle", "smooth"):
        e_spline = _errors(PaperSpline, case, 64)
        e_quintic = _errors(QuinticSpline, case, 64)
        # Measured at M = 64: 60× (equal angles), 2500× (smooth spacing) smaller.
        assert max(e_quintic) < 0.05 * min(e_spline), (case, e_spline, e_quintic)


@pytest.mark.parametrize("boundary", [semicircle(7), half_ellipse(32, a=A, b=B), three_bumps(48)], ids=repr)
def test_spline_curve_reproduces_boundary_spline_exactly(boundary):
    P, M = boundary.points, boundary.M
    ref = BoundarySpline(P)
    c = make_curve("spline", P)
    assert np.array_equal(c.kappa, ref.kappa)
    assert np.array_equal(c.normal, ref.normal)
    assert np.array_equal(c.tangent, ref.tangent)
    assert np.array_equal(boundary.curve("spline").kappa, boundary.spline.kappa)
    i = np.arange(M)[:, None]
    u = np.array([0.0, 0.3, 0.5, 1.0])
    xi = (i + u) / M
    assert np.array_equal(c.curvature(i, u), ref.curvature(xi))
    assert np.array_equal(c.normal_at(i, u), ref.normal_at(xi))
    assert np.allclose(c.point(i, u), ref(xi), rtol=0, atol=1e-15)


@pytest.mark.parametrize("name", sorted(CURVES))
def test_semicircle_normals_radial_ends_exact_and_interpolation(name):
    R, M = 2.0, 32
    b = semicircle(M, R0=R)
    c = b.curve(name)
    radial = b.points / R
    # Equal-angle points on a circle: the nodes are symmetric, the normals radial to round-off.
    assert np.abs(c.normal - radial).max() < 1e-13
    # Γ1 meets the axis at a right angle (13): end normals exactly vertical.
    assert np.array_equal(c.normal[[0, -1]], [[0.0, -1.0], [0.0, 1.0]])
    assert np.array_equal(c.normal_at([0, M - 1], [0.0, 1.0]), [[0.0, -1.0], [0.0, 1.0]])
    assert np.array_equal(c.tangent, np.c_[-c.normal[:, 1], c.normal[:, 0]])
    i = np.arange(M)
    assert np.array_equal(c.point(i, 0.0), b.points[:-1])
    assert np.array_equal(c.point(i, 1.0), b.points[1:])
    # Pieces join: the end of piece i and the start of piece i + 1 are one point.
    assert np.array_equal(c.normal_at(i[:-1], 1.0), c.normal_at(i[1:], 0.0))
    # Inside the pieces: on the circle, radial, κ = 1/R (to the representation's accuracy).
    u = np.linspace(0, 1, 9)
    p, n = c.point(i[:, None], u), c.normal_at(i[:, None], u)
    tol = {"spline": 1e-4, "quintic": 1e-8}[name]
    assert np.abs(np.linalg.norm(p, axis=-1) - R).max() < tol
    assert np.abs(n - p / np.linalg.norm(p, axis=-1, keepdims=True)).max() < 2 * tol
    assert np.abs(c.curvature(i[:, None], u) - 1 / R).max() < 10 * tol
    assert np.allclose(np.einsum("...j,...j->...", c.tangent_at(i[:, None], u), n), 0, atol=1e-14)


def test_quintic_is_the_periodic_interpolant_of_the_reflected_curve():
    # The documented construction: Γ1 and its mirror image as one closed curve.
    P = three_bumps(48).points
    c = QuinticSpline(P)
    s, L = c.s, c.s[-1]
    Q = np.vstack([P, P[-2:0:-1] * [-1, 1], P[:1]])
    per = make_interp_spline(np.r_[s, 2 * L - s[-2::-1]], Q, k=5, bc_type="periodic")
    i, u = np.repeat(np.arange(48), 5), np.tile(np.linspace(0, 1, 5), 48)
    sq = (1 - u) * s[i] + u * s[i + 1]
    assert np.allclose(c.point(i, u), per(sq), atol=1e-12)
    d1, d2 = per(sq, 1), per(sq, 2)
    kappa = (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / np.linalg.norm(d1, axis=1) ** 3
    assert np.allclose(c.curvature(i, u), kappa, atol=1e-9)


def test_paper_spline_is_the_periodic_cubic_of_the_reflected_curve_in_xi():
    P = half_ellipse(16, a=A, b=B).points
    Q = np.vstack([P, P[-2:0:-1] * [-1, 1], P[:1]])
    per = make_interp_spline(np.arange(33) / 16, Q, k=3, bc_type="periodic")
    xi = np.linspace(0, 1, 101)
    d1, d2 = per(xi, 1), per(xi, 2)
    kappa = (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / np.linalg.norm(d1, axis=1) ** 3
    assert np.allclose(BoundarySpline(P).curvature(xi), kappa, atol=1e-11)


def _slanted(M):
    # An arc of the unit circle centred (−0.5, 0): it meets the axis at 60°, not 90°.
    theta = np.linspace(-np.pi / 3, np.pi / 3, M + 1)
    P = np.c_[np.cos(theta) - 0.5, np.sin(theta)]
    P[[0, -1], 0] = 0.0
    return P


@pytest.mark.parametrize("name", sorted(CURVES))
@pytest.mark.parametrize(
    "P",
    [semicircle(3).points, semicircle(4).points, three_bumps(48).points, _slanted(5), _slanted(40),
     half_ellipse(512, a=A, b=B).points],
    ids=["semicircle3", "semicircle4", "three_bumps", "slanted5", "slanted40", "ellipse512"],
)
def test_edge_cases_are_finite_and_unit(name, P):
    c = make_curve(name, P)
    M = len(P) - 1
    i, u = np.arange(M)[:, None], np.linspace(0, 1, 7)
    for a in (c.kappa, c.normal, c.curvature(i, u), c.point(i, u)):
        assert np.all(np.isfinite(a))
    assert np.allclose(np.linalg.norm(c.normal_at(i, u), axis=-1), 1.0)
    # The quintic zeroes y' at the ends; the paper's spline evaluates its clamped
    # y'(1) = 0 from the last cubic, exact only to round-off off the semicircle.
    atol = 0.0 if name == "quintic" else 1e-14
    assert np.allclose(c.normal[[0, -1]], [[0.0, -1.0], [0.0, 1.0]], rtol=0, atol=atol)


def test_quintic_on_three_bumps_recovers_the_arcs_away_from_the_joints():
    c = QuinticSpline(three_bumps(48).points)
    # Pieces 14…21 are the middle of the radius-0.6 arc, ≥ 4 pieces from a curvature jump.
    k = c.curvature(np.arange(14, 22), 0.5)
    assert np.abs(k - 1 / 0.6).max() < 0.05
    assert np.abs(c.kappa[:5]).max() < 0.1  # the flat bottom, far from the arc


def test_broadcasting_and_bad_indices():
    c = QuinticSpline(semicircle(8).points)
    assert c.curvature(np.arange(8)[:, None], np.linspace(0, 1, 5)).shape == (8, 5)
    assert c.point(3, 0.5).shape == (2,)
    assert c.curvature(3, 0.5).shape == ()
    assert c.tangent_at([1, 2], 0.5).shape == (2, 2)
    with pytest.raises(IndexError):
        c.point(8, 0.0)
    with pytest.raises(TypeError):
        c.point(1.0, 0.0)


def test_make_curve_registry_and_errors():
    P = semicircle(8).points
    assert isinstance(make_curve("quintic", P), QuinticSpline)
    assert isinstance(make_curve(PaperSpline, P), PaperSpline)
    assert all(issubclass(cls, Curve) and cls.name == name for name, cls in CURVES.items())
    with pytest.raises(ParameterError, match=r"numerics\.curvature.*quintic.*spline.*'bogus'"):
        make_curve("bogus", P)
    with pytest.raises(ParameterError, match="numerics.curvature"):
        make_curve(["spline"], P)
    b = Boundary(P)
    assert b.curve("quintic") is b.curve("quintic")
    assert b.curve() is b.curve("spline")
    with pytest.raises(ParameterError):
        b.curve("bogus")


def test_curvature_order_example(tmp_path):
    rows = load_example("curvature_order").main(["--quick", "--out", str(tmp_path)])
    cases = ("equal-angle", "smooth", "jittered")
    assert {(r["curve"], r["case"]) for r in rows} == {(n, c) for n in CURVES for c in cases}
    row = next(r for r in rows if r["curve"] == "quintic" and r["case"] == "equal-angle")
    assert row["M"] == 64 and row["err_nodes"] == pytest.approx(2.45e-6, rel=0.02)
    assert (tmp_path / "curvature_order.csv").read_text().startswith("curve,case,order_nodes")
    assert len((tmp_path / "curvature_errors.csv").read_text().splitlines()) == 1 + 3 * 2 * 3
