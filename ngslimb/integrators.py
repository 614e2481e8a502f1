"""Time integrators for the boundary motion dA_i/dt = (v_h(A_i)·ν_i) ν_i (12), (27).

The state is the array of points A0…AM. A right-hand side ``rhs(t, boundary)``
returns the point velocities, shape (M + 1, 2); each call is one remesh and one
Stokes solve. An integrator is a subclass of :class:`Integrator` that writes only
``_step_impl``; the base class keeps the time, the counters and the status, and
puts A0 and AM back on the axis after every step. ``INTEGRATORS`` maps names to
classes. This module does not import NGSolve.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from .boundary import Boundary
from .errors import ParameterError

__all__ = ["Integrator", "ForwardEuler", "INTEGRATORS", "get_integrator"]

RHS = Callable[[float, Boundary], np.ndarray]


class Integrator:
    """Base class of boundary integrators (after scipy's ``OdeSolver``).

    Parameters
    ----------
    rhs : callable ``rhs(t, boundary) -> ndarray (M + 1, 2)``
        Velocity of each tracked point.
    boundary : Boundary
        Γ1 at `t0`.
    t0 : float
        Initial time.
    dt : float
        Step size Δt > 0.

    Attributes
    ----------
    t : float
        Current time.
    boundary : Boundary
        Current Γ1.
    nsteps, nsolves : int
        Steps taken and right-hand-side evaluations (Stokes solves).
    order : int
        Order of accuracy (class attribute).

    Notes
    -----
    Rules for a subclass: implement ``_step_impl(self) -> (success, message)`` that
    advances ``self.boundary`` by ``self.dt`` using ``self.rhs``; do not touch
    ``self.t`` or the counters; stage boundaries built with ``Boundary.moved`` are
    validated, so an invalid stage raises BoundaryError.
    """

    order: int = 1

    def __init__(self, rhs: RHS, boundary: Boundary, t0: float = 0.0, dt: float = 1e-3):
        if not isinstance(dt, (int, float)) or isinstance(dt, bool) or not np.isfinite(dt) or dt <= 0:
            raise ParameterError(f"numerics.dt must be a positive number, got {dt!r}")
        self._rhs = rhs
        self.boundary = boundary
        self.t = float(t0)
        self.dt = float(dt)
        self.nsteps = 0
        self.nsolves = 0

    def rhs(self, t: float, boundary: Boundary) -> np.ndarray:
        """Evaluate the point velocities (counts one solve)."""
        self.nsolves += 1
        return self._rhs(t, boundary)

    def step(self, dt: float | None = None) -> tuple[bool, str | None]:
        """Advance by one step of size `dt` (default ``self.dt``)."""
        if dt is not None:
            self.dt = float(dt)
        success, message = self._step_impl()
        if success:
            self.t += self.dt
            self.nsteps += 1
        return success, message

    def _step_impl(self) -> tuple[bool, str | None]:
        raise NotImplementedError


class ForwardEuler(Integrator):
    """Forward Euler (27): A_iⁿ⁺¹ = A_iⁿ + Δt (v_hⁿ(A_iⁿ)·ν_i) ν_i."""

    order = 1

    def _step_impl(self):
        F = self.rhs(self.t, self.boundary)
        self.boundary = self.boundary.moved(self.dt * F)
        return True, None


INTEGRATORS = {"euler": ForwardEuler}


def get_integrator(integrator) -> type[Integrator]:
    """An Integrator subclass from a name in ``INTEGRATORS`` or the class itself."""
    if isinstance(integrator, type) and issubclass(integrator, Integrator):
        return integrator
    try:
        return INTEGRATORS[integrator]
    except (KeyError, TypeError):
        raise ParameterError(f"numerics.integrator must be one of {sorted(INTEGRATORS)}, got {integrator!r}") from None
