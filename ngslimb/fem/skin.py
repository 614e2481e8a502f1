"""The condition on the skin Γ1 (``numerics.skin``): the paper's, or the free surface of capillary Stokes flow.

``SKINS`` is the registry.

- ``"paper"``: (8)–(9), v·τ = 0 and p = γκ on Γ1 (the skin does not slide). The
  curl–div form (21) makes p = γκ natural and the multiplier ω of (20), (23) imposes
  v·τ = 0; (24) carries (μ/3)∇S in Ω and μS (w·ν) on Γ1.
- ``"free-surface"``: σν = −γκν with σ = −pI + 2μ ε(v) − (2/3) μ (∇·v) I, the
  traction of capillary Stokes flow (no shear stress, the skin slides; at rest p = γκ).
  Its weak form is the symmetric-gradient one,

      ∫Ω 2μ ε(v):ε(w) − ∫Ω p ∇·w = ∫Ω f·w + (2/3) ∫Ω μ S ∇·w − ∫Γ1 γκ (w·ν) ds,

  with (19) for the pressure and no multiplier (its dofs are fixed to zero). In Ω it is
  the same equation (6), −μΔv + ∇p = f + (μ/3)∇S for a constant μ; on Γ2 its natural
  condition is zero shear with v1 = 0, the mirror image of the bud. Nothing then stops
  the bud sliding along the axis (v = (0, c) costs nothing): v2 = 0 at the middle of Γ2
  fixes it.

For a circle of radius R perturbed by ε cos(nθ) (S = 0), the linear decay rates are
(n − 1)γ/(2μR) with the paper's skin and nγ/(2μR) with the free surface (stream
function ψ = (A rⁿ + B rⁿ⁺²) sin nθ; the paper's v_θ = 0 or the free surface's
σ_rθ = 0 fixes A/B, the normal condition B, and v_r(R) the rate): a sliding skin
smooths a bump faster, most for the long waves (n = 2: twice as fast). For a sphere (a bud of
revolution, ``shape.symmetry = "axisymmetric"``) the rates of P_l(cos θ) are
l(l − 1)(l + 2)/((l + 1)(2l + 3)) and l(l + 2)(2l + 1)/(2(2l² + 4l + 3)) times γ/(μR)
(``ngslimb.verify.revolution.sphere_mode_rate``: 8/21 and 20/19 for l = 2). With a variable
μ the symmetric-gradient form is the weak form of −∇·(2μ ε(v)) itself, where the
curl–div form adds ω (∂μ/∂y, −∂μ/∂x) − (∇·v)∇μ (``StokesSolver._bilinear``).
"""

from __future__ import annotations

from ..registry import Registry

__all__ = ["Skin", "Paper", "FreeSurface", "SKINS"]


class Skin:
    """One condition on Γ1 (a registry entry): the volume form and the growth terms of ℓ it needs.

    Attributes
    ----------
    name : str
        Its value of ``numerics.skin``.
    multiplier : bool
        Whether the multiplier ω of (20) is used (else its dofs are fixed to zero).
    """

    name = ""
    multiplier = True

    def volume(self, mu, v, w, symmetry):
        """The viscous part of a(v, w) in Ω (an integrand, before the `symmetry`'s weight)."""
        raise NotImplementedError

    def body(self, mu, grad_S):
        """The growth's body force in Ω (a vector CF), or None; `grad_S` is ∇S (None for a constant S)."""
        return None

    def boundary_growth(self, mu, S):
        """The growth's pressure on Γ1 in the term ∫Γ1 (·)(w·ν) ds of ℓ, or None."""
        return None

    def volume_growth(self, L, w, mu, S, symmetry) -> None:
        """Add the growth's other terms of ℓ(w) to the LinearForm `L` (weighted by the `symmetry`)."""

    def __repr__(self) -> str:
        return f"<skin {self.name}>"


def _curl(u):
    import ngsolve as ng

    return ng.Grad(u)[1, 0] - ng.Grad(u)[0, 1]


class Paper(Skin):
    """(8)–(9): v·τ = 0 by the multiplier, p = γκ natural in the curl–div form (21)."""

    name = "paper"

    def volume(self, mu, v, w, symmetry):
        # In a body of revolution the curl is the azimuthal vorticity (the same expression)
        # and the divergence gains v2/y (``ngslimb.model.symmetry``).
        return mu * _curl(v) * _curl(w) + mu * symmetry.div(v) * symmetry.div(w)

    def body(self, mu, grad_S):
        return None if grad_S is None else mu / 3 * grad_S  # (24), in Ω

    def boundary_growth(self, mu, S):
        return mu * S  # (24), on Γ1


class FreeSurface(Skin):
    """σν = −γκν: the traction of capillary Stokes flow, no multiplier (see the module docstring)."""

    name = "free-surface"
    multiplier = False

    def volume(self, mu, v, w, symmetry):
        import ngsolve as ng

        eps = ng.InnerProduct(ng.Sym(ng.Grad(v)), ng.Sym(ng.Grad(w)))
        hoop = symmetry.hoop(v, w)  # ε_θθ(v) ε_θθ(w) of a body of revolution
        return 2 * mu * (eps if hoop is None else eps + hoop)

    def anchor(self, domain) -> int:
        """The mesh vertex on Γ2 nearest its midpoint, where v2 = 0 fixes the free slide along the axis."""
        import numpy as np

        X = domain.vertex_coordinates()
        b = domain.boundary.points
        y_mid = 0.5 * (b[0, 1] + b[-1, 1])
        on_axis = np.flatnonzero(np.abs(X[:, 0]) <= 1e-12 * max(1.0, np.abs(X).max()))
        return int(on_axis[np.argmin(np.abs(X[on_axis, 1] - y_mid))])

    def volume_growth(self, L, w, mu, S, symmetry):
        import ngsolve as ng

        if not (isinstance(S, (int, float)) and S == 0):
            # the −(2/3)μ(∇·v) I of σ, with ∇·v = S
            L += symmetry.weigh(2 / 3 * mu * S * symmetry.div(w)) * ng.dx


#: Skin conditions by name (``numerics.skin``).
SKINS = Registry("numerics.skin", [Paper(), FreeSurface()])
