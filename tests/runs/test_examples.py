"""Every example runs in its quick mode and pins one number."""


import numpy as np
import pytest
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
    # Examples with their own test module (test_curves, test_<name>), or a test here (fit_growth).
    tested = {"semicircle", "three_bumps", "curvature_order", "random_outlines", "convergence_space", "stability",
              "convergence_time", "work_precision", "pressure_elements", "fit_growth"}
    assert {p.stem for p in EXAMPLES.glob("*.py")} <= tested


@pytest.mark.slow  # about 15 s
def test_fit_growth_example_fits_the_tip_law_far_better_than_uniform_growth(tmp_path):
    out = load_example("fit_growth").main(["--quick", "--out", str(tmp_path)])
    fit = out["fit"]
    assert fit.success and not fit.undetermined
    # The tip law (a, b, g) = (0.5, 3, 1) from a start at (1, 1, 0.5): a and b within 5 %.
    assert abs(fit.values[0] - 0.5) < 0.025 and abs(fit.values[1] - 3.0) < 0.15
    assert all(p["mean"] < 0.2 * out["uniform"][p["t"]].mean for p in fit.per_time)
    assert (tmp_path / "observed.png").is_file() and (tmp_path / "fitted.toml").is_file()
