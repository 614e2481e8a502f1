"""The paper's cubic spline of Γ1 (SPEC §3) and the curvature formula of a plane curve.

The spline ξ ↦ (x(ξ), y(ξ)) through A0…AM on the uniform parameter ξ_i = i/M gives the
nodal curvatures κ_i of (24) and the normals ν_i of (27). numpy/scipy only.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np

__all__ = ["BoundarySpline", "plane_curvature"]


def plane_curvature(d1: np.ndarray, d2: np.ndarray) -> np.ndarray:
    """κ = (x'y'' − y'x'') / (x'² + y'²)^{3/2} of a parametrised plane curve, shape (...).

    Parameters
    ----------
    d1, d2 : ndarray, shape (..., 2)
        First and second derivatives (x', y') and (x'', y'') in any regular parameter.
        κ > 0 where the curve, walked counter-clockwise, turns left (Ω convex).
    """
    x1, y1, x2, y2 = d1[..., 0], d1[..., 1], d2[..., 0], d2[..., 1]
    return (x1 * y2 - y1 * x2) / (x1**2 + y1**2) ** 1.5


class BoundarySpline:
    """The paper's interpolating cubic spline of Γ1 (SPEC §3, section 4.1 of the paper).

    ξ ↦ (x(ξ), y(ξ)) with ξ_i = i/M on [0, 1], x natural (x'' = 0 at both ends),
    y clamped (y' = 0 at both ends: the curve leaves the axis at a right angle, (13)).

    Parameters
    ----------
    points : ndarray, shape (M + 1, 2)
        A0 … AM.

    Attributes
    ----------
    xi : ndarray, shape (M + 1,)
        The parameter values ξ_i = i/M.
    kappa : ndarray, shape (M + 1,)
        Curvature κ_i = κ(ξ_i), positive where Ω is convex.
    normal : ndarray, shape (M + 1, 2)
        Unit outward normal ν_i = (y', −x') / |(x', y')| at ξ_i, used in (27).
    tangent : ndarray, shape (M + 1, 2)
        Unit tangent τ_i = (−ν2, ν1), pointing from A0 towards AM.
    """

    def __init__(self, points: np.ndarray):
        P = np.asarray(points, dtype=float)
        M = len(P) - 1
        self._points = P
        self.xi = np.arange(M + 1) / M
        # κ_i and ν_i need only the spline's derivatives at the knots: two tridiagonal
        # solves (`_knot_derivatives`). The piecewise polynomials, for values between the
        # knots, are built when first asked for (`_x`, `_y`): a run on a moved mesh never
        # asks, and scipy's set-up of two CubicSplines cost 10x the arithmetic.
        d1, d2 = _knot_derivatives(P, 1.0 / M)
        self.kappa = plane_curvature(d1, d2)
        n = np.stack([d1[:, 1], -d1[:, 0]], axis=-1)
        self.normal = n / np.linalg.norm(n, axis=-1, keepdims=True)
        self.tangent = np.c_[-self.normal[:, 1], self.normal[:, 0]]

    @cached_property
    def _x(self):
        from scipy.interpolate import CubicSpline  # here: `ngslimb --help` need not load scipy.interpolate

        return CubicSpline(self.xi, self._points[:, 0], bc_type="natural")

    @cached_property
    def _y(self):
        from scipy.interpolate import CubicSpline

        return CubicSpline(self.xi, self._points[:, 1], bc_type=((1, 0.0), (1, 0.0)))

    def __call__(self, xi, nu: int = 0) -> np.ndarray:
        """Point (or derivative of order `nu`) of the spline at `xi`, shape (..., 2)."""
        return np.stack([self._x(xi, nu), self._y(xi, nu)], axis=-1)

    def curvature(self, xi) -> np.ndarray:
        """κ(ξ) = (x'y'' − y'x'') / (x'² + y'²)^{3/2} (:func:`plane_curvature`)."""
        return plane_curvature(self(xi, 1), self(xi, 2))

    def normal_at(self, xi) -> np.ndarray:
        """Unit outward normal (y', −x') / |(x', y')| at `xi`, shape (..., 2)."""
        x1, y1 = self._x(xi, 1), self._y(xi, 1)
        n = np.stack([y1, -x1], axis=-1)
        return n / np.linalg.norm(n, axis=-1, keepdims=True)


def _knot_derivatives(P: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """First and second derivatives at the knots of the paper's spline (x natural, y clamped with y' = 0).

    The knots' second derivatives m solve the spline's tridiagonal system on the uniform
    knots ξ_i = i h: m_{i−1} + 4 m_i + m_{i+1} = 6 Δ²f_i / h² inside; m = 0 at the ends for
    x (natural); 2 m_0 + m_1 = 6 Δf_0 / h² and m_{M−1} + 2 m_M = −6 Δf_{M−1} / h² for y
    (clamped, f' = 0). Then f'_i = Δf_i / h − h (2 m_i + m_{i+1}) / 6, and at the last knot
    f'_M = Δf_{M−1} / h + h (m_{M−1} + 2 m_M) / 6. The same numbers as scipy's CubicSpline
    with these end conditions, to round-off.

    Returns
    -------
    d1, d2 : ndarray, shape (M + 1, 2)
    """
    from scipy.linalg import solve_banded

    M = len(P) - 1
    df = np.diff(P, axis=0)  # (M, 2)
    rhs = np.zeros((M + 1, 2))
    rhs[1:-1] = 6.0 * np.diff(df, axis=0) / h**2
    band = np.zeros((2, 3, M + 1))  # per coordinate: super, main, sub diagonals
    band[:, 0, 1:] = 1.0
    band[:, 1, :] = 4.0
    band[:, 2, :-1] = 1.0
    # x natural: m_0 = m_M = 0.
    band[0, 0, 1] = band[0, 2, M - 1] = 0.0
    band[0, 1, [0, M]] = 1.0
    # y clamped at y' = 0.
    band[1, 1, [0, M]] = 2.0
    rhs[0, 1] = 6.0 * df[0, 1] / h**2
    rhs[M, 1] = -6.0 * df[M - 1, 1] / h**2
    m = np.empty((M + 1, 2))
    for k in range(2):
        m[:, k] = solve_banded((1, 1), band[k], rhs[:, k], check_finite=False)
    d1 = np.empty((M + 1, 2))
    d1[:-1] = df / h - h * (2.0 * m[:-1] + m[1:]) / 6.0
    d1[-1] = df[-1] / h + h * (m[-2] + 2.0 * m[-1]) / 6.0
    return d1, m
