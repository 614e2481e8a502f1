"""Every guard of a run, forced one at a time: status, step, time and reason (within seconds)."""

import json

import numpy as np
import pytest

ng = pytest.importorskip("ngsolve")

from ngslimb import Boundary, scenes, shapes, simulate
from ngslimb.mesh import domain as meshing


def _failed(res, *words):
    """A failed run that kept everything up to its last valid state (README: a failure keeps
    what it reached): the message names the step and the time, every saved boundary is
    finite, and the saved history, the per-step arrays and the checkpoint end at that state."""
    assert res.status == "failed", res.message
    for w in words:
        assert w in res.message, res.message
    n, t = res.nsteps, res.t_all[-1]
    # A step that fails names itself and the time it started from; a guard names the
    # step whose state it stopped at.
    assert res.message.startswith((f"step {n + 1}, from t = {t:.6g}: ", f"step {n}, t = {t:.6g}: ")), res.message
    assert len(res.t_all) == len(res.area) == len(res.area_expected) == n + 1
    assert np.all(np.isfinite(res.area)) and np.all(np.isfinite(res.area_expected))
    assert len(res.t) == len(res.steps) == len(res.boundaries) == len(res.npoints) >= 1
    assert res.steps[0] == 0 and res.steps[-1] == n and res.t[-1] == t
    for k in range(len(res.boundaries)):
        assert np.all(np.isfinite(res.boundary_at(k))), f"saved boundary {k} (step {res.steps[k]})"
    assert res.checkpoint.step == n and res.checkpoint.t == t
    assert np.array_equal(res.checkpoint.points, res.final_boundary)


def test_self_intersection_stops_the_run(failing_run):
    # conftest.failing_run: three-bumps with Δt = 0.05 (through the CLI).
    res = failing_run.result
    _failed(res, "intersects itself", "step 3", "t = 0.1")
    assert res.nsteps == 2 and np.all(np.isfinite(res.boundaries))


def _named_dt(message):
    import re

    return float(re.search(r"Δt ≤ ([0-9.e+-]+) would", message).group(1))


def test_a_step_that_would_fold_gamma1_is_not_taken():
    # The same three-bumps run with the chord limit on (the default): the first step would
    # change chord A27A28 by 0.65 of its length. It is not taken; the run names the Δt that
    # keeps the chords within the limit (measured 0.035), which then takes that step.
    sc = scenes.load("three-bumps").with_values({"numerics.dt": 0.05, "numerics.t_end": 0.5})
    res = simulate(sc)
    _failed(res, "step 1, from t = 0", "would change chord A27A28", "the step is not taken",
            "explicit stability limit of euler")
    assert res.nsteps == 0
    safe = _named_dt(res.message)
    assert 0.02 < safe < 0.05
    one = simulate(sc.with_values({"numerics.dt": safe, "numerics.t_end": safe}))
    assert one.status == "finished" and one.nsteps == 1, one.message
    # An adaptive pair from the same first try takes the shorter step itself.
    rk = simulate(sc.with_values({"numerics.integrator": "rk23", "numerics.rtol": 1e-3, "numerics.t_end": 0.06}))
    assert rk.status == "finished", rk.message
    assert "(0 rejected" not in rk.message and rk.t_all[1] - rk.t_all[0] < 0.05


def test_the_refused_step_names_the_explicit_stability_limit():
    # Euler on the perturbed semicircle at M = 32, Δt = 0.2 (1.4x its limit, measured
    # 0.141-0.154): with the chord limit on, the run stops when a chord would change by
    # more than half its length (step 9, before the wave check's step 11), and names the
    # explicit limit 1.43 μh/γ of the shortest chord, inside the measured bracket.
    from ngslimb.studies.stability import make_scene

    res = simulate(make_scene(32, 1.0, "euler", 0.2, 4.0, max_chord_change=0.5))
    _failed(res, "Δt = 0.2 would change chord", "explicit stability limit of euler")
    assert res.nsteps < 11
    assert 0.12 <= _named_dt(res.message) <= 0.155


def _notch(gap, n=8):
    """A bud with a slot of width `gap` cut into it from the right, n points per wall."""
    x = np.linspace(1.2, 0.4, n)
    lower = np.c_[x, np.full(n, -gap / 2)]
    upper = np.c_[x[::-1], np.full(n, gap / 2)]
    return np.vstack([[(0, -1), (0.8, -0.9), (1.2, -gap / 2 - 0.3)], lower, upper,
                      [(1.2, gap / 2 + 0.3), (0.8, 0.9), (0, 1)]])


def test_narrowest_gap_finds_the_slot():
    b = Boundary(_notch(0.02))
    g = b.narrowest_gap()
    assert g.distance == pytest.approx(0.02, rel=1e-9)
    assert 0.4 <= g.where[0] <= 1.2 and abs(g.where[1]) < 1e-12
    assert 0 < g.relative < 0.2  # 0.02 across, chords of 0.11 and more
    assert "apart near" in g.describe(b.M)
    assert shapes.semicircle(M=64).narrowest_gap().relative == np.inf


def test_near_contact_stops_the_run_with_where_and_when(tmp_path):
    np.savetxt(tmp_path / "slot.csv", _notch(0.01), delimiter=",")
    sc = scenes.Scene("slot", shape={"kind": "points", "file": str(tmp_path / "slot.csv")},
                      numerics={"preset": "paper", "dt": 1e-4, "t_end": 0.01, "n_axis": 10})
    res = simulate(sc)  # the default min_gap = 0.1: 0.01 against chords of 0.11
    _failed(res, "cut is forming", "step 1,", "apart near")
    assert res.nsteps == 1 and len(res.boundaries) == 2


def test_pinch_guard_can_be_switched_off():
    sc = scenes.load("semicircle").with_values({"shape.M": 8, "numerics.t_end": 0.01, "numerics.min_gap": 0.0})
    assert simulate(sc).success


def test_non_finite_solution_stops_the_run():
    # S = sqrt(-1) is NaN everywhere: the solver refuses its non-finite solution.
    phys = {"S": "sqrt(x - 10)"}
    sc = scenes.load("semicircle").with_values({"shape.M": 8, "numerics.t_end": 0.01, "physics.S": phys["S"]})
    res = simulate(sc)
    _failed(res, "not finite", "step 1")


# Bad numerics values (one-line ParameterErrors): test_scenes.BAD_VALUES.


def test_a_collapsed_adaptive_step_stops_the_run_with_where_the_curvature_is():
    from types import SimpleNamespace

    from ngslimb.simulation.guards import StepCollapse, guards_for

    b = shapes.three_bumps(M=48)
    g = StepCollapse(max_steps=1e4)
    adaptive = SimpleNamespace(adaptive=True, t=0.1, t_end=1.0, last_dt=1e-6)
    msg = g.check(b, adaptive)
    kmax = np.abs(b.curve("spline").kappa).max()
    assert msg.startswith("the adaptive step has collapsed to 1e-06 (9e+05 more steps to t_end = 1)")
    assert f"max |κ| = {kmax:.3g}" in msg and "a cusp may be forming" in msg
    assert g.check(b, SimpleNamespace(adaptive=True, t=0.1, t_end=1.0, last_dt=1e-3)) is None  # 900 steps left
    assert g.check(b, SimpleNamespace(adaptive=False, t=0.1, t_end=1.0, last_dt=1e-6)) is None  # the user's step
    # Every run has it (the pinch-off check only with min_gap > 0).
    assert any(isinstance(x, StepCollapse) for x in guards_for(scenes.load("three-bumps").numerics))


def test_saw_tooth_is_the_alternating_turning_only():
    from ngslimb.simulation.guards import saw_tooth

    assert saw_tooth(shapes.semicircle(M=32).points)[0] < 1e-12  # smooth turning cancels
    P = shapes.semicircle(M=32).points.copy()
    eps = 1e-3
    P[1:-1] *= (1 + eps * (-1.0) ** np.arange(1, 32))[:, None]  # a saw-tooth of radial amplitude eps
    w, i = saw_tooth(P)
    h = np.pi / 32
    assert abs(w - 4 * eps / h) < 0.05 * 4 * eps / h, w  # e_i ≈ ±4 eps R / h: the second difference of ±eps


def test_an_explicit_step_above_its_limit_stops_when_the_wave_grows():
    # Euler on the perturbed semicircle at M = 32 (limit 0.141-0.154): at Δt = 0.2 the
    # saw-tooth grows 24-fold in 10 steps and the run stops at step 11 with the reason; at
    # Δt = 0.1 it relaxes and finishes (12 steps: more than the check's window); with the
    # check off the unstable run ends "finished".
    from ngslimb.studies.stability import make_scene

    bad = simulate(make_scene(32, 1.0, "euler", 0.2, 4.0, wave_check=True))
    assert bad.status == "failed" and bad.nsteps == 11
    assert "a grid-scale wave of Γ1 is growing" in bad.message and "Δt = 0.2 is above" in bad.message
    good = simulate(make_scene(32, 1.0, "euler", 0.1, 1.2, wave_check=True))
    assert good.status == "finished" and good.nsteps == 12
    off = simulate(make_scene(32, 1.0, "euler", 0.2, 2.4))  # the stability study's trials: the check off
    assert off.status == "finished"


def test_a_saw_tooth_of_the_shape_that_appears_is_not_an_instability():
    """tip-growth's growth at the tip puts a saw-tooth on Γ1 that rises from nothing at a falling rate."""
    res = simulate(scenes.load("tip-growth").with_values({"numerics.t_end": 0.026}))  # 13 steps: it stopped at 11
    assert res.status == "finished", res.message


def test_mesher_time_limit_in_a_run(monkeypatch):
    monkeypatch.setattr(meshing, "TIME_LIMIT", 1e-4)
    res = simulate(scenes.load("three-bumps"), t_end=1e-3)
    _failed(res, "did not finish meshing", "step 1")


def _tip_law(**values):
    """A strong tip law on the half disc, the paper's method: its tip chords stretch (Unresolved's docstring)."""
    return scenes.load("tip-growth").with_values({"numerics.preset": "paper", "numerics.t_end": 0.3,
                                                  "physics.S": "0.2 + 8*exp(-((x-1)**2 + y**2)/0.05)", **values})


def test_the_unresolved_advice_compares_the_largest_turning_with_the_start_and_speaks_once():
    from types import SimpleNamespace

    from ngslimb.simulation.guards import Unresolved, guards_for

    g = Unresolved().fresh()
    assert g.advisory and g.check(shapes.semicircle(M=32)) is None  # the start: pi/32 per chord
    assert g.check(shapes.semicircle(M=16)) is None  # twice that, 0.2 rad: under the 0.3 rad floor
    # The same half disc with its tip flattened: the chords next to it turn by 0.94 rad, 9.6 times pi/32.
    P = shapes.semicircle(M=32).points.copy()
    P[15:18, 0] = 0.9
    msg = g.check(Boundary(P), SimpleNamespace(t=0.25))
    assert msg.startswith("the points no longer resolve Γ1 at t = 0.25: a chord turns by 0.94 rad, 9.6 times")
    assert g.check(Boundary(P)) is None  # said once
    n = {"min_gap": 0.1, "curvature": "spline", "wave_check": True}
    assert any(isinstance(x, Unresolved) for x in guards_for({**n, "chord_turning": 0.0}))
    assert not any(isinstance(x, Unresolved) for x in guards_for({**n, "chord_turning": 2.0}))


@pytest.mark.slow  # four runs of 150 steps: 12 s
def test_points_that_no_longer_resolve_the_shape_are_noted_once_and_the_run_goes_on(tmp_path):
    res = simulate(_tip_law())
    assert res.status == "finished" and len(res.advice) == 1
    assert "the points no longer resolve Γ1 at t = " in res.advice[0] and "numerics.chord_turning = 2" in res.advice[0]
    follows = simulate(_tip_law(**{"numerics.chord_turning": 2.0}))
    assert follows.status == "finished" and follows.advice == []  # the points follow the bends: no advice
    assert simulate(scenes.load("semicircle").with_values({"numerics.t_end": 0.1})).advice == []


def test_the_advice_reaches_summary_json_and_the_cli(tmp_path, capsys):
    from ngslimb.cli import main

    sets = ["--set", "numerics.preset=paper", "--set", "numerics.t_end=0.3", "--set", "output.figures=[]",
            "--set", "output.animation=false", "--set", "output.vtk=false",
            "--set", "physics.S=0.2 + 8*exp(-((x-1)**2 + y**2)/0.05)"]
    assert main(["run", "tip-growth", *sets, "--out", str(tmp_path / "o")]) == 0
    data = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert len(data["advice"]) == 1 and data["advice"][0].startswith("step ")
    assert f"  note: {data['advice'][0]}" in capsys.readouterr().out


def test_the_unresolved_advice_names_equal_arcs_where_the_chords_at_the_turn_are_stretched():
    from ngslimb.simulation.guards import Unresolved

    P = shapes.semicircle(M=32).points
    stretched = Boundary(np.delete(P, range(13, 20), axis=0))  # one chord across the tip: 8 times the others
    crowded = P.copy()
    crowded[16] = 0.5 * (crowded[15] + crowded[17]) + [-0.02, 0.0]  # a dent between two short chords
    crowded[15:18] = crowded[16] + 0.3 * (crowded[15:18] - crowded[16])
    for b, named in ((stretched, True), (Boundary(crowded), False)):
        g = Unresolved().fresh()
        g.check(shapes.semicircle(M=32))
        msg = g.check(b)
        assert msg is not None and ('numerics.redistribute = "arclength"' in msg) == named, msg
        assert msg.endswith("numerics.chord_turning = 2 places the points by the bends")
