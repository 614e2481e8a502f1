"""Every example runs in its quick mode and pins one number."""


import numpy as np
from conftest import EXAMPLES, load_example


def test_semicircle_example(tmp_path):
    res = load_example("semicircle").main(["--quick", "--out", str(tmp_path)])
    R = (1 + 2 * 0.005 / 2) ** 10
    assert np.abs(np.linalg.norm(res.boundaries[-1], axis=1) - R).max() < 1e-12
    for name in ("boundary", "mesh", "velocity"):
        assert (tmp_path / f"semicircle_{name}.png").stat().st_size > 1000


def test_three_bumps_example(tmp_path):
    res = load_example("three_bumps").main(["--quick", "--out", str(tmp_path)])
    assert res.success and res.nsteps == 10
    assert (tmp_path / "three_bumps_velocity.png").stat().st_size > 1000
    assert (tmp_path / "summary.json").exists()


def test_every_example_is_tested():
    # Examples with their own test module (test_curves, test_<name>).
    tested = {"semicircle", "three_bumps", "curvature_order", "random_outlines", "convergence_space", "stability",
              "convergence_time", "work_precision", "pressure_elements"}
    assert {p.stem for p in EXAMPLES.glob("*.py")} <= tested
