"""Curved boundaries and higher-order elements: geometry and exactness (the orders: test_convergence_space.py)."""

import numpy as np
import pytest

ng = pytest.importorskip("ngsolve")

from ngslimb import shapes
from ngslimb.errors import ParameterError
from ngslimb.fem.stokes import StokesSolver
from ngslimb.mesh.chord_functions import chord_polynomial_cf, chord_polynomials
from ngslimb.mesh.curved import control_points
from ngslimb.mesh.domain import mesh_domain
from ngslimb.model.physics import Physics


def test_control_points_of_a_circle_are_the_tangent_intersections():
    b = shapes.semicircle(M=8)
    C, ok = control_points(b.points, b.curve("quintic").tangent)
    assert ok.all()
    half = np.pi / 16  # half the angle of a chord
    assert np.allclose(np.linalg.norm(C, axis=1), 1 / np.cos(half), atol=1e-6)


def test_control_points_skip_an_inflection():
    P = np.array([[0, -1], [0.5, -0.5], [0.6, 0.0], [0.5, 0.5], [0, 1.0]])
    T = np.array([[1, 0], [0.2, 1], [-0.2, 1], [0.2, 1], [-1, 0]], dtype=float)
    T /= np.linalg.norm(T, axis=1)[:, None]
    _, ok = control_points(P, T)
    assert not ok[1] and not ok[2]  # tangent lines meet behind an end
    assert ok[0] and ok[3]


def test_boundary_elements_are_numbered_as_netgen_segments():
    b = shapes.three_bumps(M=48)
    dom = mesh_domain(b, curve=b.curve("quintic"), geometry_order=2)
    nodes = dom.mesh.ngmesh.Elements1D().NumPy()["nodes"][:, :2] - 1
    for el in dom.mesh.Elements(ng.BND):
        assert tuple(v.nr for v in el.vertices) == tuple(nodes[el.nr])
    chords = dom.element_chord[dom.element_chord >= 0]
    assert sorted(chords.tolist()) == list(range(b.M))  # one element per chord: none split
    assert len(dom.inserted) == 0


# Area error of the curved semicircle mesh at M = 16, geometry order 3 (measured at
# M = 8, 16, 32). Not fitted: spline3 is exact for circular arcs and Curve(3)
# interpolates it, O(h^4): 1.7e-5, 1.4e-6, 8.7e-8. Fitted: Γ1 is then moved onto the
# quintic, whose position error on a circle is O(h^6) (3.8e-9 radially at M = 16), and
# the area error follows it: 5.5e-6, 9.6e-8, 1.5e-9 — the fit keeps the accuracy of the
# interpolated arcs and does better still.
CURVED_AREA_BOUND = {False: 2e-6, True: 2e-7}


@pytest.mark.parametrize("fit", [False, True])
def test_curved_semicircle_area(fit):
    b = shapes.semicircle(M=16)
    dom = mesh_domain(b, n_axis=10, curve=b.curve("quintic"), geometry_order=3, fit=fit)
    err = abs(ng.Integrate(1, dom.mesh) - np.pi / 2)
    assert err < CURVED_AREA_BOUND[fit], err


def test_curvature_at_quadrature_points_integrates_the_turning_angle():
    b = shapes.half_ellipse(M=32, a=1.5, b=1.0)
    c = b.curve("quintic")
    dom = mesh_domain(b, n_axis=16, curve=c, geometry_order=3)
    kappa = chord_polynomial_cf(dom, chord_polynomials(b.points, c))
    # ∫ κ ds over Γ1 is the turning angle of the tangent from A0 to AM: π.
    assert abs(ng.Integrate(kappa * ng.ds("gamma1"), dom.mesh) - np.pi) < 1e-7


def test_taylor_hood_three_needs_a_curved_boundary():
    b = shapes.semicircle(M=8)
    with pytest.raises(ParameterError, match="curved"):
        StokesSolver(Physics(1, 2, 1), "taylor-hood", 3).solve(mesh_domain(b, n_axis=6))


def test_taylor_hood_three_on_the_curved_semicircle_is_nearly_exact():
    b = shapes.semicircle(M=32)
    c = b.curve("quintic")
    dom = mesh_domain(b, curve=c, geometry_order=3)
    sol = StokesSolver(Physics(1.0, 2.0, 1.0), "taylor-hood", 3, kappa_at="quadrature").solve(dom, curve=c)
    vn = sol.normal_velocity(c.normal)
    # S R / 2 = 1; what is left is the quintic's curvature error (κ = 1 ± 1e-7 at M = 32),
    # against 2e-3 for MINI's normal velocity with the paper's spline normals.
    kerr = np.abs(c.curvature(np.arange(32)[:, None], np.linspace(0, 1, 7)[None, :]) - 1).max()
    assert np.abs(vn - 1.0).max() < 5 * kerr + 1e-10, (np.abs(vn - 1.0).max(), kerr)


# The spatial order of every element (MINI, Taylor–Hood P2, P3) on the half-ellipse against a
# converged reference: tests/test_convergence_space.py (examples/convergence_space.py --quick).


def test_taylor_hood_mesh_keeps_chords_whole_by_remeshing():
    # Half-ellipse M = 16 with 20 edges on Γ2: the grading from the short axis edges
    # makes Netgen split chords; for a Pk multiplier the mesh is made again more freely.
    b = shapes.half_ellipse(M=16, a=1.5, b=1.0)
    assert len(mesh_domain(b, n_axis=20).inserted) > 0
    dom = mesh_domain(b, n_axis=20, split_ok=False)
    assert len(dom.inserted) == 0
    sol = StokesSolver(Physics(1.0, 2.0, 1.0), "taylor-hood", 2).solve(dom)
    assert np.all(np.isfinite(sol.normal_velocity()))


def test_quadrature_curvature_defaults_to_the_papers_spline():
    b = shapes.half_ellipse(M=16, a=1.5, b=1.0)
    dom = mesh_domain(b, n_axis=8)
    solver = StokesSolver(Physics(1.0, 2.0, 1.0), kappa_at="quadrature")
    vn = solver.solve(dom).normal_velocity()
    assert np.array_equal(vn, solver.solve(dom, curve=b.curve("spline")).normal_velocity())
