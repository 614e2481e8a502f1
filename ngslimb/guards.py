"""Checks after every step that end a run before it goes wrong (besides Boundary's own).

Every boundary a run makes is validated by :class:`~ngslimb.boundary.Boundary`
(self-intersection, the ends on the axis, non-finite points), every mesh by
``ngslimb.meshing`` and every solution by ``ngslimb.stokes``. A guard here looks at a
valid state and says when it is about to become invalid; ``guards_for`` lists those
a scene's numerics ask for.
"""

from __future__ import annotations

from .boundary import Boundary

__all__ = ["Guard", "PinchOff", "StepCollapse", "guards_for"]


class Guard:
    """A check of each new state: ``check(boundary, stepper=None) -> message or None``.

    `stepper` is the run's integrator after the step (its ``t``, ``last_dt``, ``t_end``,
    ``adaptive``), for the guards that look at the time stepping.
    """

    def check(self, boundary: Boundary, stepper=None) -> str | None:
        raise NotImplementedError


class PinchOff(Guard):
    """A cut forming: two non-neighbouring parts of Γ1 ∪ Γ2 closer than `min_gap` chord lengths.

    The state is kept (it is valid, only about to pinch off); the run stops there.
    """

    def __init__(self, min_gap: float):
        self.min_gap = float(min_gap)

    def check(self, boundary: Boundary, stepper=None) -> str | None:
        gap = boundary.narrowest_gap()
        if gap.relative < self.min_gap:
            return (f"a cut is forming (pinch-off): {gap.describe(boundary.M)} "
                    f"(numerics.min_gap = {self.min_gap:g})")
        return None


class StepCollapse(Guard):
    """An adaptive step that has collapsed: at its size the run would need more than
    `max_steps` more steps to reach t_end.

    Where the step control keeps shrinking the step (a cusp forming, a curvature the
    points no longer resolve), a run would otherwise grind on for hours without a
    word. It stops with the step, the time, and where the curvature is largest, the
    state kept. Fixed-step runs are never stopped by it: their step is the user's.
    """

    def __init__(self, curve: str = "spline", max_steps: float = 2e5):
        self.curve = curve
        self.max_steps = float(max_steps)

    def check(self, boundary: Boundary, stepper=None) -> str | None:
        if stepper is None or not getattr(stepper, "adaptive", False) or not stepper.last_dt or stepper.t_end is None:
            return None
        left = (stepper.t_end - stepper.t) / stepper.last_dt
        if left <= self.max_steps:
            return None
        import numpy as np

        kappa = np.abs(boundary.curve(self.curve).kappa)
        i = int(np.argmax(kappa))
        x, y = boundary.points[i]
        return (f"the adaptive step has collapsed to {stepper.last_dt:.2g} ({left:.2g} more steps to t_end = "
                f"{stepper.t_end:g}); max |κ| = {kappa[i]:.3g} at A_{i} ({x:.4g}, {y:.4g}): a cusp may be forming "
                "there")


def guards_for(numerics) -> tuple[Guard, ...]:
    """The guards of a scene's numerics section (a mapping of its keys): the pinch-off check
    (``min_gap`` > 0) and the collapse of an adaptive step (always)."""
    guards = (PinchOff(numerics["min_gap"]),) if numerics["min_gap"] > 0 else ()
    return guards + (StepCollapse(numerics["curvature"]),)
