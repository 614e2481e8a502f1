"""Boundary integrators against toy right-hand sides with exact solutions (numpy only).

Every test is driven by ``INTEGRATORS``, so a scheme added there is tested at once.
The toys are linear in the points, so Boundary.moved's pinning of the ends' x to 0
is consistent with them (the fields vanish in x at the ends).
"""

import numpy as np
import pytest

from ngslimb.curve.boundary import Boundary
from ngslimb.curve.shapes import semicircle
from ngslimb.errors import BoundaryError, ParameterError
from ngslimb.stepping.base import ForwardEuler
from ngslimb.stepping.extrapolation import Extrapolation
from ngslimb.stepping.integrator import INTEGRATORS, get_integrator, integrator_options
from ngslimb.stepping.runge_kutta import EmbeddedRungeKutta, ExplicitRungeKutta
from ngslimb.stepping.step_control import StepControl

FIXED = sorted(name for name, cls in INTEGRATORS.items() if not cls.adaptive)
ADAPTIVE = sorted(name for name, cls in INTEGRATORS.items() if cls.adaptive)
EMBEDDED = sorted(name for name, cls in INTEGRATORS.items() if issubclass(cls, EmbeddedRungeKutta))
# Schemes made of Euler steps alone: they take a linearly implicit Euler step too.
IMPLICIT = sorted(name for name, cls in INTEGRATORS.items() if cls.linearly_implicit)
EXTRAPOLATION = sorted(name for name, cls in INTEGRATORS.items() if issubclass(cls, Extrapolation))

B0 = semicircle(M=16)
P0 = B0.points


# -- toy problems ---------------------------------------------------------------------
def growth_rhs(t, b):
    """dA/dt = (1 + t) A / 2: radial growth at a rate that changes in time."""
    return (1 + t) * b.points / 2


def growth_exact(t):
    return P0 * np.exp((t + t * t / 2) / 2)


BREATH_A, BREATH_W = 3.0, 2 * np.pi


def breathing_rhs(t, b):
    """dA/dt = a cos(ωt) A: the bud swells and shrinks; the error estimate passes through zero."""
    return BREATH_A * np.cos(BREATH_W * t) * b.points


def breathing_exact(t):
    return P0 * np.exp(BREATH_A * np.sin(BREATH_W * t) / BREATH_W)


# Stiff-ish: fast relaxation (rate λ) towards a slowly growing half ellipse G(t) = (c0 + c1 t) ∘ A0.
LAM = 1000.0
C0, C1 = np.array([1.5, 1.2]), np.array([0.5, 0.3])


def relax_rhs(t, b):
    return -LAM * (b.points - (C0 + C1 * t) * P0)


class LinearlyImplicitRelaxation:
    """The relaxation as a linearly implicit Euler step of size dt: (1 + λ dt) k = −λ (A − G(t)).

    What a Stokes solve with semi-implicit surface tension is for the capillary
    relaxation: the right-hand side of a step depends on its size (``uses_dt``).
    """

    uses_dt = True

    def __init__(self, lam=LAM):
        self.lam = lam

    def __call__(self, t, b, dt):
        return -self.lam * (b.points - (C0 + C1 * t) * P0) / (1 + self.lam * dt)

    def exact(self, t):
        lam = self.lam
        return (C0 + C1 * t - C1 / lam) * P0 + (P0 - (C0 - C1 / lam) * P0) * np.exp(-lam * t)


def relax_exact(t):
    # Each coordinate: y' = −λ (y − (c0 + c1 t) u)
    #   ⇒  y = (c0 + c1 t − c1/λ) u + (y0 − (c0 − c1/λ) u) e^{−λt}.
    return (C0 + C1 * t - C1 / LAM) * P0 + (P0 - (C0 - C1 / LAM) * P0) * np.exp(-LAM * t)


def drive(stepper, T):
    """Step like the caller does: ``step(min(dt, T - t))`` until t reaches T."""
    while stepper.t < T:
        ok, msg = stepper.step(min(stepper.dt, T - stepper.t))
        assert ok, msg
    return stepper


# -- registry and tableaux -------------------------------------------------------------
@pytest.mark.parametrize("name", sorted(INTEGRATORS))
def test_registry_and_class_attributes(name):
    cls = get_integrator(name)
    assert cls is INTEGRATORS[name] and get_integrator(cls) is cls
    assert isinstance(cls.order, int) and cls.order >= 1
    assert isinstance(cls.adaptive, bool) and isinstance(cls.stages, int)
    if issubclass(cls, ExplicitRungeKutta):
        A, B, C = cls.A, cls.B, cls.C
        s = len(B)
        assert A.shape == (s, s) and np.allclose(np.triu(A), 0), "explicit: A strictly lower triangular"
        assert np.allclose(A.sum(axis=1), C) and np.isclose(B.sum(), 1.0)
        fsal = getattr(cls, "fsal", False)
        assert cls.stages == s - fsal
        if fsal:
            assert C[-1] == 1 and np.array_equal(A[-1], B)
    if issubclass(cls, Extrapolation):
        seq = cls.sequence
        assert len(seq) == cls.order and seq == tuple(range(1, cls.order + 1)), "harmonic sequence, one row per order"
        assert cls.stages == 1 + sum(n - 1 for n in seq), "the first solve is shared by all rows"
        assert cls.linearly_implicit
    if cls.adaptive:
        assert issubclass(cls, StepControl)
        assert cls.error_order == cls.order - 1
        if issubclass(cls, EmbeddedRungeKutta):
            assert np.isclose(cls.E.sum(), 0, atol=1e-15)
        assert (cls.rtol, cls.atol) == (1e-5, 1e-7)


def test_get_integrator_rejects_unknown_names():
    with pytest.raises(ParameterError, match="numerics.integrator"):
        get_integrator("leapfrog")


def test_integrator_options_only_for_adaptive_and_validated():
    assert integrator_options("euler", rtol=1e-3, atol=1e-5) == {}
    assert integrator_options("rk45") == {"rtol": 1e-5, "atol": 1e-7}
    assert integrator_options(INTEGRATORS["rk23"], rtol=1e-3) == {"rtol": 1e-3, "atol": 1e-7}
    for bad in (0, -1e-3, float("nan"), float("inf"), "1e-3", True):
        with pytest.raises(ParameterError, match="numerics.rtol"):
            integrator_options("rk45", rtol=bad)
        with pytest.raises(ParameterError, match="numerics.atol"):
            integrator_options("heun", atol=bad)
        with pytest.raises(ParameterError, match="numerics.rtol"):
            INTEGRATORS["rk45"](growth_rhs, B0, dt=0.1, rtol=bad)
    with pytest.raises(TypeError):
        ForwardEuler(growth_rhs, B0, dt=0.1, rtol=1e-3)  # unknown options raise


def test_first_step_option_validated():
    assert integrator_options("rk23", first_step="auto")["first_step"] == "auto"
    assert "first_step" not in integrator_options("rk23", first_step="given")
    with pytest.raises(ParameterError, match="numerics.first_step = 'auto'.*'euler' takes steps of numerics.dt"):
        integrator_options("euler", first_step="auto")
    with pytest.raises(ParameterError, match="numerics.first_step must be one of"):
        integrator_options("rk45", first_step="large")
    with pytest.raises(ParameterError, match="numerics.first_step"):
        INTEGRATORS["rk45"](growth_rhs, B0, dt=0.1, first_step="large")


@pytest.mark.parametrize("name", ADAPTIVE)
def test_first_step_auto_replaces_a_first_try_far_too_small(name):
    # From dt = 1e-7 the controller needs several steps of its tenfold growth; the chosen first
    # try (Hairer–Nørsett–Wanner's starting step) is about the step of the tolerance at once.
    cls, T, tol = INTEGRATORS[name], 1.0, {"rtol": 1e-4, "atol": 1e-6}

    def run(first_step):
        s = cls(growth_rhs, B0, dt=1e-7, t_end=T, first_step=first_step, **tol)
        firsts = []
        while s.t < T:
            ok, msg = s.step()
            assert ok, msg
            firsts.append(s.last_dt)
        return s, firsts

    given, g = run("given")
    auto, a = run("auto")
    assert g[0] == 1e-7 and a[0] > 1e3 * g[0]
    # Not beyond the tolerance's step either: the first try is accepted, and the steps that follow are
    # within a factor of 10 of it (the controller's bound), so it was not far too small.
    assert auto.nrejected <= 1 and a[1] <= 10 * a[0]
    assert auto.nsteps < given.nsteps
    assert auto.nsolves <= (auto.stages + 1) * (auto.nsteps + auto.nrejected) + 1  # one solve more, once
    assert np.abs(auto.boundary.points - growth_exact(T)).max() < 1e-3


@pytest.mark.parametrize("name", EMBEDDED)
def test_first_step_auto_on_a_stiff_relaxation(name):
    # Fast relaxation: the starting step sees the large second derivative (not the given dt = 1,
    # h λ = 1000) and starts inside the explicit stability interval.
    s = INTEGRATORS[name](relax_rhs, B0, dt=1.0, t_end=0.05, first_step="auto", rtol=1e-4, atol=1e-6)
    ok, msg = s.step()
    assert ok, msg
    # (HNW's estimate is of the local error's order only: rk45's first try is rejected twice here.)
    assert s.last_dt * LAM < 1 and s.nrejected <= 2


# -- fixed step --------------------------------------------------------------------------
def test_euler_is_bit_identical_to_27():
    rng = np.random.default_rng(0)
    W = 0.1 * rng.standard_normal(P0.shape)

    def rhs(t, b):
        return (1 + t) * W + 0.3 * b.points

    dt = 0.0123
    s = ForwardEuler(rhs, B0, dt=dt)
    b, t = B0, 0.0
    for _ in range(3):
        assert s.step() == (True, None)
        P = b.points + dt * rhs(t, b)
        P[[0, -1], 0] = 0.0
        assert np.array_equal(s.boundary.points, P)
        b, t = s.boundary, t + dt
        assert s.t == t
    assert (s.nsteps, s.nsolves, s.nrejected, s.last_dt) == (3, 3, 0, dt)


@pytest.mark.parametrize("name", FIXED)
def test_fixed_step_order(name):
    cls = INTEGRATORS[name]
    T = 1.0
    dts = np.array([0.1, 0.05, 0.025, 0.0125])
    errs = []
    for dt in dts:
        s = cls(growth_rhs, B0, dt=dt)
        for _ in range(round(T / dt)):
            s.step()
        assert s.t == pytest.approx(T, abs=1e-12)
        assert s.nsolves == cls.stages * s.nsteps
        errs.append(np.abs(s.boundary.points - growth_exact(s.t)).max())
    rate = np.polyfit(np.log(dts), np.log(errs), 1)[0]
    assert abs(rate - cls.order) <= 0.2, f"{name}: observed order {rate:.2f} (class order {cls.order}), errors {errs}"
    assert errs[-1] < 2 * dts[-1] ** cls.order, f"{name}: finest error {errs[-1]:.3g}"


@pytest.mark.parametrize("name", sorted(set(FIXED) & set(IMPLICIT)))
def test_linearly_implicit_fixed_step_order(name):
    # The same scheme on a linearly implicit Euler step (non-stiff here: h λ ≤ 0.2).
    cls, rhs = INTEGRATORS[name], LinearlyImplicitRelaxation(lam=2.0)
    dts = np.array([0.1, 0.05, 0.025, 0.0125])
    errs = []
    for dt in dts:
        s = cls(rhs, B0, dt=dt)
        for _ in range(round(1.0 / dt)):
            s.step()
        # Every evaluation is its own solve: the step size enters each.
        assert s.nsolves == (sum(cls.sequence) if issubclass(cls, Extrapolation) else 1) * s.nsteps
        errs.append(np.abs(s.boundary.points - rhs.exact(s.t)).max())
    rate = np.polyfit(np.log(dts), np.log(errs), 1)[0]
    assert abs(rate - cls.order) <= 0.2, f"{name}: observed order {rate:.2f} (class order {cls.order}), errors {errs}"


@pytest.mark.parametrize("name", sorted(set(FIXED) & set(IMPLICIT)))
def test_linearly_implicit_steps_stay_stable_far_beyond_the_explicit_limit(name):
    # h λ = 50, 20x the explicit limits (≤ 2.79, test_fixed_step_beyond_stability_limit_fails):
    # bounded and close to the slow solution, whose lag the schemes keep to O(h |G'|) (Euler)
    # or O(|G'| / λ) (extrapolation: in the stiff limit its stability function is O(1/(h λ))).
    # Fixed steps only: from the same first try the adaptive pairs choose h λ ≈ 0.2 (ex12)
    # and 0.9 (ex23), inside the explicit limit; they are
    # test_extrapolation_pairs_on_linearly_implicit_relaxation.
    rhs = LinearlyImplicitRelaxation()
    dt = 50 / LAM
    s = INTEGRATORS[name](rhs, B0, dt=dt, t_end=1.0)
    while s.t < 1.0:
        ok, msg = s.step(min(s.dt, 1.0 - s.t))
        assert ok, msg
    err = np.abs(s.boundary.points - rhs.exact(1.0)).max()
    bound = 2 * dt * np.abs(C1 * P0).max() if name == "euler" else 5 * np.abs(C1 * P0).max() / LAM + 5e-5
    assert err < bound, f"{name}: error {err:.3g} after {s.nsteps} steps (bound {bound:.3g})"


# -- adaptive ------------------------------------------------------------------------------
# Tolerances of the proportionality test, by the pair's order: each pair takes some
# tens to hundreds of steps over the range (fewer and its error at T scatters by a
# factor 20 about the trend; rk45 takes 10–18 steps from 1e-2 to 1e-4). ex12 85–476,
# rk23 and ex23 34–301, rk45 18–84 steps.
PROPORTIONALITY_RTOLS = {
    2: 10.0 ** -np.arange(2.5, 4.25, 0.5),
    3: 10.0 ** -np.arange(3.0, 6.5, 1.0),
    5: 10.0 ** -np.arange(4.0, 8.25, 0.5),
}


# The extrapolation pairs' runs (0.5 s each) are the slow tests' (the default CPU budget).
@pytest.mark.parametrize("name", [n if n in EMBEDDED else pytest.param(n, marks=pytest.mark.slow) for n in ADAPTIVE])
def test_adaptive_tolerance_proportionality(name):
    cls = INTEGRATORS[name]
    T = 2.0
    rtols = PROPORTIONALITY_RTOLS[cls.order]
    errs, rejected = [], []
    for rtol in rtols:
        s = drive(cls(breathing_rhs, B0, dt=0.01, rtol=rtol, atol=1e-2 * rtol, t_end=T), T)
        assert s.t == T
        errs.append(np.abs(s.boundary.points - breathing_exact(T)).max())
        rejected.append(s.nrejected)
    slope = np.polyfit(np.log(rtols), np.log(errs), 1)[0]
    table = ", ".join(f"{r:.1e}: {e:.2e}" for r, e in zip(rtols, errs, strict=True))
    assert np.all(np.diff(errs) < 0), f"{name}: errors {table}"
    # The controller equalises the local error h^(q+1) of the order-q solution while the
    # order-p = q + 1 one is kept (local extrapolation): h ∝ rtol^(1/(q+1)) and the global
    # error ∝ h^p ∝ rtol, slope 1 (a controller with the wrong exponent 1/q gives
    # (q+1)/q: 1.25–2). Measured: rk23 0.87, ex23 0.94, ex12 1.01, rk45 1.11.
    assert abs(slope - 1) <= 0.2, f"{name}: error ~ rtol^{slope:.2f}, errors {table}"
    assert np.all(np.array(errs) < 10 * rtols), f"{name}: errors {table}"
    assert max(rejected) <= 5, f"{name}: rejections {rejected}"


@pytest.mark.parametrize("name", ADAPTIVE)
def test_adaptive_smooth_problem_few_rejections(name):
    s = drive(INTEGRATORS[name](growth_rhs, B0, dt=1e-3, t_end=1.0), 1.0)
    assert s.t == 1.0
    assert s.nrejected <= 2, f"{name}: {s.nrejected} rejections in {s.nsteps} steps"
    assert np.abs(s.boundary.points - growth_exact(1.0)).max() < 1e-3
    assert s.nsolves <= (s.stages + 1) * (s.nsteps + s.nrejected)


@pytest.mark.parametrize("name", ADAPTIVE)
@pytest.mark.parametrize("T", [1.0, 0.7, 2 / 3, 1.3, 1.9])
def test_adaptive_lands_exactly_on_t_end(name, T):
    cls = INTEGRATORS[name]
    tol = {"rtol": 1e-4, "atol": 1e-6}  # looser than the defaults: ex12 takes a third of the steps
    s = drive(cls(growth_rhs, B0, dt=0.05, t_end=T, max_dt=0.3, **tol), T)
    assert s.t == T and s.last_dt <= 0.3
    assert np.allclose(s.boundary.points, growth_exact(T), rtol=1e-3, atol=0)
    # Without t_end the same loop succeeds too and misses T by at most a rounding error.
    s = drive(cls(growth_rhs, B0, dt=0.05, max_dt=0.3, **tol), T)
    assert abs(s.t - T) <= 4 * np.spacing(T)


@pytest.mark.parametrize("name", ADAPTIVE)
def test_adaptive_dt_is_the_next_proposal_and_a_bound_is_respected(name):
    s = INTEGRATORS[name](growth_rhs, B0, dt=1e-3)
    assert s.step() == (True, None)
    assert s.last_dt == 1e-3 and s.t == 1e-3 and s.dt > 1e-3  # smooth: the step grows
    proposal = s.dt
    assert s.step(1e-4) == (True, None)
    assert s.last_dt == 1e-4 and s.t == pytest.approx(1.1e-3)
    assert s.dt >= proposal  # a step shortened by the caller does not shrink the proposal


# -- stiff-ish relaxation -----------------------------------------------------------------
@pytest.mark.parametrize("name", FIXED)
def test_fixed_step_beyond_stability_limit_fails(name):
    # h λ = 5 is outside the real stability interval of every explicit scheme here (≤ 2.79).
    s = INTEGRATORS[name](relax_rhs, B0, dt=5 / LAM)
    with pytest.raises(BoundaryError):
        for _ in range(200):
            s.step()
            assert np.abs(s.boundary.points - relax_exact(s.t)).max() < 1e3


@pytest.mark.parametrize("name", EMBEDDED)
def test_adaptive_stays_bounded_and_smooth_on_stiff_relaxation(name):
    T = 0.3
    s = INTEGRATORS[name](relax_rhs, B0, dt=0.05, t_end=T)  # dt 50x the stability limit
    errs, hs = [], []
    while s.t < T:
        ok, msg = s.step(min(s.dt, T - s.t))
        assert ok, msg
        errs.append(np.abs(s.boundary.points - relax_exact(s.t)).max())
        hs.append(s.last_dt)
    errs, hs = np.array(errs), np.array(hs)
    n = len(errs)
    assert s.t == T
    assert errs.max() < 1e-3, f"{name}: max error {errs.max():.3g}"
    # No growing oscillation: the error in the last third is no larger than in the middle third.
    assert errs[2 * n // 3:].max() <= 1.5 * errs[n // 3: 2 * n // 3].max() + 1e-6
    # The step settles at the stability limit (h λ ≈ 2.5 for rk23, 3.3 for rk45) without chatter.
    settled = hs[n // 3: -1]
    hl = settled * LAM
    assert np.all((1.5 < hl) & (hl < 4.0)), f"{name}: h λ in [{hl.min():.2f}, {hl.max():.2f}]"
    assert np.mean(np.abs(np.diff(np.log(settled)))) < 0.02
    assert s.nrejected <= 10, f"{name}: {s.nrejected} rejections in {s.nsteps} steps"


@pytest.mark.parametrize("name", sorted(set(ADAPTIVE) & set(EXTRAPOLATION)))
def test_explicit_extrapolation_pair_settles_at_its_stability_limit(name):
    # With an explicit Euler step the pair is an explicit scheme: order 2 has RK2's real
    # stability interval (h λ ≤ 2), order 3 RK3's (≤ 2.51). Lower-order error control
    # keeps the steps small for longer in the transient, so look at the last fifth (of
    # 495 and 250 steps; h λ = 2.001 and 2.513 there, as at T = 1).
    T = 0.5
    s = INTEGRATORS[name](relax_rhs, B0, dt=0.05, t_end=T)
    hs = []
    while s.t < T:
        ok, msg = s.step(min(s.dt, T - s.t))
        assert ok, msg
        hs.append(s.last_dt)
    assert np.abs(s.boundary.points - relax_exact(T)).max() < 1e-3
    hl = np.array(hs[-len(hs) // 5: -1]) * LAM
    limit = {2: 2.0, 3: 2.5127}[INTEGRATORS[name].order]
    assert np.all((0.8 * limit < hl) & (hl < 1.05 * limit)), f"{name}: h λ in [{hl.min():.3f}, {hl.max():.3f}]"


def test_extrapolation_pairs_on_linearly_implicit_relaxation():
    # Both pairs finish accurately; the 3(2) pair's estimate is not the Euler lag of
    # T_{2,1} (see AdaptiveExtrapolation), so it needs several times fewer steps.
    # From the first try h λ = 50 of the fixed-step test above, to T = 0.15 (905 and
    # 213 steps; 4.2 times fewer for ex23 over the transient and after it alike).
    rhs, T = LinearlyImplicitRelaxation(), 0.15
    runs = {name: drive(INTEGRATORS[name](rhs, B0, dt=50 / LAM, t_end=T), T) for name in ("ex12", "ex23")}
    for name, s in runs.items():
        assert np.abs(s.boundary.points - rhs.exact(T)).max() < 1e-4, name
        assert s.nrejected <= 10, (name, s.nrejected)
    assert 3 * runs["ex23"].nsteps < runs["ex12"].nsteps, {n: r.nsteps for n, r in runs.items()}


@pytest.mark.parametrize("name", [n if n == "rk23" else pytest.param(n, marks=pytest.mark.slow) for n in EMBEDDED])
def test_pi_controller_rejects_less_than_i_controller(name):
    # The controller evidence, pinned. Stiff relaxation: the I controller's step
    # oscillates about the stability limit and is rejected again and again (rk45:
    # 55 rejections against 6, 2181 solves against 1917); rk23 about ties (13 against
    # 8 rejections, 1295 against 1313 solves: within the 2 %). Breathing: the error
    # estimate passes through zero twice a period, the I controller then grows the step
    # by up to max_factor and is rejected (rk23: 15 against 2, rk45: 3 against 0).
    runs = {c: drive(INTEGRATORS[name](relax_rhs, B0, dt=0.05, t_end=1.0, controller=c), 1.0) for c in ("i", "pi")}
    i, pi = runs["i"], runs["pi"]
    assert pi.nrejected <= i.nrejected, f"{name}: rejections PI {pi.nrejected}, I {i.nrejected}"
    assert pi.nsolves <= 1.02 * i.nsolves, f"{name}: solves PI {pi.nsolves}, I {i.nsolves}"
    if name == "rk45":
        assert 4 * pi.nrejected <= i.nrejected and pi.nsolves < 0.95 * i.nsolves, (
            f"rejections PI {pi.nrejected}, I {i.nrejected}; solves PI {pi.nsolves}, I {i.nsolves}")
    runs = {c: drive(INTEGRATORS[name](breathing_rhs, B0, dt=0.01, t_end=2.0, controller=c), 2.0) for c in ("i", "pi")}
    i, pi = runs["i"], runs["pi"]
    assert 2 * pi.nrejected <= i.nrejected, f"{name}: breathing rejections PI {pi.nrejected}, I {i.nrejected}"
    err = {c: np.abs(r.boundary.points - breathing_exact(2.0)).max() for c, r in runs.items()}
    assert err["pi"] <= err["i"], f"{name}: breathing errors {err}"


# -- invalid stages ----------------------------------------------------------------------
def leftward_rhs(t, b):
    """Every point moves left at unit speed: exact for every scheme (the error estimate is 0),
    but a step longer than min x_i = sin(π/16) ≈ 0.195 puts points across the axis."""
    return np.tile([-1.0, 0.0], (len(b.points), 1))


@pytest.mark.parametrize("name", FIXED)
def test_fixed_step_invalid_stage_raises(name):
    s = INTEGRATORS[name](leftward_rhs, B0, dt=0.5)
    with pytest.raises(BoundaryError):
        s.step()
    assert s.boundary is B0 and s.t == 0.0 and s.nsteps == 0


@pytest.mark.parametrize("name", ADAPTIVE)
def test_adaptive_invalid_stage_is_a_rejection(name):
    s = INTEGRATORS[name](leftward_rhs, B0, dt=0.5)
    assert s.step() == (True, None)
    assert s.nrejected >= 1 and s.last_dt <= 0.25 and s.t == s.last_dt
    assert s.dt <= s.last_dt  # no growth right after a rejection
    expect = P0 - [s.last_dt, 0.0]
    expect[[0, -1], 0] = 0.0
    assert np.allclose(s.boundary.points, expect, atol=1e-14)


@pytest.mark.parametrize("name", ADAPTIVE)
def test_adaptive_nonfinite_velocity_is_a_rejection(name):
    def rhs(t, b):  # a "solver" that blows up on thin buds
        v = leftward_rhs(t, b)
        return v * np.nan if b.points[1:-1, 0].min() < 0.12 else v

    s = INTEGRATORS[name](rhs, B0, dt=0.2)
    assert s.step() == (True, None)
    assert s.nrejected >= 1 and np.all(np.isfinite(s.boundary.points))


@pytest.mark.parametrize("name", ADAPTIVE)
def test_adaptive_fails_with_message_below_minimum_step(name):
    def rhs(t, b):
        return leftward_rhs(t, b) * (1.0 if b is B0 else np.nan)

    s = INTEGRATORS[name](rhs, B0, t0=2.0, dt=0.1)
    ok, msg = s.step()
    assert not ok and "step size fell below" in msg and "at t = 2" in msg
    assert s.boundary is B0 and s.t == 2.0 and s.nsteps == 0 and s.nrejected > 30


# -- FSAL -----------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ADAPTIVE)
def test_fsal_cache_only_for_the_same_boundary_object(name):
    seen = []

    def rhs(t, b):
        seen.append(b)
        return growth_rhs(t, b)

    cls = INTEGRATORS[name]
    s = cls(rhs, B0, dt=1e-3)
    fsal = getattr(cls, "fsal", False)
    first = cls.stages + 1 if fsal else cls.stages
    s.step()
    assert s.nsolves == first
    if fsal:
        assert seen[-1] is s.boundary  # the new state is the last stage's object
    s.step()
    assert s.nsolves == first + cls.stages
    s.boundary = Boundary(s.boundary.points)  # e.g. redistributed: a new object
    n = s.nsolves
    s.step()
    assert s.nsolves == n + first and seen[n] is not seen[n - 1]
    assert s.nrejected == 0


def test_a_step_beyond_the_chord_limit_is_refused_and_a_replay_takes_it():
    # growth_rhs stretches Γ1 uniformly: at t = 0 a step of h changes every chord by h/2 of its length.
    from ngslimb.errors import StepTooLarge
    from ngslimb.stepping.integrator import replay

    s = INTEGRATORS["euler"](growth_rhs, B0, dt=1.6)
    with pytest.raises(StepTooLarge, match=r"Δt = 1.6 would change chord .* by 0.8 times its length"):
        s.step()
    assert s.t == 0 and s.boundary is B0  # not taken
    assert "Δt ≤ 0.9 would keep every chord within the limit" in str(pytest.raises(StepTooLarge, s.step).value)
    # Off (0), or a replay of given times: the step is taken (the new boundary is valid).
    for stepper in (INTEGRATORS["euler"](growth_rhs, B0, dt=1.6, max_chord_change=0),
                    replay("euler", [0.0, 1.6])(growth_rhs, B0, dt=1.6, t_end=1.6, max_chord_change=0.5)):
        ok, msg = stepper.step()
        assert ok, msg
        assert stepper.t == pytest.approx(1.6)
    # An adaptive pair shortens the try to what the chords allow.
    rk = INTEGRATORS["rk23"](growth_rhs, B0, dt=1.6, rtol=1.0, atol=1.0)
    ok, _ = rk.step()
    assert ok and rk.nrejected >= 1 and rk.last_dt < 1.6
