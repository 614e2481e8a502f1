"""How surface tension enters the Stokes problem (``numerics.surface_tension``).

``TENSION`` is the registry. ``"explicit"`` is the paper's (24): the term
−∫Γ1 γ κ (w·ν) ds of the current boundary. ``"semi-implicit"`` writes the same term
weakly as the surface tension of the boundary at the new position x = xⁿ + Δt v
(Bänsch 2001),

    ∫Γ1 γ κ (w·ν) ds = ∫Γ1 γ ∇Γx : ∇Γw ds + ∫Γ1 w·∇Γγ ds − [γ τ·w]_{A0}^{AM},

whose first term at xⁿ + Δt v adds γ Δt ∫Γ1 ∇Γv : ∇Γw ds to the matrix. The corner
terms vanish for this geometry: at A0 and AM w1 = 0 (w ∈ W) and the tangent is
horizontal (Γ1 meets the axis at a right angle, (13)); dropping them imposes (13)
weakly on the polygon. On a surface of revolution (``ngslimb.model.symmetry``) every
integral is weighted by r = y, divΓ w gains w2/y and ∇Γv : ∇Γw gains v2 w2 / y² (the
azimuthal direction); the tip's corner term has r = 0. Then ∇Γx = I − ν⊗ν and ∇Γx : ∇Γw = divΓ w. The curvature
comes from the (curved) mesh itself, so neither ``kappa_at`` nor the curve's κ
enter. A solve is then a linearly implicit Euler step of size Δt: integrators that
are built from such steps (``euler`` and the extrapolation schemes) take it.
"""

from __future__ import annotations

from ..registry import Registry

__all__ = ["SurfaceTension", "Explicit", "SemiImplicit", "TENSION"]


class SurfaceTension:
    """One treatment of the surface-tension term of (24) (a registry entry).

    Attributes
    ----------
    name : str
        Its value of ``numerics.surface_tension``.
    implicit : bool
        Whether a solve depends on the step size Δt it is taken for.
    needs_kappa : bool
        Whether the term uses the curvature of the boundary representation.
    """

    name = ""
    implicit = False
    needs_kappa = True

    def refuses(self, integrator, gamma_uses_s: bool, euler_steppers=()) -> str | None:
        """Why this treatment cannot run with `integrator` (a class) and this γ, or None.

        `euler_steppers` names the integrators made of Euler steps alone (``linearly_implicit``),
        for the message: the registry of integrators lives above this layer and is handed in.
        """
        return None

    def bilinear(self, a, sp, physics, dt, symmetry) -> None:
        """Add the treatment's matrix terms to the BilinearForm `a` (`dt`: an ngsolve.Parameter)."""

    def normal_pressure(self, physics, kappa_cf, s_gf):
        """The pressure the skin puts on Γ1 in the term −∫Γ1 (·)(w·ν) ds of (24), or None.

        The solver subtracts it from the growth term μS in one integrand.
        """
        return None

    def linear(self, L, sp, physics, kappa_cf, s_gf, symmetry) -> None:
        """Add the treatment's other right-hand-side terms to the LinearForm `L`."""

    def __repr__(self) -> str:
        return f"<surface tension {self.name}>"


class Explicit(SurfaceTension):
    """The paper's −∫Γ1 γ κ (w·ν) ds with κ of the current boundary (24)."""

    name = "explicit"

    def normal_pressure(self, physics, kappa_cf, s_gf):
        return physics.gamma_cf(s_gf) * kappa_cf


class SemiImplicit(SurfaceTension):
    """Bänsch's semi-implicit surface tension: γΔt ∫ ∇Γv : ∇Γw in the matrix (see the module docstring)."""

    name = "semi-implicit"
    implicit = True
    needs_kappa = False

    def refuses(self, integrator, gamma_uses_s, euler_steppers=()):
        if gamma_uses_s:
            return "numerics.surface_tension = \"semi-implicit\" needs a physics.gamma that does not depend on s"
        if not getattr(integrator, "linearly_implicit", False):
            ok = sorted(euler_steppers)
            return (f"numerics.surface_tension = \"semi-implicit\" is a linearly implicit Euler step, which the stages "
                    f"of numerics.integrator = {getattr(integrator, 'name', integrator)!r} cannot take without "
                    f"losing their order: use one of {ok}")
        return None

    def bilinear(self, a, sp, physics, dt, symmetry):
        import ngsolve as ng

        (v, _, _), (w, _, _) = sp.X.TnT()
        grads = ng.InnerProduct(ng.Grad(v).Trace(), ng.Grad(w).Trace())
        hoop = symmetry.hoop(v, w)  # a surface of revolution: ∇Γv:∇Γw gains (v2/y)(w2/y)
        grads = grads if hoop is None else grads + hoop
        a += symmetry.weigh(physics.gamma_cf() * dt * grads) * ng.ds("gamma1")

    def linear(self, L, sp, physics, kappa_cf, s_gf, symmetry):
        import ngsolve as ng

        w = sp.X.TestFunction()[0]
        nu = ng.specialcf.normal(2)
        gamma = physics.gamma_cf()
        div = ng.Trace(ng.Grad(w).Trace())
        hoop = symmetry.azimuthal(w)  # divΓ w of a surface of revolution gains w2/y
        div = div if hoop is None else div + hoop
        L += symmetry.weigh(-gamma * div) * ng.ds("gamma1")  # −∫ γ ∇Γxⁿ : ∇Γw = −∫ γ divΓ w
        if not isinstance(gamma, (int, float)):
            gcf = ng.CoefficientFunction(gamma)
            grad_g = ng.CoefficientFunction((gcf.Diff(ng.x), gcf.Diff(ng.y)))
            # −∫ w·∇Γγ, the tangential part
            L += symmetry.weigh(-(w * grad_g - (w * nu) * (grad_g * nu))) * ng.ds("gamma1")


#: Surface-tension treatments by name (``numerics.surface_tension``).
TENSION = Registry("numerics.surface_tension", [Explicit(), SemiImplicit()])
