"""examples/convergence_space.py: fitted spatial orders per element × geometry × curvature.

One quick run (M = 16, 32, 64; half-ellipse reference at M = 128) is shared by the
tests, about 10 s. Thresholds are a little below the orders measured at these sizes
(in the comments) and above those of the next-lower scheme, so a lost order fails.
The exact curve and the manufactured solution themselves are tested in test_exact.py.
"""

import csv

import numpy as np
import pytest

from conftest import load_example
from ngslimb import exact

cs = load_example("convergence_space")


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("convergence_space")
    res = cs.main(["--quick", "--out", str(out)])
    res["out"] = out
    return res


def _order(study, problem, label, key="vn"):
    return study["orders"][problem, label][key]


def _table(study, problem, label, key="err_vn"):
    rs = [r for r in study["rows"] if r["problem"] == problem and r["case"] == label]
    return ", ".join(f"M={r['M']}: {r[key]:.2e}" for r in rs)


def _check(study, problem, label, lo=None, hi=None, key="vn"):
    p = _order(study, problem, label, key)
    msg = f"{problem} {label}: order {p:.2f} of {key} ({_table(study, problem, label, 'err_' + key)})"
    if lo is not None:
        assert p >= lo, msg
    if hi is not None:
        assert p <= hi, msg


# Measured at the quick sizes: half-ellipse v·ν / manufactured v·ν / manufactured L2.
def test_paper_mini_is_second_order(study):
    # 1.95 / 2.09 / 2.20; a first-order scheme would give ≈ 1.
    _check(study, "half-ellipse", "mini-polygon-spline-nodes", lo=1.75)
    _check(study, "manufactured", "mini-polygon-spline-nodes", lo=1.75)
    _check(study, "manufactured", "mini-polygon-spline-nodes", lo=1.9, key="l2")


@pytest.mark.parametrize("label", ["th3-fitted-quintic-quad", "th3-fitted-exact-quad"])
def test_fitted_taylor_hood_p3_is_fourth_order(study, label):
    # quintic 5.04 / 3.88 / 3.97, exact 4.29 / 3.88 / 3.97; the next-lower schemes
    # (TH3 conic, TH2 fitted) reach 3.08 / 2.96 / 3.40 at most.
    _check(study, "half-ellipse", label, lo=3.5)
    _check(study, "manufactured", label, lo=3.5)
    _check(study, "manufactured", label, lo=3.6, key="l2")


def test_what_caps_the_order(study):
    # Tangent-matched conics: the normal is O(h³) off (3.04 / 2.96).
    _check(study, "half-ellipse", "th3-conic-quintic-quad", hi=3.4)
    _check(study, "manufactured", "th3-conic-quintic-quad", hi=3.4)
    # The paper's spline: O(h²) curvature, O(h³) here (3.03 / 2.98).
    _check(study, "half-ellipse", "th3-fitted-spline-quad", hi=3.4)
    # κ at the nodes (P1 interpolant, O(h²)) on the ellipse (1.90); on the circle κ = 1 is exact.
    _check(study, "half-ellipse", "th3-fitted-quintic-nodes", hi=2.5)
    _check(study, "manufactured", "th3-fitted-quintic-nodes", lo=3.5)
    # The polygon caps Taylor–Hood P2 at second order in L2 (1.99).
    _check(study, "manufactured", "th2-polygon-quintic-quad", hi=2.3, key="l2")


def test_manufactured_errors_decrease(study):
    for case in cs.CASES:
        rs = [r for r in study["rows"] if r["problem"] == "manufactured" and r["case"] == case.label]
        assert [r["M"] for r in rs] == list(cs.MS_QUICK)
        for key in ("err_vn", "err_l2"):
            e = np.array([r[key] for r in rs])
            assert np.all(np.diff(e) < 0), f"{case.label}: {key} {e}"


def test_reference_is_converged(study):
    ref = study["reference"]
    assert ref["M"] == cs.M_REF_QUICK
    # Difference to the same scheme at M = 64: 5.8e-8 measured (so it equals that
    # case's own error at M = 64), 380 times below the smallest error at M = 16.
    assert ref["uncertainty"] < 2e-7, ref["uncertainty"]
    coarsest = [r["err_vn"] for r in study["rows"] if r["problem"] == "half-ellipse" and r["M"] == cs.MS_QUICK[0]]
    assert ref["uncertainty"] < 1e-2 * min(coarsest), (ref["uncertainty"], min(coarsest))


def test_solver_meets_the_manufactured_solution(study):
    # TH3 on the fitted mesh at M = 64 (8.0e-8 and 4.9e-8 measured).
    r = next(r for r in study["rows"] if r["problem"] == "manufactured" and r["case"] == "th3-fitted-exact-quad"
             and r["M"] == cs.MS_QUICK[-1])
    assert r["err_vn"] < 3e-7 and r["err_l2"] < 2e-7, r


def test_example_uses_the_package_solution():
    # One copy of the exact data: the example's names are ngslimb.exact's.
    assert cs.ExactEllipse is exact.ExactEllipse and cs.mms_velocity is exact.mms_velocity
    assert cs.mms_coefficients is exact.mms_coefficients


def test_csv_written(study):
    out = study["out"]
    with open(out / "convergence_space.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 2 * len(cs.CASES) * len(cs.MS_QUICK)
    for key in ("case", "element", "order", "geometry", "curvature", "kappa_at", "M", "dofs", "err_vn", "err_l2",
                "solve_seconds"):
        assert key in rows[0]
    assert {r["geometry"] for r in rows} == {"polygon", "conic", "fitted"}
    assert {r["curvature"] for r in rows} == {"spline", "quintic", "exact"}
    with open(out / "convergence_space_orders.csv") as f:
        orders = list(csv.DictReader(f))
    assert len(orders) == 2 * len(cs.CASES)
    paper = next(o for o in orders if o["problem"] == "half-ellipse" and o["case"] == "mini-polygon-spline-nodes")
    assert float(paper["order_vn"]) == pytest.approx(_order(study, "half-ellipse", "mini-polygon-spline-nodes"))
