"""The r-weighted hybrid Stokes problem of a bud of revolution: exact solutions and fitted orders."""

import numpy as np
import pytest

import ngslimb as nl
from ngslimb.errors import ParameterError
from ngslimb.fem.element import ELEMENTS
from ngslimb.fem.stokes import StokesSolver
from ngslimb.mesh.domain import MeshSettings, mesh_domain
from ngslimb.model.physics import Physics
from ngslimb.model.symmetry import SYMMETRIES
from ngslimb.verify.convergence import fitted_order
from ngslimb.verify.revolution import hemisphere_exact, meridian_mms

ng = pytest.importorskip("ngsolve")


def _solve(M, element="mini", order=None, skin="paper", physics=None, geometry_order=1, n_axis=None):
    b = nl.shapes.semicircle(M=M)
    el = ELEMENTS[element]
    settings = MeshSettings(symmetry="axisymmetric", geometry_order=geometry_order, split=el.split,
                            whole_chords=el.whole_chords, n_axis=n_axis or max(4, round(20 * M / 32)))
    dom = mesh_domain(b, settings)
    ph = physics or Physics(mu=1, S=2, gamma=1)
    return StokesSolver(ph, element=element, order=order, skin=skin, symmetry="axisymmetric").solve(dom)


def test_the_mesh_is_the_meridian_half_with_the_axis_as_a_third_boundary():
    b = nl.shapes.semicircle(M=16)
    dom = mesh_domain(b, MeshSettings(symmetry="axisymmetric"))
    X = dom.vertex_coordinates()
    assert X[:, 1].min() >= -1e-14  # nothing below the axis
    assert set(dom.mesh.GetBoundaries()) == {"gamma1", "gamma2", "axis"}
    # The mesh's Γ1 is A8 … A16; the mirror half points at its twins.
    assert dom.first == 8
    np.testing.assert_array_equal(X[dom.vertex_of[8:]], b.points[8:])
    np.testing.assert_array_equal(dom.vertex_of[:8], dom.vertex_of[16:8:-1])
    assert np.all(dom.element_chord[dom.element_chord >= 0] >= 8)


@pytest.mark.parametrize("element, order, geo, skin, bound", [
    ("mini", None, 1, "paper", 2e-5), ("taylor-hood", 2, 2, "paper", 2e-5), ("mini", None, 1, "free-surface", 2e-5),
    # measured 1.6e-5, 2.0e-5, 3.5e-5 (P3 on the curved mesh at M = 32: its κ from the spline at the nodes)
    ("crouzeix-raviart", 2, 2, "paper", 2e-5), ("scott-vogelius", 2, 2, "free-surface", 3e-5),
    ("taylor-hood", 3, 3, "paper", 5e-5),
])
def test_a_hemisphere_grows_by_uniform_dilation(element, order, geo, skin, bound):
    """v = (S/3)(x, y): v·ν = S R/3 on Γ1 for every element, and the mirror half moves as the mirror image."""
    sol = _solve(32, element, order, skin, geometry_order=geo)
    vn = sol.normal_velocity()
    assert np.abs(vn - hemisphere_exact(0.0, 1.0, 2.0)["vn"]).max() < bound
    V = sol.vertex_velocity()
    np.testing.assert_array_equal(V[::-1] * (1, -1), V)  # the velocity of the mirror half is mirrored
    assert V[16, 1] == 0.0  # the tip stays on the axis


def test_planar_and_axisymmetric_differ_as_disc_and_ball():
    """The same outline, S = 2: the planar half disc grows at S R/2, the hemisphere at S R/3."""
    b = nl.shapes.semicircle(M=16)
    planar = StokesSolver(Physics(mu=1, S=2, gamma=1)).solve(mesh_domain(b))
    assert np.allclose(planar.normal_velocity(), 1.0, atol=1e-12)
    assert np.allclose(_solve(16).normal_velocity(), 2 / 3, atol=1e-3)


def _mms_errors(element, order, geo, levels):
    mms = meridian_mms()
    ph = Physics(mu=1, S=mms["S"], gamma=1, f=mms["f"])
    vx, vy = mms["velocity"](ng.x, ng.y)
    p = mms["pressure"](ng.x, ng.y)
    ev, ep, h = [], [], []
    for M in levels:
        sol = _solve(M, element, order, physics=ph, geometry_order=geo)
        v, mesh = sol.velocity, sol.domain.mesh
        # The r-weighted L2 norms: the L2 norms over the body of revolution.
        ev.append(np.sqrt(ng.Integrate(((v[0] - vx) ** 2 + (v[1] - vy) ** 2) * ng.y, mesh, order=10)))
        ep.append(np.sqrt(ng.Integrate((sol.pressure - p) ** 2 * ng.y, mesh, order=10)))
        h.append(1.0 / M)
    return np.array(h), np.array(ev), np.array(ep)


def test_manufactured_solution_mini_converges_at_order_two():
    h, ev, _ = _mms_errors("mini", None, 1, (32, 64, 128))
    assert abs(fitted_order(h, ev) - 2) <= 0.2


def test_manufactured_solution_taylor_hood_curved_converges_at_orders_three_and_two():
    h, ev, ep = _mms_errors("taylor-hood", 2, 2, (32, 64, 128))
    assert abs(fitted_order(h, ev) - 3) <= 0.2
    assert abs(fitted_order(h, ep) - 2) <= 0.2


def test_a_planar_manufactured_solution_does_not_solve_the_weighted_problem():
    """The weights matter: the same data solved as planar miss the exact solution by O(1)."""
    mms = meridian_mms()
    ph = Physics(mu=1, S=mms["S"], gamma=1, f=mms["f"])
    b = nl.shapes.semicircle(M=32)
    sol = StokesSolver(ph).solve(mesh_domain(b))
    vx, vy = mms["velocity"](ng.x, ng.y)
    e = np.sqrt(ng.Integrate((sol.velocity[0] - vx) ** 2 + (sol.velocity[1] - vy) ** 2, sol.domain.mesh))
    assert e > 1e-2


@pytest.mark.parametrize("skin", ["paper", "free-surface"])
def test_the_semi_implicit_tension_of_a_surface_of_revolution_relaxes_the_l2_mode_at_its_rate(skin):
    """Bänsch's form with the azimuthal terms: as Δt → 0 its rate is Lamb's, as the explicit one's."""
    from ngslimb.verify.revolution import sphere_mode_rate

    # ε = 1e-3: the two solves' meshes may differ, and the mesh's own curvature would make a smaller ε's
    # difference quotient read that difference (the rates then sit O(ε) from Lamb's).
    explicit = _mode_rate(64, 2, skin, eps=1e-3)
    implicit = _mode_rate(64, 2, skin, eps=1e-3, surface_tension="semi-implicit", dt=1e-9)
    exact = sphere_mode_rate(2, skin)
    assert abs(implicit - exact) < 5e-3 * exact
    assert abs(explicit - exact) < 5e-3 * exact


def test_the_solver_refuses_a_bad_symmetry_by_name():
    with pytest.raises(ParameterError, match="shape.symmetry"):
        StokesSolver(Physics(mu=1, S=2, gamma=1), symmetry="spherical")


def _mode_rate(M, ell, skin, eps=1e-6, **options):
    """−(dε/dt)/ε of the shape mode P_l(cos θ) from two solves (ε and 0, S = 0): the linear rate."""
    from ngslimb.verify.revolution import legendre_amplitude

    curve = options.pop("curvature", "quintic")
    geo = options.pop("geometry_order", 1)
    dt = options.pop("dt", None)  # the step of a semi-implicit surface tension
    rates = []
    for e in (0.0, eps):
        b = SYMMETRIES["axisymmetric"].symmetrized(
            nl.shapes.perturbed_semicircle(M=M, amplitude=e, mode=ell, profile="legendre"))
        dom = mesh_domain(b, MeshSettings(symmetry="axisymmetric", geometry_order=geo, curve=curve,
                                          n_axis=max(4, round(20 * M / 32))))
        sol = StokesSolver(Physics(mu=1, S=0, gamma=1), skin=skin, symmetry="axisymmetric", **options).solve(
            dom, curve=b.curve(curve), dt=dt)
        rates.append(legendre_amplitude(b.points, sol.normal_velocity(b.curve(curve).normal), ell))
    return (rates[0] - rates[1]) / eps


@pytest.mark.parametrize("skin", ["paper", "free-surface"])
@pytest.mark.parametrize("ell", [2, 4])
def test_shape_modes_of_a_sphere_relax_at_lambs_rates_with_order_two(skin, ell):
    """MINI on the polygon, the quintic's κ at the nodes: the rate's error falls as h²."""
    from ngslimb.verify.revolution import sphere_mode_rate

    exact = sphere_mode_rate(ell, skin)
    levels = (32, 64, 128)
    err = [abs(_mode_rate(M, ell, skin) - exact) for M in levels]
    assert err[-1] < 3e-3 * exact
    assert abs(fitted_order(1 / np.array(levels), err) - 2) <= 0.2


@pytest.mark.parametrize("skin", ["paper", "free-surface"])
def test_taylor_hood_on_the_curved_hemisphere_gets_the_l2_rate_to_1e_4(skin):
    from ngslimb.verify.revolution import sphere_mode_rate

    exact = sphere_mode_rate(2, skin)
    rate = _mode_rate(64, 2, skin, element="taylor-hood", order=2, geometry_order=2, kappa_at="quadrature")
    assert abs(rate - exact) < 1e-4 * exact


def test_the_iterative_solver_serves_the_weighted_problem():
    """amg-gmres (the pressure mass weighted by r too) agrees with UMFPACK; its iterations stay flat."""
    mms = meridian_mms()
    ph = Physics(mu=1, S=mms["S"], gamma=1, f=mms["f"])
    its = []
    for M in (64, 128):
        b = nl.shapes.semicircle(M=M)
        dom = mesh_domain(b, MeshSettings(symmetry="axisymmetric", n_axis=round(20 * M / 32)))
        direct = StokesSolver(ph, symmetry="axisymmetric").solve(dom).gfu.vec.FV().NumPy()
        s = StokesSolver(ph, symmetry="axisymmetric", inverse="amg-gmres")
        x = s.solve(dom).gfu.vec.FV().NumPy()
        assert np.abs(x - direct).max() < 1e-8 * np.abs(direct).max()
        its.append(s.iterations)
    assert its[1] <= 1.25 * its[0]  # measured 42 and 45
