"""Moving the tracked points A0…AM along Γ1: tangential redistribution, refinement, coarsening.

The paper moves each A_i along the normal only (27), so the points drift along Γ1
with the flow: they crowd where the boundary shrinks and spread where it grows.
This module puts new points A'_0 … A'_{M'} on a curve representation of the
current boundary (``ngslimb.curve.curvature``), with

* ``mode="arclength"``: equal arc length s of the representation between
  consecutive points;
* ``mode="curvature"``: equal increments of ∫ ρ ds, with the density

      ρ(s) = 1 + w |κ(s)| L / π,

  L the length of Γ1 (of the representation) and w = `weight`. ∫ ρ ds = L + w L T/π
  with T = ∫ |κ| ds the total turning of the tangent; for a convex bud (T = π) and
  w = 1 half the points follow arc length and half the turning.

A'_0 = A_0 and A'_{M'} = A_M exactly: the ends stay where they are on the axis.

The arc length of piece i (A_i to A_{i+1}, local parameter u ∈ [0, 1]) is the
Gauss–Legendre quadrature of |X'(u)| (of ρ |X'(u)| for "curvature"), all pieces
in one vectorised call; the inversion s ↦ (piece, u) is a bracketed Newton
iteration inside each piece (bisection when a step leaves the bracket), all
targets at once, to 1e-13 of the piece's length.

`manage_points` keeps the chords near a target length h0: when one leaves the band
[lo h0, hi h0] it redistributes with M' = round(L / h0) points (refinement or
coarsening). None of this is part of the paper's baseline: the points are then
moved by (27) only, and callers use this module only when a scene asks for it.

This module is numpy/scipy only.
"""

from __future__ import annotations

import logging
import math

import numpy as np

from ..errors import ParameterError
from .boundary import Boundary
from .curvature import CURVES, Curve, PaperSpline, QuinticSpline
from .spline import plane_curvature

__all__ = ["MODES", "KEYS", "redistribute", "chord_band_violated", "target_M", "manage_points", "chord_turning",
           "TurningPoints"]

log = logging.getLogger(__name__)

#: Spacing modes of `redistribute`.
MODES = ("arclength", "curvature")

#: The scene keys named in the ParameterError messages, by argument.
KEYS = {
    "mode": "numerics.redistribute",
    "curve": "numerics.redistribute_curve",
    "weight": "numerics.redistribute_weight",
    "band": "numerics.chord_band",
    "h0": "numerics.h0",
    "every_step": "numerics.redistribute_every_step",
}

# Gauss–Legendre rule on [0, 1], as in ngslimb.curve.curvature. The speed |X'(u)| is smooth
# on a piece, so 6 points integrate it to far below the curve's own error; ρ |X'|
# is smooth too except where κ changes sign (|κ| has a kink there), which only
# shifts the density-weighted spacing slightly, not the points' place on the curve.
_NQ = 6
_GL_U, _GL_W = np.polynomial.legendre.leggauss(_NQ)
_GL_U = 0.5 * (_GL_U + 1.0)
_GL_W = 0.5 * _GL_W
# ∫_0^u ℓ_j(t) dt = Σ_k _GL_INT[k, j] u^k for the Lagrange basis ℓ_j on the Gauss
# points: the polynomial through the integrand's values at the Gauss points,
# integrated, gives the starting guess of the Newton iteration at no curve cost.
_LAGRANGE = np.linalg.inv(np.vander(_GL_U, _NQ, increasing=True))  # ℓ_j(u) = Σ_k A[k, j] u^k
_GL_INT = np.vstack([np.zeros(_NQ), _LAGRANGE / np.arange(1, _NQ + 1)[:, None]])
_GL_DER = _LAGRANGE  # d/du of _GL_INT's polynomials

# Newton tolerance (of the piece's length, plus round-off) and iteration cap (bisection halves the
# bracket each time, so 60 steps reach round-off even if Newton never helps).
_TOL = 1e-13
_MAXITER = 60


# -- argument checks ---------------------------------------------------------------------
def _check_mode(mode) -> str:
    if mode not in MODES:
        raise ParameterError(f"{KEYS['mode']} must be one of {list(MODES)}, got {mode!r}")
    return mode


def _check_curve(curve):
    if isinstance(curve, type) and issubclass(curve, Curve):
        return curve
    if not isinstance(curve, str) or curve not in CURVES:
        raise ParameterError(f"{KEYS['curve']} must be one of {sorted(CURVES)}, got {curve!r}")
    return curve


def _check_weight(weight) -> float:
    try:
        w = float(weight)
    except (TypeError, ValueError):
        raise ParameterError(f"{KEYS['weight']} must be a number >= 0, got {weight!r}") from None
    if isinstance(weight, bool) or not np.isfinite(w) or w < 0:
        raise ParameterError(f"{KEYS['weight']} must be a finite number >= 0, got {weight!r}")
    return w


def _check_band(band) -> tuple[float, float]:
    try:
        lo, hi = (float(b) for b in band)
    except (TypeError, ValueError):
        raise ParameterError(f"{KEYS['band']} must be a pair (lo, hi) with 0 < lo < 1 < hi, got {band!r}") from None
    if not (0 < lo < 1 < hi < np.inf):
        raise ParameterError(f"{KEYS['band']} must be a pair (lo, hi) with 0 < lo < 1 < hi, got {band!r}")
    return lo, hi


def _check_h0(h0) -> float:
    try:
        h = float(h0)
    except (TypeError, ValueError):
        raise ParameterError(f"{KEYS['h0']} must be a positive number, got {h0!r}") from None
    if isinstance(h0, bool) or not np.isfinite(h) or h <= 0:
        raise ParameterError(f"{KEYS['h0']} must be positive and finite, got {h0!r}")
    return h


def _check_M(M, default: int) -> int:
    if M is None:
        return default
    if isinstance(M, bool) or not isinstance(M, (int, np.integer)) or M < 3:
        raise ParameterError(f"redistribute: M must be an integer >= 3 (or None to keep M), got {M!r}")
    return int(M)


def _as_boundary(boundary) -> Boundary:
    return boundary if isinstance(boundary, Boundary) else Boundary(boundary)


# -- the curve, piece by piece -------------------------------------------------------------
def _piece_scale(c: Curve) -> np.ndarray:
    """dp/du per piece, p the curve's own parameter of `_derivative`, shape (M,).

    Both built-in curves are affine in u on each piece. Another Curve subclass is
    assumed to be so too; its scale is measured by a 4th-order central difference
    of `point` at u = 1/2 (relative error ~1e-12).
    """
    M = c.M
    # By the method, not the class: a subclass may override _derivative.
    if type(c)._derivative is QuinticSpline._derivative:
        return np.diff(c.s)
    if type(c)._derivative is PaperSpline._derivative:
        return np.full(M, 1.0 / M)
    i = np.arange(M)[:, None]
    d = 2e-3
    X = c.point(i, 0.5 + d * np.array([-2.0, -1.0, 1.0, 2.0]))
    dX = (X[:, 0] - 8 * X[:, 1] + 8 * X[:, 2] - X[:, 3]) / (12 * d)
    dp = c._derivative(np.arange(M), np.full(M, 0.5), 1)
    return np.abs(np.einsum("ij,ij->i", dX, dp) / np.einsum("ij,ij->i", dp, dp))


class _Integrand:
    """g(i, u) = ρ |X'(u)| on piece i of a curve (ρ = 1 for "arclength"), vectorised."""

    def __init__(self, c: Curve, mode: str, weight: float):
        self.c = c
        self.scale = _piece_scale(c)
        self.curvature = mode == "curvature" and weight > 0
        self.weight = weight
        self.L = None  # set by `pieces` before any ρ is needed
        self.k = 0.0

    def speed_kappa(self, i, u):
        i, u = np.broadcast_arrays(i, u)
        d1 = self.c._derivative(i, u, 1)
        speed = np.hypot(d1[..., 0], d1[..., 1])
        if not self.curvature:
            return speed * self.scale[i], None
        d2 = self.c._derivative(i, u, 2)
        kappa = plane_curvature(d1, d2)
        return speed * self.scale[i], kappa

    def __call__(self, i, u):
        speed, kappa = self.speed_kappa(i, u)
        return speed if kappa is None else speed * (1.0 + self.k * np.abs(kappa))

    def pieces(self):
        """(G, length, mass): the integrand at the Gauss points, shape (M, q), and the
        length ∫ |X'| du and the mass ∫ g du of each piece, shape (M,)."""
        i = np.arange(self.c.M)[:, None]
        speed, kappa = self.speed_kappa(i, _GL_U[None, :])
        length = speed @ _GL_W
        self.L = float(length.sum())
        self.k = self.weight * self.L / np.pi
        G = speed if kappa is None else speed * (1.0 + self.k * np.abs(kappa))
        return G, length, G @ _GL_W


def _invert(g: _Integrand, G, mass, targets):
    """(piece, u) where the cumulative mass ∫ g reaches each of `targets`, shape (K,)."""
    cum = np.concatenate([[0.0], np.cumsum(mass)])
    M = len(mass)
    p = np.clip(np.searchsorted(cum, targets, side="right") - 1, 0, M - 1)
    ell = mass[p]
    tau = np.clip(targets - cum[p], 0.0, ell)
    # τ = target − cum[p] carries the round-off of the cumulative sum, ~ε · total:
    # no iteration gets |F| below that, so it is part of the tolerance.
    tol = _TOL * ell + 64 * np.finfo(float).eps * cum[-1]

    # Starting guess: Newton on the polynomial through the Gauss-point values (no curve calls).
    coef_F = G[p] @ _GL_INT.T  # (K, q + 1): F(u) + τ = Σ_k coef_F[:, k] u^k
    coef_g = G[p] @ _GL_DER.T  # (K, q)
    u = tau / ell
    for _ in range(4):
        F = np.polynomial.polynomial.polyval(u, coef_F.T, tensor=False) - tau
        dF = np.polynomial.polynomial.polyval(u, coef_g.T, tensor=False)
        u = np.clip(u - F / np.where(dF > 0, dF, np.inf), 0.0, 1.0)

    # Bracketed Newton on the quadrature itself: F(u) = u Σ_j w_j g(p, u x_j) − τ,
    # F(0) = −τ ≤ 0 ≤ ℓ − τ = F(1), F increasing. The first step takes F' ≈ g(p, u);
    # later ones the secant slope of the last two iterates: F is the quadrature on
    # [0, u], whose derivative is g(p, u) only where g is smooth (|κ| has a kink
    # where κ changes sign), and the secant converges superlinearly either way.
    lo, hi = np.zeros_like(u), np.ones_like(u)
    u_old, F_old = np.full_like(u, np.nan), np.full_like(u, np.nan)
    active = np.arange(len(u))
    nodes = np.r_[_GL_U, 1.0]
    for _ in range(_MAXITER):
        if len(active) == 0:
            break
        ua, pa = u[active], p[active]
        vals = g(pa[:, None], ua[:, None] * nodes)
        F = ua * (vals[:, :-1] @ _GL_W) - tau[active]
        done = np.abs(F) <= tol[active]
        neg = F < 0
        lo[active] = np.where(neg, ua, lo[active])
        hi[active] = np.where(neg, hi[active], ua)
        with np.errstate(divide="ignore", invalid="ignore"):
            slope = (F - F_old[active]) / (ua - u_old[active])
        slope = np.where(np.isfinite(slope) & (slope > 0), slope, vals[:, -1])
        u_old[active], F_old[active] = ua, F
        step = ua - F / slope
        la, ha = lo[active], hi[active]
        step = np.where((step > la) & (step < ha), step, 0.5 * (la + ha))
        u[active] = np.where(done | (ha - la <= _TOL), ua, step)
        active = active[~done & (ha - la > _TOL)]
    # Within the tolerance of a node, use the node itself: the curve returns A_i exactly.
    u = np.where(u <= _TOL, 0.0, np.where(u >= 1.0 - _TOL, 1.0, u))
    return p, u


# -- public API ----------------------------------------------------------------------------
def redistribute(boundary, M=None, mode="arclength", curve="quintic", weight=1.0) -> Boundary:
    """New points A'_0 … A'_{M'} on the curve through `boundary`, spaced by arc length or curvature.

    Parameters
    ----------
    boundary : Boundary
        The current points A0 … AM.
    M : int or None
        Number of chords M' ≥ 3 of the result; None keeps ``boundary.M``.
    mode : {"arclength", "curvature"}
        "arclength": equal arc length of the representation between consecutive
        points. "curvature": equal increments of ∫ ρ ds with

            ρ(s) = 1 + weight · |κ(s)| · L / π,

        L the length of the representation of Γ1 (on a convex bud, weight 1 gives
        half the points by arc length and half by turning of the tangent).
    curve : str or Curve subclass
        The representation the new points are put on, a key of
        ``ngslimb.curve.curvature.CURVES`` ("quintic": O(M⁻⁶)-accurate positions on smooth
        outlines; "spline": the paper's cubic). Built once per boundary (cached).
    weight : float
        w ≥ 0 in ρ; 0 makes "curvature" the same as "arclength".

    Returns
    -------
    Boundary
        Validated, with A'_0 = A_0 and A'_{M'} = A_M exactly.

    Raises
    ------
    ParameterError
        For a bad `M`, `mode`, `curve` or `weight` (the message names the key, see `KEYS`).
    BoundaryError
        If the new points are not a valid Γ1 (e.g. the representation crosses
        itself where the polygon did not); the caller should treat it as a failed step.
    """
    boundary = _as_boundary(boundary)
    Mn = _check_M(M, boundary.M)
    mode = _check_mode(mode)
    curve = _check_curve(curve)
    weight = _check_weight(weight)
    c = boundary.curve(curve)
    g = _Integrand(c, mode, weight)
    G, _, mass = g.pieces()
    total = mass.sum()
    targets = total * np.arange(1, Mn) / Mn
    p, u = _invert(g, G, mass, targets)
    P = np.empty((Mn + 1, 2))
    P[0], P[-1] = boundary.points[0], boundary.points[-1]
    P[1:-1] = c.point(p, u)
    log.debug("redistributed Γ1 by %s on the %s curve: M = %d -> %d", mode, curve, boundary.M, Mn)
    return Boundary(P)


def target_M(boundary, h0) -> int:
    """Number of chords for a target chord length h0: round(L / h0), at least 3 (L: polygon length)."""
    boundary = _as_boundary(boundary)
    h0 = _check_h0(h0)
    return max(3, int(round(boundary.length / h0)))


def chord_band_violated(boundary, h0, band=(0.5, 1.5), mode="arclength", curve="quintic", weight=1.0) -> bool:
    """Whether some chord of Γ1 is outside the band [lo · h, hi · h] around its target length h.

    Parameters
    ----------
    boundary : Boundary
    h0 : float
        Target chord length, > 0.
    band : (float, float)
        (lo, hi), 0 < lo < 1 < hi.
    mode, curve, weight
        As in `redistribute`. For "arclength" (default) the target is h0 for every
        chord and the curve is not used. For "curvature" the target of chord i is
        h0 ρ̄ / ρ_i, ρ_i the mean of ρ over piece i and ρ̄ its mean over Γ1: the
        spacing "curvature" redistribution produces with round(L / h0) chords, so
        that the band is not violated right after it.

    Returns
    -------
    bool
    """
    boundary = _as_boundary(boundary)
    h0 = _check_h0(h0)
    lo, hi = _check_band(band)
    mode = _check_mode(mode)
    weight = _check_weight(weight)
    h = boundary.chords
    if mode == "arclength" or weight == 0:
        target = h0
    else:
        g = _Integrand(boundary.curve(_check_curve(curve)), mode, weight)
        _, length, mass = g.pieces()
        target = h0 * (mass.sum() / length.sum()) / (mass / length)
    return bool(np.any(h < lo * target) or np.any(h > hi * target))


def manage_points(boundary, h0, band=(0.5, 1.5), mode="arclength", curve="quintic", weight=1.0,
                  every_step=False) -> tuple[Boundary, bool]:
    """Keep the chords of Γ1 near h0: refine, coarsen or redistribute the tracked points.

    Off in the paper's baseline (the points move by (27) only); callers call this
    only when a scene asks for point management.

    * If a chord left the band (`chord_band_violated`), redistribute with
      M' = `target_M` (refinement if the chords grew, coarsening if they shrank);
      every chord is inside the band right after.
    * Else, if `every_step`, redistribute with the same M (tangential
      redistribution only).
    * Else return `boundary` itself.

    Parameters
    ----------
    boundary : Boundary
    h0 : float
        Target chord length, > 0.
    band : (float, float)
        (lo, hi), 0 < lo < 1 < hi.
    mode, curve, weight
        As in `redistribute`.
    every_step : bool
        Redistribute even when every chord is inside the band.

    Returns
    -------
    (Boundary, bool)
        The (possibly new) boundary and whether it changed.

    Raises
    ------
    ParameterError
        For a bad argument (the message names the key, see `KEYS`).
    BoundaryError
        If the redistributed points are not a valid Γ1.
    """
    boundary = _as_boundary(boundary)
    h0 = _check_h0(h0)
    band = _check_band(band)
    mode = _check_mode(mode)
    curve = _check_curve(curve)
    weight = _check_weight(weight)
    if not isinstance(every_step, (bool, np.bool_)):
        raise ParameterError(f"{KEYS['every_step']} must be true or false, got {every_step!r}")
    if chord_band_violated(boundary, h0, band, mode, curve, weight):
        M = target_M(boundary, h0)
        log.info("a chord of Γ1 left [%g, %g] x h0 = %g: redistributing, M = %d -> %d",
                 band[0], band[1], h0, boundary.M, M)
        return redistribute(boundary, M, mode, curve, weight), True
    if every_step:
        return redistribute(boundary, None, mode, curve, weight), True
    return boundary, False


def chord_turning(boundary, curve="quintic") -> np.ndarray:
    """The turning of the tangent over each piece of Γ1, ∫_piece |κ| ds (radians), shape (M,).

    On the representation `curve` of `boundary` (as in `redistribute`), by the same
    Gauss rule per piece. A chord that turns its tangent by θ is off its arc by about
    hθ/8: θ, not the chord length, says whether the points resolve a bend.
    """
    boundary = _as_boundary(boundary)
    g = _Integrand(boundary.curve(_check_curve(curve)), "curvature", 1.0)
    _, length, mass = g.pieces()
    return (mass - length) / g.k


#: At most this many times Γ1(0)'s points follow a bend (`TurningPoints`).
MAX_POINTS = 32


class TurningPoints:
    """Points of Γ1 that follow its bends: ``numerics.chord_turning`` (a point manager, ``__call__(b)``).

    θ(b) is the largest turning of a chord of b (`chord_turning`), θ0 that of Γ1(0)
    with its points spaced as the run spaces them (`mode`) and M0 its number of chords.
    After every step:

    * the points are spaced as usual (by `mode` at M0, when `every_step`; else they
      stay as (27) moved them), while that placement has θ ≤ ``factor · θ0``;
    * when it has not (a notch closing to a slit, a tip sharpening: equal arcs at M0
      no longer resolve the bend), the points are placed by curvature (equal parts of
      ∫ (1 + |κ| L/π) ds, `redistribute`), as many as keep θ within [θ0 / factor,
      factor · θ0]: M' = max(M0, ⌈M θ / θ0⌉), grown until θ ≤ factor · θ0;
    * and back to the usual spacing at M0 once that would turn by at most θ0 again (the
      bend has relaxed; between θ0 and factor · θ0 the curvature spacing is kept, so
      that M does not go back and forth).

    The refinement is local: on the keyhole (``examples/keyhole.toml``, M0 = 48 and 64)
    the curvature spacing keeps M0 points through the slit, where equal arcs in
    proportion would need 569 (from M0 = 64). Three-bumps turns by at most 1.57 θ0 on
    equal arcs (M0 = 48…144) and keeps them at f = 2.

    Parameters
    ----------
    b_initial : Boundary
        Γ1(0).
    factor : float
        > 1.
    mode : {"arclength", "curvature"}
        The usual spacing.
    curve, weight
        As in `redistribute`.
    every_step : bool
        Whether the usual spacing re-places the points every step (else they move by (27)).
    """

    def __init__(self, b_initial, factor=1.5, mode="arclength", curve="quintic", weight=1.0, every_step=True):
        b_initial = _as_boundary(b_initial)
        self.mode, self.curve, self.weight = _check_mode(mode), _check_curve(curve), _check_weight(weight)
        self.factor, self.every_step, self.M0 = float(factor), bool(every_step), b_initial.M
        b0 = redistribute(b_initial, None, mode, curve, weight) if every_step else b_initial
        # A straight Γ1(0) turns nowhere: then a chord may turn as much as a semicircle's at M0.
        self.theta0 = max(float(chord_turning(b0, curve).max()), np.pi / self.M0)
        self.bent = False  # whether the points follow a bend (placed by curvature)

    def _usual(self, b):
        if b.M == self.M0 and not self.every_step:
            return b
        return redistribute(b, self.M0, self.mode, self.curve, self.weight)

    def _bend(self, b, M, even=None):
        """M points by curvature, or by arc length where the curve through uneven points would turn more
        (the paper's spline is parametrised by the point's index: it overshoots between uneven points);
        `even`: (the arc-length points at M, their turning) when the caller has them."""
        out = redistribute(b, M, "curvature", self.curve, self.weight)
        theta = float(chord_turning(out, self.curve).max())
        if even is None:
            points = redistribute(b, M, "arclength", self.curve, self.weight)
            even = points, float(chord_turning(points, self.curve).max())
        return (out, theta) if theta <= even[1] else even

    def __call__(self, b) -> tuple[Boundary, bool]:
        b = _as_boundary(b)
        usual = self._usual(b)
        theta = float(chord_turning(usual, self.curve).max())
        limit = (self.theta0 if self.bent else self.factor * self.theta0) * (1 + 1e-6)  # (the curve's own error)
        if theta <= limit:
            if self.bent:
                log.info("the bend has relaxed (largest turning %.3g rad on the usual points): M = %d -> %d",
                         theta, b.M, self.M0)
            self.bent = False
            return usual, usual is not b
        M = b.M if self.bent else self.M0
        # The usual points are the arc-length ones at M0 unless (27) moved them: then they serve _bend too.
        even = (usual, theta) if M == self.M0 and usual is not b and self.mode == "arclength" else None
        out, theta = self._bend(b, M, even)
        f, theta0 = self.factor, self.theta0
        for _ in range(3):  # the proportion, then again while the band does not hold
            if theta0 / f <= theta <= f * theta0 or (theta < theta0 / f and out.M == self.M0):
                break
            # At most 4x more per step and MAX_POINTS x M0 in all: a cusp forming would ask for ever more
            # (the step guard then stops the run, naming it).
            Mn = min(max(self.M0, math.ceil(out.M * theta / theta0 - 1e-9)), 4 * out.M, MAX_POINTS * self.M0)
            if Mn == out.M:
                break
            out, theta = self._bend(b, Mn)
        if not self.bent or out.M != b.M:
            log.info("Γ1 bends more than its points resolve: %d points (largest turning %.3g rad, target %.3g)",
                     out.M, theta, theta0)
        self.bent = True
        return out, True
