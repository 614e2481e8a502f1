"""ngslimb: growth of a 2D limb bud as a free-boundary Stokes flow (Murea & Hentschel 2007).

The pieces, each usable on its own:

- :class:`Boundary` — the tracked points A0…AM of Γ1 and the paper's cubic spline;
- :mod:`ngslimb.shapes` — starting curves (semicircle, three-bumps);
- :func:`mesh_domain` — a Netgen mesh of Ω from the points;
- :class:`Physics`, :class:`StokesSolver` — the hybrid Stokes problem (18)–(25);
- :mod:`ngslimb.curves` — boundary representations (the paper's spline, a quintic);
- :mod:`ngslimb.integrators` — moving the boundary (27): Euler, Runge–Kutta, adaptive pairs;
- :class:`MovingMesh`, :mod:`ngslimb.redistribute` — a mesh moved with Γ1, point management;
- :class:`Scene`, :func:`simulate`, :class:`Result` — a whole run.
"""

__version__ = "0.1.0"

from .boundary import Boundary, BoundarySpline
from .errors import BoundaryError, MeshingError, NgslimbError, ParameterError, SolverError
from .integrators import INTEGRATORS, ForwardEuler, Integrator
from .curves import CURVES, make_curve
from .meshing import MeshedDomain, mesh_domain
from .moving import MovingMesh
from .physics import Physics
from .scenes import Scene
from .simulate import Result, simulate, solve_state
from .spaces import ELEMENTS
from .stokes import StokesSolution, StokesSolver
from . import curves, diagnostics, redistribute, scenes, shapes

__all__ = [
    "Boundary", "BoundarySpline", "BoundaryError", "MeshingError", "NgslimbError", "ParameterError",
    "SolverError", "INTEGRATORS", "ForwardEuler", "Integrator", "CURVES", "make_curve", "MeshedDomain", "mesh_domain",
    "MovingMesh", "Physics",
    "Scene", "Result", "simulate", "solve_state", "ELEMENTS", "StokesSolution", "StokesSolver", "curves", "diagnostics",
    "redistribute", "scenes", "shapes", "__version__",
]
