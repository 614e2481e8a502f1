"""Checks after every step that end a run before it goes wrong (besides Boundary's own).

Every boundary a run makes is validated by :class:`~ngslimb.boundary.Boundary`
(self-intersection, the ends on the axis, non-finite points), every mesh by
``ngslimb.meshing`` and every solution by ``ngslimb.stokes``. A guard here looks at a
valid state and says when it is about to become invalid; ``guards_for`` lists those
a scene's numerics ask for.
"""

from __future__ import annotations

from .boundary import Boundary

__all__ = ["Guard", "PinchOff", "guards_for"]


class Guard:
    """A check of each new state: ``check(boundary) -> message or None``."""

    def check(self, boundary: Boundary) -> str | None:
        raise NotImplementedError


class PinchOff(Guard):
    """A cut forming: two non-neighbouring parts of Γ1 ∪ Γ2 closer than `min_gap` chord lengths.

    The state is kept (it is valid, only about to pinch off); the run stops there.
    """

    def __init__(self, min_gap: float):
        self.min_gap = float(min_gap)

    def check(self, boundary: Boundary) -> str | None:
        gap = boundary.narrowest_gap()
        if gap.relative < self.min_gap:
            return (f"a cut is forming (pinch-off): {gap.describe(boundary.M)} "
                    f"(numerics.min_gap = {self.min_gap:g})")
        return None


def guards_for(numerics) -> tuple[Guard, ...]:
    """The guards of a scene's numerics section (a mapping of its keys)."""
    return (PinchOff(numerics["min_gap"]),) if numerics["min_gap"] > 0 else ()
