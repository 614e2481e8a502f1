"""ngslimb.verify.exact: the manufactured solution solves (6)–(11), the exact ellipse is the ellipse."""

import ast
import math
from pathlib import Path

import numpy as np
import pytest

from ngslimb.curve.shapes import half_ellipse, semicircle
from ngslimb.verify import exact
from ngslimb.verify.exact import (
    ExactEllipse,
    closest_theta,
    ellipse_points,
    kappa_exact,
    mms_coefficients,
    mms_force,
    mms_pressure,
    mms_S,
    mms_velocity,
)

MU, GAMMA = 2.5, 0.7  # not 1, so that a lost μ or γ shows
A, B = 1.5, 1.0


# Manufactured solution, by central differences at random points of the half disc
@pytest.fixture(scope="module")
def xy():
    rng = np.random.default_rng(1)
    r, th = np.sqrt(rng.uniform(0, 1, 50)), rng.uniform(-np.pi / 2, np.pi / 2, 50)
    return r * np.cos(th), r * np.sin(th)


def _d(f, x, y, dx, dy, e):
    return (np.array(f(x + dx, y + dy)) - np.array(f(x - dx, y - dy))) / (2 * e)


def _grad(f, x, y, e=1e-5):
    return np.array([_d(f, x, y, e, 0, e), _d(f, x, y, 0, e, e)])


def _laplacian(f, x, y, e=1e-3):
    return (np.array(f(x + e, y)) + np.array(f(x - e, y)) + np.array(f(x, y + e)) + np.array(f(x, y - e))
            - 4 * np.array(f(x, y))) / e**2


def test_divergence_is_S(xy):
    x, y = xy
    J = _grad(mms_velocity, x, y)  # J[k, c] = ∂v_c/∂x_k
    assert np.allclose(J[0, 0] + J[1, 1], mms_S(x, y), rtol=0, atol=1e-9)  # (7)
    assert mms_S(x, y).min() > 0.2  # S ≥ 0, as the model asks


def test_force_balances_the_momentum_equation(xy):
    x, y = xy
    p = lambda x, y: mms_pressure(x, y, gamma=GAMMA)  # noqa: E731
    f = -MU * _laplacian(mms_velocity, x, y) + _grad(p, x, y) - MU / 3 * _grad(mms_S, x, y)  # (6)
    assert np.allclose(np.array(mms_force(x, y, mu=MU)), f, rtol=0, atol=1e-5)
    # The finite differences are accurate far below the size of f itself.
    assert np.abs(f).max() > 1.0


def test_boundary_conditions():
    th = np.linspace(-np.pi / 2, np.pi / 2, 17)
    v1, v2 = mms_velocity(np.cos(th), np.sin(th))
    assert np.allclose(-v1 * np.sin(th) + v2 * np.cos(th), 0, atol=1e-15)  # (8): v·τ = 0 on the circle
    assert np.allclose(mms_pressure(np.cos(th), np.sin(th), gamma=GAMMA), GAMMA * 1.0, atol=1e-15)  # (9), κ = 1
    y = np.linspace(-1, 1, 17)
    assert np.all(mms_velocity(0 * y, y)[0] == 0)  # (10)
    e = 1e-6
    curl = _d(lambda x, y: mms_velocity(x, y)[1], 0 * y, y, e, 0, e) - _d(lambda x, y: mms_velocity(x, y)[0],
                                                                           0 * y, y, 0, e, e)
    assert np.abs(curl).max() < 1e-9  # (11)


def test_any_module_with_cos_sin_exp_will_do():
    x, y = 0.3, -0.4
    for f in (mms_velocity, mms_S, mms_pressure, mms_force):
        assert np.allclose(f(x, y, math), f(np.array(x), np.array(y), np))


def test_coefficient_functions_match_numpy():
    ng = pytest.importorskip("ngsolve")
    from netgen.geom2d import unit_square

    mesh = ng.Mesh(unit_square.GenerateMesh(maxh=0.5))
    cf = mms_coefficients(mu=MU, gamma=GAMMA)
    for x, y in ((0.3, 0.4), (0.8, 0.1)):
        mip = mesh(x, y)
        assert np.allclose(cf["velocity"](mip), mms_velocity(x, y), atol=1e-14)
        assert cf["S"](mip) == pytest.approx(mms_S(x, y), abs=1e-14)
        assert cf["pressure"](mip) == pytest.approx(mms_pressure(x, y, gamma=GAMMA), abs=1e-14)
        assert np.allclose(cf["force"](mip), mms_force(x, y, mu=MU), atol=1e-13)


def test_ngsolve_is_imported_only_inside_functions():
    tree = ast.parse(Path(exact.__file__).read_text())
    top = [n for n in tree.body if isinstance(n, (ast.Import, ast.ImportFrom))]
    names = [a.name for n in top for a in n.names] + [n.module or "" for n in top if isinstance(n, ast.ImportFrom)]
    assert not [m for m in names if m.split(".")[0] in ("ngsolve", "netgen")], names


# The half-ellipse
def test_kappa_exact_closed_form():
    assert np.allclose(kappa_exact(np.linspace(-1.5, 1.5, 7), 2.0, 2.0), 0.5)
    # Ends of the axes: κ = a/b² at θ = 0, b/a² at θ = ±π/2.
    assert kappa_exact(0.0, A, B) == pytest.approx(A / B**2)
    assert kappa_exact(np.pi / 2, A, B) == pytest.approx(B / A**2)


def test_exact_ellipse_curvature_and_normal_are_the_closed_forms():
    M = 12
    c = ExactEllipse(half_ellipse(M, a=A, b=B).points, A, B)
    th = -np.pi / 2 + np.pi * np.arange(M + 1) / M
    assert np.allclose(c.kappa, kappa_exact(th, A, B), rtol=1e-13)
    n = np.c_[B * np.cos(th), A * np.sin(th)]
    assert np.allclose(c.normal, n / np.linalg.norm(n, axis=1)[:, None], atol=1e-14)
    # Inside the pieces too (what κ at quadrature points uses), and the points are on the ellipse.
    i, u = np.repeat(np.arange(M), 3), np.tile([0.2, 0.5, 0.9], M)
    th_iu = -np.pi / 2 + np.pi * (i + u) / M
    assert np.allclose(c.curvature(i, u), kappa_exact(th_iu, A, B), rtol=1e-13)
    assert np.allclose(c.point(i, u), np.c_[A * np.cos(th_iu), B * np.sin(th_iu)], atol=1e-15)
    assert np.array_equal(c.point(np.arange(M), 0.0), c.points[:-1])


def test_exact_ellipse_is_a_circle_when_a_equals_b():
    c = ExactEllipse(semicircle(16, R0=2.0).points, 2.0, 2.0)
    assert np.allclose(c.kappa, 0.5, rtol=1e-13)
    assert np.allclose(c.normal, c.points / 2.0, atol=1e-14)


def test_exact_ellipse_refuses_other_points():
    with pytest.raises(ValueError, match="equal-angle points"):
        ExactEllipse(half_ellipse(12, a=1.0, b=1.0).points, A, B)
    P = ellipse_points(-np.pi / 2 + np.pi * np.sqrt(np.arange(13) / 12), A, B)  # not equal-angle
    with pytest.raises(ValueError):
        ExactEllipse(P, A, B)


def test_closest_theta_finds_the_foot_of_a_normal_offset():
    th0 = np.linspace(-1.4, 1.4, 9)
    n = np.c_[B * np.cos(th0), A * np.sin(th0)]
    n /= np.linalg.norm(n, axis=1)[:, None]
    # Off the ellipse along its normal, by less than the radius of curvature (≥ b²/a = 0.67).
    p = np.c_[A * np.cos(th0), B * np.sin(th0)] + 0.05 * np.sin(3 * th0)[:, None] * n
    assert np.allclose(closest_theta(p, th0 + 0.02, A, B), th0, atol=1e-12)
    assert not np.allclose(closest_theta(p, th0 + 0.02, A, B, steps=1), th0, atol=1e-6)  # it iterates


def test_ellipse_points_end_on_the_axis():
    th = -np.pi / 2 + np.pi * np.arange(33) / 32
    P = ellipse_points(th, A, B)
    assert P[0, 0] == 0.0 and P[-1, 0] == 0.0
    assert np.allclose(P, half_ellipse(32, a=A, b=B).points, atol=1e-15)
