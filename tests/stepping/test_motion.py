"""How the points follow the velocity (``numerics.motion``): the paper's nodal (27) and the flux motion,
whose polygon area follows ∫ S dx to round-off."""

import numpy as np
import pytest

ng = pytest.importorskip("ngsolve")

from ngslimb import ParameterError, Physics, StokesSolver, mesh_domain, scenes, shapes, simulate
from ngslimb.fem.element import ELEMENTS
from ngslimb.mesh.domain import MeshSettings
from ngslimb.stepping.motion import MOTIONS, miter_vectors
from ngslimb.verify.balance import motion_area_rate

ELEMENT_ORDERS = [("mini", 1), ("taylor-hood", 2), ("crouzeix-raviart", 2), ("scott-vogelius", 2)]


def _rate_defects(element, order, maxh=None):
    """|rate of each motion / (S |Ω_h|) − 1| on the paper's bud at t = 0 (one solve)."""
    b = scenes.load("three-bumps").make_boundary()
    el = ELEMENTS.lookup(element)
    dom = mesh_domain(b, MeshSettings(n_axis=20, maxh=maxh, whole_chords=maxh is None, split=el.split))
    ph = Physics(mu=1, S=2.0, gamma=0.5)
    sol = StokesSolver(ph, element=element, order=order).solve(dom)
    nu = b.curve("spline").normal
    return {name: abs(motion_area_rate(b.points, m.velocity(sol, b, nu)) / (2.0 * b.area) - 1)
            for name, m in MOTIONS.items()}, dom


@pytest.mark.parametrize("element, order", ELEMENT_ORDERS)
def test_the_flux_motion_changes_the_area_at_the_growth_rate(element, order):
    d, _ = _rate_defects(element, order)
    assert d["flux"] < 1e-12, d  # measured 0 … 3e-15
    # The nodal motion sweeps the nodal values' flux only: MINI's trace is linear on each
    # chord (measured 5e-5), a P2 trace bulges between the nodes (1.7e-2 … 2.2e-2).
    assert d["nodal"] > (1e-5 if element == "mini" else 5e-3), d


def test_the_flux_motion_on_chords_netgen_split():
    d, dom = _rate_defects("taylor-hood", 2, maxh=0.05)
    assert len(dom.inserted) > 0
    assert d["flux"] < 1e-12, d


def test_chord_restrict_is_the_transpose_of_the_chord_interpolant():
    b = shapes.semicircle(M=12)
    dom = mesh_domain(b, MeshSettings(n_axis=8, maxh=0.1))
    assert len(dom.inserted) > 0
    rng = np.random.default_rng(1)
    x, y = rng.normal(size=b.M + 1), rng.normal(size=dom.nv)
    assert np.isclose(dom.chord_interpolant(x) @ y, x @ dom.chord_restrict(y), rtol=1e-13)


def test_miter_vectors_meet_both_chord_normals_and_the_ends_stay_on_the_axis():
    P = scenes.load("three-bumps").make_boundary().points
    w = miter_vectors(P)
    d = np.diff(P, axis=0)
    n = np.c_[d[:, 1], -d[:, 0]] / np.linalg.norm(d, axis=1)[:, None]
    assert np.allclose(np.einsum("ij,ij->i", w[1:], n), 1) and np.allclose(np.einsum("ij,ij->i", w[:-1], n), 1)
    assert w[0, 0] == 0 and w[-1, 0] == 0


@pytest.mark.parametrize("element", [pytest.param("mini", marks=pytest.mark.slow), "taylor-hood"])
def test_a_run_with_the_flux_motion_keeps_the_area_to_its_integrator(element):
    # Two RK4 steps on the bud: the area against |Ω(0)| + ∫∫ S (its trapezoidal sum) to the
    # integrator's error (measured 3.2e-9 MINI, 2.7e-9 Taylor–Hood P2), where the nodal motion
    # drifts by the flux it misses (measured 3.6e-7, 1.3e-4). The shapes differ by 5e-4 and
    # 7e-4: the miter vectors slide the points along Γ1 where chords are uneven.
    sc = scenes.load("three-bumps").with_values({"numerics.element": element, "numerics.integrator": "rk4",
                                                  "numerics.dt": 1e-3, "numerics.t_end": 2e-3})
    flux, nodal = simulate(sc.with_values({"numerics.motion": "flux"})), simulate(sc)
    assert flux.success and nodal.success
    defect = {k: abs(r.area[-1] - r.area_expected[-1]) / r.area[-1] for k, r in (("flux", flux), ("nodal", nodal))}
    assert defect["flux"] < 1e-8, defect
    assert defect["nodal"] > 30 * defect["flux"], defect
    # The same shape, up to the flux the nodal motion misses.
    assert np.abs(flux.final_boundary - nodal.final_boundary).max() < 1e-3


def test_the_flux_motion_keeps_the_semicircle_exact():
    sc = scenes.load("semicircle").with_values({"shape.M": 16, "numerics.n_axis": 10, "numerics.t_end": 0.1,
                                                "numerics.dt": 0.05, "numerics.integrator": "rk4",
                                                "numerics.motion": "flux", "numerics.element": "taylor-hood"})
    res = simulate(sc)
    z = 0.05
    R = (1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24) ** 2
    assert np.abs(np.linalg.norm(res.final_boundary, axis=1) - R).max() < 1e-12


def test_the_flux_motion_is_refused_on_a_curved_boundary():
    with pytest.raises(ParameterError, match=r"numerics.motion = flux needs numerics.curved = false"):
        scenes.load("semicircle").with_values({"numerics.motion": "flux", "numerics.curved": True})
    with pytest.raises(ParameterError, match=r"did you mean 'flux'"):
        scenes.load("semicircle").with_values({"numerics.motion": "flx"})
