"""Exact solutions and checks that need no finite elements (SPEC §1, §4).

numpy only.
"""

from __future__ import annotations

import numpy as np

__all__ = ["semicircle_exact", "euler_semicircle_radius", "radial_error", "fitted_order"]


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


def fitted_order(x, err) -> float:
    """Least-squares slope p of log err against log x (err ≈ C x^p).

    Against a step or mesh size h it is the order of convergence; against a number
    of points M or of solves it is minus the order.
    """
    return float(np.polyfit(np.log(np.asarray(x, dtype=float)), np.log(np.asarray(err, dtype=float)), 1)[0])
