"""examples/work_precision.py in quick mode: the chart, the tables and the Pareto front."""

import numpy as np
import pytest
from conftest import load_example

from ngslimb.verify.convergence import pareto_front
from ngslimb.verify.distance import hausdorff

CASES = ("semicircle", "three-bumps", "keyhole")

# The example's quick run (4 s) is slow for the default suite's minute; its pieces (Hausdorff
# distance, Pareto front) are tested in milliseconds in test_convergence.py.
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def wp():
    return load_example("work_precision")


@pytest.fixture(scope="module")
def run(wp, tmp_path_factory):
    out = tmp_path_factory.mktemp("work_precision")
    return wp.main(["--quick", "--out", str(out)]), out


def _dominates(a, b):
    return (a["wall_s"] <= b["wall_s"] and a["error"] <= b["error"]
            and (a["wall_s"] < b["wall_s"] or a["error"] < b["error"]))


def test_files_written(run):
    res, out = run
    assert (out / "work_precision.png").stat().st_size > 1000
    lines = (out / "work_precision.csv").read_text().splitlines()
    assert lines[0].startswith("case,setting,paper,pareto")
    assert len(lines) == 1 + sum(len(res[c]) for c in CASES)
    front = (out / "work_precision_pareto.csv").read_text().splitlines()
    assert len(front) == 1 + sum(len(res["fronts"][c]) for c in CASES)


@pytest.mark.parametrize("case", CASES)
def test_front_is_non_empty_and_non_dominated(run, case):
    res, _ = run
    finished = [r for r in res[case] if r["status"] == "finished" and np.isfinite(r["error"])]
    # The front is of the hand-tuned runs; the numerics.tol runs are a series of their own, which must
    # meet their tolerance (they may be off the front on either side of it).
    rows = [r for r in finished if not np.isfinite(r["tol"])]
    tol_runs = [r for r in finished if np.isfinite(r["tol"])]
    # Met as far as the reference can tell: its own uncertainty (the quick three-bumps reference, M = 96 at
    # T = 0.001: 7.4e-4) bounds what the measured error can resolve; the semicircle's is exact.
    unc = {"semicircle": 0.0, "three-bumps": res["reference"]["uncertainty"],
           "keyhole": res["keyhole_reference"]["uncertainty"]}[case]
    assert tol_runs and all(r["error"] <= r["tol"] + unc for r in tol_runs), \
        [(r["tol"], r["error"], unc) for r in tol_runs]
    front = res["fronts"][case]
    assert front
    for f in front:
        assert f["pareto"]
        beaten = [r["setting"] for r in rows if _dominates(r, f)]
        assert not beaten, f"{f['setting']} is dominated by {beaten}"
    # ...and complete: every run off the front is beaten by one on it.
    for r in rows:
        if not r["pareto"]:
            assert any(_dominates(f, r) for f in front), r["setting"]
    walls = [f["wall_s"] for f in front]
    errs = [f["error"] for f in front]
    assert walls == sorted(walls) and errs == sorted(errs, reverse=True)


def test_paper_setting_is_marked_and_exact(run, wp):
    res, _ = run
    paper = [r for r in res["semicircle"] if r["paper"]]
    assert len(paper) == 1 and paper[0]["integrator"] == "euler" and paper[0]["dt"] == 5e-3
    # MINI + Euler on the semicircle: R0 (1 + SΔt/2)^N exactly, so its error is known (SPEC §4.3).
    T = wp.SEMI_T_QUICK
    N = round(T / 5e-3)
    assert paper[0]["nsteps"] == N
    assert paper[0]["error"] == pytest.approx(np.exp(T) - 1.005**N, abs=1e-12)
    assert sum(r["paper"] for r in res["three-bumps"]) == 1


def test_targets_reported(run):
    res, _ = run
    best = res["targets"]["semicircle"]["best"]
    assert best is not None and best["error"] <= 1e-8
    assert 0 < res["reference"]["uncertainty"] < 1e-2


def test_example_uses_the_package_helpers(wp):
    # The distance and the front are tested in test_convergence.py; the example must use those.
    assert wp.hausdorff is hausdorff and wp.pareto_front is pareto_front


def test_tolerance_runs_are_their_own_series(run):
    res, out = run
    for case in CASES:
        table = res["tol"][case]
        assert table and all(np.isfinite(t["error"]) and np.isfinite(t["estimate"]) for t in table)
        rows = [r for r in res[case] if np.isfinite(r["tol"])]
        assert rows and not any(r["pareto"] for r in rows)  # not on the hand-tuned front


def test_the_default_run_is_a_series_of_its_own(run):
    res, out = run
    for case in ("semicircle", "three-bumps"):
        rows = [r for r in res[case] if r["default"]]
        assert len(rows) == 1 and rows[0]["status"] == "finished" and not rows[0]["pareto"], case
        # tol_rel = 1e-3 of the bud's size: both buds are 2 high at t = 0.
        assert rows[0]["tol"] == pytest.approx(2e-3) and np.isfinite(rows[0]["estimate"])
        assert [t for t in res["tol"][case] if t["default"]], case
