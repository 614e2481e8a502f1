"""What a new user hits at the command line: exit codes, Ctrl-C, a killed run, --quiet, a reused folder,
templates and the key list."""

import json
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("ngsolve")

import ngslimb as nl
from ngslimb.cli import main
from ngslimb.curve.shapes import SHAPES
from ngslimb.output.vtk import read_pvd
from ngslimb.scene.keys import MEANING, SHAPE_MEANING, commented_toml
from ngslimb.scene.schema import SECTIONS, shape_schema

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


@pytest.mark.slow  # two processes that each build 8200 spaces (2 s); the CLI's side: test_quiet_run_prints_nothing
def test_quiet_silences_ngsolves_timer_message_at_its_source():
    code = ("import ngsolve as ng, sys\n"
            "from ngslimb.fem.threads import quiet_profiler\n"
            "if sys.argv[1] == 'quiet': quiet_profiler()\n"
            "mesh = ng.Mesh(ng.unit_square.GenerateMesh(maxh=0.5))\n"
            "for _ in range(8200): ng.H1(mesh, order=1)\n")
    loud = subprocess.run([sys.executable, "-c", code, "loud"], capture_output=True, text=True, check=True)
    quiet = subprocess.run([sys.executable, "-c", code, "quiet"], capture_output=True, text=True, check=True)
    assert "no more timer available" in loud.stderr + loud.stdout
    assert quiet.stderr + quiet.stdout == ""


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


@pytest.mark.parametrize("name", sorted(nl.scenes.BUILTIN))
def test_scenes_prints_a_commented_template_with_every_key(name, capsys):
    assert main(["scenes", name]) == 0
    text = capsys.readouterr().out
    scene = nl.scenes.load(name)
    again = nl.Scene(**tomllib.loads(text))
    assert again.to_dict() == scene.to_dict()
    assigned = [line for line in text.splitlines() if "=" in line and not line.startswith("#")]
    assert all("  # " in line for line in assigned)  # every key says what it is
    d = scene.to_dict()
    tables = [sec for sec in d.values() if isinstance(sec, dict)] + list(d.get("fields", {}).values())
    # [fields] holds one table per field: its keys are lines, the section itself is none.
    assert len(assigned) == 1 + sum(len(sec) for sec in tables) - len(d.get("fields", {}))
    assert text.startswith(f"# {name}: ")
    assert commented_toml(scene) == text


def test_every_key_has_a_meaning_and_keys_lists_it(capsys):
    for section, schema in SECTIONS.items():
        assert {f"{section}.{k}" for k in schema} <= set(MEANING)
    for kind in SHAPES:
        assert set(shape_schema(kind)) <= set(SHAPE_MEANING)
    assert main(["keys"]) == 0
    listed = {line.split()[0] for line in capsys.readouterr().out.splitlines()}
    assert set(MEANING) <= listed and "shape.file" in listed and "shape.R0" in listed


def test_run_help_points_at_the_key_list(capsys):
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    assert "ngslimb keys" in capsys.readouterr().out


def test_the_readme_scene_and_outline_ship_and_run(tmp_path):
    examples = Path(__file__).resolve().parent.parent / "examples"
    sc = nl.Scene.from_toml(examples / "my_bud.toml")
    assert sc.shape["file"] == "outlines/bud.csv" and sc.warnings == []
    res = nl.run(sc, t_end=0.004)
    assert res.success, res.message
    readme = (examples.parent / "README.md").read_text()
    assert 'file = "outlines/bud.csv"' in readme and "examples/my_bud.toml" in readme
