"""Semi-implicit (Bänsch) surface tension: exact where the explicit one is, stable far beyond it."""

import numpy as np
import pytest

pytest.importorskip("ngsolve")

from ngslimb import scenes, shapes, simulate
from ngslimb.errors import ParameterError
from ngslimb.fem.stokes import StokesSolver
from ngslimb.mesh.domain import mesh_domain
from ngslimb.model.physics import Physics


@pytest.mark.parametrize("dt", [1e-3, 0.1, 10.0])
def test_semicircle_velocity_stays_exact(dt):
    # v = S x / 2 solves the semi-implicit problem too: γΔt ∫ ∇Γv : ∇Γw is then a
    # constant-curvature load that the pressure takes up.
    sol = StokesSolver(Physics(1.0, 2.0, 1.0), surface_tension="semi-implicit").solve(
        mesh_domain(shapes.semicircle(M=16), n_axis=10), dt=dt)
    assert np.abs(sol.normal_velocity() - 1.0).max() < 1e-12


def test_semicircle_run_is_the_exact_discrete_growth():
    # n_axis = 10 keeps every chord one mesh edge; where Netgen splits chords the
    # polygon's own curvature (concentrated at the A_i) is no longer balanced exactly.
    sc = scenes.load("semicircle").with_values({"shape.M": 16, "numerics.t_end": 0.05, "numerics.n_axis": 10,
                                                "numerics.surface_tension": "semi-implicit"})
    res = simulate(sc)
    R = (1 + 2 * 0.005 / 2) ** 10
    assert res.success and abs(abs(res.final_boundary[-1, 1]) - R) < 1e-12


def test_needs_a_step_size():
    with pytest.raises(ParameterError, match="step size"):
        StokesSolver(Physics(1, 2, 1), surface_tension="semi-implicit").solve(
            mesh_domain(shapes.semicircle(M=8), n_axis=6))


def _wave(dt, steps, surface_tension):
    sc = scenes.Scene("wave", shape={"kind": "perturbed-semicircle", "M": 32, "amplitude": 0.02, "mode": 8},
                      physics={"mu": 1.0, "S": 0.0, "gamma": 1.0},
                      numerics={"preset": "paper", "dt": dt, "t_end": steps * dt, "n_axis": 20,
                                "surface_tension": surface_tension})
    res = simulate(sc)
    r = np.linalg.norm(res.final_boundary, axis=1)
    return res, r.max() - r.min()


def test_stable_where_explicit_fails():
    # A 2 % wave on a semicircle at M = 32 relaxes under surface tension (S = 0). The
    # explicit scheme's limit is Δt ≈ 0.14 here (examples/stability.py): it is stable at
    # Δt = 0.1 and breaks up at 0.3; the semi-implicit one relaxes the wave at Δt = 2,
    # twenty times the stable explicit step. (Measured: spread 8.4e-4 after 10 explicit
    # steps of 0.1, with 0.3 a chord would change by half its length at step 4 (self-intersection at
    # step 7 without the chord limit), spread 3.9e-5 and area kept to
    # 9e-5 after 10 semi-implicit steps of 2; at M = 64 the same holds with Δt 0.05, 0.2, 1.)
    res, spread = _wave(0.1, 10, "explicit")
    assert res.success and spread < 0.04
    res, _ = _wave(0.3, 10, "explicit")
    # Stopped before it folds (the chord limit), naming the explicit limit.
    assert res.status == "failed" and "would change chord" in res.message
    assert "stability limit of euler is about 1.43 μh/γ = 0.14" in res.message
    res, spread = _wave(2.0, 10, "semi-implicit")
    assert res.success and spread < 1e-3, (res.message, spread)
    assert abs(res.area[-1] - res.area[0]) / res.area[0] < 1e-3  # S = 0: the area is kept
