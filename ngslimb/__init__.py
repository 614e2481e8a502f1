"""ngslimb: growth of a 2D limb bud as a free-boundary Stokes flow (Murea & Hentschel 2007).

The pieces, each usable on its own:

- :class:`Boundary` — the tracked points A0…AM of Γ1 and the paper's cubic spline;
- :mod:`ngslimb.shapes` — starting curves (semicircle, three-bumps);
- :func:`mesh_domain` — a Netgen mesh of Ω from the points;
- :class:`Physics`, :class:`StokesSolver` — the hybrid Stokes problem (18)–(25);
- :mod:`ngslimb.integrators` — moving the boundary (27);
- :class:`Scene`, :func:`simulate`, :class:`Result` — a whole run.
"""

__version__ = "0.1.0"

from .boundary import Boundary, BoundarySpline
from .errors import BoundaryError, MeshingError, NgslimbError, ParameterError, SolverError
from .integrators import INTEGRATORS, ForwardEuler, Integrator
from .meshing import MeshedDomain, mesh_domain
from .physics import Physics
from .scenes import Scene
from .simulate import Result, simulate, solve_state
from .spaces import ELEMENTS
from .stokes import StokesSolution, StokesSolver
from . import diagnostics, scenes, shapes

__all__ = [
    "Boundary", "BoundarySpline", "BoundaryError", "MeshingError", "NgslimbError", "ParameterError",
    "SolverError", "INTEGRATORS", "ForwardEuler", "Integrator", "MeshedDomain", "mesh_domain", "Physics",
    "Scene", "Result", "simulate", "solve_state", "ELEMENTS", "StokesSolution", "StokesSolver", "diagnostics", "scenes",
    "shapes", "__version__",
]
