"""Right-preconditioned GMRES on numpy vectors (for ``numerics.inverse = "amg-gmres"``).

Right preconditioning, K P⁻¹ y = b with x = P⁻¹ y, makes the residual GMRES minimises
the true one, ‖b − K x‖, whatever the preconditioner (left preconditioning, and
MINRES, measure it in the preconditioner's norm, in which ρ on the multiplier weighs
its rows by 1e3/h² against the others: measured, a MINRES stopped at 1e−10 there left
a relative error of 1e−5). The Arnoldi basis is orthogonalised by classical Gram–Schmidt
(matrix–vector products of the basis, not one inner product at a time), a second time
where a vector lost more than 30 % of its norm to the first.
"""

from __future__ import annotations

import numpy as np

__all__ = ["gmres"]


def gmres(matvec, precondition, b: np.ndarray, rtol: float, maxiter: int, restart: int = 60, x0=None):
    """x with ‖b − K x‖ ≤ rtol ‖b‖ (K x = matvec(x)), from `x0` (default 0).

    Parameters
    ----------
    matvec, precondition : callable, ndarray (n,) -> ndarray (n,)
        K x, and an approximation of K⁻¹ r (a fixed linear map).
    b : ndarray, shape (n,)
    rtol : float
    maxiter : int
        Iterations in all (a preconditioner application and a product with K each).
    restart : int
        Basis vectors kept before a restart (memory: restart × n floats).
    x0 : ndarray, shape (n,), optional
        The start.

    Returns
    -------
    x : ndarray, shape (n,)
    iterations : int
    converged : bool
        Whether the true relative residual reached `rtol`.
    """
    n = len(b)
    bnorm = np.sqrt((b * b).sum())
    if bnorm == 0:
        return np.zeros(n), 0, True
    x = np.zeros(n) if x0 is None else np.array(x0, dtype=float)
    m = max(1, min(restart, maxiter))
    V = np.empty((m + 1, n))
    H = np.zeros((m + 1, m))
    iterations = 0
    r = b.copy() if x0 is None else b - matvec(x)
    while iterations < maxiter:
        beta = np.sqrt((r * r).sum())
        if beta <= rtol * bnorm:
            return x, iterations, True
        V[0] = r / beta
        g = np.zeros(m + 1)
        g[0] = beta
        cs, sn = np.zeros(m), np.zeros(m)
        H[:] = 0.0
        k = 0
        while k < m and iterations < maxiter:
            w = matvec(precondition(V[k]))
            iterations += 1
            before = np.sqrt((w * w).sum())
            h = V[:k + 1] @ w
            w -= h @ V[:k + 1]
            after = np.sqrt((w * w).sum())
            if after < 0.7 * before:  # cancellation (Daniel–Gragg–Kaufman–Stewart): a second pass
                h2 = V[:k + 1] @ w
                w -= h2 @ V[:k + 1]
                h += h2
                after = np.sqrt((w * w).sum())
            H[:k + 1, k] = h
            H[k + 1, k] = after
            breakdown = H[k + 1, k] == 0  # the solution lies in the basis already
            if not breakdown:
                V[k + 1] = w / H[k + 1, k]
            for i in range(k):  # the earlier rotations, on the new column
                t = cs[i] * H[i, k] + sn[i] * H[i + 1, k]
                H[i + 1, k] = -sn[i] * H[i, k] + cs[i] * H[i + 1, k]
                H[i, k] = t
            den = np.hypot(H[k, k], H[k + 1, k])
            cs[k], sn[k] = H[k, k] / den, H[k + 1, k] / den
            H[k, k], H[k + 1, k] = den, 0.0
            g[k + 1] = -sn[k] * g[k]
            g[k] *= cs[k]
            k += 1
            if breakdown or abs(g[k]) <= rtol * bnorm:
                break
        y = np.linalg.solve(np.triu(H[:k, :k]), g[:k])
        x += precondition(y @ V[:k])
        r = b - matvec(x)
    beta = np.sqrt((r * r).sum())
    return x, iterations, bool(beta <= rtol * bnorm)
