"""One Stokes solve (18)–(25) against the exact semicircle solution (SPEC §4.1)."""

import ngsolve as ng
import numpy as np
import pytest

from ngslimb import ParameterError, Physics, StokesSolver, mesh_domain
from ngslimb.curve.shapes import semicircle, three_bumps
from ngslimb.fem.element import ELEMENTS

S, GAMMA, R0 = 2.0, 1.0, 1.3


def _errors(sol, R):
    mesh = sol.domain.mesh
    v_exact = ng.CF((S * ng.x / 2, S * ng.y / 2))
    ev = np.sqrt(ng.Integrate((sol.velocity - v_exact) ** 2, mesh))
    ep = np.sqrt(ng.Integrate((sol.pressure - GAMMA / R) ** 2, mesh)) / (GAMMA / R)
    return ev, ep


@pytest.mark.parametrize("element", sorted(ELEMENTS))
def test_semicircle_velocity_to_round_off(element):
    b = semicircle(M=32, R0=R0)
    sol = StokesSolver(Physics(mu=1.0, S=S, gamma=GAMMA), element=element).solve(mesh_domain(b))
    ev, ep = _errors(sol, R0)
    assert ev < 1e-12, f"{element}: velocity L2 error {ev:.2e}"
    # The exact velocity is linear: the normal velocity at every A_i is S R0 / 2.
    assert np.abs(sol.normal_velocity() - S * R0 / 2).max() < 1e-12
    # Pressure: only the spline curvature error remains, O(1/M²) (κ error ≈ 8e-4 at M = 32).
    kappa_err = np.abs(b.spline.kappa * R0 - 1).max()
    assert ep < 2 * kappa_err
    assert ep > 1e-6, "the spline curvature error should show in p"


def test_pressure_error_is_second_order_in_M():
    errs, Ms = [], [16, 32, 64]
    for M in Ms:
        b = semicircle(M=M, R0=R0)
        sol = StokesSolver(Physics(mu=1.0, S=S, gamma=GAMMA)).solve(mesh_domain(b))
        errs.append(_errors(sol, R0)[1])
    rate = -np.polyfit(np.log(Ms), np.log(errs), 1)[0]
    assert abs(rate - 2) <= 0.2, f"pressure order {rate:.2f}, errors {errs}"  # measured 2.00


def test_split_chords_keep_semicircle_exact_and_data_on_inserted_vertices():
    # maxh below the chord length: Netgen splits the chords of Γ1. κ must be the
    # chord interpolant there and the multiplier stays on the M chords (SPEC §3).
    b = semicircle(M=16, R0=R0)
    dom = mesh_domain(b, maxh=0.08)
    assert len(dom.inserted) > 0
    k = dom.chord_interpolant(b.spline.kappa)
    assert np.all(k[dom.inserted] > 0.9 / R0)
    sol = StokesSolver(Physics(mu=1.0, S=S, gamma=GAMMA)).solve(dom)
    ev, ep = _errors(sol, R0)
    assert ev < 1e-11
    assert np.abs(sol.normal_velocity() - S * R0 / 2).max() < 1e-11
    kappa_err = np.abs(b.spline.kappa * R0 - 1).max()
    assert ep < 2 * kappa_err


def test_default_mesh_has_one_edge_per_chord_and_paper_counts():
    dom = mesh_domain(semicircle(M=32))
    mesh = dom.mesh
    g1 = sum(1 for e in mesh.Elements(ng.BND) if e.mat == "gamma1")
    g2 = sum(1 for e in mesh.Elements(ng.BND) if e.mat == "gamma2")
    assert (g1, g2) == (32, 20)
    assert len(dom.inserted) == 0
    assert (dom.nv, dom.ntri) == (200, 346)  # the paper's initial mesh, Fig. 4


def test_nonconstant_S_and_f_accepted_as_coefficient_functions():
    # S varies: the (μ/3)∇S term enters (24). Mass balance holds for the discrete
    # flow: ∫Γ1 v·ν ds = ∫Ω S dx, from (19) with q = 1 (P1 pressure contains constants).
    b = three_bumps()
    Sx = 2 * (1 + ng.x) * ng.exp(-ng.y**2)
    ph = Physics(mu=1.0, S=Sx, gamma=0.5, f=ng.CF((0.0, 0.1)))
    dom = mesh_domain(b)
    sol = StokesSolver(ph).solve(dom)
    nu = ng.specialcf.normal(2)
    flux = ng.Integrate(sol.velocity * nu * ng.ds("gamma1"), dom.mesh)
    assert flux == pytest.approx(ng.Integrate(Sx, dom.mesh), rel=1e-10)
    assert np.all(np.isfinite(sol.normal_velocity()))


def test_bad_physics_rejected():
    for kw, key in [({"mu": 0}, "physics.mu"), ({"mu": -1}, "physics.mu"), ({"gamma": 0}, "physics.gamma"),
                    ({"gamma": -0.5}, "physics.gamma"), ({"S": float("nan")}, "physics.S")]:
        with pytest.raises(ParameterError, match=key):
            Physics(**kw)


@pytest.mark.parametrize("element, order", [("mini", None), ("taylor-hood", 2)])
def test_static_condensation_is_round_off(element, order):
    b = three_bumps(M=48)
    dom = mesh_domain(b)
    ph = Physics(1.0, 2.0, 0.5)
    u0 = StokesSolver(ph, element, order, condense=False).solve(dom).gfu.vec.FV().NumPy()
    u1 = StokesSolver(ph, element, order, condense=True).solve(dom).gfu.vec.FV().NumPy()
    assert np.abs(u1 - u0).max() < 1e-12 * np.abs(u0).max()


def test_scipy_superlu_gives_umfpacks_solution():
    dom = mesh_domain(three_bumps(M=48))
    ph = Physics(1.0, 2.0, 0.5)
    u0 = StokesSolver(ph).solve(dom).gfu.vec.FV().NumPy()
    u1 = StokesSolver(ph, inverse="superlu").solve(dom).gfu.vec.FV().NumPy()
    assert np.abs(u1 - u0).max() < 1e-10 * np.abs(u0).max()
