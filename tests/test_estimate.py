"""Error estimates from companion runs (``numerics.estimate = "companions"``, ngslimb.accuracy.estimate).

The estimate is checked against true errors: the semicircle's exact radius e^t (its
error is the integrator's), and a half-ellipse relaxing under surface tension against
a converged reference (its error is mostly the spatial one), each over three levels.
"""

import json

import numpy as np
import pytest

pytest.importorskip("ngsolve")

import ngslimb as nl
from ngslimb.accuracy.estimate import nominal_order
from ngslimb.cli import main
from ngslimb.errors import ParameterError
from ngslimb.output.diagnostics import read_diagnostics
from ngslimb.stepping.integrator import replay
from ngslimb.verify.distance import hausdorff


def _semicircle(**values):
    sc = nl.scenes.load("semicircle")
    return sc.with_values({"shape.M": 12, "numerics.n_axis": 8, "numerics.t_end": 0.12,
                           "numerics.estimate": "companions", **values})


def _radial_error(res):
    return float(np.abs(np.hypot(*res.final_boundary.T) - np.exp(res.t[-1])).max())


_RK23 = [{"numerics.integrator": "rk23", "numerics.rtol": r, "numerics.atol": r / 100} for r in (1e-3, 1e-4, 1e-5)]


@pytest.mark.parametrize("values", [
    {"numerics.dt": 0.04}, {"numerics.dt": 0.02}, {"numerics.dt": 0.01},
    *(pytest.param(v, marks=pytest.mark.slow) for v in _RK23),
], ids=["euler-0.04", "euler-0.02", "euler-0.01", "rk23-1e-3", "rk23-1e-4", "rk23-1e-5"])
def test_the_estimate_is_within_3x_of_the_semicircles_true_error(values):
    res = nl.simulate(_semicircle(**values))
    true, est = _radial_error(res), res.estimate.total[-1]
    assert res.status == "finished" and true > 1e-7
    assert true / 3 <= est <= 3 * true, (true, est)
    # The semicircle stays a circle on every mesh: its error is the integrator's.
    assert res.estimate.space[-1] < 1e-3 * res.estimate.time[-1]


def test_replaying_an_adaptive_runs_step_times_reproduces_it():
    sc = _semicircle(**{"numerics.integrator": "rk45", "numerics.rtol": 1e-4, "numerics.estimate": "none"})
    res = nl.simulate(sc)
    again = nl.simulate(sc, integrator=replay("rk45", res.t_all))
    assert again.nsteps == res.nsteps and np.allclose(again.t_all, res.t_all, rtol=0, atol=1e-14)
    assert np.abs(again.final_boundary - res.final_boundary).max() < 1e-13


def _ellipse():
    return nl.Scene(name="ellipse", shape={"kind": "half-ellipse", "M": 16, "a": 1.0, "b": 1.6},
                    physics={"mu": 1.0, "S": 0.0, "gamma": 1.0},
                    numerics={"dt": 0.004, "t_end": 0.2, "n_axis": 10})


@pytest.mark.slow
def test_the_estimate_is_within_3x_of_a_relaxing_half_ellipses_error():
    """Mostly spatial error (MINI on the polygon, order 2)."""
    sc = _ellipse()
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
    res = nl.run(_semicircle(**{"numerics.dt": 0.04, "output.figures": [], "output.animation": False,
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
        _semicircle(**{"numerics.estimate": "companion"})
    with pytest.raises(ParameterError, match="M >= 12"):
        nl.simulate(_semicircle(**{"shape.M": 8}))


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


# -- numerics.tol ---------------------------------------------------------------------------------------------
def _small_semicircle(**values):
    sc = nl.scenes.load("semicircle")
    return sc.with_values({"shape.M": 12, "numerics.n_axis": 8, "numerics.t_end": 0.2, **values})


@pytest.mark.parametrize("tol, values", [
    (2e-5, {}),
    # The scene's own integrator wins: rk23's error at the pilot's rtol is above 2e-6, later runs tighten rtol.
    pytest.param(2e-6, {"numerics.integrator": "rk23"}, marks=pytest.mark.slow),
], ids=["convex-family-pilot", "own-rk23-tightened"])
def test_a_tolerance_is_met_and_says_how(tol, values, tmp_path):
    res = nl.run(_small_semicircle(**{"numerics.tol": tol, "output.figures": [], "output.animation": False,
                                      "output.vtk_every": 1, **values}), out=tmp_path / "o")
    true = _radial_error(res)
    assert res.status == "finished" and f"numerics.tol = {tol:g}" in res.message and "ABOVE" not in res.message
    assert res.estimate.total[-1] <= tol and true <= tol
    assert res.estimate.total[-1] >= true / 3
    M, n_axis, rtol, reached, _ = res.tol_runs[-1]
    # A convex bud: the cheap family (the paper's MINI, moving mesh, rk45) from max(12, M/2) points.
    runs = res.tolerance["runs"]
    assert {r["family"] for r in runs} == {"convex"} and runs[0]["M"] == 12 and "convex family" in res.message
    assert (len(runs) == 1) == (tol == 2e-5) and res.final_boundary.shape[0] == M + 1
    js = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert js["M"] == M and js["error_estimate"]["total"] == pytest.approx(reached)
    # The files are the last run's, written once it is known to be the last: its message, every run's settings.
    assert js["message"] == res.message and js["tolerance"]["tol"] == tol and js["tolerance"]["met"] is True
    assert [(r["M"], r["rtol"]) for r in js["tolerance"]["runs"]] == [(m, r) for m, _, r, _, _ in res.tol_runs]
    snapshots = sorted(p.name for p in (tmp_path / "o" / "vtk").iterdir())
    assert snapshots == [f"step_{k:06d}.vtu" for k in range(res.nsteps + 1)]  # none left from an earlier run


def test_only_a_convex_bud_gets_the_cheap_family_first():
    from ngslimb.accuracy.tol import is_convex

    assert is_convex(nl.scenes.load("semicircle").make_boundary().points)
    assert is_convex(_ellipse().make_boundary().points)
    assert not is_convex(nl.scenes.load("three-bumps").make_boundary().points)


@pytest.mark.slow
def test_a_convex_pilot_whose_order_does_not_show_hands_over_to_the_accurate_family():
    # The relaxing half-ellipse at M = 16: MINI's M/2, M/4 companions (8, 4 points) are too coarse to show its
    # order, so the convex family's estimate is not trusted and the accurate family runs from the scene's M.
    res = nl.simulate(_ellipse().with_values({"shape.M": 32, "numerics.n_axis": 20, "numerics.tol": 1e-3}))
    fam = [(r["family"], r["M"]) for r in res.tolerance["runs"]]
    assert fam[0] == ("convex", 16) and fam[1:] == [("accurate", 32)], fam
    assert res.tolerance["met"] and "accurate family" in res.message


def test_tolerance_keys_are_checked():
    from ngslimb.accuracy.tol import tolerance_of

    sc = _small_semicircle()
    assert tolerance_of(sc.with_values({"numerics.tol_rel": 1e-3})) == pytest.approx(2e-3)  # the height is 2
    with pytest.raises(ParameterError, match="both set"):
        tolerance_of(sc.with_values({"numerics.tol": 1e-3, "numerics.tol_rel": 1e-3}))
    with pytest.raises(ParameterError, match="numerics.tol must be a number >= 0"):
        tolerance_of(sc.with_values({"numerics.tol": -1.0}))
    assert tolerance_of(sc) == 0.0
    with pytest.raises(ParameterError, match="does not resume"):
        nl.simulate(sc.with_values({"numerics.tol": 1e-3}), resume=nl.simulate(
            sc.with_values({"numerics.t_end": 0.01})).checkpoint)


def test_a_scenes_own_numerics_win_under_a_tolerance():
    from ngslimb.accuracy.tol import FAMILY, family_of

    sc = _small_semicircle()
    assert family_of(sc) == FAMILY  # nothing set: the whole family
    own = family_of(sc.with_values({"numerics.integrator": "rk45", "numerics.element": "crouzeix-raviart"}))
    assert "numerics.integrator" not in own and "numerics.element" not in own and "numerics.order" not in own
    assert own["numerics.curved"] is True
    with pytest.raises(ParameterError, match="needs an adaptive integrator"):
        nl.simulate(sc.with_values({"numerics.integrator": "rk4", "numerics.tol": 1e-4}))


def test_a_finer_run_keeps_rtol_in_the_pilots_proportion_to_its_stability_limit():
    from types import SimpleNamespace

    from ngslimb.accuracy.tol import PILOT_RTOL, plan

    # A pilot at M = 48 whose spatial part asks for about twice the points and whose time part is small.
    est = SimpleNamespace(space=np.array([5.3e-3]), time=np.array([6.7e-4]))
    free = plan(48, PILOT_RTOL, est, 3e-3, unit=24, exponent=2.5)
    held = plan(48, PILOT_RTOL, est, 3e-3, unit=24, exponent=2.5, M0=48, step_exponent=3)
    assert free["M"] == held["M"] == 96
    assert free["rtol"] == PILOT_RTOL  # the time part is under half the tolerance: rtol as the pilot's
    assert held["rtol"] == pytest.approx(PILOT_RTOL / 8)  # (48 / 96)^3
    # Where M does not grow, the proportion does not bind: the time law alone.
    coarser = plan(32, PILOT_RTOL, SimpleNamespace(space=np.array([1e-9]), time=np.array([2.9e-5])), 1e-5,
                   unit=16, M0=32, step_exponent=3)
    assert coarser["M"] == 16 and coarser["rtol"] == pytest.approx(PILOT_RTOL * (5e-6 / 2.9e-5) ** 2)


def test_a_sawtooth_time_error_tightens_rtol_linearly():
    from types import SimpleNamespace

    from ngslimb.accuracy.tol import PILOT_RTOL, plan

    # A time error far above what rtol allows a step is a saw-tooth (the traced outline's pilot): error ∝ rtol.
    tooth = SimpleNamespace(space=np.array([3.3e-3]), time=np.array([2.65e-2]))
    safe = plan(64, PILOT_RTOL, tooth, 1.6e-3, unit=32, M0=64)
    linear = plan(64, PILOT_RTOL, tooth, 1.6e-3, unit=32, M0=64, size=1.6)
    assert safe["rtol"] == pytest.approx(PILOT_RTOL * (8e-4 / 2.65e-2) ** 2)
    assert linear["rtol"] == pytest.approx(PILOT_RTOL * 8e-4 / 2.65e-2) and linear["M"] == safe["M"] == 128
    # ... but not an accuracy-limited one (three-bumps' pilot: 6.7e-4 at rtol 1e-3 on a bud of size 2).
    assert plan(48, PILOT_RTOL, SimpleNamespace(space=np.array([1e-3]), time=np.array([6.7e-4])), 1e-3,
                size=2.0)["rtol"] == pytest.approx(PILOT_RTOL * (5e-4 / 6.7e-4) ** 2)


def _fake_runs(outcomes):
    """A ``run(scene, final, above)`` for run_to_tolerance that answers from `outcomes` ((status, space, time) per
    run, in order) and records each run's (M, rtol, above); as the companions do, a run whose spatial part is
    above `above` has no time part."""
    from types import SimpleNamespace

    asked = []

    def run(scene, final, above=None):
        status, space, tm = outcomes[len(asked)]
        asked.append((scene.shape["M"], scene.numerics["rtol"], above))
        timed = above is None or space <= above
        tm = tm if timed else np.nan
        est = SimpleNamespace(space=np.array([space]), time=np.array([tm]), total=np.array([space + tm]),
                              order_observed=np.nan, order_space=3, time_run=timed)
        return SimpleNamespace(status=status, message=f"run {len(asked)} {status}", estimate=est)

    return run, asked


@pytest.mark.parametrize("first, second", [
    (("failed", 1e-3, 1e-3), (48, 1e-5)),  # failed on its way (a cusp forming): smaller steps, same points
    (("finished", np.nan, 1e-4), (96, 1e-3)),  # the M/2 companion failed: twice the points (no time companion)
    (("finished", 1e-4, np.nan), (48, 1e-5)),  # the halved steps failed: smaller steps
])
def test_a_tolerance_run_that_fails_is_run_again_finer(first, second):
    from ngslimb.accuracy.tol import PILOT_RTOL, run_to_tolerance

    run, asked = _fake_runs([first, ("finished", 1e-4, 1e-4)])
    res = run_to_tolerance(nl.scenes.load("three-bumps"), 1e-3, run)
    assert [a[:2] for a in asked] == [(48, PILOT_RTOL), second]
    assert res.tolerance["met"] and [r["M"] for r in res.tolerance["runs"]] == [48, second[0]]


def test_a_tolerance_run_that_keeps_failing_says_so():
    from ngslimb.accuracy.tol import MAX_RUNS, run_to_tolerance

    run, asked = _fake_runs([("failed", np.nan, np.nan)] * MAX_RUNS)
    res = run_to_tolerance(nl.scenes.load("three-bumps"), 1e-3, run)
    assert len(asked) == MAX_RUNS and res.status == "failed" and not res.tolerance["met"]
    assert f"numerics.tol = 0.001: {MAX_RUNS} run(s)" in res.message


def test_a_spatial_companion_that_fails_on_the_runs_steps_goes_again_on_halved_steps():
    from types import SimpleNamespace

    from ngslimb.accuracy.estimate import ESTIMATES

    sc = _small_semicircle().with_values({"numerics.estimate": "companions", "numerics.t_end": 0.04})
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

    sc = _ellipse().with_values({"shape.M": 12, "numerics.n_axis": 6, "numerics.t_end": 0.008})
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


def test_under_a_tolerance_a_run_that_cannot_be_the_result_is_not_time_estimated():
    from ngslimb.accuracy.tol import MAX_RUNS, PILOT_RTOL, run_to_tolerance

    tol = 1e-3
    # The pilot's spatial part alone is above tol: no time companion; the next run's rtol follows the cap.
    run, asked = _fake_runs([("finished", 4e-3, 1e-4), ("finished", 2e-4, 1e-4)])
    res = run_to_tolerance(nl.scenes.load("three-bumps"), tol, run)
    assert [a[2] for a in asked] == [tol, tol]
    assert res.tolerance["met"] and [r["time_estimated"] for r in res.tolerance["runs"]] == [False, True]
    assert res.tolerance["runs"][0]["estimate"] == 4e-3  # the spatial part: a lower bound
    assert asked[1][0] > 48 and asked[1][1] < PILOT_RTOL
    # The last run allowed is always estimated in full.
    run, asked = _fake_runs([("finished", 4e-3, 1e-4)] * MAX_RUNS)
    res = run_to_tolerance(nl.scenes.load("three-bumps"), tol, run)
    assert [a[2] for a in asked] == [tol] * (MAX_RUNS - 1) + [None] and not res.tolerance["met"]
    assert np.isfinite(res.tolerance["runs"][-1]["estimate"]) and res.tolerance["runs"][-1]["time_estimated"]


def test_a_finer_run_keeps_the_scenes_axis_edges():
    """n_axis in proportion below the scene's M (the convex pilot at M/2), the scene's own above it."""
    from ngslimb.accuracy.tol import axis_edges

    assert [axis_edges(M, 48, 20) for M in (12, 24, 48, 96, 480)] == [5, 10, 20, 20, 20]
    assert axis_edges(4, 48, 20) == 2


def test_a_run_at_the_bounds_without_its_time_part_is_run_again_with_it(monkeypatch):
    """Where nothing is left to refine (here M_MAX = the pilot's M) a run whose time companion was skipped is
    the result: the same run once more, with it."""
    from ngslimb.accuracy import tol as accuracy

    monkeypatch.setattr(accuracy, "M_MAX", 48)
    run, asked = _fake_runs([("finished", 4e-3, 1e-4), ("finished", 4e-3, 1e-4)])
    res = accuracy.run_to_tolerance(nl.scenes.load("three-bumps"), 1e-3, run)
    assert asked == [(48, accuracy.PILOT_RTOL, 1e-3), (48, accuracy.PILOT_RTOL, None)]
    assert res.tolerance["runs"][-1]["time_estimated"] and not res.tolerance["met"]


def test_under_a_tolerance_a_run_that_does_not_finish_is_not_estimated():
    """Its companions would estimate a history the retry replaces; without a tolerance it is estimated."""
    sc = _semicircle(**{"numerics.dt": 0.02})
    stop = lambda integrator: integrator.nsteps < 3  # noqa: E731 -- stops the run after step 3
    assert nl.simulate(sc, callback=stop, estimate_above=1.0).estimate is None
    res = nl.simulate(sc, callback=stop)
    assert res.status == "stopped" and res.estimate is not None
