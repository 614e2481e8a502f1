"""Stability limits (examples/stability.py, SPEC §4.3): the Euler limit scales like μh/γ,
semi-implicit surface tension lifts it, and an adaptive pair finds it by itself.

The measures, the criterion and the search of ngslimb.studies.stability without a solve:
test_stability_measures.py."""

import math

import numpy as np
import pytest
from conftest import load_example

from ngslimb.studies import stability as measure
from ngslimb.studies.stability import SEMI
from ngslimb.verify.convergence import fitted_order

# Measured by the full run of examples/stability.py (graded mesh, maxh = 0.25): the
# explicit Euler limit on the perturbed semicircle at M = 128, γ = 1 (bracket
# 0.0384–0.0418 in the full run; the geometric mean).
EULER_LIMIT_128 = 0.040


@pytest.fixture(scope="module")
def stability():
    return load_example("stability")


@pytest.fixture(scope="module")
def quick(stability, tmp_path_factory):
    out = tmp_path_factory.mktemp("stability")
    return stability.main(["--quick", "--out", str(out)]), out


@pytest.mark.slow  # the study's quick mode is still ~40 bisection trials (7 s): opt-in
def test_quick_euler_limit_scales_like_h(quick, stability):
    res, out = quick
    eu = {c["M"]: c for c in res["rows_M"] if c["integrator"] == "euler"}
    Ms = sorted(eu)
    assert Ms == [16, 32, 64]
    for M, c in eu.items():  # a closed bracket, resolved to ≈ 9 % (≈ 18 % at the largest M: one bisection)
        assert c["dt_stable"] is not None and c["dt_unstable"] is not None
        assert c["dt_unstable"] / c["dt_stable"] < (1.2 if M < max(Ms) else 1.19), c
    # Finer h, smaller step: even the brackets do not overlap.
    for coarse, fine in zip(Ms[:-1], Ms[1:], strict=True):
        assert eu[fine]["dt_unstable"] <= eu[coarse]["dt_stable"], eu
    p = fitted_order([eu[M]["h"] for M in Ms], [eu[M]["dt_max"] for M in Ms])
    # Law (SPEC §4.3): p = 1; measured 1.00 (the full run: 0.93 on M = 32…256). Each
    # level's estimate is within its bracket (±4.5 %, ±9 % at M = 64): ±0.07 in p.
    brackets = [(M, eu[M]["dt_stable"], eu[M]["dt_unstable"]) for M in Ms]
    assert abs(p - 1) <= 0.2, f"Euler limit ∝ h^{p:.2f}: {brackets}"
    # Δt_max ≈ C μh/γ with C ≈ 1.5 (measured 1.46 at M = 16…64, 1.47 at M = 32, 64)
    C = eu[64]["dt_max"] / eu[64]["h"]
    assert 1.2 < C < 1.8, C


@pytest.mark.slow  # the study's quick mode is still ~40 bisection trials (7 s): opt-in
def test_quick_semi_implicit_limit(quick, stability):
    res, out = quick
    eu = {c["M"]: c for c in res["rows_M"] if c["integrator"] == "euler"}
    semi = {c["M"]: c for c in res["rows_M"] if c["integrator"] == SEMI}
    assert set(semi) == set(eu) == {16, 32, 64}
    for M in sorted(semi):
        # Stable at the cap (100 × the explicit limit) here; the check fails if the
        # semi-implicit scheme is found unstable below 20 × the explicit limit.
        assert semi[M]["dt_stable"] is not None
        ratio = semi[M]["dt_stable"] / eu[M]["dt_stable"]
        assert ratio >= 20, f"M = {M}: semi-implicit limit only {ratio:.1f} × the explicit one"
        assert res["semi_ratio"][M][0] == pytest.approx(ratio)
    # The stable semi-implicit runs relax the wave and keep the area (S = 0).
    for r in res["runs"]:
        if r["integrator"] == SEMI and r["stable"]:
            assert r["wave_end"] < 0.01 * r["wave0"]
            assert abs(r["area_change"]) < 0.02, r


@pytest.mark.slow  # the study's quick mode is still ~40 bisection trials (7 s): opt-in
def test_quick_files(quick):
    res, out = quick
    for name in ("stability.csv", "stability_runs.csv", "stability.png"):
        assert (out / name).stat().st_size > 200, name
    lines = (out / "stability.csv").read_text().splitlines()
    assert lines[0].startswith("table,M,h,gamma,integrator,dt_stable")
    assert len(lines) == 1 + len(res["rows_M"]) + len(res["rows_gamma"])


@pytest.mark.slow  # the study's quick mode is still ~40 bisection trials (7 s): opt-in
def test_criterion_tells_stable_from_unstable(quick):
    """Runs of the quick search each side of the M = 32 Euler limit (bracket 0.141–0.154):
    the criterion flips between runs that all reach T, on the roughness alone."""
    res, _ = quick
    runs = [r for r in res["runs"] if r["M"] == 32 and r["integrator"] == "euler"]
    below = max((r for r in runs if r["stable"]), key=lambda r: r["dt"])
    above = [r for r in runs if not r["stable"] and r["status"] == "finished"]
    assert below["status"] == "finished" and below["rho_end"] < 0.1 * below["rho0"], below
    assert above and all(r["dt"] > below["dt"] for r in above), above
    # Measured: Δt = 0.167 ends at ρ = 3.7 ρ_0; Δt = 0.154, 1.09 × the stable 0.141, ends
    # below ρ_0 but growing over the last steps (the criterion's second condition).
    nearest = min(above, key=lambda r: r["dt"])
    assert nearest["dt"] / below["dt"] < 1.2 and nearest["rho_end"] > nearest["rho_before"], nearest
    assert any(r["rho_end"] > r["rho0"] for r in above), above


@pytest.mark.slow  # the study's quick mode is still ~40 bisection trials (7 s): opt-in
def test_adaptive_pair_stays_smooth_and_finds_the_euler_limit(quick, stability):
    """rk23 on the perturbed semicircle at M = 64 with the default tolerances, from a first
    try Δt = 1 (~14 × the explicit Euler limit) to T = 0.6 (~8 Euler limits).

    Measured: 9 steps, 2 rejected, 34 solves; steps 0.067–0.089 after the first, 0.95–1.26 ×
    the Euler limit of the quick run at the same M (its rk23 stability interval is 1.26 ×
    Euler's); the wave decays to 0.13 of its start; the roughness ends at 0.14 × its start.
    The paper-scale version at M = 128: test_adaptive_pair_at_M128_stays_smooth (slow).
    """
    res, _ = quick
    euler_limit = next(c["dt_max"] for c in res["rows_M"] if c["integrator"] == "euler" and c["M"] == 64)
    _smooth_at_the_limit(stability.adaptive_run(64, "rk23", T=0.6, dt_first=1.0), euler_limit)  # default tolerances


@pytest.mark.slow
def test_adaptive_pair_at_M128_stays_smooth(stability):
    """The adaptive integrator on a perturbed semicircle at M = 128 with default tolerances stays smooth.

    rk23 (cheaper per step than rk45) from a first try Δt = 1, ~27 × the explicit Euler
    limit, to T = 0.6 (~16 Euler limits). Measured: 12 steps, 2 rejected, 43 solves,
    steps 0.046–0.050 after the first, i.e. 1.15–1.25 × the Euler limit, at the edge of
    its own stability interval (2.51 / 2 = 1.26 × Euler's). The k = 8 wave decays
    (max |r − mean r| 0.020 → 0.003). The controller sits on the stability boundary,
    so a grid-scale saw-tooth survives at the tolerance level (~2e-4 in r): its max
    second difference ends at 0.9–1.05 × the initial smooth wave's 7.7e-4 in repeated
    runs (the RMS at ~0.45 ×), bounded and not growing, and 8 times smaller at
    rtol = 1e-5 for about the same cost (see the example's adaptive table).
    """
    _smooth_at_the_limit(stability.adaptive_run(128, "rk23", T=0.6, dt_first=1.0), EULER_LIMIT_128)


def _smooth_at_the_limit(a, euler_limit, T=0.6):
    """An adaptive run of the wave to T: finished, the wave decayed, smooth, its steps at the Euler limit."""
    assert a["status"] == "finished", a["message"]
    assert a["wave_decay"] < 0.3, a["wave_decay"]
    # Smooth: the RMS grid-scale roughness is below its start, the worst point stays
    # within the start's order (the unstable fixed-step runs reach ρ > 10 ρ_0 before they fail).
    assert a["rho_rms_end"] < a["rho_rms0"], (a["rho_rms_end"], a["rho_rms0"])
    assert a["rho_end"] < a["rho0"], (a["rho_end"], a["rho0"])
    assert a["rho_max"] < 4 * a["rho0"], (a["rho_max"], a["rho0"])
    # It found the limit itself: the steps after the first (which comes down from
    # Δt = 1) and before the landing step lie within a factor 2 of the Euler limit.
    inner = a["steps"][1:-1]
    assert len(inner) >= 5
    ratio = inner / euler_limit
    assert np.all((ratio > 0.5) & (ratio < 2.0)), ratio
    assert a["nsolves"] < 3 * math.ceil(T / (0.5 * euler_limit)), a["nsolves"]


def test_example_uses_the_package_measurement(stability):
    # One copy of the criterion and the search: the example's names are ngslimb.studies.stability's,
    # and its driver runs ngslimb.studies.stability's search and trial (it has none of its own).
    import inspect

    for name in ("roughness", "roughness_rms", "wave", "make_scene", "SEMI", "N_STEPS"):
        assert getattr(stability, name) is getattr(measure, name), name
    assert not hasattr(stability, "trial") and not hasattr(stability, "search")
    source = inspect.getsource(stability.stability_cells)
    assert "from ngslimb.studies.stability import search_steps, trial_job" in source
