"""Shared test set-up: ``--runslow`` opts in to paper-scale runs (NGSolve's pattern), and the
runs that several test modules look at, each made once per session."""

import importlib
import importlib.util
import os
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

#: The checkout: examples, benchmarks and docs beside the tests.
ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"

os.environ.setdefault("MPLBACKEND", "Agg")


def pytest_addoption(parser):
    parser.addoption("--runslow", action="store_true", default=False, help="also run tests marked slow")


def pytest_collection_modifyitems(config, items):
    if config.getoption("--runslow") or os.environ.get("RUN_SLOW_TESTS"):
        return
    skip = pytest.mark.skip(reason="paper-scale run: use --runslow")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)


def load_example(name: str):
    """The module examples/<name>.py (examples are scripts, not a package)."""
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def run_cli(args, out):
    """``ngslimb run ARGS --out OUT --quiet`` through ``cli.main``: (exit code, the Result it ran).

    The Result is caught on its way out of ``ngslimb.simulate`` as the CLI calls it (the CLI
    returns only its exit code), so a test can look at the CLI's files and at the run behind them.
    """
    from ngslimb import cli

    results, real = [], cli.simulate

    def spy(*a, **kw):
        res = real(*a, **kw)
        results.append(res)
        return res

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(cli, "simulate", spy)
        code = cli.main(["run", *args, "--out", str(out), "--quiet"])
    assert len(results) <= 1
    return code, (results[0] if results else None)


#: dt far too large for the neck between the bumps: Γ1 crosses itself at step 3 (t = 0.1).
#: vtk_every = 3, so that the last state reached (step 2) is not on the VTU cadence.
#: The chord limit off, so that the run gets as far as Γ1 crossing itself (with it the run
#: stops at step 1: tests/test_guards.py::test_a_step_that_would_fold_gamma1_is_not_taken).
FAILING_SETS = ("--set", "numerics.dt=0.05", "--set", "numerics.t_end=0.5", "--set", "output.vtk_every=3",
                "--set", "numerics.max_chord_change=0")


@pytest.fixture(scope="session")
def failing_run(tmp_path_factory):
    """The three-bumps run that fails at step 3 ("intersects itself"), run once through the CLI.

    ``out``: its output folder; ``code``: the CLI's exit code; ``result``: the Result.
    test_cli looks at the exit code and the files, test_guards and test_simulate at the
    Result, test_output at the diagnostics, VTU series and figures.
    """
    out = tmp_path_factory.mktemp("failing-three-bumps")
    code, res = run_cli(["three-bumps", *FAILING_SETS], out)
    return SimpleNamespace(out=out, code=code, result=res)


#: A short semicircle run through the CLI: M = 16, 10 Euler steps of 0.005, and a growth
#: rate other than the built-in's, so that a changed value must reach scene.toml. No
#: figures (test_output checks those): the run is about summary.json, boundaries.npz,
#: scene.toml and resuming.
SEMICIRCLE_SETS = ("--set", "shape.M=16", "--set", "numerics.t_end=0.05", "--set", "physics.S=1.5",
                   "--set", "output.figures=[]", "--set", "output.animation=false")


@pytest.fixture(scope="session")
def semicircle_cli_run(tmp_path_factory):
    """``ngslimb run semicircle`` with SEMICIRCLE_SETS: ``out``, ``code``, ``result``."""
    out = tmp_path_factory.mktemp("semicircle-cli")
    code, res = run_cli(["semicircle", *SEMICIRCLE_SETS], out)
    return SimpleNamespace(out=out, code=code, result=res)


@pytest.fixture(scope="session")
def three_bumps_short():
    """The paper's non-convex bud with Δt = 1e-3 to t = 0.02 (20 steps, every step remeshed)."""
    from ngslimb import scenes, simulate

    return simulate(scenes.load("three-bumps").with_values({"numerics.dt": 1e-3, "numerics.t_end": 0.02}))


def relaxing_ellipse():
    """The half-ellipse a = 1, b = 1.6 relaxing under surface tension (S = 0), M = 16: mostly a spatial error."""
    import ngslimb as nl

    return nl.Scene(name="ellipse", shape={"kind": "half-ellipse", "M": 16, "a": 1.0, "b": 1.6},
                    physics={"mu": 1.0, "S": 0.0, "gamma": 1.0},
                    numerics={"preset": "paper", "dt": 0.004, "t_end": 0.2, "n_axis": 10})


def companions_semicircle(**values):
    """The semicircle at M = 12 to t = 0.12 with its companions' estimate."""
    import ngslimb as nl

    sc = nl.scenes.load("semicircle")
    return sc.with_values({"shape.M": 12, "numerics.n_axis": 8, "numerics.t_end": 0.12,
                           "numerics.estimate": "companions", **values})


def radial_error_of(res):
    """The largest distance of the last boundary from the exact radius e^t (S = 2, R0 = 1)."""
    return float(np.abs(np.hypot(*res.final_boundary.T) - np.exp(res.t[-1])).max())


def small_semicircle(**values):
    """The semicircle at M = 12, 8 axis edges, to t = 0.2."""
    import ngslimb as nl

    sc = nl.scenes.load("semicircle")
    return sc.with_values({"shape.M": 12, "numerics.n_axis": 8, "numerics.t_end": 0.2, **values})
