"""Exact solutions: the expanding semicircle, exact curves and a manufactured solution (SPEC §4).

The expanding semicircle (SPEC §4.1) is exact for every element: :func:`semicircle_exact`,
and forward Euler's own radius :func:`euler_semicircle_radius`. Its velocity is linear and
lies in every velocity space, so it cannot measure spatial accuracy (SPEC §4.3). This
module also holds what can:

- the half-ellipse x = a cos θ, y = b sin θ, θ ∈ [−π/2, π/2], as an exact boundary
  representation (:class:`ExactEllipse`) with its closed-form curvature
  (:func:`kappa_exact`) and closest-point parameter (:func:`closest_theta`);
- a manufactured solution of (6)–(11) on the unit semicircle (:func:`mms_velocity`,
  :func:`mms_S`, :func:`mms_pressure`, :func:`mms_force`), whose data enter through
  S, f and γ alone, with no extra boundary terms.

The manufactured functions take ``(x, y, lib)``, `lib` a module with ``cos``, ``sin``
and ``exp``: numpy for numbers, ``ngsolve`` (with ``x, y = ngsolve.x, ngsolve.y``) for
CoefficientFunctions. Only :func:`mms_coefficients` imports NGSolve.
"""

from __future__ import annotations

import numpy as np

from ..curve.curvature import Curve

__all__ = [
    "semicircle_exact", "euler_semicircle_radius", "radial_error",
    "ExactEllipse", "kappa_exact", "closest_theta", "ellipse_points",
    "mms_velocity", "mms_S", "mms_pressure", "mms_force", "mms_coefficients",
]


# The half-ellipse
def kappa_exact(theta, a: float = 1.0, b: float = 1.0):
    """Curvature of the ellipse (a cos θ, b sin θ) at parameter θ.

    κ(θ) = a b / (a² sin²θ + b² cos²θ)^{3/2}, positive (the ellipse is convex, SPEC §1);
    a = b = R gives 1/R.

    Parameters
    ----------
    theta : array_like
        Parameter θ (radians).
    a, b : float
        Semi-axes along x and y.

    Returns
    -------
    ndarray or float
        κ, shaped like `theta`.
    """
    return a * b / (a**2 * np.sin(theta) ** 2 + b**2 * np.cos(theta) ** 2) ** 1.5


def closest_theta(p, theta, a: float = 1.0, b: float = 1.0, steps: int = 6) -> np.ndarray:
    """θ of the ellipse point closest to each point p, by Newton steps from `theta`.

    The distance |e(θ) − p| is stationary where (e(θ) − p)·e'(θ) = 0; Newton on that
    from a start close to the answer (a curve point is off the ellipse by the
    interpolation error only) converges quadratically.

    Parameters
    ----------
    p : array_like, shape (n, 2)
        Points near the ellipse.
    theta : array_like, shape (n,)
        Starting parameters, e.g. interpolated along the chord.
    a, b : float
        Semi-axes along x and y.
    steps : int
        Newton steps.

    Returns
    -------
    ndarray, shape (n,)
    """
    theta = np.asarray(theta, dtype=float)
    for _ in range(steps):
        c, s = np.cos(theta), np.sin(theta)
        r = np.c_[a * c, b * s] - p
        d1 = np.c_[-a * s, b * c]
        d2 = np.c_[-a * c, -b * s]
        f = np.einsum("ij,ij->i", r, d1)
        df = np.einsum("ij,ij->i", d1, d1) + np.einsum("ij,ij->i", r, d2)
        theta = theta - f / df
    return theta


def ellipse_points(theta, a: float = 1.0, b: float = 1.0) -> np.ndarray:
    """Boundary points (a cos θ_i, b sin θ_i) with the end points put exactly on x = 0.

    Parameters
    ----------
    theta : array_like, shape (M + 1,)
        Increasing from −π/2 to π/2.
    a, b : float
        Semi-axes along x and y.

    Returns
    -------
    ndarray, shape (M + 1, 2)
        A0…AM; cos(±π/2) is 6e−17, not 0, and Γ1's ends must lie on the axis (SPEC §3).
    """
    theta = np.asarray(theta, dtype=float)
    P = np.c_[a * np.cos(theta), b * np.sin(theta)]
    P[[0, -1], 0] = 0.0
    return P


class ExactEllipse(Curve):
    """The exact ellipse (a cos θ, b sin θ) as a boundary representation; a = b is a circle.

    Piece i is θ = −π/2 + π (i + u) / M, so the points must be the equal-angle points of
    ``shapes.half_ellipse(M, a, b)`` (or ``shapes.semicircle(M, a)`` when a = b). Its κ
    is :func:`kappa_exact` and its ν the exact normal, for the surface-tension term of
    (24) and the reference normal velocity v·ν.

    Parameters
    ----------
    points : array_like, shape (M + 1, 2)
        The equal-angle points A0…AM.
    a, b : float
        Semi-axes along x and y.

    Raises
    ------
    ValueError
        If the interior points are not the equal-angle points of this ellipse.
    """

    name = "exact"

    def __init__(self, points, a: float = 1.0, b: float = 1.0):
        self.a, self.b = float(a), float(b)
        super().__init__(points)

    def _fit(self) -> None:
        theta = -np.pi / 2 + np.pi * np.arange(self.M + 1) / self.M
        P = np.c_[self.a * np.cos(theta), self.b * np.sin(theta)]
        # The end points are on the axis by construction (x = 0 set exactly), so only
        # the interior ones tell whether the points belong to this ellipse.
        if np.abs(P[1:-1] - self.points[1:-1]).max() > 1e-12 * max(self.a, self.b):
            raise ValueError("ExactEllipse needs the equal-angle points of the ellipse")

    def _derivative(self, i, u, nu):
        th = -np.pi / 2 + np.pi * (i + u) / self.M
        c, s = np.cos(th), np.sin(th)
        # Derivatives in θ, not in u: κ, ν and τ do not depend on the parametrisation.
        if nu == 0:
            return np.stack([self.a * c, self.b * s], axis=-1)
        if nu == 1:
            return np.stack([-self.a * s, self.b * c], axis=-1)
        return np.stack([-self.a * c, -self.b * s], axis=-1)


# Manufactured solution on the unit semicircle
def mms_velocity(x, y, lib=np):
    """Manufactured velocity v = h (x, y), h = cos(x) e^{y/2}.

    Radial, so v·τ = 0 on the unit circle (8); v1 = 0 on x = 0 (10); h is even in x,
    so ∂v2/∂x − ∂v1/∂y = y h_x − x h_y = 0 on x = 0 (11).

    Parameters
    ----------
    x, y : float, ndarray or CoefficientFunction
    lib : module
        Provides cos, sin, exp: numpy, or ngsolve.

    Returns
    -------
    tuple
        (v1, v2).
    """
    h = lib.cos(x) * lib.exp(y / 2)
    return h * x, h * y


def mms_S(x, y, lib=np):
    """Growth rate S = ∇·v = e^{y/2} [(2 + y/2) cos x − x sin x] of :func:`mms_velocity`, (7).

    Above 0.2 on the unit half disc, so S ≥ 0 as the model asks (SPEC §1).

    Parameters
    ----------
    x, y : float, ndarray or CoefficientFunction
    lib : module
        numpy or ngsolve.
    """
    return lib.exp(y / 2) * ((2 + y / 2) * lib.cos(x) - x * lib.sin(x))


def mms_pressure(x, y, lib=np, gamma: float = 1.0):
    """Manufactured pressure p = γ + (1 − x² − y²) sin(x + 2y).

    On the unit circle p = γ = γκ (κ = 1), the condition (9); with (8) this is the
    natural condition p − μ ∇·v + μS = γκ of the curl–div form (21), so no boundary term
    is added to (24).

    Parameters
    ----------
    x, y : float, ndarray or CoefficientFunction
    lib : module
        numpy or ngsolve.
    gamma : float
        Surface tension γ.
    """
    return gamma + (1 - x**2 - y**2) * lib.sin(x + 2 * y)


def mms_force(x, y, lib=np, mu: float = 1.0):
    """Body force f = −μΔv + ∇p − (μ/3)∇S of (6), with v, p, S the manufactured ones.

    The solver adds (μ/3)∇S to f itself (24), so this is the `f` to give it. Closed forms
    (E = e^{y/2}, c = cos x, s = sin x):

        Δv = E (−2s − (3/4) x c,  c (1 − (3/4) y)),
        ∇p = −2 (x, y) sin(x + 2y) + (1 − x² − y²) cos(x + 2y) (1, 2),
        ∇S = E (−(3 + y/2) s − x c,  (3/2 + y/4) c − (x/2) s).

    ∇p does not depend on γ, so neither does f.

    Parameters
    ----------
    x, y : float, ndarray or CoefficientFunction
    lib : module
        numpy or ngsolve.
    mu : float
        Viscosity μ.

    Returns
    -------
    tuple
        (f1, f2).
    """
    E, c, s = lib.exp(y / 2), lib.cos(x), lib.sin(x)
    lap = (E * (-2 * s - 0.75 * x * c), E * c * (1 - 0.75 * y))
    g, dg = lib.sin(x + 2 * y), lib.cos(x + 2 * y)
    w = 1 - x**2 - y**2
    grad_p = (-2 * x * g + w * dg, -2 * y * g + 2 * w * dg)
    grad_S = (E * (-(3 + y / 2) * s - x * c), E * ((1.5 + y / 4) * c - 0.5 * x * s))
    return tuple(-mu * L + P - mu / 3 * G for L, P, G in zip(lap, grad_p, grad_S, strict=True))


def mms_coefficients(mu: float = 1.0, gamma: float = 1.0) -> dict:
    """The manufactured solution as NGSolve CoefficientFunctions of ``ngsolve.x, ngsolve.y``.

    Parameters
    ----------
    mu, gamma : float
        Viscosity μ and surface tension γ.

    Returns
    -------
    dict
        ``velocity`` (vector CF), ``S``, ``pressure``, ``force`` (vector CF).
    """
    import ngsolve as ng

    x, y = ng.x, ng.y
    return {
        "velocity": ng.CF(mms_velocity(x, y, ng)),
        "S": mms_S(x, y, ng),
        "pressure": mms_pressure(x, y, ng, gamma=gamma),
        "force": ng.CF(mms_force(x, y, ng, mu=mu)),
    }


def semicircle_exact(t, R0: float = 1.0, S: float = 2.0, gamma: float = 1.0) -> dict:
    """The expanding semicircle of SPEC §4.1 at time(s) `t`.

    R(t) = R0 e^{S t/2}, v = (S x/2, S y/2), p = γ/R(t), ω = 0.

    Returns
    -------
    dict
        ``R`` (radius), ``p`` (pressure), ``vn`` (normal velocity S R / 2 on Γ1),
        ``area`` (π R²/2), each shaped like `t`.
    """
    t = np.asarray(t, dtype=float)
    R = R0 * np.exp(S * t / 2)
    return {"R": R, "p": gamma / R, "vn": S * R / 2, "area": np.pi * R**2 / 2}


def euler_semicircle_radius(R0: float, S: float, dt: float, N: int) -> float:
    """The radius forward Euler (27) gives exactly on the semicircle: R0 (1 + SΔt/2)^N (SPEC §4.3)."""
    return R0 * (1 + S * dt / 2) ** N


def radial_error(points: np.ndarray, R: float) -> float:
    """max_i | |A_i| − R | for points of shape (M + 1, 2)."""
    return float(np.abs(np.linalg.norm(points, axis=1) - R).max())
