"""The command-line contract: ngslimb run, --set, summary.json, boundaries.npz."""

import json
import subprocess
import sys

import numpy as np
import pytest

from ngslimb.cli import main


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
