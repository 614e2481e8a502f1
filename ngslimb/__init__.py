"""ngslimb: growth of a 2D limb bud as a free-boundary Stokes flow (Murea & Hentschel 2007).

The pieces, each usable on its own:

- :class:`Boundary` — the tracked points A0…AM of Γ1 and the paper's cubic spline;
- :mod:`ngslimb.shapes` — starting curves (semicircle, three-bumps);
- :func:`mesh_domain`, :class:`MeshSettings` — a Netgen mesh of Ω from the points;
- :class:`Physics`, :class:`StokesSolver` — the hybrid Stokes problem (18)–(25);
- :mod:`ngslimb.curves` — boundary representations (the paper's spline, a quintic);
- :mod:`ngslimb.integrators` — moving the boundary (27): Euler, Runge–Kutta, extrapolation, adaptive pairs;
- :class:`MovingMesh`, :mod:`ngslimb.redistribute` — a mesh moved with Γ1, point management;
- :func:`run` — a scene (or a built-in's name) run, with its files if asked; :class:`Result`, ``Result.save``;
- :func:`sweep` — a scene run at every point of a grid, on this machine's cores or a Dask cluster;
- :class:`Scene`, :func:`simulate` — a whole run, composed by :mod:`ngslimb.numerics` from the option
  registries (``ELEMENTS``, ``INTEGRATORS``, ...).
"""

__version__ = "0.1.0"

from .boundary import Boundary, BoundarySpline
from .errors import BoundaryError, MeshingError, NgslimbError, ParameterError, SolverError
from .integrators import INTEGRATORS, ForwardEuler, Integrator
from .curves import CURVES, make_curve
from .elements import ELEMENTS
from .meshing import MeshedDomain, MeshSettings, mesh_domain
from .moving import MovingMesh
from .numerics import Numerics, compose
from .physics import Physics
from .runner import run
from .scenes import Scene
from .simulate import Result, simulate, solve_state
from .sweeps import sweep
from .stokes import StokesSolution, StokesSolver
from . import curves, diagnostics, io, redistribute, scenes, shapes

# Modules that import matplotlib or are seldom needed load when first named:
# ``ngslimb.plotting.plot_field(...)`` works without an import of its own.
_LAZY = ("plotting", "fieldplot", "output", "vtk", "convergence", "exact", "stability", "keys", "combinations")


def __getattr__(name):
    if name in _LAZY:
        import importlib

        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

__all__ = [
    "Boundary", "BoundarySpline", "BoundaryError", "MeshingError", "NgslimbError", "ParameterError",
    "SolverError", "INTEGRATORS", "ForwardEuler", "Integrator", "CURVES", "make_curve", "MeshedDomain",
    "MeshSettings", "mesh_domain", "MovingMesh", "Numerics", "compose", "Physics", "Scene", "Result", "run", "simulate",
    "sweep", "solve_state", "ELEMENTS", "StokesSolution", "StokesSolver", "curves", "diagnostics", "io", "redistribute",
    "scenes", "shapes", "__version__",
]
