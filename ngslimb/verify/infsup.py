"""The discrete inf-sup constant of an element's velocity–pressure pair on a mesh.

For the pair (W_h, Q_h) of (18)–(25) the constant is

    β_h = inf_{q ∈ Q_h} sup_{w ∈ W_h⁰} (div w, q) / (‖w‖_H1 ‖q‖_L2),

with W_h⁰ the velocities the multiplier's constraint (20) allows, c(w, λ) = 0 for
every λ of Λ_h: the space the pressure has to control in the hybrid problem. β_h²
is the smallest eigenvalue of the Schur complement S = B K⁻¹ Bᵀ against the
pressure mass matrix, S x = λ M_p x, where K is the H1 inner product on W_h
constrained by the multiplier (a saddle-point system of its own) and B the
divergence. A stable family keeps β_h bounded away from 0 as the mesh is refined; an
unstable one (a spurious pressure mode, a singular vertex) has β_h → 0 or = 0.

The smallest eigenvalue is found by Lanczos iteration (``scipy.sparse.linalg.eigsh``),
one solve with the factorised K per step; nothing dense is formed.
"""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError
from ..fem.element import ELEMENTS

__all__ = ["infsup_constant"]


def _csr(mat, rows=None, cols=None):
    """An NGSolve sparse matrix as scipy CSR, restricted to rows × cols (index arrays)."""
    import scipy.sparse as sps

    vals, c, indptr = mat.CSR()
    A = sps.csr_matrix((np.array(vals), np.array(c), np.array(indptr)), shape=(mat.height, mat.width))
    if rows is not None:
        A = A[rows]
    if cols is not None:
        A = A[:, cols]
    return A


def _free(space) -> np.ndarray:
    return np.flatnonzero(np.array(list(space.FreeDofs()), dtype=bool))


def infsup_constant(domain, element: str = "mini", order: int | None = None, *, spaces=None,
                    constrained: bool = True, tol: float = 1e-8) -> float:
    """β_h of the element's pair on `domain`'s mesh (see the module docstring).

    Parameters
    ----------
    domain : MeshedDomain
        Its mesh must keep every chord of Γ1 whole (the multiplier is then one
        function per chord without ties); curved meshes are fine.
    element : str
        A key of ``elements.ELEMENTS``.
    order : int, optional
        Velocity order (the element's default if None).
    spaces : Spaces, optional
        The triple to measure instead of the element's own (e.g. a pair on a mesh it is
        not meant for).
    constrained : bool
        Restrict the velocities by the multiplier's constraint (20) (default); False:
        all of W_h (the classical constant).
    tol : float
        Relative tolerance of the eigenvalue.

    Returns
    -------
    float
        β_h ≥ 0 (0 within the tolerance for a pair with a spurious pressure mode).
    """
    import ngsolve as ng
    import scipy.sparse as sps
    import scipy.sparse.linalg as spla


    if len(domain.inserted):
        raise ParameterError("infsup_constant needs a mesh that keeps every chord of Γ1 whole")
    if spaces is None:
        el = ELEMENTS.lookup(element)
        spaces = el.spaces(domain.mesh, el.order_of(order))
    V, Q, L = spaces.V, spaces.Q, spaces.L
    with domain.in_place():
        u, w = V.TnT()
        p, q = Q.TnT()
        lam = L.TestFunction()
        nu = ng.specialcf.normal(2)
        a = ng.BilinearForm(V)
        a += (ng.InnerProduct(ng.Grad(u), ng.Grad(w)) + u * w) * ng.dx
        b = ng.BilinearForm(trialspace=V, testspace=Q)
        b += ng.div(u) * q * ng.dx
        m = ng.BilinearForm(Q)
        m += p * q * ng.dx
        c = ng.BilinearForm(trialspace=V, testspace=L)
        c += (u[0] * nu[1] - u[1] * nu[0]) * lam * ng.ds("gamma1")
        for form in (a, b, m, c):
            form.Assemble()
        fv = _free(V)
        A = _csr(a.mat, fv, fv)
        B = _csr(b.mat, None, fv)
        Mp = _csr(m.mat).tocsc()
        if constrained:
            corners = set(domain.vertex_of[[domain.first, -1]].tolist())  # no multiplier at A0, AM (SPEC §3)
            fl = np.array([d for d in _free(L) if d not in corners], dtype=np.int64)
            C = _csr(c.mat, fl, fv)
            K = sps.bmat([[A, C.T], [C, None]], format="csc")
        else:
            K = A.tocsc()
    nv = A.shape[0]
    lu = spla.splu(K)
    Bt = B.T.tocsr()

    def schur(x):
        rhs = np.zeros(K.shape[0])
        rhs[:nv] = Bt @ np.ravel(x)
        return B @ lu.solve(rhs)[:nv]

    n = Q.ndof
    S = spla.LinearOperator((n, n), matvec=schur, dtype=float)
    lam_min = spla.eigsh(S, k=1, M=Mp, which="SA", tol=tol, maxiter=20 * n, return_eigenvectors=False)[0]
    return float(np.sqrt(max(lam_min, 0.0)))
