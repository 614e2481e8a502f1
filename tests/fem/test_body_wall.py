"""physics.body_wall: the paper's free slip on Γ2, or a base attached to the body wall (growing at its own rate)."""

import numpy as np
import pytest

import ngslimb as nl
from ngslimb.errors import ParameterError


def run(wall="slip", r=0.0, integrator="euler", element="mini", skin="paper", S=2.0, t_end=0.1, M=16):
    sc = nl.Scene(name="wall", shape={"kind": "semicircle", "M": M},
                  physics={"S": S, "body_wall": wall, "base_rate": r},
                  numerics={"preset": "paper", "dt": 0.01, "t_end": t_end, "integrator": integrator,
                            "element": element, "skin": skin})
    res = nl.simulate(sc)
    assert res.status == "finished", res.message
    return res


def ends(res, k=-1):
    P = res.boundaries[k]
    P = P[~np.isnan(P[:, 0])]
    return P[0], P[-1]


@pytest.mark.parametrize("element", ["mini", pytest.param("taylor-hood", marks=pytest.mark.slow)])
def test_attached_base_does_not_move_and_the_bud_still_grows(element):
    held, free = run("attached", element=element), run("slip", element=element)
    (a0, b0), (a, b) = ends(held, 0), ends(held)
    assert np.array_equal(a, a0) and np.array_equal(b, b0)  # v = 0 on Γ2: the ends stay where they were
    fa, fb = ends(free)
    assert fb[1] - fa[1] > 1.08 * (b0[1] - a0[1])  # the slipping base spreads (by e^{St/2} on the half disc)
    # The bud grows all the same (v·ν = 0 on Γ2 either way): taller, its tip further out.
    P, Q = held.boundaries[-1], free.boundaries[-1]
    assert np.nanmax(P[:, 0]) > np.nanmax(Q[:, 0]) > 1.08


@pytest.mark.parametrize("integrator, rel", [("euler", 1e-13), ("rk4", 1e-9)])
def test_attached_base_grows_at_its_rate(integrator, rel):
    """v2 = r (y − y_m) on Γ2 exactly: Euler's ends follow (1 + r Δt)^N, rk4's e^{rt} to its error."""
    r, t_end = 0.3, 0.1
    res = run("attached", r, integrator, t_end=t_end, S=1.0)
    (a0, b0), (a, b) = ends(res, 0), ends(res)
    grown = (b[1] - a[1]) / (b0[1] - a0[1])
    want = (1 + r * 0.01) ** 10 if integrator == "euler" else np.exp(r * t_end)
    assert abs(grown / want - 1) < rel
    assert a[0] == 0 and b[0] == 0


@pytest.mark.parametrize("element", ["mini", pytest.param("taylor-hood", marks=pytest.mark.slow)])
def test_attached_base_at_the_semicircles_own_rate_is_the_exact_solution(element):
    """The half disc's exact velocity (S/2)(x, y) is (0, (S/2) y) on Γ2: an attached base growing at S/2 keeps it."""
    S = 2.0
    res = run("attached", S / 2, "heun", element=element, S=S)
    slip = run("slip", 0.0, "heun", element=element, S=S)
    R = np.exp(S / 2 * 0.1)
    for r in (res, slip):
        P = r.boundaries[-1]
        P = P[~np.isnan(P[:, 0])]
        err = np.abs(np.hypot(P[:, 0], P[:, 1]) - R).max()
        assert err < 2e-3
    P, Q = res.boundaries[-1], slip.boundaries[-1]
    assert np.nanmax(np.abs(P - Q)) < 1e-3


def test_attached_base_with_the_free_surface_skin():
    res = run("attached", 0.5, "euler", skin="free-surface", S=1.0)
    (a0, b0), (a, b) = ends(res, 0), ends(res)
    assert abs((b[1] - a[1]) / (b0[1] - a0[1]) / (1 + 0.5 * 0.01) ** 10 - 1) < 1e-13


@pytest.mark.parametrize("physics, message", [
    ({"base_rate": 0.5}, 'physics.base_rate = 0.5 needs physics.body_wall = "attached"'),
    ({"body_wall": "atached"}, "physics.body_wall must be one of ['attached', 'slip'], got 'atached' (did you mean"),
    ({"body_wall": "attached", "base_rate": float("nan")}, "physics.base_rate: must be finite"),
    ({"body_wall": "attached", "base_rate": "fast"}, "physics.base_rate: expected a number, got 'fast'"),
])
def test_bad_body_wall_is_refused_with_one_line(physics, message):
    with pytest.raises(ParameterError) as exc:
        nl.Scene(name="wall", shape={"kind": "semicircle", "M": 16}, physics=physics)
    assert message in str(exc.value)
    assert "\n" not in str(exc.value)
