"""The choice of runs (ngslimb.accuracy.driver, ``ngslimb.simulate``): a run, its companions, or the tol runs."""

import pytest

pytest.importorskip("ngsolve")
from conftest import companions_semicircle

import ngslimb as nl


def test_under_a_tolerance_a_run_that_does_not_finish_is_not_estimated():
    """Its companions would estimate a history the retry replaces; without a tolerance it is estimated."""
    sc = companions_semicircle(**{"numerics.dt": 0.02})
    stop = lambda integrator: integrator.nsteps < 3  # noqa: E731 -- stops the run after step 3
    assert nl.simulate(sc, callback=stop, estimate_above=1.0).estimate is None
    res = nl.simulate(sc, callback=stop)
    assert res.status == "stopped" and res.estimate is not None
