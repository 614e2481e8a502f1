"""The geometry of Γ1 in the mesh: the paper's polygon, or curved elements of order k.

``GEOMETRIES`` is the registry behind ``numerics.curved`` (false: ``"polygon"``,
true: ``"curved"``). A geometry says how each chord A_i A_{i+1} enters Netgen's
spline geometry (a ``line``, or a ``spline3`` tangent to the boundary
representation at both ends) and what is done to the NGSolve mesh afterwards
(``mesh.Curve(k)``, and the deformation that puts Γ1 onto the representation
itself). The mesher (``ngslimb.mesh.domain``) asks it; nothing else depends on which
geometry a run has.
"""

from __future__ import annotations

import weakref

import numpy as np

from ..errors import ParameterError
from ..registry import Registry
from .chord_functions import ChordData, chord_polynomials

__all__ = ["Geometry", "Polygon", "Curved", "GEOMETRIES", "geometry_of", "control_points", "fit_to_curve",
           "curve_displacement", "set_deformation"]


class Geometry:
    """How Γ1 is represented in the mesh (a registry entry).

    Attributes
    ----------
    name : str
    order : int
        Order of the mesh geometry: 1 for the polygon.
    """

    name = ""
    order = 1

    @property
    def curved(self) -> bool:
        """Whether Γ1 is curved."""
        return self.order > 1

    def chords(self, points: np.ndarray, curve) -> tuple[np.ndarray | None, np.ndarray]:
        """Control points of the chords and which chords are bent (``spline3``), shape (M, 2) and (M,)."""
        return None, np.zeros(len(points) - 1, dtype=bool)

    def finish(self, domain, curve):
        """Curve the NGSolve mesh of `domain`; returns the deformation it set (or None)."""
        return None

    def mesher_options(self) -> dict:
        """Extra keyword arguments of Netgen's ``GenerateMesh``."""
        return {}

    def __repr__(self) -> str:
        return f"<geometry {self.name}, order {self.order}>"


class Polygon(Geometry):
    """Γ1 is the polygon A0…AM (SPEC §3, the paper's Ω_h)."""

    name = "polygon"


class Curved(Geometry):
    """Γ1 curved: one ``spline3`` per chord from the tangents, ``mesh.Curve(k)``, then fitted.

    Parameters
    ----------
    order : int
        Geometry order k ≥ 2 of the elements along Γ1.
    fit : bool
        Also deform the mesh (``SetDeformation``, order k) so that Γ1 follows the
        boundary representation itself rather than the rational quadratics, which
        only match its tangents at the A_i: the normal of a tangent-matched quadratic
        is O(h³) off, which caps the velocity error at O(h³) (measured), while the
        fitted geometry is as accurate as the curve (O(h^{k+1}) in position).
    """

    name = "curved"

    def __init__(self, order: int = 2, fit: bool = True):
        if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order < 2:
            raise ParameterError(f"a curved geometry has order >= 2, got {order!r}")
        self.order = int(order)
        self.fit = bool(fit)

    def chords(self, points, curve):
        if curve is None:
            raise ParameterError("a curved boundary needs a boundary representation (curve)")
        return control_points(points, curve.tangent)

    def mesher_options(self) -> dict:
        # Netgen would refine by curvature (curvaturesafety) and split chords; the mesh
        # size here follows the tracked points instead.
        return {"curvaturesafety": 0.2}

    def finish(self, domain, curve):
        domain.mesh.Curve(self.order)
        return fit_to_curve(domain, curve) if self.fit else None


#: Geometries by name; a scene's ``numerics.curved`` picks "polygon" or "curved".
GEOMETRIES = Registry("numerics.curved", [Polygon(), Curved()])


def geometry_of(order: int, fit: bool = True) -> Geometry:
    """The geometry of a given order: the polygon for 1, else curved elements of that order."""
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order < 1:
        raise ParameterError(f"geometry order must be an integer >= 1, got {order!r}")
    return Polygon() if order == 1 else Curved(int(order), fit)


def control_points(points: np.ndarray, tangent: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Control points of one rational quadratic per chord, from the tangents at its ends.

    The control point C_i of chord A_i A_{i+1} is where the tangent lines at A_i and
    A_{i+1} meet; Netgen's ``spline3`` through A_i, C_i, A_{i+1} is then tangent to
    the boundary representation at both ends (exact for circular arcs).

    Parameters
    ----------
    points : ndarray, shape (M + 1, 2)
    tangent : ndarray, shape (M + 1, 2)
        Unit tangents at A0…AM, pointing from A0 towards AM.

    Returns
    -------
    C : ndarray, shape (M, 2)
    ok : ndarray of bool, shape (M,)
        False where the chord should stay straight: at an inflection (the tangent
        lines meet behind an end or not at all) or where C would lie so far out that
        the arc is badly shaped (a leg shorter than 5 % or longer than the chord).
    """
    A, B = points[:-1], points[1:]
    ta, tb = tangent[:-1], tangent[1:]
    d = B - A
    # A + α ta = B − β tb, solved by Cramer's rule.
    det = ta[:, 0] * tb[:, 1] - ta[:, 1] * tb[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        alpha = (d[:, 0] * tb[:, 1] - d[:, 1] * tb[:, 0]) / det
        beta = (ta[:, 0] * d[:, 1] - ta[:, 1] * d[:, 0]) / det
    L = np.linalg.norm(d, axis=1)
    ok = np.isfinite(alpha) & np.isfinite(beta)
    ok &= (alpha > 0.05 * L) & (beta > 0.05 * L) & (alpha < L) & (beta < L)
    C = A + np.where(ok, alpha, 0.5 * L)[:, None] * ta
    return C, ok


def _unset_deformation(space) -> None:
    space.mesh.UnsetDeformation()


def set_deformation(mesh, gf) -> None:
    """``mesh.SetDeformation(gf)``, undone when the Python `mesh` object is collected.

    NGSolve keeps the deformation in the C++ mesh, and `gf`'s space keeps the mesh: a
    cycle of shared pointers that Python's collector cannot see, so a deformed mesh
    (with its spaces, forms and factorisation, ~0.3 MB at M = 32) would never be
    freed. The finaliser breaks the cycle; it holds the space, not the mesh, so it does
    not keep the Python mesh alive itself. Registered once per mesh (the moving mesh
    sets its deformation every step).
    """
    mesh.SetDeformation(gf)
    if getattr(mesh, "_ngslimb_unset", None) is None:
        fin = mesh._ngslimb_unset = weakref.finalize(mesh, _unset_deformation, gf.space)
        fin.atexit = False  # nothing to free at exit; keep NGSolve out of the shutdown


def fit_to_curve(domain, curve):
    """Deform the curved mesh so that Γ1 follows `curve`: X ↦ X + (C(s(X)) − X) on Γ1.

    C(s) is the curve point that projects to s on the chord (a per-chord polynomial,
    ``boundary_cf``); the displacement is :func:`curve_displacement` (order k on Γ1,
    zero at all other dofs: it lives in the boundary elements' neighbours only).
    """
    import ngsolve as ng


    coefficients = chord_polynomials(domain.boundary.points, curve, values=curve.point)
    gf = ng.GridFunction(ng.VectorH1(domain.mesh, order=domain.geometry_order))
    curve_displacement(domain, ChordData(domain).cfs(coefficients), gf)
    set_deformation(domain.mesh, gf)
    return gf


def curve_displacement(domain, cfs, gf) -> None:
    """Set `gf` on Γ1 to the interpolant of C(s(X)) − X; both meshers' curved Γ1 come from it.

    s(X) is the position of the (undeformed) mesh point X along its chord of
    ``domain.boundary``, C(s) the point of a curve's chord polynomials (`cfs`, from
    ``ChordData(domain).cfs(chord_polynomials(points, curve, values=curve.point))``;
    the curve may be another state's, for a moved mesh). The interpolant is NGSolve's
    ``Set`` on Γ1 (a local L2 projection): measured on the semicircle (M = 16, order 3)
    its area is 1e-7 off and ∫κ ds 1e-8, where vertex values forced onto the tracked
    points (``Set`` misses them by ~5e-6) give 8e-6 and 1.5e-6, and ``dual=True`` a
    P3 normal velocity 1e-4 off.

    Parameters
    ----------
    domain : MeshedDomain
        Its mesh must not be deformed when this is called (X is the curved geometry).
    cfs : (CoefficientFunction, CoefficientFunction)
        The chord polynomials of the curve, x and y.
    gf : ngsolve.GridFunction
        On ``VectorH1(mesh, order=k)``; its dofs off Γ1 are left as they are.
    """
    import ngsolve as ng

    cx, cy = cfs
    gf.Set(ng.CF((cx - ng.x, cy - ng.y)), definedon=domain.mesh.Boundaries("gamma1"))
