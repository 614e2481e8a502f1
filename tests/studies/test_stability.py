"""ngslimb.studies.stability without a solve: roughness measures on synthetic boundaries, the
stable/unstable criterion on synthetic histories, the search against a fake trial."""

import math

import numpy as np
import pytest

from ngslimb.curve.shapes import perturbed_semicircle, semicircle
from ngslimb.studies import stability
from ngslimb.studies.stability import (
    BRACKET,
    DEPTH,
    EPS,
    FLOOR,
    K_LAST,
    MODE,
    SEMI,
    is_stable,
    roughness,
    roughness_rms,
    search,
    wave,
)


def _radial(r):
    """Points r_i (cos θ_i, sin θ_i) at M + 1 equal angles θ_i ∈ [−π/2, π/2], shape (M + 1, 2)."""
    th = -np.pi / 2 + np.pi * np.arange(len(r)) / (len(r) - 1)
    return np.asarray(r)[:, None] * np.c_[np.cos(th), np.sin(th)]


def _sawtooth(M, a, R=1.0):
    return R * a * (-1.0) ** np.arange(M + 1)


# Measures
def test_circle_is_smooth():
    P = semicircle(64, R0=1.3).points
    assert roughness(P) < 1e-14 and roughness_rms(P) < 1e-14 and wave(P) < 1e-14


@pytest.mark.parametrize("a", [1e-5, 1e-4, 1e-3])
def test_grid_scale_sawtooth_is_measured_as_4aR(a):
    # r_i = R (1 + a (−1)^i): every second difference is ±4aR.
    M, R = 64, 1.3
    P = _radial(R + _sawtooth(M, a, R))
    assert roughness(P) == pytest.approx(4 * a * R, rel=1e-8)
    assert roughness_rms(P) == pytest.approx(4 * a * R, rel=1e-8)
    # M + 1 = 65 samples, one more +a than −a: the mean radius is R (1 + a / 65).
    assert wave(P) == pytest.approx(a * R * (1 + 1 / (M + 1)), rel=1e-8)


def test_smooth_wave_and_sawtooth_on_top():
    M, k = 64, MODE
    P = perturbed_semicircle(M, R0=1.0, amplitude=EPS, mode=k).points
    # r_i = 1 + ε cos(k φ_i): second differences ε · 2 (1 − cos(k h)) cos(k φ_i), h = π/M.
    smooth = EPS * 2 * (1 - np.cos(k * np.pi / M))
    assert roughness(P) == pytest.approx(smooth, rel=1e-10)
    assert roughness_rms(P) < smooth
    assert wave(P) == pytest.approx(EPS, rel=0.02)
    # A saw-tooth of a tenth of the smooth roughness is seen on top of it ...
    r = np.linalg.norm(P, axis=1)
    for a in (smooth / 40, smooth / 4, 2 * smooth):
        rough = roughness(_radial(r + _sawtooth(M, a)))
        assert abs(rough - (smooth + 4 * a)) < 0.05 * smooth
    # ... while the smooth wave itself barely changes it: ρ is a grid-scale measure.
    assert roughness(_radial(r + 0.1 * EPS * np.cos(k * np.pi * np.arange(M + 1) / M))) < 1.11 * smooth


# The criterion
@pytest.mark.parametrize("rho, finished, stable", [
    (np.geomspace(1.0, 0.1, 21), True, True),  # relaxing
    (np.geomspace(1.0, 0.1, 21), False, False),  # the run did not reach T
    (np.geomspace(1.0, 2.0, 21), True, False),  # growing
    (np.r_[1.0, np.full(19, 0.5), 1.01], True, False),  # ends above its start
    # Decays, then grows over the last steps while still below its start: the hidden saw-tooth.
    (np.r_[np.geomspace(1.0, 0.1, 15), np.geomspace(0.11, 0.3, 6)], True, False),
    # Growing over the last steps, but below FLOOR ρ_0: relaxed, wandering at round-off.
    (np.r_[np.geomspace(1.0, 1e-8, 15), np.geomspace(2e-8, 4e-8, 6)], True, True),
    # A run shorter than K_LAST steps: ρ_N is compared with ρ_0 only.
    (np.r_[1.0, 0.5, 0.6], True, True),
    (np.r_[1.0, 0.5, 1.1], True, False),
])
def test_criterion(rho, finished, stable):
    assert is_stable(list(rho), finished) is stable


def test_criterion_parameters():
    rho = np.r_[np.geomspace(1.0, 0.1, 15), np.geomspace(0.11, 0.3, 6)]
    assert not is_stable(rho)
    assert is_stable(rho, k_last=1) is False  # still growing over the last step
    assert is_stable(rho, floor=0.5)  # 0.3 is below floor ρ_0
    assert K_LAST == 5 and FLOOR == 1e-3  # the values examples/stability.py states


# The search, with a fake trial: stable exactly below a known threshold
class FakeTrial:
    def __init__(self, limit):
        self.limit, self.dts = limit, []

    def __call__(self, dt):
        self.dts.append(dt)
        return {"dt": dt, "stable": dt <= self.limit}


@pytest.mark.parametrize("guess", [0.003, 0.009, 0.01, 0.0101, 0.02, 0.03])
@pytest.mark.parametrize("depth", [0, 1, DEPTH])
def test_search_brackets_the_limit_within_the_factor(guess, depth):
    run = FakeTrial(0.01)
    res = search(run, guess, depth=depth)
    lo, hi = res["dt_stable"], res["dt_unstable"]
    assert lo <= run.limit < hi, res
    # Bracketing leaves a ratio of BRACKET; each bisection in log Δt takes its square root.
    assert hi / lo <= BRACKET ** (0.5**depth) * (1 + 1e-12), (lo, hi)
    assert not res["capped"]
    assert [r["dt"] for r in res["runs"]] == run.dts and len(set(run.dts)) == len(run.dts)
    assert run.dts[0] == guess
    # Steps of BRACKET from the guess to the limit, and the one across it.
    bracket_runs = math.floor(abs(math.log(guess / run.limit)) / math.log(BRACKET)) + 2
    assert len(run.dts) <= bracket_runs + depth


def test_search_gives_up_an_open_bracket():
    run = FakeTrial(1.0)
    res = search(run, 1e-3, max_bracket=8)  # 1.4^8 ≈ 15: not enough to get from 1e-3 to 1
    assert res["dt_unstable"] is None and res["dt_stable"] == pytest.approx(1e-3 * BRACKET**8)
    assert len(res["runs"]) == 9
    res = search(FakeTrial(1e-6), 1e-3)
    assert res["dt_stable"] is None and res["dt_unstable"] == pytest.approx(1e-3 / BRACKET**8)


def test_search_from_a_cap():
    # Stable at the cap: one run, a lower bound.
    run = FakeTrial(5.0)
    res = search(run, 0.1, cap=2.0)
    assert res == {"dt_stable": 2.0, "dt_unstable": None, "capped": True, "runs": res["runs"]}
    assert run.dts == [2.0]
    # Unstable at the cap: bracketed downwards from it, the guess unused.
    run = FakeTrial(0.3)
    res = search(run, 0.1, factor=2.0, cap=2.0, depth=2)
    assert run.dts[:4] == [2.0, 1.0, 0.5, 0.25]
    assert res["dt_stable"] <= 0.3 < res["dt_unstable"] and not res["capped"]
    assert res["dt_unstable"] / res["dt_stable"] <= 2.0**0.25 * (1 + 1e-12)


# -- the study's driver: many searches at once, the same brackets in any order -----------------------
class _OutOfOrder:
    """An engine that runs the queued trials in a shuffled order, as workers finishing at random would."""

    slots = 3

    def __init__(self, seed):
        self.rng = np.random.default_rng(seed)

    def run(self, fn, queue, on_row):
        while queue:
            k = int(self.rng.integers(len(queue)))
            queue.rotate(-k)
            job = queue.popleft()
            on_row(job, fn(job))

    def close(self):
        pass


def _fake_trial(job):
    # Stable below a limit of the law's form (no solve): C μh/γ × the scheme's ratio.
    a = job["args"]
    ratio = {"euler": 1.0, "heun": 1.01, "ssprk3": 1.27, "rk4": 1.44, SEMI: 150.0}[a["column"]]
    limit = 1.55 * math.pi / a["M"] / a["gamma"] * ratio * (1.04 if a["maxh"] == "auto" else 1.0)
    return {**a, "h": math.pi / a["M"], "integrator": a["column"], "stable": a["dt"] <= limit, "nsolves": 20,
            "status": "finished", "wall_s": 0.0, "message": ""}


def test_the_study_gets_the_same_brackets_whatever_order_its_trials_finish_in(monkeypatch):
    from conftest import load_example

    from ngslimb.studies.engines import SerialEngine

    st = load_example("stability")
    monkeypatch.setattr(stability, "trial_job", _fake_trial)

    def cells(engine):
        c, runs = st.stability_cells(st.MS, st.GAMMAS, st.COLUMNS, mesh_check=True, verbose=False, engine=engine)
        return [(x["table"], x["M"], x["gamma"], x["integrator"], x["dt_stable"], x["dt_unstable"],
                 [r["dt"] for r in x["runs"]]) for x in c], len(runs)

    ref, n = cells(SerialEngine())
    assert len(ref) == 4 * 5 + 3 * 5 + 1 and n > 100  # every cell, a few trials each
    assert all(lo is not None for _, _, _, _, lo, _, _ in ref)
    for seed in (1, 2, 3):
        assert cells(_OutOfOrder(seed)) == (ref, n)
