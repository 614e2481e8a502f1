"""Finite element triples (velocity W_h, pressure Q_h, multiplier Λ_h on Γ1) by name.

``ELEMENTS`` is the registry of ``numerics.element``. An entry knows its orders and
default, which geometry it needs, what it costs (unknowns per triangle), and how to
build its spaces on a mesh. MINI is the paper's (SPEC §3); Taylor–Hood Pk/Pk−1 with a
Pk multiplier is ngslimb's own (SPEC §5); both have a continuous pressure. The
conforming Crouzeix–Raviart element and Scott–Vogelius have a discontinuous (L2)
pressure, so that (25) holds on every triangle: ∫_K div v_h = ∫_K S, and for
Scott–Vogelius div v_h = Π S pointwise. Every triple builds w1 = 0 on Γ2 into W_h
(``dirichletx``), and w2 = 0 too for an attached base (``ngslimb.fem.body_wall``).

Two rules hold for every element (SPEC §3) and live here once:

* the multiplier has no dofs at the corners A0, AM (:func:`constraint_dofs`);
* the multiplier belongs to the M chords, whatever the mesh does. Where Netgen
  split a chord, the multiplier there is one polynomial of the element's multiplier
  degree in the chord parameter s, not one per mesh edge: its dofs on the split
  chord are tied to chord-wise master values (:func:`multiplier_ties`).

This module imports NGSolve only inside the functions that build spaces.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..mesh.chord_functions import ChordData
from ..registry import Registry

__all__ = [
    "Spaces",
    "Element",
    "Mini",
    "TaylorHood",
    "CrouzeixRaviart",
    "ScottVogelius",
    "ELEMENTS",
    "make_spaces",
    "constraint_dofs",
    "multiplier_ties",
    "Ties",
]


@dataclass(frozen=True)
class Spaces:
    """The three spaces of (18)–(20) and their compound product.

    Attributes
    ----------
    V : ngsolve.FESpace
        Velocity, a VectorH1 space with w1 = 0 on Γ2 (W of SPEC §2).
    Q : ngsolve.FESpace
        Pressure.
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

    @property
    def multiplier_offset(self) -> int:
        """Number of the first multiplier dof in X."""
        return self.V.ndof + self.Q.ndof


class Element:
    """One velocity/pressure/multiplier triple (a registry entry).

    Attributes
    ----------
    name : str
        Its value of ``numerics.element``.
    title : str
        Its name in messages.
    orders : tuple of int
        Velocity orders it has.
    default_order : int
        The order of ``numerics.order = 0``.
    whole_chords : bool
        Whether its meshes should keep every chord of Γ1 one mesh edge: the mesher
        then tries a freer grading before it accepts a mesh that splits chords (whose
        multiplier is then tied, see :func:`multiplier_ties`).
    split : str or None
        The refinement its meshes need (a key of ``meshing.SPLITS``), or None.
    discontinuous_pressure : bool
        Whether Q_h is discontinuous, so that (25) holds triangle by triangle.
    condense : bool
        Whether the solver eliminates its element-interior dofs before factorising
        (static condensation): where that was measured to pay.
    """

    name = ""
    title = ""
    orders: tuple = ()
    default_order = 1
    whole_chords = False
    split: str | None = None
    discontinuous_pressure = False
    condense = True

    def order_of(self, order: int | None) -> int:
        """The velocity order for ``numerics.order`` (0 or None: the default); ParameterError if it has none such."""
        k = self.default_order if order in (None, 0) else order
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k not in self.orders:
            raise ParameterError(
                f"numerics.order must be {' or '.join(map(str, self.orders))} for the {self.name} element "
                f"(0: {self.default_order}), got {order!r}"
            )
        return int(k)

    def refuses(self, order: int, curved: bool) -> str | None:
        """Why this element cannot run at `order` on this geometry, or None."""
        return None

    def geometry_order(self, order: int, curved: bool) -> int:
        """Order of the mesh geometry: 1 for the polygon, else max(velocity order, 2)."""
        return max(order, 2) if curved else 1

    def unknowns_per_triangle(self, order: int) -> float:
        """About how many unknowns a triangle brings (a planar mesh has nv ≈ ntri/2, ne ≈ 3 ntri/2)."""
        raise NotImplementedError

    def spaces(self, mesh, order: int, fixed: str = "x", axis: bool = False) -> Spaces:
        """The triple on `mesh`, the velocity components in `fixed` held on Γ2 (v1 alone: the paper's (10)),
        and v2 = 0 on the boundary ``"axis"`` if `axis` (a body of revolution, ``ngslimb.model.symmetry``)."""
        raise NotImplementedError

    def __repr__(self) -> str:
        return f"<element {self.name}>"


def _triple(element: Element, mesh, k: int, Q, bubble: bool = False, fixed: str = "x", axis: bool = False) -> Spaces:
    """The compound space of (18)–(25): Pk velocities (with the cubic bubble if asked),
    the pressure space `Q`, and the Pk multiplier on Γ1 only; the velocity components in
    `fixed` are Dirichlet dofs on Γ2 (``ngslimb.fem.body_wall``), v2 on the axis if `axis`."""
    import ngsolve as ng

    held = {c: ["gamma2"] for c in fixed}
    if axis:
        held.setdefault("y", []).append("axis")
    V = ng.VectorH1(mesh, order=k, **{f"dirichlet{c}": "|".join(names) for c, names in held.items()})
    if bubble:
        V.SetOrder(ng.TRIG, 3)  # adds the cubic bubble on each triangle
        V.Update()
    L = ng.H1(mesh, order=k, definedon=mesh.Boundaries("gamma1"))
    return Spaces(V, Q, L, V * Q * L, k, element.name)


def _h1_per_triangle(k: int) -> float:
    """Dofs of a scalar continuous Pk space per triangle: vertices + (k−1) per edge + interior."""
    return 0.5 + 1.5 * (k - 1) + (k - 1) * (k - 2) / 2 if k >= 1 else 0.0


class Mini(Element):
    """MINI: P1 + cubic bubble velocity, P1 pressure, P1 multiplier (SPEC §3).

    Inf-sup stable on any mesh (Arnold, Brezzi & Fortin 1984); the bubbles are
    condensed statically before the factorisation.
    """

    name = "mini"
    title = "MINI"
    orders = (1,)
    default_order = 1

    def unknowns_per_triangle(self, order: int) -> float:
        return 2 * (_h1_per_triangle(1) + 1) + _h1_per_triangle(1)

    def spaces(self, mesh, order: int = 1, fixed: str = "x", axis: bool = False) -> Spaces:
        import ngsolve as ng

        return _triple(self, mesh, 1, ng.H1(mesh, order=1), bubble=True, fixed=fixed, axis=axis)


class TaylorHood(Element):
    """Taylor–Hood Pk / Pk−1 with a Pk multiplier on Γ1, k = 2 (default) or 3 (SPEC §5).

    Inf-sup stable on meshes where no triangle has all its vertices on the boundary
    (Brezzi–Falk; Boffi 1994 for k ≥ 2). k = 3 needs the curved boundary: on the
    polygon a P3 multiplier has edge functions odd about the chord's midpoint, and
    ∫ (v·τ_h) λ ds = 0 against them forbids the exact semicircle velocity, whose
    v·τ_h is odd on every chord (measured: 6e-2 velocity error at M = 32).
    """

    name = "taylor-hood"
    title = "Taylor-Hood"
    orders = (2, 3)
    default_order = 2
    whole_chords = True

    def refuses(self, order: int, curved: bool) -> str | None:
        return _p3_multiplier_refusal(self, order, curved)

    def geometry_order(self, order: int, curved: bool) -> int:
        return order if curved else 1

    def unknowns_per_triangle(self, order: int) -> float:
        return 2 * _h1_per_triangle(order) + _h1_per_triangle(order - 1)

    def spaces(self, mesh, order: int = 2, fixed: str = "x", axis: bool = False) -> Spaces:
        import ngsolve as ng

        return _triple(self, mesh, order, ng.H1(mesh, order=order - 1), fixed=fixed, axis=axis)


def _p3_multiplier_refusal(element: Element, order: int, curved: bool) -> str | None:
    """Why a P3 multiplier cannot run on the polygon (see :class:`TaylorHood`), or None."""
    if order == 3 and not curved:
        return (
            f"numerics.order = 3 for {element.title} needs numerics.curved = true: on the polygon a P3 multiplier "
            "excludes even the exact semicircle velocity"
        )
    return None


def _global(space):
    """`space` with every dof coupled globally (none condensed statically), and returned."""
    import ngsolve as ng

    space.SetCouplingType(ng.IntRange(0, space.ndof), ng.COUPLING_TYPE.WIREBASKET_DOF)
    return space


class CrouzeixRaviart(Element):
    """Conforming Crouzeix–Raviart: P2 + cubic bubble velocity, discontinuous P1 pressure, P2 multiplier.

    Inf-sup stable on any triangulation (Crouzeix & Raviart 1973; Boffi, Brezzi & Fortin
    2013, §8.6.2): the bubble of a triangle controls the gradient of its linear
    pressure, the P2 edge functions the jumps of its mean. As Q_h holds the constant
    on each triangle, (25) gives ∫_K div v_h = ∫_K S on every triangle K (local mass
    balance). Velocity order 2 in H1, 3 in L2, as Taylor–Hood P2; the multiplier is
    the trace's degree 2 (SPEC §3). Nothing is condensed: eliminating the bubbles
    (with the linear part of the pressure, whose local block with them is
    invertible) makes UMFPACK's factorisation slower beyond M ≈ 40 (measured on the
    half-ellipse: 1.6 s against 0.58 s at M = 128; 14 against 19 ms at M = 32).
    """

    name = "crouzeix-raviart"
    title = "Crouzeix-Raviart"
    orders = (2,)
    default_order = 2
    whole_chords = True
    discontinuous_pressure = True
    condense = False

    def geometry_order(self, order: int, curved: bool) -> int:
        return 2 if curved else 1

    def unknowns_per_triangle(self, order: int) -> float:
        return 2 * (_h1_per_triangle(2) + 1) + 3

    def spaces(self, mesh, order: int = 2, fixed: str = "x", axis: bool = False) -> Spaces:
        import ngsolve as ng

        return _triple(self, mesh, 2, ng.L2(mesh, order=1), bubble=True, fixed=fixed, axis=axis)


class ScottVogelius(Element):
    """Scott–Vogelius Pk / discontinuous Pk−1 on the Alfeld split mesh, Pk multiplier, k = 2 (default) or 3.

    Each triangle of Netgen's mesh is split at its barycentre into three
    (``split = "alfeld"``); on such meshes the pair is inf-sup stable for k ≥ 2 in 2D
    (Arnold & Qin 1992; Qin 1994; Guzmán & Neilan 2018): no vertex is singular, so
    div maps the velocities onto all of Q_h = the discontinuous Pk−1. Hence
    div v_h = Π_Q S pointwise on straight triangles (S itself when it lies in Q_h),
    and on every triangle ∫_K div v_h = ∫_K S. On curved triangles (``curved =
    true``: the split mesh is curved like any other) div v_h is no longer a
    polynomial; the local balance ∫_K div v_h = ∫_K S still holds, the pointwise one
    holds on the straight interior triangles only. The pressure is not condensed
    (nothing local controls it); P3's interior velocity dofs are. Costs about 4.7×
    the unknowns of Taylor–Hood P2 on the same macro mesh (k = 2). k = 3 needs the
    curved geometry, for the multiplier's sake (see :class:`TaylorHood`).
    """

    name = "scott-vogelius"
    title = "Scott-Vogelius"
    orders = (2, 3)
    default_order = 2
    whole_chords = True
    split = "alfeld"
    discontinuous_pressure = True

    def refuses(self, order: int, curved: bool) -> str | None:
        return _p3_multiplier_refusal(self, order, curved)

    def geometry_order(self, order: int, curved: bool) -> int:
        return order if curved else 1

    def unknowns_per_triangle(self, order: int) -> float:
        # Per triangle of the macro mesh: its split adds a vertex, 3 edges, 2 triangles.
        k = order
        v_dofs = 1.5 + (k - 1) * 4.5 + 3 * (k - 1) * (k - 2) / 2
        return 2 * v_dofs + 3 * k * (k + 1) / 2

    def spaces(self, mesh, order: int = 2, fixed: str = "x", axis: bool = False) -> Spaces:
        import ngsolve as ng

        return _triple(self, mesh, order, _global(ng.L2(mesh, order=order - 1)), fixed=fixed, axis=axis)


#: The elements by name (``numerics.element``).
ELEMENTS = Registry("numerics.element", [Mini(), TaylorHood(), CrouzeixRaviart(), ScottVogelius()])


def make_spaces(mesh, element: str = "mini", order: int | None = None, curved: bool = False) -> Spaces:
    """Look `element` up in ``ELEMENTS`` and build its spaces on `mesh` (curved: Γ1 is curved)."""
    el = ELEMENTS.lookup(element)
    k = el.order_of(order)
    reason = el.refuses(k, curved)
    if reason:
        raise ParameterError(reason)
    return el.spaces(mesh, k)


# -- the multiplier's dofs: corners and split chords -----------------------------------------


@dataclass(frozen=True)
class Ties:
    """Multiplier dofs of split chords, written through chord-wise master values.

    The solution vector is u = E y with E the identity on the free dofs plus these
    entries: dof ``rows[j]`` gets ``weights[j]`` times master ``cols[j]``. A master
    below ``ndof`` is that free dof of X (a chord end A_i); from ``ndof`` on, it is
    one of ``nextra`` extra unknowns (the interior modes of a split chord).
    """

    rows: np.ndarray
    cols: np.ndarray
    weights: np.ndarray
    ndof: int
    nextra: int


def _mult_dofs(sp: Spaces, vertices) -> np.ndarray:
    """X-dof of the multiplier at each mesh vertex (H1 numbers vertex dofs as the vertices)."""
    return sp.multiplier_offset + np.asarray(vertices, dtype=np.int64)


def constraint_dofs(sp: Spaces, domain):
    """Free dofs of X without the corner multipliers, and the ties of split chords.

    Returns
    -------
    free : ngsolve.BitArray
    ties : Ties or None
        None when every chord is one mesh edge.
    """
    import ngsolve as ng

    free = ng.BitArray(sp.X.FreeDofs())
    M = domain.boundary.M
    # The ends of the mesh's Γ1 (A0 and AM; the tip A_M/2 and AM of a body of revolution, where v2 = 0 holds already).
    corners = _mult_dofs(sp, [domain.vertex_of[domain.first], domain.vertex_of[M]])
    for d in corners:
        free.Clear(int(d))
    ties = multiplier_ties(sp, domain, corners) if len(domain.inserted) else None
    if ties is not None:
        for d in np.unique(ties.rows):
            free.Clear(int(d))
    return free, ties


def _chord_modes(k: int, parity: np.ndarray) -> list[np.ndarray]:
    """Per-chord coefficients in t = 2s − 1 of the functions :func:`multiplier_ties` interpolates.

    First the hats of the chord ends with even index (on chord i: 1 − s if i is even,
    else s; continuous, 1 at every even A_i and 0 at the odd ones), then those of the
    odd ends, then the interior modes s(1 − s) (2s − 1)^(l−1), l = 1 … k − 1, which
    vanish at every A_i. Each is continuous along Γ1, so its interpolant is exact.
    """
    M = len(parity)
    even = np.where(parity[:, None] == 0, [0.5, -0.5], [0.5, 0.5])
    odd = np.where(parity[:, None] == 0, [0.5, 0.5], [0.5, -0.5])
    modes = [even, odd]
    for ell in range(1, k):
        # s(1 − s) = (1 − t²)/4, times t^(l−1)
        c = np.zeros(ell + 2)
        c[ell - 1] += 0.25
        c[ell + 1] -= 0.25
        modes.append(np.broadcast_to(c, (M, ell + 2)).copy())
    return modes


def _mode_values(k: int, s: np.ndarray) -> np.ndarray:
    """The chord functions of :func:`multiplier_ties` at positions s: (start hat, end hat, modes), shape (k + 1, n)."""
    out = [1 - s, s]
    out += [s * (1 - s) * (2 * s - 1) ** (ell - 1) for ell in range(1, k)]
    return np.array(out)


def multiplier_ties(sp: Spaces, domain, corners) -> Ties:
    """Tie the multiplier on split chords to one polynomial per chord (SPEC §3).

    On a chord that Netgen split into several mesh edges, Λ_h is restricted to the
    continuous functions that are polynomials of the multiplier's degree k in the
    chord parameter s: the hats of its two ends (linear in s) and k − 1 interior
    modes s(1 − s)(2s − 1)^(l−1), so the constraint space is the one of the unsplit
    chord. At the vertices Netgen inserted these are their values at the vertex's s;
    the edge dofs (k ≥ 2) come from interpolating the functions into the multiplier
    space (``Set`` with ``dual=True``: exact for polynomials on straight edges). For
    MINI (k = 1) this is the linear interpolant (1 − s) λ_i + s λ_{i+1} at the
    inserted vertices.

    Parameters
    ----------
    sp : Spaces
    domain : MeshedDomain
    corners : ndarray of int
        X-dofs of the multiplier at A0 and AM (never masters: the multiplier is 0 there).

    Returns
    -------
    Ties
    """
    k = sp.multiplier_order
    off = sp.multiplier_offset
    edge_rows, edge_values = _edge_ties(sp, domain, k) if k > 1 else ({}, None)
    end_dof = _mult_dofs(sp, domain.vertex_of)
    rows, cols, weights = [], [], []
    nextra = 0
    for i in np.unique(domain.inserted_chord):
        on = domain.inserted_chord == i
        vr, vw = off + domain.inserted[on], _mode_values(k, domain.inserted_s[on])
        er = edge_rows.get(int(i), np.zeros(0, dtype=np.int64))
        r = np.concatenate([vr, er])
        w = vw if not len(er) else np.hstack([vw, _edge_weights(edge_values, er - off, i)])
        for m, end in enumerate((i, i + 1)):
            if end_dof[end] not in corners:  # the multiplier is 0 at A0 and AM
                rows.append(r), cols.append(np.full(len(r), end_dof[end])), weights.append(w[m])
        for ell in range(1, k):
            rows.append(r), cols.append(np.full(len(r), sp.X.ndof + nextra)), weights.append(w[1 + ell])
            nextra += 1
    return Ties(_cat(rows, np.int64), _cat(cols, np.int64), _cat(weights, float), sp.X.ndof, nextra)


def _edge_ties(sp: Spaces, domain, k: int):
    """The edge dofs of the multiplier on each split chord, and the chord functions' values at them.

    Returns ``({chord: X-dofs}, values)`` with values[m] the interpolant of chord function m
    (m = 0, 1: the hats of the even and the odd chord ends; m ≥ 2: the interior modes).
    """
    import ngsolve as ng


    mesh, off, nv = domain.mesh, sp.multiplier_offset, domain.nv
    split = np.zeros(domain.boundary.M, dtype=bool)
    split[np.unique(domain.inserted_chord)] = True
    rows_of = {}
    for el, chord in zip(mesh.Elements(ng.BND), domain.element_chord, strict=True):
        if chord >= 0 and split[chord]:
            rows_of.setdefault(int(chord), set()).update(off + d for d in sp.L.GetDofNrs(el) if d >= nv)
    cfs = ChordData(domain).cfs(*_chord_modes(k, np.arange(domain.boundary.M) % 2))
    gf = ng.GridFunction(sp.L)
    values = []
    for cf in cfs:
        gf.Set(cf, definedon=mesh.Boundaries("gamma1"), dual=True)
        values.append(gf.vec.FV().NumPy().copy())
    return {c: np.array(sorted(r), dtype=np.int64) for c, r in rows_of.items()}, values


def _edge_weights(values, local: np.ndarray, chord: int) -> np.ndarray:
    """(start hat, end hat, modes) at the edge dofs `local` of `chord`, from the interpolated chord functions."""
    start, end = (values[0], values[1]) if chord % 2 == 0 else (values[1], values[0])
    return np.array([start[local], end[local]] + [v[local] for v in values[2:]])


def _cat(parts: list, dtype) -> np.ndarray:
    return np.concatenate(parts).astype(dtype) if parts else np.zeros(0, dtype)
