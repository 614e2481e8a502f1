"""The hybrid Stokes problem of a 3D bud on one tetrahedral mesh: assemble, solve, read off v·ν.

The model is (6)–(12) with x ∈ R³: −μΔv + ∇p = f + (μ/3)∇S, ∇·v = S in Ω, v_x = 0 on
the wall Γ2 (``dirichletx``, the slip wall (10)–(11)), and on the skin Γ1 one of two
conditions (``SKINS_3D``):

- ``"free-surface"``: σν = −γκν with σ = −pI + 2μ(ε(v) − (1/3)(∇·v)I). The weak form is
  the symmetric-gradient one, 2μ∫ε(v):ε(w) − ∫p ∇·w = ∫f·w + (2/3)∫μS ∇·w + (surface
  tension), no multiplier. Nothing fixes the motions that slide along the wall (the
  translations in y and z, the rotation about x): three Lagrange multipliers make v
  orthogonal to them in L²(Ω).
- ``"paper"``: (8)–(9) in 3D, v × ν = 0 (the velocity normal to the skin) and p = γκ.
  The curl–div form μ∫curl v·curl w + μ∫(∇·v)(∇·w) makes p = γκ natural (with (24)'s
  (μ/3)∇S in Ω and μS (w·ν) on Γ1); v × ν = 0 is imposed by Nitsche's method,

      + μ∫Γ1 curl v·(w × ν) + μ∫Γ1 curl w·(v × ν) + (βμ/h)∫Γ1 (v × ν)·(w × ν),

  consistent (the first term removes the natural tangential flux −μ∫curl v·(w × ν)
  of the curl–div form), symmetric and coercive for β large enough, with no
  multiplier space: a multiplier on a faceted Γ1 would pin v × ν_K = 0 face by face
  with normals that turn at every edge and lock the flow (the 2D corner locking of
  SPEC §3 at every vertex). ν in v × ν is the P1 field of the surface's vertex normals
  (a smooth normal, so that the exact radial flow of a sphere nearly satisfies it),
  ν of the faces elsewhere. A tangential part of the surface-tension force (a
  varying γ) is then balanced by the penalty, an O(h/β) inconsistency.

Surface tension comes from the surface's own geometry (Bänsch 2001; the 3D form of
``ngslimb.fem.surface_tension``): with divΓ w = tr(∇w P), P = I − ν⊗ν,

    −∫Γ1 γκ (w·ν) ds = −∫Γ1 γ divΓ w ds − ∫Γ1 w·∇Γγ ds + ∮rim γ w·m,

and the rim term is dropped: m = −e_x on a skin that meets the wall at a right angle
(13) and w_x = 0 there, so dropping it imposes the right angle weakly. No curvature
estimate enters. The discrete force on a polyhedral Γ1 is the cotangent Laplacian of
its vertex positions. ``surface_tension = "semi-implicit"`` adds γΔt∫Γ1 ∇Γv:∇Γw (the
force at the new position x + Δt v) for steps beyond the explicit capillary limit.

Elements: MINI (P1 + the quartic tetrahedral bubble, ``SetOrder(TET, 4)``, condensed;
P1 pressure) and Taylor–Hood P2/P1. The solver is UMFPACK (NGSolve's sparse Cholesky
gives NaN on these indefinite systems).
"""

from __future__ import annotations

import logging
import time as _time
from dataclasses import dataclass, field

import numpy as np

from ..errors import ParameterError, SolverError
from ..mesh.volume import VolumeMesh
from ..model.physics3d import Physics3D
from ..registry import did_you_mean
from .stokes import CompoundSolution
from .threads import quiet_profiler, single_blas_thread

__all__ = ["Stokes3D", "Stokes3DSolution", "SKINS_3D", "ELEMENTS_3D"]

log = logging.getLogger(__name__)


def _curl(u):
    """curl u from the gradient (VectorH1 has no curl operator): ∇u[i, j] = ∂u_i/∂x_j."""
    import ngsolve as ng

    G = ng.Grad(u)
    return ng.CoefficientFunction((G[2, 1] - G[1, 2], G[0, 2] - G[2, 0], G[1, 0] - G[0, 1]))


class _Element3D:
    """A velocity–pressure pair on tetrahedra (a registry entry of ``ELEMENTS_3D``)."""

    name = ""
    order = 1  # of the velocity's continuous part

    def spaces(self, mesh):
        """(V, Q): the velocity space with v_x = 0 on Γ2, and the pressure space."""
        raise NotImplementedError

    def __repr__(self):
        return f"<3D element {self.name}>"


class Mini3D(_Element3D):
    """MINI on tetrahedra: P1 + the quartic bubble λ1λ2λ3λ4 per tetrahedron, P1 pressure (inf-sup stable)."""

    name = "mini"
    condense = True  # the bubbles are element-interior: eliminated before the factorisation

    def spaces(self, mesh):
        import ngsolve as ng

        V = ng.VectorH1(mesh, order=1, dirichletx="gamma2")
        V.SetOrder(ng.TET, 4)  # a cell of order 4 and faces, edges of order 1: the one quartic bubble
        V.Update()
        return V, ng.H1(mesh, order=1)


class TaylorHood3D(_Element3D):
    """Taylor–Hood P2/P1 on tetrahedra."""

    name = "taylor-hood"
    order = 2
    condense = False

    def spaces(self, mesh):
        import ngsolve as ng

        return ng.VectorH1(mesh, order=2, dirichletx="gamma2"), ng.H1(mesh, order=1)


#: The 3D elements by name (not yet a scene key: plain tables, not registries).
ELEMENTS_3D = {e.name: e for e in (Mini3D(), TaylorHood3D())}


class _Skin3D:
    """A condition on Γ1 in 3D (a registry entry of ``SKINS_3D``)."""

    name = ""
    rigid = False  # whether the slides along the wall must be removed by multipliers

    def __repr__(self):
        return f"<3D skin {self.name}>"


class FreeSurface3D(_Skin3D):
    """σν = −γκν, the symmetric-gradient form, the slides along the wall removed by multipliers."""

    name = "free-surface"
    rigid = True


class Paper3D(_Skin3D):
    """v × ν = 0 and p = γκ: the curl–div form with Nitsche's v × ν = 0 (the module docstring)."""

    name = "paper"


#: The skin conditions in 3D by name.
SKINS_3D = {s.name: s for s in (Paper3D(), FreeSurface3D())}


def _lookup(table: dict, name: str, what: str):
    """table[name], or a ParameterError naming the choices and the closest."""
    if name in table:
        return table[name]
    raise ParameterError(f"unknown 3D {what} {name!r}{did_you_mean(str(name), table)} (choices: "
                         f"{', '.join(table)})")

#: The surface-tension treatments in 3D.
TENSIONS_3D = ("explicit", "semi-implicit")


@dataclass(eq=False)
class Stokes3DSolution(CompoundSolution):
    """A solution (v_h, p_h) on one volume mesh.

    Attributes
    ----------
    volume_mesh : VolumeMesh
    gfu : ngsolve.GridFunction
        The compound solution: velocity, pressure (and the multipliers of the slides).
    ndof : int
        Unknowns of the system solved (after the static condensation of the bubbles).
    timings : dict
        Seconds in "spaces", "assembly" and "solve".
    """

    volume_mesh: VolumeMesh
    gfu: object
    ndof: int
    ndof_total: int
    timings: dict = field(default_factory=dict)

    def vertex_velocity(self) -> np.ndarray:
        """v_h at the surface's vertices, shape (N, 3), from the vertex dofs (no point search).

        VectorH1 stacks its three scalar components; in each, the vertex dofs come first
        and the bubbles and higher shape functions vanish at the vertices.
        """
        u = self.velocity.vec.FV().NumPy()
        n = len(u) // 3
        k = self.volume_mesh.vertex_of
        return np.c_[u[k], u[n + k], u[2 * n + k]]

    def normal_velocity(self, normals: np.ndarray | None = None) -> np.ndarray:
        """v_h·ν at the surface's vertices, shape (N,); ν defaults to the surface's vertex normals."""
        nu = self.volume_mesh.surface.vertex_normals if normals is None else normals
        return np.einsum("ij,ij->i", self.vertex_velocity(), nu)


class Stokes3D:
    """Solver of the 3D hybrid Stokes problem (the module docstring) for given physics and options.

    Parameters
    ----------
    physics : Physics3D
    element : str
        "mini" (default) or "taylor-hood" (``ELEMENTS_3D``).
    skin : str
        "free-surface" (default) or "paper" (``SKINS_3D``).
    surface_tension : str
        "explicit" (default) or "semi-implicit" (needs ``solve(..., dt=)``).
    nitsche : float, optional
        β of the paper skin's penalty βμ/h; default 10 (k + 1)² for velocity order k.

    Raises
    ------
    ParameterError
        For an unknown option, a Physics that is not a Physics3D, β ≤ 0.
    """

    def __init__(self, physics: Physics3D, element: str = "mini", skin: str = "free-surface",
                 surface_tension: str = "explicit", nitsche: float | None = None):
        if not isinstance(physics, Physics3D):
            raise ParameterError(f"physics must be a Physics3D, got {type(physics).__name__}")
        self.physics = physics
        self.element = _lookup(ELEMENTS_3D, element, "element")
        self.skin = _lookup(SKINS_3D, skin, "skin")
        if surface_tension not in TENSIONS_3D:
            raise ParameterError(f"numerics.surface_tension (3D) must be one of {TENSIONS_3D}, got {surface_tension!r}")
        self.implicit = surface_tension == "semi-implicit"
        k = self.element.order
        self.beta = 10.0 * (k + 1) ** 2 if nitsche is None else float(nitsche)
        if not np.isfinite(self.beta) or self.beta <= 0:
            raise ParameterError(f"the Nitsche parameter must be positive, got {nitsche!r}")
        quiet_profiler()
        import ngsolve as ng

        self._dt = ng.Parameter(0.0)
        # NGSolve's static condensation does not take facet integrals of the bubbles (the
        # Nitsche terms see the tetrahedron behind each face): the paper skin keeps them.
        self._condense = self.element.condense and self.skin.name != "paper"

    # -- the weak form ---------------------------------------------------------------
    def _forms(self, X, mesh, nu_gf):
        import ngsolve as ng

        ph = self.physics
        mu = ph.mu_cf()
        trial, test = X.TnT()
        v, p, w, q = trial[0], trial[1], test[0], test[1]
        nu = ng.specialcf.normal(3)
        P = ng.Id(3) - ng.OuterProduct(nu, nu)
        # Facet integrals over Γ1 that see the tetrahedron behind each face: the volume
        # gradients (∇w, curl v) are needed there, not only the surface traces.
        ds1 = ng.ds(skeleton=True, definedon=mesh.Boundaries("gamma1"))
        a = ng.BilinearForm(X, symmetric=False, condense=self._condense)
        L = ng.LinearForm(X)
        if self.skin.name == "free-surface":
            a += (2 * mu * ng.InnerProduct(ng.Sym(ng.Grad(v)), ng.Sym(ng.Grad(w))) - ng.div(w) * p
                  - ng.div(v) * q) * ng.dx
            # The slides along the wall: translations e_y, e_z and the rotation (0, −z, y).
            ly, lz, lr = trial[2], trial[3], trial[4]
            my, mz, mr = test[2], test[3], test[4]
            rot = ng.CoefficientFunction((0, -ng.z, ng.y))
            a += (v[1] * my + v[2] * mz + (v * rot) * mr + w[1] * ly + w[2] * lz + (w * rot) * lr) * ng.dx
            body = ph.f_cf()
            if not (ph.S_is_constant and ph.S == 0):
                L += 2 / 3 * mu * ph.S_cf() * ng.div(w) * ng.dx  # the −(1/3)(∇·v)I of σ, ∇·v = S
        else:
            a += (mu * _curl(v) * _curl(w) + mu * ng.div(v) * ng.div(w) - ng.div(w) * p
                  - ng.div(v) * q) * ng.dx
            n_s = nu_gf / ng.Norm(nu_gf)  # the surface's smooth normal for v × ν = 0

            def cross(u):
                return ng.Cross(u, n_s)

            h = ng.specialcf.mesh_size
            a += (mu * _curl(v) * cross(w) + mu * _curl(w) * cross(v)
                  + self.beta * mu / h * cross(v) * cross(w)) * ds1
            body = ph.f_cf()
            gS = ph.grad_S()
            if gS is not None:
                growth = mu / 3 * gS  # (24), in Ω
                body = growth if body is None else body + growth
            L += mu * ph.S_cf() * (w * nu) * ds1  # (24), on Γ1
        if body is not None:
            L += body * w * ng.dx
        gamma = ph.gamma_cf()
        divG = ng.Trace(ng.Grad(w) * P)  # divΓ w = tr(∇w P)
        L += -gamma * divG * ds1
        gg = ph.grad_gamma()
        if gg is not None:
            L += -(w * (P * gg)) * ds1  # −∫ w·∇Γγ, the tangential pull towards high γ
        if self.implicit:
            a += gamma * self._dt * ng.InnerProduct(ng.Grad(v) * P, ng.Grad(w) * P) * ds1
        L += -ph.S_cf() * q * ng.dx  # (25)
        return a, L

    def _space(self, mesh):
        import ngsolve as ng

        V, Q = self.element.spaces(mesh)
        parts = [V, Q] + ([ng.NumberSpace(mesh)] * 3 if self.skin.rigid else [])
        return ng.FESpace(parts)

    def _check_mu(self, vm: VolumeMesh) -> None:
        if self.physics.mu_is_constant:
            return
        X = vm.coordinates
        mu = self.physics.evaluate("mu", X)
        if not np.all(np.isfinite(mu)) or mu.min() <= 0:
            k = int(np.nanargmin(np.where(np.isfinite(mu), mu, -np.inf)))
            raise ParameterError(f"physics.mu must be positive in Ω: it is {mu[k]:.3g} at {X[k].round(4).tolist()}")

    # -- one solve ---------------------------------------------------------------------
    def solve(self, vm: VolumeMesh, t: float = 0.0, dt: float | None = None) -> Stokes3DSolution:
        """Assemble and solve on the volume mesh `vm` at time `t`.

        Parameters
        ----------
        vm : VolumeMesh
        t : float
            Time, for data that depend on it.
        dt : float, optional
            The step the solution is for: required by the semi-implicit surface tension.

        Raises
        ------
        ParameterError
            A μ ≤ 0 somewhere in Ω, a missing dt.
        SolverError
            If UMFPACK fails or the solution is not finite.
        """
        import ngsolve as ng

        t0 = _time.perf_counter()
        self.physics.time.Set(t)
        self._check_mu(vm)
        if self.implicit:
            if dt is None or not np.isfinite(dt) or dt <= 0:
                raise ParameterError(f"semi-implicit surface tension needs the step size dt > 0, got {dt!r}")
            self._dt.Set(dt)
        mesh = vm.mesh
        X = self._space(mesh)
        nu_gf = None
        if self.skin.name == "paper":
            N1 = ng.VectorH1(mesh, order=1)
            nu_gf = ng.GridFunction(N1)
            n = nu_gf.vec.FV().NumPy()
            nv = len(n) // 3
            normals = vm.surface.vertex_normals
            for c in range(3):
                n[c * nv + vm.vertex_of] = normals[:, c]
        a, L = self._forms(X, mesh, nu_gf)
        t1 = _time.perf_counter()
        a.Assemble()
        L.Assemble()
        t2 = _time.perf_counter()
        free = X.FreeDofs(coupling=self._condense)
        gfu = ng.GridFunction(X)
        F = L.vec
        try:
            with single_blas_thread():
                if self._condense:
                    F.data += a.harmonic_extension_trans * F
                inv = a.mat.Inverse(free, inverse="umfpack")
                gfu.vec.data = inv * F
                if self._condense:
                    gfu.vec.data += a.harmonic_extension * gfu.vec
                    gfu.vec.data += a.inner_solve * F
        except Exception as exc:
            raise SolverError(f"the direct solver (umfpack) failed on the 3D system: {exc}") from None
        if not np.all(np.isfinite(gfu.vec.FV().NumPy())):
            raise SolverError("the 3D Stokes solution is not finite (NaN or inf)")
        t3 = _time.perf_counter()
        ndof = sum(1 for _ in free if _) if len(free) < 2_000_000 else X.ndof
        return Stokes3DSolution(vm, gfu, int(ndof), int(X.ndof),
                                {"spaces": t1 - t0, "assembly": t2 - t1, "solve": t3 - t2})

    def source_integral(self, vm: VolumeMesh, t: float = 0.0) -> float:
        """∫Ω S dx on the mesh at time `t` (d|Ω|/dt of the continuum)."""
        import ngsolve as ng

        self.physics.time.Set(t)
        S = self.physics.S_cf()
        return float(ng.Integrate(ng.CoefficientFunction(S), vm.mesh, order=4))
