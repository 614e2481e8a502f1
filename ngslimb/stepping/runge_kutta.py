"""Explicit Runge–Kutta schemes as Butcher tables: Heun, SSP-RK3, RK4, and the embedded pairs RK23, RK45.

A scheme is its class attributes (``order``, ``A``, ``B``, ``C``; an embedded pair also
``E``, the error weights): :class:`ExplicitRungeKutta` steps any table, and
:class:`EmbeddedRungeKutta` adds the error control of :class:`~ngslimb.stepping.step_control.StepControl`.
"""

from __future__ import annotations

import numpy as np

from ..curve.boundary import Boundary
from .base import Integrator
from .step_control import RejectedTry, StepControl

__all__ = ["ExplicitRungeKutta", "Heun", "SSPRK3", "RK4", "EmbeddedRungeKutta", "BogackiShampine23",
           "DormandPrince45"]


class ExplicitRungeKutta(Integrator):
    """Fixed-step explicit Runge–Kutta method given by its Butcher tableau.

    Stage i is evaluated on ``boundary.moved(h Σ_j A[i, j] k_j)`` at time
    t + C[i] h, the new state is ``boundary.moved(h Σ_i B[i] k_i)``. Moving the
    ends back onto the axis is a linear projection that leaves the states on the
    axis unchanged, so applying it to every stage does not change the order.

    A subclass sets the class attributes ``A`` (s × s, strictly lower
    triangular), ``B`` (s,), ``C`` (s,), ``order`` and ``stages = s``.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray

    def _stages(self, h: float, k1: np.ndarray) -> tuple[np.ndarray, Boundary]:
        """Stage derivatives K (s, M + 1, 2) from k1, and the boundary of the last stage.

        Raises BoundaryError if a stage boundary is invalid, which includes a stage
        built from non-finite derivatives (its points are not finite).
        """
        b, t = self.boundary, self.t
        K = np.empty((len(self.B),) + b.points.shape)
        K[0] = k1
        bi = b
        for i in range(1, len(self.B)):
            bi = self._move(b, h * np.tensordot(self.A[i, :i], K[:i], axes=1))
            K[i] = self.rhs(t + self.C[i] * h, bi, h)
        return K, bi

    def _step_impl(self, h):
        K, _ = self._stages(h, self.rhs(self.t, self.boundary, h))
        # A non-finite stage derivative makes the new points non-finite, and
        # Boundary.moved raises BoundaryError for them: fixed-step runs fail there.
        self.boundary = self._move(self.boundary, h * np.tensordot(self.B, K, axes=(0, 0)))
        return True, None, h


class Heun(ExplicitRungeKutta):
    """Heun's method, the explicit trapezoidal rule: order 2, two solves a step.

    k1 = F(tⁿ, Aⁿ), k2 = F(tⁿ + Δt, Aⁿ + Δt k1), Aⁿ⁺¹ = Aⁿ + Δt (k1 + k2)/2:
    the Euler step (27) followed by a trapezoidal correction.

    References
    ----------
    Hairer, Nørsett & Wanner, *Solving Ordinary Differential Equations I*, 2nd ed.,
    Springer 1993, §II.1 (Heun 1900).
    """

    explicit_limit = 1.44
    name = "heun"
    order = 2
    stages = 2
    A = np.array([[0.0, 0.0], [1.0, 0.0]])
    B = np.array([0.5, 0.5])
    C = np.array([0.0, 1.0])


class SSPRK3(ExplicitRungeKutta):
    """Shu–Osher third-order strong-stability-preserving Runge–Kutta: three solves a step.

    In Shu–Osher form, with E(A) = A + Δt F(A) a forward Euler step (27),

        A⁽¹⁾ = E(Aⁿ),  A⁽²⁾ = ¾ Aⁿ + ¼ E(A⁽¹⁾),  Aⁿ⁺¹ = ⅓ Aⁿ + ⅔ E(A⁽²⁾),

    i.e. the Butcher tableau c = (0, 1, ½), a21 = 1, a31 = a32 = ¼, b = (⅙, ⅙, ⅔).
    Each stage is a convex combination of Euler steps, so any property the Euler
    step keeps under a step-size limit (here: a non-self-intersecting Γ1, to the
    extent Euler keeps it) is kept under the same limit.

    References
    ----------
    Shu & Osher, "Efficient implementation of essentially non-oscillatory
    shock-capturing schemes", J. Comput. Phys. 77 (1988) 439–471.
    """

    explicit_limit = 1.82
    name = "ssprk3"
    order = 3
    stages = 3
    A = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.25, 0.25, 0.0]])
    B = np.array([1 / 6, 1 / 6, 2 / 3])
    C = np.array([0.0, 1.0, 0.5])


class RK4(ExplicitRungeKutta):
    """The classical fourth-order Runge–Kutta method: four solves a step.

    c = (0, ½, ½, 1), a21 = a32 = ½, a43 = 1, b = (⅙, ⅓, ⅓, ⅙).

    References
    ----------
    Hairer, Nørsett & Wanner, *Solving Ordinary Differential Equations I*, 2nd ed.,
    Springer 1993, §II.1 (Kutta 1901).
    """

    explicit_limit = 2.06
    name = "rk4"
    order = 4
    stages = 4
    A = np.array([[0, 0, 0, 0], [0.5, 0, 0, 0], [0, 0.5, 0, 0], [0, 0, 1.0, 0]])
    B = np.array([1 / 6, 1 / 3, 1 / 3, 1 / 6])
    C = np.array([0.0, 0.5, 0.5, 1.0])


class EmbeddedRungeKutta(StepControl, ExplicitRungeKutta):
    """Adaptive explicit Runge–Kutta pair with error control on the points A_i (see `StepControl`).

    Parameters
    ----------
    rhs, boundary, t0, dt, t_end
        As for :class:`Integrator`; `dt` is the size of the first try (the
        scene's ``numerics.dt``).
    rtol, atol, max_dt, controller
        As for :class:`StepControl`.

    Notes
    -----
    The error estimate is e = h Σ E_i k_i, the difference of the embedded solutions.
    A subclass sets ``A``, ``B``, ``C`` (the higher-order solution), ``E``,
    ``order``, ``error_order``, ``stages`` and ``fsal``. The pairs here are FSAL
    (``fsal = True``: A[-1] = B, C[-1] = 1): the last stage is evaluated on the new
    state, and the new ``boundary`` is that very stage object, so a caller can match
    it with the solve done on it. Its derivative starts the next step only if
    ``boundary`` (and ``t``) are still those of the last stage (``is``); a caller
    that replaces ``boundary`` pays one more solve.
    """

    fsal: bool = False
    E: np.ndarray  # error weights b − b̂ (length of B)
    # (boundary, t, derivative) of the last stage of an FSAL step, or of a failed step's start.
    _cache: tuple[Boundary, float, np.ndarray] | None = None

    def _step_impl(self, h_max):
        b, t = self.boundary, self.t
        y = b.points
        # The derivative at the current state is reused only for the very object it
        # was computed on: a boundary replaced by the caller gets a fresh solve.
        if self._cache is not None and self._cache[0] is b and self._cache[1] == t:
            k1 = self._cache[2]
        else:
            k1 = self.rhs(t, b, min(self.dt, h_max))
            if not np.all(np.isfinite(k1)):
                return False, f"non-finite velocities on the current boundary at t = {t:.6g}", 0.0
            # Kept for a retry after a failed step, which leaves b and t as they are.
            self._cache = (b, t, k1)
        if self._choose:
            self._choose_first(k1, h_max)

        def attempt(h):
            K, b_last = self._stages(h, k1)
            if not np.all(np.isfinite(K[-1])):
                # Earlier non-finite stages already failed in Boundary.moved.
                raise RejectedTry("non-finite velocities at the last stage")
            b_new = b_last if self.fsal else self._move(b, h * np.tensordot(self.B, K, axes=(0, 0)))
            return b_new, self._error_norm(h * np.tensordot(self.E, K, axes=(0, 0)), y, b_new.points), K[-1]

        ok, message, h, k_last = self._controlled(h_max, attempt)
        if ok:
            self._cache = (self.boundary, t + h, k_last) if self.fsal else None
        return ok, message, h

    def step(self, dt: float | None = None, land_at: float | None = None) -> tuple[bool, str | None]:
        success, message = super().step(dt, land_at)
        # The cache was keyed on t + h; Integrator.step may have set t = t_end exactly.
        if success and self._cache is not None:
            self._cache = (self._cache[0], self.t, self._cache[2])
        return success, message


class BogackiShampine23(EmbeddedRungeKutta):
    """Bogacki–Shampine 3(2) pair, FSAL: three solves a step, order 3 with local extrapolation.

    c = (0, ½, ¾, 1); a21 = ½, a32 = ¾, a4j = b = (2/9, 1/3, 4/9, 0);
    b̂ = (7/24, 1/4, 1/3, 1/8) (order 2); E = b − b̂ = (5/72, −1/12, −1/9, 1/8).
    Cheaper per step than "rk45"; the better choice for loose tolerances.

    References
    ----------
    Bogacki & Shampine, "A 3(2) pair of Runge–Kutta formulas", Appl. Math. Lett. 2
    (1989) 321–325. Coefficients as in scipy's ``RK23``.
    """

    name = "rk23"
    order = 3
    error_order = 2
    stages = 3
    fsal = True
    A = np.array([
        [0, 0, 0, 0],
        [1 / 2, 0, 0, 0],
        [0, 3 / 4, 0, 0],
        [2 / 9, 1 / 3, 4 / 9, 0],
    ])
    B = np.array([2 / 9, 1 / 3, 4 / 9, 0])
    C = np.array([0, 1 / 2, 3 / 4, 1])
    E = np.array([5 / 72, -1 / 12, -1 / 9, 1 / 8])


class DormandPrince45(EmbeddedRungeKutta):
    """Dormand–Prince 5(4) pair (DOPRI5), FSAL: six solves a step, order 5 with local extrapolation.

    c = (0, 1/5, 3/10, 4/5, 8/9, 1, 1); the seventh stage is the new state, so
    its derivative starts the next step. E = b − b̂ with b̂ the fourth-order
    weights (HNW I Table 5.2).

    References
    ----------
    Dormand & Prince, "A family of embedded Runge–Kutta formulae", J. Comput.
    Appl. Math. 6 (1980) 19–26. Hairer, Nørsett & Wanner, *Solving Ordinary
    Differential Equations I*, 2nd ed., Springer 1993, §II.5, Table 5.2.
    Coefficients as in scipy's ``RK45``.
    """

    name = "rk45"
    order = 5
    error_order = 4
    stages = 6
    fsal = True
    A = np.array([
        [0, 0, 0, 0, 0, 0, 0],
        [1 / 5, 0, 0, 0, 0, 0, 0],
        [3 / 40, 9 / 40, 0, 0, 0, 0, 0],
        [44 / 45, -56 / 15, 32 / 9, 0, 0, 0, 0],
        [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0, 0, 0],
        [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656, 0, 0],
        [35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0],
    ])
    B = np.array([35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0])
    C = np.array([0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1, 1])
    E = np.array([-71 / 57600, 0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40])
