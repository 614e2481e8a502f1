"""How the tracked points move with the Stokes velocity (``numerics.motion``).

``MOTIONS`` is the registry:

* ``"nodal"`` — the paper's (27): A_i' = (v_h(A_i)·ν_i) ν_i, the velocity at the point
  along the representation's normal.
* ``"flux"`` — A_i' = λ_i w_i, with λ_i = b_i / ℓ_i the mass-lumped L2 projection of
  v_h·n onto the chords' P1 functions (b_i = ∫_Γ1 (v_h·n) φ_i ds with the chord hats
  φ_i, ℓ_i = ∫ φ_i ds = half the two chords at A_i) and w_i the miter vector at A_i
  (w_i·n_c = 1 on both chords c at A_i; along the axis at A0 and AM). The polygon then
  sweeps per chord c the area |c| (λ_i + λ_{i+1})/2 a unit time, over Γ1 exactly
  Σ_i ℓ_i λ_i = Σ b_i = ∫_Γ1 v_h·n ds = ∫_Ω S dx, the global balance every element
  keeps (``ngslimb.verify.balance``): |Ω_h| follows ∫ S dx to round-off, up to the time
  integrator's own error. (The consistent mass matrix conserves the same, but its
  inverse triples the grid-scale sawtooth of v_h·n, and with it the explicit surface
  tension's instability.) On the semicircle it is the exact
  motion, as (27) is. The nodal motion instead sweeps the flux of the nodal values
  alone: with a P2 velocity trace on the polygon its area rate is off by O(h²)
  (measured 2 % on the paper's bud), with MINI's P1 trace by the normals' difference
  only (5e-5).

The flux motion is for the polygon (``curved = false``), where the domain is the
polygon whose area it balances. On a curved Γ1 the flux goes through the curve, whose
arc on a chord is longer than the chord by a factor that grows with the chord: points
between long chords are pushed out faster, which lengthens their chords further
(measured on the semicircle, M = 32, curved P2, rk4 to T = 0.5: the end points 5e−3
apart, against 2e−7 with the nodal motion). That combination is refused.
"""

from __future__ import annotations

import numpy as np

from ..errors import SolverError
from ..registry import Registry

__all__ = ["Motion", "Nodal", "Flux", "MOTIONS", "miter_vectors"]


class Motion:
    """Point velocities from a Stokes solution (a registry entry).

    Attributes
    ----------
    name : str
        Its value of ``numerics.motion``.
    """

    name = ""

    def refuses(self, curved: bool) -> str | None:
        """Why this motion cannot run on this geometry, or None."""
        return None

    def velocity(self, solution, boundary, normal: np.ndarray) -> np.ndarray:
        """dA_i/dt, shape (M + 1, 2), for the state `boundary` solved by `solution`.

        Parameters
        ----------
        solution : StokesSolution
        boundary : Boundary
        normal : ndarray, shape (M + 1, 2)
            The run's representation's unit normals ν_i.
        """
        raise NotImplementedError

    def __repr__(self) -> str:
        return f"<motion {self.name}>"


class Nodal(Motion):
    """(27): the velocity at A_i along the representation's normal ν_i (the paper's)."""

    name = "nodal"

    def velocity(self, solution, boundary, normal):
        return solution.normal_velocity(normal)[:, None] * normal


def miter_vectors(points: np.ndarray) -> np.ndarray:
    """w_i with w_i·n = 1 for the outward normal n of both chords at A_i, shape (M + 1, 2).

    At A0 and AM, w is along the axis (x = 0) with w·n = 1 for the one chord there.
    """
    d = np.diff(points, axis=0)
    n = np.c_[d[:, 1], -d[:, 0]] / np.linalg.norm(d, axis=1)[:, None]  # outward for a counter-clockwise Γ1
    w = np.empty_like(points)
    cos = np.einsum("ij,ij->i", n[:-1], n[1:])
    if np.any(cos < -0.5):
        i = int(np.argmin(cos)) + 1
        raise SolverError(f"the flux motion needs chords at less than 120° to each other (not at A_{i})")
    w[1:-1] = (n[:-1] + n[1:]) / (1 + cos)[:, None]
    for i, c in ((0, 0), (-1, -1)):
        if abs(n[c, 1]) < 0.1:
            raise SolverError("the flux motion needs the end chords of Γ1 across the axis, not along it")
        w[i] = (0.0, 1.0 / n[c, 1])
    return w


class Flux(Motion):
    """The mass-lumped L2 projection of v_h·n onto the chords' P1 functions, along the miter vectors."""

    name = "flux"

    def refuses(self, curved):
        if curved:
            return ("numerics.motion = flux needs numerics.curved = false: it balances the polygon's area, and on a "
                    "curved Γ1 it pushes points between long chords out faster (unstable in the point spacing)")
        return None

    def velocity(self, solution, boundary, normal):
        import ngsolve as ng

        dom = solution.domain
        with dom.in_place():
            mesh = dom.mesh
            K = ng.H1(mesh, order=1, definedon=mesh.Boundaries("gamma1"))
            phi = K.TestFunction()
            n = ng.specialcf.normal(2)
            b = ng.LinearForm(K)
            b += (solution.velocity * n) * phi * ng.ds("gamma1", bonus_intorder=solution.spaces.order)
            b.Assemble()
        b = dom.chord_restrict(b.vec.FV().NumPy())
        c = boundary.chords
        ell = 0.5 * (np.r_[0.0, c] + np.r_[c, 0.0])  # ∫ φ_i ds on the chords
        return (b / ell)[:, None] * miter_vectors(boundary.points)


#: The motions by name (``numerics.motion``).
MOTIONS = Registry("numerics.motion", [Nodal(), Flux()])
