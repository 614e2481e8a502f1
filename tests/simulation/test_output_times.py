"""``output.times``: states at given times, exactly, for any integrator (ngslimb.simulation.numerics.Schedule)."""

import numpy as np
import pytest

pytest.importorskip("ngsolve")
from conftest import small_semicircle

import ngslimb as nl
from ngslimb.errors import NgslimbError, ParameterError
from ngslimb.simulation.numerics import Schedule

TIMES = [0.05, 0.07]


def _scene(**values):
    """The semicircle at M = 12 to t = 0.1 in steps of 0.03: neither time is on the step grid."""
    return small_semicircle(**{"numerics.t_end": 0.1, "numerics.dt": 0.03, "output.times": TIMES, **values})


def test_the_fixed_schedule_steps_from_stop_to_stop_as_to_t_end():
    sc = Schedule(0.1, 0.03, False, (0.05, 0.07))
    assert sc.N == 4 and [sc.step_size(n) for n in range(4)] == pytest.approx([0.03, 0.02, 0.02, 0.03])
    assert [sc.landing(n, 0.0) for n in range(4)] == [None, 0.05, 0.07, None]
    plain = Schedule(0.1, 0.03, False)
    assert plain.N == 4 and [plain.step_size(n) for n in range(4)] == pytest.approx([0.03, 0.03, 0.03, 0.01])
    adaptive = Schedule(0.1, 0.03, True, (0.05, 0.07))
    assert [adaptive.landing(0, t) for t in (0.0, 0.05, 0.06, 0.07)] == [0.05, 0.07, 0.07, None]


@pytest.mark.parametrize("values", [{}, {"numerics.integrator": "rk23", "numerics.rtol": 1e-4}],
                         ids=["euler", "rk23"])
def test_a_run_lands_on_every_time_exactly_and_saves_it(values):
    res = nl.simulate(_scene(**values, **{"output.save_every": 1000}))
    assert res.status == "finished"
    for t in TIMES:
        assert t in res.t.tolist()  # exactly: the step was shortened to land there
        assert res.boundary_at_time(t).shape == res.boundary_at(0).shape
    assert res.t[0] == 0.0 and res.t[-1] == 0.1 and len(res.t) == 4  # save_every: only these and the ends
    with pytest.raises(NgslimbError, match="no state saved at t = 0.06"):
        res.boundary_at_time(0.06)


def test_a_run_without_times_keeps_its_steps():
    res = nl.simulate(_scene(**{"output.times": []}))
    assert np.allclose(np.diff(res.t_all), [0.03, 0.03, 0.03, 0.01])


def test_an_adaptive_pair_keeps_its_proposal_past_a_landing():
    # Landing on a time shortens one step; the controller goes on from its own proposal.
    sc = _scene(**{"numerics.integrator": "rk45", "numerics.rtol": 1e-6, "numerics.dt": 0.1, "numerics.t_end": 0.2})
    free = nl.simulate(sc.with_values({"output.times": []}))
    landed = nl.simulate(sc)
    assert landed.status == free.status == "finished" and set(TIMES) <= set(landed.t.tolist())
    assert landed.nsteps <= free.nsteps + len(TIMES)
    # The same growth either way, to the tolerance.
    assert np.abs(landed.final_boundary - free.final_boundary).max() < 1e-5


def test_a_resumed_run_lands_on_the_times_after_its_checkpoint():
    sc = _scene()
    whole = nl.simulate(sc)
    part = nl.simulate(sc, callback=lambda st: st.nsteps < 2)
    rest = nl.simulate(sc, resume=part.checkpoint)
    assert part.t[-1] == 0.05 and 0.07 in rest.t.tolist()
    assert np.array_equal(rest.final_boundary, whole.final_boundary)


@pytest.mark.parametrize("times", [[0.07, 0.05], [0.05, 0.05], [0.05, 0.2], [-0.01]])
def test_times_out_of_order_or_outside_the_run_are_refused(times):
    with pytest.raises(ParameterError, match=r"output.times must be increasing times in \[0, t_end = 0.1\]"):
        _scene(**{"output.times": times})


def test_t_end_among_the_times_is_landed_on_exactly_too():
    # 0.1 in steps of 0.01: the tenth step ends an ulp short of t_end unless it lands there.
    res = nl.simulate(small_semicircle(**{"numerics.t_end": 0.1, "numerics.dt": 0.01, "output.times": [0.05, 0.1]}))
    assert res.t[-1] == 0.1 and res.boundary_at_time(0.1) is not None
