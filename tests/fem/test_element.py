"""The discontinuous-pressure elements: Crouzeix–Raviart (P2 + bubble / P1 disc) and Scott–Vogelius
(Pk / Pk−1 disc on the Alfeld split mesh).

What they promise, checked so that a failure shows: (25) on every triangle (MINI and
Taylor–Hood do not, and the same check says so), div v_h = Π S pointwise for
Scott–Vogelius on straight triangles, the exact semicircle, their fitted orders, and
a discrete inf-sup constant that stays put under refinement (and one that does not:
the same pair on the unsplit mesh).
"""

import numpy as np
import pytest

ng = pytest.importorskip("ngsolve")


from ngslimb import ParameterError, Physics, StokesSolver, mesh_domain, scenes, shapes, simulate
from ngslimb.fem.element import ELEMENTS
from ngslimb.mesh.domain import MeshSettings, matched_n_axis
from ngslimb.verify.balance import divergence_error, flux_balance, local_mass_balance
from ngslimb.verify.convergence import fitted_order
from ngslimb.verify.infsup import infsup_constant

L2_ELEMENTS = [("crouzeix-raviart", 2), ("scott-vogelius", 2)]
H1_ELEMENTS = [("mini", 1), ("taylor-hood", 2)]
ORDER_TOL = 0.2
# Mesh levels of the inf-sup constant (the semicircle, M chords).
LEVELS = (8, 16, 32)


def _domain(b, element, order, curved=False, **kw):
    el = ELEMENTS.lookup(element)
    settings = MeshSettings(n_axis=kw.pop("n_axis", 20), whole_chords=True, split=el.split, curve="quintic",
                            geometry_order=el.geometry_order(order, curved), **kw)
    return mesh_domain(b, settings)


@pytest.fixture(scope="module")
def bud():
    return scenes.load("three-bumps").make_boundary()


# -- (25) triangle by triangle ---------------------------------------------------------------------
@pytest.mark.parametrize("curved", [False, True])
@pytest.mark.parametrize("element, order", L2_ELEMENTS + H1_ELEMENTS)
def test_local_mass_balance_on_every_triangle(bud, element, order, curved):
    ph = Physics(mu=1, S="1 + x", gamma=1)  # a growth rate that varies (S = 2: the same, measured)
    dom = _domain(bud, element, order, curved)
    sol = StokesSolver(ph, element=element, order=order).solve(dom)
    defect, scale = local_mass_balance(sol, ph)
    rel = np.abs(defect).max() / scale.max()
    # Every element keeps the global balance (q = 1 is in every Q_h).
    assert abs(flux_balance(sol, ph)) < 1e-12
    if ELEMENTS.lookup(element).discontinuous_pressure:
        assert rel < 1e-12, rel  # measured 2e-15 … 1.2e-14
    else:
        assert rel > 1e-2, rel  # measured 0.36 (Taylor–Hood) … 3.3 (MINI): no local balance


def test_scott_vogelius_divergence_is_the_source_pointwise(bud):
    # S = 1 + x lies in the pressure space (discontinuous P1): div v_h = S exactly on the
    # straight triangles. On curved ones div v_h is not a polynomial: only the balance
    # per triangle holds (above), not the pointwise one (measured 2.3e-2).
    ph = Physics(mu=1, S="1 + x", gamma=1)
    straight = StokesSolver(ph, element="scott-vogelius").solve(_domain(bud, "scott-vogelius", 2))
    assert divergence_error(straight, ph) < 1e-12
    curved = StokesSolver(ph, element="scott-vogelius").solve(_domain(bud, "scott-vogelius", 2, curved=True))
    assert divergence_error(curved, ph) > 1e-4
    # Crouzeix–Raviart balances each triangle but its divergence is not in Q_h (measured 0.34).
    cr = StokesSolver(ph, element="crouzeix-raviart").solve(_domain(bud, "crouzeix-raviart", 2))
    assert divergence_error(cr, ph) > 1e-2


def test_the_alfeld_split_keeps_the_boundary_and_the_vertex_numbers():
    b = shapes.semicircle(M=16)
    plain, split = _domain(b, "taylor-hood", 2, n_axis=10), _domain(b, "scott-vogelius", 2, n_axis=10)
    assert split.ntri == 3 * plain.ntri and split.nv == plain.nv + plain.ntri
    assert np.array_equal(split.vertex_of, plain.vertex_of) and len(split.inserted) == 0
    assert np.allclose(split.vertex_coordinates()[: plain.nv], plain.vertex_coordinates())
    with pytest.raises(ParameterError, match="unknown mesh split 'powell'"):
        MeshSettings(split="powell")


# -- the semicircle stays exact ------------------------------------------------------------------
@pytest.mark.parametrize("maxh", [None, 0.15])
@pytest.mark.parametrize("element, order", L2_ELEMENTS)
def test_semicircle_velocity_is_exact(element, order, maxh):
    # Exact for MINI on the polygon (SPEC §4.3), so for these too, on whole chords and on
    # chords Netgen split (chords of 0.255, maxh 0.15: the multiplier tied per chord).
    b = shapes.semicircle(M=16, R0=1.3)
    dom = _domain(b, element, order, n_axis=10, maxh=maxh)
    assert (len(dom.inserted) > 0) == (maxh is not None)
    sol = StokesSolver(Physics(1.0, 2.0, 1.0), element, order).solve(dom)
    ev = np.sqrt(ng.Integrate((sol.velocity - ng.CF((ng.x, ng.y))) ** 2, dom.mesh))
    assert ev < 1e-12, ev
    assert np.abs(sol.normal_velocity() - 1.3).max() < 1e-12


@pytest.mark.parametrize("remesh", ["every-step", "when-needed"])
@pytest.mark.parametrize("element, order", L2_ELEMENTS)
def test_a_run_of_the_semicircle_is_the_integrator_alone(element, order, remesh):
    sc = scenes.load("semicircle").with_values({
        "shape.M": 16, "numerics.n_axis": 10, "numerics.t_end": 0.1, "numerics.dt": 0.05, "numerics.integrator": "rk4",
        "numerics.element": element, "numerics.remesh": remesh})
    res = simulate(sc)
    assert res.success, res.message
    assert (res.meshes == 1) == (remesh == "when-needed")
    # rk4 on dR/dt = S R / 2 with two steps of 0.05: (1 + z + z²/2 + z³/6 + z⁴/24)², z = 0.05.
    z = 0.05
    R = (1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24) ** 2
    assert np.abs(np.linalg.norm(res.final_boundary, axis=1) - R).max() < 1e-12


# -- inf-sup -----------------------------------------------------------------------------------------
def _betas(element, order, split=None, curved=False):
    out = []
    for M in LEVELS:
        b = shapes.semicircle(M=M)
        el = ELEMENTS.lookup(element)
        dom = _domain(b, element, order, curved, n_axis=matched_n_axis(b, at_least=2))
        if split is False:  # the pair on the unsplit mesh
            dom = mesh_domain(b, MeshSettings(n_axis=matched_n_axis(b, at_least=2), whole_chords=True))
            out.append(infsup_constant(dom, spaces=el.spaces(dom.mesh, order)))
        else:
            out.append(infsup_constant(dom, element, order))
    return np.array(out)


@pytest.mark.parametrize("element, order", L2_ELEMENTS + H1_ELEMENTS)
def test_inf_sup_constant_stays_put_under_refinement(element, order):
    # Measured on M = 8, 16, 32: MINI 0.42, 0.45, 0.45; TH2 0.94, 0.90, 0.88; CR 0.57, 0.55,
    # 0.55; SV 0.38, 0.38, 0.37 (slopes in h within ±0.06).
    beta = _betas(element, order)
    h = np.pi / np.array(LEVELS)
    assert beta.min() > 0.3, beta
    assert abs(fitted_order(h, beta)) <= ORDER_TOL, beta


def test_inf_sup_of_the_scott_vogelius_pair_without_the_split_goes_to_zero():
    # P2 / P1 disc on Netgen's unsplit mesh: not stable (singular vertices), β_h ∝ h
    # (measured 0.145, 0.054, 0.031: slope 1.11). The estimator can tell.
    beta = _betas("scott-vogelius", 2, split=False)
    h = np.pi / np.array(LEVELS)
    assert abs(fitted_order(h, beta) - 1) <= ORDER_TOL, beta
    assert beta[-1] < 0.1


def test_refusals_name_the_element():
    sc = scenes.load("semicircle")
    with pytest.raises(ParameterError, match="order = 3 for Scott-Vogelius needs numerics.curved = true"):
        sc.with_values({"numerics.element": "scott-vogelius", "numerics.order": 3})
    with pytest.raises(ParameterError, match="numerics.order must be 2 for the crouzeix-raviart element"):
        sc.with_values({"numerics.element": "crouzeix-raviart", "numerics.order": 3})


