"""Discontinuous pressures (examples/pressure_elements.py, convergence_space.py): fitted orders on the manufactured
solution, as accurate as Taylor–Hood, and the example itself."""

import pytest

ng = pytest.importorskip("ngsolve")
from conftest import load_example

from ngslimb.verify.convergence import fitted_order

# -- fitted orders on the manufactured solution (examples/convergence_space.py) ---------------------
cs = load_example("convergence_space")


LEVELS = (8, 16, 32)
# Fitted orders are checked on both sides: |p - expected| <= ORDER_TOL.
ORDER_TOL = 0.2


# (case, error) -> expected order, measured on M = 8, 16, 32 in the comment (full run, M = 16…128,
# in examples/convergence_space.py).
EXPECTED = {
    # The polygon caps P2 velocities at second order in L2, as for Taylor–Hood (1.98, 2.03).
    ("cr2-polygon-quintic-quad", "l2"): 2,
    ("sv2-polygon-quintic-quad", "l2"): 2,
    # Curved and fitted, P2 in L2: theory 3, measured 3.35 and 3.34 (Taylor–Hood P2 3.45 on these
    # levels, 3.31 on M = 16…128; CR 3.26, SV 3.29 there): above theory by the same pre-asymptotic
    # amount for all three P2 elements, so pinned.
    ("cr2-fitted-quintic-quad", "l2"): 3.35,
    ("sv2-fitted-quintic-quad", "l2"): 3.35,
    # Scott–Vogelius P3 fitted: fourth order at the nodes (3.84; 3.94 on M = 16…128).
    ("sv3-fitted-quintic-quad", "vn"): 4,
}


@pytest.fixture(scope="module")
def mms_rows():
    problem = cs.manufactured_problem()
    labels = {label for label, _ in EXPECTED} | {"th2-fitted-quintic-quad"}
    cases = [c for c in cs.CASES if c.label in labels]
    return {c.label: [cs.errors(problem, c, M, None) for M in LEVELS] for c in cases}


@pytest.mark.parametrize("label, key", sorted(EXPECTED))
def test_fitted_order_on_the_manufactured_solution(mms_rows, label, key):
    rows = mms_rows[label]
    errs = [r[f"err_{key}"] for r in rows]
    p = fitted_order([r["h"] for r in rows], errs)
    assert abs(p - EXPECTED[label, key]) <= ORDER_TOL, f"{label} {key}: order {p:.2f}, errors {errs}"


def test_discontinuous_pressures_are_as_accurate_as_taylor_hood(mms_rows):
    # Same velocity space up to the bubble: the L2 errors at M = 32 within a factor 1.5 of
    # Taylor–Hood P2's (measured: CR 0.68 ×, SV 0.55 ×).
    th = mms_rows["th2-fitted-quintic-quad"][-1]["err_l2"]
    for label in ("cr2-fitted-quintic-quad", "sv2-fitted-quintic-quad"):
        ratio = mms_rows[label][-1]["err_l2"] / th
        assert 0.2 < ratio < 1.5, (label, ratio)


@pytest.mark.slow
def test_pressure_elements_example(tmp_path):
    # The example's quick mode (the four elements on the polygon, ~20 s): the L2-pressure
    # elements balance mass per triangle, the continuous ones do not, and the files exist.
    out = load_example("pressure_elements").main(["--quick", "--out", str(tmp_path)])
    rows = {r["element"]: r for r in out["rows"]}
    for name in ("crouzeix-raviart", "scott-vogelius"):
        assert rows[name]["local_balance"] < 1e-12
    for name in ("mini", "taylor-hood"):
        assert rows[name]["local_balance"] > 1e-3
    assert max(r["bumps_rate_defect_flux"] for r in out["rows"]) < 1e-12
    # The semicircle is exact for every element: each run's end points are MINI's (Euler's growth).
    mini = rows["mini"]["semi_end_error"]
    assert all(abs(r["semi_end_error"] - mini) < 1e-12 for r in out["rows"]), [r["semi_end_error"] for r in out["rows"]]
    assert all(abs(r["slope"]) <= ORDER_TOL for r in out["infsup"])
    assert (tmp_path / "pressure_elements.csv").exists() and (tmp_path / "pressure_elements_infsup.csv").exists()
