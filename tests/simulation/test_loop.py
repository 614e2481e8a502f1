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


def _tip(**values):
    """tip-growth (S a formula) small: M = 16, 8 axis edges, 10 Euler steps of 0.002."""
    return scenes.load("tip-growth").with_values({"shape.M": 16, "numerics.n_axis": 8, "numerics.t_end": 0.02,
                                                  "numerics.preset": "paper", **values})


@pytest.fixture(scope="module")
def tip_full():
    return simulate(_tip())


def _interrupt_after(k):
    def callback(stepper):
        if stepper.nsteps == k:
            raise KeyboardInterrupt

    return callback


class _InterruptAtFrame:
    """An observer that is interrupted while it handles the frame of state k (after the step from it)."""

    def __init__(self, k):
        self.k = k

    def start(self, scene, checkpoint):
        pass

    def frame(self, f):
        if f.step == self.k and f.dt != 0:
            raise KeyboardInterrupt

    def finish(self, result):
        pass


@pytest.mark.parametrize("where", ["after a step", "while a step is booked"])
def test_a_ctrl_c_keeps_area_expected_of_a_formula_s_and_resume_goes_on_from_it(tip_full, where):
    # ∫Ω S of a formula needs the state's mesh: the interrupted run makes it (no Stokes solve), so that
    # area_expected, the checkpoint's and the resumed run's are those of the uninterrupted run.
    full = tip_full
    assert not full.scene.make_physics().S_is_constant
    if where == "after a step":
        part = simulate(_tip(), callback=_interrupt_after(4))
        k = 4
    else:  # the step from state 3 is taken, then cut short while its start is handed to the observers: dropped
        part = simulate(_tip(), observers=[_InterruptAtFrame(3)])
        k = 3
    assert part.interrupted and part.status == "stopped"
    assert part.message.startswith(f"interrupted after step {k} ") and part.nsteps == k
    assert part.checkpoint.step == k and part.steps[-1] == k
    np.testing.assert_array_equal(part.checkpoint.points, full.boundaries[k])
    assert np.all(np.isfinite(part.area_expected)) and len(part.area_expected) == k + 1
    assert part.area_expected[-1] == full.area_expected[k] == part.checkpoint.area_expected
    assert np.isfinite(part.diagnostics["area_expected"]).all()
    rest = simulate(_tip(), resume=part.checkpoint)
    assert rest.success and rest.nsteps == full.nsteps
    np.testing.assert_array_equal(rest.area_expected, full.area_expected[k:])
    np.testing.assert_array_equal(rest.boundaries[-1], full.boundaries[-1])


def test_a_resumed_run_counts_its_own_steps(tip_full):
    part = simulate(_tip(), callback=lambda st: st.nsteps < 4)
    rest = simulate(_tip(), resume=part.checkpoint)
    assert (rest.nsteps, rest.first_step, rest.steps_run, rest.nsolves) == (10, 4, 6, 6)
    assert rest.ms_per_step == pytest.approx(1e3 * rest.loop_time / 6, rel=1e-12)
    assert rest.message == "reached t_end = 0.02 in 10 steps (steps 5-10 in this run)"
    assert tip_full.message == "reached t_end = 0.02 in 10 steps" and tip_full.first_step == 0
