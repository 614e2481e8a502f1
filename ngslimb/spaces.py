"""Finite element triples (velocity W_h, pressure Q_h, multiplier Λ_h on Γ1) by name.

``ELEMENTS`` maps a name to a function ``(mesh, order, curved) -> Spaces``. MINI is the
paper's choice (SPEC §3); Taylor–Hood Pk/Pk−1 with a Pk multiplier is ngslimb's own
(SPEC §5). In every triple w1 = 0 on Γ2 is built into W_h (``dirichletx``), and the
multiplier has no dofs at the corners A0, AM (the solver removes them).
"""

from __future__ import annotations

from dataclasses import dataclass

from .errors import ParameterError

__all__ = ["Spaces", "mini", "taylor_hood", "ELEMENTS", "make_spaces"]


@dataclass(frozen=True)
class Spaces:
    """The three spaces of (18)–(20) and their compound product.

    Attributes
    ----------
    V : ngsolve.FESpace
        Velocity, a VectorH1 space with w1 = 0 on Γ2 (W of SPEC §2).
    Q : ngsolve.FESpace
        Continuous pressure.
    L : ngsolve.FESpace
        Multiplier on Γ1 only (``definedon`` gamma1).
    X : ngsolve.FESpace
        V × Q × L.
    order : int
        Polynomial order of the velocity (1 + bubble for MINI).
    name : str
    """

    V: object
    Q: object
    L: object
    X: object
    order: int
    name: str

    @property
    def multiplier_order(self) -> int:
        """Polynomial order of Λ_h."""
        return self.L.globalorder


def mini(mesh, order: int | None = None, curved: bool = False) -> Spaces:
    """MINI: P1 + cubic bubble velocity, P1 pressure, P1 multiplier (SPEC §3)."""
    import ngsolve as ng

    if order not in (None, 1):
        raise ParameterError(f"numerics.order must be 1 for the MINI element, got {order!r}")
    V = ng.VectorH1(mesh, order=1, dirichletx="gamma2")
    V.SetOrder(ng.TRIG, 3)  # adds the cubic bubble on each triangle
    V.Update()
    Q = ng.H1(mesh, order=1)
    L = ng.H1(mesh, order=1, definedon=mesh.Boundaries("gamma1"))
    return Spaces(V, Q, L, V * Q * L, 1, "mini")


def taylor_hood(mesh, order: int | None = None, curved: bool = False) -> Spaces:
    """Taylor–Hood Pk / Pk−1 with a Pk multiplier on Γ1, k = 2 (default) or 3 (SPEC §5).

    k = 3 needs the curved boundary (``curved``): on the polygon a P3 multiplier has
    edge functions odd about the chord's midpoint, and ∫ (v·τ_h) λ ds = 0 against them
    forbids the exact semicircle velocity, whose v·τ_h is odd on every chord
    (measured: 6e-2 velocity error at M = 32).
    """
    import ngsolve as ng

    k = 2 if order is None else order
    if isinstance(k, bool) or not isinstance(k, int) or k not in (2, 3):
        raise ParameterError(f"numerics.order must be 2 or 3 for Taylor-Hood, got {order!r}")
    if k == 3 and not curved:
        raise ParameterError(
            "Taylor-Hood of order 3 needs a curved boundary: set numerics.curved = true "
            "(on the polygon a P3 multiplier excludes even the exact semicircle velocity)"
        )
    V = ng.VectorH1(mesh, order=k, dirichletx="gamma2")
    Q = ng.H1(mesh, order=k - 1)
    L = ng.H1(mesh, order=k, definedon=mesh.Boundaries("gamma1"))
    return Spaces(V, Q, L, V * Q * L, k, "taylor-hood")


ELEMENTS = {"mini": mini, "taylor-hood": taylor_hood}


def make_spaces(mesh, element: str = "mini", order: int | None = None, curved: bool = False) -> Spaces:
    """Look `element` up in ``ELEMENTS`` and build its spaces on `mesh` (curved: Γ1 is curved)."""
    try:
        make = ELEMENTS[element]
    except KeyError:
        raise ParameterError(f"numerics.element must be one of {sorted(ELEMENTS)}, got {element!r}") from None
    return make(mesh, order, curved)
