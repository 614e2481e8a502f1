"""Scene files: round trips, every error path, formulas, outlines, resume."""

import json

import numpy as np
import pytest

import ngslimb as nl
from ngslimb import ParameterError, Scene, scenes
from ngslimb.cli import main


@pytest.mark.parametrize("name", sorted(scenes.BUILTIN))
def test_builtin_scenes_round_trip_through_toml(tmp_path, name):
    sc = scenes.load(name)
    path = sc.write_toml(tmp_path / "s.toml")
    again = Scene.from_toml(path)
    assert again.to_dict() == sc.to_dict()
    assert again.to_toml() == sc.to_toml()


def test_formulas_and_lists_round_trip(tmp_path):
    sc = scenes.load("three-bumps").with_values(
        {"physics.S": "2*(1+x)*exp(-y**2)", "physics.f": [0, "0.1*sin(t)"], "output.velocity_times": [0, 0.1]}
    )
    again = Scene.from_toml(sc.write_toml(tmp_path / "s.toml"))
    assert again.physics["S"] == "2*(1+x)*exp(-y**2)" and again.physics["f"] == [0.0, "0.1*sin(t)"]
    assert again.output["velocity_times"] == [0.0, 0.1]


@pytest.mark.parametrize(
    "text, words",
    [
        ("[shape]\nkind = 'semicircle'\n[bogus]\nx = 1\n", "unknown section [bogus]"),
        ("[physics]\nmu = 1\n", "missing section [shape]"),
        ("[shape]\nM = 4\n", "shape.kind is required"),
        ("[shape]\nkind = 'hexagon'\n", "shape.kind"),
        ("[shape]\nkind = 'semicircle'\nR1 = 2\n", "shape.R1"),
        ("[shape]\nkind = 'semicircle'\n[numerics]\ndt = 'small'\n", "numerics.dt"),
        ("[shape]\nkind = 'semicircle'\n[numerics]\nsteps = 10\n", "numerics.steps"),
        ("[shape]\nkind = 'semicircle'\nM = 3.5\n", "shape.M"),
        ("[shape]\nkind = 'semicircle'\n[physics]\nmu = -1\n", "physics.mu"),
        ("[shape]\nkind = 'semicircle'\n[physics]\nS = '2*z'\n", "unknown name 'z'"),
        ("[shape]\nkind = 'semicircle'\n[physics]\ngamma = '__import__(\"os\")'\n", "physics.gamma"),
        ("[shape]\nkind = 'semicircle'\n[output]\nfigures = ['movie']\n", "output.figures"),
        ("[shape]\nkind = 'semicircle'\nnumerics = 3\n", "shape.numerics"),
        ("[shape\nkind = 'semicircle'\n", "not valid TOML"),
        ("[shape]\nkind = 'points'\nfile = 'missing.csv'\n", "missing.csv"),
    ],
)
def test_scene_file_errors_name_the_file_and_key(tmp_path, text, words):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ParameterError) as err:
        Scene.from_toml(path)
    msg = str(err.value)
    assert str(path) in msg and words in msg and "\n" not in msg, msg


def test_cli_reports_scene_file_errors_with_exit_2(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text("[shape]\nkind = 'semicircle'\n[numerics]\ndt = -1\n")
    assert main(["run", str(path), "--out", str(tmp_path / "o"), "-q"]) == 2
    err = capsys.readouterr().err.strip()
    assert "bad.toml" in err and "numerics.dt" in err and len(err.splitlines()) == 1


def test_constant_formula_equals_constant(tmp_path):
    base = scenes.load("three-bumps").with_values({"numerics.t_end": 0.003, "numerics.dt": 1e-3})
    r1 = nl.simulate(base)
    r2 = nl.simulate(base.with_values({"physics.S": "2 + 0*x*t", "physics.gamma": "0.5 + 0*s"}))
    assert np.abs(r1.boundaries[-1] - r2.boundaries[-1]).max() < 1e-12
    assert r2.area_expected[-1] == pytest.approx(r1.area_expected[-1], rel=1e-10)


def test_time_dependent_growth_law():
    # S = 2t: |Ω| grows as |Ω0| e^{t²}; S = 0 at t = 0, so the first step does not move.
    sc = scenes.load("semicircle").with_values(
        {"shape.M": 16, "physics.S": "2*t", "numerics.dt": 0.01, "numerics.t_end": 0.1}
    )
    res = nl.simulate(sc)
    assert res.success
    assert np.abs(res.boundaries[1] - res.boundaries[0]).max() < 1e-12
    law = res.area[0] * np.exp(res.t_all**2)
    assert np.abs(res.area / law - 1).max() < 2e-3
    assert np.abs(res.area_expected / law - 1).max() < 1e-3


def test_csv_outline_scene(tmp_path):
    th = np.linspace(-np.pi / 2, np.pi / 2, 41)
    P = np.c_[1.2 * np.cos(th), 0.8 * np.sin(th)]
    P[[0, -1], 0] = 0
    np.savetxt(tmp_path / "outline.csv", P, delimiter=",", header="x,y")
    (tmp_path / "bud.toml").write_text(
        "[shape]\nkind = 'points'\nfile = 'outline.csv'\nM = 24\nresample = true\n"
        "[numerics]\ndt = 0.005\nt_end = 0.01\n"
    )
    sc = Scene.from_toml(tmp_path / "bud.toml")
    res = nl.simulate(sc)
    assert res.success and res.boundaries.shape == (3, 25, 2)
    ch = np.linalg.norm(np.diff(res.boundaries[0], axis=0), axis=1)
    assert ch.max() / ch.min() < 1.02  # resampled to equal arc length


def test_run_writes_scene_that_reproduces_it(tmp_path):
    out1, out2 = tmp_path / "a", tmp_path / "b"
    assert main(["run", "semicircle", "--set", "shape.M=12", "--set", "numerics.t_end=0.01",
                 "--set", "physics.S=1.5", "--out", str(out1), "-q"]) == 0
    assert main(["run", str(out1 / "scene.toml"), "--out", str(out2), "-q"]) == 0
    with np.load(out1 / "boundaries.npz") as a, np.load(out2 / "boundaries.npz") as b:
        assert np.array_equal(a["points"], b["points"])
    assert Scene.from_toml(out2 / "scene.toml").physics["S"] == 1.5


def test_resume_equals_uninterrupted(tmp_path):
    sc = scenes.load("three-bumps").with_values({"numerics.dt": 1e-3, "numerics.t_end": 0.012})
    full = nl.simulate(sc)
    part = nl.simulate(sc, callback=lambda st: st.nsteps < 5)
    assert part.status == "stopped" and part.nsteps == 5
    rest = nl.simulate(sc, resume=part.checkpoint)
    assert rest.success and rest.nsteps == full.nsteps
    assert np.array_equal(rest.boundaries[-1], full.boundaries[-1])
    assert rest.area_expected[-1] == pytest.approx(full.area_expected[-1], rel=1e-14)


def test_cli_resume_continues_a_stopped_run(tmp_path):
    out = tmp_path / "run"
    full = tmp_path / "full"
    sets = ["--set", "numerics.dt=1e-3", "--set", "numerics.t_end=0.01", "--set", "output.animation=false"]
    assert main(["run", "three-bumps", *sets, "--out", str(full), "-q"]) == 0
    # A run stopped after 4 steps: the same scene with t_end cut short leaves its checkpoint.
    from ngslimb.checkpoint import Checkpointer
    from ngslimb.output import RunWriter

    sc = Scene.from_toml(full / "scene.toml")
    out.mkdir()
    sc.write_toml(out / "scene.toml")
    nl.simulate(sc, callback=lambda st: st.nsteps < 4, observers=[RunWriter(out, animation=False), Checkpointer(out)])
    assert main(["run", "--resume", str(out), "-q"]) == 0
    s_full = json.loads((full / "summary.json").read_text())
    s_res = json.loads((out / "summary.json").read_text())
    assert s_res["status"] == "finished" and s_res["steps"] == s_full["steps"] == 10
    assert s_res["endpoints"] == s_full["endpoints"]
    with np.load(out / "boundaries.npz") as a, np.load(full / "boundaries.npz") as b:
        assert np.array_equal(a["step"], b["step"]) and np.array_equal(a["points"], b["points"])
    rows = (out / "diagnostics.csv").read_text().strip().splitlines()
    assert len(rows) == 1 + 11  # header and states 0..10, none twice


def test_scenes_command_lists_and_prints(capsys):
    assert main(["scenes"]) == 0
    listing = capsys.readouterr().out
    assert all(name in listing for name in scenes.BUILTIN)
    assert main(["scenes", "tip-growth"]) == 0
    text = capsys.readouterr().out
    assert "[physics]" in text and "exp(" in text
