"""Boundary data on Γ1 as CoefficientFunctions, exact to high order at quadrature points.

The paper feeds (24) the P1 interpolant of the nodal curvatures κ_i. Here the
curvature of the boundary representation is evaluated where the integrals need it:
on each chord A_i A_{i+1} it is a polynomial of degree q in the position of the
quadrature point projected onto the chord,

    s = (X − A_i)·(A_{i+1} − A_i) / |A_{i+1} − A_i|²,      κ_h(X) = Σ_l c_{il} (2s − 1)^l,

interpolating κ of the representation at q + 1 Chebyshev–Lobatto points of the piece.
The projection is a smooth parameter on a straight or a curved mesh edge alike, and
on a chord Netgen split it still refers to the whole chord (SPEC §3). The per-chord
numbers live in piecewise-constant ``SurfaceL2`` functions (one value per boundary
element), so the whole CoefficientFunction is a short compiled expression.
"""

from __future__ import annotations

import numpy as np

__all__ = ["chord_polynomials", "chord_values", "ChordData", "chord_polynomial_cf", "DEFAULT_DEGREE"]

#: Degree q of the per-chord polynomial: its interpolation error, O(h^{q+1}), stays
#: far below the representation's own curvature error.
DEFAULT_DEGREE = 5


def _lobatto(n: int) -> np.ndarray:
    """n Chebyshev–Lobatto points on [0, 1] (n ≥ 2)."""
    return 0.5 * (1 - np.cos(np.pi * np.arange(n) / (n - 1)))


def chord_polynomials(points: np.ndarray, curve, degree: int = DEFAULT_DEGREE, values=None) -> np.ndarray:
    """Coefficients c_{il} of a quantity of the curve per chord, in t = 2s − 1.

    Parameters
    ----------
    points : ndarray, shape (M + 1, 2)
        A0…AM.
    curve : Curve
        The boundary representation (``ngslimb.curve.curvature``): ``curve.point(i, u)`` on
        piece i at local parameter u ∈ [0, 1].
    degree : int
        Polynomial degree q.
    values : callable ``values(i, u) -> ndarray (..., [d])``, optional
        The quantity; default ``curve.curvature``.

    Returns
    -------
    ndarray, shape (M, q + 1) or (M, q + 1, d)
        Monomial coefficients in t ∈ [−1, 1], lowest first.
    """
    P = np.asarray(points, dtype=float)
    M = len(P) - 1
    u = _lobatto(degree + 1)
    i = np.arange(M)[:, None]
    X = curve.point(i, u[None, :])  # (M, q+1, 2)
    vals = (curve.curvature if values is None else values)(i, u[None, :])
    A = P[:-1, None, :]
    d = (P[1:] - P[:-1])[:, None, :]
    s = np.einsum("mjk,mjk->mj", X - A, d) / np.einsum("mjk,mjk->mj", d, d)
    V = (2 * s - 1)[:, :, None] ** np.arange(degree + 1)[None, None, :]  # batched Vandermonde
    rhs = vals if vals.ndim == 3 else vals[:, :, None]
    c = np.linalg.solve(V, rhs)
    return c if vals.ndim == 3 else c[:, :, 0]


def chord_values(coefficients: np.ndarray, i: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Σ_l c_{il} t^l at t = 2s − 1 (Horner), for chord numbers `i` and positions `s`, shape (k,) or (k, d).

    Parameters
    ----------
    coefficients : ndarray, shape (M, q + 1) or (M, q + 1, d)
        From :func:`chord_polynomials`.
    i : ndarray of int, shape (k,)
    s : ndarray, shape (k,)
    """
    c = np.asarray(coefficients)[np.asarray(i)]
    t = 2 * np.asarray(s, dtype=float) - 1
    if c.ndim == 3:
        t = t[:, None]
    out = c[:, -1]
    for ell in range(c.shape[1] - 2, -1, -1):
        out = c[:, ell] + t * out
    return out


class ChordData:
    """Per-chord polynomials on Γ1 of a mesh as CoefficientFunctions.

    Parameters
    ----------
    domain : MeshedDomain
        Supplies the mesh and which chord each boundary element lies on.

    Notes
    -----
    All numbers live in one piecewise-constant ``SurfaceL2`` product space (dof e of
    each component = boundary element e): four components for the chord's start A
    and scaled direction g = d/|d|², then the polynomial coefficients, so that
    ``t = 2 (X − A)·g − 1`` and a polynomial is a Horner expression in t.
    """

    def __init__(self, domain):
        self.domain = domain
        P = domain.boundary.points
        chord = domain.element_chord
        self._on = chord >= 0
        self._ci = chord[self._on]
        d = P[self._ci + 1] - P[self._ci]
        self._frame = np.vstack([P[self._ci].T, (d / np.einsum("ij,ij->i", d, d)[:, None]).T])

    def cfs(self, *coefficients: np.ndarray) -> list:
        """CoefficientFunctions Σ_l c_{il} t^l for each array of coefficients.

        Parameters
        ----------
        *coefficients : ndarray, shape (M, q + 1) or (M, q + 1, d)
            From :func:`chord_polynomials`; a d-vector gives d scalar functions.

        Returns
        -------
        list of ngsolve.CoefficientFunction
            One per scalar polynomial, in order; zero on Γ2. They read their numbers
            from one GridFunction, so :meth:`refill` changes them without a rebuild.
        """
        import ngsolve as ng

        polys = self._polys(coefficients)
        data = self._data(polys)
        mesh = self.domain.mesh
        W = ng.SurfaceL2(mesh, order=0)
        X = W ** len(data) if len(data) > 1 else W
        gf = ng.GridFunction(X)
        self._keep = gf  # the CoefficientFunctions refer to it
        self._shape = [c.shape for c in polys]
        self.refill(*coefficients)
        comp = gf.components if len(data) > 1 else [gf]
        t = 2 * ((ng.x - comp[0]) * comp[2] + (ng.y - comp[1]) * comp[3]) - 1
        out, k = [], 4
        for c in polys:
            q = c.shape[1] - 1
            cf = comp[k + q]
            for ell in range(q - 1, -1, -1):  # Horner
                cf = comp[k + ell] + t * cf
            out.append(cf)
            k += q + 1
        return out

    def refill(self, *coefficients: np.ndarray) -> None:
        """New coefficients (same shapes as in :meth:`cfs`) for the CoefficientFunctions made there.

        The frame (A_i and the scaled chord directions) stays that of the domain's
        boundary: t is measured along the chords of `domain`.
        """
        polys = self._polys(coefficients)
        if [c.shape for c in polys] != self._shape:
            raise ValueError(f"refill needs coefficients of shapes {self._shape}, got {[c.shape for c in polys]}")
        data = self._data(polys)
        full = np.zeros((len(data), self._keep.space.ndof // len(data)))
        full[:, self._on] = data
        self._keep.vec.FV().NumPy()[:] = full.ravel()

    @staticmethod
    def _polys(coefficients) -> list:
        polys = []
        for c in coefficients:
            c = np.asarray(c, dtype=float)
            polys.extend([c] if c.ndim == 2 else [c[:, :, k] for k in range(c.shape[2])])
        return polys

    def _data(self, polys) -> np.ndarray:
        return np.vstack([self._frame] + [c[self._ci].T for c in polys])


def chord_polynomial_cf(domain, coefficients: np.ndarray):
    """The CoefficientFunction Σ_l c_{il} (2s − 1)^l on Γ1 of `domain`'s mesh (see `ChordData`)."""
    return ChordData(domain).cfs(coefficients)[0]
