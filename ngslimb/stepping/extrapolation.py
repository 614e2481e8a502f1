"""Extrapolated Euler schemes ``ex2``, ``ex3`` and their adaptive pairs ``ex12``, ``ex23``.

Built from Euler steps alone (one step against two half steps; rows of 1, 2, 3 steps), so
they take a linearly implicit Euler step as well as an explicit one
(``linearly_implicit = True``): with semi-implicit surface tension they are its schemes of
order 2 and 3 (Deuflhard's LIMEX).
"""

from __future__ import annotations

import numpy as np

from .base import Integrator
from .step_control import StepControl

__all__ = ["Extrapolation", "Extrapolation2", "Extrapolation3", "AdaptiveExtrapolation",
           "AdaptiveExtrapolation12", "AdaptiveExtrapolation23"]


class Extrapolation(Integrator):
    """Richardson extrapolation of Euler steps (27): order p from p rows of Euler steps.

    Row j makes n_j Euler steps of size h/n_j from Aⁿ (the harmonic sequence
    n = 1, 2, …, p); the Aitken–Neville table

        T_{j,l} = T_{j,l−1} + (T_{j,l−1} − T_{j−1,l−1}) / (n_j / n_{j−l+1} − 1)

    gives T_{p,p}, of order p: the global error of Euler's method has an expansion in
    powers of h (Gragg), whose terms the table removes one by one. Because it is
    built from Euler steps alone, the same holds when each step is the linearly
    implicit Euler step of semi-implicit surface tension (a one-step method with an
    increment smooth in h, ``linearly_implicit = True``): this is the linearly
    implicit extrapolation method of Deuflhard (LIMEX), with the Stokes solve as the
    linear system. Its stability function on the negative real axis stays below 1 in
    modulus and tends to 0 (for p = 2: 2/(1 − z/2)² − 1/(1 − z)), so the large stable
    steps of semi-implicit Euler are kept. With an explicit Euler step it is an
    explicit scheme of order p (stability interval that of RK2, RK3).

    Cost per step: Σ n_j solves (3 for p = 2, 6 for p = 3); with a right-hand side
    that does not depend on the step size the first solve is shared by all rows
    (2 and 4: ``stages``).

    References
    ----------
    Hairer & Wanner, *Solving Ordinary Differential Equations II*, 2nd ed., Springer
    1996, §IV.9 (linearly implicit extrapolation). Deuflhard, "Recent progress in
    extrapolation methods for ordinary differential equations", SIAM Review 27 (1985)
    505–535.
    """

    linearly_implicit = True
    sequence: tuple = (1, 2)

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        # The order is the number of rows; the first solve is shared by all rows.
        cls.order = len(cls.sequence)
        cls.stages = 1 + sum(n - 1 for n in cls.sequence)

    def _euler_row(self, h: float, n: int, k0: np.ndarray | None) -> np.ndarray:
        """The points after n Euler steps of size h/n from the current state; k0: the first velocity."""
        b, H = self.boundary, h / n
        for m in range(n):
            F = k0 if m == 0 and k0 is not None else self.rhs(self.t + m * H, b, H)
            b = self._move(b, H * F)
        return b.points

    def _table(self, h: float, k0: np.ndarray | None) -> list[list[np.ndarray]]:
        """The Aitken–Neville table T[j][l] of point arrays."""
        seq = self.sequence
        T = []
        for j, n in enumerate(seq):
            row = [self._euler_row(h, n, k0)]
            for ell in range(1, j + 1):
                row.append(row[ell - 1] + (row[ell - 1] - T[j - 1][ell - 1]) / (n / seq[j - ell] - 1))
            T.append(row)
        return T

    def _first(self, h: float) -> np.ndarray | None:
        """The velocity at the current state, shared by all rows when the solve does not depend on h."""
        return None if self.rhs_uses_dt else self.rhs(self.t, self.boundary, h)

    def _step_impl(self, h):
        T = self._table(h, self._first(h))
        self.boundary = self._move(self.boundary, T[-1][-1] - self.boundary.points)
        return True, None, h


class Extrapolation2(Extrapolation):
    """Extrapolated Euler of order 2: 2 T_{2,1} − T_{1,1} (two half steps against one step)."""

    explicit_limit = 1.44
    name = "ex2"
    sequence = (1, 2)


class Extrapolation3(Extrapolation):
    """Extrapolated Euler of order 3, sequence 1, 2, 3."""

    explicit_limit = 1.82
    name = "ex3"
    sequence = (1, 2, 3)


class AdaptiveExtrapolation(StepControl, Extrapolation):
    """Extrapolated Euler with step control: T_{p,p} kept, ‖T_{p,p} − T_{p,p−1}‖ controlled.

    The difference estimates the error of T_{p,p−1}, of order p − 1
    (``error_order``); the step is chosen as for the embedded pairs (`StepControl`).
    An invalid Euler sub-step (BoundaryError) is a rejection.

    With linearly implicit steps on a stiff relaxation whose equilibrium moves, the
    estimate of the 2(1) pair is the Euler lag h|G'|/2 of T_{2,1} (T_{2,2} itself lags
    by O(|G'|/λ)), so it keeps h λ small at tight tolerances; the 3(2) pair's estimate
    T_{3,3} − T_{3,2} is O(|G'|/λ) there and takes steps several times longer
    (tests/test_integrators.py).

    Parameters
    ----------
    rhs, boundary, t0, dt, t_end
        As for :class:`Integrator`; `dt` is the size of the first try.
    rtol, atol, max_dt, controller
        As for :class:`StepControl`.
    """

    def _step_impl(self, h_max):
        b = self.boundary
        k0 = self._first(min(self.dt, h_max))
        if k0 is not None and not np.all(np.isfinite(k0)):
            return False, f"non-finite velocities on the current boundary at t = {self.t:.6g}", 0.0
        if self._choose:
            if k0 is None:  # a solve that depends on h (semi-implicit tension): the given first try
                self._choose = False
            else:
                self._choose_first(k0, h_max)

        def attempt(h):
            T = self._table(h, k0)
            b_new = self._move(b, T[-1][-1] - b.points)
            return b_new, self._error_norm(T[-1][-1] - T[-1][-2], b.points, b_new.points), None

        ok, message, h, _ = self._controlled(h_max, attempt)
        return ok, message, h


class AdaptiveExtrapolation12(AdaptiveExtrapolation):
    """Extrapolated Euler 2(1): order 2, error estimate T_{2,2} − T_{2,1}."""

    name = "ex12"
    error_order = 1
    sequence = (1, 2)


class AdaptiveExtrapolation23(AdaptiveExtrapolation):
    """Extrapolated Euler 3(2): order 3, error estimate T_{3,3} − T_{3,2}."""

    name = "ex23"
    error_order = 2
    sequence = (1, 2, 3)
