"""Random outlines: every run ends as finished or failed with a reason, never a bug."""


import numpy as np
import pytest

pytest.importorskip("ngsolve")

from conftest import load_example


def _load():
    return load_example("random_outlines")


def test_outlines_are_valid_and_smooth():
    mod = _load()
    from ngslimb import Boundary

    for seed in range(10):
        P = mod.random_outline(seed, M=48, R0=1.0)
        Boundary(P)  # valid
        d = np.diff(P, axis=0)
        turn = np.abs(np.angle((d[1:, 0] + 1j * d[1:, 1]) / (d[:-1, 0] + 1j * d[:-1, 1])))
        assert np.degrees(turn).max() < 45  # smooth at the resolution of the points
    assert not np.allclose(mod.random_outline(1), mod.random_outline(2))


def test_quick_runs_have_no_bug_outcomes(tmp_path):
    out = _load().main(["--quick", "--out", str(tmp_path)])
    assert len(out["rows"]) == 3
    assert not any("bug" in k for k in out["counts"]), out["counts"]
    assert (tmp_path / "random_outlines.csv").exists()
