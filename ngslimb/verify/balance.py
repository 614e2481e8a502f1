"""Mass balance of one Stokes solution: (25) triangle by triangle, through Γ1, and pointwise.

The growth law div v = S (2) enters the discretisation as (25), ∫ div v_h q = ∫ S q
for every q of the pressure space Q_h. With q = 1 (in every Q_h here) it gives the
global balance ∫_Γ1 v_h·n ds = ∫_Ω S dx (w1 = 0 on Γ2), for every element. With a
discontinuous Q_h (``Element.discontinuous_pressure``) the indicator of a triangle
is in Q_h too, and the balance holds on every triangle; Scott–Vogelius has
div v_h ∈ Q_h, so div v_h = Π_Q S pointwise. These functions measure the three.

The area of the tracked polygon follows the motion (27) of its points, not the
flux: :func:`motion_area_rate` is the rate at which (27) changes it, to be compared
with ∫_Ω S dx. Its defect is the space part of a run's area balance, whatever the
pressure space; the time integrator adds its own.
"""

from __future__ import annotations

import numpy as np

__all__ = ["local_mass_balance", "flux_balance", "divergence_error", "motion_area_rate"]


def _S(physics, t: float):
    """S at time t as a CoefficientFunction (the physics' time parameter set to t)."""
    import ngsolve as ng

    physics.time.Set(t)
    return ng.CoefficientFunction(physics.S) if physics.S_is_constant else physics.S_cf()


def local_mass_balance(sol, physics, t: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """∫_K (div v_h − S) dx and ∫_K |S| dx on every triangle K of the solution's mesh.

    Parameters
    ----------
    sol : StokesSolution
    physics : Physics
        The physics it was solved with.
    t : float
        The time it was solved at (S may depend on it).

    Returns
    -------
    defect, scale : ndarray, shape (ntri,)
        The local defect of (25) and the size it is to be compared with.
    """
    import ngsolve as ng

    S = _S(physics, t)
    order = 2 * sol.spaces.order + 2  # div v_h times a smooth S, on curved cells too
    with sol.domain.in_place():
        mesh = sol.domain.mesh
        defect = ng.Integrate(ng.div(sol.velocity) - S, mesh, order=order, element_wise=True)
        scale = ng.Integrate(ng.sqrt(S * S), mesh, order=order, element_wise=True)
    return np.array(defect), np.array(scale)


def flux_balance(sol, physics, t: float = 0.0) -> float:
    """(∫_Γ1 v_h·n ds − ∫_Ω S dx) / ∫_Ω |S| dx: the global balance, round-off for every element."""
    import ngsolve as ng

    S = _S(physics, t)
    n = ng.specialcf.normal(2)
    order = 2 * sol.spaces.order + 2
    with sol.domain.in_place():
        mesh = sol.domain.mesh
        flux = ng.Integrate(sol.velocity * n, mesh.Boundaries("gamma1"), ng.BND, order=order)
        source = ng.Integrate(S, mesh, order=order)
        scale = ng.Integrate(ng.sqrt(S * S), mesh, order=order)
    return float((flux - source) / scale)


def divergence_error(sol, physics, t: float = 0.0) -> float:
    """‖div v_h − S‖_L2(Ω) / ‖S‖_L2(Ω): zero to round-off where div v_h = S pointwise."""
    import ngsolve as ng

    S = _S(physics, t)
    order = 2 * sol.spaces.order + 2
    with sol.domain.in_place():
        mesh = sol.domain.mesh
        e = ng.div(sol.velocity) - S
        err = ng.Integrate(e * e, mesh, order=order)
        ref = ng.Integrate(S * S, mesh, order=order)
    return float(np.sqrt(max(err, 0.0) / ref))


def motion_area_rate(points: np.ndarray, velocity: np.ndarray) -> float:
    """d|Ω_h|/dt of the polygon Γ1 ∪ Γ2 when each A_i moves with `velocity[i]`.

    The derivative of the shoelace formula over A0…AM; the closing segment on the axis
    adds nothing (x = 0 there, and the end points move along the axis).

    Parameters
    ----------
    points : ndarray, shape (M + 1, 2)
        A0…AM, counter-clockwise.
    velocity : ndarray, shape (M + 1, 2)
        dA_i/dt, e.g. (v_h(A_i)·ν_i) ν_i of (27).
    """
    P, V = np.asarray(points, float), np.asarray(velocity, float)
    x, y, u, w = P[:, 0], P[:, 1], V[:, 0], V[:, 1]
    return 0.5 * float(np.sum(u[:-1] * y[1:] + x[:-1] * w[1:] - u[1:] * y[:-1] - x[1:] * w[:-1]))
