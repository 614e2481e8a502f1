"""Error estimates from companion runs (``numerics.estimate = "companions"``, ngslimb.accuracy.estimate).

The estimate is checked against true errors: the semicircle's exact radius e^t (its
error is the integrator's), and a half-ellipse relaxing under surface tension against
a converged reference (its error is mostly the spatial one), each over three levels.
"""

import json

import numpy as np
import pytest

pytest.importorskip("ngsolve")

from conftest import companions_semicircle, radial_error_of, relaxing_ellipse, small_semicircle

import ngslimb as nl
from ngslimb.accuracy.estimate import nominal_order
from ngslimb.cli import main
from ngslimb.errors import ParameterError
from ngslimb.output.diagnostics import read_diagnostics
from ngslimb.stepping.integrator import replay
from ngslimb.verify.distance import hausdorff

_RK23 = [{"numerics.integrator": "rk23", "numerics.rtol": r, "numerics.atol": r / 100} for r in (1e-3, 1e-4, 1e-5)]


@pytest.mark.parametrize("values", [
    {"numerics.dt": 0.04}, {"numerics.dt": 0.02}, {"numerics.dt": 0.01},
    *(pytest.param(v, marks=pytest.mark.slow) for v in _RK23),
], ids=["euler-0.04", "euler-0.02", "euler-0.01", "rk23-1e-3", "rk23-1e-4", "rk23-1e-5"])
def test_the_estimate_is_within_3x_of_the_semicircles_true_error(values):
    res = nl.simulate(companions_semicircle(**values))
    true, est = radial_error_of(res), res.estimate.total[-1]
    assert res.status == "finished" and true > 1e-7
    assert true / 3 <= est <= 3 * true, (true, est)
    # The semicircle stays a circle on every mesh: its error is the integrator's.
    assert res.estimate.space[-1] < 1e-3 * res.estimate.time[-1]


def test_replaying_an_adaptive_runs_step_times_reproduces_it():
    sc = companions_semicircle(**{"numerics.integrator": "rk45", "numerics.rtol": 1e-4, "numerics.estimate": "none"})
    res = nl.simulate(sc)
    again = nl.simulate(sc, integrator=replay("rk45", res.t_all))
    assert again.nsteps == res.nsteps and np.allclose(again.t_all, res.t_all, rtol=0, atol=1e-14)
    assert np.abs(again.final_boundary - res.final_boundary).max() < 1e-13


@pytest.mark.slow
def test_the_estimate_is_within_3x_of_a_relaxing_half_ellipses_error():
    """Mostly spatial error (MINI on the polygon, order 2)."""
    sc = relaxing_ellipse()
    ref = nl.simulate(sc.with_values({
        "shape.M": 128, "numerics.n_axis": 80, "numerics.element": "taylor-hood", "numerics.curved": True,
        "numerics.kappa_at": "quadrature", "numerics.curvature": "quintic", "numerics.integrator": "rk45",
        "numerics.rtol": 1e-8, "numerics.atol": 1e-10}))
    ratios = []
    for M in (16, 32, 64):
        res = nl.simulate(sc.with_values({"shape.M": M, "numerics.n_axis": round(10 * M / 16),
                                          "numerics.estimate": "companions"}))
        true = hausdorff(res.final_boundary, ref.final_boundary)
        ratios.append(res.estimate.total[-1] / true)
        assert res.estimate.space[-1] > 3 * res.estimate.time[-1]  # the spatial part is the larger
    assert all(1 / 3 <= r <= 3 for r in ratios), ratios


def test_summary_and_diagnostics_carry_the_estimate(tmp_path):
    res = nl.run(companions_semicircle(**{"numerics.dt": 0.04, "output.figures": [], "output.animation": False,
                                "output.vtk": False}), out=tmp_path / "o")
    js = json.loads((tmp_path / "o" / "summary.json").read_text())["error_estimate"]
    assert js["total"] == pytest.approx(res.estimate.total[-1]) and js["order_space"] == 2
    assert js["at"]["step"][-1] == res.nsteps and js["cost_s"] > 0
    diag = read_diagnostics(tmp_path / "o" / "diagnostics.csv")
    filled = np.isfinite(diag["err_total"])
    assert set(diag["step"][filled]) == set(res.estimate.steps)
    assert diag["err_total"][filled] == pytest.approx(res.estimate.total)
    # Going on from that run (further than it went) appends its rows; the estimate is then the resumed run's,
    # its companions started from the checkpoint (every other point of it for M/2).
    res.scene.with_values({"numerics.t_end": 0.24}).write_toml(tmp_path / "o" / "scene.toml")
    assert main(["run", "--resume", str(tmp_path / "o"), "--quiet"]) == 0
    diag = read_diagnostics(tmp_path / "o" / "diagnostics.csv")
    assert list(diag["step"]) == list(range(res.nsteps + 4))
    filled = diag["step"][np.isfinite(diag["err_total"])]
    assert filled.min() > res.nsteps and filled.max() == res.nsteps + 3
    js = json.loads((tmp_path / "o" / "summary.json").read_text())["error_estimate"]
    assert js["total"] > 0 and not js["notes"]


def test_bad_estimates_are_refused():
    with pytest.raises(ParameterError, match="numerics.estimate must be one of .*did you mean 'companions'"):
        companions_semicircle(**{"numerics.estimate": "companion"})
    with pytest.raises(ParameterError, match="M >= 12"):
        nl.simulate(companions_semicircle(**{"shape.M": 8}))


def test_nominal_orders_follow_the_measured_ones():
    sc = nl.scenes.load("semicircle")
    order = {key: nominal_order(sc.with_values(values).compose()) for key, values in {
        "paper": {},
        "p2-curved": {"numerics.element": "taylor-hood", "numerics.curved": True, "numerics.kappa_at": "quadrature",
                      "numerics.curvature": "quintic"},
        "p3-curved": {"numerics.element": "taylor-hood", "numerics.order": 3, "numerics.curved": True,
                      "numerics.kappa_at": "quadrature", "numerics.curvature": "quintic"},
        "semi-implicit": {"numerics.surface_tension": "semi-implicit"},
    }.items()}
    assert order == {"paper": 2, "p2-curved": 3, "p3-curved": 4, "semi-implicit": 1}


def test_a_spatial_companion_that_fails_on_the_runs_steps_goes_again_on_halved_steps():
    from types import SimpleNamespace

    from ngslimb.accuracy.estimate import ESTIMATES

    sc = small_semicircle().with_values({"numerics.estimate": "companions", "numerics.t_end": 0.04})
    res = nl.simulate(sc.with_values({"numerics.estimate": "none"}))
    M = res.final_boundary.shape[0] - 1
    calls = []

    def run(scene, start, integ):
        first_half = scene.shape["M"] == M // 2 and not any(m == M // 2 for m, _ in calls)
        if first_half:  # M/2 on the run's own steps: say it blew up
            calls.append((M // 2, 0))
            return SimpleNamespace(status="failed", message="a step blew up")
        r = nl.simulate(scene, integrator=integ, resume=start)
        calls.append((scene.shape["M"], r.nsteps))
        return r

    est = ESTIMATES["companions"].estimate(sc, res, run)
    assert [m for m, _ in calls] == [M // 2, M // 2, M // 4, M]
    assert calls[1][1] == calls[3][1] == 2 * res.nsteps  # M/2 again, on the time companion's halved steps
    assert calls[2][1] == res.nsteps  # M/4 on the run's own
    assert np.isfinite(est.space[-1]) and np.isfinite(est.total[-1])
    assert any("on halved steps" in n for n in est.notes)


def test_a_run_whose_spatial_estimate_alone_is_too_large_gets_no_time_companion():
    from ngslimb.accuracy.estimate import ESTIMATES

    sc = relaxing_ellipse().with_values({"shape.M": 12, "numerics.n_axis": 6, "numerics.t_end": 0.008})
    res = nl.simulate(sc)
    labels = []

    def run(scene, start, integ):
        labels.append(scene.shape["M"])
        return nl.simulate(scene, integrator=integ, resume=start)

    full = ESTIMATES["companions"].estimate(sc, res, run)
    assert labels == [6, 3, 12] and full.time_run and np.isfinite(full.total[-1]) and full.space[-1] > 0
    labels.clear()
    lean = ESTIMATES["companions"].estimate(sc, res, run, skip_time_above=0.5 * full.space[-1])
    assert labels == [6, 3]  # no time companion
    assert not lean.time_run and np.isnan(lean.time[-1]) and np.isnan(lean.total[-1])
    assert lean.space[-1] == pytest.approx(full.space[-1], rel=1e-12)
    assert any("time companion not run" in n for n in lean.notes)


