"""ngslimb: growth of a 2D limb bud as a free-boundary Stokes flow (Murea & Hentschel 2007).

The package's folders are its layers, each importing only those below it:

- :mod:`ngslimb.curve` — the tracked points A0…AM of Γ1, the boundary representations, shapes, point placement;
- :mod:`ngslimb.model` — μ, S, γ, f (formulas compiled safely) and the fields' tables;
- :mod:`ngslimb.mesh` — a Netgen mesh of Ω from the points, or the last one moved;
- :mod:`ngslimb.fem` — the hybrid Stokes problem (18)–(25) on one mesh, and the fields' step;
- :mod:`ngslimb.verify` — exact solutions, distances between boundaries, fitted orders, balances;
- :mod:`ngslimb.stepping` — the integrators of the motion (12), (27);
- :mod:`ngslimb.simulation` — one run: its numerics composed from the registries, the loop, the Result;
- :mod:`ngslimb.accuracy.tol` — error estimates, ``numerics.tol``, and :func:`simulate`, which chooses;
- :mod:`ngslimb.scene` — scenes, their keys, files and the built-in scenes;
- :mod:`ngslimb.output.writer` — a run's files, figures, ParaView series, progress, and :func:`run`;
- :mod:`ngslimb.studies` — sweeps over grids of keys, on this machine's cores or a Dask cluster;
- :mod:`ngslimb.cli` — the ``ngslimb`` command.

This module is the façade: the names a user script needs, from whichever layer holds them.
"""

from ._version import __version__
from .accuracy.driver import simulate
from .curve import shapes
from .curve.boundary import Boundary
from .curve.curvature import CURVES, make_curve
from .curve.staged import ObservedOutlines, read_outlines
from .curve.spline import BoundarySpline
from .errors import BoundaryError, MeshingError, NgslimbError, ParameterError, SolverError
from .fem.element import ELEMENTS
from .fem.stokes import StokesSolution, StokesSolver
from .mesh.domain import MeshedDomain, MeshSettings, mesh_domain
from .mesh.moving import MovingMesh
from .model.physics import Physics
from .output import plotting
from .output.runner import run
from .scene import Scene
from .scene import builtin as scenes
from .simulation.numerics import Numerics, compose
from .simulation.result import Result
from .simulation.state import solve_state
from .stepping.base import ForwardEuler, Integrator
from .stepping.integrator import INTEGRATORS
from .studies.fit import FitResult, fit, save_fit
from .studies.sweep import sweep
from .verify.observed import compare, outline_distance

__all__ = [
    "Boundary", "BoundarySpline", "BoundaryError", "MeshingError", "NgslimbError", "ParameterError",
    "SolverError", "INTEGRATORS", "ForwardEuler", "Integrator", "CURVES", "make_curve", "MeshedDomain",
    "MeshSettings", "mesh_domain", "MovingMesh", "Numerics", "compose", "Physics", "Scene", "Result", "run",
    "simulate", "sweep", "solve_state", "ELEMENTS", "StokesSolution", "StokesSolver", "scenes", "shapes",
    "plotting", "compare", "outline_distance", "read_outlines", "ObservedOutlines", "fit", "save_fit", "FitResult",
    "__version__",
]
