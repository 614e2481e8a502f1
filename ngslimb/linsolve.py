"""Direct solvers of the symmetric indefinite system of (18)–(25) (``numerics.inverse``).

``SOLVERS`` is the registry. ``"umfpack"`` factorises NGSolve's matrix in place and
refactorises it when only the values change (a moved mesh); ``"superlu"`` is scipy's
SuperLU on the same system. Any callable ``solver(K, b) -> x`` with K a
``scipy.sparse.csc_matrix`` and b an ndarray can be passed instead (scikit-fem's
``solver=``): the system then goes through scipy. NGSolve's ``sparsecholesky``
breaks down on this indefinite system (NaN) and pardiso is absent from the pip
wheels, so neither is offered.

When a mesh splits chords the multiplier is tied (``elements.multiplier_ties``) and
the reduced system Eᵀ K E goes through scipy whatever the solver; for "umfpack",
scipy's SuperLU then factorises it.
"""

from __future__ import annotations

from .errors import ParameterError
from .registry import Registry

__all__ = ["LinearSolver", "Umfpack", "SuperLU", "CallableSolver", "SOLVERS", "linear_solver"]


class LinearSolver:
    """A direct solver (a registry entry).

    Attributes
    ----------
    name : str
    ngsolve : bool
        Whether it factorises NGSolve's matrix itself (else scipy gets the system).
    """

    name = ""
    ngsolve = False

    def factor(self, mat, free):
        """A factorisation of NGSolve's `mat` on the dofs `free` (for ``ngsolve`` solvers)."""
        raise NotImplementedError

    def solve_csc(self, K, b):
        """x with K x = b, K a scipy CSC matrix."""
        import scipy.sparse.linalg as spla

        return spla.splu(K).solve(b)

    def __repr__(self) -> str:
        return f"<linear solver {self.name}>"


class Umfpack(LinearSolver):
    """NGSolve's UMFPACK; refactorises in place when the pattern stays (a moved mesh)."""

    name = "umfpack"
    ngsolve = True

    def factor(self, mat, free):
        return mat.Inverse(free, inverse="umfpack")


class SuperLU(LinearSolver):
    """scipy's SuperLU."""

    name = "superlu"


class CallableSolver(LinearSolver):
    """A user's ``solver(K, b) -> x`` (K: scipy.sparse.csc_matrix, b: ndarray)."""

    name = "callable"

    def __init__(self, fn):
        self.fn = fn
        self.name = getattr(fn, "__name__", "callable")

    def solve_csc(self, K, b):
        return self.fn(K, b)


#: Direct solvers by name (``numerics.inverse``).
SOLVERS = Registry("numerics.inverse", [Umfpack(), SuperLU()])


def linear_solver(spec) -> LinearSolver:
    """A LinearSolver from a name in ``SOLVERS``, a LinearSolver, or a callable ``solver(K, b)``."""
    if isinstance(spec, LinearSolver):
        return spec
    if isinstance(spec, str):
        return SOLVERS.lookup(spec)
    if callable(spec):
        return CallableSolver(spec)
    raise ParameterError(f"numerics.inverse must be one of {sorted(SOLVERS)} or a callable solver(K, b), got {spec!r}")
