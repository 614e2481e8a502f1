"""Short runs: forward Euler on the semicircle, mass balance, failures that keep their results."""

import numpy as np
import pytest

from ngslimb import ParameterError, scenes, simulate
from ngslimb.diagnostics import euler_semicircle_radius


def test_euler_semicircle_is_the_exact_discrete_growth():
    # SPEC §4.3: the velocity is exact, so Euler gives R0 (1 + SΔt/2)^N at every A_i.
    sc = scenes.load("semicircle").with_values({"shape.M": 16, "numerics.t_end": 0.05, "numerics.dt": 0.005})
    res = simulate(sc)
    assert res.status == "finished" and res.nsteps == 10 and res.nsolves == 10
    R = euler_semicircle_radius(1.0, 2.0, 0.005, 10)
    r = np.linalg.norm(res.boundaries[-1], axis=1)
    assert np.abs(r - R).max() < 1e-12
    assert np.all(res.boundaries[:, [0, -1], 0] == 0.0)


def test_area_follows_exponential_law():
    # |Ω(t)| = |Ω(0)| e^{St}: forward Euler is first order, so the relative error is about SΔt·St/2... small.
    sc = scenes.load("three-bumps").with_values({"numerics.dt": 1e-3, "numerics.t_end": 0.02})
    res = simulate(sc)
    assert res.success, res.message
    law = res.area[0] * np.exp(2.0 * res.t_all)
    rel = np.abs(res.area - law) / law
    assert rel.max() < 2e-3, rel.max()
    # The run's own balance: |Ω| against |Ω(0)| + ∫∫S, much tighter than the law itself.
    assert np.abs(res.area - res.area_expected).max() / res.area[-1] < 5e-4
    assert len(res.t) == res.nsteps + 1 and len(res.mesh_vertices) == res.nsteps + 1


def test_unstable_step_fails_cleanly_and_keeps_what_it_computed():
    sc = scenes.load("three-bumps").with_values({"numerics.dt": 0.05, "numerics.t_end": 0.5})
    res = simulate(sc)
    assert res.status == "failed"
    assert "intersects itself" in res.message and "step 3" in res.message
    assert res.nsteps == 2 and len(res.boundaries) == 3
    assert np.all(np.isfinite(res.boundaries))


def test_steps_end_exactly_at_t_end():
    sc = scenes.load("semicircle").with_values({"shape.M": 8, "numerics.t_end": 0.012, "numerics.dt": 0.005})
    res = simulate(sc)
    assert res.nsteps == 3 and res.t_all[-1] == pytest.approx(0.012, abs=1e-15)


@pytest.mark.parametrize(
    "values, key",
    [
        ({"numerics.dt": 0.0}, "numerics.dt"),
        ({"numerics.dt": -1e-3}, "numerics.dt"),
        ({"numerics.t_end": 0}, "numerics.t_end"),
        ({"physics.mu": 0}, "physics.mu"),
        ({"physics.gamma": -1.0}, "physics.gamma"),
        ({"physics.gamma": 0.0}, "physics.gamma"),
        ({"shape.M": 2}, "shape.M"),
        ({"shape.R0": 0.0}, "shape.R0"),
        ({"numerics.bogus": 1}, "numerics.bogus"),
        ({"numerics.dt": "fast"}, "numerics.dt"),
        ({"numerics.element": "p7"}, "numerics.element"),
    ],
)
def test_bad_scene_values_are_rejected_before_running(values, key):
    with pytest.raises(ParameterError, match=key.replace(".", r"\.")):
        scenes.load("semicircle").with_values(values).make_boundary()


def test_paper_semicircle_endpoints():
    res = simulate(scenes.load("semicircle"))
    R = euler_semicircle_radius(1.0, 2.0, 0.005, 100)
    assert R == pytest.approx(1.6466685, abs=1e-7)
    assert np.abs(res.boundaries[-1][[0, -1], 1] - [-R, R]).max() < 1e-10
    assert (res.mesh_vertices[0], res.mesh_triangles[0]) == (200, 346)


@pytest.mark.slow
def test_paper_three_bumps_runs_all_1800_steps():
    res = simulate(scenes.load("three-bumps"))
    assert res.success and res.nsteps == 1800, res.message
    assert abs(res.area[-1] - res.area_expected[-1]) / res.area[-1] < 1e-4
    # It grows along Oy: both ends have moved out.
    assert res.boundaries[-1][0, 1] < -1.2 and res.boundaries[-1][-1, 1] > 1.2
