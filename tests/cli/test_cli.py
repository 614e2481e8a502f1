"""The command-line contract: ngslimb run, --set, summary.json, boundaries.npz."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import EXAMPLES

import ngslimb as nl
from ngslimb.cli import main
from ngslimb.output.diagnostics import read_diagnostics
from ngslimb.output.vtk import read_pvd


def _run(tmp_path, *args):
    return main(["run", *args, "--out", str(tmp_path), "--quiet"])


def test_run_writes_summary_and_boundaries(semicircle_cli_run):
    # conftest.SEMICIRCLE_SETS: M = 16, 10 Euler steps of 0.005, S = 1.5.
    out = semicircle_cli_run.out
    assert semicircle_cli_run.code == 0
    s = json.loads((out / "summary.json").read_text())
    for key in ("scene", "status", "message", "t_end", "steps", "solves", "wall_time_s", "ms_per_step",
                "endpoints", "area", "area_expected", "mesh", "radius_exact", "max_radial_error"):
        assert key in s, key
    assert s["status"] == "finished" and s["steps"] == 10 and s["solves"] == 10
    assert s["t_end"] == pytest.approx(0.05)
    assert set(s["mesh"]) == {"initial", "final"} and s["mesh"]["initial"]["vertices"] > 0
    R = 1.0 * (1 + 1.5 * 0.005 / 2) ** 10
    assert np.abs(np.array(s["endpoints"]) - [[0, -R], [0, R]]).max() < 1e-12
    assert s["radius_exact"] == pytest.approx(np.exp(1.5 * 0.05 / 2))
    with np.load(out / "boundaries.npz") as f:
        assert f["t"].shape == (11,) and f["points"].shape == (11, 17, 2)
        assert np.allclose(np.linalg.norm(f["points"][-1], axis=1), R)
        np.testing.assert_array_equal(f["points"], semicircle_cli_run.result.boundaries)


def test_failed_run_still_writes_both_files(failing_run):
    # conftest.failing_run: three-bumps with Δt = 0.05 crosses itself at step 3.
    out = failing_run.out
    assert failing_run.code == 1
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "failed" and "step 3" in s["message"] and "intersects itself" in s["message"]
    assert s["message"] == failing_run.result.message and s["steps"] == 2
    with np.load(out / "boundaries.npz") as f:
        assert f["points"].shape[0] == 3 and np.all(np.isfinite(f["points"]))
    assert (out / "scene.toml").exists() and (out / "checkpoint.npz").exists()


def test_set_needs_section_key_equals_value(tmp_path, capsys):
    # Bad values themselves: test_scenes.BAD_VALUES, through the CLI as well.
    assert _run(tmp_path, "semicircle", "--set", "numerics.dt") == 2
    err = capsys.readouterr().err.strip()
    assert "SECTION.KEY=VALUE" in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "summary.json").exists()


def test_unknown_scene(tmp_path, capsys):
    assert _run(tmp_path, "no-such-scene") == 2
    assert "no-such-scene" in capsys.readouterr().err


def test_console_script_entry_point(tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", "ngslimb", "run", "semicircle", "--set", "shape.M=8", "--set", "numerics.t_end=0.01",
         "--set", "output.figures=[]", "--set", "output.animation=false", "--out", str(tmp_path)],
        capture_output=True, text=True, timeout=120,
    )
    assert out.returncode == 0, out.stderr
    assert "finished" in out.stdout and (tmp_path / "summary.json").exists()


NGSLIMB = [sys.executable, "-m", "ngslimb"]


def _wait_for(path: Path, seconds: float = 30.0) -> None:
    t0 = time.monotonic()
    while not path.exists():
        assert time.monotonic() - t0 < seconds, f"{path} never appeared"
        time.sleep(0.05)


def _start(tmp_path, *extra):
    """A long run (the paper's bud) in a subprocess, once it has written its first files."""
    out = tmp_path / "run"
    p = subprocess.Popen(NGSLIMB + ["run", "three-bumps", "--out", str(out), *extra], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    _wait_for(out / "checkpoint.npz")
    time.sleep(0.5)
    return p, out


def test_bad_outline_file_is_exit_2_naming_both_files(tmp_path, capsys):
    np.savetxt(tmp_path / "off.csv", [[0.2, -1], [1, -0.5], [1, 0.5], [0, 1]], delimiter=",")
    (tmp_path / "bud.toml").write_text('[shape]\nkind = "points"\nfile = "off.csv"\n')
    assert main(["run", str(tmp_path / "bud.toml"), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert "bud.toml" in err and "off.csv" in err and "off the axis" in err and err.count("\n") == 0


@pytest.mark.parametrize("presses", [pytest.param(1, marks=pytest.mark.slow), 2])
def test_ctrl_c_is_exit_130_stopped_quick_and_consistent(tmp_path, presses):
    p, out = _start(tmp_path, "--quiet")
    t0 = time.monotonic()
    for _ in range(presses):
        p.send_signal(signal.SIGINT)
        time.sleep(0.05)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    assert time.monotonic() - t0 < 5.0  # no figures, no GIF: it ends at once
    assert "Traceback" not in err
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "stopped" and "interrupted" in s["message"]
    cp = np.load(out / "checkpoint.npz")
    hist = np.load(out / "boundaries.npz")
    # The checkpoint is the state the run reached: --resume goes on from there, not from earlier.
    assert int(cp["step"]) == s["steps"] == hist["step"][-1]
    assert np.array_equal(cp["points"], hist["points"][-1])
    assert not list(out.glob("*.png")) and not (out / "growth.gif").exists()


@pytest.mark.slow  # the default suite's CPU budget
def test_a_killed_run_keeps_its_boundary_history(tmp_path, monkeypatch):
    monkeypatch.setenv("NGSLIMB_FLUSH_SECONDS", "0.2")
    p, out = _start(tmp_path, "--quiet")
    time.sleep(0.4)  # two flushes past the first (NGSLIMB_FLUSH_SECONDS)
    p.kill()
    p.communicate(timeout=30)
    hist = np.load(out / "boundaries.npz")
    assert len(hist["step"]) > 5 and np.all(np.isfinite(hist["points"]))
    assert np.array_equal(hist["step"], np.arange(len(hist["step"])))


def test_quiet_run_prints_nothing(tmp_path, capfd):
    assert main(["run", "semicircle", "--set", "numerics.t_end=0.01", "--out", str(tmp_path), "--quiet"]) == 0
    out, err = capfd.readouterr()
    assert out == "" and err == ""


def test_a_reused_folder_holds_only_the_new_run(tmp_path, capsys):
    base = ["run", "semicircle", "--set", "shape.M=12", "--set", "output.vtk_every=1", "--set", "output.figures=[]",
            "--set", "output.animation=false", "--out", str(tmp_path)]
    assert main(base + ["--set", "numerics.t_end=0.05"]) == 0  # 10 steps: 11 snapshots
    (tmp_path / "notes.txt").write_text("mine")
    assert main(base + ["--set", "numerics.t_end=0.01"]) == 0  # 2 steps
    assert "held an earlier run" in capsys.readouterr().err
    assert sorted(p.name for p in (tmp_path / "vtk").iterdir()) == [f"step_{k:06d}.vtu" for k in range(3)]
    assert len(read_pvd(tmp_path / "solution.pvd")) == 3
    assert (tmp_path / "notes.txt").read_text() == "mine"  # nothing but the run's own files is touched
    assert json.loads((tmp_path / "summary.json").read_text())["steps"] == 2


def test_run_help_points_at_the_key_list(capsys):
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    assert "ngslimb keys" in capsys.readouterr().out


def test_the_readme_scene_and_outline_ship_and_run(tmp_path):
    examples = EXAMPLES
    sc = nl.Scene.from_toml(examples / "my_bud.toml")
    assert sc.shape["file"] == "outlines/bud.csv" and sc.warnings == []
    res = nl.run(sc, t_end=0.004)
    assert res.success, res.message
    readme = (examples.parent / "README.md").read_text()
    assert 'file = "outlines/bud.csv"' in readme and "examples/my_bud.toml" in readme


def _no_run(monkeypatch):
    """Make any run or sweep the CLI starts fail the test."""
    from ngslimb import cli

    def started(*a, **kw):
        raise AssertionError("a run started")

    for name in ("simulate", "sweep", "resume_sweep"):
        monkeypatch.setattr(cli, name, started)


@pytest.mark.parametrize("command", [["run", "semicircle"], ["sweep", "semicircle", "--grid", "shape.M=8,12"]])
@pytest.mark.parametrize("where", ["a file", "under a file"])
def test_an_output_folder_that_cannot_be_one_is_exit_2_before_anything_runs(tmp_path, capsys, monkeypatch, command,
                                                                             where):
    _no_run(monkeypatch)
    f = tmp_path / "notes.txt"
    f.write_text("mine")
    out = f if where == "a file" else f / "sub" / "run"
    assert main([*command, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and str(out) in err and "not a folder" in err, err
    assert "Traceback" not in err
    assert f.read_text() == "mine" and sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]


@pytest.mark.parametrize("command", ["run", "sweep"])
def test_resume_of_a_file_or_a_missing_folder_is_exit_2(tmp_path, capsys, monkeypatch, command):
    _no_run(monkeypatch)
    (tmp_path / "f").write_text("")
    for target, problem in ((tmp_path / "f", "not a folder"), (tmp_path / "none", "no such folder")):
        assert main([command, "--resume", str(target)]) == 2
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and str(target) in err and problem in err, err
    assert not (tmp_path / "none").exists()


def test_an_output_folder_that_cannot_be_written_is_exit_2(tmp_path, capsys, monkeypatch):
    # Root writes anywhere: the refusal of the file system is simulated where the folder is tried.
    import tempfile

    _no_run(monkeypatch)

    def refused(*a, **kw):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(tempfile, "TemporaryFile", refused)
    assert main(["run", "semicircle", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and str(tmp_path / "o") in err and "Permission denied" in err, err
    assert not list((tmp_path / "o").iterdir())


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() == 0, reason="root writes into any folder")
@pytest.mark.parametrize("command", [["run", "semicircle"], ["sweep", "semicircle", "--grid", "shape.M=8,12"]])
def test_a_read_only_folder_is_exit_2(tmp_path, capsys, monkeypatch, command):
    _no_run(monkeypatch)
    parent = tmp_path / "ro"
    parent.mkdir()
    parent.chmod(0o500)
    try:
        for out in (parent, parent / "sub"):
            assert main([*command, "--out", str(out)]) == 2
            err = capsys.readouterr().err.strip()
            assert err.count("\n") == 0 and str(out) in err and "cannot write" in err, err
        assert not list(parent.iterdir())
    finally:
        parent.chmod(0o700)


TIP_SETS = ("--set", "shape.M=16", "--set", "numerics.n_axis=8", "--set", "numerics.t_end=0.02",
            "--set", "numerics.preset=paper",
            "--set", "output.figures=[]", "--set", "output.animation=false", "--set", "output.vtk=false")


def _run_interrupted_after(k, args, monkeypatch):
    """``ngslimb run ARGS`` with a Ctrl-C once step k is done: the exit code."""
    from ngslimb import cli

    real = cli.simulate

    def callback(stepper):
        if stepper.nsteps == k:
            raise KeyboardInterrupt

    with monkeypatch.context() as mp:
        mp.setattr(cli, "simulate", lambda *a, **kw: real(*a, callback=callback, **kw))
        return main(["run", *args])


def test_ctrl_c_and_resume_of_a_formula_s_keep_area_expected(tmp_path, monkeypatch):
    # tip-growth: S is a formula, so ∫Ω S of the interrupted state needs its mesh.
    out = tmp_path / "tip"
    assert _run_interrupted_after(4, ["tip-growth", *TIP_SETS, "--out", str(out), "-q"], monkeypatch) == 130
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "stopped" and s["steps"] == 4
    assert s["area_expected"] is not None and s["area_balance_rel"] < 1e-3
    assert main(["run", "--resume", str(out), "-q"]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "finished" and s["steps"] == 10
    assert s["area_expected"] is not None and s["area_balance_rel"] < 1e-3
    d = read_diagnostics(out / "diagnostics.csv")
    np.testing.assert_array_equal(d["step"], np.arange(11))
    assert np.isfinite(d["area_expected"]).all()


def test_a_resumed_run_reports_its_own_steps_and_the_whole_run(tmp_path, monkeypatch, capsys):
    out = tmp_path / "tip"
    assert _run_interrupted_after(4, ["tip-growth", *TIP_SETS, "--out", str(out)], monkeypatch) == 130
    said = capsys.readouterr().out
    first = json.loads((out / "summary.json").read_text())
    # The message names the last step completed, the one summary.json counts and the checkpoint holds.
    assert first["message"].startswith("interrupted after step 4 ") and first["steps"] == 4
    assert "interrupted after step 4 " in said and "  4 steps, 4 solves, " in said
    assert main(["run", "--resume", str(out)]) == 0
    said = capsys.readouterr().out.splitlines()
    s = json.loads((out / "summary.json").read_text())
    assert s["steps"] == 10 and s["resumed_from_step"] == 4 and s["solves"] == 6
    w = s["whole_run"]
    assert w["steps"] == 10 and w["solves"] == 10
    assert w["wall_time_s"] == pytest.approx(first["wall_time_s"] + s["wall_time_s"], rel=1e-12)
    assert w["ms_per_step"] == pytest.approx((4 * first["ms_per_step"] + 6 * s["ms_per_step"]) / 10, rel=1e-12)
    assert said[-2] == f"  this run: steps 5-10 (6 steps), 6 solves, {s['ms_per_step']:.2f} ms/step, " \
                       f"{s['wall_time_s']:.2f} s"
    assert said[-1].startswith(f"  in all: 10 steps, 10 solves, {w['ms_per_step']:.2f} ms/step, ")
    # The checkpoint's row is the resumed run's: the step taken from it and its mesh.
    d = read_diagnostics(out / "diagnostics.csv")
    assert d["dt"][4] == 0.002 and d["vertices"][4] > 0 and d["dt"][-1] == 0.0


@pytest.mark.parametrize("columns", [60, 100])
def test_keys_fit_the_terminal(columns, capsys, monkeypatch):
    from ngslimb.scene.keys import key_table

    monkeypatch.setenv("COLUMNS", str(columns))
    assert main(["keys"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert max(map(len, lines)) <= columns
    # Each key and its default on a line, then its meaning, indented, in as many lines as it takes.
    entries, key = {}, None
    for line in lines:
        if line.startswith("    "):
            entries[key][1].append(line[4:])
        elif line:
            key, _, default = line.partition(" ")
            entries[key] = (default.strip(), [])
    rows = key_table()
    assert list(entries) == [k for k, _, _ in rows]
    for k, default, meaning in rows:
        assert entries[k][0] == default and " ".join(entries[k][1]) == meaning, k


def test_keys_into_a_pipe_that_closes_early():
    # As ngslimb keys | head: the reader is gone before the listing is written.
    p = subprocess.Popen(NGSLIMB + ["keys"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    p.stdout.close()
    err = p.stderr.read()
    assert p.wait(timeout=60) == 0 and err == "", err


def _slanted_outline(tmp_path):
    """A scene file whose traced outline meets the axis at 77° (64 points meet it square): a warning."""
    (tmp_path / "bud.toml").write_text(f'[shape]\nkind = "points"\nfile = "{EXAMPLES / "outlines" / "bud.csv"}"\n'
                                       'M = 48\nresample = true\n[numerics]\ndt = 0.002\nt_end = 0.002\n'
                                       '[output]\nfigures = []\nanimation = false\nvtk = false\n')
    return str(tmp_path / "bud.toml")


def test_quiet_silences_progress_not_warnings(tmp_path, capfd):
    assert main(["run", _slanted_outline(tmp_path), "--out", str(tmp_path / "o"), "--quiet"]) == 0
    out, err = capfd.readouterr()
    assert out == ""
    assert err.startswith("ngslimb: warning: ") and "77°" in err and err.count("\n") == 1, err


def test_quiet_says_why_a_run_failed(tmp_path, capfd):
    from conftest import FAILING_SETS

    assert main(["run", "three-bumps", *FAILING_SETS, "--set", "output.vtk=false", "--set", "output.figures=[]",
                 "--set", "output.animation=false", "--out", str(tmp_path), "--quiet"]) == 1
    out, err = capfd.readouterr()
    assert out == "" and err.startswith("ngslimb: failed: step 3") and err.count("\n") == 1, err


def test_a_quiet_sweep_shows_warnings_and_refused_points(tmp_path, capfd):
    assert main(["sweep", _slanted_outline(tmp_path), "--grid", "numerics.dt=0.002,-1", "--workers", "0",
                 "--out", str(tmp_path / "s"), "--quiet"]) == 1
    out, err = capfd.readouterr()
    lines = err.splitlines()
    assert out == "" and len(lines) == 2, err
    assert lines[0].startswith("ngslimb: warning: ") and " refused: " in lines[1] and "numerics.dt" in lines[1]


def test_an_aligned_outline_is_noted_on_stderr_and_not_under_quiet(tmp_path, capsys):
    th = np.linspace(-np.pi / 2, np.pi / 2, 25)
    P = np.c_[np.cos(th) + 0.01, np.sin(th)]  # both ends 0.01 off the axis
    np.savetxt(tmp_path / "bud.csv", P, delimiter=",")
    (tmp_path / "bud.toml").write_text("[shape]\nkind = 'points'\nfile = 'bud.csv'\nalign = true\n"
                                       "[numerics]\npreset = 'paper'\nt_end = 0.005\nn_axis = 8\n"
                                       "[output]\nfigures = []\nanimation = false\nvtk = false\n")
    args = ["run", str(tmp_path / "bud.toml"), "--out", str(tmp_path / "o")]
    assert main(args) == 0
    err = capsys.readouterr().err
    assert "ngslimb: note: scene bud: shape.file bud.csv: aligned to the axis (shape.align): turned by 0°" in err
    assert "the first point moved 0.01, the last 0.01" in err
    assert main([*args, "-q"]) == 0 and "note:" not in capsys.readouterr().err


def _stages(tmp_path):
    """The stages made by the tool (S = 2 per model time of 12 h, a 100 µm bud), traced densely, in µm and h."""
    from ngslimb.verify.distance import curve_samples

    sc = nl.Scene("bud", shape={"kind": "half-ellipse", "M": 12, "a": 1.3, "b": 1.0}, physics={"S": 2.0},
                  numerics={"preset": "paper", "dt": 0.01, "t_end": 0.1, "n_axis": 6}, output={"times": [0.05, 0.1]})
    res = nl.simulate(sc)
    rng = np.random.default_rng(3)  # tracing noise of 0.2 µm
    traced = {t: curve_samples(res.boundary_at_time(t), 300) for t in (0.05, 0.1)}
    lines = ["t,x,y"] + [f"{12 * t!r},{float(100 * x)!r},{float(100 * y)!r}" for t, Q in traced.items()
                         for x, y in Q + rng.normal(0, 2e-3, Q.shape)]
    (tmp_path / "stages.csv").write_text("\n".join(lines) + "\n")
    return ("[shape]\nkind = 'half-ellipse'\nM = 12\na = 1.3\nb = 1.0\n[physics]\nS = '{a}'\n"
            "[numerics]\npreset = 'paper'\ndt = 0.01\nt_end = 0.1\nn_axis = 6\n")


@pytest.mark.slow  # the fit's path through the CLI is the next test's; this one adds --length, --time, --observed
def test_fit_recovers_a_growth_rate_from_a_staged_table_in_micrometres_and_hours(tmp_path, capsys):
    (tmp_path / "bud.toml").write_text(_stages(tmp_path))
    code = main(["fit", str(tmp_path / "bud.toml"), "--observed", str(tmp_path / "stages.csv"), "--length", "100",
                 "--time", "12", "--unknown", "a=1.5,0.5,4", "--out", str(tmp_path / "fit")])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "fitting a of" in out and "outlines at t = 0.05, 0.1" in out
    fitted = json.loads((tmp_path / "fit" / "fit.json").read_text())
    assert abs(fitted["values"][0] - 2.0) <= 3 * fitted["stderr"][0]
    assert f"a = {fitted['values'][0]:.6g} ±" in out and (tmp_path / "fit" / "fitted.toml").is_file()


def test_fit_takes_the_scenes_observed_outlines_and_units_and_the_fitted_scene_compares_itself(tmp_path, capsys):
    """[units] and output.observed in the scene file: no --observed, --length or --time; S comes out per hour;
    fitted.toml runs and compares itself with the observations (summary.json's observed, observed.png)."""
    units = "[units]\nlength = 100.0\nlength_unit = 'µm'\ntime = 12.0\ntime_unit = 'h'\n"
    (tmp_path / "bud.toml").write_text(_stages(tmp_path).replace("[numerics]", "[output]\nobserved = 'stages.csv'\n"
                                                                 + units + "[numerics]"))
    assert main(["fit", str(tmp_path / "bud.toml"), "--unknown", "a=1.5,0.5,4,rate", "--out",
                 str(tmp_path / "fit")]) == 0
    out = capsys.readouterr().out
    fitted = json.loads((tmp_path / "fit" / "fit.json").read_text())
    (phys,) = fitted["physical"]
    assert phys["unit"] == "1/h" and phys["value"] == pytest.approx(fitted["values"][0] / 12)
    assert f"({phys['value']:.4g} ± {phys['stderr']:.2g} 1/h)" in out
    assert "  t = 1.2 h: mean distance " in out and " µm at s = " in out
    assert abs(fitted["values"][0] - 2.0) <= 3 * fitted["stderr"][0]
    assert main(["run", str(tmp_path / "fit" / "fitted.toml"), "--out", str(tmp_path / "again"),
                 "--set", "output.vtk=false", "--set", "output.animation=false",
                 "--set", 'output.figures=["observed"]']) == 0
    out = capsys.readouterr().out
    seen = json.loads((tmp_path / "again" / "summary.json").read_text())["observed"]
    assert [r["t_phys"] for r in seen["per_time"]] == [pytest.approx(0.6), pytest.approx(1.2)]
    assert all(r["mean_phys"] < 0.5 for r in seen["per_time"]) and not seen["not_reached"]  # µm, noise 0.2 µm
    assert "observed at t = 1.2 h: the run is" in out and (tmp_path / "again" / "observed.png").is_file()


def test_fit_refuses_a_bad_unknown_in_one_line(tmp_path, capsys):
    assert main(["fit", "x.toml", "--observed", "o.csv", "--unknown", "a=1,2"]) == 2
    assert "--unknown expects NAME=START,LO,HI (or NAME=START), got 'a=1,2'" in capsys.readouterr().err


def test_fit_without_observations_is_refused_in_one_line(tmp_path, capsys):
    (tmp_path / "bud.toml").write_text("[shape]\nkind = 'semicircle'\n[physics]\nS = '{a}'\n")
    assert main(["fit", str(tmp_path / "bud.toml"), "--unknown", "a=1,0.5,4"]) == 2
    err = capsys.readouterr().err
    assert f"fit: no --observed, and {tmp_path / 'bud.toml'} sets no output.observed" in err and err.count("\n") == 1
