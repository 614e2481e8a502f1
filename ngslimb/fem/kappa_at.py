"""Where the curvature κ of (24) comes from (``numerics.kappa_at``).

``KAPPA`` is the registry: ``"nodes"`` is the paper's P1 interpolant of the nodal
curvatures κ_i along the chords (SPEC §3); ``"quadrature"`` evaluates the boundary
representation's κ at every quadrature point (a per-chord polynomial, see
``ngslimb.mesh.chord_functions``). Either gives a CoefficientFunction on Γ1 for the solver.
"""

from __future__ import annotations

import numpy as np

from ..mesh.chord_functions import chord_polynomial_cf, chord_polynomials
from ..registry import Registry

__all__ = ["KappaSource", "AtNodes", "AtQuadrature", "KAPPA"]


class KappaSource:
    """How κ enters (24) (a registry entry).

    Attributes
    ----------
    name : str
        Its value of ``numerics.kappa_at``.
    """

    name = ""

    def cf(self, domain, curve, nodal_gf, kappa: np.ndarray | None = None, symmetry=None):
        """κ on Γ1 of `domain` as a CoefficientFunction (the total curvature of a body of revolution).

        Parameters
        ----------
        domain : MeshedDomain
        curve : Curve
            The boundary representation through ``domain.boundary``.
        nodal_gf : ngsolve.GridFunction
            A P1 function on Γ1 of this mesh, for nodal values (reused per mesh).
        kappa : ndarray, shape (M + 1,), optional
            Nodal values to use instead of the curve's (always taken at the nodes).
        symmetry : Symmetry, optional
            The body (``ngslimb.model.symmetry``); default planar: κ is the outline's.
        """
        raise NotImplementedError

    def __repr__(self) -> str:
        return f"<kappa at {self.name}>"


class AtNodes(KappaSource):
    """The P1 interpolant along the chords of κ_i at A0…AM (the paper's)."""

    name = "nodes"

    def cf(self, domain, curve, nodal_gf, kappa=None, symmetry=None):
        k = curve.kappa if kappa is None else kappa
        if symmetry is not None:
            k = symmetry.kappa(k, domain.boundary.points, curve.normal)
        nodal_gf.vec.FV().NumPy()[:] = domain.chord_interpolant(k)
        return nodal_gf


class AtQuadrature(KappaSource):
    """The representation's κ at every quadrature point of Γ1 (a degree-5 polynomial per chord)."""

    name = "quadrature"

    def cf(self, domain, curve, nodal_gf, kappa=None, symmetry=None):
        import ngsolve as ng

        if kappa is not None:
            return AtNodes().cf(domain, curve, nodal_gf, kappa, symmetry)
        cf = chord_polynomial_cf(domain, chord_polynomials(domain.boundary.points, curve))
        # The azimuthal curvature ν_y / y of a body of revolution, with the mesh's normal.
        return cf if symmetry is None else symmetry.kappa_cf(cf, ng.specialcf.normal(2))


#: κ sources by name (``numerics.kappa_at``).
KAPPA = Registry("numerics.kappa_at", [AtNodes(), AtQuadrature()])
