"""The condition on the body wall Γ2 (``physics.body_wall``): the paper's free slip, or an attached base.

``BODY_WALLS`` is the registry.

- ``"slip"``: the paper's (10), v1 = 0 on Γ2 and no condition on v2: the bud slides
  freely along the body wall, and under growth its base spreads along it as fast as
  the flow takes it (the ends A0, AM move along the axis).
- ``"attached"``: the base is held to the wall, v = (0, r (y − y_m)) on Γ2 with
  r = ``physics.base_rate`` and y_m the middle of Γ2: the base grows at its own rate r
  about its middle, whatever the flow inside does (r = 0, the default: the ends do not
  move). Its length b(t) = b(0) e^{rt} exactly. The area still grows at ∫Ω S dx: v·ν = 0
  on Γ2 either way.

Both are Dirichlet conditions on the velocity: the fixed components are left out of
W_h (``fixed``), and a non-zero wall velocity enters as a lifting u_D (the linear
function above, exact in every velocity space), the system solved for v_h − u_D.
"""

from __future__ import annotations

from ..registry import Registry

__all__ = ["BodyWall", "Slip", "Attached", "BODY_WALLS"]


class BodyWall:
    """One condition on Γ2 (a registry entry).

    Attributes
    ----------
    name : str
        Its value of ``physics.body_wall``.
    fixed : str
        The velocity components it fixes on Γ2: ``"x"`` (v1) or ``"xy"`` (both).
    """

    name = ""
    fixed = "x"

    def refuses(self, base_rate: float) -> str | None:
        """Why this wall cannot take ``physics.base_rate = base_rate``, or None."""
        return None

    def lifting(self, domain, base_rate: float):
        """The velocity on Γ2 (a vector CoefficientFunction) where it is not zero, else None."""
        return None

    def __repr__(self) -> str:
        return f"<body wall {self.name}>"


class Slip(BodyWall):
    """(10): v1 = 0 on Γ2, the bud slides freely along the body wall (the paper's)."""

    name = "slip"
    fixed = "x"

    def refuses(self, base_rate: float) -> str | None:
        if base_rate != 0:
            return (f"physics.base_rate = {base_rate:g} needs physics.body_wall = \"attached\": under \"slip\" the "
                    "base spreads along the wall as the flow takes it")
        return None


class Attached(BodyWall):
    """v = (0, r (y − y_m)) on Γ2: the base held to the wall, growing at the rate r about its middle."""

    name = "attached"
    fixed = "xy"

    def lifting(self, domain, base_rate: float):
        if base_rate == 0:
            return None
        import ngsolve as ng

        P = domain.boundary.points
        y_m = 0.5 * (P[0, 1] + P[-1, 1])
        return ng.CoefficientFunction((0.0, base_rate * (ng.y - y_m)))


#: Conditions on the body wall by name (``physics.body_wall``).
BODY_WALLS = Registry("physics.body_wall", [Slip(), Attached()])
