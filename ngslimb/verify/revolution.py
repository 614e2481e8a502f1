"""Exact solutions of a bud of revolution (``shape.symmetry = "axisymmetric"``).

- :func:`hemisphere_exact`: uniform growth of a hemisphere on the body wall. With
  ∇·v = S (a volume source) the flow v = (S/3)(x, y) is uniform dilation, the
  pressure p = γκ = 2γ/R (the paper's skin) and the radius R0 e^{St/3}; the volume
  2πR³/3 grows at S times itself.
- :func:`sphere_mode_rate`: a sphere of radius R perturbed to R (1 + ε P_l(cos θ))
  (S = 0) relaxes as ε' = −σ_l ε, with (from Lamb's general solution of Stokes flow
  inside a sphere, ψ ∝ (A r^l + B r^{l+2}) in each solid harmonic)

      the paper's skin (v·τ = 0, p = γκ):   σ_l = γ/(μR) · l (l − 1)(l + 2) / ((l + 1)(2l + 3)),
      the free surface (σν = −γκν):         σ_l = γ/(μR) · l (l + 2)(2l + 1) / (2 (2l² + 4l + 3)),

  with κ = 2/R + ε (l − 1)(l + 2) P_l / R. l = 2: 8/21 and 20/19 (the latter is the
  drop in vacuum of Taylor and Rallison's relaxation rate with the outer viscosity
  taken to 0). A hemisphere on the slip wall is half a sphere mirrored in it: its
  modes are the even l, at the same rates. Both tend to l/2 (a flat layer's γk/2μ) for
  large l; their 2D analogues are (n − 1)/2 and n/2 (``ngslimb.fem.skin``).
- a manufactured solution of the r-weighted problem on the unit hemisphere
  (:func:`meridian_mms`): in the meridian half-disc, with r = y,

      v = (1 − x² − y²)(x y², x² y) + (x, y)/3,    p = 2 + x (1 − x² − y²),

  so that v1 = 0 on the wall x = 0, v2 = 0 on the axis y = 0 (v2 odd and v1 even in y:
  a smooth field of revolution), v is radial on the unit circle (v·τ = 0, (8)) and p = 2
  = γκ there with γ = 1 (9). Its source is S = ∇·v = ∂x v1 + ∂y v2 + v2/y, and its body
  force makes the strong form of the curl–div equations hold,

      f = μ (ω/y + ∂y ω, −∂x ω) − (4/3) μ ∇S + ∇p,    ω = ∂x v2 − ∂y v1 = 2xy (y² − x²)

  (the curl of the azimuthal vorticity ω e_θ of a field of revolution, minus the
  −μ∇(∇·v) of −μΔv = μ curl curl v − μ∇(∇·v), minus the (μ/3)∇S that the paper's skin
  adds to (24)). The data enter through ``physics.S`` and ``physics.f`` alone.
"""

from __future__ import annotations

import numpy as np
from numpy.polynomial import legendre

__all__ = ["hemisphere_exact", "meridian_mms", "sphere_mode_rate", "legendre_amplitude"]


def hemisphere_exact(t, R0: float = 1.0, S: float = 2.0, gamma: float = 1.0) -> dict:
    """The hemisphere growing uniformly at time(s) `t`.

    Returns
    -------
    dict
        ``R`` = R0 e^{St/3}, ``p`` = 2γ/R, ``vn`` = S R / 3 on Γ1, ``volume`` = 2πR³/3, each
        shaped like `t`.
    """
    t = np.asarray(t, dtype=float)
    R = R0 * np.exp(S * t / 3)
    return {"R": R, "p": 2 * gamma / R, "vn": S * R / 3, "volume": 2 * np.pi * R**3 / 3}


def meridian_mms(mu: float = 1.0) -> dict:
    """The manufactured solution of the module docstring (μ constant, γ = 1, the unit hemisphere).

    Returns
    -------
    dict
        ``S`` and ``f`` (formulas in x, y for ``physics.S`` and ``physics.f``), and
        ``velocity(x, y)``, ``pressure(x, y)``: the exact solution for numbers or
        CoefficientFunctions (``ngsolve.x``, ``ngsolve.y``).
    """
    m = repr(float(mu))
    # S = a (2x² + y²) − 4x²y² + 1 with a = 1 − x² − y², expanded.
    S = "1 + 2*x**2 + y**2 - 2*x**4 - 7*x**2*y**2 - y**4"
    dS = ("(4*x - 8*x**3 - 14*x*y**2)", "(2*y - 14*x**2*y - 4*y**3)")
    curl = ("(8*x*y**2 - 4*x**3)", "(6*x**2*y - 2*y**3)")  # (ω/y + ∂y ω, −∂x ω)
    grad_p = ("(1 - 3*x**2 - y**2)", "(-2*x*y)")
    f = tuple(f"{m}*{c} - 4/3*{m}*{d} + {g}" for c, d, g in zip(curl, dS, grad_p, strict=True))

    def velocity(x, y):
        a = 1 - x * x - y * y
        return (a * x * y * y + x / 3, a * x * x * y + y / 3)

    def pressure(x, y):
        return 2 + x * (1 - x * x - y * y)

    return {"S": S, "f": f, "velocity": velocity, "pressure": pressure}


def sphere_mode_rate(ell: int, skin: str = "paper", R: float = 1.0, mu: float = 1.0, gamma: float = 1.0) -> float:
    """σ_l of the module docstring: the decay rate of the shape mode P_l(cos θ) of a sphere (S = 0).

    Parameters
    ----------
    ell : int
        The mode l, ≥ 2 (l = 1 is a translation, l = 0 would change the volume).
    skin : str
        "paper" or "free-surface" (``numerics.skin``).
    """
    l = ell  # noqa: E741 (the degree's usual name)
    if l < 2:
        raise ValueError(f"shape modes of a sphere start at l = 2, got {l}")
    if skin == "paper":
        c = l * (l - 1) * (l + 2) / ((l + 1) * (2 * l + 3))
    elif skin == "free-surface":
        c = l * (l + 2) * (2 * l + 1) / (2 * (2 * l * l + 4 * l + 3))
    else:
        raise ValueError(f"unknown skin {skin!r}")
    return c * gamma / (mu * R)


def legendre_amplitude(points: np.ndarray, values: np.ndarray, ell: int) -> float:
    """The P_l(cos θ) coefficient of data on the upper half of an axisymmetric outline.

    (2l + 1) ∫_0^{π/2} f(θ) P_l(cos θ) sin θ dθ, θ the angle of A_i from the axis, by Simpson's
    rule over the points A_{M/2} … A_M (the coefficient of an even mode over the sphere).
    """
    from scipy.integrate import simpson

    P = np.asarray(points, dtype=float)
    half = slice((len(P) - 1) // 2, None)
    theta = np.arctan2(P[half, 1], P[half, 0])
    f = np.asarray(values, dtype=float)[half]
    return float((2 * ell + 1) * simpson(f * legendre.Legendre.basis(ell)(np.cos(theta)) * np.sin(theta), x=theta))
