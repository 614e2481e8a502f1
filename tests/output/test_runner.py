"""The Python side: ngslimb.run, Result.save (the CLI's files), what a notebook shows, progress, warnings."""

import json
import re

import numpy as np
import pytest

pytest.importorskip("ngsolve")

import ngslimb as nl
from ngslimb.cli import main
from ngslimb.output.diagnostics import read_diagnostics

QUICK = {"shape.M": 12, "numerics.t_end": 0.02}


def test_run_takes_a_name_keys_and_values():
    res = nl.run("semicircle", M=12, values={"numerics.t_end": 0.01})
    assert res.success and res.nsteps == 2 and res.scene.shape["M"] == 12
    with pytest.raises(nl.ParameterError, match="did you mean 'semicircle'"):
        nl.run("semicirle")


def test_result_save_writes_what_the_cli_writes(tmp_path):
    # One figure and no animation (the default figures: test_output.py); the files are the same set.
    out = {"output.figures": ["velocity"], "output.animation": False}
    res = nl.run(nl.scenes.load("semicircle").with_values({**QUICK, **out}))
    saved = res.save(tmp_path / "py")
    assert main(["run", "semicircle", "--set", "shape.M=12", "--set", "numerics.t_end=0.02",
                     "--set", "output.figures=['velocity']", "--set", "output.animation=false",
                     "--out", str(tmp_path / "cli"), "--quiet"]) == 0
    names = lambda d: sorted(p.relative_to(d).as_posix() for p in d.rglob("*") if p.is_file())  # noqa: E731
    assert names(saved) == names(tmp_path / "cli")
    a, b = read_diagnostics(saved / "diagnostics.csv"), read_diagnostics(tmp_path / "cli" / "diagnostics.csv")
    for col in ("step", "t", "dt", "area", "area_expected", "min_chord", "max_chord", "max_abs_kappa",
                "vertices", "triangles"):
        assert np.array_equal(a[col], b[col]), col
    sa, sb = (json.loads((d / "summary.json").read_text()) for d in (saved, tmp_path / "cli"))
    assert sa["endpoints"] == sb["endpoints"] and sa["mesh"] == sb["mesh"]


def test_an_outline_off_the_right_angle_is_one_warning_line_naming_scene_and_file(tmp_path):
    # A wedge: the end chords at 45° to the axis.
    P = np.array([[0, -1], [0.5, -0.5], [0.8, 0.0], [0.5, 0.5], [0, 1.0]])
    np.savetxt(tmp_path / "wedge.csv", P, delimiter=",")
    (tmp_path / "w.toml").write_text('name = "wedge"\n[shape]\nkind = "points"\nfile = "wedge.csv"\n')
    sc = nl.Scene.from_toml(tmp_path / "w.toml")
    assert len(sc.warnings) == 2
    for w, end in zip(sc.warnings, ("bottom", "top"), strict=True):
        assert re.match(rf"scene wedge: shape\.file wedge\.csv: Γ1 meets the axis at \d+° at its {end} end", w), w
        assert "\n" not in w and "SPEC" not in w
    assert nl.scenes.load("semicircle").warnings == []


def test_a_bad_outline_is_an_input_error_naming_the_scene_file(tmp_path):
    np.savetxt(tmp_path / "cross.csv", [[0, -1], [1, 0.5], [1, -0.5], [0, 1]], delimiter=",")
    (tmp_path / "x.toml").write_text('[shape]\nkind = "points"\nfile = "cross.csv"\n')
    with pytest.raises(nl.ParameterError, match=r"x\.toml: shape\.file: .*cross\.csv: boundary intersects itself"):
        nl.Scene.from_toml(tmp_path / "x.toml")


def test_saved_solution_series_of_a_result_are_at_the_scenes_cadence(tmp_path):
    res = nl.run(nl.scenes.load("semicircle").with_values({**QUICK, "output.vtk_every": 2}))
    folder = res.save(tmp_path / "r", figures=[], animation=False)
    vtus = sorted((folder / "vtk").glob("step_*.vtu"))
    assert [p.name for p in vtus] == ["step_000000.vtu", "step_000002.vtu", "step_000004.vtu"]
    assert not (folder / "boundary.png").exists()
