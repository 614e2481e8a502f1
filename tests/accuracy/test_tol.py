"""Accuracy on request (``numerics.tol``, ngslimb.accuracy.tol): tolerances met, the families, the plans, retries."""

import json

import numpy as np
import pytest

pytest.importorskip("ngsolve")
from conftest import radial_error_of, relaxing_ellipse, small_semicircle

import ngslimb as nl
from ngslimb.errors import ParameterError


@pytest.mark.parametrize("tol, values", [
    (2e-5, {}),
    # The scene's own integrator wins: rk23's error at the pilot's rtol is above 2e-6, later runs tighten rtol.
    pytest.param(2e-6, {"numerics.integrator": "rk23"}, marks=pytest.mark.slow),
], ids=["convex-family-pilot", "own-rk23-tightened"])
def test_a_tolerance_is_met_and_says_how(tol, values, tmp_path):
    res = nl.run(small_semicircle(**{"numerics.tol": tol, "output.figures": [], "output.animation": False,
                                      "output.vtk_every": 1, **values}), out=tmp_path / "o")
    true = radial_error_of(res)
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
    assert is_convex(relaxing_ellipse().make_boundary().points)
    assert not is_convex(nl.scenes.load("three-bumps").make_boundary().points)


@pytest.mark.slow
def test_a_convex_pilot_whose_order_does_not_show_hands_over_to_the_accurate_family():
    # The relaxing half-ellipse at M = 16: MINI's M/2, M/4 companions (8, 4 points) are too coarse to show its
    # order, so the convex family's estimate is not trusted and the accurate family runs from the scene's M.
    res = nl.simulate(relaxing_ellipse().with_values({"shape.M": 32, "numerics.n_axis": 20, "numerics.tol": 1e-3}))
    fam = [(r["family"], r["M"]) for r in res.tolerance["runs"]]
    assert fam[0] == ("convex", 16) and fam[1:] == [("accurate", 32)], fam
    assert res.tolerance["met"] and "accurate family" in res.message


def test_tolerance_keys_are_checked():
    from ngslimb.accuracy.tol import tolerance_of

    sc = small_semicircle()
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

    sc = small_semicircle()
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
