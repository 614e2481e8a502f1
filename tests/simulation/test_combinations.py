"""The combinations that compose now: the moving mesh with curved geometry of any order,
Taylor–Hood on chords Netgen split, semi-implicit surface tension at order 2 and 3."""

import numpy as np
import pytest

ng = pytest.importorskip("ngsolve")

from ngslimb import Physics, StokesSolver, mesh_domain, scenes, shapes, simulate
from ngslimb.verify.convergence import fitted_order

S, GAMMA, R0 = 2.0, 1.0, 1.3


# -- Taylor–Hood on split chords ----------------------------------------------------------------
@pytest.mark.parametrize("element, order", [("mini", None), ("taylor-hood", 2)])
def test_split_chords_keep_the_semicircle_exact(element, order):
    # maxh below the chord length: Netgen splits every chord. The multiplier is tied to one
    # polynomial of its degree per chord (SPEC §3), so the exact (linear) velocity is still
    # the discrete one, to round-off, for every element whose multiplier allows it.
    b = shapes.semicircle(M=16, R0=R0)
    dom = mesh_domain(b, maxh=0.08)
    assert len(np.unique(dom.inserted_chord)) == b.M  # every chord is split
    sol = StokesSolver(Physics(1.0, S, GAMMA), element, order).solve(dom)
    ev = np.sqrt(ng.Integrate((sol.velocity - ng.CF((S * ng.x / 2, S * ng.y / 2))) ** 2, dom.mesh))
    assert ev < 1e-12, ev
    assert np.abs(sol.normal_velocity() - S * R0 / 2).max() < 1e-12


@pytest.mark.parametrize("order", [2, 3])
def test_curved_taylor_hood_on_split_chords_is_as_accurate_as_on_whole_ones(order):
    b = shapes.semicircle(M=16, R0=R0)
    c = b.curve("quintic")
    errs = {}
    for maxh in (None, 0.08):
        dom = mesh_domain(b, maxh=maxh, curve=c, geometry_order=order, whole_chords=maxh is None)
        sol = StokesSolver(Physics(1.0, S, GAMMA), "taylor-hood", order, kappa_at="quadrature").solve(dom, curve=c)
        errs[maxh] = np.abs(sol.normal_velocity(c.normal) - S * R0 / 2).max()
    # Measured 2e-7 split, 8e-5 and 6e-5 whole: the finer mesh is the more accurate one.
    assert errs[0.08] < errs[None] < 1e-3, errs


def test_taylor_hood_on_the_moving_mesh_does_not_fail_for_split_chords():
    # Before, the moving mesh remeshed with other settings than every-step meshing and a
    # split chord stopped Taylor–Hood at step 1 (the semicircle at M = 16, n_axis = 20).
    sc = scenes.load("semicircle").with_values({"shape.M": 16, "numerics.t_end": 0.025,
                                                "numerics.element": "taylor-hood"})
    a, b = simulate(sc), simulate(sc, remesh="when-needed")
    assert a.success and b.success, (a.message, b.message)
    assert np.abs(a.final_boundary - b.final_boundary).max() < 1e-12  # a similarity: both exact Euler


# -- the moving mesh with curved geometry -----------------------------------------------------------
@pytest.mark.parametrize("element, order", [("mini", None), pytest.param("taylor-hood", 2, marks=pytest.mark.slow),
                                            pytest.param("taylor-hood", 3, marks=pytest.mark.slow)])
def test_curved_moving_mesh_on_the_semicircle(element, order):
    # The growth is a similarity: one mesh for the whole run, and the result of a fresh
    # curved mesh every step within the curved geometry's own error (rk4: no time error).
    sc = scenes.load("semicircle").with_values({
        "shape.M": 16, "numerics.t_end": 0.1, "numerics.dt": 0.02, "numerics.integrator": "rk4",
        "numerics.curved": True, "numerics.element": element, "numerics.order": order or 0,
        "numerics.curvature": "quintic", "numerics.kappa_at": "quadrature"})
    every, moving = simulate(sc), simulate(sc, remesh="when-needed")
    assert every.success and moving.success
    assert moving.meshes == 1 and every.meshes == every.nsolves + 1
    R = R0 / R0 * np.exp(S * 0.1 / 2)
    err = {k: np.abs(np.linalg.norm(r.final_boundary, axis=1) - R).max() for k, r in (("every", every),
                                                                                  ("moving", moving))}
    assert err["moving"] < 3 * err["every"] + 1e-9, err


def test_curved_moving_mesh_follows_the_representation_on_a_non_convex_bud():
    # Three-bumps, curved Taylor–Hood P2: the moved mesh's Γ1 is the representation of the
    # new points (not the old mesh's curve), so the two paths differ by the discretisation
    # error only (measured 8e-4 at t = 0.02 for the paper's Δt; here coarser).
    sc = scenes.load("three-bumps").with_values({
        "shape.M": 24, "numerics.n_axis": 10, "numerics.dt": 2e-3, "numerics.t_end": 0.02,
        "numerics.curved": True, "numerics.element": "taylor-hood", "numerics.curvature": "quintic",
        "numerics.kappa_at": "quadrature"})
    every, moving = simulate(sc), simulate(sc, remesh="when-needed")
    assert every.success and moving.success
    assert moving.meshes < every.meshes / 3
    d = np.abs(every.final_boundary - moving.final_boundary).max()
    assert 0 < d < 2e-3, d
    # The moved mesh's Γ1 vertices are the boundary points.
    assert np.isclose(moving.area[-1], every.area[-1], rtol=1e-3)


# -- semi-implicit surface tension at order 2 and 3 --------------------------------------------------
def _semicircle_semi(integrator, dt):
    # n_axis = 10 keeps every chord one mesh edge: the polygon's own curvature is then
    # balanced exactly and the radius follows the integrator (SPEC §4.3).
    sc = scenes.load("semicircle").with_values({"shape.M": 16, "numerics.n_axis": 10, "numerics.t_end": 0.4,
                                                "numerics.dt": dt, "numerics.integrator": integrator,
                                                "numerics.surface_tension": "semi-implicit"})
    res = simulate(sc)
    assert res.success, res.message
    return np.abs(np.linalg.norm(res.final_boundary, axis=1) - np.exp(S * 0.4 / 2)).max()


@pytest.mark.parametrize("integrator, order",
                         [("euler", 1), ("ex2", 2), pytest.param("ex3", 3, marks=pytest.mark.slow)])
def test_semi_implicit_order_on_the_semicircle(integrator, order):
    # Measured: 0.93, 1.92, 2.91 (errors 5.2e-2…1.4e-2, 3.4e-3…2.4e-4, 1.7e-4…3.0e-6).
    dts = np.array([0.2, 0.1, 0.05])
    errs = [_semicircle_semi(integrator, dt) for dt in dts]
    p = fitted_order(dts, errs)
    assert abs(p - order) <= 0.2, f"{integrator}: observed order {p:.2f}, errors {errs}"


def _wave(integrator, dt, steps=6, surface_tension="semi-implicit", rtol=1e-5):
    """A 2 % wave of 8 half-waves on the semicircle (S = 0): surface tension smooths it out."""
    sc = scenes.Scene("wave", shape={"kind": "perturbed-semicircle", "M": 32, "amplitude": 0.02, "mode": 8},
                      physics={"mu": 1.0, "S": 0.0, "gamma": 1.0},
                      numerics={"preset": "paper", "dt": dt, "t_end": steps * dt, "n_axis": 20,
                                "integrator": integrator,
                                "surface_tension": surface_tension, "rtol": rtol, "atol": 1e-2 * rtol})
    res = simulate(sc)
    r = np.linalg.norm(res.final_boundary, axis=1)
    return res, r.max() - r.min()


@pytest.mark.parametrize("integrator", ["ex2", pytest.param("ex3", marks=pytest.mark.slow)])
def test_semi_implicit_extrapolation_is_stable_twenty_times_beyond_the_explicit_limit(integrator):
    # At M = 32 explicit Euler is stable below Δt ≈ 0.14 (examples/stability.py); the
    # extrapolation of semi-implicit Euler steps relaxes the wave at 20x that, as Euler's does.
    res, _ = _wave("euler", 2.8, surface_tension="explicit")
    assert res.status == "failed"
    res, spread = _wave(integrator, 2.8)
    assert res.success and spread < 2e-3, (res.message, spread)
    assert abs(res.area[-1] - res.area[0]) / res.area[0] < 1e-3  # S = 0: the area is kept


@pytest.mark.slow  # the default suite's CPU budget
def test_adaptive_semi_implicit_extrapolation_takes_steps_the_explicit_pair_cannot():
    # Explicit rk23 is held at its stability limit (1.2–1.6x Euler's 0.14 at M = 32); the
    # 3(2) extrapolation of semi-implicit Euler steps is held by its tolerance only:
    # measured at rtol 1e-3 to T = 2, 2 steps of 1.0 against 11 steps of at most 0.23,
    # and the wave relaxed to 7.6e-5 against 4.0e-3 (to T = 4: 3 steps, 22; 1.7e-5, 6.4e-3).
    semi, spread_semi = _wave("ex23", 1.0, steps=2, rtol=1e-3)
    expl, spread_expl = _wave("rk23", 1.0, steps=2, surface_tension="explicit", rtol=1e-3)
    assert semi.success and expl.success
    h_semi, h_expl = np.diff(semi.t_all), np.diff(expl.t_all)
    assert h_semi.max() > 5 * 0.14 and h_expl.max() < 3 * 0.14, (h_semi, h_expl)
    assert 3 * semi.nsteps < expl.nsteps, (semi.nsteps, expl.nsteps)
    assert spread_semi < 1e-3 < spread_expl, (spread_semi, spread_expl)


# -- the open doors: a callable solver, an integrator class ------------------------------------------
def test_a_callable_linear_solver_is_used_and_gives_umfpacks_result():
    import scipy.sparse.linalg as spla

    calls = []

    def solver(K, b):
        calls.append(K.shape)
        return spla.spsolve(K, b)

    sc = scenes.load("semicircle").with_values({"shape.M": 12, "numerics.t_end": 0.01})
    a, b = simulate(sc), simulate(sc, solver=solver)
    assert len(calls) == b.nsolves  # every solve (the last state is only meshed: no observer wants it)
    assert np.abs(a.final_boundary - b.final_boundary).max() < 1e-12


def test_the_cost_model_estimates_the_size_of_a_run():
    sc = scenes.load("semicircle")
    est = sc.compose().cost(sc.make_boundary())
    res = simulate(sc.with_values({"numerics.t_end": 0.005}))
    # The paper's mesh: 346 triangles; an equilateral estimate of the same size is close.
    assert 0.7 < est["triangles"] / res.mesh_triangles[0] < 1.5, (est, res.mesh_triangles[0])
    assert est["solves_per_step"] == 1
    th3 = sc.with_values({"numerics.element": "taylor-hood", "numerics.order": 3, "numerics.curved": True})
    assert th3.compose().cost(sc.make_boundary())["unknowns"] > 3 * est["unknowns"]
