"""What body the outline is a section of (``shape.symmetry``): a planar bud, or a bud of revolution.

``SYMMETRIES`` is the registry.

- ``"planar"`` (the paper's): Ω is the section of a slab, every integral of (18)–(25)
  is over the plane, |Ω| is an area.
- ``"axisymmetric"``: the bud is the body swept by Ω about its proximodistal axis,
  the line y = 0 (the x axis, normal to the body wall). The outline A0 … AM is the
  whole meridian section, symmetric about the axis (A_{M−i} the mirror image of A_i,
  M even, the tip A_{M/2} on the axis); it is tracked, managed and drawn whole, and
  its points stay mirror images of each other. Only the half y ≥ 0 is meshed and
  solved: Γ1 is A_{M/2} … AM, Γ2 the wall from AM down to the axis, and the axis
  itself is a third boundary ``"axis"`` with v2 = v_r = 0 on it (the flow of a body
  of revolution without swirl crosses it nowhere). In the cylindrical coordinates
  (z, r) = (x, y), with dV = 2π r dr dz, every integral of (18)–(25) is weighted by
  r (the 2π drops out) and

      ∇·v = ∂v1/∂x + ∂v2/∂y + v2/y,      ε(v):ε(w) gains (v2/y)(w2/y),

  the curl is the 2D one (the azimuthal vorticity), and κ in p = γκ is the total
  curvature of the surface, the meridian curvature κ_m plus the azimuthal ν_y / y
  (→ κ_m at the tip, so 2κ_m there). Growth ∇·v = S is a volume source: a
  hemisphere of radius R0 grows as R0 e^{St/3} (``ngslimb.verify.exact``), and |Ω|
  is the volume 2π ∫∫ y dA.

Each entry knows the geometry (which points the mesh has, the boundary pieces that
close Γ1, |Ω|), the weights of the weak form, and what it cannot run with.
"""

from __future__ import annotations

import math

import numpy as np

from ..curve.boundary import Boundary, mirror_gap, mirrored
from ..curve.placement import redistribute
from ..errors import ParameterError
from ..registry import Registry

__all__ = ["Symmetry", "Planar", "Axisymmetric", "SYMMETRIES", "symmetry_of"]


class Symmetry:
    """One kind of body (a registry entry of ``shape.symmetry``).

    Attributes
    ----------
    name : str
    measure_name : str
        What |Ω| is: "area" or "volume".
    weighted : bool
        Whether the integrals are weighted by r = y.
    """

    name = ""
    measure_name = "area"
    weighted = False
    solid = False  # solved in three dimensions (``ngslimb.simulation.surface_scene``)
    coordinates = ("x", "y")  # what its formulas may read

    # -- geometry (numpy) ------------------------------------------------------------
    def check(self, points: np.ndarray) -> str | None:
        """Why these points cannot be this body's outline, or None."""
        return None

    def symmetrized(self, boundary):
        """`boundary` made exactly this body's (its own points where there is nothing to do)."""
        return boundary

    def managed(self, manage, curve: str, spacing: str = "arclength"):
        """The point management of a run of this body: `manage` (``b -> (b, changed)``, or None) as it is."""
        return manage

    def admissible_M(self, M: int) -> int:
        """The nearest M at or above `M` that this body's outline can have."""
        return int(M)

    def first(self, M: int) -> int:
        """The first point A_k of the mesh's Γ1 (0: all of them)."""
        return 0

    def measure(self, points: np.ndarray) -> float:
        """|Ω| of the outline A0 … AM closed by the wall."""
        x, y = points[:, 0], points[:, 1]
        return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))

    def closing(self, points: np.ndarray, n_axis: int) -> list[tuple[str, np.ndarray]]:
        """The boundary pieces that close the mesh's Γ1, from its last point back to its first.

        Returns ``[(name, vertices)]``: each piece's boundary name and its vertices, both
        ends included, split into equal edges (Γ2 into `n_axis` of them for the whole wall).
        """
        yb, yt = points[0, 1], points[-1, 1]
        y = yt + (yb - yt) * np.arange(n_axis + 1) / n_axis
        return [("gamma2", np.c_[np.zeros_like(y), y])]

    def integral(self, cf):
        """The integrand over the mesh whose integral is ∫Ω cf over the body (a volume for a body of revolution)."""
        return cf

    def density(self, y):
        """The body's measure per unit area of the section at height `y` (a CF): None (1) for a planar body."""
        return None

    # -- the weak form (NGSolve CoefficientFunctions) ----------------------------------
    def weigh(self, cf):
        """The integrand `cf` times the measure's weight (1, or r = y)."""
        return cf

    def azimuthal(self, v):
        """The azimuthal strain ε_θθ = v2/y of a body of revolution, or None."""
        return None

    def div(self, v):
        """∇·v of the body (the 2D divergence, plus v2/y for a body of revolution)."""
        import ngsolve as ng

        e = self.azimuthal(v)
        return ng.div(v) if e is None else ng.div(v) + e

    def hoop(self, v, w):
        """The azimuthal part ε_θθ(v) ε_θθ(w) of ε(v):ε(w) (and of ∇Γv:∇Γw on Γ1), or None."""
        ev, ew = self.azimuthal(v), self.azimuthal(w)
        return None if ev is None else ev * ew

    def kappa(self, kappa: np.ndarray, points: np.ndarray, normal: np.ndarray) -> np.ndarray:
        """The curvature in p = γκ at the points from the outline's own κ and normals ν (shape (M + 1,))."""
        return kappa

    def kappa_cf(self, kappa_cf, normal_cf):
        """The curvature in p = γκ on Γ1 from the outline's κ as a CoefficientFunction."""
        return kappa_cf

    # -- what it runs with -------------------------------------------------------------
    def refuses(self, *, tension: str = "explicit", motion: str = "nodal") -> str | None:
        """Why this body cannot run with these options (the values of their scene keys), or None."""
        return None

    def __repr__(self) -> str:
        return f"<symmetry {self.name}>"


class Planar(Symmetry):
    """The paper's: Ω is a planar section, nothing weighted."""

    name = "planar"


class Axisymmetric(Symmetry):
    """A body of revolution about the axis y = 0, solved on its meridian half (see the module docstring)."""

    name = "axisymmetric"
    measure_name = "volume"
    weighted = True

    def check(self, points):
        P = np.asarray(points, dtype=float)
        M = len(P) - 1
        if M % 2:
            return (f"shape.symmetry = \"axisymmetric\" needs an even M (the tip A_M/2 on the axis y = 0), got "
                    f"M = {M}")
        scale = max(float(np.abs(P).max()), 1e-300)
        gap, k = mirror_gap(P)
        if gap > 1e-9 * scale:
            return (f"shape.symmetry = \"axisymmetric\" needs an outline symmetric about the axis y = 0 "
                    f"(A_(M-i) the mirror image of A_i): A{k} = ({P[k, 0]:.6g}, {P[k, 1]:.6g}) is {gap:.3g} "
                    f"from the mirror image of A{M - k}")
        return None

    def symmetrized(self, boundary):
        """The points made exact mirror images (the mean of each pair), the tip put on the axis.

        A run keeps its outline symmetric to round-off (the lower half moves by the
        mirrored velocity); point management re-places the points along the whole outline,
        which is symmetric only to round-off, and an odd number of points has no tip: it is
        placed anew with one more point first.
        """
        P = boundary.points
        M = len(P) - 1
        if M % 2:
            raise ParameterError(f"an axisymmetric outline needs an even M, got M = {M}")
        Q = mirrored(P)
        if np.array_equal(Q, P):
            return boundary
        return Boundary(Q, validate=False)

    def managed(self, manage, curve, spacing="arclength"):
        """`manage` followed by :meth:`symmetrized` (an odd M placed anew with one more point first)."""

        def symmetric(b):
            changed = False
            if manage is not None:
                b, changed = manage(b)
                if changed and b.M % 2:
                    b = redistribute(b, M=b.M + 1, mode=spacing, curve=curve)
            out = self.symmetrized(b)
            return out, changed or out is not b

        return symmetric

    def admissible_M(self, M):
        return int(M) + int(M) % 2  # the tip A_M/2 on the axis

    def first(self, M):
        return M // 2

    def measure(self, points):
        # 2π ∫∫ y dA over the upper half = −(π/3) Σ (x_b − x_a)(y_a² + y_a y_b + y_b²) over its chords
        # (Green's theorem; the wall and the axis add nothing).
        P = np.asarray(points, dtype=float)
        U = P[(len(P) - 1) // 2:]
        xa, ya, xb, yb = U[:-1, 0], U[:-1, 1], U[1:, 0], U[1:, 1]
        return -math.pi / 3 * float(np.sum((xb - xa) * (ya * ya + ya * yb + yb * yb)))

    def closing(self, points, n_axis):
        U = points[(len(points) - 1) // 2:]
        top, tip = U[-1], U[0]
        n_wall = max(1, round(n_axis / 2))
        n_ax = max(1, round(n_wall * tip[0] / top[1]))
        y = top[1] * (1 - np.arange(n_wall + 1) / n_wall)
        x = tip[0] * np.arange(n_ax + 1) / n_ax
        return [("gamma2", np.c_[np.zeros_like(y), y]), ("axis", np.c_[x, np.zeros_like(x)])]

    def integral(self, cf):
        import ngsolve as ng

        return 2 * math.pi * ng.y * cf

    def density(self, y):
        return 2 * math.pi * y

    def weigh(self, cf):
        import ngsolve as ng

        return cf * ng.y

    def azimuthal(self, v):
        # One 1/y for every term: a division per term makes NGSolve's assembly 3× slower (measured:
        # MINI at M = 64, 26.6 against 7.9 ms).
        return self._inverse_y() * v[1]

    def _inverse_y(self):
        import ngsolve as ng

        if getattr(self, "_iy", None) is None:
            self._iy = 1 / ng.y
        return self._iy

    def kappa(self, kappa, points, normal):
        k = np.array(kappa, dtype=float)
        y = np.asarray(points)[:, 1]
        m = len(k) // 2
        with np.errstate(divide="ignore", invalid="ignore"):
            k = k + np.asarray(normal)[:, 1] / y
        k[m] = 2 * kappa[m]  # ν_y / y → κ_m at the axis
        return k

    def kappa_cf(self, kappa_cf, normal_cf):
        import ngsolve as ng

        # Quadrature points lie inside the chords (y > 0), and the weight r = y of the
        # term ∫ γκ (w·ν) r ds leaves γ ν_y (w·ν): bounded up to the axis.
        return kappa_cf + normal_cf[1] / ng.y

    def refuses(self, *, tension="explicit", motion="nodal"):
        if motion != "nodal":
            return (f"shape.symmetry = \"axisymmetric\" runs with numerics.motion = \"nodal\" only: the {motion} "
                    "motion balances the polygon's area, not the volume of revolution")
        return None


class Solid(Axisymmetric):
    """No symmetry: the bud in three dimensions (``ngslimb.simulation.surface_scene``).

    The outline is the meridian section of the starting body, as for a body of
    revolution (symmetric, M even); it is turned into a triangulated skin Γ1
    (``ngslimb.curve.surface.revolve``) and the run solves in 3D, with formulas in x, y,
    z and t, where a γ or an S that is not symmetric about the axis breaks the symmetry.
    """

    name = "none"
    solid = True
    coordinates = ("x", "y", "z")


#: The bodies an outline can be the section of (``shape.symmetry``).
SYMMETRIES = Registry("shape.symmetry", [Planar(), Axisymmetric(), Solid()])


def symmetry_of(spec) -> Symmetry:
    """A Symmetry from its name or itself."""
    return spec if isinstance(spec, Symmetry) else SYMMETRIES.lookup(spec)
