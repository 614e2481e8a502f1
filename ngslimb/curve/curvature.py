"""Curves through the tracked points A0…AM: where κ in (24) and ν in (27) come from.

The paper takes the curvature and the normal of Γ1 from a cubic spline in the
uniform parameter ξ_i = i/M (SPEC §3), at the nodes only. This module puts every
such representation behind one interface, :class:`Curve`, so that a solver can ask
for κ, ν and τ anywhere on the curve: at A_i, or at the quadrature points of the
piece between A_i and A_{i+1}.

``CURVES`` maps names (for a scene's ``numerics.curvature``) to the classes; :func:`make_curve` looks
one up. Two are built in:

``"spline"`` — :class:`PaperSpline`
    The paper's cubic spline, exactly the numbers of
    :class:`~ngslimb.curve.boundary.BoundarySpline`. Curvature error O(M⁻²).
``"quintic"`` — :class:`QuinticSpline`
    A quintic spline in an arc-length parameter that is the periodic interpolant of
    Γ1 reflected across the axis. Curvature error O(M⁻⁴) on smooth outlines, also
    when the points are not evenly spaced.

Orders measured by ``examples/curvature_order.py`` on a half-ellipse (a = 1.5,
b = 1), M = 16…256: least-squares slope of the max error at the nodes / at interior
points of the pieces (u = 0.25, 0.5, 0.75) against M:

========== ============== ================= =================
curve      equal angles   smooth spacing    jittered spacing
========== ============== ================= =================
spline     2.0 / 2.0      2.0 / 2.0         none (error O(1))
quintic    4.2 / 4.2      4.1 / 4.1         3.8 / 3.65
========== ============== ================= =================

Both meet the axis at the right angle of (13): the quintic's end normals are
exactly (0, −1) at A0 and (0, 1) at AM; the paper's clamped y' = 0 gives them to
round-off (exactly on the semicircle). This module is numpy/scipy only.
"""

from __future__ import annotations

import numpy as np

from ..errors import BoundaryError
from ..registry import Registry
from .spline import BoundarySpline, plane_curvature

__all__ = ["Curve", "PaperSpline", "QuinticSpline", "CURVES", "make_curve"]

# Gauss–Legendre rule on [0, 1] for the length of one spline piece. The speed |r'|
# is smooth on a piece, so 6 points integrate it to ~h^12: far below the spline's
# own error, and the fixed-point parameter does not depend on this choice.
_GL_U, _GL_W = np.polynomial.legendre.leggauss(6)
_GL_U = 0.5 * (_GL_U + 1.0)
_GL_W = 0.5 * _GL_W


class Curve:
    """A curve through A0…AM, one parametric piece per chord (base class and protocol).

    Piece i (0 ≤ i < M) runs from A_i to A_{i+1} as its local parameter u goes from
    0 to 1. Every query takes ``(i, u)``; `i` (integers) and `u` (floats) broadcast
    against each other, so one call evaluates all quadrature points of all chords.

    Rules for a subclass (the rest is done here):

    1. set the class attribute `name` (its key in `CURVES`);
    2. build the representation in ``_fit(self)``, from ``self.points``
       (``_at_nodes`` may be overridden when κ_i, ν_i come out of the fit);
    3. return the derivative of order ``nu`` in {0, 1, 2} with respect to the
       subclass's own parameter in ``_derivative(self, i, u, nu)``, shape
       ``(..., 2)``. Curvature, normal and tangent do not depend on how the
       curve is parametrised, so any regular parameter will do;
    4. interpolate: the curve passes through A_i at u = 0 and A_{i+1} at u = 1.

    Parameters
    ----------
    points : array_like, shape (M + 1, 2)
        A0 … AM, counter-clockwise (the domain on the left), M ≥ 2.

    Attributes
    ----------
    name : str
        Registry key.
    points : ndarray, shape (M + 1, 2)
        The points, read-only.
    kappa : ndarray, shape (M + 1,)
        Curvature κ_i at A_i, positive where Ω is convex; enters (24).
    normal : ndarray, shape (M + 1, 2)
        Unit outward normal ν_i at A_i; the direction of motion in (27).
    tangent : ndarray, shape (M + 1, 2)
        Unit tangent τ_i = (−ν_i,2, ν_i,1) at A_i, pointing from A0 towards AM.

    Raises
    ------
    BoundaryError
        If the points do not have shape (M + 1, 2) with M ≥ 2, are not finite, or
        two consecutive points coincide.
    """

    name: str = ""

    def __init__(self, points):
        P = np.array(points, dtype=float, copy=True)
        if P.ndim != 2 or P.shape[1] != 2 or len(P) < 3:
            raise BoundaryError(f"a curve needs points of shape (M + 1, 2) with M >= 2, got {P.shape}")
        if not np.all(np.isfinite(P)):
            raise BoundaryError("curve points must be finite (no NaN or inf)")
        chords = np.linalg.norm(np.diff(P, axis=0), axis=1)
        if np.any(chords <= 1e-14 * chords.sum()):
            k = int(np.flatnonzero(chords <= 1e-14 * chords.sum())[0])
            raise BoundaryError(f"curve points A{k} and A{k + 1} coincide")
        P.setflags(write=False)
        self.points = P
        self._fit()
        self.kappa, self.normal = self._at_nodes()
        self.tangent = np.stack([-self.normal[:, 1], self.normal[:, 0]], axis=-1)

    @property
    def M(self) -> int:
        """Number of pieces (chords) of Γ1."""
        return len(self.points) - 1

    def _at_nodes(self) -> tuple[np.ndarray, np.ndarray]:
        """κ_i and ν_i at A0…AM; A_i is the start of piece i, AM the end of the last one."""
        M = self.M
        i, u = np.r_[np.arange(M), M - 1], np.r_[np.zeros(M), 1.0]
        return self.curvature(i, u), self.normal_at(i, u)

    # -- implemented by subclasses ----------------------------------------------------
    def _fit(self) -> None:
        raise NotImplementedError

    def _derivative(self, i: np.ndarray, u: np.ndarray, nu: int) -> np.ndarray:
        raise NotImplementedError

    # -- the common interface ---------------------------------------------------------
    def _args(self, i, u) -> tuple[np.ndarray, np.ndarray]:
        i = np.asarray(i)
        if i.dtype.kind not in "iu":
            raise TypeError(f"piece index i must be an integer (array), got dtype {i.dtype}")
        if i.size and (i.min() < 0 or i.max() >= self.M):
            raise IndexError(f"piece index out of range: the pieces are 0 … {self.M - 1}")
        return np.broadcast_arrays(i, np.asarray(u, dtype=float))

    def point(self, i, u) -> np.ndarray:
        """Point of piece `i` at local parameter `u`, shape (..., 2).

        Parameters
        ----------
        i : int or array_like of int
            Piece index, 0 ≤ i < M (the chord A_i A_{i+1}).
        u : float or array_like
            Local parameter; u = 0 gives A_i and u = 1 gives A_{i+1} exactly.
            Values outside [0, 1] extend the piece.
        """
        i, u = self._args(i, u)
        r = self._derivative(i, u, 0)
        # The representation interpolates; returning the stored points at u ∈ {0, 1}
        # removes the round-off, so code matching curve points to A_i can use ==.
        r = np.where((u == 0)[..., None], self.points[i], r)
        return np.where((u == 1)[..., None], self.points[np.minimum(i + 1, self.M)], r)

    def curvature(self, i, u) -> np.ndarray:
        """κ = (x'y'' − y'x'') / (x'² + y'²)^{3/2} of piece `i` at `u`, shape (...); enters (24).

        Positive where Ω is convex (the curve runs counter-clockwise). `i`, `u` as in `point`.
        """
        i, u = self._args(i, u)
        return plane_curvature(self._derivative(i, u, 1), self._derivative(i, u, 2))

    def normal_at(self, i, u) -> np.ndarray:
        """Unit outward normal ν = (y', −x') / |(x', y')| of piece `i` at `u`, shape (..., 2); used in (27)."""
        i, u = self._args(i, u)
        d1 = self._derivative(i, u, 1)
        n = np.stack([d1[..., 1], -d1[..., 0]], axis=-1)
        return n / np.linalg.norm(n, axis=-1, keepdims=True)

    def tangent_at(self, i, u) -> np.ndarray:
        """Unit tangent τ = (x', y') / |(x', y')| of piece `i` at `u`, from A0 towards AM, shape (..., 2)."""
        n = self.normal_at(i, u)
        return np.stack([-n[..., 1], n[..., 0]], axis=-1)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(M={self.M})"


class PaperSpline(Curve):
    """The paper's cubic spline (SPEC §3): :class:`~ngslimb.curve.boundary.BoundarySpline` as a `Curve`.

    ξ ↦ (x(ξ), y(ξ)), ξ_i = i/M, x natural (x'' = 0) and y clamped (y' = 0) at both
    ends; piece i is ξ = (i + u)/M. `kappa` and `normal` are the BoundarySpline's
    own arrays, `tangent` is computed from `normal` the same way, and `curvature`,
    `normal_at` call its methods, so the numbers are exactly the baseline's. Curvature error O(M⁻²) when the points
    are spaced smoothly; when they are not (spacing alternating between two values,
    say) the uniform ξ is a rough parameter and κ does not converge at all.

    These end conditions are those of a spline symmetric under the reflection
    x → −x (x odd, y even about each end), so this is also the periodic cubic of Γ1
    reflected across the axis, in the parameter ξ: :class:`QuinticSpline` is the
    same construction at degree 5 in an arc-length parameter.

    Parameters
    ----------
    points : array_like, shape (M + 1, 2)
        A0 … AM.

    Attributes
    ----------
    spline : BoundarySpline
        The wrapped spline.
    """

    name = "spline"

    def _fit(self) -> None:
        self.spline = BoundarySpline(self.points)

    def _at_nodes(self):
        return self.spline.kappa, self.spline.normal

    def _xi(self, i, u):
        return (i + u) / self.M

    def _derivative(self, i, u, nu):
        return self.spline(self._xi(i, u), nu)

    def curvature(self, i, u) -> np.ndarray:
        i, u = self._args(i, u)
        return self.spline.curvature(self._xi(i, u))

    curvature.__doc__ = Curve.curvature.__doc__

    def normal_at(self, i, u) -> np.ndarray:
        i, u = self._args(i, u)
        return self.spline.normal_at(self._xi(i, u))

    normal_at.__doc__ = Curve.normal_at.__doc__


class QuinticSpline(Curve):
    """Quintic interpolating spline in an arc-length parameter, symmetric about the axis.

    Γ1 and its mirror image in the axis (x → −x) form a closed curve. Where they
    meet, the mirror image keeps κ and flips dκ/ds, so when Γ1 meets the axis at a
    right angle (13) the closed curve has continuous tangent and curvature, one
    more derivative if dκ/ds = 0 there, and is smooth for an ellipse or a circle
    centred on the axis. This class is the periodic quintic spline interpolant of
    that closed curve (knots at the points and their mirror images), restricted to
    Γ1. Because the data are symmetric, the
    interpolant is too (x odd, y even about each end), and it is computed on Γ1
    alone as the quintic spline with end conditions

        x'' = x'''' = 0,   y' = y''' = 0   at A0 and AM,

    which is the same function (the conditions are what the symmetry imposes, and
    the interpolant is unique), costs half, and is symmetric to the last digit.
    y' = 0 is the right angle of (13): the end normals are exactly (0, ∓1). The
    paper's spline has the same end conditions at degree 3.

    The parameter s: chord length first, then one fixed-point step, s_i = the arc
    length of the chord-length spline from A0 to A_i (Gauss quadrature on each
    piece), and the spline is fitted again in that s. With points spaced smoothly
    along the curve (equal angles, or any smooth spacing) the step changes nothing
    measurable: chord length is already a smooth parameter and κ converges as M⁻⁴.
    With roughly spaced points chord length limits κ to O(M⁻²) (the parameter's
    own error), and the step restores nearly O(M⁻⁴) (measured 3.8 at the nodes,
    3.65 inside the pieces); a second step takes 25 % off the error at 50 % more
    cost and leaves the order as it is (``examples/curvature_order.py``).

    On outlines that are not smooth (the paper's three_bumps, whose curvature
    jumps where the flats meet the arcs) the interpolant rings near the jumps,
    decaying by a factor of about 2.3 per piece away from them (≈3.7 for the cubic).
    Where Γ1 does not meet the axis at a right angle, the y' = 0 condition bends
    it over the last pieces, as for the paper's spline.

    Parameters
    ----------
    points : array_like, shape (M + 1, 2)
        A0 … AM, M ≥ 2.

    Attributes
    ----------
    s : ndarray, shape (M + 1,)
        The parameter at A0 … AM; piece i is s = (1 − u) s_i + u s_{i+1}.
    """

    name = "quintic"
    #: Spline degree (odd: the end conditions take (degree − 1)/2 derivatives per end).
    degree = 5
    #: Fixed-point steps towards the spline's own arc length (see the class docstring).
    reparam = 1

    def _fit(self) -> None:
        P = self.points
        h = np.linalg.norm(np.diff(P, axis=0), axis=1)
        for step in range(self.reparam + 1):
            s = np.concatenate([[0.0], np.cumsum(h)])
            self._bspline = self._interpolant(s, P)
            if step < self.reparam:
                # Length of each piece of the current spline: (M, 6) Gauss points at once.
                sq = s[:-1, None] + _GL_U * h[:, None]
                speed = np.linalg.norm(self._bspline(sq, 1), axis=-1)
                h = (speed @ _GL_W) * h
        self.s = s

    def _interpolant(self, s: np.ndarray, P: np.ndarray):
        k = self.degree
        m = (k - 1) // 2
        # Odd derivatives of y and even ones of x vanish at a point of the mirror line.
        bx = [(2 * j + 2, 0.0) for j in range(m)]
        by = [(2 * j + 1, 0.0) for j in range(m)]
        from scipy.interpolate import BSpline, make_interp_spline  # here: `ngslimb --help` need not load it

        sx = make_interp_spline(s, P[:, 0], k=k, bc_type=(bx, bx))
        sy = make_interp_spline(s, P[:, 1], k=k, bc_type=(by, by))
        # Same data sites and degree give the same knots: one BSpline with two columns
        # evaluates x and y in one call.
        return BSpline(sx.t, np.stack([sx.c, sy.c], axis=-1), k, extrapolate=True)

    def _derivative(self, i, u, nu):
        # (1 − u) s_i + u s_{i+1} is s_i at u = 0 and s_{i+1} at u = 1 exactly, so the
        # end of piece i and the start of piece i + 1 evaluate the same point.
        s = (1.0 - u) * self.s[i] + u * self.s[i + 1]
        d = self._bspline(s, nu)
        if nu == 1:
            # y' = 0 at the ends by symmetry; remove the round-off so ν(A0) = (0, −1)
            # and ν(AM) = (0, 1) exactly, (13).
            end = (s == self.s[0]) | (s == self.s[-1])
            d[..., 1] = np.where(end, 0.0, d[..., 1])
        return d


#: Curve representations by name (for a scene's ``numerics.curvature``).
CURVES = Registry("numerics.curvature", [PaperSpline, QuinticSpline])


def make_curve(name, points) -> Curve:
    """The curve `name` through `points`.

    Parameters
    ----------
    name : str or Curve subclass
        A key of `CURVES`, or a `Curve` subclass to use as it is.
    points : array_like, shape (M + 1, 2)
        A0 … AM.

    Returns
    -------
    Curve

    Raises
    ------
    ParameterError
        If `name` is not a key of `CURVES` (the message lists the keys).
    """
    if isinstance(name, type) and issubclass(name, Curve):
        return name(points)
    return CURVES.lookup(name)(points)
