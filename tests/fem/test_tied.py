"""The tied system Eᵀ K E formed by a map fixed with the mesh (ngslimb.fem.tied), and its in-place refactorisation."""

import numpy as np
import pytest
import scipy.sparse as sps
import scipy.sparse.linalg as spla

from ngslimb.fem.tied import tie_map


def _system(n=60, seed=0):
    rng = np.random.default_rng(seed)
    K = sps.random(n, n, density=0.08, random_state=rng, format="csr") + sps.eye(n, format="csr") * 4.0
    K.sort_indices()
    # E: most dofs kept as they are, some dropped, some written through one or two masters (a tie), two
    # extra unknowns: the shapes of elements.Ties.
    keep = np.setdiff1d(np.arange(n), [3, 7, 11, 20])
    rows, cols, w = list(keep), list(range(len(keep))), [1.0] * len(keep)
    m = len(keep) + 2
    for r, (c1, c2) in zip((7, 11, 20), ((0, 5), (m - 2, 9), (m - 1, m - 2)), strict=True):
        rows += [r, r]
        cols += [c1, c2]
        w += list(rng.uniform(-1, 1, 2))
    return K, sps.csr_matrix((w, (rows, cols)), shape=(n, m))


def test_the_map_gives_the_product_for_any_values_of_the_pattern():
    K, E = _system()
    P_indptr, P_indices, S = tie_map(K.indptr, K.indices, E)
    for seed in (1, 2):
        data = np.random.default_rng(seed).normal(size=K.nnz)
        K2 = sps.csr_matrix((data, K.indices, K.indptr), shape=K.shape)
        P = sps.csr_matrix((S @ data, P_indices, P_indptr), shape=(E.shape[1],) * 2)
        assert np.abs((P - E.T @ K2 @ E).toarray()).max() < 1e-13
    assert np.all(np.diff(P_indptr) >= 0) and all(
        np.all(np.diff(P_indices[a:b]) > 0) for a, b in zip(P_indptr[:-1], P_indptr[1:], strict=True))


def test_umfpack_refactorised_in_place_solves_as_superlu_does():
    pytest.importorskip("ngsolve")
    from ngslimb.fem.inverse import SOLVERS

    K, E = _system()
    P_indptr, P_indices, S = tie_map(K.indptr, K.indices, E)
    m = E.shape[1]
    in_place, each = (SOLVERS[name].refactorisable(P_indptr, P_indices, m) for name in ("umfpack", "superlu"))
    b = np.arange(m, dtype=float)
    for scale in (1.0, 3.0, -0.5):  # new values, the same pattern: a refactorisation
        values = S @ (scale * K.data + np.cos(np.arange(K.nnz)))
        A = sps.csr_matrix((values, P_indices, P_indptr), shape=(m, m)).tocsc()
        x = spla.spsolve(A, b)
        for f in (in_place, each):
            assert np.abs(f.solve(values, b) - x).max() < 1e-10 * np.abs(x).max()
    assert in_place.inv is not None


def test_taylor_hood_on_split_chords_solves_as_before_and_again_on_the_same_mesh():
    # maxh = 0.07 splits 16 chords of three-bumps (M = 48); TH2's multiplier has a mode inside each
    # chord, so every solve is the tied system: formed and factorised once on the first solve,
    # through the mesh's map from the second on, refactorised in place from the third: with
    # UMFPACK, SuperLU's solution to round-off each time.
    pytest.importorskip("ngsolve")
    from ngslimb import shapes
    from ngslimb.fem.stokes import StokesSolver
    from ngslimb.mesh.domain import mesh_domain
    from ngslimb.model.physics import Physics

    ph = Physics(1.0, 2.0, 0.5)
    dom = mesh_domain(shapes.three_bumps(M=48), n_axis=20, maxh=0.07)
    assert len(dom.inserted) == 16
    ref = StokesSolver(ph, element="taylor-hood", inverse="superlu").solve(dom).gfu.vec.FV().NumPy().copy()
    solver = StokesSolver(ph, element="taylor-hood")
    x = solver.solve(dom).gfu.vec.FV().NumPy()
    assert np.abs(x - ref).max() < 1e-10 * np.abs(ref).max() and "tied" not in solver._cache
    for _ in range(2):
        x = solver.solve(dom).gfu.vec.FV().NumPy()
        assert np.abs(x - ref).max() < 1e-10 * np.abs(ref).max()
    assert solver._cache["tied"].factor.inv is not None


def test_a_callable_solver_gets_every_tied_system_as_a_scipy_matrix():
    # scikit-fem's solver=: the tied systems of the second and later solves on a mesh reach it too,
    # each a CSC matrix with the same solution as SuperLU's.
    pytest.importorskip("ngsolve")
    from ngslimb import shapes
    from ngslimb.fem.stokes import StokesSolver
    from ngslimb.mesh.domain import mesh_domain
    from ngslimb.model.physics import Physics

    seen = []

    def solver(K, b):
        seen.append(K.format)
        return spla.spsolve(K, b)

    ph = Physics(1.0, 2.0, 0.5)
    dom = mesh_domain(shapes.three_bumps(M=48), n_axis=20, maxh=0.07)
    ref = StokesSolver(ph, element="taylor-hood", inverse="superlu").solve(dom).gfu.vec.FV().NumPy().copy()
    s = StokesSolver(ph, element="taylor-hood", inverse=solver)
    for _ in range(3):
        x = s.solve(dom).gfu.vec.FV().NumPy()
        assert np.abs(x - ref).max() < 1e-10 * np.abs(ref).max()
    assert seen == ["csc"] * 3
