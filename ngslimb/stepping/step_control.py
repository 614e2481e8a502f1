"""Error control on the points A_i for the adaptive schemes (a mixin of the pairs).

A try of size h is accepted when its error norm is at most 1 (see :class:`StepControl`);
the step that follows is chosen by an I or PI controller.
"""

from __future__ import annotations

import math

import numpy as np

from ..curve.boundary import Boundary
from ..errors import BoundaryError, ParameterError, StepTooLarge
from .base import MIN_STEP_REL, RHS, check_first_step, check_positive

__all__ = ["StepControl", "RejectedTry"]


class RejectedTry(Exception):
    """A try that cannot be accepted whatever its error (an invalid stage, non-finite velocities)."""


class StepControl:
    """Error control on the points A_i for adaptive schemes (a mixin).

    Parameters
    ----------
    rtol, atol : float, optional
        Relative and absolute tolerances on the coordinates of A_i (defaults the
        class attributes ``rtol = 1e-5``, ``atol = 1e-7``).
    max_dt : float, optional
        Upper bound for every step (default none).
    controller : {"pi", "i"}, optional
        Step-size controller (default the class attribute ``controller``).

    Notes
    -----
    A try of size h is accepted when the scipy-style error norm

        ‖e‖ = RMS_j ( e_j / (atol + rtol · max(|y_j|, |ŷ_j|)) ) ≤ 1

    over all 2(M + 1) coordinates y_j of Aⁿ and ŷ_j of Aⁿ⁺¹, with e the scheme's
    error estimate (its x-components at A0 and AM are zero: the ends slide on the
    axis). The higher-order solution is kept (local extrapolation). With
    q = ``error_order`` and k = q + 1 the next step is
    h · min(max_factor, max(min_factor, factor)) with

    - ``"i"`` (HNW I §II.4, scipy): factor = safety · ‖e_n‖^(−1/k);
    - ``"pi"`` (Gustafsson 1991; Hairer & Wanner II §IV.2):
      factor = safety · ‖e_n‖^(−0.7/k) · ‖e_{n−1}‖^(0.4/k), ‖e_{n−1}‖ the norm of the
      last accepted step (at least 1e-4). The memory term damps the step-size
      oscillation of the "i" controller where the step is bounded by stability
      rather than accuracy (fast boundary relaxation), which costs rejections,
      i.e. wasted Stokes solves.

    A rejected try is retried with h · max(min_factor, safety · ‖e‖^(−1/k)); a
    try whose stage boundary is invalid (BoundaryError) or whose velocities are
    not finite is retried with h/2. After a rejection the accepted step does not
    propose a larger one. A step below ``1e-12 · max(1, |t|)`` fails.

    References
    ----------
    Hairer, Nørsett & Wanner, *Solving Ordinary Differential Equations I*, 2nd ed.,
    Springer 1993, §II.4 (error estimation and step size selection).
    Hairer & Wanner, *Solving Ordinary Differential Equations II*, 2nd ed.,
    Springer 1996, §IV.2 (PI step size control).
    Gustafsson, "Control theoretic techniques for stepsize selection in explicit
    Runge–Kutta methods", ACM Trans. Math. Softw. 17 (1991) 533–554.
    """

    adaptive = True
    # Defaults: at 1e-4 the controller, which sits on the stability boundary of a
    # stiff (capillary) run, leaves a saw-tooth of ~2 rtol in the points; 1e-5 makes
    # it 8x smaller for ~3 % more solves (examples/stability.py).
    rtol: float = 1e-5
    atol: float = 1e-7
    max_dt: float = math.inf
    controller: str = "pi"
    # scipy's (and HNW's) safety factor and bounds on the step ratio.
    safety = 0.9
    min_factor = 0.2
    max_factor = 10.0
    # Factor applied after an invalid stage or non-finite velocities: "halve or more".
    invalid_factor = 0.5

    def __init__(self, rhs: RHS, boundary: Boundary, t0: float = 0.0, dt: float = 1e-3, *,
                 t_end: float | None = None, rtol: float | None = None, atol: float | None = None,
                 max_dt: float | None = None, controller: str | None = None, max_chord_change: float | None = None,
                 first_step: str = "given"):
        super().__init__(rhs, boundary, t0, dt, t_end=t_end, max_chord_change=max_chord_change)
        self._init_control(rtol, atol, max_dt, controller, first_step)

    def _init_control(self, rtol, atol, max_dt, controller, first_step="given") -> None:
        # "auto": the first try is chosen on the first step (_choose_first); the given `dt` is not used.
        self._choose = check_first_step(first_step) == "auto"
        self.rtol = check_positive("numerics.rtol", self.rtol if rtol is None else rtol)
        self.atol = check_positive("numerics.atol", self.atol if atol is None else atol)
        self.max_dt = check_positive("numerics.max_dt", self.max_dt if max_dt is None else max_dt, allow_inf=True)
        controller = self.controller if controller is None else controller
        if controller not in ("i", "pi"):
            raise ParameterError(f"controller must be 'i' or 'pi', got {controller!r}")
        self.controller = controller
        self.dt = min(self.dt, self.max_dt)
        self._err_prev = 1.0

    def _proposal(self) -> float:
        # While the first try is still to be chosen, the given dt does not bound it.
        return math.inf if self._choose else self.dt

    def _choose_first(self, k1: np.ndarray, h_max: float) -> None:
        """Set the first try ``dt`` from the velocities k1 at the start (``first_step = "auto"``).

        Hairer, Nørsett & Wanner's starting step (§II.4), in the norm of the error
        control: with d0 = ‖y0‖, d1 = ‖k1‖, a trial Euler step h0 = 0.01 d0/d1 and
        d2 = ‖f(y0 + h0 k1) − k1‖ / h0, the first try is min(100 h0, (0.01 / max(d1, d2))^(1/(q+1))),
        q the error estimate's order: a step whose local error is about a hundredth of the
        tolerance, the controller taking it from there. One solve more than a given first
        try; a trial move that is not a valid boundary (a step far too large) halves h0.
        A given ``dt`` far below the step the tolerance allows costs a few steps of the
        controller's tenfold growth (three-bumps, curved P2 graded, M = 48, rk23 at 1e−3:
        13 steps from Δt = 1e−4, 9 from the chosen 7.8e−3) — but those small first steps
        also resolve the start more accurately than a loose rtol asks (there 6.1e−4 from the
        reference against 1.5e−3), which is why ``numerics.tol`` keeps the scene's ``dt``.
        """
        self._choose = False
        y = self.boundary.points

        def norm(v):  # the error control's norm, scaled at y
            return self._error_norm(v, y, y)

        d0, d1 = norm(y), norm(k1)
        h0 = 1e-6 if d0 < 1e-5 or d1 < 1e-5 else 0.01 * d0 / d1
        h0 = min(h0, h_max, self.max_dt)
        for _ in range(20):
            try:
                b1 = self._move(self.boundary, h0 * k1)
                break
            except (BoundaryError, StepTooLarge):
                h0 /= 2
        else:
            return  # no valid trial move: the given first try stays
        k2 = self.rhs(self.t + h0, b1, h0)
        if not np.all(np.isfinite(k2)):
            return
        d2 = norm(k2 - k1) / h0
        big = max(d1, d2)
        h1 = max(1e-6, h0 * 1e-3) if big <= 1e-15 else (0.01 / big) ** (1.0 / (self.error_order + 1))
        self.dt = min(100 * h0, h1, self.max_dt)

    def _error_norm(self, e: np.ndarray, y: np.ndarray, y_new: np.ndarray) -> float:
        e = np.array(e, dtype=float)
        e[[0, -1], 0] = 0.0
        scale = self.atol + self.rtol * np.maximum(np.abs(y), np.abs(y_new))
        return float(np.sqrt(np.mean((e / scale) ** 2)))

    def _growth(self, err: float) -> float:
        """Step ratio after an accepted try of error norm `err` ≤ 1."""
        if err == 0.0:
            return self.max_factor
        k = self.error_order + 1
        if self.controller == "pi":
            factor = self.safety * err ** (-0.7 / k) * self._err_prev ** (0.4 / k)
        else:
            factor = self.safety * err ** (-1.0 / k)
        return min(self.max_factor, max(self.min_factor, factor))

    def _controlled(self, h_max: float, attempt):
        """Tries of size ≤ h_max until one passes; ``attempt(h) -> (boundary, error norm, extra)``.

        `attempt` raises BoundaryError or RejectedTry for a try that is invalid whatever
        its error. Returns ``(success, message, h, extra)``; on success the new
        boundary and the next proposal ``dt`` are set.
        """
        t = self.t
        # A bound below the proposal (the caller landing on t_end) is used as it is.
        capped = h_max < self.dt
        h = min(self.dt, h_max)
        # Below the minimum step, a request is the rounding remnant of t_end − t:
        # one try of that size, not a failure.
        h_min = min(MIN_STEP_REL * max(1.0, abs(t)), h_max)
        rejected, reason = False, None
        while True:
            if h < h_min:
                return False, f"step size fell below {h_min:.3g} at t = {t:.6g} (last rejection: {reason})", 0.0, None
            try:
                b_new, err, extra = attempt(h)
            except StepTooLarge as exc:
                # Shortened to what the chords allow (the move is about proportional to h).
                reason = f"h = {h:.3g} {exc}"
                self.nrejected += 1
                rejected, h = True, h * self.safety * exc.factor
                continue
            except (BoundaryError, RejectedTry) as exc:
                what = "invalid stage boundary" if isinstance(exc, BoundaryError) else "rejected"
                reason = f"{what} for h = {h:.3g}: {exc}"
                self.nrejected += 1
                rejected, h = True, h * self.invalid_factor
                continue
            if err <= 1.0:
                break
            reason = f"error norm {err:.3g} > 1 for h = {h:.3g}"
            self.nrejected += 1
            rejected = True
            h *= max(self.min_factor, self.safety * err ** (-1.0 / (self.error_order + 1)))
        factor = self._growth(err)
        if rejected:
            factor = min(1.0, factor)
        proposal = h * factor
        if capped and not rejected and factor >= 1.0:
            # A step shortened by the caller that passed with margin says nothing
            # against the earlier proposal: keep it rather than shrink towards h.
            proposal = max(proposal, self.dt)
        self.dt = min(proposal, self.max_dt)
        self._err_prev = max(err, 1e-4)
        self.boundary = b_new
        return True, None, h, extra
