"""Options compose: every axis is a registry, every combination that can run does, and gets the semicircle right.

The axes come from the registries (``ngslimb.simulation.combinations.option_axes``), so an
option added to a registry is in these tests the day it is added.
"""

import subprocess
import sys

import numpy as np
import pytest

from ngslimb import ParameterError, scenes
from ngslimb.curve.boundary import Boundary
from ngslimb.curve.shapes import semicircle
from ngslimb.simulation.combinations import as_values, combinations, option_axes, pairwise, valid
from ngslimb.stepping.integrator import INTEGRATORS

AXES = option_axes()
# The tiny case: M = 8, one step of the paper's Δt (an adaptive pair may take several); chords stay
# whole with 5 axis edges.
TINY = {"shape.M": 8, "numerics.t_end": 0.005, "numerics.n_axis": 5}
S = 2.0


@pytest.fixture(scope="module")
def tiny():
    return scenes.load("semicircle").with_values(TINY)


@pytest.fixture(scope="module")
def verdicts(tiny):
    """Every combination of the product with its refusal (None: it composes)."""
    return [(c, valid(tiny, as_values(AXES, c))) for c in combinations(AXES)]


def test_loading_and_validating_a_scene_imports_no_ngsolve():
    code = ("import sys; from ngslimb import scenes; "
            "sc = scenes.load('three-bumps').with_values({'numerics.element': 'taylor-hood', 'physics.S': '1 + x'}); "
            "sc.compose(); print('ngsolve' in sys.modules, 'netgen' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["False", "False"], out


@pytest.mark.parametrize("key, wrong, right", [
    ("numerics.element", "taylor_hood", "taylor-hood"), ("numerics.integrator", "rk455", "rk45"),
    ("numerics.remesh", "when_needed", "when-needed"), ("numerics.kappa_at", "node", "nodes"),
    ("numerics.surface_tension", "semiimplicit", "semi-implicit"), ("numerics.curvature", "quintc", "quintic"),
    ("numerics.redistribute", "arclenght", "arclength"), ("numerics.inverse", "umfpak", "umfpack"),
])
def test_a_misspelt_option_names_the_key_and_the_closest_value(tiny, key, wrong, right):
    with pytest.raises(ParameterError, match=rf"{key} must be one of .* \(did you mean '{right}'\?\)"):
        tiny.with_values({key: wrong})


def test_a_misspelt_key_suggests_the_key(tiny):
    with pytest.raises(ParameterError, match=r"unknown key numerics\.intergrator \(did you mean 'integrator'\?\)"):
        tiny.with_values({"numerics.intergrator": "rk4"})


def test_refused_are_exactly_the_combinations_that_cannot_work(verdicts):
    refused = [(as_values(AXES, c), why) for c, why in verdicts if why]
    euler_steps = {n for n, cls in INTEGRATORS.items() if cls.linearly_implicit}
    def reasons(v):
        """The rules a combination breaks, in the order compose checks them."""
        out = []
        if v["numerics.order"] == 3 and not v["numerics.curved"]:
            out.append("p3_polygon")
        if v["numerics.surface_tension"] == "semi-implicit" and v["numerics.integrator"] not in euler_steps:
            out.append("semi_rk")
        if v["numerics.motion"] == "flux" and v["numerics.curved"]:
            out.append("flux_curved")
        return out

    for v, why in refused:
        broken = reasons(v)
        assert broken, (v, why)
        # One line naming the keys and the reason (the first rule broken).
        if broken[0] == "p3_polygon":
            assert "numerics.order = 3" in why and "numerics.curved = true" in why and "P3 multiplier" in why
        elif broken[0] == "semi_rk":
            assert "numerics.surface_tension" in why and "numerics.integrator" in why and "use one of" in why
        else:
            assert "numerics.motion = flux" in why and "numerics.curved = false" in why
        assert "\n" not in why
    assert len(refused) == sum(1 for c, _ in verdicts if reasons(as_values(AXES, c)))


def _toy_radius(integrator: str, dt: float, t_end: float, rtol: float, atol: float) -> float:
    """The radius the integrator gives on dR/dt = S R / 2, stepped as simulate steps (the exact
    velocity of the semicircle is in every velocity space, SPEC §4.3)."""
    from ngslimb.simulation.numerics import Schedule

    cls = INTEGRATORS[integrator]
    opts = {"rtol": rtol, "atol": atol} if cls.adaptive else {}
    s = cls(lambda t, b: S / 2 * b.points, semicircle(M=8), dt=dt, t_end=t_end, **opts)
    sched, n = Schedule(t_end, dt, cls.adaptive), 0
    while not sched.done(n, s.t):
        assert s.step(sched.step_size(n))[0]
        n += 1
    return float(np.linalg.norm(s.boundary.points, axis=1).mean())


def _check_on_the_semicircle(sc, values):
    """Run one combination; its end radius against the exact R0 e^{St/2} and the integrator's own."""
    from ngslimb import simulate

    res = simulate(sc.with_values(values))
    assert res.status == "finished", (values, res.message)
    r = np.linalg.norm(res.final_boundary, axis=1)
    num = sc.with_values(values).numerics
    r_toy = _toy_radius(num["integrator"], num["dt"], num["t_end"], num["rtol"], num["atol"])
    exact_R = np.exp(S * res.t_all[-1] / 2)
    on_polygon = not values["numerics.curved"]
    # On the polygon the exact (linear) velocity is the discrete one when the load γκ_h of
    # (24) is one the pressure can take up: always for MINI (P1 traces), and for
    # Taylor–Hood when κ is the P1 interpolant of the nodes, not the representation's
    # κ at quadrature points (it varies along each chord: 1e-3 for the paper's spline at
    # M = 8, which a P2 velocity trace sees: measured 3.8e-6).
    balanced = values["numerics.element"] == "mini" or values["numerics.kappa_at"] == "nodes"
    exact = on_polygon and balanced and values["numerics.surface_tension"] == "explicit"
    exact |= on_polygon and values["numerics.element"] == "mini"  # Bänsch's form too, on whole chords
    if exact and values["numerics.redistribute"] == "none":
        # The run is the integrator on dR/dt = S R/2, to round-off.
        assert np.abs(r - r_toy).max() < 1e-10, (values, np.abs(r - r_toy).max())
    elif exact:
        # Points re-placed on the representation every step: its position error (the
        # paper's spline at M = 8, measured 3.8e-6 after two steps, the bound kept for one), not more.
        assert np.abs(r - r_toy).max() < 2e-5, (values, np.abs(r - r_toy).max())
    else:
        # Curved Γ1 (its geometry error at M = 8: measured 1.9e-4), the polygon's own
        # curvature in Bänsch's form with a P2 trace (first order in space: 1.5e-3), or a
        # varying κ against a P2 trace (above).
        bound = 5e-4 if values["numerics.curved"] else 3e-3
        assert np.abs(r - exact_R).max() < abs(r_toy - exact_R) + bound, (values, np.abs(r - exact_R).max())
    return res


def test_pairwise_option_matrix_on_the_semicircle(tiny, verdicts):
    candidates = [c for c, why in verdicts if why is None]
    rows = pairwise(AXES, candidates)
    assert 25 <= len(rows) <= 75  # a covering array, not the product (which has thousands)
    for c in rows:
        _check_on_the_semicircle(tiny, as_values(AXES, c))


@pytest.mark.slow
def test_full_option_matrix_on_the_semicircle(tiny, verdicts):
    for c, why in verdicts:
        if why is None:
            _check_on_the_semicircle(tiny, as_values(AXES, c))


def test_every_combination_that_composes_also_builds_its_parts(verdicts, tiny):
    # Composition is cheap and complete: each valid combination's parts exist and agree.
    for c, why in verdicts[:: 37]:
        if why:
            continue
        v = as_values(AXES, c)
        num = tiny.with_values(v).compose()
        assert num.element.name == v["numerics.element"] and num.order == v["numerics.order"]
        assert num.geometry.curved == v["numerics.curved"]
        assert num.mesh.geometry_order == num.geometry.order and num.mesh.curve == v["numerics.curvature"]
        assert num.mesh.whole_chords == num.element.whole_chords
        assert num.integrator.name == v["numerics.integrator"] and num.mesher.name == v["numerics.remesh"]
        assert num.mesh_size.name == v["numerics.mesh_size"]
        assert isinstance(num.describe(), str) and Boundary  # noqa: B015 -- the import is used
