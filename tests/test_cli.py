"""The command-line contract: ngslimb run, --set, summary.json, boundaries.npz."""

import json
import subprocess
import sys

import numpy as np
import pytest

from ngslimb.cli import main


def _run(tmp_path, *args):
    return main(["run", *args, "--out", str(tmp_path), "--quiet"])


def test_run_writes_summary_and_boundaries(tmp_path):
    code = _run(tmp_path, "semicircle", "--set", "shape.M=16", "--set", "numerics.t_end=0.05")
    assert code == 0
    s = json.loads((tmp_path / "summary.json").read_text())
    for key in ("scene", "status", "message", "t_end", "steps", "solves", "wall_time_s", "ms_per_step",
                "endpoints", "area", "area_expected", "mesh", "radius_exact", "max_radial_error"):
        assert key in s, key
    assert s["status"] == "finished" and s["steps"] == 10 and s["solves"] == 10
    assert s["t_end"] == pytest.approx(0.05)
    assert set(s["mesh"]) == {"initial", "final"} and s["mesh"]["initial"]["vertices"] > 0
    R = 1.0 * (1 + 2.0 * 0.005 / 2) ** 10
    assert np.abs(np.array(s["endpoints"]) - [[0, -R], [0, R]]).max() < 1e-12
    assert s["radius_exact"] == pytest.approx(np.exp(0.05))
    with np.load(tmp_path / "boundaries.npz") as f:
        assert f["t"].shape == (11,) and f["points"].shape == (11, 17, 2)
        assert np.allclose(np.linalg.norm(f["points"][-1], axis=1), R)


def test_failed_run_still_writes_both_files(tmp_path):
    code = _run(tmp_path, "three-bumps", "--set", "numerics.dt=0.05", "--set", "numerics.t_end=0.5")
    assert code == 1
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["status"] == "failed" and "step 3" in s["message"] and "intersects itself" in s["message"]
    with np.load(tmp_path / "boundaries.npz") as f:
        assert f["points"].shape[0] == 3 and np.all(np.isfinite(f["points"]))


@pytest.mark.parametrize(
    "setting, words",
    [
        ("numerics.dt=0", "numerics.dt"),
        ("numerics.dt=abc", "numerics.dt"),
        ("physics.mu=-1", "physics.mu"),
        ("physics.gamma=0", "physics.gamma"),
        ("numerics.nope=1", "numerics.nope"),
        ("shape.R1=2", "shape.R1"),
        ("dt=1", "unknown key"),
        ("numerics.dt", "SECTION.KEY=VALUE"),
    ],
)
def test_bad_values_are_one_line_errors_with_exit_code_2(tmp_path, capsys, setting, words):
    assert _run(tmp_path, "semicircle", "--set", setting) == 2
    err = capsys.readouterr().err.strip()
    assert words in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "summary.json").exists()


def test_unknown_scene(tmp_path, capsys):
    assert _run(tmp_path, "no-such-scene") == 2
    assert "no-such-scene" in capsys.readouterr().err


def test_console_script_entry_point(tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", "ngslimb", "run", "semicircle", "--set", "shape.M=8", "--set", "numerics.t_end=0.01",
         "--out", str(tmp_path)], capture_output=True, text=True, timeout=120,
    )
    assert out.returncode == 0, out.stderr
    assert "finished" in out.stdout and (tmp_path / "summary.json").exists()
