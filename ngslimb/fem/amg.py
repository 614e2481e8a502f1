"""Smoothed aggregation multigrid for the velocity block (scipy only; ``numerics.inverse = "amg-gmres"``).

An algebraic multigrid built from the assembled matrix alone (Vaněk, Mandel & Brezina
1996), so whatever form the solver assembles (curl–div or symmetric gradient, a
variable or weighted μ, the augmented Lagrangian's ρ CᵀC) it carries over:

* the unknowns are grouped by *node*, the components of one velocity dof (both
  components of a vertex value, of an edge mode): the augmented Lagrangian couples
  them strongly along the tangent of Γ1, and the smoother and the aggregation must see
  the 2 × 2 block, not two scalars (with scalar Jacobi the normal component on Γ1 is
  not smoothed at all: 118–200 conjugate-gradient iterations at M = 64…256 against
  19–22 with node blocks, measured on the velocity block of the perturbed semicircle);
* nodes are aggregated along strong couplings, ‖A_IJ‖ ≥ θ (‖A_II‖ ‖A_JJ‖)^½;
* the tentative prolongator interpolates given near-kernel modes of the operator (the
  translations, the rotation, ...) aggregate by aggregate, orthonormalised there;
* it is smoothed by one damped block-Jacobi step, P = (I − ω D⁻¹A) T, and the coarse
  matrix is the Galerkin product PᵀAP, down to a few hundred unknowns, factorised;
* the smoother is a Chebyshev polynomial in D⁻¹A (D the node-block diagonal), the same
  before and after the coarse correction, so a V-cycle is a symmetric positive definite
  preconditioner. On the finest level D may hold larger blocks, *patches*, the unknowns
  of one constraint of the augmented Lagrangian: in a hierarchical P2 basis a multiplier
  row couples the vertex and edge modes of its chords as strongly as a node's components
  (measured on the Taylor–Hood P2 velocity block with ρ CᵀC: 95–130 conjugate-gradient
  iterations at M = 32, 64 with node blocks, 17–18 at M = 32…128 with the patches;
  MINI 21 → 17).

The aggregates depend on the sparsity pattern and only weakly on the values, so they
can be kept for the next matrix of the same mesh (``aggregates=``).
"""

from __future__ import annotations

import numpy as np

__all__ = ["SmoothedAggregation", "node_blocks_inverse", "patch_inverse", "chebyshev", "largest_eigenvalue"]


def _strong_graph(A, node: np.ndarray, nnode: int, theta: float):
    """The node graph (scipy CSR, no diagonal) of the strong couplings of A."""
    import scipy.sparse as sps

    # The Frobenius norms of the node blocks, Nᵀ (A∘A) N with N the unknowns' incidence on
    # the nodes: products of sparse matrices, lighter than A in coordinates with its node pairs.
    N = sps.csr_matrix((np.ones(len(node)), (np.arange(len(node)), node)), shape=(len(node), nnode))
    S = sps.csr_matrix(N.T @ (sps.csr_matrix(A).multiply(A) @ N))
    S.data = np.sqrt(S.data)
    d = S.diagonal()
    rows = np.repeat(np.arange(nnode), np.diff(S.indptr))
    keep = (rows != S.indices) & (S.data >= theta * np.sqrt(d[rows] * d[S.indices]))
    return sps.csr_matrix((np.ones(int(keep.sum())), (rows[keep], S.indices[keep])), shape=(nnode, nnode))


def _aggregate(G) -> tuple[np.ndarray, int]:
    """Aggregate number of each node, and their count (greedy: a root and its strong neighbours).

    First pass: a node whose strong neighbours are all free becomes a root, its
    neighbourhood an aggregate. Second: a node left over joins a neighbouring aggregate.
    Third: what is still left (no aggregated neighbour) forms aggregates of its own.
    """
    n = G.shape[0]
    ptr, ind = G.indptr.tolist(), G.indices.tolist()
    agg = [-1] * n
    count = 0
    for i in range(n):
        if agg[i] >= 0:
            continue
        nb = ind[ptr[i]:ptr[i + 1]]
        if all(agg[j] < 0 for j in nb):
            agg[i] = count
            for j in nb:
                agg[j] = count
            count += 1
    for i in range(n):
        if agg[i] < 0:
            for j in ind[ptr[i]:ptr[i + 1]]:
                if agg[j] >= 0:
                    agg[i] = agg[j]
                    break
    for i in range(n):
        if agg[i] < 0:
            agg[i] = count
            for j in ind[ptr[i]:ptr[i + 1]]:
                if agg[j] < 0:
                    agg[j] = count
            count += 1
    return np.array(agg, dtype=np.int64), count


def _tentative(agg_of_dof: np.ndarray, nagg: int, B: np.ndarray, tol: float = 1e-10):
    """T (n × nc) with orthonormal columns per aggregate spanning B there; the coarse modes; coarse nodes.

    Modified Gram–Schmidt per aggregate, all aggregates at once; a mode that vanishes
    on an aggregate (a translation in x on nodes whose x component is fixed) is dropped there.
    """
    import scipy.sparse as sps

    n, k = B.shape
    Q = np.zeros((n, k))
    R = np.zeros((nagg, k, k))
    kept = np.zeros((nagg, k), dtype=bool)
    for j in range(k):
        v = B[:, j].copy()
        for i in range(j):
            r = np.bincount(agg_of_dof, Q[:, i] * v, minlength=nagg)
            R[:, i, j] = r
            v -= r[agg_of_dof] * Q[:, i]
        norm = np.sqrt(np.bincount(agg_of_dof, v * v, minlength=nagg))
        scale = np.sqrt(np.bincount(agg_of_dof, B[:, j] ** 2, minlength=nagg))
        ok = norm > tol * np.maximum(scale, np.finfo(float).tiny)
        kept[:, j] = ok
        R[:, j, j] = np.where(ok, norm, 0.0)
        Q[:, j] = np.where(ok[agg_of_dof], v / np.where(ok, norm, 1.0)[agg_of_dof], 0.0)
    column = np.cumsum(kept.ravel()).reshape(nagg, k) - 1
    rows, cols, vals = [], [], []
    for j in range(k):
        m = kept[agg_of_dof, j]
        rows.append(np.flatnonzero(m))
        cols.append(column[agg_of_dof[m], j])
        vals.append(Q[m, j])
    nc = int(kept.sum())
    T = sps.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, nc))
    Bc = np.zeros((nc, k))
    for j in range(k):
        Bc[column[kept[:, j], j]] = R[kept[:, j], j, :]
    coarse_node = np.repeat(np.arange(nagg), kept.sum(axis=1))
    return T, Bc, coarse_node


def node_blocks_inverse(A, node: np.ndarray, nnode: int):
    """D⁻¹ (scipy CSR): the inverse of A's diagonal blocks, one block per node."""
    import scipy.sparse as sps

    n = len(node)
    counts = np.bincount(node, minlength=nnode)
    kmax = int(counts.max())
    order = np.argsort(node, kind="stable")
    start = np.concatenate([[0], np.cumsum(counts)[:-1]])
    pos = np.empty(n, dtype=np.int64)
    pos[order] = np.arange(n) - start[node[order]]  # place of each dof within its node
    blocks = np.zeros((nnode, kmax, kmax))
    Ac = A.tocoo()
    m = node[Ac.row] == node[Ac.col]
    np.add.at(blocks, (node[Ac.row[m]], pos[Ac.row[m]], pos[Ac.col[m]]), Ac.data[m])
    for p in range(kmax):
        blocks[counts <= p, p, p] = 1.0  # the nodes with fewer dofs: padded with the identity
    inv = np.linalg.inv(blocks)
    dof = np.full((nnode, kmax), -1)
    dof[node, pos] = np.arange(n)
    rows, cols, vals = [], [], []
    for p in range(kmax):
        for q in range(kmax):
            ok = (dof[:, p] >= 0) & (dof[:, q] >= 0)
            rows.append(dof[ok, p])
            cols.append(dof[ok, q])
            vals.append(inv[ok, p, q])
    return sps.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))


def patch_inverse(A, node: np.ndarray, nnode: int, patches):
    """An additive Schwarz D⁻¹ (scipy CSR): Σ over `patches` of the inverse of A's block on each, node blocks elsewhere.

    `patches` are arrays of unknowns (they may overlap); an unknown in no patch is
    smoothed by its node's block (:func:`node_blocks_inverse`). The blocks are gathered
    from A's sorted (row, column) keys and inverted in batches of equal size.
    """
    import scipy.sparse as sps

    n = A.shape[0]
    A = sps.csr_matrix(A)
    A.sort_indices()
    keys = np.repeat(np.arange(n, dtype=np.int64), np.diff(A.indptr)) * n + A.indices
    covered = np.zeros(n, dtype=bool)
    rows, cols, vals = [], [], []
    for m in sorted({len(p) for p in patches}):
        dofs = np.array([p for p in patches if len(p) == m], dtype=np.int64)  # (count, m)
        covered[dofs.ravel()] = True
        r = np.repeat(dofs, m, axis=1).ravel()
        c = np.tile(dofs, (1, m)).ravel()
        at = np.minimum(np.searchsorted(keys, r * n + c), len(keys) - 1)
        block = np.where(keys[at] == r * n + c, A.data[at], 0.0).reshape(len(dofs), m, m)
        rows.append(r)
        cols.append(c)
        vals.append(np.linalg.inv(block).ravel())
    D = node_blocks_inverse(A, node, nnode).tocoo()
    off = ~covered[D.row]
    rows.append(D.row[off])
    cols.append(D.col[off])
    vals.append(D.data[off])
    return sps.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))


def largest_eigenvalue(A, Dinv, steps: int = 12) -> float:
    """An estimate of the largest eigenvalue of D⁻¹A (power iteration from a fixed start)."""
    x = np.random.default_rng(0).standard_normal(A.shape[0])
    lam = 1.0
    for _ in range(steps):
        y = Dinv @ (A @ x)
        norm = np.sqrt((y * y).sum())
        lam = norm / np.sqrt((x * x).sum())
        x = y / norm
    return lam


def chebyshev(A, Dinv, b, x, low: float, high: float, degree: int):
    """x improved by `degree` Chebyshev steps for A x = b, preconditioned by Dinv (eigenvalues in [low, high]).

    `Dinv` is a matrix or an array (a diagonal). A fixed polynomial: the same linear map
    for every b, so it can serve inside a preconditioner of a Krylov method.
    """
    apply = (lambda r: Dinv * r) if isinstance(Dinv, np.ndarray) else (lambda r: Dinv @ r)
    theta, delta = (high + low) / 2, (high - low) / 2
    sigma = theta / delta
    rho = 1 / sigma
    r = apply(b - A @ x if x.any() else b)
    d = r / theta
    for _ in range(degree):
        x = x + d
        r = r - apply(A @ d)
        rho_next = 1 / (2 * sigma - rho)
        d = rho_next * rho * d + 2 * rho_next / delta * r
        rho = rho_next
    return x


class SmoothedAggregation:
    """A smoothed aggregation V-cycle for a symmetric positive definite A.

    Parameters
    ----------
    A : scipy.sparse matrix, shape (n, n)
    node : ndarray of int, shape (n,)
        The node of each unknown (0 … nnode − 1): the unknowns of one node are
        smoothed and aggregated together.
    modes : ndarray, shape (n, k)
        Near-kernel modes of A (fields of small energy per unit size: translations, ...).
    theta : float
        Strength threshold of the aggregation.
    coarse_size : int
        Unknowns at which the hierarchy stops; the coarsest matrix is factorised.
    degree : int
        Chebyshev steps before and after each coarse correction.
    aggregates : list of ndarray, optional
        The aggregates of an earlier hierarchy of the same pattern (``.aggregates``), kept.
    patches : list of ndarray of int, optional
        Groups of unknowns smoothed together on the finest level (:func:`patch_inverse`).

    Attributes
    ----------
    levels : list of dict
        "A", "Dinv", "high" (the bound of D⁻¹A's spectrum) and, on all but the last,
        "P" (the prolongation).
    aggregates : list of ndarray
        Node → aggregate on each level but the last.
    """

    def __init__(self, A, node, modes, theta: float = 0.08, coarse_size: int = 400, degree: int = 2,
                 max_levels: int = 12, aggregates=None, patches=None):
        import scipy.sparse as sps
        import scipy.sparse.linalg as spla

        self.degree = degree
        self.levels = []
        self.aggregates = []
        A = sps.csr_matrix(A)
        node = np.asarray(node)
        B = np.asarray(modes, dtype=float)
        nnode = int(node.max()) + 1 if len(node) else 0
        while True:
            if patches and not self.levels:  # the constraints' patches live on the finest level only
                Dinv = patch_inverse(A, node, nnode, patches)
            else:
                Dinv = node_blocks_inverse(A, node, nnode)
            # 1.1: a power iteration's estimate is below the true bound
            level = dict(A=A, Dinv=Dinv, high=1.1 * largest_eigenvalue(A, Dinv))
            self.levels.append(level)
            if A.shape[0] <= coarse_size or len(self.levels) == max_levels:
                break
            depth = len(self.aggregates)
            if aggregates is not None and depth < len(aggregates) and len(aggregates[depth]) == nnode:
                agg = aggregates[depth]
                nagg = int(agg.max()) + 1
            else:
                agg, nagg = _aggregate(_strong_graph(A, node, nnode, theta))
            T, B, coarse_node = _tentative(agg[node], nagg, B)
            if T.shape[1] > 0.8 * A.shape[0]:  # no longer coarsening: factorise this level
                break
            self.aggregates.append(agg)
            # P = T − ω D⁻¹A T, ω = 4/3 over the bound (the damping of smoothed aggregation),
            # one temporary at a time: these products were the peak of the setup
            DAT = Dinv @ (A @ T)
            DAT.data *= -4 / 3 / level["high"]
            P = level["P"] = sps.csr_matrix(T + DAT)
            del DAT, T
            A = sps.csr_matrix(P.T @ (A @ P))  # Pᵀ (A P): the narrower product first
            node, nnode = coarse_node, nagg
        self._coarse = spla.splu(sps.csc_matrix(self.levels[-1]["A"]))

    @property
    def sizes(self) -> list[int]:
        """Unknowns on each level, finest first."""
        return [lev["A"].shape[0] for lev in self.levels]

    def __call__(self, b: np.ndarray) -> np.ndarray:
        """One V-cycle from zero for A x = b: an approximation of A⁻¹ b."""
        return self._cycle(0, b)

    def _cycle(self, depth: int, b):
        lev = self.levels[depth]
        if depth == len(self.levels) - 1:
            return self._coarse.solve(b)
        A, Dinv, high = lev["A"], lev["Dinv"], lev["high"]
        # Chebyshev on [high / 30, high]: the upper part of the spectrum, left to the coarse grid below
        x = chebyshev(A, Dinv, b, np.zeros_like(b), high / 30, high, self.degree)
        x = x + lev["P"] @ self._cycle(depth + 1, lev["P"].T @ (b - A @ x))  # Pᵀ as a view: no copy kept
        return chebyshev(A, Dinv, b, x, high / 30, high, self.degree)
