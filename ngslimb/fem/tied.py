"""The tied system Eᵀ K E of one mesh, formed through a map fixed with the mesh (SPEC §3).

Where Netgen split chords of Γ1, the multiplier stays one polynomial per chord: the
solution is u = E y (``elements.Ties``) and (18)–(25) are solved as Eᵀ K E y = Eᵀ F.
On one mesh K keeps its pattern and only its values change (the stages of a step on
the moved mesh), and the entries of Eᵀ K E are linear in K's: the pattern of Eᵀ K E
and the sparse map from K's entries to its entries are computed once per mesh, on
its second solve (``StokesSolver._scipy_solve``: a mesh solved once forms Eᵀ K E
directly). A solve then maps the values (one sparse product) and refactorises in place
where the solver can (``LinearSolver.refactorisable``: UMFPACK keeps its symbolic
analysis), instead of forming Eᵀ K E and factorising it from scratch.
"""

from __future__ import annotations

import logging

import numpy as np

__all__ = ["TiedSystem", "tie_map"]

log = logging.getLogger(__name__)


def tie_map(indptr, indices, E):
    """The pattern of Eᵀ K E and the map from K's entries to it, for every K of the pattern (`indptr`, `indices`).

    Parameters
    ----------
    indptr, indices : ndarray
        K's CSR pattern (n × n).
    E : scipy.sparse.csr_matrix, shape (n, m)

    Returns
    -------
    P_indptr, P_indices : ndarray
        The CSR pattern of Eᵀ K E (m × m; every entry any K of the pattern can fill, sorted).
    S : scipy.sparse.csr_matrix, shape (nnz(P), nnz(K))
        data(Eᵀ K E) = S @ data(K).
    """
    import scipy.sparse as sps

    indptr, indices = np.asarray(indptr, dtype=np.int64), np.asarray(indices, dtype=np.int64)
    n, m = E.shape
    E = sps.csr_matrix(E)
    rows = np.repeat(np.arange(n), np.diff(indptr))  # k of each entry K_kl (l = indices)
    count = np.diff(E.indptr)

    def expand(owner, entry):
        # For each item (its dof in `owner`), one copy per entry of E's row of that dof: the item's index
        # and the position of that entry in E.data.
        c = count[owner]
        item = np.repeat(np.arange(len(owner)), c)
        start = np.repeat(E.indptr[owner] - np.cumsum(c) + c, c)
        return entry[item], start + np.arange(len(item))

    # K_kl contributes E_ki K_kl E_lj to (i, j): over E's row k, then over E's row l.
    e1, pa = expand(rows, np.arange(len(indices)))
    e2, pb = expand(indices[e1], np.arange(len(e1)))
    e, pa = e1[e2], pa[e2]
    i, j = E.indices[pa], E.indices[pb]
    lin, where = np.unique(i * m + j, return_inverse=True)
    P_rows, P_indices = lin // m, lin % m
    P_indptr = np.r_[0, np.cumsum(np.bincount(P_rows, minlength=m))]
    S = sps.csr_matrix((E.data[pa] * E.data[pb], (where, e)), shape=(len(lin), len(indices)))
    return P_indptr, P_indices, S


class TiedSystem:
    """Eᵀ K E y = Eᵀ F on one mesh, K of a fixed pattern (module docstring).

    Parameters
    ----------
    indptr, indices : ndarray
        K's CSR pattern.
    E : scipy.sparse.csr_matrix
        u = E y: the free dofs kept, the tied ones written through their masters.
    solver : LinearSolver
        Its ``refactorisable`` factorises the reduced system.
    """

    def __init__(self, indptr, indices, E, solver):
        self.indptr, self.indices = np.array(indptr), np.array(indices)
        self.E, self.ET = E.tocsr(), E.T.tocsr()
        P_indptr, P_indices, self.S = tie_map(self.indptr, self.indices, self.E)
        self.factor = solver.refactorisable(P_indptr, P_indices, E.shape[1])
        log.debug("tied system: %d unknowns, %d -> %d entries", E.shape[1], len(self.indices), len(P_indices))

    def fits(self, indptr, indices) -> bool:
        """Whether K of this pattern is the one the map was made for."""
        return np.array_equal(indptr, self.indptr) and np.array_equal(indices, self.indices)

    def solve(self, data, F) -> np.ndarray:
        """u = E y with Eᵀ K E y = Eᵀ F, K's entries `data` (in the pattern's order)."""
        return self.E @ self.factor.solve(self.S @ np.asarray(data, dtype=float), self.ET @ F)
