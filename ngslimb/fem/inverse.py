"""Solvers of the symmetric indefinite system of (18)–(25) (``numerics.inverse``).

``SOLVERS`` is the registry. ``"umfpack"`` factorises NGSolve's matrix in place and
refactorises it when only the values change (a moved mesh); ``"superlu"`` is scipy's
SuperLU on the same system; ``"schur-cg"`` eliminates the velocities and solves for
the pressure and the multiplier by preconditioned conjugate gradients (`SchurCG`: a
factorisation of the velocity block only, for large systems); ``"amg-gmres"`` factorises
nothing but a multigrid's coarsest level (`AmgGmres`: GMRES on the whole system with a
smoothed aggregation V-cycle for the velocities, ``ngslimb.fem.amg``). Any callable ``solver(K, b) -> x`` with K a
``scipy.sparse.csc_matrix`` and b an ndarray can be passed instead (scikit-fem's
``solver=``): the system then goes through scipy. NGSolve's ``sparsecholesky``
breaks down on this indefinite system (NaN) and pardiso is absent from the pip
wheels, so neither is offered.

When a mesh splits chords the multiplier is tied (``elements.multiplier_ties``) and
the reduced system Eᵀ K E is formed by scipy on the first solve on a mesh and factorised
once (``solve_csc``). From the second solve on the same mesh it is formed by a map
fixed with the mesh (``ngslimb.fem.tied``) and ``LinearSolver.refactorisable`` factorises it:
"umfpack" in NGSolve, refactorised in place, the others through ``solve_csc`` each time.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import ParameterError, SolverError
from ..registry import Registry
from .amg import SmoothedAggregation, chebyshev, largest_eigenvalue
from .krylov import gmres

__all__ = ["LinearSolver", "Umfpack", "SuperLU", "SchurCG", "AmgGmres", "Blocks", "CallableSolver", "SOLVERS",
           "linear_solver"]


log = logging.getLogger(__name__)

#: SuperLU's threshold for keeping a diagonal pivot (``LinearSolver.solve_csc``).
PIVOT_THRESHOLD = 0.01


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
    # Whether it solves by blocks (`solve_blocks`, given the `Blocks` of the system).
    blocks = False

    def factor(self, mat, free):
        """A factorisation of NGSolve's `mat` on the dofs `free` (for ``ngsolve`` solvers)."""
        raise NotImplementedError

    def solve_csc(self, K, b):
        """x with K x = b, K a scipy CSC matrix (SuperLU).

        A diagonal pivot is kept while it is at least 1 % of its column's largest entry
        (SuperLU's default asks for 100 %): on the saddle-point systems of (18)–(25) this keeps
        more of COLAMD's ordering. Measured on a graded mesh of three-bumps (TH2, 4 059
        unknowns): 85 → 29 ms, the fill 976 000 → 656 000. One step of iterative refinement
        gives back the digits the weaker pivoting loses (the residual 3e-12 → 7e-12 without it).
        """
        import scipy.sparse.linalg as spla

        lu = spla.splu(K, diag_pivot_thresh=PIVOT_THRESHOLD)
        x = lu.solve(b)
        return x + lu.solve(b - K @ x)

    def refactorisable(self, indptr, indices, n) -> EachTime:
        """Solves of systems of one CSR pattern (n × n) whose values change (``ngslimb.fem.tied``):
        here each through :meth:`solve_csc`."""
        return EachTime(self, indptr, indices, n)

    def __repr__(self) -> str:
        return f"<linear solver {self.name}>"


class EachTime:
    """Systems of one pattern, each factorised from scratch by its solver's ``solve_csc``."""

    def __init__(self, solver, indptr, indices, n):
        self.solver, self.indptr, self.indices, self.n = solver, indptr, indices, n

    def solve(self, values, b) -> np.ndarray:
        import scipy.sparse as sps

        K = sps.csr_matrix((values, self.indices, self.indptr), shape=(self.n, self.n))
        return self.solver.solve_csc(K.tocsc(), b)


class InPlace:
    """Systems of one pattern in one NGSolve matrix, factorised once and refactorised in place.

    The matrix is made once from the pattern (ngcore arrays filled through their buffers:
    NGSolve's conversion of numpy arrays goes entry by entry, 12 ms for 75 000 of them);
    each solve writes the values into it. Measured in runs on three-bumps' graded meshes
    (TH2, 2 900 unknowns): UMFPACK about 23 ms to factorise and 19 ms to refactorise,
    against 27–32 ms for SuperLU each time (``benchmarks/tied_solve.py``).
    """

    def __init__(self, indptr, indices, n, inverse: str):
        import ngsolve as ng
        from pyngcore import Array_D_S, Array_I_S

        def array(kind, values):
            a = kind(len(values))
            np.asarray(a)[:] = values
            return a

        rows = np.repeat(np.arange(n), np.diff(indptr))
        self.mat = ng.la.SparseMatrixd.CreateFromCOO(array(Array_I_S, rows), array(Array_I_S, indices),
                                                     array(Array_D_S, np.ones(len(indices))), n, n)
        if self.mat.nze != len(indices):
            raise SolverError(f"the sparse pattern did not carry over to NGSolve ({self.mat.nze} of "
                              f"{len(indices)} entries)")
        self.values = self.mat.AsVector().FV().NumPy()
        self.inverse, self.inv = inverse, None
        self.b, self.x = self.mat.CreateColVector(), self.mat.CreateColVector()

    def solve(self, values, b) -> np.ndarray:
        self.values[:] = values
        if self.inv is None:
            self.inv = self.mat.Inverse(inverse=self.inverse)
        else:
            self.inv.Update()  # the same pattern: the symbolic analysis kept
        self.b.FV().NumPy()[:] = b
        self.x.data = self.inv * self.b
        return self.x.FV().NumPy().copy()


class Umfpack(LinearSolver):
    """NGSolve's UMFPACK; refactorises in place when the pattern stays (a moved mesh)."""

    name = "umfpack"
    ngsolve = True

    def factor(self, mat, free):
        return mat.Inverse(free, inverse="umfpack")

    def solve_csc(self, K, b):
        """x with K x = b, K a scipy sparse matrix: UMFPACK in NGSolve (:class:`InPlace`, once)."""
        import scipy.sparse as sps

        K = sps.csr_matrix(K)
        K.sum_duplicates()  # sorted, unique: the order NGSolve keeps its entries in
        return InPlace(K.indptr, K.indices, K.shape[0], "umfpack").solve(K.data, b)

    def refactorisable(self, indptr, indices, n) -> InPlace:
        return InPlace(indptr, indices, n, "umfpack")


class SuperLU(LinearSolver):
    """scipy's SuperLU."""

    name = "superlu"


@dataclass(frozen=True)
class Blocks:
    """Where the unknowns of (18)–(25) sit in the system, and the pressure's mass matrix.

    Attributes
    ----------
    u, p, lam : ndarray of int
        The free velocity, pressure and multiplier rows (coupling dofs only, when the
        bubbles are condensed).
    mass : scipy.sparse.csc_matrix
        ∫ p q / μ on the free pressure dofs, in the order of `p`.
    node : ndarray of int, shape (len(u),), optional
        The velocity dof (0 … V.ndof/2 − 1) each row of `u` is a component of: the rows
        of one node are the two components of one vertex value or edge mode.
    modes : ndarray, shape (len(u), 4), optional
        The translations (1, 0) and (0, 1), the rotation (−y, x) and the dilation (x, y)
        interpolated in the velocity space, on the rows of `u`: fields of small energy
        per unit size for the velocity block, which a multigrid's coarse spaces must hold.
    kept : dict
        What a block solver keeps with the mesh (the aggregates of its multigrid).
    """

    u: np.ndarray
    p: np.ndarray
    lam: np.ndarray
    mass: object
    node: np.ndarray | None = None
    modes: np.ndarray | None = None
    kept: dict = field(default_factory=dict, compare=False, repr=False)


def _augmented(K, b, blocks: Blocks, rho: float, name: str):
    """The blocks of K with the augmented Lagrangian: A_ρ = A + r CᵀC, f_ρ = f + r Cᵀ g_λ.

    Returns A_ρ, G (the pressure and multiplier rows on the velocities), D (minus their
    block on themselves), f_ρ, g and r = `rho` ‖A‖₁ / ‖C‖₁² (0 without a multiplier).
    K is let go as soon as its blocks are out, so a caller that passes its only reference
    frees it here (its copies and their slices were the peak of a solve: 585 → 522 MB
    at M = 512 with the other savings of ``"amg-gmres"``).

    Raises
    ------
    SolverError
        If the multiplier rows couple to the pressure or to themselves (the augmented
        Lagrangian would change the solution).
    """
    import scipy.sparse as sps
    import scipy.sparse.linalg as spla

    K = sps.csr_matrix(K)
    u, lam = blocks.u, blocks.lam
    pl = np.concatenate([blocks.p, lam])
    Kr = K[pl]
    G, D = Kr[:, u], Kr[:, pl]
    del Kr
    D.data *= -1
    Ku = K[u]
    del K
    A = Ku[:, u]
    del Ku
    C = G[len(blocks.p):]
    if len(lam) and abs(D[len(blocks.p):]).max() > 0:
        raise SolverError(f"{name}: the multiplier rows couple to the pressure or the multiplier, "
                          "so the augmented Lagrangian would change the solution")
    f, g = b[u], b[pl]
    r = 0.0
    if C.nnz:
        r = rho * spla.norm(A, 1) / spla.norm(C, 1) ** 2
        A = A + r * (C.T @ C)
        f = f + r * (C.T @ b[lam])
    return sps.csr_matrix(A), sps.csr_matrix(G), sps.csr_matrix(D), f, g, r


def _scattered(n: int, blocks: Blocks, velocity: np.ndarray, rest: np.ndarray) -> np.ndarray:
    """The solution vector of size n from its velocity rows and its pressure and multiplier rows (zero elsewhere)."""
    x = np.zeros(n)
    x[blocks.u] = velocity
    x[np.concatenate([blocks.p, blocks.lam])] = rest
    return x


class SchurCG(LinearSolver):
    """Velocities eliminated; CG on the pressure–multiplier Schur complement (large systems).

    With K = [[A, Gᵀ], [G, −D]] (A the velocity block, G the pressure and multiplier
    rows, D ≥ 0 what condensing the bubbles leaves on the pressure), the solution is

        (G A_ρ⁻¹ Gᵀ + D) y = G A_ρ⁻¹ f_ρ − g,   u = A_ρ⁻¹ (f_ρ − Gᵀ y),

    with A_ρ = A + ρ CᵀC and f_ρ = f + ρ Cᵀ g_λ, C the multiplier rows (an augmented
    Lagrangian: the multiplier's equation is C u = g_λ, so the solution is unchanged).
    A alone is singular (with the paper's skin a slide along the axis costs no
    energy); A_ρ is positive definite and factorised once per solve, a factorisation
    of a third of the unknowns in place of the whole indefinite system. The
    conjugate gradients are preconditioned by the pressure mass matrix weighted by
    1/μ (to which the pressure's Schur complement is spectrally equivalent for an
    inf-sup stable pair) and by ρ on the multiplier (C A_ρ⁻¹ Cᵀ → I/ρ as ρ grows), so
    the iteration counts do not grow with the mesh (measured on three-bumps at
    M = 48, 96, 192: MINI 28–29, Taylor–Hood P2 19–21, Crouzeix–Raviart 29; ρ = 1e3
    ‖A‖₁/‖C‖₁²: with 1 the P2 multipliers took 183–428 iterations, with 1e4 the
    solution moved 3e-11 from the direct one).

    Attributes
    ----------
    rtol : float
        Relative residual of the conjugate gradients (1e-12: the solution agrees with a
        direct solve to about 1e-11 relative).
    maxiter : int
    rho : float
        ρ relative to ‖A‖₁ / ‖C‖₁².
    """

    name = "schur-cg"
    blocks = True
    rtol = 1e-12
    maxiter = 1000
    rho = 1e3

    def solve_blocks(self, K, b, blocks: Blocks) -> tuple[np.ndarray, int]:
        """x with K x = b (zero on the rows not in `blocks`) and the number of CG iterations.

        Raises
        ------
        SolverError
            If the conjugate gradients do not converge, or the multiplier rows couple
            to the pressure or to themselves (the augmented Lagrangian would change
            the solution).
        """
        import scipy.sparse as sps
        import scipy.sparse.linalg as spla

        n_total = K.shape[0]
        A, G, D, f, g, r = _augmented(K, b, blocks, self.rho, self.name)
        # A_ρ is symmetric positive definite: a symmetric ordering and no pivoting.
        lu = spla.splu(sps.csc_matrix(A), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                       options={"SymmetricMode": True})
        mass = spla.splu(sps.csc_matrix(blocks.mass))
        n_p = len(blocks.p)

        def schur(y):
            return G @ lu.solve(G.T @ y) + D @ y

        def precondition(y):
            out = np.empty_like(y)
            out[:n_p] = mass.solve(y[:n_p])
            out[n_p:] = r * y[n_p:]
            return out

        n = len(blocks.p) + len(blocks.lam)
        count = [0]

        def counted(_):
            count[0] += 1

        y, info = spla.cg(spla.LinearOperator((n, n), matvec=schur), G @ lu.solve(f) - g,
                          M=spla.LinearOperator((n, n), matvec=precondition), rtol=self.rtol, maxiter=self.maxiter,
                          callback=counted)
        if info != 0 or not np.all(np.isfinite(y)):
            raise SolverError(f"schur-cg: the conjugate gradients did not converge to rtol = {self.rtol:g} "
                              f"in {count[0]} iterations")
        return _scattered(n_total, blocks, lu.solve(f - G.T @ y), y), count[0]


class AmgGmres(LinearSolver):
    """GMRES on the whole system, preconditioned by multigrid: no factorisation of the velocity block.

    The system, with the augmented Lagrangian of :class:`SchurCG` (A_ρ = A + ρ CᵀC,
    f_ρ = f + ρ Cᵀ g_λ: the solution unchanged), is K_ρ = [[A_ρ, Gᵀ], [G, −D]]. GMRES
    runs on it preconditioned from the right by the block upper triangle

        P = [[Â, Gᵀ], [0, −Ŝ]],   Â⁻¹ = a V-cycle of smoothed aggregation on A_ρ,
                                  Ŝ⁻¹ = diag(M_p⁻¹ by Chebyshev steps, ρ I),

    M_p the 1/μ-weighted pressure mass matrix (to which the pressure's Schur complement
    is spectrally equivalent for an inf-sup stable pair; a few Chebyshev steps on its
    Jacobi-scaled form, whose spectrum lies in [1/2, 2] for P1, stand for its inverse)
    and ρ I for the multiplier's (C A_ρ⁻¹ Cᵀ → I/ρ as ρ grows). The multigrid
    (``ngslimb.fem.amg``) is built from A_ρ itself, so whatever the solver assembles
    carries over, with the near-kernel modes of `Blocks` and the nodes grouping the two
    components of a velocity dof; on its finest level the velocity unknowns of each
    multiplier row are smoothed together (patches). Measured on the growing perturbed
    semicircle (``benchmarks/large_systems.py``) at M = 64…512: 41–49 iterations with
    MINI, 54–60 with Taylor–Hood P2 (at M = 24…192 on one Stokes problem, from zero:
    MINI 41–47, P2 49–58). Chosen by measurement (MINI, M = 64…256): MINRES with the block
    diagonal took 83–106 iterations for GMRES's 43–53, the lumped pressure mass in
    place of the Chebyshev steps 142–157 MINRES iterations, and NGSolve's ``h1amg`` on a
    form standing for A_ρ (the viscous form with a tangential penalty on Γ1) 73–97
    conjugate-gradient iterations on A_ρ alone, growing, against 17–22 here: no local
    form stands for ρ CᵀC.

    The solve stops on the true residual, scaled by the diagonals of A_ρ, M_p and I/ρ
    (‖S(b − K x)‖ ≤ rtol ‖S b‖; right preconditioning), and starts from the last solution
    on the same mesh (a moved mesh keeps its dofs). With split chords (tied multipliers)
    the solver uses the direct path of :class:`LinearSolver` (``solve_csc``, SuperLU), as
    "schur-cg" does.

    Parameters
    ----------
    rtol : float
        Relative (scaled) residual. 1e-12: the velocity agrees with a direct solve to
        about 1e-12, the pressure 1e-10, the multiplier (held weakly by the augmented
        Lagrangian) 1e-9, relative to their largest values.
    maxiter : int
        GMRES iterations at most (each a V-cycle and a product with K).
    restart : int
        Basis vectors GMRES keeps (its memory: restart × the unknowns).
    rho : float
        ρ relative to ‖A‖₁ / ‖C‖₁², as in :class:`SchurCG`.
    modes : int
        How many of the near-kernel modes of `Blocks` the coarse spaces hold: 2 (the
        translations) or 4 (with the rotation and the dilation).
    theta : float
        Strength threshold of the aggregation.
    pressure_steps : int
        Chebyshev steps on the pressure mass matrix.
    smoothing_steps : int
        Chebyshev steps of the multigrid before and after each coarse correction.
    coarse_size : int
        Unknowns of the multigrid's coarsest level, which is factorised (a few hundred).

    Raises
    ------
    ParameterError
        If a parameter is out of its range.
    """

    name = "amg-gmres"
    blocks = True

    def __init__(self, rtol: float = 1e-12, maxiter: int = 300, restart: int = 20, rho: float = 1e3,
                 modes: int = 4, theta: float = 0.08, pressure_steps: int = 3, smoothing_steps: int = 2,
                 coarse_size: int = 400):
        def check(ok, what, value):
            if not ok:
                raise ParameterError(f"{self.name}: {what}, got {value!r}")

        def integer(v):
            return isinstance(v, (int, np.integer)) and not isinstance(v, bool)

        check(isinstance(rtol, (int, float)) and 0 < rtol < 1, "rtol must lie in (0, 1)", rtol)
        check(integer(maxiter) and maxiter >= 1, "maxiter must be an integer ≥ 1", maxiter)
        check(integer(restart) and restart >= 1, "restart must be an integer ≥ 1", restart)
        check(isinstance(rho, (int, float)) and rho > 0, "rho must be positive", rho)
        check(modes in (2, 4) and integer(modes), "modes must be 2 or 4", modes)
        check(isinstance(theta, (int, float)) and 0 <= theta < 1, "theta must lie in [0, 1)", theta)
        check(integer(pressure_steps) and pressure_steps >= 1, "pressure_steps must be an integer ≥ 1",
              pressure_steps)
        self.rtol, self.maxiter, self.restart, self.rho = float(rtol), int(maxiter), int(restart), float(rho)
        check(integer(smoothing_steps) and smoothing_steps >= 1, "smoothing_steps must be an integer ≥ 1",
              smoothing_steps)
        self.modes, self.theta, self.pressure_steps = int(modes), float(theta), int(pressure_steps)
        check(integer(coarse_size) and coarse_size >= 1, "coarse_size must be an integer ≥ 1", coarse_size)
        self.smoothing_steps, self.coarse_size = int(smoothing_steps), int(coarse_size)

    def solve_blocks(self, K, b, blocks: Blocks) -> tuple[np.ndarray, int]:
        """x with K x = b (zero on the rows not in `blocks`) and the number of GMRES iterations.

        Raises
        ------
        SolverError
            If GMRES does not reach `rtol` in `maxiter` iterations, or the multiplier rows
            couple to the pressure or to themselves.
        """
        if blocks.node is None or blocks.modes is None:
            raise SolverError(f"{self.name}: the blocks carry no velocity nodes and modes")
        t0 = time.perf_counter()
        n_total = K.shape[0]
        only = [K]  # _augmented then holds the only reference to K and frees it early
        del K
        A, G, D, f, g, r = _augmented(only.pop(), b, blocks, self.rho, self.name)
        amg = self._multigrid(A, G, blocks)
        matvec, precondition, S = self._operators(A, G, D, r, amg, blocks)
        t1 = time.perf_counter()
        # The last solution on this mesh (a moved mesh keeps its dofs) starts the next solve.
        start = blocks.kept.get("x")
        z, iterations, converged = gmres(matvec, precondition, S * np.concatenate([f, g]), self.rtol,
                                         self.maxiter, self.restart,
                                         None if start is None or len(start) != len(S) else start / S)
        log.debug("%s: setup %.3f s (levels %s), GMRES %.3f s", self.name, t1 - t0, amg.sizes,
                  time.perf_counter() - t1)
        y = S * z
        if not converged or not np.all(np.isfinite(y)):
            raise SolverError(f"{self.name}: GMRES did not converge to rtol = {self.rtol:g} in {iterations} "
                              "iterations")
        blocks.kept["x"] = y
        n_u = len(blocks.u)
        return _scattered(n_total, blocks, y[:n_u], y[n_u:]), iterations

    def _multigrid(self, A, G, blocks: Blocks) -> SmoothedAggregation:
        """The V-cycle on A_ρ; the multiplier rows' patches and the aggregates kept with the mesh's blocks."""
        if "patches" not in blocks.kept:  # the multiplier rows' pattern: the mesh's
            blocks.kept["patches"] = _patches(G[len(blocks.p):], blocks.node)
        amg = SmoothedAggregation(A, blocks.node, blocks.modes[:, :self.modes], theta=self.theta,
                                  degree=self.smoothing_steps, coarse_size=self.coarse_size,
                                  aggregates=blocks.kept.get("aggregates"), patches=blocks.kept["patches"])
        blocks.kept["aggregates"] = amg.aggregates  # the mesh's pattern: reused on its next solves
        return amg

    def _operators(self, A, G, D, r: float, amg, blocks: Blocks):
        """The scaled system S K_ρ S, its scaled preconditioner S⁻¹ P⁻¹ S⁻¹ (both as functions) and S."""
        import scipy.sparse as sps

        mass = sps.csr_matrix(blocks.mass)
        jacobi = 1 / mass.diagonal()
        high = 1.1 * largest_eigenvalue(mass, sps.diags(jacobi))
        n_u, n_p = len(blocks.u), len(blocks.p)
        GT = G.T  # a view (CSC): no second copy

        def matvec(x):
            y = x[n_u:]
            return np.concatenate([A @ x[:n_u] + GT @ y, G @ x[:n_u] - D @ y])

        def precondition(res):
            out = np.empty_like(res)
            out[n_u:n_u + n_p] = -chebyshev(mass, jacobi, res[n_u:n_u + n_p], np.zeros(n_p), high / 4, high,
                                            self.pressure_steps)
            out[n_u + n_p:] = -r * res[n_u + n_p:]
            out[:n_u] = amg(res[:n_u] - GT @ out[n_u:])
            return out

        # GMRES on S K S (S b), S diagonal: the residual weighed by the diagonals of what the
        # preconditioner stands for (A_ρ, M_p, I/ρ), so that no block's rows drown the others'
        # (unscaled, the multiplier rows, of size μh, were left 1e3 times less accurate).
        S = np.concatenate([1 / np.sqrt(A.diagonal()), np.sqrt(jacobi), np.full(len(blocks.lam), np.sqrt(r))])

        def scaled_matvec(z):
            return S * matvec(S * z)

        def scaled_precondition(z):
            return precondition(z / S) / S

        return scaled_matvec, scaled_precondition, S

    def __repr__(self) -> str:
        return f"<linear solver {self.name} rtol={self.rtol:g} maxiter={self.maxiter}>"


def _patches(C, node: np.ndarray) -> list:
    """The velocity unknowns of each multiplier row of C (its chords' nodes, both components), one array each."""
    import scipy.sparse as sps

    C = sps.csr_matrix(C)
    order = np.argsort(node, kind="stable")
    start = np.searchsorted(node[order], np.arange(node.max() + 2))
    patches = []
    for i in range(C.shape[0]):
        nodes = np.unique(node[C.indices[C.indptr[i]:C.indptr[i + 1]]])
        if len(nodes):
            patches.append(np.sort(np.concatenate([order[start[k]:start[k + 1]] for k in nodes])))
    return patches


class CallableSolver(LinearSolver):
    """A user's ``solver(K, b) -> x`` (K: scipy.sparse.csc_matrix, b: ndarray)."""

    name = "callable"

    def __init__(self, fn):
        self.fn = fn
        self.name = getattr(fn, "__name__", "callable")

    def solve_csc(self, K, b):
        return self.fn(K, b)


#: Linear solvers by name (``numerics.inverse``).
SOLVERS = Registry("numerics.inverse", [Umfpack(), SuperLU(), SchurCG(), AmgGmres()])


def linear_solver(spec) -> LinearSolver:
    """A LinearSolver from a name in ``SOLVERS``, a LinearSolver, or a callable ``solver(K, b)``."""
    if isinstance(spec, LinearSolver):
        return spec
    if isinstance(spec, str):
        return SOLVERS.lookup(spec)
    if callable(spec):
        return CallableSolver(spec)
    raise ParameterError(f"numerics.inverse must be one of {sorted(SOLVERS)} or a callable solver(K, b), got {spec!r}")
