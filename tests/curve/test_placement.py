"""Tangential redistribution, refinement and coarsening of A0…AM (ngslimb.curve.placement)."""

import numpy as np
import pytest
from scipy.special import ellipeinc

from ngslimb import Boundary, BoundaryError, ParameterError
from ngslimb.curve.curvature import CURVES, Curve, PaperSpline
from ngslimb.curve.placement import (
    KEYS,
    TurningPoints,
    chord_band_violated,
    chord_turning,
    manage_points,
    redistribute,
    target_M,
)
from ngslimb.curve.shapes import half_ellipse, semicircle, three_bumps
from ngslimb.curve.spline import BoundarySpline


def _bunched_ellipse(M, a=1.5, b=1.0):
    """Half-ellipse with points bunched at the bottom end: θ_i = −π/2 + π (i/M)²."""
    t = np.arange(M + 1) / M
    theta = -np.pi / 2 + np.pi * t**2
    P = np.c_[a * np.cos(theta), b * np.sin(theta)]
    P[[0, -1], 0] = 0.0
    return Boundary(P)


def _project(P, a, b):
    """Parameter θ of the nearest ellipse point to each row of P, and the largest distance."""
    th = np.arctan2(P[:, 1] / b, P[:, 0] / a)
    for _ in range(8):  # Newton on (e(θ) − p)·e'(θ) = 0
        e = np.c_[a * np.cos(th), b * np.sin(th)]
        d1 = np.c_[-a * np.sin(th), b * np.cos(th)]
        th = th - ((e - P) * d1).sum(1) / ((d1 * d1).sum(1) - ((e - P) * e).sum(1))
    e = np.c_[a * np.cos(th), b * np.sin(th)]
    return th, np.linalg.norm(e - P, axis=1).max()


def _arclength(th, a, b):
    """Exact arc length of (a cos θ, b sin θ) from θ = −π/2 (a ≥ b)."""
    return a * ellipeinc(th + np.pi / 2, 1 - b**2 / a**2)


# -- arc length ------------------------------------------------------------------------------
@pytest.mark.parametrize("curve", sorted(CURVES))
@pytest.mark.parametrize("M", [8, 32, 128])
def test_semicircle_arclength_is_identity(curve, M):
    b = semicircle(M)
    r = redistribute(b, curve=curve)
    assert r.M == M
    assert np.abs(r.points - b.points).max() <= 1e-12
    assert np.abs(np.linalg.norm(r.points, axis=1) - 1).max() <= 1e-12


@pytest.mark.parametrize("curve, tol", [("quintic", 1e-9), ("spline", 1e-6)])
def test_semicircle_refined_points_on_circle(curve, tol):
    # Measured at M = 32 → 48: off the circle 4.5e-11 (quintic), 1.9e-7 (spline).
    r = redistribute(semicircle(32), 48, curve=curve)
    assert r.M == 48
    assert np.abs(np.linalg.norm(r.points, axis=1) - 1).max() <= tol
    ch = r.chords
    assert ch.max() / ch.min() <= 1 + tol


@pytest.mark.parametrize("curve, tol", [("quintic", 1e-6), ("spline", 1e-4)])
def test_bunched_ellipse_becomes_uniform(curve, tol):
    a, b, M = 1.5, 1.0, 32
    b0 = _bunched_ellipse(M, a, b)
    assert b0.chords.max() / b0.chords.min() > 50
    r = redistribute(b0, curve=curve)
    th, off = _project(r.points, a, b)
    # On the ellipse and equal in exact arc length (measured: 2.4e-7 / 4e-7 quintic,
    # 2.9e-5 / 2.1e-5 spline).
    assert off <= tol
    ds = np.diff(_arclength(th, a, b))
    assert ds.max() / ds.min() - 1 <= 2 * tol
    # Equal arcs ℓ have chords ℓ (1 − ℓ²κ²/24 + …): the spread is ℓ²(κ_max² − κ_min²)/24.
    ell = _arclength(np.pi / 2, a, b) / M
    spread = ell**2 * ((a / b**2) ** 2 - (b / a**2) ** 2) / 24
    ratio = r.chords.max() / r.chords.min() - 1
    assert abs(ratio - spread) <= 0.05 * spread, (ratio, spread)


def test_ends_kept_exactly_and_valid():
    b0 = _bunched_ellipse(20)
    for mode in ("arclength", "curvature"):
        for M in (None, 7, 41):
            r = redistribute(b0, M, mode=mode)
            assert isinstance(r, Boundary)
            assert np.array_equal(r.points[0], b0.points[0])
            assert np.array_equal(r.points[-1], b0.points[-1])
            assert r.M == (M or b0.M)
            assert r.self_intersections() == []


# -- curvature -------------------------------------------------------------------------------
def test_curvature_mode_equal_density_increments_on_ellipse():
    a, b, M, w = 3.0, 1.0, 64, 1.0
    r = redistribute(half_ellipse(M, a, b), mode="curvature", weight=w)
    th, off = _project(r.points, a, b)
    assert off <= 1e-7
    # ∫ρ ds = s + w L/π ψ, ψ the tangent angle (κ > 0): exact on the ellipse.
    L = _arclength(np.pi / 2, a, b)
    mass = _arclength(th, a, b) + w * L / np.pi * np.arctan2(b * np.cos(th), -a * np.sin(th))
    dm = np.diff(mass)
    assert dm.max() / dm.min() - 1 <= 1e-4  # measured 2.2e-5
    ch = r.chords
    # The tip (κ = a/b² = 3) gets short chords, the flanks at the axis (κ = b/a² = 1/9) long ones.
    assert ch[M // 2] < ch[0] / 4
    assert ch[M // 2 - 1] < ch[-1] / 4


def test_curvature_mode_on_three_bumps():
    b0 = three_bumps(48)
    r = redistribute(b0, mode="curvature")
    mid = 0.5 * (r.points[1:] + r.points[:-1])
    flat = np.abs(mid[:, 1]) > 0.999
    small_arcs = (mid[:, 1] > 0.2) & (mid[:, 0] > 0.5) & (np.abs(mid[:, 1]) < 0.999)
    assert r.chords[small_arcs].mean() < 0.5 * r.chords[flat].mean()


def test_curvature_weight_zero_is_arclength():
    b0 = _bunched_ellipse(24)
    np.testing.assert_allclose(
        redistribute(b0, mode="curvature", weight=0.0).points, redistribute(b0).points, atol=1e-13
    )


# -- other curves: the open door ---------------------------------------------------------
class _RescaledSpline(Curve):
    """The paper's spline with piece i in the parameter p = i² + (i + 1) u (dp/du unknown to the module)."""

    name = "rescaled"

    def _fit(self):
        self.spline = BoundarySpline(self.points)

    def _derivative(self, i, u, nu):
        # ξ = (i + u)/M, so d/dp = d/dξ · dξ/du · du/dp = d/dξ / (M (i + 1)).
        return self.spline((i + u) / self.M, nu) / ((self.M * (i + 1.0)) ** nu)[..., None]


@pytest.mark.parametrize("mode", ["arclength", "curvature"])
def test_generic_curve_parameter_scale(mode):
    b0 = _bunched_ellipse(24)
    np.testing.assert_allclose(redistribute(b0, mode=mode, curve=_RescaledSpline).points,
                               redistribute(b0, mode=mode, curve="spline").points, atol=1e-10)


class _LeftOfAxis(PaperSpline):
    """A 'representation' whose interior points are mirrored to x < 0: the result is invalid."""

    name = "left"

    def _derivative(self, i, u, nu):
        return super()._derivative(i, u, nu) * np.array([-1.0, 1.0])


def test_invalid_result_raises_boundary_error():
    with pytest.raises(BoundaryError):
        redistribute(semicircle(16), 20, curve=_LeftOfAxis)


# -- chord band, refinement, coarsening -----------------------------------------------------
def test_target_M():
    b = semicircle(32)
    assert target_M(b, b.length / 50) == 50
    assert target_M(b, 100.0) == 3


def test_manage_points_inside_band_does_nothing():
    b = semicircle(32)
    h = b.chords[0]
    assert not chord_band_violated(b, h)
    out, changed = manage_points(b, h)
    assert out is b and not changed


def test_manage_points_every_step_redistributes():
    b0 = _bunched_ellipse(32)
    h = b0.length / 32
    out, changed = manage_points(b0, h, band=(0.01, 100), every_step=True)
    assert changed and out.M == 32
    assert out.chords.max() / out.chords.min() < 1.01


@pytest.mark.parametrize("factor, refine", [(0.5, True), (3.0, False)])
def test_manage_points_refines_and_coarsens(factor, refine):
    b = semicircle(32)
    h0 = factor * b.chords[0]  # chords are 2 h0 (> 1.5 h0) or h0 / 3 (< 0.5 h0)
    assert chord_band_violated(b, h0)
    out, changed = manage_points(b, h0)
    assert changed
    assert out.M == target_M(b, h0)
    assert (out.M > b.M) == refine
    assert not chord_band_violated(out, h0)
    assert np.abs(np.linalg.norm(out.points, axis=1) - 1).max() <= 1e-7


def test_manage_points_curvature_band_is_relative_to_density():
    # In curvature mode the target chord is h0 ρ̄/ρ_i, so the band holds right after.
    b = half_ellipse(32, 3.0, 1.0)
    h0 = b.length / 64
    out, changed = manage_points(b, h0, mode="curvature")
    assert changed and out.M == 64
    assert not chord_band_violated(out, h0, mode="curvature")
    assert chord_band_violated(out, h0)  # the tip chords are far below 0.5 h0


# -- arguments -------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "call, key",
    [
        (lambda b: redistribute(b, mode="angle"), KEYS["mode"]),
        (lambda b: redistribute(b, curve="nurbs"), KEYS["curve"]),
        (lambda b: redistribute(b, weight=-1), KEYS["weight"]),
        (lambda b: redistribute(b, M=2), "M must be an integer"),
        (lambda b: redistribute(b, M=10.0), "M must be an integer"),
        (lambda b: chord_band_violated(b, 0.1, band=(1.0, 2.0)), KEYS["band"]),
        (lambda b: chord_band_violated(b, 0.1, band=(0.5, 0.9)), KEYS["band"]),
        (lambda b: chord_band_violated(b, 0.1, band=0.5), KEYS["band"]),
        (lambda b: chord_band_violated(b, 0.0), KEYS["h0"]),
        (lambda b: target_M(b, -1.0), KEYS["h0"]),
        (lambda b: manage_points(b, 0.1, mode="x"), KEYS["mode"]),
        (lambda b: manage_points(b, 0.1, weight=np.nan), KEYS["weight"]),
        (lambda b: manage_points(b, 0.1, every_step="yes"), KEYS["every_step"]),
    ],
)
def test_bad_arguments(call, key):
    with pytest.raises(ParameterError, match=key):
        call(semicircle(8))


def test_keys_name_numerics():
    assert KEYS["mode"] == "numerics.redistribute"
    assert KEYS["band"] == "numerics.chord_band"


# -- turning per chord, and M following the bends --------------------------------------------
@pytest.mark.parametrize("M", [16, 64])
def test_chord_turning_of_a_semicircle_is_pi_over_M(M):
    t = chord_turning(semicircle(M))
    assert t.shape == (M,)
    assert np.abs(t - np.pi / M).max() < 1e-9 and abs(t.sum() - np.pi) < 1e-9


def test_chord_turning_of_an_ellipse_peaks_at_the_tip():
    # x = a cos φ, y = b sin φ with a = 2, b = 1: the tip (y = 0, κ = a/b² = 2) turns most.
    b = redistribute(half_ellipse(32, 2.0, 1.0))
    t = chord_turning(b)
    assert abs(t.sum() - np.pi) < 1e-6
    assert np.argmax(t) in (15, 16) and t.max() > 1.5 * np.pi / 32


def test_turning_points_keep_equal_arcs_while_they_resolve_the_bend():
    tp = TurningPoints(semicircle(16), 1.5)
    assert tp.theta0 == pytest.approx(np.pi / 16)
    out, changed = tp(semicircle(16))
    assert out.M == 16 and not tp.bent
    # A half ellipse 1.2x as long as wide: its tip turns 1.3x a semicircle's on equal arcs, inside the band.
    out, _ = tp(half_ellipse(16, 1.2, 1.0))
    assert out.M == 16 and not tp.bent and out.chords.max() / out.chords.min() < 1.01  # equal arcs


def test_turning_points_follow_a_sharp_bend_by_curvature_and_go_back():
    tp = TurningPoints(semicircle(16), 1.5)
    sharp = half_ellipse(16, 3.0, 1.0)  # tip κ = 3: equal arcs at M = 16 turn 3.5x a semicircle's there
    assert chord_turning(redistribute(sharp, 16)).max() > 1.5 * tp.theta0
    out, changed = tp(sharp)
    assert changed and tp.bent and out.M > 16
    assert chord_turning(out).max() <= 1.5 * tp.theta0 * (1 + 1e-9)
    # Placed by curvature, not by equal arcs: the tip chords are the shortest.
    h = out.chords
    assert h[out.M // 2 - 1: out.M // 2 + 1].max() < 0.5 * h.max()
    # Still sharp: M is kept while the band holds (no back and forth).
    again, _ = tp(out)
    assert again.M == out.M and tp.bent
    # Relaxed to a semicircle: back to equal arcs at M0.
    back, changed = tp(semicircle(out.M))
    assert changed and not tp.bent and back.M == 16
    assert back.chords.max() / back.chords.min() < 1.001
def test_turning_points_every_step_redistributes_and_none_leaves_the_points():
    b0 = _bunched_ellipse(32)
    out, changed = TurningPoints(b0, 1.5)(b0)
    assert changed and out.M == 32
    assert out.chords.max() / out.chords.min() < 1.01
    same, changed = TurningPoints(b0, 1.5, every_step=False)(b0)  # points moved by (27) only
    assert same is b0 and not changed
