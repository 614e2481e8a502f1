"""Short runs: forward Euler on the semicircle, mass balance, failures that keep their results."""

import numpy as np
import pytest

from ngslimb import scenes, simulate
from ngslimb.verify.exact import euler_semicircle_radius


def test_euler_semicircle_is_the_exact_discrete_growth():
    # SPEC §4.3: the velocity is exact, so Euler gives R0 (1 + SΔt/2)^N at every A_i.
    sc = scenes.load("semicircle").with_values({"shape.M": 16, "numerics.t_end": 0.05, "numerics.dt": 0.005})
    res = simulate(sc)
    assert res.status == "finished" and res.nsteps == 10 and res.nsolves == 10
    R = euler_semicircle_radius(1.0, 2.0, 0.005, 10)
    r = np.linalg.norm(res.boundaries[-1], axis=1)
    assert np.abs(r - R).max() < 1e-12
    assert np.all(res.boundaries[:, [0, -1], 0] == 0.0)


def test_area_follows_exponential_law(three_bumps_short):
    # |Ω(t)| = |Ω(0)| e^{St}: forward Euler is first order, so the relative error is about SΔt·St/2... small.
    res = three_bumps_short  # Δt = 1e-3 to t = 0.02
    assert res.success, res.message
    law = res.area[0] * np.exp(2.0 * res.t_all)
    rel = np.abs(res.area - law) / law
    assert rel.max() < 2e-3, rel.max()
    # The run's own balance: |Ω| against |Ω(0)| + ∫∫S, much tighter than the law itself.
    assert np.abs(res.area - res.area_expected).max() / res.area[-1] < 5e-4
    assert len(res.t) == res.nsteps + 1 and len(res.mesh_vertices) == res.nsteps + 1


def test_unstable_step_fails_cleanly_and_keeps_what_it_computed(failing_run):
    res = failing_run.result  # three-bumps with Δt = 0.05 to t = 0.5
    assert res.scene.numerics["dt"] == 0.05 and res.scene.numerics["t_end"] == 0.5
    assert res.status == "failed"
    assert "intersects itself" in res.message and "step 3" in res.message
    assert res.nsteps == 2 and len(res.boundaries) == 3
    assert np.all(np.isfinite(res.boundaries))


def test_steps_end_exactly_at_t_end():
    sc = scenes.load("semicircle").with_values({"shape.M": 8, "numerics.t_end": 0.012, "numerics.dt": 0.005})
    res = simulate(sc)
    assert res.nsteps == 3 and res.t_all[-1] == pytest.approx(0.012, abs=1e-15)


# Bad scene values, rejected before running: test_scenes.BAD_VALUES.


def test_first_step_auto_in_a_run_and_refused_for_a_fixed_step():
    # The semicircle's velocity is exact: rk45 from a first try of 1e-6 climbs by tenfold steps,
    # numerics.first_step = "auto" starts at the tolerance's step, and both end on the exact radius.
    base = scenes.load("semicircle").with_values({"shape.M": 12, "numerics.n_axis": 6, "numerics.t_end": 0.2,
                                                  "numerics.integrator": "rk45", "numerics.rtol": 1e-6,
                                                  "numerics.atol": 1e-8, "numerics.dt": 1e-6,
                                                  "numerics.remesh": "when-needed"})
    given, auto = (simulate(base.with_values({"numerics.first_step": f})) for f in ("given", "auto"))
    assert given.status == auto.status == "finished"
    assert auto.nsteps <= given.nsteps - 3, (auto.nsteps, given.nsteps)
    R = np.exp(2.0 * 0.2 / 2)
    for res in (given, auto):
        assert abs(np.linalg.norm(res.boundaries[-1], axis=1).max() - R) < 1e-5
    from ngslimb.errors import ParameterError

    with pytest.raises(ParameterError, match="first_step = 'auto'.*'euler'"):
        simulate(base.with_values({"numerics.integrator": "euler", "numerics.first_step": "auto"}))
