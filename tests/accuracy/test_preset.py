"""What a scene that says nothing about its numerics gets (``numerics.preset``, ngslimb.accuracy.preset)."""

import json

import numpy as np
import pytest

pytest.importorskip("ngsolve")
from conftest import run_cli

import ngslimb as nl
from ngslimb.accuracy import tol as tol_module
from ngslimb.accuracy.preset import DEFAULT_TOL_REL, PILOT_M_MIN, sets_method
from ngslimb.accuracy.tol import bud_size, pilot_M, tolerance_of
from ngslimb.errors import ParameterError
from ngslimb.output.display import result_html
from ngslimb.verify.distance import hausdorff


def _bud(**numerics):
    """A half-ellipse that sets no method key: 24 chords, 8 axis edges, to t = 0.05."""
    return nl.Scene("bud", shape={"kind": "half-ellipse", "M": 24, "a": 1.2, "b": 1.0},
                    physics={"mu": 1.0, "S": 2.0, "gamma": 1.0},
                    numerics={"t_end": 0.05, "n_axis": 8, **numerics}, output={"figures": [], "animation": False})


def test_a_scene_that_sets_no_method_key_is_run_to_the_default_tolerance():
    sc = _bud()
    assert sets_method(sc) is None
    assert tolerance_of(sc) == pytest.approx(DEFAULT_TOL_REL * bud_size(sc.make_boundary().points))
    assert pilot_M(sc, 48) == 24 and pilot_M(sc, 24) == PILOT_M_MIN and pilot_M(sc, 12) == 12


@pytest.mark.parametrize("values, why", [
    ({"numerics.integrator": "rk23"}, "numerics.integrator"),
    ({"numerics.element": "taylor-hood"}, "numerics.element"),
    ({"numerics.remesh": "when-needed"}, "numerics.remesh"),
    ({"numerics.preset": "paper"}, None),
])
def test_a_scene_that_sets_its_method_or_the_paper_preset_has_no_default_tolerance(values, why):
    sc = _bud().with_values(values)
    assert sets_method(sc) == why and tolerance_of(sc) == 0.0


def test_the_papers_scenes_pin_the_papers_method_and_tol_wins_over_the_default():
    for name in ("semicircle", "three-bumps"):
        sc = nl.scenes.load(name)
        assert sc.numerics["preset"] == "paper" and tolerance_of(sc) == 0.0
    sc = _bud(tol=1e-4)
    assert tolerance_of(sc) == 1e-4 and pilot_M(sc, 48) == 48  # the scene's own tol: its M
    assert tolerance_of(_bud(tol_rel=2e-3)) == pytest.approx(2e-3 * bud_size(sc.make_boundary().points))
    assert nl.scenes.load("aer-outgrowth").numerics["preset"] == "default"
    assert sets_method(nl.scenes.load("aer-outgrowth")) == "[fields]"  # fields keep their method


def test_bad_preset_and_time_limit_are_input_errors():
    with pytest.raises(ParameterError, match=r"numerics.preset must be one of \['default', 'paper'\].*'paper'"):
        _bud(preset="papre")
    with pytest.raises(ParameterError, match="numerics.time_limit must be >= 0"):
        _bud(time_limit=-1)
    with pytest.raises(ParameterError, match="numerics.tol_rel: expected a number"):
        _bud(tol_rel="fine")


def test_the_default_run_carries_its_estimate_and_its_scene_repeats_it(tmp_path):
    res = nl.run(_bud(), out=tmp_path / "o")
    assert res.status == "finished" and res.tolerance["met"] and np.isfinite(res.error)
    assert res.error == res.estimate.total[-1] <= res.tolerance["tol"]
    # The result's scene is the run it is: the chosen numerics, no tolerance, its companions.
    used = res.scene
    assert used.numerics["tol_rel"] == 0.0 and used.numerics["estimate"] == "companions"
    data = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert data["tolerance"]["met"] and data["error_estimate"]["total"] == pytest.approx(res.error)
    assert data["tolerance"]["time_limited"] is False
    again = nl.simulate(nl.Scene.from_toml(tmp_path / "o" / "scene.toml"))
    assert again.tolerance is None and np.array_equal(again.final_boundary, res.final_boundary)
    assert again.error == res.error
    assert f"± {res.error:.2g} (estimated)" in result_html(res)  # the notebook's table


def test_the_run_of_a_scene_with_its_own_method_writes_no_tolerance_to_repeat(tmp_path):
    res = nl.run(_bud(preset="paper", dt=0.025), out=tmp_path / "o")
    assert res.status == "finished" and res.tolerance is None and np.isnan(res.error)
    again = nl.Scene.from_toml(tmp_path / "o" / "scene.toml")
    assert again.numerics["tol_rel"] == 0.0 and tolerance_of(again.with_values({"numerics.preset": "default"})) == 0


def test_the_cli_says_the_default_tolerance_first_and_the_error_beside_the_end_points(tmp_path, capsys):
    from ngslimb import cli

    code = cli.main(["run", "semicircle", "--set", "numerics.preset=default", "--set", "shape.M=24",
                     "--set", "numerics.n_axis=8", "--set", "numerics.t_end=0.05", "--set", "output.figures=[]",
                     "--set", "output.animation=false", "--set", "output.vtk=false", "--out", str(tmp_path / "o")])
    out = capsys.readouterr().out.splitlines()
    assert code == 0
    assert "tol_rel = 0.001 (tol = 0.002): the default; ngslimb chooses M" in out[0]
    ends = next(line for line in out if line.startswith("  end points"))
    assert " ± " in ends and " ± " in out[-1], out


def test_a_run_stops_at_its_time_limit_with_what_it_has():
    res = nl.simulate(_bud(preset="paper", dt=0.005, time_limit=1e-9))
    assert res.status == "stopped" and res.time_limited and res.nsteps == 1
    assert "time limit of 1e-09 s reached after step 1" in res.message


def test_a_search_out_of_time_ends_with_its_best_run_and_says_so(monkeypatch):
    # Out of time once the pilot is done (the clock replaced, so that the test does not time anything).
    monkeypatch.setattr(tol_module, "_out_of_time", lambda deadline: True)
    res = nl.simulate(_bud(tol=1e-9))
    assert res.status == "finished" and res.time_limited and not res.tolerance["met"]
    assert len(res.tolerance["runs"]) == 1 and res.tolerance["time_limited"]
    # The pilot's spatial part alone was above tol, so its time companion was not run: a lower bound.
    last = res.tolerance["runs"][-1]
    assert not last["time_estimated"] and np.isnan(res.error)
    assert f"estimated error at least {last['estimate']:.3g}, above tol 1e-09: time limit reached" in res.message
    assert "ABOVE" not in res.message


def test_a_search_cut_short_in_its_first_run_ends_stopped_with_the_reason():
    code_path = nl.simulate(_bud(tol=1e-9, time_limit=1e-9))
    assert code_path.status == "stopped" and code_path.time_limited
    assert code_path.message.endswith("time limit reached)") and "time limit of 1e-09 s reached" in code_path.message


def test_cli_run_of_a_written_scene_repeats_the_default_run(tmp_path):
    code, first = run_cli(["semicircle", "--set", "numerics.preset=default", "--set", "shape.M=24",
                           "--set", "numerics.n_axis=8", "--set", "numerics.t_end=0.05",
                           "--set", "output.figures=[]", "--set", "output.animation=false"], tmp_path / "a")
    assert code == 0 and first.tolerance is not None
    code, again = run_cli([str(tmp_path / "a" / "scene.toml")], tmp_path / "b")
    assert code == 0 and again.tolerance is None
    assert np.array_equal(again.final_boundary, first.final_boundary)


def test_the_boundary_figure_names_the_estimated_error(tmp_path, monkeypatch):
    from ngslimb.output import figures

    titles = []
    monkeypatch.setattr(figures, "_save", lambda fig, path: titles.append(fig.axes[0].get_title()) or path)
    res = nl.run(_bud().with_values({"output.figures": ["boundary"]}), out=tmp_path / "o")
    assert titles == [f"last boundary ± {res.error:.2g} (estimated)"]


def test_a_default_run_stopped_by_its_callback_ends_there_and_resumes_from_its_scene():
    sc = _bud()
    part = nl.simulate(sc, callback=lambda st: st.nsteps < 1)
    assert part.status == "stopped" and len(part.tolerance["runs"]) == 1  # no other family tried after a stop
    rest = nl.simulate(part.scene, resume=part.checkpoint)  # its scene: the run it was, with its companions
    whole = nl.simulate(part.scene)
    # Not bit for bit: the moving mesh and the step control start afresh at the checkpoint; within the estimate.
    assert rest.status == "finished" and hausdorff(rest.final_boundary, whole.final_boundary) <= whole.error
